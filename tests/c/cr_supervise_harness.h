/* cr_supervise_harness.h - batch loops over the supervisor for the tests (not part of the core). */
#ifndef CR_SUPERVISE_HARNESS_H
#define CR_SUPERVISE_HARNESS_H

#include "cr_core.h"

#define CRS_N_OPT 19   /* options as doubles, in the order of cr_sup_options */
#define CRS_N_STATE 5  /* per cable: sensor_ok cable_ok encoder_ok drive_saturated suspect */
#define CRS_N_GLOB 4   /* per cycle: wrench_anomaly changed n_excluded n_glitch */

void crs_options_to_struct(const double *opt, cr_sup_options *o);
void crs_options_from_struct(const cr_sup_options *o, double *opt);

/* defaults (scaled = 0) or for_robot(f_max_max, f_min_min) (scaled = 1) into opt (CRS_N_OPT,) */
void crs_options(int scaled, double f_max_max, double f_min_min, double *opt);

/* init status, and max_step, a_drive, a_wrench, loss_need into derived (4,) */
int crs_derived(int m, double dt, const double *speed_max, const double *opt, int detect_loss, double *derived);

/* Run ncyc cycles: measure (then clear s.changed after recording it, as the host does), wrench,
 * loss_armed = armed[k] before cycle k. Per-cycle outputs (ncyc, m) / (ncyc, 3) / (ncyc, ...).
 * Returns 0, or the init status + 100, or 200 + cycle of a call that returned -1. */
int crs_run(int m, int ncyc, double dt, const double *speed_max, const double *opt, int detect_loss, int nw,
            const double *t, const double *phi, const double *omega, const double *f, const double *w,
            const int *armed, double *phi_out, double *f_out, int *flags, int *find_m, int *find_w,
            long long *same, long long *low, double *speed_err, double *w_ref, int *state, int *glob);

#endif
