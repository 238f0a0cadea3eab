/* cr_driver.c - sanitizer driver: runs the cases of a binary input file through the core.
 *
 * Usage: cr_driver IN OUT. Exit 0 on success, 1 on a failed API check, 2 on an I/O error.
 * IN (native byte order): int32 header[8] = {0x43524331, m, pattern, n_cycle, n_pre, 0, 0, 0}, then
 * float64 a (m,3), b (m,3), rp (m), RA (m,3,3); cycle cases: poses (n_cycle, pose_size),
 * wc (n_cycle, n), eta (n_cycle), fmin, fmax (n_cycle, m); preload cases: AT (n_pre, n, m),
 * wc (n_pre, n), fref, fmin, fmax (n_pre, m).
 * OUT: cycles: float64 lengths (n_cycle, m), AT (n_cycle, n, m), f (n_cycle, m), viol, resid
 * (n_cycle), int32 status, cable, iters (n_cycle); then preload: float64 f (n_pre, m), viol, resid,
 * int32 status, cable, iters. Written by tests/test_c_core.py.
 */
#include <stdio.h>
#include <stdlib.h>

#include "cr_harness.h"

static int rd(FILE *fp, void *dst, size_t size, size_t count)
{
    return fread(dst, size, count, fp) == count ? 0 : 1;
}

static int wr(FILE *fp, const void *src, size_t size, size_t count)
{
    return fwrite(src, size, count, fp) == count ? 0 : 1;
}

/* API checks that need no data: bad sizes, small memory, NULL arguments. */
static int api_checks(int m, int pattern, const double *a, const double *b, const double *rp, const double *RA)
{
    cr_workspace ws;
    cr_robot robot;
    unsigned char mem[64];
    double pose[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}, f[CR_MAX_CABLES];
    int bad = 0;
    bad |= cr_workspace_size(1, 2) != 0;
    bad |= cr_workspace_size(CR_MAX_CABLES + 1, 6) != 0;
    bad |= cr_workspace_size(3, 7) != 0;
    bad |= cr_pattern_dof(9) != 0;
    robot.m = m;
    robot.pattern = (cr_pattern)pattern;
    robot.frame_anchors = a;
    robot.platform_anchors = b;
    robot.pulley_radii = rp;
    robot.pulley_rotations = RA;
    bad |= cr_workspace_init(&ws, mem, sizeof mem, &robot) != CR_INVALID_ARGUMENT;
    bad |= cr_workspace_init(&ws, NULL, 0, &robot) != CR_INVALID_ARGUMENT;
    bad |= cr_workspace_init(&ws, mem, sizeof mem, NULL) != CR_INVALID_ARGUMENT;
    bad |= cr_ik(&ws, pose, NULL, NULL, NULL) != CR_INVALID_ARGUMENT; /* not initialised */
    bad |= cr_preload_cycle(&ws, pose, pose, 0.5, f, f, f, NULL) != CR_INVALID_ARGUMENT;
    bad |= cr_status_text(-5) == NULL || cr_status_text(CR_OK) == NULL;
    return bad;
}

int main(int argc, char **argv)
{
    FILE *fp;
    int hdr[8], m, pattern, nc, np, n, ps, rc = 0;
    size_t M, Nn, C, P;
    double *a, *b, *rp, *RA, *poses, *wc, *eta, *fmin, *fmax, *AT, *wc2, *fref2, *fmin2, *fmax2;
    double *lengths, *ATo, *f, *viol, *resid, *f2, *viol2, *resid2;
    int *status, *cable, *iters, *status2, *cable2, *iters2;
    if (argc != 3 || (fp = fopen(argv[1], "rb")) == NULL) {
        return 2;
    }
    if (rd(fp, hdr, sizeof(int), 8) || hdr[0] != 0x43524331) {
        fclose(fp);
        return 2;
    }
    m = hdr[1];
    pattern = hdr[2];
    nc = hdr[3];
    np = hdr[4];
    n = cr_pattern_dof(pattern);
    ps = pattern == CR_PATTERN_3R3T ? 6 : (pattern == CR_PATTERN_2T ? 2 : 3);
    if (n == 0 || m < n || m > CR_MAX_CABLES || nc < 0 || np < 0) {
        fclose(fp);
        return 2;
    }
    M = (size_t)m;
    Nn = (size_t)n;
    C = (size_t)nc;
    P = (size_t)np;
    a = malloc(3 * M * sizeof(double));
    b = malloc(3 * M * sizeof(double));
    rp = malloc(M * sizeof(double));
    RA = malloc(9 * M * sizeof(double));
    poses = malloc((C * (size_t)ps + 1) * sizeof(double));
    wc = malloc((C * Nn + 1) * sizeof(double));
    eta = malloc((C + 1) * sizeof(double));
    fmin = malloc((C * M + 1) * sizeof(double));
    fmax = malloc((C * M + 1) * sizeof(double));
    AT = malloc((P * Nn * M + 1) * sizeof(double));
    wc2 = malloc((P * Nn + 1) * sizeof(double));
    fref2 = malloc((P * M + 1) * sizeof(double));
    fmin2 = malloc((P * M + 1) * sizeof(double));
    fmax2 = malloc((P * M + 1) * sizeof(double));
    lengths = malloc((C * M + 1) * sizeof(double));
    ATo = malloc((C * Nn * M + 1) * sizeof(double));
    f = malloc((C * M + 1) * sizeof(double));
    viol = malloc((C + 1) * sizeof(double));
    resid = malloc((C + 1) * sizeof(double));
    status = malloc((C + 1) * sizeof(int));
    cable = malloc((C + 1) * sizeof(int));
    iters = malloc((C + 1) * sizeof(int));
    f2 = malloc((P * M + 1) * sizeof(double));
    viol2 = malloc((P + 1) * sizeof(double));
    resid2 = malloc((P + 1) * sizeof(double));
    status2 = malloc((P + 1) * sizeof(int));
    cable2 = malloc((P + 1) * sizeof(int));
    iters2 = malloc((P + 1) * sizeof(int));
    if (!a || !b || !rp || !RA || !poses || !wc || !eta || !fmin || !fmax || !AT || !wc2 || !fref2 || !fmin2 ||
        !fmax2 || !lengths || !ATo || !f || !viol || !resid || !status || !cable || !iters || !f2 || !viol2 ||
        !resid2 || !status2 || !cable2 || !iters2) {
        rc = 2;
    }
    if (rc == 0 && (rd(fp, a, sizeof(double), 3 * M) || rd(fp, b, sizeof(double), 3 * M) ||
                    rd(fp, rp, sizeof(double), M) || rd(fp, RA, sizeof(double), 9 * M) ||
                    rd(fp, poses, sizeof(double), C * (size_t)ps) || rd(fp, wc, sizeof(double), C * Nn) ||
                    rd(fp, eta, sizeof(double), C) || rd(fp, fmin, sizeof(double), C * M) ||
                    rd(fp, fmax, sizeof(double), C * M) || rd(fp, AT, sizeof(double), P * Nn * M) ||
                    rd(fp, wc2, sizeof(double), P * Nn) || rd(fp, fref2, sizeof(double), P * M) ||
                    rd(fp, fmin2, sizeof(double), P * M) || rd(fp, fmax2, sizeof(double), P * M))) {
        rc = 2;
    }
    fclose(fp);
    if (rc == 0 && api_checks(m, pattern, a, b, rp, RA)) {
        rc = 1;
    }
    if (rc == 0 && (crh_run_cycles(m, pattern, a, b, rp, RA, nc, poses, wc, eta, fmin, fmax, lengths, ATo, f, viol,
                                   resid, status, cable, iters) != 0 ||
                    crh_run_preload(m, pattern, a, b, rp, RA, np, AT, wc2, fref2, fmin2, fmax2, f2, viol2, resid2,
                                    status2, cable2, iters2) != 0)) {
        rc = 1;
    }
    if (rc == 0) {
        fp = fopen(argv[2], "wb");
        if (fp == NULL) {
            rc = 2;
        } else {
            if (wr(fp, lengths, sizeof(double), C * M) || wr(fp, ATo, sizeof(double), C * Nn * M) ||
                wr(fp, f, sizeof(double), C * M) || wr(fp, viol, sizeof(double), C) ||
                wr(fp, resid, sizeof(double), C) || wr(fp, status, sizeof(int), C) ||
                wr(fp, cable, sizeof(int), C) || wr(fp, iters, sizeof(int), C) ||
                wr(fp, f2, sizeof(double), P * M) || wr(fp, viol2, sizeof(double), P) ||
                wr(fp, resid2, sizeof(double), P) || wr(fp, status2, sizeof(int), P) ||
                wr(fp, cable2, sizeof(int), P) || wr(fp, iters2, sizeof(int), P)) {
                rc = 2;
            }
            if (fclose(fp) != 0) {
                rc = 2;
            }
        }
    }
    free(a); free(b); free(rp); free(RA); free(poses); free(wc); free(eta); free(fmin); free(fmax);
    free(AT); free(wc2); free(fref2); free(fmin2); free(fmax2); free(lengths); free(ATo); free(f);
    free(viol); free(resid); free(status); free(cable); free(iters); free(f2); free(viol2);
    free(resid2); free(status2); free(cable2); free(iters2);
    return rc;
}
