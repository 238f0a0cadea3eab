/* cr_internal.h - private helpers shared by the core's translation units (not part of the contract). */
#ifndef CR_INTERNAL_H
#define CR_INTERNAL_H

#include "cr_core.h"

/* 1 if every x[0 .. k) is finite (k <= a cap checked by the caller). */
int cr_all_finite(const double *x, int k);

/* Write info (if not NULL) and return st. */
cr_status cr_finish(cr_info *info, cr_status st, int cable, int iterations, double violation,
                    double tolerance, double residual);

/* Batch kernels' entry points (cr_preload.c, used by cr_batch.c): the static kernels on a given
 * basis N (ws->m x ws->rho) and particular solution fp, with ws's scratch and settings.
 * cr_qr_pinv_nullspace_ws: P (m, n) = A^{T+} and N from one Householder QR of AT (n, m); 1 if
 *   rank deficient (min |R_jj| <= settings.rank_tol max |R_jj|; P, N untouched), else 0.
 * cr_project_basis: the exact projection (status 0 optimal, 1 infeasible, 2 cap; *iters).
 * cr_minimax_basis: rho = 1, 2 only: lam with the smallest largest violation; returns it.
 * cr_minimax_lp_basis: any rho >= 1: the same least violation by the simplex of cr_preload's
 *   rho >= 3 branch, started at lam = 0; 0 and *tstar (f = f_p + N lam), or 1 if it failed (cap,
 *   singular working set; lam, f then undefined).
 * cr_relaxed_basis: among distributions with largest violation tstar the nearest f_ref (lam in:
 *   a minimax solution, kept if the widened projection fails); returns the violation. */
int cr_qr_pinv_nullspace_ws(cr_workspace *ws, const double AT[], double P[], double N[]);
int cr_project_basis(cr_workspace *ws, const double N[], const double fp[], const double fref[],
                     const double fmin[], const double fmax[], double tol, double lam[], double f[],
                     int *iters);
double cr_minimax_basis(cr_workspace *ws, const double N[], const double fp[], const double fmin[],
                        const double fmax[], double lam[], double f[]);
int cr_minimax_lp_basis(cr_workspace *ws, const double N[], const double fp[], const double fmin[],
                        const double fmax[], double lam[], double f[], double *tstar);
double cr_relaxed_basis(cr_workspace *ws, const double N[], const double fp[], const double fref[],
                        const double fmin[], const double fmax[], double tstar, double tol, double lam[],
                        double f[]);

#endif /* CR_INTERNAL_H */
