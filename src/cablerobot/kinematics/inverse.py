"""Inverse kinematics (standard and pulley model) and the structure matrix.

Pulley model (Pott 2012, DESIGN.md 3.1), per cable ``i``:

1. ``p = r + R b_i``, ``v = R_Ai^T (p - a_i)``;
2. swivel angle ``gamma_i = atan2(v_y, v_x)``, ``rho = hypot(v_x, v_y)``,
   ``BM = sqrt((rho - r_p)^2 + v_z^2)``;
3. free length ``l_f = sqrt(BM^2 - r_p^2)``, wrap angle
   ``beta_i = acos(l_f / BM) + acos(v_z / BM)`` (implemented with the signed
   angle, ``(acos(l_f / BM) + atan2(rho - r_p, v_z)) mod 2 pi``, which is the
   same for ``rho >= r_p`` and stays a tangent point for ``rho < r_p``);
4. ``l_i = l_f + r_p beta_i``;
5. leaving point ``C_i = a_i + R_Ai Rz(gamma_i) [r_p (1 - cos beta_i), 0, r_p sin beta_i]``,
   ``u_i = (C_i - p) / l_f``.

With these ``u_i`` the structure matrix ``A^T`` (columns ``[u_i; (R b_i) x u_i]``)
is the exact Jacobian ``dl/dx = -A``. A cable with ``r_p = 0`` follows the
standard model ``l_i = |a_i - p|``.

Every motion pattern is computed in 3-D on the embedded full pose (see
:func:`cablerobot.kinematics.poses.full_poses`); the pattern only picks the rows
of ``A^T`` (``MOTION_PATTERNS``). Planar robots (``"1R2T"``, ``"2T"``) stay in
the x-y plane with pulleys when each swivel axis (``R_Ai`` column z) lies in
that plane: the swivelled pulley plane is then the x-y plane itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from cablerobot.errors import PoseError
from cablerobot.kinematics.poses import full_poses, reduce_poses, rotation_matrix
from cablerobot.model.robot import Robot

__all__ = [
    "ANCHOR_TOL",
    "SWIVEL_TOL",
    "CableGeometry",
    "KinematicsModel",
    "cable_geometry",
    "cable_lengths",
    "structure_matrix",
    "structure_matrix_from_geometry",
]

KinematicsModel = Literal["pulley", "standard"]

#: distance (m) from the swivel axis below which the swivel angle is undefined
SWIVEL_TOL = 1e-9
#: distance (m) between a platform anchor and its frame anchor (or leaving point) below which the cable
#: direction is undefined (tinier distances also lose precision: their squares underflow)
ANCHOR_TOL = 1e-9


@dataclass(frozen=True)
class CableGeometry:
    """Cable geometry at a batch of poses (batch shape ``...``).

    Attributes
    ----------
    lengths : (..., m) ndarray, m
        Cable lengths (pulley model: free length plus wrapped arc).
    free_lengths : (..., m) ndarray, m
        Straight length from the leaving point to the platform anchor.
    unit_vectors : (..., m, 3) ndarray
        ``u_i``, from the platform anchor towards the leaving point (world).
    platform_points : (..., m, 3) ndarray, m
        Platform anchors in world coordinates ``r + R b_i``.
    rb : (..., m, 3) ndarray, m
        ``R b_i`` in world coordinates.
    leaving_points : (..., m, 3) ndarray, m
        ``C_i`` (equals ``a_i`` in the standard model).
    swivel_angles, wrap_angles : (..., m) ndarray, rad
        ``gamma_i`` and ``beta_i`` (standard model: zero).
    rotation : (..., 3, 3) ndarray
        Platform rotation matrix.
    """

    lengths: np.ndarray
    free_lengths: np.ndarray
    unit_vectors: np.ndarray
    platform_points: np.ndarray
    rb: np.ndarray
    leaving_points: np.ndarray
    swivel_angles: np.ndarray
    wrap_angles: np.ndarray
    rotation: np.ndarray


def _check_model(model: str) -> None:
    if model not in ("pulley", "standard"):
        raise ValueError(f"model must be 'pulley' or 'standard', got {model!r}")


def _raise_pose(robot: Robot, poses6: np.ndarray, mask: np.ndarray, why: str) -> None:
    idx = np.argwhere(mask)[0]
    batch, cable = tuple(int(i) for i in idx[:-1]), int(idx[-1])
    pose = reduce_poses(robot, poses6[batch] if batch else poses6)  # as the user gave it
    where = f" at batch index {batch}" if batch else ""
    raise PoseError(
        f"{robot.cable_label(cable)}: {why} at pose {np.array2string(pose, precision=6)}{where}"
    )


def cable_geometry(robot: Robot, poses: np.ndarray, model: KinematicsModel = "pulley") -> CableGeometry:
    """Cable lengths, directions, swivel and wrap angles and leaving points.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
        Poses in the robot's convention (see :mod:`cablerobot.kinematics.poses`).
    model : {"pulley", "standard"}
        ``"standard"`` ignores pulleys (``l_i = |a_i - r - R b_i|``).

    Returns
    -------
    CableGeometry

    Raises
    ------
    PoseError
        If the pulley model is undefined (platform point inside a pulley or on
        its swivel axis) or a platform anchor coincides with its frame anchor.
        The message names the cable and the pose.
    """
    _check_model(model)
    poses6 = full_poses(robot, poses)
    R = rotation_matrix(poses6[..., 3:])
    rb = np.einsum("...jk,mk->...mj", R, robot.platform_anchors)
    p = poses6[..., None, :3] + rb
    d = robot.frame_anchors - p  # (..., m, 3), from platform to frame anchor
    m = robot.m
    batch = poses6.shape[:-1]
    if model == "standard" or not robot.has_pulleys:
        length = np.linalg.norm(d, axis=-1)
        if np.any(length <= ANCHOR_TOL):
            _raise_pose(robot, poses6, length <= ANCHOR_TOL, "platform anchor coincides with frame anchor")
        u = d / length[..., None]
        zeros = np.zeros((*batch, m))
        C = np.broadcast_to(robot.frame_anchors, d.shape).copy()
        return CableGeometry(length, length, u, p, rb, C, zeros, zeros.copy(), R)

    rp = robot.pulley_radii
    RA = robot.pulley_rotations
    v = -np.einsum("mji,...mj->...mi", RA, d)  # R_A^T (p - a)
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    rho = np.hypot(vx, vy)
    has = rp > 0.0
    on_axis = has & (rho < SWIVEL_TOL)
    if np.any(on_axis):
        _raise_pose(robot, poses6, on_axis, "platform anchor lies on the pulley's swivel axis")
    BM = np.sqrt((rho - rp) ** 2 + vz**2)
    inside = has & (BM <= rp)
    if np.any(inside):
        _raise_pose(robot, poses6, inside, "platform anchor lies inside the pulley")
    if np.any(BM <= ANCHOR_TOL):
        _raise_pose(robot, poses6, BM <= ANCHOR_TOL, "platform anchor coincides with frame anchor")
    gam = np.where(has, np.arctan2(vy, vx), 0.0)
    lf = np.sqrt(BM**2 - rp**2)
    # Pott's acos(v_z / BM) is the angle from the inlet direction +z to the line pulley centre ->
    # platform point, unsigned. For rho < r_p (the point between the swivel axis and the pulley
    # centre) the unsigned angle folds back and gives a leaving point that is no tangent point
    # (|C - p| != l_f, u not a unit vector). The signed angle atan2(rho - r_p, v_z), with the sum
    # taken mod 2 pi, equals Pott's formula for rho >= r_p and is the tangent point everywhere off
    # the swivel axis (continuous and smooth there).
    beta = np.mod(np.arccos(np.clip(lf / BM, -1.0, 1.0)) + np.arctan2(rho - rp, vz), 2.0 * np.pi)
    beta = np.where(has, beta, 0.0)
    length = lf + rp * beta
    cg, sg = np.cos(gam), np.sin(gam)
    loc_r = rp * (1.0 - np.cos(beta))  # radial offset in the swivelled frame
    loc = np.stack([cg * loc_r, sg * loc_r, rp * np.sin(beta)], axis=-1)  # Rz(gamma) [loc_r, 0, .]
    C = robot.frame_anchors + np.einsum("mij,...mj->...mi", RA, loc)
    u = (C - p) / lf[..., None]
    return CableGeometry(length, lf, u, p, rb, C, gam, beta, R)


def cable_lengths(robot: Robot, poses: np.ndarray, model: KinematicsModel = "pulley") -> np.ndarray:
    """Inverse kinematics: cable lengths at poses.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
    model : {"pulley", "standard"}

    Returns
    -------
    (..., m) ndarray, m

    Examples
    --------
    >>> from cablerobot import load_robot, cable_lengths
    >>> robot = load_robot("copacabana")
    >>> cable_lengths(robot, [0, 0, 1, 0, 0, 0]).shape
    (8,)
    """
    return cable_geometry(robot, poses, model).lengths


def structure_matrix_from_geometry(robot: Robot, geo: CableGeometry) -> np.ndarray:
    """Structure matrix ``A^T`` ``(..., n, m)`` from a computed :class:`CableGeometry`.

    Parameters
    ----------
    robot : Robot
        The robot the geometry belongs to (its motion pattern picks the rows).
    geo : CableGeometry
        From :func:`cable_geometry`, batch shape ``...``.

    Returns
    -------
    (..., n, m) ndarray
        As :func:`structure_matrix`.
    """
    u = geo.unit_vectors
    if robot.motion_pattern in ("3T", "2T"):
        # point mass: the force rows only ([u_x, u_y, u_z] or, in the x-y plane, [u_x, u_y])
        return np.swapaxes(u[..., : robot.n], -1, -2).copy()
    if robot.motion_pattern == "1R2T":
        tz = geo.rb[..., 0] * u[..., 1] - geo.rb[..., 1] * u[..., 0]
        return np.stack([u[..., 0], u[..., 1], tz], axis=-2)
    return np.concatenate([np.swapaxes(u, -1, -2), np.swapaxes(np.cross(geo.rb, u), -1, -2)], axis=-2)


def structure_matrix(robot: Robot, poses: np.ndarray, model: KinematicsModel = "pulley") -> np.ndarray:
    """Structure matrix ``A^T`` at poses.

    Column ``i`` is ``[u_i; (R b_i) x u_i]`` (spatial, ``"3R3T"``),
    ``[u_x, u_y, (R b_i x u_i)_z]`` (planar, ``"1R2T"``), ``u_i`` (point mass,
    ``"3T"``) or ``[u_x, u_y]`` (point mass in the x-y plane, ``"2T"``), so that
    ``A^T f`` is the wrench the cable forces ``f`` exert on the platform and
    ``dl/dx = -A``.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
    model : {"pulley", "standard"}

    Returns
    -------
    (..., n, m) ndarray
        ``n`` = 6, 3, 3 or 2 for ``"3R3T"``, ``"1R2T"``, ``"3T"``, ``"2T"``.

    Examples
    --------
    >>> from cablerobot import load_robot, structure_matrix
    >>> structure_matrix(load_robot("copacabana"), [0, 0, 1, 0, 0, 0]).shape
    (6, 8)
    """
    return structure_matrix_from_geometry(robot, cable_geometry(robot, poses, model))
