/* cr_fuzz_cycle.c - libFuzzer harness of the control cycle (cr_apc_cycle / cr_std_cycle; issue 18).
 *
 * Built by tests/test_c_fuzz_cycle.py with clang -fsanitize=fuzzer,address,undefined against an
 * export's cr_robot_params.h (the robot, gains, supervisor options as a user compiles them) and
 * cr_fuzz_home.h (crf_home[CRP_POSE_SIZE]: the rest pose of the seeds).
 *
 * An input is a sequence of records of RECORD doubles (raw bytes, so every bit pattern appears:
 * NaN, inf, subnormals, huge values), at most MAX_RECORDS of them; record k is one cycle:
 *   [tau, eta, dy[CRP_POSE_SIZE], dphi[CRP_M], f[CRP_M]]
 *   t = (k + tau) crp_dt, y_tar = crf_home + dy, phi = phi_home + dphi (phi_home: the motor angles
 *   of crf_home), f the raw force readings (N); eta is ignored by STD.
 * The contract checked every cycle (a violation traps, which libFuzzer reports as a crash):
 *   - the cycle call never returns -1 or CR_CYCLE_ERROR with initialised structs;
 *   - every command is finite and within +-crp_speed_max;
 *   - a hold (CR_CYCLE_HOLD, or a refused cycle CR_CYCLE_STATUS*) is the safe response: the last
 *     command moved towards 0 by at most hold_deceleration dt.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "cr_core.h"
#include "cr_robot_params.h"
#include "cr_fuzz_home.h"

#define RECORD (2 + CRP_POSE_SIZE + 2 * CRP_M)
#define MAX_RECORDS 400

static double ctl_mem[CRP_CTL_MEM_DOUBLES];
static double sup_mem[CRP_SUP_MEM_DOUBLES];
#if CRP_CONTROLLER_APC
static cr_apc ctl;
#else
static cr_std ctl;
#endif
static cr_supervisor sup;
static cr_cycle cy;
static double cy_phi[CRP_M], cy_f[CRP_M];
static int cy_flags[CRP_M];

static void fail(void) { __builtin_trap(); }

static void init(void)
{
    cr_robot robot;
    cr_apc_params par;
    cr_sup_options so;
    memset(&par, 0, sizeof par);
    crp_fill(&robot, &par);
#if CRP_CONTROLLER_APC
    if (cr_apc_init(&ctl, ctl_mem, sizeof ctl_mem, &robot, &par) != CR_OK) {
        fail();
    }
#else
    if (cr_std_init(&ctl, ctl_mem, sizeof ctl_mem, &robot, &par.std) != CR_OK) {
        fail();
    }
#endif
    memset(&so, 0, sizeof so);
    crp_fill_sup(&so);
    if (cr_sup_init(&sup, sup_mem, sizeof sup_mem, CRP_M, crp_dt, crp_speed_max, &so, CRP_DETECT_LOSS) != CR_OK) {
        fail();
    }
    memset(&cy, 0, sizeof cy);
#if CRP_CONTROLLER_APC
    cy.apc = &ctl;
    cy.std = &ctl.std;
#else
    cy.std = &ctl;
#endif
    cy.sup = &sup;
    cy.phi = cy_phi;
    cy.f = cy_f;
    cy.flags = cy_flags;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    double rec[RECORD], y[CRP_POSE_SIZE], phi[CRP_M], phi_home[CRP_M], omega[CRP_M], prev[CRP_M];
    cr_workspace *ws;
    size_t k, n = size / sizeof rec;
    int i, r;
    double a;
    init(); /* a fresh controller per input: every input starts with a first cycle */
#if CRP_CONTROLLER_APC
    ws = &ctl.std.ws;
#else
    ws = &ctl.ws;
#endif
    if (cr_ik(ws, crf_home, NULL, NULL, NULL) != CR_OK) {
        fail();
    }
    for (i = 0; i < CRP_M; ++i) {
        phi_home[i] = (ws->lengths[i] - crp_length_offsets[i]) * crp_scale[i];
        prev[i] = 0.0;
    }
    a = sup.o.hold_deceleration * crp_dt;
    if (n > MAX_RECORDS) {
        n = MAX_RECORDS;
    }
    for (k = 0; k < n; ++k) {
        double t;
        memcpy(rec, data + k * sizeof rec, sizeof rec);
        t = ((double)k + rec[0]) * crp_dt;
        for (i = 0; i < CRP_POSE_SIZE; ++i) {
            y[i] = crf_home[i] + rec[2 + i];
        }
        for (i = 0; i < CRP_M; ++i) {
            phi[i] = phi_home[i] + rec[2 + CRP_POSE_SIZE + i];
        }
#if CRP_CONTROLLER_APC
        r = cr_apc_cycle(&cy, t, y, rec[1], phi, rec + 2 + CRP_POSE_SIZE + CRP_M, omega);
#else
        r = cr_std_cycle(&cy, t, y, phi, rec + 2 + CRP_POSE_SIZE + CRP_M, omega);
#endif
        if (r == -1 || r == CR_CYCLE_ERROR) {
            fail();
        }
        for (i = 0; i < CRP_M; ++i) {
            if (!isfinite(omega[i]) || fabs(omega[i]) > crp_speed_max[i]) {
                fail();
            }
        }
        if (r < 0 || (r & CR_CYCLE_HOLD)) {
            for (i = 0; i < CRP_M; ++i) {
                double w = prev[i], d = w > a ? a : (w < -a ? -a : w);
                if (omega[i] != w - d) {
                    fail();
                }
            }
        }
        memcpy(prev, omega, sizeof prev);
    }
    return 0;
}
