/* cr_sim.c - the plant (rigid platform, elastic cables over pulleys, PI drives, object, friction,
 * table), the encoder forward kinematics and the closed loop's sensors and log rows; see cr_sim.h.
 * Port of simulation/_plant_kernel.py and control/_kernels.py::fk_gauss_newton with the same
 * operations in the same order per quantity (the Newton-Euler system solved through its 3x3 Schur
 * complement in both), so the results agree with the Python reference to rounding (tests:
 * tests/test_c_sim.py). The pulley geometry runs in phases over all cables (same operations per
 * cable) so that the square roots of different cables overlap in the pipeline. */
#include "cr_sim.h"

#include <math.h>

#define CR_SIM_PI 3.14159265358979323846

/* work layout of evaluate: R (9), l (m), u (3m), rb (3m); rk4 adds k1..k4, xt (5 nx) */
static int eval_work_doubles(int m) { return 9 + 7 * m; }

size_t cr_sim_work_size(int m)
{
    if (m < 1 || m > CR_MAX_CABLES) return 0;
    return (size_t)(eval_work_doubles(m) + 5 * CR_SIM_NX(m)) * sizeof(double);
}

static void quat_matrix(const double q[], double R[])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0] = 1.0 - 2.0 * (y * y + z * z);
    R[1] = 2.0 * (x * y - w * z);
    R[2] = 2.0 * (x * z + w * y);
    R[3] = 2.0 * (x * y + w * z);
    R[4] = 1.0 - 2.0 * (x * x + z * z);
    R[5] = 2.0 * (y * z - w * x);
    R[6] = 2.0 * (x * z - w * y);
    R[7] = 2.0 * (y * z + w * x);
    R[8] = 1.0 - 2.0 * (x * x + y * y);
}

static void euler_matrix(double al, double be, double ga, double R[])
{
    double ca = cos(al), cb = cos(be), cc = cos(ga);
    double sa = sin(al), sb = sin(be), sc = sin(ga);
    R[0] = cc * cb;
    R[1] = cc * sb * sa - sc * ca;
    R[2] = cc * sb * ca + sc * sa;
    R[3] = sc * cb;
    R[4] = sc * sb * sa + cc * ca;
    R[5] = sc * sb * ca - cc * sa;
    R[6] = -sb;
    R[7] = cb * sa;
    R[8] = cb * ca;
}

static void cross3(double a0, double a1, double a2, double b0, double b1, double b2, double out[])
{
    out[0] = a1 * b2 - a2 * b1;
    out[1] = a2 * b0 - a0 * b2;
    out[2] = a0 * b1 - a1 * b0;
}

/* Port of control/_kernels.py::pulley_geometry: lengths l (m), unit vectors u (m, 3), R b_i rb
 * (m, 3) at position r, orientation R. a/b have row stride `stride` (3 for plain (m, 3) arrays,
 * CR_SIM_NCP for cp). Returns -1 or the first invalid cable. Same operations per cable as the
 * reference, done in phases over all cables (independent square roots and divisions of
 * different cables overlap in the pipeline). */
static int pulley_geometry(int m, const double r[], const double R[], const double *a, const double *b,
                           int stride, const double RA[], const double *rp, int rp_stride, double l[],
                           double u[], double rb[])
{
    double P[3 * CR_MAX_CABLES], V[3 * CR_MAX_CABLES], D[3 * CR_MAX_CABLES];
    double RHO[CR_MAX_CABLES], BMv[CR_MAX_CABLES], LF[CR_MAX_CABLES], CB[CR_MAX_CABLES], SB[CR_MAX_CABLES];
    int state[CR_MAX_CABLES]; /* 0 pulley, 1 standard model, 2 invalid */
    int bad = -1;
    int i, j;
    for (i = 0; i < m; ++i) {
        const double *ai = a + (size_t)i * stride;
        const double *bi = b + (size_t)i * stride;
        const double *A = RA + 9 * (size_t)i;
        double *rbi = rb + 3 * i;
        double px = r[0], py = r[1], pz = r[2], dx, dy, dz, rpi, vx, vy, vz;
        for (j = 0; j < 3; ++j) rbi[j] = R[3 * j] * bi[0] + R[3 * j + 1] * bi[1] + R[3 * j + 2] * bi[2];
        px += rbi[0];
        py += rbi[1];
        pz += rbi[2];
        P[3 * i] = px;
        P[3 * i + 1] = py;
        P[3 * i + 2] = pz;
        dx = px - ai[0];
        dy = py - ai[1];
        dz = pz - ai[2];
        D[3 * i] = dx;
        D[3 * i + 1] = dy;
        D[3 * i + 2] = dz;
        rpi = rp[(size_t)i * rp_stride];
        state[i] = rpi <= 0.0;
        vx = A[0] * dx + A[3] * dy + A[6] * dz;
        vy = A[1] * dx + A[4] * dy + A[7] * dz;
        vz = A[2] * dx + A[5] * dy + A[8] * dz;
        V[3 * i] = vx;
        V[3 * i + 1] = vy;
        V[3 * i + 2] = vz;
        RHO[i] = sqrt(vx * vx + vy * vy);
    }
    for (i = 0; i < m; ++i) {
        double rpi = rp[(size_t)i * rp_stride], rho = RHO[i], vz = V[3 * i + 2];
        BMv[i] = sqrt((rho - rpi) * (rho - rpi) + vz * vz);
    }
    for (i = 0; i < m; ++i) {
        double rpi = rp[(size_t)i * rp_stride], BM = BMv[i];
        if (state[i] == 0 && (RHO[i] < 1e-12 || BM <= rpi)) state[i] = 2;
        LF[i] = state[i] == 0 ? sqrt(BM * BM - rpi * rpi) : 1.0;
    }
    for (i = 0; i < m; ++i) {
        double rpi = rp[(size_t)i * rp_stride], BM = BMv[i], lf = LF[i], c1, s1, c2, s2;
        if (state[i] != 0) {
            CB[i] = 1.0;
            SB[i] = 0.0;
            continue;
        }
        c1 = lf / BM;
        s1 = rpi / BM;
        c2 = V[3 * i + 2] / BM;
        s2 = (RHO[i] - rpi) / BM;
        CB[i] = c1 * c2 - s1 * s2;
        SB[i] = s1 * c2 + c1 * s2;
    }
    for (i = 0; i < m; ++i) {
        const double *ai = a + (size_t)i * stride;
        const double *A = RA + 9 * (size_t)i;
        double *ui = u + 3 * i;
        double rpi = rp[(size_t)i * rp_stride];
        double cg, sg, lf, beta, loc_r, lv[3];
        if (state[i] == 1) {
            double dx = D[3 * i], dy = D[3 * i + 1], dz = D[3 * i + 2];
            double ln = sqrt(dx * dx + dy * dy + dz * dz);
            if (ln <= 0.0) {
                if (bad < 0) bad = i;
                ln = 1.0;
            }
            l[i] = ln;
            ui[0] = -dx / ln;
            ui[1] = -dy / ln;
            ui[2] = -dz / ln;
            continue;
        }
        if (state[i] == 2) {
            if (bad < 0) bad = i;
            l[i] = 1.0;
            ui[0] = 0.0;
            ui[1] = 0.0;
            ui[2] = 1.0;
            continue;
        }
        cg = V[3 * i] / RHO[i];
        sg = V[3 * i + 1] / RHO[i];
        lf = LF[i];
        beta = atan2(SB[i], CB[i]);
        if (beta < 0.0) beta += 2.0 * CR_SIM_PI;
        l[i] = lf + rpi * beta;
        loc_r = rpi * (1.0 - CB[i]);
        lv[0] = cg * loc_r;
        lv[1] = sg * loc_r;
        lv[2] = rpi * SB[i];
        for (j = 0; j < 3; ++j) {
            double Cj = ai[j] + A[3 * j] * lv[0] + A[3 * j + 1] * lv[1] + A[3 * j + 2] * lv[2];
            ui[j] = (Cj - P[3 * i + j]) / lf;
        }
    }
    return bad;
}

/* tanh(v) from exp (the core links only the libm functions listed in tests/test_c_core.py): an odd
 * series below 1e-3 (error < 1e-28), 1 - 2 / (e^{2|v|} + 1) up to 20 (absolute error ~2e-16),
 * +-1 beyond (tanh(20) = 1 - 8e-18). */
static double tanh_exp(double v)
{
    double a = fabs(v), r;
    if (a < 1e-3) {
        double a2 = a * a;
        r = a * (1.0 - a2 * (1.0 / 3.0 - a2 * (2.0 / 15.0 - a2 * (17.0 / 315.0))));
    } else if (a < 20.0) {
        r = 1.0 - 2.0 / (exp(2.0 * a) + 1.0);
    } else {
        r = a == a ? 1.0 : a; /* NaN stays NaN */
    }
    return v < 0.0 ? -r : r;
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

static int eval_core(int m, const double x[], const double omc[], double s_load, const double jam[],
                     const double cp[], const double RA[], const double sp[], double dx[], double f_plat[],
                     double f_winch[], double tau[], double ldot[], double *w)
{
    double *R = w, *l = w + 9, *u = w + 9 + m, *rb = w + 9 + 4 * m;
    double F[3] = {0.0, 0.0, 0.0}, Mo[3] = {0.0, 0.0, 0.0}, c[3], mv[3];
    double Io[9], rhs[6], acc[6], rho3[3];
    double vx = x[7], vy = x[8], vz = x[9], wx = x[10], wy = x[11], wz = x[12];
    int locked = sp[CR_SP_LOCKED] > 0.5;
    double mu = sp[CR_SP_FRICTION], veps = sp[CR_SP_FRICTION_SPEED];
    double kpv = sp[CR_SP_KP_VELOCITY], kiv = sp[CR_SP_KI_VELOCITY];
    double g0 = sp[CR_SP_GRAVITY], g1 = sp[CR_SP_GRAVITY + 1], g2 = sp[CR_SP_GRAVITY + 2];
    double mp, pcx, pcy, pcz, mo, hx, hy, hz, mb, rx, ry, rz, rr, Iw0, Iw1, Iw2, cc[3], gy[3], ax[3];
    double qw, qx, qy, qz;
    int bad, mode, i, j, k0 = 13 + 3 * m;

    quat_matrix(x + 3, R);
    bad = pulley_geometry(m, x, R, cp, cp + 3, CR_SIM_NCP, RA, cp + 6, CR_SIM_NCP, l, u, rb);
    for (i = 0; i < m; ++i) {
        const double *ci = cp + (size_t)i * CR_SIM_NCP;
        const double *ui = u + 3 * i;
        double ld, RD, iG, phi, om, lu, lud, e, f, fw;
        cross3(wx, wy, wz, rb[3 * i], rb[3 * i + 1], rb[3 * i + 2], c);
        ld = -(ui[0] * (vx + c[0]) + ui[1] * (vy + c[1]) + ui[2] * (vz + c[2]));
        ldot[i] = ld;
        RD = ci[7];
        iG = ci[8];
        phi = x[13 + i];
        om = x[13 + m + i];
        lu = ci[9] + RD * phi / iG;
        lud = RD * om / iG;
        e = l[i] - lu;
        f = 0.0;
        if (e > 0.0) {
            f = ci[10] / lu * e + ci[11] * (ld - lud);
            if (f < 0.0) f = 0.0;
        }
        f_plat[i] = f;
        fw = f;
        if (mu > 0.0) fw = f * (1.0 - mu * tanh_exp(lud / veps));
        f_winch[i] = fw;
        F[0] += f * ui[0];
        F[1] += f * ui[1];
        F[2] += f * ui[2];
        cross3(rb[3 * i], rb[3 * i + 1], rb[3 * i + 2], f * ui[0], f * ui[1], f * ui[2], mv);
        Mo[0] += mv[0];
        Mo[1] += mv[1];
        Mo[2] += mv[2];
        if (locked) {
            dx[13 + i] = 0.0;
            dx[13 + m + i] = 0.0;
            dx[13 + 2 * m + i] = 0.0;
            tau[i] = 0.0;
        } else {
            double err = omc[i] - om;
            double t_raw = kpv * err + x[13 + 2 * m + i];
            double tmax = ci[13];
            double t = clampd(t_raw, -tmax, tmax);
            double dz = kiv * err;
            tau[i] = t;
            if ((t_raw > tmax && err > 0.0) || (t_raw < -tmax && err < 0.0)) dz = 0.0;
            dx[13 + i] = om;
            dx[13 + m + i] = (t + fw * RD / iG) / ci[12];
            dx[13 + 2 * m + i] = dz;
        }
    }
    mp = sp[CR_SP_M_PLATFORM];
    pcx = R[0] * sp[35] + R[1] * sp[36] + R[2] * sp[37];
    pcy = R[3] * sp[35] + R[4] * sp[36] + R[5] * sp[37];
    pcz = R[6] * sp[35] + R[7] * sp[36] + R[8] * sp[37];
    F[0] += mp * g0;
    F[1] += mp * g1;
    F[2] += mp * g2;
    cross3(pcx, pcy, pcz, mp * g0, mp * g1, mp * g2, mv);
    Mo[0] += mv[0];
    Mo[1] += mv[1];
    Mo[2] += mv[2];
    mode = (int)floor(sp[CR_SP_MODE] + 0.5);
    mo = sp[CR_SP_M_OBJ];
    hx = R[0] * sp[21] + R[1] * sp[22] + R[2] * sp[23];
    hy = R[3] * sp[21] + R[4] * sp[22] + R[5] * sp[23];
    hz = R[6] * sp[21] + R[7] * sp[22] + R[8] * sp[23];
    for (j = 0; j < 6; ++j) dx[k0 + j] = 0.0;
    if (mode == 1) {
        double ocx = R[0] * sp[30] + R[1] * sp[31] + R[2] * sp[32];
        double ocy = R[3] * sp[30] + R[4] * sp[31] + R[5] * sp[32];
        double ocz = R[6] * sp[30] + R[7] * sp[31] + R[8] * sp[32];
        double wg0 = s_load * mo * g0, wg1 = s_load * mo * g1, wg2 = s_load * mo * g2;
        F[0] += wg0;
        F[1] += wg1;
        F[2] += wg2;
        cross3(ocx, ocy, ocz, wg0, wg1, wg2, mv);
        Mo[0] += mv[0];
        Mo[1] += mv[1];
        Mo[2] += mv[2];
        F[0] += jam[0];
        F[1] += jam[1];
        F[2] += jam[2];
        cross3(hx, hy, hz, jam[0], jam[1], jam[2], mv);
        Mo[0] += mv[0];
        Mo[1] += mv[1];
        Mo[2] += mv[2];
    } else if (mode == 2) {
        double hvx, hvy, hvz, dxo, dyo, dzo, dist, rvx, rvy, rvz, Fo0, Fo1, Fo2, td;
        cross3(wx, wy, wz, hx, hy, hz, c);
        hvx = vx + c[0];
        hvy = vy + c[1];
        hvz = vz + c[2];
        dxo = x[k0] - (x[0] + hx);
        dyo = x[k0 + 1] - (x[1] + hy);
        dzo = x[k0 + 2] - (x[2] + hz);
        dist = sqrt(dxo * dxo + dyo * dyo + dzo * dzo);
        rvx = x[k0 + 3] - hvx;
        rvy = x[k0 + 4] - hvy;
        rvz = x[k0 + 5] - hvz;
        Fo0 = s_load * mo * g0 + jam[0];
        Fo1 = s_load * mo * g1 + jam[1];
        Fo2 = s_load * mo * g2 + jam[2];
        if (dist > 1e-9) {
            double n0 = dxo / dist, n1 = dyo / dist, n2 = dzo / dist;
            double ext = dist - sp[CR_SP_HOOK_LENGTH];
            double rdot = n0 * rvx + n1 * rvy + n2 * rvz;
            double T = 0.0, ds, p0, p1, p2;
            if (ext > 0.0) {
                T = sp[CR_SP_HOOK_STIFFNESS] * ext + sp[CR_SP_HOOK_DAMPING] * rdot;
                if (T < 0.0) T = 0.0;
            }
            ds = sp[CR_SP_SWING_DAMPING];
            p0 = T * n0 + ds * (rvx - rdot * n0);
            p1 = T * n1 + ds * (rvy - rdot * n1);
            p2 = T * n2 + ds * (rvz - rdot * n2);
            Fo0 -= p0;
            Fo1 -= p1;
            Fo2 -= p2;
            F[0] += p0;
            F[1] += p1;
            F[2] += p2;
            cross3(hx, hy, hz, p0, p1, p2, mv);
            Mo[0] += mv[0];
            Mo[1] += mv[1];
            Mo[2] += mv[2];
        }
        td = (1.0 - s_load) * sp[CR_SP_TABLE_DAMPING];
        Fo0 -= td * x[k0 + 3];
        Fo1 -= td * x[k0 + 4];
        Fo2 -= td * x[k0 + 5];
        dx[k0 + 0] = x[k0 + 3];
        dx[k0 + 1] = x[k0 + 4];
        dx[k0 + 2] = x[k0 + 5];
        dx[k0 + 3] = Fo0 / mo;
        dx[k0 + 4] = Fo1 / mo;
        dx[k0 + 5] = Fo2 / mo;
    }
    /* Newton-Euler about the platform origin with the cog at rho = R c. The 6x6 system
     * [m I, -m [rho]x; m [rho]x, I_o] [a; alpha] = rhs (the reference solves it as it stands) is
     * solved through its Schur complement: I_o + m [rho]x^2 = I_c (inertia about the cog, world),
     * alpha = I_c^-1 (rhs_ang - rho x rhs_lin), a = rhs_lin / m + rho x alpha. */
    mb = sp[CR_SP_M_BODY];
    rx = R[0] * sp[1] + R[1] * sp[2] + R[2] * sp[3];
    ry = R[3] * sp[1] + R[4] * sp[2] + R[5] * sp[3];
    rz = R[6] * sp[1] + R[7] * sp[2] + R[8] * sp[3];
    {
        const double *Ib = sp + CR_SP_I_BODY;
        double RI[9], Ic[9], Ci[9], RC[9], Iw[9], det, t[3], al[3];
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j)
                RI[3 * i + j] = R[3 * i] * Ib[j] + R[3 * i + 1] * Ib[3 + j] + R[3 * i + 2] * Ib[6 + j];
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j)
                Ic[3 * i + j] = RI[3 * i] * R[3 * j] + RI[3 * i + 1] * R[3 * j + 1] + RI[3 * i + 2] * R[3 * j + 2];
        rr = rx * rx + ry * ry + rz * rz;
        rho3[0] = rx;
        rho3[1] = ry;
        rho3[2] = rz;
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j) Io[3 * i + j] = Ic[3 * i + j] + mb * ((i == j ? rr : 0.0) - rho3[i] * rho3[j]);
        /* inverse of the body-frame inertia about the cog (cofactors), rotated: I_c^-1 = R Ib^-1 R^T */
        Ci[0] = Ib[4] * Ib[8] - Ib[5] * Ib[7];
        Ci[1] = Ib[2] * Ib[7] - Ib[1] * Ib[8];
        Ci[2] = Ib[1] * Ib[5] - Ib[2] * Ib[4];
        Ci[3] = Ib[5] * Ib[6] - Ib[3] * Ib[8];
        Ci[4] = Ib[0] * Ib[8] - Ib[2] * Ib[6];
        Ci[5] = Ib[2] * Ib[3] - Ib[0] * Ib[5];
        Ci[6] = Ib[3] * Ib[7] - Ib[4] * Ib[6];
        Ci[7] = Ib[1] * Ib[6] - Ib[0] * Ib[7];
        Ci[8] = Ib[0] * Ib[4] - Ib[1] * Ib[3];
        det = Ib[0] * Ci[0] + Ib[1] * Ci[3] + Ib[2] * Ci[6];
        for (i = 0; i < 9; ++i) Ci[i] /= det;
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j)
                RC[3 * i + j] = R[3 * i] * Ci[j] + R[3 * i + 1] * Ci[3 + j] + R[3 * i + 2] * Ci[6 + j];
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j)
                Iw[3 * i + j] = RC[3 * i] * R[3 * j] + RC[3 * i + 1] * R[3 * j + 1] + RC[3 * i + 2] * R[3 * j + 2];
        cross3(wx, wy, wz, rx, ry, rz, c);
        cross3(wx, wy, wz, c[0], c[1], c[2], cc);
        Iw0 = Io[0] * wx + Io[1] * wy + Io[2] * wz;
        Iw1 = Io[3] * wx + Io[4] * wy + Io[5] * wz;
        Iw2 = Io[6] * wx + Io[7] * wy + Io[8] * wz;
        cross3(wx, wy, wz, Iw0, Iw1, Iw2, gy);
        rhs[0] = F[0] - mb * cc[0];
        rhs[1] = F[1] - mb * cc[1];
        rhs[2] = F[2] - mb * cc[2];
        rhs[3] = Mo[0] - gy[0];
        rhs[4] = Mo[1] - gy[1];
        rhs[5] = Mo[2] - gy[2];
        cross3(rx, ry, rz, rhs[0], rhs[1], rhs[2], t);
        t[0] = rhs[3] - t[0];
        t[1] = rhs[4] - t[1];
        t[2] = rhs[5] - t[2];
        for (i = 0; i < 3; ++i) al[i] = Iw[3 * i] * t[0] + Iw[3 * i + 1] * t[1] + Iw[3 * i + 2] * t[2];
        cross3(rx, ry, rz, al[0], al[1], al[2], t);
        for (i = 0; i < 3; ++i) {
            acc[i] = rhs[i] / mb + t[i];
            acc[3 + i] = al[i];
        }
    }
    dx[0] = vx;
    dx[1] = vy;
    dx[2] = vz;
    qw = x[3];
    qx = x[4];
    qy = x[5];
    qz = x[6];
    dx[3] = -0.5 * (wx * qx + wy * qy + wz * qz);
    cross3(wx, wy, wz, qx, qy, qz, ax);
    dx[4] = 0.5 * (qw * wx + ax[0]);
    dx[5] = 0.5 * (qw * wy + ax[1]);
    dx[6] = 0.5 * (qw * wz + ax[2]);
    for (j = 0; j < 6; ++j) dx[7 + j] = acc[j];
    return bad;
}

int cr_sim_evaluate(int m, const double x[], const double omc[], double s_load, const double jam[],
                    const double cp[], const double RA[], const double sp[], double dx[], double f_plat[],
                    double f_winch[], double tau[], double ldot[], void *work)
{
    if (m < 1 || m > CR_MAX_CABLES || !x || !omc || !jam || !cp || !RA || !sp || !dx || !f_plat || !f_winch ||
        !tau || !ldot || !work)
        return CR_SIM_BAD_ARGUMENT;
    return eval_core(m, x, omc, s_load, jam, cp, RA, sp, dx, f_plat, f_winch, tau, ldot, (double *)work);
}

int cr_sim_rk4_advance(int m, double x[], double omc[], double s0, double s1, const double jam0[],
                       const double jam1[], const double cp[], const double RA[], const double sp[], double dt,
                       int n_sub, double f_plat[], double f_winch[], double tau[], double ldot[], void *work)
{
    double *w = (double *)work;
    double *k1, *k2, *k3, *k4, *xt;
    double jam[3], T, qn;
    int nx = CR_SIM_NX(m);
    int bad = -1, b, i, j, k, stage;
    if (m < 1 || m > CR_MAX_CABLES || n_sub < 1 || n_sub > CR_SIM_MAX_SUBSTEPS || !(dt > 0.0) || !x || !omc ||
        !jam0 || !jam1 || !cp || !RA || !sp || !f_plat || !f_winch || !tau || !ldot || !work)
        return CR_SIM_BAD_ARGUMENT;
    k1 = w + eval_work_doubles(m);
    k2 = k1 + nx;
    k3 = k2 + nx;
    k4 = k3 + nx;
    xt = k4 + nx;
    for (i = 0; i < m; ++i) {
        double wmax = cp[(size_t)i * CR_SIM_NCP + 14];
        double v = omc[i];
        if (!isfinite(v)) v = 0.0;
        omc[i] = clampd(v, -wmax, wmax);
    }
    T = dt * n_sub;
    for (k = 0; k < n_sub; ++k) {
        for (stage = 0; stage < 4; ++stage) {
            double frac, s;
            const double *src;
            double *out;
            if (stage == 0) {
                frac = k * dt / T;
                src = x;
                out = k1;
            } else if (stage == 1) {
                frac = (k + 0.5) * dt / T;
                for (j = 0; j < nx; ++j) xt[j] = x[j] + 0.5 * dt * k1[j];
                src = xt;
                out = k2;
            } else if (stage == 2) {
                frac = (k + 0.5) * dt / T;
                for (j = 0; j < nx; ++j) xt[j] = x[j] + 0.5 * dt * k2[j];
                src = xt;
                out = k3;
            } else {
                frac = (k + 1.0) * dt / T;
                for (j = 0; j < nx; ++j) xt[j] = x[j] + dt * k3[j];
                src = xt;
                out = k4;
            }
            s = s0 + (s1 - s0) * frac;
            for (j = 0; j < 3; ++j) jam[j] = jam0[j] + (jam1[j] - jam0[j]) * frac;
            b = eval_core(m, src, omc, s, jam, cp, RA, sp, out, f_plat, f_winch, tau, ldot, w);
            if (b >= 0 && bad < 0) bad = b;
        }
        for (j = 0; j < nx; ++j) x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        qn = sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]);
        for (j = 3; j < 7; ++j) x[j] /= qn;
    }
    for (j = 0; j < 3; ++j) jam[j] = jam1[j];
    b = eval_core(m, x, omc, s1, jam, cp, RA, sp, k1, f_plat, f_winch, tau, ldot, w);
    if (b >= 0 && bad < 0) bad = b;
    if (bad < 0) {
        for (j = 0; j < nx; ++j)
            if (!isfinite(x[j])) return m;
    }
    return bad;
}

int cr_plant_advance(const cr_plant *p, double s0, double s1, double dt, int n_sub)
{
    if (!p) return CR_SIM_BAD_ARGUMENT;
    return cr_sim_rk4_advance(p->m, p->x, p->omc, s0, s1, p->jam0, p->jam1, p->cp, p->RA, p->sp, dt, n_sub,
                              p->f_plat, p->f_winch, p->tau, p->ldot, p->work);
}

int cr_plant_cycle(const cr_plant *p, const double omega[], double s0, double s1, double jz0, double jz1,
                   double dt, int n_sub)
{
    int i;
    if (!p || !omega || !p->omc || !p->jam0 || !p->jam1 || p->m < 1 || p->m > CR_MAX_CABLES)
        return CR_SIM_BAD_ARGUMENT;
    for (i = 0; i < p->m; ++i) p->omc[i] = omega[i];
    p->jam0[0] = 0.0;
    p->jam0[1] = 0.0;
    p->jam0[2] = jz0;
    p->jam1[0] = 0.0;
    p->jam1[1] = 0.0;
    p->jam1[2] = jz1;
    return cr_plant_advance(p, s0, s1, dt, n_sub);
}

int cr_plant_evaluate(const cr_plant *p, double s_load)
{
    if (!p) return CR_SIM_BAD_ARGUMENT;
    return cr_sim_evaluate(p->m, p->x, p->omc, s_load, p->jam1, p->cp, p->RA, p->sp, p->dx, p->f_plat,
                           p->f_winch, p->tau, p->ldot, p->work);
}

int cr_plant_sense(const cr_plant *p, double q, double inv_q, const double bias[], const double noise[],
                   double enc[], double fmeas[])
{
    int i, m;
    if (!p || !p->x || !p->f_winch || !bias || !noise || !enc || !fmeas || p->m < 1 || p->m > CR_MAX_CABLES)
        return CR_SIM_BAD_ARGUMENT;
    m = p->m;
    for (i = 0; i < m; ++i) {
        enc[i] = rint(p->x[13 + i] * inv_q) * q;
        fmeas[i] = (p->f_winch[i] + bias[i]) + noise[i];
    }
    return 0;
}

int cr_loop_sense(const cr_sim_loop *lp)
{
    if (!lp || !lp->plant || !lp->noise || lp->row < 0 || lp->row >= lp->n_noise) return CR_SIM_BAD_ARGUMENT;
    return cr_plant_sense(lp->plant, lp->q, lp->inv_q, lp->bias, lp->noise + (size_t)lp->row * lp->plant->m,
                          lp->enc, lp->fmeas);
}

int cr_loop_cycle(cr_sim_loop *lp, double s0, double s1, double jz0, double jz1)
{
    int r;
    if (!lp || !lp->plant) return CR_SIM_BAD_ARGUMENT;
    r = cr_plant_cycle(lp->plant, lp->omega, s0, s1, jz0, jz1, lp->dt, lp->n_sub);
    if (r == CR_SIM_BAD_ARGUMENT) return r;
    lp->row += 1;
    if (lp->sense_after && lp->row < lp->n_noise) (void)cr_loop_sense(lp);
    return r;
}

/* ---- forward kinematics ------------------------------------------------------------------ */

/* work of cr_sim_fk: R (9), l (m), u (3m), rb (3m), AT (6m), J (6m), resid (m) */
size_t cr_sim_fk_work_size(int m)
{
    if (m < 1 || m > CR_MAX_CABLES) return 0;
    return (size_t)(9 + 20 * m) * sizeof(double);
}

static int ik_structure(int m, const double y[], const double a[], const double b[], const double RA[],
                        const double rp[], double R[], double l[], double u[], double rb[], double AT[])
{
    int bad, i;
    euler_matrix(y[3], y[4], y[5], R);
    bad = pulley_geometry(m, y, R, a, b, 3, RA, rp, 1, l, u, rb);
    for (i = 0; i < m; ++i) {
        const double *ui = u + 3 * i, *ri = rb + 3 * i;
        AT[0 * m + i] = ui[0];
        AT[1 * m + i] = ui[1];
        AT[2 * m + i] = ui[2];
        AT[3 * m + i] = ri[1] * ui[2] - ri[2] * ui[1];
        AT[4 * m + i] = ri[2] * ui[0] - ri[0] * ui[2];
        AT[5 * m + i] = ri[0] * ui[1] - ri[1] * ui[0];
    }
    return bad;
}

/* Solve the 6x6 system A s = g by Gaussian elimination with partial pivoting (as LAPACK's gesv).
 * Returns 0, or 1 if A is singular (exact zero pivot). A and g are overwritten. */
static int solve6(double A[36], double g[6], double s[6])
{
    int i, j, k;
    for (k = 0; k < 6; ++k) {
        int p = k;
        double best = fabs(A[6 * k + k]);
        for (i = k + 1; i < 6; ++i) {
            if (fabs(A[6 * i + k]) > best) {
                best = fabs(A[6 * i + k]);
                p = i;
            }
        }
        if (!(best > 0.0)) return 1;
        if (p != k) {
            double t;
            for (j = 0; j < 6; ++j) {
                t = A[6 * k + j];
                A[6 * k + j] = A[6 * p + j];
                A[6 * p + j] = t;
            }
            t = g[k];
            g[k] = g[p];
            g[p] = t;
        }
        for (i = k + 1; i < 6; ++i) {
            double f = A[6 * i + k] / A[6 * k + k];
            if (f == 0.0) continue;
            for (j = k + 1; j < 6; ++j) A[6 * i + j] -= f * A[6 * k + j];
            g[i] -= f * g[k];
        }
    }
    for (i = 5; i >= 0; --i) {
        double v = g[i];
        for (j = i + 1; j < 6; ++j) v -= A[6 * i + j] * s[j];
        s[i] = v / A[6 * i + i];
    }
    return 0;
}

int cr_sim_fk(int m, const double lengths[], const double guess[], const double a[], const double b[],
              const double RA[], const double rp[], int iterations, double tol, double out[],
              double *residual, void *work)
{
    double *w = (double *)work;
    double *R, *l, *u, *rb, *AT, *J, *resid;
    double y[6], JTJ[36], g[6], step[6];
    int it, i, j, k;
    if (m < 1 || m > CR_MAX_CABLES || iterations < 0 || iterations > CR_SIM_MAX_FK_ITER || !lengths || !guess ||
        !a || !b || !RA || !rp || !out || !residual || !work)
        return CR_SIM_BAD_ARGUMENT;
    R = w;
    l = R + 9;
    u = l + m;
    rb = u + 3 * m;
    AT = rb + 3 * m;
    J = AT + 6 * m;
    resid = J + 6 * m;
    for (j = 0; j < 6; ++j) y[j] = guess[j];
    for (it = 0; it < iterations; ++it) {
        double be, ga, e00, e10, e20, e01, e11, smax;
        if (ik_structure(m, y, a, b, RA, rp, R, l, u, rb, AT) >= 0) {
            for (j = 0; j < 6; ++j) out[j] = y[j];
            *residual = HUGE_VAL;
            return 0;
        }
        be = y[4];
        ga = y[5];
        e00 = cos(ga) * cos(be);
        e10 = sin(ga) * cos(be);
        e20 = -sin(be);
        e01 = -sin(ga);
        e11 = cos(ga);
        for (i = 0; i < m; ++i) {
            double *Ji = J + 6 * i;
            resid[i] = l[i] - lengths[i];
            Ji[0] = -AT[0 * m + i];
            Ji[1] = -AT[1 * m + i];
            Ji[2] = -AT[2 * m + i];
            Ji[3] = -(AT[3 * m + i] * e00 + AT[4 * m + i] * e10 + AT[5 * m + i] * e20);
            Ji[4] = -(AT[3 * m + i] * e01 + AT[4 * m + i] * e11);
            Ji[5] = -AT[5 * m + i];
        }
        for (j = 0; j < 6; ++j) {
            double s = 0.0;
            for (i = 0; i < m; ++i) s += J[6 * i + j] * resid[i];
            g[j] = s;
            for (k = 0; k < 6; ++k) {
                double t = 0.0;
                for (i = 0; i < m; ++i) t += J[6 * i + j] * J[6 * i + k];
                JTJ[6 * j + k] = t;
            }
        }
        if (solve6(JTJ, g, step)) { /* singular normal equations (Python: LinAlgError) */
            for (j = 0; j < 6; ++j) out[j] = y[j];
            *residual = HUGE_VAL;
            return 0;
        }
        smax = 0.0;
        for (j = 0; j < 6; ++j) {
            y[j] -= step[j];
            if (fabs(step[j]) > smax || step[j] != step[j]) smax = step[j] != step[j] ? HUGE_VAL : fabs(step[j]);
        }
        if (smax < tol) break;
    }
    ik_structure(m, y, a, b, RA, rp, R, l, u, rb, AT);
    {
        double r = 0.0;
        for (i = 0; i < m; ++i) {
            double d = fabs(l[i] - lengths[i]);
            if (d > r || d != d) r = d;
        }
        *residual = r;
    }
    for (j = 0; j < 6; ++j) out[j] = y[j];
    return 0;
}

/* ---- logging ------------------------------------------------------------------------------ */

void cr_sim_state_pose(const double x[], double out[])
{
    double R[9];
    quat_matrix(x + 3, R);
    out[0] = x[0];
    out[1] = x[1];
    out[2] = x[2];
    out[4] = atan2(-R[6], hypot(R[0], R[3]));
    out[3] = atan2(R[7], R[8]);
    out[5] = atan2(R[3], R[0]);
}

int cr_sim_log_sample(const cr_plant *p, cr_sim_log *lg)
{
    int m, i, r;
    size_t o6, om;
    double resid;
    if (!p || !lg || !p->x || !p->f_plat || !p->tau || !p->omc || !lg->true_pose || !lg->encoder_pose ||
        !lg->forces_true || !lg->forces_measured || !lg->motor_angles || !lg->omega_cmd || !lg->motor_torques ||
        !lg->enc || !lg->fmeas || !lg->l0 || !lg->c_len || !lg->fk_pose || !lg->fk_lengths || !lg->fk_work)
        return CR_SIM_BAD_ARGUMENT;
    m = p->m;
    r = lg->row;
    if (m != lg->m || m < 1 || m > CR_MAX_CABLES || r < 0 || r >= lg->n_rows) return CR_SIM_BAD_ARGUMENT;
    for (i = 0; i < m; ++i) lg->fk_lengths[i] = lg->l0[i] + lg->c_len[i] * lg->enc[i];
    o6 = (size_t)r * 6;
    if (cr_sim_fk(m, lg->fk_lengths, lg->fk_pose, lg->a, lg->b, lg->RA, lg->rp, lg->fk_iterations, lg->fk_tol,
                  lg->encoder_pose + o6, &resid, lg->fk_work) != 0)
        return CR_SIM_BAD_ARGUMENT;
    for (i = 0; i < 6; ++i) lg->fk_pose[i] = lg->encoder_pose[o6 + i];
    cr_sim_state_pose(p->x, lg->true_pose + o6);
    om = (size_t)r * (size_t)m;
    for (i = 0; i < m; ++i) {
        lg->forces_true[om + i] = p->f_plat[i];
        lg->forces_measured[om + i] = lg->fmeas[i];
        lg->motor_angles[om + i] = lg->enc[i];
        lg->omega_cmd[om + i] = lg->omega ? lg->omega[i] : p->omc[i];
        lg->motor_torques[om + i] = p->tau[i];
    }
    lg->row = r + 1;
    return 0;
}
