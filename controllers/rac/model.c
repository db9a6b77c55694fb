/* model.c -- rac_controller: eq. (25), individual resolved acceleration control.
 *
 * Tasks (15 rows, controllers/task/task.h): hand 1 position and orientation, hand 2 position and
 * orientation, base angular velocity; J* is 15 x 15 and
 *     phiddot = J*^-1 (a_ref - bias),   tau = H* phiddot + C*                  (eqs. 23, 25)
 * by cl_rac_square (LU; damped least squares when sigma_min(J*) < dls.eps). */
#include "config.h"
#include "fmu.h"
#include "scenario_defaults.h"
#include "task.h"

static const ctl_block RAC_BLOCKS[] = {CTL_TB_H1_LIN, CTL_TB_H1_ANG, CTL_TB_H2_LIN, CTL_TB_H2_ANG,
                                       CTL_TB_BASE};
#define RAC_NBLOCKS ((int)(sizeof RAC_BLOCKS / sizeof RAC_BLOCKS[0]))

static int build(fmu_instance *inst, const char *resource_dir) {
  static const ctl_variant variant = {CTL_LAW_RAC, 0, 0, SCN_INDIVIDUAL_DURATION};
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
  m = ctl_stack(inst, RAC_BLOCKS, RAC_NBLOCKS);
  if (m != d->n) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: J* is %d x %d, not square", t, m, d->n);
    return fmi2Error;
  }
  rc = cl_rac_square(rt->Jstack, rt->bstack, rt->H, rt->C, d->n, &p, &rt->ws, rt->phidd, rt->tau,
                     &diag);
  if (rc != CL_OK) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: eq. (25) could not be solved: %s (sigma_min(J*) = %g)", t, cl_status_str(rc),
            diag.sigma_min);
    return fmi2Error;
  }
  ctl_finish_step(inst, rt->tau, &diag);
  return fmi2OK;
}

const fmu_model_def FMU_MODEL = {
    RAC_MODEL_IDENTIFIER,
    RAC_MODEL_NAME,
    RAC_DESCRIPTION,
    RAC_VERSION,
    {NULL, NULL, NULL, NULL},
    sizeof(ctl_data),
    RAC_MAX_VARS,
    build,
    ctl_runtime_create,
    ctl_runtime_free,
    ctl_exit_initialization,
    do_step,
    NULL,
    NULL,
};
