"""The wrench the cables must exert (DESIGN.md section 2).

``A^T f = w_c`` with ``w_c = -(w_gravity + w_external)``: the sign convention
lives here and nowhere else. Wrenches are in the world frame about the
platform reference point ``r``, in the robot's reduced coordinates: spatial
``[fx, fy, fz, mx, my, mz]``, planar ``[fx, fy, mz]``, point mass
``[fx, fy, fz]``.
"""

from __future__ import annotations

import numpy as np

from cablerobot.kinematics.poses import full_poses, rotation_matrix
from cablerobot.model.robot import Robot

__all__ = ["gravity_wrench"]


def gravity_wrench(
    robot: Robot,
    poses: np.ndarray,
    payload_mass: float | np.ndarray = 0.0,
    payload_cog: np.ndarray | None = None,
    external_wrench: np.ndarray | None = None,
) -> np.ndarray:
    """Wrench ``w_c`` the cables must exert to hold the platform (and payload) at rest.

    ``w_c = -(w_gravity + w_external)`` with
    ``w_gravity = sum_j [m_j g; (R c_j) x (m_j g)]`` over the platform (mass
    ``robot.platform_mass``, centre of gravity ``robot.platform_cog``) and the
    payload, torques about the platform reference point ``r``.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
        Platform poses (the orientation rotates the centres of gravity).
    payload_mass : float or (...) array_like, kg
        Mass of a loaded object (>= 0).
    payload_cog : (3,) or (..., 3) array_like, m, optional
        Payload centre of gravity in platform coordinates; default the
        platform's centre of gravity.
    external_wrench : (..., robot.n) array_like, optional
        Wrench the environment applies to the platform (world frame, about
        ``r``; N and N m).

    Returns
    -------
    (..., robot.n) ndarray
        ``w_c`` in the robot's reduced wrench coordinates.

    Raises
    ------
    ValueError
        Negative or non-finite ``payload_mass``, wrong shapes.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> gravity_wrench(robot, [0, 0, 1, 0, 0, 0]).round(3).tolist()
    [0.0, 0.0, 136.359, 0.0, 0.0, 0.0]
    >>> gravity_wrench(robot, [0, 0, 1, 0, 0, 0], payload_mass=1.0, payload_cog=[0.1, 0, 0]).round(3).tolist()
    [0.0, 0.0, 146.169, 0.0, -0.981, 0.0]
    """
    poses6 = full_poses(robot, poses)
    mass = np.asarray(payload_mass, dtype=float)
    if not np.all(np.isfinite(mass)) or np.any(mass < 0.0):
        raise ValueError(f"payload_mass must be finite and >= 0 kg, got {payload_mass!r}")
    cog_p = np.asarray(robot.platform_cog if payload_cog is None else payload_cog, dtype=float)
    if cog_p.ndim == 0 or cog_p.shape[-1] != 3 or not np.all(np.isfinite(cog_p)):
        raise ValueError(f"Expected finite `payload_cog` with shape (..., 3), got {cog_p.shape}")
    R = rotation_matrix(poses6[..., 3:])
    g = robot.gravity
    force = (robot.platform_mass + mass)[..., None] * g
    torque = np.cross(np.einsum("...ij,j->...i", R, robot.platform_cog), robot.platform_mass * g)
    torque = torque + np.cross(np.einsum("...ij,...j->...i", R, cog_p), mass[..., None] * g)
    w6 = np.concatenate(np.broadcast_arrays(force, torque), axis=-1)
    w = -w6[..., list(robot.pose_indices)]
    if external_wrench is not None:
        ext = np.asarray(external_wrench, dtype=float)
        if ext.ndim == 0 or ext.shape[-1] != robot.n or not np.all(np.isfinite(ext)):
            raise ValueError(
                f"Expected finite `external_wrench` with shape (..., {robot.n}) for robot {robot.name!r}, "
                f"got {ext.shape}"
            )
        w = w - ext
    return w + 0.0  # no negative zeros
