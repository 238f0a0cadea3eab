/* cr_cycle.c - one call per control cycle: supervisor checks, control law, wrench check (see the
 * CYCLE section of cr_core.h). APC reacts in C (cr_apc_react); a cycle C cannot follow (a status the
 * Python reference handles differently, an encoder re-reference, a failed call) is NOT committed:
 * the state is restored to what it was before the call and the host runs that cycle itself. */
#include <math.h>
#include <string.h>

#include "cr_core.h"

size_t cr_cycle_backup_size(size_t ctl_mem_size, size_t sup_mem_size)
{
    return sizeof(cr_apc) + sizeof(cr_supervisor) + ctl_mem_size + sup_mem_size;
}

static int cycle_ok(const cr_cycle *cy)
{
    return cy != NULL && cy->sup != NULL && cy->ctl_mem != NULL && cy->sup_mem != NULL && cy->backup != NULL &&
           cy->phi != NULL && cy->f != NULL && cy->flags != NULL &&
           cy->backup_size >= cr_cycle_backup_size(cy->ctl_mem_size, cy->sup_mem_size) &&
           (cy->apc != NULL || cy->std != NULL);
}

/* copy (save = 1) or restore (save = 0) controller struct + memory and supervisor struct + memory */
static void cycle_copy(cr_cycle *cy, int save)
{
    unsigned char *b = cy->backup;
    void *ctl = cy->apc != NULL ? (void *)cy->apc : (void *)cy->std;
    size_t ctl_size = cy->apc != NULL ? sizeof(cr_apc) : sizeof(cr_std);
    void *parts[4];
    size_t sizes[4];
    int k;
    parts[0] = ctl;
    sizes[0] = ctl_size;
    parts[1] = cy->ctl_mem;
    sizes[1] = cy->ctl_mem_size;
    parts[2] = cy->sup;
    sizes[2] = sizeof(cr_supervisor);
    parts[3] = cy->sup_mem;
    sizes[3] = cy->sup_mem_size;
    for (k = 0; k < 4; ++k) {
        if (save) {
            memcpy(b, parts[k], sizes[k]);
        } else {
            memcpy(parts[k], b, sizes[k]);
        }
        b += sizes[k];
    }
}

static int handover(cr_cycle *cy, int why)
{
    cycle_copy(cy, 0);
    cy->handover = why;
    return why;
}

int cr_apc_cycle(cr_cycle *cy, double t, const double y_tar[], double eta, const double phi_raw[],
                 const double f_raw[], double omega_out[])
{
    cr_apc *c;
    cr_supervisor *s;
    cr_status st;
    int found, w, j, nw;
    double d = 0.0;
    if (!cycle_ok(cy) || cy->apc == NULL || y_tar == NULL || phi_raw == NULL || f_raw == NULL ||
        omega_out == NULL) {
        return -1;
    }
    c = cy->apc;
    s = cy->sup;
    cycle_copy(cy, 1);
    cy->handover = 0;
    cy->react.events = 0;
    cy->react.reduced = 0UL;
    cy->react.lost = 0UL;
    cy->react.k = c->k;
    cy->react.fallback = 0;
    cy->wrench_d = 0.0;
    found = cr_sup_measure(s, t, phi_raw, c->std.omega, f_raw, cy->phi, cy->f, cy->flags);
    cy->findings = found;
    if (found < 0) {
        return handover(cy, CR_CYCLE_ERROR);
    }
    if (found & CR_SUP_EV_ENCODER_REREFERENCED) { /* its log text needs the prediction: host */
        return handover(cy, CR_CYCLE_FINDINGS);
    }
    if (s->changed) {
        if (cr_apc_react(c, s, t, &cy->react) != CR_OK) {
            return handover(cy, CR_CYCLE_ERROR);
        }
        s->changed = 0;
    }
    st = cr_apc_step(c, t, y_tar, eta, cy->phi, cy->f, omega_out, &cy->info);
    if (!(st == CR_OK || (st == CR_INFEASIBLE && !c->std_mode && c->k - c->std.n <= 2))) {
        return handover(cy, CR_CYCLE_STATUS);
    }
    /* the distance the wrench check compares (for the host's log text), from w_ref before the call */
    nw = c->std.n < 3 ? c->std.n : 3;
    for (j = 0; j < nw; ++j) {
        double e = c->std.w_obs[j] - s->w_ref[j];
        d += e * e;
    }
    cy->wrench_d = sqrt(d);
    w = cr_sup_wrench(s, t, c->std.w_obs, c->std.n);
    if (w < 0) {
        return handover(cy, CR_CYCLE_ERROR);
    }
    cy->findings = found | w;
    s->loss_armed = c->std_mode ? 0 : cy->info.feasible;
    return 0;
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
    cycle_copy(cy, 1);
    cy->handover = 0;
    found = cr_sup_measure(s, t, phi_raw, c->omega, f_raw, cy->phi, cy->f, cy->flags);
    cy->findings = found;
    if (found != 0 || s->changed) {
        return handover(cy, found < 0 ? CR_CYCLE_ERROR : CR_CYCLE_FINDINGS);
    }
    st = cr_std_step(c, t, y_tar, cy->phi, cy->f, omega_out, &cy->info);
    if (st != CR_OK) {
        return handover(cy, CR_CYCLE_STATUS);
    }
    w = cr_sup_wrench(s, t, c->w_obs, c->n);
    cy->findings = w;
    if (w != 0) {
        return handover(cy, w < 0 ? CR_CYCLE_ERROR : CR_CYCLE_FINDINGS);
    }
    return 0;
}
