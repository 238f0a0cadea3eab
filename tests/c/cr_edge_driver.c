/* cr_edge_driver.c - edge sizes and contract checks of the core that need no Python reference.
 *
 * Usage: cr_edge_driver SECTION, SECTION one of core, control, supervise. Built with the core under
 * AddressSanitizer + UBSan by tests/test_c_core.py, test_c_control.py, test_c_supervise.py.
 * Every motion pattern and every size m = n .. CR_MAX_CABLES (rho = 0 .. 30), each in a block of
 * exactly the size asked at every misalignment 0 .. 7 bytes, with random poses, wrenches, limits
 * and readings (NaN among them). Checked: statuses, finite and balanced outputs, outputs and state
 * left as they were on the statuses where cr_core.h says so. Prints one line per failure (the
 * first 40) and "fails N"; exit status 0 only without failures.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cr_core.h"

#define PI 3.14159265358979323846

static int fails = 0;

#define CHECK(cond, what, m, n)                                                                   \
    do {                                                                                          \
        if (!(cond)) {                                                                            \
            ++fails;                                                                              \
            if (fails <= 40) {                                                                    \
                printf("FAIL line %d: %s (m = %d, n = %d)\n", __LINE__, what, (int)(m), (int)(n)); \
            }                                                                                     \
        }                                                                                         \
    } while (0)

static unsigned long rng_state = 12345UL;

static double uni(double lo, double hi) /* a small LCG: the same stream on every platform */
{
    rng_state = (rng_state * 1103515245UL + 12345UL) & 0x7fffffffUL;
    return lo + (hi - lo) * ((double)rng_state / 2147483647.0);
}

/* A robot of m cables around the origin: frame anchors on a ring of radius 2 (alternating heights
 * for the spatial patterns), platform anchors on a ring of 0.2 (0 for point masses); pulleys of
 * radius 0.05 with identity rotation on every second cable of a spatial robot when `pulleys`. */
static void make_robot(int m, int pattern, int pulleys, double *a, double *b, double *rp, double *RA,
                       cr_robot *robot)
{
    int i, j;
    int planar = pattern == CR_PATTERN_1R2T || pattern == CR_PATTERN_2T;
    int point = pattern == CR_PATTERN_3T || pattern == CR_PATTERN_2T;
    for (i = 0; i < m; ++i) {
        double ang = 2.0 * PI * i / m;
        a[3 * i] = 2.0 * cos(ang);
        a[3 * i + 1] = 2.0 * sin(ang);
        a[3 * i + 2] = planar ? 0.0 : (i % 2 ? 2.0 : -2.0);
        b[3 * i] = point ? 0.0 : 0.2 * cos(ang + 0.3);
        b[3 * i + 1] = point ? 0.0 : 0.2 * sin(ang + 0.3);
        b[3 * i + 2] = (point || planar) ? 0.0 : (i % 3 ? 0.1 : -0.1);
        rp[i] = (pulleys && !planar && i % 2 == 0) ? 0.05 : 0.0;
        for (j = 0; j < 9; ++j) {
            RA[9 * i + j] = (j % 4 == 0) ? 1.0 : 0.0;
        }
    }
    robot->m = m;
    robot->pattern = (cr_pattern)pattern;
    robot->frame_anchors = a;
    robot->platform_anchors = b;
    robot->pulley_radii = rp;
    robot->pulley_rotations = RA;
}

static void random_pose(double *pose)
{
    int k;
    for (k = 0; k < 6; ++k) {
        pose[k] = k < 3 ? uni(-0.3, 0.3) : uni(-0.15, 0.15);
    }
}

static int all_nan(const double *x, int k)
{
    int i;
    for (i = 0; i < k; ++i) {
        if (!isnan(x[i])) {
            return 0;
        }
    }
    return 1;
}

static int all_finite(const double *x, int k)
{
    int i;
    for (i = 0; i < k; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

/* ---- core: cr_workspace_init / cr_ik / cr_preload_cycle ---------------------------------------- */
static void core_size(int pattern, int m, int misalign, int pulleys)
{
    double a[3 * CR_MAX_CABLES], b[3 * CR_MAX_CABLES], rp[CR_MAX_CABLES], RA[9 * CR_MAX_CABLES];
    double pose[6], w[CR_MAX_DOF], fmin[CR_MAX_CABLES], fmax[CR_MAX_CABLES], f[CR_MAX_CABLES];
    double L[CR_MAX_CABLES], T[CR_MAX_DOF * CR_MAX_CABLES], keepL[CR_MAX_CABLES];
    double keepT[CR_MAX_DOF * CR_MAX_CABLES];
    cr_robot robot;
    cr_workspace ws;
    cr_info info;
    cr_status st;
    int n = cr_pattern_dof(pattern), c, i, k, ok_seen = 0;
    size_t size = cr_workspace_size(m, n);
    unsigned char *block = (unsigned char *)malloc(size + (size_t)misalign);
    make_robot(m, pattern, pulleys, a, b, rp, RA, &robot);
    CHECK(size > 0 && block != NULL, "workspace size", m, n);
    if (block == NULL) {
        return;
    }
    st = cr_workspace_init(&ws, block + misalign, size, &robot);
    CHECK(st == CR_OK, "workspace init in a block of exactly the size asked", m, n);
    CHECK(cr_workspace_init(&ws, block + misalign, size - 1, &robot) == CR_INVALID_ARGUMENT, "one byte short",
          m, n);
    st = cr_workspace_init(&ws, block + misalign, size, &robot);
    for (c = 0; c < 40 && st == CR_OK; ++c) {
        double eta = uni(0.0, 1.0), big = (c % 5 == 0) ? 20.0 : 1.0, wmax = 0.0, fm = 0.0;
        random_pose(pose);
        for (k = 0; k < n; ++k) {
            w[k] = uni(-300.0, 300.0) * big;
            wmax = fabs(w[k]) > wmax ? fabs(w[k]) : wmax;
        }
        for (i = 0; i < m; ++i) {
            fmin[i] = uni(-5.0, 40.0);
            fmax[i] = fmin[i] + uni(0.5, 600.0);
            fm = fabs(fmax[i]) > fm ? fabs(fmax[i]) : fm;
            f[i] = NAN;
        }
        if (c % 2 == 1 && cr_ik(&ws, pose, NULL, T, NULL) == CR_OK) { /* feasible by construction */
            wmax = 0.0;
            for (k = 0; k < n; ++k) {
                w[k] = 0.0;
                for (i = 0; i < m; ++i) {
                    w[k] += T[k * m + i] * (fmin[i] + uni(0.1, 0.9) * (fmax[i] - fmin[i]));
                }
                wmax = fabs(w[k]) > wmax ? fabs(w[k]) : wmax;
            }
        }
        st = cr_preload_cycle(&ws, pose, w, eta, fmin, fmax, f, &info);
        CHECK(st == info.status, "info.status", m, n);
        if (st == CR_OK || st == CR_INFEASIBLE || st == CR_ITERATION_CAP) {
            ok_seen += st == CR_OK;
            CHECK(all_finite(f, m), "finite forces", m, n);
            CHECK(info.balance_residual <= 1e-9 * (1.0 + wmax + fm), "balanced forces", m, n);
            CHECK(st != CR_OK || info.violation <= info.tolerance, "optimal forces inside the limits", m, n);
            CHECK(st != CR_ITERATION_CAP, "iteration cap on a well-posed problem", m, n);
        } else {
            CHECK(all_nan(f, m), "f_out untouched", m, n);
        }
        st = CR_OK;
    }
    CHECK(ok_seen > 0, "some feasible cycles", m, n);

    /* a pose error (and an overflowing pose) leaves ws->lengths, ws->AT and the outputs as they were */
    for (k = 0; k < 6; ++k) {
        pose[k] = 0.0;
    }
    st = cr_ik(&ws, pose, L, T, &info);
    CHECK(st == CR_OK, "ik at the centre", m, n);
    memcpy(keepL, ws.lengths, (size_t)m * sizeof(double));
    memcpy(keepT, ws.AT, (size_t)n * (size_t)m * sizeof(double));
    for (k = 0; k < 2; ++k) {
        int want = k == 0 ? CR_POSE_AT_ANCHOR : CR_INVALID_ARGUMENT;
        int cable = m - 1;
        for (i = 0; i < m; ++i) {
            L[i] = NAN;
        }
        for (i = 0; i < n * m; ++i) {
            T[i] = NAN;
        }
        if (k == 0) { /* the last cable (standard model) at its frame anchor, zero rotation */
            rp[cable] = 0.0;
            st = cr_workspace_init(&ws, block + misalign, size, &robot);
            st = cr_ik(&ws, pose, NULL, NULL, &info);
            memcpy(keepL, ws.lengths, (size_t)m * sizeof(double));
            memcpy(keepT, ws.AT, (size_t)n * (size_t)m * sizeof(double));
            pose[0] = a[3 * cable] - b[3 * cable];
            pose[1] = a[3 * cable + 1] - b[3 * cable + 1];
            pose[2] = 0.0;
            if (pattern == CR_PATTERN_3R3T || pattern == CR_PATTERN_3T) {
                pose[2] = a[3 * cable + 2] - b[3 * cable + 2];
            }
        } else { /* finite, but the lengths overflow */
            pose[0] = 1e200;
            pose[1] = -1e200;
            pose[2] = 0.0;
            cable = 0;
        }
        if (pattern == CR_PATTERN_1R2T) {
            pose[2] = 0.0; /* pose [x y phi] */
        }
        st = cr_ik(&ws, pose, L, T, &info);
        CHECK((int)st == want, k == 0 ? "pose at the frame anchor" : "overflowing pose refused", m, n);
        CHECK(info.cable == cable, "info.cable names the cable", m, n);
        CHECK(all_nan(L, m) && all_nan(T, n * m), "caller's lengths and A^T untouched", m, n);
        CHECK(memcmp(keepL, ws.lengths, (size_t)m * sizeof(double)) == 0 &&
                  memcmp(keepT, ws.AT, (size_t)n * (size_t)m * sizeof(double)) == 0,
              "ws->lengths and ws->AT untouched on a pose error", m, n);
        for (i = 0; i < m; ++i) {
            fmin[i] = 10.0;
            fmax[i] = 500.0;
            f[i] = NAN;
        }
        st = cr_preload_cycle(&ws, pose, w, 0.5, fmin, fmax, f, &info);
        CHECK((int)st == want && all_nan(f, m), "cycle at the bad pose: status, f_out untouched", m, n);
        pose[0] = pose[1] = pose[2] = 0.0;
    }
    free(block);
}

/* ---- control: cr_std_step / cr_apc_step ------------------------------------------------------ */
static void control_size(int pattern, int m, int misalign)
{
    double a[3 * CR_MAX_CABLES], b[3 * CR_MAX_CABLES], rp[CR_MAX_CABLES], RA[9 * CR_MAX_CABLES];
    double l0[CR_MAX_CABLES], sc[CR_MAX_CABLES], vmax[CR_MAX_CABLES];
    double fmin[CR_MAX_CABLES], fmax[CR_MAX_CABLES];
    double y[6], phi[CR_MAX_CABLES], fm[CR_MAX_CABLES], om[CR_MAX_CABLES], keepT[CR_MAX_DOF * CR_MAX_CABLES];
    cr_robot robot;
    cr_std_params sp;
    cr_apc_params ap;
    cr_std cs;
    cr_apc ca;
    cr_ctl_info ci;
    cr_status st;
    int n = cr_pattern_dof(pattern), i, k, c, apc = m > n;
    size_t s1 = cr_std_size(m, n), s2 = cr_apc_size(m, n);
    unsigned char *m1 = (unsigned char *)malloc(s1 + (size_t)misalign), *m2 = NULL;
    make_robot(m, pattern, 1, a, b, rp, RA, &robot);
    for (i = 0; i < m; ++i) {
        l0[i] = 1.5;
        sc[i] = 100.0;
        vmax[i] = (i % 5 == 0) ? HUGE_VAL : 50.0;
        fmin[i] = 10.0;
        fmax[i] = 700.0;
    }
    sp.dt = 1e-3;
    sp.kv = 16.7;
    sp.velocity_feedforward = 1;
    sp.length_offsets = l0;
    sp.scale = sc;
    sp.speed_max = vmax;
    ap.std = sp;
    ap.kp = 0.02;
    ap.ki = 1.0;
    ap.kd = 1e-4;
    ap.output_limit = 60.0;
    ap.derivative_filter = 5e-3;
    ap.force_margin = 2.0;
    ap.integral_leak_time = 1.0;
    ap.f_min = fmin;
    ap.f_max = fmax;
    CHECK(s1 > 0 && m1 != NULL, "std size", m, n);
    CHECK(apc ? s2 > 0 : s2 == 0, "apc size (needs m > n)", m, n);
    if (m1 == NULL) {
        return;
    }
    CHECK(cr_std_init(&cs, m1 + misalign, s1, &robot, &sp) == CR_OK, "std init, exact size", m, n);
    if (apc) {
        m2 = (unsigned char *)malloc(s2 + (size_t)misalign);
        CHECK(m2 != NULL && cr_apc_init(&ca, m2 + misalign, s2, &robot, &ap) == CR_OK, "apc init, exact size",
              m, n);
    }
    for (c = 0; c < 150; ++c) {
        random_pose(y);
        for (k = 3; k < 6; ++k) {
            y[k] *= 0.5;
        }
        for (i = 0; i < m; ++i) {
            phi[i] = (c % 23 == 0 && i == 1) ? NAN : uni(-1.0, 1.0);
            fm[i] = (c % 17 == 0) ? NAN : uni(0.0, 800.0);
            om[i] = NAN;
        }
        st = cr_std_step(&cs, 1e-3 * c, y, phi, fm, om, &ci);
        if (st == CR_OK) {
            int good = 1;
            for (i = 0; i < m; ++i) {
                good &= isfinite(om[i]) && fabs(om[i]) <= vmax[i];
            }
            CHECK(good, "std command finite and within speed_max", m, n);
        } else {
            CHECK(all_nan(om, m), "std command untouched", m, n);
        }
        if (apc) {
            for (i = 0; i < m; ++i) {
                om[i] = NAN;
            }
            st = cr_apc_step(&ca, 1e-3 * c, y, uni(0.0, 1.0), phi, fm, om, &ci);
            if (st <= CR_SINGULAR) {
                int good = 1;
                for (i = 0; i < m; ++i) {
                    good &= isfinite(om[i]) && fabs(om[i]) <= vmax[i];
                }
                CHECK(good, "apc command finite and within speed_max", m, n);
                CHECK(all_finite(ca.f_tar, m), "apc force target finite", m, n);
            } else {
                CHECK(all_nan(om, m), "apc command untouched", m, n);
            }
        }
    }
    /* a pose error leaves the command and the controller's A^T as they were */
    memcpy(keepT, cs.ws.AT, (size_t)n * (size_t)m * sizeof(double));
    for (k = 0; k < 6; ++k) {
        y[k] = 0.0;
    }
    y[0] = 1e200;
    for (i = 0; i < m; ++i) {
        om[i] = NAN;
    }
    st = cr_std_step(&cs, 1.0, y, phi, fm, om, &ci);
    CHECK(st == CR_INVALID_ARGUMENT && all_nan(om, m), "overflowing target pose refused", m, n);
    CHECK(memcmp(keepT, cs.ws.AT, (size_t)n * (size_t)m * sizeof(double)) == 0, "std state untouched", m, n);
    free(m1);
    free(m2);
}

/* ---- supervise: cr_sup_measure / cr_sup_wrench ----------------------------------------------- */
static void supervise_size(int m, int misalign)
{
    cr_sup_options o;
    cr_supervisor s, s_before;
    double vmax[CR_MAX_CABLES], phi[CR_MAX_CABLES], om[CR_MAX_CABLES], fr[CR_MAX_CABLES];
    double po[CR_MAX_CABLES], fo[CR_MAX_CABLES], w[6];
    int fl[CR_MAX_CABLES], i, c, r;
    size_t size = cr_sup_size(m);
    unsigned char *mem = (unsigned char *)malloc(size + (size_t)misalign);
    unsigned char *copy = (unsigned char *)malloc(size);
    cr_sup_options_default(&o);
    for (i = 0; i < m; ++i) {
        vmax[i] = (i % 4 == 0) ? HUGE_VAL : 40.0;
    }
    CHECK(mem != NULL && copy != NULL, "malloc", m, 0);
    if (mem == NULL || copy == NULL) {
        free(mem);
        free(copy);
        return;
    }
    CHECK(cr_sup_init(&s, mem + misalign, size, m, 1e-3, vmax, &o, 1) == CR_OK, "sup init, exact size", m, 0);
    for (c = 0; c < 400; ++c) {
        for (i = 0; i < m; ++i) {
            phi[i] = 0.01 * c + ((c % 37 == 0 && i == 1) ? 5.0 : 0.0);
            if (c % 53 == 0 && i == 2) {
                phi[i] = NAN;
            }
            om[i] = 10.0;
            fr[i] = 100.0 + ((c > 300 && i == 0) ? -95.0 : 0.0) + ((c % 29 == 0) ? 50.0 : 0.0);
            if (c % 41 == 0 && i == 3 % m) {
                fr[i] = HUGE_VAL;
            }
        }
        r = cr_sup_measure(&s, 1e-3 * c, phi, om, fr, po, fo, (c % 2) ? fl : NULL);
        CHECK(r >= 0, "measure", m, 0);
        CHECK(all_finite(po, m) && all_finite(fo, m), "checked readings finite", m, 0);
        for (i = 0; i < 6; ++i) {
            w[i] = 1.0 + i + 0.1 * c;
        }
        CHECK(cr_sup_wrench(&s, 1e-3 * c, w, m < 6 ? m : 6) >= 0, "wrench", m, 0);
    }
    /* a non-finite previous command or wrench is refused and changes nothing */
    for (i = 0; i < m; ++i) {
        po[i] = fo[i] = NAN;
    }
    memcpy(&s_before, &s, sizeof s);
    memcpy(copy, mem + misalign, size);
    om[m - 1] = NAN;
    r = cr_sup_measure(&s, 0.5, phi, om, fr, po, fo, fl);
    CHECK(r == -1, "non-finite omega_prev refused", m, 0);
    om[m - 1] = HUGE_VAL;
    CHECK(cr_sup_measure(&s, 0.5, phi, om, fr, po, fo, fl) == -1, "infinite omega_prev refused", m, 0);
    CHECK(all_nan(po, m) && all_nan(fo, m), "outputs untouched", m, 0);
    w[1] = NAN;
    CHECK(cr_sup_wrench(&s, 0.5, w, 3) == -1, "non-finite wrench refused", m, 0);
    CHECK(memcmp(&s_before, &s, sizeof s) == 0 && memcmp(copy, mem + misalign, size) == 0,
          "supervisor state unchanged", m, 0);
    w[1] = 2.0;
    CHECK(cr_sup_wrench(&s, 0.5, w, 3) >= 0 && isfinite(s.w_ref[0]) && isfinite(s.w_ref[1]),
          "wrench low-pass stays finite", m, 0);
    free(mem);
    free(copy);
}

int main(int argc, char **argv)
{
    static const int patterns[4] = {CR_PATTERN_3R3T, CR_PATTERN_1R2T, CR_PATTERN_3T, CR_PATTERN_2T};
    int p, m, off;
    const char *what = argc > 1 ? argv[1] : "core";
    if (strcmp(what, "supervise") == 0) {
        for (m = 1; m <= CR_MAX_CABLES; ++m) {
            for (off = 1; off < 8; off += 2) {
                supervise_size(m, off);
            }
        }
    } else if (strcmp(what, "core") == 0 || strcmp(what, "control") == 0) {
        for (p = 0; p < 4; ++p) {
            int n = cr_pattern_dof(patterns[p]);
            for (m = n; m <= CR_MAX_CABLES; ++m) {
                for (off = 0; off < 8; ++off) {
                    if (what[1] == 'o' && what[2] == 'r') {
                        if (off == 0 || off == 1 || off == 3 || off == 6) {
                            core_size(patterns[p], m, off, off % 2);
                        }
                    } else if (off % 4 == 1) {
                        control_size(patterns[p], m, off);
                    }
                }
            }
        }
    } else {
        printf("unknown section %s\n", what);
        return 2;
    }
    printf("fails %d\n", fails);
    return fails == 0 ? 0 : 1;
}
