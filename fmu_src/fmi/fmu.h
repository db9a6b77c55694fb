/*
 * fmu.h -- the shared FMI Co-Simulation layer (FMI 2.0 and 3.0) every model of this package
 * reuses.
 *
 * A model (the plant, each controller) is a small `config.h` + `model.c` that provides one
 * `fmu_model_def`: the size of its plain-data state and a handful of callbacks. This layer owns
 * everything else: instances, the state machine and the value checks (fmu_core.c), the fmi2* and
 * fmi3* entry points over them (fmi2_functions.c, fmi3_functions.c), the variable table
 * (vartable.c), logging (log.c), and the modelDescription.xml writers for 2.0 and 3.0 with the
 * derived GUID / instantiation token (model_description.c).
 *
 * One variable table feeds both the C accessors and the XML: a model *builds* its table at
 * instantiation (it may depend on the robot read from resources/, e.g. tau[1..ndof]); the build
 * runs the same code through `fmu_mdgen` to write modelDescription.xml. The GUID is a hash of the
 * generated description, so it is never typed anywhere, and an FMU whose resources no longer
 * match its modelDescription.xml refuses to instantiate.
 *
 * Model variables (inst->vars) are plain data (no pointers into itself), so FMU state
 * get/set/serialise is a copy.
 * Anything that cannot be copied (solver memory) lives in the model's "runtime", created and
 * freed by callbacks; a model must be able to continue from any copied state with a fresh runtime.
 * A state to be restored is validated before it is copied in: the layer checks its header (clock,
 * mode, experiment) and the variables, the model's validate_state the rest.
 */
#ifndef FMU_H
#define FMU_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"
#include "fmi3FunctionTypes.h" /* fmi3LogMessageCallback (the FMI 3.0 layer, fmi3_functions.c) */

#ifdef __cplusplus
extern "C" {
#endif

/* ---- variable table ---------------------------------------------------------------------- */

typedef enum { FMU_REAL = 0, FMU_INTEGER, FMU_BOOLEAN, FMU_STRING } fmu_type;
typedef enum {
  FMU_PARAMETER = 0, FMU_CALCULATED_PARAMETER, FMU_INPUT, FMU_OUTPUT, FMU_LOCAL, FMU_INDEPENDENT
} fmu_causality;
typedef enum { FMU_CONSTANT = 0, FMU_FIXED, FMU_TUNABLE, FMU_DISCRETE, FMU_CONTINUOUS } fmu_variability;

#define FMU_STRING_LEN 256   /* capacity of a String variable, including the terminating NUL */

typedef struct {
  const char *name;          /* structured name, e.g. "hand1.v[2]" (owned by the table's arena) */
  const char *description;
  const char *unit;          /* one of the units known to model_description.c, or NULL */
  const char *display_unit;  /* e.g. "deg" for a "rad" variable, or NULL */
  fmu_type type;
  fmu_causality causality;
  fmu_variability variability;
  size_t offset;             /* byte offset of the value in the model's plain data */
  int ndeps;                 /* dependencies on knowns, -1 = none declared (depends on all) */
  struct fmu_dep *deps;      /* ndeps of them, by increasing value reference */
} fmu_var;

/* In which mode a dependency of an unknown (output, calculated parameter) on a known holds
 * (FMI ModelStructure): at communication points (<Outputs>, where the knowns are the inputs) and
 * in Initialization Mode (<InitialUnknowns>, where the knowns are the inputs and the variables
 * with initial="exact": the parameters). */
#define FMU_DEP_STEP 1u
#define FMU_DEP_INIT 2u
#define FMU_DEP_ALWAYS (FMU_DEP_STEP | FMU_DEP_INIT)

typedef struct fmu_dep {
  fmi2ValueReference vr;     /* the known (table index = FMI 2.0 value reference) */
  unsigned modes;            /* FMU_DEP_STEP | FMU_DEP_INIT */
} fmu_dep;

/* The <DefaultExperiment> of the description; a value <= 0 (stop time, step size, tolerance)
 * is not stated. */
typedef struct {
  double start_time;
  double stop_time;
  double step_size;
  double tolerance;
} fmu_experiment;

typedef struct {
  fmu_var *vars;             /* value reference = index into vars */
  int nvars;
  int capacity;
  char *arena;               /* names and descriptions */
  size_t arena_used;
  size_t arena_size;
  fmu_dep *dep_pool;
  int dep_used;
  int dep_capacity;
  int overflow;              /* set when a capacity was exceeded while building */
  fmu_experiment experiment; /* the model's default experiment (fmu_set_default_experiment) */
} fmu_vartable;

struct fmu_instance;

/* ---- the model definition ---------------------------------------------------------------- */

/* What a field of the model's plain data that is not a variable must hold in a state being
 * restored (fmu_model_def.state_fields). The layer checks DOUBLES, FIXED, FLAGS and STRING itself;
 * INDEX, MODEL and OPAQUE fields are the model's validate_state's to check (every count and
 * index in them before anything follows one). */
typedef enum {
  FMU_FIELD_DOUBLES = 0, /* doubles, each finite */
  FMU_FIELD_FIXED,       /* bytes equal to those of the instance as built (counts, the law) */
  FMU_FIELD_FLAGS,       /* ints, each 0 or 1 */
  FMU_FIELD_STRING,      /* chars, NUL-terminated within the field */
  FMU_FIELD_INDEX,       /* ints the model follows as indices or enumerations (a sentinel such
                            as -1 where the model allows one) */
  FMU_FIELD_MODEL,       /* an rbd_model (fmu_src/core/rbd.h) */
  FMU_FIELD_OPAQUE       /* any other struct (counts, indices and numbers mixed) */
} fmu_field_kind;

typedef struct {
  const char *name;      /* the C field, for messages and tests ("x", "hand_frame") */
  size_t offset;         /* in the model's plain data */
  size_t size;           /* bytes */
  fmu_field_kind kind;
} fmu_state_field;

/* A table entry for field f of struct type T: FMU_STATE_FIELD(plant_vars, x, FMU_FIELD_DOUBLES). */
#define FMU_STATE_FIELD(T, f, kind) {#f, offsetof(T, f), sizeof(((T *)0)->f), (kind)}

typedef struct {
  const char *model_identifier;   /* also the shared library name */
  const char *model_name;
  const char *description;
  const char *version;
  const char *log_categories_extra[4];  /* model-specific log categories, NULL-terminated */
  size_t vars_size;               /* sizeof the model's plain-data struct */
  int max_vars;                   /* capacity of the variable table */
  /* Build the variable table and set every start value in inst->vars. resource_dir is a local
   * path (no file:// prefix) ending in '/'. Return 0, or non-zero after fmu_log()ing why. */
  int (*build)(struct fmu_instance *inst, const char *resource_dir);
  /* Create / free the non-copyable runtime (solver memory). Optional. */
  int (*runtime_create)(struct fmu_instance *inst);
  void (*runtime_free)(struct fmu_instance *inst);
  /* fmi2/fmi3ExitInitializationMode: derive the initial state from the parameters. */
  fmi2Status (*exit_initialization)(struct fmu_instance *inst);
  /* fmi2DoStep / fmi3DoStep over [t, t + h). */
  fmi2Status (*do_step)(struct fmu_instance *inst, double t, double h);
  /* Recompute outputs from the state and inputs (called lazily before a get after a set or a
   * step). An error (logged by the model) fails that get and puts the instance in the Error
   * state, as a failed step does. */
  fmi2Status (*update_outputs)(struct fmu_instance *inst);
  /* Called after a set-FMU-state/deserialise replaced inst->vars. Optional. */
  void (*state_restored)(struct fmu_instance *inst);
  /* Check a candidate for inst->vars -- a state being restored (SetFMUstate, DeSerializeFMUstate),
   * not yet copied in -- before anything of it is used: every count, index and flag the model
   * follows, and every number that is not in the variable table, against the instance's model as
   * built (inst->vars_at_start). mode is the fmu_state the instance will be in (parameters are
   * checked at ExitInitializationMode, so their ranges hold only after it). The layer has
   * already checked the header, the table's variables (Reals finite, Booleans 0 or 1, Strings
   * NUL-terminated) and the generic state_fields. Return 0, or non-zero with the field and the
   * problem in why[size], e.g.
   * "hand 1: frame 70 and body 6 are not a link of the robot". Optional when state_fields has
   * no INDEX or MODEL field. */
  int (*validate_state)(const struct fmu_instance *inst, const void *data, int mode, char *why,
                        size_t size);
  /* The fields of the plain data that are not variables and that the model reads, ending with a
   * NULL name (NULL: none): the layer checks each by its kind before validate_state runs. */
  const fmu_state_field *state_fields;
} fmu_model_def;

typedef enum {
  FMU_STATE_INSTANTIATED = 1 << 0,
  FMU_STATE_INITIALIZATION = 1 << 1,
  FMU_STATE_STEP_COMPLETE = 1 << 2,
  FMU_STATE_STEP_FAILED = 1 << 3,
  FMU_STATE_STEP_CANCELED = 1 << 4,
  FMU_STATE_TERMINATED = 1 << 5,
  FMU_STATE_ERROR = 1 << 6,
  FMU_STATE_FATAL = 1 << 7
} fmu_state;
/* The states only a successful ExitInitializationMode leads to: the parameters have been checked
 * and the model's state derived from them (validate_state's mode). */
#define FMU_INITIALISED_STATES                                                                \
  (FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_STEP_CANCELED |               \
   FMU_STATE_TERMINATED)

#define FMU_LOG_STATUS_ERROR (1u << 0)
#define FMU_LOG_STATUS_WARNING (1u << 1)
#define FMU_LOG_EVENTS (1u << 2)
#define FMU_LOG_CALLS (1u << 3)
#define FMU_LOG_MODEL0 (1u << 4)  /* first model-specific category */

typedef struct fmu_instance {
  const fmu_model_def *def;
  char *instance_name;
  char guid[64];
  fmi2CallbackFunctions cb;
  int fmi_version;         /* 2 (fmi2_functions.c) or 3 (fmi3_functions.c); 0 standalone */
  fmi3InstanceEnvironment env3;   /* FMI 3.0: the importer's instanceEnvironment */
  fmi3LogMessageCallback log3;    /* FMI 3.0: logMessage (no varargs), may be NULL */
  int logging_on;
  unsigned log_mask;
  fmu_state state;
  double time;
  double start_time;
  double stop_time;
  int stop_time_defined;
  double tolerance;
  int tolerance_defined;
  int outputs_dirty;
  int standalone;          /* 1 in fmu_mdgen: no importer callbacks */
  fmu_vartable vt;
  void *vars;              /* the model's variables and state, plain data (def->vars_size bytes) */
  void *vars_at_start;     /* copy taken after build, for fmi2Reset */
  void *runtime;           /* the model's non-copyable runtime */
  char resource_dir[1024];
} fmu_instance;

/* ---- services for models ----------------------------------------------------------------- */

/* The format checks of fmu_log and friends: C99 formats (%zu), which mingw-w64 provides with
 * __USE_MINGW_ANSI_STDIO (cmake/mingw-w64-x86_64.cmake); GCC's "printf" there means msvcrt's. */
#if defined(__MINGW32__)
#define FMU_PRINTF_FORMAT gnu_printf
#else
#define FMU_PRINTF_FORMAT printf
#endif

/* Log through the importer's callback. fmt is a printf format written in this code base; the
 * formatted text is passed to the importer as an argument of "%s", never as a format. */
void fmu_log(fmu_instance *inst, fmi2Status status, unsigned category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(FMU_PRINTF_FORMAT, 4, 5)))
#endif
    ;
/* Log an error (category logStatusError, always reported) and return fmi2Error, so that a failed
 * check reads `return fmu_error(inst, fname, "...", ...)`. fname, when not NULL, is the FMI
 * function the error belongs to; the message then reads "fname: ...". */
fmi2Status fmu_error(fmu_instance *inst, const char *fname, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(FMU_PRINTF_FORMAT, 3, 4)))
#endif
    ;
/* Memory through the importer's allocator (calloc semantics) / free. */
void *fmu_calloc(fmu_instance *inst, size_t n, size_t size);
void fmu_free(fmu_instance *inst, void *p);

/* Add a variable whose value lives at `value` (a field of inst->vars). Returns its value
 * reference, or -1 when the table is full (the build then fails with a message). */
int fmu_var_add(fmu_instance *inst, const char *name, fmu_type type, fmu_causality causality,
                fmu_variability variability, const char *unit, const char *display_unit,
                const char *description, void *value);
/* fmu_var_add for a Real whose name is a printf format, e.g.
 * fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "m/s", NULL, "hand velocity", &d->v[k][i],
 *                  "hand%d.v[%d]", k + 1, i + 1). */
int fmu_var_add_real(fmu_instance *inst, fmu_causality causality, fmu_variability variability,
                     const char *unit, const char *display_unit, const char *description,
                     double *value, const char *name_fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(FMU_PRINTF_FORMAT, 8, 9)))
#endif
    ;
/* Add n Real variables name[1]..name[n] over value[0..n-1]; descriptions "desc (element k)" or,
 * when element_names is given, "desc: element_names[k]". Returns the first value reference. */
int fmu_var_add_real_array(fmu_instance *inst, const char *name, int n, fmu_causality causality,
                           fmu_variability variability, const char *unit, const char *display_unit,
                           const char *description, const char *const *element_names,
                           double *value);
/* Dependencies of an unknown (an output or a calculated parameter, value reference vr) on
 * knowns (inputs, parameters), declared once for both parts of ModelStructure: the description
 * lists a dependency under <Outputs> when it holds at communication points (FMU_DEP_STEP) and
 * its known is an input, under <InitialUnknowns> when it holds in Initialization Mode
 * (FMU_DEP_INIT). Declared dependencies are kept sorted and without duplicates (the modes of a
 * repeated known are joined).
 * fmu_var_set_deps: the unknown depends on exactly these knowns, in both modes (a parameter among
 * them counts in Initialization Mode only).
 * fmu_var_add_deps: these knowns are added, in the given modes.
 * fmu_var_set_no_deps: unknowns [vr_first, vr_first + n) depend on no known.
 * An unknown with no declaration depends on every known (the attribute is left out). */
int fmu_var_set_deps(fmu_instance *inst, int vr, const fmi2ValueReference *deps, int ndeps);
int fmu_var_add_deps(fmu_instance *inst, int vr, const fmi2ValueReference *deps, int ndeps,
                     unsigned modes);
void fmu_var_set_no_deps(fmu_instance *inst, int vr_first, int n);

/* The model's <DefaultExperiment> (start time; stop time, communication step size and, for a
 * model that integrates, the tolerance that its solver uses by default; <= 0: not stated).
 * Called in build; the values come from the generated scenario header, never typed. */
void fmu_set_default_experiment(fmu_instance *inst, double start_time, double stop_time,
                                double step_size, double tolerance);

/* The value reference of table variable `index` in the instance's FMI version: the index itself
 * in FMI 2.0, index + 1 in FMI 3.0, whose value reference 0 is the independent variable `time`
 * (FMU3_TIME_VR; not in the table). */
#define FMU3_TIME_VR 0u
unsigned fmu_value_reference(const fmu_instance *inst, int index);

/* ---- model description (model_description.c) -------------------------------------------- */

/* Write the complete modelDescription.xml for a built instance into buf (NUL-terminated).
 * Returns the length it needs (like snprintf). guid may be NULL (written as the derived GUID). */
size_t fmu_write_model_description(const fmu_instance *inst, const char *guid, char *buf,
                                   size_t size);
/* The GUID derived from the description (hash of the XML written with an empty GUID). */
void fmu_derive_guid(const fmu_instance *inst, char guid[64]);
/* The same for the FMI 3.0 description (same variable table, fmiVersion="3.0"): the
 * instantiationToken is the hash of the 3.0 XML written with an empty token. */
size_t fmu_write_model_description3(const fmu_instance *inst, const char *token, char *buf,
                                    size_t size);
void fmu_derive_guid3(const fmu_instance *inst, char token[64]);

/* Build an instance without an importer (fmu_mdgen and C tests). Returns NULL on failure. */
fmu_instance *fmu_instantiate_standalone(const fmu_model_def *def, const char *resource_dir);
void fmu_free_standalone(fmu_instance *inst);

/* Each model's model.c defines this. */
extern const fmu_model_def FMU_MODEL;

#ifdef __cplusplus
}
#endif
#endif /* FMU_H */
