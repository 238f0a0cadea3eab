/* cr_react_harness.c - see cr_react_harness.h. Not part of the core: it may allocate. */
#include "cr_react_harness.h"
#include "cr_supervise_harness.h" /* crs_options_to_struct: the options vector, one layout */

#include <stdlib.h>

int crr_run(int m, int pattern, const double *a, const double *b, const double *rp, const double *RA,
            const double *prm, const double *l0, const double *scale, const double *smax, const double *fmin,
            const double *fmax, const double *opt, int count, const double *t, const double *poses,
            const double *eta, const double *phi, const double *f, double *omega, double *ftar,
            double *fmax_eff, int *plan, int *loop, int *std_mode, int *events, int *findings, int *feasible,
            int *status)
{
    cr_robot robot;
    cr_apc_params p;
    cr_apc c;
    cr_supervisor s;
    cr_sup_options o;
    cr_cycle cy;
    size_t csize, ssize;
    unsigned char *cmem = NULL, *smem = NULL;
    double *phi_c = NULL, *f_c = NULL;
    int *flags = NULL;
    int n, ps, k, i, rc = 0, r;
    robot.m = m;
    robot.pattern = (cr_pattern)pattern;
    robot.frame_anchors = a;
    robot.platform_anchors = b;
    robot.pulley_radii = rp;
    robot.pulley_rotations = RA;
    p.std.dt = prm[0];
    p.std.kv = prm[1];
    p.std.velocity_feedforward = prm[2] != 0.0;
    p.std.length_offsets = l0;
    p.std.scale = scale;
    p.std.speed_max = smax;
    p.kp = prm[3];
    p.ki = prm[4];
    p.kd = prm[5];
    p.output_limit = prm[6];
    p.derivative_filter = prm[7];
    p.force_margin = prm[8];
    p.integral_leak_time = prm[9];
    p.f_min = fmin;
    p.f_max = fmax;
    crs_options_to_struct(opt, &o);
    n = cr_pattern_dof(pattern);
    csize = cr_apc_size(m, n);
    ssize = cr_sup_size(m);
    if (csize == 0 || ssize == 0) {
        return CR_INVALID_ARGUMENT;
    }
    /* exact sizes, one byte off alignment: out-of-bounds access shows under ASan */
    cmem = (unsigned char *)malloc(csize + 1);
    smem = (unsigned char *)malloc(ssize + 1);
    phi_c = (double *)malloc((size_t)m * sizeof(double));
    f_c = (double *)malloc((size_t)m * sizeof(double));
    flags = (int *)malloc((size_t)m * sizeof(int));
    if (cmem == NULL || smem == NULL || phi_c == NULL || f_c == NULL || flags == NULL) {
        rc = -1;
        goto done;
    }
    if (cr_apc_init(&c, cmem + 1, csize, &robot, &p) != CR_OK ||
        cr_sup_init(&s, smem + 1, ssize, m, prm[0], smax, &o, 1) != CR_OK) {
        rc = CR_INVALID_ARGUMENT;
        goto done;
    }
    ps = c.std.ws.pose_size;
    cy.apc = &c;
    cy.std = &c.std;
    cy.sup = &s;
    cy.phi = phi_c;
    cy.f = f_c;
    cy.flags = flags;
    for (k = 0; k < count; ++k) { /* one cr_apc_cycle per cycle: measure, react, step, wrench */
        const int km = k * m;
        r = cr_apc_cycle(&cy, t[k], poses + k * ps, eta[k], phi + km, f + km, omega + km);
        if (r < 0) {
            rc = r == CR_CYCLE_STATUS || r == CR_CYCLE_STATUS_LOG ? (int)cy.info.status : -1;
            goto done;
        }
        events[k] = cy.react.events;
        status[k] = (int)cy.info.status;
        findings[k] = cy.findings;
        feasible[k] = cy.info.feasible;
        std_mode[k] = c.std_mode;
        if (((r & CR_CYCLE_LOG) != 0) != (cy.findings != 0 || cy.react.events != 0) ||
            ((r & CR_CYCLE_STD_MODE) != 0) != (c.std_mode != 0) ||
            ((r & CR_CYCLE_FLAGGED) != 0) != (!c.std_mode && !cy.info.feasible)) {
            rc = -3; /* the return mask disagrees with the outputs */
            goto done;
        }
        for (i = 0; i < m; ++i) {
            ftar[km + i] = c.f_tar[i];
            fmax_eff[km + i] = c.f_max_eff[i];
            plan[km + i] = c.plan[i];
            loop[km + i] = c.loop[i];
        }
    }
done:
    free(cmem);
    free(smem);
    free(phi_c);
    free(f_c);
    free(flags);
    return rc;
}
