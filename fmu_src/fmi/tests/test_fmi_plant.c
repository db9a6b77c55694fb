/* test_fmi_plant.c -- FMI behaviour of the plant through its fmi2* entry points (run under
 * ASan/UBSan in CI): the tests FMI 2.0 and 3.0 share (plant_tests.h: call sequence, set checks,
 * FMU state round trip, independent instances, non-finite inputs, reset, terminate,
 * instantiate/free cycles) and those of FMI 2.0: instantiation arguments and GUID, '%' in log
 * text, log categories, outputs in Initialization Mode, stop time and an integrator failure. */
#include "plant_tests.h"

/* GUID and argument checks at instantiation */
static void test_instantiation_arguments(void) {
  CHECK(fmi2Instantiate("p", fmi2CoSimulation, "{wrong}", fmu_resource_uri, &CB, 0, 0) == NULL);
  CHECK(strstr(last_msg, "GUID mismatch") != NULL);
  CHECK(fmi2Instantiate("p", fmi2ModelExchange, fmu_guid, fmu_resource_uri, &CB, 0, 0) == NULL);
  CHECK(fmi2Instantiate("", fmi2CoSimulation, fmu_guid, fmu_resource_uri, &CB, 0, 0) == NULL);
  CHECK(fmi2Instantiate("p", fmi2CoSimulation, fmu_guid, "http://x/", &CB, 0, 0) == NULL);
  CHECK(fmi2Instantiate("p", fmi2CoSimulation, fmu_guid, "file:///nonexistent/dir/", &CB, 0, 0) ==
        NULL);
}

/* A '%' in a logged text is printed, never interpreted. */
static void test_percent_in_log_text(void) {
  fmi2Component c = api_make("plant");
  const char *bad = "no%s%n%x_link";
  fmi2ValueReference vr;
  REQUIRE(c != NULL);
  vr = vr_of(c, "hand1.link");
  CHECK_EQ_INT(fmi2SetString(c, &vr, 1, &bad), fmi2OK);
  CHECK_EQ_INT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
  CHECK_EQ_INT(fmi2EnterInitializationMode(c), fmi2OK);
  CHECK_EQ_INT(fmi2ExitInitializationMode(c), fmi2Error);
  CHECK(strstr(last_msg, "no%s%n%x_link") != NULL);
  CHECK_EQ_INT(fmi2Reset(c), fmi2OK);
  fmi2FreeInstance(c);
}

/* A NULL log category is an error, not a crash. */
static void test_null_log_category(void) {
  fmi2Component c = api_make("plant");
  const char *cats[1] = {NULL};
  REQUIRE(c != NULL);
  CHECK_EQ_INT(fmi2SetDebugLogging(c, fmi2True, 1, cats), fmi2Error);
  CHECK(strstr(last_msg, "is NULL") != NULL);
  fmi2FreeInstance(c);
}

/* In Initialization Mode the outputs follow the parameters; after it fixed parameters cannot
 * change, and a step must start at the FMU's time and be positive. */
static void test_initialization(void) {
  fmi2Component c = api_make("plant");
  fmi2ValueReference qv[2], vr;
  double out[2] = {0, 0}, x = 1e-6;
  REQUIRE(c != NULL);
  CHECK_EQ_INT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
  CHECK_EQ_INT(fmi2EnterInitializationMode(c), fmi2OK);
  qv[0] = vr_of(c, "base.quat[1]");
  qv[1] = vr_of(c, "hand1.r[1]");
  CHECK_EQ_INT(fmi2GetReal(c, qv, 2, out), fmi2OK);
  CHECK_CMP(out[0], ==, 1.0);
  CHECK(out[1] > 1.2 && out[1] < 1.4);
  CHECK_EQ_INT(fmi2ExitInitializationMode(c), fmi2OK);
  vr = vr_of(c, "solver.rtol");
  CHECK_EQ_INT(fmi2SetReal(c, &vr, 1, &x), fmi2Error);
  CHECK_EQ_INT(fmi2DoStep(c, 0.5, 1e-3, fmi2True), fmi2Error); /* wrong communication point */
  CHECK_EQ_INT(fmi2DoStep(c, 0.0, -1e-3, fmi2True), fmi2Error);
  CHECK_EQ_INT(fmi2DoStep(c, 0.0, 1e-3, fmi2True), fmi2OK);
  fmi2FreeInstance(c);
}

/* A stop time is enforced when defined; an integrator failure ends the step with a message. */
static void test_stop_time_and_solver_failure(void) {
  fmi2Component c = api_make("plant3");
  fmi2ValueReference vms, tau[2];
  double max_step = 1e-12;
  const double three_four[2] = {3.0, -4.0};
  REQUIRE(c != NULL);
  vms = vr_of(c, "solver.maxStep");
  CHECK_EQ_INT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, 2e-3), fmi2OK);
  CHECK_EQ_INT(fmi2SetReal(c, &vms, 1, &max_step), fmi2OK);
  CHECK_EQ_INT(fmi2EnterInitializationMode(c), fmi2OK);
  CHECK_EQ_INT(fmi2ExitInitializationMode(c), fmi2OK);
  CHECK_EQ_INT(fmi2DoStep(c, 0.0, 3e-3, fmi2True), fmi2Error);
  CHECK(strstr(last_msg, "beyond the stop time") != NULL);
  tau[0] = vr_of(c, "tau[1]");
  tau[1] = vr_of(c, "tau[8]");
  CHECK_EQ_INT(fmi2SetReal(c, tau, 2, three_four), fmi2OK);
  CHECK_EQ_INT(fmi2DoStep(c, 0.0, 1e-3, fmi2True), fmi2Error);
  CHECK(strstr(last_msg, "ERKStep failed over [0, 0.001]") != NULL);
  /* the message names the torques the plant was given */
  CHECK_MSG(strstr(last_msg, "|tau| = 5 N m (max |tau_i| 4 N m)") != NULL, "%s", last_msg);
  fmi2FreeInstance(c);
}

int main(int argc, char **argv) {
  if (!fmi_test_args(argc, argv)) return 2;
  if (!RUN_TEST(test_guid_from_resources)) return TEST_REPORT();
  RUN_TEST(test_instantiation_arguments);
  RUN_TEST(test_call_sequence);
  RUN_TEST(test_percent_in_log_text);
  RUN_TEST(test_set_checks);
  RUN_TEST(test_null_log_category);
  RUN_TEST(test_initialization);
  RUN_TEST(test_fmu_state_round_trip);
  RUN_TEST(test_second_instance);
  RUN_TEST(test_nonfinite_input);
  RUN_TEST(test_stop_time_and_solver_failure);
  RUN_TEST(test_instantiate_free_cycles);
  printf("%d errors logged as expected\n", n_errors_logged);
  return TEST_REPORT();
}
