"""Exact preload force distribution on plain arrays (no robot object).

The robot-level :func:`cablerobot.preload_forces` and the 1 kHz controller
both call these. The problem (DESIGN.md 3.3) is the Euclidean projection of
``lam_0 = N^T (f_ref - f_p)`` onto ``{lam : f_min - f_p <= N lam <= f_max - f_p}``:

* rho = 1: clip to an interval; rho = 2: exact polygon projection (interior,
  edges, vertices); rho >= 3: Goldfarb-Idnani dual active-set method. All are
  exact (finite, no iteration tolerance).
* No distribution (empty polytope): the forces with the smallest largest limit
  violation ``t*`` (rho <= 2: vertex enumeration; rho >= 3: an LP, solved by
  the C core's simplex or, on the reference path, HiGHS), and among those the
  one nearest ``f_ref``.
* rho = 0 (``m = n``, no redundancy): the polytope is a point, ``f = f_p =
  A^{-T} w_c`` is the only distribution; optimal iff inside the limits, else
  (provably) infeasible. Routed around the compiled kernels (nothing to solve);
  ``f_ref`` has no effect.

Implementations: the compiled C core's batch kernels (``core_c/cr_batch.c``, through
:mod:`cablerobot.statics._cbatch`; one call per batch, looped in C) when it is available
(``backend="auto"`` or ``"c"``), else the Python reference: the vectorised numpy kernels of
:mod:`cablerobot.statics._numpy_kernels` for rho <= 2 and the plain-Python loops of
:mod:`cablerobot.statics._loops` for rho >= 3 (with HiGHS for the least-violation LP).

Feasibility tolerance: a distribution counts as feasible when no force lies
more than ``rtol * max(1, |f_min|, |f_max|)`` newtons outside its limits.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from cablerobot.kinematics.fast import Backend, resolve_backend
from cablerobot.statics import _cbatch, _loops
from cablerobot.statics._numpy_kernels import minimax_batch_numpy, project_batch_numpy
from cablerobot.statics.nullspace import (
    RANK_TOL,
    pseudo_inverse_and_nullspace_qr,
)

__all__ = [
    "FEAS_RTOL",
    "ExactPreload",
    "minimax_forces",
    "preload_exact",
    "project_preload",
]

#: default relative feasibility tolerance of the exact solver
FEAS_RTOL = 1e-9
#: relative residual of ``A^T f = w_c`` above which a single-pose QR-kernel answer is redone with the SVD
BALANCE_RTOL = 1e-9

#: the plain-Python reference kernels (rho >= 3 without the C core)
_PY = _loops.PY_KERNELS


class ExactPreload(NamedTuple):
    """Exact preload solution (batch shape ``...``; status codes below).

    Attributes
    ----------
    forces : (..., m) ndarray, N
        ``f_p + N lam``; satisfies ``A^T f = w_c`` in every case.
    lam : (..., rho) ndarray, N
        Nullspace coordinates in the basis ``N`` that was used.
    status : (...) ndarray of int
        0 optimal (feasible), 1 infeasible (``forces`` minimise the largest
        violation), 2 iteration limit of the active-set method (not expected).
    iterations : (...) ndarray of int
        0 interior solution, else active-set steps (polygon: 1 edge, 2 vertex).
    violation : (...) ndarray, N
        Largest limit violation of ``forces`` (<= tolerance when feasible;
        may be negative = the smallest distance to a limit).
    """

    forces: np.ndarray
    lam: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    violation: np.ndarray


def _tol(rtol: float, f_min: np.ndarray, f_max: np.ndarray) -> float:
    if not rtol >= 0.0:
        raise ValueError(f"rtol must be >= 0, got {rtol!r}")
    return float(rtol * max(1.0, np.abs(f_min).max(initial=0.0), np.abs(f_max).max(initial=0.0)))


def _minimax_lp(
    N: np.ndarray, fp: np.ndarray, fmin: np.ndarray, fmax: np.ndarray
) -> tuple[np.ndarray, float]:
    """``min t`` s.t. ``f_min - t <= f_p + N lam <= f_max + t`` (HiGHS), any rho."""
    from scipy.optimize import linprog

    m, r = N.shape
    A = np.block([[N, -np.ones((m, 1))], [-N, -np.ones((m, 1))]])
    b = np.concatenate([fmax - fp, fp - fmin])
    c = np.zeros(r + 1)
    c[-1] = 1.0
    res = linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * (r + 1), method="highs")
    if res.status != 0:
        raise RuntimeError(f"minimax LP failed: {res.message}")
    return res.x[:r], float(res.x[-1])


def minimax_forces(
    N: np.ndarray,
    f_p: np.ndarray,
    f_min: np.ndarray,
    f_max: np.ndarray,
    *,
    backend: Backend = "auto",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distribution ``f_p + N lam`` with the smallest largest limit violation.

    Parameters
    ----------
    N : (B, m, rho) ndarray
        Orthonormal nullspace bases (``rho = 0``: ``f_p`` is the only distribution).
    f_p, f_min, f_max : (B, m) ndarray, N
    backend : {"auto", "c", "numpy"}
        rho <= 2: vertex enumeration, in C (``cr_batch_minimax``) or its numpy reference;
        rho >= 3: the LP, by the C core's simplex (``cr_batch_minimax``) or HiGHS (reference,
        and where the simplex fails).

    Returns
    -------
    lam : (B, rho) ndarray
    forces : (B, m) ndarray, N
    tstar : (B,) ndarray, N
        Smallest achievable largest violation (negative: the largest margin).
    """
    B, m, r = N.shape
    if r == 0:  # no redundancy: the only distribution is f_p
        f = np.array(f_p, dtype=float)
        return np.empty((B, 0)), f, np.maximum(f - f_max, f_min - f).max(-1)
    use_c = resolve_backend(backend) == "c" and _cbatch.supports(m, m - r)
    if r <= 2:
        return _cbatch.minimax(N, f_p, f_min, f_max) if use_c else minimax_batch_numpy(N, f_p, f_min, f_max)
    if use_c:  # the core's simplex; HiGHS only where it fails (not expected)
        lam, _, t = _cbatch.minimax(N, f_p, f_min, f_max)
        todo = np.flatnonzero(~np.isfinite(t))
    else:
        lam, t, todo = np.empty((B, r)), np.empty(B), range(B)
    for b in todo:
        lam[b], t[b] = _minimax_lp(N[b], f_p[b], f_min[b], f_max[b])
    f = f_p + np.einsum("bmr,br->bm", N, lam)
    return lam, f, np.maximum(f - f_max, f_min - f).max(-1)


def _vec(x: Any, m: int) -> np.ndarray:
    """``x`` as a contiguous float64 ``(m,)`` array without copying when it already is one."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (m,) and x.flags.c_contiguous:
        return x
    return np.array(np.broadcast_to(np.asarray(x, dtype=np.float64), (m,)), order="C")


def _flat(*arrays: np.ndarray) -> list[np.ndarray]:
    """Contiguous, writeable float64 arrays (what the kernels write into / read through pointers)."""
    return [
        a if a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable else np.array(a, np.float64)
        for a in map(np.asarray, arrays)
    ]


def project_preload(
    N: np.ndarray,
    f_p: np.ndarray,
    f_ref: np.ndarray,
    f_min: np.ndarray,
    f_max: np.ndarray,
    *,
    rtol: float = FEAS_RTOL,
    backend: Backend = "auto",
    max_iter: int | None = None,
) -> ExactPreload:
    """Exact projection for given nullspace bases and particular solutions (batched).

    Parameters
    ----------
    N : (..., m, rho) array_like
        Orthonormal nullspace bases. ``rho = 0`` (``m = n``) is allowed: the
        result is ``f_p`` itself, status 0 iff it is inside the limits.
    f_p : (..., m) array_like, N
        Particular solutions of ``A^T f = w_c``.
    f_ref, f_min, f_max : (..., m) array_like, N
        Reference forces and limits (broadcast against the batch).
    rtol : float
        Relative feasibility tolerance (see module docstring).
    backend : {"auto", "c", "numpy"}
        ``"auto"``: the C core's batch kernels when available, else the Python reference
        (``"numba"``: deprecated alias of ``"auto"``).
    max_iter : int, optional
        Active-set step limit for rho >= 3 (default ``20 m``).

    Returns
    -------
    ExactPreload
    """
    N = np.asarray(N, dtype=float)
    m, r = N.shape[-2:]
    batch = np.broadcast_shapes(N.shape[:-2], *(np.shape(a)[:-1] for a in (f_p, f_ref, f_min, f_max)))
    B = int(np.prod(batch))
    Nf = np.broadcast_to(N, (*batch, m, r)).reshape(B, m, r)
    fp, fref, fmin, fmax = (
        np.broadcast_to(np.asarray(a, float), (*batch, m)).reshape(B, m) for a in (f_p, f_ref, f_min, f_max)
    )
    Nf, fp, fref, fmin, fmax = _flat(Nf, fp, fref, fmin, fmax)
    tol = _tol(rtol, fmin, fmax)
    max_iter = 20 * m if max_iter is None else int(max_iter)
    be = resolve_backend(backend)
    if r == 0:  # m = n: the polytope is the single point f_p (no kernel needed)
        viol = np.maximum(fp - fmax, fmin - fp).max(axis=-1, initial=-np.inf)
        return ExactPreload(
            fp.reshape(*batch, m),
            np.empty((*batch, 0)),
            (viol > tol).astype(np.int64).reshape(batch),
            np.zeros(batch, dtype=np.int64),
            viol.reshape(batch),
        )
    use_c = be == "c" and _cbatch.supports(m, m - r, max_iter)
    if use_c:
        lam, f, status, iters = _cbatch.project(Nf, fp, fref, fmin, fmax, tol, max_iter)
    elif r >= 3:
        lam, f = np.empty((B, r)), np.empty((B, m))
        status, iters = np.empty(B, dtype=np.int64), np.empty(B, dtype=np.int64)
        _PY["project_batch"](Nf, fp, fref, fmin, fmax, tol, max_iter, lam, f, status, iters)
    else:
        lam, f, status, iters = project_batch_numpy(Nf, fp, fref, fmin, fmax, tol)
    viol = np.maximum(f - fmax, fmin - f).max(axis=-1)
    bad = np.flatnonzero(status != 0)
    if bad.size:
        Nb, fpb, frb, lob, hib = Nf[bad], fp[bad], fref[bad], fmin[bad], fmax[bad]
        # the minimax problem does not depend on f_ref: solve it once per distinct problem
        # (e.g. once per pose for several eta)
        key = np.concatenate([Nb.reshape(bad.size, -1), fpb, lob, hib], axis=1)
        _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
        lam_u, _, t_u = minimax_forces(Nb[first], fpb[first], lob[first], hib[first],
                                       backend=be if use_c else "numpy")
        inv = inv.reshape(-1)
        lam_b, tstar = np.ascontiguousarray(lam_u[inv]), np.ascontiguousarray(t_u[inv])
        # among the minimax distributions, the one nearest f_ref
        if use_c:
            lam_b, f_b, vb = _cbatch.relaxed(Nb, fpb, frb, lob, hib, tstar, tol, max_iter, lam_b)
        elif r >= 3:
            f_b, vb = np.empty_like(fpb), np.empty(bad.size)
            _PY["relaxed_batch"](Nb, fpb, frb, lob, hib, tstar, tol, max_iter, lam_b, f_b, vb)
        else:
            lam2, _, st2, _ = project_batch_numpy(
                Nb, fpb, frb, lob - (tstar + tol)[:, None], hib + (tstar + tol)[:, None], tol
            )
            ok = st2 == 0
            lam_b[ok] = lam2[ok]
            f_b = fpb + np.einsum("bmr,br->bm", Nb, lam_b)
            vb = np.maximum(f_b - hib, lob - f_b).max(-1)
        lam[bad], f[bad], viol[bad] = lam_b, f_b, vb
    return ExactPreload(
        f.reshape(*batch, m),
        lam.reshape(*batch, r),
        status.reshape(batch),
        iters.reshape(batch),
        viol.reshape(batch),
    )


def preload_exact(
    AT: np.ndarray,
    w_c: np.ndarray,
    f_ref: np.ndarray,
    f_min: np.ndarray,
    f_max: np.ndarray,
    *,
    rank_tol: float = RANK_TOL,
    rtol: float = FEAS_RTOL,
    backend: Backend = "auto",
) -> ExactPreload:
    """Exact preload forces from ``A^T`` and ``w_c`` on plain arrays (control-loop API).

    One pose ``AT (n, m)`` runs the C core's fused ``cr_preload`` (Householder QR nullspace,
    particular solution, projection) when available; a batch ``(..., n, m)`` (or the numpy
    backend) uses the batched QR (:func:`pseudo_inverse_and_nullspace_qr`) and
    :func:`project_preload`. Both give the same result: a QR answer that misses
    ``A^T f = w_c`` by more than ``BALANCE_RTOL (1 + |w_c| + |f_max|)`` is redone on the batch
    path (whose SVD check raises or solves it), and an infeasible problem gets the least-violation
    distribution nearest ``f_ref`` (rho >= 3: the core's simplex for the LP that the reference
    solves with HiGHS). Inputs are not validated beyond shapes: the caller guarantees
    finite values and ``f_min < f_max`` (use :func:`cablerobot.preload_forces` for checked input).

    Parameters
    ----------
    AT : (n, m) or (..., n, m) array_like
    w_c : (n,) or (..., n) array_like
        Wrench the cables must exert (``A^T f = w_c``).
    f_ref, f_min, f_max : (m,) or (..., m) array_like, N
        Reference forces ``eta f_max + (1 - eta) f_min`` and limits.
    rank_tol : float
        Relative rank tolerance for ``A^T``.
    rtol : float
        Relative feasibility tolerance.
    backend : {"auto", "c", "numpy"}
        As :func:`project_preload`.

    Returns
    -------
    ExactPreload
        ``lam`` refers to the Householder-QR basis of ``ker A^T`` (see
        :func:`pseudo_inverse_and_nullspace_qr`); the forces do not depend on it.

    Raises
    ------
    PoseError
        If ``A^T`` is rank deficient.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, structure_matrix
    >>> robot = load_robot("copacabana")
    >>> AT = structure_matrix(robot, [0, 0, 1, 0, 0, 0])
    >>> w = np.array([0, 0, 13.9 * 9.81, 0, 0, 0])
    >>> sol = preload_exact(AT, w, np.full(8, 375.0), np.full(8, 50.0), np.full(8, 700.0))
    >>> int(sol.status), bool(np.allclose(AT @ sol.forces, w))
    (0, True)
    """
    AT = np.asarray(AT, dtype=np.float64)
    if (
        AT.ndim == 2
        and AT.shape[1] > AT.shape[0]  # m = n takes the batch path (a square solve, no projection)
        and np.ndim(w_c) == 1
        and np.ndim(f_ref) <= 1
        and np.ndim(f_min) <= 1
        and np.ndim(f_max) <= 1
    ):
        n, m = AT.shape
        if resolve_backend(backend) == "c" and _cbatch.supports(m, n):
            fref, fmin, fmax, wv = _vec(f_ref, m), _vec(f_min, m), _vec(f_max, m), _vec(w_c, n)
            st, it, v, f, lam = _cbatch.preload_one(AT if AT.flags.c_contiguous else np.ascontiguousarray(AT),
                                                    wv, fref, fmin, fmax, rank_tol, rtol, BALANCE_RTOL)
            if st <= 2:  # optimal, infeasible (least violation nearest f_ref, any rho) or capped
                return ExactPreload(f, lam, np.int64(st), np.int64(it), np.float64(v))
            # singular (rank, or a QR answer that misses the balance) or refused input: the batch path
            # raises the descriptive error or solves it with the SVD
            one = preload_exact(AT[None], wv[None], fref[None], fmin[None], fmax[None], rank_tol=rank_tol,
                                rtol=rtol, backend="numpy")
            return ExactPreload(*(x[0] for x in one))
    pinv, N = pseudo_inverse_and_nullspace_qr(AT, rank_tol, backend)
    fp = (pinv @ np.asarray(w_c, dtype=float)[..., None])[..., 0]
    return project_preload(N, fp, f_ref, f_min, f_max, rtol=rtol, backend=backend)
