"""Figures derived from the stiffness matrix: worst direction, translational
stiffness and compliance, natural frequencies, and the slack reserve (how large
a disturbance the preload absorbs before a cable reaches ``f_min`` or goes slack).

All eigen-analyses use the symmetric part ``K_s = (K + K^T) / 2`` (``K`` is
symmetric whenever the cables exert no moment about the reference point, see
:mod:`cablerobot.analysis.stiffness`). Coordinates are those of
:func:`~cablerobot.analysis.stiffness.stiffness_matrix`: ``[dr; dtheta]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablerobot.kinematics import (
    CableGeometry,
    full_poses,
    rotation_matrix,
    structure_matrix_from_geometry,
)
from cablerobot.model.robot import Robot

__all__ = [
    "DEFAULT_TEST_FORCE",
    "SlackReserve",
    "compliance_displacement",
    "disturbance_force_map",
    "mass_matrix",
    "natural_frequencies",
    "slack_reserve",
    "smallest_stiffness",
    "translational_stiffness",
]

#: test force (N) of the compliance figure: displacement under 10 N in the worst direction
DEFAULT_TEST_FORCE = 10.0


def _check_K(robot: Robot, K: np.ndarray) -> np.ndarray:
    K = np.asarray(K, dtype=float)
    n = robot.n
    if K.ndim < 2 or K.shape[-2:] != (n, n):
        raise ValueError(f"Expected a stiffness matrix with shape (..., {n}, {n}), got {K.shape}")
    if not np.all(np.isfinite(K)):
        raise ValueError("stiffness matrix has non-finite entries")
    return 0.5 * (K + np.swapaxes(K, -1, -2))


def _translation_rotation(robot: Robot) -> tuple[list[int], list[int]]:
    if robot.motion_pattern == "3R3T":
        return [0, 1, 2], [3, 4, 5]
    if robot.motion_pattern == "1R2T":
        return [0, 1], [2]
    if robot.motion_pattern == "2T":
        return [0, 1], []
    return [0, 1, 2], []


def _first_bad(mask: np.ndarray) -> str:
    idx = tuple(int(i) for i in np.argwhere(mask)[0])
    return f" at batch index {idx}" if idx else ""


def smallest_stiffness(robot: Robot, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest eigenvalue of ``K_s`` and its eigenvector (the worst direction).

    The entries mix N/m and N m/rad; for a figure in one unit use
    :func:`translational_stiffness`.

    Parameters
    ----------
    robot : Robot
    K : (..., n, n) array_like

    Returns
    -------
    eigenvalue : (...,) ndarray
    direction : (..., n) ndarray
        Unit eigenvector, sign fixed so that its largest entry is positive.
    """
    Ks = _check_K(robot, K)
    w, V = np.linalg.eigh(Ks)
    d = V[..., :, 0]
    sign = np.sign(np.take_along_axis(d, np.argmax(np.abs(d), axis=-1)[..., None], axis=-1))
    return w[..., 0], d * sign


def translational_stiffness(robot: Robot, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translational stiffness in the worst direction, rotations free to respond.

    ``S = K_tt - K_tr K_rr^-1 K_rt`` (of ``K_s``) is the inverse of the
    translational block of the compliance; its smallest eigenvalue is the
    stiffness against a pure force in the worst direction (negative: the
    platform is unstable in that direction).

    Parameters
    ----------
    robot : Robot
    K : (..., n, n) array_like

    Returns
    -------
    stiffness : (...,) ndarray, N/m
    direction : (..., t) ndarray
        Worst translational direction (unit; t = 3 spatial/point mass, 2 planar).

    Raises
    ------
    ValueError
        If the rotational block is singular.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> robot = load_robot("pointmass4")
    >>> k, d = translational_stiffness(robot, np.diag([3.0, 1.0, 2.0]))
    >>> float(k), np.abs(d).tolist()
    (1.0, [0.0, 1.0, 0.0])
    """
    Ks = _check_K(robot, K)
    t, r = _translation_rotation(robot)
    S = Ks[..., t, :][..., :, t]
    if r:
        Krr = Ks[..., r, :][..., :, r]
        Krt = Ks[..., r, :][..., :, t]
        det = np.linalg.det(Krr)
        scale = np.max(np.abs(Krr), axis=(-1, -2)) ** len(r)
        singular = ~(np.abs(det) > 1e-12 * scale)
        if np.any(singular):
            raise ValueError(f"rotational stiffness block is singular{_first_bad(singular)}")
        S = S - np.swapaxes(Krt, -1, -2) @ np.linalg.solve(Krr, Krt)
    w, V = np.linalg.eigh(0.5 * (S + np.swapaxes(S, -1, -2)))
    d = V[..., :, 0]
    sign = np.sign(np.take_along_axis(d, np.argmax(np.abs(d), axis=-1)[..., None], axis=-1))
    return w[..., 0], d * sign


def compliance_displacement(
    robot: Robot, K: np.ndarray, test_force: float = DEFAULT_TEST_FORCE
) -> np.ndarray:
    """Displacement under ``test_force`` applied in the worst translational direction.

    Parameters
    ----------
    robot : Robot
    K : (..., n, n) array_like
    test_force : float, N
        Magnitude of the test force (default 10 N).

    Returns
    -------
    (...,) ndarray, m
        ``test_force / k_t`` with ``k_t`` from :func:`translational_stiffness`.

    Raises
    ------
    ValueError
        If ``test_force`` is not positive or the platform is not stable
        (``k_t <= 0``) at some pose.
    """
    if not (np.isfinite(test_force) and test_force > 0.0):
        raise ValueError(f"test_force must be a positive number of newtons, got {test_force}")
    k, _ = translational_stiffness(robot, K)
    if np.any(k <= 0.0):
        raise ValueError(
            f"translational stiffness is not positive ({float(np.min(k)):.6g} N/m){_first_bad(k <= 0.0)}: "
            "the platform is not stable there, no finite compliance"
        )
    return test_force / k


def mass_matrix(
    robot: Robot,
    poses: np.ndarray,
    payload_mass: float = 0.0,
    payload_cog: np.ndarray | None = None,
) -> np.ndarray:
    """Mass matrix of the platform (plus an optional point-mass payload).

    For ``[dr; dtheta]`` at the reference point, with ``c = R c_p`` the centre
    of gravity in world axes: ``M = [[m I, -m [c]x], [m [c]x, R I_c R^T - m [c]x [c]x]]``.

    Parameters
    ----------
    robot : Robot
    poses : (..., pose_size) array_like
    payload_mass : float, kg
        Point mass rigidly attached at ``payload_cog`` (default none).
    payload_cog : (3,) array_like, m, optional
        Payload position in platform coordinates (default the origin).

    Returns
    -------
    (..., n, n) ndarray, kg and kg m^2 blocks
    """
    poses6 = full_poses(robot, poses)
    R = rotation_matrix(poses6[..., 3:])
    if not (np.isfinite(payload_mass) and payload_mass >= 0.0):
        raise ValueError(f"payload_mass must be >= 0 kg, got {payload_mass}")
    pc = np.zeros(3) if payload_cog is None else np.asarray(payload_cog, dtype=float)
    if pc.shape != (3,) or not np.all(np.isfinite(pc)):
        raise ValueError(f"payload_cog must be 3 finite numbers (m), got {pc}")
    mp = robot.platform_mass
    mass = mp + payload_mass
    if mass <= 0.0:
        raise ValueError(f"total mass must be positive, got {mass} kg")
    cog_local = (mp * robot.platform_cog + payload_mass * pc) / mass
    # inertia about the combined centre of gravity (parallel-axis theorem), platform axes
    def shift(d: np.ndarray, mm: float) -> np.ndarray:
        return mm * (np.dot(d, d) * np.eye(3) - np.outer(d, d))

    Ic = robot.platform_inertia + shift(robot.platform_cog - cog_local, mp)
    Ic = Ic + shift(pc - cog_local, payload_mass)
    c = np.einsum("...ij,j->...i", R, cog_local)
    C = np.zeros((*c.shape[:-1], 3, 3))
    C[..., 0, 1], C[..., 0, 2], C[..., 1, 2] = -c[..., 2], c[..., 1], -c[..., 0]
    C[..., 1, 0], C[..., 2, 0], C[..., 2, 1] = c[..., 2], -c[..., 1], c[..., 0]
    Iw = R @ Ic @ np.swapaxes(R, -1, -2)
    top = np.concatenate([np.broadcast_to(mass * np.eye(3), C.shape), -mass * C], axis=-1)
    bottom = np.concatenate([mass * C, Iw - mass * C @ C], axis=-1)
    M = np.concatenate([top, bottom], axis=-2)
    idx = list(robot.pose_indices)
    return M[..., idx, :][..., :, idx]


def natural_frequencies(robot: Robot, K: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Undamped natural frequencies of the platform on its cables.

    Solves ``K_s v = omega^2 M v`` (Cholesky of ``M``).

    Parameters
    ----------
    robot : Robot
    K : (..., n, n) array_like
        Stiffness matrix.
    M : (..., n, n) array_like
        Mass matrix (:func:`mass_matrix`), same batch.

    Returns
    -------
    (..., n) ndarray, Hz
        Ascending.

    Raises
    ------
    ValueError
        If ``K_s`` is not positive definite somewhere (no oscillation there).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> robot = load_robot("pointmass4")  # 1 kg
    >>> f = natural_frequencies(robot, np.eye(3) * (2 * np.pi) ** 2, np.eye(3))
    >>> np.round(f, 12).tolist()
    [1.0, 1.0, 1.0]
    """
    Ks = _check_K(robot, K)
    M = np.asarray(M, dtype=float)
    if M.shape[-2:] != Ks.shape[-2:]:
        raise ValueError(f"mass matrix shape {M.shape} does not match stiffness shape {Ks.shape}")
    L = np.linalg.cholesky(M)
    Linv = np.linalg.inv(L)
    w = np.linalg.eigvalsh(Linv @ Ks @ np.swapaxes(Linv, -1, -2))
    if np.any(w[..., 0] <= 0.0):
        bad = w[..., 0] <= 0.0
        raise ValueError(
            f"stiffness matrix is not positive definite (smallest generalised eigenvalue "
            f"{float(np.min(w[..., 0])):.6g}){_first_bad(bad)}: no natural frequency"
        )
    return np.sqrt(w) / (2.0 * np.pi)


# --------------------------------------------------------------------------- slack reserve


def disturbance_force_map(
    robot: Robot,
    geo: CableGeometry,
    forces: np.ndarray,
    extra_lengths: np.ndarray | float | None = None,
) -> np.ndarray:
    """Linear map from a disturbance wrench to the change of the cable forces.

    With the winches holding their angles (no force loop), a small wrench
    ``dw`` applied to the platform displaces it by ``dx = K^-1 dw`` (``K`` the
    full stiffness, elastic plus geometric) and changes the cable forces by
    ``df = -diag(k) A dx = G dw``, ``G = -diag(k) A K^-1``, ``k = EA / l_u``
    (:func:`~cablerobot.analysis.stiffness.cable_stiffnesses`).

    Parameters
    ----------
    robot : Robot
    geo : CableGeometry
        Geometry at the poses, batch ``(...)``.
    forces : (..., m) array_like, N
        Cable forces at the poses.
    extra_lengths : (m,) array_like or float, m, optional
        Cable between drum and pulley not in the model (default 0).

    Returns
    -------
    (..., m, n) ndarray, N per N (force columns) and N per N m (torque columns)

    Raises
    ------
    ValueError
        If ``K`` is singular at some pose.
    """
    from cablerobot.analysis.stiffness import cable_stiffnesses, stiffness_matrix_from_geometry

    K = stiffness_matrix_from_geometry(robot, geo, forces, extra_lengths=extra_lengths)
    AT = np.broadcast_to(structure_matrix_from_geometry(robot, geo), (*K.shape[:-2], robot.n, robot.m))
    k = cable_stiffnesses(robot, geo.lengths, forces, extra_lengths)
    cond = np.linalg.cond(K)
    bad = ~(cond < 1e12)
    if np.any(bad):
        raise ValueError(f"stiffness matrix is singular{_first_bad(bad)}: no linear response to a "
                         "disturbance")
    # G = -diag(k) A K^-1  <=>  G^T = -K^-T A^T diag(k)
    GT = -np.linalg.solve(np.swapaxes(K, -1, -2), AT * k[..., None, :])
    return np.swapaxes(GT, -1, -2)


@dataclass(frozen=True)
class SlackReserve:
    """How large a disturbance the cable forces absorb (linear elastic response, winches held).

    All arrays have the batch shape ``(...)`` of the poses. A reserve is
    ``inf`` when no cable force decreases under that disturbance, and 0 when
    a cable is already at (or below, or within ``GAP_TOL`` = 1e-9 N of) the floor.

    Attributes
    ----------
    force_to_f_min : (...) ndarray, N
        Smallest disturbance force (torque 0), in its worst direction, that
        drives some cable to ``f_min``.
    force_to_slack : (...) ndarray, N
        The same to zero force (slack).
    payload_to_f_min : (...) ndarray, kg
        Mass of a payload hung at ``payload_cog`` (its weight acts along
        gravity) that drives some cable to ``f_min``.
    payload_to_slack : (...) ndarray, kg
        The same to zero force.
    force_to_f_max : (...) ndarray, N
        Smallest disturbance force that drives some cable to ``f_max`` (what
        preload costs in headroom).
    payload_to_f_max : (...) ndarray, kg
        Payload that drives some cable to ``f_max``; the usable payload is
        ``min(payload_to_f_min, payload_to_f_max)``.
    force_cable, payload_cable : (...) ndarray of int
        The cable that reaches ``f_min`` first (0-based; -1 where the reserve is inf).
    worst_force_direction : (..., t) ndarray
        Unit direction of the disturbance force of ``force_to_f_min``
        (t = 3 spatial/point mass, 2 planar).
    """

    force_to_f_min: np.ndarray
    force_to_slack: np.ndarray
    payload_to_f_min: np.ndarray
    payload_to_slack: np.ndarray
    force_to_f_max: np.ndarray
    payload_to_f_max: np.ndarray
    force_cable: np.ndarray
    payload_cable: np.ndarray
    worst_force_direction: np.ndarray


#: force gaps (N) below this are taken as 0 (rounding noise of forces on a limit)
GAP_TOL = 1e-9


def _min_ratio(gap: np.ndarray, rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """min_i gap_i / rate_i over the cables with rate_i > 0 (inf and -1 where none)."""
    pos = rate > 0.0
    gap = np.where(gap < GAP_TOL, 0.0, gap)
    ratio = np.where(pos, gap / np.where(pos, rate, 1.0), np.inf)
    i = np.argmin(ratio, axis=-1)
    best = np.take_along_axis(ratio, i[..., None], axis=-1)[..., 0]
    return best, np.where(np.isfinite(best), i, -1)


def slack_reserve(
    robot: Robot,
    geo: CableGeometry,
    forces: np.ndarray,
    payload_cog: np.ndarray | None = None,
    f_min: np.ndarray | float | None = None,
    f_max: np.ndarray | float | None = None,
    extra_lengths: np.ndarray | float | None = None,
) -> SlackReserve:
    """Slack reserve: the disturbance the preload absorbs before a cable reaches ``f_min`` / goes slack.

    With ``G`` from :func:`disturbance_force_map`, a disturbance force of
    magnitude ``s`` in the unit direction ``d`` changes cable ``i`` by
    ``s (G_t d)_i`` (``G_t`` the force columns of ``G``); the worst direction
    for cable ``i`` is ``-G_t,i / |G_t,i|``, so

    ``force_to_f_min = min_i (f_i - f_min,i) / |G_t,i|``

    (row norm). A payload of mass ``mp`` adds the wrench ``mp w1`` with
    ``w1 = [g; (R c) x g]`` (``c = payload_cog``), so
    ``payload_to_f_min = min_{i: (G w1)_i < 0} (f_i - f_min,i) / -(G w1)_i``
    (``f_max`` likewise with the cables whose force grows).
    Linear response: the platform's stiffness at the current forces, the
    winches holding their angles (the force loop does not act), cables not
    going slack on the way.

    Parameters
    ----------
    robot : Robot
    geo : CableGeometry
        Geometry at the poses, batch ``(...)``.
    forces : (..., m) array_like, N
    payload_cog : (3,) array_like, m, optional
        Where the payload hangs, platform coordinates (default the platform's
        centre of gravity, as :func:`cablerobot.gravity_wrench`).
    f_min, f_max : float or (m,) array_like, N, optional
        Limits (default the robot's).
    extra_lengths : (m,) array_like or float, m, optional
        Cable between drum and pulley not in the model (default 0).

    Returns
    -------
    SlackReserve

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import cable_geometry, load_robot
    >>> robot = load_robot("copacabana")
    >>> geo = cable_geometry(robot, [0, 0, 1, 0, 0, 0])
    >>> r_low = slack_reserve(robot, geo, np.full(8, 100.0))
    >>> r_high = slack_reserve(robot, geo, np.full(8, 300.0))
    >>> bool(r_high.force_to_f_min > 4 * r_low.force_to_f_min)
    True
    """
    f = np.asarray(forces, dtype=float)
    lo = robot.f_min if f_min is None else np.broadcast_to(np.asarray(f_min, dtype=float), (robot.m,))
    hi = robot.f_max if f_max is None else np.broadcast_to(np.asarray(f_max, dtype=float), (robot.m,))
    G = disturbance_force_map(robot, geo, f, extra_lengths)
    t, _ = _translation_rotation(robot)
    Gt = G[..., :, t]
    row = np.linalg.norm(Gt, axis=-1)
    to_min, ci = _min_ratio(f - lo, row)
    to_zero, _ = _min_ratio(f, row)
    to_max, _ = _min_ratio(hi - f, row)
    # worst direction for the critical cable: -G_t,i / |G_t,i|
    gi = np.take_along_axis(Gt, np.maximum(ci, 0)[..., None, None], axis=-2)[..., 0, :]
    norm = np.linalg.norm(gi, axis=-1, keepdims=True)
    direction = -gi / np.where(norm > 0.0, norm, 1.0)
    # payload: wrench per kg of payload at payload_cog
    pc = robot.platform_cog if payload_cog is None else np.asarray(payload_cog, dtype=float)
    if pc.shape != (3,) or not np.all(np.isfinite(pc)):
        raise ValueError(f"payload_cog must be 3 finite numbers (m), got {pc}")
    R = geo.rotation
    c = np.einsum("...ij,j->...i", R, pc)
    g = np.broadcast_to(robot.gravity, c.shape)
    w1 = np.concatenate([g, np.cross(c, g)], axis=-1)[..., list(robot.pose_indices)]
    dfp = np.einsum("...in,...n->...i", G, np.broadcast_to(w1, (*G.shape[:-2], robot.n)))
    p_min, pi = _min_ratio(f - lo, -dfp)
    p_zero, _ = _min_ratio(f, -dfp)
    p_max, _ = _min_ratio(hi - f, dfp)
    return SlackReserve(to_min, to_zero, p_min, p_zero, to_max, p_max, ci, pi, direction)
