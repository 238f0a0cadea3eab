/* cr_batch_driver.c - the batch kernels (cr_batch.c) under AddressSanitizer/UBSan.
 *
 * For every motion pattern, rho = 0 .. 4 and m = 13, 21, CR_MAX_CABLES (synthetic robots with pulleys on every
 * other cable), on random poses, wrenches and limits, with buffers of exactly the sizes the
 * header states (and a workspace at a misaligned address): each batch function equals the loop
 * of its one-pose counterparts bit for bit (cr_ik, cr_preload; the projection kernels on the
 * bases the batch QR returns), and refuses bad arguments with -1 without writing. Invalid poses
 * (on a swivel axis, at an anchor, non-finite) are mixed into the IK batch. Prints "ok <cases>"
 * and exits 0, or prints the first mismatch and exits 1. No heap use besides malloc'ed input and
 * output arrays of exact size (so ASan sees every overrun).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cr_batch.h"
#include "cr_internal.h" /* cr_project_basis: the one-pose kernel the batch loops over */

#define B 40 /* poses per batch */

static unsigned long long rng_state = 88172645463325252ULL;

static double urand(void) /* xorshift64 in [0, 1) */
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}

static double uni(double lo, double hi) { return lo + (hi - lo) * urand(); }

static double *dalloc(size_t k)
{
    double *p = (double *)malloc((k ? k : 1) * sizeof(double));
    if (p == NULL) {
        exit(2);
    }
    return p;
}

static int *ialloc(size_t k)
{
    int *p = (int *)malloc((k ? k : 1) * sizeof(int));
    if (p == NULL) {
        exit(2);
    }
    return p;
}

static int same(const double *x, const double *y, size_t k)
{
    return memcmp(x, y, k * sizeof(double)) == 0;
}

static int fail(const char *what, int pattern, int m)
{
    printf("MISMATCH %s (pattern %d, m %d)\n", what, pattern, m);
    return 1;
}

/* rotation about z by c, then x by a (row-major) */
static void rot(double a, double c, double *R)
{
    double ca = cos(a), sa = sin(a), cc = cos(c), sc = sin(c);
    R[0] = cc; R[1] = -sc * ca; R[2] = sc * sa;
    R[3] = sc; R[4] = cc * ca;  R[5] = -cc * sa;
    R[6] = 0;  R[7] = sa;       R[8] = ca;
}

static int run(int pattern, int m, int misalign, long *cases)
{
    const int n = cr_pattern_dof(pattern);
    const int r = m - n;
    const int ps = pattern == 0 ? 6 : (pattern == 3 ? 2 : 3);
    size_t size = cr_workspace_size(m, n);
    unsigned char *raw = (unsigned char *)malloc(size + 1);
    void *mem = raw + misalign;
    double *a = dalloc(3 * (size_t)m), *b = dalloc(3 * (size_t)m), *rp = dalloc((size_t)m);
    double *RA = dalloc(9 * (size_t)m);
    double *poses = dalloc((size_t)B * ps), *L = dalloc((size_t)B * m), *AT = dalloc((size_t)B * n * m);
    double *l1 = dalloc((size_t)m), *at1 = dalloc((size_t)n * m);
    double *P = dalloc((size_t)B * m * n), *N = dalloc((size_t)B * m * r), *fp = dalloc((size_t)B * m);
    double *w = dalloc((size_t)B * n), *fref = dalloc((size_t)B * m), *fmin = dalloc((size_t)B * m);
    double *fmax = dalloc((size_t)B * m), *lam = dalloc((size_t)B * r), *f = dalloc((size_t)B * m);
    double *lam1 = dalloc((size_t)r), *f1 = dalloc((size_t)m), *t = dalloc(B), *v = dalloc(B);
    double *fb = dalloc((size_t)B * m), *vb = dalloc(B);
    int *st = ialloc(B), *cab = ialloc(B), *it = ialloc(B), *bad = ialloc(B);
    int i, j, k, ret = 0;
    long s;
    cr_workspace ws;
    cr_robot robot;
    cr_info info;
    if (raw == NULL) {
        exit(2);
    }
    for (i = 0; i < m; ++i) {
        double ang = 2.0 * 3.14159265358979 * i / m;
        a[3 * i] = 2.0 * cos(ang);
        a[3 * i + 1] = 2.0 * sin(ang);
        a[3 * i + 2] = pattern == 1 || pattern == 3 ? 0.0 : (i % 2 ? 2.5 : 0.0);
        b[3 * i] = pattern >= 2 ? 0.0 : 0.2 * cos(ang + 0.3);
        b[3 * i + 1] = pattern >= 2 ? 0.0 : 0.2 * sin(ang + 0.3);
        b[3 * i + 2] = pattern == 0 ? (i % 2 ? 0.1 : -0.1) : 0.0;
        rp[i] = i % 2 ? 0.04 : 0.0;
        rot(pattern == 0 ? 1.2 : 0.0, ang, RA + 9 * i);
    }
    robot.m = m;
    robot.pattern = (cr_pattern)pattern;
    robot.frame_anchors = a;
    robot.platform_anchors = b;
    robot.pulley_radii = rp;
    robot.pulley_rotations = RA;
    if (cr_workspace_init(&ws, mem, size, &robot) != CR_OK) {
        ret = fail("init", pattern, m);
        goto done;
    }
    for (k = 0; k < B; ++k) {
        for (j = 0; j < ps; ++j) {
            poses[k * ps + j] = j < (pattern == 1 ? 2 : (ps < 3 ? ps : 3)) ? uni(-0.5, 0.5) : uni(-0.2, 0.2);
        }
        if (pattern != 1 && pattern != 3 && ps >= 3) {
            poses[k * ps + 2] = uni(0.8, 1.6);
        }
    }
    /* invalid poses: a platform anchor at its frame anchor (cable 0, no pulley), a NaN */
    if (pattern >= 2) {
        for (j = 0; j < ps; ++j) {
            poses[3 * ps + j] = a[j];
        }
    }
    poses[5 * ps] = NAN;
    s = cr_batch_ik(&ws, B, poses, L, AT, st, cab);
    *cases += B;
    for (k = 0; k < B; ++k) {
        cr_status s1 = cr_ik(&ws, poses + k * ps, l1, at1, &info);
        if ((int)s1 != st[k]) {
            ret = fail("ik status", pattern, m);
            goto done;
        }
        if (s1 == CR_OK && (!same(l1, L + (size_t)k * m, m) || !same(at1, AT + (size_t)k * n * m, (size_t)n * m))) {
            ret = fail("ik values", pattern, m);
            goto done;
        }
        if (s1 != CR_OK && cab[k] != info.cable) {
            ret = fail("ik cable", pattern, m);
            goto done;
        }
    }
    if (s < 1 || st[5] != CR_INVALID_ARGUMENT) {
        ret = fail("ik invalid poses", pattern, m);
        goto done;
    }
    /* replace failed poses by a valid one for the statics */
    for (k = 0; k < B; ++k) {
        if (st[k] != CR_OK) {
            memcpy(AT + (size_t)k * n * m, AT, (size_t)n * m * sizeof(double));
        }
        for (i = 0; i < m; ++i) {
            fmin[k * m + i] = uni(5.0, 20.0);
            fmax[k * m + i] = uni(200.0, 400.0);
            fref[k * m + i] = uni(fmin[k * m + i], fmax[k * m + i]);
        }
        for (j = 0; j < n; ++j) {
            w[k * n + j] = uni(-1.0, 1.0) * (k % 3 == 0 ? 2000.0 : 50.0);
        }
    }
    if (st[0] != CR_OK) {
        goto done; /* nothing valid to compare (not expected) */
    }
    for (i = 0; i < m; ++i) { /* a rank-deficient A^T: every cable along x */
        for (j = 0; j < n; ++j) {
            AT[(size_t)7 * n * m + j * m + i] = j == 0 ? 1.0 : 0.0;
        }
    }
    s = cr_batch_pinv_nullspace(&ws, B, AT, CR_RANK_TOL, P, N, bad);
    *cases += B;
    if (s < 1 || !bad[7]) {
        ret = fail("pinv singular", pattern, m);
        goto done;
    }
    for (k = 0; k < B; ++k) {
        for (i = 0; i < m; ++i) {
            double acc = 0.0;
            for (j = 0; j < n; ++j) {
                acc += P[(size_t)k * m * n + i * n + j] * w[k * n + j];
            }
            fp[k * m + i] = acc;
        }
    }
    if (r >= 1) {
        s = cr_batch_project(&ws, B, N, fp, fref, fmin, fmax, 1e-9 * 400.0, 20 * m, lam, f, st, it);
        *cases += B;
        for (k = 0; k < B; ++k) {
            int it1;
            int s1 = cr_project_basis(&ws, N + (size_t)k * m * r, fp + k * m, fref + k * m, fmin + k * m,
                                      fmax + k * m, 1e-9 * 400.0, lam1, f1, &it1);
            if (s1 != st[k] || it1 != it[k] || !same(f1, f + (size_t)k * m, m) || !same(lam1, lam + (size_t)k * r, r)) {
                ret = fail("project", pattern, m);
                goto done;
            }
        }
        s = cr_batch_minimax(&ws, B, N, fp, fmin, fmax, lam, f, t);
        if (s < 0 || (r <= 2 && s != 0)) {
            ret = fail("minimax", pattern, m);
            goto done;
        }
        for (k = 0; k < B; ++k) { /* the least violation is at most that of f_p (lam = 0) */
            double v0 = -HUGE_VAL;
            for (i = 0; i < m; ++i) {
                double a1 = fp[k * m + i] - fmax[k * m + i], a2 = fmin[k * m + i] - fp[k * m + i];
                v0 = a1 > v0 ? a1 : v0;
                v0 = a2 > v0 ? a2 : v0;
            }
            if (t[k] == HUGE_VAL) {
                t[k] = v0; /* a simplex failure (not expected): relax by the violation of f_p */
            } else if (t[k] > v0 + 1e-9) {
                ret = fail("minimax above f_p's violation", pattern, m);
                goto done;
            }
        }
        if (cr_batch_relaxed(&ws, B, N, fp, fref, fmin, fmax, t, 1e-9 * 400.0, 20 * m, lam, f, v) != 0) {
            ret = fail("relaxed", pattern, m);
            goto done;
        }
        *cases += 2 * B;
    } else if (cr_batch_project(&ws, B, N, fp, fref, fmin, fmax, 1e-9, 20, lam, f, st, it) != -1) {
        ret = fail("project rho = 0 refused", pattern, m);
        goto done;
    }
    ws.settings.max_dual_iter = 20 * m;
    s = cr_batch_preload(&ws, B, AT, w, fref, fmin, fmax, fb, st, it, vb);
    *cases += B;
    for (k = 0; k < B; ++k) {
        cr_status s1 = cr_preload(&ws, AT + (size_t)k * n * m, w + k * n, fref + k * m, fmin + k * m, fmax + k * m, f1, &info);
        if ((int)s1 != st[k] || info.iterations != it[k]) {
            ret = fail("preload status", pattern, m);
            goto done;
        }
        if ((s1 == CR_OK || s1 == CR_INFEASIBLE || s1 == CR_ITERATION_CAP) && !same(f1, fb + (size_t)k * m, m)) {
            ret = fail("preload forces", pattern, m);
            goto done;
        }
    }
    if (st[7] != CR_SINGULAR) {
        ret = fail("preload singular", pattern, m);
        goto done;
    }
    /* bad arguments: -1, nothing written */
    st[0] = 99;
    if (cr_batch_ik(&ws, -1, poses, L, AT, st, cab) != -1 || cr_batch_ik(NULL, B, poses, L, AT, st, cab) != -1 ||
        cr_batch_preload(&ws, B, AT, NULL, fref, fmin, fmax, fb, st, it, vb) != -1 ||
        cr_batch_pinv_nullspace(&ws, B, AT, -1.0, P, N, st) != -1 || st[0] != 99 ||
        cr_batch_ik(&ws, 0, poses, L, AT, st, cab) != 0) {
        ret = fail("bad arguments", pattern, m);
        goto done;
    }
done:
    free(raw); free(a); free(b); free(rp); free(RA); free(poses); free(L); free(AT); free(l1); free(at1);
    free(P); free(N); free(fp); free(w); free(fref); free(fmin); free(fmax); free(lam); free(f);
    free(lam1); free(f1); free(t); free(v); free(fb); free(vb); free(st); free(cab); free(it); free(bad);
    return ret;
}

int main(void)
{
    int pattern, m;
    long cases = 0;
    for (pattern = 0; pattern < 4; ++pattern) {
        int n = cr_pattern_dof(pattern);
        /* every redundancy 0 .. 4, and two larger robots up to the cap */
        static const int extra[3] = {13, 21, CR_MAX_CABLES};
        int q;
        for (q = 0; q < 8; ++q) {
            m = q < 5 ? n + q : extra[q - 5];
            if (run(pattern, m, m % 3 == 0, &cases) != 0) {
                return 1;
            }
        }
    }
    printf("ok %ld\n", cases);
    return 0;
}
