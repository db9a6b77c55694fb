/* test_urdf.c -- the URDF reader: the reference robot, fixed-joint merging, conventions, errors. */
#include <locale.h>
#include <stdlib.h>

#include "rbd.h"
#include "test_harness.h"

static rbd_model g_model; /* large: keep off the stack */

static const char *const k_joint_order[15] = {
    "arm1_joint1", "arm1_joint2", "arm1_joint3", "arm1_joint4", "arm1_joint5",
    "arm1_joint6", "arm2_joint1", "arm2_joint2", "arm2_joint3", "arm2_joint4",
    "arm2_joint5", "arm2_joint6", "rw_x",        "rw_y",        "rw_z"};

static void test_reference(void) {
  char err[512];
  int ret = rbd_model_load_urdf(&g_model, RBD_TEST_URDF, err, sizeof err);
  int i, f;
  CHECK_MSG(ret == 0, "load reference URDF: %s", err);
  if (ret) return;
  CHECK_MSG(strcmp(g_model.name, "dual_arm_space_robot") == 0, "robot name '%s'", g_model.name);
  CHECK_MSG(g_model.nbodies == 16, "nbodies %d", g_model.nbodies);
  CHECK_MSG(g_model.ndof == 15, "ndof %d", g_model.ndof);
  CHECK_MSG(g_model.nv == 21, "nv %d", g_model.nv);
  CHECK_MSG(g_model.nframes == 18, "nframes %d", g_model.nframes);
  CHECK_MSG(strcmp(g_model.bodies[0].link_name, "base") == 0, "base link '%s'", g_model.bodies[0].link_name);
  CHECK_MSG(g_model.bodies[0].parent == -1 && g_model.bodies[0].joint_type == RBD_JOINT_FREE, "base joint");
  for (i = 1; i < 16; ++i) {
    CHECK_MSG(strcmp(g_model.bodies[i].joint_name, k_joint_order[i - 1]) == 0, "body %d joint '%s', expected '%s'", i,
          g_model.bodies[i].joint_name, k_joint_order[i - 1]);
    CHECK_MSG(g_model.bodies[i].parent < i, "parent order");
    CHECK_MSG(g_model.bodies[i].joint_type == RBD_JOINT_REVOLUTE, "joint type of %d", i);
    CHECK_MSG(rbd_model_find_joint(&g_model, k_joint_order[i - 1]) == i, "find_joint %s", k_joint_order[i - 1]);
  }
  CHECK_MSG(g_model.bodies[1].parent == 0 && g_model.bodies[2].parent == 1 && g_model.bodies[7].parent == 0 &&
            g_model.bodies[13].parent == 0 && g_model.bodies[15].parent == 0,
        "tree structure");
  CHECK_CLOSE(rbd_model_total_mass(&g_model), 579.0, 1e-12);
  /* <limit effort velocity> of the arm joints; the reaction wheels have none (0) */
  CHECK_CLOSE(g_model.bodies[1].effort_limit, 100.0, 0);
  CHECK_CLOSE(g_model.bodies[12].velocity_limit, 2.0, 0);
  CHECK_CLOSE(g_model.bodies[13].effort_limit, 0.0, 0);
  CHECK_CLOSE(g_model.bodies[15].velocity_limit, 0.0, 0);
  CHECK_MSG(rbd_model_validate(&g_model, NULL, 0) == 0, "the reference model is consistent");
  CHECK_CLOSE(g_model.bodies[1].p_joint[0], 0.5, 0);
  CHECK_CLOSE(g_model.bodies[1].p_joint[1], 0.25, 0);
  CHECK_CLOSE(g_model.bodies[1].axis[2], 1.0, 0);
  CHECK_CLOSE(g_model.bodies[3].inertia.I[4], 0.2432, 0);
  CHECK_CLOSE(g_model.bodies[3].inertia.com[0], 0.3, 0);
  /* hands: frames on the last arm bodies, 0.15 m along x */
  f = rbd_model_find_frame(&g_model, "arm1_hand");
  CHECK_MSG(f >= 0, "arm1_hand frame");
  if (f >= 0) {
    CHECK_MSG(g_model.frames[f].body == 6, "arm1_hand body %d", g_model.frames[f].body);
    CHECK_CLOSE(g_model.frames[f].p[0], 0.15, 0);
    CHECK_CLOSE(g_model.frames[f].R[0], 1.0, 0);
  }
  f = rbd_model_find_frame(&g_model, "arm2_hand");
  CHECK_MSG(f >= 0 && g_model.frames[f].body == 12, "arm2_hand frame on body 12");
  /* the hand links have no inertia: the merged bodies keep theirs */
  CHECK_CLOSE(g_model.bodies[6].inertia.mass, 3.0, 0);
  for (i = 0; i < g_model.nbodies; ++i) {
    f = rbd_model_find_frame(&g_model, g_model.bodies[i].link_name);
    CHECK_MSG(f >= 0 && g_model.frames[f].body == i && g_model.frames[f].p[0] == 0.0 && g_model.frames[f].R[0] == 1.0,
          "frame of body link %s", g_model.bodies[i].link_name);
  }
  CHECK_MSG(rbd_model_find_frame(&g_model, "nope") == -1, "unknown frame");
  CHECK_MSG(rbd_model_find_joint(&g_model, "nope") == -1, "unknown joint");
}

/* Fixed joints with inertia, rpy origins, inertial origin rotation, prismatic, non-unit axis,
 * comments, DOCTYPE, entities, unknown elements. */
static const char *k_generic =
    "<?xml version='1.0' encoding='utf-8'?>\n"
    "<!DOCTYPE robot [ <!ENTITY foo 'bar'> ]>\n"
    "<!-- a comment <robot> -->\n"
    "<robot name=\"gen&amp;eric\" xmlns:xacro=\"http://example.org/xacro\">\n"
    "  <material name='blue'><color rgba='0 0 1 1'/></material>\n"
    "  <link name='base'><inertial><mass value='10'/><origin xyz='0.1 0 0' rpy='0 0 0'/>\n"
    "    <inertia ixx='1' ixy='0' ixz='0' iyy='2' iyz='0' izz='3'/></inertial>\n"
    "    <visual><geometry><box size='1 1 1'/></geometry></visual></link>\n"
    "  <joint name='j1' type='prismatic'><parent link='base'/><child link='l1'/>\n"
    "    <origin xyz='0 0 1' rpy='0.1 0.2 0.3'/><axis xyz='0 0 2'/><limit lower='0' upper='1'/></joint>\n"
    "  <link name='l1'><inertial><origin xyz='0 0.2 0' rpy='0 0 1.5707963267948966'/><mass value='2.0e0'/>\n"
    "    <inertia ixx='0.1' ixy='0' ixz='0' iyy='0.2' iyz='0' izz='0.3'/></inertial></link>\n"
    "  <joint name='fix' type='fixed'><parent link='l1'/><child link='tool'/><origin xyz='0.5 0 0' rpy='0 1.5707963267948966 0'/></joint>\n"
    "  <link name='tool'><inertial><mass value='1'/><inertia ixx='0.01' ixy='0' ixz='0' iyy='0.01' iyz='0' izz='0.02'/></inertial></link>\n"
    "  <joint name='j2' type='continuous'><parent link='tool'/><child link='l2'/><origin xyz='0 0 0.3'/><axis xyz='1 1 0'/></joint>\n"
    "  <link name='l2'><inertial><mass value='1'/><inertia ixx='0.01' ixy='0' ixz='0' iyy='0.01' iyz='0' izz='0.01'/></inertial></link>\n"
    "  <gazebo reference='l2'><material>Gazebo/Blue</material></gazebo>\n"
    "</robot>\n";

static void test_generic(void) {
  char err[512];
  int ret = rbd_model_parse_urdf(&g_model, k_generic, err, sizeof err);
  double R[9], Rz[9], Rf[9];
  rbd_inertia l1, tool, sum;
  static const double Z3[3] = {0, 0, 0};
  int k, f;
  CHECK_MSG(ret == 0, "generic URDF: %s", err);
  if (ret) return;
  CHECK_MSG(strcmp(g_model.name, "gen&eric") == 0, "entity in name: '%s'", g_model.name);
  CHECK_MSG(g_model.nbodies == 3 && g_model.nframes == 4, "generic counts %d %d", g_model.nbodies, g_model.nframes);
  CHECK_MSG(g_model.bodies[1].joint_type == RBD_JOINT_PRISMATIC, "prismatic");
  CHECK_CLOSE(g_model.bodies[1].axis[2], 1.0, 0);
  rbd_rpy_to_R(0.1, 0.2, 0.3, R);
  for (k = 0; k < 9; ++k) CHECK_CLOSE(g_model.bodies[1].R_joint[k], R[k], 0);
  /* l1's inertial origin is rotated by 90 deg about z (ixx and iyy swap) */
  /* body 1 = l1 merged with tool via the fixed joint */
  memset(&l1, 0, sizeof l1);
  l1.mass = 2.0;
  l1.com[1] = 0.2;
  rbd_rpy_to_R(0, 0, 1.5707963267948966, Rz);
  {
    double I0[9] = {0.1, 0, 0, 0, 0.2, 0, 0, 0, 0.3};
    rbd_inertia raw;
    memset(&raw, 0, sizeof raw);
    raw.mass = 2.0;
    memcpy(raw.I, I0, sizeof I0);
    rbd_inertia_transform(&raw, Rz, Z3, &l1);
    l1.com[1] = 0.2;
  }
  memset(&tool, 0, sizeof tool);
  tool.mass = 1.0;
  tool.I[0] = 0.01;
  tool.I[4] = 0.01;
  tool.I[8] = 0.02;
  rbd_rpy_to_R(0, 1.5707963267948966, 0, Rf);
  {
    const double pf[3] = {0.5, 0, 0};
    rbd_inertia_transform(&tool, Rf, pf, &tool);
  }
  rbd_inertia_add(&l1, &tool, &sum);
  CHECK_CLOSE(g_model.bodies[1].inertia.mass, 3.0, 0);
  for (k = 0; k < 3; ++k) CHECK_CLOSE(g_model.bodies[1].inertia.com[k], sum.com[k], 1e-15);
  for (k = 0; k < 9; ++k) CHECK_CLOSE(g_model.bodies[1].inertia.I[k], sum.I[k], 1e-15);
  /* tool frame on body 1, at the fixed joint origin; j2 joint placement includes the fixed offset */
  f = rbd_model_find_frame(&g_model, "tool");
  CHECK_MSG(f >= 0 && g_model.frames[f].body == 1, "tool frame on body 1");
  if (f >= 0) CHECK_CLOSE(g_model.frames[f].p[0], 0.5, 0);
  CHECK_MSG(g_model.bodies[2].parent == 1, "j2 parent is the merged body");
  /* p_joint of j2 = p_fix + R_fix (0 0 0.3) = (0.5 + 0.3 sin(pi/2)*..): R_fix = Ry(pi/2): z -> x */
  CHECK_CLOSE(g_model.bodies[2].p_joint[0], 0.5 + 0.3, 1e-15);
  CHECK_CLOSE(g_model.bodies[2].axis[0], sqrt(0.5), 1e-15);
  CHECK_CLOSE(g_model.bodies[2].axis[1], sqrt(0.5), 1e-15);
}

typedef struct {
  const char *what;
  const char *xml;
  const char *expect; /* substring of the message */
} error_case;

#define LINK(n) "<link name='" n "'><inertial><mass value='1'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>"
#define JOINT(n, p, c) "<joint name='" n "' type='revolute'><parent link='" p "'/><child link='" c "'/><axis xyz='0 0 1'/></joint>"
#define ROBOT(body) "<robot name='r'>" body "</robot>"
/* joint 'j' of the given type from link 'a' to link 'b', with more elements inside */
#define JOINT_AB(type, inner) \
  "<joint name='j' type='" type "'><parent link='a'/><child link='b'/>" inner "</joint>"
/* links 'a' and 'b' and joint 'j' between them */
#define ROBOT_AB(type, inner) ROBOT(LINK("a") LINK("b") JOINT_AB(type, inner))
/* link 'a' with the given <inertial> contents */
#define INERTIAL_A(inner) ROBOT("<link name='a'><inertial>" inner "</inertial></link>")
#define INERTIA_BUT_IZZ "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0'"
#define INERTIA INERTIA_BUT_IZZ " izz='1'/>"

static const error_case k_errors[] = {
    {"empty document", "", "no root element"},
    {"not xml", "hello", "text outside the root element"},
    {"unclosed root", "<robot name='r'>" LINK("a"), "document ends inside <robot>"},
    {"mismatched end tag", "<robot name='r'><link name='a'></joint></robot>", "does not match <link>"},
    {"unterminated comment", "<robot name='r'><!-- x </robot>", "unterminated comment"},
    {"unquoted attribute", "<robot name=r></robot>", "must be quoted"},
    {"unterminated attribute", "<robot name='r></robot>", "'<' in the value of attribute 'name'"},
    {"attribute without value", "<robot name></robot>", "has no '='"},
    {"duplicate attribute", "<robot name='a' name='b'></robot>", "duplicate attribute 'name'"},
    {"bad entity", "<robot name='a&b;'></robot>", "unknown entity"},
    {"two roots", ROBOT(LINK("a")) "<robot name='s'/>", "more than one root element"},
    {"wrong root", "<model name='r'/>", "root element is <model>"},
    {"robot without name", "<robot>" LINK("a") "</robot>", "missing attribute 'name' of <robot>"},
    {"link without name", ROBOT("<link/>"), "missing attribute 'name' of <link>"},
    {"joint without type", ROBOT(LINK("a") LINK("b") "<joint name='j'><parent link='a'/><child link='b'/></joint>"),
     "missing attribute 'type' of <joint> 'j'"},
    {"joint without parent", ROBOT(LINK("a") LINK("b") "<joint name='j' type='fixed'><child link='b'/></joint>"),
     "joint 'j': missing <parent>"},
    {"parent without link attribute",
     ROBOT(LINK("a") LINK("b") "<joint name='j' type='fixed'><parent/><child link='b'/></joint>"),
     "missing attribute 'link' of <parent> of joint 'j'"},
    {"mass without value", INERTIAL_A("<mass/>" INERTIA), "missing attribute 'value' of <mass> of link 'a'"},
    {"inertia without izz", INERTIAL_A("<mass value='1'/>" INERTIA_BUT_IZZ "/>"),
     "missing attribute 'izz' of <inertia> of link 'a'"},
    {"inertial without inertia", INERTIAL_A("<mass value='1'/>"), "<inertial> has no <inertia>"},
    {"bad number", INERTIAL_A("<mass value='1,5'/>" INERTIA),
     "attribute 'value' of <mass> of link 'a': '1,5' is not a valid number"},
    {"short vector", ROBOT_AB("revolute", "<origin xyz='1 2'/>"),
     "attribute 'xyz' of <origin> of joint 'j': expected 3 numbers, got 2"},
    {"unknown joint type", ROBOT_AB("hinge", ""), "unknown joint type 'hinge'"},
    {"floating joint", ROBOT_AB("floating", ""), "type 'floating' is not supported"},
    {"planar joint", ROBOT_AB("planar", ""), "type 'planar' is not supported"},
    {"two parents", ROBOT(LINK("a") LINK("b") LINK("c") JOINT("j1", "a", "c") JOINT("j2", "b", "c")),
     "link 'c' has two parents: joints 'j1' and 'j2'"},
    {"cycle", ROBOT(LINK("a") LINK("b") LINK("c") JOINT("j1", "a", "b") JOINT("j2", "b", "c") JOINT("j3", "c", "b")),
     "has two parents"},
    {"pure cycle", ROBOT(LINK("a") LINK("b") JOINT("j1", "a", "b") JOINT("j2", "b", "a")), "no root link"},
    {"cycle apart from the root", ROBOT(LINK("a") LINK("b") LINK("c") JOINT("j2", "b", "c") JOINT("j3", "c", "b")),
     "cycle in the kinematic tree"},
    {"self loop", ROBOT(LINK("a") JOINT("j", "a", "a")), "connects link 'a' to itself"},
    {"missing parent link", ROBOT(LINK("a") JOINT("j", "x", "a")), "parent link 'x' not found"},
    {"missing child link", ROBOT(LINK("a") JOINT("j", "a", "x")), "child link 'x' not found"},
    {"two roots (forest)", ROBOT(LINK("a") LINK("b")), "more than one root link"},
    {"duplicate link", ROBOT(LINK("a") LINK("a")), "duplicate link name 'a'"},
    {"duplicate joint", ROBOT(LINK("a") LINK("b") LINK("c") JOINT("j", "a", "b") JOINT("j", "a", "c")),
     "duplicate joint name 'j'"},
    {"zero axis", ROBOT_AB("revolute", "<axis xyz='0 0 0'/>"), "joint 'j': <axis> attribute 'xyz' is the zero vector"},
    {"zero mass on a moving body",
     ROBOT(LINK("a") "<link name='b'><inertial><mass value='0'/>" INERTIA "</inertial></link>" JOINT("j", "a", "b")),
     "link 'b' (moving body of joint 'j'): non-positive mass"},
    {"negative mass", INERTIAL_A("<mass value='-1'/>" INERTIA), "attribute 'value' of <mass> of link 'a': -1 is negative"},
    {"no links", "<robot name='r'/>", "has no <link>"},
    {"mimic", ROBOT_AB("revolute", "<mimic joint='x'/>"), "<mimic> joints are not supported"},
};

static void test_errors(void) {
  size_t i;
  for (i = 0; i < sizeof k_errors / sizeof k_errors[0]; ++i) {
    char err[512];
    int ret;
    err[0] = 'X';
    ret = rbd_model_parse_urdf(&g_model, k_errors[i].xml, err, sizeof err);
    CHECK_MSG(ret != 0, "%s: expected an error", k_errors[i].what);
    CHECK_MSG(strstr(err, k_errors[i].expect) != NULL, "%s: message '%s' lacks '%s'", k_errors[i].what, err,
          k_errors[i].expect);
    CHECK_MSG(g_model.nbodies == 0, "%s: model zeroed on error", k_errors[i].what);
  }
  {
    char err[8];
    int ret = rbd_model_parse_urdf(&g_model, "<robot", err, sizeof err);
    CHECK_MSG(ret == RBD_ERR_XML && strlen(err) == sizeof err - 1, "short error buffer is truncated, NUL-terminated");
    ret = rbd_model_parse_urdf(&g_model, "<robot", NULL, 0);
    CHECK_MSG(ret == RBD_ERR_XML, "NULL error buffer");
  }
}

/* A chain of n revolute joints (n + 1 links). */
static char *make_chain(char *buf, size_t cap, int n) {
  size_t used = 0;
  int i;
  used += (size_t)snprintf(buf + used, cap - used, "<robot name='chain'>" LINK("l0"));
  for (i = 1; i <= n; ++i)
    used += (size_t)snprintf(buf + used, cap - used,
                             "<link name='l%d'><inertial><mass value='1'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' "
                             "iyz='0' izz='1'/></inertial></link><joint name='j%d' type='revolute'><parent "
                             "link='l%d'/><child link='l%d'/><axis xyz='0 0 1'/></joint>",
                             i, i, i - 1, i);
  snprintf(buf + used, cap - used, "</robot>");
  return buf;
}

static void test_limits(void) {
  static char buf[65536];
  char err[512];
  int ret = rbd_model_parse_urdf(&g_model, make_chain(buf, sizeof buf, RBD_MAX_BODIES - 1), err, sizeof err);
  CHECK_MSG(ret == 0 && g_model.nbodies == RBD_MAX_BODIES, "a chain of RBD_MAX_BODIES bodies loads: %s", err);
  ret = rbd_model_parse_urdf(&g_model, make_chain(buf, sizeof buf, RBD_MAX_BODIES), err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_LIMIT && strstr(err, "too many bodies") && strstr(err, "j40"), "too many bodies: %s", err);
  ret = rbd_model_parse_urdf(&g_model, make_chain(buf, sizeof buf, RBD_MAX_FRAMES), err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_LIMIT && strstr(err, "too many links"), "too many links: %s", err);
}

static void test_files(void) {
  char err[512];
  int ret = rbd_model_load_urdf(&g_model, "/nonexistent/robot.urdf", err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_IO && strstr(err, "/nonexistent/robot.urdf"), "missing file: %s", err);
  /* a large file (about 150 KB: a long comment) */
  {
    const char *path = "test_urdf_large.urdf";
    FILE *f = fopen(path, "wb");
    int i;
    CHECK_MSG(f != NULL, "cannot write %s", path);
    if (f) {
      fputs("<?xml version='1.0'?>\n<!--", f);
      for (i = 0; i < 3000; ++i) fputs(" padding padding padding padding padding padding\n", f);
      fputs("-->\n", f);
      fputs(k_generic + strlen("<?xml version='1.0' encoding='utf-8'?>\n"), f);
      fclose(f);
      ret = rbd_model_load_urdf(&g_model, path, err, sizeof err);
      CHECK_MSG(ret == 0 && g_model.nbodies == 3, "large file: %s", err);
      remove(path);
    }
  }
  /* parse errors from files carry the path */
  {
    const char *path = "test_urdf_bad.urdf";
    FILE *f = fopen(path, "wb");
    if (f) {
      fputs("<robot name='r'>\n<link name='a'>\n</robot>\n", f);
      fclose(f);
      ret = rbd_model_load_urdf(&g_model, path, err, sizeof err);
      CHECK_MSG(ret == RBD_ERR_XML && strstr(err, path) && strstr(err, "line 3"), "file error message: %s", err);
      remove(path);
    }
  }
}

static void test_locale(void) {
  /* numbers must not depend on LC_NUMERIC (a host application may use a decimal comma) */
  const char *locs[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "C.UTF-8"};
  size_t i;
  for (i = 0; i < sizeof locs / sizeof locs[0]; ++i) {
    if (setlocale(LC_NUMERIC, locs[i])) {
      char err[512];
      int ret = rbd_model_load_urdf(&g_model, RBD_TEST_URDF, err, sizeof err);
      CHECK_MSG(ret == 0, "load under locale %s: %s", locs[i], err);
      if (!ret) CHECK_CLOSE(g_model.bodies[2].inertia.I[4], 0.4948, 0);
    }
  }
  setlocale(LC_NUMERIC, "C");
}

static void test_numbers(void) {
  /* correctly rounded decimal parsing on the fast path, exponents, signs */
  const char *xml =
      "<robot name='n'><link name='a'><inertial><origin xyz='-1.5e-3 +2E2 123456789012345678901234e-21'/>"
      "<mass value='0.1'/><inertia ixx='83.3333' ixy='1e-22' ixz='-0' iyy='83.3333' iyz='0.00616667' "
      "izz='3.14159265358979323846'/></inertial></link></robot>";
  char err[256];
  int ret = rbd_model_parse_urdf(&g_model, xml, err, sizeof err);
  CHECK_MSG(ret == 0, "numbers: %s", err);
  if (ret) return;
  CHECK_MSG(g_model.bodies[0].inertia.com[0] == -1.5e-3, "xyz[0]");
  CHECK_MSG(g_model.bodies[0].inertia.com[1] == 2e2, "xyz[1]");
  CHECK_MSG(fabs(g_model.bodies[0].inertia.com[2] / 123.456789012345678901234 - 1.0) < 1e-15, "long mantissa");
  CHECK_MSG(g_model.bodies[0].inertia.mass == 0.1, "mass 0.1 exactly rounded");
  CHECK_MSG(g_model.bodies[0].inertia.I[0] == 83.3333, "83.3333 exactly rounded");
  CHECK_MSG(g_model.bodies[0].inertia.I[5] == 0.00616667, "0.00616667 exactly rounded");
  CHECK_MSG(g_model.bodies[0].inertia.I[1] == 1e-22, "1e-22");
  CHECK_MSG(fabs(g_model.bodies[0].inertia.I[8] - 3.14159265358979323846) < 1e-15, "many digits");
}

static void test_defaults(void) {
  /* no <axis>, an <axis/> without xyz, no <origin>, a link without <inertial> */
  const char *xml =
      "<robot name='d'>" LINK("a") LINK("b") LINK("c")
      "<joint name='j1' type='revolute'><parent link='a'/><child link='b'/></joint>"
      "<joint name='j2' type='continuous'><parent link='b'/><child link='c'/><axis/></joint>"
      "<joint name='j3' type='fixed'><parent link='c'/><child link='e'/></joint><link name='e'/></robot>";
  char err[256];
  int ret = rbd_model_parse_urdf(&g_model, xml, err, sizeof err);
  CHECK_MSG(ret == 0, "defaults: %s", err);
  if (ret) return;
  CHECK_MSG(g_model.bodies[1].axis[0] == 1.0 && g_model.bodies[1].axis[1] == 0.0, "default axis (no <axis>)");
  CHECK_MSG(g_model.bodies[2].axis[0] == 1.0 && g_model.bodies[2].axis[2] == 0.0, "default axis (<axis/>)");
  CHECK_MSG(g_model.bodies[1].p_joint[0] == 0.0 && g_model.bodies[1].R_joint[0] == 1.0, "default origin");
  CHECK_MSG(g_model.nframes == 4 && g_model.frames[3].body == 2, "massless fixed link is a frame");
}

int main(void) {
  RUN_TEST(test_reference);
  RUN_TEST(test_defaults);
  RUN_TEST(test_generic);
  RUN_TEST(test_errors);
  RUN_TEST(test_limits);
  RUN_TEST(test_files);
  RUN_TEST(test_locale);
  RUN_TEST(test_numbers);
  return TEST_REPORT();
}
