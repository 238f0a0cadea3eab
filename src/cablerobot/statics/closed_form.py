"""Closed-form force distributions (Pott 2009; improved, Pott 2014; DESIGN.md 3.4).

Closed form (CF): ``f_m = (f_min + f_max) / 2``, ``f = f_m - A^{T+}(A^T f_m - w_c)``,
feasible if every force is inside the limits. It equals the exact solution for
``eta = 0.5`` whenever it is feasible.

Improved closed form (ICF): while infeasible, fix the cable with the largest
violation at its violated bound, move its contribution to the wrench
(``w_c <- w_c - a_j f_j``), drop its column and redo CF on the remaining
cables with their own midpoints ``f_m``. Fixing goes on while more than ``n``
columns remain; once exactly ``n`` are left, their forces are the unique
solution of the square system, and the method succeeds iff they are inside
the limits (so with redundancy 1 ICF can still succeed where CF fails; with
``m = n`` ICF equals CF equals ``A^{-T} w_c``).

This follows WireX (``CForceDistribution::getDistributionAdvancedClosedForm``
in ``WireLib/StructureMatrix.cpp``: recursive, reduces while ``cols > rows``,
LU solve for the square system) and CASPR (``id_cf_icfm.m``: loop, gives up
when fewer than ``n`` columns would remain). Details and differences:

* Which cable: the largest violation ``max(f_i - f_max_i, f_min_i - f_i)``
  over the free cables; a tie goes to the lowest cable index (as WireX;
  CASPR prefers a lower-limit violation over an equal upper one).
* Which bound: the violated one (upper if ``f_i > f_max_i``, else lower), as both.
* Tolerance: a violation counts when it exceeds ``tol * max(1, |f_min|,
  |f_max|)`` (WireX compares exactly, CASPR with 1e-6 N absolute).
* A reduced ``A^T`` that loses rank (a singular subset of cables): WireX's LU
  and CASPR's ``A/(A A')`` would give inf/NaN; here the iteration stops, keeps
  the last balanced forces and reports ``"violated"``.
* On failure all three return the last iterate (it balances ``w_c`` but
  violates a limit).
* With ``m = n`` a violated unique solution is provably infeasible: status
  ``"infeasible"`` (both references just return "infeasible").

Energy-efficient closed form (CFEE, ``energy_efficient=True``; Pott 2014, WireX
``CForceDistribution::getDistributionClosedFormEnergyEfficient``): CF with the
reference force lowered as far as the limits allow. With the reference
``f_m + s 1`` (a uniform shift ``s`` of the mean force; for equal limits on all
cables this is WireX's uniform reference ``c 1``, ``c = f_m + s``) the
distribution is affine in ``s``::

    f(s) = f_cf + s d,    d = df/ds = (I - A^{T+} A^T) 1   (the projection of 1 onto ker A^T)

and ``1^T f(s) = 1^T f_cf + s |d|^2`` grows with ``s``: the lower ``s``, the lower
the sum (1-norm) of the forces. Every cable gives an interval of ``s``
(``d_i > 0``: ``(f_min_i - f_cf_i) / d_i <= s <= (f_max_i - f_cf_i) / d_i``;
``d_i < 0``: the bounds swap, a cable whose force *rises* as ``s`` falls, which
can stop the descent at its upper limit; ``|d_i| <= 1e-12``: the force does not
depend on ``s`` and must itself lie within the limits). CFEE takes the smallest
``s`` of the intersection of these intervals: the feasible distribution of this
family with the lowest force sum, at least one cable at ``f_min`` (or, in the
rare case that a ``d_i < 0`` cable blocks first, at ``f_max``). Where CF is
feasible, ``s = 0`` lies in the interval, so CFEE is feasible there too and its
1-norm is at most CF's. Where the intersection is empty the method returns CF
(``s = 0``, status ``"violated"``). If ``d = 0`` (``1`` orthogonal to the
nullspace) the family is the single point CF. ``m = n``: ``d = 0``, the unique
distribution. Differences from WireX: WireX uses cable 1's ``f_ref(0)`` and
``f_min(0)`` for every cable; it lowers only if CF's smallest force exceeds
``f_min(0)``, otherwise it returns CF; it divides by ``1 - g_i + 1e-7``
(``g = A^{T+} A^T 1``, so ``1 - g_i = d_i``), which leaves the lowest cable
slightly above ``f_min``; it does not check the sign of ``d_i`` (a cable with
``g_i >= 1``, i.e. ``d_i <= 0``, gives a negative or infinite ratio, which makes
WireX skip the descent), nor the upper limits after the descent.

Advanced energy-efficient closed form (ACFEE, ``energy_efficient=True,
improved=True``; WireX ``getDistributionAdvancedClosedFormEnergyEfficient``):
ICF's recursion whose first step is CFEE instead of CF (the reduced problems
use plain CF with their own ``f_m``, as WireX). Where CFEE is feasible ACFEE
equals it; otherwise (CFEE returned CF) ACFEE equals ICF.
"""

from __future__ import annotations

import numpy as np

from cablerobot.kinematics.fast import Backend
from cablerobot.kinematics.inverse import KinematicsModel
from cablerobot.model.robot import Robot
from cablerobot.statics._checks import prepare
from cablerobot.statics.exact import FEAS_RTOL
from cablerobot.statics.nullspace import RANK_TOL, pseudo_inverse_and_nullspace_qr
from cablerobot.statics.preload import UNIQUE_NOTE, force_scale
from cablerobot.statics.result import PreloadResult, make_result

__all__ = ["EE_DTOL", "closed_form_forces"]

#: CFEE: components of ``d = df/ds`` with ``|d_i|`` at most this count as independent of ``s``
EE_DTOL = 1e-12


def closed_form_forces(
    robot: Robot,
    poses: np.ndarray | None,
    w_c: np.ndarray,
    f_min: float | np.ndarray | None = None,
    f_max: float | np.ndarray | None = None,
    improved: bool = False,
    *,
    energy_efficient: bool = False,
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
    energy_efficient : bool
        Lower the reference force uniformly as far as the limits allow (CFEE; with
        ``improved``: ACFEE, ICF's recursion from the CFEE step; see the module docstring).
    model : {"pulley", "standard"}
    AT : (..., n, m) array_like, optional
        Precomputed structure matrices.
    tol : float
        Relative feasibility tolerance (times ``max(1, |f_min|, |f_max|)``).
    rank_tol : float
        Relative rank tolerance of ``A^T`` (also of the reduced matrices in ICF).
    backend : {"auto", "c", "numpy"}
        Backend of the QR pseudo-inverse (``"auto"``: the C core's batch kernel when available;
        ``"numba"``: deprecated alias of ``"auto"``).

    Returns
    -------
    PreloadResult
        ``method`` ``"cf"``, ``"icf"``, ``"cfee"`` or ``"acfee"``.
        Status ``"feasible"`` or ``"violated"`` (a closed form proves
        nothing about infeasibility), except for ``m = n``: the unique
        distribution ``A^{-T} w_c``, ``"infeasible"`` when it violates a limit;
        ``A^T f = w_c`` holds in every case; ``iterations`` counts the cables
        fixed by ICF (at most ``m - n``).

    Raises
    ------
    PoseError
        If ``A^T`` is rank deficient (singular pose; names the batch index).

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
    if energy_efficient and m > n:
        f = _lower_reference(AT, pinv, lo, hi, f, atol)
    if improved:
        f, iters = _improve(AT, pinv, w, lo, hi, fm, f, atol, rank_tol)
    viol = np.maximum(f - hi, lo - f).max(axis=-1)
    # with m = n the distribution is unique: a violation proves infeasibility
    status = np.where(viol <= atol, "feasible", "violated" if m > n else "infeasible")
    lam = np.einsum("...mr,...m->...r", np.broadcast_to(N, (*batch, m, m - n)), f)
    method = ("acfee" if improved else "cfee") if energy_efficient else ("icf" if improved else "cf")
    note = {"cf": "", "icf": "improved closed form (Pott 2014)",
            "cfee": "energy-efficient closed form (Pott 2014, WireX)",
            "acfee": "advanced energy-efficient closed form (WireX)"}[method]
    if m == n:
        note = f"{note}; {UNIQUE_NOTE}" if note else UNIQUE_NOTE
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
    """ICF iterations on the batch (flattened internally): at most ``m - n`` fixes, the last one
    leaving the square system of ``n`` free cables. Returns forces ``(..., m)`` and fixes ``(...)``."""
    batch = f.shape[:-1]
    n, m = AT.shape[-2:]
    B = int(np.prod(batch))
    AT, w, lo, hi, fm = (np.reshape(x, (B, *x.shape[len(batch) :])) for x in (AT, w, lo, hi, fm))
    f = np.array(f).reshape(B, m)
    iters = np.zeros(B, dtype=np.int64)
    active = np.ones((B, m), dtype=bool)
    fixed = np.zeros((B, m))
    stuck = np.zeros(B, dtype=bool)
    # balance tolerance on the problem's scale, not on the new forces' (a nearly singular reduced A^T
    # gives huge forces whose relative residual is small though they do not balance w_c; fuzzing, 1e9 m)
    bscale = 1e-9 * (1.0 + np.abs(w).max(axis=-1) + np.maximum(np.abs(lo), np.abs(hi)).max(axis=-1))
    for k in range(1, m - n + 1):  # after k fixes m - k >= n columns remain (the last: a square system)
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
        good = resid <= bscale[bi]
        g = bi[good]
        active[g], fixed[g], f[g], iters[g] = act[good], fix[good], fnew[good], k
        stuck[bi[~good]] = True
    return f.reshape(*batch, m), iters.reshape(batch)


def _lower_reference(AT, pinv, lo, hi, f_cf, atol):
    """CFEE: ``f_cf + s d`` with the smallest ``s`` keeping every cable within its limits
    (``d = (I - A^{T+} A^T) 1``); ``f_cf`` where no ``s`` does. Shapes ``(..., m)``."""
    ones = np.ones(f_cf.shape[-1])
    d = ones - np.einsum("...mn,...n->...m", pinv, np.einsum("...nm,m->...n", AT, ones))
    d = np.broadcast_to(d, f_cf.shape)
    pos, neg = d > EE_DTOL, d < -EE_DTOL
    flat = ~(pos | neg)
    safe = np.where(flat, 1.0, d)
    a, b = (lo - f_cf) / safe, (hi - f_cf) / safe  # the bounds on s of every cable (swapped where d < 0)
    s_lo = np.where(pos, a, np.where(neg, b, -np.inf)).max(axis=-1)
    s_hi = np.where(pos, b, np.where(neg, a, np.inf)).min(axis=-1)
    # a cable independent of s must hold its limits by itself
    flat_ok = np.all(~flat | ((f_cf >= lo - atol) & (f_cf <= hi + atol)), axis=-1)
    # a tolerance on s from the force tolerance: s may overshoot by atol / max|d| without leaving the limits
    dmax = np.maximum(np.abs(d).max(axis=-1), EE_DTOL)
    ok = flat_ok & (s_lo <= s_hi + atol / dmax) & np.isfinite(s_lo)
    s = np.where(ok, np.minimum(s_lo, s_hi), 0.0)
    return f_cf + s[..., None] * d
