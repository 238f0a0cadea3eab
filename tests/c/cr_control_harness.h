/* cr_control_harness.h - test and benchmark harness around the controller steps (not part of the core).
 *
 * Scalar parameters come packed in prm[10] = {dt, kv, velocity_feedforward (0/1), kp, ki, kd,
 * output_limit, derivative_filter, force_margin, integral_leak_time}; arrays l0, scale, smax,
 * fmin, fmax are (m,) (see cr_std_params / cr_apc_params; fmin, fmax unused for STD). */
#ifndef CR_CONTROL_HARNESS_H
#define CR_CONTROL_HARNESS_H

#include "cr_core.h"

/* count cycles of cr_apc_step (apc = 1) or cr_std_step (apc = 0) on one controller. Per cycle k:
 * poses[k * pose_size ...], eta[k], phi[k * m ...], f[k * m ...]. Outputs: omega (count, m) (NaN where
 * the step left it untouched), ftar (count, m) (NaN for STD), wobs (count, n), viol, status,
 * feasible, iters (count,). Returns 0 or the init status. */
int crh_run_control(int apc, int m, int pattern, const double *a, const double *b, const double *rp,
                    const double *RA, const double *prm, const double *l0, const double *scale,
                    const double *smax, const double *fmin, const double *fmax, int count, const double *poses,
                    const double *eta, const double *phi, const double *f, double *omega, double *ftar,
                    double *wobs, double *viol, int *status, int *feasible, int *iters);

/* Time every step of `repeats` passes over the cycles (after one untimed pass, on the same
 * controller: its state carries on); ns[r * count + k] in nanoseconds (CLOCK_MONOTONIC). */
int crh_time_control(int apc, int m, int pattern, const double *a, const double *b, const double *rp,
                     const double *RA, const double *prm, const double *l0, const double *scale,
                     const double *smax, const double *fmin, const double *fmax, int count,
                     const double *poses, const double *eta, const double *phi, const double *f, int repeats,
                     double *ns);

/* Argument checks of init and step (too little memory, parameters out of range, NaN pose, eta
 * outside [0, 1], NULL readings: refused with omega_out untouched). 0 if all behave. */
int crh_control_api_checks(int m, int pattern, const double *a, const double *b, const double *rp,
                           const double *RA, const double *prm, const double *l0, const double *scale,
                           const double *smax, const double *fmin, const double *fmax);

#endif /* CR_CONTROL_HARNESS_H */
