/* test_state_fuzz_controller.c -- the FMU-state fuzz test (fmu_src/fmi/tests/state_fuzz.h) of a
 * controller through its fmi2* entry points, under ASan/UBSan in CI. Built twice: against
 * rac_controller and (CTL_TEST_TORQUE_OPTIMAL) against torque_optimal_controller in phase 2,
 * whose phase-II model (the target merged into hand 1's body) is then in use. States are saved
 * in Instantiated mode, after initialisation (the start not yet latched) and after the first
 * steps (latched). */
#include "scenario_defaults.h"
#include "state_fuzz.h"

#ifdef CTL_TEST_TORQUE_OPTIMAL
#define LABEL "torque_optimal_controller (phase 2)"
#else
#define LABEL "rac_controller"
#endif

static void set_inputs(api_instance c, int k) {
  static const double q_start[] = SCN_Q_START;
  char name[32];
  int i;
  for (i = 0; i < SCN_Q_START_N; ++i) {
    api_vr vr;
    double x = 0.01 * sin(0.3 * k + i);
    snprintf(name, sizeof name, "qd[%d]", i + 1);
    vr = vr_of(c, name);
    CHECK_EQ_INT(fmi2SetReal(c, &vr, 1, &x), fmi2OK);
    x = q_start[i] + 1e-3 * k * cos(i);
    snprintf(name, sizeof name, "q[%d]", i + 1);
    vr = vr_of(c, name);
    CHECK_EQ_INT(fmi2SetReal(c, &vr, 1, &x), fmi2OK);
  }
}

static void test_controller_state_fuzz(void) {
  fuzz_run f;
  int k;
  memset(&f, 0, sizeof f);
  f.rng = 77u;
  f.c = api_make("controller");
  REQUIRE(f.c != NULL);
#ifdef CTL_TEST_TORQUE_OPTIMAL
  {
    api_vr vr = vr_of(f.c, "phase");
    fmi2Integer two = 2;
    REQUIRE(fmi2SetInteger(f.c, &vr, 1, &two) == fmi2OK);
  }
#endif
  fuzz_snapshot(&f); /* Instantiated */
  REQUIRE(api_init(f.c) == fmi2OK);
  set_inputs(f.c, 0);
  fuzz_snapshot(&f); /* initialised, the start not latched */
  for (k = 0; k < 3; ++k) {
    set_inputs(f.c, k);
    REQUIRE(api_step(f.c, k * 1e-3, 1e-3) == fmi2OK);
  }
  set_inputs(f.c, 3);
  fuzz_snapshot(&f); /* latched */
  CHECK(((const fmu_instance *)f.c)->state == FMU_STATE_STEP_COMPLETE);
  fuzz_run_all(&f, 5000, LABEL);
  CHECK_CMP(f.st.must_reject, >, 500);
  CHECK_CMP(f.st.accepted, >, 0);
  fuzz_free(&f);
  api_free(f.c);
}

int main(int argc, char **argv) {
  if (!fmi_test_args(argc, argv)) return 2;
  if (!RUN_TEST(test_guid_from_resources)) return TEST_REPORT();
  RUN_TEST(test_controller_state_fuzz);
  return TEST_REPORT();
}
