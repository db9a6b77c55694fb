/* fmi2_functions.c -- the FMI 2.0 Co-Simulation entry points, shared by every model.
 *
 * Every function checks its instance pointer, the call sequence (state machine of FMI 2.0,
 * section 4.2.4) and its arguments; an illegal call returns fmi2Error with a logged message and
 * leaves the instance as it was. Setting values is all-or-nothing: a call with one bad value
 * (wrong type, not settable now, NaN, too long a string) changes nothing. */
#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu.h"

#define ALL_STATES                                                                            \
  (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE |              \
   FMU_STATE_STEP_FAILED | FMU_STATE_STEP_CANCELED | FMU_STATE_TERMINATED | FMU_STATE_ERROR)
#define GET_STATES                                                                            \
  (FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED |               \
   FMU_STATE_STEP_CANCELED | FMU_STATE_TERMINATED | FMU_STATE_ERROR)
#define SET_STATES (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE)

static const char *state_name(fmu_state s) {
  switch (s) {
    case FMU_STATE_INSTANTIATED: return "Instantiated";
    case FMU_STATE_INITIALIZATION: return "InitializationMode";
    case FMU_STATE_STEP_COMPLETE: return "StepComplete";
    case FMU_STATE_STEP_FAILED: return "StepFailed";
    case FMU_STATE_STEP_CANCELED: return "StepCanceled";
    case FMU_STATE_TERMINATED: return "Terminated";
    case FMU_STATE_ERROR: return "Error";
    default: return "Fatal";
  }
}

/* Returns the instance when `c` is one and the call is allowed in its state, else NULL. */
static fmu_instance *enter(fmi2Component c, unsigned allowed, const char *fname) {
  fmu_instance *inst = (fmu_instance *)c;
  if (!inst) return NULL;
  if (inst->logging_on && (inst->log_mask & FMU_LOG_CALLS))
    fmu_log(inst, fmi2OK, FMU_LOG_CALLS, "%s", fname);
  if (!(inst->state & allowed)) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: not allowed in state %s", fname,
            state_name(inst->state));
    return NULL;
  }
  return inst;
}

#define ENTER(c, allowed, fname)                       \
  fmu_instance *inst = enter((c), (allowed), (fname)); \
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

static void instance_free(fmu_instance *inst) {
  if (!inst) return;
  if (inst->runtime && inst->def->runtime_free) inst->def->runtime_free(inst);
  fmu_free(inst, inst->vt.vars);
  fmu_free(inst, inst->vt.arena);
  fmu_free(inst, inst->vt.dep_pool);
  fmu_free(inst, inst->data);
  fmu_free(inst, inst->data_at_start);
  fmu_free(inst, inst->instance_name);
  fmu_free(inst, inst);
}

static fmu_instance *instance_new(const fmu_model_def *def, const char *name,
                                  const fmi2CallbackFunctions *cb, int standalone,
                                  const char *resource_dir, int logging_on) {
  fmu_instance tmp;
  fmu_instance *inst;
  size_t nlen = strlen(name) + 1;
  memset(&tmp, 0, sizeof tmp);
  tmp.def = def;
  tmp.standalone = standalone;
  if (cb) tmp.cb = *cb;
  inst = (fmu_instance *)fmu_calloc(&tmp, 1, sizeof *inst);
  if (!inst) return NULL;
  *inst = tmp;
  inst->instance_name = (char *)fmu_calloc(inst, nlen, 1);
  if (inst->instance_name) memcpy(inst->instance_name, name, nlen);
  inst->logging_on = logging_on;
  inst->log_mask = ~0u;
  inst->vt.capacity = def->max_vars;
  inst->vt.arena_size = (size_t)def->max_vars * 160u;
  inst->vt.dep_capacity = def->max_vars * 4 + 256;
  inst->vt.vars = (fmu_var *)fmu_calloc(inst, (size_t)def->max_vars, sizeof(fmu_var));
  inst->vt.arena = (char *)fmu_calloc(inst, inst->vt.arena_size, 1);
  inst->vt.dep_pool =
      (fmi2ValueReference *)fmu_calloc(inst, (size_t)inst->vt.dep_capacity, sizeof(fmi2ValueReference));
  inst->data = fmu_calloc(inst, 1, def->data_size);
  inst->data_at_start = fmu_calloc(inst, 1, def->data_size);
  if (!inst->instance_name || !inst->vt.vars || !inst->vt.arena || !inst->vt.dep_pool ||
      !inst->data || !inst->data_at_start) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "out of memory while instantiating");
    instance_free(inst);
    return NULL;
  }
  if (strlen(resource_dir) >= sizeof inst->resource_dir) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "resource path too long");
    instance_free(inst);
    return NULL;
  }
  strcpy(inst->resource_dir, resource_dir);
  if (def->build(inst, inst->resource_dir) != 0 || inst->vt.overflow) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "the model could not be built from %s",
            inst->resource_dir);
    instance_free(inst);
    return NULL;
  }
  fmu_derive_guid(inst, inst->guid);
  memcpy(inst->data_at_start, inst->data, def->data_size);
  if (def->runtime_create && def->runtime_create(inst) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "could not create the solver runtime");
    instance_free(inst);
    return NULL;
  }
  inst->state = FMU_STATE_INSTANTIATED;
  inst->outputs_dirty = 1;
  return inst;
}

fmu_instance *fmu_instantiate_standalone(const fmu_model_def *def, const char *resource_dir) {
  char path[1024];
  size_t n = strlen(resource_dir);
  if (n == 0 || n + 2 > sizeof path) return NULL;
  memcpy(path, resource_dir, n + 1);
  if (path[n - 1] != '/') strcat(path, "/");
  return instance_new(def, "standalone", NULL, 1, path, 0);
}

void fmu_free_standalone(fmu_instance *inst) { instance_free(inst); }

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
  inst = instance_new(&FMU_MODEL, instanceName, functions, 0, path, loggingOn);
  if (!inst) return NULL;
  if (strcmp(inst->guid, fmuGUID) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2Instantiate: GUID mismatch: modelDescription.xml says %s but the model built "
            "from %s has %s (are resources/ and the binary from the same build?)",
            fmuGUID, path, inst->guid);
    instance_free(inst);
    return NULL;
  }
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS, "instantiated %s (%d variables) from %s",
          FMU_MODEL.model_identifier, inst->vt.nvars, path);
  return inst;
}

void fmi2FreeInstance(fmi2Component c) {
  fmu_instance *inst = (fmu_instance *)c;
  if (!inst) return;
  if (inst->logging_on && (inst->log_mask & FMU_LOG_CALLS))
    fmu_log(inst, fmi2OK, FMU_LOG_CALLS, "fmi2FreeInstance");
  instance_free(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  size_t i;
  unsigned mask = 0;
  ENTER(c, ALL_STATES, "fmi2SetDebugLogging");
  if (nCategories > 0 && !categories) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "fmi2SetDebugLogging: categories is NULL");
    return fmi2Error;
  }
  for (i = 0; i < nCategories; ++i) {
    const char *cat = categories[i];
    int k;
    unsigned bit = 0;
    if (!cat) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
              "fmi2SetDebugLogging: category %zu is NULL; nothing was changed", i);
      return fmi2Error;
    }
    if (strcmp(cat, "logStatusError") == 0) bit = FMU_LOG_STATUS_ERROR;
    else if (strcmp(cat, "logStatusWarning") == 0) bit = FMU_LOG_STATUS_WARNING;
    else if (strcmp(cat, "logEvents") == 0) bit = FMU_LOG_EVENTS;
    else if (strcmp(cat, "logCalls") == 0) bit = FMU_LOG_CALLS;
    for (k = 0; k < 4 && !bit && inst->def->log_categories_extra[k]; ++k)
      if (strcmp(cat, inst->def->log_categories_extra[k]) == 0) bit = FMU_LOG_MODEL0 << k;
    if (!bit) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
              "fmi2SetDebugLogging: unknown log category '%s'; nothing was changed", cat);
      return fmi2Error;
    }
    mask |= bit;
  }
  inst->logging_on = loggingOn ? 1 : 0;
  inst->log_mask = nCategories == 0 ? ~0u : mask;
  return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
  ENTER(c, FMU_STATE_INSTANTIATED, "fmi2SetupExperiment");
  if (!isfinite(startTime) || (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) ||
      (toleranceDefined && !(isfinite(tolerance) && tolerance > 0))) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2SetupExperiment: invalid arguments (startTime %g, stopTime %g defined %d, "
            "tolerance %g defined %d)",
            startTime, stopTime, (int)stopTimeDefined, tolerance, (int)toleranceDefined);
    return fmi2Error;
  }
  inst->start_time = startTime;
  inst->time = startTime;
  inst->stop_time_defined = stopTimeDefined ? 1 : 0;
  inst->stop_time = stopTime;
  inst->tolerance_defined = toleranceDefined ? 1 : 0;
  inst->tolerance = tolerance;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  ENTER(c, FMU_STATE_INSTANTIATED, "fmi2EnterInitializationMode");
  inst->time = inst->start_time;
  inst->state = FMU_STATE_INITIALIZATION;
  inst->outputs_dirty = 1;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  fmi2Status s;
  ENTER(c, FMU_STATE_INITIALIZATION, "fmi2ExitInitializationMode");
  s = inst->def->exit_initialization ? inst->def->exit_initialization(inst) : fmi2OK;
  if (s > fmi2Warning) {
    inst->state = FMU_STATE_ERROR;
    return s;
  }
  inst->state = FMU_STATE_STEP_COMPLETE;
  inst->outputs_dirty = 1;
  return s;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  ENTER(c, FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_STEP_CANCELED,
        "fmi2Terminate");
  inst->state = FMU_STATE_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  ENTER(c, ALL_STATES, "fmi2Reset");
  memcpy(inst->data, inst->data_at_start, inst->def->data_size);
  if (inst->def->state_restored) inst->def->state_restored(inst);
  inst->time = 0.0;
  inst->start_time = 0.0;
  inst->stop_time_defined = 0;
  inst->tolerance_defined = 0;
  inst->state = FMU_STATE_INSTANTIATED;
  inst->outputs_dirty = 1;
  return fmi2OK;
}

/* ---- values ------------------------------------------------------------------------------ */

static int check_vrs(fmu_instance *inst, const fmi2ValueReference vr[], size_t nvr, fmu_type type,
                     const char *fname) {
  size_t i;
  static const char *const tname[] = {"Real", "Integer", "Boolean", "String"};
  if (nvr > 0 && !vr) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: vr is NULL", fname);
    return -1;
  }
  for (i = 0; i < nvr; ++i) {
    if (vr[i] >= (fmi2ValueReference)inst->vt.nvars) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: unknown value reference %u", fname,
              vr[i]);
      return -1;
    }
    if (inst->vt.vars[vr[i]].type != type) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: variable '%s' (vr %u) is not a %s",
              fname, inst->vt.vars[vr[i]].name, vr[i], tname[type]);
      return -1;
    }
  }
  return 0;
}

static int check_settable(fmu_instance *inst, const fmu_var *v, fmi2ValueReference vr,
                          const char *fname) {
  const char *why = NULL;
  switch (v->causality) {
    case FMU_INPUT:
      break;
    case FMU_PARAMETER:
      if (v->variability == FMU_FIXED &&
          !(inst->state & (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION)))
        why = "is a fixed parameter and can only be set before fmi2ExitInitializationMode";
      break;
    default:
      why = "is not an input or a parameter";
  }
  if (!why && v->variability == FMU_CONSTANT) why = "is a constant";
  if (why) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: variable '%s' (vr %u) %s", fname,
            v->name, vr, why);
    return -1;
  }
  return 0;
}

static void *value_ptr(fmu_instance *inst, fmi2ValueReference vr) {
  return (char *)inst->data + inst->vt.vars[vr].offset;
}

static void refresh_outputs(fmu_instance *inst) {
  if (inst->outputs_dirty && inst->def->update_outputs &&
      (inst->state & (FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE))) {
    inst->def->update_outputs(inst);
  }
  if (inst->state & (FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE)) inst->outputs_dirty = 0;
}

/* Get: check state, references, types and the array, refresh outputs, copy elem-size values. */
static fmi2Status get_values(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                             void *value, fmu_type type, size_t elem, const char *fname) {
  size_t i;
  ENTER(c, GET_STATES, fname);
  if (check_vrs(inst, vr, nvr, type, fname)) return fmi2Error;
  if (nvr > 0 && !value) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: value is NULL", fname);
    return fmi2Error;
  }
  refresh_outputs(inst);
  for (i = 0; i < nvr; ++i) {
    if (type == FMU_STRING)
      ((fmi2String *)value)[i] = (const char *)value_ptr(inst, vr[i]);
    else
      memcpy((char *)value + i * elem, value_ptr(inst, vr[i]), elem);
  }
  return fmi2OK;
}

/* The value a set would store, or an error (logged) that rejects the whole call. */
static int check_value(fmu_instance *inst, const fmu_var *v, fmu_type type, const void *value,
                       size_t i, const char *fname) {
  if (type == FMU_REAL && !isfinite(((const double *)value)[i])) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "%s: non-finite value %g for '%s' rejected; nothing was set", fname,
            ((const double *)value)[i], v->name);
    return -1;
  }
  if (type == FMU_STRING) {
    const char *str = ((const fmi2String *)value)[i];
    if (!str || strlen(str) >= FMU_STRING_LEN) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
              "%s: value for '%s' is NULL or longer than %d characters; nothing was set", fname,
              v->name, FMU_STRING_LEN - 1);
      return -1;
    }
  }
  return 0;
}

/* Set, all or nothing: every reference, its settability and its value are checked first. */
static fmi2Status set_values(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                             const void *value, fmu_type type, size_t elem, const char *fname) {
  size_t i;
  ENTER(c, SET_STATES, fname);
  if (check_vrs(inst, vr, nvr, type, fname)) return fmi2Error;
  if (nvr > 0 && !value) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "%s: value is NULL", fname);
    return fmi2Error;
  }
  for (i = 0; i < nvr; ++i) {
    const fmu_var *v = &inst->vt.vars[vr[i]];
    if (check_settable(inst, v, vr[i], fname) || check_value(inst, v, type, value, i, fname))
      return fmi2Error;
  }
  for (i = 0; i < nvr; ++i) {
    void *dst = value_ptr(inst, vr[i]);
    if (type == FMU_STRING) {
      strcpy((char *)dst, ((const fmi2String *)value)[i]);
    } else if (type == FMU_BOOLEAN) {
      int b = ((const fmi2Boolean *)value)[i] ? 1 : 0;
      memcpy(dst, &b, sizeof b);
    } else {
      memcpy(dst, (const char *)value + i * elem, elem);
    }
  }
  if (nvr) inst->outputs_dirty = 1;
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
  return get_values(c, vr, nvr, value, FMU_REAL, sizeof(fmi2Real), "fmi2GetReal");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
  return get_values(c, vr, nvr, value, FMU_INTEGER, sizeof(fmi2Integer), "fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
  return get_values(c, vr, nvr, value, FMU_BOOLEAN, sizeof(fmi2Boolean), "fmi2GetBoolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
  return get_values(c, vr, nvr, (void *)value, FMU_STRING, sizeof(fmi2String), "fmi2GetString");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
  return set_values(c, vr, nvr, value, FMU_REAL, sizeof(fmi2Real), "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
  return set_values(c, vr, nvr, value, FMU_INTEGER, sizeof(fmi2Integer), "fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
  return set_values(c, vr, nvr, value, FMU_BOOLEAN, sizeof(fmi2Boolean), "fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
  return set_values(c, vr, nvr, (const void *)value, FMU_STRING, sizeof(fmi2String),
                    "fmi2SetString");
}

/* ---- FMU state ----------------------------------------------------------------------------- */

#define STATE_MAGIC UINT64_C(0x31554d46524b5344) /* "DSKRFMU1" */

typedef struct {
  uint64_t magic;
  char guid[64];
  uint64_t data_size;
  double time, start_time, stop_time;
  int32_t fsm_state, stop_time_defined;
} state_header;

typedef struct {
  state_header h;
  /* followed by data_size bytes of model data */
} fmu_saved_state;

static unsigned char *saved_data(fmu_saved_state *s) { return (unsigned char *)(s + 1); }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
  fmu_saved_state *s;
  ENTER(c, ALL_STATES, "fmi2GetFMUstate");
  if (!FMUstate) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "fmi2GetFMUstate: FMUstate is NULL");
    return fmi2Error;
  }
  s = (fmu_saved_state *)*FMUstate;
  if (s && (s->h.magic != STATE_MAGIC || s->h.data_size != inst->def->data_size)) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2GetFMUstate: *FMUstate is not a state of this FMU (pass NULL for a new one)");
    return fmi2Error;
  }
  if (!s) {
    s = (fmu_saved_state *)fmu_calloc(inst, 1, sizeof *s + inst->def->data_size);
    if (!s) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "fmi2GetFMUstate: out of memory");
      return fmi2Error;
    }
  }
  s->h.magic = STATE_MAGIC;
  memcpy(s->h.guid, inst->guid, sizeof s->h.guid);
  s->h.data_size = inst->def->data_size;
  s->h.time = inst->time;
  s->h.start_time = inst->start_time;
  s->h.stop_time = inst->stop_time;
  s->h.fsm_state = (int32_t)inst->state;
  s->h.stop_time_defined = inst->stop_time_defined;
  memcpy(saved_data(s), inst->data, inst->def->data_size);
  *FMUstate = s;
  return fmi2OK;
}

static int valid_state(fmu_instance *inst, const fmu_saved_state *s, const char *fname) {
  if (!s || s->h.magic != STATE_MAGIC || s->h.data_size != inst->def->data_size ||
      memcmp(s->h.guid, inst->guid, sizeof s->h.guid) != 0 ||
      !(s->h.fsm_state & ALL_STATES) || (s->h.fsm_state & (s->h.fsm_state - 1))) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "%s: not a state of this FMU (wrong model, build or corrupted)", fname);
    return 0;
  }
  return 1;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
  fmu_saved_state *s = (fmu_saved_state *)FMUstate;
  ENTER(c, ALL_STATES, "fmi2SetFMUstate");
  if (!valid_state(inst, s, "fmi2SetFMUstate")) return fmi2Error;
  memcpy(inst->data, saved_data(s), inst->def->data_size);
  inst->time = s->h.time;
  inst->start_time = s->h.start_time;
  inst->stop_time = s->h.stop_time;
  inst->stop_time_defined = s->h.stop_time_defined;
  inst->state = (fmu_state)s->h.fsm_state;
  inst->outputs_dirty = 1;
  if (inst->def->state_restored) inst->def->state_restored(inst);
  return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
  ENTER(c, ALL_STATES, "fmi2FreeFMUstate");
  if (!FMUstate) return fmi2OK;
  fmu_free(inst, *FMUstate);
  *FMUstate = NULL;
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
  ENTER(c, ALL_STATES, "fmi2SerializedFMUstateSize");
  if (!size || !valid_state(inst, (fmu_saved_state *)FMUstate, "fmi2SerializedFMUstateSize"))
    return fmi2Error;
  *size = sizeof(fmu_saved_state) + inst->def->data_size;
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
  size_t need;
  ENTER(c, ALL_STATES, "fmi2SerializeFMUstate");
  need = sizeof(fmu_saved_state) + inst->def->data_size;
  if (!valid_state(inst, (fmu_saved_state *)FMUstate, "fmi2SerializeFMUstate")) return fmi2Error;
  if (!serializedState || size < need) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2SerializeFMUstate: buffer of %zu bytes is too small (%zu needed)", size, need);
    return fmi2Error;
  }
  memcpy(serializedState, FMUstate, need);
  return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
  size_t need;
  fmu_saved_state *s;
  state_header h;
  ENTER(c, ALL_STATES, "fmi2DeSerializeFMUstate");
  need = sizeof(fmu_saved_state) + inst->def->data_size;
  if (!serializedState || !FMUstate || size != need) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2DeSerializeFMUstate: expected %zu bytes, got %zu", need, size);
    return fmi2Error;
  }
  memcpy(&h, serializedState, sizeof h);
  if (!valid_state(inst, (const fmu_saved_state *)(const void *)&h, "fmi2DeSerializeFMUstate"))
    return fmi2Error;
  s = (fmu_saved_state *)fmu_calloc(inst, 1, need);
  if (!s) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "fmi2DeSerializeFMUstate: out of memory");
    return fmi2Error;
  }
  memcpy(s, serializedState, need);
  /* *FMUstate is an output only (FMI 2.0, 2.1.8): whatever it held is not ours to free. */
  *FMUstate = s;
  return fmi2OK;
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
  fmi2Status s;
  double t = currentCommunicationPoint, h = communicationStepSize;
  double tol;
  ENTER(c, FMU_STATE_STEP_COMPLETE, "fmi2DoStep");
  (void)noSetFMUStatePriorToCurrentPoint;
  if (!isfinite(t) || !isfinite(h) || h <= 0.0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2DoStep: communication step size must be positive and finite (t=%g, h=%g)", t, h);
    return fmi2Error;
  }
  tol = 1e-9 * (fabs(inst->time) > 1.0 ? fabs(inst->time) : 1.0);
  if (fabs(t - inst->time) > tol) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2DoStep: currentCommunicationPoint %.17g does not match the FMU time %.17g", t,
            inst->time);
    return fmi2Error;
  }
  if (inst->stop_time_defined && t + h > inst->stop_time + tol) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "fmi2DoStep: step to %.17g goes beyond the stop time %.17g", t + h, inst->stop_time);
    return fmi2Error;
  }
  s = inst->def->do_step(inst, inst->time, h);
  inst->outputs_dirty = 1;
  switch (s) {
    case fmi2OK:
    case fmi2Warning:
      inst->time = t + h;
      break;
    case fmi2Discard:
      inst->state = FMU_STATE_STEP_FAILED;
      break;
    case fmi2Fatal:
      inst->state = FMU_STATE_FATAL;
      break;
    default:
      inst->state = FMU_STATE_ERROR;
      s = fmi2Error;
  }
  return s;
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
