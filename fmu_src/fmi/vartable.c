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

int fmu_var_set_deps(fmu_instance *inst, int vr, const fmi2ValueReference *deps, int ndeps) {
  fmu_vartable *vt = &inst->vt;
  fmi2ValueReference *dst;
  if (vr < 0 || vr >= vt->nvars) return -1;
  if (vr > 0 && ndeps > 0 && vt->vars[vr - 1].ndeps == ndeps &&
      memcmp(vt->vars[vr - 1].deps, deps, (size_t)ndeps * sizeof *deps) == 0) {
    /* the previous variable's list (e.g. tau[1..n]): shared, not copied again */
    vt->vars[vr].deps = vt->vars[vr - 1].deps;
    vt->vars[vr].ndeps = ndeps;
    return 0;
  }
  if (vt->dep_used + ndeps > vt->dep_capacity) {
    vt->overflow = 1;
    fmu_error(inst, NULL, "dependency pool full at '%s'", vt->vars[vr].name);
    return -1;
  }
  dst = vt->dep_pool + vt->dep_used;
  if (ndeps > 0) memcpy(dst, deps, (size_t)ndeps * sizeof *deps);
  vt->dep_used += ndeps;
  vt->vars[vr].deps = dst;
  vt->vars[vr].ndeps = ndeps;
  return 0;
}

void fmu_var_set_no_deps(fmu_instance *inst, int vr_first, int n) {
  int k;
  for (k = 0; k < n; ++k) fmu_var_set_deps(inst, vr_first + k, NULL, 0);
}
