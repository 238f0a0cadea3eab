"""Closed-form force distributions (Pott 2009; improved, Pott 2014; DESIGN.md 3.4).

Closed form (CF): ``f_m = (f_min + f_max) / 2``, ``f = f_m - A^{T+}(A^T f_m - w_c)``,
feasible if every force is inside the limits. It equals the exact solution for
``eta = 0.5`` whenever it is feasible.

Improved closed form (ICF): while infeasible, fix the cable with the largest
violation at its violated bound, move its contribution to the wrench, drop its
column and redo CF on the remaining cables; fail when only ``n`` columns would
remain (so for rho = 1 ICF equals CF).
"""

from __future__ import annotations

import numpy as np

from cablerobot.kinematics.fast import Backend
from cablerobot.kinematics.inverse import KinematicsModel
from cablerobot.model.robot import Robot
from cablerobot.statics._checks import prepare
from cablerobot.statics.exact import FEAS_RTOL
from cablerobot.statics.nullspace import RANK_TOL, pseudo_inverse_and_nullspace_qr
from cablerobot.statics.preload import force_scale
from cablerobot.statics.result import PreloadResult, make_result

__all__ = ["closed_form_forces"]


def closed_form_forces(
    robot: Robot,
    poses: np.ndarray | None,
    w_c: np.ndarray,
    f_min: float | np.ndarray | None = None,
    f_max: float | np.ndarray | None = None,
    improved: bool = False,
    *,
    model: KinematicsModel = "pulley",
    AT: np.ndarray | None = None,
    tol: float = FEAS_RTOL,
    rank_tol: float = RANK_TOL,
    backend: Backend = "auto",
) -> PreloadResult:
    """Closed-form (``improved=False``) or improved closed-form force distribution.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like or None
        Poses (may be None if ``AT`` is given).
    w_c : (..., robot.n) array_like
        Wrench the cables must exert.
    f_min, f_max : float or (m,) or (..., m) array_like, N, optional
        Limits (default the robot's).
    improved : bool
        Use the improved closed form (Pott 2014).
    model : {"pulley", "standard"}
    AT : (..., n, m) array_like, optional
        Precomputed structure matrices.
    tol : float
        Relative feasibility tolerance (times ``max(1, |f_min|, |f_max|)``).
    rank_tol : float
        Relative rank tolerance of ``A^T`` (also of the reduced matrices in ICF).
    backend : {"auto", "numba", "numpy"}
        Backend of the QR pseudo-inverse.

    Returns
    -------
    PreloadResult
        Status ``"feasible"`` or ``"violated"`` (a closed form proves
        nothing about infeasibility); ``A^T f = w_c`` holds in every case;
        ``iterations`` counts the cables fixed by ICF.

    Examples
    --------
    >>> from cablerobot import load_robot, gravity_wrench
    >>> robot = load_robot("copacabana")
    >>> pose = [0, 0, 1, 0, 0, 0]
    >>> res = closed_form_forces(robot, pose, gravity_wrench(robot, pose))
    >>> res.status, bool(res.feasible)
    ('feasible', True)
    """
    prob = prepare(robot, poses, w_c, None, f_min, f_max, model, AT)
    m, n = robot.m, robot.n
    batch = prob.batch
    pinv, N = pseudo_inverse_and_nullspace_qr(prob.AT, rank_tol, backend)
    AT = np.broadcast_to(prob.AT, (*batch, n, m))
    pinv = np.broadcast_to(pinv, (*batch, m, n))
    lo, hi, w = prob.f_min, prob.f_max, prob.w_c
    fm = 0.5 * (lo + hi)
    f = fm - np.einsum("...mn,...n->...m", pinv, np.einsum("...nm,...m->...n", AT, fm) - w)
    atol = tol * force_scale(lo, hi)
    iters = np.zeros(batch, dtype=np.int64)
    if improved:
        f, iters = _improve(AT, pinv, w, lo, hi, fm, f, atol, rank_tol)
    viol = np.maximum(f - hi, lo - f).max(axis=-1)
    status = np.where(viol <= atol, "feasible", "violated")
    lam = np.einsum("...mr,...m->...r", np.broadcast_to(N, (*batch, m, m - n)), f)
    method = "icf" if improved else "cf"
    note = "" if not improved else "improved closed form (Pott 2014)"
    return make_result(
        f,
        lam,
        status,
        iters,
        lo,
        hi,
        method=method,
        tol=atol,
        labels=tuple(robot.cable_label(i) for i in range(m)),
        note=note,
        basis=N,
    )


def _improve(AT, pinv, w, lo, hi, fm, f, atol, rank_tol):
    """ICF iterations on the batch (flattened internally)."""
    batch = f.shape[:-1]
    n, m = AT.shape[-2:]
    B = int(np.prod(batch))
    AT, w, lo, hi, fm = (np.reshape(x, (B, *x.shape[len(batch) :])) for x in (AT, w, lo, hi, fm))
    f = np.array(f).reshape(B, m)
    iters = np.zeros(B, dtype=np.int64)
    active = np.ones((B, m), dtype=bool)
    fixed = np.zeros((B, m))
    stuck = np.zeros(B, dtype=bool)
    wscale = max(1.0, float(np.abs(w).max(initial=0.0)))
    for k in range(1, m - n):  # after k fixes, m - k > n columns remain
        v = np.where(active, np.maximum(f - hi, lo - f), -np.inf)
        bi = np.flatnonzero((v.max(axis=-1) > atol) & ~stuck)
        if bi.size == 0:
            break
        j = np.argmax(v[bi], axis=-1)
        rows = np.arange(bi.size)
        fj, hj, lj = f[bi, j], hi[bi, j], lo[bi, j]
        act = active[bi].copy()
        act[rows, j] = False
        fix = fixed[bi].copy()
        fix[rows, j] = np.where(fj > hj, hj, lj)
        ATr = AT[bi] * act[:, None, :]
        wr = w[bi] - np.einsum("bnm,bm->bn", AT[bi], fix)
        fmr = fm[bi] * act
        Pr = np.linalg.pinv(ATr, rcond=rank_tol)
        fr = fmr - np.einsum("bmn,bn->bm", Pr, np.einsum("bnm,bm->bn", ATr, fmr) - wr)
        fnew = np.where(act, fr, fix)
        # a reduced A^T that lost rank cannot balance w_c: keep the last valid forces
        resid = np.abs(np.einsum("bnm,bm->bn", AT[bi], fnew) - w[bi]).max(axis=-1)
        good = resid <= 1e-9 * wscale * np.maximum(1.0, np.abs(fnew).max(axis=-1))
        g = bi[good]
        active[g], fixed[g], f[g], iters[g] = act[good], fix[good], fnew[good], k
        stuck[bi[~good]] = True
    return f.reshape(*batch, m), iters.reshape(batch)
