/* cr_control_harness.c - batch runner and timing loop over the controller steps (tests, benchmarks).
 * Not part of the core: it may allocate. Declarations in cr_control_harness.h. */
#define _POSIX_C_SOURCE 199309L
#include "cr_control_harness.h"

#include <math.h>
#include <stdlib.h>
#include <time.h>

static void fill(cr_apc_params *p, const double *prm, const double *l0, const double *scale, const double *smax,
                 const double *fmin, const double *fmax)
{
    p->std.dt = prm[0];
    p->std.kv = prm[1];
    p->std.velocity_feedforward = prm[2] != 0.0;
    p->std.length_offsets = l0;
    p->std.scale = scale;
    p->std.speed_max = smax;
    p->kp = prm[3];
    p->ki = prm[4];
    p->kd = prm[5];
    p->output_limit = prm[6];
    p->derivative_filter = prm[7];
    p->force_margin = prm[8];
    p->integral_leak_time = prm[9];
    p->f_min = fmin;
    p->f_max = fmax;
}

static void robot_of(cr_robot *r, int m, int pattern, const double *a, const double *b, const double *rp,
                     const double *RA)
{
    r->m = m;
    r->pattern = (cr_pattern)pattern;
    r->frame_anchors = a;
    r->platform_anchors = b;
    r->pulley_radii = rp;
    r->pulley_rotations = RA;
}

/* Controller in freshly allocated memory of exactly the size asked, `misalign` bytes in. */
static void *make(int apc, cr_std *s, cr_apc *c, const cr_robot *robot, const cr_apc_params *p, int misalign,
                  int *st)
{
    int n = cr_pattern_dof((int)robot->pattern);
    size_t size = apc ? cr_apc_size(robot->m, n) : cr_std_size(robot->m, n);
    unsigned char *block;
    if (size == 0 || (block = (unsigned char *)malloc(size + (size_t)misalign)) == NULL) {
        *st = CR_INVALID_ARGUMENT;
        return NULL;
    }
    *st = apc ? (int)cr_apc_init(c, block + misalign, size, robot, p)
              : (int)cr_std_init(s, block + misalign, size, robot, &p->std);
    if (*st != CR_OK) {
        free(block);
        return NULL;
    }
    return block;
}

int crh_run_control(int apc, int m, int pattern, const double *a, const double *b, const double *rp,
                    const double *RA, const double *prm, const double *l0, const double *scale,
                    const double *smax, const double *fmin, const double *fmax, int count, const double *poses,
                    const double *eta, const double *phi, const double *f, double *omega, double *ftar,
                    double *wobs, double *viol, int *status, int *feasible, int *iters)
{
    cr_robot robot;
    cr_apc_params p;
    cr_apc c;
    cr_std s;
    cr_ctl_info info;
    int st, k, i, n, ps;
    void *block;
    robot_of(&robot, m, pattern, a, b, rp, RA);
    fill(&p, prm, l0, scale, smax, fmin, fmax);
    block = make(apc, &s, &c, &robot, &p, 1, &st);
    if (block == NULL) {
        return st;
    }
    n = cr_pattern_dof(pattern);
    ps = apc ? c.std.ws.pose_size : s.ws.pose_size;
    for (k = 0; k < count; ++k) {
        double *om = omega + (size_t)k * m;
        const double *y = poses + (size_t)k * ps;
        for (i = 0; i < m; ++i) {
            om[i] = NAN;
        }
        if (apc) {
            st = (int)cr_apc_step(&c, 1e-3 * k, y, eta[k], phi + (size_t)k * m, f + (size_t)k * m, om, &info);
        } else {
            st = (int)cr_std_step(&s, 1e-3 * k, y, phi + (size_t)k * m, f + (size_t)k * m, om, &info);
        }
        status[k] = st;
        feasible[k] = info.feasible;
        iters[k] = info.iterations;
        viol[k] = info.violation;
        for (i = 0; i < m; ++i) {
            ftar[(size_t)k * m + i] = apc ? c.f_tar[i] : NAN;
        }
        for (i = 0; i < n; ++i) {
            wobs[(size_t)k * n + i] = apc ? c.std.w_obs[i] : s.w_obs[i];
        }
    }
    free(block);
    return 0;
}

int crh_time_control(int apc, int m, int pattern, const double *a, const double *b, const double *rp,
                     const double *RA, const double *prm, const double *l0, const double *scale,
                     const double *smax, const double *fmin, const double *fmax, int count,
                     const double *poses, const double *eta, const double *phi, const double *f, int repeats,
                     double *ns)
{
    cr_robot robot;
    cr_apc_params p;
    cr_apc c;
    cr_std s;
    double om[CR_MAX_CABLES];
    struct timespec t0, t1;
    int st, k, rep, ps;
    void *block;
    robot_of(&robot, m, pattern, a, b, rp, RA);
    fill(&p, prm, l0, scale, smax, fmin, fmax);
    block = make(apc, &s, &c, &robot, &p, 0, &st);
    if (block == NULL) {
        return st;
    }
    ps = apc ? c.std.ws.pose_size : s.ws.pose_size;
    for (rep = -1; rep < repeats; ++rep) { /* pass -1: warm-up, untimed */
        for (k = 0; k < count; ++k) {
            const double *y = poses + (size_t)k * ps;
            if (clock_gettime(CLOCK_MONOTONIC, &t0) != 0) {
                free(block);
                return -1;
            }
            if (apc) {
                (void)cr_apc_step(&c, 1e-3 * k, y, eta[k], phi + (size_t)k * m, f + (size_t)k * m, om, NULL);
            } else {
                (void)cr_std_step(&s, 1e-3 * k, y, phi + (size_t)k * m, f + (size_t)k * m, om, NULL);
            }
            clock_gettime(CLOCK_MONOTONIC, &t1);
            if (rep >= 0) {
                ns[(size_t)rep * count + k] =
                    (double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec);
            }
        }
    }
    free(block);
    return 0;
}

int crh_control_api_checks(int m, int pattern, const double *a, const double *b, const double *rp,
                           const double *RA, const double *prm, const double *l0, const double *scale,
                           const double *smax, const double *fmin, const double *fmax)
{
    cr_robot robot;
    cr_apc_params p, q;
    cr_apc c;
    cr_std s;
    cr_ctl_info info;
    unsigned char small[64];
    double y[6] = {NAN, 0.0, 0.0, 0.0, 0.0, 0.0}, v[CR_MAX_CABLES], om[CR_MAX_CABLES], bad_f[CR_MAX_CABLES];
    int i, bad = 0, st, n = cr_pattern_dof(pattern);
    void *block;
    robot_of(&robot, m, pattern, a, b, rp, RA);
    fill(&p, prm, l0, scale, smax, fmin, fmax);
    for (i = 0; i < m; ++i) {
        v[i] = 0.0;
        om[i] = 7.0;
        bad_f[i] = fmax[i];
    }
    bad |= cr_apc_size(n, n) != 0;          /* APC needs m > n */
    bad |= cr_std_size(1, 2) != 0;
    bad |= cr_apc_init(&c, small, sizeof small, &robot, &p) != CR_INVALID_ARGUMENT;
    bad |= cr_std_init(&s, small, sizeof small, &robot, &p.std) != CR_INVALID_ARGUMENT;
    bad |= cr_apc_init(&c, NULL, 0, &robot, &p) != CR_INVALID_ARGUMENT;
    bad |= cr_apc_step(&c, 0.0, y, 0.5, v, v, om, &info) != CR_INVALID_ARGUMENT; /* not initialised */
    block = make(1, &s, &c, &robot, &p, 5, &st);
    if (block == NULL) {
        return 1;
    }
    /* parameters out of range */
    q = p;
    q.std.dt = 0.0;
    bad |= cr_apc_init(&c, block, cr_apc_size(m, n), &robot, &q) != CR_INVALID_ARGUMENT;
    q = p;
    q.kp = -1.0;
    bad |= cr_apc_init(&c, block, cr_apc_size(m, n), &robot, &q) != CR_INVALID_ARGUMENT;
    q = p;
    q.f_min = bad_f; /* f_min == f_max */
    bad |= cr_apc_init(&c, block, cr_apc_size(m, n), &robot, &q) != CR_INVALID_ARGUMENT;
    q = p;
    q.force_margin = 1e9;
    bad |= cr_apc_init(&c, block, cr_apc_size(m, n), &robot, &q) != CR_INVALID_ARGUMENT;
    /* a good init, then bad cycle inputs: refused, omega_out untouched */
    bad |= cr_apc_init(&c, block, cr_apc_size(m, n), &robot, &p) != CR_OK;
    bad |= cr_apc_step(&c, 0.0, y, 0.5, v, v, om, &info) != CR_INVALID_ARGUMENT; /* NaN pose */
    y[0] = 0.0;
    bad |= cr_apc_step(&c, 0.0, y, 1.5, v, v, om, &info) != CR_INVALID_ARGUMENT; /* eta > 1 */
    bad |= cr_apc_step(&c, 0.0, y, 0.5, NULL, v, om, &info) != CR_INVALID_ARGUMENT;
    bad |= info.status != CR_INVALID_ARGUMENT;
    for (i = 0; i < m; ++i) {
        bad |= om[i] != 7.0;
    }
    free(block);
    return bad;
}
