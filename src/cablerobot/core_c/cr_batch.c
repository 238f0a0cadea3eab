/* cr_batch.c - batch kernels: the core's one-pose functions in a loop over B poses (cr_batch.h). */
#include <math.h>

#include "cr_batch.h"
#include "cr_internal.h"

/* 1 if ws is initialised and B is in range */
static int batch_ok(const cr_workspace *ws, long B)
{
    return ws != NULL && ws->initialised == CR_WS_MAGIC && B >= 0 && B <= CR_BATCH_MAX_POSES;
}

static void zero(double *x, long k)
{
    long i;
    for (i = 0; i < k; ++i) {
        x[i] = 0.0;
    }
}

long cr_batch_ik(cr_workspace *ws, long B, const double poses[], double lengths[], double AT[],
                 int status[], int cable[])
{
    long b, bad = 0;
    int m, n, ps;
    cr_info info;
    if (!batch_ok(ws, B) || poses == NULL || lengths == NULL || AT == NULL || status == NULL ||
        cable == NULL) {
        return -1;
    }
    m = ws->m;
    n = ws->n;
    ps = ws->pose_size;
    for (b = 0; b < B; ++b) {
        double *l = lengths + b * m, *at = AT + b * (long)n * m;
        cr_status st = cr_ik(ws, poses + b * ps, l, at, &info);
        status[b] = (int)st;
        cable[b] = st == CR_OK ? -1 : info.cable;
        if (st != CR_OK) {
            zero(l, m);
            zero(at, (long)n * m);
            ++bad;
        }
    }
    return bad;
}

long cr_batch_pinv_nullspace(cr_workspace *ws, long B, const double AT[], double rank_tol, double P[],
                             double N[], int bad[])
{
    long b, nbad = 0;
    int m, n, r;
    if (!batch_ok(ws, B) || AT == NULL || P == NULL || N == NULL || bad == NULL || !(rank_tol >= 0.0)) {
        return -1;
    }
    m = ws->m;
    n = ws->n;
    r = ws->rho;
    ws->settings.rank_tol = rank_tol;
    for (b = 0; b < B; ++b) {
        double *p = P + b * (long)m * n, *nb = N + b * (long)m * r;
        bad[b] = cr_qr_pinv_nullspace_ws(ws, AT + b * (long)n * m, p, nb);
        if (bad[b]) {
            zero(p, (long)m * n);
            zero(nb, (long)m * r);
            ++nbad;
        }
    }
    return nbad;
}

long cr_batch_project(cr_workspace *ws, long B, const double N[], const double fp[], const double f_ref[],
                      const double f_min[], const double f_max[], double tol, int max_iter, double lam[],
                      double f[], int status[], int iters[])
{
    long b, nbad = 0;
    int m, r;
    if (!batch_ok(ws, B) || ws->rho < 1 || N == NULL || fp == NULL || f_ref == NULL || f_min == NULL ||
        f_max == NULL || lam == NULL || f == NULL || status == NULL || iters == NULL || !(tol >= 0.0)) {
        return -1;
    }
    m = ws->m;
    r = ws->rho;
    ws->settings.max_dual_iter = max_iter;
    for (b = 0; b < B; ++b) {
        long o = b * m;
        status[b] = cr_project_basis(ws, N + b * (long)m * r, fp + o, f_ref + o, f_min + o, f_max + o, tol,
                                     lam + b * r, f + o, &iters[b]);
        nbad += status[b] != 0;
    }
    return nbad;
}

long cr_batch_minimax(cr_workspace *ws, long B, const double N[], const double fp[], const double f_min[],
                      const double f_max[], double lam[], double f[], double tstar[])
{
    long b, nbad = 0;
    int m, r;
    if (!batch_ok(ws, B) || ws->rho < 1 || N == NULL || fp == NULL || f_min == NULL || f_max == NULL ||
        lam == NULL || f == NULL || tstar == NULL) {
        return -1;
    }
    m = ws->m;
    r = ws->rho;
    for (b = 0; b < B; ++b) {
        long o = b * m;
        const double *nb = N + b * (long)m * r;
        if (r <= 2) {
            tstar[b] = cr_minimax_basis(ws, nb, fp + o, f_min + o, f_max + o, lam + b * r, f + o);
        } else if (cr_minimax_lp_basis(ws, nb, fp + o, f_min + o, f_max + o, lam + b * r, f + o, &tstar[b]) != 0) {
            int j;
            tstar[b] = HUGE_VAL;
            for (j = 0; j < r; ++j) {
                lam[b * r + j] = 0.0;
            }
            for (j = 0; j < m; ++j) {
                f[o + j] = 0.0;
            }
            ++nbad;
        }
    }
    return nbad;
}

long cr_batch_relaxed(cr_workspace *ws, long B, const double N[], const double fp[], const double f_ref[],
                      const double f_min[], const double f_max[], const double tstar[], double tol,
                      int max_iter, double lam[], double f[], double viol[])
{
    long b;
    int m, r;
    if (!batch_ok(ws, B) || ws->rho < 1 || N == NULL || fp == NULL || f_ref == NULL || f_min == NULL ||
        f_max == NULL || tstar == NULL || lam == NULL || f == NULL || viol == NULL || !(tol >= 0.0)) {
        return -1;
    }
    m = ws->m;
    r = ws->rho;
    ws->settings.max_dual_iter = max_iter;
    for (b = 0; b < B; ++b) {
        long o = b * m;
        viol[b] = cr_relaxed_basis(ws, N + b * (long)m * r, fp + o, f_ref + o, f_min + o, f_max + o, tstar[b],
                                   tol, lam + b * r, f + o);
    }
    return 0;
}

long cr_batch_preload(cr_workspace *ws, long B, const double AT[], const double w_c[], const double f_ref[],
                      const double f_min[], const double f_max[], double f[], int status[], int iters[],
                      double viol[])
{
    long b, nbad = 0;
    int m, n;
    cr_info info;
    if (!batch_ok(ws, B) || AT == NULL || w_c == NULL || f_ref == NULL || f_min == NULL || f_max == NULL ||
        f == NULL || status == NULL || iters == NULL || viol == NULL) {
        return -1;
    }
    m = ws->m;
    n = ws->n;
    for (b = 0; b < B; ++b) {
        long o = b * m;
        cr_status st = cr_preload(ws, AT + b * (long)n * m, w_c + b * n, f_ref + o, f_min + o, f_max + o,
                                  f + o, &info);
        status[b] = (int)st;
        iters[b] = info.iterations;
        viol[b] = info.violation;
        if (st != CR_OK && st != CR_INFEASIBLE && st != CR_ITERATION_CAP) {
            zero(f + o, m);
        }
        nbad += st != CR_OK;
    }
    return nbad;
}
