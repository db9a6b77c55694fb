/* test_controller_limits.c -- divergence is named (run under ASan/UBSan in CI). Built for
 * rac_controller and (CTL_TEST_TORQUE_OPTIMAL) torque_optimal_controller: a torque beyond the
 * URDF effort limit, a joint rate beyond the velocity limit and a task that stays singular for
 * diag.singular_after are each logged as a warning with the time and the quantity, once per run,
 * and shown by ctrl.effort_ratio, ctrl.velocity_ratio and ctrl.singular_time; the reference case
 * logs none of them. A FIFO as model.urdf is refused instead of blocking. */
#define _POSIX_C_SOURCE 200809L /* mkstemp, mkdtemp, mkfifo, close */
#include <math.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fmi_test.h"
#include "scenario_defaults.h"

/* Every warning, appended (the tests count the ones they expect). */
static char warnings[16384];
static int n_warnings;

static void counting_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                            fmi2String category, fmi2String message, ...) {
  va_list ap;
  char msg[2048];
  size_t used = strlen(warnings);
  (void)env; (void)name; (void)category;
  va_start(ap, message);
  vsnprintf(msg, sizeof msg, message, ap);
  va_end(ap);
  snprintf(last_msg, sizeof last_msg, "%s", msg);
  if (status == fmi2Warning) {
    ++n_warnings;
    snprintf(warnings + used, sizeof warnings - used, "%s\n", msg);
  }
}

static const fmi2CallbackFunctions COUNTING = {counting_logger, calloc, free, NULL, NULL};

static fmi2Component make(void) {
  warnings[0] = '\0';
  n_warnings = 0;
  return fmi2Instantiate("limits", fmi2CoSimulation, fmu_guid, fmu_resource_uri, &COUNTING,
                         fmi2False, fmi2False);
}

static double get(fmi2Component c, const char *name) {
  fmi2ValueReference vr = vr_of(c, name);
  double x = NAN;
  CHECK_EQ_INT(fmi2GetReal(c, &vr, 1, &x), fmi2OK);
  return x;
}

static void set(fmi2Component c, const char *name, double x) {
  fmi2ValueReference vr = vr_of(c, name);
  CHECK_EQ_INT(fmi2SetReal(c, &vr, 1, &x), fmi2OK);
}

static int count(const char *needle) {
  int n = 0;
  const char *p = warnings;
  while ((p = strstr(p, needle)) != NULL) {
    ++n;
    p += strlen(needle);
  }
  return n;
}

/* n steps of 1 ms from the instance's time, the outputs read at each point (as a master does). */
static void run(fmi2Component c, int n) {
  int k;
  for (k = 0; k < n; ++k) {
    (void)get(c, "tau[1]");
    CHECK_EQ_INT(fmi2DoStep(c, ((fmu_instance *)c)->time, 1e-3, fmi2True), fmi2OK);
  }
}

/* The warnings of a case, into the test's output. */
static void show(void) { printf("%s", warnings); }

static void test_reference_case_is_quiet(void) {
  fmi2Component c = make();
  REQUIRE(c != NULL);
  CHECK_EQ_INT(api_init(c), fmi2OK);
  run(c, 20);
  CHECK_CMP(get(c, "ctrl.effort_ratio"), <, 0.1); /* |tau| < 1 N m, limit 100 N m */
  CHECK_CMP(get(c, "ctrl.effort_ratio"), >, 0.0);
  CHECK_CMP(get(c, "ctrl.velocity_ratio"), <, 1.0);
  CHECK_CMP(get(c, "ctrl.singular_time"), ==, 0.0);
  CHECK_MSG(n_warnings == 0, "warnings: %s", warnings);
  fmi2FreeInstance(c);
}

/* path: the file at src with every occurrence of `from` replaced by `to`; returns 0. */
static int write_replaced(const char *src, const char *path, const char *from, const char *to) {
  FILE *in = fopen(src, "rb"), *out = fopen(path, "wb");
  char line[4096];
  int rc = in && out ? 0 : -1;
  while (rc == 0 && fgets(line, sizeof line, in)) {
    const char *p = line, *hit;
    while ((hit = strstr(p, from)) != NULL) {
      fwrite(p, 1, (size_t)(hit - p), out);
      fputs(to, out);
      p = hit + strlen(from);
    }
    fputs(p, out);
  }
  if (in) fclose(in);
  if (out && fclose(out) != 0) rc = -1;
  return rc;
}

/* model.urdf: the reference robot with effort limits of 1e-9 N m (instead of 100). */
static void test_effort_limit(void) {
  char path[] = "/tmp/test_controller_limits_XXXXXX";
  char urdf[1400];
  const char *value = path;
  fmi2Component c;
  fmi2ValueReference vr;
  int fd = mkstemp(path);
  REQUIRE(fd >= 0);
  close(fd);
  snprintf(urdf, sizeof urdf, "%srobot.urdf", fmu_resource_dir);
  REQUIRE(write_replaced(urdf, path, "effort=\"100\"", "effort=\"1e-9\"") == 0);
  c = make();
  REQUIRE(c != NULL);
  vr = vr_of(c, "model.urdf");
  CHECK_EQ_INT(fmi2SetString(c, &vr, 1, &value), fmi2OK);
  CHECK_EQ_INT(api_init(c), fmi2OK);
  run(c, 10);
  CHECK_CMP(get(c, "ctrl.effort_ratio"), >, 1.0);
  show();
  CHECK_EQ_INT(count("exceeds its URDF effort limit 1e-09 by a factor"), 1);
  CHECK_MSG(strstr(warnings, "t=") && strstr(warnings, ": tau[") && strstr(warnings, "(joint 'arm"),
            "%s", warnings);
  fmi2FreeInstance(c);
  remove(path);
}

static void test_velocity_limit(void) {
  fmi2Component c = make();
  REQUIRE(c != NULL);
  CHECK_EQ_INT(api_init(c), fmi2OK);
  run(c, 3);
  set(c, "qd[3]", 5.0); /* limit 2 rad/s */
  CHECK_CLOSE(get(c, "ctrl.velocity_ratio"), 2.5, 1e-12);
  run(c, 5);
  show();
  CHECK_EQ_INT(count("exceeds its URDF velocity limit"), 1);
  CHECK_MSG(strstr(warnings, "t=0.003: qd[3] = 5 (joint 'arm1_joint3')"), "%s", warnings);
  fmi2FreeInstance(c);
}

/* dls.eps above every singular value: damped least squares from the start; the warning comes
 * once, when the task has been singular for diag.singular_after = 5 ms. */
static void test_singular_for_too_long(void) {
  fmi2Component c = make();
  REQUIRE(c != NULL);
  set(c, "dls.eps", 1e3);
  set(c, "diag.singular_after", 5e-3);
  CHECK_EQ_INT(api_init(c), fmi2OK);
  run(c, 4);
  CHECK_CMP(get(c, "ctrl.dls_active"), ==, 1.0);
  CHECK_CLOSE(get(c, "ctrl.singular_time"), 4e-3, 1e-12);
  CHECK_EQ_INT(count("has been singular"), 0);
  run(c, 15);
  show();
  CHECK_EQ_INT(count("has been singular"), 1);
  CHECK_MSG(strstr(warnings, "t=0.005: the task has been singular for 0.005 s") &&
                strstr(warnings, "sigma_min(J*) = "),
            "%s", warnings);
  fmi2FreeInstance(c);
}

static void test_negative_threshold_is_refused(void) {
  fmi2Component c = make();
  REQUIRE(c != NULL);
  set(c, "diag.singular_after", -1.0);
  CHECK_EQ_INT(api_init(c), fmi2Error);
  CHECK_MSG(strstr(last_msg, "diag.singular_after (-1) must be >= 0"), "%s", last_msg);
  fmi2FreeInstance(c);
}

/* A FIFO given as model.urdf is refused at once (it used to block ExitInitializationMode). */
static void test_model_urdf_fifo_is_refused(void) {
  char dir[] = "/tmp/test_controller_limits_XXXXXX", path[128];
  const char *value = path;
  fmi2Component c;
  fmi2ValueReference vr;
  REQUIRE(mkdtemp(dir) != NULL);
  snprintf(path, sizeof path, "%s/model.urdf", dir);
  REQUIRE(mkfifo(path, 0600) == 0);
  c = make();
  REQUIRE(c != NULL);
  vr = vr_of(c, "model.urdf");
  CHECK_EQ_INT(fmi2SetString(c, &vr, 1, &value), fmi2OK);
  CHECK_EQ_INT(api_init(c), fmi2Error);
  CHECK_MSG(strstr(last_msg, "model.urdf") && strstr(last_msg, "not a regular file"), "%s",
            last_msg);
  fmi2FreeInstance(c);
  remove(path);
  rmdir(dir);
}

int main(int argc, char **argv) {
  if (!fmi_test_args(argc, argv)) return 2;
  if (!RUN_TEST(test_guid_from_resources)) return TEST_REPORT();
  RUN_TEST(test_reference_case_is_quiet);
  RUN_TEST(test_effort_limit);
  RUN_TEST(test_velocity_limit);
  RUN_TEST(test_singular_for_too_long);
  RUN_TEST(test_negative_threshold_is_refused);
  RUN_TEST(test_model_urdf_fifo_is_refused);
  return TEST_REPORT();
}
