/* cr_react_driver.c - runs crr_run on a binary input file for the sanitizer build (tests only).
 * Usage: cr_react_driver IN OUT. IN: int32 [m, pattern, count, pose_size], then float64 a (3m),
 * b (3m), rp (m), RA (9m), prm (10), l0, scale, smax, fmin, fmax (m each), opt (CRR_NOPT), t (count),
 * poses (count * pose_size), eta (count), phi, f (count * m each). OUT: float64 omega, ftar,
 * fmax_eff (count * m each), then int32 plan, loop (count * m each), std_mode, events, findings,
 * feasible, status (count each). Exit 0 on success. */
#include <stdio.h>
#include <stdlib.h>

#include "cr_react_harness.h"

static int rd(FILE *fp, double **x, size_t k)
{
    *x = (double *)malloc(k * sizeof(double) + 1);
    return *x != NULL && fread(*x, sizeof(double), k, fp) == k;
}

int main(int argc, char **argv)
{
    FILE *fp;
    int hdr[4], m, count, ps, rc, j, ok = 1;
    double *d[20];
    int *iv[7];
    size_t M, K, sizes[20];
    if (argc != 3 || (fp = fopen(argv[1], "rb")) == NULL) {
        return 2;
    }
    if (fread(hdr, sizeof(int), 4, fp) != 4) {
        fclose(fp);
        return 2;
    }
    m = hdr[0];
    count = hdr[2];
    ps = hdr[3];
    if (m < 1 || m > CR_MAX_CABLES || count < 1 || ps < 1 || ps > 6) {
        fclose(fp);
        return 2;
    }
    M = (size_t)m;
    K = (size_t)count;
    sizes[0] = 3 * M; sizes[1] = 3 * M; sizes[2] = M; sizes[3] = 9 * M; sizes[4] = CRR_NPRM;
    sizes[5] = M; sizes[6] = M; sizes[7] = M; sizes[8] = M; sizes[9] = M; sizes[10] = CRR_NOPT;
    sizes[11] = K; sizes[12] = K * (size_t)ps; sizes[13] = K; sizes[14] = K * M; sizes[15] = K * M;
    for (j = 0; j < 16; ++j) {
        ok = ok && rd(fp, &d[j], sizes[j]);
    }
    fclose(fp);
    for (j = 16; j < 19; ++j) {
        d[j] = (double *)malloc(K * M * sizeof(double));
        ok = ok && d[j] != NULL;
    }
    for (j = 0; j < 7; ++j) {
        iv[j] = (int *)malloc((j < 2 ? K * M : K) * sizeof(int));
        ok = ok && iv[j] != NULL;
    }
    if (!ok) {
        return 3;
    }
    rc = crr_run(m, hdr[1], d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8], d[9], d[10], count, d[11],
                 d[12], d[13], d[14], d[15], d[16], d[17], d[18], iv[0], iv[1], iv[2], iv[3], iv[4], iv[5], iv[6]);
    if (rc != 0) {
        return 4;
    }
    if ((fp = fopen(argv[2], "wb")) == NULL) {
        return 2;
    }
    for (j = 16; j < 19; ++j) {
        ok = ok && fwrite(d[j], sizeof(double), K * M, fp) == K * M;
    }
    for (j = 0; j < 7; ++j) {
        size_t k = j < 2 ? K * M : K;
        ok = ok && fwrite(iv[j], sizeof(int), k, fp) == k;
    }
    fclose(fp);
    for (j = 0; j < 19; ++j) {
        free(d[j]);
    }
    for (j = 0; j < 7; ++j) {
        free(iv[j]);
    }
    return ok ? 0 : 5;
}
