/* fmu_core.h -- internal to the FMI layer: what fmi2_functions.c and fmi3_functions.c share.
 *
 * The instance, its state machine masks, the checks of every value reference, type, value and
 * settability (sets are all-or-nothing), the FMU-state copy and the step bookkeeping live in
 * fmu_core.c, written once; each version's file is only the entry points of its C API, which
 * check the call's state (fmu_core_enter, through the file's BEGIN_FUNCTION), translate their
 * arguments and call these. Status values are fmi2Status: fmi2OK..fmi2Fatal have the same
 * numeric values as fmi3OK..fmi3Fatal. `fname` is the entry point's name, for messages. */
#ifndef FMU_CORE_H
#define FMU_CORE_H

#include "fmu.h"

#define FMU_ALL_STATES                                                                        \
  (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE |              \
   FMU_STATE_STEP_FAILED | FMU_STATE_STEP_CANCELED | FMU_STATE_TERMINATED | FMU_STATE_ERROR)
#define FMU_GET_STATES                                                                        \
  (FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED |               \
   FMU_STATE_STEP_CANCELED | FMU_STATE_TERMINATED | FMU_STATE_ERROR)
#define FMU_SET_STATES (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE)
#define FMU_STEP_ENDED_STATES \
  (FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_STEP_CANCELED)

/* The standard log categories, in the order of modelDescription.xml; ends with a NULL name. */
typedef struct {
  unsigned bit;              /* FMU_LOG_STATUS_ERROR ... FMU_LOG_CALLS */
  const char *name;
  const char *description;
} fmu_log_category;
extern const fmu_log_category fmu_log_categories[];

/* The instance when `c` is one and the call is allowed in its state (a mask of fmu_state), else
 * NULL (logged, unless c is NULL). Logs the call under logCalls. */
fmu_instance *fmu_core_enter(void *c, unsigned allowed, const char *fname);
/* Opens entry point `name` (a string) whose instance argument is `c`: declares `fname`, the name,
 * and `inst`, the instance when the call is allowed in its state (mask `allowed`); otherwise the
 * entry point returns `error`. Each version's file wraps it as BEGIN_FUNCTION(F, allowed). */
#define FMU_BEGIN_FUNCTION(name, allowed, error)                  \
  const char *const fname = (name);                               \
  fmu_instance *const inst = fmu_core_enter(c, (allowed), fname); \
  if (!inst) return (error)

/* A call this FMU refuses whatever its arguments: enters as fmu_core_enter, logs "fname: why"
 * and returns fmi2Error. */
fmi2Status fmu_core_refuse(void *c, unsigned allowed, const char *fname, const char *why);

/* dir with a '/' appended when it has none, into out; -1 when it is empty or does not fit. */
int fmu_core_dir_path(const char *dir, char *out, size_t size);

/* A new instance built from resource_dir (a local path ending in '/'). proto carries def, the
 * importer's callbacks (cb for FMI 2.0; fmi_version, env3, log3 for FMI 3.0) and standalone.
 * Derives inst->guid from the description of proto->fmi_version. NULL (logged) on failure. */
fmu_instance *fmu_core_instance_new(const fmu_instance *proto, const char *name,
                                    const char *resource_dir, int logging_on);
void fmu_core_instance_free(fmu_instance *inst);
/* The built variable names (vartable.c): each follows the structured naming convention and is
 * unique. Returns 0, or -1 after logging the offending name(s). */
int fmu_core_check_names(fmu_instance *inst);
/* fmiXInstantiate's end: the identifier the importer read from modelDescription.xml (what:
 * "GUID" or "instantiationToken") must be the one derived from the built model, else the
 * instance is freed (logged, NULL); on success the instantiation is logged. */
fmu_instance *fmu_core_accept(fmu_instance *inst, const char *expected, const char *what,
                              const char *fname, const char *resource_dir);
/* fmiXFreeInstance (NULL is allowed and ignored). */
void fmu_core_free_logged(void *c, const char *fname);

/* The functions below take an instance the entry point has entered (fmu_core_enter). */

fmi2Status fmu_core_set_debug_logging(fmu_instance *inst, int logging_on, size_t n,
                                      const char *const categories[], const char *fname);
/* Whether a tolerance may be the experiment's (setup, and a restored FMU state). */
int fmu_core_tolerance_ok(double tolerance);
/* Check and store the experiment (fmi2SetupExperiment; the arguments of fmi3EnterInitializationMode). */
fmi2Status fmu_core_setup_experiment(fmu_instance *inst, int tolerance_defined, double tolerance,
                                     double start_time, int stop_time_defined, double stop_time,
                                     const char *fname);
void fmu_core_enter_initialization(fmu_instance *inst);
fmi2Status fmu_core_exit_initialization(fmu_instance *inst);
fmi2Status fmu_core_terminate(fmu_instance *inst);
fmi2Status fmu_core_reset(fmu_instance *inst);

/* Get / set values of one type, by the value references of the instance's FMI version
 * (fmu_value_reference; FMI 3.0's `time`, value reference 0, is not in the table: gets return
 * inst->time, sets are refused). elem is the size of one importer value; for FMU_BOOLEAN it also
 * selects the representation (sizeof(int): fmi2Boolean, sizeof(bool): fmi3Boolean; the model
 * stores an int). */
fmi2Status fmu_core_get_values(fmu_instance *inst, const unsigned vr[], size_t nvr, void *value,
                               fmu_type type, size_t elem, const char *fname);
fmi2Status fmu_core_set_values(fmu_instance *inst, const unsigned vr[], size_t nvr,
                               const void *value, fmu_type type, size_t elem, const char *fname);

/* The serialized FMU state: this header, then the model's vars_size bytes of plain data. It
 * holds the instance's clock, mode and experiment: every setting that is not in the model's data
 * (the debug-logging settings are the importer's, not the simulation's, and are not saved). An
 * undefined stop time or tolerance is saved as 0. */
#define FMU_STATE_MAGIC UINT64_C(0x32554d46524b5344) /* "DSKRFMU2" */
typedef struct {
  uint64_t magic;
  char guid[64];
  uint64_t vars_size;
  double time, start_time, stop_time, tolerance;
  int32_t fsm_state, stop_time_defined, tolerance_defined, reserved; /* reserved: 0 */
} fmu_state_header;

/* FMU state: a copy of the plain data and the instance's clock, mode and experiment (start and
 * stop time, tolerance). Set and deserialise validate the candidate first -- identity, header,
 * the table's variables, the model's validate_state -- and reject an inconsistent one with
 * fmi2Error and a message naming the field, the instance unchanged. */
fmi2Status fmu_core_get_state(fmu_instance *inst, void **state, const char *fname);
fmi2Status fmu_core_set_state(fmu_instance *inst, void *state, const char *fname);
fmi2Status fmu_core_free_state(fmu_instance *inst, void **state);
fmi2Status fmu_core_serialized_state_size(fmu_instance *inst, void *state, size_t *size,
                                          const char *fname);
fmi2Status fmu_core_serialize_state(fmu_instance *inst, void *state, unsigned char bytes[],
                                    size_t size, const char *fname);
fmi2Status fmu_core_deserialize_state(fmu_instance *inst, const unsigned char bytes[], size_t size,
                                      void **state, const char *fname);

/* One communication step from FMU_STATE_STEP_COMPLETE (checked by the caller): argument checks,
 * the model's do_step, the new time and state. */
fmi2Status fmu_core_do_step(fmu_instance *inst, double t, double h, const char *fname);

#endif /* FMU_CORE_H */
