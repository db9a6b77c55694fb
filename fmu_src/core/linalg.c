/* linalg.c -- thin wrappers around SUNDIALS' dense routines (see linalg.h). */
#include "linalg.h"

#include <sundials/sundials_dense.h>

static int set_cols(double *a, int m, int n, realtype **cols) {
  int j;
  if (m < 1 || n < 1 || m > RBD_LA_MAX || n > RBD_LA_MAX) return -2;
  for (j = 0; j < n; ++j) cols[j] = a + (size_t)j * (size_t)m;
  return 0;
}

int rbd_la_potrf(double *a, int n) {
  realtype *cols[RBD_LA_MAX];
  if (set_cols(a, n, n, cols) != 0) return -2;
  return SUNDlsMat_densePOTRF(cols, (sunindextype)n) == 0 ? 0 : -1;
}

void rbd_la_potrs(const double *a, int n, double *b) {
  realtype *cols[RBD_LA_MAX];
  /* SUNDIALS does not modify the factor; its prototype is just not const-correct. */
  if (set_cols((double *)a, n, n, cols) != 0) return;
  SUNDlsMat_densePOTRS(cols, (sunindextype)n, b);
}

int rbd_la_getrf(double *a, int n, int *piv) {
  realtype *cols[RBD_LA_MAX];
  sunindextype p[RBD_LA_MAX];
  sunindextype ret;
  int i;
  if (set_cols(a, n, n, cols) != 0) return -2;
  ret = SUNDlsMat_denseGETRF(cols, (sunindextype)n, (sunindextype)n, p);
  for (i = 0; i < n; ++i) piv[i] = (int)p[i];
  return ret == 0 ? 0 : -1;
}

void rbd_la_getrs(const double *a, int n, const int *piv, double *b) {
  realtype *cols[RBD_LA_MAX];
  sunindextype p[RBD_LA_MAX];
  int i;
  if (set_cols((double *)a, n, n, cols) != 0) return;
  for (i = 0; i < n; ++i) p[i] = (sunindextype)piv[i];
  SUNDlsMat_denseGETRS(cols, (sunindextype)n, p, b);
}

int rbd_la_geqrf(double *a, int m, int n, double *beta) {
  realtype *cols[RBD_LA_MAX];
  realtype wrk[RBD_LA_MAX];
  if (m < n || set_cols(a, m, n, cols) != 0) return -2;
  SUNDlsMat_denseGEQRF(cols, (sunindextype)m, (sunindextype)n, beta, wrk);
  return 0;
}

int rbd_la_ormqr(const double *a, int m, int n, const double *beta, const double *v, double *w) {
  realtype *cols[RBD_LA_MAX];
  realtype wrk[RBD_LA_MAX];
  if (m < n || set_cols((double *)a, m, n, cols) != 0) return -2;
  SUNDlsMat_denseORMQR(cols, (sunindextype)m, (sunindextype)n, (double *)beta,
                       (double *)v, w, wrk);
  return 0;
}

void rbd_la_qtmul(const double *a, int m, int n, const double *beta, double *b) {
  /* Q = H(0) H(1) ... H(n-1), H(j) = I - beta_j v_j v_j^T with v_j = (0..0, 1, a[j+1..m-1, j]);
   * Q^T b = H(n-1) ... H(0) b. */
  int i, j;
  for (j = 0; j < n; ++j) {
    const double *col = a + (size_t)j * (size_t)m;
    double s = b[j];
    for (i = j + 1; i < m; ++i) s += col[i] * b[i];
    s *= beta[j];
    b[j] -= s;
    for (i = j + 1; i < m; ++i) b[i] -= s * col[i];
  }
}

static void to_colmajor(int m, int n, const double *A, double *a) {
  int r, c;
  for (r = 0; r < m; ++r)
    for (c = 0; c < n; ++c) a[r + (size_t)c * (size_t)m] = A[(size_t)r * (size_t)n + c];
}

int rbd_la_solve_spd(int n, const double *A, int nrhs, double *B, double *work) {
  double col[RBD_LA_MAX];
  int r, k, ret;
  if (n < 1 || n > RBD_LA_MAX) return -2;
  for (r = 0; r < n * n; ++r) work[r] = A[r]; /* symmetric: row-major = column-major */
  ret = rbd_la_potrf(work, n);
  if (ret != 0) return ret;
  for (k = 0; k < nrhs; ++k) {
    for (r = 0; r < n; ++r) col[r] = B[(size_t)r * (size_t)nrhs + k];
    rbd_la_potrs(work, n, col);
    for (r = 0; r < n; ++r) B[(size_t)r * (size_t)nrhs + k] = col[r];
  }
  return 0;
}

int rbd_la_solve_lu(int n, const double *A, int nrhs, double *B, double *work) {
  double col[RBD_LA_MAX];
  int piv[RBD_LA_MAX];
  int r, k, ret;
  if (n < 1 || n > RBD_LA_MAX) return -2;
  to_colmajor(n, n, A, work);
  ret = rbd_la_getrf(work, n, piv);
  if (ret != 0) return ret;
  for (k = 0; k < nrhs; ++k) {
    for (r = 0; r < n; ++r) col[r] = B[(size_t)r * (size_t)nrhs + k];
    rbd_la_getrs(work, n, piv, col);
    for (r = 0; r < n; ++r) B[(size_t)r * (size_t)nrhs + k] = col[r];
  }
  return 0;
}

int rbd_la_lstsq(int m, int n, const double *A, const double *b, double *x, double *work) {
  double *a = work;
  double *beta = work + (size_t)m * (size_t)n;
  double *t = beta + n;
  int i, j, ret;
  if (n < 1 || m < n || m > RBD_LA_MAX) return -2;
  to_colmajor(m, n, A, a);
  ret = rbd_la_geqrf(a, m, n, beta);
  if (ret != 0) return ret;
  for (i = 0; i < m; ++i) t[i] = b[i];
  rbd_la_qtmul(a, m, n, beta, t);
  /* back substitution R x = (Q^T b)[0..n) */
  for (i = n - 1; i >= 0; --i) {
    double s = t[i];
    const double rii = a[i + (size_t)i * (size_t)m];
    for (j = i + 1; j < n; ++j) s -= a[i + (size_t)j * (size_t)m] * x[j];
    if (rii == 0.0) return -1;
    x[i] = s / rii;
  }
  return 0;
}
