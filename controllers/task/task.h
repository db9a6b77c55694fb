/*
 * task.h -- what the controller FMUs share: the robot-side task quantities of Yoshida, Kurazume &
 * Umetani (ICRA 1991), the FMI variables every controller has (inputs, common parameters,
 * diagnostics, and each output's dependencies: on inputs at communication points, on inputs and
 * parameters in Initialization Mode), input validation, latching of the start, the diagnostics,
 * and the timing of a delay-free sampled-data controller.
 *
 * Timing. The outputs at a communication point t are computed from the inputs at t (direct
 * feedthrough, declared in ModelStructure): lazily, by the layer's update_outputs before the
 * first get after a set or a step, in Initialization Mode as in step mode. The step over
 * [t, t + h) only advances the controller's own state: its time, at the first step the latch,
 * and the warm start of the sigma_min(J*) estimate (the last evaluation's: evaluations only read
 * the committed one, so that the outputs are a function of the state and the inputs). The start (t0, hand positions and orientations, base attitude, phase II's target on
 * hand 1) is latched from the inputs at the first communication point: every evaluation there
 * latches tentatively from the current inputs, and the first step commits the latch from the
 * inputs it is given (the same ones, unless the importer set others after its last get).
 *
 * A controller FMU (controllers/rac, controllers/torque_optimal) is a config.h + model.c whose
 * update_outputs is ctl_evaluate(inst, blocks, nblocks) with the task blocks of its law; that
 * does
 *
 *     inputs -> FK, H*, C*, J*, biases, a_ref      (every block the law and phase need)
 *     stack the given blocks, b = a_ref - bias     (J* phiddot = b)
 *     cl_rac_square / cl_torque_optimal(...)       (controllers/control_law/control_law.h)
 *     tau and the diagnostics -> outputs
 *
 * so that the task computations, the feedback and the diagnostics are written once.
 *
 * Task blocks (3 rows each, inertial frame, SI units). For each: J* (3 x n) and the
 * dynamically consistent bias (task acceleration = J* phiddot + bias, any momentum; rbd.h), and
 * the PD reference a_ref = a_d + kd (v_d - v) + kp (x_d - x), v = J u the true task velocity from
 * the measured full state u = (base.v, base.w, qd):
 *   CTL_TB_H1_LIN   hand 1 position: straight line, quintic timing, from the latched start to
 *                   goal1.r                                                  (eq. 22, J_T*^1)
 *   CTL_TB_H1_ANG   hand 1 orientation: held at the latched start, rotation-vector error
 *                                                                            (eq. 22, J_R*^1)
 *   CTL_TB_H2_LIN   hand 2 position, to goal2.r                              (J_T*^2)
 *   CTL_TB_H2_ANG   hand 2 orientation, held                                 (J_R*^2)
 *   CTL_TB_BASE     base attitude, held; velocity task w0                    (eq. 19, J_omega)
 *   CTL_TB_E        phase II: e = p_t - p_hand2 (p_t: arm 2's grasp point on the target held by
 *                   hand 1), general quintic from the latched e, e_dot to 0  (eq. 32, J_T*^1' - J_T*^2)
 */
#ifndef CTL_TASK_H
#define CTL_TASK_H

#include "control_law.h"
#include "fmu.h"
#include "rbd.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CTL_MAX_DOF RBD_MAX_DOF
#define CTL_MAX_NV RBD_MAX_NV

typedef enum {
  CTL_TB_H1_LIN = 0,
  CTL_TB_H1_ANG,
  CTL_TB_H2_LIN,
  CTL_TB_H2_ANG,
  CTL_TB_BASE,
  CTL_TB_E,
  CTL_TB_COUNT
} ctl_block;

typedef enum { CTL_LAW_RAC = 0, CTL_LAW_TORQUE_OPTIMAL = 1 } ctl_law;

/* The plain data of a controller FMU (memcpy-able: FMU state get/set is a copy). */
typedef struct {
  /* ---- the controller's own robot model ---- */
  rbd_model robot;   /* resources/robot.urdf, or the file named by model.urdf */
  rbd_model joined;  /* phase II: robot with the target merged into hand 1's body (also scratch
                        for loading model.urdf) */
  int n;             /* joint DOF (fixed by resources/robot.urdf: the variable table) */
  int law;           /* ctl_law, set by the FMU's build */
  int use_joined;    /* 1 once the phase-II model is built */
  int hand_frame[2], hand_body[2];
  /* ---- parameters ---- */
  int phase;         /* 0 for rac_controller; 1 or 2 for torque_optimal_controller */
  double kp, kd, duration;
  double goal[2][3];
  char hand_link[2][FMU_STRING_LEN];
  char model_urdf[FMU_STRING_LEN];
  double target_mass, target_size[3];
  double dls_eps, dls_lambda_max, k_ns;
  int sigma_svd;     /* dls.sigma_svd: sigma_min(J*) by the full SVD at every evaluation */
  double singular_after;  /* diag.singular_after: warn once the task stays singular this long */
  /* ---- inputs (names and units of the plant's outputs) ---- */
  double base_r[3], base_quat[4], base_v[3], base_w[3];
  double q[CTL_MAX_DOF], qd[CTL_MAX_DOF];
  double target_r[3], target_quat[4];
  double grasp_r[2][3];
  char robot_urdf[FMU_STRING_LEN]; /* the model.urdf d->robot was read from ("" = resources/) */
  /* ---- latched at the first communication point, committed by the first step ---- */
  int started;                      /* 1 once the first step has committed the latch */
  double t0, T;                     /* start time, duration in effect */
  double x0[2][3];                  /* hand positions at the start */
  double R0_hand[2][9], R0_base[9]; /* held orientations */
  double tgt_R_in_body[9], tgt_p_in_body[3]; /* phase II: target pose on hand 1's body */
  double grasp2_in_body[3];                  /* phase II: arm 2's grasp point on that body */
  double e0[3], edot0[3];                    /* phase II: e and e_dot at the start */
  int slip_warned;                           /* phase II: target-slip warning given */
  cl_sigma_track sigma_track;                /* sigma_min(J*): the state committed by the steps */
  unsigned sigma_serial;                     /* commits of sigma_track so far */
  /* ---- divergence diagnostics: once-per-run warnings (reset at ExitInitializationMode) ---- */
  double singular_since;  /* time since which damped least squares is active, -1: it is not */
  int singular_warned, effort_warned, velocity_warned;
  /* ---- outputs ---- */
  double tau[CTL_MAX_DOF];
  double hand_r_d[2][3], hand_r[2][3];
  double e_d[3], e[3];
  double err_pos[2], err_rot[2], err_base, err_e;
  double dist[2];
  double tau_norm, sigma_min, dls_active, dls_lambda, null_rate, task_residual;
  double target_slip;  /* phase II: |target.r - target centre predicted on hand 1's body| */
  double phase_out, duration_out, t0_out, started_out;
  double effort_ratio;    /* max_i |tau_i| / effort limit_i over the joints with a URDF limit */
  double velocity_ratio;  /* max_i |qd_i| / velocity limit_i */
  double singular_time;   /* how long damped least squares has been active without a break */
} ctl_vars;

/* Non-copyable scratch (no state between steps): created at instantiation. */
typedef struct {
  rbd_data rd;
  rbd_base_elim elim;
  double u[CTL_MAX_NV];
  double M[CTL_MAX_NV * CTL_MAX_NV], c[CTL_MAX_NV];
  double H[CTL_MAX_DOF * CTL_MAX_DOF], C[CTL_MAX_DOF];
  double J[3][6 * CTL_MAX_NV];        /* point Jacobians: hand 1, hand 2, p_t (phase II) */
  double Jdu[3][6];                   /* their biases Jdot u */
  double Js[3][6 * CTL_MAX_DOF];      /* generalized Jacobians J* */
  double bs[3][6];                    /* dynamically consistent biases */
  double vel[3][6];                   /* true task velocities J u */
  double Jw[3 * CTL_MAX_DOF], bw[3];
  double R_hand[2][9], R_base[9];     /* this step's hand and base orientations */
  double p_t[3];                      /* phase II: arm 2's grasp point on the held target */
  double blkJ[CTL_TB_COUNT][3 * CTL_MAX_DOF];
  double blkb[CTL_TB_COUNT][3];       /* a_ref - bias */
  double Jstack[CL_MAX_M * CL_MAX_N], bstack[CL_MAX_M];
  double phidd[CTL_MAX_DOF], tau[CTL_MAX_DOF];
  cl_workspace ws;
  /* the last evaluation's sigma_min state, from the committed one of serial sigma_from (an
   * evaluation reads only the committed state: outputs are a function of it and the inputs) */
  cl_sigma_track sigma;
  unsigned sigma_from;
  int sigma_ready;
} ctl_runtime;

/* What distinguishes the two FMUs at build time. */
typedef struct {
  ctl_law law;
  int has_phase;          /* Integer parameter `phase` (torque_optimal_controller) */
  int default_phase;
  double default_duration; /* 0: by phase (phase1_duration / phase2_duration) */
} ctl_variant;

/* ---- callbacks shared by the controller FMUs (fmu_model_def) ---- */
int ctl_build(fmu_instance *inst, const char *resource_dir, const ctl_variant *variant);
int ctl_runtime_create(fmu_instance *inst);
void ctl_runtime_free(fmu_instance *inst);
fmi2Status ctl_exit_initialization(fmu_instance *inst);
/* The step over [t, t + h): the controller's time only; the first step commits the latch from
 * the current inputs (through the model's update_outputs, so a failure there fails the step);
 * every step commits the last evaluation's sigma_min state. */
fmi2Status ctl_do_step(fmu_instance *inst, double t, double h);
/* A state to be restored (fmu_model_def.validate_state): the counts, the robot models, the hand
 * frames and bodies, the flags and every number that is not a variable consistent with this
 * FMU; once initialised the parameters in their ranges. */
int ctl_validate_state(const fmu_instance *inst, const void *data, int mode, char *why,
                       size_t size);
/* The fields of ctl_vars that are not variables (fmu_model_def.state_fields). */
extern const fmu_state_field ctl_state_fields[];

/* The fmu_model_def of a controller FMU: the names from its config.h, its variable-table
 * capacity, its build and update_outputs; the data, runtime, initialisation and step are the
 * shared ones. */
#define CTL_MODEL_DEF(identifier, name, description, version, max_vars, build, update_outputs)  \
  {(identifier), (name), (description), (version), {NULL, NULL, NULL, NULL}, sizeof(ctl_vars), \
   (max_vars), (build), ctl_runtime_create, ctl_runtime_free, ctl_exit_initialization,        \
   ctl_do_step, (update_outputs), NULL, ctl_validate_state, ctl_state_fields}

/* ---- the outputs ---- */
/* The outputs at the communication point inst->time from the current inputs (the model's
 * update_outputs): in Initialization Mode the parameters are checked and put in effect first
 * (errors name the parameter); the inputs are validated (fmi2Error naming a non-finite variable),
 * the start latched if no step has committed it yet, the robot quantities computed with the
 * controller's model for every task block the current law and phase need, the given blocks
 * stacked (3 rows each), the law solved (d->law: eq. 25, which needs a square J*, or eqs. 26-32)
 * with the dls.* and nullspace_damping parameters, and tau and the diagnostics written; a torque
 * or rate beyond the robot's URDF limits, and a task singular (damped least squares active) for
 * diag.singular_after seconds, are logged as warnings once per run, with the time and the
 * quantity. */
fmi2Status ctl_evaluate(fmu_instance *inst, const ctl_block *blocks, int nblocks);

#ifdef __cplusplus
}
#endif
#endif /* CTL_TASK_H */
