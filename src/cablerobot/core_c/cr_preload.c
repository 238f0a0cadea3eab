/* cr_preload.c - QR nullspace, particular solution and the exact preload projection.
 *
 * A line-by-line port of src/cablerobot/statics/_loops.py (`_householder_qr`, `_solve_rt`,
 * `qr_particular_nullspace`, `project_interval`, `project_polygon`, `project_dual`,
 * `minimax_small`, `relaxed_projection`, `balance_residual`, `preload_chain`) plus rho = 0 from
 * statics/exact.py. Problem (DESIGN.md 3.3): with N (m x rho) orthonormal and f_p = A^{T+} w_c,
 *     minimise |f - f_ref| over f = f_p + N lam subject to f_min <= f <= f_max,
 * i.e. the Euclidean projection of lam_0 = N^T (f_ref - f_p) onto the polytope
 * {lam : f_min - f_p <= N lam <= f_max - f_p}. Constraint k = 2 i is the upper limit of cable i
 * (g = N_i, h = f_max_i - f_p_i), k = 2 i + 1 its lower limit (g = -N_i, h = f_p_i - f_min_i).
 * Arrays are row-major: N[i * rho + j], A^T[k * m + i], Q[i * m + j], W[i * n + j].
 */
#include <math.h>

#include "cr_internal.h"

/* f = fp + N lam, return the largest limit violation (negative = margin). */
static double violation(int m, int r, const double *N, const double *fp, const double *lam,
                        const double *fmin, const double *fmax, double *f)
{
    int i, j;
    double worst = -HUGE_VAL;
    for (i = 0; i < m; ++i) {
        double s = fp[i], v;
        for (j = 0; j < r; ++j) {
            s += N[i * r + j] * lam[j];
        }
        f[i] = s;
        v = (s - fmax[i]) > (fmin[i] - s) ? (s - fmax[i]) : (fmin[i] - s);
        if (v > worst) {
            worst = v;
        }
    }
    return worst;
}

/* violation() without writing f, returning as soon as the largest violation reaches cap (then the
 * candidate cannot improve on cap; a value below cap is the exact violation, as violation()). */
static double violation_capped(int m, int r, const double *N, const double *fp, const double *lam,
                               const double *fmin, const double *fmax, double cap)
{
    int i, j;
    double worst = -HUGE_VAL;
    for (i = 0; i < m; ++i) {
        double s = fp[i], v;
        for (j = 0; j < r; ++j) {
            s += N[i * r + j] * lam[j];
        }
        v = (s - fmax[i]) > (fmin[i] - s) ? (s - fmax[i]) : (fmin[i] - s);
        if (v > worst) {
            worst = v;
            if (worst >= cap) {
                return worst;
            }
        }
    }
    return worst;
}

/* lam = N^T (fref - fp) */
static void start(int m, int r, const double *N, const double *fp, const double *fref, double *lam)
{
    int i, j;
    for (j = 0; j < r; ++j) {
        double s = 0.0;
        for (i = 0; i < m; ++i) {
            s += N[i * r + j] * (fref[i] - fp[i]);
        }
        lam[j] = s;
    }
}

/* Constraint k of the rho = 2 polygon as g . lam <= h. */
static void halfplane(const double *N, const double *fp, const double *fmin, const double *fmax, int k,
                      double *g0, double *g1, double *h)
{
    int i = k / 2;
    if (k % 2 == 0) {
        *g0 = N[2 * i];
        *g1 = N[2 * i + 1];
        *h = fmax[i] - fp[i];
    } else {
        *g0 = -N[2 * i];
        *g1 = -N[2 * i + 1];
        *h = fp[i] - fmin[i];
    }
}

/* rho = 1: clip lam_0 to the admissible interval. Status 0 / 1, iterations 1. */
static int project_interval(int m, const double *N, const double *fp, const double *fref,
                            const double *fmin, const double *fmax, double tol, double *lam, double *f,
                            int *iters)
{
    int i;
    double lo = -HUGE_VAL, hi = HUGE_VAL, v;
    start(m, 1, N, fp, fref, lam);
    for (i = 0; i < m; ++i) {
        double nn = N[i], b1, b2;
        if (nn * nn <= CR_EPS_NORMAL) {
            continue;
        }
        b1 = (fmin[i] - fp[i]) / nn;
        b2 = (fmax[i] - fp[i]) / nn;
        if (nn < 0.0) {
            double t = b1;
            b1 = b2;
            b2 = t;
        }
        if (b1 > lo) {
            lo = b1;
        }
        if (b2 < hi) {
            hi = b2;
        }
    }
    if (lo <= hi) {
        double x = lam[0];
        if (lo > x) {
            x = lo;
        }
        if (hi < x) {
            x = hi;
        }
        lam[0] = x;
    } else {
        lam[0] = 0.5 * (lo + hi);
    }
    v = violation(m, 1, N, fp, lam, fmin, fmax, f);
    *iters = 1;
    return v <= tol ? 0 : 1;
}

/* Keep lam as the best candidate if it is feasible and nearer to (l0, l1). */
static void keep_nearest(int m, const double *N, const double *fp, const double *fmin, const double *fmax,
                         double tol, const double *lam, double *f, double l0, double l1, double *best,
                         double *b0, double *b1)
{
    if (violation(m, 2, N, fp, lam, fmin, fmax, f) <= tol) {
        double d = (lam[0] - l0) * (lam[0] - l0) + (lam[1] - l1) * (lam[1] - l1);
        if (d < *best) {
            *best = d;
            *b0 = lam[0];
            *b1 = lam[1];
        }
    }
}

/* rho = 2: exact projection onto the polygon (interior, edges, then vertices). */
static int project_polygon(int m, const double *N, const double *fp, const double *fref,
                           const double *fmin, const double *fmax, double tol, double *lam, double *f,
                           int *iters)
{
    int k, q;
    double l0, l1, best = HUGE_VAL, b0 = 0.0, b1 = 0.0;
    start(m, 2, N, fp, fref, lam);
    l0 = lam[0];
    l1 = lam[1];
    if (violation(m, 2, N, fp, lam, fmin, fmax, f) <= tol) {
        *iters = 0;
        return 0;
    }
    for (k = 0; k < 2 * m; ++k) {
        double g0, g1, h, gg, s;
        halfplane(N, fp, fmin, fmax, k, &g0, &g1, &h);
        gg = g0 * g0 + g1 * g1;
        s = g0 * l0 + g1 * l1 - h;
        if (s <= 0.0 || gg <= CR_EPS_NORMAL) {
            continue;
        }
        lam[0] = l0 - s / gg * g0;
        lam[1] = l1 - s / gg * g1;
        keep_nearest(m, N, fp, fmin, fmax, tol, lam, f, l0, l1, &best, &b0, &b1);
    }
    if (best < HUGE_VAL) {
        lam[0] = b0;
        lam[1] = b1;
        violation(m, 2, N, fp, lam, fmin, fmax, f);
        *iters = 1;
        return 0;
    }
    for (k = 0; k < 2 * m; ++k) {
        double gk0, gk1, hk, nk;
        halfplane(N, fp, fmin, fmax, k, &gk0, &gk1, &hk);
        nk = sqrt(gk0 * gk0 + gk1 * gk1);
        for (q = k + 1; q < 2 * m; ++q) {
            double gq0, gq1, hq, det, nq;
            if (q / 2 == k / 2) {
                continue;
            }
            halfplane(N, fp, fmin, fmax, q, &gq0, &gq1, &hq);
            det = gk0 * gq1 - gk1 * gq0;
            nq = sqrt(gq0 * gq0 + gq1 * gq1);
            if (fabs(det) <= CR_EPS_PARALLEL * nk * nq || det == 0.0) {
                continue;
            }
            lam[0] = (hk * gq1 - gk1 * hq) / det;
            lam[1] = (gk0 * hq - hk * gq0) / det;
            keep_nearest(m, N, fp, fmin, fmax, tol, lam, f, l0, l1, &best, &b0, &b1);
        }
    }
    *iters = 2;
    if (best < HUGE_VAL) {
        lam[0] = b0;
        lam[1] = b1;
        violation(m, 2, N, fp, lam, fmin, fmax, f);
        return 0;
    }
    lam[0] = l0;
    lam[1] = l1;
    violation(m, 2, N, fp, lam, fmin, fmax, f);
    return 1;
}

/* Solve M x = x in place (k x k, row-major, Gaussian elimination with partial pivoting, as LAPACK
 * gesv). Returns 0, or 1 on an exactly singular M. */
static int solve_small(int k, double *M, double *x)
{
    int c, r, j, piv;
    for (c = 0; c < k; ++c) {
        double best = fabs(M[c * k + c]);
        piv = c;
        for (r = c + 1; r < k; ++r) {
            if (fabs(M[r * k + c]) > best) {
                best = fabs(M[r * k + c]);
                piv = r;
            }
        }
        if (best == 0.0) {
            return 1;
        }
        if (piv != c) {
            double t;
            for (j = 0; j < k; ++j) {
                t = M[c * k + j];
                M[c * k + j] = M[piv * k + j];
                M[piv * k + j] = t;
            }
            t = x[c];
            x[c] = x[piv];
            x[piv] = t;
        }
        for (r = c + 1; r < k; ++r) {
            double l = M[r * k + c] / M[c * k + c];
            for (j = c; j < k; ++j) {
                M[r * k + j] -= l * M[c * k + j];
            }
            x[r] -= l * x[c];
        }
    }
    for (c = k - 1; c >= 0; --c) {
        double s = x[c];
        for (j = c + 1; j < k; ++j) {
            s -= M[c * k + j] * x[j];
        }
        x[c] = s / M[c * k + c];
    }
    return 0;
}

/* Any rho: Goldfarb-Idnani dual active set for H = I, at most max_iter steps.
 * Status 0 optimal, 1 infeasible (proven), 2 iteration cap (or a singular active-set system). */
static int project_dual(cr_workspace *ws, const double *N, const double *fp, const double *fref,
                        const double *fmin, const double *fmax, double tol, double *lam, double *f,
                        int max_iter, int *iters)
{
    const int m = ws->m, r = ws->rho;
    int *active = ws->active;
    double *u = ws->u, *rr = ws->rr, *z = ws->z, *npv = ws->npv, *CA = ws->CA, *M = ws->M, *sol = ws->sol;
    int na = 0, it = 0, i, j, a, c;
    start(m, r, N, fp, fref, lam);
    for (j = 0; j < r; ++j) {
        u[j] = 0.0;
        rr[j] = 0.0;
        z[j] = 0.0;
        npv[j] = 0.0;
    }
    while (it < max_iter) {
        double worst = tol, hp, nn, up, sp_sign;
        int p = -1, ip, added;
        /* most violated constraint */
        for (i = 0; i < m; ++i) {
            double s = fp[i];
            for (j = 0; j < r; ++j) {
                s += N[i * r + j] * lam[j];
            }
            if (s - fmax[i] > worst) {
                worst = s - fmax[i];
                p = 2 * i;
            }
            if (fmin[i] - s > worst) {
                worst = fmin[i] - s;
                p = 2 * i + 1;
            }
        }
        if (p < 0) {
            violation(m, r, N, fp, lam, fmin, fmax, f);
            *iters = it;
            return 0;
        }
        ip = p / 2;
        sp_sign = (p % 2 == 0) ? 1.0 : -1.0;
        hp = (p % 2 == 0) ? fmax[ip] - fp[ip] : fp[ip] - fmin[ip];
        nn = 0.0;
        for (j = 0; j < r; ++j) {
            npv[j] = sp_sign * N[ip * r + j];
            nn += npv[j] * npv[j];
        }
        up = 0.0;
        added = 0;
        /* bounded: every pass increments it, and it > max_iter returns */
        while (!added) {
            double zz, sp, t1, t2;
            int jdrop;
            ++it;
            if (it > max_iter) {
                violation(m, r, N, fp, lam, fmin, fmax, f);
                *iters = it;
                return 2;
            }
            /* z = projection of n_p onto the complement of the active normals, rr = dual direction */
            if (na > 0) {
                for (a = 0; a < na; ++a) {
                    int ia = active[a] / 2;
                    double sa = (active[a] % 2 == 0) ? 1.0 : -1.0;
                    for (j = 0; j < r; ++j) {
                        CA[a * r + j] = sa * N[ia * r + j];
                    }
                }
                for (a = 0; a < na; ++a) {
                    double s2 = 0.0;
                    for (c = 0; c < na; ++c) {
                        double s = 0.0;
                        for (j = 0; j < r; ++j) {
                            s += CA[a * r + j] * CA[c * r + j];
                        }
                        M[a * na + c] = s;
                    }
                    for (j = 0; j < r; ++j) {
                        s2 += CA[a * r + j] * npv[j];
                    }
                    sol[a] = s2;
                }
                if (solve_small(na, M, sol) != 0) {
                    violation(m, r, N, fp, lam, fmin, fmax, f);
                    *iters = it;
                    return 2;
                }
                for (a = 0; a < na; ++a) {
                    rr[a] = sol[a];
                }
                for (j = 0; j < r; ++j) {
                    double s = npv[j];
                    for (a = 0; a < na; ++a) {
                        s -= CA[a * r + j] * sol[a];
                    }
                    z[j] = s;
                }
            } else {
                for (j = 0; j < r; ++j) {
                    z[j] = npv[j];
                }
            }
            zz = 0.0;
            for (j = 0; j < r; ++j) {
                zz += z[j] * z[j];
            }
            sp = -hp;
            for (j = 0; j < r; ++j) {
                sp += npv[j] * lam[j];
            }
            t2 = HUGE_VAL;
            /* na < r: a full active set has no room (z is then zero to rounding anyway) */
            if (zz > 1e-14 * nn && nn > CR_EPS_NORMAL && na < r) {
                t2 = (sp > 0.0 ? sp : 0.0) / zz;
            }
            t1 = HUGE_VAL;
            jdrop = -1;
            for (a = 0; a < na; ++a) {
                if (rr[a] > 1e-14) {
                    double q = u[a] / rr[a];
                    if (q < t1) {
                        t1 = q;
                        jdrop = a;
                    }
                }
            }
            if (t1 == HUGE_VAL && t2 == HUGE_VAL) {
                violation(m, r, N, fp, lam, fmin, fmax, f);
                *iters = it;
                return 1;
            }
            if (t2 <= t1) {
                for (j = 0; j < r; ++j) {
                    lam[j] -= t2 * z[j];
                }
                for (a = 0; a < na; ++a) {
                    u[a] -= t2 * rr[a];
                }
                up += t2;
                active[na] = p;
                u[na] = up;
                ++na;
                added = 1;
            } else {
                if (t2 < HUGE_VAL) {
                    for (j = 0; j < r; ++j) {
                        lam[j] -= t1 * z[j];
                    }
                }
                for (a = 0; a < na; ++a) {
                    u[a] -= t1 * rr[a];
                }
                up += t1;
                for (a = jdrop; a < na - 1; ++a) {
                    active[a] = active[a + 1];
                    u[a] = u[a + 1];
                }
                --na;
            }
            if (!cr_all_finite(lam, r) || !cr_all_finite(u, na)) {
                /* numerical breakdown on a nearly dependent active set: no answer, restart point */
                start(m, r, N, fp, fref, lam);
                violation(m, r, N, fp, lam, fmin, fmax, f);
                *iters = it;
                return 2;
            }
        }
    }
    violation(m, r, N, fp, lam, fmin, fmax, f);
    *iters = it;
    return 2;
}

static int project_one(cr_workspace *ws, const double *fref, const double *fmin, const double *fmax,
                       double tol, double *lam, double *f, int *iters)
{
    const int m = ws->m, r = ws->rho;
    int max_iter = ws->settings.max_dual_iter;
    if (max_iter < 1) {
        max_iter = 1;
    }
    if (max_iter > CR_MAX_DUAL_ITER) {
        max_iter = CR_MAX_DUAL_ITER;
    }
    if (r == 1) {
        return project_interval(m, ws->N, ws->fp, fref, fmin, fmax, tol, lam, f, iters);
    }
    if (r == 2) {
        return project_polygon(m, ws->N, ws->fp, fref, fmin, fmax, tol, lam, f, iters);
    }
    return project_dual(ws, ws->N, ws->fp, fref, fmin, fmax, tol, lam, f, max_iter, iters);
}

/* rho <= 2: lam minimising the largest violation T(lam) = max_k (g_k . lam - h_k) by evaluating T
 * where rho + 1 pieces meet. Returns T*. */
static double minimax_small(int m, int r, const double *N, const double *fp, const double *fmin,
                            const double *fmax, double seed, double *lam, double *f)
{
    /* constraint k: g_k . lam - h_k <= t (k even: f_i <= f_max_i, k odd: f_i >= f_min_i, i = k / 2);
     * tabulated once (sign flips are exact, so the numbers are those of the untabulated form) */
    double g0[2 * CR_MAX_CABLES], g1[2 * CR_MAX_CABLES], h[2 * CR_MAX_CABLES];
    const int K = 2 * m;
    int k, q, s;
    double best = seed, bl0 = 0.0, bl1 = 0.0;
    for (k = 0; k < K; ++k) {
        double sk = k % 2 == 0 ? 1.0 : -1.0;
        g0[k] = sk * N[r * (k / 2)];
        g1[k] = r == 2 ? sk * N[2 * (k / 2) + 1] : 0.0;
        h[k] = k % 2 == 0 ? fmax[k / 2] - fp[k / 2] : fp[k / 2] - fmin[k / 2];
    }
    if (r == 1) {
        for (k = 0; k < K; ++k) {
            for (q = k + 1; q < K; ++q) {
                double t;
                if (g0[k] == g0[q]) {
                    continue;
                }
                lam[0] = (h[k] - h[q]) / (g0[k] - g0[q]);
                t = violation_capped(m, 1, N, fp, lam, fmin, fmax, best);
                if (t < best) {
                    best = t;
                    bl0 = lam[0];
                }
            }
        }
        lam[0] = bl0;
    } else {
        for (k = 0; k < K; ++k) {
            const double gk0 = g0[k], gk1 = g1[k], hk = h[k];
            for (q = k + 1; q < K; ++q) {
                const double a0 = gk0 - g0[q], a1 = gk1 - g1[q], c1 = hk - h[q];
                for (s = q + 1; s < K; ++s) {
                    double b0 = gk0 - g0[s], b1 = gk1 - g1[s];
                    double c2 = hk - h[s], det = a0 * b1 - a1 * b0, t;
                    if (det == 0.0) {
                        continue;
                    }
                    lam[0] = (c1 * b1 - a1 * c2) / det;
                    lam[1] = (a0 * c2 - c1 * b0) / det;
                    t = violation_capped(m, 2, N, fp, lam, fmin, fmax, best);
                    if (t < best) {
                        best = t;
                        bl0 = lam[0];
                        bl1 = lam[1];
                    }
                }
            }
        }
        lam[0] = bl0;
        lam[1] = bl1;
    }
    return violation(m, r, N, fp, lam, fmin, fmax, f);
}

/* Among distributions whose largest violation is tstar, the one nearest f_ref (limits widened by
 * tstar + tol); lam (a minimax solution) is kept if that projection fails. Returns the violation. */
static double relaxed_projection(cr_workspace *ws, const double *fref, const double *fmin,
                                 const double *fmax, double tstar, double tol, double *lam, double *f)
{
    const int m = ws->m, r = ws->rho;
    int i, j, it;
    for (i = 0; i < m; ++i) {
        ws->lo[i] = fmin[i] - tstar - tol;
        ws->hi[i] = fmax[i] + tstar + tol;
    }
    if (project_one(ws, fref, ws->lo, ws->hi, tol, ws->lam2, ws->f2, &it) == 0) {
        for (j = 0; j < r; ++j) {
            lam[j] = ws->lam2[j];
        }
    }
    return violation(m, r, ws->N, ws->fp, lam, fmin, fmax, f);
}

/* s_k = g_k . lam - h_k of constraint k (2 i: upper limit of cable i, 2 i + 1: lower) */
static double slack_row(const double *N, const double *fp, const double *fmin, const double *fmax, int r, int k,
                        const double *lam)
{
    int i = k / 2, j;
    double s = 0.0;
    for (j = 0; j < r; ++j) {
        s += N[i * r + j] * lam[j];
    }
    return k % 2 == 0 ? s - (fmax[i] - fp[i]) : -s - (fp[i] - fmin[i]);
}

/* a_k . a_l with a_k = (g_k, -1) (the LP's constraint normals in (lam, t)) */
static double normal_dot(const double *N, int r, int k, int l)
{
    int j;
    double s = 0.0;
    for (j = 0; j < r; ++j) {
        s += N[(k / 2) * r + j] * N[(l / 2) * r + j];
    }
    return ((k % 2) == (l % 2) ? s : -s) + 1.0;
}

/* rho >= 3, infeasible: the least largest violation t* = min t subject to g_k . lam - t <= h_k
 * (the LP statics/exact.py solves with HiGHS) by a primal active-set (simplex) method in the
 * rho + 1 unknowns (lam, t), Bland's rule against cycling, at most CR_MINIMAX_STEPS_PER_CABLE m
 * steps. Starts at lam (in/out: a minimax solution on success) with t = its violation. Scratch:
 * Q (Gram matrix, (rho + 1)^2 <= m^2), lo (direction), hi (multipliers), f2, v. Returns 0 and
 * writes *tstar (the violation of the final lam), or 1 (cap, or a singular working set). */
static int minimax_lp(cr_workspace *ws, const double *fmin, const double *fmax, double *lam, double *tstar)
{
    const int m = ws->m, r = ws->rho, K = 2 * m, cap = CR_MINIMAX_STEPS_PER_CABLE * ws->m;
    const double *N = ws->N, *fp = ws->fp;
    double *G = ws->Q, *d = ws->lo, *y = ws->hi, t = -HUGE_VAL;
    int work[CR_MAX_REDUNDANCY + 1], inw[2 * CR_MAX_CABLES];
    int q = 0, k, j, l, it, kmax = 0;
    for (k = 0; k < K; ++k) {
        double s = slack_row(N, fp, fmin, fmax, r, k, lam);
        inw[k] = 0;
        if (s > t) {
            t = s;
            kmax = k;
        }
    }
    work[q++] = kmax;
    inw[kmax] = 1;
    for (it = 0; it < cap; ++it) {
        double dd = 0.0, dt;
        /* Gram matrix of the working set and y = (A_W A_W^T)^-1 A_W c (A_W c = -1 for every row) */
        for (j = 0; j < q; ++j) {
            for (l = 0; l < q; ++l) {
                G[j * q + l] = normal_dot(N, r, work[j], work[l]);
            }
            y[j] = -1.0;
        }
        if (q <= r) {
            if (solve_small(q, G, y) != 0) {
                return 1;
            }
            /* d = -(c - A_W^T y): the steepest descent of t within the working set */
            dt = -1.0;
            for (j = 0; j < r; ++j) {
                d[j] = 0.0;
            }
            for (l = 0; l < q; ++l) {
                const int i = work[l] / 2;
                const double sg = work[l] % 2 == 0 ? 1.0 : -1.0;
                for (j = 0; j < r; ++j) {
                    d[j] += y[l] * sg * N[i * r + j];
                }
                dt -= y[l];
            }
            for (j = 0; j < r; ++j) {
                dd += d[j] * d[j];
            }
            dd += dt * dt;
        } else {
            dt = 0.0;
        }
        if (q <= r && dd > 1e-24) {
            double best = HUGE_VAL, dn = sqrt(dd);
            int kin = -1;
            for (k = 0; k < K; ++k) { /* ratio test (the smallest index on ties: Bland) */
                double ad, a, sk;
                if (inw[k]) {
                    continue;
                }
                ad = -dt;
                for (j = 0; j < r; ++j) {
                    ad += (k % 2 == 0 ? 1.0 : -1.0) * N[(k / 2) * r + j] * d[j];
                }
                if (!(ad > 1e-12 * dn)) {
                    continue;
                }
                sk = slack_row(N, fp, fmin, fmax, r, k, lam) - t; /* a_k . x - h_k <= 0 */
                a = (sk < 0.0 ? -sk : 0.0) / ad;
                if (a < best) {
                    best = a;
                    kin = k;
                }
            }
            if (kin < 0 || !isfinite(best)) {
                return 1; /* unbounded: impossible for this LP (each cable bounds both ways) */
            }
            for (j = 0; j < r; ++j) {
                lam[j] += best * d[j];
            }
            t += best * dt;
            work[q++] = kin;
            inw[kin] = 1;
            continue;
        }
        /* stationary in the working set: multipliers mu of c + A_W^T mu = 0, A_W A_W^T mu = 1 */
        {
            double big = 0.0;
            int jdrop = -1;
            for (j = 0; j < q; ++j) {
                for (l = 0; l < q; ++l) {
                    G[j * q + l] = normal_dot(N, r, work[j], work[l]);
                }
                y[j] = 1.0;
            }
            if (solve_small(q, G, y) != 0) {
                return 1;
            }
            for (j = 0; j < q; ++j) {
                big = fabs(y[j]) > big ? fabs(y[j]) : big;
            }
            for (j = 0; j < q; ++j) { /* Bland: the smallest constraint index with mu < 0 */
                if (y[j] < -1e-12 * (1.0 + big) && (jdrop < 0 || work[j] < work[jdrop])) {
                    jdrop = j;
                }
            }
            if (jdrop < 0) { /* optimal */
                if (q == r + 1) { /* the vertex from its r + 1 equations (no drift of the steps) */
                    for (j = 0; j < q; ++j) {
                        const int kk = work[j], i = kk / 2;
                        const double sg = kk % 2 == 0 ? 1.0 : -1.0;
                        for (l = 0; l < r; ++l) {
                            G[j * q + l] = sg * N[i * r + l];
                        }
                        G[j * q + r] = -1.0;
                        y[j] = kk % 2 == 0 ? fmax[i] - fp[i] : fp[i] - fmin[i];
                    }
                    if (solve_small(q, G, y) == 0 && cr_all_finite(y, q)) {
                        for (j = 0; j < r; ++j) {
                            lam[j] = y[j];
                        }
                    }
                }
                *tstar = violation(m, r, N, fp, lam, fmin, fmax, ws->f2);
                return isfinite(*tstar) ? 0 : 1;
            }
            inw[work[jdrop]] = 0;
            for (j = jdrop; j < q - 1; ++j) {
                work[j] = work[j + 1];
            }
            --q;
        }
    }
    return 1;
}

/* rho >= 3, infeasible: the least largest violation t* = min over lam of
 * max_i max(f_i - f_max_i, f_min_i - f_i) (the LP that statics/exact.py solves with HiGHS), by
 * bisection on t with the dual active set on the limits widened by t as the feasibility oracle
 * (tolerance CR_MINIMAX_TOL_SHARE tol). `hi` on entry is the violation of a known distribution
 * (t* <= hi); 0 is a lower bound (the problem is infeasible). A feasible answer lowers hi to the
 * violation it achieves, so hi stays an attained value, >= t*; an infeasible (or capped) one
 * raises lo. At most CR_MINIMAX_ITER steps; stops when hi - lo <= 2 CR_MINIMAX_TOL_SHARE tol.
 * Returns hi (t* to about 2 CR_MINIMAX_TOL_SHARE tol). Uses lo, hi, lam2, f2 of the workspace. */
static double minimax_bisect(cr_workspace *ws, const double *fref, const double *fmin, const double *fmax,
                             double tol, double hi)
{
    const int m = ws->m, r = ws->rho;
    const double tol_o = CR_MINIMAX_TOL_SHARE * tol;
    double lo = 0.0;
    int k, i, it;
    for (k = 0; k < CR_MINIMAX_ITER && hi - lo > 2.0 * tol_o; ++k) {
        double t = 0.5 * (lo + hi);
        for (i = 0; i < m; ++i) {
            ws->lo[i] = fmin[i] - t;
            ws->hi[i] = fmax[i] + t;
        }
        if (project_one(ws, fref, ws->lo, ws->hi, tol_o, ws->lam2, ws->f2, &it) == 0) {
            double v = violation(m, r, ws->N, ws->fp, ws->lam2, fmin, fmax, ws->f2);
            if (!(v < hi)) {
                break; /* no progress (rounding at the solution) */
            }
            hi = v;
        } else {
            lo = t;
        }
    }
    return hi;
}

/* A = AT^T = Q R (Householder, LAPACK's sign choice); W[:n] holds R. Returns 0, or 1 if
 * min |R_jj| <= rank_tol max |R_jj|. */
static int householder_qr(int n, int m, const double *AT, double rank_tol, double *Q, double *W, double *v)
{
    int i, j, c, r;
    double dmax = 0.0, dmin = HUGE_VAL;
    for (i = 0; i < m; ++i) {
        for (j = 0; j < n; ++j) {
            W[i * n + j] = AT[j * m + i];
        }
        for (j = 0; j < m; ++j) {
            Q[i * m + j] = i == j ? 1.0 : 0.0;
        }
    }
    for (j = 0; j < n; ++j) {
        double norm = 0.0, alpha, vv;
        for (i = j; i < m; ++i) {
            norm += W[i * n + j] * W[i * n + j];
        }
        norm = sqrt(norm);
        if (norm == 0.0) {
            return 1;
        }
        alpha = W[j * n + j] >= 0.0 ? -norm : norm;
        for (i = j; i < m; ++i) {
            v[i] = W[i * n + j];
        }
        v[j] -= alpha;
        vv = 0.0;
        for (i = j; i < m; ++i) {
            vv += v[i] * v[i];
        }
        if (vv == 0.0) {
            continue;
        }
        for (c = j; c < n; ++c) { /* W <- H W */
            double s = 0.0;
            for (i = j; i < m; ++i) {
                s += v[i] * W[i * n + c];
            }
            s *= 2.0 / vv;
            for (i = j; i < m; ++i) {
                W[i * n + c] -= s * v[i];
            }
        }
        for (r = 0; r < m; ++r) { /* Q <- Q H */
            double s = 0.0;
            for (i = j; i < m; ++i) {
                s += Q[r * m + i] * v[i];
            }
            s *= 2.0 / vv;
            for (i = j; i < m; ++i) {
                Q[r * m + i] -= s * v[i];
            }
        }
    }
    for (j = 0; j < n; ++j) {
        double d = fabs(W[j * n + j]);
        if (d > dmax) {
            dmax = d;
        }
        if (d < dmin) {
            dmin = d;
        }
    }
    return dmin <= rank_tol * dmax ? 1 : 0;
}

/* fp = Q_1 R^-T w (forward substitution with R^T). */
static void solve_rt(int n, int m, const double *W, const double *Q, const double *w, double *y, double *fp)
{
    int i, j, k;
    for (j = 0; j < n; ++j) {
        double s = w[j];
        for (k = 0; k < j; ++k) {
            s -= W[k * n + j] * y[k];
        }
        y[j] = s / W[j * n + j];
    }
    for (i = 0; i < m; ++i) {
        double s = 0.0;
        for (j = 0; j < n; ++j) {
            s += Q[i * m + j] * y[j];
        }
        fp[i] = s;
    }
}

/* |A^T f - w|_inf */
static double balance_residual(int n, int m, const double *AT, const double *f, const double *w)
{
    int k, i;
    double res = 0.0;
    for (k = 0; k < n; ++k) {
        double acc = -w[k];
        for (i = 0; i < m; ++i) {
            acc += AT[k * m + i] * f[i];
        }
        if (fabs(acc) > res) {
            res = fabs(acc);
        }
    }
    return res;
}

cr_status cr_preload(cr_workspace *ws, const double AT[], const double w_c[], const double f_ref[],
                     const double f_min[], const double f_max[], double f_out[], cr_info *info)
{
    int m, n, r, i, j, st, it = 0;
    double scale = 1.0, tol, viol, res, wmax = 0.0, fmax_abs = 0.0;
    if (ws == NULL || ws->initialised != CR_WS_MAGIC || AT == NULL || w_c == NULL || f_ref == NULL ||
        f_min == NULL || f_max == NULL || f_out == NULL) {
        return cr_finish(info, CR_INVALID_ARGUMENT, -1, 0, 0.0, 0.0, 0.0);
    }
    m = ws->m;
    n = ws->n;
    r = ws->rho;
    for (i = 0; i < m; ++i) {
        if (!isfinite(f_min[i]) || !isfinite(f_max[i]) || !(f_min[i] < f_max[i])) {
            return cr_finish(info, CR_INVALID_ARGUMENT, i, 0, 0.0, 0.0, 0.0);
        }
        if (fabs(f_min[i]) > scale) {
            scale = fabs(f_min[i]);
        }
        if (fabs(f_max[i]) > scale) {
            scale = fabs(f_max[i]);
        }
        if (fabs(f_max[i]) > fmax_abs) {
            fmax_abs = fabs(f_max[i]);
        }
    }
    if (!cr_all_finite(AT, n * m) || !cr_all_finite(w_c, n) || !cr_all_finite(f_ref, m)) {
        return cr_finish(info, CR_INVALID_ARGUMENT, -1, 0, 0.0, 0.0, 0.0);
    }
    tol = ws->settings.feas_rtol * scale;
    if (AT != ws->AT) {
        for (i = 0; i < n * m; ++i) {
            ws->AT[i] = AT[i];
        }
    }
    if (householder_qr(n, m, ws->AT, ws->settings.rank_tol, ws->Q, ws->W, ws->v) != 0) {
        return cr_finish(info, CR_SINGULAR, -1, 0, 0.0, tol, 0.0);
    }
    solve_rt(n, m, ws->W, ws->Q, w_c, ws->y, ws->fp);
    for (i = 0; i < m; ++i) {
        for (j = 0; j < r; ++j) {
            ws->N[i * r + j] = ws->Q[i * m + n + j];
        }
    }
    if (r == 0) { /* m = n: the unique distribution A^{-T} w_c */
        viol = violation(m, 0, ws->N, ws->fp, ws->lam, f_min, f_max, ws->f);
        st = viol > tol ? 1 : 0;
    } else {
        st = project_one(ws, f_ref, f_min, f_max, tol, ws->lam, ws->f, &it);
        if (st == 1 && r <= 2) {
            /* the iterate at the proof of infeasibility bounds the minimax from above: candidates
             * above it are cut early; the first vertex of least violation is the same as from +inf */
            double v0 = violation(m, r, ws->N, ws->fp, ws->lam, f_min, f_max, ws->f);
            double tstar = minimax_small(m, r, ws->N, ws->fp, f_min, f_max, v0 + 1e-9 * (1.0 + fabs(v0)),
                                         ws->lam, ws->f);
            viol = relaxed_projection(ws, f_ref, f_min, f_max, tstar, tol, ws->lam, ws->f);
        } else {
            viol = violation(m, r, ws->N, ws->fp, ws->lam, f_min, f_max, ws->f);
            if (st == 1 || st == 2) {
                /* rho >= 3, infeasible or capped (as statics/exact.py project_preload treats both):
                 * start from the better of the iterate and the unconstrained optimum
                 * lam_0 = N^T (f_ref - f_p) (an upper bound of t*), then the least violation t*
                 * (simplex; bisection should it fail) and, as for rho <= 2, the distribution nearest
                 * f_ref among those violating the limits by at most t* (+ tol) */
                double v0, tstar;
                start(m, r, ws->N, ws->fp, f_ref, ws->lam2);
                v0 = violation(m, r, ws->N, ws->fp, ws->lam2, f_min, f_max, ws->f2);
                if (v0 < viol) {
                    for (j = 0; j < r; ++j) {
                        ws->lam[j] = ws->lam2[j];
                    }
                    viol = violation(m, r, ws->N, ws->fp, ws->lam, f_min, f_max, ws->f);
                }
                for (j = 0; j < r; ++j) {
                    ws->lam2[j] = ws->lam[j];
                }
                if (minimax_lp(ws, f_min, f_max, ws->lam2, &tstar) == 0 && tstar <= viol) {
                    for (j = 0; j < r; ++j) {
                        ws->lam[j] = ws->lam2[j]; /* a minimax solution (kept if the next step fails) */
                    }
                } else { /* not expected: bisection with the dual active set as the oracle */
                    tstar = minimax_bisect(ws, f_ref, f_min, f_max, tol, viol);
                }
                viol = relaxed_projection(ws, f_ref, f_min, f_max, tstar, tol, ws->lam, ws->f);
            }
        }
    }
    res = balance_residual(n, m, ws->AT, ws->f, w_c);
    if (!cr_all_finite(ws->f, m) || !isfinite(res)) { /* last line of defence: never a NaN out */
        return cr_finish(info, CR_SINGULAR, -1, it, 0.0, tol, 0.0);
    }
    if (res > ws->settings.balance_rtol) {
        for (i = 0; i < n; ++i) {
            if (fabs(w_c[i]) > wmax) {
                wmax = fabs(w_c[i]);
            }
        }
        if (res > ws->settings.balance_rtol * (1.0 + wmax + fmax_abs)) {
            return cr_finish(info, CR_SINGULAR, -1, it, viol, tol, res);
        }
    }
    for (i = 0; i < m; ++i) {
        f_out[i] = ws->f[i];
    }
    return cr_finish(info, (cr_status)st, -1, it, viol, tol, res);
}

/* ---- internal entry points of the batch kernels (cr_batch.c; declared in cr_internal.h) ------
 * New functions only: they call the static kernels above unchanged, on a given basis N (m x rho)
 * and particular solution fp (copied into ws->N, ws->fp, where the kernels read them). */

int cr_qr_pinv_nullspace_ws(cr_workspace *ws, const double AT[], double P[], double N[])
{
    const int m = ws->m, n = ws->n, r = ws->rho;
    int i, j, c;
    if (householder_qr(n, m, AT, ws->settings.rank_tol, ws->Q, ws->W, ws->v) != 0) {
        return 1;
    }
    for (c = 0; c < n; ++c) { /* column c of P = Q_1 R^-T e_c (ws->fref, ws->f2 as scratch) */
        for (j = 0; j < n; ++j) {
            ws->fref[j] = j == c ? 1.0 : 0.0;
        }
        solve_rt(n, m, ws->W, ws->Q, ws->fref, ws->y, ws->f2);
        for (i = 0; i < m; ++i) {
            P[i * n + c] = ws->f2[i];
        }
    }
    for (i = 0; i < m; ++i) {
        for (j = 0; j < r; ++j) {
            N[i * r + j] = ws->Q[i * m + n + j];
        }
    }
    return 0;
}

static void take_basis(cr_workspace *ws, const double N[], const double fp[])
{
    int i;
    for (i = 0; i < ws->m * ws->rho; ++i) {
        ws->N[i] = N[i];
    }
    for (i = 0; i < ws->m; ++i) {
        ws->fp[i] = fp[i];
    }
}

int cr_project_basis(cr_workspace *ws, const double N[], const double fp[], const double fref[],
                     const double fmin[], const double fmax[], double tol, double lam[], double f[],
                     int *iters)
{
    take_basis(ws, N, fp);
    return project_one(ws, fref, fmin, fmax, tol, lam, f, iters);
}

double cr_minimax_basis(cr_workspace *ws, const double N[], const double fp[], const double fmin[],
                        const double fmax[], double lam[], double f[])
{
    return minimax_small(ws->m, ws->rho, N, fp, fmin, fmax, HUGE_VAL, lam, f);
}

double cr_relaxed_basis(cr_workspace *ws, const double N[], const double fp[], const double fref[],
                        const double fmin[], const double fmax[], double tstar, double tol, double lam[],
                        double f[])
{
    take_basis(ws, N, fp);
    return relaxed_projection(ws, fref, fmin, fmax, tstar, tol, lam, f);
}

int cr_minimax_lp_basis(cr_workspace *ws, const double N[], const double fp[], const double fmin[],
                        const double fmax[], double lam[], double f[], double *tstar)
{
    int j;
    double t;
    take_basis(ws, N, fp);
    for (j = 0; j < ws->rho; ++j) {
        lam[j] = 0.0; /* start at f_p (any start is a feasible point of the LP in (lam, t)) */
    }
    if (minimax_lp(ws, fmin, fmax, lam, &t) != 0) {
        return 1;
    }
    *tstar = violation(ws->m, ws->rho, ws->N, ws->fp, lam, fmin, fmax, f);
    return 0;
}
