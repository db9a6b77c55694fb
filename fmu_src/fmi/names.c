/* names.c -- the variable names a model built: each must follow FMI's structured naming
 * convention (variableNamingConvention="structured", FMI 2.0 section 2.2.9 / FMI 3.0 2.4.7.2) and
 * be unique. Checked once per instantiation, so that fmu_mdgen fails at build time (and an
 * importer's fmi2Instantiate at run time) on a robot whose joint names would give an FMU that
 * importers reject (a joint named "base" gives a second "base.r[1]"). */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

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
