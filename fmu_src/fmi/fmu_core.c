/* fmu_core.c -- what the FMI 2.0 and FMI 3.0 entry points share (see fmu_core.h): the instance,
 * the call-sequence checks, the value checks (all-or-nothing sets, NaN rejection, settability),
 * the FMU-state copy and the step bookkeeping. Where the versions differ (the Boolean
 * representation, FMI 3.0's `time` variable, names in messages) inst->fmi_version decides. */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_core.h"

static int is3(const fmu_instance *inst) { return inst->fmi_version == 3; }

static const char *state_name(const fmu_instance *inst) {
  switch (inst->state) {
    case FMU_STATE_INSTANTIATED: return "Instantiated";
    case FMU_STATE_INITIALIZATION: return "InitializationMode";
    case FMU_STATE_STEP_COMPLETE: return is3(inst) ? "StepMode" : "StepComplete";
    case FMU_STATE_STEP_FAILED: return "StepFailed";
    case FMU_STATE_STEP_CANCELED: return "StepCanceled";
    case FMU_STATE_TERMINATED: return "Terminated";
    case FMU_STATE_ERROR: return "Error";
    default: return "Fatal";
  }
}

fmu_instance *fmu_core_enter(void *c, unsigned allowed, const char *fname) {
  fmu_instance *inst = (fmu_instance *)c;
  if (!inst) return NULL;
  fmu_log(inst, fmi2OK, FMU_LOG_CALLS, "%s", fname);
  if (!(inst->state & allowed)) {
    fmu_error(inst, fname, "not allowed in state %s", state_name(inst));
    return NULL;
  }
  return inst;
}

fmi2Status fmu_core_refuse(void *c, unsigned allowed, const char *fname, const char *why) {
  fmu_instance *inst = fmu_core_enter(c, allowed, fname);
  return inst ? fmu_error(inst, fname, "%s", why) : fmi2Error;
}

int fmu_core_dir_path(const char *dir, char *out, size_t size) {
  size_t n = dir ? strlen(dir) : 0;
  if (n == 0 || n + 2 > size) return -1;
  memcpy(out, dir, n + 1);
  if (out[n - 1] != '/') strcat(out, "/");
  return 0;
}

/* ---- instance lifetime ------------------------------------------------------------------- */

void fmu_core_instance_free(fmu_instance *inst) {
  if (!inst) return;
  if (inst->runtime && inst->def->runtime_free) inst->def->runtime_free(inst);
  fmu_free(inst, inst->vt.vars);
  fmu_free(inst, inst->vt.arena);
  fmu_free(inst, inst->vt.dep_pool);
  fmu_free(inst, inst->vars);
  fmu_free(inst, inst->vars_at_start);
  fmu_free(inst, inst->instance_name);
  fmu_free(inst, inst);
}

fmu_instance *fmu_core_accept(fmu_instance *inst, const char *expected, const char *what,
                              const char *fname, const char *resource_dir) {
  if (!inst) return NULL;
  if (strcmp(inst->guid, expected) != 0) {
    fmu_error(inst, fname,
              "%s mismatch: modelDescription.xml says %s but the model built from %s has %s "
              "(are resources/ and the binary from the same build?)",
              what, expected, resource_dir, inst->guid);
    fmu_core_instance_free(inst);
    return NULL;
  }
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS, "instantiated %s (%d variables, FMI %d.0) from %s",
          inst->def->model_identifier, inst->vt.nvars, inst->fmi_version, resource_dir);
  return inst;
}

void fmu_core_free_logged(void *c, const char *fname) {
  fmu_core_instance_free(fmu_core_enter(c, ~0u, fname)); /* allowed in every state */
}

fmu_instance *fmu_core_instance_new(const fmu_instance *proto, const char *name,
                                    const char *resource_dir, int logging_on) {
  fmu_instance tmp;
  fmu_instance *inst;
  const fmu_model_def *def = proto->def;
  size_t nlen = strlen(name) + 1;
  memset(&tmp, 0, sizeof tmp);
  tmp.def = def;
  tmp.standalone = proto->standalone;
  tmp.cb = proto->cb;
  tmp.fmi_version = proto->fmi_version;
  tmp.env3 = proto->env3;
  tmp.log3 = proto->log3;
  inst = (fmu_instance *)fmu_calloc(&tmp, 1, sizeof *inst);
  if (!inst) return NULL;
  *inst = tmp;
  inst->instance_name = (char *)fmu_calloc(inst, nlen, 1);
  if (inst->instance_name) memcpy(inst->instance_name, name, nlen);
  inst->logging_on = logging_on;
  inst->log_mask = ~0u;
  inst->vt.capacity = def->max_vars;
  inst->vt.arena_size = (size_t)def->max_vars * 160u;
  inst->vt.dep_capacity = def->max_vars * 16 + 256;
  inst->vt.vars = (fmu_var *)fmu_calloc(inst, (size_t)def->max_vars, sizeof(fmu_var));
  inst->vt.arena = (char *)fmu_calloc(inst, inst->vt.arena_size, 1);
  inst->vt.dep_pool = (fmu_dep *)fmu_calloc(inst, (size_t)inst->vt.dep_capacity, sizeof(fmu_dep));
  inst->vars = fmu_calloc(inst, 1, def->vars_size);
  inst->vars_at_start = fmu_calloc(inst, 1, def->vars_size);
  if (!inst->instance_name || !inst->vt.vars || !inst->vt.arena || !inst->vt.dep_pool ||
      !inst->vars || !inst->vars_at_start) {
    fmu_error(inst, NULL, "out of memory while instantiating");
    fmu_core_instance_free(inst);
    return NULL;
  }
  if (strlen(resource_dir) >= sizeof inst->resource_dir) {
    fmu_error(inst, NULL, "resource path too long");
    fmu_core_instance_free(inst);
    return NULL;
  }
  strcpy(inst->resource_dir, resource_dir);
  if (def->build(inst, inst->resource_dir) != 0 || inst->vt.overflow ||
      fmu_core_check_names(inst) != 0) {
    fmu_error(inst, NULL, "the model could not be built from %s", inst->resource_dir);
    fmu_core_instance_free(inst);
    return NULL;
  }
  if (is3(inst))
    fmu_derive_guid3(inst, inst->guid);
  else
    fmu_derive_guid(inst, inst->guid);
  memcpy(inst->vars_at_start, inst->vars, def->vars_size);
  if (def->runtime_create && def->runtime_create(inst) != 0) {
    fmu_error(inst, NULL, "could not create the solver runtime");
    fmu_core_instance_free(inst);
    return NULL;
  }
  inst->state = FMU_STATE_INSTANTIATED;
  inst->outputs_dirty = 1;
  return inst;
}

fmu_instance *fmu_instantiate_standalone(const fmu_model_def *def, const char *resource_dir) {
  fmu_instance proto;
  char path[1024];
  if (fmu_core_dir_path(resource_dir, path, sizeof path) != 0) return NULL;
  memset(&proto, 0, sizeof proto);
  proto.def = def;
  proto.standalone = 1;
  return fmu_core_instance_new(&proto, "standalone", path, 0);
}

void fmu_free_standalone(fmu_instance *inst) { fmu_core_instance_free(inst); }

/* ---- logging, experiment, modes ---------------------------------------------------------- */

/* The bit of a log category name, 0 when the FMU has no such category. */
static unsigned category_bit(const fmu_instance *inst, const char *name) {
  const fmu_log_category *c;
  int k;
  for (c = fmu_log_categories; c->name; ++c)
    if (strcmp(name, c->name) == 0) return c->bit;
  for (k = 0; k < 4 && inst->def->log_categories_extra[k]; ++k)
    if (strcmp(name, inst->def->log_categories_extra[k]) == 0) return FMU_LOG_MODEL0 << k;
  return 0;
}

fmi2Status fmu_core_set_debug_logging(fmu_instance *inst, int logging_on, size_t n,
                                      const char *const categories[], const char *fname) {
  size_t i;
  unsigned mask = 0;
  if (n > 0 && !categories) return fmu_error(inst, fname, "categories is NULL");
  for (i = 0; i < n; ++i) {
    unsigned bit;
    if (!categories[i])
      return fmu_error(inst, fname, "category %zu is NULL; nothing was changed", i);
    bit = category_bit(inst, categories[i]);
    if (!bit)
      return fmu_error(inst, fname, "unknown log category '%s'; nothing was changed",
                       categories[i]);
    mask |= bit;
  }
  inst->logging_on = logging_on ? 1 : 0;
  inst->log_mask = n == 0 ? ~0u : mask;
  return fmi2OK;
}

int fmu_core_tolerance_ok(double tolerance) { return isfinite(tolerance) && tolerance > 0.0; }

fmi2Status fmu_core_setup_experiment(fmu_instance *inst, int tolerance_defined, double tolerance,
                                     double start_time, int stop_time_defined, double stop_time,
                                     const char *fname) {
  if (!isfinite(start_time) ||
      (stop_time_defined && !(isfinite(stop_time) && stop_time >= start_time)) ||
      (tolerance_defined && !fmu_core_tolerance_ok(tolerance)))
    return fmu_error(inst, fname,
                     "invalid arguments (startTime %g, stopTime %g defined %d, "
                     "tolerance %g defined %d)",
                     start_time, stop_time, stop_time_defined, tolerance, tolerance_defined);
  inst->start_time = start_time;
  inst->time = start_time;
  inst->stop_time_defined = stop_time_defined ? 1 : 0;
  inst->stop_time = stop_time;
  inst->tolerance_defined = tolerance_defined ? 1 : 0;
  inst->tolerance = tolerance;
  return fmi2OK;
}

void fmu_core_enter_initialization(fmu_instance *inst) {
  inst->time = inst->start_time;
  inst->state = FMU_STATE_INITIALIZATION;
  inst->outputs_dirty = 1;
}

fmi2Status fmu_core_exit_initialization(fmu_instance *inst) {
  fmi2Status s = inst->def->exit_initialization ? inst->def->exit_initialization(inst) : fmi2OK;
  if (s > fmi2Warning) {
    inst->state = FMU_STATE_ERROR;
    return s;
  }
  inst->state = FMU_STATE_STEP_COMPLETE;
  inst->outputs_dirty = 1;
  return s;
}

fmi2Status fmu_core_terminate(fmu_instance *inst) {
  inst->state = FMU_STATE_TERMINATED;
  return fmi2OK;
}

fmi2Status fmu_core_reset(fmu_instance *inst) {
  memcpy(inst->vars, inst->vars_at_start, inst->def->vars_size);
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

/* The table index of value reference vr: FMU_TIME for FMI 3.0's `time` (value reference 0),
 * FMU_UNKNOWN_VR for none. */
#define FMU_TIME (-1L)
#define FMU_UNKNOWN_VR (-2L)
static long table_index(const fmu_instance *inst, unsigned vr) {
  unsigned base = fmu_value_reference(inst, 0);
  if (base > 0 && vr == FMU3_TIME_VR) return FMU_TIME;
  if (vr < base || vr - base >= (unsigned)inst->vt.nvars) return FMU_UNKNOWN_VR;
  return (long)(vr - base);
}

/* The references, their types and the value array of a get or set: fmi2OK or fmi2Error (logged). */
static fmi2Status check_access(fmu_instance *inst, const unsigned vr[], size_t nvr,
                               const void *value, fmu_type type, const char *fname) {
  size_t i;
  static const char *const tname2[] = {"Real", "Integer", "Boolean", "String"};
  static const char *const tname3[] = {"Float64", "Int32", "Boolean", "String"};
  const char *const *tname = is3(inst) ? tname3 : tname2;
  if (nvr > 0 && !vr) return fmu_error(inst, fname, "vr is NULL");
  for (i = 0; i < nvr; ++i) {
    long k = table_index(inst, vr[i]);
    if (k == FMU_TIME) {
      if (type != FMU_REAL)
        return fmu_error(inst, fname, "variable 'time' (vr %u) is not a %s", vr[i], tname[type]);
      continue;
    }
    if (k == FMU_UNKNOWN_VR) return fmu_error(inst, fname, "unknown value reference %u", vr[i]);
    if (inst->vt.vars[k].type != type)
      return fmu_error(inst, fname, "variable '%s' (vr %u) is not a %s", inst->vt.vars[k].name,
                       vr[i], tname[type]);
  }
  if (nvr > 0 && !value) return fmu_error(inst, fname, "value is NULL");
  return fmi2OK;
}

static fmi2Status check_settable(fmu_instance *inst, const fmu_var *v, unsigned vr,
                                 const char *fname) {
  const char *name = v->name;
  if (v->causality != FMU_INPUT && v->causality != FMU_PARAMETER)
    return fmu_error(inst, fname, "variable '%s' (vr %u) is not an input or a parameter", name, vr);
  if (v->causality == FMU_PARAMETER && v->variability == FMU_FIXED &&
      !(inst->state & (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION)))
    return fmu_error(inst, fname,
                     "variable '%s' (vr %u) is a fixed parameter and can only be set before "
                     "fmi%dExitInitializationMode",
                     name, vr, is3(inst) ? 3 : 2);
  if (v->variability == FMU_CONSTANT)
    return fmu_error(inst, fname, "variable '%s' (vr %u) is a constant", name, vr);
  return fmi2OK;
}

/* The value of value reference vr (checked by check_access, not `time`). */
static void *value_ptr(fmu_instance *inst, unsigned vr) {
  return (char *)inst->vars + inst->vt.vars[table_index(inst, vr)].offset;
}

/* The outputs after a set or a step, recomputed once before the next get (Initialization Mode
 * and step mode). A failed update (the model logged why) fails the get: Error state. */
static fmi2Status refresh_outputs(fmu_instance *inst) {
  fmi2Status s = fmi2OK;
  if (!(inst->state & (FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE))) return fmi2OK;
  if (inst->outputs_dirty && inst->def->update_outputs) s = inst->def->update_outputs(inst);
  if (s > fmi2Warning) {
    inst->state = s == fmi2Fatal ? FMU_STATE_FATAL : FMU_STATE_ERROR;
    return s == fmi2Fatal ? fmi2Fatal : fmi2Error;
  }
  inst->outputs_dirty = 0;
  return s;
}

/* Get: check references, types and the array, refresh outputs, copy elem-size values. */
fmi2Status fmu_core_get_values(fmu_instance *inst, const unsigned vr[], size_t nvr, void *value,
                               fmu_type type, size_t elem, const char *fname) {
  size_t i;
  fmi2Status s;
  if (check_access(inst, vr, nvr, value, type, fname) != fmi2OK) return fmi2Error;
  s = refresh_outputs(inst);
  if (s > fmi2Warning) return s;
  for (i = 0; i < nvr; ++i) {
    if (table_index(inst, vr[i]) == FMU_TIME) {
      ((double *)value)[i] = inst->time;
    } else if (type == FMU_STRING) {
      ((const char **)value)[i] = (const char *)value_ptr(inst, vr[i]);
    } else if (type == FMU_BOOLEAN && elem == sizeof(bool)) {
      int b;
      memcpy(&b, value_ptr(inst, vr[i]), sizeof b);
      ((bool *)value)[i] = b != 0;
    } else {
      memcpy((char *)value + i * elem, value_ptr(inst, vr[i]), elem);
    }
  }
  return s;
}

/* The value a set would store, or an error (logged) that rejects the whole call. */
static fmi2Status check_value(fmu_instance *inst, const fmu_var *v, fmu_type type,
                              const void *value, size_t i, const char *fname) {
  if (type == FMU_REAL && !isfinite(((const double *)value)[i]))
    return fmu_error(inst, fname, "non-finite value %g for '%s' rejected; nothing was set",
                     ((const double *)value)[i], v->name);
  if (type == FMU_STRING) {
    const char *str = ((const char *const *)value)[i];
    if (!str || strlen(str) >= FMU_STRING_LEN)
      return fmu_error(inst, fname,
                       "value for '%s' is NULL or longer than %d characters; nothing was set",
                       v->name, FMU_STRING_LEN - 1);
  }
  return fmi2OK;
}

/* Whether vr[i] may take value[i] now (the time variable never). */
static fmi2Status check_set(fmu_instance *inst, const unsigned vr[], size_t i, const void *value,
                            fmu_type type, const char *fname) {
  const fmu_var *v;
  long k = table_index(inst, vr[i]);
  if (k == FMU_TIME)
    return fmu_error(inst, fname,
                     "variable 'time' (vr %u) is the independent variable and cannot be set",
                     vr[i]);
  v = &inst->vt.vars[k];
  if (check_settable(inst, v, vr[i], fname) != fmi2OK ||
      check_value(inst, v, type, value, i, fname) != fmi2OK)
    return fmi2Error;
  return fmi2OK;
}

/* Set, all or nothing: every reference, its settability and its value are checked first. */
fmi2Status fmu_core_set_values(fmu_instance *inst, const unsigned vr[], size_t nvr,
                               const void *value, fmu_type type, size_t elem, const char *fname) {
  size_t i;
  if (check_access(inst, vr, nvr, value, type, fname) != fmi2OK) return fmi2Error;
  for (i = 0; i < nvr; ++i)
    if (check_set(inst, vr, i, value, type, fname) != fmi2OK) return fmi2Error;
  for (i = 0; i < nvr; ++i) {
    void *dst = value_ptr(inst, vr[i]);
    if (type == FMU_STRING) {
      strcpy((char *)dst, ((const char *const *)value)[i]);
    } else if (type == FMU_BOOLEAN) {
      int b = elem == sizeof(bool) ? (((const bool *)value)[i] ? 1 : 0)
                                   : (((const fmi2Boolean *)value)[i] ? 1 : 0);
      memcpy(dst, &b, sizeof b);
    } else {
      memcpy(dst, (const char *)value + i * elem, elem);
    }
  }
  if (nvr) inst->outputs_dirty = 1;
  return fmi2OK;
}

/* ---- FMU state ----------------------------------------------------------------------------- */

typedef struct {
  fmu_state_header h;
  /* followed by vars_size bytes of model data */
} fmu_saved_state;

static unsigned char *saved_data(fmu_saved_state *s) { return (unsigned char *)(s + 1); }
static const unsigned char *saved_data_c(const fmu_saved_state *s) {
  return (const unsigned char *)(s + 1);
}

static size_t saved_size(const fmu_instance *inst) {
  return sizeof(fmu_saved_state) + inst->def->vars_size;
}

fmi2Status fmu_core_get_state(fmu_instance *inst, void **state, const char *fname) {
  fmu_saved_state *s;
  if (!state) return fmu_error(inst, fname, "FMUstate is NULL");
  s = (fmu_saved_state *)*state;
  if (s && (s->h.magic != FMU_STATE_MAGIC || s->h.vars_size != inst->def->vars_size))
    return fmu_error(inst, fname, "*FMUstate is not a state of this FMU (pass NULL for a new one)");
  if (!s) {
    s = (fmu_saved_state *)fmu_calloc(inst, 1, saved_size(inst));
    if (!s) return fmu_error(inst, fname, "out of memory");
  }
  memset(&s->h, 0, sizeof s->h);
  s->h.magic = FMU_STATE_MAGIC;
  memcpy(s->h.guid, inst->guid, sizeof s->h.guid);
  s->h.vars_size = inst->def->vars_size;
  s->h.time = inst->time;
  s->h.start_time = inst->start_time;
  s->h.stop_time = inst->stop_time_defined ? inst->stop_time : 0.0;
  s->h.tolerance = inst->tolerance_defined ? inst->tolerance : 0.0;
  s->h.fsm_state = (int32_t)inst->state;
  s->h.stop_time_defined = inst->stop_time_defined;
  s->h.tolerance_defined = inst->tolerance_defined;
  memcpy(saved_data(s), inst->vars, inst->def->vars_size);
  *state = s;
  return fmi2OK;
}

/* The identity of a saved state: this FMU's magic, size and GUID. */
static int same_fmu(const fmu_instance *inst, const fmu_state_header *h) {
  return h->magic == FMU_STATE_MAGIC && h->vars_size == inst->def->vars_size &&
         memcmp(h->guid, inst->guid, sizeof h->guid) == 0;
}

static int valid_state(fmu_instance *inst, const fmu_saved_state *s, const char *fname) {
  if (!s || !same_fmu(inst, &s->h)) {
    fmu_error(inst, fname, "not a state of this FMU (wrong model, build or corrupted)");
    return 0;
  }
  return 1;
}

static int flag01(int32_t v) { return v == 0 || v == 1; }

/* The header's clock, mode and experiment (the identity is checked by the caller). Returns 0, or
 * -1 with the field in why. */
static int check_header(const fmu_state_header *h, char *why, size_t n) {
  const unsigned mode = (unsigned)h->fsm_state;
  const double tol = 1e-9 * (fabs(h->time) > 1.0 ? fabs(h->time) : 1.0);
  if (h->fsm_state <= 0 || !(mode & FMU_ALL_STATES) || (mode & (mode - 1)))
    snprintf(why, n, "mode %ld is not one FMI state", (long)h->fsm_state);
  else if (!isfinite(h->start_time) || !isfinite(h->time) || h->time < h->start_time)
    snprintf(why, n, "time %g is not finite or before the start time %g", h->time, h->start_time);
  else if (!flag01(h->stop_time_defined) || !flag01(h->tolerance_defined) || h->reserved != 0)
    snprintf(why, n, "flags stopTimeDefined %ld, toleranceDefined %ld are not 0 or 1 (or the "
             "reserved field %ld is not 0)",
             (long)h->stop_time_defined, (long)h->tolerance_defined, (long)h->reserved);
  else if (!isfinite(h->stop_time) ||
           (h->stop_time_defined && !(h->stop_time >= h->start_time && h->time <= h->stop_time + tol)))
    snprintf(why, n, "stop time %g is not finite or not after the start %g and the time %g",
             h->stop_time, h->start_time, h->time);
  else if (!isfinite(h->tolerance) || (h->tolerance_defined && !fmu_core_tolerance_ok(h->tolerance)))
    snprintf(why, n, "tolerance %g is not finite or out of range", h->tolerance);
  else
    return 0;
  return -1;
}

/* The variables of the table in a candidate data block: Reals finite, Booleans 0 or 1, Strings
 * NUL-terminated within their capacity. */
static int check_variables(const fmu_instance *inst, const unsigned char *data, char *why,
                           size_t n) {
  int k;
  for (k = 0; k < inst->vt.nvars; ++k) {
    const fmu_var *v = &inst->vt.vars[k];
    const unsigned char *p = data + v->offset;
    double x;
    int b;
    switch (v->type) {
      case FMU_REAL:
        memcpy(&x, p, sizeof x);
        if (isfinite(x)) continue;
        snprintf(why, n, "variable '%s' is not finite (%g)", v->name, x);
        return -1;
      case FMU_BOOLEAN:
        memcpy(&b, p, sizeof b);
        if (b == 0 || b == 1) continue;
        snprintf(why, n, "Boolean variable '%s' is %d, not 0 or 1", v->name, b);
        return -1;
      case FMU_STRING:
        if (memchr(p, '\0', FMU_STRING_LEN)) continue;
        snprintf(why, n, "String variable '%s' is not NUL-terminated", v->name);
        return -1;
      default: /* Integer: any value is representable; the model checks its ranges */
        continue;
    }
  }
  return 0;
}

/* The model's state_fields of the kinds the layer checks. */
static int check_fields(const fmu_instance *inst, const unsigned char *data, char *why, size_t n) {
  const fmu_state_field *f;
  const unsigned char *built = (const unsigned char *)inst->vars_at_start;
  for (f = inst->def->state_fields; f && f->name; ++f) {
    const unsigned char *p = data + f->offset;
    size_t i;
    double x;
    int b;
    switch (f->kind) {
      case FMU_FIELD_DOUBLES:
        for (i = 0; i < f->size / sizeof x; ++i) {
          memcpy(&x, p + i * sizeof x, sizeof x);
          if (!isfinite(x))
            return snprintf(why, n, "%s[%zu] is not finite (%g)", f->name, i, x), -1;
        }
        break;
      case FMU_FIELD_FIXED:
        if (memcmp(p, built + f->offset, f->size) != 0)
          return snprintf(why, n, "%s differs from this FMU's as built", f->name), -1;
        break;
      case FMU_FIELD_FLAGS:
        for (i = 0; i < f->size / sizeof b; ++i) {
          memcpy(&b, p + i * sizeof b, sizeof b);
          if (b != 0 && b != 1)
            return snprintf(why, n, "%s[%zu] is %d, not 0 or 1", f->name, i, b), -1;
        }
        break;
      case FMU_FIELD_STRING:
        if (!memchr(p, '\0', f->size))
          return snprintf(why, n, "%s is not NUL-terminated", f->name), -1;
        break;
      default: /* INDEX, MODEL, OPAQUE: validate_state */
        break;
    }
  }
  return 0;
}

/* The whole candidate: identity, header, variables, fields, the model's own check. Returns 1, or
 * 0 after logging which field is wrong (nothing of the instance was changed). */
static int valid_candidate(fmu_instance *inst, const fmu_saved_state *s, const char *fname) {
  char why[512];
  int bad;
  if (!valid_state(inst, s, fname)) return 0;
  why[0] = '\0';
  bad = check_header(&s->h, why, sizeof why) != 0 ||
        check_variables(inst, saved_data_c(s), why, sizeof why) != 0 ||
        check_fields(inst, saved_data_c(s), why, sizeof why) != 0;
  if (!bad && inst->def->validate_state &&
      inst->def->validate_state(inst, saved_data_c(s), s->h.fsm_state, why, sizeof why) != 0)
    bad = 1;
  if (!bad) return 1;
  fmu_error(inst, fname, "inconsistent FMU state rejected (%s); nothing was changed",
            why[0] ? why : "model check failed");
  return 0;
}

fmi2Status fmu_core_set_state(fmu_instance *inst, void *state, const char *fname) {
  fmu_saved_state *s = (fmu_saved_state *)state;
  if (!valid_candidate(inst, s, fname)) return fmi2Error;
  memcpy(inst->vars, saved_data(s), inst->def->vars_size);
  inst->time = s->h.time;
  inst->start_time = s->h.start_time;
  inst->stop_time = s->h.stop_time;
  inst->stop_time_defined = s->h.stop_time_defined;
  inst->tolerance = s->h.tolerance;
  inst->tolerance_defined = s->h.tolerance_defined;
  inst->state = (fmu_state)s->h.fsm_state;
  inst->outputs_dirty = 1;
  if (inst->def->state_restored) inst->def->state_restored(inst);
  return fmi2OK;
}

fmi2Status fmu_core_free_state(fmu_instance *inst, void **state) {
  if (!state) return fmi2OK;
  fmu_free(inst, *state);
  *state = NULL;
  return fmi2OK;
}

fmi2Status fmu_core_serialized_state_size(fmu_instance *inst, void *state, size_t *size,
                                          const char *fname) {
  if (!size || !valid_state(inst, (fmu_saved_state *)state, fname)) return fmi2Error;
  *size = saved_size(inst);
  return fmi2OK;
}

fmi2Status fmu_core_serialize_state(fmu_instance *inst, void *state, unsigned char bytes[],
                                    size_t size, const char *fname) {
  size_t need = saved_size(inst);
  if (!valid_state(inst, (fmu_saved_state *)state, fname)) return fmi2Error;
  if (!bytes || size < need)
    return fmu_error(inst, fname, "buffer of %zu bytes is too small (%zu needed)", size, need);
  memcpy(bytes, state, need);
  return fmi2OK;
}

/* The bytes become a new state only when they are a consistent state of this instance (the same
 * checks as SetFMUstate, which repeats them: the importer may change a state in between). */
fmi2Status fmu_core_deserialize_state(fmu_instance *inst, const unsigned char bytes[], size_t size,
                                      void **state, const char *fname) {
  size_t need = saved_size(inst);
  fmu_saved_state *s;
  if (!bytes || !state || size != need)
    return fmu_error(inst, fname, "expected %zu bytes, got %zu", need, size);
  s = (fmu_saved_state *)fmu_calloc(inst, 1, need);
  if (!s) return fmu_error(inst, fname, "out of memory");
  memcpy(s, bytes, need);
  if (!valid_candidate(inst, s, fname)) {
    fmu_free(inst, s);
    return fmi2Error;
  }
  /* *FMUstate is an output only (FMI 2.0, 2.1.8; FMI 3.0 the same): its old value is not ours. */
  *state = s;
  return fmi2OK;
}

/* ---- co-simulation step -------------------------------------------------------------------- */

fmi2Status fmu_core_do_step(fmu_instance *inst, double t, double h, const char *fname) {
  fmi2Status s;
  double tol;
  if (!isfinite(t) || !isfinite(h) || h <= 0.0)
    return fmu_error(inst, fname,
                     "communication step size must be positive and finite (t=%g, h=%g)", t, h);
  tol = 1e-9 * (fabs(inst->time) > 1.0 ? fabs(inst->time) : 1.0);
  if (fabs(t - inst->time) > tol)
    return fmu_error(inst, fname,
                     "currentCommunicationPoint %.17g does not match the FMU time %.17g", t,
                     inst->time);
  if (inst->stop_time_defined && t + h > inst->stop_time + tol)
    return fmu_error(inst, fname, "step to %.17g goes beyond the stop time %.17g", t + h,
                     inst->stop_time);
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
