/* cr_harness.h - test and benchmark harness around the real-time core (not part of the core).
 * Runs batches of cases through the public API so that Python (ctypes) and the sanitizer driver
 * exercise exactly the same code. The harness may allocate; the core never does. */
#ifndef CR_HARNESS_H
#define CR_HARNESS_H

#include "cr_core.h"

/* Build a workspace for the robot arrays (see cr_robot) in freshly allocated memory of exactly
 * cr_workspace_size(m, n) bytes, starting `misalign` bytes into the allocation. Returns the memory
 * block to free() (NULL on failure, *st tells why). */
void *crh_workspace(cr_workspace *ws, int m, int pattern, const double *a, const double *b,
                    const double *rp, const double *RA, int misalign, int *st);

/* count cycles through cr_preload_cycle. Per case k: pose poses[k * pose_size ...], wrench
 * wc[k * n ...], eta[k], limits fmin/fmax[k * m ...]. Outputs: lengths (count, m) and AT (count, n, m)
 * from the workspace after the call (NaN when the status is a pose or argument error), f (count, m)
 * (NaN where the core left f_out untouched), viol, resid (count,), status, cable, iters (count,).
 * Returns 0, or the init status. */
int crh_run_cycles(int m, int pattern, const double *a, const double *b, const double *rp,
                   const double *RA, int count, const double *poses, const double *wc, const double *eta,
                   const double *fmin, const double *fmax, double *lengths, double *AT, double *f,
                   double *viol, double *resid, int *status, int *cable, int *iters);

/* count calls of cr_preload with given AT (count, n, m), wc (count, n), fref, fmin, fmax (count, m). */
int crh_run_preload(int m, int pattern, const double *a, const double *b, const double *rp,
                    const double *RA, int count, const double *AT, const double *wc, const double *fref,
                    const double *fmin, const double *fmax, double *f, double *viol, double *resid,
                    int *status, int *cable, int *iters);

/* Time `count` cycles of cr_preload_cycle along a path (one limit vector fmin, fmax (m,) for all),
 * after one untimed warm-up pass, `repeats` times; ns[r * count + k] = duration of cycle k in pass r
 * in nanoseconds (clock_gettime, CLOCK_MONOTONIC). status[k] from the last pass. Returns 0, or the
 * init status, or -1 if the clock is unavailable. */
int crh_time_cycles(int m, int pattern, const double *a, const double *b, const double *rp,
                    const double *RA, int count, const double *poses, const double *wc, const double *eta,
                    const double *fmin, const double *fmax, int repeats, double *ns, int *status);

#endif /* CR_HARNESS_H */
