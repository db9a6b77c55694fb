/* cl_internal.h -- private helpers of the control-law library (not installed, not API). */
#ifndef CL_INTERNAL_H
#define CL_INTERNAL_H

#include <float.h>
#include <math.h>

#include "control_law.h"
#include "rbd_math.h"

/* 1 if all k values are finite (the core's rbd_all_finite). */
static inline int cl_all_finite(const double *x, int k)
{
  return rbd_all_finite(x, k);
}

static inline void cl_zero(double *x, int k)
{
  int i;
  for (i = 0; i < k; ++i) {
    x[i] = 0.0;
  }
}

/* x . y over k values, with four independent partial sums (the loop is latency-bound
 * otherwise) */
static inline double cl_dot(const double *x, const double *y, int k)
{
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  int i = 0;
  for (; i + 3 < k; i += 4) {
    s0 += x[i] * y[i];
    s1 += x[i + 1] * y[i + 1];
    s2 += x[i + 2] * y[i + 2];
    s3 += x[i + 3] * y[i + 3];
  }
  for (; i < k; ++i) {
    s0 += x[i] * y[i];
  }
  return (s0 + s1) + (s2 + s3);
}

static inline double cl_norm(const double *x, int k)
{
  /* scaled to avoid overflow and underflow of the squares */
  double scale = 0.0, ssq = 1.0;
  int i;
  for (i = 0; i < k; ++i) {
    double a = fabs(x[i]);
    if (a > 0.0) {
      if (scale < a) {
        ssq = 1.0 + ssq * (scale / a) * (scale / a);
        scale = a;
      } else {
        ssq += (a / scale) * (a / scale);
      }
    }
  }
  return scale * sqrt(ssq);
}

/* |x| for a threshold: the plain sum of squares (a dot product, no division per value) when it
 * neither overflows nor underflows, else cl_norm's scaled sum. Equal to cl_norm up to
 * round-off. */
static inline double cl_norm_quick(const double *x, int k)
{
  const double s = cl_dot(x, x, k);
  return s > DBL_MIN && s <= DBL_MAX ? sqrt(s) : cl_norm(x, k);
}

/* The factorisation of J a solver computed, for sigma.c: lu = 1: P J = L U (m = n) in
 * ws->acols / ws->piv (SUNDlsMat_denseGETRF); lu = 0: J^T = Q [R1; 0] in ws->acols (R1[k][i] =
 * acols[i][k], k <= i < m; SUNDlsMat_denseGEQRF). J: m x n, row-major. */
typedef struct {
  int lu;
  int m, n;
  const double *J;
} cl_factors;

/* sigma_min(J) from the factors and the tracked subspace (sigma.c): 1 with *sigma_min set when
 * the certified bracket is tight and above eps (no damping), else 0 (the SVD must decide). */
int cl_sigma_estimate(const cl_factors *f, cl_sigma_track *s, double eps, cl_workspace *ws,
                      double *sigma_min);

/* The tracked subspace from the SVD just computed by cl_singular_values(J, m, n, &ws->svd, ...)
 * (m <= n). */
void cl_sigma_from_svd(const double *J, int m, int n, cl_sigma_track *s, cl_workspace *ws);

#endif /* CL_INTERNAL_H */
