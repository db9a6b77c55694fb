/* fmi_test_harness.h -- for the C tests that drive an FMU through its fmi2* functions: the
 * shared pieces (fmu_test_common.h), a logger that keeps the last message (formatted with the
 * importer's varargs, as a real importer would) and calloc/free callbacks. */
#ifndef FMI_TEST_HARNESS_H
#define FMI_TEST_HARNESS_H

#include <stdarg.h>

#include "fmi2Functions.h"
#include "fmu_test_common.h"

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

#endif
