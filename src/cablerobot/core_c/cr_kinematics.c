/* cr_kinematics.c - pulley and standard inverse kinematics and the structure matrix A^T.
 *
 * Same formulas, in the same order, as `_ik_loops` in src/cablerobot/kinematics/fast.py
 * (DESIGN.md 3.1, Pott 2012), per cable i:
 *   p = r + R b_i, v = R_Ai^T (p - a_i), rho = hypot(v_x, v_y), gamma = atan2(v_y, v_x),
 *   BM = sqrt((rho - r_p)^2 + v_z^2), l_f = sqrt(BM^2 - r_p^2),
 *   beta = (acos(l_f / BM) + atan2(rho - r_p, v_z)) mod 2 pi, l = l_f + r_p beta,
 *   C = a_i + R_Ai Rz(gamma) [r_p (1 - cos beta), 0, r_p sin beta], u = (C - p) / l_f.
 * A cable with r_p = 0 follows the standard model l = |a_i - p|, u = (a_i - p) / l.
 * Invalid poses (first cable in row order): rho < swivel_tol (on the swivel axis), BM <= r_p
 * (inside the pulley), BM or |a_i - p| <= anchor_tol (at the frame anchor), as
 * kinematics.inverse.cable_geometry. A finite pose whose lengths or directions overflow is
 * refused (CR_INVALID_ARGUMENT, info->cable) instead of returning inf or NaN.
 */
#include <math.h>

#include "cr_internal.h"

#define CR_TWO_PI 6.283185307179586476925286766559

/* x mod 2 pi with the sign of the divisor, as Python's float %. */
static double mod_two_pi(double x)
{
    double r = fmod(x, CR_TWO_PI);
    if (r != 0.0 && r < 0.0) {
        r += CR_TWO_PI;
    }
    return r;
}

cr_status cr_ik(cr_workspace *ws, const double pose[], double lengths[], double AT[], cr_info *info)
{
    double p6[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    double ca, cb, cc, sa, sb, sc;
    double R00, R01, R02, R10, R11, R12, R20, R21, R22;
    int i, k, m, n;
    const double *a, *b, *RA;
    double *L, *T;

    if (ws == NULL || ws->initialised != CR_WS_MAGIC || pose == NULL) {
        return cr_finish(info, CR_INVALID_ARGUMENT, -1, 0, 0.0, 0.0, 0.0);
    }
    if (!cr_all_finite(pose, ws->pose_size)) {
        return cr_finish(info, CR_INVALID_ARGUMENT, -1, 0, 0.0, 0.0, 0.0);
    }
    m = ws->m;
    n = ws->n;
    for (k = 0; k < ws->pose_size && k < 6; ++k) {
        p6[ws->pose_index[k]] = pose[k];
    }
    a = ws->a;
    b = ws->b;
    RA = ws->RA;
    ca = cos(p6[3]);
    cb = cos(p6[4]);
    cc = cos(p6[5]);
    sa = sin(p6[3]);
    sb = sin(p6[4]);
    sc = sin(p6[5]);
    R00 = cc * cb;
    R01 = cc * sb * sa - sc * ca;
    R02 = cc * sb * ca + sc * sa;
    R10 = sc * cb;
    R11 = sc * sb * sa + cc * ca;
    R12 = sc * sb * ca - cc * sa;
    R20 = -sb;
    R21 = cb * sa;
    R22 = cb * ca;

    /* computed into scratch (v: m lengths, W: n x m); ws->lengths, ws->AT and the caller's
     * outputs are written only on CR_OK, so a pose error leaves them as they were (cr_core.h) */
    L = ws->v;
    T = ws->W;
    for (i = 0; i < m; ++i) {
        const double *bi = b + 3 * i, *ai = a + 3 * i, *Ri = RA + 9 * i;
        double bx = bi[0], by = bi[1], bz = bi[2];
        double rbx = R00 * bx + R01 * by + R02 * bz;
        double rby = R10 * bx + R11 * by + R12 * bz;
        double rbz = R20 * bx + R21 * by + R22 * bz;
        double px = p6[0] + rbx, py = p6[1] + rby, pz = p6[2] + rbz;
        double dx = px - ai[0], dy = py - ai[1], dz = pz - ai[2];
        double r = ws->rp[i];
        double ux, uy, uz, lf;
        if (r > 0.0) {
            double vx = Ri[0] * dx + Ri[3] * dy + Ri[6] * dz;
            double vy = Ri[1] * dx + Ri[4] * dy + Ri[7] * dz;
            double vz = Ri[2] * dx + Ri[5] * dy + Ri[8] * dz;
            double rho = hypot(vx, vy);
            double BM, gam, q1, beta, loc_r, lx, ly, lz, cx, cy, cz;
            if (rho < ws->settings.swivel_tol) {
                return cr_finish(info, CR_POSE_ON_SWIVEL_AXIS, i, 0, 0.0, 0.0, 0.0);
            }
            BM = sqrt((rho - r) * (rho - r) + vz * vz);
            if (BM <= r) {
                return cr_finish(info, CR_POSE_INSIDE_PULLEY, i, 0, 0.0, 0.0, 0.0);
            }
            if (BM <= ws->settings.anchor_tol) {
                return cr_finish(info, CR_POSE_AT_ANCHOR, i, 0, 0.0, 0.0, 0.0);
            }
            gam = atan2(vy, vx);
            lf = sqrt(BM * BM - r * r);
            q1 = lf / BM;
            q1 = q1 > 1.0 ? 1.0 : (q1 < -1.0 ? -1.0 : q1);
            /* signed second angle, mod 2 pi: a tangent point also for rho < r_p */
            beta = mod_two_pi(acos(q1) + atan2(rho - r, vz));
            L[i] = lf + r * beta;
            loc_r = r * (1.0 - cos(beta));
            lx = cos(gam) * loc_r;
            ly = sin(gam) * loc_r;
            lz = r * sin(beta);
            cx = ai[0] + Ri[0] * lx + Ri[1] * ly + Ri[2] * lz;
            cy = ai[1] + Ri[3] * lx + Ri[4] * ly + Ri[5] * lz;
            cz = ai[2] + Ri[6] * lx + Ri[7] * ly + Ri[8] * lz;
            ux = (cx - px) / lf;
            uy = (cy - py) / lf;
            uz = (cz - pz) / lf;
        } else {
            lf = sqrt(dx * dx + dy * dy + dz * dz);
            if (!(lf > ws->settings.anchor_tol)) {
                return cr_finish(info, CR_POSE_AT_ANCHOR, i, 0, 0.0, 0.0, 0.0);
            }
            L[i] = lf;
            ux = -dx / lf;
            uy = -dy / lf;
            uz = -dz / lf;
        }
        switch (ws->pattern) {
        case CR_PATTERN_3R3T:
            T[0 * m + i] = ux;
            T[1 * m + i] = uy;
            T[2 * m + i] = uz;
            T[3 * m + i] = rby * uz - rbz * uy;
            T[4 * m + i] = rbz * ux - rbx * uz;
            T[5 * m + i] = rbx * uy - rby * ux;
            break;
        case CR_PATTERN_1R2T:
            T[0 * m + i] = ux;
            T[1 * m + i] = uy;
            T[2 * m + i] = rbx * uy - rby * ux;
            break;
        case CR_PATTERN_3T:
            T[0 * m + i] = ux;
            T[1 * m + i] = uy;
            T[2 * m + i] = uz;
            break;
        default:
            T[0 * m + i] = ux;
            T[1 * m + i] = uy;
            break;
        }
        /* a finite pose whose geometry overflows (|pose| ~ 1e154 or more) or a tangent length
         * that rounds to 0 at the pulley: no length or direction exists, never return inf/NaN */
        if (!isfinite(L[i])) {
            return cr_finish(info, CR_INVALID_ARGUMENT, i, 0, 0.0, 0.0, 0.0);
        }
        for (k = 0; k < n; ++k) {
            if (!isfinite(T[k * m + i])) {
                return cr_finish(info, CR_INVALID_ARGUMENT, i, 0, 0.0, 0.0, 0.0);
            }
        }
    }
    for (i = 0; i < m; ++i) {
        ws->lengths[i] = L[i];
        if (lengths != NULL) {
            lengths[i] = L[i];
        }
    }
    for (i = 0; i < n * m; ++i) {
        ws->AT[i] = T[i];
        if (AT != NULL) {
            AT[i] = T[i];
        }
    }
    return cr_finish(info, CR_OK, -1, 0, 0.0, 0.0, 0.0);
}
