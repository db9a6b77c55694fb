/* validate.c -- what makes numbers a rigid body and a model a consistent rbd_model: the
 * eigenvalues of a symmetric 3x3 matrix (cyclic Jacobi), the physical-inertia test (mass,
 * positive definiteness, triangle inequality of the principal moments) and the structural
 * check of a whole model (counts, indices, joint types, unit axes, rotations, finite numbers)
 * used by the URDF reader and by the FMUs when they restore a saved state. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "rbd.h"
#include "rbd_math.h"

/* ---- eigenvalues ---------------------------------------------------------------------------- */

/* One Jacobi rotation in the (p, q) plane that zeroes a[p][q] of the symmetric 3x3 matrix a. */
static void jacobi_rotate(double a[9], int p, int q) {
  const double apq = a[3 * p + q];
  double theta, t, c, s;
  int k;
  if (apq == 0.0) return;
  theta = (a[3 * q + q] - a[3 * p + p]) / (2.0 * apq);
  if (fabs(theta) > 1e150)
    t = 0.5 / theta; /* theta^2 would overflow; t ~ 1 / (2 theta) */
  else
    t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
  c = 1.0 / sqrt(t * t + 1.0);
  s = t * c;
  for (k = 0; k < 3; ++k) { /* columns p, q: a <- a J */
    const double akp = a[3 * k + p], akq = a[3 * k + q];
    a[3 * k + p] = c * akp - s * akq;
    a[3 * k + q] = s * akp + c * akq;
  }
  for (k = 0; k < 3; ++k) { /* rows p, q: a <- J^T a */
    const double apk = a[3 * p + k], aqk = a[3 * q + k];
    a[3 * p + k] = c * apk - s * aqk;
    a[3 * q + k] = s * apk + c * aqk;
  }
  a[3 * p + q] = a[3 * q + p] = 0.0;
}

int rbd_sym3_eigenvalues(const double A[9], double ev[3]) {
  double a[9], t;
  int k, sweep;
  for (k = 0; k < 9; ++k)
    if (!isfinite(A[k])) return -1;
  a[0] = A[0];
  a[4] = A[4];
  a[8] = A[8];
  a[1] = a[3] = 0.5 * (A[1] + A[3]);
  a[2] = a[6] = 0.5 * (A[2] + A[6]);
  a[5] = a[7] = 0.5 * (A[5] + A[7]);
  for (sweep = 0; sweep < 32; ++sweep) {
    const double off = fabs(a[1]) + fabs(a[2]) + fabs(a[5]);
    const double diag = fabs(a[0]) + fabs(a[4]) + fabs(a[8]);
    if (off == 0.0 || off <= 1e-18 * diag) break;
    jacobi_rotate(a, 0, 1);
    jacobi_rotate(a, 0, 2);
    jacobi_rotate(a, 1, 2);
  }
  ev[0] = a[0];
  ev[1] = a[4];
  ev[2] = a[8];
  /* ascending */
  if (ev[0] > ev[1]) t = ev[0], ev[0] = ev[1], ev[1] = t;
  if (ev[1] > ev[2]) t = ev[1], ev[1] = ev[2], ev[2] = t;
  if (ev[0] > ev[1]) t = ev[0], ev[0] = ev[1], ev[1] = t;
  return 0;
}

/* ---- physical inertia ------------------------------------------------------------------------ */

static int all_finite(const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

int rbd_inertia_physical(const rbd_inertia *in, double ev[3]) {
  double I[9], e[3];
  int k;
  ev[0] = ev[1] = ev[2] = 0.0;
  if (!isfinite(in->mass) || !all_finite(in->com, 3) || !all_finite(in->I, 9))
    return RBD_INERTIA_NOT_FINITE;
  if (!(in->mass > 0.0)) return RBD_INERTIA_MASS;
  for (k = 0; k < 9; ++k) I[k] = in->I[k];
  if (fabs(I[1] - I[3]) > RBD_INERTIA_SYM_RTOL * (fabs(I[1]) + fabs(I[3])) + 1e-300 ||
      fabs(I[2] - I[6]) > RBD_INERTIA_SYM_RTOL * (fabs(I[2]) + fabs(I[6])) + 1e-300 ||
      fabs(I[5] - I[7]) > RBD_INERTIA_SYM_RTOL * (fabs(I[5]) + fabs(I[7])) + 1e-300)
    return RBD_INERTIA_ASYMMETRIC;
  if (rbd_sym3_eigenvalues(I, e) != 0) return RBD_INERTIA_NOT_FINITE;
  memcpy(ev, e, sizeof e);
  if (!(e[0] > RBD_INERTIA_PD_RTOL * e[2])) return RBD_INERTIA_INDEFINITE;
  if (e[0] + e[1] < e[2] * (1.0 - RBD_INERTIA_TRIANGLE_RTOL)) return RBD_INERTIA_TRIANGLE;
  return RBD_INERTIA_OK;
}

const char *rbd_inertia_problem(int code) {
  switch (code) {
    case RBD_INERTIA_OK: return "a rigid body";
    case RBD_INERTIA_NOT_FINITE: return "a non-finite mass, centre of mass or inertia";
    case RBD_INERTIA_MASS: return "a non-positive mass";
    case RBD_INERTIA_ASYMMETRIC: return "an inertia tensor that is not symmetric";
    case RBD_INERTIA_INDEFINITE: return "an inertia tensor that is not positive definite";
    default:
      return "principal moments of inertia that violate the triangle inequality "
             "(I1 + I2 >= I3)";
  }
}

/* ---- the structure of a model ------------------------------------------------------------------ */

static int fail(char *why, size_t n, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static int fail(char *why, size_t n, const char *fmt, ...) {
  va_list ap;
  if (why && n) {
    va_start(ap, fmt);
    vsnprintf(why, n, fmt, ap);
    va_end(ap);
  }
  return -1;
}

static int terminated(const char *s, size_t cap) { return memchr(s, '\0', cap) != NULL; }

/* R orthonormal with det +1 (to RBD_ROTATION_TOL). */
static int is_rotation(const double R[9]) {
  double RtR[9];
  int i;
  if (!all_finite(R, 9)) return 0;
  m3_tmul(R, R, RtR);
  for (i = 0; i < 9; ++i)
    if (fabs(RtR[i] - (i % 4 == 0 ? 1.0 : 0.0)) > RBD_ROTATION_TOL) return 0;
  return R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
             R[2] * (R[3] * R[7] - R[4] * R[6]) > 0.0;
}

static int check_body(const rbd_model *m, int i, char *why, size_t n) {
  const rbd_body *b = &m->bodies[i];
  double ev[3];
  int code;
  if (!terminated(b->link_name, sizeof b->link_name) || !terminated(b->joint_name, sizeof b->joint_name))
    return fail(why, n, "body %d: a name is not NUL-terminated", i);
  if (i == 0 ? b->parent != -1 || b->joint_type != RBD_JOINT_FREE
             : b->parent < 0 || b->parent >= i ||
                   (b->joint_type != RBD_JOINT_REVOLUTE && b->joint_type != RBD_JOINT_PRISMATIC))
    return fail(why, n, "body %d: parent %d or joint type %d out of range", i, b->parent,
                (int)b->joint_type);
  if (!is_rotation(b->R_joint) || !all_finite(b->p_joint, 3))
    return fail(why, n, "body %d: the joint placement is not a finite rigid transform", i);
  if (i > 0 && (!all_finite(b->axis, 3) || fabs(v3_norm(b->axis) - 1.0) > RBD_ROTATION_TOL))
    return fail(why, n, "body %d: the joint axis is not a unit vector", i);
  if (!(isfinite(b->effort_limit) && b->effort_limit >= 0.0) ||
      !(isfinite(b->velocity_limit) && b->velocity_limit >= 0.0))
    return fail(why, n, "body %d: effort or velocity limit not finite and >= 0", i);
  code = rbd_inertia_physical(&b->inertia, ev);
  if (code != RBD_INERTIA_OK)
    return fail(why, n, "body %d ('%s'): %s", i, b->link_name, rbd_inertia_problem(code));
  return 0;
}

int rbd_model_validate(const rbd_model *m, char *why, size_t n) {
  int i;
  if (!terminated(m->name, sizeof m->name)) return fail(why, n, "the robot name is not NUL-terminated");
  if (m->nbodies < 1 || m->nbodies > RBD_MAX_BODIES || m->ndof != m->nbodies - 1 || m->nv != 6 + m->ndof ||
      m->nframes < m->nbodies || m->nframes > RBD_MAX_FRAMES)
    return fail(why, n, "counts out of range (nbodies %d, ndof %d, nv %d, nframes %d)", m->nbodies, m->ndof, m->nv,
                m->nframes);
  for (i = 0; i < m->nbodies; ++i)
    if (check_body(m, i, why, n) != 0) return -1;
  for (i = 0; i < m->nframes; ++i) {
    const rbd_frame *f = &m->frames[i];
    if (!terminated(f->name, sizeof f->name) || f->body < 0 || f->body >= m->nbodies || !is_rotation(f->R) ||
        !all_finite(f->p, 3))
      return fail(why, n, "frame %d: name, body %d or placement out of range", i, f->body);
  }
  return 0;
}

int rbd_model_same_structure(const rbd_model *a, const rbd_model *b) {
  int i;
  if (a->nbodies != b->nbodies || a->nframes != b->nframes || a->ndof != b->ndof) return 0;
  for (i = 0; i < a->nbodies; ++i)
    if (a->bodies[i].parent != b->bodies[i].parent || a->bodies[i].joint_type != b->bodies[i].joint_type)
      return 0;
  for (i = 0; i < a->nframes; ++i)
    if (a->frames[i].body != b->frames[i].body) return 0;
  return 1;
}
