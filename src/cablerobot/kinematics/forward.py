"""Forward kinematics: the pose whose cable lengths match given lengths.

Levenberg-Marquardt (``scipy.optimize.least_squares(method="lm")``) on the
length residuals with the analytic Jacobian ``-A`` (mapped to Euler-angle
rates for spatial robots). Start from a given pose (warm start, e.g. the last
pose in a control loop) or from the centre of the box
``max_i(a_i - l_i - |b_i|) <= r <= min_i(a_i + l_i + |b_i|)`` with zero rotation
(moved along gravity when the structure matrix is singular there, as for
suspended robots). Works for every motion pattern: the unknowns are the pose
entries (``[x, y]`` for ``"2T"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from cablerobot.errors import PoseError
from cablerobot.kinematics.drives import lengths_from_motor_angles
from cablerobot.kinematics.inverse import (
    KinematicsModel,
    cable_geometry,
    structure_matrix_from_geometry,
)
from cablerobot.kinematics.poses import check_poses, euler_rate_matrix
from cablerobot.model.robot import Robot
from cablerobot.model.schema import MAX_MAGNITUDE

__all__ = [
    "START_RANK_TOL",
    "ForwardKinematicsResult",
    "box_guess",
    "forward_kinematics",
    "forward_kinematics_from_motor_angles",
]


@dataclass(frozen=True)
class ForwardKinematicsResult:
    """Result of :func:`forward_kinematics` (batch shape ``...``).

    Attributes
    ----------
    pose : (..., pose_size) ndarray
        Estimated pose.
    success : bool or (...,) ndarray of bool
        Converged and the largest length residual is at most ``residual_tol``.
    residual : float or (...,) ndarray, m
        Largest absolute length residual at the solution.
    iterations : int or (...,) ndarray
        Jacobian evaluations used by the solver.
    message : str or (...,) ndarray of str
        Solver message.
    """

    pose: np.ndarray
    success: bool | np.ndarray
    residual: float | np.ndarray
    iterations: int | np.ndarray
    message: str | np.ndarray


#: relative smallest singular value of ``A^T`` below which the box centre is no start for FK
START_RANK_TOL = 1e-6


def box_guess(robot: Robot, lengths: np.ndarray, model: KinematicsModel = "pulley") -> np.ndarray:
    """Initial pose: centre of the box that contains every pose reachable with ``lengths``.

    The box is ``max_i(a_i - l_i - |b_i|) <= r <= min_i(a_i + l_i + |b_i|)``. If
    the structure matrix is singular at its centre (or the kinematics is
    undefined there), as for a suspended robot whose anchors all lie in one
    plane or on one line (e.g. ``m = n``: two cables of a ``"2T"`` robot, the
    box centre on the line through the anchors), the start moves along gravity
    to the centre of the box's lower half, where such a robot hangs; the mirror
    solution on the other side is only found from a guess there.

    Parameters
    ----------
    robot : Robot
    lengths : (m,) array_like, m
    model : {"pulley", "standard"}
        Kinematic model for the singularity test at the centre.

    Returns
    -------
    (pose_size,) ndarray
        Zero rotation, position at the box centre (or the lower half's centre).
    """
    lengths = np.asarray(lengths, dtype=float)
    bn = np.linalg.norm(robot.platform_anchors, axis=1)
    lo = np.max(robot.frame_anchors - (lengths + bn)[:, None], axis=0)
    hi = np.min(robot.frame_anchors + (lengths + bn)[:, None], axis=0)
    full = np.zeros(6)
    full[:3] = 0.5 * (lo + hi)
    idx = list(robot.pose_indices)
    centre = full[idx]
    g = np.linalg.norm(robot.gravity)
    if not (np.isfinite(g) and g > 0.0) or _regular_start(robot, centre, model):
        return centre
    shifted = full.copy()
    shifted[:3] += 0.25 * np.abs(hi - lo) * robot.gravity / g
    return shifted[idx]


def _regular_start(robot: Robot, pose: np.ndarray, model: KinematicsModel) -> bool:
    """True if the kinematics is defined at ``pose`` and ``A^T`` has full rank ``n`` there."""
    try:
        AT = structure_matrix_from_geometry(robot, cable_geometry(robot, pose, model))
    except PoseError:
        return False
    sv = np.linalg.svd(AT, compute_uv=False)
    return bool(sv.size >= robot.n and np.all(np.isfinite(sv)) and sv[robot.n - 1] > START_RANK_TOL * sv[0])


def _jacobian(robot: Robot, pose: np.ndarray, model: KinematicsModel) -> tuple[np.ndarray, np.ndarray]:
    geo = cable_geometry(robot, pose, model)
    A = structure_matrix_from_geometry(robot, geo).T  # (m, n)
    if robot.motion_pattern == "3R3T":
        J = np.empty_like(A)
        J[:, :3] = -A[:, :3]
        J[:, 3:] = -A[:, 3:] @ euler_rate_matrix(pose[3:])
    else:
        J = -A
    return geo.lengths, J


def _solve_one(robot, lengths, guess, model, residual_tol, max_iterations):
    cache: dict[str, np.ndarray] = {}

    def eval_at(y):
        key = y.tobytes()
        if cache.get("key") != key:
            try:
                l, J = _jacobian(robot, y, model)
            except PoseError:
                l = np.full(robot.m, 1e3)  # far from any solution: LM backs off
                J = np.zeros((robot.m, robot.pose_size))
            cache.update(key=key, l=l, J=J)
        return cache["l"], cache["J"]

    res = least_squares(
        lambda y: eval_at(y)[0] - lengths,
        guess,
        jac=lambda y: eval_at(y)[1],
        method="lm",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
        max_nfev=max_iterations * (robot.pose_size + 1),
    )
    resid = float(np.max(np.abs(res.fun)))
    ok = bool(res.status > 0 and np.all(np.isfinite(res.x)) and resid <= residual_tol)
    iters = int(res.njev) if res.njev is not None else int(res.nfev)
    return _wrap_angles(robot, res.x, guess), ok, resid, iters, str(res.message)


def _wrap_angles(robot: Robot, pose: np.ndarray, guess: np.ndarray) -> np.ndarray:
    """Angles of ``pose`` moved by multiples of 2 pi to within pi of the guess's (same rotation)."""
    out = np.array(pose, dtype=float)
    for k, full_index in enumerate(robot.pose_indices):
        if full_index >= 3:
            out[k] = guess[k] + (np.mod(out[k] - guess[k] + np.pi, 2.0 * np.pi) - np.pi)
    return out


def forward_kinematics(
    robot: Robot,
    lengths: np.ndarray,
    guess: np.ndarray | None = None,
    model: KinematicsModel = "pulley",
    *,
    residual_tol: float = 1e-6,
    max_iterations: int = 100,
) -> ForwardKinematicsResult:
    """Pose from cable lengths (Levenberg-Marquardt, analytic Jacobian).

    Parameters
    ----------
    robot : Robot
    lengths : (..., m) array_like, m
        Cable lengths in the chosen kinematic model.
    guess : (..., pose_size) array_like, optional
        Start pose (warm start). Default: the box centre of :func:`box_guess`
        (moved along gravity where ``A^T`` is singular at the centre). With
        ``m = n`` cables the lengths have several solutions (a ``"2T"`` robot
        with two cables: mirror images across the line through the anchors);
        the one nearest the start is found.
    model : {"pulley", "standard"}
    residual_tol : float, m
        Largest length residual for ``success``; with more cables than degrees
        of freedom, inconsistent (noisy) lengths leave a residual.
    max_iterations : int
        Limit on solver iterations (Jacobian evaluations).

    Returns
    -------
    ForwardKinematicsResult
        Angles in the pose lie within pi of the guess's angles (the box-centre
        guess has zero rotation, so a cold start gives angles in [-pi, pi)).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, cable_lengths, forward_kinematics
    >>> robot = load_robot("copacabana")
    >>> y = np.array([0.1, -0.2, 1.2, 0.05, -0.03, 0.1])
    >>> fk = forward_kinematics(robot, cable_lengths(robot, y))
    >>> bool(fk.success), bool(np.allclose(fk.pose, y, atol=1e-9))
    (True, True)
    """
    lengths = np.asarray(lengths, dtype=float)
    if lengths.ndim == 0 or lengths.shape[-1] != robot.m:
        raise ValueError(f"Expected `lengths` with shape (..., {robot.m}), got {lengths.shape}")
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0) or np.any(lengths > MAX_MAGNITUDE):
        raise ValueError(f"`lengths` must be finite, positive and at most {MAX_MAGNITUDE:g} m")
    batch = lengths.shape[:-1]
    flat_l = lengths.reshape(-1, robot.m)
    if guess is None:
        flat_g = np.array([box_guess(robot, l, model) for l in flat_l])
    else:
        g = check_poses(robot, guess, "guess")
        flat_g = np.broadcast_to(g, (*batch, robot.pose_size)).reshape(-1, robot.pose_size)
    out = [
        _solve_one(robot, l, g, model, residual_tol, max_iterations)
        for l, g in zip(flat_l, flat_g, strict=True)
    ]
    if not batch:
        x, ok, resid, it, msg = out[0]
        return ForwardKinematicsResult(x, ok, resid, it, msg)
    return ForwardKinematicsResult(
        np.array([o[0] for o in out]).reshape(*batch, robot.pose_size),
        np.array([o[1] for o in out]).reshape(batch),
        np.array([o[2] for o in out]).reshape(batch),
        np.array([o[3] for o in out]).reshape(batch),
        np.array([o[4] for o in out]).reshape(batch),
    )


def forward_kinematics_from_motor_angles(
    robot: Robot,
    motor_angles: np.ndarray,
    guess: np.ndarray | None = None,
    model: KinematicsModel = "pulley",
    **kwargs,
) -> ForwardKinematicsResult:
    """Pose from motor angles: :func:`forward_kinematics` of ``l = l_0 + R_D phi / i_G``.

    Parameters
    ----------
    robot : Robot
    motor_angles : (..., m) array_like, rad
    guess, model, **kwargs
        As in :func:`forward_kinematics`.
    """
    return forward_kinematics(robot, lengths_from_motor_angles(robot, motor_angles), guess, model, **kwargs)
