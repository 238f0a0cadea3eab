/* cr_control.c - the per-cycle control laws of STD and APC (see the CONTROL LAWS block of cr_core.h).
 * Port of control/controllers.py (StdController.step, ApcController.step with the supervisor
 * disabled) and control/_kernels.py (position_step, pid_update, project_nullspace, guard_command). */
#include <math.h>
#include <stdint.h>

#include "cr_internal.h"

#define CTL_STD_DOUBLES 8 /* l0, scale, speed_max, phi, f, phi_d, phi_d_prev, omega (m each) */
#define CTL_APC_DOUBLES 9 /* f_min, f_max, fmin_a, fmax_a, fref, f_tar, fsol, integral, ef */

static size_t ctl_size(int m, int n, size_t per_cable)
{
    size_t ws = cr_workspace_size(m, n);
    if (ws == 0) {
        return 0;
    }
    /* doubles, the workspace block, alignment slack for the doubles */
    return ws + (per_cable * (size_t)m + (size_t)(m - n)) * sizeof(double) + sizeof(double);
}

size_t cr_std_size(int m, int n) { return ctl_size(m, n, CTL_STD_DOUBLES); }

size_t cr_apc_size(int m, int n)
{
    if (m <= n) {
        return 0;
    }
    return ctl_size(m, n, CTL_STD_DOUBLES + CTL_APC_DOUBLES);
}

static double *take(double **cursor, size_t k)
{
    double *p = *cursor;
    *cursor += k;
    return p;
}

static int finite_ge(double x, double lo) { return isfinite(x) && x >= lo; }

/* Common init: carve the STD buffers (and `extra` doubles for APC) from mem, then the workspace. */
static cr_status std_init(cr_std *c, void *mem, size_t mem_size, const cr_robot *robot, const cr_std_params *p,
                          size_t extra, double **rest)
{
    int m, n, i;
    size_t need, offset, used;
    unsigned char *raw;
    double *cur;
    if (c == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    c->initialised = 0;
    if (mem == NULL || robot == NULL || p == NULL || p->length_offsets == NULL || p->scale == NULL ||
        p->speed_max == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    m = robot->m;
    n = cr_pattern_dof((int)robot->pattern);
    need = ctl_size(m, n, CTL_STD_DOUBLES + extra);
    if (n == 0 || need == 0 || mem_size < need) {
        return CR_INVALID_ARGUMENT;
    }
    if (!(isfinite(p->dt) && p->dt > 0.0) || !finite_ge(p->kv, 0.0)) {
        return CR_INVALID_ARGUMENT;
    }
    for (i = 0; i < m; ++i) {
        if (!isfinite(p->length_offsets[i]) || !isfinite(p->scale[i]) || !(p->speed_max[i] > 0.0)) {
            return CR_INVALID_ARGUMENT;
        }
    }
    raw = (unsigned char *)mem;
    offset = (size_t)((uintptr_t)mem % (uintptr_t)sizeof(double));
    offset = offset == 0 ? 0 : sizeof(double) - offset;
    cur = (double *)(void *)(raw + offset);
    c->l0 = take(&cur, (size_t)m);
    c->scale = take(&cur, (size_t)m);
    c->speed_max = take(&cur, (size_t)m);
    c->phi = take(&cur, (size_t)m);
    c->f = take(&cur, (size_t)m);
    c->phi_d = take(&cur, (size_t)m);
    c->phi_d_prev = take(&cur, (size_t)m);
    c->omega = take(&cur, (size_t)m);
    *rest = cur;
    cur += extra * (size_t)m + (size_t)(m - n);
    used = (size_t)((unsigned char *)cur - raw);
    if (cr_workspace_init(&c->ws, raw + used, mem_size - used, robot) != CR_OK) {
        return CR_INVALID_ARGUMENT;
    }
    c->m = m;
    c->n = n;
    c->dt = p->dt;
    c->kv = p->kv;
    c->velocity_feedforward = p->velocity_feedforward != 0;
    for (i = 0; i < m; ++i) {
        c->l0[i] = p->length_offsets[i];
        c->scale[i] = p->scale[i];
        c->speed_max[i] = p->speed_max[i];
        c->phi[i] = 0.0;
        c->f[i] = 0.0;
        c->phi_d[i] = 0.0;
        c->phi_d_prev[i] = 0.0;
        c->omega[i] = 0.0;
    }
    for (i = 0; i < CR_MAX_DOF; ++i) {
        c->w_obs[i] = 0.0;
    }
    c->have_prev = 0;
    c->have_meas = 0;
    c->initialised = CR_CTL_MAGIC;
    return CR_OK;
}

cr_status cr_std_init(cr_std *c, void *mem, size_t mem_size, const cr_robot *robot, const cr_std_params *p)
{
    double *rest;
    return std_init(c, mem, mem_size, robot, p, 0, &rest);
}

cr_status cr_apc_init(cr_apc *c, void *mem, size_t mem_size, const cr_robot *robot, const cr_apc_params *p)
{
    double *cur = NULL;
    double span = 0.0;
    int m, n, i;
    cr_status st;
    if (c == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    c->std.initialised = 0;
    if (robot == NULL || p == NULL || p->f_min == NULL || p->f_max == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    m = robot->m;
    n = cr_pattern_dof((int)robot->pattern);
    if (n == 0 || m <= n || m > CR_MAX_CABLES) {
        return CR_INVALID_ARGUMENT;
    }
    if (!finite_ge(p->kp, 0.0) || !finite_ge(p->ki, 0.0) || !finite_ge(p->kd, 0.0) ||
        !finite_ge(p->derivative_filter, 0.0) || !(isfinite(p->output_limit) && p->output_limit > 0.0) ||
        !finite_ge(p->integral_leak_time, 0.0) || !finite_ge(p->force_margin, 0.0)) {
        return CR_INVALID_ARGUMENT;
    }
    for (i = 0; i < m; ++i) {
        double d = p->f_max[i] - p->f_min[i];
        if (!isfinite(p->f_min[i]) || !isfinite(p->f_max[i]) || !(d > 0.0)) {
            return CR_INVALID_ARGUMENT;
        }
        span = (i == 0 || d < span) ? d : span;
    }
    if (!(2.0 * p->force_margin < span)) {
        return CR_INVALID_ARGUMENT;
    }
    st = std_init(&c->std, mem, mem_size, robot, &p->std, CTL_APC_DOUBLES, &cur);
    if (st != CR_OK) {
        return st;
    }
    c->f_min = take(&cur, (size_t)m);
    c->f_max = take(&cur, (size_t)m);
    c->fmin_a = take(&cur, (size_t)m);
    c->fmax_a = take(&cur, (size_t)m);
    c->fref = take(&cur, (size_t)m);
    c->f_tar = take(&cur, (size_t)m);
    c->fsol = take(&cur, (size_t)m);
    c->integral = take(&cur, (size_t)m);
    c->ef = take(&cur, (size_t)m);
    c->ptmp = take(&cur, (size_t)(m - n));
    c->kp = p->kp;
    c->ki = p->ki;
    c->kd = p->kd;
    c->output_limit = p->output_limit;
    c->alpha = p->std.dt / (p->std.dt + p->derivative_filter);
    c->keep = p->integral_leak_time > 0.0 ? exp(-p->std.dt / p->integral_leak_time) : 0.0;
    c->force_margin = p->force_margin;
    c->f_max_max = p->f_max[0];
    for (i = 0; i < m; ++i) {
        double fmax_a;
        c->f_min[i] = p->f_min[i];
        c->f_max[i] = p->f_max[i];
        c->fmin_a[i] = p->f_min[i] + p->force_margin;
        fmax_a = p->f_max[i] - p->force_margin;
        c->fmax_a[i] = fmax_a > c->fmin_a[i] + 1.0 ? fmax_a : c->fmin_a[i] + 1.0;
        c->f_tar[i] = 0.0;
        c->fsol[i] = 0.0;
        c->integral[i] = 0.0;
        c->ef[i] = 0.0;
        c->f_max_max = p->f_max[i] > c->f_max_max ? p->f_max[i] : c->f_max_max;
    }
    c->started = 0;
    c->infeasible_steps = 0;
    return CR_OK;
}

void cr_std_reset(cr_std *c)
{
    if (c != NULL) {
        c->have_prev = 0;
    }
}

void cr_apc_reset(cr_apc *c)
{
    int i;
    if (c == NULL || c->std.initialised != CR_CTL_MAGIC) {
        return;
    }
    cr_std_reset(&c->std);
    for (i = 0; i < c->std.m; ++i) {
        c->integral[i] = 0.0;
        c->ef[i] = 0.0;
    }
    c->started = 0;
}

static void info_set(cr_ctl_info *info, cr_status st, int cable, int feasible, cr_status pre, int it,
                     double viol, int clipped)
{
    if (info != NULL) {
        info->status = st;
        info->cable = cable;
        info->feasible = feasible;
        info->preload = pre;
        info->iterations = it;
        info->violation = viol;
        info->clipped = clipped;
    }
}

/* Readings with non-finite entries held at the last finite value (0 before the first). */
static void hold_readings(cr_std *c, const double phi[], const double f_meas[])
{
    int i;
    for (i = 0; i < c->m; ++i) {
        if (isfinite(phi[i])) {
            c->phi[i] = phi[i];
        }
        if (isfinite(f_meas[i])) {
            c->f[i] = f_meas[i];
        }
    }
    c->have_meas = 1;
}

/* Position law (eq. 10, + feed-forward) and observer from the IK in c->ws (lengths, A^T). */
static void position_law(cr_std *c)
{
    int i, k, m = c->m;
    for (i = 0; i < m; ++i) {
        c->phi_d[i] = (c->ws.lengths[i] - c->l0[i]) * c->scale[i];
        c->omega[i] = c->kv * (c->phi_d[i] - c->phi[i]);
    }
    if (c->velocity_feedforward) {
        if (c->have_prev) {
            for (i = 0; i < m; ++i) {
                c->omega[i] += (c->phi_d[i] - c->phi_d_prev[i]) / c->dt;
            }
        }
        for (i = 0; i < m; ++i) {
            c->phi_d_prev[i] = c->phi_d[i];
        }
        c->have_prev = 1;
    }
    for (k = 0; k < c->n; ++k) {
        double s = 0.0;
        for (i = 0; i < m; ++i) {
            s += c->ws.AT[k * m + i] * c->f[i];
        }
        c->w_obs[k] = s;
    }
}

/* Non-finite -> 0, clip to +-speed_max, copy out; the number of clipped cables. */
static int guard_command(cr_std *c, double omega_out[])
{
    int i, clipped = 0;
    for (i = 0; i < c->m; ++i) {
        double v = c->omega[i], lim = c->speed_max[i];
        if (!isfinite(v)) {
            v = 0.0;
        }
        if (v > lim) {
            v = lim;
            ++clipped;
        } else if (v < -lim) {
            v = -lim;
            ++clipped;
        }
        c->omega[i] = v;
        omega_out[i] = v;
    }
    return clipped;
}

static int ready(const cr_std *c, const double y_tar[], const double phi[], const double f_meas[],
                 const double omega_out[])
{
    return c != NULL && c->initialised == CR_CTL_MAGIC && y_tar != NULL && phi != NULL && f_meas != NULL &&
           omega_out != NULL && cr_all_finite(y_tar, c->ws.pose_size);
}

cr_status cr_std_step(cr_std *c, double t, const double y_tar[], const double phi[], const double f_meas[],
                      double omega_out[], cr_ctl_info *info)
{
    int clipped;
    cr_status st;
    cr_info ik;
    (void)t;
    if (!ready(c, y_tar, phi, f_meas, omega_out)) {
        info_set(info, CR_INVALID_ARGUMENT, -1, 0, CR_OK, 0, 0.0, 0);
        return CR_INVALID_ARGUMENT;
    }
    st = cr_ik(&c->ws, y_tar, NULL, NULL, &ik); /* a pose error leaves the state as it was */
    if (st != CR_OK) {
        info_set(info, st, ik.cable, 0, CR_OK, 0, 0.0, 0);
        return st;
    }
    hold_readings(c, phi, f_meas);
    position_law(c);
    clipped = guard_command(c, omega_out);
    info_set(info, CR_OK, -1, 1, CR_OK, 0, 0.0, clipped);
    return CR_OK;
}

/* One step of the per-cable force PID (_kernels.pid_update, every cable in the loop); u -> out. */
static void pid_update(cr_apc *c, const double err[], double out[])
{
    int i;
    const double dt = c->std.dt, lim = c->output_limit;
    for (i = 0; i < c->std.m; ++i) {
        double e = err[i], ui = c->kp * e, tmp, u_try;
        if (c->kd > 0.0) {
            double d;
            if (!c->started) {
                c->ef[i] = e;
            }
            d = (e - c->ef[i]) * c->alpha;
            ui += d * (c->kd / dt);
            c->ef[i] += d;
        }
        tmp = c->integral[i] + c->ki * dt * e;
        u_try = ui + tmp;
        if (!((u_try > lim && e > 0.0) || (u_try < -lim && e < 0.0))) {
            c->integral[i] = tmp;
        }
        ui += c->integral[i];
        out[i] = ui < -lim ? -lim : (ui > lim ? lim : ui);
    }
    c->started = 1;
}

/* v <- N N^T v + keep (I - N N^T) v (_kernels.project_nullspace, all cables planned). */
static void project_nullspace(cr_apc *c)
{
    const int m = c->std.m, rho = c->std.ws.rho;
    const double *N = c->std.ws.N;
    double *v = c->integral;
    int i, k;
    for (k = 0; k < rho; ++k) {
        double s = 0.0;
        for (i = 0; i < m; ++i) {
            s += N[i * rho + k] * v[i];
        }
        c->ptmp[k] = s;
    }
    for (i = 0; i < m; ++i) {
        double s = 0.0;
        for (k = 0; k < rho; ++k) {
            s += N[i * rho + k] * c->ptmp[k];
        }
        v[i] = s + c->keep * (v[i] - s);
    }
}

cr_status cr_apc_step(cr_apc *c, double t, const double y_tar[], double eta, const double phi[],
                      const double f_meas[], double omega_out[], cr_ctl_info *info)
{
    cr_std *s;
    cr_info pi;
    cr_status st;
    int i, m, feasible, clipped;
    double viol, u[CR_MAX_CABLES], err[CR_MAX_CABLES];
    (void)t;
    if (c == NULL || !ready(&c->std, y_tar, phi, f_meas, omega_out) || !(eta >= 0.0 && eta <= 1.0)) {
        info_set(info, CR_INVALID_ARGUMENT, -1, 0, CR_INVALID_ARGUMENT, 0, 0.0, 0);
        return CR_INVALID_ARGUMENT;
    }
    s = &c->std;
    m = s->m;
    st = cr_ik(&s->ws, y_tar, NULL, NULL, &pi);
    if (st != CR_OK) {
        info_set(info, st, pi.cable, 0, st, 0, 0.0, 0);
        return st;
    }
    hold_readings(s, phi, f_meas);
    position_law(s);
    for (i = 0; i < m; ++i) {
        c->fref[i] = c->f_max[i] * eta + (1.0 - eta) * c->f_min[i];
    }
    st = cr_preload(&s->ws, s->ws.AT, s->w_obs, c->fref, c->fmin_a, c->fmax_a, c->fsol, &pi);
    if (st == CR_OK || st == CR_INFEASIBLE || st == CR_ITERATION_CAP) {
        viol = pi.violation - c->force_margin;
        feasible = st == CR_OK || (st == CR_INFEASIBLE && viol <= 1e-9 * c->f_max_max);
        for (i = 0; i < m; ++i) {
            double v = c->fsol[i];
            v = v > c->f_min[i] ? v : c->f_min[i];
            c->f_tar[i] = v < c->f_max[i] ? v : c->f_max[i];
        }
    } else { /* CR_SINGULAR (or an argument error of the preload): keep the last target */
        viol = 0.0;
        feasible = 0;
        st = CR_SINGULAR; /* cr_preload returns nothing else here: its inputs are finite */
    }
    if (!feasible) {
        ++c->infeasible_steps;
    }
    for (i = 0; i < m; ++i) {
        err[i] = c->f_tar[i] - s->f[i];
    }
    pid_update(c, err, u);
    if (st != CR_SINGULAR) {
        project_nullspace(c);
    }
    for (i = 0; i < m; ++i) {
        s->omega[i] -= u[i];
    }
    clipped = guard_command(s, omega_out);
    info_set(info, st, -1, feasible, st, pi.iterations, viol, clipped);
    return st;
}
