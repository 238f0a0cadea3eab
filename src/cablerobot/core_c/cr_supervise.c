/*
 * cr_supervise.c - the supervisor's per-cycle plausibility checks (see cr_core.h, SUPERVISOR).
 *
 * Port of src/cablerobot/control/supervision.py (Supervisor.encoders, .drives, .forces with
 * _physical_jumps and _losses, .wrench; SupervisorOptions defaults, for_robot, __post_init__)
 * and of the kernels check_forces, check_encoders, drive_check, loss_check, wrench_check of
 * control/_kernels.py. The event log of Python is replaced by the returned finding bits.
 * Every loop runs over the m <= CR_MAX_CABLES cables or the 3 force components.
 */
#include <limits.h>
#include <math.h>
#include <stdint.h>

#include "cr_core.h"

#define SUP_TURBULENT_TIME 0.05 /* s, jumps count as physical this long after a physical event */
#define SUP_SCALE_FORCE 700.0   /* N, f_max up to which the default force thresholds apply */

void cr_sup_options_default(cr_sup_options *o)
{
    if (o == NULL) {
        return;
    }
    o->enabled = 1;
    o->force_low = -20.0;
    o->force_high = 2000.0;
    o->max_force_step = 30.0;
    o->freeze_cycles = 50;
    o->loss_force = 15.0;
    o->loss_time = 0.03;
    o->encoder_speed_factor = 1.5;
    o->encoder_tolerance = 0.2;
    o->encoder_timeout = 0.5;
    o->drive_speed_error = 10.0;
    o->drive_time = 0.05;
    o->drive_force_margin = 0.9;
    o->wrench_time_constant = 0.3;
    o->wrench_threshold = 120.0;
    o->encoder_low = -HUGE_VAL;
    o->encoder_high = HUGE_VAL;
    o->encoder_trust_tolerance = 5.0;
    o->hold_deceleration = HUGE_VAL;
}

void cr_sup_options_for_robot(cr_sup_options *o, double f_max_max, double planned_f_min_min)
{
    double sc, lf;
    if (o == NULL) {
        return;
    }
    sc = f_max_max / SUP_SCALE_FORCE;
    if (!(sc > 1.0)) {
        sc = 1.0;
    }
    o->force_low *= sc;
    o->force_high *= sc;
    o->max_force_step *= sc;
    o->wrench_threshold *= sc;
    lf = 0.3 * planned_f_min_min;
    if (!(lf > 0.0)) {
        lf = 0.0;
    }
    o->loss_force = lf < o->loss_force ? lf : o->loss_force;
}

static int positive(double v) { return isfinite(v) && v > 0.0; }

static int options_ok(const cr_sup_options *o)
{
    if (!(positive(o->max_force_step) && positive(o->loss_time) && positive(o->encoder_speed_factor) &&
          positive(o->encoder_tolerance) && positive(o->encoder_timeout) && positive(o->drive_speed_error) &&
          positive(o->drive_time) && positive(o->wrench_time_constant) && positive(o->wrench_threshold))) {
        return 0;
    }
    if (!(o->force_low < o->force_high) || isnan(o->force_low) || isnan(o->force_high)) {
        return 0;
    }
    if (!(o->loss_force >= 0.0 && o->loss_force < o->force_high)) {
        return 0;
    }
    if (o->freeze_cycles < 2) {
        return 0;
    }
    if (!(o->encoder_low < o->encoder_high) || !(o->encoder_trust_tolerance > 0.0) ||
        !(o->hold_deceleration > 0.0)) { /* NaN fails; +inf allowed */
        return 0;
    }
    return o->drive_force_margin > 0.0 && o->drive_force_margin <= 1.0;
}

/* doubles: speed_max f_prev f_before f_good f_loss_prev phi_raw_prev phi_out phi_prev glitch_since
 * speed_err phi_target; longs: same low; ints: fflags eflags sensor_ok cable_ok encoder_ok
 * drive_saturated suspect distrusted */
#define SUP_N_DOUBLE CR_SUP_DOUBLES_PER_CABLE
#define SUP_N_LONG CR_SUP_LONGS_PER_CABLE
#define SUP_N_INT CR_SUP_INTS_PER_CABLE

size_t cr_sup_size(int m)
{
    if (m < 1 || m > CR_MAX_CABLES) {
        return 0;
    }
    return (size_t)m * (SUP_N_DOUBLE * sizeof(double) + SUP_N_LONG * sizeof(long) + SUP_N_INT * sizeof(int)) +
           sizeof(double);
}

/* round half to even of x > 0, capped (Python's round(loss_time / dt), then max(1, .)) */
static long loss_cycles(double x)
{
    long k;
    double frac;
    if (!(x < (double)CR_SUP_MAX_LOSS_CYCLES)) {
        return CR_SUP_MAX_LOSS_CYCLES;
    }
    k = (long)x;
    frac = x - (double)k;
    if (frac > 0.5 || (frac == 0.5 && (k % 2) == 1)) {
        k += 1;
    }
    return k < 1 ? 1 : k;
}

void cr_sup_reset(cr_supervisor *s)
{
    int i;
    if (s == NULL || s->initialised != CR_SUP_MAGIC) {
        return;
    }
    s->loss_armed = 1;
    s->changed = 0;
    s->wrench_anomaly = 0;
    s->n_excluded = 0;
    s->n_glitch = 0;
    s->have_f = s->have_phi_prev = s->have_w = 0;
    s->holding = 1;
    s->clock_bad = 0;
    s->have_target = 0;
    s->t_last = -HUGE_VAL;
    s->quiet = 1;
    s->turbulent_until = -INFINITY;
    s->w_ref[0] = s->w_ref[1] = s->w_ref[2] = 0.0;
    for (i = 0; i < s->m; ++i) {
        s->f_prev[i] = NAN;
        s->f_before[i] = NAN;
        s->f_good[i] = 0.0;
        s->f_loss_prev[i] = NAN;
        s->phi_raw_prev[i] = 0.0;
        s->phi_out[i] = 0.0;
        s->phi_prev[i] = 0.0;
        s->glitch_since[i] = 0.0;
        s->speed_err[i] = 0.0;
        s->phi_target[i] = 0.0;
        s->distrusted[i] = 0;
        s->same[i] = 0;
        s->low[i] = 0;
        s->fflags[i] = 0;
        s->eflags[i] = 0;
        s->sensor_ok[i] = 1;
        s->cable_ok[i] = 1;
        s->encoder_ok[i] = 1;
        s->drive_saturated[i] = 0;
        s->suspect[i] = 0;
    }
}

cr_status cr_sup_init(cr_supervisor *s, void *mem, size_t mem_size, int m, double dt, const double speed_max[],
                      const cr_sup_options *o, int detect_loss)
{
    unsigned char *raw;
    size_t offset;
    double *d;
    long *l;
    int *k;
    int i;
    double vmax = 0.0;
    if (s == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    s->initialised = 0;
    if (mem == NULL || speed_max == NULL || o == NULL || cr_sup_size(m) == 0 || mem_size < cr_sup_size(m) ||
        !positive(dt) || !options_ok(o)) {
        return CR_INVALID_ARGUMENT;
    }
    for (i = 0; i < m; ++i) {
        if (!(speed_max[i] > 0.0)) { /* NaN fails too; +inf is allowed */
            return CR_INVALID_ARGUMENT;
        }
        if (speed_max[i] > vmax) {
            vmax = speed_max[i];
        }
    }
    raw = (unsigned char *)mem;
    offset = (size_t)((uintptr_t)mem % (uintptr_t)sizeof(double));
    d = (double *)(void *)(raw + (offset == 0 ? 0 : sizeof(double) - offset));
    s->speed_max = d;
    s->f_prev = d + m;
    s->f_before = d + 2 * m;
    s->f_good = d + 3 * m;
    s->f_loss_prev = d + 4 * m;
    s->phi_raw_prev = d + 5 * m;
    s->phi_out = d + 6 * m;
    s->phi_prev = d + 7 * m;
    s->glitch_since = d + 8 * m;
    s->speed_err = d + 9 * m;
    s->phi_target = d + 10 * m;
    l = (long *)(void *)(d + SUP_N_DOUBLE * m); /* sizeof(long) <= sizeof(double) alignment */
    s->same = l;
    s->low = l + m;
    k = (int *)(void *)(l + SUP_N_LONG * m);
    s->fflags = k;
    s->eflags = k + m;
    s->sensor_ok = k + 2 * m;
    s->cable_ok = k + 3 * m;
    s->encoder_ok = k + 4 * m;
    s->drive_saturated = k + 5 * m;
    s->suspect = k + 6 * m;
    s->distrusted = k + 7 * m;
    for (i = 0; i < m; ++i) {
        s->speed_max[i] = speed_max[i];
    }
    s->m = m;
    s->dt = dt;
    s->o = *o;
    s->detect_loss = detect_loss != 0;
    s->max_step = o->encoder_speed_factor * vmax * dt;
    s->a_drive = dt / (dt + o->drive_time);
    s->a_wrench = dt / (dt + o->wrench_time_constant);
    s->loss_need = loss_cycles(o->loss_time / dt);
    s->initialised = CR_SUP_MAGIC;
    cr_sup_reset(s);
    return CR_OK;
}

/* ---- the safety floor (Supervisor.clock, _plausible, _validate, revalidate, hold) ---------- */
int cr_sup_clock(cr_supervisor *s, double t)
{
    if (s == NULL || s->initialised != CR_SUP_MAGIC) {
        return -1;
    }
    if (isfinite(t) && t >= s->t_last) {
        s->t_last = t;
        s->clock_bad = 0;
        return 0;
    }
    if (s->clock_bad) {
        return 0; /* logged at the start of this stretch */
    }
    s->clock_bad = 1;
    return CR_SUP_EV_CLOCK_FAULT;
}

cr_status cr_sup_set_target(cr_supervisor *s, const double phi_target[])
{
    int i;
    if (s == NULL || s->initialised != CR_SUP_MAGIC || phi_target == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    for (i = 0; i < s->m; ++i) {
        s->phi_target[i] = phi_target[i];
    }
    s->have_target = 1;
    return CR_OK;
}

void cr_sup_revalidate(cr_supervisor *s)
{
    if (s == NULL || s->initialised != CR_SUP_MAGIC) {
        return;
    }
    s->holding = 1;
    s->have_phi_prev = 0;
}

void cr_sup_hold(const cr_supervisor *s, const double omega_prev[], double omega_out[])
{
    int i;
    double a;
    if (s == NULL || s->initialised != CR_SUP_MAGIC || omega_prev == NULL || omega_out == NULL) {
        return;
    }
    a = s->o.hold_deceleration * s->dt;
    for (i = 0; i < s->m; ++i) {
        double w = omega_prev[i];
        double d = w > a ? a : (w < -a ? -a : w);
        omega_out[i] = isfinite(w) ? w - d : 0.0;
    }
}

/* A reading judged on its own: 0 plausible, CR_SUP_E_RANGE (non-finite or out of range) or
 * CR_SUP_E_TARGET (off the target angle; only with a target). */
static int plausible(const cr_supervisor *s, int i, double v)
{
    const cr_sup_options *o = &s->o;
    if (!(isfinite(v) && v >= o->encoder_low && v <= o->encoder_high)) {
        return CR_SUP_E_RANGE;
    }
    if (s->have_target && !(fabs(v - s->phi_target[i]) <= o->encoder_trust_tolerance)) {
        return CR_SUP_E_TARGET;
    }
    return 0;
}

/* Holding: every reading judged on its own; all plausible ends the hold. */
static int validate(cr_supervisor *s, const double phi[], int flags[])
{
    int i, bad = 0, found = 0;
    for (i = 0; i < s->m; ++i) {
        int fl = plausible(s, i, phi[i]);
        flags[i] |= fl;
        bad += fl != 0;
    }
    if (bad == 0) {
        s->holding = 0;
        s->n_glitch = 0;
        for (i = 0; i < s->m; ++i) {
            s->phi_out[i] = phi[i];
            s->phi_raw_prev[i] = phi[i];
            s->encoder_ok[i] = 1;
            if (s->distrusted[i]) {
                s->distrusted[i] = 0;
                flags[i] |= CR_SUP_EV_ENCODER_TRUSTED;
                found |= CR_SUP_EV_ENCODER_TRUSTED;
            }
        }
        return found;
    }
    for (i = 0; i < s->m; ++i) {
        if (flags[i] & (CR_SUP_E_RANGE | CR_SUP_E_TARGET)) {
            if (!s->distrusted[i]) {
                s->distrusted[i] = 1;
                flags[i] |= CR_SUP_EV_ENCODER_UNTRUSTED;
                found |= CR_SUP_EV_ENCODER_UNTRUSTED;
            }
        } else {
            s->phi_out[i] = phi[i];
        }
    }
    return found;
}

/* ---- encoders (Supervisor.encoders, check_encoders) ------------------------------------- */
static int sup_encoders(cr_supervisor *s, double t, const double phi[], const double omega_prev[], int flags[])
{
    const cr_sup_options *o = &s->o;
    double *out = s->phi_out;
    int i, n = 0, found = 0, glitch = 0, refused = 0;
    if (s->holding) {
        s->have_phi_prev = 0;
        return validate(s, phi, flags);
    }
    if (!o->enabled) {
        for (i = 0; i < s->m; ++i) {
            if (isfinite(phi[i])) {
                out[i] = phi[i];
            }
        }
        return 0;
    }
    for (i = 0; i < s->m; ++i) { /* check_encoders */
        double v = phi[i];
        if (!isfinite(v) || fabs(v - s->phi_raw_prev[i]) > s->max_step) {
            s->eflags[i] = 1;
            ++n;
            flags[i] |= CR_SUP_E_JUMP;
        } else {
            s->eflags[i] = 0;
        }
        s->phi_raw_prev[i] = v;
    }
    if (n == 0 && s->n_glitch == 0) {
        for (i = 0; i < s->m; ++i) {
            out[i] = phi[i];
        }
        return 0;
    }
    for (i = 0; i < s->m; ++i) {
        double v = phi[i];
        double pred = omega_prev[i] * s->dt + out[i];
        if (!s->encoder_ok[i]) {
            if (isfinite(v) && fabs(v - pred) <= o->encoder_tolerance) {
                s->encoder_ok[i] = 1;
                flags[i] |= CR_SUP_EV_ENCODER_RECOVERED;
                found |= CR_SUP_EV_ENCODER_RECOVERED;
                out[i] = v;
            } else if (t - s->glitch_since[i] >= o->encoder_timeout) {
                int fl = plausible(s, i, v);
                s->encoder_ok[i] = 1;
                if (fl == 0) { /* plausible on its own: accepted */
                    flags[i] |= CR_SUP_EV_ENCODER_REREFERENCED;
                    found |= CR_SUP_EV_ENCODER_REREFERENCED;
                    out[i] = v;
                } else { /* no plausible reading after the timeout: validate every encoder again */
                    flags[i] |= fl | CR_SUP_EV_ENCODER_UNTRUSTED;
                    found |= CR_SUP_EV_ENCODER_UNTRUSTED;
                    s->distrusted[i] = 1;
                    refused = 1;
                    out[i] = pred;
                }
            } else {
                out[i] = pred;
            }
        } else if (s->eflags[i]) {
            s->encoder_ok[i] = 0;
            s->glitch_since[i] = t;
            flags[i] |= CR_SUP_EV_ENCODER_GLITCH;
            found |= CR_SUP_EV_ENCODER_GLITCH;
            out[i] = pred;
        } else {
            out[i] = v;
        }
        glitch += s->encoder_ok[i] ? 0 : 1;
    }
    s->n_glitch = glitch;
    if (refused) {
        s->holding = 1;
    }
    return found;
}

/* ---- drives (Supervisor.drives, drive_check) -------------------------------------------- */
static int sup_drives(cr_supervisor *s, const double phi[], const double phi_prev[], const double omega_prev[],
                      int flags[])
{
    int i, found = 0;
    double a = s->a_drive, thr = s->o.drive_speed_error;
    if (!s->o.enabled) {
        return 0;
    }
    for (i = 0; i < s->m; ++i) {
        double e;
        if (flags[i] & CR_SUP_EV_ENCODER_REREFERENCED) {
            continue; /* the accepted offset is no motion: hold the speed error this cycle */
        }
        e = (1.0 - a) * s->speed_err[i] + a * (omega_prev[i] - (phi[i] - phi_prev[i]) / s->dt);
        s->speed_err[i] = e;
        if (fabs(e) > thr && !s->drive_saturated[i] && s->cable_ok[i] == 1 && s->encoder_ok[i]) {
            s->drive_saturated[i] = 1;
            s->changed = 1;
            flags[i] |= CR_SUP_EV_DRIVE_SATURATION;
            found |= CR_SUP_EV_DRIVE_SATURATION;
        }
    }
    return found;
}

/* ---- forces (Supervisor.forces, check_forces, _physical_jumps, _losses, loss_check) ------- */
static int check_forces(cr_supervisor *s, const double f[])
{
    const cr_sup_options *o = &s->o;
    int i, count = 0;
    for (i = 0; i < s->m; ++i) {
        int fl = 0;
        double v = f[i];
        if (!isfinite(v)) {
            fl = CR_SUP_F_NONFINITE;
        } else {
            double p = s->f_prev[i];
            if (v < o->force_low || v > o->force_high) {
                fl |= CR_SUP_F_RANGE;
            }
            if (isfinite(p)) {
                if (fabs(v - p) > o->max_force_step) {
                    fl |= CR_SUP_F_JUMP;
                }
                if (v == p) {
                    if (s->same[i] < LONG_MAX) {
                        s->same[i] += 1;
                    }
                    if (s->same[i] >= (long)o->freeze_cycles) {
                        fl |= CR_SUP_F_FROZEN;
                    }
                } else {
                    s->same[i] = 0;
                }
            }
            s->f_prev[i] = v;
        }
        s->fflags[i] = fl;
        count += fl != 0;
    }
    return count;
}

static void physical_jumps(cr_supervisor *s, double t, const double f[])
{
    int i, njump = 0, calm;
    double dmax = 0.0;
    for (i = 0; i < s->m; ++i) {
        njump += (s->fflags[i] & CR_SUP_F_JUMP) != 0;
    }
    if (njump == 0) {
        return;
    }
    for (i = 0; i < s->m; ++i) {
        double d = fabs(f[i] - s->f_before[i]);
        if (!isfinite(d) || (s->fflags[i] & CR_SUP_F_JUMP)) {
            d = 0.0;
        }
        if (d > dmax) {
            dmax = d;
        }
    }
    calm = njump == 1 && dmax < 0.5 * s->o.max_force_step;
    if (calm && !s->wrench_anomaly && t >= s->turbulent_until) {
        return;
    }
    if (!calm) {
        s->turbulent_until = t + SUP_TURBULENT_TIME;
    }
    for (i = 0; i < s->m; ++i) {
        s->fflags[i] &= ~CR_SUP_F_JUMP;
    }
}

static int sup_losses(cr_supervisor *s, const double f[], int flags[])
{
    const cr_sup_options *o = &s->o;
    int i, found = 0;
    for (i = 0; i < s->m; ++i) {
        double v = f[i];
        int fresh = !s->loss_armed && s->low[i] == 0;
        if (s->cable_ok[i] == 1 && isfinite(v) && v < o->loss_force) { /* loss_check */
            s->low[i] += 1;
        } else {
            s->low[i] = 0;
        }
        if (fresh && !(s->f_loss_prev[i] - v > o->max_force_step)) { /* sank (slack), not snapped */
            s->low[i] = 0;
        }
        s->f_loss_prev[i] = v;
        if (s->low[i] >= s->loss_need) {
            s->cable_ok[i] = 0;
            s->suspect[i] = 0;
            s->quiet = 0;
            s->changed = 1;
            flags[i] |= CR_SUP_EV_CABLE_LOSS;
            found |= CR_SUP_EV_CABLE_LOSS;
        }
    }
    return found;
}

static int sup_forces(cr_supervisor *s, double t, const double f[], double out[], int flags[])
{
    const cr_sup_options *o = &s->o;
    int i, n, found = 0, any_suspect = 0, all_ok = 1;
    if (!s->have_f) {
        s->have_f = 1;
        for (i = 0; i < s->m; ++i) {
            s->f_good[i] = isfinite(f[i]) ? f[i] : 0.0;
        }
    }
    if (!o->enabled) {
        for (i = 0; i < s->m; ++i) {
            if (isfinite(f[i])) {
                s->f_good[i] = f[i];
            }
            out[i] = s->f_good[i];
        }
        return 0;
    }
    for (i = 0; i < s->m; ++i) {
        s->f_before[i] = s->f_prev[i];
    }
    n = check_forces(s, f);
    if (n == 0 && s->quiet) {
        for (i = 0; i < s->m; ++i) {
            out[i] = f[i];
            s->f_good[i] = f[i];
        }
    } else {
        physical_jumps(s, t, f);
        for (i = 0; i < s->m; ++i) {
            int fl = s->fflags[i];
            double v = f[i];
            flags[i] |= fl;
            if (!s->cable_ok[i]) {
                out[i] = 0.0; /* a lost cable carries nothing */
                continue;
            }
            if (!s->sensor_ok[i]) {
                out[i] = s->f_good[i];
                continue;
            }
            if (fl == CR_SUP_F_JUMP && s->detect_loss && v < o->loss_force) {
                s->suspect[i] = 1; /* possibly a lost cable: hold, decide below */
            }
            if (s->suspect[i]) {
                if (isfinite(v) && v < o->loss_force && (fl & ~CR_SUP_F_JUMP) == 0) {
                    out[i] = s->f_good[i];
                    continue;
                }
                s->suspect[i] = 0;
                if (fl == 0) {
                    out[i] = v;
                    s->f_good[i] = v;
                    continue;
                }
            }
            if (fl) {
                s->sensor_ok[i] = 0;
                s->n_excluded += 1;
                s->changed = 1;
                flags[i] |= CR_SUP_EV_SENSOR_FAULT;
                found |= CR_SUP_EV_SENSOR_FAULT;
                out[i] = s->f_good[i];
            } else {
                out[i] = v;
                s->f_good[i] = v;
            }
        }
        for (i = 0; i < s->m; ++i) {
            all_ok &= s->cable_ok[i] != 0;
            any_suspect |= s->suspect[i] != 0;
        }
        s->quiet = s->n_excluded == 0 && all_ok && !any_suspect;
    }
    if (s->detect_loss) {
        found |= sup_losses(s, f, flags); /* a cable lost now keeps this cycle's out[i] (as Python) */
    }
    return found;
}

int cr_sup_measure(cr_supervisor *s, double t, const double phi_raw[], const double omega_prev[],
                   const double f_raw[], double phi_out[], double f_out[], int flags[])
{
    int i, found = 0, scratch[CR_MAX_CABLES];
    int *fl;
    if (s == NULL || s->initialised != CR_SUP_MAGIC || phi_raw == NULL || omega_prev == NULL || f_raw == NULL ||
        phi_out == NULL || f_out == NULL) {
        return -1;
    }
    for (i = 0; i < s->m; ++i) {
        /* a non-finite command would make the prediction (phi_out) and the drive check's low-pass
         * non-finite for good; the previous command after the clip is always finite */
        if (!isfinite(omega_prev[i])) {
            return -1;
        }
    }
    fl = flags != NULL ? flags : scratch;
    for (i = 0; i < s->m; ++i) {
        fl[i] = 0;
    }
    found |= sup_encoders(s, t, phi_raw, omega_prev, fl);
    s->have_target = 0;
    if (s->have_phi_prev) {
        found |= sup_drives(s, s->phi_out, s->phi_prev, omega_prev, fl);
    }
    s->have_phi_prev = !s->holding;
    for (i = 0; i < s->m; ++i) {
        s->phi_prev[i] = s->phi_out[i];
        phi_out[i] = s->phi_out[i];
    }
    found |= sup_forces(s, t, f_raw, f_out, fl);
    return found;
}

/* ---- wrench (Supervisor.wrench, wrench_check) ------------------------------------------- */
int cr_sup_wrench(cr_supervisor *s, double t, const double w[], int nw)
{
    int j, k;
    double d = 0.0;
    (void)t;
    if (s == NULL || s->initialised != CR_SUP_MAGIC || w == NULL || nw < 1) {
        return -1;
    }
    k = nw < 3 ? nw : 3;
    for (j = 0; j < k; ++j) {
        if (!isfinite(w[j])) { /* would turn the low-pass w_ref into NaN for good */
            return -1;
        }
    }
    if (!s->o.enabled) {
        return 0;
    }
    if (!s->have_w) {
        for (j = 0; j < k; ++j) {
            s->w_ref[j] = w[j];
        }
        s->have_w = 1;
        return 0;
    }
    for (j = 0; j < k; ++j) {
        double e = w[j] - s->w_ref[j];
        d += e * e;
        s->w_ref[j] += s->a_wrench * e;
    }
    d = sqrt(d);
    if (!s->wrench_anomaly && d > s->o.wrench_threshold) {
        s->wrench_anomaly = 1;
        return CR_SUP_EV_WRENCH_ANOMALY;
    }
    if (s->wrench_anomaly && d < 0.5 * s->o.wrench_threshold) {
        s->wrench_anomaly = 0;
        return CR_SUP_EV_WRENCH_NORMAL;
    }
    return 0;
}

const char *cr_finding_text(int bit)
{
    switch (bit) {
    case CR_SUP_F_NONFINITE:
        return "non-finite force reading";
    case CR_SUP_F_RANGE:
        return "force reading outside [force_low, force_high]";
    case CR_SUP_F_JUMP:
        return "force reading jumped more than max_force_step in one cycle";
    case CR_SUP_F_FROZEN:
        return "force reading frozen for freeze_cycles cycles";
    case CR_SUP_E_JUMP:
        return "encoder reading non-finite or moved farther than the motor can in one cycle";
    case CR_SUP_E_RANGE:
        return "encoder reading non-finite or outside [encoder_low, encoder_high]";
    case CR_SUP_E_TARGET:
        return "encoder reading farther than encoder_trust_tolerance from the target angle";
    case CR_SUP_EV_CLOCK_FAULT:
        return "cycle time not finite or before the last cycle's; safe response (hold)";
    case CR_SUP_EV_ENCODER_UNTRUSTED:
        return "encoder reading not plausible on its own; every drive holds (safe response)";
    case CR_SUP_EV_ENCODER_TRUSTED:
        return "every encoder reads plausibly; control resumes";
    case CR_SUP_EV_SENSOR_FAULT:
        return "force sensor excluded (non-finite, range, jump, frozen); cable leaves the force loop";
    case CR_SUP_EV_CABLE_LOSS:
        return "cable lost (no tension); preload to be re-planned on the remaining cables";
    case CR_SUP_EV_ENCODER_GLITCH:
        return "implausible encoder jump; the reading is replaced by the prediction";
    case CR_SUP_EV_ENCODER_RECOVERED:
        return "encoder agrees with the prediction again";
    case CR_SUP_EV_ENCODER_REREFERENCED:
        return "encoder disagreed for too long; its reading is accepted again";
    case CR_SUP_EV_DRIVE_SATURATION:
        return "drive does not follow its speed command (torque limit)";
    case CR_SUP_EV_WRENCH_ANOMALY:
        return "observed wrench jumped (external load, jam)";
    case CR_SUP_EV_WRENCH_NORMAL:
        return "observed wrench back near its low-pass";
    default:
        return "unknown finding";
    }
}
