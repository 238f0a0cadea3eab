/* cr_sim.h - the simulated robot ("plant") and the encoder forward kinematics of the closed loop.
 *
 * Port of simulation/_plant_kernel.py (evaluate, rk4_advance) and control/_kernels.py
 * (fk_gauss_newton with its pulley geometry), plus the per-cycle work of
 * simulation/runner.py's loop: sensors (cr_plant_sense), one plant cycle (cr_plant_cycle) and
 * log rows (cr_sim_log_sample). Same state layout, same parameter arrays, same
 * results (to rounding) as the Python reference; used by cablerobot.simulation.Plant and the
 * closed-loop runner when the compiled core is available. C99, no heap, no globals, every loop
 * bounded by m <= CR_MAX_CABLES, CR_SIM_MAX_SUBSTEPS or CR_SIM_MAX_FK_ITER.
 *
 * State x (CR_SIM_NX(m) = 19 + 3 m doubles, world frame, SI):
 *   x[0:3] platform origin r (m); x[3:7] unit quaternion (w, x, y, z); x[7:10] velocity (m/s);
 *   x[10:13] angular velocity (rad/s, world); x[13:13+m] motor angles phi (rad, grow when paying
 *   out); x[13+m:13+2m] motor speeds (rad/s); x[13+2m:13+3m] PI integral states of the drives
 *   (N m); x[13+3m:16+3m] hanging object position (m); x[16+3m:19+3m] its velocity (m/s).
 * Per-cable parameters cp (m, CR_SIM_NCP) row-major: a (3), b (3), r_p, R_D, i_G, l_0, EA, d,
 *   J_m, tau_max, omega_max (m, m, m, m, 1, m, N, N s/m, kg m^2, N m, rad/s).
 * Pulley frames RA (m, 3, 3) row-major. Scalars sp (CR_SIM_NSP), indices CR_SP_* below.
 *
 * Return codes of cr_sim_evaluate / cr_sim_rk4_advance (as the Python kernels):
 *   -1 (CR_SIM_OK) every cable valid; 0 .. m-1 the 0-based row of the first cable whose pulley
 *   geometry is undefined (platform anchor inside its pulley or on the swivel axis); m the state
 *   became non-finite (rk4 only); CR_SIM_BAD_ARGUMENT (-2): m, n_sub or dt out of range, or a
 *   NULL pointer (nothing written).
 */
#ifndef CR_SIM_H
#define CR_SIM_H

#include "cr_core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CR_SIM_NCP 15             /* columns of cp */
#define CR_SIM_NSP 38             /* entries of sp */
#define CR_SIM_NX(m) (19 + 3 * (m)) /* state length */
#define CR_SIM_MAX_SUBSTEPS 100000 /* cap of n_sub per rk4 call */
#define CR_SIM_MAX_FK_ITER 1000    /* cap of the Gauss-Newton iterations of cr_sim_fk */
#define CR_SIM_OK (-1)
#define CR_SIM_BAD_ARGUMENT (-2)

/* indices into sp (same as simulation/_plant_kernel.py SP) */
#define CR_SP_M_BODY 0          /* kg: mass integrated (platform, + object in rigid mode) */
#define CR_SP_C_BODY 1          /* 3, m: its cog, platform coordinates */
#define CR_SP_I_BODY 4          /* 9, kg m^2: inertia about that cog, platform coordinates */
#define CR_SP_GRAVITY 13        /* 3, m/s^2 */
#define CR_SP_M_OBJ 16          /* kg */
#define CR_SP_HOOK_LENGTH 17    /* m */
#define CR_SP_HOOK_STIFFNESS 18 /* N/m */
#define CR_SP_HOOK_DAMPING 19   /* N s/m */
#define CR_SP_SWING_DAMPING 20  /* N s/m */
#define CR_SP_HOOK_POINT 21     /* 3, m, platform coordinates */
#define CR_SP_MODE 24           /* 0 no object, 1 rigid object, 2 pendulum */
#define CR_SP_KP_VELOCITY 25    /* N m s/rad */
#define CR_SP_KI_VELOCITY 26    /* N m/rad */
#define CR_SP_LOCKED 27         /* 1: drives locked */
#define CR_SP_FRICTION 28       /* 1: relative guidance friction */
#define CR_SP_FRICTION_SPEED 29 /* m/s */
#define CR_SP_C_OBJ 30          /* 3, m: object cog, platform coordinates (rigid mode) */
#define CR_SP_TABLE_DAMPING 33  /* N s/m */
#define CR_SP_M_PLATFORM 34     /* kg */
#define CR_SP_C_PLATFORM 35     /* 3, m */

/* Bytes of caller-owned work memory for cr_sim_evaluate / cr_sim_rk4_advance with m cables
 * (0 if m is out of [1, CR_MAX_CABLES]); any alignment of a double suffices. */
size_t cr_sim_work_size(int m);

/* Right-hand side dx = f(x) (CR_SIM_NX(m)) and the cable quantities at state x: f_plat (N, at
 * the platform), f_winch (N, at the winch after guidance friction), tau (N m, motor torque), ldot
 * (m/s, geometric length rate), each (m,). omc (m,) motor speed commands (rad/s, used as given),
 * s_load in [0, 1] share of the object's weight on the hook, jam (3,) extra force on the object
 * (N, world). work: cr_sim_work_size(m) bytes. Returns CR_SIM_OK or a cable row (see above). */
int cr_sim_evaluate(int m, const double x[], const double omc[], double s_load, const double jam[],
                    const double cp[], const double RA[], const double sp[], double dx[], double f_plat[],
                    double f_winch[], double tau[], double ldot[], void *work);

/* Advance x in place by n_sub classical RK4 steps of dt seconds, motor commands held. omc is
 * clipped in place on entry to [-omega_max, omega_max] (a non-finite command counts as 0); the
 * load share and the jam force are interpolated linearly from s0 / jam0 to s1 / jam1 over the
 * n_sub steps; the quaternion is normalised after each step. On return f_plat, f_winch, tau, ldot
 * hold the values at the final state. Returns CR_SIM_OK, a cable row, m (diverged) or
 * CR_SIM_BAD_ARGUMENT. */
int cr_sim_rk4_advance(int m, double x[], double omc[], double s0, double s1, const double jam0[],
                       const double jam1[], const double cp[], const double RA[], const double sp[], double dt,
                       int n_sub, double f_plat[], double f_winch[], double tau[], double ldot[], void *work);

/* One plant: pointers to its arrays (all owned by the caller and kept alive), so that a cycle is
 * one call with few arguments. */
typedef struct cr_plant {
    int m;
    double *x;        /* (CR_SIM_NX(m),) state */
    double *omc;      /* (m,) motor commands (clipped in place by cr_plant_advance) */
    double *jam0;     /* (3,) jam force at the start of the interval */
    double *jam1;     /* (3,) at the end */
    const double *cp; /* (m, CR_SIM_NCP) */
    const double *RA; /* (m, 3, 3) */
    const double *sp; /* (CR_SIM_NSP,) */
    double *f_plat, *f_winch, *tau, *ldot; /* (m,) outputs */
    double *dx;       /* (CR_SIM_NX(m),) right-hand side of cr_plant_evaluate */
    void *work;       /* cr_sim_work_size(m) bytes */
} cr_plant;

/* cr_sim_rk4_advance on the plant's arrays. */
int cr_plant_advance(const cr_plant *p, double s0, double s1, double dt, int n_sub);
/* One cycle of the closed loop: copy the command omega (m,) into p->omc, set the jam forces to
 * p->jam0 = (0, 0, jz0), p->jam1 = (0, 0, jz1) (N, world; a pull on the object along z) and advance
 * (cr_plant_advance). */
int cr_plant_cycle(const cr_plant *p, const double omega[], double s0, double s1, double jz0, double jz1,
                   double dt, int n_sub);
/* cr_sim_evaluate on the plant's arrays (dx into p->dx), with jam = p->jam1. */
int cr_plant_evaluate(const cr_plant *p, double s_load);

/* Sensors of the closed loop: quantised encoders enc_i = q rint(phi_i / q) (rint: round half to
 * even, as numpy.round; computed as rint(phi_i * inv_q) * q) and winch force readings
 * fmeas_i = (f_winch_i + bias_i) + noise_i. Returns 0, or CR_SIM_BAD_ARGUMENT. */
int cr_plant_sense(const cr_plant *p, double q, double inv_q, const double bias[], const double noise[],
                   double enc[], double fmeas[]);

/* Bytes of work memory of cr_sim_fk with m cables (0 if m out of range). */
size_t cr_sim_fk_work_size(int m);

/* Forward kinematics by Gauss-Newton from the warm start guess (6,) (port of
 * control/_kernels.py::fk_gauss_newton, spatial robot, pulley model): minimises
 * |l(y) - lengths| with the Jacobian -A E for at most `iterations` (<= CR_SIM_MAX_FK_ITER) steps or
 * until max |step| < tol. a, b (m, 3), RA (m, 3, 3), rp (m,) the robot. Writes the pose into out
 * (6,) and the largest length residual (m) into *residual (inf if the geometry became invalid, as
 * Python). Returns 0, or CR_SIM_BAD_ARGUMENT (nothing written). */
int cr_sim_fk(int m, const double lengths[], const double guess[], const double a[], const double b[],
              const double RA[], const double rp[], int iterations, double tol, double out[],
              double *residual, void *work);

/* The closed loop's per-cycle plant work as two calls with few arguments (see
 * simulation/runner.py): cr_loop_sense reads the sensors with noise row `row`; cr_loop_cycle runs
 * one plant cycle (cr_plant_cycle with the loop's omega, dt, n_sub), moves to the next row and, if
 * sense_after, reads the sensors for it (the next cycle then needs no cr_loop_sense). */
typedef struct cr_sim_loop {
    const cr_plant *plant;
    const double *omega;   /* (m,) the controller's command buffer (rad/s) */
    double dt;             /* s, RK4 sub-step */
    int n_sub;             /* sub-steps per cycle */
    double q, inv_q;       /* encoder quantum (rad) and its inverse */
    const double *bias;    /* (m,) force sensor bias (N) */
    const double *noise;   /* (n_noise, m) force sensor noise per cycle (N) */
    int n_noise;           /* rows of noise */
    int row;               /* the current cycle (noise row) */
    int sense_after;       /* 1: cr_loop_cycle reads the sensors of the next cycle */
    double *enc;           /* (m,) out: encoder angles (rad) */
    double *fmeas;         /* (m,) out: force readings (N) */
} cr_sim_loop;

/* cr_plant_sense with noise row lp->row; 0, or CR_SIM_BAD_ARGUMENT (row out of range, NULL). */
int cr_loop_sense(const cr_sim_loop *lp);
/* cr_plant_cycle(plant, omega, s0, s1, jz0, jz1, dt, n_sub), then row += 1 and, if sense_after and
 * the row exists, cr_loop_sense. Returns the code of cr_plant_cycle. */
int cr_loop_cycle(cr_sim_loop *lp, double s0, double s1, double jz0, double jz1);

/* Logging of the closed loop (the runner's SimulationLog rows written by the core). All arrays
 * are caller-owned, row-major (n_rows, k). One call writes row `row` and advances it. */
typedef struct cr_sim_log {
    int m;
    int n_rows;            /* rows of every log array */
    int row;               /* next row to write (0 .. n_rows - 1) */
    double *true_pose;     /* (n_rows, 6) pose [x y z alpha beta gamma] of the plant's state */
    double *encoder_pose;  /* (n_rows, 6) forward kinematics of the encoder angles */
    double *forces_true;   /* (n_rows, m) f_plat */
    double *forces_measured; /* (n_rows, m) copy of fmeas */
    double *motor_angles;  /* (n_rows, m) copy of enc */
    double *omega_cmd;     /* (n_rows, m) copy of `omega` (or of the plant's omc if NULL) */
    double *motor_torques; /* (n_rows, m) tau */
    const double *enc;     /* (m,) encoder angles of the cycle (rad) */
    const double *fmeas;   /* (m,) force readings of the cycle (N) */
    const double *omega;   /* (m,) the cycle's motor command (rad/s) or NULL (then p->omc) */
    const double *l0;      /* (m,) length offsets of the controller's model (m) */
    const double *c_len;   /* (m,) R_D / i_G (m/rad): lengths = l0 + c_len enc */
    const double *a, *b, *RA, *rp; /* controller's model for cr_sim_fk */
    double *fk_pose;       /* (6,) warm start of the FK, updated to each result */
    double *fk_lengths;    /* (m,) scratch */
    int fk_iterations;     /* <= CR_SIM_MAX_FK_ITER */
    double fk_tol;
    void *fk_work;         /* cr_sim_fk_work_size(m) bytes */
} cr_sim_log;

/* Pose [x y z alpha beta gamma] (6,) of the state x (quaternion -> R = Rz Ry Rx -> angles, as
 * Plant.pose). */
void cr_sim_state_pose(const double x[], double out[]);

/* Write row lg->row of the log from the plant and the cycle's readings, then lg->row += 1: true
 * pose, encoder FK (warm-started from lg->fk_pose, which is updated), f_plat, fmeas, enc, omc,
 * tau. Returns 0, or CR_SIM_BAD_ARGUMENT (row out of range, sizes differ, NULL; nothing written). */
int cr_sim_log_sample(const cr_plant *p, cr_sim_log *lg);

#ifdef __cplusplus
}
#endif

#endif /* CR_SIM_H */
