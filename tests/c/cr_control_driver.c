/* cr_control_driver.c - sanitizer driver for the controller steps.
 *
 * Usage: cr_control_driver IN OUT. Exit 0 on success, 1 on a failed API check, 2 on an I/O error.
 * IN (native byte order): int32 header[8] = {0x43524332, m, pattern, count, apc, 0, 0, 0}, then float64
 * a (m,3), b (m,3), rp (m), RA (m,3,3), prm (10), l0, scale, smax, fmin, fmax (m each),
 * poses (count, pose_size), eta (count), phi (count, m), f (count, m).
 * OUT: float64 omega (count, m), ftar (count, m), wobs (count, n), viol (count), int32 status,
 * feasible, iters (count). Written by tests/test_c_control.py (layout as crh_run_control).
 */
#include <stdio.h>
#include <stdlib.h>

#include "cr_control_harness.h"

static int rd(FILE *fp, double **dst, size_t count)
{
    *dst = malloc((count + 1) * sizeof(double));
    return *dst == NULL || fread(*dst, sizeof(double), count, fp) != count;
}

int main(int argc, char **argv)
{
    FILE *fp;
    int hdr[8], m, pattern, count, apc, n, ps, rc = 0, k;
    size_t M, C;
    double *in[15] = {NULL}, *omega, *ftar, *wobs, *viol;
    int *status, *feasible, *iters;
    size_t sizes[15];
    if (argc != 3 || (fp = fopen(argv[1], "rb")) == NULL) {
        return 2;
    }
    if (fread(hdr, sizeof(int), 8, fp) != 8 || hdr[0] != 0x43524332) {
        fclose(fp);
        return 2;
    }
    m = hdr[1];
    pattern = hdr[2];
    count = hdr[3];
    apc = hdr[4];
    n = cr_pattern_dof(pattern);
    ps = pattern == CR_PATTERN_3R3T ? 6 : (pattern == CR_PATTERN_2T ? 2 : 3);
    if (n == 0 || m < n || m > CR_MAX_CABLES || count < 0) {
        fclose(fp);
        return 2;
    }
    M = (size_t)m;
    C = (size_t)count;
    sizes[0] = 3 * M;
    sizes[1] = 3 * M;
    sizes[2] = M;
    sizes[3] = 9 * M;
    sizes[4] = 10;
    sizes[5] = sizes[6] = sizes[7] = sizes[8] = sizes[9] = M;
    sizes[10] = C * (size_t)ps;
    sizes[11] = C;
    sizes[12] = sizes[13] = C * M;
    sizes[14] = 0;
    for (k = 0; k < 14 && rc == 0; ++k) {
        rc = rd(fp, &in[k], sizes[k]) ? 2 : 0;
    }
    fclose(fp);
    omega = malloc((C * M + 1) * sizeof(double));
    ftar = malloc((C * M + 1) * sizeof(double));
    wobs = malloc((C * (size_t)n + 1) * sizeof(double));
    viol = malloc((C + 1) * sizeof(double));
    status = malloc((C + 1) * sizeof(int));
    feasible = malloc((C + 1) * sizeof(int));
    iters = malloc((C + 1) * sizeof(int));
    if (!omega || !ftar || !wobs || !viol || !status || !feasible || !iters) {
        rc = 2;
    }
    if (rc == 0 && apc &&
        crh_control_api_checks(m, pattern, in[0], in[1], in[2], in[3], in[4], in[5], in[6], in[7], in[8], in[9])) {
        rc = 1;
    }
    if (rc == 0 && crh_run_control(apc, m, pattern, in[0], in[1], in[2], in[3], in[4], in[5], in[6], in[7], in[8],
                                   in[9], count, in[10], in[11], in[12], in[13], omega, ftar, wobs, viol, status,
                                   feasible, iters) != 0) {
        rc = 1;
    }
    if (rc == 0) {
        fp = fopen(argv[2], "wb");
        if (fp == NULL) {
            rc = 2;
        } else {
            if (fwrite(omega, sizeof(double), C * M, fp) != C * M || fwrite(ftar, sizeof(double), C * M, fp) != C * M ||
                fwrite(wobs, sizeof(double), C * (size_t)n, fp) != C * (size_t)n ||
                fwrite(viol, sizeof(double), C, fp) != C || fwrite(status, sizeof(int), C, fp) != C ||
                fwrite(feasible, sizeof(int), C, fp) != C || fwrite(iters, sizeof(int), C, fp) != C) {
                rc = 2;
            }
            if (fclose(fp) != 0) {
                rc = 2;
            }
        }
    }
    for (k = 0; k < 14; ++k) {
        free(in[k]);
    }
    free(omega);
    free(ftar);
    free(wobs);
    free(viol);
    free(status);
    free(feasible);
    free(iters);
    return rc;
}
