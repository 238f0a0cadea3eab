"""Cable length <-> motor angle.

Convention: the motor angle ``phi`` grows when cable is paid out,
``l = l_0 + R_D * phi / i_G`` (drum radius ``R_D``, gear ratio ``i_G``,
``l_0`` the robot's ``length_offsets``).
"""

from __future__ import annotations

import numpy as np

from cablerobot.model.robot import Robot

__all__ = ["lengths_from_motor_angles", "motor_angles_from_lengths"]


def motor_angles_from_lengths(robot: Robot, lengths: np.ndarray) -> np.ndarray:
    """Motor angles ``phi = (l - l_0) i_G / R_D``.

    Parameters
    ----------
    robot : Robot
    lengths : (..., m) array_like, m

    Returns
    -------
    (..., m) ndarray, rad

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> r = load_robot("copacabana")
    >>> import numpy as np
    >>> l = np.full(r.m, 3.0)
    >>> np.allclose(lengths_from_motor_angles(r, motor_angles_from_lengths(r, l)), l)
    True
    """
    lengths = np.asarray(lengths, dtype=float)
    return (lengths - robot.length_offsets) * robot.gear_ratios / robot.drum_radii


def lengths_from_motor_angles(robot: Robot, phi: np.ndarray) -> np.ndarray:
    """Cable lengths ``l = l_0 + R_D phi / i_G``.

    Parameters
    ----------
    robot : Robot
    phi : (..., m) array_like, rad

    Returns
    -------
    (..., m) ndarray, m
    """
    phi = np.asarray(phi, dtype=float)
    return robot.length_offsets + robot.drum_radii * phi / robot.gear_ratios
