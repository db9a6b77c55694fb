/* fmi3_test_harness.h -- for the C tests that drive an FMU through its fmi3* functions: the
 * shared pieces (fmu_test_common.h) and an FMI 3.0 logMessage callback that keeps the last
 * message and checks that the instance environment comes back unchanged. */
#ifndef FMI3_TEST_HARNESS_H
#define FMI3_TEST_HARNESS_H

#include "fmi3Functions.h"
#include "fmu_test_common.h"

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

#endif
