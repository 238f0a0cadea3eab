/* cr_harness.c - batch runners and a timing loop over the core's public API (tests, benchmarks). */
#define _POSIX_C_SOURCE 199309L
#include "cr_harness.h"

#include <math.h>
#include <stdlib.h>
#include <time.h>

void *crh_workspace(cr_workspace *ws, int m, int pattern, const double *a, const double *b,
                    const double *rp, const double *RA, int misalign, int *st)
{
    cr_robot robot;
    size_t size;
    unsigned char *block;
    robot.m = m;
    robot.pattern = (cr_pattern)pattern;
    robot.frame_anchors = a;
    robot.platform_anchors = b;
    robot.pulley_radii = rp;
    robot.pulley_rotations = RA;
    size = cr_workspace_size(m, cr_pattern_dof(pattern));
    if (size == 0) {
        *st = CR_INVALID_ARGUMENT;
        return NULL;
    }
    block = (unsigned char *)malloc(size + (size_t)misalign);
    if (block == NULL) {
        *st = CR_INVALID_ARGUMENT;
        return NULL;
    }
    *st = (int)cr_workspace_init(ws, block + misalign, size, &robot);
    if (*st != CR_OK) {
        free(block);
        return NULL;
    }
    return block;
}

int crh_run_cycles(int m, int pattern, const double *a, const double *b, const double *rp,
                   const double *RA, int count, const double *poses, const double *wc, const double *eta,
                   const double *fmin, const double *fmax, double *lengths, double *AT, double *f,
                   double *viol, double *resid, int *status, int *cable, int *iters)
{
    cr_workspace ws;
    cr_info info;
    int st, k, i, n, ps;
    void *block = crh_workspace(&ws, m, pattern, a, b, rp, RA, 1, &st);
    if (block == NULL) {
        return st;
    }
    n = ws.n;
    ps = ws.pose_size;
    for (k = 0; k < count; ++k) {
        double *fk = f + (size_t)k * m;
        for (i = 0; i < m; ++i) {
            fk[i] = NAN;
        }
        st = (int)cr_preload_cycle(&ws, poses + (size_t)k * ps, wc + (size_t)k * n, eta[k],
                                   fmin + (size_t)k * m, fmax + (size_t)k * m, fk, &info);
        status[k] = st;
        cable[k] = info.cable;
        iters[k] = info.iterations;
        viol[k] = info.violation;
        resid[k] = info.balance_residual;
        for (i = 0; i < m; ++i) {
            lengths[(size_t)k * m + i] = st < CR_POSE_ON_SWIVEL_AXIS ? ws.lengths[i] : NAN;
        }
        for (i = 0; i < n * m; ++i) {
            AT[(size_t)k * n * m + i] = st < CR_POSE_ON_SWIVEL_AXIS ? ws.AT[i] : NAN;
        }
    }
    free(block);
    return 0;
}

int crh_run_preload(int m, int pattern, const double *a, const double *b, const double *rp,
                    const double *RA, int count, const double *AT, const double *wc, const double *fref,
                    const double *fmin, const double *fmax, double *f, double *viol, double *resid,
                    int *status, int *cable, int *iters)
{
    cr_workspace ws;
    cr_info info;
    int st, k, i, n;
    void *block = crh_workspace(&ws, m, pattern, a, b, rp, RA, 3, &st);
    if (block == NULL) {
        return st;
    }
    n = ws.n;
    for (k = 0; k < count; ++k) {
        double *fk = f + (size_t)k * m;
        for (i = 0; i < m; ++i) {
            fk[i] = NAN;
        }
        st = (int)cr_preload(&ws, AT + (size_t)k * n * m, wc + (size_t)k * n, fref + (size_t)k * m,
                             fmin + (size_t)k * m, fmax + (size_t)k * m, fk, &info);
        status[k] = st;
        cable[k] = info.cable;
        iters[k] = info.iterations;
        viol[k] = info.violation;
        resid[k] = info.balance_residual;
    }
    free(block);
    return 0;
}

int crh_time_cycles(int m, int pattern, const double *a, const double *b, const double *rp,
                    const double *RA, int count, const double *poses, const double *wc, const double *eta,
                    const double *fmin, const double *fmax, int repeats, double *ns, int *status)
{
    cr_workspace ws;
    cr_info info;
    struct timespec t0, t1;
    double f[CR_MAX_CABLES];
    int st, k, rep, n, ps;
    void *block = crh_workspace(&ws, m, pattern, a, b, rp, RA, 0, &st);
    if (block == NULL) {
        return st;
    }
    n = ws.n;
    ps = ws.pose_size;
    for (k = 0; k < count; ++k) { /* warm-up */
        (void)cr_preload_cycle(&ws, poses + (size_t)k * ps, wc + (size_t)k * n, eta[k], fmin, fmax, f, &info);
    }
    for (rep = 0; rep < repeats; ++rep) {
        for (k = 0; k < count; ++k) {
            if (clock_gettime(CLOCK_MONOTONIC, &t0) != 0) {
                free(block);
                return -1;
            }
            st = (int)cr_preload_cycle(&ws, poses + (size_t)k * ps, wc + (size_t)k * n, eta[k], fmin, fmax, f,
                                       &info);
            clock_gettime(CLOCK_MONOTONIC, &t1);
            ns[(size_t)rep * count + k] = (double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec);
            status[k] = st;
        }
    }
    free(block);
    return 0;
}
