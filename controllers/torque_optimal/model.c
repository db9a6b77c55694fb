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

/* tau and the diagnostics at the communication point, from the inputs there. */
static fmi2Status update_outputs(fmu_instance *inst) {
  const ctl_vars *d = (const ctl_vars *)inst->vars;
  return ctl_evaluate(inst, d->phase == 2 ? PHASE2_BLOCKS : PHASE1_BLOCKS, 4);
}

const fmu_model_def FMU_MODEL = CTL_MODEL_DEF(TO_MODEL_IDENTIFIER, TO_MODEL_NAME, TO_DESCRIPTION,
                                              TO_VERSION, TO_MAX_VARS, build, update_outputs);
