/* cr_batch.h - batch kernels of the core: one call loops over a batch of poses inside C.
 *
 * The one-pose functions of the core (cr_ik, cr_preload and the preload's kernels, cr_preload.c)
 * applied to B problems stored one after the other (batch first, row-major, SI units). Used by the
 * Python package's batch functions (kinematics/fast.py, statics/exact.py, statics/nullspace.py,
 * analysis/workspace.py); no call allocates, no global state, each pose's loops bounded by the
 * core's caps and the batch by CR_BATCH_MAX_POSES. A workspace is used by one call at a time (one
 * per thread): it is the scratch memory of the batch. Every function returns the number of poses
 * whose status is not 0 (>= 0), or -1 for a bad argument (NULL pointer, uninitialised workspace,
 * B < 0 or > CR_BATCH_MAX_POSES, a size that does not match the workspace); nothing is written then.
 *
 * Shapes (ws->m = m cables, ws->n = n, ws->rho = rho = m - n):
 *   poses (B, pose_size), lengths (B, m), AT (B, n, m), P (B, m, n), N (B, m, rho),
 *   fp / f_ref / f_min / f_max / f (B, m), lam (B, rho), w_c (B, n), per-pose scalars (B,).
 */
#ifndef CR_BATCH_H
#define CR_BATCH_H

#include "cr_core.h"

#define CR_BATCH_MAX_POSES 2147483647L /* cap of B (poses per call) */

/* cr_ik at every pose: status[b] (a cr_status), cable[b] (0-based row, -1 if none). A pose that
 * fails gets zero lengths and A^T. */
long cr_batch_ik(cr_workspace *ws, long B, const double poses[], double lengths[], double AT[],
                 int status[], int cable[]);

/* P = A^{T+} (= Q_1 R^-T) and the orthonormal N = Q_2 from one Householder QR of A = AT^T per pose,
 * with tolerance rank_tol; bad[b] = 1 if rank deficient (then P, N of that pose are zero). */
long cr_batch_pinv_nullspace(cr_workspace *ws, long B, const double AT[], double rank_tol, double P[],
                             double N[], int bad[]);

/* Exact projection on given bases (rho >= 1): f = fp + N lam nearest f_ref within [f_min, f_max]
 * (tolerance tol N); status[b] 0 optimal, 1 infeasible, 2 iteration cap (max_iter active-set
 * steps for rho >= 3, clipped to [1, CR_MAX_DUAL_ITER]); iters[b] as cr_info.iterations. */
long cr_batch_project(cr_workspace *ws, long B, const double N[], const double fp[], const double f_ref[],
                      const double f_min[], const double f_max[], double tol, int max_iter, double lam[],
                      double f[], int status[], int iters[]);

/* The least largest limit violation: lam minimising max_i max(f_i - f_max_i, f_min_i - f_i);
 * tstar[b] = that violation (negative: the largest margin). rho = 1, 2: vertex enumeration (as
 * cr_preload); rho >= 3: the simplex of cr_preload's rho >= 3 branch started at f_p. Returns the
 * number of poses where the simplex failed (tstar = HUGE_VAL, lam and f zero: solve those
 * otherwise), or -1. */
long cr_batch_minimax(cr_workspace *ws, long B, const double N[], const double fp[], const double f_min[],
                      const double f_max[], double lam[], double f[], double tstar[]);

/* Among distributions whose largest violation is tstar[b], the one nearest f_ref (projection onto
 * the limits widened by tstar + tol); lam holds a minimax solution on entry and is kept where that
 * projection fails; viol[b] = largest violation of f. Returns 0 (no status) or -1. */
long cr_batch_relaxed(cr_workspace *ws, long B, const double N[], const double fp[], const double f_ref[],
                      const double f_min[], const double f_max[], const double tstar[], double tol,
                      int max_iter, double lam[], double f[], double viol[]);

/* cr_preload at every pose (QR, projection; infeasible: the least-violation distribution nearest
 * f_ref): status[b] a cr_status, iters[b], viol[b] = cr_info.violation. f of a pose whose
 * status is not OK / INFEASIBLE / ITERATION_CAP is zero. */
long cr_batch_preload(cr_workspace *ws, long B, const double AT[], const double w_c[], const double f_ref[],
                      const double f_min[], const double f_max[], double f[], int status[], int iters[],
                      double viol[]);

#endif /* CR_BATCH_H */
