/* fmi_test.h -- what the C tests of the FMUs (plant, controllers) share on top of test_harness.h,
 * for the FMI version FMI_TEST_API (2 or 3, defined before this header is included; 2 if
 * unset): the resource location from the command line, the GUID or instantiation token, a
 * logger that keeps the last message (printed under every failed check), a variable's value
 * reference by name, and the entry points both versions have, with the same signature (api_*),
 * so that one test body serves FMI 2.0 and 3.0. */
#ifndef FMI_TEST_H
#define FMI_TEST_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu.h"
#include "test_harness.h"

#ifndef FMI_TEST_API
#define FMI_TEST_API 2
#endif

#if FMI_TEST_API == 3
#include "fmi3Functions.h"
#else
#include <stdarg.h>

#include "fmi2Functions.h"
#endif

static char last_msg[2048];
static int n_errors_logged = 0;
static char fmu_resource_dir[1200];
static char fmu_resource_uri[1200];
static char fmu_guid[64]; /* GUID (FMI 2.0) or instantiation token (FMI 3.0) */

/* Value reference of a variable by name (a failed check if there is none). */
static inline unsigned int vr_of(void *c, const char *name) {
  const fmu_instance *inst = (const fmu_instance *)c;
  int k;
  for (k = 0; k < inst->vt.nvars; ++k)
    if (strcmp(inst->vt.vars[k].name, name) == 0) break;
  CHECK_MSG(k < inst->vt.nvars, "no variable %s", name);
  return k < inst->vt.nvars ? (unsigned int)k : 0u;
}

/* The value of a Real / Float64 variable in the model's plain data, behind the API's back. */
static inline double *model_value(void *c, unsigned int vr) {
  fmu_instance *inst = (fmu_instance *)c;
  return (double *)((char *)inst->vars + inst->vt.vars[vr].offset);
}

/* The command line RESOURCE_DIR; returns 0 (after a usage message) if it is not given. */
static inline int fmi_test_args(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s RESOURCE_DIR\n", argv[0]);
    return 0;
  }
  snprintf(fmu_resource_dir, sizeof fmu_resource_dir, "%s", argv[1]);
  snprintf(fmu_resource_uri, sizeof fmu_resource_uri, "file://%s", argv[1]);
  test_set_context("last message", last_msg);
  return 1;
}

/* The GUID (FMI 2.0) or instantiation token (FMI 3.0) of the FMU on the resources, from a
 * standalone instance. Every other test needs it: run it first. */
static inline void test_guid_from_resources(void) {
  fmu_instance *s = fmu_instantiate_standalone(&FMU_MODEL, fmu_resource_dir);
  REQUIRE(s != NULL);
#if FMI_TEST_API == 3
  fmu_derive_guid3(s, fmu_guid);
  CHECK(strcmp(fmu_guid, s->guid) != 0); /* the FMI 3.0 token is not the FMI 2.0 GUID */
#else
  memcpy(fmu_guid, s->guid, sizeof fmu_guid);
#endif
  fmu_free_standalone(s);
}

#if FMI_TEST_API == 3
/* ---- FMI 3.0 ------------------------------------------------------------------------------- */
typedef fmi3Instance api_instance;
typedef fmi3FMUState api_state;
typedef fmi3ValueReference api_vr;
typedef fmi3Byte api_byte;
#define API_OK fmi3OK
#define API_ERROR fmi3Error
#define API_REAL "Float64"  /* the type name in the layer's messages */
#define API_CYCLES 500      /* instantiate/free cycles of the leak test */
#define API_FN(fmi2_name, fmi3_name) fmi3_name

static int env_seen = 0;

/* The environment pointer the tests pass; the logger checks it comes back unchanged. */
static int test_env;

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                        fmi3String message) {
  (void)category;
  if (env == &test_env) env_seen = 1;
  snprintf(last_msg, sizeof last_msg, "%s", message);
  if (status >= fmi3Error) n_errors_logged++;
}

static inline api_instance api_make(const char *name) {
  return fmi3InstantiateCoSimulation(name, fmu_guid, fmu_resource_dir, fmi3False, fmi3False,
                                     fmi3False, fmi3False, NULL, 0, &test_env, log_message, NULL);
}

static inline int api_init(api_instance c) {
  if (fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK)
    return fmi3Error;
  return fmi3ExitInitializationMode(c);
}

/* One step; when it succeeds, DoStep's output arguments must say "nothing happened". */
static inline int api_step(api_instance c, double t, double h) {
  fmi3Boolean ev = fmi3True, term = fmi3True, early = fmi3True;
  double last = -1.0;
  fmi3Status s = fmi3DoStep(c, t, h, fmi3False, &ev, &term, &early, &last);
  if (s == fmi3OK) {
    CHECK(!ev && !term && !early);
    CHECK_CMP(fabs(last - (t + h)), <, 1e-15);
  }
  return s;
}

static inline int api_get_real(api_instance c, const api_vr *vr, size_t n, double *x) {
  return fmi3GetFloat64(c, vr, n, x, n);
}

static inline int api_set_real(api_instance c, const api_vr *vr, size_t n, const double *x) {
  return fmi3SetFloat64(c, vr, n, x, n);
}

#else
/* ---- FMI 2.0 ------------------------------------------------------------------------------- */
typedef fmi2Component api_instance;
typedef fmi2FMUstate api_state;
typedef fmi2ValueReference api_vr;
typedef fmi2Byte api_byte;
#define API_OK fmi2OK
#define API_ERROR fmi2Error
#define API_REAL "Real"  /* the type name in the layer's messages */
#define API_CYCLES 1000  /* instantiate/free cycles of the leak test */
#define API_FN(fmi2_name, fmi3_name) fmi2_name

/* Formats with the importer's varargs, as a real importer would. */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
  va_list ap;
  (void)env; (void)name; (void)category;
  va_start(ap, message);
  vsnprintf(last_msg, sizeof last_msg, message, ap);
  va_end(ap);
  if (status >= fmi2Error) n_errors_logged++;
}

static const fmi2CallbackFunctions CB = {logger, calloc, free, NULL, NULL};

static inline api_instance api_make(const char *name) {
  return fmi2Instantiate(name, fmi2CoSimulation, fmu_guid, fmu_resource_uri, &CB, fmi2False,
                         fmi2False);
}

static inline int api_init(api_instance c) {
  if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return fmi2Error;
  if (fmi2EnterInitializationMode(c) != fmi2OK) return fmi2Error;
  return fmi2ExitInitializationMode(c);
}

static inline int api_step(api_instance c, double t, double h) {
  return fmi2DoStep(c, t, h, fmi2False);
}

static inline int api_get_real(api_instance c, const api_vr *vr, size_t n, double *x) {
  return fmi2GetReal(c, vr, n, x);
}

static inline int api_set_real(api_instance c, const api_vr *vr, size_t n, const double *x) {
  return fmi2SetReal(c, vr, n, x);
}
#endif

/* The entry points with the same signature in both versions. */
#define api_exit_init API_FN(fmi2ExitInitializationMode, fmi3ExitInitializationMode)
#define api_get_state API_FN(fmi2GetFMUstate, fmi3GetFMUState)
#define api_set_state API_FN(fmi2SetFMUstate, fmi3SetFMUState)
#define api_free_state API_FN(fmi2FreeFMUstate, fmi3FreeFMUState)
#define api_state_size API_FN(fmi2SerializedFMUstateSize, fmi3SerializedFMUStateSize)
#define api_serialize API_FN(fmi2SerializeFMUstate, fmi3SerializeFMUState)
#define api_deserialize API_FN(fmi2DeSerializeFMUstate, fmi3DeserializeFMUState)
#define api_reset API_FN(fmi2Reset, fmi3Reset)
#define api_terminate API_FN(fmi2Terminate, fmi3Terminate)
#define api_free API_FN(fmi2FreeInstance, fmi3FreeInstance)

#endif /* FMI_TEST_H */
