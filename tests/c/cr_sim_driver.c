/* cr_sim_driver.c - runs the plant kernels of cr_sim.c on cases read from a file (for the
 * sanitizer build in tests/test_c_sim.py). Test program, not part of the core.
 *
 * Input (native doubles/ints): int m, int ncase; cp (m*15), RA (m*9), sp (38), then per case:
 * x (nx), omc (m), s0, s1, jam0 (3), jam1 (3), dt, int n_sub. Then int nfk; a (3m), b (3m), rp (m)
 * and per FK case: lengths (m), guess (6).
 * Then enc, fmeas, l0, c_len (m each) for one log row.
 * Output per case: evaluate: dx (nx), f_plat, f_winch, tau, ldot (m each), int bad; rk4: x (nx),
 * omc (m), f_plat, f_winch, tau, ldot, int bad. Per FK case: out (6), residual. Then the log row
 * written by cr_sim_log_sample from the last case's state (true pose, encoder pose (6 each),
 * forces, readings, angles, command, torques (m each)); the state x (nx) and f_plat, f_winch, tau,
 * ldot after one cr_plant_cycle; and the return codes of the refused calls (ints: 7 bad
 * arguments, the sum of two zero sizes, cr_plant_advance(NULL), a second log row). */
#include <stdio.h>
#include <stdlib.h>

#include "cr_sim.h"

static int rd(FILE *f, void *p, size_t size, size_t n) { return fread(p, size, n, f) == n; }

int main(int argc, char **argv)
{
    FILE *in, *out;
    int m, ncase, nfk, c, nx, n_sub, ret = 0;
    double *cp, *RA, *sp, *x, *omc, *dx, *o, *work, *a, *b, *rp, *len, s0, s1, dt, jam0[3], jam1[3], y[6],
        guess[6], resid;
    int codes[12];
    cr_sim_loop lp;
    double lg_in[4 * CR_MAX_CABLES], row[12 + 5 * CR_MAX_CABLES], fk_pose[6], fk_len[CR_MAX_CABLES];
    cr_plant pl;
    cr_sim_log lg;
    if (argc != 3) return 2;
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (!in || !out) return 2;
    if (!rd(in, &m, sizeof m, 1) || !rd(in, &ncase, sizeof ncase, 1) || m < 1 || m > CR_MAX_CABLES) return 3;
    nx = CR_SIM_NX(m);
    cp = malloc(sizeof(double) * (size_t)m * CR_SIM_NCP);
    RA = malloc(sizeof(double) * (size_t)m * 9);
    sp = malloc(sizeof(double) * CR_SIM_NSP);
    x = malloc(sizeof(double) * (size_t)nx);
    dx = malloc(sizeof(double) * (size_t)nx);
    omc = malloc(sizeof(double) * (size_t)m);
    o = malloc(sizeof(double) * (size_t)m * 4);
    work = malloc(cr_sim_work_size(m));
    if (!cp || !RA || !sp || !x || !dx || !omc || !o || !work) return 4;
    if (!rd(in, cp, sizeof(double), (size_t)m * CR_SIM_NCP) || !rd(in, RA, sizeof(double), (size_t)m * 9) ||
        !rd(in, sp, sizeof(double), CR_SIM_NSP))
        return 3;
    for (c = 0; c < ncase; ++c) {
        int bad;
        if (!rd(in, x, sizeof(double), (size_t)nx) || !rd(in, omc, sizeof(double), (size_t)m) ||
            !rd(in, &s0, sizeof s0, 1) || !rd(in, &s1, sizeof s1, 1) || !rd(in, jam0, sizeof(double), 3) ||
            !rd(in, jam1, sizeof(double), 3) || !rd(in, &dt, sizeof dt, 1) || !rd(in, &n_sub, sizeof n_sub, 1))
            return 3;
        bad = cr_sim_evaluate(m, x, omc, s0, jam0, cp, RA, sp, dx, o, o + m, o + 2 * m, o + 3 * m, work);
        fwrite(dx, sizeof(double), (size_t)nx, out);
        fwrite(o, sizeof(double), (size_t)m * 4, out);
        fwrite(&bad, sizeof bad, 1, out);
        bad = cr_sim_rk4_advance(m, x, omc, s0, s1, jam0, jam1, cp, RA, sp, dt, n_sub, o, o + m, o + 2 * m,
                                 o + 3 * m, work);
        fwrite(x, sizeof(double), (size_t)nx, out);
        fwrite(omc, sizeof(double), (size_t)m, out);
        fwrite(o, sizeof(double), (size_t)m * 4, out);
        fwrite(&bad, sizeof bad, 1, out);
    }
    free(work);
    work = malloc(cr_sim_fk_work_size(m));
    a = malloc(sizeof(double) * (size_t)m * 3);
    b = malloc(sizeof(double) * (size_t)m * 3);
    rp = malloc(sizeof(double) * (size_t)m);
    len = malloc(sizeof(double) * (size_t)m);
    if (!work || !a || !b || !rp || !len) return 4;
    if (!rd(in, &nfk, sizeof nfk, 1) || !rd(in, a, sizeof(double), (size_t)m * 3) ||
        !rd(in, b, sizeof(double), (size_t)m * 3) || !rd(in, rp, sizeof(double), (size_t)m))
        return 3;
    for (c = 0; c < nfk; ++c) {
        if (!rd(in, len, sizeof(double), (size_t)m) || !rd(in, guess, sizeof(double), 6)) return 3;
        if (cr_sim_fk(m, len, guess, a, b, RA, rp, 8, 1e-10, y, &resid, work) != 0) ret = 5;
        fwrite(y, sizeof(double), 6, out);
        fwrite(&resid, sizeof resid, 1, out);
    }
    /* one log row from the last state */
    if (!rd(in, lg_in, sizeof(double), (size_t)m * 4)) return 3;
    pl.m = m;
    pl.x = x;
    pl.omc = omc;
    pl.jam0 = jam0;
    pl.jam1 = jam1;
    pl.cp = cp;
    pl.RA = RA;
    pl.sp = sp;
    pl.f_plat = o;
    pl.f_winch = o + m;
    pl.tau = o + 2 * m;
    pl.ldot = o + 3 * m;
    pl.dx = dx;
    pl.work = NULL;
    lg.m = m;
    lg.n_rows = 1;
    lg.row = 0;
    lg.true_pose = row;
    lg.encoder_pose = row + 6;
    lg.forces_true = row + 12;
    lg.forces_measured = row + 12 + m;
    lg.motor_angles = row + 12 + 2 * m;
    lg.omega_cmd = row + 12 + 3 * m;
    lg.motor_torques = row + 12 + 4 * m;
    lg.enc = lg_in;
    lg.fmeas = lg_in + m;
    lg.omega = NULL; /* the plant's omc */
    lg.l0 = lg_in + 2 * m;
    lg.c_len = lg_in + 3 * m;
    lg.a = a;
    lg.b = b;
    lg.RA = RA;
    lg.rp = rp;
    for (c = 0; c < 6; ++c) fk_pose[c] = guess[c];
    lg.fk_pose = fk_pose;
    lg.fk_lengths = fk_len;
    lg.fk_iterations = 8;
    lg.fk_tol = 1e-10;
    lg.fk_work = work;
    if (cr_sim_log_sample(&pl, &lg) != 0 || lg.row != 1) ret = 6;
    fwrite(row, sizeof(double), (size_t)(12 + 5 * m), out);
    codes[9] = cr_sim_log_sample(&pl, &lg); /* row out of range */
    /* one closed-loop cycle of the plant from the last state: command omega = lg_in (enc), jam z
     * -5 -> -7 N, load share 0.25 -> 0.5, two sub-steps of 0.5 ms */
    pl.work = malloc(cr_sim_work_size(m));
    if (!pl.work) return 4;
    if (cr_plant_cycle(&pl, lg_in, 0.25, 0.5, -5.0, -7.0, 5e-4, 2) != -1) ret = 7;
    fwrite(x, sizeof(double), (size_t)nx, out);
    fwrite(o, sizeof(double), (size_t)m * 4, out);
    /* the loop pair: sense row 0 (noise = fmeas input), one cycle, then row 1 does not exist */
    lp.plant = &pl;
    lp.omega = lg_in;
    lp.dt = 5e-4;
    lp.n_sub = 2;
    lp.q = 1e-3;
    lp.inv_q = 1e3;
    lp.bias = lg_in + 2 * m;
    lp.noise = lg_in + m;
    lp.n_noise = 1;
    lp.row = 0;
    lp.sense_after = 1;
    lp.enc = row;
    lp.fmeas = row + m;
    if (cr_loop_sense(&lp) != 0) ret = 8;
    codes[10] = cr_loop_cycle(&lp, 0.5, 0.5, -7.0, -7.0);
    codes[11] = cr_loop_sense(&lp) + 10 * lp.row; /* row 1 of 1: refused (-2 + 10) */
    free(pl.work);
    /* refused arguments: nothing written, CR_SIM_BAD_ARGUMENT */
    codes[0] = cr_sim_evaluate(0, x, omc, 0.0, jam0, cp, RA, sp, dx, o, o + m, o + 2 * m, o + 3 * m, work);
    codes[1] = cr_sim_evaluate(CR_MAX_CABLES + 1, x, omc, 0.0, jam0, cp, RA, sp, dx, o, o, o, o, work);
    codes[2] = cr_sim_rk4_advance(m, x, omc, 0.0, 0.0, jam0, jam1, cp, RA, sp, 1e-3, 0, o, o, o, o, work);
    codes[3] = cr_sim_rk4_advance(m, x, omc, 0.0, 0.0, jam0, jam1, cp, RA, sp, 1e-3, CR_SIM_MAX_SUBSTEPS + 1, o,
                                  o, o, o, work);
    codes[4] = cr_sim_rk4_advance(m, x, omc, 0.0, 0.0, jam0, jam1, cp, RA, sp, 0.0, 1, o, o, o, o, work);
    codes[5] = cr_sim_fk(m, len, guess, a, b, RA, rp, CR_SIM_MAX_FK_ITER + 1, 1e-10, y, &resid, work);
    codes[6] = cr_sim_fk(m, len, guess, a, b, RA, rp, 8, 1e-10, y, NULL, work);
    codes[7] = (int)cr_sim_work_size(0) + (int)cr_sim_fk_work_size(CR_MAX_CABLES + 1);
    codes[8] = cr_plant_advance(NULL, 0.0, 0.0, 1e-3, 1);
    fwrite(codes, sizeof(int), 12, out);
    free(cp);
    free(RA);
    free(sp);
    free(x);
    free(dx);
    free(omc);
    free(o);
    free(work);
    free(a);
    free(b);
    free(rp);
    free(len);
    fclose(in);
    fclose(out);
    return ret;
}
