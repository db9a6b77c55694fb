/* model_description.c -- modelDescription.xml from the variable table, and the derived GUID.
 *
 * The writer streams into a buffer (possibly of size 0) and hashes everything it writes, so the
 * GUID is derived without allocating: GUID = 128-bit FNV-1a of the description written with an
 * empty guid attribute. The same function runs at build time (fmu_mdgen) and at instantiation. */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

typedef struct {
  char *buf;
  size_t size;
  size_t len;
  uint64_t h1, h2;
} writer;

static void w_raw(writer *w, const char *s, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) {
    unsigned char c = (unsigned char)s[i];
    w->h1 = (w->h1 ^ c) * UINT64_C(0x100000001b3);
    w->h2 = (w->h2 ^ (unsigned char)(c + 0x5bu)) * UINT64_C(0x100000001b3);
    if (w->len + 1 < w->size) w->buf[w->len] = (char)c;
    w->len++;
  }
  if (w->size) w->buf[w->len < w->size ? w->len : w->size - 1] = '\0';
}

static void w_str(writer *w, const char *s) { w_raw(w, s, strlen(s)); }

static void w_fmt(writer *w, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
static void w_fmt(writer *w, const char *fmt, ...) {
  char tmp[512];
  int n;
  va_list ap;
  va_start(ap, fmt);
  n = vsnprintf(tmp, sizeof tmp, fmt, ap);
  va_end(ap);
  if (n < 0) return;
  w_raw(w, tmp, (size_t)n < sizeof tmp ? (size_t)n : sizeof tmp - 1);
}

/* XML attribute value with escaping. */
static void w_attr(writer *w, const char *name, const char *value) {
  const char *p;
  w_fmt(w, " %s=\"", name);
  for (p = value; *p; ++p) {
    switch (*p) {
      case '&': w_str(w, "&amp;"); break;
      case '<': w_str(w, "&lt;"); break;
      case '>': w_str(w, "&gt;"); break;
      case '"': w_str(w, "&quot;"); break;
      case '\'': w_str(w, "&apos;"); break;
      default: w_raw(w, p, 1);
    }
  }
  w_str(w, "\"");
}

/* Units this package uses, with their SI base-unit exponents (kg, m, s, rad). */
typedef struct { const char *name; int kg, m, s, rad; } unit_def;
static const unit_def UNITS[] = {
  {"m", 0, 1, 0, 0},        {"rad", 0, 0, 0, 1},       {"m/s", 0, 1, -1, 0},
  {"rad/s", 0, 0, -1, 1},   {"m/s2", 0, 1, -2, 0},     {"rad/s2", 0, 0, -2, 1},
  {"N.m", 1, 2, -2, 0},     {"N", 1, 1, -2, 0},        {"kg", 1, 0, 0, 0},
  {"kg.m2", 1, 2, 0, 0},    {"J", 1, 2, -2, 0},        {"W", 1, 2, -3, 0},
  {"s", 0, 0, 1, 0},        {"1/s", 0, 0, -1, 0},      {"1/s2", 0, 0, -2, 0},
  {"kg.m/s", 1, 1, -1, 0},  {"kg.m2/s", 1, 2, -1, 0},  {"N2.m2.s", 2, 4, -3, 0},
  {"N.m/rad", 1, 2, -2, -1}, {"N.m.s/rad", 1, 2, -1, -1},
  {"1", 0, 0, 0, 0},
};
#define NUNITS ((int)(sizeof UNITS / sizeof UNITS[0]))

static const char *causality_name(fmu_causality c) {
  switch (c) {
    case FMU_PARAMETER: return "parameter";
    case FMU_CALCULATED_PARAMETER: return "calculatedParameter";
    case FMU_INPUT: return "input";
    case FMU_OUTPUT: return "output";
    case FMU_INDEPENDENT: return "independent";
    default: return "local";
  }
}

static const char *variability_name(fmu_variability v) {
  switch (v) {
    case FMU_CONSTANT: return "constant";
    case FMU_FIXED: return "fixed";
    case FMU_TUNABLE: return "tunable";
    case FMU_DISCRETE: return "discrete";
    default: return "continuous";
  }
}

static int has_start(const fmu_var *v) {
  return v->causality == FMU_PARAMETER || v->causality == FMU_INPUT ||
         v->variability == FMU_CONSTANT;
}

static void write_units(writer *w, const fmu_instance *inst) {
  int u, k, any = 0;
  for (u = 0; u < NUNITS; ++u) {
    int used = 0, deg = 0;
    for (k = 0; k < inst->vt.nvars; ++k) {
      const fmu_var *v = &inst->vt.vars[k];
      if (v->unit && strcmp(v->unit, UNITS[u].name) == 0) {
        used = 1;
        if (v->display_unit) deg = 1;
      }
    }
    if (!used) continue;
    if (!any) w_str(w, "  <UnitDefinitions>\n");
    any = 1;
    w_str(w, "    <Unit");
    w_attr(w, "name", UNITS[u].name);
    w_str(w, ">\n      <BaseUnit");
    if (UNITS[u].kg) w_fmt(w, " kg=\"%d\"", UNITS[u].kg);
    if (UNITS[u].m) w_fmt(w, " m=\"%d\"", UNITS[u].m);
    if (UNITS[u].s) w_fmt(w, " s=\"%d\"", UNITS[u].s);
    if (UNITS[u].rad) w_fmt(w, " rad=\"%d\"", UNITS[u].rad);
    w_str(w, "/>\n");
    if (deg && strcmp(UNITS[u].name, "rad") == 0)
      w_str(w, "      <DisplayUnit name=\"deg\" factor=\"57.295779513082323\"/>\n");
    if (deg && strcmp(UNITS[u].name, "rad/s") == 0)
      w_str(w, "      <DisplayUnit name=\"deg/s\" factor=\"57.295779513082323\"/>\n");
    w_str(w, "    </Unit>\n");
  }
  if (any) w_str(w, "  </UnitDefinitions>\n");
}

/* Attributes every variable element has, in FMI 2.0 and 3.0 alike. */
static void write_common_attrs(writer *w, const fmu_var *v, int vr) {
  w_attr(w, "name", v->name);
  w_fmt(w, " valueReference=\"%d\"", vr);
  if (v->description) w_attr(w, "description", v->description);
  w_attr(w, "causality", causality_name(v->causality));
  w_attr(w, "variability", variability_name(v->variability));
  if (v->causality == FMU_OUTPUT || v->causality == FMU_CALCULATED_PARAMETER ||
      v->causality == FMU_LOCAL)
    w_str(w, " initial=\"calculated\"");
}

/* unit, displayUnit and start of a Real / Integer / Boolean (the same in 2.0 and 3.0). */
static void write_type_attrs(writer *w, const fmu_var *v, const char *value) {
  switch (v->type) {
    case FMU_REAL: {
      double x;
      memcpy(&x, value, sizeof x);
      if (v->unit) w_attr(w, "unit", v->unit);
      if (v->display_unit) w_attr(w, "displayUnit", v->display_unit);
      if (has_start(v)) w_fmt(w, " start=\"%.17g\"", x);
      break;
    }
    case FMU_INTEGER: {
      int x;
      memcpy(&x, value, sizeof x);
      if (has_start(v)) w_fmt(w, " start=\"%d\"", x);
      break;
    }
    case FMU_BOOLEAN: {
      int x;
      memcpy(&x, value, sizeof x);
      if (has_start(v)) w_fmt(w, " start=\"%s\"", x ? "true" : "false");
      break;
    }
    default:
      break;
  }
}

static void write_variable(writer *w, const fmu_instance *inst, int vr) {
  const fmu_var *v = &inst->vt.vars[vr];
  const char *value = (const char *)inst->vars + v->offset;
  w_str(w, "    <ScalarVariable");
  write_common_attrs(w, v, vr);
  w_str(w, ">\n      ");
  if (v->type != FMU_STRING) {
    static const char *const elem2[] = {"<Real", "<Integer", "<Boolean"};
    w_str(w, elem2[v->type]);
    write_type_attrs(w, v, value);
  } else {
    w_str(w, "<String");
    if (has_start(v)) w_attr(w, "start", value);
  }
  w_str(w, "/>\n    </ScalarVariable>\n");
}

/* <fmiModelDescription ...: the attributes 2.0 and 3.0 share, around the version's identifier
 * (guid / instantiationToken). */
static void write_root_attrs(writer *w, const fmu_model_def *d, const char *version,
                             const char *id_attr, const char *id) {
  w_str(w, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription");
  w_attr(w, "fmiVersion", version);
  w_attr(w, "modelName", d->model_name);
  w_attr(w, id_attr, id);
  w_attr(w, "description", d->description);
  w_attr(w, "version", d->version);
  w_attr(w, "generationTool", "dual-arm space robot FMU layer (fmu_mdgen)");
  w_attr(w, "variableNamingConvention", "structured");
}

/* LogCategories and DefaultExperiment (identical in 2.0 and 3.0), then <ModelVariables>. */
static void write_categories_and_experiment(writer *w, const fmu_model_def *d) {
  const fmu_log_category *c;
  int k;
  w_str(w, "  <LogCategories>\n");
  for (c = fmu_log_categories; c->name; ++c) {
    w_str(w, "    <Category");
    w_attr(w, "name", c->name);
    w_attr(w, "description", c->description);
    w_str(w, "/>\n");
  }
  for (k = 0; k < 4 && d->log_categories_extra[k]; ++k) {
    w_str(w, "    <Category");
    w_attr(w, "name", d->log_categories_extra[k]);
    w_str(w, "/>\n");
  }
  w_str(w, "  </LogCategories>\n");
  w_str(w, "  <DefaultExperiment startTime=\"0\" stepSize=\"0.001\"/>\n  <ModelVariables>\n");
}

/* dependencies="..." of an output: value references plus base (1 for FMI 2.0's 1-based
 * indices, 0 for FMI 3.0's value references); nothing when none were declared. */
static void write_dependencies(writer *w, const fmu_var *v, unsigned base) {
  int j;
  if (v->ndeps < 0) return;
  w_str(w, " dependencies=\"");
  for (j = 0; j < v->ndeps; ++j) w_fmt(w, j ? " %u" : "%u", v->deps[j] + base);
  w_str(w, "\"");
}

/* <ModelStructure>: the outputs (with their dependencies), then the initial unknowns (outputs
 * and calculated parameters). FMI 2.0 groups them in <Outputs> / <InitialUnknowns> and refers to
 * 1-based indices; FMI 3.0 has <Output> / <InitialUnknown> elements with value references. */
typedef struct {
  const char *outputs, *initial_unknowns; /* the group elements, NULL for none */
  const char *output, *initial_unknown;   /* the element of one variable */
  const char *ref_attr;                   /* "index" or "valueReference" */
  unsigned base;                          /* ref_attr of value reference vr: vr + base */
} structure_form;

static void write_unknowns(writer *w, const fmu_instance *inst, const structure_form *f,
                           int initial) {
  const char *group = initial ? f->initial_unknowns : f->outputs;
  const char *indent = group ? "      " : "    ";
  int k, any = 0;
  for (k = 0; k < inst->vt.nvars; ++k) {
    const fmu_var *v = &inst->vt.vars[k];
    if (v->causality != FMU_OUTPUT && !(initial && v->causality == FMU_CALCULATED_PARAMETER))
      continue;
    if (!any && group) w_fmt(w, "    <%s>\n", group);
    any = 1;
    w_fmt(w, "%s<%s %s=\"%u\"", indent, initial ? f->initial_unknown : f->output, f->ref_attr,
          (unsigned)k + f->base);
    if (!initial) write_dependencies(w, v, f->base);
    w_str(w, "/>\n");
  }
  if (any && group) w_fmt(w, "    </%s>\n", group);
}

static void write_structure(writer *w, const fmu_instance *inst, const structure_form *f) {
  w_str(w, "  </ModelVariables>\n  <ModelStructure>\n");
  write_unknowns(w, inst, f, 0);
  write_unknowns(w, inst, f, 1);
  w_str(w, "  </ModelStructure>\n</fmiModelDescription>\n");
}

/* The same variable as write_variable in FMI 3.0 form: <Float64|Int32|Boolean|String .../>. */
static void write_variable3(writer *w, const fmu_instance *inst, int vr) {
  const fmu_var *v = &inst->vt.vars[vr];
  const char *value = (const char *)inst->vars + v->offset;
  static const char *const elem[] = {"Float64", "Int32", "Boolean", "String"};
  w_fmt(w, "    <%s", elem[v->type]);
  write_common_attrs(w, v, vr);
  if (v->type != FMU_STRING) {
    write_type_attrs(w, v, value);
    w_str(w, "/>\n");
  } else if (has_start(v)) {
    w_str(w, ">\n      <Start");
    w_attr(w, "value", value);
    w_str(w, "/>\n    </String>\n");
  } else {
    w_str(w, "/>\n");
  }
}

/* What the FMI 2.0 and FMI 3.0 descriptions of the same table differ in. */
typedef struct {
  const char *fmi_version;
  const char *id_attr;             /* "guid" / "instantiationToken" */
  const char *root_end;            /* the rest of <fmiModelDescription ...> */
  const char *capabilities;        /* the attributes of <CoSimulation> after modelIdentifier */
  int has_time;                    /* declares the independent variable `time` (FMI 3.0) */
  void (*write_variable)(writer *w, const fmu_instance *inst, int vr);
  structure_form structure;
} description_form;

static const description_form FMI2_DESCRIPTION = {
    "2.0", "guid", " numberOfEventIndicators=\"0\">\n",
    " canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\""
    " maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\""
    " canBeInstantiatedOnlyOncePerProcess=\"false\""
    " canNotUseMemoryManagementFunctions=\"false\" canGetAndSetFMUstate=\"true\""
    " canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\"/>\n",
    0, write_variable,
    {"Outputs", "InitialUnknowns", "Unknown", "Unknown", "index", 1u}};

/* FMI 3.0 Co-Simulation. The independent variable `time`, required by FMI 3.0, is not in the
 * table: its value reference is the table size (fmi3GetFloat64 of it returns the instance time).
 * ModelStructure refers to value references, not indices. */
static const description_form FMI3_DESCRIPTION = {
    "3.0", "instantiationToken", ">\n",
    " canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUState=\"true\""
    " canSerializeFMUState=\"true\" providesDirectionalDerivatives=\"false\""
    " providesAdjointDerivatives=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\""
    " maxOutputDerivativeOrder=\"0\" providesIntermediateUpdate=\"false\""
    " canReturnEarlyAfterIntermediateUpdate=\"false\" hasEventMode=\"false\"/>\n",
    1, write_variable3,
    {NULL, NULL, "Output", "InitialUnknown", "valueReference", 0u}};

static void write_description(writer *w, const fmu_instance *inst, const description_form *f,
                              const char *id) {
  const fmu_model_def *d = inst->def;
  int k;
  write_root_attrs(w, d, f->fmi_version, f->id_attr, id);
  w_str(w, f->root_end);
  w_str(w, "  <CoSimulation");
  w_attr(w, "modelIdentifier", d->model_identifier);
  w_str(w, f->capabilities);
  write_units(w, inst);
  write_categories_and_experiment(w, d);
  if (f->has_time)
    w_fmt(w, "    <Float64 name=\"time\" valueReference=\"%d\" causality=\"independent\""
             " variability=\"continuous\" description=\"Simulation time\"/>\n",
          inst->vt.nvars);
  for (k = 0; k < inst->vt.nvars; ++k) f->write_variable(w, inst, k);
  write_structure(w, inst, &f->structure);
}

static void guid_from_hash(uint64_t h1, uint64_t h2, char guid[64]) {
  snprintf(guid, 64, "{%08" PRIx32 "-%04" PRIx32 "-%04" PRIx32 "-%04" PRIx32 "-%012" PRIx64 "}",
           (uint32_t)(h1 >> 32), (uint32_t)((h1 >> 16) & 0xffffu), (uint32_t)(h1 & 0xffffu),
           (uint32_t)(h2 >> 48), h2 & UINT64_C(0xffffffffffff));
}

/* The identifier of a description: the hash of it written with an empty identifier. */
static void derive_id(const fmu_instance *inst, const description_form *f, char id[64]) {
  writer w = {NULL, 0, 0, UINT64_C(0xcbf29ce484222325), UINT64_C(0x84222325cbf29ce4)};
  write_description(&w, inst, f, "");
  guid_from_hash(w.h1, w.h2, id);
}

static size_t write_doc_with_id(const fmu_instance *inst, const description_form *f,
                                const char *id, char *buf, size_t size) {
  char derived[64];
  writer w = {buf, size, 0, UINT64_C(0xcbf29ce484222325), UINT64_C(0x84222325cbf29ce4)};
  if (!id) {
    derive_id(inst, f, derived);
    id = derived;
  }
  write_description(&w, inst, f, id);
  return w.len;
}

void fmu_derive_guid(const fmu_instance *inst, char guid[64]) {
  derive_id(inst, &FMI2_DESCRIPTION, guid);
}

size_t fmu_write_model_description(const fmu_instance *inst, const char *guid, char *buf,
                                   size_t size) {
  return write_doc_with_id(inst, &FMI2_DESCRIPTION, guid, buf, size);
}

void fmu_derive_guid3(const fmu_instance *inst, char token[64]) {
  derive_id(inst, &FMI3_DESCRIPTION, token);
}

size_t fmu_write_model_description3(const fmu_instance *inst, const char *token, char *buf,
                                    size_t size) {
  return write_doc_with_id(inst, &FMI3_DESCRIPTION, token, buf, size);
}
