"""Controller gains from a robot's drive data, and plausibility checks of given gains.

The formulas are explained in ``docs/controller-tuning.md``. In short, per cable
``i`` at a pose:

- ``g_i = (EA_i / l_i) R_D,i / i_G,i`` (N/rad): how much a cable's force changes per
  radian of its motor with the platform held (cable stiffness seen from the motor);
- the force loop of APC with the position loop in parallel has the characteristic
  polynomial ``s^2 + (Kv + g Kp) s + g Ki``: natural frequency ``w_n = sqrt(g Ki)``,
  damping ``zeta = (Kv + g Kp) / (2 w_n)``, crossover of the proportional part
  ``w_f = g Kp`` (rad/s);
- :func:`suggest_gains` keeps the poles of the tuned bundled robot
  (``w_n = 45 rad/s``, ``zeta = 0.63``, i.e. ``Kp = 0.02``, ``Ki = 1`` at
  ``g = 2000 N/rad``) for any robot: ``Kp = (2 zeta w_n - Kv) / g``,
  ``Ki = w_n^2 / g`` with ``g`` the median over the cables;
- :func:`check_gains` returns one line per implausible parameter (the runner
  issues each as a ``UserWarning``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablerobot.model.robot import Robot

__all__ = [
    "DAMPING",
    "NATURAL_FREQUENCY",
    "SuggestedGains",
    "check_gains",
    "force_loop_gains",
    "suggest_gains",
]

#: natural frequency of the force loop the suggested gains give, rad/s (7 Hz)
NATURAL_FREQUENCY = 45.0
#: damping ratio of the force loop the suggested gains give
DAMPING = 0.63
#: default position gain (paper eq. 10), 1/s
KV_DEFAULT = 16.7

# limits of the checks (see docs/controller-tuning.md)
_CYCLE_SHARE = 0.3  # force-loop crossover w_f at most this x 1/dt (rad/s): phase lag 1.5 w dt <= 26 deg
_DRIVE_SHARE = 0.3  # ... and at most this share of the drive's velocity-loop bandwidth
_KV_CYCLE = 0.5  # Kv dt at most this (discrete position loop well inside its stability limit 2)
_SATURATION_ERROR = 0.01  # m: a cable error this small must not saturate the motor through Kv
_MIN_DAMPING = 0.2
_MARGIN_SHARE = 0.25  # force margin at most this share of the limit span f_max - f_min
_LAG = 0.05  # m: tracking lag v / Kv without feed-forward worth a warning


def force_loop_gains(robot: Robot, pose: np.ndarray) -> np.ndarray:
    """``g_i = (EA_i / l_i) R_D,i / i_G,i`` (m,), N/rad, at ``pose`` (cable lengths of the pulley model).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> g = force_loop_gains(load_robot("copacabana"), np.array([0, 0, 1.2, 0, 0, 0.0]))
    >>> bool(1800 < np.median(g) < 2300)
    True
    """
    from cablerobot.kinematics.inverse import cable_lengths

    lengths = np.asarray(cable_lengths(robot, np.asarray(pose, dtype=float)), dtype=float)
    return robot.EA / lengths * robot.drum_radii / robot.gear_ratios


@dataclass(frozen=True)
class SuggestedGains:
    """Gains derived from a robot's drive data (see :func:`suggest_gains`).

    Attributes
    ----------
    kv : float, 1/s
    kp : float, (rad/s)/N
    ki : float, (rad/s)/(N s)
    g : float, N/rad
        Median ``g_i`` the gains were derived for.
    """

    kv: float
    kp: float
    ki: float
    g: float


def suggest_gains(
    robot: Robot,
    pose: np.ndarray,
    *,
    kv: float = KV_DEFAULT,
    natural_frequency: float = NATURAL_FREQUENCY,
    damping: float = DAMPING,
) -> SuggestedGains:
    """Force PI gains that give this robot the force-loop poles of the tuned bundled one.

    ``Kp = max(0, 2 zeta w_n - Kv) / g``, ``Ki = w_n^2 / g`` with ``g`` the median of
    :func:`force_loop_gains` at ``pose`` (the home pose, say).

    Parameters
    ----------
    robot : Robot
    pose : (6,) array_like
    kv : float, 1/s
        Position gain used with them.
    natural_frequency : float, rad/s
    damping : float

    Returns
    -------
    SuggestedGains

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> s = suggest_gains(load_robot("copacabana"), np.array([0, 0, 1.2, 0, 0, 0.0]))
    >>> round(s.kp, 3), round(s.ki, 2)
    (0.02, 0.99)
    """
    g = float(np.median(force_loop_gains(robot, pose)))
    kp = max(0.0, 2.0 * damping * natural_frequency - kv) / g
    ki = natural_frequency**2 / g
    return SuggestedGains(kv=float(kv), kp=kp, ki=ki, g=g)


def _drive_bandwidth(robot: Robot, kp_velocity: float | None) -> np.ndarray | None:
    """Velocity-loop bandwidth of each drive, ``kp_velocity / J_motor`` (rad/s), or None."""
    if kp_velocity is None or not kp_velocity > 0.0:
        return None
    return kp_velocity / robot.motor_inertias


def check_gains(
    robot: Robot,
    pose: np.ndarray,
    *,
    kv: float,
    kp: float | None = None,
    ki: float | None = None,
    output_limit: float | None = None,
    force_margin: float = 0.0,
    f_min: float | None = None,
    f_max: float | None = None,
    dt: float = 1e-3,
    kp_velocity: float | None = None,
    peak_cable_speed: np.ndarray | None = None,
    velocity_feedforward: bool = False,
    where: str = "controller",
) -> list[str]:
    """One line per implausible controller parameter for this robot (empty: all plausible).

    Parameters
    ----------
    robot : Robot
        The controller's model.
    pose : (6,) array_like
        Pose the loop gains are evaluated at (the home pose).
    kv, kp, ki, output_limit, force_margin, f_min, f_max
        The controller's parameters (``kp``/``ki`` None: STD, no force loop;
        ``f_min``/``f_max`` None: the robot's limits).
    dt : float, s
        Control period.
    kp_velocity : float, N m s/rad, optional
        Proportional gain of the drives' velocity loop (the plant's); with the
        motor inertia it gives the drive bandwidth.
    peak_cable_speed : (m,) array_like, m/s, optional
        Largest cable speed the reference asks for, per cable.
    velocity_feedforward : bool
    where : str
        Prefix of the parameter names in the messages (``"controller"``: the scenario section).

    Returns
    -------
    list of str
        Each names the parameter, its value, the robot-derived figure it clashes
        with and a suggestion.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> home = np.array([0, 0, 1.2, 0, 0, 0.0])
    >>> check_gains(robot, home, kv=16.7, kp=0.02, ki=1.0)
    []
    >>> print(check_gains(robot, home, kv=16.7, kp=0.2, ki=1.0)[0])  # doctest: +ELLIPSIS
    controller.kp = 0.2 (rad/s)/N: force-loop crossover g Kp = 437 rad/s on cable 7 (> 0.3 / dt = 300 ...
    """
    out: list[str] = []
    pose = np.asarray(pose, dtype=float)
    g = force_loop_gains(robot, pose)
    i_g = int(np.argmax(g))
    label = robot.cable_label(i_g)
    sug = suggest_gains(robot, pose, kv=kv)
    hint = f"suggested for this robot: kp = {sug.kp:.3g}, ki = {sug.ki:.3g} (docs/controller-tuning.md)"
    speed_max = robot.motor_speed_max
    scale = robot.gear_ratios / robot.drum_radii  # motor rad per m of cable
    bw = _drive_bandwidth(robot, kp_velocity)
    # position loop
    if kv * dt > _KV_CYCLE:
        out.append(
            f"{where}.kv = {kv:g} 1/s: Kv dt = {kv * dt:.2f} at dt = {dt:g} s (> {_KV_CYCLE}: the sampled "
            f"position loop rings or goes unstable near 2); use kv <= {_KV_CYCLE / dt:g} 1/s"
        )
    sat = speed_max / (kv * scale) if kv > 0 else np.full(robot.m, np.inf)
    j = int(np.argmin(sat))
    if sat[j] < _SATURATION_ERROR:
        out.append(
            f"{where}.kv = {kv:g} 1/s: a cable error of only {1e3 * sat[j]:.1f} mm saturates the motor of "
            f"{robot.cable_label(j)} ({speed_max[j]:g} rad/s, i_G/R_D = {scale[j]:.0f} rad/m); "
            f"use kv <= {speed_max[j] / (_SATURATION_ERROR * scale[j]):.3g} 1/s"
        )
    if peak_cable_speed is not None:
        v = np.asarray(peak_cable_speed, dtype=float)
        need = v * scale
        j = int(np.argmax(need / speed_max))
        if need[j] > speed_max[j]:
            out.append(
                f"trajectory: {robot.cable_label(j)} needs {need[j]:.0f} rad/s at its motor "
                f"({v[j]:.2f} m/s of cable), above its speed limit {speed_max[j]:g} rad/s; "
                "lower trajectory.path_speed / angular_speed_deg"
            )
        j = int(np.argmax(v))
        if not velocity_feedforward and kv > 0 and v[j] / kv > _LAG:
            out.append(
                f"{where}.velocity_feedforward = false: the position loop lags {1e3 * v[j] / kv:.0f} mm on "
                f"{robot.cable_label(j)} at its peak speed {v[j]:.2f} m/s (v / Kv); "
                "set velocity_feedforward = true or raise kv"
            )
    if kp is None or ki is None:
        return out
    # force loop (APC)
    wf = g[i_g] * kp
    lim = _CYCLE_SHARE / dt
    if wf > lim:
        out.append(
            f"{where}.kp = {kp:g} (rad/s)/N: force-loop crossover g Kp = {wf:.0f} rad/s on {label} "
            f"(> {_CYCLE_SHARE} / dt = {lim:g} rad/s of the {1 / dt:g} Hz cycle; "
            f"g = EA/l R_D/i_G = {g[i_g]:.0f} N/rad); {hint}"
        )
    elif bw is not None and wf > _DRIVE_SHARE * bw[i_g]:
        out.append(
            f"{where}.kp = {kp:g} (rad/s)/N: force-loop crossover g Kp = {wf:.0f} rad/s on {label} beyond "
            f"{_DRIVE_SHARE} x its drive's bandwidth ({bw[i_g]:.0f} rad/s = kp_velocity / motor inertia); "
            f"{hint}"
        )
    if ki > 0.0:
        wn = np.sqrt(g * ki)
        zeta = (kv + g * kp) / (2.0 * wn)
        j = int(np.argmin(zeta))
        if zeta[j] < _MIN_DAMPING:
            out.append(
                f"{where}.ki = {ki:g} (rad/s)/(N s): force-loop damping {zeta[j]:.2f} on "
                f"{robot.cable_label(j)} (< {_MIN_DAMPING}: rings at {wn[j] / (2 * np.pi):.0f} Hz; "
                f"zeta = (Kv + g Kp) / (2 sqrt(g Ki)), g = {g[j]:.0f} N/rad); {hint}"
            )
    if output_limit is not None and output_limit > float(speed_max.min()):
        out.append(
            f"{where}.output_limit = {output_limit:g} rad/s: above the motor speed limit "
            f"{float(speed_max.min()):g} rad/s (the command is clipped there anyway); "
            f"use <= {0.2 * float(speed_max.min()):.3g} rad/s to leave room for the position loop"
        )
    lo = robot.f_min if f_min is None else np.full(robot.m, float(f_min))
    hi = robot.f_max if f_max is None else np.full(robot.m, float(f_max))
    if f_max is not None and np.any(hi > robot.f_max):
        j = int(np.argmax(hi - robot.f_max))
        out.append(
            f"{where}.f_max = {f_max:g} N: above the robot's f_max {robot.f_max[j]:g} N of "
            f"{robot.cable_label(j)} (the cable's rating); use <= {float(robot.f_max.min()):g} N"
        )
    if f_min is not None and np.any(lo < robot.f_min):
        j = int(np.argmax(robot.f_min - lo))
        out.append(
            f"{where}.f_min = {f_min:g} N: below the robot's f_min {robot.f_min[j]:g} N of "
            f"{robot.cable_label(j)}; use >= {float(robot.f_min.max()):g} N"
        )
    span = float(np.min(hi - lo))
    if force_margin > _MARGIN_SHARE * span:
        out.append(
            f"{where}.force_margin = {force_margin:g} N: more than {_MARGIN_SHARE:.0%} of the limit span "
            f"{span:g} N (f_max - f_min): the preload is planned in a band of {span - 2 * force_margin:g} N; "
            f"use <= {_MARGIN_SHARE * span:.3g} N"
        )
    return out
