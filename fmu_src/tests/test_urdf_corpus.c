/* test_urdf_corpus.c -- hostile URDFs (run under ASan/UBSan in CI): invalid physics, values that
 * are not physical, hostile names, hostile sizes, files that are not regular files. Each must be
 * refused with an error code and a message naming the problem (and the link or joint), quickly:
 * the reader is linear in the document's length and never blocks. */
#define _POSIX_C_SOURCE 200809L
#include <fcntl.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "rbd.h"
#include "test_harness.h"
#include "xml.h"

static rbd_model g_model; /* large: keep off the stack */

#define INERTIA(ixx, ixy, iyy, izz)                                                            \
  "<inertia ixx='" ixx "' ixy='" ixy "' ixz='0' iyy='" iyy "' iyz='0' izz='" izz "'/>"
#define LINK_WITH(n, mass, inertia) \
  "<link name='" n "'><inertial><mass value='" mass "'/>" inertia "</inertial></link>"
#define LINK(n) LINK_WITH(n, "1", INERTIA("1", "0", "1", "1"))
#define JOINT_NAMED(name, type, inner) \
  "<joint name='" name "' type='" type "'><parent link='a'/><child link='b'/>" inner "</joint>"
#define ROBOT(body) "<robot name='r'>" body "</robot>"
/* link a (the base), link b (given) and joint j from a to b with more elements inside */
#define AB(link_b, inner) ROBOT(LINK("a") link_b JOINT_NAMED("j", "revolute", inner))

typedef struct {
  const char *what;
  const char *xml;
  const char *expect[3]; /* substrings of the message (NULL-terminated list) */
} corpus_case;

static const corpus_case k_corpus[] = {
    /* ---- invalid physics ---- */
    {"negative principal moment", AB(LINK_WITH("b", "1", INERTIA("-1", "0", "1", "1")), ""),
     {"link 'b'", "not positive semi-definite", NULL}},
    {"indefinite through a product of inertia", AB(LINK_WITH("b", "1", INERTIA("1", "2", "1", "1")), ""),
     {"link 'b'", "not positive semi-definite", "-1"}},
    {"triangle inequality", AB(LINK_WITH("b", "1", INERTIA("0.1", "0", "0.1", "1")), ""),
     {"link 'b' (moving body of joint 'j')", "triangle", NULL}},
    {"point mass on a joint", AB(LINK_WITH("b", "1", INERTIA("0", "0", "0", "0")), ""),
     {"link 'b' (moving body of joint 'j')", "not positive definite", NULL}},
    {"massless moving link", AB("<link name='b'/>", ""), {"link 'b' (moving body of joint 'j')", "non-positive mass", NULL}},
    {"massless base", ROBOT("<link name='a'/>" LINK("b") JOINT_NAMED("j", "revolute", "")),
     {"link 'a' (the free-floating base)", "non-positive mass", NULL}},
    {"negative mass", AB(LINK_WITH("b", "-3", INERTIA("1", "0", "1", "1")), ""), {"link 'b'", "negative", NULL}},
    {"mass 1e300", AB(LINK_WITH("b", "1e300", INERTIA("1", "0", "1", "1")), ""),
     {"<mass> of link 'b'", "not a physical value", NULL}},
    {"inertia 1e200", AB(LINK_WITH("b", "1", INERTIA("1e200", "0", "1e200", "1e200")), ""),
     {"<inertia> of link 'b'", "not a physical value", NULL}},
    {"origin 1e13 m", AB(LINK("b"), "<origin xyz='1e13 0 0'/>"), {"<origin> of joint 'j'", "not a physical value", NULL}},
    {"axis norm overflows", AB(LINK("b"), "<axis xyz='1e300 1e300 0'/>"), {"<axis> of joint 'j'", "not a physical", NULL}},
    {"zero axis", AB(LINK("b"), "<axis xyz='0 -0 0'/>"), {"joint 'j'", "zero vector", NULL}},
    {"NaN", AB(LINK("b"), "<axis xyz='nan 0 1'/>"), {"<axis> of joint 'j'", "not a valid number", NULL}},
    {"inf", AB(LINK("b"), "<origin rpy='inf 0 0'/>"), {"<origin> of joint 'j'", "not a valid number", NULL}},
    {"overflowing literal", AB(LINK_WITH("b", "1e309", INERTIA("1", "0", "1", "1")), ""),
     {"<mass> of link 'b'", "not a valid number", NULL}},
    {"negative effort", AB(LINK("b"), "<limit effort='-1' velocity='1'/>"),
     {"attribute 'effort' of <limit> of joint 'j'", "-1 is negative", NULL}},
    {"velocity 1e300", AB(LINK("b"), "<limit effort='1' velocity='1e300'/>"),
     {"<limit> of joint 'j'", "not a physical value", NULL}},
    {"two limits", AB(LINK("b"), "<limit effort='1'/><limit effort='2'/>"), {"joint 'j'", "more than one <limit>", NULL}},
    /* ---- hostile names ---- */
    {"space in a joint name", ROBOT(LINK("a") LINK("b") JOINT_NAMED("arm 1", "revolute", "")),
     {"joint 'arm 1'", "identifier", "'arm 1.r[1]'"}},
    {"quote in a joint name", ROBOT(LINK("a") LINK("b") JOINT_NAMED("a&quot;b", "revolute", "")),
     {"joint 'a\"b'", "identifier", NULL}},
    {"leading digit", ROBOT(LINK("a") LINK("b") JOINT_NAMED("1st", "prismatic", "")), {"joint '1st'", "identifier", NULL}},
    {"bracket", ROBOT(LINK("a") LINK("b") JOINT_NAMED("q[1]", "continuous", "")), {"joint 'q[1]'", "identifier", NULL}},
    {"dot", ROBOT(LINK("a") LINK("b") JOINT_NAMED("a.b", "revolute", "")), {"joint 'a.b'", "identifier", NULL}},
    {"non-ASCII", ROBOT(LINK("a") LINK("b") JOINT_NAMED("\xc3\xa4rm", "revolute", "")), {"identifier", NULL, NULL}},
    {"empty joint name", ROBOT(LINK("a") LINK("b") JOINT_NAMED("", "revolute", "")), {"is empty", NULL, NULL}},
    {"duplicate joint names",
     ROBOT(LINK("a") LINK("b") LINK("c") JOINT_NAMED("j", "revolute", "")
               "<joint name='j' type='revolute'><parent link='a'/><child link='c'/></joint>"),
     {"duplicate joint name 'j'", NULL, NULL}},
    {"name too long",
     ROBOT(LINK("a") LINK("b") JOINT_NAMED("j123456789012345678901234567890123456789012345678901234567890123", "revolute", "")),
     {"too long", NULL, NULL}},
};

static double seconds_since(clock_t start) { return (double)(clock() - start) / CLOCKS_PER_SEC; }

static void check_refused(const char *what, const char *xml, const char *const expect[3]) {
  char err[1024];
  int ret, k;
  err[0] = '\0';
  ret = rbd_model_parse_urdf(&g_model, xml, err, sizeof err);
  CHECK_MSG(ret != 0, "%s: accepted", what);
  for (k = 0; k < 3 && expect[k]; ++k)
    CHECK_MSG(strstr(err, expect[k]) != NULL, "%s: message '%s' lacks '%s'", what, err, expect[k]);
  CHECK_MSG(g_model.nbodies == 0, "%s: model zeroed on error", what);
}

static void test_corpus(void) {
  size_t i;
  for (i = 0; i < sizeof k_corpus / sizeof k_corpus[0]; ++i)
    check_refused(k_corpus[i].what, k_corpus[i].xml, k_corpus[i].expect);
}

/* What is refused above is accepted just inside the bounds. */
static void test_accepted_near_the_bounds(void) {
  static const char *const ok[] = {
      AB(LINK_WITH("b", "1e12", INERTIA("1e12", "0", "1e12", "1e12")), "<origin xyz='1e12 -1e12 0'/>"),
      AB(LINK_WITH("b", "1", INERTIA("0.5", "0", "0.5", "1")), "<limit effort='0' velocity='0'/>"), /* a disc */
      AB(LINK("b"), "<axis xyz='4.9e-324 0 0'/><limit lower='-1e300' upper='1e300' effort='1e12'/>"),
      ROBOT(LINK("a") LINK("b") "<joint name='fixed joint with spaces' type='fixed'><parent link='a'/><child "
                                "link='b'/></joint>"),
      ROBOT(LINK("a") LINK("b") JOINT_NAMED("_Arm_1_joint_2", "revolute", "")),
  };
  size_t i;
  for (i = 0; i < sizeof ok / sizeof ok[0]; ++i) {
    char err[512];
    const int ret = rbd_model_parse_urdf(&g_model, ok[i], err, sizeof err);
    CHECK_MSG(ret == 0, "document %zu refused: %s", i, err);
    if (!ret) CHECK(rbd_model_validate(&g_model, err, sizeof err) == 0);
  }
  REQUIRE(rbd_model_parse_urdf(&g_model, ok[2], NULL, 0) == 0);
  CHECK_CLOSE(g_model.bodies[1].axis[0], 1.0, 0); /* normalised */
  CHECK_CLOSE(g_model.bodies[1].effort_limit, 1e12, 0);
  CHECK_CLOSE(g_model.bodies[1].velocity_limit, 0.0, 0);
}

/* A tag with n attributes a0="0" a1="0" ... inside link b. */
static char *many_attributes(int n, int duplicate_last) {
  const size_t cap = (size_t)n * 16 + 512;
  char *buf = (char *)malloc(cap);
  size_t used;
  int i;
  if (!buf) return NULL;
  used = (size_t)snprintf(buf, cap, "<robot name='r'>" LINK("a") "<link name='b'><visual");
  for (i = 0; i < n; ++i)
    used += (size_t)snprintf(buf + used, cap - used, " a%d='0'", duplicate_last && i == n - 1 ? 0 : i);
  snprintf(buf + used, cap - used, "/>" "<inertial><mass value='1'/>" INERTIA("1", "0", "1", "1")
                                   "</inertial></link>" JOINT_NAMED("j", "revolute", "") "</robot>");
  return buf;
}

static void test_hostile_sizes(void) {
  char err[512];
  char *doc;
  clock_t start = clock();
  int ret;
  /* 100 000 attributes (took 64 s with the quadratic duplicate check): refused at once */
  doc = many_attributes(100000, 0);
  REQUIRE(doc != NULL);
  ret = rbd_model_parse_urdf(&g_model, doc, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_XML && strstr(err, "<visual> has more than 64 attributes"), "100k attributes: %s", err);
  CHECK_CMP(seconds_since(start), <, 1.0);
  free(doc);
  doc = many_attributes(XML_MAX_ATTRS, 0);
  REQUIRE(doc != NULL);
  CHECK_MSG(rbd_model_parse_urdf(&g_model, doc, err, sizeof err) == 0, "64 attributes: %s", err);
  free(doc);
  doc = many_attributes(XML_MAX_ATTRS, 1);
  REQUIRE(doc != NULL);
  ret = rbd_model_parse_urdf(&g_model, doc, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_XML && strstr(err, "duplicate attribute 'a0'"), "duplicate: %s", err);
  free(doc);
  /* 10 MB of skipped elements with attributes, a 1 MB name, 100 000 nested elements */
  {
    const size_t n = 200000, cap = n * 64 + 1024;
    size_t used, i;
    doc = (char *)malloc(cap);
    REQUIRE(doc != NULL);
    used = (size_t)snprintf(doc, cap, "<robot name='r'><link name='a'>");
    for (i = 0; i < n; ++i)
      used += (size_t)snprintf(doc + used, cap - used, "<visual x='1' y='2' z='3' w='%zu'/>", i);
    snprintf(doc + used, cap - used, "<inertial><mass value='1'/>" INERTIA("1", "0", "1", "1") "</inertial></link></robot>");
    start = clock();
    ret = rbd_model_parse_urdf(&g_model, doc, err, sizeof err);
    CHECK_MSG(ret == 0, "many skipped elements: %s", err);
    CHECK_CMP(seconds_since(start), <, 5.0);
    memset(doc, 'x', 1000000);
    memcpy(doc, "<robot name='", 13);
    memcpy(doc + 1000000, "'/>", 4);
    ret = rbd_model_parse_urdf(&g_model, doc, err, sizeof err);
    CHECK_MSG(ret == RBD_ERR_URDF && strstr(err, "too long"), "1 MB name: %s", err);
    used = (size_t)snprintf(doc, cap, "<robot name='r'>");
    for (i = 0; i < 100000; ++i) used += (size_t)snprintf(doc + used, cap - used, "<a>");
    ret = rbd_model_parse_urdf(&g_model, doc, err, sizeof err);
    CHECK_MSG(ret == RBD_ERR_XML && strstr(err, "nested too deeply"), "deep nesting: %s", err);
    free(doc);
  }
}

/* Writes text to path; returns 0. */
static int write_text(const char *path, const char *text) {
  FILE *f = fopen(path, "wb");
  if (!f) return -1;
  fputs(text, f);
  return fclose(f);
}

static void test_files_that_are_not_urdf(void) {
  char dir[] = "/tmp/test_urdf_corpus_XXXXXX";
  char path[256], err[512];
  clock_t start;
  int ret, fd;
  REQUIRE(mkdtemp(dir) != NULL);
  /* a FIFO without a writer: refused at once instead of blocking */
  snprintf(path, sizeof path, "%s/model.urdf", dir);
  REQUIRE(mkfifo(path, 0600) == 0);
  start = clock();
  ret = rbd_model_load_urdf(&g_model, path, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_IO && strstr(err, "not a regular file") && strstr(err, path), "FIFO: %s", err);
  CHECK_CMP(seconds_since(start), <, 1.0);
  remove(path);
  /* a directory; a device (its size is 0: an empty document) */
  ret = rbd_model_load_urdf(&g_model, dir, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_IO && strstr(err, "cannot read") && strstr(err, "directory"), "directory: %s",
            err);
  start = clock();
  ret = rbd_model_load_urdf(&g_model, "/dev/zero", err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_XML && strstr(err, "no root element"), "/dev/zero: %s", err);
  CHECK_CMP(seconds_since(start), <, 1.0);
  /* a sparse file larger than RBD_URDF_MAX_BYTES: refused from its size, not read */
  fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
  REQUIRE(fd >= 0);
  CHECK(ftruncate(fd, (off_t)RBD_URDF_MAX_BYTES + 1) == 0);
  close(fd);
  ret = rbd_model_load_urdf(&g_model, path, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_IO && strstr(err, "too large"), "large file: %s", err);
  /* empty, a NUL byte, no permission to read */
  CHECK(write_text(path, "") == 0);
  ret = rbd_model_load_urdf(&g_model, path, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_XML && strstr(err, "no root element"), "empty: %s", err);
  fd = open(path, O_WRONLY | O_TRUNC);
  REQUIRE(fd >= 0);
  CHECK(write(fd, "<robot\0name='r'/>", 17) == 17);
  close(fd);
  ret = rbd_model_load_urdf(&g_model, path, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_XML && strstr(err, "NUL byte"), "NUL: %s", err);
  CHECK(write_text(path, ROBOT(LINK("a"))) == 0);
  CHECK_EQ_INT(rbd_model_load_urdf(&g_model, path, err, sizeof err), 0);
  if (geteuid() != 0) { /* root reads anything */
    CHECK(chmod(path, 0) == 0);
    ret = rbd_model_load_urdf(&g_model, path, err, sizeof err);
    CHECK_MSG(ret == RBD_ERR_IO && strstr(err, "cannot open"), "unreadable: %s", err);
  }
  remove(path);
  rmdir(dir);
}

int main(void) {
  RUN_TEST(test_corpus);
  RUN_TEST(test_accepted_near_the_bounds);
  RUN_TEST(test_hostile_sizes);
  RUN_TEST(test_files_that_are_not_urdf);
  printf("%zu hostile documents refused, and the files: a FIFO, a directory, a device, one too "
         "large, an empty one, one with a NUL byte, an unreadable one\n",
         sizeof k_corpus / sizeof k_corpus[0]);
  return TEST_REPORT();
}
