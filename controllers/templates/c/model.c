/* model.c -- joint_pd_controller: a template for a controller FMU on the shared FMI layer.
 *
 * The law is a joint-space PD that holds a reference configuration:
 *     tau[i] = -Kp (q[i] - q_ref[i]) - Kd qd[i]                              (i = 1..n)
 * with q_ref latched from the inputs at the first communication step (latch_q_ref = true, the
 * default) or taken from the parameters q_ref[1..n]. n is the joint count of
 * resources/robot.urdf, so the variables follow the robot like the package's own controllers.
 *
 * Standard FMI semantics, which every controller of this package follows:
 *   - tau is an output with direct feedthrough from the inputs it uses (tau[i] from q[i] and
 *     qd[i], declared with fmu_var_set_deps) and is computed from the current inputs when it is
 *     read: the layer calls update_outputs on the first get after a set, in Initialization Mode
 *     too, so tau(t0) is the real torque before any step;
 *   - do_step(t, h) only advances the controller's own state, here the latch of q_ref. Until the
 *     latch q_ref is the current q (latch_q_ref = true), so tau(t0) is the same before and after
 *     the first step;
 *   - a saved FMU state is checked before it is restored: every count and flag the model follows
 *     and every number that is not a variable (STATE_FIELDS, validate_state).
 *
 * To start a controller of your own: copy this directory, rename the identifiers in config.h,
 * keep the inputs you need (names and units of the plant's outputs, docs/controller_interface.md)
 * and the outputs tau[1..n] (N.m), declare each output's dependencies, and replace the law in
 * update_outputs (and any state of your own in do_step). */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "config.h"
#include "scenario_defaults.h"
#include "fmu.h"
#include "rbd.h"

typedef struct {
  int n;  /* joints */
  /* ---- parameters ---- */
  double kp, kd;
  int latch;                     /* Boolean latch_q_ref */
  double q_ref_param[RBD_MAX_DOF];
  /* ---- inputs ---- */
  double q[RBD_MAX_DOF], qd[RBD_MAX_DOF];
  /* ---- state ---- */
  int latched;                   /* 1 after the first step */
  double q_ref[RBD_MAX_DOF];     /* the reference in effect once latched */
  /* ---- outputs ---- */
  double tau[RBD_MAX_DOF];
} pd_vars;

/* The variables; tau[i] depends directly on q[i] and qd[i] and on no other input. */
static int add_variables(fmu_instance *inst, const char *const *joint_names) {
  pd_vars *d = (pd_vars *)inst->vars;
  const int n = d->n;
  int vq, vqd, vtau, vkp, vkd, vlatch, vref, i;
  vkp = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "N.m/rad", NULL,
                         "Proportional gain: torque per rad of joint error", &d->kp, "Kp");
  vkd = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "N.m.s/rad", NULL,
                         "Derivative gain: torque per rad/s of joint rate", &d->kd, "Kd");
  vlatch = fmu_var_add(inst, "latch_q_ref", FMU_BOOLEAN, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
                       "true: q_ref is the input q at the first step; false: the parameters q_ref",
                       &d->latch);
  vref = fmu_var_add_real_array(inst, "q_ref", n, FMU_PARAMETER, FMU_FIXED, "rad", "deg",
                                "Reference joint angle when latch_q_ref = false", joint_names,
                                d->q_ref_param);
  vq = fmu_var_add_real_array(inst, "q", n, FMU_INPUT, FMU_CONTINUOUS, "rad", "deg",
                              "Joint angle (plant output q)", joint_names, d->q);
  vqd = fmu_var_add_real_array(inst, "qd", n, FMU_INPUT, FMU_CONTINUOUS, "rad/s", NULL,
                               "Joint rate (plant output qd)", joint_names, d->qd);
  vtau = fmu_var_add_real_array(inst, "tau", n, FMU_OUTPUT, FMU_CONTINUOUS, "N.m", NULL,
                                "Joint torque (plant input tau)", joint_names, d->tau);
  if (vq < 0 || vqd < 0 || vtau < 0) return -1;
  for (i = 0; i < n; ++i) {
    const fmi2ValueReference deps[2] = {(fmi2ValueReference)(vq + i),
                                        (fmi2ValueReference)(vqd + i)};
    /* in Initialization Mode also on the gains and the reference (before it is latched) */
    const fmi2ValueReference params[4] = {(fmi2ValueReference)vkp, (fmi2ValueReference)vkd,
                                          (fmi2ValueReference)vlatch,
                                          (fmi2ValueReference)(vref + i)};
    if (fmu_var_set_deps(inst, vtau + i, deps, 2) != 0 ||
        fmu_var_add_deps(inst, vtau + i, params, 4, FMU_DEP_INIT) != 0)
      return -1;
  }
  return inst->vt.overflow ? -1 : 0;
}

static int build(fmu_instance *inst, const char *resource_dir) {
  pd_vars *d = (pd_vars *)inst->vars;
  const char *joint_names[RBD_MAX_DOF];
  char path[1200], err[256];
  int i, rc;
  /* the robot is needed only here, for its joint count and names */
  rbd_model *robot = (rbd_model *)fmu_calloc(inst, 1, sizeof *robot);
  if (!robot) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "out of memory reading the robot");
    return -1;
  }
  snprintf(path, sizeof path, "%srobot.urdf", resource_dir);
  rc = rbd_model_load_urdf(robot, path, err, sizeof err);
  if (rc != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "cannot load robot %s: %s", path, err);
  } else {
    d->n = robot->ndof;
    for (i = 0; i < d->n; ++i) joint_names[i] = robot->bodies[i + 1].joint_name;
    d->kp = PD_KP;
    d->kd = PD_KD;
    d->latch = 1;
    fmu_set_default_experiment(inst, 0.0, SCN_INDIVIDUAL_DURATION, SCN_PERIOD, 0.0);
    rc = add_variables(inst, joint_names);
  }
  fmu_free(inst, robot);
  return rc;
}

static fmi2Status exit_initialization(fmu_instance *inst) {
  const pd_vars *d = (const pd_vars *)inst->vars;
  if (d->kp < 0.0 || d->kd < 0.0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "parameter %s = %g must be >= 0",
            d->kp < 0.0 ? "Kp" : "Kd", d->kp < 0.0 ? d->kp : d->kd);
    return fmi2Error;
  }
  return fmi2OK;
}

/* The reference in effect: the latched one, else what the first step will latch. */
static const double *reference(const pd_vars *d) {
  if (d->latched) return d->q_ref;
  return d->latch ? d->q : d->q_ref_param;
}

static fmi2Status update_outputs(fmu_instance *inst) {
  pd_vars *d = (pd_vars *)inst->vars;
  const double *q_ref = reference(d);
  int i;
  for (i = 0; i < d->n; ++i) d->tau[i] = -d->kp * (d->q[i] - q_ref[i]) - d->kd * d->qd[i];
  return fmi2OK;
}

static fmi2Status do_step(fmu_instance *inst, double t, double h) {
  pd_vars *d = (pd_vars *)inst->vars;
  (void)h;
  if (!d->latched) {
    memcpy(d->q_ref, reference(d), (size_t)d->n * sizeof(double));
    d->latched = 1;
    fmu_log(inst, fmi2OK, FMU_LOG_EVENTS, "t=%g: q_ref latched (%s)", t,
            d->latch ? "the inputs q" : "the parameters q_ref");
  }
  return fmi2OK;
}

/* A saved state being restored: what is not a variable must be consistent with this FMU -- the
 * joint count it was built with, the latch flag 0 or 1, the latched reference finite (the layer
 * checks these fields, STATE_FIELDS) -- and once initialised the gains >= 0 (validate_state). */
static const fmu_state_field STATE_FIELDS[] = {FMU_STATE_FIELD(pd_vars, n, FMU_FIELD_FIXED),
                                               FMU_STATE_FIELD(pd_vars, latched, FMU_FIELD_FLAGS),
                                               FMU_STATE_FIELD(pd_vars, q_ref, FMU_FIELD_DOUBLES),
                                               {NULL, 0, 0, FMU_FIELD_DOUBLES}};

static int validate_state(const fmu_instance *inst, const void *data, int mode, char *why,
                          size_t size) {
  const pd_vars *d = (const pd_vars *)data;
  (void)inst;
  if ((mode & FMU_INITIALISED_STATES) && (d->kp < 0.0 || d->kd < 0.0))
    return snprintf(why, size, "Kp = %g or Kd = %g is negative", d->kp, d->kd), -1;
  return 0;
}

const fmu_model_def FMU_MODEL = {PD_MODEL_IDENTIFIER, PD_MODEL_NAME, PD_DESCRIPTION, PD_VERSION,
                                 {NULL, NULL, NULL, NULL}, sizeof(pd_vars), PD_MAX_VARS, build,
                                 NULL, NULL, exit_initialization, do_step, update_outputs,
                                 NULL, validate_state, STATE_FIELDS};
