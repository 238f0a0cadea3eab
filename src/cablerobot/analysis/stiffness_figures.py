"""Figures derived from the stiffness matrix: worst direction, translational
stiffness and compliance, natural frequencies.

All eigen-analyses use the symmetric part ``K_s = (K + K^T) / 2`` (``K`` is
symmetric whenever the cables exert no moment about the reference point, see
:mod:`cablerobot.analysis.stiffness`). Coordinates are those of
:func:`~cablerobot.analysis.stiffness.stiffness_matrix`: ``[dr; dtheta]``.
"""

from __future__ import annotations

import numpy as np

from cablerobot.kinematics import full_poses, rotation_matrix
from cablerobot.model.robot import Robot

__all__ = [
    "DEFAULT_TEST_FORCE",
    "compliance_displacement",
    "mass_matrix",
    "natural_frequencies",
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
