/*
 * sigma.c -- sigma_min(J) from the factorisation the solvers compute anyway, with a certificate;
 * the full SVD (singular.c) only where the certificate does not decide.
 *
 * A = J J^T (m x m, m <= n). Eq. (25) factors P J = L U, eqs. (26)-(31) J^T = Q [R1; 0], so that
 * J J^T = R1^T R1; either way A^-1 u costs two triangular solves, u -> z -> x with
 * |z|^2 = u^T A^-1 u (z = J^-1 u, or R1^-T u). Starting from the previous call's subspace U
 * (m x p, orthonormal: the p smallest left singular vectors of the previous J), subspace inverse
 * iteration U <- orth(A^-1 U) converges to those of this J at the rate (sigma_1 / sigma_p+1)^2
 * per step, whatever the spacing of sigma_1..sigma_p (three reaction wheels give the paper's
 * eq. (25) J* three small singular values within 20 % of each other; hence p = 3).
 *
 * The certificate. G = U^T A U (p x p), theta_1 = lambda_min(G), R = A U - U G. Then
 *     sigma_min^2 <= theta_1                                   (Rayleigh-Ritz)
 *     sigma_min^2 >= theta_1 - |R|^2 / (f - theta_1)           (f > theta_1)
 * with f a lower bound of A on the orthogonal complement of U: written in the basis [U, U_perp],
 * A = [[G, E^T], [E, F]] with |E| = |R|, and x^T A x >= theta_1 a^2 - 2 |R| a c + f c^2 for
 * a = |U^T x|, c = |U_perp^T x|, whose minimum over a^2 + c^2 = 1 is the smaller eigenvalue of
 * [[theta_1, -|R|], [-|R|, f]], >= theta_1 - |R|^2 / (f - theta_1). For A positive definite,
 * (U_perp^T A U_perp)^-1 <= U_perp^T A^-1 U_perp (Loewner order), whose largest eigenvalue is at
 * most its trace tr(A^-1) - tr(U^T A^-1 U), so
 *     f = 1 / (|J^-1|_F^2 - |Z|_F^2)        (Z = J^-1 U; QR: |R1^-1|_F^2, Z = R1^-T U).
 * The estimate sqrt(theta_1) is accepted when the bracket is narrower than CL_SIGMA_RTOL
 * (relative, on sigma_min^2: sigma_min(J) is then within 1e-10 sigma_min of the estimate) and its
 * lower end, less a bound on the round-off of theta_1, is above eps (1 + CL_SIGMA_EPS_MARGIN):
 * then the DLS test sigma_min < eps is false, as the SVD would decide. Otherwise the caller
 * computes the SVD (and cl_sigma_from_svd takes the new subspace from it).
 *
 * The QR variant bounds the singular values of the computed R1, which differ from J's by the
 * QR's backward error (~ m eps_mach |J|); the margin on eps covers it.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cl_internal.h"
#include "control_law.h"

#define CL_SIGMA_RTOL 2e-10     /* relative width of an accepted bracket on sigma_min^2 */
#define CL_SIGMA_EPS_MARGIN 1e-9 /* an accepted lower bound is >= eps (1 + margin) */
#define CL_SIGMA_MAX_ITER 3      /* inverse-iteration steps before the SVD decides */

void cl_sigma_track_init(cl_sigma_track *s, int exact)
{
  memset(s, 0, sizeof *s);
  s->exact = exact ? 1 : 0;
}

void cl_sigma_track_copy(cl_sigma_track *dst, const cl_sigma_track *src)
{
  const size_t basis = (size_t)(src->m * src->p) * sizeof(double);
  dst->exact = src->exact;
  dst->m = src->m;
  dst->n = src->n;
  dst->p = src->p;
  memcpy(dst->basis, src->basis, basis);
  dst->ref_valid = src->ref_valid;
  dst->ref_f = src->ref_f;
  dst->ref_theta_max = src->ref_theta_max;
  if (src->ref_valid) {
    memcpy(dst->ref_basis, src->ref_basis, basis);
    memcpy(dst->ref_J, src->ref_J, (size_t)(src->m * src->n) * sizeof(double));
  }
  dst->iterations = src->iterations;
  dst->svd = src->svd;
  dst->lower = src->lower;
}

/* Whether the m x p column-major basis is finite and orthonormal to within 1e-8. */
static int orthonormal(const double *u, int m, int p)
{
  int i, j, k;
  for (i = 0; i < m * p; ++i) {
    if (!isfinite(u[i])) {
      return 0;
    }
  }
  for (j = 0; j < p; ++j) {
    for (k = 0; k <= j; ++k) {
      const double g = cl_dot(u + (size_t)j * m, u + (size_t)k * m, m);
      if (!(fabs(g - (j == k ? 1.0 : 0.0)) <= 1e-8)) {
        return 0;
      }
    }
  }
  return 1;
}

static int flag01(int v) { return v == 0 || v == 1; }

int cl_sigma_track_check(const cl_sigma_track *s, char *why, size_t size)
{
  int i;
  if (!flag01(s->exact) || !flag01(s->ref_valid) || !flag01(s->svd) || s->iterations < 0 ||
      s->iterations > CL_SIGMA_MAX_ITER) {
    return snprintf(why, size, "flags exact %d, ref_valid %d, svd %d or iterations %d out of range",
                    s->exact, s->ref_valid, s->svd, s->iterations), -1;
  }
  if (s->m < 0 || s->m > CL_MAX_M || s->n < 0 || s->n > CL_MAX_N || s->p < 0 ||
      s->p > CL_SIGMA_BLOCK || (s->p > 0 && (s->p >= s->m || s->m > s->n))) {
    return snprintf(why, size, "sizes m %d, n %d, p %d out of range", s->m, s->n, s->p), -1;
  }
  if (!isfinite(s->lower) || s->lower < 0.0 || !orthonormal(s->basis, s->m, s->p)) {
    return snprintf(why, size, "the bound or the basis is not finite / orthonormal"), -1;
  }
  if (!s->ref_valid) {
    return 0;
  }
  if (s->p < 1 || !(s->ref_f >= 0.0) || !(s->ref_theta_max >= 0.0) || !isfinite(s->ref_f) ||
      !isfinite(s->ref_theta_max) || !orthonormal(s->ref_basis, s->m, s->p)) {
    return snprintf(why, size, "the reference bound or basis is not valid"), -1;
  }
  for (i = 0; i < s->m * s->n; ++i) {
    if (!isfinite(s->ref_J[i])) {
      return snprintf(why, size, "the reference J is not finite"), -1;
    }
  }
  return 0;
}

/* ---- A^-1 from the factors ------------------------------------------------------------------ */
/* The factors are column-major (a[j] = column j): L's column k below the diagonal, U's column
 * k and R1's column k above it are contiguous, so each triangular solve below is either an
 * axpy over a column or a dot with one. They multiply by the reciprocals of the diagonal
 * (ws->sg_dinv, set by cl_sigma_estimate): a division on each solve's dependency chain costs
 * three times a multiplication. */

/* y[0..k) -= a * x[0..k) */
static inline void axpy(double *restrict y, const double *restrict x, double a, int k)
{
  int i;
  for (i = 0; i < k; ++i) {
    y[i] -= a * x[i];
  }
}

/* x <- U^-1 x for the upper-triangular column-major U (back substitution by columns), from row
 * `top` (x is zero below it) up. */
static void upper_solve(sunrealtype *const *a, const double *dinv, double *x, int top)
{
  int k;
  for (k = top; k >= 0; --k) {
    x[k] *= dinv[k];
    axpy(x, a[k], x[k], k);
  }
}

/* x <- P x (the row interchanges of the LU, in order), or P^T x (reverse = 1). */
static void permute(const sunindextype *piv, int m, int reverse, double *x)
{
  int i;
  for (i = 0; i < m; ++i) {
    const int k = reverse ? m - 1 - i : i;
    const sunindextype pk = piv[k];
    if (pk != k) {
      double t = x[k];
      x[k] = x[pk];
      x[pk] = t;
    }
  }
}

/* x <- J^-1 x (LU: P, L^-1, U^-1), or R1^-T x (QR: forward by dots with R1's columns). */
static void half_solve(const cl_factors *f, const cl_workspace *ws, double *x)
{
  const int m = f->m;
  int i, k;
  if (!f->lu) {
    for (i = 0; i < m; ++i) {
      x[i] = (x[i] - cl_dot(ws->acols[i], x, i)) * ws->sg_dinv[i];
    }
    return;
  }
  permute(ws->piv, m, 0, x);
  for (k = 0; k < m - 1; ++k) {
    axpy(x + k + 1, ws->acols[k] + k + 1, x[k], m - k - 1);
  }
  upper_solve(ws->acols, ws->sg_dinv, x, m - 1);
}

/* x <- J^-T x (LU: U^T w = x, L^T y = w, x = P^T y), or R1^-1 x (QR). */
static void second_solve(const cl_factors *f, const cl_workspace *ws, double *x)
{
  const int m = f->m;
  int i, k;
  if (!f->lu) {
    upper_solve(ws->acols, ws->sg_dinv, x, m - 1);
    return;
  }
  for (i = 0; i < m; ++i) { /* (U^T)[i][k] = U[k][i] = a[i][k], k < i: U's column i */
    x[i] = (x[i] - cl_dot(ws->acols[i], x, i)) * ws->sg_dinv[i];
  }
  for (k = m - 2; k >= 0; --k) { /* (L^T)[k][i] = L[i][k] = a[k][i], i > k: L's column k */
    x[k] -= cl_dot(ws->acols[k] + k + 1, x + k + 1, m - k - 1);
  }
  permute(ws->piv, m, 1, x);
}

/* tr(A^-1): |J^-1|_F^2 = |U^-1 L^-1|_F^2 (LU; the permutation leaves the norm), or |R1^-1|_F^2
 * (QR), column by column from the triangular factors. Uses ws->sg_x. */
static double inverse_trace(const cl_factors *f, cl_workspace *ws)
{
  const int m = f->m;
  double *x = ws->sg_x, t = 0.0;
  int j, k;
  for (j = 0; j < m; ++j) {
    cl_zero(x, m);
    x[j] = 1.0;
    if (f->lu) { /* x = L^-1 e_j (zero above j), then U^-1 x */
      for (k = j; k < m - 1; ++k) {
        axpy(x + k + 1, ws->acols[k] + k + 1, x[k], m - k - 1);
      }
      upper_solve(ws->acols, ws->sg_dinv, x, m - 1);
    } else { /* R1^-1 e_j (zero below j) */
      upper_solve(ws->acols, ws->sg_dinv, x, j);
    }
    t += cl_dot(x, x, m);
  }
  return t;
}

/* W = J^T U (LU: n x p) or R1 U (QR: m x p), column-major; returns W's row count. */
static int ritz_factor(const cl_factors *f, const cl_workspace *ws, const double *U, int p,
                       double *W)
{
  const int m = f->m, len = f->lu ? f->n : f->m;
  int i, j;
  for (j = 0; j < p; ++j) {
    double *w = W + (size_t)j * len;
    const double *u = U + (size_t)j * m;
    cl_zero(w, len);
    for (i = 0; i < m; ++i) { /* J's row i, or R1's column i (rows 0..i) */
      if (f->lu) {
        axpy(w, f->J + (size_t)i * len, -u[i], len);
      } else {
        axpy(w, ws->acols[i], -u[i], i + 1);
      }
    }
  }
  return len;
}

/* AU = J W (LU) or R1^T W (QR), m x p column-major. */
static void apply_a(const cl_factors *f, const cl_workspace *ws, const double *W, int p,
                    double *AU)
{
  const int m = f->m, len = f->lu ? f->n : f->m;
  int i, j;
  for (j = 0; j < p; ++j) {
    const double *w = W + (size_t)j * len;
    for (i = 0; i < m; ++i) {
      AU[(size_t)j * m + i] = f->lu ? cl_dot(f->J + (size_t)i * len, w, len)
                                    : cl_dot(ws->acols[i], w, i + 1);
    }
  }
}

/* ---- small dense helpers -------------------------------------------------------------------- */

/* Orthonormalise the p columns of Y (m x p, column-major) in place by modified Gram-Schmidt,
 * twice; 0 if a column is (numerically) in the span of the ones before it. */
static int orthonormalise(double *Y, int m, int p)
{
  int i, j, pass, k;
  for (j = 0; j < p; ++j) {
    double *y = Y + (size_t)j * m;
    const double before = sqrt(cl_dot(y, y, m));
    double nrm;
    if (!(before > 0.0) || !isfinite(before)) {
      return 0;
    }
    for (pass = 0; pass < 2; ++pass) {
      for (i = 0; i < j; ++i) {
        const double *q = Y + (size_t)i * m;
        axpy(y, q, cl_dot(q, y, m), m);
      }
    }
    nrm = sqrt(cl_dot(y, y, m));
    if (!(nrm > 1e-8 * before)) {
      return 0;
    }
    nrm = 1.0 / nrm;
    for (k = 0; k < m; ++k) {
      y[k] *= nrm;
    }
  }
  return 1;
}

/* Eigen-decomposition of the symmetric p x p matrix G (row-major, destroyed) by cyclic Jacobi:
 * the eigenvalues into theta (ascending), the eigenvectors into the columns of S (p x p,
 * row-major) in the same order. */
static void sym_eig(double *G, int p, double *theta, double *S)
{
  double V[CL_SIGMA_BLOCK * CL_SIGMA_BLOCK];
  int order[CL_SIGMA_BLOCK];
  int sweep, i, j, k;
  for (i = 0; i < p * p; ++i) {
    V[i] = i / p == i % p ? 1.0 : 0.0;
  }
  for (sweep = 0; sweep < 30; ++sweep) {
    double off = 0.0, diag = 0.0;
    for (i = 0; i < p; ++i) {
      diag += G[i * p + i] * G[i * p + i];
      for (j = i + 1; j < p; ++j) {
        off += G[i * p + j] * G[i * p + j];
      }
    }
    if (off <= DBL_EPSILON * DBL_EPSILON * diag) {
      break;
    }
    for (i = 0; i < p; ++i) {
      for (j = i + 1; j < p; ++j) {
        const double gij = G[i * p + j];
        double zeta, t, c, sn;
        if (gij == 0.0) {
          continue;
        }
        zeta = (G[j * p + j] - G[i * p + i]) / (2.0 * gij);
        t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
        c = 1.0 / sqrt(1.0 + t * t);
        sn = c * t;
        for (k = 0; k < p; ++k) { /* G <- G Rot, V <- V Rot, then G <- Rot^T G */
          const double gki = G[k * p + i], gkj = G[k * p + j];
          const double vki = V[k * p + i], vkj = V[k * p + j];
          G[k * p + i] = c * gki - sn * gkj;
          G[k * p + j] = sn * gki + c * gkj;
          V[k * p + i] = c * vki - sn * vkj;
          V[k * p + j] = sn * vki + c * vkj;
        }
        for (k = 0; k < p; ++k) {
          const double gik = G[i * p + k], gjk = G[j * p + k];
          G[i * p + k] = c * gik - sn * gjk;
          G[j * p + k] = sn * gik + c * gjk;
        }
      }
    }
  }
  for (i = 0; i < p; ++i) { /* ascending (insertion sort of the indices) */
    int pos = i;
    while (pos > 0 && G[order[pos - 1] * p + order[pos - 1]] > G[i * p + i]) {
      order[pos] = order[pos - 1];
      --pos;
    }
    order[pos] = i;
  }
  for (j = 0; j < p; ++j) {
    theta[j] = G[order[j] * p + order[j]];
    for (k = 0; k < p; ++k) {
      S[k * p + j] = V[k * p + order[j]];
    }
  }
}

/* ---- the certificate ------------------------------------------------------------------------ */

/* Rayleigh-Ritz on the orthonormal U (ws->sg_u): G = U^T A U = W^T W, its eigenvalues theta
 * (ascending; theta[0] estimates sigma_min^2 from above) and eigenvectors S, the block residual
 * R = A U - U G (ws->sg_r, m x p) and |R|_F^2, and a bound on the round-off of theta[0]:
 * |dW|_F <= sqrt(p) len eps |J|_F (|U|_F = sqrt(p)), and lambda_min(G) moves by at most
 * |dG|_2 <= 2 |W|_F |dW|_F + p len eps |W|_F^2. */
typedef struct {
  double theta[CL_SIGMA_BLOCK];
  double S[CL_SIGMA_BLOCK * CL_SIGMA_BLOCK];
  double e2;    /* |R|_F^2 */
  double round; /* round-off bound of theta[0] */
} ritz;

static void rayleigh_ritz(const cl_factors *f, cl_workspace *ws, int p, double jnorm, ritz *rz)
{
  const int m = f->m;
  double G[CL_SIGMA_BLOCK * CL_SIGMA_BLOCK], Gc[CL_SIGMA_BLOCK * CL_SIGMA_BLOCK];
  double wnorm2 = 0.0;
  int i, j, k;
  const int len = ritz_factor(f, ws, ws->sg_u, p, ws->sg_w);
  for (i = 0; i < p; ++i) {
    for (j = i; j < p; ++j) {
      G[i * p + j] = G[j * p + i] = cl_dot(ws->sg_w + (size_t)i * len, ws->sg_w + (size_t)j * len,
                                         len);
    }
    wnorm2 += G[i * p + i];
  }
  apply_a(f, ws, ws->sg_w, p, ws->sg_r);
  rz->e2 = 0.0;
  for (j = 0; j < p; ++j) {
    double *r = ws->sg_r + (size_t)j * m;
    for (k = 0; k < p; ++k) {
      axpy(r, ws->sg_u + (size_t)k * m, G[k * p + j], m);
    }
    rz->e2 += cl_dot(r, r, m);
  }
  memcpy(Gc, G, sizeof G);
  sym_eig(Gc, p, rz->theta, rz->S);
  rz->round = (double)len * DBL_EPSILON *
              (2.0 * sqrt(wnorm2) * sqrt((double)p) * jnorm + (double)p * wnorm2);
}

/* sigma_min^2 >= theta_1 - e2 / (fl - theta_1) for fl > theta_1 (else no bound: -1). */
static double lower_bound(double theta1, double e2, double fl)
{
  if (!(fl > theta1) || !isfinite(e2)) {
    return -1.0;
  }
  return theta1 - e2 / (fl - theta1);
}

/* The bound from the reference (no inverse needed): for unit y orthogonal to U,
 * |J^T y| >= sqrt(f0 (1 - s^2)) - sqrt(theta_max0) s - |J - J0|_F, with f0 the lower bound of
 * A0 = J0 J0^T on the complement of the reference subspace U0, theta_max0 = |J0^T U0|_2^2 and
 * s = |U0^T (I - U U^T)|_2, s^2 <= p - |U0^T U|_F^2. Then fl = that^2 in lower_bound. */
static double weyl_bound(const cl_factors *f, const cl_sigma_track *s, cl_workspace *ws, int p,
                         const ritz *rz)
{
  const int m = f->m;
  double d2, e[4] = {0.0, 0.0, 0.0, 0.0}, mf2 = 0.0, s2, g;
  int i, j;
  if (!s->ref_valid) {
    return -1.0;
  }
  for (i = 0; i < m * f->n; ++i) { /* four partial sums: a quarter of the add chain */
    const double d = f->J[i] - s->ref_J[i];
    e[i & 3] += d * d;
  }
  d2 = (e[0] + e[1]) + (e[2] + e[3]);
  for (i = 0; i < p; ++i) {
    for (j = 0; j < p; ++j) {
      const double mij = cl_dot(s->ref_basis + (size_t)i * m, ws->sg_u + (size_t)j * m, m);
      mf2 += mij * mij;
    }
  }
  s2 = (double)p - mf2 + 64.0 * (double)(p * m) * DBL_EPSILON;
  if (s2 < 0.0) {
    s2 = 0.0;
  }
  if (!(s2 < 1.0)) {
    return -1.0;
  }
  g = sqrt(s->ref_f * (1.0 - s2)) - sqrt(s->ref_theta_max * s2) - sqrt(d2);
  return g > 0.0 ? lower_bound(rz->theta[0], rz->e2, g * g) : -1.0;
}

/* The bounds from tr(A^-1) (tr_inv) for the leading q = 1..p Ritz vectors X_q = U S_q: with
 * R_q = R S_q, Z_q = Z S_q (Z = half_solve(U) in ws->sg_z), fl_q = 1 / (tr_inv - |Z_q|_F^2); the
 * largest. The q = p one's fl into *fl_block (0 if none). */
static double trace_bound(const cl_factors *f, const cl_workspace *ws, int p, double tr_inv,
                          const ritz *rz, double *fl_block)
{
  const int m = f->m;
  double e2 = 0.0, t = 0.0, best = -1.0;
  int q, i, k;
  *fl_block = 0.0;
  for (q = 0; q < p; ++q) {
    double rq2 = 0.0, zq2 = 0.0, lb, fl;
    for (i = 0; i < m; ++i) {
      double r = 0.0, z = 0.0;
      for (k = 0; k < p; ++k) {
        r += ws->sg_r[(size_t)k * m + i] * rz->S[k * p + q];
        z += ws->sg_z[(size_t)k * m + i] * rz->S[k * p + q];
      }
      rq2 += r * r;
      zq2 += z * z;
    }
    e2 += rq2;
    t += zq2;
    fl = tr_inv - t > 0.0 ? 1.0 / (tr_inv - t) : 0.0;
    lb = lower_bound(rz->theta[0], e2, fl);
    if (lb > best) {
      best = lb;
    }
    if (q == p - 1) {
      *fl_block = fl;
    }
  }
  return best;
}

/* ---- the estimate --------------------------------------------------------------------------- */

/* Z = half_solve(U) for the p columns (ws->sg_u into ws->sg_z). */
static void half_solves(const cl_factors *f, cl_workspace *ws, int p)
{
  int j;
  memcpy(ws->sg_z, ws->sg_u, (size_t)(f->m * p) * sizeof(double));
  for (j = 0; j < p; ++j) {
    half_solve(f, ws, ws->sg_z + (size_t)j * f->m);
  }
}

/* One step of inverse iteration, sg_u <- orth(A^-1 sg_u), from Z = half_solve(sg_u) in sg_z.
 * 0 if the new basis degenerates. */
static int iterate(const cl_factors *f, cl_workspace *ws, int p)
{
  const int m = f->m;
  int j;
  memcpy(ws->sg_u, ws->sg_z, (size_t)(m * p) * sizeof(double));
  for (j = 0; j < p; ++j) {
    second_solve(f, ws, ws->sg_u + (size_t)j * m);
  }
  return orthonormalise(ws->sg_u, m, p);
}

/* The new reference of weyl_bound: this J, the subspace in ws->sg_u and its bound fl. */
static void set_reference(const cl_factors *f, cl_sigma_track *s, const cl_workspace *ws,
                          int p, const ritz *rz, double fl)
{
  s->ref_valid = fl > 0.0;
  s->ref_f = fl;
  s->ref_theta_max = rz->theta[p - 1];
  memcpy(s->ref_J, f->J, (size_t)(f->m * f->n) * sizeof(double));
  memcpy(s->ref_basis, ws->sg_u, (size_t)(f->m * p) * sizeof(double));
}

/* The certified lower bound of sigma_min^2 for the subspace in ws->sg_u (its Rayleigh-Ritz in
 * rz): the reference's bound if it is tight, else the trace bounds (computing tr(A^-1) once per
 * call into *tr_inv, < 0 until then, and Z = half_solve(U)), which also renew the reference. */
static double certified_lower(const cl_factors *f, cl_sigma_track *s, cl_workspace *ws, int p,
                              const ritz *rz, double *tr_inv)
{
  double lb = weyl_bound(f, s, ws, p, rz), fl;
  if (lb >= rz->theta[0] * (1.0 - CL_SIGMA_RTOL)) {
    return lb;
  }
  if (*tr_inv < 0.0) {
    *tr_inv = inverse_trace(f, ws);
  }
  half_solves(f, ws, p);
  lb = trace_bound(f, ws, p, *tr_inv, rz, &fl);
  set_reference(f, s, ws, p, rz, fl);
  return lb;
}

int cl_sigma_estimate(const cl_factors *f, cl_sigma_track *s, double eps, cl_workspace *ws,
                      double *sigma_min)
{
  const int m = f->m, p = s->p;
  double jnorm, tr_inv = -1.0, lb = -1.0, threshold;
  ritz rz;
  int it;
  if (p < 1 || s->m != m || s->n != f->n || p >= m) {
    return 0;
  }
  for (it = 0; it < m; ++it) { /* the triangular solves multiply by these */
    ws->sg_dinv[it] = 1.0 / ws->acols[it][it];
  }
  memcpy(ws->sg_u, s->basis, (size_t)(m * p) * sizeof(double));
  half_solves(f, ws, p);
  jnorm = sqrt(cl_dot(f->J, f->J, m * f->n));
  for (it = 1; it <= CL_SIGMA_MAX_ITER; ++it) {
    if (!iterate(f, ws, p)) {
      return 0;
    }
    s->iterations = it;
    rayleigh_ritz(f, ws, p, jnorm, &rz);
    lb = certified_lower(f, s, ws, p, &rz, &tr_inv); /* not tight: sg_z = half_solve(sg_u) */
    if (lb >= rz.theta[0] * (1.0 - CL_SIGMA_RTOL)) {
      break;
    }
  }
  if (it > CL_SIGMA_MAX_ITER) {
    return 0;
  }
  memcpy(s->basis, ws->sg_u, (size_t)(m * p) * sizeof(double));
  threshold = eps * (1.0 + CL_SIGMA_EPS_MARGIN);
  if (!(lb - rz.round > 0.0) || lb - rz.round < threshold * threshold) {
    return 0;
  }
  s->lower = sqrt(lb - rz.round);
  *sigma_min = sqrt(rz.theta[0]);
  return 1;
}

void cl_sigma_from_svd(const double *J, int m, int n, cl_sigma_track *s, cl_workspace *ws)
{
  /* After cl_singular_values(J): its rows are sigma_i v_i^T / max|J| (orthogonal); the left
   * singular vectors are J v_i / sigma_i. The basis: those of the p smallest, orthonormalised. */
  const int p = m - 1 < CL_SIGMA_BLOCK ? m - 1 : CL_SIGMA_BLOCK;
  int used[CL_MAX_M];
  int j, i, best;
  s->p = 0;
  s->m = m;
  s->n = n;
  s->ref_valid = 0;
  if (p < 1 || cl_dot(J, J, m * n) == 0.0) { /* a zero J leaves the rows unset */
    return;
  }
  memset(used, 0, sizeof used);
  for (j = 0; j < p; ++j) {
    const double *v;
    best = -1;
    for (i = 0; i < m; ++i) {
      if (!used[i] && (best < 0 || ws->svd.nrm2[i] < ws->svd.nrm2[best])) {
        best = i;
      }
    }
    used[best] = 1;
    v = ws->svd.rows + (size_t)best * n;
    for (i = 0; i < m; ++i) {
      ws->sg_u[(size_t)j * m + i] = cl_dot(J + (size_t)i * n, v, n);
    }
  }
  if (orthonormalise(ws->sg_u, m, p)) {
    memcpy(s->basis, ws->sg_u, (size_t)(m * p) * sizeof(double));
    s->p = p;
  }
}
