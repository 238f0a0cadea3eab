/* cr_react_harness.h - batch runner of the APC cycle with the supervisor and its reactions (tests only).
 *
 * crr_run runs `count` cycles on one APC controller and one supervisor (detect_loss = 1), each
 * ONE cr_apc_cycle call (cr_cycle.c), i.e.
 *   found = cr_sup_measure(...); if (changed) { cr_apc_react(...); changed = 0; }
 *   cr_apc_step(...); cr_sup_wrench(...); loss_armed = std_mode ? 0 : feasible;
 * and checks the cycle's return mask against its outputs (-3 if they disagree).
 * Inputs: the geometry (as cr_robot), prm[10] = [dt, kv, velocity_feedforward, kp, ki, kd,
 * output_limit, derivative_filter, force_margin, integral_leak_time], drive data and limits (m,),
 * opt[CRR_NOPT] = the cr_sup_options fields in order, t (count,), poses (count, pose_size), eta (count,),
 * raw readings phi, f (count, m). Outputs per cycle: omega, ftar, fmax_eff (count, m), plan, loop
 * (count, m) 0/1, std_mode, events (CR_REACT_EV_* of the reaction, 0 without one), findings (of
 * cr_sup_measure | cr_sup_wrench), feasible, status (count,). Returns 0, or a cr_status (a pose
 * error of the step) / -1 / -3. */
#ifndef CR_REACT_HARNESS_H
#define CR_REACT_HARNESS_H

#include "cr_core.h"

#define CRR_NPRM 10
#define CRR_NOPT 19

int crr_run(int m, int pattern, const double *a, const double *b, const double *rp, const double *RA,
            const double *prm, const double *l0, const double *scale, const double *smax, const double *fmin,
            const double *fmax, const double *opt, int count, const double *t, const double *poses,
            const double *eta, const double *phi, const double *f, double *omega, double *ftar,
            double *fmax_eff, int *plan, int *loop, int *std_mode, int *events, int *findings, int *feasible,
            int *status);

#endif
