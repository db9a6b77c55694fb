/* test_fmi_plant.c -- FMI behaviour of the plant through its fmi2* entry points (run under
 * ASan/UBSan in CI): the tests FMI 2.0 and 3.0 share (plant_tests.h: call sequence, set checks,
 * FMU state round trip, independent instances, non-finite inputs, reset, terminate,
 * instantiate/free cycles) and those of FMI 2.0: instantiation arguments and GUID, '%' in log
 * text, log categories, outputs in Initialization Mode, stop time and an integrator failure, the
 * actuators' saturation. */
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

/* One step from rest with the torques tau on joints 1, 2 and 13 (arm1_joint1, arm1_joint2, rw_x)
 * and actuator.saturate = sat; the count of clipped joints read before the step, then qd[1..15],
 * E_abs, tau_sq_int after it. */
static void saturation_step(fmi2Boolean sat, const double tau[3], double *count, double out[17]) {
  fmi2Component c = api_make("saturation");
  fmi2ValueReference vsat, vtau[3], vcount, vout[17];
  char name[16];
  int i;
  REQUIRE(c != NULL);
  vsat = vr_of(c, "actuator.saturate");
  vtau[0] = vr_of(c, "tau[1]");
  vtau[1] = vr_of(c, "tau[2]");
  vtau[2] = vr_of(c, "tau[13]");
  vcount = vr_of(c, "actuator.saturated");
  for (i = 0; i < 15; ++i) {
    snprintf(name, sizeof name, "qd[%d]", i + 1);
    vout[i] = vr_of(c, name);
  }
  vout[15] = vr_of(c, "E_abs");
  vout[16] = vr_of(c, "tau_sq_int");
  CHECK_EQ_INT(fmi2SetBoolean(c, &vsat, 1, &sat), fmi2OK);
  CHECK_EQ_INT(api_init(c), fmi2OK);
  CHECK_EQ_INT(fmi2SetReal(c, vtau, 3, tau), fmi2OK);
  CHECK_EQ_INT(fmi2GetReal(c, &vcount, 1, count), fmi2OK);
  CHECK_EQ_INT(fmi2DoStep(c, 0.0, 1e-3, fmi2True), fmi2OK);
  CHECK_EQ_INT(fmi2GetReal(c, vout, 17, out), fmi2OK);
  fmi2FreeInstance(c);
}

/* actuator.saturate clips each torque input to +-its URDF effort limit before it acts (100 N m
 * on the reference robot's arm joints; the reaction wheels have none): torques beyond the limits
 * move the robot as the limits themselves do, bit for bit, and actuator.saturated counts the
 * joints clipped; without the switch nothing is clipped. */
static void test_saturation(void) {
  const double beyond[3] = {250.0, -300.0, 500.0}, at_limit[3] = {100.0, -100.0, 500.0};
  double clipped[17] = {0}, limited[17] = {0}, free_run[17] = {0};
  double n_clipped = -1, n_limited = -1, n_free = -1;
  int i, same = 1, differs = 0;
  saturation_step(fmi2True, beyond, &n_clipped, clipped);
  saturation_step(fmi2False, at_limit, &n_limited, limited);
  saturation_step(fmi2False, beyond, &n_free, free_run);
  CHECK_CMP(n_clipped, ==, 2.0); /* joints 1 and 2, not the wheel */
  CHECK_CMP(n_limited, ==, 0.0);
  CHECK_CMP(n_free, ==, 0.0);
  for (i = 0; i < 17; ++i) {
    same &= clipped[i] == limited[i];
    differs |= clipped[i] != free_run[i];
  }
  CHECK_MSG(same, "a clipped torque does not act as its limit");
  CHECK_MSG(differs, "the torques beyond the limits act as the limits without the switch");
  CHECK(clipped[0] != 0.0 && clipped[12] != 0.0); /* joint 1 and the wheel moved */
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
  RUN_TEST(test_saturation);
  RUN_TEST(test_instantiate_free_cycles);
  printf("%d errors logged as expected\n", n_errors_logged);
  return TEST_REPORT();
}
