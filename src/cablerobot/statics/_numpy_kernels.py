"""Vectorised numpy versions of the rho <= 2 kernels of :mod:`cablerobot.statics._loops`.

Same candidates in the same order, so the same results to rounding (and the
same as the C core's ``cr_batch_project`` / ``cr_batch_minimax``); used without
the compiled core (or with ``backend="numpy"``). rho >= 3 runs the loop kernel
as plain Python (slow, exact).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from cablerobot.statics._loops import EPS_NORMAL, EPS_PARALLEL

__all__ = ["minimax_batch_numpy", "project_batch_numpy", "violation"]


def violation(N: np.ndarray, fp: np.ndarray, lam: np.ndarray, fmin: np.ndarray, fmax: np.ndarray):
    """Forces ``fp + N lam`` ``(..., m)`` and their largest limit violation ``(...)``."""
    f = fp + np.einsum("...mr,...r->...m", N, lam)
    return f, np.maximum(f - fmax, fmin - f).max(axis=-1)


def _constraints(N: np.ndarray, fp: np.ndarray, fmin: np.ndarray, fmax: np.ndarray):
    """``G (B, 2m, r)`` and ``H (B, 2m)`` with ``k = 2 i`` upper, ``2 i + 1`` lower."""
    B, m, r = N.shape
    G = np.empty((B, 2 * m, r))
    G[:, 0::2] = N
    G[:, 1::2] = -N
    H = np.empty((B, 2 * m))
    H[:, 0::2] = fmax - fp
    H[:, 1::2] = fp - fmin
    return G, H


@cache
def _pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    k, q = np.triu_indices(2 * m, 1)
    keep = (k // 2) != (q // 2)
    return k[keep], q[keep]


@cache
def _combos(K: int, size: int) -> np.ndarray:
    if size == 2:
        return np.stack(np.triu_indices(K, 1), axis=-1)
    idx = [(k, q, s) for k in range(K) for q in range(k + 1, K) for s in range(q + 1, K)]
    return np.array(idx, dtype=np.int64).reshape(-1, 3)


def _candidate_viol(N, fp, fmin, fmax, P):
    """Largest violation of candidates ``P (B, c, r)``."""
    f = fp[:, None, :] + np.einsum("bmr,bcr->bcm", N, P)
    return np.maximum(f - fmax[:, None, :], fmin[:, None, :] - f).max(axis=-1)


def _pick(P, dist, ok):
    d = np.where(ok, dist, np.inf)
    j = np.argmin(d, axis=1)
    found = np.isfinite(d[np.arange(len(j)), j])
    return P[np.arange(len(j)), j], found


def project_batch_numpy(N, fp, fref, fmin, fmax, tol):
    """Exact projection for a flat batch with rho = 1 or 2.

    Returns ``lam (B, r)``, ``f (B, m)``, ``status (B,)`` (0 optimal, 1
    infeasible) and ``iterations (B,)``.
    """
    B, m, r = N.shape
    lam0 = np.einsum("bmr,bm->br", N, fref - fp)
    lam = lam0.copy()
    iters = np.zeros(B, dtype=np.int64)
    status = np.zeros(B, dtype=np.int64)
    if r == 1:
        n = N[..., 0]
        big = n * n > EPS_NORMAL
        safe = np.where(big, n, 1.0)
        b1 = (fmin - fp) / safe
        b2 = (fmax - fp) / safe
        lo_b = np.where(n < 0, b2, b1)
        hi_b = np.where(n < 0, b1, b2)
        lo = np.where(big, lo_b, -np.inf).max(axis=1)
        hi = np.where(big, hi_b, np.inf).min(axis=1)
        ok = lo <= hi
        with np.errstate(invalid="ignore"):
            lam[:, 0] = np.where(ok, np.clip(lam0[:, 0], lo, np.where(ok, hi, lo)), 0.5 * (lo + hi))
        f, v = violation(N, fp, lam, fmin, fmax)
        status[v > tol] = 1
        iters[:] = 1
        return lam, f, status, iters
    if r != 2:
        raise ValueError(f"numpy projection kernel supports rho = 1 or 2, got {r}")
    _, v0 = violation(N, fp, lam0, fmin, fmax)
    todo = np.flatnonzero(v0 > tol)
    if todo.size:
        iters[todo] = 1
        Nt, fpt, fmint, fmaxt, l0 = N[todo], fp[todo], fmin[todo], fmax[todo], lam0[todo]
        G, H = _constraints(Nt, fpt, fmint, fmaxt)
        s = np.einsum("bkr,br->bk", G, l0) - H
        gg = np.einsum("bkr,bkr->bk", G, G)
        valid = (s > 0.0) & (gg > EPS_NORMAL)
        P = l0[:, None, :] - (np.where(valid, s / np.where(valid, gg, 1.0), 0.0))[..., None] * G
        ok = valid & (_candidate_viol(Nt, fpt, fmint, fmaxt, P) <= tol)
        dist = ((P - l0[:, None, :]) ** 2).sum(-1)
        best, found = _pick(P, dist, ok)
        lam[todo[found]] = best[found]
        rest = ~found
        if rest.any():
            sub = todo[rest]
            iters[sub] = 2
            Gs, Hs, l0s = G[rest], H[rest], l0[rest]
            k, q = _pairs(m)
            gk, gq, hk, hq = Gs[:, k], Gs[:, q], Hs[:, k], Hs[:, q]
            det = gk[..., 0] * gq[..., 1] - gk[..., 1] * gq[..., 0]
            nk = np.sqrt((gk**2).sum(-1))
            nq = np.sqrt((gq**2).sum(-1))
            good = (np.abs(det) > EPS_PARALLEL * nk * nq) & (det != 0.0)
            sdet = np.where(good, det, 1.0)
            P2 = np.stack(
                [(hk * gq[..., 1] - gk[..., 1] * hq) / sdet, (gk[..., 0] * hq - hk * gq[..., 0]) / sdet],
                axis=-1,
            )
            ok2 = good & (_candidate_viol(N[sub], fp[sub], fmin[sub], fmax[sub], P2) <= tol)
            dist2 = ((P2 - l0s[:, None, :]) ** 2).sum(-1)
            best2, found2 = _pick(P2, dist2, ok2)
            lam[sub[found2]] = best2[found2]
            status[sub[~found2]] = 1
    f, _ = violation(N, fp, lam, fmin, fmax)
    return lam, f, status, iters


def minimax_batch_numpy(N, fp, fmin, fmax):
    """rho <= 2: ``lam`` minimising the largest violation, by vertex enumeration.

    Returns ``lam (B, r)``, ``f (B, m)`` and ``tstar (B,)``.
    """
    B, m, r = N.shape
    G, H = _constraints(N, fp, fmin, fmax)
    C = _combos(2 * m, r + 1)
    if r == 1:
        gk, gq = G[:, C[:, 0], 0], G[:, C[:, 1], 0]
        good = gk != gq
        P = np.where(good, (H[:, C[:, 0]] - H[:, C[:, 1]]) / np.where(good, gk - gq, 1.0), 0.0)[..., None]
    elif r == 2:
        a = G[:, C[:, 0]] - G[:, C[:, 1]]
        b = G[:, C[:, 0]] - G[:, C[:, 2]]
        c1 = H[:, C[:, 0]] - H[:, C[:, 1]]
        c2 = H[:, C[:, 0]] - H[:, C[:, 2]]
        det = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
        good = det != 0.0
        sdet = np.where(good, det, 1.0)
        P = np.stack([(c1 * b[..., 1] - a[..., 1] * c2) / sdet, (a[..., 0] * c2 - c1 * b[..., 0]) / sdet], -1)
    else:
        raise ValueError(f"minimax vertex enumeration supports rho = 1 or 2, got {r}")
    T = np.where(good, _candidate_viol(N, fp, fmin, fmax, P), np.inf)
    j = np.argmin(T, axis=1)
    lam = P[np.arange(B), j]
    f, t = violation(N, fp, lam, fmin, fmax)
    return lam, f, t
