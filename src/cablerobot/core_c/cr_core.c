/* cr_core.c - workspace memory, argument checks, status texts and the per-cycle entry point. */
#include <math.h>
#include <stdint.h>

#include "cr_internal.h"

/* Buffer layout: doubles first (count below), then the int array. */
static size_t n_doubles(int m, int n)
{
    size_t M = (size_t)m, Nn = (size_t)n, R = (size_t)(m - n);
    return 3 * M + 3 * M + M + 9 * M  /* a, b, rp, RA */
           + M + Nn * M + M * R + M + R + M /* lengths, AT, N, fp, lam, f */
           + M * M + M * Nn + M + Nn       /* Q, W, v, y */
           + 4 * M                         /* fref, lo, hi, f2 */
           + 6 * R                         /* lam2, u, rr, z, npv, sol */
           + 2 * R * R;                    /* CA, M */
}

static int dims_ok(int m, int n)
{
    return n >= CR_MIN_DOF && n <= CR_MAX_DOF && m >= n && m <= CR_MAX_CABLES;
}

size_t cr_workspace_size(int m, int n)
{
    if (!dims_ok(m, n)) {
        return 0;
    }
    /* + alignment slack for an arbitrary mem pointer, + one int per possible active constraint */
    return n_doubles(m, n) * sizeof(double) + (size_t)(m - n + 1) * sizeof(int) + sizeof(double);
}

size_t cr_workspace_struct_size(void) { return sizeof(cr_workspace); }

int cr_pattern_dof(int pattern)
{
    switch (pattern) {
    case CR_PATTERN_3R3T:
        return 6;
    case CR_PATTERN_1R2T:
        return 3;
    case CR_PATTERN_3T:
        return 3;
    case CR_PATTERN_2T:
        return 2;
    default:
        return 0;
    }
}

int cr_all_finite(const double *x, int k)
{
    int i;
    for (i = 0; i < k; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

cr_status cr_finish(cr_info *info, cr_status st, int cable, int iterations, double violation,
                    double tolerance, double residual)
{
    if (info != NULL) {
        info->status = st;
        info->cable = cable;
        info->iterations = iterations;
        info->violation = violation;
        info->tolerance = tolerance;
        info->balance_residual = residual;
    }
    return st;
}

/* Carve k doubles from *cursor. */
static double *take(double **cursor, size_t k)
{
    double *p = *cursor;
    *cursor += k;
    return p;
}

cr_status cr_workspace_init(cr_workspace *ws, void *mem, size_t mem_size, const cr_robot *robot)
{
    int m, n, i, j, rho;
    size_t need, offset;
    unsigned char *raw;
    double *cur;
    static const int idx3r3t[6] = {0, 1, 2, 3, 4, 5};
    static const int idx1r2t[3] = {0, 1, 5};
    static const int idx3t[3] = {0, 1, 2};
    static const int idx2t[2] = {0, 1};
    const int *idx;

    if (ws == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    ws->initialised = 0;
    if (mem == NULL || robot == NULL || robot->frame_anchors == NULL || robot->platform_anchors == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    m = robot->m;
    n = cr_pattern_dof((int)robot->pattern);
    if (n == 0 || !dims_ok(m, n)) {
        return CR_INVALID_ARGUMENT;
    }
    need = cr_workspace_size(m, n);
    if (mem_size < need) {
        return CR_INVALID_ARGUMENT;
    }
    if (!cr_all_finite(robot->frame_anchors, 3 * m) || !cr_all_finite(robot->platform_anchors, 3 * m)) {
        return CR_INVALID_ARGUMENT;
    }
    if (robot->pulley_radii != NULL) {
        for (i = 0; i < m; ++i) {
            double r = robot->pulley_radii[i];
            if (!isfinite(r) || r < 0.0) {
                return CR_INVALID_ARGUMENT;
            }
            if (r > 0.0 && robot->pulley_rotations == NULL) {
                return CR_INVALID_ARGUMENT;
            }
        }
    }
    if (robot->pulley_rotations != NULL && !cr_all_finite(robot->pulley_rotations, 9 * m)) {
        return CR_INVALID_ARGUMENT;
    }
    rho = m - n;
    /* align the first double */
    raw = (unsigned char *)mem;
    offset = (size_t)((uintptr_t)mem % (uintptr_t)sizeof(double));
    cur = (double *)(void *)(raw + (offset == 0 ? 0 : sizeof(double) - offset));

    ws->m = m;
    ws->n = n;
    ws->rho = rho;
    ws->pattern = (int)robot->pattern;
    switch (robot->pattern) {
    case CR_PATTERN_3R3T:
        idx = idx3r3t;
        ws->pose_size = 6;
        break;
    case CR_PATTERN_1R2T:
        idx = idx1r2t;
        ws->pose_size = 3;
        break;
    case CR_PATTERN_3T:
        idx = idx3t;
        ws->pose_size = 3;
        break;
    default:
        idx = idx2t;
        ws->pose_size = 2;
        break;
    }
    for (i = 0; i < 6; ++i) {
        ws->pose_index[i] = i < ws->pose_size ? idx[i] : -1;
    }
    ws->settings.rank_tol = CR_RANK_TOL;
    ws->settings.feas_rtol = CR_FEAS_RTOL;
    ws->settings.balance_rtol = CR_BALANCE_RTOL;
    ws->settings.swivel_tol = CR_SWIVEL_TOL;
    ws->settings.anchor_tol = CR_ANCHOR_TOL;
    ws->settings.max_dual_iter = CR_DUAL_ITER_PER_CABLE * m;

    ws->a = take(&cur, 3 * (size_t)m);
    ws->b = take(&cur, 3 * (size_t)m);
    ws->rp = take(&cur, (size_t)m);
    ws->RA = take(&cur, 9 * (size_t)m);
    ws->lengths = take(&cur, (size_t)m);
    ws->AT = take(&cur, (size_t)n * (size_t)m);
    ws->N = take(&cur, (size_t)m * (size_t)rho);
    ws->fp = take(&cur, (size_t)m);
    ws->lam = take(&cur, (size_t)rho);
    ws->f = take(&cur, (size_t)m);
    ws->Q = take(&cur, (size_t)m * (size_t)m);
    ws->W = take(&cur, (size_t)m * (size_t)n);
    ws->v = take(&cur, (size_t)m);
    ws->y = take(&cur, (size_t)n);
    ws->fref = take(&cur, (size_t)m);
    ws->lo = take(&cur, (size_t)m);
    ws->hi = take(&cur, (size_t)m);
    ws->f2 = take(&cur, (size_t)m);
    ws->lam2 = take(&cur, (size_t)rho);
    ws->u = take(&cur, (size_t)rho);
    ws->rr = take(&cur, (size_t)rho);
    ws->z = take(&cur, (size_t)rho);
    ws->npv = take(&cur, (size_t)rho);
    ws->sol = take(&cur, (size_t)rho);
    ws->CA = take(&cur, (size_t)rho * (size_t)rho);
    ws->M = take(&cur, (size_t)rho * (size_t)rho);
    ws->active = (int *)(void *)cur;

    for (i = 0; i < 3 * m; ++i) {
        ws->a[i] = robot->frame_anchors[i];
        ws->b[i] = robot->platform_anchors[i];
    }
    for (i = 0; i < m; ++i) {
        ws->rp[i] = robot->pulley_radii != NULL ? robot->pulley_radii[i] : 0.0;
        for (j = 0; j < 9; ++j) {
            if (robot->pulley_rotations != NULL) {
                ws->RA[9 * i + j] = robot->pulley_rotations[9 * i + j];
            } else {
                ws->RA[9 * i + j] = (j % 4 == 0) ? 1.0 : 0.0;
            }
        }
        ws->lengths[i] = 0.0;
        ws->f[i] = 0.0;
    }
    for (i = 0; i < n * m; ++i) {
        ws->AT[i] = 0.0;
    }
    ws->initialised = CR_WS_MAGIC;
    return CR_OK;
}

cr_status cr_preload_cycle(cr_workspace *ws, const double pose[], const double w_c[], double eta,
                           const double f_min[], const double f_max[], double f_out[], cr_info *info)
{
    int i;
    cr_status st;
    if (ws == NULL || ws->initialised != CR_WS_MAGIC || f_min == NULL || f_max == NULL) {
        return cr_finish(info, CR_INVALID_ARGUMENT, -1, 0, 0.0, 0.0, 0.0);
    }
    if (!(eta >= 0.0 && eta <= 1.0)) {
        return cr_finish(info, CR_INVALID_ARGUMENT, -1, 0, 0.0, 0.0, 0.0);
    }
    st = cr_ik(ws, pose, NULL, NULL, info);
    if (st != CR_OK) {
        return st;
    }
    for (i = 0; i < ws->m; ++i) {
        ws->fref[i] = eta * f_max[i] + (1.0 - eta) * f_min[i];
    }
    return cr_preload(ws, ws->AT, w_c, ws->fref, f_min, f_max, f_out, info);
}

const char *cr_status_text(int status)
{
    switch (status) {
    case CR_OK:
        return "ok";
    case CR_INFEASIBLE:
        return "infeasible: no force distribution within the limits";
    case CR_ITERATION_CAP:
        return "active-set iteration cap reached";
    case CR_SINGULAR:
        return "singular pose: structure matrix rank deficient";
    case CR_POSE_ON_SWIVEL_AXIS:
        return "platform anchor lies on the pulley's swivel axis";
    case CR_POSE_INSIDE_PULLEY:
        return "platform anchor lies inside the pulley";
    case CR_POSE_AT_ANCHOR:
        return "platform anchor coincides with frame anchor";
    case CR_INVALID_ARGUMENT:
        return "invalid argument";
    default:
        return "unknown status";
    }
}
