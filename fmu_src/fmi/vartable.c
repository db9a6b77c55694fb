/* vartable.c -- the one variable table behind the get/set accessors of both FMI versions and
 * the XML of both descriptions, and the check of the names a model built. */
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

static const char *arena_strdup(fmu_vartable *vt, const char *s) {
  size_t n = strlen(s) + 1;
  char *dst;
  if (vt->arena_used + n > vt->arena_size) {
    vt->overflow = 1;
    return "";
  }
  dst = vt->arena + vt->arena_used;
  memcpy(dst, s, n);
  vt->arena_used += n;
  return dst;
}

/* ---- the names a model built ---------------------------------------------------------------
 *
 * Each must follow FMI's structured naming convention (variableNamingConvention="structured",
 * FMI 2.0 section 2.2.9 / FMI 3.0 2.4.7.2) and be unique. Checked once per instantiation, so that
 * fmu_mdgen fails at build time (and an importer's fmi2Instantiate at run time) on a robot whose
 * joint names would give an FMU that importers reject (a joint named "base" gives a second
 * "base.r[1]"). */

static int is_alpha_(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
static int is_digit(char c) { return c >= '0' && c <= '9'; }

/* After an identifier's '[': unsignedInteger {',' unsignedInteger} ']'; the character after the
 * ']', or NULL. */
static const char *array_indices(const char *p) {
  for (;;) {
    if (!is_digit(*p)) return NULL;
    while (is_digit(*p)) ++p;
    if (*p == ']') return p + 1;
    if (*p != ',') return NULL;
    ++p;
  }
}

/* name = identifier ['[' indices ']'] {'.' identifier ['[' indices ']']}, identifier =
 * (letter | '_') {letter | digit | '_'}. Quoted names (Q-name) and der(...) are valid FMI but this
 * layer never writes them, so they are refused too. */
static int is_structured_name(const char *p) {
  for (;;) {
    if (!is_alpha_(*p)) return 0;
    while (is_alpha_(*p) || is_digit(*p)) ++p;
    if (*p == '[') {
      p = array_indices(p + 1);
      if (!p) return 0;
    }
    if (*p == '\0') return 1;
    if (*p != '.') return 0;
    ++p;
  }
}

static const char *description(const fmu_var *v) { return v->description ? v->description : ""; }

static uint32_t fnv1a(const char *s) {
  uint32_t h = 2166136261u;
  for (; *s; ++s) h = (h ^ (unsigned char)*s) * 16777619u;
  return h;
}

/* The first duplicate name: an open-addressing table of value references (+1, 0 = empty) over
 * 2 x nvars slots. Returns 0, or -1 after logging both variables (and -1 when out of memory). */
static int check_unique(fmu_instance *inst) {
  const int nvars = inst->vt.nvars;
  const size_t nslots = 2 * (size_t)nvars + 1;
  int *slot = (int *)fmu_calloc(inst, nslots, sizeof(int));
  int k, rc = 0;
  if (!slot) {
    fmu_error(inst, NULL, "out of memory while checking the variable names");
    return -1;
  }
  for (k = 0; k < nvars && rc == 0; ++k) {
    const fmu_var *v = &inst->vt.vars[k];
    size_t i = fnv1a(v->name) % nslots;
    while (slot[i] && strcmp(inst->vt.vars[slot[i] - 1].name, v->name) != 0) i = (i + 1) % nslots;
    if (!slot[i]) {
      slot[i] = k + 1;
      continue;
    }
    fmu_error(inst, NULL,
              "variable name '%s' is given twice: to '%s' and to '%s' (a URDF joint or link named "
              "like one of the FMU's own variables? rename it)",
              v->name, description(&inst->vt.vars[slot[i] - 1]), description(v));
    rc = -1;
  }
  fmu_free(inst, slot);
  return rc;
}

int fmu_core_check_names(fmu_instance *inst) {
  int k;
  for (k = 0; k < inst->vt.nvars; ++k) {
    const fmu_var *v = &inst->vt.vars[k];
    if (!is_structured_name(v->name)) {
      fmu_error(inst, NULL,
                "variable name '%s' (%s) does not follow FMI's structured naming convention "
                "(identifiers of letters, digits and '_' joined by '.', array indices in [])",
                v->name, description(v));
      return -1;
    }
  }
  return check_unique(inst);
}

int fmu_var_add(fmu_instance *inst, const char *name, fmu_type type, fmu_causality causality,
                fmu_variability variability, const char *unit, const char *display_unit,
                const char *description, void *value) {
  fmu_vartable *vt = &inst->vt;
  fmu_var *v;
  const char *base = (const char *)inst->vars;
  const char *at = (const char *)value;
  if (vt->nvars >= vt->capacity) {
    vt->overflow = 1;
    fmu_error(inst, NULL, "variable table full (%d variables) while adding '%s'", vt->capacity,
              name);
    return -1;
  }
  if (at < base || at >= base + inst->def->vars_size) {
    fmu_error(inst, NULL, "variable '%s' does not point into the model data", name);
    vt->overflow = 1;
    return -1;
  }
  v = &vt->vars[vt->nvars];
  v->name = arena_strdup(vt, name);
  v->description = description ? arena_strdup(vt, description) : NULL;
  v->unit = unit;
  v->display_unit = display_unit;
  v->type = type;
  v->causality = causality;
  v->variability = variability;
  v->offset = (size_t)(at - base);
  v->ndeps = -1;
  v->deps = NULL;
  if (vt->overflow) {
    fmu_error(inst, NULL, "variable name arena full at '%s'", name);
    return -1;
  }
  return vt->nvars++;
}

int fmu_var_add_real(fmu_instance *inst, fmu_causality causality, fmu_variability variability,
                     const char *unit, const char *display_unit, const char *description,
                     double *value, const char *name_fmt, ...) {
  char name[160];
  va_list ap;
  va_start(ap, name_fmt);
  vsnprintf(name, sizeof name, name_fmt, ap);
  va_end(ap);
  return fmu_var_add(inst, name, FMU_REAL, causality, variability, unit, display_unit,
                     description, value);
}

int fmu_var_add_real_array(fmu_instance *inst, const char *name, int n, fmu_causality causality,
                           fmu_variability variability, const char *unit, const char *display_unit,
                           const char *description, const char *const *element_names,
                           double *value) {
  int first = -1;
  int k;
  for (k = 0; k < n; ++k) {
    char vname[160];
    char desc[320];
    int vr;
    snprintf(vname, sizeof vname, "%s[%d]", name, k + 1);
    if (element_names && element_names[k])
      snprintf(desc, sizeof desc, "%s: %s", description, element_names[k]);
    else
      snprintf(desc, sizeof desc, "%s (element %d)", description, k + 1);
    vr = fmu_var_add(inst, vname, FMU_REAL, causality, variability, unit, display_unit, desc,
                     value + k);
    if (vr < 0) return -1;
    if (k == 0) first = vr;
  }
  return first;
}

/* Whether another unknown refers to v's dependency list (a shared list is never changed in
 * place). */
static int deps_shared(const fmu_vartable *vt, const fmu_var *v) {
  int k;
  for (k = 0; k < vt->nvars; ++k)
    if (&vt->vars[k] != v && vt->vars[k].ndeps > 0 && vt->vars[k].deps == v->deps) return 1;
  return 0;
}

/* The unknown's dependencies moved to the end of the pool with room for `extra` more (a new
 * declaration appends there), or NULL when the pool is full. */
static fmu_dep *deps_at_pool_end(fmu_instance *inst, fmu_var *v, int extra) {
  fmu_vartable *vt = &inst->vt;
  int have = v->ndeps > 0 ? v->ndeps : 0;
  fmu_dep *end = vt->dep_pool + vt->dep_used;
  if (have > 0 && v->deps + have == end && !deps_shared(vt, v)) {
    if (vt->dep_used + extra > vt->dep_capacity) return NULL;
    return v->deps;
  }
  if (vt->dep_used + have + extra > vt->dep_capacity) return NULL;
  if (have > 0) memcpy(end, v->deps, (size_t)have * sizeof *end);
  vt->dep_used += have;
  return end;
}

/* A list at the end of the pool equal to the previous variable's (e.g. tau[1..n] on the same
 * knowns) gives its place back and shares that one. */
static void share_with_previous(fmu_vartable *vt, int vr) {
  fmu_var *v = &vt->vars[vr];
  const fmu_var *prev = vr > 0 ? &vt->vars[vr - 1] : NULL;
  if (!prev || v->ndeps <= 0 || prev->ndeps != v->ndeps || prev->deps == v->deps ||
      memcmp(prev->deps, v->deps, (size_t)v->ndeps * sizeof *v->deps) != 0)
    return;
  vt->dep_used = (int)(v->deps - vt->dep_pool);
  v->deps = prev->deps;
}

int fmu_var_add_deps(fmu_instance *inst, int vr, const fmi2ValueReference *deps, int ndeps,
                     unsigned modes) {
  fmu_vartable *vt = &inst->vt;
  fmu_var *v;
  fmu_dep *list;
  int k, n;
  if (vr < 0 || vr >= vt->nvars || ndeps < 0) return -1;
  v = &vt->vars[vr];
  list = deps_at_pool_end(inst, v, ndeps);
  if (!list) {
    vt->overflow = 1;
    fmu_error(inst, NULL, "dependency pool full at '%s'", v->name);
    return -1;
  }
  n = v->ndeps > 0 ? v->ndeps : 0;
  for (k = 0; k < ndeps; ++k) {
    int at = n;
    while (at > 0 && list[at - 1].vr > deps[k]) --at;
    if (at > 0 && list[at - 1].vr == deps[k]) {
      list[at - 1].modes |= modes;
      continue;
    }
    memmove(list + at + 1, list + at, (size_t)(n - at) * sizeof *list);
    list[at].vr = deps[k];
    list[at].modes = modes;
    ++n;
  }
  vt->dep_used = (int)(list - vt->dep_pool) + n;
  v->deps = list;
  v->ndeps = n;
  share_with_previous(vt, vr);
  return 0;
}

int fmu_var_set_deps(fmu_instance *inst, int vr, const fmi2ValueReference *deps, int ndeps) {
  if (vr < 0 || vr >= inst->vt.nvars) return -1;
  inst->vt.vars[vr].ndeps = 0; /* replaces what was declared */
  return fmu_var_add_deps(inst, vr, deps, ndeps, FMU_DEP_ALWAYS);
}

void fmu_var_set_no_deps(fmu_instance *inst, int vr_first, int n) {
  int k;
  for (k = 0; k < n; ++k) fmu_var_set_deps(inst, vr_first + k, NULL, 0);
}

void fmu_set_default_experiment(fmu_instance *inst, double start_time, double stop_time,
                                double step_size, double tolerance) {
  fmu_experiment *e = &inst->vt.experiment;
  e->start_time = start_time;
  e->stop_time = stop_time;
  e->step_size = step_size;
  e->tolerance = tolerance;
}

unsigned fmu_value_reference(const fmu_instance *inst, int index) {
  return (unsigned)index + (inst->fmi_version == 3 ? 1u : 0u);
}
