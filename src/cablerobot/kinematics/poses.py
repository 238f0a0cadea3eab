"""Pose and rotation helpers for the project's convention.

A spatial pose is ``[x, y, z, alpha, beta, gamma]`` with the orientation
``R = Rz(gamma) @ Ry(beta) @ Rx(alpha)`` (roll-pitch-yaw about the fixed world
axes; scipy: ``Rotation.from_euler("xyz", [alpha, beta, gamma])``). Planar
poses are ``[x, y, phi]`` (rotation about world z, ``"1R2T"``), point-mass poses
``[x, y, z]`` (``"3T"``) and planar point-mass poses ``[x, y]`` (``"2T"``).
Angles are in radians.
"""

from __future__ import annotations

import numpy as np

from cablerobot.errors import PoseError
from cablerobot.model.robot import Robot
from cablerobot.model.schema import MAX_MAGNITUDE

__all__ = [
    "POSE_TEXT",
    "check_poses",
    "euler_rate_matrix",
    "full_poses",
    "reduce_poses",
    "rotation_matrix",
]


def rotation_matrix(angles: np.ndarray) -> np.ndarray:
    """Rotation matrices ``Rz(gamma) Ry(beta) Rx(alpha)`` from angles.

    Parameters
    ----------
    angles : (..., 3) array_like, rad
        ``[alpha, beta, gamma]``.

    Returns
    -------
    (..., 3, 3) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.spatial.transform import Rotation
    >>> a = np.array([0.1, -0.2, 0.3])
    >>> np.allclose(rotation_matrix(a), Rotation.from_euler("xyz", a).as_matrix())
    True
    """
    angles = np.asarray(angles, dtype=float)
    ca, cb, cc = np.cos(angles[..., 0]), np.cos(angles[..., 1]), np.cos(angles[..., 2])
    sa, sb, sc = np.sin(angles[..., 0]), np.sin(angles[..., 1]), np.sin(angles[..., 2])
    R = np.empty((*angles.shape[:-1], 3, 3))
    R[..., 0, 0] = cc * cb
    R[..., 0, 1] = cc * sb * sa - sc * ca
    R[..., 0, 2] = cc * sb * ca + sc * sa
    R[..., 1, 0] = sc * cb
    R[..., 1, 1] = sc * sb * sa + cc * ca
    R[..., 1, 2] = sc * sb * ca - cc * sa
    R[..., 2, 0] = -sb
    R[..., 2, 1] = cb * sa
    R[..., 2, 2] = cb * ca
    return R


def euler_rate_matrix(angles: np.ndarray) -> np.ndarray:
    """Matrix ``E`` with ``omega_world = E @ d[alpha, beta, gamma]/dt``.

    Parameters
    ----------
    angles : (..., 3) array_like, rad

    Returns
    -------
    (..., 3, 3) ndarray
        Columns: ``Rz Ry e_x``, ``Rz e_y``, ``e_z``.
    """
    angles = np.asarray(angles, dtype=float)
    b, c = angles[..., 1], angles[..., 2]
    E = np.zeros((*angles.shape[:-1], 3, 3))
    E[..., 0, 0] = np.cos(c) * np.cos(b)
    E[..., 1, 0] = np.sin(c) * np.cos(b)
    E[..., 2, 0] = -np.sin(b)
    E[..., 0, 1] = -np.sin(c)
    E[..., 1, 1] = np.cos(c)
    E[..., 2, 2] = 1.0
    return E


#: the pose entries per motion pattern, for messages
POSE_TEXT = {
    "3R3T": "[x, y, z, alpha, beta, gamma]", "1R2T": "[x, y, phi]", "3T": "[x, y, z]", "2T": "[x, y]"
}


def check_poses(robot: Robot, poses: np.ndarray, name: str = "poses") -> np.ndarray:
    """Validate poses for ``robot`` and return them as a float array.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
        Poses in the robot's convention (m, rad).
    name : str
        Name of the argument in messages.

    Returns
    -------
    (..., robot.pose_size) ndarray

    Raises
    ------
    PoseError
        If the trailing axis does not match the robot's pose size or a value is
        not finite or larger in magnitude than
        :data:`cablerobot.model.schema.MAX_MAGNITUDE` (squares would overflow).
    """
    arr = np.asarray(poses, dtype=float)
    k = robot.pose_size
    if arr.ndim == 0 or arr.shape[-1] != k:
        raise PoseError(
            f"Expected `{name}` with shape (..., {k}) for robot {robot.name!r} ({robot.motion_pattern}, "
            f"pose {POSE_TEXT.get(robot.motion_pattern, '')}), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise PoseError(f"`{name}` has non-finite values{_where(arr, ~np.all(np.isfinite(arr), axis=-1))}")
    if np.any(np.abs(arr) > MAX_MAGNITUDE):
        raise PoseError(
            f"`{name}` has values beyond +-{MAX_MAGNITUDE:g} (m or rad)"
            f"{_where(arr, ~np.all(np.abs(arr) <= MAX_MAGNITUDE, axis=-1))}"
        )
    return arr


def _where(arr: np.ndarray, bad: np.ndarray) -> str:
    """`` at pose [...]`` of the first bad pose, with `` at batch index (i, ...)`` in a batch.

    ``bad`` is the mask over the batch axes (0-d for a single pose).
    """
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    return f" at pose {arr[idx]}" + (f" at batch index {idx}" if idx else "")


def full_poses(robot: Robot, poses: np.ndarray) -> np.ndarray:
    """Embed the robot's poses into full spatial poses ``(..., 6)``.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like

    Returns
    -------
    (..., 6) ndarray
        ``[x, y, z, alpha, beta, gamma]`` (missing entries zero: a planar pose
        ``[x, y, phi]`` gives ``[x, y, 0, 0, 0, phi]``, a ``"2T"`` pose ``[x, y]``
        gives ``[x, y, 0, 0, 0, 0]``).

    Raises
    ------
    PoseError
        As :func:`check_poses` (wrong trailing size, non-finite or huge values).

    Examples
    --------
    >>> from cablerobot import Robot, load_robot
    >>> full_poses(load_robot("planar4"), [0.1, 0.2, 0.3]).tolist()
    [0.1, 0.2, 0.0, 0.0, 0.0, 0.3]
    """
    arr = check_poses(robot, poses)
    if robot.motion_pattern == "3R3T":
        return arr
    out = np.zeros((*arr.shape[:-1], 6))
    out[..., list(robot.pose_indices)] = arr
    return out


def reduce_poses(robot: Robot, poses6: np.ndarray) -> np.ndarray:
    """Inverse of :func:`full_poses`: pick the robot's pose entries from ``(..., 6)`` poses.

    Parameters
    ----------
    robot : Robot
    poses6 : (..., 6) array_like
        Full poses ``[x, y, z, alpha, beta, gamma]`` (m, rad).

    Returns
    -------
    (..., robot.pose_size) ndarray
    """
    poses6 = np.asarray(poses6, dtype=float)
    return poses6[..., list(robot.pose_indices)]
