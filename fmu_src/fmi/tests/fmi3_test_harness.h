/* fmi3_test_harness.h -- for the C tests that drive an FMU through its fmi3* functions: a CHECK
 * macro that counts failures, an FMI 3.0 logMessage callback that keeps the last message, and a
 * name lookup (FMI 3.0 counterpart of fmi_test_harness.h). */
#ifndef FMI3_TEST_HARNESS_H
#define FMI3_TEST_HARNESS_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu.h"

static int failures = 0;
static char last_msg[2048];
static int n_errors_logged = 0;
static int env_seen = 0;

#define CHECK(cond)                                                           \
  do {                                                                        \
    if (!(cond)) {                                                            \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      fprintf(stderr, "  last message: %s\n", last_msg);                      \
      failures++;                                                             \
    }                                                                         \
  } while (0)

/* The environment pointer the tests pass; the logger checks it comes back unchanged. */
static int test_env;

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                        fmi3String message) {
  (void)category;
  if (env == &test_env) env_seen = 1;
  snprintf(last_msg, sizeof last_msg, "%s", message);
  if (status >= fmi3Error) n_errors_logged++;
}

/* Value reference of a variable by name (a test failure if there is none). */
static fmi3ValueReference vr_of(fmi3Instance c, const char *name) {
  const fmu_instance *inst = (const fmu_instance *)c;
  int k;
  for (k = 0; k < inst->vt.nvars; ++k)
    if (strcmp(inst->vt.vars[k].name, name) == 0) return (fmi3ValueReference)k;
  fprintf(stderr, "no variable %s\n", name);
  failures++;
  return 0;
}

#endif
