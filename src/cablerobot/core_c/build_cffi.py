"""cffi builder of ``cablerobot._cr_core``: the C real-time core compiled at ``pip install``.

Used by ``setup.py`` (``cffi_modules=["src/cablerobot/core_c/build_cffi.py:ffibuilder"]``) in
cffi's API mode: the generated wrapper includes ``cr_core.h`` and is compiled together with the
core's sources into one extension module: kinematics / preload, the control laws
(``cr_control.c``), the supervisor checks (``cr_supervise.c``) and the one-call cycle
(``cr_cycle.c``, used by ``StdController(core="c")`` / ``ApcController(core="c")``).

Paths are given relative to the project root (the current folder while setuptools builds).
"""

from __future__ import annotations

import os

from cffi import FFI

__all__ = ["CDEF", "CORE_SOURCES", "PARTS", "ffibuilder"]

_HERE = os.path.dirname(os.path.abspath(__file__))

#: the core's sources compiled into the binding (listed explicitly: not every cr_*.c)
CORE_SOURCES = (
    "cr_core.c",
    "cr_kinematics.c",
    "cr_preload.c",
    "cr_control.c",
    "cr_supervise.c",
    "cr_cycle.c",
)


def _rel(path: str) -> str:
    """``path`` relative to the project root, '/'-separated (setuptools wants relative sources)."""
    try:
        rel = os.path.relpath(path, os.getcwd())
    except ValueError:  # another drive (Windows)
        return path
    return path if rel.startswith("..") else rel.replace(os.sep, "/")


#: declarations of the bound API (a subset of cr_core.h; ``...;`` lets cffi take the real layout)
CDEF = """
#define CR_MAX_CABLES ...
#define CR_MAX_DOF ...
#define CR_WS_MAGIC ...
#define CR_SUP_DOUBLES_PER_CABLE ...
#define CR_SUP_LONGS_PER_CABLE ...
#define CR_SUP_INTS_PER_CABLE ...

typedef enum cr_status {
    CR_OK = 0,
    CR_INFEASIBLE = 1,
    CR_ITERATION_CAP = 2,
    CR_SINGULAR = 3,
    CR_POSE_ON_SWIVEL_AXIS = 11,
    CR_POSE_INSIDE_PULLEY = 12,
    CR_POSE_AT_ANCHOR = 13,
    CR_INVALID_ARGUMENT = 20
} cr_status;

typedef enum cr_pattern {
    CR_PATTERN_3R3T = 0,
    CR_PATTERN_1R2T = 1,
    CR_PATTERN_3T = 2,
    CR_PATTERN_2T = 3
} cr_pattern;

typedef struct cr_robot {
    int m;
    cr_pattern pattern;
    const double *frame_anchors;
    const double *platform_anchors;
    const double *pulley_radii;
    const double *pulley_rotations;
} cr_robot;

typedef struct cr_settings {
    double rank_tol;
    double feas_rtol;
    double balance_rtol;
    double swivel_tol;
    double anchor_tol;
    int max_dual_iter;
} cr_settings;

typedef struct cr_info {
    cr_status status;
    int cable;
    int iterations;
    double violation;
    double tolerance;
    double balance_residual;
} cr_info;

typedef struct cr_workspace {
    int initialised;
    int m, n, rho;
    int pattern;
    int pose_size;
    cr_settings settings;
    double *lengths;
    double *AT;
    double *N;
    double *fp;
    double *lam;
    double *f;
    ...;
} cr_workspace;

size_t cr_workspace_size(int m, int n);
size_t cr_workspace_struct_size(void);
int cr_pattern_dof(int pattern);
cr_status cr_workspace_init(cr_workspace *ws, void *mem, size_t mem_size, const cr_robot *robot);
cr_status cr_ik(cr_workspace *ws, const double pose[], double lengths[], double AT[], cr_info *info);
cr_status cr_preload(cr_workspace *ws, const double AT[], const double w_c[], const double f_ref[],
                     const double f_min[], const double f_max[], double f_out[], cr_info *info);
cr_status cr_preload_cycle(cr_workspace *ws, const double pose[], const double w_c[], double eta,
                           const double f_min[], const double f_max[], double f_out[], cr_info *info);
const char *cr_status_text(int status);

typedef struct cr_std_params {
    double dt;
    double kv;
    int velocity_feedforward;
    const double *length_offsets;
    const double *scale;
    const double *speed_max;
} cr_std_params;

typedef struct cr_apc_params {
    cr_std_params std;
    double kp;
    double ki;
    double kd;
    double output_limit;
    double derivative_filter;
    double force_margin;
    double integral_leak_time;
    const double *f_min;
    const double *f_max;
} cr_apc_params;

typedef struct cr_std {
    int initialised;
    int m, n;
    double dt, kv;
    int velocity_feedforward;
    int have_prev;
    int have_meas;
    double w_obs[...];
    double *l0;
    double *scale;
    double *speed_max;
    double *phi;
    double *f;
    double *phi_d;
    double *phi_d_prev;
    double *omega;
    cr_workspace ws;
    ...;
} cr_std;

typedef struct cr_apc {
    cr_std std;
    double kp, ki, kd, output_limit, alpha, keep, force_margin, f_max_max;
    int started;
    int infeasible_steps;
    double *f_min, *f_max;
    double *fmin_a, *fmax_a;
    double *fref;
    double *f_tar;
    double *fsol;
    double *integral;
    double *ef;
    double *ptmp;
    double *f_max_eff;
    int *plan;
    int *loop;
    int *idx;
    int k;
    int std_mode;
    ...;
} cr_apc;

typedef struct cr_ctl_info {
    cr_status status;
    int cable;
    int feasible;
    cr_status preload;
    int iterations;
    double violation;
    int clipped;
} cr_ctl_info;

size_t cr_std_size(int m, int n);
size_t cr_apc_size(int m, int n);
cr_status cr_std_init(cr_std *c, void *mem, size_t mem_size, const cr_robot *robot, const cr_std_params *p);
cr_status cr_apc_init(cr_apc *c, void *mem, size_t mem_size, const cr_robot *robot, const cr_apc_params *p);
void cr_std_reset(cr_std *c);
void cr_apc_reset(cr_apc *c);
cr_status cr_std_step(cr_std *c, double t, const double y_tar[], const double phi[], const double f_meas[],
                      double omega_out[], cr_ctl_info *info);
cr_status cr_apc_step(cr_apc *c, double t, const double y_tar[], double eta, const double phi[],
                      const double f_meas[], double omega_out[], cr_ctl_info *info);

typedef struct cr_sup_options {
    int enabled;
    double force_low;
    double force_high;
    double max_force_step;
    int freeze_cycles;
    double loss_force;
    double loss_time;
    double encoder_speed_factor;
    double encoder_tolerance;
    double encoder_timeout;
    double drive_speed_error;
    double drive_time;
    double drive_force_margin;
    double wrench_time_constant;
    double wrench_threshold;
    double encoder_low;
    double encoder_high;
    double encoder_trust_tolerance;
    double hold_deceleration;
} cr_sup_options;

typedef struct cr_supervisor {
    int initialised;
    int m, detect_loss;
    double dt;
    cr_sup_options o;
    double max_step;
    double a_drive, a_wrench;
    long loss_need;
    int loss_armed;
    int changed;
    int wrench_anomaly;
    int n_excluded;
    int n_glitch;
    int have_f, have_phi_prev, have_w, quiet;
    int holding, clock_bad, have_target;
    double t_last;
    double turbulent_until;
    double w_ref[3];
    double *speed_max;
    double *f_prev;
    double *f_before;
    double *f_good;
    double *f_loss_prev;
    double *phi_raw_prev;
    double *phi_out;
    double *phi_prev;
    double *glitch_since;
    double *speed_err;
    double *phi_target;
    long *same;
    long *low;
    int *fflags;
    int *eflags;
    int *sensor_ok, *cable_ok, *encoder_ok, *drive_saturated, *suspect;
    int *distrusted;
    ...;
} cr_supervisor;

void cr_sup_options_default(cr_sup_options *o);
void cr_sup_options_for_robot(cr_sup_options *o, double f_max_max, double planned_f_min_min);
size_t cr_sup_size(int m);
cr_status cr_sup_init(cr_supervisor *s, void *mem, size_t mem_size, int m, double dt,
                      const double speed_max[], const cr_sup_options *o, int detect_loss);
void cr_sup_reset(cr_supervisor *s);
int cr_sup_clock(cr_supervisor *s, double t);
cr_status cr_sup_set_target(cr_supervisor *s, const double phi_target[]);
void cr_sup_revalidate(cr_supervisor *s);
void cr_sup_hold(const cr_supervisor *s, const double omega_prev[], double omega_out[]);
int cr_sup_measure(cr_supervisor *s, double t, const double phi_raw[], const double omega_prev[],
                   const double f_raw[], double phi_out[], double f_out[], int flags[]);
int cr_sup_wrench(cr_supervisor *s, double t, const double w[], int nw);
const char *cr_finding_text(int bit);

typedef struct cr_react_info {
    int events;
    unsigned long reduced;
    unsigned long lost;
    int k;
    int fallback;
} cr_react_info;

cr_status cr_apc_react(cr_apc *c, const cr_supervisor *s, double t, cr_react_info *out);
const char *cr_react_text(int event);

#define CR_CYCLE_LOG ...
#define CR_CYCLE_FLAGGED ...
#define CR_CYCLE_STD_MODE ...
#define CR_CYCLE_HOLD ...
#define CR_CYCLE_STATUS ...
#define CR_CYCLE_STATUS_LOG ...
#define CR_CYCLE_ERROR ...

typedef struct cr_cycle {
    cr_apc *apc;
    cr_std *std;
    cr_supervisor *sup;
    double *phi;
    double *f;
    int *flags;
    int findings;
    cr_ctl_info info;
    cr_react_info react;
    double wrench_d;
    double enc_offset[...];
    const double *ref_poses;
    const double *ref_etas;
    int ref_count;
    double ref_t0, ref_dt;
    int ref_k;
    ...;
} cr_cycle;

int cr_apc_cycle(cr_cycle *cy, double t, const double y_tar[], double eta, const double phi_raw[],
                 const double f_raw[], double omega_out[]);
int cr_std_cycle(cr_cycle *cy, double t, const double y_tar[], const double phi_raw[], const double f_raw[],
                 double omega_out[]);
int cr_apc_cycle_ref(cr_cycle *cy, double t, const double phi_raw[], const double f_raw[],
                     double omega_out[]);
int cr_std_cycle_ref(cr_cycle *cy, double t, const double phi_raw[], const double f_raw[],
                     double omega_out[]);
"""

#: further parts of the core, each ``<part>.c`` + ``<part>.h`` + ``<part>.cdef`` (its cffi declarations)
PARTS = ("cr_sim", "cr_batch")


def _parts() -> list[str]:
    """The parts whose three files are present (a part under development may not be yet)."""
    exts = (".c", ".h", ".cdef")
    return [p for p in PARTS if all(os.path.exists(os.path.join(_HERE, p + e)) for e in exts)]


def _cdef_text(part: str) -> str:
    with open(os.path.join(_HERE, part + ".cdef"), encoding="utf-8") as fh:
        return fh.read()


_PRESENT = _parts()

ffibuilder = FFI()
ffibuilder.cdef(CDEF + "".join("\n" + _cdef_text(p) for p in _PRESENT))
ffibuilder.set_source(
    "cablerobot._cr_core",
    '#include "cr_core.h"\n' + "".join(f'#include "{p}.h"\n' for p in _PRESENT),
    sources=[_rel(os.path.join(_HERE, name)) for name in (*CORE_SOURCES, *(p + ".c" for p in _PRESENT))],
    include_dirs=[_rel(_HERE)],
    extra_compile_args=["-std=c99", "-O3"] if os.name != "nt" else [],
    libraries=["m"] if os.name != "nt" else [],
)
