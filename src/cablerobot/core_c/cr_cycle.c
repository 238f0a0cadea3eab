/* cr_cycle.c - one call per control cycle: the safety floor (clock, validated encoders), supervisor
 * checks, reactions (APC), control law, wrench check (see the CYCLE section of cr_core.h). Findings
 * are reported in cy->findings / cy->flags (with what the host's log text needs), never handed back;
 * every call with valid structs writes omega_out (the law, or the safe response). */
#include <math.h>

#include "cr_core.h"

static int cycle_ok(const cr_cycle *cy)
{
    return cy != NULL && cy->sup != NULL && cy->phi != NULL && cy->f != NULL && cy->flags != NULL &&
           (cy->apc != NULL || cy->std != NULL);
}

/* Clear the outputs of the last call. */
static void cycle_clear(cr_cycle *cy, int k)
{
    cy->findings = 0;
    cy->react.events = 0;
    cy->react.reduced = 0UL;
    cy->react.lost = 0UL;
    cy->react.k = k;
    cy->react.fallback = 0;
    cy->wrench_d = 0.0;
}

/* cr_sup_measure plus, for an encoder re-referenced in this call, the accepted reading minus the
 * prediction (cy->enc_offset, for the host's log text: the prediction is gone after the call). */
static int measure(cr_cycle *cy, double t, const double phi_raw[], const double omega_prev[],
                   const double f_raw[])
{
    cr_supervisor *s = cy->sup;
    double prev[CR_MAX_CABLES];
    int i, found, glitch = s->n_glitch > 0 && s->initialised == CR_SUP_MAGIC;
    if (glitch) { /* a re-reference needs an encoder replaced by its prediction before the call */
        for (i = 0; i < s->m; ++i) {
            prev[i] = s->phi_out[i];
        }
    }
    found = cr_sup_measure(s, t, phi_raw, omega_prev, f_raw, cy->phi, cy->f, cy->flags);
    if (found > 0 && (found & CR_SUP_EV_ENCODER_REREFERENCED) && glitch) {
        for (i = 0; i < s->m; ++i) {
            if (cy->flags[i] & CR_SUP_EV_ENCODER_REREFERENCED) {
                cy->enc_offset[i] = phi_raw[i] - (omega_prev[i] * s->dt + prev[i]);
            }
        }
    }
    return found;
}

/* The safe response into omega_out, remembered as the law's last command (the next prediction). */
static void hold(cr_std *c, const cr_supervisor *s, double omega_out[])
{
    int i;
    cr_sup_hold(s, c->omega, omega_out);
    for (i = 0; i < c->m; ++i) {
        c->omega[i] = omega_out[i];
    }
}

/* The target motor angles of y_tar for the supervisor, while it needs them (holding, or an encoder
 * replaced by its prediction whose timeout may end in this call). A pose error: info names it. */
static cr_status set_target(cr_cycle *cy, cr_std *c, const double y_tar[])
{
    cr_supervisor *s = cy->sup;
    double tg[CR_MAX_CABLES];
    cr_info inf;
    cr_status st;
    int i;
    if (!s->holding && s->n_glitch == 0) {
        return CR_OK;
    }
    st = cr_ik(&c->ws, y_tar, NULL, NULL, &inf);
    if (st != CR_OK) {
        cy->info.status = st;
        cy->info.cable = inf.cable;
        return st;
    }
    for (i = 0; i < c->m; ++i) {
        tg[i] = (c->ws.lengths[i] - c->l0[i]) * c->scale[i];
    }
    return cr_sup_set_target(s, tg);
}

/* The distance the wrench check compares (for the host's log text), from w_ref before the call. */
static double wrench_distance(const cr_supervisor *s, const double *w, int n)
{
    int j, nw = n < 3 ? n : 3;
    double d = 0.0;
    for (j = 0; j < nw; ++j) {
        double e = w[j] - s->w_ref[j];
        d += e * e;
    }
    return sqrt(d);
}

int cr_apc_cycle(cr_cycle *cy, double t, const double y_tar[], double eta, const double phi_raw[],
                 const double f_raw[], double omega_out[])
{
    cr_apc *c;
    cr_supervisor *s;
    cr_status st;
    int found, w;
    if (!cycle_ok(cy) || cy->apc == NULL || y_tar == NULL || phi_raw == NULL || f_raw == NULL ||
        omega_out == NULL) {
        return -1;
    }
    c = cy->apc;
    s = cy->sup;
    cycle_clear(cy, c->k);
    found = cr_sup_clock(s, t);
    if (found < 0 || s->clock_bad) { /* an untrusted clock: the safe response, nothing else runs */
        hold(&c->std, s, omega_out);
        cy->findings = found > 0 ? found : 0;
        return (cy->findings != 0 ? CR_CYCLE_LOG : 0) | CR_CYCLE_HOLD;
    }
    if (set_target(cy, &c->std, y_tar) != CR_OK) {
        hold(&c->std, s, omega_out);
        return CR_CYCLE_STATUS;
    }
    found = measure(cy, t, phi_raw, c->std.omega, f_raw);
    if (found < 0) {
        hold(&c->std, s, omega_out);
        return CR_CYCLE_ERROR;
    }
    cy->findings = found;
    if (s->holding) { /* encoders not validated: the safe response, the law does not run */
        hold(&c->std, s, omega_out);
        return (found != 0 ? CR_CYCLE_LOG : 0) | CR_CYCLE_HOLD;
    }
    if (s->changed) {
        if (cr_apc_react(c, s, t, &cy->react) != CR_OK) {
            hold(&c->std, s, omega_out);
            return CR_CYCLE_ERROR;
        }
        s->changed = 0;
    }
    st = cr_apc_step(c, t, y_tar, eta, cy->phi, cy->f, omega_out, &cy->info);
    if (st > CR_SINGULAR) { /* pose error or bad argument: the laws' state untouched, the safe response */
        hold(&c->std, s, omega_out);
        return cy->findings != 0 || cy->react.events != 0 ? CR_CYCLE_STATUS_LOG : CR_CYCLE_STATUS;
    }
    cy->wrench_d = wrench_distance(s, c->std.w_obs, c->std.n);
    w = cr_sup_wrench(s, t, c->std.w_obs, c->std.n);
    if (w < 0) {
        return CR_CYCLE_ERROR;
    }
    cy->findings = found | w;
    s->loss_armed = c->std_mode ? 0 : cy->info.feasible;
    return (cy->findings != 0 || cy->react.events != 0 ? CR_CYCLE_LOG : 0) |
           (c->std_mode ? CR_CYCLE_STD_MODE : (cy->info.feasible ? 0 : CR_CYCLE_FLAGGED));
}

int cr_std_cycle(cr_cycle *cy, double t, const double y_tar[], const double phi_raw[], const double f_raw[],
                 double omega_out[])
{
    cr_std *c;
    cr_supervisor *s;
    cr_status st;
    int found, w;
    if (!cycle_ok(cy) || cy->std == NULL || cy->apc != NULL || y_tar == NULL || phi_raw == NULL ||
        f_raw == NULL || omega_out == NULL) {
        return -1;
    }
    c = cy->std;
    s = cy->sup;
    cycle_clear(cy, c->m);
    found = cr_sup_clock(s, t);
    if (found < 0 || s->clock_bad) { /* an untrusted clock: the safe response, nothing else runs */
        hold(c, s, omega_out);
        cy->findings = found > 0 ? found : 0;
        return (cy->findings != 0 ? CR_CYCLE_LOG : 0) | CR_CYCLE_HOLD;
    }
    if (set_target(cy, c, y_tar) != CR_OK) {
        hold(c, s, omega_out);
        return CR_CYCLE_STATUS;
    }
    found = measure(cy, t, phi_raw, c->omega, f_raw);
    if (found < 0) {
        hold(c, s, omega_out);
        return CR_CYCLE_ERROR;
    }
    cy->findings = found;
    if (s->holding) { /* encoders not validated: the safe response, the law does not run */
        hold(c, s, omega_out);
        return (found != 0 ? CR_CYCLE_LOG : 0) | CR_CYCLE_HOLD;
    }
    /* STD has nothing to react with (as StdController): s->changed stays as the reference leaves it */
    st = cr_std_step(c, t, y_tar, cy->phi, cy->f, omega_out, &cy->info);
    if (st != CR_OK) { /* pose error or bad argument: the laws' state untouched, the safe response */
        hold(c, s, omega_out);
        return found != 0 ? CR_CYCLE_STATUS_LOG : CR_CYCLE_STATUS;
    }
    cy->wrench_d = wrench_distance(s, c->w_obs, c->n);
    w = cr_sup_wrench(s, t, c->w_obs, c->n);
    if (w < 0) {
        return CR_CYCLE_ERROR;
    }
    cy->findings = found | w;
    return cy->findings != 0 ? CR_CYCLE_LOG : 0;
}

/* The reference sample nearest t (as SampledReference.index: round half to even, clamped). */
static int ref_sample(cr_cycle *cy, double t)
{
    double x;
    if (cy == NULL || cy->ref_poses == NULL || cy->ref_count < 1 || !(cy->ref_dt > 0.0) ||
        !isfinite(cy->ref_t0)) {
        return -1;
    }
    if (!isfinite(t)) { /* the last sample (the cycle's clock check holds this cycle) */
        if (cy->ref_k < 0 || cy->ref_k >= cy->ref_count) {
            cy->ref_k = 0;
        }
        return cy->ref_k;
    }
    x = nearbyint((t - cy->ref_t0) / cy->ref_dt);
    if (!(x > 0.0)) {
        x = 0.0;
    }
    if (x > (double)(cy->ref_count - 1)) {
        x = (double)(cy->ref_count - 1);
    }
    cy->ref_k = (int)x;
    return cy->ref_k;
}

int cr_apc_cycle_ref(cr_cycle *cy, double t, const double phi_raw[], const double f_raw[], double omega_out[])
{
    int k = ref_sample(cy, t);
    if (k < 0 || cy->apc == NULL || cy->ref_etas == NULL) {
        return -1;
    }
    return cr_apc_cycle(cy, t, cy->ref_poses + (size_t)k * (size_t)cy->apc->std.ws.pose_size, cy->ref_etas[k],
                        phi_raw, f_raw, omega_out);
}

int cr_std_cycle_ref(cr_cycle *cy, double t, const double phi_raw[], const double f_raw[], double omega_out[])
{
    int k = ref_sample(cy, t);
    if (k < 0 || cy->std == NULL) {
        return -1;
    }
    return cr_std_cycle(cy, t, cy->ref_poses + (size_t)k * (size_t)cy->std->ws.pose_size, phi_raw, f_raw,
                        omega_out);
}
