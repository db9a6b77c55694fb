/* fmi_test_harness.h -- shared by the C tests that drive an FMU through its fmi2* functions:
 * a CHECK macro that counts failures, a logger that keeps the last message (formatted with the
 * importer's varargs, as a real importer would), calloc/free callbacks, and a name lookup. */
#ifndef FMI_TEST_HARNESS_H
#define FMI_TEST_HARNESS_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu.h"

static int failures = 0;
static char last_msg[2048];
static int n_errors_logged = 0;

#define CHECK(cond)                                                           \
  do {                                                                        \
    if (!(cond)) {                                                            \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      fprintf(stderr, "  last message: %s\n", last_msg);                      \
      failures++;                                                             \
    }                                                                         \
  } while (0)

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

/* Value reference of a variable by name (a test failure if there is none). */
static fmi2ValueReference vr_of(fmi2Component c, const char *name) {
  const fmu_instance *inst = (const fmu_instance *)c;
  int k;
  for (k = 0; k < inst->vt.nvars; ++k)
    if (strcmp(inst->vt.vars[k].name, name) == 0) return (fmi2ValueReference)k;
  fprintf(stderr, "no variable %s\n", name);
  failures++;
  return 0;
}

#endif
