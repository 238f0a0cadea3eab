"""Motor torques and the electrical cost of holding cable forces.

Holding a cable force ``f`` needs the motor torque ``tau = f R_D / i_G``
(drum radius ``R_D``, gear ratio ``i_G``; friction and gear losses are
neglected), i.e. the current ``I = tau / k_t``, which dissipates the copper
loss ``P = I^2 R`` in the winding. The robot model carries ``k_t``
(``Robot.motor_torque_constant``, N m/A) and ``R`` (``Robot.motor_resistance``,
Ohm); the model's defaults are 0.5 N m/A and 1 Ohm, the bundled COPacabana
declares 1.0 N m/A and 2.0 Ohm (assumptions, see its description). The holding
power is the figure that preload costs: it grows with ``f^2``.
"""

from __future__ import annotations

import numpy as np

from cablerobot.analysis._checks import check_forces
from cablerobot.model.robot import Robot

__all__ = ["copper_losses", "motor_currents", "motor_torques", "path_energy"]


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return value


def motor_torques(robot: Robot, forces: np.ndarray) -> np.ndarray:
    """Motor torques that hold cable forces, ``tau_i = f_i R_D,i / i_G,i``.

    Parameters
    ----------
    robot : Robot
    forces : (..., m) array_like, N

    Returns
    -------
    (..., m) ndarray, N m (motor side)

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")  # R_D = 0.05 m, i_G = 5
    >>> float(motor_torques(robot, [100.0] * 8)[0])
    1.0
    """
    return check_forces(robot, forces) * robot.drum_radii / robot.gear_ratios


def motor_currents(robot: Robot, forces: np.ndarray, torque_constant: float | None = None) -> np.ndarray:
    """Motor currents ``I_i = tau_i / k_t`` that hold cable forces.

    Parameters
    ----------
    robot : Robot
    forces : (..., m) array_like, N
    torque_constant : float, N m/A, optional
        Default ``robot.motor_torque_constant``.

    Returns
    -------
    (..., m) ndarray, A
    """
    kt = robot.motor_torque_constant if torque_constant is None else torque_constant
    kt = _positive("torque_constant", kt)
    return motor_torques(robot, forces) / kt


def copper_losses(
    robot: Robot,
    forces: np.ndarray,
    torque_constant: float | None = None,
    resistance: float | None = None,
    per_cable: bool = False,
) -> np.ndarray:
    """Holding power as copper losses ``sum_i (tau_i / k_t)^2 R``.

    Parameters
    ----------
    robot : Robot
    forces : (..., m) array_like, N
    torque_constant : float, N m/A, optional
        Default ``robot.motor_torque_constant``.
    resistance : float, Ohm, optional
        Default ``robot.motor_resistance``.
    per_cable : bool
        Return the loss per motor ``(..., m)`` instead of the sum ``(...,)``.

    Returns
    -------
    ndarray, W

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")  # tau = 1 N m at 100 N, k_t = 1 N m/A, R = 2 Ohm
    >>> float(copper_losses(robot, [100.0] * 8))
    16.0
    """
    res = _positive("resistance", robot.motor_resistance if resistance is None else resistance)
    p = motor_currents(robot, forces, torque_constant) ** 2 * res
    return p if per_cable else np.sum(p, axis=-1)


def path_energy(power: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Energy along a path: the trapezoidal integral of power over time.

    Parameters
    ----------
    power : (..., k) array_like, W
        Power at the ``k`` samples of the path (last axis).
    times : (k,) array_like, s
        Strictly increasing sample times.

    Returns
    -------
    (...,) ndarray, J

    Examples
    --------
    >>> float(path_energy([10.0, 10.0, 10.0], [0.0, 1.0, 3.0]))
    30.0
    """
    p = np.asarray(power, dtype=float)
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"`times` must be a 1-D array of at least 2 samples, got shape {t.shape}")
    if p.ndim == 0 or p.shape[-1] != t.size:
        raise ValueError(f"`power` must have {t.size} samples on its last axis, got shape {p.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise ValueError("`times` must be finite and strictly increasing")
    if not np.all(np.isfinite(p)):
        raise ValueError("`power` has non-finite values")
    return np.trapezoid(p, t, axis=-1)
