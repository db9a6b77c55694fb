/*
 * rbd_math.h -- static inline helpers of the rigid-body core: 3-vectors, 3x3 matrices
 * (row-major), quaternions, dense matrix-vector products and 6-D spatial vectors (Featherstone).
 * The plant and the controllers use the small 3-D, quaternion and matrix helpers too; the
 * spatial ones are internal to the core.
 *
 * Spatial conventions used inside the core (not part of the public API):
 * - Every spatial quantity is expressed in WORLD axes about a reference point O that is fixed in
 *   space and, at the current instant, coincides with the base frame origin r0 (= data->p[0]).
 *   Positions that enter spatial algebra are therefore taken relative to r0, which keeps the
 *   numbers small and makes the base's spatial velocity exactly (v0, w0) of rbd.h.
 * - Ordering is (linear, angular), the same as u and Q of rbd.h and as Pinocchio:
 *     motion  m = (v, w): v = velocity of the body point currently at O, w = angular velocity;
 *     force   f = (f, n): n = moment about O.
 * - Motion cross product  v x m = (w x m.v + v x m.w, w x m.w);
 *   force cross product   v x* f = (w x f.f, w x f.n + v x f.f).
 * - Spatial inertia of a body with mass m, centre of mass c (relative to O, world axes) and
 *   inertia Ic about its centre of mass (world axes):
 *     I = [ m E      -m [c]x             ]
 *         [ m [c]x    Ic - m [c]x [c]x   ]
 * - The joint motion subspace of a revolute joint with unit axis k through point p is
 *   S = ((p - r0) x k, k); of a prismatic joint S = (k, 0). Because S is fixed in the child body,
 *   dS/dt = v_i x S, and the velocity-product acceleration is c_i = v_i x (S qd) = v_parent x v_i.
 */
#ifndef RBD_MATH_H
#define RBD_MATH_H

#include <math.h>
#include <string.h>

#include "rbd.h"

/* SSE2 (every x86-64) for the packed-inertia kernels of ABA: the same IEEE operations in the same
 * order as the scalar code, two lanes at a time (no FMA), so both give the same bits; other
 * targets, or -DRBD_NO_SIMD, take the scalar code. */
#if defined(__SSE2__) && !defined(RBD_NO_SIMD)
#define RBD_SSE2 1
#include <emmintrin.h>
#endif

/* Radians per degree. */
#define RBD_DEG (3.14159265358979323846 / 180.0)

/* 1 if all n values are finite. x * 0 is +-0 for a finite x and NaN for an infinity or a NaN
 * (IEEE 754; the build never enables -ffinite-math-only), so the sums are zero exactly when all
 * values are finite: no branch per value, a third of the instructions of an isfinite() loop. */
static inline int rbd_all_finite(const double *x, int n) {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0; /* four sums: a quarter of the add chain */
  int i = 0;
  for (; i + 3 < n; i += 4) {
    s0 += x[i] * 0.0;
    s1 += x[i + 1] * 0.0;
    s2 += x[i + 2] * 0.0;
    s3 += x[i + 3] * 0.0;
  }
  for (; i < n; ++i) s0 += x[i] * 0.0;
  return (s0 + s1) + (s2 + s3) == 0.0;
}

/* ---- 3-vectors ---------------------------------------------------------------------------- */

static inline double v3_dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* out = a x b (out may alias neither a nor b) */
static inline void v3_cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* out += a x b */
static inline void v3_cross_add(const double a[3], const double b[3], double out[3]) {
  out[0] += a[1] * b[2] - a[2] * b[1];
  out[1] += a[2] * b[0] - a[0] * b[2];
  out[2] += a[0] * b[1] - a[1] * b[0];
}

static inline void v3_copy(const double a[3], double out[3]) {
  out[0] = a[0];
  out[1] = a[1];
  out[2] = a[2];
}

static inline void v3_sub(const double a[3], const double b[3], double out[3]) {
  out[0] = a[0] - b[0];
  out[1] = a[1] - b[1];
  out[2] = a[2] - b[2];
}

static inline void v3_add(const double a[3], const double b[3], double out[3]) {
  out[0] = a[0] + b[0];
  out[1] = a[1] + b[1];
  out[2] = a[2] + b[2];
}

static inline void v3_scale(double s, const double a[3], double out[3]) {
  out[0] = s * a[0];
  out[1] = s * a[1];
  out[2] = s * a[2];
}

static inline double v3_norm(const double a[3]) { return sqrt(v3_dot(a, a)); }

/* ---- 3x3 matrices, row-major -------------------------------------------------------------- */

static inline void m3_identity(double A[9]) {
  A[0] = 1.0; A[1] = 0.0; A[2] = 0.0;
  A[3] = 0.0; A[4] = 1.0; A[5] = 0.0;
  A[6] = 0.0; A[7] = 0.0; A[8] = 1.0;
}

/* y = A x (y must not alias x) */
static inline void m3_vec(const double A[9], const double x[3], double y[3]) {
  y[0] = A[0] * x[0] + A[1] * x[1] + A[2] * x[2];
  y[1] = A[3] * x[0] + A[4] * x[1] + A[5] * x[2];
  y[2] = A[6] * x[0] + A[7] * x[1] + A[8] * x[2];
}

/* y = A^T x (y must not alias x) */
static inline void m3_tvec(const double A[9], const double x[3], double y[3]) {
  y[0] = A[0] * x[0] + A[3] * x[1] + A[6] * x[2];
  y[1] = A[1] * x[0] + A[4] * x[1] + A[7] * x[2];
  y[2] = A[2] * x[0] + A[5] * x[1] + A[8] * x[2];
}

/* C = A B (C must not alias A or B) */
static inline void m3_mul(const double A[9], const double B[9], double C[9]) {
  int r;
  for (r = 0; r < 3; ++r) {
    const double a0 = A[3 * r], a1 = A[3 * r + 1], a2 = A[3 * r + 2];
    C[3 * r + 0] = a0 * B[0] + a1 * B[3] + a2 * B[6];
    C[3 * r + 1] = a0 * B[1] + a1 * B[4] + a2 * B[7];
    C[3 * r + 2] = a0 * B[2] + a1 * B[5] + a2 * B[8];
  }
}

/* C = A^T B (C must not alias A or B) */
static inline void m3_tmul(const double A[9], const double B[9], double C[9]) {
  int i, j;
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) C[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
}

/* C = A B^T (C must not alias A or B) */
static inline void m3_mul_bt(const double A[9], const double B[9], double C[9]) {
  int r, c;
  for (r = 0; r < 3; ++r)
    for (c = 0; c < 3; ++c)
      C[3 * r + c] = A[3 * r] * B[3 * c] + A[3 * r + 1] * B[3 * c + 1] + A[3 * r + 2] * B[3 * c + 2];
}

/* out = R S R^T for a symmetric S; the result is exactly symmetric. */
static inline void m3_congruence_sym(const double R[9], const double S[9], double out[9]) {
  double T[9];
  int r, c;
  m3_mul(R, S, T);
  for (r = 0; r < 3; ++r)
    for (c = r; c < 3; ++c) {
      const double v = T[3 * r] * R[3 * c] + T[3 * r + 1] * R[3 * c + 1] + T[3 * r + 2] * R[3 * c + 2];
      out[3 * r + c] = v;
      out[3 * c + r] = v;
    }
}

/* Rotation by angle (given as cos c, sin s) about the unit axis k (Rodrigues). */
static inline void m3_axis_angle(const double k[3], double c, double s, double R[9]) {
  const double t = 1.0 - c;
  const double x = k[0], y = k[1], z = k[2];
  R[0] = c + t * x * x;     R[1] = t * x * y - s * z; R[2] = t * x * z + s * y;
  R[3] = t * x * y + s * z; R[4] = c + t * y * y;     R[5] = t * y * z - s * x;
  R[6] = t * x * z - s * y; R[7] = t * y * z + s * x; R[8] = c + t * z * z;
}

/* Inertia about a point displaced by d from the centre of mass (parallel axis):
 * out = Ic + m (|d|^2 E - d d^T). out may alias Ic. */
static inline void m3_parallel_axis(const double Ic[9], double m, const double d[3], double out[9]) {
  const double xx = d[0] * d[0], yy = d[1] * d[1], zz = d[2] * d[2];
  const double xy = d[0] * d[1], xz = d[0] * d[2], yz = d[1] * d[2];
  out[0] = Ic[0] + m * (yy + zz);
  out[4] = Ic[4] + m * (xx + zz);
  out[8] = Ic[8] + m * (xx + yy);
  out[1] = Ic[1] - m * xy;
  out[2] = Ic[2] - m * xz;
  out[5] = Ic[5] - m * yz;
  out[3] = Ic[3] - m * xy;
  out[6] = Ic[6] - m * xz;
  out[7] = Ic[7] - m * yz;
}

/* First half of Shepperd's method for the quaternion (w, x, y, z) of a rotation matrix R:
 * returns the index k of the component of largest magnitude (chosen from trace, R00, R11, R22,
 * which avoids cancellation) and v = 4 q_k q, so v[k] = 4 q_k^2 > 0 and
 * q = +-v / (2 sqrt(v[k])). The caller scales and normalises (rbd_R_to_quat). */
static inline int m3_shepperd(const double R[9], double v[4]) {
  const double t = R[0] + R[4] + R[8];
  if (t >= R[0] && t >= R[4] && t >= R[8]) {
    v[0] = 1.0 + t;
    v[1] = R[7] - R[5];
    v[2] = R[2] - R[6];
    v[3] = R[3] - R[1];
    return 0;
  }
  if (R[0] >= R[4] && R[0] >= R[8]) {
    v[0] = R[7] - R[5];
    v[1] = 1.0 + R[0] - R[4] - R[8];
    v[2] = R[1] + R[3];
    v[3] = R[2] + R[6];
    return 1;
  }
  if (R[4] >= R[8]) {
    v[0] = R[2] - R[6];
    v[1] = R[1] + R[3];
    v[2] = 1.0 - R[0] + R[4] - R[8];
    v[3] = R[5] + R[7];
    return 2;
  }
  v[0] = R[3] - R[1];
  v[1] = R[2] + R[6];
  v[2] = R[5] + R[7];
  v[3] = 1.0 - R[0] - R[4] + R[8];
  return 3;
}

/* ---- quaternions (w, x, y, z) ------------------------------------------------------------- */

/* A quaternion whose norm is not above this is not usable as an orientation. */
#define RBD_QUAT_MIN_NORM 1e-6

/* out = q / |q| when |q| > 0 (out may alias q; out is left untouched for a zero or NaN norm).
 * Returns 0, or -1 if q is not usable: |q| <= RBD_QUAT_MIN_NORM or NaN. */
static inline int q4_normalize(const double q[4], double out[4]) {
  const double s = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  int k;
  if (s > 0)
    for (k = 0; k < 4; ++k) out[k] = q[k] / s;
  return s > RBD_QUAT_MIN_NORM ? 0 : -1;
}

/* ---- dense row-major matrices ------------------------------------------------------------- */

/* y = A x for a rows x cols row-major A (y must not alias x). */
static inline void mat_vec(const double *A, int rows, int cols, const double *x, double *y) {
  int i, j;
  for (i = 0; i < rows; ++i) {
    double s = 0.0;
    for (j = 0; j < cols; ++j) s += A[(size_t)i * (size_t)cols + j] * x[j];
    y[i] = s;
  }
}

/* ---- spatial vectors (linear, angular) ---------------------------------------------------- */

static inline double sp_dot(const double a[6], const double b[6]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5];
}

/* out = v x m (motion cross product); out must alias neither input. */
static inline void sp_crm(const double v[6], const double m[6], double out[6]) {
  v3_cross(v + 3, m, out);
  v3_cross_add(v, m + 3, out);
  v3_cross(v + 3, m + 3, out + 3);
}

/* out = v x* f (force cross product); out must alias neither input. */
static inline void sp_crf(const double v[6], const double f[6], double out[6]) {
  v3_cross(v + 3, f, out);
  v3_cross(v + 3, f + 3, out + 3);
  v3_cross_add(v, f, out + 3);
}

/* out = I x for the body inertia (m, c, Ic) at O (see the header comment). out != x. */
static inline void sp_inertia_apply(double m, const double c[3], const double Ic[9], const double x[6],
                                    double out[6]) {
  /* h = m (v + w x c); n = Ic w + c x h */
  double t[3];
  v3_cross(x + 3, c, t);
  out[0] = m * (x[0] + t[0]);
  out[1] = m * (x[1] + t[1]);
  out[2] = m * (x[2] + t[2]);
  m3_vec(Ic, x + 3, out + 3);
  v3_cross_add(c, out, out + 3);
}

/* Dense 6x6 (row-major) spatial inertia of the body (m, c, Ic) at O. */
static inline void sp_inertia_matrix(double m, const double c[3], const double Ic[9], double I[36]) {
  const double mx = m * c[0], my = m * c[1], mz = m * c[2];
  double J[9];
  m3_parallel_axis(Ic, m, c, J); /* Ic - m [c]x[c]x */
  /* lin-lin */
  I[0] = m;    I[1] = 0.0;  I[2] = 0.0;
  I[6] = 0.0;  I[7] = m;    I[8] = 0.0;
  I[12] = 0.0; I[13] = 0.0; I[14] = m;
  /* lin-ang = -m [c]x */
  I[3] = 0.0;  I[4] = mz;   I[5] = -my;
  I[9] = -mz;  I[10] = 0.0; I[11] = mx;
  I[15] = my;  I[16] = -mx; I[17] = 0.0;
  /* ang-lin = m [c]x */
  I[18] = 0.0; I[19] = -mz; I[20] = my;
  I[24] = mz;  I[25] = 0.0; I[26] = -mx;
  I[30] = -my; I[31] = mx;  I[32] = 0.0;
  /* ang-ang */
  I[21] = J[0]; I[22] = J[1]; I[23] = J[2];
  I[27] = J[3]; I[28] = J[4]; I[29] = J[5];
  I[33] = J[6]; I[34] = J[7]; I[35] = J[8];
}

/* y = A x for a dense 6x6 row-major A; y != x. */
static inline void m6_vec(const double A[36], const double x[6], double y[6]) {
  int r;
  for (r = 0; r < 6; ++r) {
    const double *a = A + 6 * r;
    y[r] = a[0] * x[0] + a[1] * x[1] + a[2] * x[2] + a[3] * x[3] + a[4] * x[4] + a[5] * x[5];
  }
}

/* y += (a + b) + c s over 6 entries (ABA's parent bias update); y aliases none of a, b, c. */
static inline void sp_add_bias(double *restrict y, const double *a, const double *b, const double *c,
                               double s) {
#ifdef RBD_SSE2
  const __m128d sv = _mm_set1_pd(s);
  int k;
  for (k = 0; k < 6; k += 2) {
    const __m128d t = _mm_add_pd(_mm_loadu_pd(a + k), _mm_loadu_pd(b + k));
    _mm_storeu_pd(y + k, _mm_add_pd(_mm_loadu_pd(y + k),
                                    _mm_add_pd(t, _mm_mul_pd(_mm_loadu_pd(c + k), sv))));
  }
#else
  int k;
  for (k = 0; k < 6; ++k) y[k] += a[k] + b[k] + c[k] * s;
#endif
}

/* out = a + b over 6 entries; out aliases neither. */
static inline void sp_add(const double *a, const double *b, double *restrict out) {
#ifdef RBD_SSE2
  _mm_storeu_pd(out, _mm_add_pd(_mm_loadu_pd(a), _mm_loadu_pd(b)));
  _mm_storeu_pd(out + 2, _mm_add_pd(_mm_loadu_pd(a + 2), _mm_loadu_pd(b + 2)));
  _mm_storeu_pd(out + 4, _mm_add_pd(_mm_loadu_pd(a + 4), _mm_loadu_pd(b + 4)));
#else
  int k;
  for (k = 0; k < 6; ++k) out[k] = a[k] + b[k];
#endif
}

/* out = x s over 6 entries; out does not alias x. */
static inline void sp_scale(const double *x, double s, double *restrict out) {
#ifdef RBD_SSE2
  const __m128d sv = _mm_set1_pd(s);
  _mm_storeu_pd(out, _mm_mul_pd(_mm_loadu_pd(x), sv));
  _mm_storeu_pd(out + 2, _mm_mul_pd(_mm_loadu_pd(x + 2), sv));
  _mm_storeu_pd(out + 4, _mm_mul_pd(_mm_loadu_pd(x + 4), sv));
#else
  int k;
  for (k = 0; k < 6; ++k) out[k] = x[k] * s;
#endif
}

/* y += x s over 6 entries; y does not alias x. */
static inline void sp_axpy(double *restrict y, const double *x, double s) {
#ifdef RBD_SSE2
  const __m128d sv = _mm_set1_pd(s);
  _mm_storeu_pd(y, _mm_add_pd(_mm_loadu_pd(y), _mm_mul_pd(_mm_loadu_pd(x), sv)));
  _mm_storeu_pd(y + 2, _mm_add_pd(_mm_loadu_pd(y + 2), _mm_mul_pd(_mm_loadu_pd(x + 2), sv)));
  _mm_storeu_pd(y + 4, _mm_add_pd(_mm_loadu_pd(y + 4), _mm_mul_pd(_mm_loadu_pd(x + 4), sv)));
#else
  int k;
  for (k = 0; k < 6; ++k) y[k] += x[k] * s;
#endif
}

/* ---- packed symmetric 6x6 (upper triangle, row by row: 21 doubles) ------------------------ */
/* (0,0..5) -> 0..5, (1,1..5) -> 6..10, (2,2..5) -> 11..14, (3,3..5) -> 15..17, (4,4..5) -> 18..19,
 * (5,5) -> 20 */

/* Row r of y1 = P x1 and y2 = P x2, where k0..k5 are the packed indices of (r, 0..5). */
static inline void sym6_row2(const double *restrict P, int k0, int k1, int k2, int k3, int k4,
                             int k5, const double *restrict x1, const double *restrict x2,
                             double *restrict y1, double *restrict y2) {
  *y1 = P[k0] * x1[0] + P[k1] * x1[1] + P[k2] * x1[2] + P[k3] * x1[3] + P[k4] * x1[4] + P[k5] * x1[5];
  *y2 = P[k0] * x2[0] + P[k1] * x2[1] + P[k2] * x2[2] + P[k3] * x2[3] + P[k4] * x2[4] + P[k5] * x2[5];
}

/* y1 = P x1 and y2 = P x2 (one pass over P); outputs must not alias inputs. Unrolled, with the
 * indices as constants: the triangular loops are not unrolled by compilers and cost 3x the
 * arithmetic in loop control. With SSE2, lane 0 computes y1 and lane 1 y2, each row's sum in
 * the scalar code's order. */
#ifdef RBD_SSE2
#define RBD_SYM6_ROW2(k0, k1, k2, k3, k4, k5, r)                                               \
  do {                                                                                      \
    __m128d acc_ = _mm_mul_pd(_mm_set1_pd(P[k0]), v0);                                      \
    acc_ = _mm_add_pd(acc_, _mm_mul_pd(_mm_set1_pd(P[k1]), v1));                            \
    acc_ = _mm_add_pd(acc_, _mm_mul_pd(_mm_set1_pd(P[k2]), v2));                            \
    acc_ = _mm_add_pd(acc_, _mm_mul_pd(_mm_set1_pd(P[k3]), v3));                            \
    acc_ = _mm_add_pd(acc_, _mm_mul_pd(_mm_set1_pd(P[k4]), v4));                            \
    acc_ = _mm_add_pd(acc_, _mm_mul_pd(_mm_set1_pd(P[k5]), v5));                            \
    _mm_storel_pd(y1 + (r), acc_);                                                          \
    _mm_storeh_pd(y2 + (r), acc_);                                                          \
  } while (0)
#endif

static inline void sym6_mulv2(const double *restrict P, const double *restrict x1,
                              const double *restrict x2, double *restrict y1, double *restrict y2) {
#ifdef RBD_SSE2
  const __m128d v0 = _mm_set_pd(x2[0], x1[0]), v1 = _mm_set_pd(x2[1], x1[1]);
  const __m128d v2 = _mm_set_pd(x2[2], x1[2]), v3 = _mm_set_pd(x2[3], x1[3]);
  const __m128d v4 = _mm_set_pd(x2[4], x1[4]), v5 = _mm_set_pd(x2[5], x1[5]);
  RBD_SYM6_ROW2(0, 1, 2, 3, 4, 5, 0);
  RBD_SYM6_ROW2(1, 6, 7, 8, 9, 10, 1);
  RBD_SYM6_ROW2(2, 7, 11, 12, 13, 14, 2);
  RBD_SYM6_ROW2(3, 8, 12, 15, 16, 17, 3);
  RBD_SYM6_ROW2(4, 9, 13, 16, 18, 19, 4);
  RBD_SYM6_ROW2(5, 10, 14, 17, 19, 20, 5);
#else
  sym6_row2(P, 0, 1, 2, 3, 4, 5, x1, x2, y1 + 0, y2 + 0);
  sym6_row2(P, 1, 6, 7, 8, 9, 10, x1, x2, y1 + 1, y2 + 1);
  sym6_row2(P, 2, 7, 11, 12, 13, 14, x1, x2, y1 + 2, y2 + 2);
  sym6_row2(P, 3, 8, 12, 15, 16, 17, x1, x2, y1 + 3, y2 + 3);
  sym6_row2(P, 4, 9, 13, 16, 18, 19, x1, x2, y1 + 4, y2 + 4);
  sym6_row2(P, 5, 10, 14, 17, 19, 20, x1, x2, y1 + 5, y2 + 5);
#endif
}

/* Pp += P - s u u^T (packed), the articulated-inertia update of ABA. With SSE2, two entries of
 * a row at a time (the same operations per entry). */
#ifdef RBD_SSE2
#define RBD_RANK1_PAIR(k, w, uv)                                                                \
  _mm_storeu_pd(Pp + (k), _mm_add_pd(_mm_loadu_pd(Pp + (k)),                               \
                                     _mm_sub_pd(_mm_loadu_pd(P + (k)), _mm_mul_pd(w, uv))))
#endif

static inline void sym6_add_rank1(double *restrict Pp, const double *restrict P, const double *restrict u,
                                  double s) {
  const double w0 = s * u[0], w1 = s * u[1], w2 = s * u[2], w3 = s * u[3], w4 = s * u[4], w5 = s * u[5];
#ifdef RBD_SSE2
  const __m128d u01 = _mm_loadu_pd(u), u12 = _mm_loadu_pd(u + 1), u23 = _mm_loadu_pd(u + 2);
  const __m128d u34 = _mm_loadu_pd(u + 3), u45 = _mm_loadu_pd(u + 4);
  __m128d w = _mm_set1_pd(w0);
  RBD_RANK1_PAIR(0, w, u01);
  RBD_RANK1_PAIR(2, w, u23);
  RBD_RANK1_PAIR(4, w, u45);
  w = _mm_set1_pd(w1);
  RBD_RANK1_PAIR(6, w, u12);
  RBD_RANK1_PAIR(8, w, u34);
  Pp[10] += P[10] - w1 * u[5];
  w = _mm_set1_pd(w2);
  RBD_RANK1_PAIR(11, w, u23);
  RBD_RANK1_PAIR(13, w, u45);
  w = _mm_set1_pd(w3);
  RBD_RANK1_PAIR(15, w, u34);
  Pp[17] += P[17] - w3 * u[5];
  RBD_RANK1_PAIR(18, _mm_set1_pd(w4), u45);
  Pp[20] += P[20] - w5 * u[5];
#else
  Pp[0] += P[0] - w0 * u[0];
  Pp[1] += P[1] - w0 * u[1];
  Pp[2] += P[2] - w0 * u[2];
  Pp[3] += P[3] - w0 * u[3];
  Pp[4] += P[4] - w0 * u[4];
  Pp[5] += P[5] - w0 * u[5];
  Pp[6] += P[6] - w1 * u[1];
  Pp[7] += P[7] - w1 * u[2];
  Pp[8] += P[8] - w1 * u[3];
  Pp[9] += P[9] - w1 * u[4];
  Pp[10] += P[10] - w1 * u[5];
  Pp[11] += P[11] - w2 * u[2];
  Pp[12] += P[12] - w2 * u[3];
  Pp[13] += P[13] - w2 * u[4];
  Pp[14] += P[14] - w2 * u[5];
  Pp[15] += P[15] - w3 * u[3];
  Pp[16] += P[16] - w3 * u[4];
  Pp[17] += P[17] - w3 * u[5];
  Pp[18] += P[18] - w4 * u[4];
  Pp[19] += P[19] - w4 * u[5];
  Pp[20] += P[20] - w5 * u[5];
#endif
}

/* Packed spatial inertia of the body (m, c, Ic) at O (see the header comment). */
static inline void sym6_inertia(double m, const double c[3], const double Ic[9], double P[21]) {
  const double mx = m * c[0], my = m * c[1], mz = m * c[2];
  double J[9];
  m3_parallel_axis(Ic, m, c, J);
  P[0] = m;   P[1] = 0.0; P[2] = 0.0;  P[3] = 0.0;  P[4] = mz;   P[5] = -my;
  P[6] = m;   P[7] = 0.0; P[8] = -mz;  P[9] = 0.0;  P[10] = mx;
  P[11] = m;  P[12] = my; P[13] = -mx; P[14] = 0.0;
  P[15] = J[0]; P[16] = J[1]; P[17] = J[2];
  P[18] = J[4]; P[19] = J[5];
  P[20] = J[8];
}

/* Dense column-major (= row-major, symmetric) copy of a packed matrix. */
static inline void sym6_unpack(const double P[21], double A[36]) {
  int r, c, k = 0;
  for (r = 0; r < 6; ++r)
    for (c = r; c < 6; ++c, ++k) A[6 * r + c] = A[6 * c + r] = P[k];
}

/* Motion subspace (6) of body i's joint, in world axes about r0; needs rbd_fk. */
static inline void rbd_joint_S(const rbd_model *model, const rbd_data *data, int i, double S[6]) {
  const double *k = data->axis[i];
  if (model->bodies[i].joint_type == RBD_JOINT_PRISMATIC) {
    S[0] = k[0];
    S[1] = k[1];
    S[2] = k[2];
    S[3] = 0.0;
    S[4] = 0.0;
    S[5] = 0.0;
  } else {
    double r[3];
    v3_sub(data->p[i], data->p[0], r);
    v3_cross(r, k, S);
    S[3] = k[0];
    S[4] = k[1];
    S[5] = k[2];
  }
}

/* Centre of mass of body i relative to r0 (world axes). */
static inline void rbd_com_rel(const rbd_data *data, int i, double c[3]) {
  v3_sub(data->com[i], data->p[0], c);
}

#endif /* RBD_MATH_H */
