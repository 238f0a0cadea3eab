"""Cable length <-> motor angle.

Convention: the motor angle ``phi`` grows when cable is paid out,
``l = l_0 + R_D * phi / i_G`` (drum radius ``R_D``, gear ratio ``i_G``,
``l_0`` the robot's ``length_offsets``).
"""

from __future__ import annotations

import numpy as np

from cablerobot.model.robot import Robot

__all__ = ["lengths_from_motor_angles", "motor_angles_from_lengths"]


def _per_cable(robot: Robot, values: np.ndarray, name: str) -> np.ndarray:
    """``values`` as a float array of shape ``(..., m)`` with finite entries (no silent broadcasting)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != robot.m:
        raise ValueError(f"Expected `{name}` with shape (..., {robot.m}) (one per cable), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"`{name}` has a non-finite value at index {bad} ({robot.cable_label(bad[-1])})")
    return arr


def motor_angles_from_lengths(robot: Robot, lengths: np.ndarray) -> np.ndarray:
    """Motor angles ``phi = (l - l_0) i_G / R_D``.

    Parameters
    ----------
    robot : Robot
    lengths : (..., m) array_like, m

    Returns
    -------
    (..., m) ndarray, rad

    Raises
    ------
    ValueError
        If ``lengths`` does not have one entry per cable or is not finite.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> r = load_robot("copacabana")
    >>> import numpy as np
    >>> l = np.full(r.m, 3.0)
    >>> np.allclose(lengths_from_motor_angles(r, motor_angles_from_lengths(r, l)), l)
    True
    """
    lengths = _per_cable(robot, lengths, "lengths")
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

    Raises
    ------
    ValueError
        If ``phi`` does not have one entry per cable or is not finite.
    """
    phi = _per_cable(robot, phi, "phi")
    return robot.length_offsets + robot.drum_radii * phi / robot.gear_ratios
