/* test_fmi_names.c -- the variable names an FMU builds from its robot (run under ASan/UBSan in
 * CI): a joint named like one of the plant's own variables ("base", "hand1": "base.r[1]" twice)
 * or a joint name that breaks the structured naming convention ("arm 1") makes fmi2Instantiate
 * fail with a message naming the variable and the joint, and fmu_mdgen (the build step that
 * writes modelDescription.xml) fail, instead of producing an FMU that importers reject.
 * Usage: test_fmi_names RESOURCE_DIR FMU_MDGEN */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <stdarg.h>
#include <stdlib.h>
#include <unistd.h>

#include "fmi_test.h"

static char all_msgs[8192];

static void collecting_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                              fmi2String category, fmi2String message, ...) {
  va_list ap;
  size_t used = strlen(all_msgs);
  (void)env; (void)name; (void)status; (void)category;
  va_start(ap, message);
  vsnprintf(all_msgs + used, sizeof all_msgs - used, message, ap);
  va_end(ap);
  used = strlen(all_msgs);
  snprintf(all_msgs + used, sizeof all_msgs - used, "\n");
}

static const fmi2CallbackFunctions COLLECT = {collecting_logger, calloc, free, NULL, NULL};
static const char *mdgen;

/* A resource directory whose robot.urdf is the reference one with `from` renamed `to`. */
static int make_resources(char *dir, const char *from, const char *to) {
  char src[1300], dst[1300], line[4096];
  FILE *in, *out;
  snprintf(src, sizeof src, "%srobot.urdf", fmu_resource_dir);
  strcpy(dir, "/tmp/test_fmi_names_XXXXXX");
  if (!mkdtemp(dir)) return -1;
  snprintf(dst, sizeof dst, "%s/robot.urdf", dir);
  in = fopen(src, "rb");
  out = fopen(dst, "wb");
  if (!in || !out) return -1;
  while (fgets(line, sizeof line, in)) {
    char *hit = strstr(line, from);
    if (hit) {
      fwrite(line, 1, (size_t)(hit - line), out);
      fputs(to, out);
      fputs(hit + strlen(from), out);
    } else {
      fputs(line, out);
    }
  }
  fclose(in);
  return fclose(out);
}

static void remove_resources(const char *dir) {
  char path[1300];
  snprintf(path, sizeof path, "%s/robot.urdf", dir);
  remove(path);
  snprintf(path, sizeof path, "%s/md.xml", dir);
  remove(path);
  rmdir(dir);
}

/* Instantiation from the renamed robot fails with messages containing both needles, and so
 * does fmu_mdgen. */
static void expect_refused(const char *from, const char *to, const char *needle1,
                           const char *needle2) {
  char dir[64], uri[128], cmd[1600];
  fmi2Component c;
  REQUIRE(make_resources(dir, from, to) == 0);
  snprintf(uri, sizeof uri, "file://%s/", dir);
  all_msgs[0] = '\0';
  c = fmi2Instantiate("p", fmi2CoSimulation, fmu_guid, uri, &COLLECT, fmi2False, fmi2False);
  CHECK_MSG(c == NULL, "%s -> %s: instantiated", from, to);
  if (c) fmi2FreeInstance(c);
  CHECK_MSG(strstr(all_msgs, needle1) && strstr(all_msgs, needle2), "%s -> %s: messages\n%s", from,
            to, all_msgs);
  snprintf(cmd, sizeof cmd, "%s %s/ %s/md.xml 2>/dev/null >/dev/null", mdgen, dir, dir);
  CHECK_MSG(system(cmd) != 0, "%s -> %s: fmu_mdgen succeeded", from, to);
  remove_resources(dir);
}

static void test_joint_named_like_a_variable(void) {
  expect_refused("\"rw_x\"", "\"base\"", "variable name 'base.r[1]' is given twice",
                 "Position of joint base");
  expect_refused("\"arm2_joint6\"", "\"hand1\"", "variable name 'hand1.r[1]' is given twice",
                 "rename it");
}

static void test_joint_name_not_structured(void) {
  expect_refused("\"arm1_joint2\"", "\"arm1 joint2\"", "joint 'arm1 joint2'", "identifier");
  expect_refused("\"rw_y\"", "\"rw'y\"", "joint 'rw'y'", "identifier");
}

/* The reference robot builds, through fmu_mdgen too. */
static void test_reference_builds(void) {
  char dir[64], cmd[1600];
  REQUIRE(make_resources(dir, "no such text", "") == 0);
  snprintf(cmd, sizeof cmd, "%s %s/ %s/md.xml >/dev/null", mdgen, dir, dir);
  CHECK_EQ_INT(system(cmd), 0);
  remove_resources(dir);
}

int main(int argc, char **argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s RESOURCE_DIR FMU_MDGEN\n", argv[0]);
    return 2;
  }
  mdgen = argv[2];
  if (!fmi_test_args(2, argv)) return 2;
  if (!RUN_TEST(test_guid_from_resources)) return TEST_REPORT();
  RUN_TEST(test_reference_builds);
  RUN_TEST(test_joint_named_like_a_variable);
  RUN_TEST(test_joint_name_not_structured);
  return TEST_REPORT();
}
