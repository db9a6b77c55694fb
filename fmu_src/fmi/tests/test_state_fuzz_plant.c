/* test_state_fuzz_plant.c -- the FMU-state fuzz test (state_fuzz.h) of the plant through its
 * fmi2* entry points, under ASan/UBSan in CI: states saved in Instantiated mode, after
 * initialisation with a tolerance and a stop time, while moving, after a capture (the joined
 * model in use) and after the release; plus the checks that a restored state carries the
 * experiment (tolerance after Reset) and that states of another FMU or build are refused. */
#include "state_fuzz.h"

static void set_real(api_instance c, const char *name, double x) {
  api_vr vr = vr_of(c, name);
  CHECK_EQ_INT(fmi2SetReal(c, &vr, 1, &x), fmi2OK);
}

static void set_grasp(api_instance c, int on) {
  api_vr vr = vr_of(c, "grasp");
  fmi2Boolean b = on ? fmi2True : fmi2False;
  CHECK_EQ_INT(fmi2SetBoolean(c, &vr, 1, &b), fmi2OK);
}

static void steps(api_instance c, int n) {
  fmu_instance *inst = (fmu_instance *)c;
  int k;
  for (k = 0; k < n; ++k) CHECK_EQ_INT(api_step(c, inst->time, 1e-3), fmi2OK);
}

static void test_plant_state_fuzz(void) {
  fuzz_run f;
  memset(&f, 0, sizeof f);
  f.rng = 20240917u;
  f.c = api_make("plant");
  REQUIRE(f.c != NULL);
  fuzz_snapshot(&f); /* Instantiated */
  REQUIRE(fmi2SetupExperiment(f.c, fmi2True, 1e-10, 0.0, fmi2True, 100.0) == fmi2OK);
  REQUIRE(fmi2EnterInitializationMode(f.c) == fmi2OK);
  REQUIRE(fmi2ExitInitializationMode(f.c) == fmi2OK);
  fuzz_snapshot(&f); /* t = 0 */
  set_real(f.c, "tau[1]", 0.2);
  set_real(f.c, "tau[8]", -0.1);
  set_real(f.c, "tau[15]", 0.05);
  steps(f.c, 3);
  fuzz_snapshot(&f); /* moving */
  set_grasp(f.c, 1);
  steps(f.c, 2);
  fuzz_snapshot(&f); /* captured: the joined model in use */
  set_grasp(f.c, 0);
  steps(f.c, 1);
  fuzz_snapshot(&f); /* released */
  fuzz_run_all(&f, 5000, "plant");
  CHECK_CMP(f.st.must_reject, >, 1000);
  CHECK_CMP(f.st.rejected, >=, f.st.must_reject);
  CHECK_CMP(f.st.accepted, >, 0);
  fuzz_free(&f);
  api_free(f.c);
}

/* The experiment is part of the state: restored after Reset, the instance integrates with the
 * saved tolerance (tighter than solver.rtol, so that another one would show in the bits) and
 * stop time again: bit for bit the same continuation. */
static void test_experiment_is_restored(void) {
  api_instance c = api_make("plant");
  fmu_instance *inst = (fmu_instance *)c;
  api_state s = NULL;
  api_vr q1;
  double a, b;
  REQUIRE(c != NULL);
  q1 = vr_of(c, "q[1]");
  REQUIRE(fmi2SetupExperiment(c, fmi2True, 1e-11, 0.0, fmi2True, 0.5) == fmi2OK);
  REQUIRE(fmi2EnterInitializationMode(c) == fmi2OK && fmi2ExitInitializationMode(c) == fmi2OK);
  set_real(c, "tau[1]", 0.5);
  steps(c, 2);
  REQUIRE(api_get_state(c, &s) == fmi2OK);
  steps(c, 20);
  CHECK_EQ_INT(fmi2GetReal(c, &q1, 1, &a), fmi2OK);
  CHECK_EQ_INT(api_reset(c), fmi2OK);
  CHECK(inst->tolerance_defined == 0 && inst->stop_time_defined == 0);
  CHECK_EQ_INT(api_set_state(c, s), fmi2OK);
  CHECK(inst->tolerance_defined == 1 && inst->tolerance == 1e-11);
  CHECK(inst->stop_time_defined == 1 && inst->stop_time == 0.5);
  steps(c, 20);
  CHECK_EQ_INT(fmi2GetReal(c, &q1, 1, &b), fmi2OK);
  CHECK_MSG(a == b, "continuation after Reset + SetFMUstate: %.17g vs %.17g", a, b);
  CHECK_EQ_INT(fmi2DoStep(c, inst->time, 1.0, fmi2True), fmi2Error); /* the stop time holds */
  CHECK(strstr(last_msg, "stop time") != NULL);
  api_free_state(c, &s);
  api_free(c);
}

/* The message of a refused state names the field: a NaN time, a hand frame out of range, another
 * joint count. */
static void test_messages_name_the_field(void) {
  fuzz_run f;
  api_state s = NULL;
  unsigned char *buf;
  memset(&f, 0, sizeof f);
  f.c = api_make("plant");
  REQUIRE(f.c != NULL && api_init(f.c) == fmi2OK);
  fuzz_snapshot(&f);
  buf = (unsigned char *)malloc(f.size);
  REQUIRE(buf != NULL);
  memcpy(buf, f.snap[0], f.size);
  {
    const double nan = NAN;
    memcpy(buf + offsetof(fmu_state_header, time), &nan, sizeof nan);
  }
  CHECK_EQ_INT(api_deserialize(f.c, (const api_byte *)buf, f.size, &s), fmi2Error);
  CHECK_MSG(strstr(last_msg, "time nan is not finite"), "%s", last_msg);
  memcpy(buf, f.snap[0], f.size);
  buf[sizeof(fmu_state_header) + fmu_field_offset(f.c, "hand_frame")] = 99;
  CHECK_EQ_INT(api_deserialize(f.c, (const api_byte *)buf, f.size, &s), fmi2Error);
  CHECK_MSG(strstr(last_msg, "hand 1: frame 99") && strstr(last_msg, "nothing was changed"), "%s",
            last_msg);
  memcpy(buf, f.snap[0], f.size);
  buf[sizeof(fmu_state_header) + fmu_field_offset(f.c, "n")] = 14;
  CHECK_EQ_INT(api_deserialize(f.c, (const api_byte *)buf, f.size, &s), fmi2Error);
  CHECK_MSG(strstr(last_msg, "n differs from this FMU's as built"), "%s", last_msg);
  free(buf);
  fuzz_free(&f);
  api_free(f.c);
}

int main(int argc, char **argv) {
  if (!fmi_test_args(argc, argv)) return 2;
  if (!RUN_TEST(test_guid_from_resources)) return TEST_REPORT();
  RUN_TEST(test_experiment_is_restored);
  RUN_TEST(test_messages_name_the_field);
  RUN_TEST(test_plant_state_fuzz);
  return TEST_REPORT();
}
