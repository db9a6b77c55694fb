/* fmi3_functions.c -- the FMI 3.0 Co-Simulation entry points, shared by every model.
 *
 * The same instance, state machine, value checks (all-or-nothing sets, NaN rejection,
 * settability), logging and model callbacks as the FMI 2.0 entry points (fmu_core.c); this file
 * only translates the FMI 3.0 arguments. Co-Simulation without event mode and without early
 * return; Float64 = the table's Real, Int32 = Integer, Boolean (C bool, stored as int), String.
 * The independent variable `time` has the value reference inst->vt.nvars. Every other function
 * of fmi3Functions.h returns fmi3Error with a logged message. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_core.h"

#define ENTER3(c, allowed, fname)                               \
  fmu_instance *inst = fmu_core_enter((c), (allowed), (fname)); \
  if (!inst) return fmi3Error

#define TIME_VR(c) ((c) ? (long)((fmu_instance *)(c))->vt.nvars : -1L)

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
  ENTER3(c, FMU_ALL_STATES, "fmi3SetDebugLogging");
  return (fmi3Status)fmu_core_set_debug_logging(inst, loggingOn ? 1 : 0, nCategories, categories,
                                                "fmi3SetDebugLogging");
}

/* ---- instance lifetime ------------------------------------------------------------------- */

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
  fmu_instance probe;
  fmu_instance *inst;
  char path[1024];
  size_t n;
  (void)visible; (void)requiredIntermediateVariables; (void)intermediateUpdate;
  memset(&probe, 0, sizeof probe);
  probe.def = &FMU_MODEL;
  probe.instance_name = (char *)(instanceName ? instanceName : "");
  probe.fmi_version = 3;
  probe.env3 = instanceEnvironment;
  probe.log3 = logMessage;
  if (!instanceName || !*instanceName) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi3InstantiateCoSimulation: instanceName must be a non-empty string");
    return NULL;
  }
  if (eventModeUsed) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi3InstantiateCoSimulation: %s has no event mode (hasEventMode=false); "
            "eventModeUsed must be false", FMU_MODEL.model_identifier);
    return NULL;
  }
  if (nRequiredIntermediateVariables > 0) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi3InstantiateCoSimulation: intermediate update is not provided "
            "(providesIntermediateUpdate=false); nRequiredIntermediateVariables must be 0");
    return NULL;
  }
  if (!instantiationToken) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi3InstantiateCoSimulation: instantiationToken is NULL");
    return NULL;
  }
  n = resourcePath ? strlen(resourcePath) : 0;
  if (n == 0 || n + 2 > sizeof path || strncmp(resourcePath, "file:", 5) == 0) {
    fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi3InstantiateCoSimulation: resourcePath '%s' is not a local directory path",
            resourcePath ? resourcePath : "(null)");
    return NULL;
  }
  memcpy(path, resourcePath, n + 1);
  if (path[n - 1] != '/') strcat(path, "/");
  inst = fmu_core_instance_new(&probe, instanceName, path, loggingOn ? 1 : 0);
  (void)earlyReturnAllowed; /* allowed, never used: steps always run to completion */
  return fmu_core_accept(inst, instantiationToken, "instantiationToken",
                         "fmi3InstantiateCoSimulation", path);
}

void fmi3FreeInstance(fmi3Instance c) { fmu_core_free_logged(c, "fmi3FreeInstance"); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
  fmi2Status s;
  ENTER3(c, FMU_STATE_INSTANTIATED, "fmi3EnterInitializationMode");
  s = fmu_core_setup_experiment(inst, toleranceDefined ? 1 : 0, tolerance, startTime,
                                stopTimeDefined ? 1 : 0, stopTime, "fmi3EnterInitializationMode");
  if (s != fmi2OK) return (fmi3Status)s;
  fmu_core_enter_initialization(inst);
  return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
  ENTER3(c, FMU_STATE_INITIALIZATION, "fmi3ExitInitializationMode");
  return (fmi3Status)fmu_core_exit_initialization(inst);
}

fmi3Status fmi3Terminate(fmi3Instance c) {
  ENTER3(c, FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_STEP_CANCELED,
         "fmi3Terminate");
  inst->state = FMU_STATE_TERMINATED;
  return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c) {
  ENTER3(c, FMU_ALL_STATES, "fmi3Reset");
  fmu_core_reset(inst);
  return fmi3OK;
}

/* ---- values ------------------------------------------------------------------------------ */

/* FMI 3.0 passes the length of the value array: one value per (scalar) variable here. */
static int check_n(fmi3Instance c, size_t nvr, size_t nValues, const char *fname) {
  if (nvr == nValues) return 0;
  if (c)
    fmu_log((fmu_instance *)c, fmi2Error, FMU_LOG_STATUS_ERROR,
            "%s: nValues %zu does not match nValueReferences %zu (all variables are scalars)",
            fname, nValues, nvr);
  return -1;
}

#define GET3(fname, type, elem)                                                              \
  if (!c) return fmi3Error;                                                                  \
  if (check_n(c, nvr, nValues, fname)) return fmi3Error;                                     \
  return (fmi3Status)fmu_core_get_values(c, vr, nvr, (void *)values, type, elem, TIME_VR(c), \
                                         fname)
#define SET3(fname, type, elem)                                                                \
  if (!c) return fmi3Error;                                                                    \
  if (check_n(c, nvr, nValues, fname)) return fmi3Error;                                       \
  return (fmi3Status)fmu_core_set_values(c, vr, nvr, (const void *)values, type, elem,         \
                                         TIME_VR(c), fname)

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
  GET3("fmi3GetFloat64", FMU_REAL, sizeof(fmi3Float64));
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
  GET3("fmi3GetInt32", FMU_INTEGER, sizeof(fmi3Int32));
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
  GET3("fmi3GetBoolean", FMU_BOOLEAN, sizeof(fmi3Boolean));
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
  GET3("fmi3GetString", FMU_STRING, sizeof(fmi3String));
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
  SET3("fmi3SetFloat64", FMU_REAL, sizeof(fmi3Float64));
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
  SET3("fmi3SetInt32", FMU_INTEGER, sizeof(fmi3Int32));
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
  SET3("fmi3SetBoolean", FMU_BOOLEAN, sizeof(fmi3Boolean));
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
  SET3("fmi3SetString", FMU_STRING, sizeof(fmi3String));
}

/* ---- FMU state ----------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
  return (fmi3Status)fmu_core_get_state(c, FMUState, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
  return (fmi3Status)fmu_core_set_state(c, FMUState, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
  return (fmi3Status)fmu_core_free_state(c, FMUState, "fmi3FreeFMUState");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size) {
  return (fmi3Status)fmu_core_serialized_state_size(c, FMUState, size,
                                                    "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
  return (fmi3Status)fmu_core_serialize_state(c, FMUState, serializedState, size,
                                              "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
  return (fmi3Status)fmu_core_deserialize_state(c, serializedState, size, FMUState,
                                                "fmi3DeserializeFMUState");
}

/* ---- co-simulation ------------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
  fmi2Status s;
  ENTER3(c, FMU_STATE_STEP_COMPLETE, "fmi3DoStep");
  (void)noSetFMUStatePriorToCurrentPoint;
  if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn and "
            "lastSuccessfulTime must not be NULL");
    return fmi3Error;
  }
  s = fmu_core_do_step(inst, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
  *eventHandlingNeeded = false;
  *terminateSimulation = s == fmi2Error || s == fmi2Fatal;
  *earlyReturn = false;
  *lastSuccessfulTime = inst->time;
  return (fmi3Status)s;
}

/* ---- not provided ---------------------------------------------------------------------------
 * Each returns fmi3Error with a message naming the function and why (the capability flags of
 * modelDescription.xml say the same). */

static fmi3Status unsupported(fmi3Instance c, const char *fname, const char *why) {
  fmu_instance *inst = fmu_core_enter(c, FMU_ALL_STATES | FMU_STATE_FATAL, fname);
  if (inst) fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: not provided (%s)", fname, why);
  return fmi3Error;
}

#define NO_CS_ONLY "this FMU is Co-Simulation only"
#define NO_TYPE "this FMU has no variable of this type"
#define NO_EVENTS "no event mode, no clocks (hasEventMode=false)"

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
  fmu_instance probe;
  (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
  memset(&probe, 0, sizeof probe);
  probe.def = &FMU_MODEL;
  probe.instance_name = (char *)(instanceName ? instanceName : "");
  probe.fmi_version = 3;
  probe.env3 = instanceEnvironment;
  probe.log3 = logMessage;
  fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
          "fmi3InstantiateModelExchange: %s supports Co-Simulation only",
          FMU_MODEL.model_identifier);
  return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
  fmu_instance probe;
  (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
  (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
  memset(&probe, 0, sizeof probe);
  probe.def = &FMU_MODEL;
  probe.instance_name = (char *)(instanceName ? instanceName : "");
  probe.fmi_version = 3;
  probe.env3 = instanceEnvironment;
  probe.log3 = logMessage;
  fmu_log(&probe, fmi2Error, FMU_LOG_STATUS_ERROR,
          "fmi3InstantiateScheduledExecution: %s supports Co-Simulation only",
          FMU_MODEL.model_identifier);
  return NULL;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) {
  return unsupported(c, "fmi3EnterEventMode", NO_EVENTS);
}

#define NO_GET(T, CT)                                                                        \
  fmi3Status fmi3Get##T(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, CT v[],   \
                        size_t nValues) {                                                    \
    (void)vr; (void)nvr; (void)v; (void)nValues;                                             \
    return unsupported(c, "fmi3Get" #T, NO_TYPE);                                            \
  }
#define NO_SET(T, CT)                                                                          \
  fmi3Status fmi3Set##T(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,             \
                        const CT v[], size_t nValues) {                                        \
    (void)vr; (void)nvr; (void)v; (void)nValues;                                               \
    return unsupported(c, "fmi3Set" #T, NO_TYPE);                                              \
  }
NO_GET(Float32, fmi3Float32)
NO_GET(Int8, fmi3Int8)
NO_GET(UInt8, fmi3UInt8)
NO_GET(Int16, fmi3Int16)
NO_GET(UInt16, fmi3UInt16)
NO_GET(UInt32, fmi3UInt32)
NO_GET(Int64, fmi3Int64)
NO_GET(UInt64, fmi3UInt64)
NO_SET(Float32, fmi3Float32)
NO_SET(Int8, fmi3Int8)
NO_SET(UInt8, fmi3UInt8)
NO_SET(Int16, fmi3Int16)
NO_SET(UInt16, fmi3UInt16)
NO_SET(UInt32, fmi3UInt32)
NO_SET(Int64, fmi3Int64)
NO_SET(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
  (void)vr; (void)nvr; (void)valueSizes; (void)values; (void)nValues;
  return unsupported(c, "fmi3GetBinary", NO_TYPE);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
  (void)vr; (void)nvr; (void)valueSizes; (void)values; (void)nValues;
  return unsupported(c, "fmi3SetBinary", NO_TYPE);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
  (void)vr; (void)nvr; (void)values;
  return unsupported(c, "fmi3GetClock", NO_EVENTS);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
  (void)vr; (void)nvr; (void)values;
  return unsupported(c, "fmi3SetClock", NO_EVENTS);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr,
                                               size_t *nDependencies) {
  (void)vr; (void)nDependencies;
  return unsupported(c, "fmi3GetNumberOfVariableDependencies",
                     "the dependencies are in modelDescription.xml");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
  (void)dependent; (void)elementIndicesOfDependent; (void)independents;
  (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
  return unsupported(c, "fmi3GetVariableDependencies",
                     "the dependencies are in modelDescription.xml");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
  (void)sensitivity; (void)nSensitivity;
  return unsupported(c, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives=false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
  (void)sensitivity; (void)nSensitivity;
  return unsupported(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives=false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
  return unsupported(c, "fmi3EnterConfigurationMode", "there are no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
  return unsupported(c, "fmi3ExitConfigurationMode", "there are no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
  (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
  return unsupported(c, "fmi3GetIntervalDecimal", NO_EVENTS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
  return unsupported(c, "fmi3GetIntervalFraction", NO_EVENTS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
  (void)vr; (void)nvr; (void)shifts;
  return unsupported(c, "fmi3GetShiftDecimal", NO_EVENTS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions;
  return unsupported(c, "fmi3GetShiftFraction", NO_EVENTS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
  (void)vr; (void)nvr; (void)intervals;
  return unsupported(c, "fmi3SetIntervalDecimal", NO_EVENTS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions;
  return unsupported(c, "fmi3SetIntervalFraction", NO_EVENTS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
  (void)vr; (void)nvr; (void)shifts;
  return unsupported(c, "fmi3SetShiftDecimal", NO_EVENTS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions;
  return unsupported(c, "fmi3SetShiftFraction", NO_EVENTS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
  return unsupported(c, "fmi3EvaluateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
  (void)discreteStatesNeedUpdate; (void)terminateSimulation;
  (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
  (void)nextEventTimeDefined; (void)nextEventTime;
  return unsupported(c, "fmi3UpdateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
  return unsupported(c, "fmi3EnterContinuousTimeMode", NO_CS_ONLY);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
  (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
  return unsupported(c, "fmi3CompletedIntegratorStep", NO_CS_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
  (void)time;
  return unsupported(c, "fmi3SetTime", NO_CS_ONLY);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
  (void)continuousStates; (void)nContinuousStates;
  return unsupported(c, "fmi3SetContinuousStates", NO_CS_ONLY);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
  (void)derivatives; (void)nContinuousStates;
  return unsupported(c, "fmi3GetContinuousStateDerivatives", NO_CS_ONLY);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
  (void)eventIndicators; (void)nEventIndicators;
  return unsupported(c, "fmi3GetEventIndicators", NO_CS_ONLY);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
  (void)continuousStates; (void)nContinuousStates;
  return unsupported(c, "fmi3GetContinuousStates", NO_CS_ONLY);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
  (void)nominals; (void)nContinuousStates;
  return unsupported(c, "fmi3GetNominalsOfContinuousStates", NO_CS_ONLY);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators) {
  (void)nEventIndicators;
  return unsupported(c, "fmi3GetNumberOfEventIndicators", NO_CS_ONLY);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates) {
  (void)nContinuousStates;
  return unsupported(c, "fmi3GetNumberOfContinuousStates", NO_CS_ONLY);
}

fmi3Status fmi3EnterStepMode(fmi3Instance c) {
  return unsupported(c, "fmi3EnterStepMode", NO_EVENTS);
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
  (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
  return unsupported(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder=0");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
  (void)clockReference; (void)activationTime;
  return unsupported(c, "fmi3ActivateModelPartition", "no Scheduled Execution");
}
