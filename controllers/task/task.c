/* task.c -- robot-side task quantities, FMI variables, input checks, latching and diagnostics
 * shared by the controller FMUs (see task.h). */
#include "task.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "rbd_math.h"
#include "scenario_defaults.h"

#define CTL_SLIP_WARN 1e-3 /* m */
#define CTL_SINGULAR_AFTER 0.1 /* s: default of diag.singular_after */

/* ---- small helpers ------------------------------------------------------------------------ */

static double dist3(const double a[3], const double b[3]) {
  double d[3];
  v3_sub(a, b, d);
  return v3_norm(d);
}

/* World position of a point given in the frame of `body` (after rbd_fk). */
static void body_point_in_world(const rbd_data *rd, int body, const double p_body[3],
                                double p_world[3]) {
  double Rp[3];
  m3_vec(rd->R[body], p_body, Rp);
  v3_add(Rp, rd->p[body], p_world);
}

/* a_ref - bias for one 3-row block: a_d + kd (v_d - v) + kp e - bias */
static void pd_block(const ctl_vars *d, const double a_d[3], const double v_d[3], const double v[3],
                     const double e[3], const double bias[3], double out[3]) {
  int i;
  for (i = 0; i < 3; ++i) out[i] = a_d[i] + d->kd * (v_d[i] - v[i]) + d->kp * e[i] - bias[i];
}

static void copy_rows(const double *src, int row0, int n, double *dst) {
  memcpy(dst, src + (size_t)row0 * (size_t)n, 3 * (size_t)n * sizeof(double));
}

/* cl_params from the dls.* and nullspace_damping parameters. */
static cl_params ctl_params(const ctl_vars *d) {
  cl_params p = cl_params_default();
  p.eps = d->dls_eps;
  p.lambda_max = d->dls_lambda_max;
  p.k_ns = d->law == CTL_LAW_TORQUE_OPTIMAL ? d->k_ns : 0.0;
  return p;
}

/* ---- direct dependencies ------------------------------------------------------------------ */

/* The input groups, in the order of their value references, and an output's direct dependency
 * on them as a bit mask (ModelStructure/Outputs; the layer writes the same lists for 2.0 and 3.0).
 * One modelDescription.xml serves every parameter setting, so a mask is the union over the laws
 * of the FMU (phase 1 and 2), over hand1.link, hand2.link and model.urdf (any joint may be on a
 * hand's chain: all of q) and over time: the latch makes some outputs depend on an input only at
 * the first communication point (ctrl.hand1.r_d is the latched start there and a path of time
 * alone afterwards; phase II's J* and tau depend on target.*, grasp2.r through the latch), the
 * path errors only afterwards (0 at the start). Left out are only dependencies that vanish for
 * every robot: a rotation of the whole system leaves the singular values of J* unchanged
 * (base.quat, base.r), and base.r cancels in e = p_t - p_hand2 of phase II. */
enum {
  IN_BASE_R, IN_BASE_QUAT, IN_BASE_V, IN_BASE_W, IN_Q, IN_QD, IN_TARGET_R, IN_TARGET_QUAT,
  IN_GRASP1, IN_GRASP2, IN_COUNT
};
#define D(g) (1u << (g))
#define D_ROT (D(IN_BASE_QUAT) | D(IN_Q))                        /* orientations */
#define D_POS (D(IN_BASE_R) | D_ROT)                             /* positions (FK) */
#define D_STATE (D_POS | D(IN_BASE_V) | D(IN_BASE_W) | D(IN_QD)) /* the measured full state */
#define D_LATCH2 (D(IN_TARGET_R) | D(IN_TARGET_QUAT) | D(IN_GRASP2)) /* phase II's latch */
#define D_TAU_RAC D_STATE
#define D_TAU_TO (D_STATE | D_LATCH2)
#define D_JSTAR_RAC D(IN_Q)                /* sigma_min(J*), the DLS switch */
#define D_JSTAR_TO (D_POS | D_LATCH2)      /* phase II's J* at the latch: the target on hand 1 */
/* Inertial-frame vectors: element i of a world-frame vector output depends on element i of
 * these inputs only. */
#define D_WORLD_VECTORS (D(IN_BASE_R) | D(IN_TARGET_R) | D(IN_GRASP1) | D(IN_GRASP2))

/* In Initialization Mode (ModelStructure/InitialUnknowns, whose knowns are the inputs and the
 * parameters) the outputs are those of the first communication point, with the start latched
 * from the current inputs: the path errors are 0 whatever the knowns (ctrl.target_slip too, up
 * to the round-off of the latch), the desired positions are the measured ones (goal1.r, goal2.r,
 * duration and kp do not act yet), and the other outputs depend on the inputs they depend on at
 * communication points and on the parameter groups below (a group the FMU does not have counts
 * for nothing). */
enum { PA_PHASE, PA_KD, PA_DURATION, PA_HAND1, PA_HAND2, PA_TARGET, PA_DLS, PA_NS, PA_MODEL,
       PA_COUNT };
#define P(g) (1u << (g))
#define P_HAND(k) (P(PA_MODEL) | P((k) == 0 ? PA_HAND1 : PA_HAND2)) /* hand k's FK */
/* J*: the controller's model, its hands, the law's blocks (phase) and phase II's target */
#define P_JSTAR (P(PA_MODEL) | P(PA_HAND1) | P(PA_HAND2) | P(PA_PHASE) | P(PA_TARGET))
#define P_DLS (P_JSTAR | P(PA_DLS))                 /* the damped least-squares switch */
#define P_TAU (P_DLS | P(PA_KD) | P(PA_NS))         /* tau: also the rate feedback */

/* The first value reference and the size of each input group and of each parameter group. */
typedef struct {
  int vr0[IN_COUNT];
  int n[IN_COUNT];
  int par0[PA_COUNT];
  int npar[PA_COUNT];
} ctl_knowns;

/* Which knowns an output depends on: the input groups at communication points (`inputs`),
 * whether the same ones in Initialization Mode (`at_start`; 0: the output is 0 there) and the
 * parameter groups there (`params`). */
typedef struct {
  unsigned inputs;
  int at_start;
  unsigned params;
} ctl_deps;

/* The value references of element k of an output's inputs (the groups of `mask`; for a
 * world-frame vector only element k of D_WORLD_VECTORS' groups) into deps; returns the count. */
static int input_refs(const ctl_knowns *kn, unsigned mask, int vector, int k,
                      fmi2ValueReference *deps) {
  int g, i, nd = 0;
  for (g = 0; g < IN_COUNT; ++g) {
    if (!(mask & D(g))) continue;
    if (vector && (D_WORLD_VECTORS & D(g)))
      deps[nd++] = (fmi2ValueReference)(kn->vr0[g] + k);
    else
      for (i = 0; i < kn->n[g]; ++i) deps[nd++] = (fmi2ValueReference)(kn->vr0[g] + i);
  }
  return nd;
}

/* The value references of the parameter groups of `mask` into deps; returns the count. */
static int param_refs(const ctl_knowns *kn, unsigned mask, fmi2ValueReference *deps) {
  int g, i, nd = 0;
  for (g = 0; g < PA_COUNT; ++g)
    if (mask & P(g))
      for (i = 0; i < kn->npar[g]; ++i) deps[nd++] = (fmi2ValueReference)(kn->par0[g] + i);
  return nd;
}

/* Outputs [vr, vr + count) depend on the knowns of `dep`; a world-frame vector (`vector` = 1,
 * count = 3) element i only on element i of D_WORLD_VECTORS' groups. */
static void set_output_deps(fmu_instance *inst, const ctl_knowns *kn, int vr, int count,
                            ctl_deps dep, int vector) {
  fmi2ValueReference deps[2 * CTL_MAX_DOF + 32];
  int k, nd;
  if (vr < 0) return; /* the table overflowed: the build fails */
  for (k = 0; k < count; ++k) {
    nd = input_refs(kn, dep.inputs, vector, k, deps);
    fmu_var_add_deps(inst, vr + k, deps, nd, dep.at_start ? FMU_DEP_ALWAYS : FMU_DEP_STEP);
    nd = param_refs(kn, dep.params, deps);
    fmu_var_add_deps(inst, vr + k, deps, nd, FMU_DEP_INIT);
  }
}

/* The scalar outputs (diagnostics), in the order of their value references after ctrl.e, with
 * their direct dependencies on the inputs in rac_controller (eq. 25) and
 * torque_optimal_controller, whether those hold in Initialization Mode too, and the parameters
 * they depend on there (both FMUs, and torque_optimal_controller's own). */
typedef struct {
  const char *name, *unit, *display_unit;
  fmu_variability variability;
  unsigned deps_rac, deps_to;
  int at_start;
  unsigned params, params_to;
  size_t offset; /* of the double in ctl_vars */
  const char *description;
} ctl_scalar_output;

static const ctl_scalar_output SCALAR_OUTPUTS[] = {
    {"ctrl.err.hand1_pos", "m", NULL, FMU_CONTINUOUS, D_POS, D_POS, 0, 0, 0,
     offsetof(ctl_vars, err_pos[0]),
     "|r_d - r| of hand 1 where its position is a task, else 0"},
    {"ctrl.err.hand1_rot", "rad", "deg", FMU_CONTINUOUS, D_ROT, D_ROT, 0, 0, 0,
     offsetof(ctl_vars, err_rot[0]),
     "|rotation-vector error| of hand 1's orientation (held at the start)"},
    {"ctrl.err.hand2_pos", "m", NULL, FMU_CONTINUOUS, D_POS, 0, 0, 0, 0,
     offsetof(ctl_vars, err_pos[1]),
     "|r_d - r| of hand 2 where its position is a task, else 0"},
    {"ctrl.err.hand2_rot", "rad", "deg", FMU_CONTINUOUS, D_ROT, D_ROT, 0, 0, 0,
     offsetof(ctl_vars, err_rot[1]),
     "|rotation-vector error| of hand 2's orientation (held at the start)"},
    {"ctrl.err.base_att", "rad", "deg", FMU_CONTINUOUS, D(IN_BASE_QUAT), D(IN_BASE_QUAT), 0, 0, 0,
     offsetof(ctl_vars, err_base),
     "|rotation-vector error| of the base attitude (held at the start)"},
    {"ctrl.err.e", "m", NULL, FMU_CONTINUOUS, 0, D_ROT, 0, 0, 0, offsetof(ctl_vars, err_e),
     "Phase II: |e_d - e|; elsewhere 0"},
    {"ctrl.dist.hand1", "m", NULL, FMU_CONTINUOUS, D_POS | D(IN_GRASP1), D_POS | D(IN_GRASP1), 1,
     P_HAND(0), 0, offsetof(ctl_vars, dist[0]),
     "|grasp1.r - hand 1 position| (inputs and the controller's FK)"},
    {"ctrl.dist.hand2", "m", NULL, FMU_CONTINUOUS, D_POS | D(IN_GRASP2), D_POS | D(IN_GRASP2), 1,
     P_HAND(1), 0, offsetof(ctl_vars, dist[1]),
     "|grasp2.r - hand 2 position| (inputs and the controller's FK)"},
    {"ctrl.tau_norm", "N.m", NULL, FMU_CONTINUOUS, D_TAU_RAC, D_TAU_TO, 1, P_TAU, 0,
     offsetof(ctl_vars, tau_norm), "|tau|"},
    {"ctrl.sigma_min", "1", NULL, FMU_CONTINUOUS, D_JSTAR_RAC, D_JSTAR_TO, 1, P_JSTAR, 0,
     offsetof(ctl_vars, sigma_min),
     "Smallest singular value of the stacked task Jacobian J* (m/rad and 1 rows); tracked "
     "from the law's LU/QR, within 1e-10 relative of the SVD (dls.sigma_svd: the SVD)"},
    {"ctrl.dls_active", "1", NULL, FMU_DISCRETE, D_JSTAR_RAC, D_JSTAR_TO, 1, P_DLS, 0,
     offsetof(ctl_vars, dls_active),
     "1 if these outputs use the damped least-squares solution (ctrl.sigma_min < dls.eps), "
     "else 0"},
    {"ctrl.dls_lambda", "1", NULL, FMU_CONTINUOUS, D_JSTAR_RAC, D_JSTAR_TO, 1, P_DLS, 0,
     offsetof(ctl_vars, dls_lambda),
     "Damping lambda used for these outputs (0 when ctrl.dls_active = 0)"},
    {"ctrl.null_rate_norm", "rad/s", NULL, FMU_CONTINUOUS, 0, D_JSTAR_TO | D(IN_QD), 1, P_JSTAR, 0,
     offsetof(ctl_vars, null_rate),
     "|N N^T qd|: joint rate in the null space of J* (0 for the square eq. 25)"},
    /* round-off at the start: phase II's quintic (duration) enters it there */
    {"ctrl.task_residual", "1", NULL, FMU_CONTINUOUS, D_TAU_RAC, D_TAU_TO, 1, P_TAU,
     P(PA_DURATION), offsetof(ctl_vars, task_residual),
     "|J* phiddot - (a_ref - bias)|: round-off, or the damped least-squares tracking error. "
     "Unit 1: the norm combines rows in m/s2 (positions, e) and rad/s2 (orientations), in SI "
     "values"},
    /* at the start the round-off of the latch, from the same knowns as afterwards */
    {"ctrl.target_slip", "m", NULL, FMU_CONTINUOUS, 0, D_POS | D(IN_TARGET_R), 1,
     P_HAND(0) | P(PA_PHASE), 0, offsetof(ctl_vars, target_slip),
     "Phase II: |target.r - the target centre the controller's model holds on hand 1's body| "
     "(0 while the target is rigidly held; a warning is logged once above 1 mm); elsewhere 0"},
    {"ctrl.phase", "1", NULL, FMU_DISCRETE, 0, 0, 0, P(PA_PHASE), 0, offsetof(ctl_vars, phase_out),
     "Control law: 0 = eq. (25) individual, 1 = phase I, 2 = phase II"},
    {"ctrl.duration", "s", NULL, FMU_DISCRETE, 0, 0, 0, P(PA_DURATION) | P(PA_PHASE), 0,
     offsetof(ctl_vars, duration_out), "Path duration in effect"},
    {"ctrl.t0", "s", NULL, FMU_DISCRETE, 0, 0, 0, 0, 0, offsetof(ctl_vars, t0_out),
     "Start time: the first communication point, where the start is latched"},
    {"ctrl.started", "1", NULL, FMU_DISCRETE, 0, 0, 0, 0, 0, offsetof(ctl_vars, started_out),
     "1 when the outputs use the start latched at ctrl.t0 (from the first communication "
     "point on, Initialization Mode included), else 0"},
    {.name = "ctrl.effort_ratio", .unit = "1", .variability = FMU_CONTINUOUS,
     .deps_rac = D_TAU_RAC, .deps_to = D_TAU_TO, .at_start = 1, .params = P_TAU,
     .offset = offsetof(ctl_vars, effort_ratio),
     .description = "max_i |tau_i| / effort limit_i over the joints with a URDF <limit effort> "
                    "(0 if none has one): above 1 the command exceeds the joint's effort (a "
                    "warning is logged once)"},
    {.name = "ctrl.velocity_ratio", .unit = "1", .variability = FMU_CONTINUOUS,
     .deps_rac = D(IN_QD), .deps_to = D(IN_QD), .at_start = 1, .params = P(PA_MODEL),
     .offset = offsetof(ctl_vars, velocity_ratio),
     .description = "max_i |qd_i| / velocity limit_i over the joints with a URDF <limit "
                    "velocity> (0 if none has one; a warning is logged once above 1)"},
    {.name = "ctrl.singular_time", .unit = "s", .variability = FMU_CONTINUOUS,
     .deps_rac = D_JSTAR_RAC, .deps_to = D_JSTAR_TO, .offset = offsetof(ctl_vars, singular_time),
     .description = "How long ctrl.dls_active has been 1 without a break (0 when it is 0); a "
                    "warning is logged once it reaches diag.singular_after"},
};
#define N_SCALAR_OUTPUTS ((int)(sizeof SCALAR_OUTPUTS / sizeof SCALAR_OUTPUTS[0]))

/* ---- variables ------------------------------------------------------------------------------ */

/* Start values: parameters from the scenario, inputs at the scenario's initial state. */
static void set_start_values(ctl_vars *d, const ctl_variant *variant) {
  const scn_defaults *scn = &SCN_DEFAULTS;
  const cl_params dp = cl_params_default();
  d->phase = variant->has_phase ? variant->default_phase : 0;
  d->kp = scn->kp;
  d->kd = scn->kd;
  d->duration = variant->default_duration;
  memcpy(d->goal[0], scn->grasp_point_arm1, sizeof d->goal[0]);
  memcpy(d->goal[1], scn->grasp_point_arm2, sizeof d->goal[1]);
  snprintf(d->hand_link[0], FMU_STRING_LEN, "%s", "arm1_hand");
  snprintf(d->hand_link[1], FMU_STRING_LEN, "%s", "arm2_hand");
  d->model_urdf[0] = '\0';
  d->robot_urdf[0] = '\0';
  d->target_mass = scn->target_mass;
  memcpy(d->target_size, scn->target_size, sizeof d->target_size);
  d->dls_eps = dp.eps;
  d->dls_lambda_max = dp.lambda_max;
  d->k_ns = 0.0;
  d->sigma_svd = 0;
  cl_sigma_track_init(&d->sigma_track, 0);
  d->sigma_serial = 0;
  d->singular_after = CTL_SINGULAR_AFTER;
  memcpy(d->base_r, scn->base_position, sizeof d->base_r);
  memcpy(d->base_quat, scn->base_quat_wxyz, sizeof d->base_quat);
  if (d->n == SCN_Q_START_N) memcpy(d->q, scn->q_start, sizeof scn->q_start);
  memcpy(d->target_r, scn->target_center, sizeof d->target_r);
  memcpy(d->target_quat, scn->target_quat_wxyz, sizeof d->target_quat);
  memcpy(d->grasp_r[0], scn->grasp_point_arm1, sizeof d->grasp_r[0]);
  memcpy(d->grasp_r[1], scn->grasp_point_arm2, sizeof d->grasp_r[1]);
}

/* The inputs: exactly the plant's output names and units, in the order of the groups. */
typedef struct {
  const char *name, *unit, *display_unit, *description;
  int per_joint; /* n elements named by the joints, else a fixed-size vector */
} ctl_input;

static const ctl_input INPUTS[IN_COUNT] = {
    {"base.r", "m", NULL, "Base position, inertial frame (plant output base.r)", 0},
    {"base.quat", "1", NULL,
     "Base orientation, unit quaternion (w, x, y, z) (plant output base.quat)", 0},
    {"base.v", "m/s", NULL, "Base linear velocity, inertial frame (plant output base.v)", 0},
    {"base.w", "rad/s", NULL, "Base angular velocity, inertial frame (plant output base.w)", 0},
    {"q", "rad", "deg", "Joint angle (plant output q)", 1},
    {"qd", "rad/s", NULL, "Joint rate (plant output qd)", 1},
    {"target.r", "m", NULL,
     "Target centre, inertial frame (plant output target.r; used by phase II)", 0},
    {"target.quat", "1", NULL,
     "Target orientation, unit quaternion (w, x, y, z) (plant output target.quat; used by "
     "phase II)",
     0},
    {"grasp1.r", "m", NULL,
     "Grasp point of hand 1 on the target, inertial frame (plant output grasp1.r; diagnostics "
     "only)",
     0},
    {"grasp2.r", "m", NULL,
     "Grasp point of hand 2 on the target, inertial frame (plant output grasp2.r; latched on "
     "hand 1's body at the start of phase II)",
     0},
};

/* Add the inputs; their value references and sizes into `in`. */
static void add_inputs(fmu_instance *inst, const char *const *jn, ctl_knowns *in) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  double *const values[IN_COUNT] = {d->base_r,   d->base_quat,   d->base_v,     d->base_w,
                                    d->q,        d->qd,          d->target_r,   d->target_quat,
                                    d->grasp_r[0], d->grasp_r[1]};
  static const int sizes[IN_COUNT] = {3, 4, 3, 3, 0, 0, 3, 4, 3, 3};
  int g;
  for (g = 0; g < IN_COUNT; ++g) {
    const ctl_input *x = &INPUTS[g];
    in->n[g] = x->per_joint ? d->n : sizes[g];
    in->vr0[g] = fmu_var_add_real_array(inst, x->name, in->n[g], FMU_INPUT, FMU_CONTINUOUS,
                                        x->unit, x->display_unit, x->description,
                                        x->per_joint ? jn : NULL, values[g]);
  }
}

/* Parameter group g: n parameters from value reference vr (none if the table overflowed). */
static void note_params(ctl_knowns *kn, int g, int vr, int n) {
  kn->par0[g] = vr;
  kn->npar[g] = vr < 0 ? 0 : n;
}

/* The parameters (the law's own only where it has them); the value references of the groups an
 * output can depend on in Initialization Mode into kn. */
static void add_parameters(fmu_instance *inst, const ctl_variant *variant, ctl_knowns *kn) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  const int to = variant->law == CTL_LAW_TORQUE_OPTIMAL;
  int vr;
  memset(kn->npar, 0, sizeof kn->npar);
  if (variant->has_phase)
    note_params(kn, PA_PHASE,
                fmu_var_add(inst, "phase", FMU_INTEGER, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
                "1: phase I (eqs. 26-31: hand 1 position and orientation, hand 2 orientation, "
                "base attitude); 2: phase II (eq. 32: target held by hand 1, hand 2 to its grasp "
                "point on it)",
                &d->phase),
                1);
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1/s2", NULL,
                   "Proportional feedback gain on every task (position, orientation, attitude)",
                   &d->kp, "kp");
  vr = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1/s", NULL,
                        "Derivative feedback gain on every task", &d->kd, "kd");
  note_params(kn, PA_KD, vr, 1);
  vr = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "s", NULL,
                        to ? "Duration of the quintic rest-to-rest path from the controller's "
                             "start, its first communication point (0: the scenario's "
                             "phase1_duration for phase 1, phase2_duration for phase 2)"
                           : "Duration of the quintic rest-to-rest paths from the controller's "
                             "start, its first communication point",
                        &d->duration, "duration");
  note_params(kn, PA_DURATION, vr, 1);
  fmu_var_add_real_array(inst, "goal1.r", 3, FMU_PARAMETER, FMU_FIXED, "m", NULL,
                         "End of hand 1's straight-line path (its grasp point), inertial frame",
                         NULL, d->goal[0]);
  fmu_var_add_real_array(inst, "goal2.r", 3, FMU_PARAMETER, FMU_FIXED, "m", NULL,
                         to ? "End of hand 2's path (its grasp point), inertial frame; not used "
                              "by phases I and II (hand 2's position is not a task there)"
                            : "End of hand 2's straight-line path (its grasp point), inertial "
                              "frame",
                         NULL, d->goal[1]);
  note_params(kn, PA_HAND1,
              fmu_var_add(inst, "hand1.link", FMU_STRING, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
                          "URDF link of hand 1 (its frame origin is the controlled point)",
                          d->hand_link[0]),
              1);
  note_params(kn, PA_HAND2,
              fmu_var_add(inst, "hand2.link", FMU_STRING, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
                          "URDF link of hand 2", d->hand_link[1]),
              1);
  if (to) { /* target.mass and target.size[1..3], one group */
    vr = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "kg", NULL,
                          "Target box mass, added to hand 1's body in the phase-II model",
                          &d->target_mass, "target.mass");
    fmu_var_add_real_array(inst, "target.size", 3, FMU_PARAMETER, FMU_FIXED, "m", NULL,
                           "Target box edge lengths along its x, y, z axes (phase-II model)", NULL,
                           d->target_size);
    note_params(kn, PA_TARGET, vr, 4);
  }
  vr = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                        "Damped least squares: used when the smallest singular value of the "
                        "stacked task Jacobian J* is below dls.eps (0 disables)",
                        &d->dls_eps, "dls.eps");
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                   "Damped least squares: maximum damping lambda_max, lambda^2 = lambda_max^2 "
                   "(1 - (sigma_min / dls.eps)^2) below dls.eps",
                   &d->dls_lambda_max, "dls.lambda_max");
  note_params(kn, PA_DLS, vr, 2); /* dls.eps, dls.lambda_max */
  fmu_var_add(inst, "dls.sigma_svd", FMU_BOOLEAN, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
              "ctrl.sigma_min (the DLS test) by the full singular-value decomposition of J* at "
              "every evaluation, the reference (about 10-20 us each). Default false: tracked "
              "from the law's own LU/QR, certified within 1e-10 relative of it, the SVD only "
              "where that does not decide (damped least squares, near dls.eps); the torques are "
              "the same bit for bit",
              &d->sigma_svd);
  if (to)
    note_params(kn, PA_NS,
                fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1/s", NULL,
                                 "Null-space joint-rate damping k_ns: phiddot += -k_ns N N^T qd "
                                 "(0: the paper's torque-optimal law)",
                                 &d->k_ns, "nullspace_damping"),
                1);
  note_params(kn, PA_MODEL,
              fmu_var_add(inst, "model.urdf", FMU_STRING, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
                          "The controller's robot model: empty = resources/robot.urdf (the "
                          "plant's), else the path of another URDF with the same joint count "
                          "(model-error studies)",
                          d->model_urdf),
              1);
}

/* The parameters of the divergence diagnostics. */
static void add_diagnostic_parameters(fmu_instance *inst) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "s", NULL,
                   "A task singular (ctrl.dls_active = 1) without a break for this long is "
                   "logged as a warning, once, with the time and sigma_min(J*)",
                   &d->singular_after, "diag.singular_after");
}

/* The outputs, at each communication point from the inputs there, each with the inputs it
 * depends on directly. */
static void add_outputs(fmu_instance *inst, const char *const *jn, const ctl_knowns *in) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  const int to = d->law == CTL_LAW_TORQUE_OPTIMAL;
  const ctl_deps tau = {to ? D_TAU_TO : D_TAU_RAC, 1, P_TAU};
  const ctl_deps e = {D_POS | D(IN_GRASP2), 1, P_HAND(1)};
  int k, vr;
  vr = fmu_var_add_real_array(inst, "tau", d->n, FMU_OUTPUT, FMU_CONTINUOUS, "N.m", NULL,
                              "Joint torque command (plant input tau)", jn, d->tau);
  set_output_deps(inst, in, vr, d->n, tau, 0);
  for (k = 0; k < 2; ++k) {
    const ctl_deps hand = {D_POS, 1, P_HAND(k)}; /* r_d is r at the start */
    char name[48], desc[200];
    snprintf(name, sizeof name, "ctrl.hand%d.r_d", k + 1);
    snprintf(desc, sizeof desc,
             "Desired position of hand %d, inertial frame (= ctrl.hand%d.r where hand %d's "
             "position is not a task)",
             k + 1, k + 1, k + 1);
    vr = fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL, desc, NULL,
                                d->hand_r_d[k]);
    set_output_deps(inst, in, vr, 3, hand, 1);
    snprintf(name, sizeof name, "ctrl.hand%d.r", k + 1);
    snprintf(desc, sizeof desc,
             "Position of hand %d from the controller's model (FK of the inputs)", k + 1);
    vr = fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL, desc, NULL,
                                d->hand_r[k]);
    set_output_deps(inst, in, vr, 3, hand, 1);
  }
  vr = fmu_var_add_real_array(inst, "ctrl.e_d", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                              "Phase II: desired e (general quintic to 0); elsewhere = ctrl.e",
                              NULL, d->e_d);
  set_output_deps(inst, in, vr, 3, e, 1);
  vr = fmu_var_add_real_array(inst, "ctrl.e", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                              "e = p_t - p_hand2: phase II, p_t = arm 2's grasp point on the held "
                              "target (controller's model); elsewhere p_t = input grasp2.r",
                              NULL, d->e);
  set_output_deps(inst, in, vr, 3, e, 1);
  for (k = 0; k < N_SCALAR_OUTPUTS; ++k) {
    const ctl_scalar_output *o = &SCALAR_OUTPUTS[k];
    const ctl_deps dep = {to ? o->deps_to : o->deps_rac, o->at_start,
                          o->params | (to ? o->params_to : 0u)};
    vr = fmu_var_add_real(inst, FMU_OUTPUT, o->variability, o->unit, o->display_unit,
                          o->description, (double *)((char *)d + o->offset), "%s", o->name);
    set_output_deps(inst, in, vr, 1, dep, 0);
  }
}

int ctl_build(fmu_instance *inst, const char *resource_dir, const ctl_variant *variant) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  char path[1200], err[256];
  const char *jn[RBD_MAX_DOF];
  ctl_knowns in;
  int i;

  snprintf(path, sizeof path, "%srobot.urdf", resource_dir);
  if (rbd_model_load_urdf(&d->robot, path, err, sizeof err) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "cannot load robot %s: %s", path, err);
    return -1;
  }
  d->n = d->robot.ndof;
  d->joined = d->robot; /* scratch until phase II or model.urdf: a consistent model meanwhile */
  d->law = (int)variant->law;
  for (i = 0; i < d->n; ++i) jn[i] = d->robot.bodies[i + 1].joint_name;
  set_start_values(d, variant);
  add_inputs(inst, jn, &in);
  add_parameters(inst, variant, &in);
  add_outputs(inst, jn, &in);
  add_diagnostic_parameters(inst);
  return inst->vt.overflow ? -1 : 0;
}

int ctl_runtime_create(fmu_instance *inst) {
  ctl_runtime *rt = (ctl_runtime *)fmu_calloc(inst, 1, sizeof *rt);
  if (!rt) return -1;
  inst->runtime = rt;
  return 0;
}

void ctl_runtime_free(fmu_instance *inst) {
  if (inst->runtime) fmu_free(inst, inst->runtime);
  inst->runtime = NULL;
}

/* ---- initialisation -------------------------------------------------------------------------- */

static int check_finite_param(fmu_instance *inst, const char *name, const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) {
      if (n == 1)
        fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "parameter %s is not finite", name);
      else
        fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "parameter %s[%d] is not finite", name,
                i + 1);
      return -1;
    }
  return 0;
}

/* model.urdf given: load it into d->joined (free until phase II), check its joint count against
 * the variables built from resources/robot.urdf, then adopt it as the controller's model. */
static int adopt_model_urdf(fmu_instance *inst) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  char err[256];
  int i;
  if (rbd_model_load_urdf(&d->joined, d->model_urdf, err, sizeof err) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "model.urdf: cannot load '%s': %s",
            d->model_urdf, err);
    return -1;
  }
  if (d->joined.ndof != d->n) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "model.urdf: '%s' has %d joints, but this FMU's variables (q, qd, tau) were built "
            "from resources/robot.urdf with %d joints",
            d->model_urdf, d->joined.ndof, d->n);
    return -1;
  }
  for (i = 1; i < d->robot.nbodies; ++i)
    if (strcmp(d->robot.bodies[i].joint_name, d->joined.bodies[i].joint_name) != 0) {
      fmu_log(inst, fmi2Warning, FMU_LOG_STATUS_WARNING,
              "model.urdf: joint %d is '%s' in '%s' but '%s' in resources/robot.urdf (the "
              "joint order of q, qd, tau is taken as is)",
              i, d->joined.bodies[i].joint_name, d->model_urdf, d->robot.bodies[i].joint_name);
      break;
    }
  d->robot = d->joined;
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS, "controller model read from %s (mass %g kg)",
          d->model_urdf, rbd_model_total_mass(&d->robot));
  return 0;
}

/* The controller's robot model in d->robot: the file model.urdf names, or resources/robot.urdf
 * when it is empty; read again only when model.urdf changed since the last read (it is a fixed
 * parameter, but Initialization Mode may evaluate the outputs before its last set). */
static int select_model(fmu_instance *inst) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  char path[1200], err[256];
  if (strcmp(d->model_urdf, d->robot_urdf) == 0) return 0;
  if (d->robot_urdf[0] != '\0') {
    snprintf(path, sizeof path, "%srobot.urdf", inst->resource_dir);
    if (rbd_model_load_urdf(&d->robot, path, err, sizeof err) != 0) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "cannot load robot %s: %s", path, err);
      return -1;
    }
    d->robot_urdf[0] = '\0';
  }
  if (d->model_urdf[0] == '\0') return 0;
  if (adopt_model_urdf(inst) != 0) return -1;
  memcpy(d->robot_urdf, d->model_urdf, sizeof d->robot_urdf);
  return 0;
}

/* The frames and bodies of hand1.link and hand2.link in the controller's model. */
static int find_hands(fmu_instance *inst) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  int k;
  for (k = 0; k < 2; ++k) {
    d->hand_frame[k] = rbd_model_find_link(&d->robot, d->hand_link[k], &d->hand_body[k]);
    if (d->hand_frame[k] < 0) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
              "hand%d.link: the controller's robot model has no link named '%s'", k + 1,
              d->hand_link[k]);
      return -1;
    }
    if (d->hand_body[k] == 0) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
              "hand%d.link: '%s' is fixed to the base, not a hand", k + 1, d->hand_link[k]);
      return -1;
    }
  }
  return 0;
}

/* The law's task rows against the joints (eq. 25: square; eqs. 26-32: 12 rows, m <= n) and the
 * phase of the torque-optimal law. */
static int check_law(fmu_instance *inst) {
  const ctl_vars *d = (const ctl_vars *)inst->vars;
  const int to = d->law == CTL_LAW_TORQUE_OPTIMAL;
  const int rows = to ? 12 : 15;
  if (d->n < rows || (!to && d->n != rows)) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "%s: the law has %d task rows but the robot has %d joints (%s)",
            inst->def->model_identifier, rows, d->n,
            to ? "at least as many joints as task rows are needed"
               : "eq. (25) needs a square J*: exactly 15 joints");
    return -1;
  }
  if (to && d->phase != 1 && d->phase != 2) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "phase must be 1 or 2, got %d", d->phase);
    return -1;
  }
  return 0;
}

/* Every Real parameter finite, and kp, kd >= 0. */
static int check_finite_and_gains(fmu_instance *inst) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  if (check_finite_param(inst, "kp", &d->kp, 1) || check_finite_param(inst, "kd", &d->kd, 1) ||
      check_finite_param(inst, "duration", &d->duration, 1) ||
      check_finite_param(inst, "goal1.r", d->goal[0], 3) ||
      check_finite_param(inst, "goal2.r", d->goal[1], 3) ||
      check_finite_param(inst, "dls.eps", &d->dls_eps, 1) ||
      check_finite_param(inst, "dls.lambda_max", &d->dls_lambda_max, 1) ||
      check_finite_param(inst, "nullspace_damping", &d->k_ns, 1) ||
      check_finite_param(inst, "diag.singular_after", &d->singular_after, 1) ||
      check_finite_param(inst, "target.mass", &d->target_mass, 1) ||
      check_finite_param(inst, "target.size", d->target_size, 3))
    return -1;
  if (d->kp < 0.0 || d->kd < 0.0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "kp (%g) and kd (%g) must be >= 0", d->kp,
            d->kd);
    return -1;
  }
  return 0;
}

/* The duration in effect (d->T) positive, the damped least-squares and null-space damping
 * parameters in range, and the phase-II target's mass and size positive. */
static int check_ranges(fmu_instance *inst) {
  const ctl_vars *d = (const ctl_vars *)inst->vars;
  const int to = d->law == CTL_LAW_TORQUE_OPTIMAL;
  if (!(d->T > 0.0)) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "duration must be > 0%s, got %g",
            to ? " (or 0 for the phase's default)" : "", d->duration);
    return -1;
  }
  if (d->dls_eps < 0.0 || (d->dls_eps > 0.0 && !(d->dls_lambda_max > 0.0)) ||
      d->dls_lambda_max < 0.0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "dls.eps (%g) must be >= 0 and dls.lambda_max (%g) > 0 when dls.eps > 0", d->dls_eps,
            d->dls_lambda_max);
    return -1;
  }
  if (d->k_ns < 0.0 || d->singular_after < 0.0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "nullspace_damping (%g) and diag.singular_after (%g) must be >= 0", d->k_ns,
            d->singular_after);
    return -1;
  }
  if (to && d->phase == 2 &&
      (!(d->target_mass > 0.0) || !(d->target_size[0] > 0.0) || !(d->target_size[1] > 0.0) ||
       !(d->target_size[2] > 0.0))) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "target.mass (%g kg) and target.size (%g, %g, %g m) must be positive in phase 2",
            d->target_mass, d->target_size[0], d->target_size[1], d->target_size[2]);
    return -1;
  }
  return 0;
}

/* The parameters in effect: the controller's model, the hands, the law, the gains and ranges,
 * the duration d->T (errors logged with the parameter's name). */
static int apply_parameters(fmu_instance *inst) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  const int to = d->law == CTL_LAW_TORQUE_OPTIMAL;
  if (select_model(inst) != 0 || find_hands(inst) != 0 || check_law(inst) != 0 ||
      check_finite_and_gains(inst) != 0)
    return -1;
  d->T = d->duration;
  if (to && d->duration == 0.0) d->T = d->phase == 1 ? SCN_PHASE1_DURATION : SCN_PHASE2_DURATION;
  if (check_ranges(inst) != 0) return -1;
  d->phase_out = (double)d->phase;
  d->duration_out = d->T;
  return 0;
}

fmi2Status ctl_exit_initialization(fmu_instance *inst) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  const int to = d->law == CTL_LAW_TORQUE_OPTIMAL;
  if (apply_parameters(inst) != 0) return fmi2Error;
  d->started = 0;
  d->use_joined = 0;
  d->slip_warned = 0;
  d->singular_since = -1.0;
  d->singular_warned = d->effort_warned = d->velocity_warned = 0;
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS,
          "initialised %s: law %s, %d joints, kp %g, kd %g, duration %g s; the start is latched "
          "at the first communication point",
          inst->def->model_identifier,
          to ? (d->phase == 1 ? "torque-optimal phase I (eqs. 26-31)"
                              : "torque-optimal phase II (eq. 32)")
             : "resolved acceleration (eq. 25)",
          d->n, d->kp, d->kd, d->T);
  return fmi2OK;
}

/* ---- the outputs and the step ---------------------------------------------------------------- */

static int check_input(fmu_instance *inst, double t, const char *name, const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: input %s[%d] is not finite (%g)", t,
              name, i + 1, v[i]);
      return -1;
    }
  return 0;
}

static int check_inputs(fmu_instance *inst, double t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  return check_input(inst, t, "base.r", d->base_r, 3) ||
         check_input(inst, t, "base.quat", d->base_quat, 4) ||
         check_input(inst, t, "base.v", d->base_v, 3) ||
         check_input(inst, t, "base.w", d->base_w, 3) ||
         check_input(inst, t, "q", d->q, d->n) || check_input(inst, t, "qd", d->qd, d->n) ||
         check_input(inst, t, "target.r", d->target_r, 3) ||
         check_input(inst, t, "target.quat", d->target_quat, 4) ||
         check_input(inst, t, "grasp1.r", d->grasp_r[0], 3) ||
         check_input(inst, t, "grasp2.r", d->grasp_r[1], 3);
}

/* Phase II's latch: the target's pose on hand 1's body (measured target pose, own FK), its
 * inertia merged into that body, and arm 2's grasp point on it. Needs rbd_fk of d->robot. */
static int latch_target(fmu_instance *inst, ctl_runtime *rt, double t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  const int b = d->hand_body[0];
  double tq[4], tR[9];
  rbd_inertia box;
  if (q4_normalize(d->target_quat, tq) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: input target.quat is not a usable quaternion (norm %g)", t,
            sqrt(d->target_quat[0] * d->target_quat[0] + d->target_quat[1] * d->target_quat[1] +
                 d->target_quat[2] * d->target_quat[2] + d->target_quat[3] * d->target_quat[3]));
    return -1;
  }
  rbd_quat_to_R(tq, tR);
  rbd_placement_in_body(&rt->rd, b, tR, d->target_r, d->tgt_R_in_body, d->tgt_p_in_body);
  rbd_placement_in_body(&rt->rd, b, NULL, d->grasp_r[1], NULL, d->grasp2_in_body);
  rbd_inertia_box(d->target_mass, d->target_size, &box);
  rbd_model_append_body(&d->joined, &d->robot, b, &box, d->tgt_R_in_body, d->tgt_p_in_body);
  d->use_joined = 1;
  return 0;
}

/* Point Jacobian, its bias, J*, the dynamically consistent bias and J u of a point on a body. */
static void point_task(const rbd_model *m, ctl_runtime *rt, int body, const double p[3], int k) {
  const int nv = m->nv;
  rbd_point_jacobian(m, &rt->rd, body, p, rt->J[k]);
  rbd_point_bias_acc(m, &rt->rd, body, p, rt->Jdu[k]);
  rbd_calc_gj(m, &rt->elim, rt->J[k], rt->Js[k]);
  rbd_calc_gj_bias(m, &rt->elim, rt->J[k], rt->Jdu[k], rt->bs[k]);
  mat_vec(rt->J[k], 6, nv, rt->u, rt->vel[k]);
}

static fmi2Status cl_fail(fmu_instance *inst, double t, const char *what, int rc) {
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: %s failed: %s", t, what,
          cl_status_str(rc));
  return fmi2Error;
}

/* The inputs finite, the base quaternion normalised into bq, and the full velocity
 * u = (base.v, base.w, qd) into rt->u. */
static int measured_state(fmu_instance *inst, double t, double bq[4]) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  if (check_inputs(inst, t)) return -1;
  if (q4_normalize(d->base_quat, bq) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: input base.quat is not a usable quaternion (all components near zero)", t);
    return -1;
  }
  memcpy(rt->u, d->base_v, 3 * sizeof(double));
  memcpy(rt->u + 3, d->base_w, 3 * sizeof(double));
  memcpy(rt->u + 6, d->qd, (size_t)d->n * sizeof(double));
  return 0;
}

/* The robot quantities of the controller's model m at the measured state: FK, H*, C* (eq. 23),
 * both hands' poses (rt->R_hand, d->hand_r) and point tasks, J_omega and its bias (eq. 19), and
 * the base attitude rt->R_base. */
static int robot_quantities(fmu_instance *inst, double t, const rbd_model *m, const double bq[4]) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  int k;
  rbd_fk(m, &rt->rd, d->base_r, bq, d->q);
  rbd_fk_vel(m, &rt->rd, rt->u);
  rbd_crba(m, &rt->rd, rt->M);
  rbd_rnea(m, &rt->rd, rt->u, NULL, rt->c);
  if (rbd_base_elim_compute(m, rt->M, rt->c, &rt->elim) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: the base inertia of the controller's model is not positive definite", t);
    return -1;
  }
  rbd_calc_gh(m, rt->M, rt->c, &rt->elim, rt->H, rt->C);
  for (k = 0; k < 2; ++k) {
    rbd_frame_pose(m, &rt->rd, d->hand_frame[k], rt->R_hand[k], d->hand_r[k]);
    point_task(m, rt, d->hand_body[k], d->hand_r[k], k);
  }
  rbd_calc_jw(m, &rt->elim, rt->Jw, rt->bw);
  memcpy(rt->R_base, rt->rd.R[0], sizeof rt->R_base);
  return 0;
}

/* Phase II: p_t (rt->p_t), arm 2's grasp point on the target held by hand 1's body, and its
 * point task (J_T*^1' of eq. 32); then the check that the target really is held (the model
 * assumes it moves with hand 1's body): d->target_slip, one warning above CTL_SLIP_WARN. */
static void held_target_task(fmu_instance *inst, double t, const rbd_model *m) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  const int b = d->hand_body[0];
  double tc[3];
  body_point_in_world(&rt->rd, b, d->grasp2_in_body, rt->p_t);
  point_task(m, rt, b, rt->p_t, 2);
  body_point_in_world(&rt->rd, b, d->tgt_p_in_body, tc);
  d->target_slip = dist3(tc, d->target_r);
  if (d->target_slip > CTL_SLIP_WARN && !d->slip_warned) {
    d->slip_warned = 1;
    fmu_log(inst, fmi2Warning, FMU_LOG_STATUS_WARNING,
            "t=%g: the target is %g m from where the phase-II model holds it on hand 1's "
            "body: is it grasped (plant input grasp)? The model's torques are then wrong",
            t, d->target_slip);
  }
}

/* The latch at the first communication point: the start time, both hands' positions and
 * orientations, the base attitude and, in phase II, e and e_dot become the start of the
 * reference paths (tentatively until the first step commits them). */
static void latch_start(fmu_instance *inst, double t, int phase2) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  int k, i;
  d->t0 = t;
  for (k = 0; k < 2; ++k) {
    memcpy(d->x0[k], d->hand_r[k], sizeof d->x0[k]);
    memcpy(d->R0_hand[k], rt->R_hand[k], sizeof d->R0_hand[k]);
  }
  memcpy(d->R0_base, rt->R_base, sizeof d->R0_base);
  if (phase2)
    for (i = 0; i < 3; ++i) {
      d->e0[i] = rt->p_t[i] - d->hand_r[1][i];
      d->edot0[i] = rt->vel[2][i] - rt->vel[1][i];
    }
  d->started_out = 1.0;
  d->t0_out = t;
}

/* The latch, committed by the first step, in the log. */
static void log_latch(fmu_instance *inst) {
  const ctl_vars *d = (const ctl_vars *)inst->vars;
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS,
          "t=%g: start latched: hand 1 at (%g, %g, %g) m, hand 2 at (%g, %g, %g) m", d->t0,
          d->x0[0][0], d->x0[0][1], d->x0[0][2], d->x0[1][0], d->x0[1][1], d->x0[1][2]);
  if (d->use_joined)
    fmu_log(inst, fmi2OK, FMU_LOG_EVENTS,
            "t=%g: phase II: target (%g kg) at (%g, %g, %g) m on hand 1's body, hand 2's grasp "
            "point at (%g, %g, %g) m in that body's frame",
            d->t0, d->target_mass, d->tgt_p_in_body[0], d->tgt_p_in_body[1], d->tgt_p_in_body[2],
            d->grasp2_in_body[0], d->grasp2_in_body[1], d->grasp2_in_body[2]);
}

/* Hand k's blocks (eq. 22): position on its straight-line quintic path (J_T*^k) and orientation
 * held (J_R*^k), with their errors and distance diagnostics. */
static fmi2Status hand_blocks(fmu_instance *inst, double t, int k, double tau_t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  const int n = d->n;
  const ctl_block lin = k == 0 ? CTL_TB_H1_LIN : CTL_TB_H2_LIN;
  const ctl_block ang = k == 0 ? CTL_TB_H1_ANG : CTL_TB_H2_ANG;
  const double zero3[3] = {0.0, 0.0, 0.0};
  double xd[3], vd[3], ad[3], ex[3], eR[3];
  const int is_task = d->law == CTL_LAW_RAC || (k == 0 && d->phase == 1);
  int i, rc;
  rc = cl_line_path(d->x0[k], d->goal[k], tau_t, d->T, xd, vd, ad);
  if (rc != CL_OK) return cl_fail(inst, t, "the hand path", rc);
  for (i = 0; i < 3; ++i) ex[i] = xd[i] - d->hand_r[k][i];
  pd_block(d, ad, vd, rt->vel[k], ex, rt->bs[k], rt->blkb[lin]);
  copy_rows(rt->Js[k], 0, n, rt->blkJ[lin]);
  if (is_task) {
    memcpy(d->hand_r_d[k], xd, sizeof xd);
    d->err_pos[k] = v3_norm(ex);
  } else {
    memcpy(d->hand_r_d[k], d->hand_r[k], sizeof xd);
    d->err_pos[k] = 0.0;
  }
  rc = cl_orientation_error(d->R0_hand[k], rt->R_hand[k], eR);
  if (rc != CL_OK) return cl_fail(inst, t, "the hand orientation error", rc);
  pd_block(d, zero3, zero3, rt->vel[k] + 3, eR, rt->bs[k] + 3, rt->blkb[ang]);
  copy_rows(rt->Js[k], 3, n, rt->blkJ[ang]);
  d->err_rot[k] = v3_norm(eR);
  d->dist[k] = dist3(d->grasp_r[k], d->hand_r[k]);
  return fmi2OK;
}

/* The base attitude block (eq. 19, J_omega): held at the start. */
static fmi2Status base_block(fmu_instance *inst, double t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  const double zero3[3] = {0.0, 0.0, 0.0};
  double eB[3];
  int rc = cl_orientation_error(d->R0_base, rt->R_base, eB);
  if (rc != CL_OK) return cl_fail(inst, t, "the base attitude error", rc);
  pd_block(d, zero3, zero3, d->base_w, eB, rt->bw, rt->blkb[CTL_TB_BASE]);
  memcpy(rt->blkJ[CTL_TB_BASE], rt->Jw, 3 * (size_t)d->n * sizeof(double));
  d->err_base = v3_norm(eB);
  return fmi2OK;
}

/* Phase II's e block (eq. 32): e = p_t - p_hand2 on the general quintic from the latched e,
 * e_dot to 0, J* = J_T*^1' - J_T*^2. */
static fmi2Status e_block(fmu_instance *inst, double t, double tau_t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  double ed[3], edd[3], eddd[3], edot[3], ee[3], bias[3];
  double *Je = rt->blkJ[CTL_TB_E];
  int i, rc;
  for (i = 0; i < 3; ++i) {
    d->e[i] = rt->p_t[i] - d->hand_r[1][i];
    edot[i] = rt->vel[2][i] - rt->vel[1][i];
    bias[i] = rt->bs[2][i] - rt->bs[1][i];
  }
  rc = cl_general_quintic(3, d->e0, d->edot0, NULL, tau_t, d->T, ed, edd, eddd);
  if (rc != CL_OK) return cl_fail(inst, t, "the phase-II quintic", rc);
  for (i = 0; i < 3; ++i) ee[i] = ed[i] - d->e[i];
  pd_block(d, eddd, edd, edot, ee, bias, rt->blkb[CTL_TB_E]);
  for (i = 0; i < 3 * d->n; ++i) Je[i] = rt->Js[2][i] - rt->Js[1][i];
  memcpy(d->e_d, ed, sizeof ed);
  d->err_e = v3_norm(ee);
  return fmi2OK;
}

/* Outside phase II: e = grasp2.r - p_hand2 as a diagnostic only, its block zero. */
static void e_diagnostic(ctl_vars *d, ctl_runtime *rt) {
  int i;
  for (i = 0; i < 3; ++i) d->e[i] = d->grasp_r[1][i] - d->hand_r[1][i];
  memcpy(d->e_d, d->e, sizeof d->e);
  d->err_e = 0.0;
  memset(rt->blkJ[CTL_TB_E], 0, 3 * (size_t)d->n * sizeof(double));
  memset(rt->blkb[CTL_TB_E], 0, sizeof rt->blkb[CTL_TB_E]);
}

/* Validate the inputs (fmi2Error naming a non-finite variable), latch the start if no step has
 * committed it yet, compute the robot quantities with the controller's model and every task
 * block the current law and phase need. */
static fmi2Status prepare_outputs(fmu_instance *inst, double t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  const int phase2 = d->law == CTL_LAW_TORQUE_OPTIMAL && d->phase == 2;
  const rbd_model *m;
  double bq[4], tau_t;
  int k;

  if (measured_state(inst, t, bq) != 0) return fmi2Error;
  if (!d->started) {
    d->use_joined = 0;
    if (phase2) {
      rbd_fk(&d->robot, &rt->rd, d->base_r, bq, d->q);
      if (latch_target(inst, rt, t) != 0) return fmi2Error;
    }
  }
  m = d->use_joined ? &d->joined : &d->robot;
  if (robot_quantities(inst, t, m, bq) != 0) return fmi2Error;
  if (phase2)
    held_target_task(inst, t, m);
  else
    d->target_slip = 0.0;
  if (!d->started) latch_start(inst, t, phase2);
  tau_t = t - d->t0;

  for (k = 0; k < 2; ++k)
    if (hand_blocks(inst, t, k, tau_t) != fmi2OK) return fmi2Error;
  if (base_block(inst, t) != fmi2OK) return fmi2Error;
  if (phase2) return e_block(inst, t, tau_t);
  e_diagnostic(d, rt);
  return fmi2OK;
}

/* Stack the given blocks (3 rows each) into rt->Jstack (3*nblocks x n) and rt->bstack; returns
 * the row count. */
static int stack_blocks(fmu_instance *inst, const ctl_block *blocks, int nblocks) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  const int n = d->n;
  int k;
  if (3 * nblocks > CL_MAX_M) return -1;
  for (k = 0; k < nblocks; ++k) {
    memcpy(rt->Jstack + (size_t)(3 * k) * (size_t)n, rt->blkJ[blocks[k]],
           3 * (size_t)n * sizeof(double));
    memcpy(rt->bstack + 3 * k, rt->blkb[blocks[k]], 3 * sizeof(double));
  }
  return 3 * nblocks;
}

/* The law on the m stacked rows: eq. (25) for rac_controller (J* square), the torque-optimal
 * solution (eqs. 26-31, or eq. 32 in phase II) for torque_optimal_controller. phidd and tau into
 * rt->phidd, rt->tau. */
static fmi2Status solve_law(fmu_instance *inst, double t, int m, cl_diag *diag) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  const cl_params p = ctl_params(d);
  int rc;
  cl_sigma_track_copy(&rt->sigma, &d->sigma_track);
  rt->sigma.exact = d->sigma_svd;
  rt->sigma_from = d->sigma_serial;
  rt->sigma_ready = 1;
  if (d->law == CTL_LAW_RAC) {
    if (m != d->n) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: J* is %d x %d, not square", t, m,
              d->n);
      return fmi2Error;
    }
    rc = cl_rac_square_tracked(rt->Jstack, rt->bstack, rt->H, rt->C, d->n, &p, &rt->sigma,
                               &rt->ws, rt->phidd, rt->tau, diag);
    if (rc != CL_OK) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
              "t=%g: eq. (25) could not be solved: %s (sigma_min(J*) = %g)", t, cl_status_str(rc),
              diag->sigma_min);
      return fmi2Error;
    }
    return fmi2OK;
  }
  rc = cl_torque_optimal_tracked(rt->Jstack, rt->bstack, rt->H, rt->C, d->qd, m, d->n, &p,
                                 &rt->sigma, &rt->ws, rt->phidd, rt->tau, diag);
  if (rc != CL_OK) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: the torque-optimal solution (eq. %s) failed: %s (sigma_min(J*) = %g)", t,
            d->phase == 2 ? "32" : "31", cl_status_str(rc), diag->sigma_min);
    return fmi2Error;
  }
  return fmi2OK;
}

/* Copy tau and the solver's diagnostics to the outputs. */
static void finish_outputs(ctl_vars *d, const double *tau, const cl_diag *diag) {
  memcpy(d->tau, tau, (size_t)d->n * sizeof(double));
  d->tau_norm = diag->tau_norm;
  d->sigma_min = diag->sigma_min;
  d->dls_active = diag->dls_active ? 1.0 : 0.0;
  d->dls_lambda = sqrt(diag->lambda2 > 0.0 ? diag->lambda2 : 0.0);
  d->null_rate = diag->ns_rate_norm > 0.0 ? diag->ns_rate_norm : 0.0;
  d->task_residual = diag->task_residual;
}

/* ---- divergence: limits and singularity ------------------------------------------------------ */

/* max_i |v_i| / limit_i over the joints whose limit (effort: 0, velocity: 1) is stated, and the
 * joint where it is reached (-1 if none has a limit). */
static double limit_ratio(const ctl_vars *d, const double *v, int velocity, int *joint) {
  double worst = 0.0;
  int i;
  *joint = -1;
  for (i = 0; i < d->n; ++i) {
    const rbd_body *b = &d->robot.bodies[i + 1];
    const double limit = velocity ? b->velocity_limit : b->effort_limit;
    if (limit > 0.0 && (*joint < 0 || fabs(v[i]) / limit > worst)) {
      worst = fabs(v[i]) / limit;
      *joint = i;
    }
  }
  return worst;
}

/* ctrl.effort_ratio and ctrl.velocity_ratio; a warning the first time either exceeds 1. */
static void watch_limits(fmu_instance *inst, double t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  int j;
  d->effort_ratio = limit_ratio(d, d->tau, 0, &j);
  if (d->effort_ratio > 1.0 && !d->effort_warned) {
    d->effort_warned = 1;
    fmu_log(inst, fmi2Warning, FMU_LOG_STATUS_WARNING,
            "t=%g: tau[%d] = %g (joint '%s') exceeds its URDF effort limit %g by a factor %g "
            "(|tau| = %g): is the controller diverging, the target out of reach?",
            t, j + 1, d->tau[j], d->robot.bodies[j + 1].joint_name,
            d->robot.bodies[j + 1].effort_limit, d->effort_ratio, d->tau_norm);
  }
  d->velocity_ratio = limit_ratio(d, d->qd, 1, &j);
  if (d->velocity_ratio > 1.0 && !d->velocity_warned) {
    d->velocity_warned = 1;
    fmu_log(inst, fmi2Warning, FMU_LOG_STATUS_WARNING,
            "t=%g: qd[%d] = %g (joint '%s') exceeds its URDF velocity limit %g by a factor %g", t,
            j + 1, d->qd[j], d->robot.bodies[j + 1].joint_name,
            d->robot.bodies[j + 1].velocity_limit, d->velocity_ratio);
  }
}

/* ctrl.singular_time; a warning once the task has stayed singular for diag.singular_after. */
static void watch_singularity(fmu_instance *inst, double t) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  if (d->dls_active == 0.0) {
    d->singular_since = -1.0;
    d->singular_time = 0.0;
    return;
  }
  if (d->singular_since < 0.0 || d->singular_since > t) d->singular_since = t;
  d->singular_time = t - d->singular_since;
  if (d->singular_time >= d->singular_after && !d->singular_warned) {
    d->singular_warned = 1;
    fmu_log(inst, fmi2Warning, FMU_LOG_STATUS_WARNING,
            "t=%g: the task has been singular for %g s (damped least squares since t=%g: "
            "sigma_min(J*) = %g < dls.eps = %g, lambda = %g; |tau| = %g N m, residual %g): "
            "the hands cannot follow their paths; is a target out of reach?",
            t, d->singular_time, d->singular_since, d->sigma_min, d->dls_eps, d->dls_lambda,
            d->tau_norm, d->task_residual);
  }
}

fmi2Status ctl_evaluate(fmu_instance *inst, const ctl_block *blocks, int nblocks) {
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  const double t = inst->time;
  cl_diag diag;
  fmi2Status s;
  if (inst->state == FMU_STATE_INITIALIZATION && apply_parameters(inst) != 0) return fmi2Error;
  s = prepare_outputs(inst, t);
  if (s > fmi2Warning) return s;
  s = solve_law(inst, t, stack_blocks(inst, blocks, nblocks), &diag);
  if (s != fmi2OK) return s;
  finish_outputs((ctl_vars *)inst->vars, rt->tau, &diag);
  watch_limits(inst, t);
  watch_singularity(inst, t);
  return fmi2OK;
}

/* The step commits the sigma_min state of the last evaluation, if that started from the state
 * committed now (not from one before a set-FMU-state). */
static void commit_sigma(ctl_vars *d, ctl_runtime *rt) {
  if (!rt->sigma_ready || rt->sigma_from != d->sigma_serial) return;
  cl_sigma_track_copy(&d->sigma_track, &rt->sigma);
  ++d->sigma_serial;
  rt->sigma_ready = 0;
}

fmi2Status ctl_do_step(fmu_instance *inst, double t, double h) {
  ctl_vars *d = (ctl_vars *)inst->vars;
  fmi2Status s;
  (void)t;
  (void)h;
  if (!d->started) {
    s = inst->def->update_outputs(inst); /* the latch, from the inputs at t */
    if (s > fmi2Warning) return s;
    d->started = 1;
    log_latch(inst);
  }
  commit_sigma(d, (ctl_runtime *)inst->runtime);
  return fmi2OK;
}

/* ---- restoring a saved state ------------------------------------------------------------------ */

/* What a restored state holds beyond the variables (the layer checks the generic kinds). */
#define CTL_FIELD(f, kind) FMU_STATE_FIELD(ctl_vars, f, kind)
const fmu_state_field ctl_state_fields[] = {
    CTL_FIELD(robot, FMU_FIELD_MODEL),         CTL_FIELD(joined, FMU_FIELD_MODEL),
    CTL_FIELD(n, FMU_FIELD_FIXED),             CTL_FIELD(law, FMU_FIELD_FIXED),
    CTL_FIELD(use_joined, FMU_FIELD_FLAGS),    CTL_FIELD(hand_frame, FMU_FIELD_INDEX),
    CTL_FIELD(hand_body, FMU_FIELD_INDEX),     CTL_FIELD(robot_urdf, FMU_FIELD_STRING),
    CTL_FIELD(started, FMU_FIELD_FLAGS),       CTL_FIELD(t0, FMU_FIELD_DOUBLES),
    CTL_FIELD(T, FMU_FIELD_DOUBLES),           CTL_FIELD(x0, FMU_FIELD_DOUBLES),
    CTL_FIELD(R0_hand, FMU_FIELD_DOUBLES),     CTL_FIELD(R0_base, FMU_FIELD_DOUBLES),
    CTL_FIELD(tgt_R_in_body, FMU_FIELD_DOUBLES), CTL_FIELD(tgt_p_in_body, FMU_FIELD_DOUBLES),
    CTL_FIELD(grasp2_in_body, FMU_FIELD_DOUBLES), CTL_FIELD(e0, FMU_FIELD_DOUBLES),
    CTL_FIELD(edot0, FMU_FIELD_DOUBLES),       CTL_FIELD(slip_warned, FMU_FIELD_FLAGS),
    CTL_FIELD(singular_since, FMU_FIELD_DOUBLES), CTL_FIELD(singular_warned, FMU_FIELD_FLAGS),
    CTL_FIELD(effort_warned, FMU_FIELD_FLAGS), CTL_FIELD(velocity_warned, FMU_FIELD_FLAGS),
    CTL_FIELD(sigma_track, FMU_FIELD_OPAQUE),
    {NULL, 0, 0, FMU_FIELD_DOUBLES}};

/* The controller's robot model: the one of resources/robot.urdf byte for byte while model.urdf
 * is not in effect, else a consistent model with this FMU's joint count; the scratch / phase-II
 * model consistent, and of the same tree while in use. */
static int models_ok(const ctl_vars *d, const ctl_vars *built, char *why, size_t size) {
  char msg[200] = "";
  if (d->robot_urdf[0] == '\0' ? memcmp(&d->robot, &built->robot, sizeof d->robot) != 0
                               : rbd_model_validate(&d->robot, msg, sizeof msg) != 0 ||
                                     d->robot.ndof != d->n)
    return snprintf(why, size, "robot: %s", msg[0] ? msg : "not the model this FMU was built with"),
           -1;
  if (rbd_model_validate(&d->joined, msg, sizeof msg) != 0 ||
      (d->use_joined && !rbd_model_same_structure(&d->joined, &d->robot)))
    return snprintf(why, size, "joined: %s", msg[0] ? msg : "another tree than the robot's"), -1;
  return 0;
}

/* The hands: frames of the robot and the bodies they are on. */
static int hands_ok(const ctl_vars *d, char *why, size_t size) {
  int k;
  for (k = 0; k < 2; ++k)
    if (d->hand_frame[k] < 0 || d->hand_frame[k] >= d->robot.nframes ||
        d->hand_body[k] != d->robot.frames[d->hand_frame[k]].body)
      return snprintf(why, size, "hand %d: frame %d and body %d are not a link of the robot",
                      k + 1, d->hand_frame[k], d->hand_body[k]), -1;
  return 0;
}

/* After ExitInitializationMode: what apply_parameters checked still holds. */
static int initialised_ok(const ctl_vars *d, char *why, size_t size) {
  const int to = d->law == CTL_LAW_TORQUE_OPTIMAL;
  if (to ? d->phase != 1 && d->phase != 2 : d->phase != 0)
    return snprintf(why, size, "phase = %d is not a phase of this controller", d->phase), -1;
  if (d->hand_body[0] == 0 || d->hand_body[1] == 0)
    return snprintf(why, size, "a hand is on the base"), -1;
  if (!(d->T > 0.0) || d->kp < 0.0 || d->kd < 0.0 || d->dls_eps < 0.0 ||
      d->dls_lambda_max < 0.0 || d->k_ns < 0.0 || d->singular_after < 0.0)
    return snprintf(why, size, "a parameter is out of range (T %g, kp %g, kd %g, dls.eps %g, "
                    "dls.lambda_max %g, nullspace_damping %g, diag.singular_after %g)",
                    d->T, d->kp, d->kd, d->dls_eps, d->dls_lambda_max, d->k_ns,
                    d->singular_after), -1;
  return 0;
}

int ctl_validate_state(const fmu_instance *inst, const void *data, int mode, char *why,
                       size_t size) {
  const ctl_vars *d = (const ctl_vars *)data;
  const ctl_vars *built = (const ctl_vars *)inst->vars_at_start;
  char msg[160];
  if (models_ok(d, built, why, size) != 0 || hands_ok(d, why, size) != 0) return -1;
  if (cl_sigma_track_check(&d->sigma_track, msg, sizeof msg) != 0)
    return snprintf(why, size, "sigma_track: %s", msg), -1;
  if ((mode & FMU_INITIALISED_STATES) && initialised_ok(d, why, size) != 0) return -1;
  return 0;
}
