/* cr_supervise_harness.c - batch loops over the supervisor for tests/test_c_supervise.py. */
#include "cr_supervise_harness.h"

void crs_options_to_struct(const double *opt, cr_sup_options *o)
{
    o->enabled = (int)opt[0];
    o->force_low = opt[1];
    o->force_high = opt[2];
    o->max_force_step = opt[3];
    o->freeze_cycles = (int)opt[4];
    o->loss_force = opt[5];
    o->loss_time = opt[6];
    o->encoder_speed_factor = opt[7];
    o->encoder_tolerance = opt[8];
    o->encoder_timeout = opt[9];
    o->drive_speed_error = opt[10];
    o->drive_time = opt[11];
    o->drive_force_margin = opt[12];
    o->wrench_time_constant = opt[13];
    o->wrench_threshold = opt[14];
    o->encoder_low = opt[15];
    o->encoder_high = opt[16];
    o->encoder_trust_tolerance = opt[17];
    o->hold_deceleration = opt[18];
}

void crs_options_from_struct(const cr_sup_options *o, double *opt)
{
    opt[0] = o->enabled;
    opt[1] = o->force_low;
    opt[2] = o->force_high;
    opt[3] = o->max_force_step;
    opt[4] = o->freeze_cycles;
    opt[5] = o->loss_force;
    opt[6] = o->loss_time;
    opt[7] = o->encoder_speed_factor;
    opt[8] = o->encoder_tolerance;
    opt[9] = o->encoder_timeout;
    opt[10] = o->drive_speed_error;
    opt[11] = o->drive_time;
    opt[12] = o->drive_force_margin;
    opt[13] = o->wrench_time_constant;
    opt[14] = o->wrench_threshold;
    opt[15] = o->encoder_low;
    opt[16] = o->encoder_high;
    opt[17] = o->encoder_trust_tolerance;
    opt[18] = o->hold_deceleration;
}

void crs_options(int scaled, double f_max_max, double f_min_min, double *opt)
{
    cr_sup_options o;
    cr_sup_options_default(&o);
    if (scaled) {
        cr_sup_options_for_robot(&o, f_max_max, f_min_min);
    }
    crs_options_from_struct(&o, opt);
}

int crs_derived(int m, double dt, const double *speed_max, const double *opt, int detect_loss, double *derived)
{
    cr_supervisor s;
    cr_sup_options o;
    {
        double mem[CR_MAX_CABLES * 20 + 8];
        cr_status st;
        crs_options_to_struct(opt, &o);
        st = cr_sup_init(&s, mem, sizeof mem, m, dt, speed_max, &o, detect_loss);
        if (st == CR_OK) {
            derived[0] = s.max_step;
            derived[1] = s.a_drive;
            derived[2] = s.a_wrench;
            derived[3] = (double)s.loss_need;
        }
        return (int)st;
    }
}

int crs_run(int m, int ncyc, double dt, const double *speed_max, const double *opt, int detect_loss, int nw,
            const double *t, const double *phi, const double *omega, const double *f, const double *w,
            const int *armed, double *phi_out, double *f_out, int *flags, int *find_m, int *find_w,
            long long *same, long long *low, double *speed_err, double *w_ref, int *state, int *glob)
{
    cr_supervisor s;
    cr_sup_options o;
    double mem[CR_MAX_CABLES * 20 + 8];
    cr_status st;
    int k, i;
    crs_options_to_struct(opt, &o);
    st = cr_sup_init(&s, mem, sizeof mem, m, dt, speed_max, &o, detect_loss);
    if (st != CR_OK) {
        return 100 + (int)st;
    }
    for (k = 0; k < ncyc; ++k) {
        size_t r = (size_t)k * (size_t)m;
        int fm, fw;
        s.loss_armed = armed[k];
        fm = cr_sup_measure(&s, t[k], phi + r, omega + r, f + r, phi_out + r, f_out + r, flags + r);
        fw = cr_sup_wrench(&s, t[k], w + (size_t)k * (size_t)nw, nw);
        if (fm < 0 || fw < 0) {
            return 200 + k;
        }
        find_m[k] = fm;
        find_w[k] = fw;
        for (i = 0; i < m; ++i) {
            same[r + i] = s.same[i];
            low[r + i] = s.low[i];
            speed_err[r + i] = s.speed_err[i];
            state[(r + i) * CRS_N_STATE + 0] = s.sensor_ok[i];
            state[(r + i) * CRS_N_STATE + 1] = s.cable_ok[i];
            state[(r + i) * CRS_N_STATE + 2] = s.encoder_ok[i];
            state[(r + i) * CRS_N_STATE + 3] = s.drive_saturated[i];
            state[(r + i) * CRS_N_STATE + 4] = s.suspect[i];
        }
        for (i = 0; i < 3; ++i) {
            w_ref[(size_t)k * 3 + i] = s.w_ref[i];
        }
        glob[(size_t)k * CRS_N_GLOB + 0] = s.wrench_anomaly;
        glob[(size_t)k * CRS_N_GLOB + 1] = s.changed;
        glob[(size_t)k * CRS_N_GLOB + 2] = s.n_excluded;
        glob[(size_t)k * CRS_N_GLOB + 3] = s.n_glitch;
        s.changed = 0;
    }
    return 0;
}
