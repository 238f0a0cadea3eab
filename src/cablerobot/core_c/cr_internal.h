/* cr_internal.h - private helpers shared by the core's translation units (not part of the contract). */
#ifndef CR_INTERNAL_H
#define CR_INTERNAL_H

#include "cr_core.h"

/* 1 if every x[0 .. k) is finite (k <= a cap checked by the caller). */
int cr_all_finite(const double *x, int k);

/* Write info (if not NULL) and return st. */
cr_status cr_finish(cr_info *info, cr_status st, int cable, int iterations, double violation,
                    double tolerance, double residual);

#endif /* CR_INTERNAL_H */
