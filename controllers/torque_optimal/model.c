/* model.c -- torque_optimal_controller: torque-optimal coordination, eqs. (26)-(32).
 *
 * Tasks (12 rows, controllers/task/task.h), 3 redundant DOF of the 15 joints:
 *   phase 1 (eqs. 26-31): hand 1 position, hand 1 orientation, hand 2 orientation, base attitude;
 *                         arm 2's hand position is left to the optimiser.
 *   phase 2 (eq. 32):     e = p_t - p_hand2 (J_T*^1' - J_T*^2, the target's inertia in the
 *                         model), hand 1 orientation, hand 2 orientation, base attitude.
 * tau = argmin |H* phiddot + C*| subject to J* phiddot = a_ref - bias, i.e. eq. (31), by
 * cl_torque_optimal (QR of J*^T and of H* N; damped least squares when sigma_min(J*) < dls.eps;
 * optional null-space damping phiddot += -k_ns N N^T qd). */
#include "config.h"
#include "fmu.h"
#include "task.h"

static const ctl_block PHASE1_BLOCKS[] = {CTL_TB_H1_LIN, CTL_TB_H1_ANG, CTL_TB_H2_ANG, CTL_TB_BASE};
static const ctl_block PHASE2_BLOCKS[] = {CTL_TB_E, CTL_TB_H1_ANG, CTL_TB_H2_ANG, CTL_TB_BASE};

static int build(fmu_instance *inst, const char *resource_dir) {
  static const ctl_variant variant = {CTL_LAW_TORQUE_OPTIMAL, 1, 1, 0.0};
  return ctl_build(inst, resource_dir, &variant);
}

static fmi2Status do_step(fmu_instance *inst, double t, double h) {
  ctl_data *d = (ctl_data *)inst->data;
  ctl_runtime *rt = (ctl_runtime *)inst->runtime;
  cl_params p = ctl_params(d);
  cl_diag diag;
  fmi2Status s;
  int m, rc;
  (void)h;
  s = ctl_prepare_step(inst, t);
  if (s > fmi2Warning) return s;
  m = ctl_stack(inst, d->phase == 2 ? PHASE2_BLOCKS : PHASE1_BLOCKS, 4);
  rc = cl_torque_optimal(rt->Jstack, rt->bstack, rt->H, rt->C, d->qd, m, d->n, &p, &rt->ws,
                         rt->phidd, rt->tau, &diag);
  if (rc != CL_OK) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: the torque-optimal solution (eq. %s) failed: %s (sigma_min(J*) = %g)", t,
            d->phase == 2 ? "32" : "31", cl_status_str(rc), diag.sigma_min);
    return fmi2Error;
  }
  ctl_finish_step(inst, rt->tau, &diag);
  return fmi2OK;
}

const fmu_model_def FMU_MODEL = {
    TO_MODEL_IDENTIFIER,
    TO_MODEL_NAME,
    TO_DESCRIPTION,
    TO_VERSION,
    {NULL, NULL, NULL, NULL},
    sizeof(ctl_data),
    TO_MAX_VARS,
    build,
    ctl_runtime_create,
    ctl_runtime_free,
    ctl_exit_initialization,
    do_step,
    NULL,
    NULL,
};
