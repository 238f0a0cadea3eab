"""Loop kernels of the exact preload solver: the readable plain-Python reference.

The compiled implementation is the C core (``core_c/cr_preload.c``, a line-by-line port, and
the batch loops of ``core_c/cr_batch.c``); these functions run where it is not available
(``backend="numpy"`` for rho >= 3, where no vectorised version exists) and serve as the
reference the tests compare it with.

Problem (DESIGN.md 3.3), with ``N`` (m x rho) orthonormal and ``f_p`` a
particular solution of ``A^T f = w_c``::

    minimise |f - f_ref|   over f = f_p + N lam
    subject to f_min <= f <= f_max

which is the Euclidean projection of ``lam_0 = N^T (f_ref - f_p)`` onto the
polytope ``{lam : f_min - f_p <= N lam <= f_max - f_p}``. Every constraint is
written ``g_k . lam <= h_k`` with ``k = 2 i`` (upper limit of cable ``i``,
``g = N_i``, ``h = f_max_i - f_p_i``) and ``k = 2 i + 1`` (lower limit,
``g = -N_i``, ``h = f_p_i - f_min_i``).

Kernels return a status code (0 optimal, 1 infeasible, 2 iteration limit) and
an iteration count, and write ``lam`` and ``f``. A result counts as feasible
only if the largest limit violation of ``f`` is at most ``tol`` (N). Pure
functions of their inputs; :mod:`cablerobot.statics._numpy_kernels` has the
vectorised numpy equivalents for rho <= 2.
"""

from __future__ import annotations

import math

import numpy as np

#: squared norm below which a constraint normal counts as zero
EPS_NORMAL = 1e-28
#: |det| / (|g_k| |g_l|) below which two constraint lines count as parallel
EPS_PARALLEL = 1e-12


def _violation(N, fp, lam, fmin, fmax, f):
    """Write ``f = fp + N lam`` and return the largest limit violation (may be negative)."""
    m, r = N.shape
    worst = -np.inf
    for i in range(m):
        s = fp[i]
        for j in range(r):
            s += N[i, j] * lam[j]
        f[i] = s
        v = max(s - fmax[i], fmin[i] - s)
        if v > worst:
            worst = v
    return worst


def _start(N, fp, fref, lam):
    m, r = N.shape
    for j in range(r):
        s = 0.0
        for i in range(m):
            s += N[i, j] * (fref[i] - fp[i])
        lam[j] = s


def _halfplane(N, fp, fmin, fmax, k):
    """Constraint ``k`` of the rho = 2 polygon as ``g . lam <= h``: even ``k`` the upper limit of
    cable ``k // 2``, odd ``k`` its lower limit. Returns ``(g0, g1, h)``."""
    i = k // 2
    if k % 2 == 0:
        return N[i, 0], N[i, 1], fmax[i] - fp[i]
    return -N[i, 0], -N[i, 1], fp[i] - fmin[i]


def _keep_nearest(N, fp, fmin, fmax, tol, lam, f, l0, l1, best, b0, b1):
    """``(best, b0, b1)`` updated with candidate ``lam`` if it is feasible and nearer to ``(l0, l1)``."""
    if _violation(N, fp, lam, fmin, fmax, f) <= tol:
        d = (lam[0] - l0) ** 2 + (lam[1] - l1) ** 2
        if d < best:
            return d, lam[0], lam[1]
    return best, b0, b1


def project_interval(N, fp, fref, fmin, fmax, tol, lam, f):
    """rho = 1: clip ``lam_0`` to the interval of admissible ``lam``."""
    m = N.shape[0]
    _start(N, fp, fref, lam)
    lo = -np.inf
    hi = np.inf
    for i in range(m):
        n = N[i, 0]
        if n * n <= EPS_NORMAL:
            continue
        b1 = (fmin[i] - fp[i]) / n
        b2 = (fmax[i] - fp[i]) / n
        if n < 0.0:
            b1, b2 = b2, b1
        lo = max(lo, b1)
        hi = min(hi, b2)
    if lo <= hi:
        lam[0] = min(max(lam[0], lo), hi)
    else:
        lam[0] = 0.5 * (lo + hi)
    v = _violation(N, fp, lam, fmin, fmax, f)
    return (0 if v <= tol else 1), 1


def project_polygon(N, fp, fref, fmin, fmax, tol, lam, f):
    """rho = 2: exact projection onto the polygon (interior, edges, then vertices).

    The projection lies in the relative interior of one face (interior, an
    edge or a vertex) and equals the projection of ``lam_0`` onto that face's
    affine hull; so it is the nearest feasible point among those candidates.
    An edge candidate from a constraint violated at ``lam_0`` satisfies the KKT
    conditions when feasible, so vertices are only examined if no edge works.
    """
    m = N.shape[0]
    _start(N, fp, fref, lam)
    l0 = lam[0]
    l1 = lam[1]
    if _violation(N, fp, lam, fmin, fmax, f) <= tol:
        return 0, 0
    best = np.inf
    b0 = 0.0
    b1 = 0.0
    for k in range(2 * m):
        g0, g1, h = _halfplane(N, fp, fmin, fmax, k)
        gg = g0 * g0 + g1 * g1
        s = g0 * l0 + g1 * l1 - h
        if s <= 0.0 or gg <= EPS_NORMAL:
            continue
        lam[0] = l0 - s / gg * g0
        lam[1] = l1 - s / gg * g1
        best, b0, b1 = _keep_nearest(N, fp, fmin, fmax, tol, lam, f, l0, l1, best, b0, b1)
    if best < np.inf:
        lam[0] = b0
        lam[1] = b1
        _violation(N, fp, lam, fmin, fmax, f)
        return 0, 1
    for k in range(2 * m):
        gk0, gk1, hk = _halfplane(N, fp, fmin, fmax, k)
        nk = math.sqrt(gk0 * gk0 + gk1 * gk1)
        for q in range(k + 1, 2 * m):
            if q // 2 == k // 2:
                continue
            gq0, gq1, hq = _halfplane(N, fp, fmin, fmax, q)
            det = gk0 * gq1 - gk1 * gq0
            nq = math.sqrt(gq0 * gq0 + gq1 * gq1)
            if abs(det) <= EPS_PARALLEL * nk * nq or det == 0.0:
                continue
            lam[0] = (hk * gq1 - gk1 * hq) / det
            lam[1] = (gk0 * hq - hk * gq0) / det
            best, b0, b1 = _keep_nearest(N, fp, fmin, fmax, tol, lam, f, l0, l1, best, b0, b1)
    if best < np.inf:
        lam[0] = b0
        lam[1] = b1
        _violation(N, fp, lam, fmin, fmax, f)
        return 0, 2
    lam[0] = l0
    lam[1] = l1
    _violation(N, fp, lam, fmin, fmax, f)
    return 1, 2


def project_dual(N, fp, fref, fmin, fmax, tol, lam, f, max_iter):
    """Any rho: Goldfarb-Idnani dual active-set method for ``H = I``.

    Starts at the unconstrained minimiser ``lam_0`` and adds the most violated
    constraint until all hold; a constraint whose normal lies in the span of
    the active normals while no multiplier can decrease proves infeasibility.
    Finite and exact (up to rounding); ``max_iter`` guards against cycling.
    """
    m, r = N.shape
    _start(N, fp, fref, lam)
    active = np.empty(r, dtype=np.int64)
    u = np.zeros(r)
    rr = np.zeros(r)
    z = np.zeros(r)
    npv = np.zeros(r)
    na = 0
    it = 0
    while it < max_iter:
        # most violated constraint
        worst = tol
        p = -1
        for i in range(m):
            s = fp[i]
            for j in range(r):
                s += N[i, j] * lam[j]
            if s - fmax[i] > worst:
                worst = s - fmax[i]
                p = 2 * i
            if fmin[i] - s > worst:
                worst = fmin[i] - s
                p = 2 * i + 1
        if p < 0:
            _violation(N, fp, lam, fmin, fmax, f)
            return 0, it
        ip = p // 2
        sp_sign = 1.0 if p % 2 == 0 else -1.0
        hp = fmax[ip] - fp[ip] if p % 2 == 0 else fp[ip] - fmin[ip]
        nn = 0.0
        for j in range(r):
            npv[j] = sp_sign * N[ip, j]
            nn += npv[j] * npv[j]
        up = 0.0
        added = False
        while not added:
            it += 1
            if it > max_iter:
                _violation(N, fp, lam, fmin, fmax, f)
                return 2, it
            # z = projection of n_p onto the complement of the active normals, rr = dual direction
            if na > 0:
                CA = np.empty((na, r))
                for a in range(na):
                    ia = active[a] // 2
                    sa = 1.0 if active[a] % 2 == 0 else -1.0
                    for j in range(r):
                        CA[a, j] = sa * N[ia, j]
                M = CA @ CA.T
                rhs = CA @ npv
                sol = np.linalg.solve(M, rhs)
                for a in range(na):
                    rr[a] = sol[a]
                for j in range(r):
                    s = npv[j]
                    for a in range(na):
                        s -= CA[a, j] * sol[a]
                    z[j] = s
            else:
                for j in range(r):
                    z[j] = npv[j]
            zz = 0.0
            for j in range(r):
                zz += z[j] * z[j]
            sp = -hp
            for j in range(r):
                sp += npv[j] * lam[j]
            t2 = np.inf
            # na < r: a full active set has no room for another constraint (z is zero to rounding
            # then; as the C core: without the guard a rounding-level z overran `active`)
            if zz > 1e-14 * nn and nn > EPS_NORMAL and na < r:
                t2 = max(sp, 0.0) / zz
            t1 = np.inf
            jdrop = -1
            for a in range(na):
                if rr[a] > 1e-14:
                    q = u[a] / rr[a]
                    if q < t1:
                        t1 = q
                        jdrop = a
            if t1 == np.inf and t2 == np.inf:
                _violation(N, fp, lam, fmin, fmax, f)
                return 1, it
            if t2 <= t1:
                for j in range(r):
                    lam[j] -= t2 * z[j]
                for a in range(na):
                    u[a] -= t2 * rr[a]
                up += t2
                active[na] = p
                u[na] = up
                na += 1
                added = True
            else:
                if t2 < np.inf:
                    for j in range(r):
                        lam[j] -= t1 * z[j]
                for a in range(na):
                    u[a] -= t1 * rr[a]
                up += t1
                for a in range(jdrop, na - 1):
                    active[a] = active[a + 1]
                    u[a] = u[a + 1]
                na -= 1
    _violation(N, fp, lam, fmin, fmax, f)
    return 2, it


def project_one(N, fp, fref, fmin, fmax, tol, lam, f, max_iter):
    """Dispatch on rho: interval, polygon or dual active set."""
    r = N.shape[1]
    if r == 1:
        return project_interval(N, fp, fref, fmin, fmax, tol, lam, f)
    if r == 2:
        return project_polygon(N, fp, fref, fmin, fmax, tol, lam, f)
    return project_dual(N, fp, fref, fmin, fmax, tol, lam, f, max_iter)


def project_batch(N, fp, fref, fmin, fmax, tol, max_iter, lam, f, status, iters):
    """:func:`project_one` over a flat batch (leading axis)."""
    for b in range(N.shape[0]):
        st, it = project_one(N[b], fp[b], fref[b], fmin[b], fmax[b], tol, lam[b], f[b], max_iter)
        status[b] = st
        iters[b] = it


def minimax_small(N, fp, fmin, fmax, lam, f):
    """rho <= 2: ``lam`` minimising the largest limit violation (vertex enumeration).

    The minimum of the convex piecewise-linear ``T(lam) = max_k (g_k . lam - h_k)``
    is attained where ``rho + 1`` pieces meet, so ``T`` is evaluated at every
    such point and the smallest value is taken. Returns ``T*``.
    """
    m, r = N.shape
    best = np.inf
    bl0 = 0.0
    bl1 = 0.0
    K = 2 * m
    if r == 1:
        for k in range(K):
            gk = (1.0 if k % 2 == 0 else -1.0) * N[k // 2, 0]
            hk = fmax[k // 2] - fp[k // 2] if k % 2 == 0 else fp[k // 2] - fmin[k // 2]
            for q in range(k + 1, K):
                gq = (1.0 if q % 2 == 0 else -1.0) * N[q // 2, 0]
                hq = fmax[q // 2] - fp[q // 2] if q % 2 == 0 else fp[q // 2] - fmin[q // 2]
                if gk == gq:
                    continue
                lam[0] = (hk - hq) / (gk - gq)
                t = _violation(N, fp, lam, fmin, fmax, f)
                if t < best:
                    best = t
                    bl0 = lam[0]
        lam[0] = bl0
    else:
        for k in range(K):
            sk = 1.0 if k % 2 == 0 else -1.0
            gk0 = sk * N[k // 2, 0]
            gk1 = sk * N[k // 2, 1]
            hk = fmax[k // 2] - fp[k // 2] if k % 2 == 0 else fp[k // 2] - fmin[k // 2]
            for q in range(k + 1, K):
                sq = 1.0 if q % 2 == 0 else -1.0
                a0 = gk0 - sq * N[q // 2, 0]
                a1 = gk1 - sq * N[q // 2, 1]
                hq = fmax[q // 2] - fp[q // 2] if q % 2 == 0 else fp[q // 2] - fmin[q // 2]
                c1 = hk - hq
                for s in range(q + 1, K):
                    ss = 1.0 if s % 2 == 0 else -1.0
                    b0 = gk0 - ss * N[s // 2, 0]
                    b1 = gk1 - ss * N[s // 2, 1]
                    hs = fmax[s // 2] - fp[s // 2] if s % 2 == 0 else fp[s // 2] - fmin[s // 2]
                    c2 = hk - hs
                    det = a0 * b1 - a1 * b0
                    if det == 0.0:
                        continue
                    lam[0] = (c1 * b1 - a1 * c2) / det
                    lam[1] = (a0 * c2 - c1 * b0) / det
                    t = _violation(N, fp, lam, fmin, fmax, f)
                    if t < best:
                        best = t
                        bl0 = lam[0]
                        bl1 = lam[1]
        lam[0] = bl0
        lam[1] = bl1
    return _violation(N, fp, lam, fmin, fmax, f)


def minimax_batch(N, fp, fmin, fmax, lam, f, tstar):
    """:func:`minimax_small` over a flat batch."""
    for b in range(N.shape[0]):
        tstar[b] = minimax_small(N[b], fp[b], fmin[b], fmax[b], lam[b], f[b])


def _householder_qr(AT, rank_tol, Q, W):
    """``A = AT^T = Q R`` (Householder, LAPACK's sign choice); ``W[:n]`` holds ``R``.

    Returns 0, or 1 if ``min |R_jj| <= rank_tol * max |R_jj|`` (rank deficient).
    """
    n, m = AT.shape
    for i in range(m):
        for j in range(n):
            W[i, j] = AT[j, i]
        for j in range(m):
            Q[i, j] = 1.0 if i == j else 0.0
    v = np.empty(m)
    for j in range(n):
        norm = 0.0
        for i in range(j, m):
            norm += W[i, j] * W[i, j]
        norm = math.sqrt(norm)
        if norm == 0.0:
            return 1
        alpha = -norm if W[j, j] >= 0.0 else norm
        for i in range(j, m):
            v[i] = W[i, j]
        v[j] -= alpha
        vv = 0.0
        for i in range(j, m):
            vv += v[i] * v[i]
        if vv == 0.0:
            continue
        for c in range(j, n):  # W <- H W
            s = 0.0
            for i in range(j, m):
                s += v[i] * W[i, c]
            s *= 2.0 / vv
            for i in range(j, m):
                W[i, c] -= s * v[i]
        for r in range(m):  # Q <- Q H
            s = 0.0
            for i in range(j, m):
                s += Q[r, i] * v[i]
            s *= 2.0 / vv
            for i in range(j, m):
                Q[r, i] -= s * v[i]
    dmax = 0.0
    dmin = np.inf
    for j in range(n):
        d = abs(W[j, j])
        dmax = max(dmax, d)
        dmin = min(dmin, d)
    if dmin <= rank_tol * dmax:
        return 1
    return 0


def _solve_rt(W, Q, w, n, m, fp):
    """``fp = Q_1 R^-T w`` (forward substitution with ``R^T``)."""
    y = np.empty(n)
    for j in range(n):
        s = w[j]
        for k in range(j):
            s -= W[k, j] * y[k]
        y[j] = s / W[j, j]
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += Q[i, j] * y[j]
        fp[i] = s


def qr_particular_nullspace(AT, w, rank_tol, N, fp):
    """Householder QR of ``A = AT^T``: orthonormal ``N = Q[:, n:]`` and ``fp = Q_1 R^-T w``.

    ``fp`` is the minimum-norm solution of ``A^T f = w``. Returns 0, or 1 if
    ``min |R_jj| <= rank_tol * max |R_jj|`` (rank deficient).
    """
    n, m = AT.shape
    Q = np.empty((m, m))
    W = np.empty((m, n))
    if _householder_qr(AT, rank_tol, Q, W) != 0:
        return 1
    _solve_rt(W, Q, w, n, m, fp)
    for i in range(m):
        for j in range(m - n):
            N[i, j] = Q[i, n + j]
    return 0


def qr_pinv_nullspace(AT, rank_tol, P, N):
    """``P = Q_1 R^-T`` (``= A^{T+}``, ``(m, n)``) and ``N = Q_2`` from one Householder QR.

    Returns 0, or 1 if rank deficient.
    """
    n, m = AT.shape
    Q = np.empty((m, m))
    W = np.empty((m, n))
    if _householder_qr(AT, rank_tol, Q, W) != 0:
        return 1
    e = np.zeros(n)
    col = np.empty(m)
    for c in range(n):
        e[:] = 0.0
        e[c] = 1.0
        _solve_rt(W, Q, e, n, m, col)
        for i in range(m):
            P[i, c] = col[i]
    for i in range(m):
        for j in range(m - n):
            N[i, j] = Q[i, n + j]
    return 0


def qr_pinv_nullspace_batch(AT, rank_tol, P, N, bad):
    """:func:`qr_pinv_nullspace` over a flat batch; ``bad[b] = 1`` marks rank deficiency."""
    for b in range(AT.shape[0]):
        bad[b] = qr_pinv_nullspace(AT[b], rank_tol, P[b], N[b])


def preload_chain(AT, w, fref, fmin, fmax, rank_tol, rtol, max_iter, N, fp, lam, f):
    """One pose: QR nullspace, particular solution and the exact projection.

    ``tol = rtol * max(1, |f_min|, |f_max|)``. Returns ``(status, iterations,
    violation)`` with status 3 for a rank-deficient ``A^T``; for an infeasible
    rho <= 2 problem ``f`` is the minimax distribution nearest ``f_ref``.
    """
    if qr_particular_nullspace(AT, w, rank_tol, N, fp) != 0:
        return 3, 0, np.inf
    scale = 1.0
    for i in range(fmin.shape[0]):
        scale = max(scale, abs(fmin[i]), abs(fmax[i]))
    tol = rtol * scale
    st, it = project_one(N, fp, fref, fmin, fmax, tol, lam, f, max_iter)
    if st == 1 and N.shape[1] <= 2:
        tstar = minimax_small(N, fp, fmin, fmax, lam, f)
        v = relaxed_projection(N, fp, fref, fmin, fmax, tstar, tol, max_iter, lam, f)
        return st, it, v
    return st, it, _violation(N, fp, lam, fmin, fmax, f)


def relaxed_projection(N, fp, fref, fmin, fmax, tstar, tol, max_iter, lam, f):
    """Among distributions whose largest violation is ``tstar``, the one nearest ``f_ref``.

    Projects onto the limits widened by ``tstar`` (plus ``tol``); ``lam`` on
    entry is a minimax solution and is kept if that projection fails.
    """
    m = fmin.shape[0]
    lo = np.empty(m)
    hi = np.empty(m)
    for i in range(m):
        lo[i] = fmin[i] - tstar - tol
        hi[i] = fmax[i] + tstar + tol
    lam2 = np.empty(lam.shape[0])
    f2 = np.empty(m)
    st, _ = project_one(N, fp, fref, lo, hi, tol, lam2, f2, max_iter)
    if st == 0:
        for j in range(lam.shape[0]):
            lam[j] = lam2[j]
    return _violation(N, fp, lam, fmin, fmax, f)


def relaxed_batch(N, fp, fref, fmin, fmax, tstar, tol, max_iter, lam, f, viol):
    """:func:`relaxed_projection` over a flat batch."""
    for b in range(N.shape[0]):
        viol[b] = relaxed_projection(
            N[b], fp[b], fref[b], fmin[b], fmax[b], tstar[b], tol, max_iter, lam[b], f[b]
        )


def balance_residual(AT, f, w):
    """``|A^T f - w|_inf``."""
    r = 0.0
    for k in range(AT.shape[0]):
        acc = -w[k]
        for i in range(AT.shape[1]):
            acc += AT[k, i] * f[i]
        r = max(r, abs(acc))
    return r


KERNELS = (
    "balance_residual",
    "_violation",
    "_halfplane",
    "_keep_nearest",
    "_start",
    "project_interval",
    "project_polygon",
    "project_dual",
    "project_one",
    "project_batch",
    "minimax_small",
    "minimax_batch",
    "_householder_qr",
    "_solve_rt",
    "qr_particular_nullspace",
    "qr_pinv_nullspace",
    "qr_pinv_nullspace_batch",
    "relaxed_projection",
    "relaxed_batch",
    "preload_chain",
)
PY_KERNELS = {name: globals()[name] for name in KERNELS}
