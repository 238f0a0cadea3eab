"""One force-distribution API over every method (issue 12, item 1).

:func:`force_distribution` computes cable forces ``f`` with ``A^T f = w_c`` and
``f_min <= f <= f_max`` by one of the methods in :data:`METHODS` and returns a
:class:`DistributionResult`. Every result is checked here, independently of
the method's own flag:

* the forces are first polished onto the affine set
  (``f <- f - A^{T+}(A^T f - w_c)``, a change at round-off level for every
  method that already balances ``w_c``; LP/NLP solvers only satisfy it to their
  own tolerance);
* ``feasible`` is True only if the equilibrium residual is below
  :data:`EQ_RTOL` (relative) and every force lies within ``[f_min - tol, f_max + tol]``,
  ``tol = rtol * max(1, |f_min|, |f_max|)`` with ``rtol`` :data:`FEAS_RTOL`
  (direct methods) or :data:`ITER_RTOL` (iterative and scipy methods);
* status ``"infeasible"`` only where it is proven (an LP/the exact solver says
  the polytope is empty, or ``m = n``); a method that just failed gives
  ``"violated"``.

Methods (``rho = m - n`` the redundancy, ``f_m = (f_min + f_max) / 2``):

``"exact"``
    Exact preload optimisation (paper eq. 6-9, :func:`cablerobot.preload_forces`),
    option ``eta`` (default 0.5).
``"cf"``, ``"icf"``
    Closed form and improved closed form (Pott 2009, 2014;
    :func:`cablerobot.statics.closed_form.closed_form_forces`).
``"cfee"``, ``"acfee"``
    Energy-efficient closed form and its advanced variant (Pott 2014; WireX
    ``getDistributionClosedFormEnergyEfficient`` /
    ``getDistributionAdvancedClosedFormEnergyEfficient``): CF with the reference
    force lowered uniformly until the first cable reaches its limit (lowest
    force sum along ``f_cf + s (I - A^{T+} A^T) 1``), and ICF's recursion from
    that first step. Derivation and differences from WireX:
    :mod:`cablerobot.statics.closed_form`.
``"slsqp"``, ``"cobyla"``
    The paper's scipy solvers of the preload problem, option ``eta``.
``"puncture"``
    Puncture method (Mueller, Reichert, Bruckmann 2015, "Analysis of a
    real-time capable cable force computation method"; WireX
    ``CForceDistribution::getDistributionPuncture``): on the line from the
    minimum-norm solution ``f_p = A^{T+} w_c`` through a feasible target (the
    improved closed form, i.e. towards the mean force ``f_m``), the point where
    the line enters the box: low forces, feasible. Differences from WireX: the
    limits are not shrunk by 1e-6 N; where ICF fails the target is the minimax
    distribution (WireX then returns an infeasible point), so the method finds
    a distribution whenever one exists; a cable whose force does not change
    along the line is handled (WireX divides by zero); the step is clipped to
    ``[0, 1]`` (``f_p`` itself when it is feasible).
``"dykstra"``
    Dykstra's alternating projections (Boyle and Dykstra 1986) between the
    affine set ``A^T f = w_c`` and the box, started at ``f_m``; with its
    correction terms it converges to the Euclidean projection of ``f_m`` onto
    the feasible set, i.e. the exact method at ``eta = 0.5``. Options
    ``max_iter`` (default :data:`DYKSTRA_MAX_ITER`) and ``rtol`` (stop when no
    force changes by more than ``rtol * max(1, |f_min|, |f_max|)``, default
    :data:`DYKSTRA_RTOL`). The result is the affine projection of the last
    iterate (equilibrium exact); it is feasible if the limits hold within
    :data:`ITER_RTOL`. WireX (``getDistributionDykstra``) runs plain alternating
    projections without the correction terms (any feasible point, not the
    projection), starts at the closed form, shrinks the limits by 1e-3 N and
    stops after 5000 iterations or when the two projections are 1e-3 N apart.
``"barycentre"``
    Redundancy 2 only: the centroid (area centre) of the feasible polygon in
    nullspace coordinates, from its vertices (Mikelsons, Bruckmann, Hiller,
    Schramm 2008; WireX ``getDistributionBarycenter``, same vertex enumeration
    as ``"weighted_sum"``). A degenerate polygon (segment or point) gives the
    mean of its vertices, as WireX. Other redundancies: :class:`ModelError`.
    No distribution: the minimax distribution, status ``"infeasible"``.
``"weighted_sum"``
    WireX's ``getDistributionWeightedSum``: the mean of all vertices of the
    feasible set (vertex enumeration: every choice of ``rho`` cables at a
    bound, at most :data:`MAX_VERTEX_CANDIDATES` candidates, else
    :class:`ModelError`; duplicates removed as in WireX). Not the area
    centroid (that is ``"barycentre"``). No distribution: the minimax one,
    status ``"infeasible"``.
``"min_2norm"``, ``"p_norm"``
    Minimum p-norm distribution ``min |f|_p`` within the limits (option ``p``
    >= 1, default 2). ``p = 2`` is the exact projection of ``0`` onto the
    polytope (``|f|^2 = |f_p|^2 + |lam|^2`` with ``f_p = A^{T+} w_c``); other
    ``p``: :func:`scipy.optimize.minimize` (SLSQP) from the minimax point; should
    SLSQP not return a point within the limits, the minimax point is kept with
    status ``"feasible"`` (optimality not certified).
    CASPR's ``ID_QP`` minimises a weighted 2-norm with a QP solver.
``"minimax"``
    Maximise the smallest distance to the limits (the "optimally safe"
    distribution): an LP (C core's vertex enumeration for rho <= 2, HiGHS or
    the core's simplex otherwise; :func:`cablerobot.minimax_forces`). No
    distribution: the least-violation one, status ``"infeasible"``.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from math import comb
from typing import Any

import numpy as np
from scipy.optimize import minimize

from cablerobot.errors import ModelError
from cablerobot.model.robot import Robot
from cablerobot.statics._checks import prepare
from cablerobot.statics.closed_form import closed_form_forces
from cablerobot.statics.exact import minimax_forces, project_preload
from cablerobot.statics.nullspace import RANK_TOL, pseudo_inverse_and_nullspace_qr
from cablerobot.statics.preload import force_scale, preload_forces

__all__ = [
    "DYKSTRA_MAX_ITER",
    "DYKSTRA_RTOL",
    "EQ_RTOL",
    "FEAS_RTOL",
    "ITER_RTOL",
    "MAX_VERTEX_CANDIDATES",
    "METHODS",
    "DistributionResult",
    "force_distribution",
]

#: every method name of :func:`force_distribution`
METHODS: tuple[str, ...] = (
    "exact",
    "cf",
    "icf",
    "cfee",
    "acfee",
    "slsqp",
    "cobyla",
    "puncture",
    "dykstra",
    "barycentre",
    "weighted_sum",
    "min_2norm",
    "p_norm",
    "minimax",
)
#: relative feasibility tolerance of the direct methods (times ``max(1, |f_min|, |f_max|)``)
FEAS_RTOL = 1e-9
#: relative feasibility tolerance of the iterative / scipy / LP methods
ITER_RTOL = 1e-6
#: relative equilibrium tolerance: ``|A^T f - w_c|_inf <= EQ_RTOL * max(1, |w_c|_inf, |A^T|_inf |f|_inf)``
EQ_RTOL = 1e-9
#: Dykstra: iteration cap and relative stopping tolerance (change of the iterate)
DYKSTRA_MAX_ITER = 20000
DYKSTRA_RTOL = 1e-11

_DIRECT = {"exact", "cf", "icf", "cfee", "acfee", "barycentre", "min_2norm", "minimax", "puncture"}
_OPTIONS = {
    "exact": {"eta"},
    "slsqp": {"eta"},
    "cobyla": {"eta"},
    "cf": set(),
    "icf": set(),
    "cfee": set(),
    "acfee": set(),
    "puncture": set(),
    "dykstra": {"max_iter", "rtol"},
    "barycentre": set(),
    "weighted_sum": set(),
    "min_2norm": set(),
    "p_norm": {"p"},
    "minimax": set(),
}


@dataclass(frozen=True, eq=False)
class DistributionResult:
    """Force distributions over a batch (batch shape ``...``; one pose gives scalars).

    Attributes
    ----------
    forces : (..., m) ndarray, N
        Cable forces; never NaN. ``A^T f = w_c`` holds wherever ``feasible``.
    feasible : bool or (...) ndarray of bool
        Equilibrium within :data:`EQ_RTOL` and limits within ``tol``.
    margin : float or (...) ndarray, N
        Smallest distance of any force to its limits (negative: violation).
    status : str or (...) ndarray of str
        ``"optimal"``, ``"feasible"``, ``"infeasible"`` (proven) or ``"violated"``.
    message : str
        Summary naming the worst case (cable from 1, batch index).
    method : str
    tol : float, N
        Absolute limit tolerance used for ``feasible``.
    residual : float or (...) ndarray, N
        ``|A^T f - w_c|_inf`` after polishing.
    """

    forces: np.ndarray
    feasible: bool | np.ndarray
    margin: float | np.ndarray
    status: str | np.ndarray
    message: str
    method: str
    tol: float
    residual: float | np.ndarray


def _sc(x: np.ndarray) -> Any:
    return x.item() if np.ndim(x) == 0 else x


def _options(method: str, options: dict[str, Any]) -> dict[str, Any]:
    extra = set(options) - _OPTIONS[method]
    if extra:
        raise ModelError(
            f"force_distribution: method {method!r} takes no option(s) {sorted(extra)}; "
            f"allowed: {sorted(_OPTIONS[method]) or 'none'}"
        )
    return options


def force_distribution(
    robot: Robot,
    poses: np.ndarray,
    w_c: np.ndarray,
    method: str = "exact",
    *,
    f_min: float | np.ndarray | None = None,
    f_max: float | np.ndarray | None = None,
    AT: np.ndarray | None = None,
    **options: Any,
) -> DistributionResult:
    """Cable forces that exert ``w_c`` within the limits, by any method of :data:`METHODS`.

    Parameters
    ----------
    robot : Robot
    poses : (robot.pose_size,) or (..., robot.pose_size) array_like or None
        Poses (SI units, angles in rad); may be None if ``AT`` is given.
    w_c : (robot.n,) or (..., robot.n) array_like
        Wrench the cables exert on the platform (N, N m), e.g.
        :func:`cablerobot.gravity_wrench`.
    method : str
        One of :data:`METHODS` (see the module docstring for each method's reference).
    f_min, f_max : float or (m,) or (..., m) array_like, N, optional
        Force limits (default the robot's).
    AT : (..., n, m) array_like, optional
        Precomputed structure matrices (pulley model); then ``poses`` is not used.
    **options
        ``eta`` (exact, slsqp, cobyla; default 0.5), ``max_iter``/``rtol`` (dykstra),
        ``p`` (p_norm, ``>= 1``).

    Returns
    -------
    DistributionResult
        Batch shape = broadcast of the batch shapes of ``poses``, ``w_c`` and the limits.

    Raises
    ------
    ModelError
        Unknown method or option, bad option value, ``barycentre`` on a robot
        whose redundancy is not 2 (each message names the method).
    PoseError, ValueError
        Invalid pose, rank-deficient ``A^T``, bad shapes or limits.

    Examples
    --------
    >>> from cablerobot import load_robot, gravity_wrench
    >>> robot = load_robot("copacabana")
    >>> pose = [0, 0, 1, 0, 0, 0]
    >>> res = force_distribution(robot, pose, gravity_wrench(robot, pose), "minimax")
    >>> bool(res.feasible), res.margin > 0
    (True, True)
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ModelError(
            f"force_distribution: unknown method {method!r}; expected one of {', '.join(METHODS)}"
        )
    opts = _options(method, dict(options))
    m, n = robot.m, robot.n
    rho = m - n
    if method == "barycentre" and rho != 2:
        raise ModelError(
            f"force_distribution: method 'barycentre' needs redundancy 2 (a feasible polygon); robot "
            f"{robot.name!r} has m = {m} cables, n = {n}, redundancy {rho}"
        )
    prob = prepare(robot, poses, w_c, None, f_min, f_max, "pulley", AT)
    batch = prob.batch
    B = int(np.prod(batch)) if batch else 1
    AT = np.broadcast_to(prob.AT, (*batch, n, m)).reshape(B, n, m)
    w = np.broadcast_to(prob.w_c, (*batch, n)).reshape(B, n)
    lo = np.broadcast_to(prob.f_min, (*batch, m)).reshape(B, m)
    hi = np.broadcast_to(prob.f_max, (*batch, m)).reshape(B, m)
    scale = force_scale(lo, hi)
    pinv, N = pseudo_inverse_and_nullspace_qr(AT, RANK_TOL, "auto")
    pinv = np.broadcast_to(pinv, (B, m, n))
    N = np.broadcast_to(N, (B, m, rho))
    fp = np.einsum("bmn,bn->bm", pinv, w)

    def rebatch(x: np.ndarray, tail: tuple[int, ...] = ()) -> np.ndarray:
        return np.asarray(x).reshape(*batch, *tail)

    if method in ("exact", "slsqp", "cobyla", "cf", "icf", "cfee", "acfee"):
        if method in ("cf", "icf", "cfee", "acfee"):
            r = closed_form_forces(
                robot,
                None,
                rebatch(w, (n,)),
                rebatch(lo, (m,)),
                rebatch(hi, (m,)),
                improved=method in ("icf", "acfee"),
                energy_efficient=method in ("cfee", "acfee"),
                AT=rebatch(AT, (n, m)),
            )
        else:
            eta = opts.get("eta", 0.5)
            r = preload_forces(
                robot,
                None,
                rebatch(w, (n,)),
                eta,
                rebatch(lo, (m,)),
                rebatch(hi, (m,)),
                method=method,
                AT=rebatch(AT, (n, m)),
            )
        f = np.asarray(r.forces).reshape(-1, m)
        if f.shape[0] != B:  # eta may broadcast the batch: not supported through this API
            raise ModelError(f"force_distribution: method {method!r}: option eta must be a scalar")
        status = np.asarray(r.status).reshape(B)
    elif method == "minimax":
        _, f, t = minimax_forces(np.ascontiguousarray(N), fp, lo, hi)
        status = np.where(t <= ITER_RTOL * scale, "optimal", "infeasible")
    elif method in ("min_2norm", "p_norm"):
        p = float(opts.get("p", 2.0))
        if not np.isfinite(p) or p < 1.0:
            raise ModelError(f"force_distribution: method {method!r}: option p must be >= 1, got {p!r}")
        f, status = _pnorm(N, fp, lo, hi, p, scale)
    elif method == "puncture":
        f, status = _puncture(robot, AT, w, fp, N, lo, hi, scale)
    elif method == "dykstra":
        f, status = _dykstra(AT, pinv, w, lo, hi, scale, opts)
    elif method == "barycentre":
        f, status = _barycentre(N, fp, lo, hi, scale)
    else:  # weighted_sum
        f, status = _weighted_sum(N, fp, lo, hi, scale)
    status = np.asarray(status, dtype="<U10")
    if rho == 0:  # the distribution is unique: a violation proves infeasibility
        status = np.where(status == "violated", "infeasible", status)
    return _finish(robot, method, f, status, AT, pinv, w, lo, hi, scale, batch)


def _finish(robot, method, f, status, AT, pinv, w, lo, hi, scale, batch) -> DistributionResult:
    """Polish onto ``A^T f = w_c``, check equilibrium and limits, demote dishonest flags, build the result."""
    f = np.array(f, dtype=float)
    if not np.all(np.isfinite(f)):
        raise RuntimeError(
            f"force_distribution: method {method!r} produced non-finite forces (internal error)"
        )
    f = f - np.einsum("bmn,bn->bm", pinv, np.einsum("bnm,bm->bn", AT, f) - w)
    res = np.abs(np.einsum("bnm,bm->bn", AT, f) - w).max(axis=-1)
    eq_scale = np.maximum(1.0, np.maximum(np.abs(w).max(-1), np.abs(AT).max((-1, -2)) * np.abs(f).max(-1)))
    rtol = FEAS_RTOL if method in _DIRECT else ITER_RTOL
    tol = rtol * scale
    dist = np.minimum(f - lo, hi - f)
    margin = dist.min(axis=-1)
    ok = (margin >= -tol) & (res <= EQ_RTOL * eq_scale)
    claimed = np.isin(status, ("optimal", "feasible"))
    status = np.where(claimed & ~ok, "violated", status)
    status = np.where(~claimed & ok & (status != "infeasible"), "feasible", status)
    # a proven "infeasible" whose forces nonetheless hold the limits is a contradiction: trust the check
    status = np.where((status == "infeasible") & ok, "feasible", status)
    feasible = np.isin(status, ("optimal", "feasible"))
    total = f.shape[0]
    bad = np.flatnonzero(~feasible)
    if bad.size == 0:
        msg = f"{method}: " + ("feasible" if not batch else f"all {total} distributions feasible")
        if total:
            msg += f" (smallest margin {margin.min():.6g} N)"
    else:
        k = bad[np.argmin(margin[bad])]
        who = robot.cable_label(int(np.argmin(dist[k])))
        where = f" at batch index {tuple(int(i) for i in np.unravel_index(k, batch))}" if batch else ""
        kinds = "/".join(sorted(set(status[bad].tolist())))
        head = f"{method}: {bad.size} of {total} distributions " if batch else f"{method}: "
        msg = f"{head}{kinds}; smallest margin {margin[k]:.6g} N ({who}){where}"
        if res[k] > EQ_RTOL * eq_scale[k]:
            msg += f", equilibrium residual {res[k]:.3g}"
    return DistributionResult(
        forces=f.reshape(*batch, f.shape[-1]),
        feasible=_sc(feasible.reshape(batch)),
        margin=_sc(margin.reshape(batch)),
        status=_sc(status.reshape(batch)),
        message=msg,
        method=method,
        tol=float(tol),
        residual=_sc(res.reshape(batch)),
    )


def _pnorm(N, fp, lo, hi, p, scale):
    B, m, rho = N.shape
    sol = project_preload(np.ascontiguousarray(N), fp, np.zeros((B, m)), lo, hi)
    f = np.array(sol.forces)
    status = np.where(sol.status == 0, "optimal", np.where(sol.status == 1, "infeasible", "violated"))
    if p == 2.0 or rho == 0:
        return f, status
    _, f0, t = minimax_forces(np.ascontiguousarray(N), fp, lo, hi)
    f = f0.copy()
    status = np.where(t <= ITER_RTOL * scale, "feasible", "infeasible")
    for b in np.flatnonzero(t <= ITER_RTOL * scale):
        Nb, fb, fs = N[b], fp[b], np.maximum(np.abs(f0[b]).max(), 1.0)

        def fun(lam, Nb=Nb, fb=fb, fs=fs):
            g = (fb + Nb @ lam) / fs
            return float(np.sum(np.abs(g) ** p))

        def jac(lam, Nb=Nb, fb=fb, fs=fs):
            g = (fb + Nb @ lam) / fs
            return Nb.T @ (p * np.sign(g) * np.abs(g) ** (p - 1.0)) / fs

        cons = [
            {
                "type": "ineq",
                "fun": lambda lam, Nb=Nb, fb=fb, h=hi[b]: h - fb - Nb @ lam,
                "jac": lambda lam, Nb=Nb: -Nb,
            },
            {
                "type": "ineq",
                "fun": lambda lam, Nb=Nb, fb=fb, lw=lo[b]: fb + Nb @ lam - lw,
                "jac": lambda lam, Nb=Nb: Nb,
            },
        ]
        lam0 = Nb.T @ (f0[b] - fb)
        r = minimize(
            fun, lam0, jac=jac, constraints=cons, method="SLSQP", options={"maxiter": 500, "ftol": 1e-12}
        )
        cand = fb + Nb @ r.x
        if np.all(np.isfinite(cand)) and np.max(np.maximum(cand - hi[b], lo[b] - cand)) <= ITER_RTOL * scale:
            f[b] = cand
            status[b] = "optimal" if r.success else "feasible"
    return f, status


def _puncture(robot, AT, w, fp, N, lo, hi, scale):
    """WireX's puncture: from ``f_p`` along the line through the target, the entry point into the box."""
    B = N.shape[0]
    icf = closed_form_forces(robot, None, w, lo, hi, improved=True, AT=AT)
    target = np.array(icf.forces)
    icf_ok = np.asarray(icf.feasible).reshape(B)
    _, f0, t = minimax_forces(np.ascontiguousarray(N), fp, lo, hi)
    exists = t <= ITER_RTOL * scale
    target = np.where((~icf_ok & exists)[:, None], f0, target)  # ICF failed: aim at the minimax point
    d = target - fp
    tiny = np.abs(d) <= 1e-15 * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(tiny, -np.inf, (lo - fp) / d)
        b = np.where(tiny, -np.inf, (hi - fp) / d)
    entry = np.minimum(a, b).max(axis=-1)  # every cable inside from here on (WireX: d_min.maxCoeff())
    s = np.clip(entry, 0.0, 1.0)  # s = 0: f_p itself is feasible; s <= 1: the target is feasible
    f = fp + s[:, None] * d
    status = np.where(exists, "feasible", "infeasible")
    return np.where(exists[:, None], f, f0), status


#: cap on the candidate vertices ``C(m, rho) 2^rho`` of the vertex-based methods
MAX_VERTEX_CANDIDATES = 200_000


def _vertex_sets(m: int, rho: int, method: str) -> tuple[np.ndarray, np.ndarray]:
    """Every choice of ``rho`` cables (``(K, rho)``) and of their bounds (``(2^rho, rho)``, 1 = upper)."""
    k = comb(m, rho) * 2**rho
    if k > MAX_VERTEX_CANDIDATES:
        raise ModelError(
            f"force_distribution: method {method!r} enumerates the C({m}, {rho}) 2^{rho} = {k} candidate "
            f"vertices of the feasible set; more than {MAX_VERTEX_CANDIDATES} (use 'minimax' or 'exact')"
        )
    cables = np.array(list(combinations(range(m), rho)), dtype=np.intp).reshape(-1, rho)
    upper = ((np.arange(2**rho)[:, None] >> np.arange(rho)) & 1).astype(bool)
    return cables, upper


def _vertices(Nb, fpb, lob, hib, tol, sets):
    """Vertices ``(V, rho)`` (nullspace coordinates) of ``{lam: lo <= f_p + N lam <= hi}``, no duplicates."""
    cables, upper = sets
    M = Nb[cables]  # (K, rho, rho)
    det = np.linalg.det(M)
    good = np.abs(det) > 1e-10
    M, cs = M[good], cables[good]
    bnd = np.where(upper[None], hib[cs][:, None, :], lob[cs][:, None, :]) - fpb[cs][:, None, :]  # (K, 2^r, r)
    lam = np.linalg.solve(M[:, None], bnd[..., None])[..., 0].reshape(-1, Nb.shape[1])
    f = fpb + lam @ Nb.T
    ok = np.all((f >= lob - tol) & (f <= hib + tol), axis=1)
    lam = lam[ok]
    if len(lam) == 0:
        return lam
    key = np.round(lam / max(tol, 1e-12) / 10.0)
    _, first = np.unique(key, axis=0, return_index=True)
    return lam[np.sort(first)]


def _barycentre(N, fp, lo, hi, scale):
    _, m, rho = N.shape
    _, f0, t = minimax_forces(np.ascontiguousarray(N), fp, lo, hi)
    f = f0.copy()
    status = np.where(t <= ITER_RTOL * scale, "feasible", "infeasible")
    tol = FEAS_RTOL * scale
    sets = _vertex_sets(m, rho, "barycentre")
    for b in np.flatnonzero(t <= ITER_RTOL * scale):
        v = _vertices(N[b], fp[b], lo[b], hi[b], tol, sets)
        if len(v) == 0:
            continue  # numerically degenerate: keep the minimax point
        c = v.mean(axis=0)
        v = v[np.argsort(np.arctan2(v[:, 1] - c[1], v[:, 0] - c[0]))]
        x, y = v[:, 0], v[:, 1]
        xs, ys = np.roll(x, -1), np.roll(y, -1)
        cross = x * ys - xs * y
        area = 0.5 * cross.sum()
        if len(v) >= 3 and abs(area) > 1e-12 * max(1.0, np.abs(v).max()) ** 2:
            c = np.array([((x + xs) * cross).sum(), ((y + ys) * cross).sum()]) / (6.0 * area)
        f[b] = fp[b] + N[b] @ c
        status[b] = "optimal"
    return f, status


def _weighted_sum(N, fp, lo, hi, scale):
    """WireX's ``getDistributionWeightedSum``: the mean of all vertices of the feasible set."""
    _, m, rho = N.shape
    _, f0, t = minimax_forces(np.ascontiguousarray(N), fp, lo, hi)
    f = f0.copy()
    status = np.where(t <= ITER_RTOL * scale, "feasible", "infeasible")
    if rho == 0:
        return f, status
    tol = FEAS_RTOL * scale
    sets = _vertex_sets(m, rho, "weighted_sum")
    for b in np.flatnonzero(t <= ITER_RTOL * scale):
        v = _vertices(N[b], fp[b], lo[b], hi[b], tol, sets)
        if len(v):
            f[b] = fp[b] + N[b] @ v.mean(axis=0)
            status[b] = "optimal"
    return f, status


def _dykstra(AT, pinv, w, lo, hi, scale, opts):
    max_iter = opts.get("max_iter", DYKSTRA_MAX_ITER)
    rtol = float(opts.get("rtol", DYKSTRA_RTOL))
    if isinstance(max_iter, bool) or int(max_iter) != max_iter or max_iter < 1:
        raise ModelError(
            f"force_distribution: method 'dykstra': max_iter must be a positive integer, got {max_iter!r}"
        )
    if not np.isfinite(rtol) or rtol <= 0:
        raise ModelError(f"force_distribution: method 'dykstra': rtol must be > 0, got {rtol!r}")

    def affine(x):
        return x - np.einsum("bmn,bn->bm", pinv, np.einsum("bnm,bm->bn", AT, x) - w)

    x = 0.5 * (lo + hi)
    p = np.zeros_like(x)
    q = np.zeros_like(x)
    active = np.ones(x.shape[0], dtype=bool)
    for _ in range(int(max_iter)):
        y = affine(
            x + p
        )  # affine set: correction p is not needed (Dykstra = von Neumann there) but kept general
        p = x + p - y
        xn = np.clip(y + q, lo, hi)
        q = y + q - xn
        change = np.abs(xn - x).max(-1)
        x = np.where(active[:, None], xn, x)
        active &= change > rtol * scale
        if not active.any():
            break
    f = affine(x)
    viol = np.maximum(f - hi, lo - f).max(-1)
    status = np.where(viol <= ITER_RTOL * scale, np.where(active, "feasible", "optimal"), "violated")
    return f, status
