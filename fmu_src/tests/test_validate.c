/* test_validate.c -- validate.c: eigenvalues of a symmetric 3x3 (against known spectra and
 * random rotations of them), the physical-inertia test, and rbd_model_validate on the reference
 * robot with each of its invariants broken in turn. */
#include <float.h>

#include "rbd.h"
#include "rbd_math.h"
#include "test_harness.h"

static rbd_model g_model, g_bad; /* large: keep off the stack */

/* A = R diag(d) R^T with a random rotation R. */
static void rotated_diagonal(test_rng *rng, const double d[3], double A[9]) {
  double q[4], R[9], D[9] = {0};
  rng_unit_quat(rng, q);
  rbd_quat_to_R(q, R);
  D[0] = d[0];
  D[4] = d[1];
  D[8] = d[2];
  m3_congruence_sym(R, D, A);
}

static void test_eigenvalues_known_spectra(void) {
  static const double spectra[][3] = {{1, 2, 3},       {0.5, 0.5, 1},      {-1, 0, 1},
                                      {1e-12, 1, 1e6}, {7, 7, 7},          {0, 0, 0},
                                      {-3, -2, -1},    {1e-300, 1e-300, 2}, {1e200, 2e200, 3e200}};
  test_rng rng = {42};
  size_t k;
  int trial;
  for (k = 0; k < sizeof spectra / sizeof spectra[0]; ++k)
    for (trial = 0; trial < 50; ++trial) {
      double A[9], ev[3];
      const double scale = fmax(fabs(spectra[k][0]), fabs(spectra[k][2]));
      int i;
      rotated_diagonal(&rng, spectra[k], A);
      CHECK_EQ_INT(rbd_sym3_eigenvalues(A, ev), 0);
      for (i = 0; i < 3; ++i)
        CHECK_MSG(fabs(ev[i] - spectra[k][i]) <= 64 * DBL_EPSILON * scale, "spectrum %zu: ev[%d] = %.17g, want %.17g",
                  k, i, ev[i], spectra[k][i]);
      CHECK(ev[0] <= ev[1] && ev[1] <= ev[2]);
    }
}

static void test_eigenvalues_closed_form(void) {
  /* [[2 1 0] [1 2 0] [0 0 5]]: 1, 3, 5; a non-symmetric input uses its symmetric part */
  const double A[9] = {2, 1, 0, 1, 2, 0, 0, 0, 5};
  const double B[9] = {2, 2, 0, 0, 2, 0, 0, 0, 5};
  double ev[3], A_nan[9];
  CHECK_EQ_INT(rbd_sym3_eigenvalues(A, ev), 0);
  CHECK_CLOSE(ev[0], 1.0, 1e-15);
  CHECK_CLOSE(ev[1], 3.0, 1e-15);
  CHECK_CLOSE(ev[2], 5.0, 1e-15);
  CHECK_EQ_INT(rbd_sym3_eigenvalues(B, ev), 0);
  CHECK_CLOSE(ev[0], 1.0, 1e-15);
  memcpy(A_nan, A, sizeof A);
  A_nan[5] = NAN;
  CHECK_EQ_INT(rbd_sym3_eigenvalues(A_nan, ev), -1);
  A_nan[5] = INFINITY;
  CHECK_EQ_INT(rbd_sym3_eigenvalues(A_nan, ev), -1);
}

static rbd_inertia inertia_with(double mass, double a, double b, double c, double offdiag) {
  rbd_inertia in;
  memset(&in, 0, sizeof in);
  in.mass = mass;
  in.I[0] = a;
  in.I[4] = b;
  in.I[8] = c;
  in.I[1] = in.I[3] = offdiag;
  return in;
}

static void test_inertia_physical(void) {
  double ev[3];
  rbd_inertia in;
  rbd_inertia box;
  const double size[3] = {0.3, 0.6, 0.4};
  rbd_inertia_box(20.0, size, &box);
  CHECK_EQ_INT(rbd_inertia_physical(&box, ev), RBD_INERTIA_OK);
  in = inertia_with(1, 0.05, 0.05, 0.1, 0); /* a disc: I1 + I2 = I3 */
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_OK);
  in = inertia_with(1, 0.0833, 0.0833, 0.1666, 0); /* rounded disc */
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_OK);
  in = inertia_with(0, 1, 1, 1, 0);
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_MASS);
  in = inertia_with(-1, 1, 1, 1, 0);
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_MASS);
  in = inertia_with(NAN, 1, 1, 1, 0);
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_NOT_FINITE);
  in = inertia_with(1, 1, 1, 1, 0);
  in.com[2] = INFINITY;
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_NOT_FINITE);
  in = inertia_with(1, 1, -1, 1, 0); /* negative moment */
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_INDEFINITE);
  in = inertia_with(1, 1, 1, 1, 2); /* positive diagonal, indefinite: 1 - 2 < 0 */
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_INDEFINITE);
  CHECK_CLOSE(ev[0], -1.0, 1e-15);
  in = inertia_with(1, 0, 0, 0, 0); /* a point mass: not positive definite */
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_INDEFINITE);
  in = inertia_with(1, 83.3333, 0.00616667, 3.14159, 0); /* positive definite, I1 + I2 < I3 */
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_TRIANGLE);
  in = inertia_with(1, 1, 1, 1, 0);
  in.I[1] = 0.5; /* I[3] stays 0 */
  CHECK_EQ_INT(rbd_inertia_physical(&in, ev), RBD_INERTIA_ASYMMETRIC);
  CHECK(strstr(rbd_inertia_problem(RBD_INERTIA_TRIANGLE), "triangle") != NULL);
  CHECK(strstr(rbd_inertia_problem(RBD_INERTIA_MASS), "non-positive mass") != NULL);
}

/* Each broken invariant of a copy of the reference model is reported (and names what). */
static void expect_invalid(const char *what, const char *needle) {
  char why[256];
  why[0] = '\0';
  CHECK_MSG(rbd_model_validate(&g_bad, why, sizeof why) != 0, "%s: accepted", what);
  CHECK_MSG(strstr(why, needle) != NULL, "%s: message '%s' lacks '%s'", what, why, needle);
  g_bad = g_model;
}

static void test_model_validate(void) {
  char err[512], why[256];
  REQUIRE(rbd_model_load_urdf(&g_model, RBD_TEST_URDF, err, sizeof err) == 0);
  CHECK_MSG(rbd_model_validate(&g_model, why, sizeof why) == 0, "reference: %s", why);
  CHECK(rbd_model_same_structure(&g_model, &g_model));
  g_bad = g_model;
  g_bad.nbodies = 0;
  expect_invalid("no bodies", "counts");
  g_bad.nbodies = RBD_MAX_BODIES + 1;
  expect_invalid("too many bodies", "counts");
  g_bad.ndof = -1;
  expect_invalid("ndof", "counts");
  g_bad.nframes = RBD_MAX_FRAMES + 1;
  expect_invalid("nframes", "counts");
  g_bad.bodies[3].parent = 3;
  expect_invalid("parent not before", "body 3: parent");
  g_bad.bodies[3].parent = -5;
  expect_invalid("negative parent", "body 3: parent");
  g_bad.bodies[0].parent = 0;
  expect_invalid("base parent", "body 0");
  g_bad.bodies[4].joint_type = (rbd_joint_type)7;
  expect_invalid("joint type", "joint type 7");
  g_bad.bodies[5].axis[1] = 0.5;
  expect_invalid("axis", "unit vector");
  g_bad.bodies[5].R_joint[2] = 0.3;
  expect_invalid("rotation", "rigid transform");
  g_bad.bodies[5].p_joint[0] = NAN;
  expect_invalid("position", "rigid transform");
  g_bad.bodies[2].inertia.mass = -2.0;
  expect_invalid("mass", "non-positive mass");
  g_bad.bodies[2].inertia.I[8] = 1e3;
  expect_invalid("triangle", "triangle");
  g_bad.bodies[2].effort_limit = -1.0;
  expect_invalid("effort", "limit");
  g_bad.frames[4].body = 99;
  expect_invalid("frame body", "frame 4");
  g_bad.frames[4].p[1] = INFINITY;
  expect_invalid("frame position", "frame 4");
  memset(g_bad.frames[2].name, 'x', sizeof g_bad.frames[2].name);
  expect_invalid("frame name", "frame 2");
  memset(g_bad.bodies[2].joint_name, 'x', sizeof g_bad.bodies[2].joint_name);
  expect_invalid("joint name", "NUL");
  g_bad.bodies[6].parent = 2; /* still a valid tree, another one */
  CHECK(rbd_model_validate(&g_bad, NULL, 0) == 0);
  CHECK(!rbd_model_same_structure(&g_bad, &g_model));
  g_bad = g_model;
  g_bad.frames[1].body = 2;
  CHECK(!rbd_model_same_structure(&g_bad, &g_model));
}

int main(void) {
  RUN_TEST(test_eigenvalues_known_spectra);
  RUN_TEST(test_eigenvalues_closed_form);
  RUN_TEST(test_inertia_physical);
  RUN_TEST(test_model_validate);
  return TEST_REPORT();
}
