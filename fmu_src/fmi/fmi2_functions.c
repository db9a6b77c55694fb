/* fmi2_functions.c -- the FMI 2.0 Co-Simulation entry points, shared by every model.
 *
 * Every function checks its instance pointer, the call sequence (state machine of FMI 2.0,
 * section 4.2.4) and its arguments; an illegal call returns fmi2Error with a logged message and
 * leaves the instance as it was. Setting values is all-or-nothing: a call with one bad value
 * (wrong type, not settable now, NaN, too long a string) changes nothing. The checks, the
 * instance and the FMU-state copy are shared with the FMI 3.0 entry points (fmu_core.c). */
#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_core.h"

#define ALL_STATES FMU_ALL_STATES
#define GET_STATES FMU_GET_STATES
#define SET_STATES FMU_SET_STATES

#define ENTER(c, allowed, fname)                                \
  fmu_instance *inst = fmu_core_enter((c), (allowed), (fname)); \
  if (!inst) return fmi2Error

/* ---- instance lifetime ------------------------------------------------------------------- */

static int resource_uri_to_path(const char *uri, char *out, size_t size) {
  const char *p = uri;
  size_t n = 0;
  if (!uri || !*uri) return -1;
  if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
  else if (strncmp(p, "file:///", 8) == 0) p += 7;
  else if (strncmp(p, "file:/", 6) == 0) p += 5;
  else if (strncmp(p, "file:", 5) == 0) return -1;
  while (*p && n + 2 < size) {
    if (p[0] == '%' && isxdigit((unsigned char)p[1]) && isxdigit((unsigned char)p[2])) {
      char hex[3] = {p[1], p[2], 0};
      out[n++] = (char)strtol(hex, NULL, 16);
      p += 3;
    } else {
      out[n++] = *p++;
    }
  }
  if (*p) return -1;
  if (n == 0 || out[n - 1] != '/') out[n++] = '/';
  out[n] = '\0';
  return 0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
  fmu_instance probe;
  fmu_instance *inst;
  char path[1024];
  (void)visible;
  memset(&probe, 0, sizeof probe);
  probe.def = &FMU_MODEL;
  probe.fmi_version = 2;
  probe.instance_name = (char *)(instanceName ? instanceName : "");
  if (!functions || !functions->logger) return NULL; /* nobody to tell */
  probe.cb = *functions;
  if (!functions->allocateMemory || !functions->freeMemory) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2Instantiate: allocateMemory and freeMemory callbacks are required");
    return NULL;
  }
  if (!instanceName || !*instanceName) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2Instantiate: instanceName must be a non-empty string");
    return NULL;
  }
  if (fmuType != fmi2CoSimulation) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2Instantiate: %s supports Co-Simulation only", FMU_MODEL.model_identifier);
    return NULL;
  }
  if (!fmuGUID) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR, "fmi2Instantiate: fmuGUID is NULL");
    return NULL;
  }
  if (resource_uri_to_path(fmuResourceLocation, path, sizeof path) != 0) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2Instantiate: fmuResourceLocation '%s' is not a local file URI",
            fmuResourceLocation ? fmuResourceLocation : "(null)");
    return NULL;
  }
  inst = fmu_core_instance_new(&probe, instanceName, path, loggingOn);
  return fmu_core_accept(inst, fmuGUID, "GUID", "fmi2Instantiate", path);
}

void fmi2FreeInstance(fmi2Component c) { fmu_core_free_logged(c, "fmi2FreeInstance"); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  ENTER(c, ALL_STATES, "fmi2SetDebugLogging");
  return fmu_core_set_debug_logging(inst, loggingOn, nCategories, categories,
                                    "fmi2SetDebugLogging");
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
  ENTER(c, FMU_STATE_INSTANTIATED, "fmi2SetupExperiment");
  return fmu_core_setup_experiment(inst, toleranceDefined, tolerance, startTime, stopTimeDefined,
                                   stopTime, "fmi2SetupExperiment");
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  ENTER(c, FMU_STATE_INSTANTIATED, "fmi2EnterInitializationMode");
  fmu_core_enter_initialization(inst);
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  ENTER(c, FMU_STATE_INITIALIZATION, "fmi2ExitInitializationMode");
  return fmu_core_exit_initialization(inst);
}

fmi2Status fmi2Terminate(fmi2Component c) {
  ENTER(c, FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_STEP_CANCELED,
        "fmi2Terminate");
  inst->state = FMU_STATE_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  ENTER(c, ALL_STATES, "fmi2Reset");
  fmu_core_reset(inst);
  return fmi2OK;
}

/* ---- values ------------------------------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
  return fmu_core_get_values(c, vr, nvr, value, FMU_REAL, sizeof(fmi2Real), -1, "fmi2GetReal");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
  return fmu_core_get_values(c, vr, nvr, value, FMU_INTEGER, sizeof(fmi2Integer), -1,
                             "fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
  return fmu_core_get_values(c, vr, nvr, value, FMU_BOOLEAN, sizeof(fmi2Boolean), -1,
                             "fmi2GetBoolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
  return fmu_core_get_values(c, vr, nvr, (void *)value, FMU_STRING, sizeof(fmi2String), -1,
                             "fmi2GetString");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
  return fmu_core_set_values(c, vr, nvr, value, FMU_REAL, sizeof(fmi2Real), -1, "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
  return fmu_core_set_values(c, vr, nvr, value, FMU_INTEGER, sizeof(fmi2Integer), -1,
                             "fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
  return fmu_core_set_values(c, vr, nvr, value, FMU_BOOLEAN, sizeof(fmi2Boolean), -1,
                             "fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
  return fmu_core_set_values(c, vr, nvr, (const void *)value, FMU_STRING, sizeof(fmi2String), -1,
                             "fmi2SetString");
}

/* ---- FMU state ----------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
  return fmu_core_get_state(c, FMUstate, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
  return fmu_core_set_state(c, FMUstate, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
  return fmu_core_free_state(c, FMUstate, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
  return fmu_core_serialized_state_size(c, FMUstate, size, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
  return fmu_core_serialize_state(c, FMUstate, (unsigned char *)serializedState, size,
                                  "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
  return fmu_core_deserialize_state(c, (const unsigned char *)serializedState, size, FMUstate,
                                    "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
  ENTER(c, GET_STATES, "fmi2GetDirectionalDerivative");
  (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
          "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)");
  return fmi2Error;
}

/* ---- co-simulation ------------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
  ENTER(c, SET_STATES, "fmi2SetRealInputDerivatives");
  (void)vr; (void)nvr; (void)order; (void)value;
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
          "fmi2SetRealInputDerivatives: inputs are held constant over a step "
          "(canInterpolateInputs=false)");
  return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
  ENTER(c, GET_STATES, "fmi2GetRealOutputDerivatives");
  (void)vr; (void)nvr; (void)order; (void)value;
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
          "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)");
  return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  ENTER(c, FMU_STATE_STEP_COMPLETE, "fmi2DoStep");
  (void)noSetFMUStatePriorToCurrentPoint;
  return fmu_core_do_step(inst, currentCommunicationPoint, communicationStepSize, "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
  ENTER(c, ALL_STATES, "fmi2CancelStep");
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
          "fmi2CancelStep: steps are synchronous here; there is no step in progress");
  return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
  ENTER(c, GET_STATES, "fmi2GetStatus");
  (void)s; (void)value;
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
          "fmi2GetStatus: steps are synchronous here; fmi2Pending is never returned");
  return fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
  ENTER(c, GET_STATES, "fmi2GetRealStatus");
  if (s != fmi2LastSuccessfulTime || !value) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2GetRealStatus: only fmi2LastSuccessfulTime is provided");
    return fmi2Error;
  }
  *value = inst->time;
  return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
  ENTER(c, GET_STATES, "fmi2GetIntegerStatus");
  (void)s; (void)value;
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "fmi2GetIntegerStatus: no integer status");
  return fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
  ENTER(c, GET_STATES, "fmi2GetBooleanStatus");
  if (s != fmi2Terminated || !value) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2GetBooleanStatus: only fmi2Terminated is provided");
    return fmi2Error;
  }
  *value = fmi2False;
  return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
  ENTER(c, GET_STATES, "fmi2GetStringStatus");
  (void)s; (void)value;
  fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "fmi2GetStringStatus: no string status");
  return fmi2Error;
}
