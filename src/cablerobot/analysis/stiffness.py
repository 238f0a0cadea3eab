"""Stiffness of the cable-suspended platform (DESIGN.md 3.6).

``K = A^T diag(k_i) A + K_g`` maps a small platform displacement
``dx = [dr; dtheta]`` (translation ``dr`` in m and a *small rotation vector*
``dtheta`` in rad, both in world coordinates; not Euler-angle increments) to
the change of the restoring wrench, ``dw = -K dx``.

Cable stiffness
---------------
``k_i = EA_i / l_u,i`` with ``l_u`` the *unstretched* length of the cable from
the drum to the platform anchor. The robot model knows the cable from the
point where it enters the pulley (pulley model: wrapped arc plus free length,
:func:`cablerobot.cable_lengths`); the piece between drum and pulley is not
part of the model and is given as ``extra_lengths`` (default 0, i.e. the
stiffest estimate). The stretched length ``l = l_kin + extra`` under the force
``f`` belongs to the unstretched length ``l_u = l / (1 + f / EA)``, which is
the cable model of the plant (DESIGN.md 3.7, ``f = EA / l_u (l - l_u)``);
with ``f / EA ~ 1e-3`` the difference to ``EA / l`` is about 0.1 %.

Geometric part
--------------
``K_g = sum_i f_i [[P_i, -P_i [b']x], [[b']x P_i, -[b']x P_i [b']x - [u_i]x [b']x]]``
with ``b' = R b_i``. In the standard model ``P_i = (I - u u^T) / l_f``. With a
swivelling pulley the leaving point moves along the pulley (parallel to
``u``, no effect) and the pulley swivels; differentiating
``u = (C - p) / |C - p|`` gives the symmetric

``P_i = (I - u u^T) / l_f - r_p (1 - cos beta) / (rho l_f) e e^T``,

``e = R_A Rz(gamma) e_y`` the normal of the pulley plane and ``rho`` the
distance of the platform anchor from the swivel axis (``r_p -> 0`` gives back
the standard model). ``K`` is symmetric whenever the cables exert no moment
about the platform reference point (e.g. gravity with the centre of gravity at
the reference point); otherwise its antisymmetric part is ``1/2 [tau]x`` in
the rotational block, ``tau`` the cables' moment (rotations do not commute).

Planar (``1R2T``) and point-mass (``3T``) robots get the rows and columns of
their pose entries (``x, y, phi`` resp. ``x, y, z``).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from cablerobot.analysis._checks import check_forces
from cablerobot.kinematics import CableGeometry, cable_geometry, structure_matrix_from_geometry
from cablerobot.kinematics.inverse import KinematicsModel
from cablerobot.model.robot import Robot

__all__ = [
    "StiffnessPart",
    "cable_stiffnesses",
    "stiffness_matrix",
    "stiffness_matrix_from_geometry",
]

StiffnessPart = Literal["total", "elastic", "geometric"]
_PARTS = ("total", "elastic", "geometric")


def _skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[v]x`` ``(..., 3, 3)`` of vectors ``(..., 3)``."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], axis=-2
    )


def _check_extra(robot: Robot, extra_lengths: np.ndarray | float | None) -> np.ndarray:
    if extra_lengths is None:
        return np.zeros(robot.m)
    e = np.broadcast_to(np.asarray(extra_lengths, dtype=float), (robot.m,))
    if not np.all(np.isfinite(e)) or np.any(e < 0.0):
        raise ValueError(f"`extra_lengths` must be finite and >= 0 (m), got {e}")
    return e


def cable_stiffnesses(
    robot: Robot,
    lengths: np.ndarray,
    forces: np.ndarray | None = None,
    extra_lengths: np.ndarray | float | None = None,
) -> np.ndarray:
    """Axial cable stiffnesses ``k_i = EA_i / l_u,i``.

    Parameters
    ----------
    robot : Robot
    lengths : (..., m) array_like, m
        Kinematic cable lengths (e.g. :func:`cablerobot.cable_lengths`).
    forces : (..., m) array_like, N, optional
        Cable forces; with them the unstretched length
        ``l_u = (l + extra) / (1 + f / EA)`` is used, without them
        ``l_u = l + extra``.
    extra_lengths : (m,) array_like or float, m, optional
        Cable between drum and pulley not in the model (default 0).

    Returns
    -------
    (..., m) ndarray, N/m

    Raises
    ------
    ValueError
        Wrong shapes, non-positive or non-finite lengths, non-finite forces or
        forces ``<= -EA`` (no unstretched length exists).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> float(cable_stiffnesses(robot, [2.0] * 8)[0])
    300000.0
    """
    lengths = np.asarray(lengths, dtype=float)
    if lengths.ndim == 0 or lengths.shape[-1] != robot.m:
        raise ValueError(f"Expected `lengths` with shape (..., {robot.m}), got {lengths.shape}")
    total = lengths + _check_extra(robot, extra_lengths)
    if np.any(~np.isfinite(total)) or np.any(total <= 0.0):
        bad = np.argwhere(~(total > 0.0))[0]
        raise ValueError(
            f"cable length must be positive and finite, got {total[tuple(bad)]} m for "
            f"{robot.cable_label(int(bad[-1]))}"
        )
    if forces is not None:
        strain = check_forces(robot, forces) / robot.EA
        if np.any(strain <= -1.0):
            shape = np.broadcast_shapes(strain.shape, total.shape)
            bad = np.argwhere(np.broadcast_to(strain <= -1.0, shape))[0]
            raise ValueError(
                f"`forces` <= -EA at index {tuple(int(i) for i in bad)} ({robot.cable_label(int(bad[-1]))}): "
                "no unstretched length belongs to that force"
            )
        total = total / (1.0 + strain)
    return robot.EA / total


def _geometric_6x6(robot: Robot, geo: CableGeometry, forces: np.ndarray) -> np.ndarray:
    """Full 6x6 geometric stiffness ``(..., 6, 6)`` (broadcast over geometry and force batches)."""
    u = geo.unit_vectors
    lf = geo.free_lengths
    eye = np.eye(3)
    P = (eye - u[..., :, None] * u[..., None, :]) / lf[..., None, None]  # (..., m, 3, 3)
    rp = robot.pulley_radii
    if robot.has_pulleys:
        RA = robot.pulley_rotations
        v = np.einsum("mji,...mj->...mi", RA, geo.platform_points - robot.frame_anchors)
        rho = np.hypot(v[..., 0], v[..., 1])
        g = geo.swivel_angles
        e_loc = np.stack([-np.sin(g), np.cos(g), np.zeros_like(g)], axis=-1)
        e = np.einsum("mij,...mj->...mi", RA, e_loc)
        beta = geo.wrap_angles
        # rho > SWIVEL_TOL is guaranteed by cable_geometry for cables with pulleys
        corr = np.where(rp > 0.0, rp * (1.0 - np.cos(beta)) / (np.where(rp > 0.0, rho, 1.0) * lf), 0.0)
        P = P - corr[..., None, None] * (e[..., :, None] * e[..., None, :])
    B = _skew(geo.rb)
    U = _skew(u)
    PB = P @ B
    fw = forces[..., None, None]
    tl = np.sum(fw * P, axis=-3)
    tr = -np.sum(fw * PB, axis=-3)
    br = -np.sum(fw * (B @ PB + U @ B), axis=-3)
    bl = np.sum(fw * (B @ P), axis=-3)
    top = np.concatenate([tl, tr], axis=-1)
    bottom = np.concatenate([bl, br], axis=-1)
    return np.concatenate([top, bottom], axis=-2)


def stiffness_matrix_from_geometry(
    robot: Robot,
    geo: CableGeometry,
    forces: np.ndarray,
    part: StiffnessPart = "total",
    extra_lengths: np.ndarray | float | None = None,
) -> np.ndarray:
    """Stiffness matrix from a computed :class:`~cablerobot.CableGeometry`.

    Same as :func:`stiffness_matrix`; ``forces`` may carry extra leading batch
    axes that broadcast against the geometry's batch (e.g. one force set per
    eta at the same poses: geometry ``(N,)``, forces ``(E, N, m)``).
    """
    if part not in _PARTS:
        raise ValueError(f"part must be one of {_PARTS}, got {part!r}")
    f = check_forces(robot, forces)
    n = robot.n
    idx = list(robot.pose_indices)
    batch = np.broadcast_shapes(geo.lengths.shape[:-1], f.shape[:-1])
    K = np.zeros((*batch, n, n))
    if part in ("total", "elastic"):
        AT = structure_matrix_from_geometry(robot, geo)
        k = cable_stiffnesses(robot, geo.lengths, f, extra_lengths)
        K = K + np.einsum("...im,...m,...jm->...ij", AT, k, AT)
    if part in ("total", "geometric"):
        Kg = _geometric_6x6(robot, geo, f)
        K = K + Kg[..., idx, :][..., :, idx]
    return K


def stiffness_matrix(
    robot: Robot,
    poses: np.ndarray,
    forces: np.ndarray,
    model: KinematicsModel = "pulley",
    part: StiffnessPart = "total",
    extra_lengths: np.ndarray | float | None = None,
) -> np.ndarray:
    """Platform stiffness ``K = A^T diag(EA / l_u) A + K_g``.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
        Poses in the robot's convention.
    forces : (..., m) array_like, N
        Cable forces at the poses (batch axes broadcast against the poses').
    model : {"pulley", "standard"}
        Kinematic model (geometry, structure matrix and geometric part).
    part : {"total", "elastic", "geometric"}
        The whole matrix or one of its two parts.
    extra_lengths : (m,) array_like or float, m, optional
        Cable between drum and pulley not in the robot model (default 0);
        see the module docstring for the length used.

    Returns
    -------
    (..., n, n) ndarray
        In N/m, N and N m/rad blocks, for displacements ``[dr; dtheta]``
        (world-frame translation and small rotation; planar ``[x, y, phi]``,
        point mass ``[x, y, z]``).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> K = stiffness_matrix(robot, [0, 0, 1, 0, 0, 0], np.full(8, 300.0))
    >>> K.shape, bool(np.all(np.linalg.eigvalsh((K + K.T) / 2) > 0))
    ((6, 6), True)
    """
    geo = cable_geometry(robot, poses, model)
    return stiffness_matrix_from_geometry(robot, geo, forces, part, extra_lengths)
