/*
 * cr_core.h - real-time core of cablerobot: the per-cycle chain of a cable-driven parallel robot.
 *
 * THE HEADER IS THE CONTRACT. Portable C99, no external libraries beyond <math.h>, no heap
 * allocation, no global state, no printf/exit/abort, every loop bounded by a named cap.
 *
 * What one cycle computes (cr_preload_cycle), the same mathematics as the Python reference
 * (src/cablerobot/kinematics/fast.py `_ik_loops`, src/cablerobot/statics/_loops.py
 * `preload_chain`, src/cablerobot/statics/exact.py for m = n):
 *   1. pulley (or standard) inverse kinematics at the pose: cable lengths l (m) and the
 *      structure matrix A^T (n x m), column i = [u_i; (R b_i) x u_i] reduced to the motion pattern;
 *   2. Householder QR of A = (A^T)^T: an orthonormal nullspace basis N (m x rho, rho = m - n)
 *      and the minimum-norm particular solution f_p = A^{T+} w_c;
 *   3. the exact preload: f = f_p + N lam minimising |f - f_ref| subject to f_min <= f <= f_max,
 *      f_ref = eta f_max + (1 - eta) f_min; rho = 0: f = A^{-T} w_c, rho = 1: interval clip,
 *      rho = 2: polygon projection, rho >= 3: Goldfarb-Idnani dual active set (bounded).
 *
 * Conventions (SI units: m, rad, N, N m):
 *   - pose in the robot's motion pattern: 3R3T [x, y, z, alpha, beta, gamma] with
 *     R = Rz(gamma) Ry(beta) Rx(alpha); 1R2T [x, y, phi]; 3T [x, y, z]; 2T [x, y];
 *   - cable vector l_i = a_i - r - R b_i, u_i points from the platform to the frame (with a pulley:
 *     to the point where the cable leaves the pulley);
 *   - wrench: A^T f = w_c, w_c the wrench the cables exert on the platform (at rest with mass m_p:
 *     w_c = [0, 0, m_p g, 0, 0, 0]); w_c has n entries in the pattern's order
 *     (3R3T [fx fy fz mx my mz], 1R2T [fx fy mz], 3T [fx fy fz], 2T [fx fy]);
 *   - matrices are row-major C arrays: A^T[k * m + i] is row k (wrench component), column i (cable);
 *   - cables are rows 0 .. m-1 here; in anything a person reads, call row i "cable i+1".
 *
 * Memory (acados/OSQP pattern; the caller owns every byte):
 *     cr_workspace ws;                                   (a small struct, any storage class)
 *     size_t size = cr_workspace_size(m, n);             (bytes of buffer memory, 0 = bad dims)
 *     static unsigned char mem[...];  or a PLC/ROS-owned block of `size` bytes
 *     cr_workspace_init(&ws, mem, size, &robot);         (copies the geometry; the robot arrays
 *                                                          may be freed afterwards)
 *     each cycle: cr_preload_cycle(&ws, pose, w_c, eta, f_min, f_max, f_out, &info);
 *   Nothing else is needed; no call allocates. One workspace per controller (not thread-safe
 *   across threads sharing one workspace; separate workspaces are independent).
 *
 * Meaning of the result (cr_status), per call:
 *   CR_OK               f_out is the optimal distribution, inside the limits to the tolerance
 *                       info.tolerance = feas_rtol * max(1, |f_min|_inf, |f_max|_inf).
 *   CR_INFEASIBLE       no distribution within the limits exists at this pose and wrench. f_out
 *                       still balances the wrench (A^T f_out = w_c) and is a best effort:
 *                         rho = 0: the unique distribution A^{-T} w_c (as in Python);
 *                         rho = 1, 2: the distribution with the smallest largest limit violation,
 *                           and among those the one nearest f_ref (as in Python);
 *                         rho >= 3: the same (as Python, which solves the minimax LP with
 *                           HiGHS): t* from that LP by a primal active-set (simplex) method
 *                           in (lam, t), at most CR_MINIMAX_STEPS_PER_CABLE m steps (should it
 *                           fail: bisection, CR_MINIMAX_ITER dual active-set solves on the limits
 *                           widened by t, t* to ~2e-3 tol), then the projection of f_ref onto
 *                           the limits widened by t* + tol.
 *                         info.violation tells how far outside the limits it lies. The host must
 *                         treat the cycle as infeasible (clamp, hold, or stop), never as a valid
 *                         preload.
 *   CR_ITERATION_CAP    the rho >= 3 active set stopped without an answer: it hit
 *                       settings.max_dual_iter (a guard against cycling) or broke down
 *                       numerically on a nearly dependent active set (a non-finite step). Not
 *                       expected. f_out is then the best effort of CR_INFEASIBLE (least
 *                       violation, nearest f_ref; as Python's project_preload): balanced and
 *                       finite; check info.violation <= info.tolerance before using it.
 *   CR_SINGULAR         A^T is rank deficient (min |R_jj| <= rank_tol max |R_jj| in its QR) or
 *                       the solution misses A^T f = w_c by more than
 *                       balance_rtol (1 + |w_c|_inf + |f_max|_inf): a singular pose. f_out
 *                       untouched. (Python re-checks the second case with an SVD and may still
 *                       solve it; the core refuses conservatively.) Also returned if a result
 *                       were non-finite (a last guard: the core never outputs NaN or inf).
 *   CR_POSE_ON_SWIVEL_AXIS / CR_POSE_INSIDE_PULLEY / CR_POSE_AT_ANCHOR
 *                       the pose is invalid for the kinematic model at cable info.cable (the
 *                       first such cable in row order); lengths, A^T and f_out untouched.
 *   CR_INVALID_ARGUMENT non-finite input, eta outside [0, 1], f_min >= f_max (info.cable names the
 *                       cable when one is to blame), wrong sizes, or an uninitialised workspace.
 * On every status except CR_OK / CR_INFEASIBLE / CR_ITERATION_CAP, f_out is left unchanged, so
 * the host can keep its previous command.
 */
#ifndef CR_CORE_H
#define CR_CORE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- named caps (every loop in the core is bounded by one of these) -------------------- */
#define CR_MAX_CABLES 32          /* m <= CR_MAX_CABLES */
#define CR_MAX_DOF 6              /* n <= 6 */
#define CR_MIN_DOF 2              /* n >= 2 (pattern 2T) */
#define CR_MAX_REDUNDANCY (CR_MAX_CABLES - CR_MIN_DOF) /* rho = m - n */
#define CR_DUAL_ITER_PER_CABLE 20 /* default max_dual_iter = 20 m, as the Python reference */
#define CR_MAX_DUAL_ITER (CR_DUAL_ITER_PER_CABLE * CR_MAX_CABLES) /* hard cap of max_dual_iter */
#define CR_MINIMAX_STEPS_PER_CABLE 10 /* rho >= 3 infeasible: simplex steps for t*, per cable */
#define CR_MINIMAX_ITER 200       /* fallback if that fails: bisection steps for t* */
#define CR_MINIMAX_TOL_SHARE 1e-3 /* feasibility tolerance of that bisection's oracle, share of tol */

/* ---- default tolerances (same names and values as the Python package) ------------------ */
#define CR_RANK_TOL 1e-10     /* 1: statics.nullspace.RANK_TOL */
#define CR_FEAS_RTOL 1e-9     /* 1: statics.exact.FEAS_RTOL */
#define CR_BALANCE_RTOL 1e-9  /* 1: statics.exact.BALANCE_RTOL */
#define CR_SWIVEL_TOL 1e-9    /* m: kinematics.inverse.SWIVEL_TOL */
#define CR_ANCHOR_TOL 1e-9    /* m: kinematics.inverse.ANCHOR_TOL */
#define CR_EPS_NORMAL 1e-28   /* N^2: squared constraint normal below which it counts as zero */
#define CR_EPS_PARALLEL 1e-12 /* 1: |det| / (|g_k| |g_l|) below which two polygon edges are parallel */

typedef enum cr_status {
    CR_OK = 0,
    CR_INFEASIBLE = 1,
    CR_ITERATION_CAP = 2,
    CR_SINGULAR = 3,
    CR_POSE_ON_SWIVEL_AXIS = 11, /* platform anchor on the pulley's swivel axis (info.cable) */
    CR_POSE_INSIDE_PULLEY = 12,  /* platform anchor inside the pulley (info.cable) */
    CR_POSE_AT_ANCHOR = 13,      /* platform anchor at the frame anchor (info.cable) */
    CR_INVALID_ARGUMENT = 20
} cr_status;

typedef enum cr_pattern {
    CR_PATTERN_3R3T = 0, /* spatial, n = 6, pose [x y z alpha beta gamma] */
    CR_PATTERN_1R2T = 1, /* planar, n = 3, pose [x y phi] (x-y plane, phi about world z) */
    CR_PATTERN_3T = 2,   /* point mass, n = 3, pose [x y z] */
    CR_PATTERN_2T = 3    /* point mass in the x-y plane, n = 2, pose [x y] */
} cr_pattern;

/* Robot geometry handed to cr_workspace_init (copied; need not outlive the call). */
typedef struct cr_robot {
    int m;                          /* number of cables, n <= m <= CR_MAX_CABLES */
    cr_pattern pattern;             /* motion pattern; fixes n and the pose layout */
    const double *frame_anchors;    /* (m, 3) row-major, m, world frame: a_i */
    const double *platform_anchors; /* (m, 3) row-major, m, platform frame: b_i */
    const double *pulley_radii;     /* (m,), m, >= 0; 0 = standard model for that cable;
                                       NULL = all 0 (standard model) */
    const double *pulley_rotations; /* (m, 3, 3) row-major R_Ai (columns: pulley x, y, z = swivel
                                       axis, in world coordinates); NULL = identity (only
                                       allowed when every radius is 0) */
} cr_robot;

/* Tolerances and caps; cr_workspace_init fills the defaults, the host may change them after. */
typedef struct cr_settings {
    double rank_tol;     /* 1, > 0 */
    double feas_rtol;    /* 1, >= 0, tolerance = feas_rtol * max(1, |f_min|_inf, |f_max|_inf) N */
    double balance_rtol; /* 1, >= 0 */
    double swivel_tol;   /* m */
    double anchor_tol;   /* m */
    int max_dual_iter;   /* active-set steps for rho >= 3; default 20 m, clipped to CR_MAX_DUAL_ITER */
} cr_settings;

/* Per-call diagnostics. */
typedef struct cr_info {
    cr_status status;        /* same as the return value */
    int cable;               /* 0-based row the status refers to (pose errors, a bad limit), else -1 */
    int iterations;          /* 0 interior; rho = 1: 1; rho = 2: 1 edge, 2 vertex; rho >= 3: steps */
    double violation;        /* N, largest limit violation max_i max(f_i - f_max_i, f_min_i - f_i)
                                of f_out (<= tolerance when CR_OK; negative = smallest margin) */
    double tolerance;        /* N, feasibility tolerance used */
    double balance_residual; /* N or N m, |A^T f_out - w_c|_inf */
} cr_info;

/* The workspace: the caller declares it; cr_workspace_init points its buffers into `mem`.
 * Treat the fields as read-only outside the core (except `settings`). */
typedef struct cr_workspace {
    int initialised;   /* CR_WS_MAGIC after a successful init */
    int m, n, rho;     /* cables, degrees of freedom, redundancy m - n */
    int pattern;       /* cr_pattern */
    int pose_size;     /* entries of a pose: 6, 3, 3, 2 */
    int pose_index[6]; /* pose entry k -> index in the full pose [x y z alpha beta gamma] */
    cr_settings settings;
    /* geometry (copied at init) */
    double *a;  /* (m, 3), m, frame anchors */
    double *b;  /* (m, 3), m, platform anchors (platform frame) */
    double *rp; /* (m,), m, pulley radii */
    double *RA; /* (m, 3, 3), pulley rotations, row-major */
    /* results of the last call (valid after it returned CR_OK, CR_INFEASIBLE or CR_ITERATION_CAP) */
    double *lengths; /* (m,), m, cable lengths (cr_ik) */
    double *AT;      /* (n, m), structure matrix used by the last cr_preload */
    double *N;       /* (m, rho), orthonormal nullspace basis (Householder QR) */
    double *fp;      /* (m,), N, particular solution A^{T+} w_c */
    double *lam;     /* (rho,), N, nullspace coordinates of f_out in the basis N */
    double *f;       /* (m,), N, forces */
    /* scratch */
    double *Q;    /* (m, m) */
    double *W;    /* (m, n), R in its first n rows */
    double *v;    /* (m,) Householder vector */
    double *y;    /* (n,) */
    double *fref; /* (m,) */
    double *lo;   /* (m,) widened limits (relaxed projection) */
    double *hi;   /* (m,) */
    double *f2;   /* (m,) */
    double *lam2; /* (rho,) */
    double *u;    /* (rho,) dual multipliers */
    double *rr;   /* (rho,) */
    double *z;    /* (rho,) */
    double *npv;  /* (rho,) */
    double *sol;  /* (rho,) */
    double *CA;   /* (rho, rho) active normals */
    double *M;    /* (rho, rho) CA CA^T */
    int *active;  /* (rho,) active constraints: 2 i upper limit of cable i, 2 i + 1 lower */
} cr_workspace;

#define CR_WS_MAGIC 0x43524331 /* "CRC1" */

/* Bytes of buffer memory a workspace for m cables and n degrees of freedom needs (0 if m, n are
 * out of range). Includes alignment slack: any `mem` pointer works. */
size_t cr_workspace_size(int m, int n);

/* sizeof(cr_workspace), for hosts that cannot see the struct (e.g. a ctypes binding). */
size_t cr_workspace_struct_size(void);

/* Degrees of freedom of a motion pattern (6, 3, 3, 2), or 0 if unknown. */
int cr_pattern_dof(int pattern);

/* Validate and copy the robot into the workspace, point the buffers into mem[0 .. mem_size),
 * fill default settings. Returns CR_OK or CR_INVALID_ARGUMENT (info is not needed: sizes out of
 * range, mem too small, non-finite geometry, negative radius, NULL arrays). */
cr_status cr_workspace_init(cr_workspace *ws, void *mem, size_t mem_size, const cr_robot *robot);

/* Inverse kinematics at one pose (pose_size entries): lengths (m,) in m and A^T (n, m) row-major.
 * Either output may be NULL (the workspace keeps its copies ws->lengths, ws->AT). info may be NULL.
 * Returns CR_OK, a CR_POSE_* status (info->cable) or CR_INVALID_ARGUMENT (non-finite pose, or a
 * finite one whose lengths or directions overflow: info->cable). Only on CR_OK are lengths, AT,
 * ws->lengths and ws->AT written; on any other status all four keep their previous contents. */
cr_status cr_ik(cr_workspace *ws, const double pose[], double lengths[], double AT[], cr_info *info);

/* Exact preload from a given structure matrix AT (n, m) row-major, wrench w_c (n,), reference
 * forces f_ref (m,) and limits f_min, f_max (m,), all in N (N m for moments). Writes f_out (m,)
 * and ws->N, ws->fp, ws->lam, ws->f. info may be NULL. AT may be ws->AT. */
cr_status cr_preload(cr_workspace *ws, const double AT[], const double w_c[], const double f_ref[],
                     const double f_min[], const double f_max[], double f_out[], cr_info *info);

/* One control cycle: cr_ik at the pose, then cr_preload with f_ref = eta f_max + (1 - eta) f_min,
 * eta in [0, 1]. f_out (m,) in N. info may be NULL. */
cr_status cr_preload_cycle(cr_workspace *ws, const double pose[], const double w_c[], double eta,
                           const double f_min[], const double f_max[], double f_out[], cr_info *info);

/* A constant English text for a status ("ok", "infeasible", ...); never NULL. */
const char *cr_status_text(int status);

/* =========================================================================================
 * CONTROL LAWS (cr_control.c): the per-cycle controller step of STD and APC.
 *
 * Same semantics as the Python reference src/cablerobot/control/controllers.py
 * (StdController.step, ApcController.step) and its kernels control/_kernels.py (position_step,
 * pid_update, project_nullspace, guard_command), run with SupervisorOptions(enabled=False):
 * the laws do not call the supervisor. Its per-cycle plausibility checks (encoder glitches,
 * frozen / jumping force sensors, cable loss, drive saturation, wrench anomaly) are in
 * cr_supervise.c (section SUPERVISOR below: call cr_sup_measure before the step and feed the
 * step its checked readings); its REACTIONS (excluding a sensor from the force loop,
 * re-planning on fewer cables, the f_max cap of a saturated drive, the STD fallback) are
 * cr_apc_react (section REACTIONS below), whose masks cr_apc_step honours; with the masks at
 * their init values the step is exactly the law described here. What remains of the sanitising without the
 * supervisor is done here: a non-finite encoder angle or force reading is replaced by the last
 * finite one of that cable (0 before the first), so no NaN reaches the laws.
 *
 * Per cycle the HOST SUPPLIES (all SI, cable order = rows 0 .. m-1):
 *   y_tar[pose_size]  target pose at this cycle (the Python reference samples SampledReference:
 *                     feed the same samples), m / rad;
 *   eta               (APC) preload parameter in [0, 1] at this cycle, 1;
 *   phi[m]            measured motor angles, rad (grow when cable is paid out:
 *                     l = l_0 + phi / scale, scale = i_G / R_D);
 *   f_meas[m]         measured cable forces, N.
 * and GETS BACK omega_out[m], rad/s, the motor speed commands, each within +-speed_max[i].
 *
 * One cycle (STD):
 *   cr_ik at y_tar: lengths l and A^T(y_tar);  phi_d = (l - l_0) scale;
 *   omega = Kv (phi_d - phi)  (+ (phi_d - phi_d,prev) / dt with velocity_feedforward, from the
 *   second cycle on);  w_obs = A^T(y_tar) f_meas (observer, reported);  omega clipped to
 *   +-speed_max (non-finite -> 0, a last guard).
 * APC adds, before the clip:
 *   f_ref = eta f_max + (1 - eta) f_min (full limits);
 *   exact preload (cr_preload) for w_obs on the planning limits
 *     [f_min + margin, max(f_max - margin, f_min + margin + 1 N)];
 *   feasible = status OK, or INFEASIBLE with violation - margin <= 1e-9 max(f_max)
 *     (outside the planning limits by no more than the margin); INFEASIBLE beyond that,
 *     ITERATION_CAP and SINGULAR are flagged infeasible (info.feasible = 0);
 *   f_tar = the preload clamped into the full limits [f_min, f_max] (SINGULAR: f_tar keeps the
 *     previous cycle's value, initially 0);
 *   u = PID(f_tar - f_meas) per cable: u = Kp e + I + Kd de_f/dt, |u| <= output_limit, the
 *     integral I += Ki dt e only when that does not push u further beyond the limit in the
 *     direction of e (anti-windup); derivative on the error filtered with
 *     alpha = dt / (dt + derivative_filter);
 *   unless SINGULAR: I <- N N^T I + keep (I - N N^T) I, keep = exp(-dt / integral_leak_time)
 *     (0 for a leak time of 0), N the nullspace basis of A^T(y_tar) of this cycle;
 *   omega = omega_q - u  (reels in when f_tar > f_meas).
 *
 * Return value of a step:
 *   STD: CR_OK, or a CR_POSE_* status / CR_INVALID_ARGUMENT;
 *   APC: the preload status (CR_OK, CR_INFEASIBLE, CR_ITERATION_CAP, CR_SINGULAR), or a
 *        CR_POSE_* status / CR_INVALID_ARGUMENT.
 *   omega_out is written for CR_OK .. CR_SINGULAR; on a CR_POSE_* status (info.cable names the
 *   cable; Python raises PoseError there) or CR_INVALID_ARGUMENT (NULL pointer, non-finite y_tar,
 *   eta outside [0, 1], uninitialised controller) omega_out and the controller state are left
 *   unchanged: the host keeps its previous command or stops.
 * Where C and Python differ: SINGULAR reports info.violation = 0 (Python: inf).
 *
 * Memory (as the workspace): size = cr_apc_size(m, n) (or cr_std_size); the caller owns the
 * block; cr_apc_init(&c, mem, size, &robot, &params) copies robot and parameters (the arrays
 * may be freed afterwards). No step allocates. One struct per controller.
 * ========================================================================================= */

/* Drive data and gains of the position loop (arrays (m,), copied at init). */
typedef struct cr_std_params {
    double dt;                    /* s, control period, > 0 */
    double kv;                    /* 1/s, position gain Kv (paper: 16.7), finite, >= 0 */
    int velocity_feedforward;     /* 0/1: add d phi_d / dt (finite difference) */
    const double *length_offsets; /* (m,), m, l_0: cable length at motor angle 0 */
    const double *scale;          /* (m,), rad/m, i_G / R_D (gear ratio / drum radius), finite */
    const double *speed_max;      /* (m,), rad/s, > 0 (+inf allowed: no limit) */
} cr_std_params;

/* APC gains and limits (arrays (m,), copied at init). Python defaults in brackets. */
typedef struct cr_apc_params {
    cr_std_params std;
    double kp;                 /* (rad/s)/N, >= 0 [0.02] */
    double ki;                 /* (rad/s)/(N s), >= 0 [1.0] */
    double kd;                 /* (rad/s) s/N, >= 0 [0] */
    double output_limit;       /* rad/s, > 0, limit of the force loop's output [60] */
    double derivative_filter;  /* s, >= 0, time constant of the derivative filter [5e-3] */
    double force_margin;       /* N, in [0, min(f_max - f_min) / 2) [0] */
    double integral_leak_time; /* s, >= 0 [1]; 0 projects the integral into ker A^T every cycle */
    const double *f_min;       /* (m,), N, finite, f_min < f_max */
    const double *f_max;       /* (m,), N */
} cr_apc_params;

/* Position-control state (STD). Fields read-only for the host. */
typedef struct cr_std {
    int initialised;           /* CR_CTL_MAGIC after init */
    int m, n;
    double dt, kv;
    int velocity_feedforward;
    int have_prev;             /* phi_d_prev valid (feed-forward) */
    int have_meas;             /* a reading was seen (hold of non-finite readings) */
    double w_obs[CR_MAX_DOF];  /* N, N m: observed wrench A^T(y_tar) f_meas of the last cycle */
    double *l0;                /* (m,), m */
    double *scale;             /* (m,), rad/m */
    double *speed_max;         /* (m,), rad/s */
    double *phi;               /* (m,), rad, encoder angles used (non-finite held) */
    double *f;                 /* (m,), N, forces used (non-finite held) */
    double *phi_d;             /* (m,), rad, target motor angles of the last cycle */
    double *phi_d_prev;        /* (m,), rad */
    double *omega;             /* (m,), rad/s, last command (after the clip) */
    cr_workspace ws;           /* kinematics and preload workspace (ws.AT = A^T(y_tar)) */
} cr_std;

/* APC state. Fields read-only for the host. */
typedef struct cr_apc {
    cr_std std;
    double kp, ki, kd, output_limit, alpha, keep, force_margin, f_max_max;
    int started;               /* PID derivative state initialised */
    int infeasible_steps;      /* count of flagged cycles */
    double *f_min, *f_max;     /* (m,), N, full limits (clamp of f_tar) */
    double *fmin_a, *fmax_a;   /* (m,), N, planning limits (with the margin) */
    double *fref;              /* (m,), N */
    double *f_tar;             /* (m,), N, force target of the last cycle */
    double *fsol;              /* (m,), N, unclamped preload of the last cycle */
    double *integral;          /* (m,), rad/s, PID integral */
    double *ef;                /* (m,), N, filtered error (derivative) */
    double *ptmp;              /* (rho,) scratch */
    /* reactions (cr_apc_react; appended, read-only for the host). Init values: every cable
     * planned and in the force loop, f_max_eff = f_max, std_mode = 0: then cr_apc_step is
     * exactly the law above. */
    double *f_max_eff;         /* (m,), N, upper limits in use (capped for a saturated drive) */
    double *fref_k;            /* (m,) scratch: f_ref of the planned cables (first k) */
    double *fmin_k, *fmax_k;   /* (m,), N, planning limits of the planned cables (first k) */
    double *fsol_k;            /* (m,) scratch: preload of the planned cables (first k) */
    double *AT_k;              /* (n, k) row-major scratch: A^T's columns of the planned cables */
    int *plan;                 /* (m,), 0/1: cable in the preload plan (0 after a cable loss) */
    int *loop;                 /* (m,), 0/1: cable in the force loop (planned, sensor plausible) */
    int *idx;                  /* (m,): rows of the planned cables, ascending, first k entries */
    int k;                     /* planned cables (m until a loss) */
    int std_mode;              /* 1 after the STD fallback (position control of every winch) */
    cr_workspace sub;          /* preload workspace of the k-cable plan (used when k < m): sizes
                                  k, n, k - n; its buffers ALIAS those of std.ws (sized for m >= k),
                                  its AT is AT_k. After a re-plan std.ws.N / fp / lam / f hold the
                                  k-cable results in sub's layout (std.ws.lengths, AT stay valid) */
} cr_apc;

/* Per-cycle diagnostics of a controller step. */
typedef struct cr_ctl_info {
    cr_status status;        /* same as the return value */
    int cable;               /* 0-based row a pose error refers to, else -1 */
    int feasible;            /* APC: 1 if the preload was feasible (see above); STD: 1 */
    cr_status preload;       /* APC: status of cr_preload this cycle; STD: CR_OK */
    int iterations;          /* APC: cr_info.iterations of the preload */
    double violation;        /* APC: N, largest violation of the preload w.r.t. the planning
                                limits minus force_margin (as ApcController.violation;
                                0 when SINGULAR, where Python has inf) */
    int clipped;             /* cables whose command hit +-speed_max this cycle */
} cr_ctl_info;

#define CR_CTL_MAGIC 0x43524332 /* "CRC2" */

/* Bytes a controller for m cables and n degrees of freedom needs (0 if out of range). */
size_t cr_std_size(int m, int n);
size_t cr_apc_size(int m, int n);

/* Validate and copy robot and parameters, carve the buffers from mem[0 .. mem_size).
 * CR_OK or CR_INVALID_ARGUMENT (bad sizes, too little memory, a parameter out of range;
 * APC additionally needs m > n). */
cr_status cr_std_init(cr_std *c, void *mem, size_t mem_size, const cr_robot *robot, const cr_std_params *p);
cr_status cr_apc_init(cr_apc *c, void *mem, size_t mem_size, const cr_robot *robot, const cr_apc_params *p);

/* Forget the history (feed-forward; APC: PID integral and derivative state). */
void cr_std_reset(cr_std *c);
void cr_apc_reset(cr_apc *c);

/* One control cycle at time t (s; reserved for the supervisor, unused by the laws). info may
 * be NULL. See the block above for inputs, outputs and statuses. */
cr_status cr_std_step(cr_std *c, double t, const double y_tar[], const double phi[], const double f_meas[],
                      double omega_out[], cr_ctl_info *info);
cr_status cr_apc_step(cr_apc *c, double t, const double y_tar[], double eta, const double phi[],
                      const double f_meas[], double omega_out[], cr_ctl_info *info);

/* =========================================================================================
 * SUPERVISOR (cr_supervise.c): the per-cycle plausibility checks of the measurements.
 *
 * Same semantics as the Python reference src/cablerobot/control/supervision.py (Supervisor.
 * encoders / drives / forces with _physical_jumps and _losses / wrench, SupervisorOptions) and
 * its kernels control/_kernels.py (check_forces, check_encoders, drive_check, loss_check,
 * wrench_check); checked cycle by cycle in tests/test_c_supervise.py. No logging and no strings
 * in the cycle: each call returns a bit mask of FINDINGS (CR_SUP_EV_*, one bit per kind of
 * Python ControlEvent raised in that call) and writes per-cable flags; cr_finding_text(bit)
 * gives the English text for the host's log (cable i is "cable i+1" there).
 *
 * Per cycle the HOST calls, in this order (as StdController/ApcController._sanitise does):
 *   1. cr_sup_measure(s, t, phi_raw, omega_prev, f_raw, phi_out, f_out, flags)
 *        phi_raw[m] rad raw encoder angles, omega_prev[m] rad/s the previous cycle's speed
 *        command after the clip (0 before the first), f_raw[m] N raw force readings.
 *        Runs the encoder check (a jump > encoder_speed_factor max(speed_max) dt or a non-finite
 *        reading: phi_out[i] = phi_out,prev[i] + omega_prev[i] dt, the prediction, until the
 *        reading is within encoder_tolerance of it or encoder_timeout has passed), the drive
 *        check (from the second call on), the force check (non-finite, range, jump, frozen;
 *        a flagged sensor is excluded, LATCHED: f_out[i] = its last plausible reading) and, with
 *        detect_loss, the cable-loss check (f_out[i] = 0 for a lost cable, latched).
 *        phi_out and f_out are always finite: use them in the laws, never the raw readings.
 *   2. the control laws with phi_out, f_out; then
 *      cr_sup_wrench(s, t, w_obs) with the observed wrench A^T(y_tar) f_out (its first
 *      min(n, 3) entries are the force part compared with its low-pass).
 *   3. with detect_loss: set s->loss_armed for the NEXT cycle: 1 while the preload plan is
 *      feasible, 0 when it is infeasible or in the STD fallback (as ApcController.step sets
 *      Supervisor.loss_armed). A fresh low reading counts towards a loss only while armed, or
 *      when it fell by more than max_force_step in one cycle (a snapped cable, not a slack one).
 *
 * flags[i] (per cable, this cycle): CR_SUP_F_* = the force check's bits (after clearing jumps
 *   judged physical: several forces moving at once, a wrench anomaly, or within 50 ms of such an
 *   event), CR_SUP_E_JUMP = the encoder check flagged the raw reading, plus the CR_SUP_EV_* bits
 *   of the findings raised for that cable this cycle.
 * State the host reads (0/1 per cable, latched until cr_sup_reset): s->sensor_ok (0 = sensor
 *   excluded), s->cable_ok (0 = cable lost), s->encoder_ok (0 while the prediction replaces the
 *   reading), s->drive_saturated, s->wrench_anomaly, s->changed (set on a sensor fault, cable
 *   loss or drive saturation; the host clears it after reacting).
 *
 * WHAT THE HOST MUST DO WITH IT when s->changed is set (sensor fault, cable loss, drive
 * saturation): APC: call cr_apc_react (section REACTIONS below) before cr_apc_step of the same
 * cycle, then clear s->changed; it takes the sensor out of the force loop, re-plans on the
 * remaining cables (STD fallback without redundancy or without a sensor) and caps f_max of a
 * saturated drive. STD has nothing to react with (as StdController): it only logs the findings
 * (s->changed may be left set or cleared; nothing in the core reads it but cr_apc_react).
 * Encoder and wrench findings need no reaction (phi_out already uses the prediction; the wrench
 * anomaly only feeds the jump judgement and the log). Passing f_out and phi_out (not the raw
 * readings) to the laws is required in every case.
 *
 * Memory: size = cr_sup_size(m); cr_sup_init(&s, mem, size, m, dt, speed_max, &opts, detect_loss)
 * copies speed_max; fill opts with cr_sup_options_default (SupervisorOptions()) and, for a robot
 * with other force limits, cr_sup_options_for_robot (SupervisorOptions.for_robot). Returns
 * CR_OK, or CR_INVALID_ARGUMENT (bad m/dt/speed_max, too little memory, an option out of the
 * range SupervisorOptions.__post_init__ accepts, NULL pointers). The cycle calls return the
 * findings (>= 0), or -1 for a NULL pointer, an uninitialised struct, a non-finite omega_prev
 * (cr_sup_measure) or a non-finite w (cr_sup_wrench); nothing changed then.
 * ========================================================================================= */

/* per-cable flag bits written by the check (flags[i]) */
#define CR_SUP_F_NONFINITE 1 /* force reading non-finite */
#define CR_SUP_F_RANGE 2     /* force reading outside [force_low, force_high] */
#define CR_SUP_F_JUMP 4      /* force reading jumped more than max_force_step (not physical) */
#define CR_SUP_F_FROZEN 8    /* the same reading freeze_cycles times in a row */
#define CR_SUP_E_JUMP 16     /* encoder reading non-finite or moved more than possible */
#define CR_SUP_E_RANGE 32    /* encoder reading judged on its own: non-finite or outside
                                [encoder_low, encoder_high] */
#define CR_SUP_E_TARGET 64   /* encoder reading judged on its own: farther than
                                encoder_trust_tolerance from the target angle */
/* findings (returned masks; also set in flags[i] for the cable concerned) */
#define CR_SUP_EV_SENSOR_FAULT 256         /* "sensor_fault": sensor excluded (latched) */
#define CR_SUP_EV_CABLE_LOSS 512           /* "cable_loss": cable lost (latched, detect_loss) */
#define CR_SUP_EV_ENCODER_GLITCH 1024      /* "encoder_glitch": prediction replaces the reading */
#define CR_SUP_EV_ENCODER_RECOVERED 2048   /* "encoder_recovered" */
#define CR_SUP_EV_ENCODER_REREFERENCED 4096 /* "encoder_rereferenced": accepted after the timeout */
#define CR_SUP_EV_DRIVE_SATURATION 8192    /* "drive_saturation": drive does not follow (latched) */
#define CR_SUP_EV_WRENCH_ANOMALY 16384     /* "wrench_anomaly" (no cable) */
#define CR_SUP_EV_WRENCH_NORMAL 32768      /* "wrench_normal" (no cable) */
#define CR_SUP_EV_CLOCK_FAULT 65536        /* "clock_fault": t not finite or before the last cycle's
                                              (no cable; once per stretch of such cycles) */
#define CR_SUP_EV_ENCODER_UNTRUSTED 131072 /* "encoder_untrusted": reading not plausible on its own
                                              while holding (once per cable and hold) */
#define CR_SUP_EV_ENCODER_TRUSTED 262144   /* "encoder_trusted": every encoder plausible, the hold
                                              ends (for each cable named untrusted in it) */
#define CR_SUP_MAX_LOSS_CYCLES 1000000000L /* cap of round(loss_time / dt) */
/* per-cable buffers of a supervisor (cr_sup_size): doubles, longs, ints; a host that sizes its
 * memory for any target uses CR_SUP_WORDS_PER_CABLE * m + 1 doubles (a long and an int <= 8 bytes) */
#define CR_SUP_DOUBLES_PER_CABLE 11
#define CR_SUP_LONGS_PER_CABLE 2
#define CR_SUP_INTS_PER_CABLE 8
#define CR_SUP_WORDS_PER_CABLE (CR_SUP_DOUBLES_PER_CABLE + CR_SUP_LONGS_PER_CABLE + CR_SUP_INTS_PER_CABLE)
#define CR_SUP_MAGIC 0x43524333            /* "CRC3" */

/* Thresholds, SI units; the fields and defaults of SupervisorOptions. */
typedef struct cr_sup_options {
    int enabled;                 /* 0: no checks (non-finite values are still held) [1] */
    double force_low;            /* N [-20] */
    double force_high;           /* N [2000] */
    double max_force_step;       /* N per cycle [30] */
    int freeze_cycles;           /* identical readings in a row, >= 2 [50] */
    double loss_force;           /* N, in [0, force_high) [15] */
    double loss_time;            /* s [0.03] */
    double encoder_speed_factor; /* 1 [1.5] */
    double encoder_tolerance;    /* rad [0.2] */
    double encoder_timeout;      /* s [0.5] */
    double drive_speed_error;    /* rad/s [10] */
    double drive_time;           /* s, low-pass of the speed error [0.05] */
    double drive_force_margin;   /* 1, in (0, 1] [0.9] (used by the reaction, not the checks) */
    double wrench_time_constant; /* s [0.3] */
    double wrench_threshold;     /* N [120] */
    double encoder_low;          /* rad, plausible encoder range [-inf] */
    double encoder_high;         /* rad [+inf] */
    double encoder_trust_tolerance; /* rad, > 0 (+inf: not compared), how far a reading being
                                       validated may lie from the target angle [5] */
    double hold_deceleration;    /* rad/s^2, > 0: the safe response decelerates each command by at
                                    most hold_deceleration dt per cycle (+inf: zero speed) [+inf] */
} cr_sup_options;

/* Supervisor state. Fields read-only for the host except loss_armed and changed. */
typedef struct cr_supervisor {
    int initialised;          /* CR_SUP_MAGIC after init */
    int m, detect_loss;
    double dt;                /* s */
    cr_sup_options o;
    double max_step;          /* rad, encoder_speed_factor max(speed_max) dt */
    double a_drive, a_wrench; /* 1, low-pass coefficients dt / (dt + T) */
    long loss_need;           /* cycles, max(1, round(loss_time / dt)) (half to even) */
    int loss_armed;           /* host sets it each cycle (see above) [1] */
    int changed;              /* set by a sensor fault, cable loss, drive saturation; host clears */
    int wrench_anomaly;       /* 0/1 */
    int n_excluded;           /* sensors excluded so far */
    int n_glitch;             /* encoders currently replaced by their prediction */
    int have_f, have_phi_prev, have_w, quiet;
    int holding;              /* 1 while the encoders are not validated: the cycle commands the safe
                                 response (1 after init, reset, cr_sup_revalidate, a refused
                                 re-reference; 0 once every reading is plausible on its own) */
    int clock_bad;            /* 1 if the last cr_sup_clock refused its t */
    int have_target;          /* phi_target set for the next cr_sup_measure (cr_sup_set_target) */
    double t_last;            /* s, time of the last trusted cycle (-inf before the first) */
    double turbulent_until;   /* s, jumps count as physical until then */
    double w_ref[3];          /* N, low-pass of the observed force part */
    double *speed_max;        /* (m,), rad/s */
    double *f_prev;           /* (m,), N, last finite reading (check_forces) */
    double *f_before;         /* (m,), N, f_prev before this cycle's check */
    double *f_good;           /* (m,), N, last plausible reading */
    double *f_loss_prev;      /* (m,), N, previous raw reading (loss rule) */
    double *phi_raw_prev;     /* (m,), rad, previous raw encoder reading */
    double *phi_out;          /* (m,), rad, previous checked angles */
    double *phi_prev;         /* (m,), rad, checked angles of the previous cycle (drive check) */
    double *glitch_since;     /* (m,), s */
    double *speed_err;        /* (m,), rad/s, low-pass of command - encoder speed */
    double *phi_target;       /* (m,), rad, target angles of the cycle (cr_sup_set_target) */
    long *same;               /* (m,), identical readings in a row (saturates) */
    long *low;                /* (m,), cycles of a low reading */
    int *fflags;              /* (m,), CR_SUP_F_* of the last force check */
    int *eflags;              /* (m,), 1 if the last encoder check flagged the reading */
    int *sensor_ok, *cable_ok, *encoder_ok, *drive_saturated, *suspect; /* (m,), 0/1 */
    int *distrusted;          /* (m,), 0/1: named in an encoder_untrusted finding of this hold */
} cr_supervisor;

/* SupervisorOptions() defaults. */
void cr_sup_options_default(cr_sup_options *o);

/* SupervisorOptions.for_robot: scale force_low, force_high, max_force_step, wrench_threshold by
 * max(1, f_max_max / 700 N); loss_force = min(15 N, max(0, 0.3 planned_f_min_min)). o must hold
 * the defaults (as for_robot starts from them). */
void cr_sup_options_for_robot(cr_sup_options *o, double f_max_max, double planned_f_min_min);

/* Bytes a supervisor for m cables needs (0 if m is out of 1 .. CR_MAX_CABLES). */
size_t cr_sup_size(int m);

/* Validate, copy speed_max (m,) rad/s (> 0, +inf allowed) and the options, carve the buffers. */
cr_status cr_sup_init(cr_supervisor *s, void *mem, size_t mem_size, int m, double dt, const double speed_max[],
                      const cr_sup_options *o, int detect_loss);

/* Forget every state (as a new Supervisor): latches cleared, loss_armed = 1, holding = 1. */
void cr_sup_reset(cr_supervisor *s);

/* THE SAFETY FLOOR (also with enabled = 0; as Supervisor.clock / revalidate / hold in Python).
 * cr_sup_clock: call first in a cycle. t is trusted if finite and >= the last trusted t (the same t
 *   again is a dwell); else s->clock_bad = 1 and the cycle must command the safe response and run
 *   nothing else. Returns CR_SUP_EV_CLOCK_FAULT for the first refused t of a stretch, else 0; -1 for
 *   bad arguments.
 * cr_sup_set_target: the target motor angles (m,) rad of this cycle's reference, for the next
 *   cr_sup_measure; needed while s->holding or s->n_glitch > 0 (without it a reading being
 *   validated is judged by finiteness and range only).
 * cr_sup_measure while s->holding: every reading is judged on its own (finite, in
 *   [encoder_low, encoder_high], within encoder_trust_tolerance of its target); all plausible:
 *   holding = 0 (CR_SUP_EV_ENCODER_TRUSTED for the cables named before), the readings are used
 *   from this cycle on; else the hold goes on (CR_SUP_EV_ENCODER_UNTRUSTED, flags CR_SUP_E_RANGE /
 *   CR_SUP_E_TARGET, for each cable failing for the first time in this hold). A glitching encoder
 *   whose timeout ends with a reading that fails the same check starts a hold.
 * cr_sup_revalidate: validate every encoder again before the next command (controller reset).
 * cr_sup_hold: the safe response: omega_out[i] = omega_prev[i] moved towards 0 by at most
 *   hold_deceleration dt (omega_out may alias omega_prev). */
int cr_sup_clock(cr_supervisor *s, double t);
cr_status cr_sup_set_target(cr_supervisor *s, const double phi_target[]);
void cr_sup_revalidate(cr_supervisor *s);
void cr_sup_hold(const cr_supervisor *s, const double omega_prev[], double omega_out[]);

/* Step 1 of a cycle (see above). flags (m,) may be NULL. Returns the findings or -1.
 * phi_out and f_out must not overlap the inputs (the loss check reads f_raw after f_out is written). */
int cr_sup_measure(cr_supervisor *s, double t, const double phi_raw[], const double omega_prev[],
                   const double f_raw[], double phi_out[], double f_out[], int flags[]);

/* Step 2: the observed wrench w (nw entries, nw >= 1; the first min(nw, 3) are used). Returns
 * CR_SUP_EV_WRENCH_ANOMALY / CR_SUP_EV_WRENCH_NORMAL / 0, or -1. */
int cr_sup_wrench(cr_supervisor *s, double t, const double w[], int nw);

/* A constant English text for ONE finding or flag bit (e.g. "force sensor excluded ..."); for an
 * unknown value "unknown finding"; never NULL. */
const char *cr_finding_text(int bit);

/* =========================================================================================
 * REACTIONS (cr_control.c): what APC does with the supervisor's findings.
 *
 * Port of ApcController._react (src/cablerobot/control/controllers.py). Call it once after
 * cr_sup_measure when s->changed is set, BEFORE cr_apc_step of that cycle, then clear
 * s->changed (the supervisor is read, not written):
 *     found = cr_sup_measure(s, t, phi_raw, c->std.omega, f_raw, phi, f, flags);
 *     if (s->changed) { cr_apc_react(c, s, t, &ri); s->changed = 0; }   (log ri's events)
 *     st = cr_apc_step(c, t, y_tar, eta, phi, f, omega, &ci);
 *     cr_sup_wrench(s, t, c->std.w_obs, c->std.n);
 *     s->loss_armed = c->std_mode ? 0 : ci.feasible;
 * In this order (as Python):
 *   1. drive saturation: each cable i with s->drive_saturated[i] whose f_max_eff[i] still equals
 *      f_max[i] gets cap = max(f_min[i] + 1 N, min(f_max[i], drive_force_margin * f_good[i]))
 *      (f_good: its last plausible reading); only if cap < f_max[i]: f_max_eff[i] = cap,
 *      event CR_REACT_EV_FORCE_LIMIT_REDUCED ("force_limit_reduced", bit i of ri.reduced);
 *   2. cable loss: plan = s->cable_ok; if it changed (or k differs from its count): with
 *      count <= n no redundancy is left: STD fallback (CR_REACT_EV_FALLBACK_STD, reason
 *      CR_REACT_NO_REDUNDANCY; once); else CR_REACT_EV_REPLAN ("replan", ri.lost = the cables
 *      that left the plan, ri.k = cables planned, redundancy ri.k - n);
 *   3. unless in STD mode: re-plan on the planned cables (k, idx, the planning limits
 *      [f_min + margin, max(f_max_eff - margin, f_min + margin + 1 N)], the k-cable workspace
 *      when k < m) and f_tar = 0 for the cables out of the plan;
 *   4. loop = plan AND s->sensor_ok; unless in STD mode, an empty loop is the STD fallback
 *      (reason CR_REACT_NO_SENSOR); in STD mode loop = 0 for every cable.
 * The reactions are latched: only cr_apc_init undoes them (cr_apc_reset does not).
 *
 * What cr_apc_step does with them:
 *   - f_ref = eta f_max_eff + (1 - eta) f_min; the preload is solved for w_obs on the k planned
 *     cables only (the sub-matrix of A^T's planned columns, rho_k = k - n, same solver); f_tar of
 *     a planned cable is clamped into [f_min, f_max_eff]; unplanned cables keep f_tar = 0;
 *   - the force PID runs only for cables in the loop (others: u = 0, PID state frozen); the
 *     integral of a planned cable outside the loop is set to 0, then the planned cables' integral
 *     is projected/leaked with the k-cable nullspace basis; unplanned entries stay untouched;
 *   - a cable outside the loop keeps its position command (omega = omega_q);
 *   - std_mode: only the position law (as cr_std_step): no preload, no PID, f_tar unchanged,
 *     return CR_OK with info.feasible = 0 and info.preload = CR_OK (so loss_armed = 0).
 * ========================================================================================= */
#define CR_REACT_EV_FORCE_LIMIT_REDUCED 1 /* "force_limit_reduced": f_max capped (ri.reduced) */
#define CR_REACT_EV_REPLAN 2              /* "replan": preload re-planned on ri.k cables */
#define CR_REACT_EV_FALLBACK_STD 4        /* "fallback_std": APC fell back to STD (ri.fallback) */
#define CR_REACT_NO_REDUNDANCY 1          /* ri.fallback: k <= n cables left */
#define CR_REACT_NO_SENSOR 2              /* ri.fallback: no plausible force sensor left */

/* What one cr_apc_react call did. Cable masks: bit i = row i (m <= 32 fits an unsigned long). */
typedef struct cr_react_info {
    int events;            /* CR_REACT_EV_* raised by this call (0: nothing changed) */
    unsigned long reduced; /* cables whose f_max was capped by this call */
    unsigned long lost;    /* cables that left the plan in this call (with REPLAN / FALLBACK_STD) */
    int k;                 /* cables planned after the call */
    int fallback;          /* CR_REACT_NO_* with CR_REACT_EV_FALLBACK_STD, else 0 */
} cr_react_info;

/* Apply the supervisor's state to the APC controller (see above). t (s) is the cycle time
 * (unused; for the host's log). out may be NULL. Returns CR_OK, or CR_INVALID_ARGUMENT (NULL
 * c or s, an uninitialised controller or supervisor, s->m != m): nothing changed then. */
cr_status cr_apc_react(cr_apc *c, const cr_supervisor *s, double t, cr_react_info *out);

/* A constant English text for ONE CR_REACT_EV_* bit ("replan", ...); never NULL. */
const char *cr_react_text(int event);

/* =========================================================================================
 * CYCLE (cr_cycle.c): ONE call per control cycle.
 *
 * SAFETY CONTRACT: for every input (non-finite, out of range, stale, jumping, the first cycle,
 * after a reset), a call that gets initialised structs and non-NULL buffers writes omega_out with
 * finite commands within +-speed_max. Where the inputs cannot be trusted, omega_out is the SAFE
 * RESPONSE (cr_sup_hold: zero speed, or a bounded deceleration from the last command with
 * hold_deceleration < inf) and the laws' state does not advance:
 *   - t not finite or before the last trusted cycle's (CR_SUP_EV_CLOCK_FAULT; nothing else runs);
 *   - encoders not validated (s->holding: first cycle, cr_sup_revalidate, a refused re-reference):
 *     the supervisor's checks run, the law does not, until every reading is plausible on its own
 *     (CR_SUP_EV_ENCODER_UNTRUSTED / _TRUSTED name the cables);
 *   - an invalid target pose or eta (CR_CYCLE_STATUS, info.status / info.cable name it).
 * Such a cycle's return value has CR_CYCLE_HOLD (committed) or is CR_CYCLE_STATUS(_LOG).
 *
 * THREADS: a cycle struct, its controller and its supervisor are one robot's state: call them from
 * one thread at a time (no locks inside). Separate sets (one per robot or per thread) share nothing
 * and may run in parallel; the robot data passed to init is copied.
 *
 * cr_apc_cycle = cr_sup_measure (omega_prev = the controller's last command) -> (s->changed)
 * cr_apc_react, s->changed = 0 (cy->react: its events) -> cr_apc_step on the checked readings ->
 * cr_sup_wrench (w_obs; cy->wrench_d = the distance it compared, for the host's log text) ->
 * sup->loss_armed = std_mode ? 0 : info.feasible.
 * cr_std_cycle = cr_sup_measure -> cr_std_step -> cr_sup_wrench (STD has no reactions: the host
 * only logs the findings; s->changed is left set, as the Python StdController leaves it).
 * Every cycle is committed, whatever the supervisor finds and whatever the preload status
 * (CR_OK, CR_INFEASIBLE, CR_ITERATION_CAP, CR_SINGULAR: cy->info.preload, info.feasible). The
 * findings of measure and wrench are in cy->findings (the per-cable bits in cy->flags); the host
 * logs them and cy->react's events in this order: encoder (per cable: glitch, recovered,
 * re-referenced with cy->enc_offset), drive saturation, sensor fault, cable loss, wrench, then the
 * reactions (force limit reduced, replan, fallback); the safety floor's findings (clock,
 * untrusted / trusted encoders) come first.
 * Returns a value >= 0 when the cycle is committed (omega_out written, cy->info and the state
 * updated): 0 when there is nothing to do for the host, else a mask of CR_CYCLE_LOG (findings or
 * reactions to log), CR_CYCLE_FLAGGED (APC: the preload was flagged infeasible, info.feasible =
 * 0), CR_CYCLE_STD_MODE (APC runs as STD: no preload this cycle) and CR_CYCLE_HOLD (the safe
 * response was commanded: clock fault or encoders not validated; the law did not run, cy->info
 * is stale). A negative value when the law refused the cycle: CR_CYCLE_STATUS (a CR_POSE_*
 * status or CR_INVALID_ARGUMENT of the target pose / eta, cy->info.status / info.cable name it:
 * the supervisor has checked this cycle's readings, APC reacted, the laws' state is untouched and
 * omega_out is the SAFE RESPONSE; the Python reference raises PoseError there),
 * CR_CYCLE_STATUS_LOG (the same, with findings or reactions to log), CR_CYCLE_ERROR (a
 * supervisor or reaction call failed: never expected with initialised structs; omega_out is the
 * safe response), or -1 for bad arguments (NULL pointers, uninitialised structs: nothing done).
 * ========================================================================================= */
#define CR_CYCLE_LOG 1
#define CR_CYCLE_FLAGGED 2
#define CR_CYCLE_STD_MODE 4
#define CR_CYCLE_HOLD 8
#define CR_CYCLE_STATUS (-2)
#define CR_CYCLE_STATUS_LOG (-3)
#define CR_CYCLE_ERROR (-4)

typedef struct cr_cycle {
    cr_apc *apc;          /* APC controller, or NULL for STD */
    cr_std *std;          /* STD controller (ignored when apc is set) */
    cr_supervisor *sup;   /* the supervisor */
    double *phi;          /* (m,) scratch: checked angles, rad */
    double *f;            /* (m,) scratch: checked forces, N */
    int *flags;           /* (m,) scratch: supervisor flags */
    int findings;         /* out: findings of the last call */
    cr_ctl_info info;     /* out: step diagnostics of the last call */
    cr_react_info react;  /* out (APC): what cr_apc_react did in the last call (events 0: nothing) */
    double wrench_d;      /* out: N, distance of w_obs from the wrench low-pass (before it) */
    double enc_offset[CR_MAX_CABLES]; /* out: rad, for a cable flagged CR_SUP_EV_ENCODER_REREFERENCED
                                         in the last call: its accepted reading minus the prediction
                                         phi_prev + omega_prev dt (other entries: stale) */
    /* the host's reference, for cr_apc_cycle_ref / cr_std_cycle_ref (optional; set once) */
    const double *ref_poses; /* (ref_count, pose_size) target poses on a grid t_k = ref_t0 + k ref_dt */
    const double *ref_etas;  /* (ref_count,) eta (APC) */
    int ref_count;
    double ref_t0, ref_dt;   /* s */
    int ref_k;               /* out: the sample the last *_cycle_ref call used */
} cr_cycle;

int cr_apc_cycle(cr_cycle *cy, double t, const double y_tar[], double eta, const double phi_raw[],
                 const double f_raw[], double omega_out[]);
int cr_std_cycle(cr_cycle *cy, double t, const double y_tar[], const double phi_raw[], const double f_raw[],
                 double omega_out[]);

/* The same with the target pose and eta sampled from the reference in cy (the sample nearest t,
 * index round((t - ref_t0) / ref_dt) half to even, clamped to [0, ref_count - 1], as the Python
 * SampledReference.target; cy->ref_k tells which; a non-finite t keeps the last sample, and the
 * cycle's clock check holds). -1 without a reference. */
int cr_apc_cycle_ref(cr_cycle *cy, double t, const double phi_raw[], const double f_raw[], double omega_out[]);
int cr_std_cycle_ref(cr_cycle *cy, double t, const double phi_raw[], const double f_raw[], double omega_out[]);

#ifdef __cplusplus
}
#endif

#endif /* CR_CORE_H */
