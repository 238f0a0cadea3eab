/* cr_control.c - the per-cycle control laws of STD and APC (see the CONTROL LAWS block of cr_core.h).
 * Port of control/controllers.py (StdController.step, ApcController.step with the supervisor
 * disabled) and control/_kernels.py (position_step, pid_update, project_nullspace, guard_command). */
#include <math.h>
#include <stdint.h>

#include "cr_internal.h"

#define CTL_STD_DOUBLES 8 /* l0, scale, speed_max, phi, f, phi_d, phi_d_prev, omega (m each) */
#define CTL_APC_DOUBLES 9 /* f_min, f_max, fmin_a, fmax_a, fref, f_tar, fsol, integral, ef */
/* reactions: f_max_eff, fref_k, fmin_k, fmax_k, fsol_k (m each) + AT_k (CR_MAX_DOF per cable) */
#define CTL_REACT_DOUBLES (5 + CR_MAX_DOF)
#define CTL_REACT_INTS 3 /* plan, loop, idx (m each) */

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

/* APC block: STD + APC + reaction doubles and the workspace, then the reaction ints (with
 * alignment slack). The re-plan's workspace aliases the main one: no block of its own. */
size_t cr_apc_size(int m, int n)
{
    size_t base;
    if (m <= n || m > CR_MAX_CABLES) {
        return 0;
    }
    base = ctl_size(m, n, CTL_STD_DOUBLES + CTL_APC_DOUBLES + CTL_REACT_DOUBLES);
    if (base == 0) {
        return 0;
    }
    return base + (size_t)(CTL_REACT_INTS * m) * sizeof(int) + sizeof(int);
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
    if (mem_size < cr_apc_size(m, n)) {
        return CR_INVALID_ARGUMENT;
    }
    st = std_init(&c->std, mem, mem_size, robot, &p->std, CTL_APC_DOUBLES + CTL_REACT_DOUBLES, &cur);
    if (st != CR_OK) {
        return st;
    }
    {
        /* the tail of the block: after the doubles (cur + ...) and the main workspace */
        unsigned char *raw = (unsigned char *)mem, *tail, *ints;
        size_t off;
        tail = (unsigned char *)(void *)(cur + (size_t)(CTL_APC_DOUBLES + CTL_REACT_DOUBLES) * (size_t)m +
                                         (size_t)(m - n)) +
               cr_workspace_size(m, n);
        ints = tail;
        off = (size_t)((uintptr_t)ints % (uintptr_t)sizeof(int));
        ints += off == 0 ? 0 : sizeof(int) - off;
        if ((size_t)(ints - raw) + (size_t)(CTL_REACT_INTS * m) * sizeof(int) > mem_size) {
            c->std.initialised = 0;
            return CR_INVALID_ARGUMENT;
        }
        c->plan = (int *)(void *)ints;
        c->loop = c->plan + m;
        c->idx = c->loop + m;
    }
    c->sub.initialised = 0;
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
    c->f_max_eff = take(&cur, (size_t)m);
    c->fref_k = take(&cur, (size_t)m);
    c->fmin_k = take(&cur, (size_t)m);
    c->fmax_k = take(&cur, (size_t)m);
    c->fsol_k = take(&cur, (size_t)m);
    c->AT_k = take(&cur, (size_t)(CR_MAX_DOF * m));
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
        c->f_max_eff[i] = p->f_max[i];
        c->fref_k[i] = 0.0;
        c->fmin_k[i] = c->fmin_a[i];
        c->fmax_k[i] = c->fmax_a[i];
        c->fsol_k[i] = 0.0;
        c->plan[i] = 1;
        c->loop[i] = 1;
        c->idx[i] = i;
    }
    for (i = 0; i < CR_MAX_DOF * m; ++i) {
        c->AT_k[i] = 0.0;
    }
    c->k = m;
    c->std_mode = 0;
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

/* One step of the per-cable force PID (_kernels.pid_update); u -> out. Cables with loop[i] = 0
 * get u = 0 and keep their states. */
static void pid_update(cr_apc *c, const double err[], double out[])
{
    int i;
    const double dt = c->std.dt, lim = c->output_limit;
    for (i = 0; i < c->std.m; ++i) {
        double e = err[i], ui = c->kp * e, tmp, u_try;
        if (c->loop[i] == 0) {
            out[i] = 0.0;
            continue;
        }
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

/* v_a <- N N^T v_a + keep (I - N N^T) v_a over the planned cables (_kernels.project_nullspace):
 * N (k, rho_k) the nullspace basis of the plan's A^T; entries of planned cables outside the force
 * loop are set to 0 first; unplanned entries are left alone. */
static void project_nullspace(cr_apc *c)
{
    const int full = c->k == c->std.m;
    const int m = c->k, rho = full ? c->std.ws.rho : c->sub.rho;
    const double *N = full ? c->std.ws.N : c->sub.N;
    const int *idx = c->idx;
    double *v = c->integral;
    int i, k;
    for (i = 0; i < m; ++i) {
        if (c->loop[idx[i]] == 0) {
            v[idx[i]] = 0.0;
        }
    }
    for (k = 0; k < rho; ++k) {
        double s = 0.0;
        for (i = 0; i < m; ++i) {
            s += N[i * rho + k] * v[idx[i]];
        }
        c->ptmp[k] = s;
    }
    for (i = 0; i < m; ++i) {
        double s = 0.0;
        for (k = 0; k < rho; ++k) {
            s += N[i * rho + k] * c->ptmp[k];
        }
        v[idx[i]] = s + c->keep * (v[idx[i]] - s);
    }
}

/* The preload of this cycle on the planned cables: status, pi, and f_tar of the planned cables
 * clamped into [f_min, f_max_eff] (unless SINGULAR). *viol and *feasible as cr_apc_step. */
static cr_status plan_preload(cr_apc *c, cr_info *pi, double *viol, int *feasible)
{
    cr_std *s = &c->std;
    const int m = s->m, n = s->n, k = c->k;
    int i, r;
    cr_status st;
    const double *sol;
    if (k == m) {
        st = cr_preload(&s->ws, s->ws.AT, s->w_obs, c->fref, c->fmin_a, c->fmax_a, c->fsol, pi);
        sol = c->fsol;
    } else {
        for (r = 0; r < n; ++r) {
            for (i = 0; i < k; ++i) {
                c->AT_k[r * k + i] = s->ws.AT[r * m + c->idx[i]];
            }
        }
        for (i = 0; i < k; ++i) {
            c->fref_k[i] = c->fref[c->idx[i]];
        }
        st = cr_preload(&c->sub, c->AT_k, s->w_obs, c->fref_k, c->fmin_k, c->fmax_k, c->fsol_k, pi);
        sol = c->fsol_k;
    }
    if (st == CR_OK || st == CR_INFEASIBLE || st == CR_ITERATION_CAP) {
        *viol = pi->violation - c->force_margin;
        *feasible = st == CR_OK || (st == CR_INFEASIBLE && *viol <= 1e-9 * c->f_max_max);
        for (i = 0; i < k; ++i) {
            const int j = c->idx[i];
            double v = sol[i];
            v = v > c->f_min[j] ? v : c->f_min[j];
            c->f_tar[j] = v < c->f_max_eff[j] ? v : c->f_max_eff[j];
        }
        return st;
    }
    /* CR_SINGULAR (or an argument error of the preload): keep the last target */
    *viol = 0.0;
    *feasible = 0;
    return CR_SINGULAR; /* cr_preload returns nothing else here: its inputs are finite */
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
    if (c->std_mode) { /* STD fallback: position control of every winch */
        clipped = guard_command(s, omega_out);
        info_set(info, CR_OK, -1, 0, CR_OK, 0, 0.0, clipped);
        return CR_OK;
    }
    for (i = 0; i < m; ++i) {
        c->fref[i] = c->f_max_eff[i] * eta + (1.0 - eta) * c->f_min[i];
    }
    st = plan_preload(c, &pi, &viol, &feasible);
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

/* Plan on the cables with plan[i] = 1 (ApcController._plan): idx, k, the planning limits and the
 * k-cable workspace (k < m). CR_INVALID_ARGUMENT if that workspace does not fit (never expected). */
static cr_status replan(cr_apc *c)
{
    cr_std *s = &c->std;
    const int m = s->m;
    int i, k = 0;
    const double mg = c->force_margin;
    for (i = 0; i < m; ++i) {
        double lo = c->f_min[i] + mg, hi = c->f_max_eff[i] - mg;
        c->fmin_a[i] = lo;
        c->fmax_a[i] = hi > lo + 1.0 ? hi : lo + 1.0;
        if (c->plan[i]) {
            c->idx[k] = i;
            c->fmin_k[k] = c->fmin_a[i];
            c->fmax_k[k] = c->fmax_a[i];
            ++k;
        }
    }
    for (i = k; i < m; ++i) {
        c->idx[i] = -1;
    }
    c->k = k;
    if (k < m) {
        /* the k-cable workspace: every buffer of std.ws is sized for m >= k cables and
           rho >= k - n, so the plan borrows them (only cr_preload runs on it) */
        int j;
        if (k <= s->n) {
            return CR_INVALID_ARGUMENT;
        }
        c->sub = s->ws;
        c->sub.m = k;
        c->sub.rho = k - s->n;
        c->sub.AT = c->AT_k;
        j = CR_DUAL_ITER_PER_CABLE * k; /* the host's tolerances; 20 k active-set steps as in Python */
        c->sub.settings.max_dual_iter = j < CR_MAX_DUAL_ITER ? j : CR_MAX_DUAL_ITER;
    }
    return CR_OK;
}

cr_status cr_apc_react(cr_apc *c, const cr_supervisor *s, double t, cr_react_info *out)
{
    cr_react_info ri;
    int i, m, n, count, differs;
    (void)t;
    if (c == NULL || s == NULL || c->std.initialised != CR_CTL_MAGIC || s->initialised != CR_SUP_MAGIC ||
        s->m != c->std.m || c->plan == NULL) {
        return CR_INVALID_ARGUMENT;
    }
    m = c->std.m;
    n = c->std.n;
    ri.events = 0;
    ri.reduced = 0UL;
    ri.lost = 0UL;
    ri.fallback = 0;
    /* 1. a saturated drive: cap f_max at drive_force_margin x the last good force */
    for (i = 0; i < m; ++i) {
        if (s->drive_saturated[i] && c->f_max_eff[i] == c->f_max[i]) {
            double cap = s->o.drive_force_margin * s->f_good[i];
            cap = c->f_max[i] < cap ? c->f_max[i] : cap;
            cap = c->f_min[i] + 1.0 > cap ? c->f_min[i] + 1.0 : cap;
            if (cap >= c->f_max[i]) { /* the drive held more than f_max: nothing to reduce */
                continue;
            }
            c->f_max_eff[i] = cap;
            ri.events |= CR_REACT_EV_FORCE_LIMIT_REDUCED;
            ri.reduced |= 1UL << i;
        }
    }
    /* 2. lost cables leave the plan */
    count = 0;
    differs = 0;
    for (i = 0; i < m; ++i) {
        int a = s->cable_ok[i] != 0;
        count += a;
        differs |= a != c->plan[i];
    }
    if (differs || count != c->k) {
        for (i = 0; i < m; ++i) {
            int a = s->cable_ok[i] != 0;
            if (c->plan[i] && !a) {
                ri.lost |= 1UL << i;
            }
            c->plan[i] = a;
        }
        if (count <= n) {
            if (!c->std_mode) {
                c->std_mode = 1;
                ri.events |= CR_REACT_EV_FALLBACK_STD;
                ri.fallback = CR_REACT_NO_REDUNDANCY;
            }
        } else {
            ri.events |= CR_REACT_EV_REPLAN;
        }
    }
    /* 3. re-plan on the remaining cables */
    if (!c->std_mode) {
        if (replan(c) != CR_OK) {
            return CR_INVALID_ARGUMENT;
        }
        for (i = 0; i < m; ++i) {
            if (!c->plan[i]) {
                c->f_tar[i] = 0.0;
            }
        }
    }
    /* 4. the force loop: planned cables with a plausible sensor */
    count = 0;
    for (i = 0; i < m; ++i) {
        c->loop[i] = c->plan[i] && s->sensor_ok[i] != 0;
        count += c->loop[i];
    }
    if (!c->std_mode && count == 0) {
        c->std_mode = 1;
        ri.events |= CR_REACT_EV_FALLBACK_STD;
        ri.fallback = CR_REACT_NO_SENSOR;
    }
    if (c->std_mode) {
        for (i = 0; i < m; ++i) {
            c->loop[i] = 0;
        }
    }
    ri.k = c->k;
    if (out != NULL) {
        *out = ri;
    }
    return CR_OK;
}

const char *cr_react_text(int event)
{
    switch (event) {
    case CR_REACT_EV_FORCE_LIMIT_REDUCED:
        return "force_limit_reduced: f_max of a saturated drive capped at drive_force_margin x its last good force";
    case CR_REACT_EV_REPLAN:
        return "replan: preload re-planned on the remaining cables";
    case CR_REACT_EV_FALLBACK_STD:
        return "fallback_std: no redundancy or no plausible force sensor left, position control only";
    default:
        return "unknown reaction";
    }
}
