"""Adaptive preload force distribution (paper eq. 6-9, DESIGN.md 3.3) for a robot.

``f = f_p + N lam`` with ``f_p = A^{T+} w_c``; minimise ``|f - f_ref|``,
``f_ref = eta f_max + (1 - eta) f_min``, subject to ``f_min <= f <= f_max``.

* ``method="exact"`` (default): the exact projection of
  :mod:`cablerobot.statics.exact`; infeasible problems are proven infeasible
  and get the distribution with the smallest largest violation.
* ``method="slsqp"`` / ``"cobyla"``: the paper's solvers through
  :func:`scipy.optimize.minimize`, for comparison. Their flags are not
  trusted: the limits are checked here (SLSQP's flag cannot tell an infeasible
  problem from a converged one), and a violating result gets status
  ``"violated"``, not ``"infeasible"`` (nothing is proven).
* Robots without redundancy (``m = n``, rho = 0): every method returns the
  unique distribution ``f = A^{-T} w_c`` (no solver runs, ``eta`` has no
  effect; the message says so): status ``"optimal"`` if it is inside the
  limits, else ``"infeasible"`` (proven, there is no other distribution).
  :func:`eta_has_effect` tells beforehand.
"""

from __future__ import annotations

import numpy as np

from cablerobot.kinematics.fast import Backend
from cablerobot.kinematics.inverse import KinematicsModel
from cablerobot.model.robot import Robot
from cablerobot.statics._checks import PreloadMethod, check_method, prepare
from cablerobot.statics.exact import FEAS_RTOL, project_preload
from cablerobot.statics.nullspace import RANK_TOL, pseudo_inverse_and_nullspace_qr
from cablerobot.statics.result import PreloadResult, make_result

__all__ = ["SCIPY_RTOL", "UNIQUE_NOTE", "eta_has_effect", "force_scale", "preload_forces"]

#: default relative feasibility tolerance when checking SLSQP/COBYLA results
SCIPY_RTOL = 1e-6

_EXACT_STATUS = np.array(["optimal", "infeasible", "violated"])

#: note appended to the message of every result on a robot without redundancy
UNIQUE_NOTE = "m = n (no redundancy): the unique distribution A^-T w_c; eta and the method have no effect"


def eta_has_effect(robot: Robot) -> bool:
    """Whether the preload level ``eta`` can change the cable forces of ``robot``.

    Only the redundancy ``rho = m - n`` decides it: with ``m = n`` the force
    distribution ``A^{-T} w_c`` is unique, so every ``eta`` (and every method)
    gives the same forces.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    bool
        ``robot.redundancy > 0``.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> eta_has_effect(robot), eta_has_effect(robot.select_cables(range(6)))
    (True, False)
    """
    return robot.redundancy > 0


def force_scale(f_min: np.ndarray, f_max: np.ndarray) -> float:
    """``max(1, |f_min|, |f_max|)`` in N: the scale of relative force tolerances."""
    return float(max(1.0, np.abs(f_min).max(initial=0.0), np.abs(f_max).max(initial=0.0)))


def _check_basis(N: np.ndarray, AT: np.ndarray, m: int, rho: int) -> np.ndarray:
    N = np.asarray(N, dtype=float)
    if N.ndim < 2 or N.shape[-2:] != (m, rho):
        raise ValueError(f"Expected `N` with shape (..., {m}, {rho}), got {N.shape}")
    eye = np.swapaxes(N, -1, -2) @ N
    if not np.allclose(eye, np.eye(rho), atol=1e-8) or not np.allclose(AT @ N, 0.0, atol=1e-8):
        raise ValueError(
            "`N` must be an orthonormal basis of the nullspace of A^T (e.g. from align_nullspace)"
        )
    return N


def preload_forces(
    robot: Robot,
    poses: np.ndarray | None,
    w_c: np.ndarray,
    eta: float | np.ndarray,
    f_min: float | np.ndarray | None = None,
    f_max: float | np.ndarray | None = None,
    method: PreloadMethod = "exact",
    *,
    model: KinematicsModel = "pulley",
    AT: np.ndarray | None = None,
    N: np.ndarray | None = None,
    warm_start: np.ndarray | None = None,
    tol: float | None = None,
    rank_tol: float = RANK_TOL,
    backend: Backend = "auto",
) -> PreloadResult:
    """Cable forces that balance ``w_c`` and approach ``f_ref`` within the limits.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like or None
        Poses (may be None if ``AT`` is given).
    w_c : (..., robot.n) array_like
        Wrench the cables must exert (e.g. :func:`cablerobot.gravity_wrench`).
    eta : float or (...) array_like
        Preload level in [0, 1]: ``f_ref = eta f_max + (1 - eta) f_min``.
        Broadcasts with the batch, e.g. ``eta`` of shape ``(3, 1)`` with 3001
        poses gives a ``(3, 3001)`` batch.
    f_min, f_max : float or (m,) or (..., m) array_like, N, optional
        Force limits; default the robot's.
    method : {"exact", "slsqp", "cobyla"}
    model : {"pulley", "standard"}
        Kinematic model for ``A^T`` (ignored if ``AT`` is given).
    AT : (..., n, m) array_like, optional
        Precomputed structure matrices (skips the inverse kinematics).
    N : (..., m, rho) array_like, optional
        Orthonormal nullspace basis (e.g. aligned along a path) in which
        ``lam`` is reported; default a Householder-QR basis (see ``basis`` of the result).
        ``(..., m, 0)`` for ``m = n``.
    warm_start : (..., m) array_like, N, optional
        Previous forces: start of SLSQP/COBYLA (``lam = N^T (f_prev - f_p)``).
        The exact method does not need one (ignored). Default start: ``lam = 0``.
    tol : float, optional
        Relative feasibility tolerance (times ``max(1, |f_min|, |f_max|)``
        gives newtons): 1e-9 for ``"exact"``, 1e-6 for the scipy methods.
    rank_tol : float
        Relative rank tolerance for ``A^T``: rank deficient if
        ``min |R_jj| <= rank_tol max |R_jj|`` in its QR (which implies the SVD
        criterion of :func:`cablerobot.nullspace`).
    backend : {"auto", "c", "numpy"}
        Kernel backend (nullspace and exact method): ``"auto"`` the C core's batch kernels when
        available, else the numpy/Python reference (``"numba"``: deprecated alias of ``"auto"``).

    Returns
    -------
    PreloadResult
        Batch shape = broadcast of the batch shapes of ``poses``/``AT``,
        ``w_c``, ``eta`` and the limits. For ``m = n`` (``rho = 0``, see
        :func:`eta_has_effect`) the unique distribution ``A^{-T} w_c`` for
        every method and ``eta``: status ``"optimal"`` or ``"infeasible"``,
        ``lam`` of shape ``(..., 0)``, and the message says so.

    Raises
    ------
    ValueError
        ``eta`` outside [0, 1], ``f_min >= f_max``, wrong shapes, unknown ``method``.
    PoseError
        Invalid pose or rank-deficient ``A^T`` (names the batch index).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, gravity_wrench, structure_matrix
    >>> robot = load_robot("copacabana")
    >>> pose = [0, 0, 1, 0, 0, 0]
    >>> res = preload_forces(robot, pose, gravity_wrench(robot, pose), eta=0.2)
    >>> res.status, bool(res.feasible), bool(np.allclose(structure_matrix(robot, pose) @ res.forces, \
gravity_wrench(robot, pose)))
    ('optimal', True, True)
    >>> res = preload_forces(robot, [0, 0, 3.0, 0, 0, 0], gravity_wrench(robot, pose), eta=0.2)
    >>> res.status, res.violation > 0
    ('infeasible', True)
    """
    method = check_method(method)
    prob = prepare(robot, poses, w_c, eta, f_min, f_max, model, AT)
    m, n = robot.m, robot.n
    rho = m - n
    pinv, Nqr = pseudo_inverse_and_nullspace_qr(prob.AT, rank_tol, backend)
    Nb = Nqr if N is None else _check_basis(N, prob.AT, m, rho)
    batch = prob.batch
    fp = (pinv @ prob.w_c[..., None])[..., 0]
    fp = np.broadcast_to(fp, (*batch, m))
    e = prob.eta[..., None]
    fref = e * prob.f_max + (1.0 - e) * prob.f_min
    scale = force_scale(prob.f_min, prob.f_max)
    labels = tuple(robot.cable_label(i) for i in range(m))
    if method == "exact" or rho == 0:  # rho = 0: the polytope is the point f_p, no solver for any method
        rtol = (FEAS_RTOL if method == "exact" else SCIPY_RTOL) if tol is None else float(tol)
        sol = project_preload(Nb, fp, fref, prob.f_min, prob.f_max, rtol=rtol, backend=backend)
        status = _EXACT_STATUS[sol.status]
        status = np.where((sol.status == 2) & (sol.violation <= rtol * scale), "feasible", status)
        return make_result(
            sol.forces,
            sol.lam,
            status,
            sol.iterations,
            prob.f_min,
            prob.f_max,
            method=method,
            tol=rtol * scale,
            labels=labels,
            note=UNIQUE_NOTE if rho == 0 else "",
            basis=Nb,
        )
    from cablerobot.statics.scipy_methods import solve_scipy

    rtol = SCIPY_RTOL if tol is None else float(tol)
    Nfull = np.broadcast_to(Nb, (*batch, m, rho))
    if warm_start is None:
        lam0 = np.zeros((*batch, rho))
    else:
        ws = np.asarray(warm_start, dtype=float)
        if ws.ndim == 0 or ws.shape[-1] != m or not np.all(np.isfinite(ws)):
            raise ValueError(f"Expected finite `warm_start` with shape (..., {m}), got {ws.shape}")
        lam0 = np.einsum("...mr,...m->...r", Nfull, np.broadcast_to(ws, (*batch, m)) - fp)
    forces, lam, success, iters, messages = solve_scipy(method, Nfull, fp, fref, prob.f_min, prob.f_max, lam0)
    viol = np.maximum(forces - prob.f_max, prob.f_min - forces).max(axis=-1)
    ok = viol <= rtol * scale
    status = np.where(ok, np.where(success, "optimal", "feasible"), "violated")
    note = ""
    if not np.all(success):
        first = messages[np.flatnonzero(~np.asarray(success).reshape(-1))[0]]
        note = (
            f"scipy reported failure for {int(np.size(success) - np.count_nonzero(success))}; e.g. {first!r}"
        )
    return make_result(
        forces,
        lam,
        status,
        iters,
        prob.f_min,
        prob.f_max,
        method=method,
        tol=rtol * scale,
        labels=labels,
        note=note,
        basis=Nb,
    )
