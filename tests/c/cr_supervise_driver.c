/* cr_supervise_driver.c - runs crs_run on inputs from a file, for the sanitizer build.
 *
 * Usage: cr_supervise_driver IN OUT. IN holds float64 values: m, ncyc, detect_loss, nw, dt,
 * speed_max (m), options (CRS_N_OPT), then t (ncyc), phi, omega, f (ncyc, m each), w (ncyc, nw),
 * armed (ncyc). OUT gets float64: status, then phi_out, f_out, flags, find_m, find_w, same, low,
 * speed_err, w_ref, state, glob in the layout of crs_run. Test helper, not part of the core. */
#include <stdio.h>
#include <stdlib.h>

#include "cr_supervise_harness.h"

static int put(FILE *fp, double v) { return fwrite(&v, sizeof v, 1, fp) == 1 ? 0 : 1; }

int main(int argc, char **argv)
{
    FILE *fp;
    double head[5], *in, *t, *sp, *opt, *phi, *om, *f, *w, *phi_out, *f_out, *speed_err, *w_ref;
    int m, ncyc, dl, nw, st, *armed, *flags, *find_m, *find_w, *state, *glob, err = 0;
    long long *same, *low;
    size_t nin, mk, i;
    if (argc != 3 || (fp = fopen(argv[1], "rb")) == NULL) {
        return 2;
    }
    if (fread(head, sizeof(double), 5, fp) != 5) {
        return 2;
    }
    m = (int)head[0];
    ncyc = (int)head[1];
    dl = (int)head[2];
    nw = (int)head[3];
    if (m < 1 || m > CR_MAX_CABLES || ncyc < 1 || nw < 1 || nw > 6) {
        return 2;
    }
    mk = (size_t)m * (size_t)ncyc;
    nin = (size_t)m + CRS_N_OPT + (size_t)ncyc + 3 * mk + (size_t)ncyc * (size_t)nw + (size_t)ncyc;
    in = malloc(nin * sizeof(double));
    armed = malloc((size_t)ncyc * sizeof(int));
    phi_out = malloc(mk * sizeof(double));
    f_out = malloc(mk * sizeof(double));
    speed_err = malloc(mk * sizeof(double));
    w_ref = malloc((size_t)ncyc * 3 * sizeof(double));
    flags = malloc(mk * sizeof(int));
    find_m = malloc((size_t)ncyc * sizeof(int));
    find_w = malloc((size_t)ncyc * sizeof(int));
    state = malloc(mk * CRS_N_STATE * sizeof(int));
    glob = malloc((size_t)ncyc * CRS_N_GLOB * sizeof(int));
    same = malloc(mk * sizeof(long long));
    low = malloc(mk * sizeof(long long));
    if (!in || !armed || !phi_out || !f_out || !speed_err || !w_ref || !flags || !find_m || !find_w || !state ||
        !glob || !same || !low || fread(in, sizeof(double), nin, fp) != nin) {
        return 2;
    }
    fclose(fp);
    sp = in;
    opt = sp + m;
    t = opt + CRS_N_OPT;
    phi = t + ncyc;
    om = phi + mk;
    f = om + mk;
    w = f + mk;
    for (i = 0; i < (size_t)ncyc; ++i) {
        armed[i] = (int)w[(size_t)ncyc * (size_t)nw + i];
    }
    st = crs_run(m, ncyc, head[4], sp, opt, dl, nw, t, phi, om, f, w, armed, phi_out, f_out, flags, find_m, find_w,
                 same, low, speed_err, w_ref, state, glob);
    if ((fp = fopen(argv[2], "wb")) == NULL) {
        return 2;
    }
    err |= put(fp, st);
    for (i = 0; i < mk; ++i) err |= put(fp, phi_out[i]);
    for (i = 0; i < mk; ++i) err |= put(fp, f_out[i]);
    for (i = 0; i < mk; ++i) err |= put(fp, flags[i]);
    for (i = 0; i < (size_t)ncyc; ++i) err |= put(fp, find_m[i]);
    for (i = 0; i < (size_t)ncyc; ++i) err |= put(fp, find_w[i]);
    for (i = 0; i < mk; ++i) err |= put(fp, (double)same[i]);
    for (i = 0; i < mk; ++i) err |= put(fp, (double)low[i]);
    for (i = 0; i < mk; ++i) err |= put(fp, speed_err[i]);
    for (i = 0; i < (size_t)ncyc * 3; ++i) err |= put(fp, w_ref[i]);
    for (i = 0; i < mk * CRS_N_STATE; ++i) err |= put(fp, state[i]);
    for (i = 0; i < (size_t)ncyc * CRS_N_GLOB; ++i) err |= put(fp, glob[i]);
    fclose(fp);
    free(in); free(armed); free(phi_out); free(f_out); free(speed_err); free(w_ref); free(flags);
    free(find_m); free(find_w); free(state); free(glob); free(same); free(low);
    return err ? 3 : 0;
}
