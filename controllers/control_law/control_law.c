/*
 * control_law.c -- resolved acceleration control (eq. 25) and torque-optimal redundancy
 * resolution (eqs. 26-31) of Yoshida, Kurazume & Umetani (ICRA 1991), with damped least squares
 * near singular configurations. See control_law.h for the laws; the factorisations are SUNDIALS'
 * dense routines, which work on column-major `sunrealtype **` matrices (a[j] = column j).
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include <sundials/sundials_dense.h>

#include "cl_internal.h"
#include "control_law.h"
#include "rbd_math.h"

#if !defined(SUNDIALS_DOUBLE_PRECISION)
#error "control_law needs SUNDIALS built with double precision (sunrealtype == double)"
#endif

const char *cl_status_str(int status)
{
  switch (status) {
  case CL_OK: return "ok";
  case CL_ERR_NULL: return "NULL pointer argument";
  case CL_ERR_DIM: return "dimension out of range or inconsistent";
  case CL_ERR_NONFINITE: return "non-finite input (NaN or Inf) or overflow";
  case CL_ERR_PARAM: return "invalid parameter";
  case CL_ERR_SINGULAR: return "factorisation broke down (singular matrix)";
  case CL_ERR_NOCONV: return "Jacobi singular-value iteration did not converge";
  case CL_ERR_DOMAIN: return "not a rotation matrix";
  default: return "unknown status";
  }
}

cl_params cl_params_default(void)
{
  cl_params p;
  p.eps = 1e-3;
  p.lambda_max = 1e-2;
  p.k_ns = 0.0;
  return p;
}

size_t cl_workspace_size(void)
{
  return sizeof(cl_workspace);
}

/* ---- helpers ------------------------------------------------------------------------------ */

static int get_params(const cl_params *in, cl_params *out)
{
  *out = in != NULL ? *in : cl_params_default();
  if (!isfinite(out->eps) || !isfinite(out->lambda_max) || !isfinite(out->k_ns)) {
    return CL_ERR_PARAM;
  }
  if (out->eps < 0.0 || out->lambda_max < 0.0 || out->k_ns < 0.0) {
    return CL_ERR_PARAM;
  }
  if (out->eps > 0.0 && !(out->lambda_max > 0.0)) {
    return CL_ERR_PARAM;
  }
  return CL_OK;
}

static void set_cols(sunrealtype *store, sunrealtype **cols, int nrows, int ncols)
{
  int j;
  for (j = 0; j < ncols; ++j) {
    cols[j] = store + (size_t)j * (size_t)nrows;
  }
}

static void diag_reset(cl_diag *d)
{
  if (d != NULL) {
    d->sigma_min = 0.0;
    d->dls_active = 0;
    d->lambda2 = 0.0;
    d->ns_rate_norm = 0.0;
    d->tau_norm = 0.0;
    d->task_residual = 0.0;
    d->svd_sweeps = 0;
  }
}

/* tau = H phidd + C */
static void torque(const double *H, const double *C, const double *phidd, int n, double *tau)
{
  int i;
  mat_vec(H, n, n, phidd, tau);
  for (i = 0; i < n; ++i) {
    tau[i] += C[i];
  }
}

/* |J x - b| */
static double residual(const double *J, const double *x, const double *b, int m, int n,
                       double *tmp)
{
  int i;
  mat_vec(J, m, n, x, tmp);
  for (i = 0; i < m; ++i) {
    tmp[i] -= b[i];
  }
  return cl_norm(tmp, m);
}

/* The damping of the filtered DLS law for sigma_min (0 at and above eps). */
static double damping(double sigma_min, const cl_params *p)
{
  double r, lambda2;
  if (!(sigma_min < p->eps)) {
    return 0.0;
  }
  r = sigma_min / p->eps;
  lambda2 = p->lambda_max * p->lambda_max * (1.0 - r * r);
  /* r rounds to 1 just below eps: keep the smallest positive damping */
  return lambda2 > 0.0 ? lambda2 : DBL_MIN;
}

/* sigma_min(J) and the damping. Tracked (sigma.c) when `track` is given, not exact and the
 * factors are there (`factored`): the certified estimate where it decides; else the one-sided
 * Jacobi SVD of J, which then restarts the tracked subspace. */
static int sigma_and_damping(const cl_factors *f, int factored, const cl_params *p,
                             cl_sigma_track *track, cl_workspace *ws, double *sigma_min,
                             double *lambda2, int *sweeps)
{
  int rc;
  if (track != NULL) {
    track->iterations = 0;
    track->svd = 0;
    track->lower = 0.0;
    if (!track->exact && factored && cl_sigma_estimate(f, track, p->eps, ws, sigma_min)) {
      *lambda2 = 0.0;
      *sweeps = 0;
      return CL_OK;
    }
    track->svd = 1;
  }
  rc = cl_singular_values(f->J, f->m, f->n, &ws->svd, ws->sv, sweeps);
  if (rc != CL_OK) {
    return rc;
  }
  *sigma_min = ws->sv[f->m - 1];
  *lambda2 = damping(*sigma_min, p);
  if (track != NULL && !track->exact) {
    cl_sigma_from_svd(f->J, f->m, f->n, track, ws);
  }
  return CL_OK;
}

/* Damped least squares x = J^T (J J^T + lambda2 I)^-1 b (J: m x n), dense Cholesky. Uses ws->g,
 * ws->gcols, ws->t1. */
static int dls_solve(const double *J, const double *b, int m, int n, double lambda2,
                     cl_workspace *ws, double *x)
{
  int i, j, k;
  sunrealtype *w = ws->t1;
  set_cols(ws->g, ws->gcols, m, m);
  for (i = 0; i < m; ++i) {
    for (j = 0; j <= i; ++j) {
      const double *ri = J + (size_t)i * (size_t)n;
      const double *rj = J + (size_t)j * (size_t)n;
      double s = 0.0;
      for (k = 0; k < n; ++k) {
        s += ri[k] * rj[k];
      }
      if (i == j) {
        s += lambda2;
      }
      ws->gcols[j][i] = s;
      ws->gcols[i][j] = s;
    }
  }
  if (SUNDlsMat_densePOTRF(ws->gcols, m) != 0) {
    return CL_ERR_SINGULAR;
  }
  for (i = 0; i < m; ++i) {
    w[i] = b[i];
  }
  SUNDlsMat_densePOTRS(ws->gcols, m, w);
  /* x = J^T w */
  for (k = 0; k < n; ++k) {
    x[k] = 0.0;
  }
  for (i = 0; i < m; ++i) {
    const double *ri = J + (size_t)i * (size_t)n;
    for (k = 0; k < n; ++k) {
      x[k] += ri[k] * w[i];
    }
  }
  return CL_OK;
}

/* Householder QR of J^T (n x m) into ws->a / ws->acols / ws->beta_a, stored as an n x n matrix
 * whose columns m..n-1 are zero with beta = 0 (identity reflectors): then
 * SUNDlsMat_denseORMQR(acols, n, n, ...) applies the full n x n orthogonal Q, whose last n - m
 * columns span the null space of J. */
static void qr_of_jt(const double *J, int m, int n, cl_workspace *ws)
{
  int i, j;
  set_cols(ws->a, ws->acols, n, n);
  for (j = 0; j < m; ++j) {
    memcpy(ws->acols[j], J + (size_t)j * (size_t)n, (size_t)n * sizeof(double));
  }
  for (j = m; j < n; ++j) {
    for (i = 0; i < n; ++i) {
      ws->acols[j][i] = 0.0;
    }
  }
  SUNDlsMat_denseGEQRF(ws->acols, n, m, ws->beta_a, ws->wrk);
  for (j = m; j < n; ++j) {
    ws->beta_a[j] = 0.0;
  }
}

/* Null-space basis N = Q e_k, k = m..n-1, into ws->nb (column-major, column k - m). Needs
 * qr_of_jt. Uses ws->t1. */
static void nullspace_cols(int m, int n, cl_workspace *ws)
{
  int i, k;
  for (k = m; k < n; ++k) {
    for (i = 0; i < n; ++i) {
      ws->t1[i] = i == k ? 1.0 : 0.0;
    }
    SUNDlsMat_denseORMQR(ws->acols, n, n, ws->beta_a, ws->t1, ws->nb + (size_t)(k - m) * n,
                         ws->wrk);
  }
}

/* ---- eq. (25) ----------------------------------------------------------------------------- */

/* Eq. (25): the LU of J with partial pivoting (J: n x n, copied column-major into ws->a /
 * ws->acols, pivots in ws->piv). 1 if it succeeded, 0 if a pivot is exactly zero. */
static int lu_factor(const double *J, int n, cl_workspace *ws)
{
  int i, j;
  set_cols(ws->a, ws->acols, n, n);
  for (j = 0; j < n; ++j) {
    for (i = 0; i < n; ++i) {
      ws->acols[j][i] = J[(size_t)i * n + j];
    }
  }
  return SUNDlsMat_denseGETRF(ws->acols, n, n, ws->piv) == 0;
}

/* Eq. (25): phidd = J^-1 b from lu_factor. */
static void lu_solve(const double *b, int n, cl_workspace *ws, double *phidd)
{
  int i;
  for (i = 0; i < n; ++i) {
    phidd[i] = b[i];
  }
  SUNDlsMat_denseGETRS(ws->acols, n, ws->piv, phidd);
}

/* ---- eqs. (26)-(31) ----------------------------------------------------------------------- */

/* Minimum-norm solution J# b = Q1 R1^-T b from qr_of_jt (J = R1^T Q1^T): forward substitution
 * with the lower-triangular R1^T, R1[k][i] = acols[i][k], then Q1. Uses ws->t1. */
static int min_norm_solution(const double *b, int m, int n, cl_workspace *ws, double *x)
{
  sunrealtype *y = ws->t1;
  int i, k;
  for (i = 0; i < m; ++i) {
    double s = b[i];
    for (k = 0; k < i; ++k) {
      s -= ws->acols[i][k] * y[k];
    }
    if (ws->acols[i][i] == 0.0) {
      return CL_ERR_SINGULAR;
    }
    y[i] = s / ws->acols[i][i];
  }
  SUNDlsMat_denseORMQR(ws->acols, n, m, ws->beta_a, y, x, ws->wrk);
  return CL_OK;
}

/* Eq. (26), first term: the particular solution phidd_p = J*# b into phidd (damped least squares
 * when sigma_min < eps), after the QR of J^T (qr_of_jt) that the null-space basis reuses. */
static int particular_solution(const double *J, const double *b, int m, int n, double sigma_min,
                               double eps, double lambda2, cl_workspace *ws, double *phidd)
{
  return sigma_min >= eps ? min_norm_solution(b, m, n, ws, phidd)
                          : dls_solve(J, b, m, n, lambda2, ws, phidd);
}

/* Eq. (28): the least-squares matrix H (I - J# J) = H N N^T, reduced to H N (n x r), and its
 * Householder QR into ws->g / ws->gcols / ws->beta_g. CL_ERR_SINGULAR if H N is rank deficient
 * (H not positive definite on null(J)). Needs nullspace_cols. */
static int qr_of_hn(const double *H, int n, int r, cl_workspace *ws)
{
  double hnorm;
  int k, rc = CL_OK;
  set_cols(ws->g, ws->gcols, n, r);
  for (k = 0; k < r; ++k) {
    mat_vec(H, n, n, ws->nb + (size_t)k * n, ws->gcols[k]);
  }
  hnorm = cl_norm_quick(H, n * n); /* for the rank threshold only */
  SUNDlsMat_denseGEQRF(ws->gcols, n, r, ws->beta_g, ws->wrk);
  for (k = 0; k < r; ++k) {
    if (!(fabs(ws->gcols[k][k]) > (double)n * DBL_EPSILON * hnorm)) {
      rc = CL_ERR_SINGULAR;
    }
  }
  return rc;
}

/* Eq. (29) with zeta = N z: z = argmin |H N z + tau0| = -R2^-1 Q2^T tau0 into z (r), from
 * qr_of_hn. d_k = (Q e_k) . tau0, then R2 z = -d by back substitution, R2[k][l] = gcols[l][k].
 * Uses ws->t1 and q (n). */
static void torque_optimal_z(const double *tau0, int n, int r, cl_workspace *ws, double *q,
                             double *z)
{
  int i, j, k;
  for (k = 0; k < r; ++k) {
    for (i = 0; i < r; ++i) {
      ws->t1[i] = i == k ? 1.0 : 0.0;
    }
    SUNDlsMat_denseORMQR(ws->gcols, n, r, ws->beta_g, ws->t1, q, ws->wrk);
    z[k] = 0.0;
    for (i = 0; i < n; ++i) {
      z[k] += q[i] * tau0[i];
    }
  }
  for (k = r - 1; k >= 0; --k) {
    double s = -z[k];
    for (j = k + 1; j < r; ++j) {
      s -= ws->gcols[j][k] * z[j];
    }
    z[k] = s / ws->gcols[k][k]; /* z[j > k] already hold z_j */
  }
}

/* Eq. (30): phidd = phidd_p + N z. */
static void add_null_space_motion(const sunrealtype *nb, const double *z, int n, int r,
                                  double *phidd)
{
  int i, k;
  for (k = 0; k < r; ++k) {
    const sunrealtype *nk = nb + (size_t)k * n;
    for (i = 0; i < n; ++i) {
      phidd[i] += nk[i] * z[k];
    }
  }
}

/* The null-space joint rate q = N N^T phidot (into q) and its optional damping phidd -= k_ns q
 * (cl_params). Returns |q|. */
static double null_space_rate(const sunrealtype *nb, const double *phidot, int n, int r,
                              double k_ns, double *q, double *phidd)
{
  double ns_rate;
  int i, k;
  for (i = 0; i < n; ++i) {
    q[i] = 0.0;
  }
  for (k = 0; k < r; ++k) {
    const sunrealtype *nk = nb + (size_t)k * n;
    double s = 0.0;
    for (i = 0; i < n; ++i) {
      s += nk[i] * phidot[i];
    }
    for (i = 0; i < n; ++i) {
      q[i] += nk[i] * s;
    }
  }
  ns_rate = cl_norm(q, n);
  if (k_ns > 0.0) {
    for (i = 0; i < n; ++i) {
      phidd[i] -= k_ns * q[i];
    }
  }
  return ns_rate;
}

/* Eqs. (28)-(30) on top of the particular solution in phidd: the null-space basis N (I - J# J =
 * N N^T), tau0 = H phidd_p + C, the torque-minimising z, phidd += N z; then the null-space rate
 * (*ns_rate, when phidot is given) and its damping. Needs particular_solution. */
static int optimise_in_null_space(const double *H, const double *C, const double *phidot, int m,
                                  int n, double k_ns, cl_workspace *ws, double *phidd,
                                  double *ns_rate)
{
  const int r = n - m;
  sunrealtype *tau0 = ws->t2;
  sunrealtype *z = ws->t3;
  sunrealtype *q = ws->t4;
  int rc;
  nullspace_cols(m, n, ws);
  torque(H, C, phidd, n, tau0);
  rc = qr_of_hn(H, n, r, ws);
  if (rc != CL_OK) {
    return rc;
  }
  torque_optimal_z(tau0, n, r, ws, q, z);
  add_null_space_motion(ws->nb, z, n, r, phidd);
  if (phidot != NULL) {
    *ns_rate = null_space_rate(ws->nb, phidot, n, r, k_ns, q, phidd);
  }
  return CL_OK;
}

/* Eqs. (26)-(30): phidd = J# b + N z, the particular solution and then the torque-minimising
 * null-space motion; *ns_rate = |N N^T phidot| when phidot is given (0 for m == n: no null
 * space). Needs qr_of_jt. */
static int torque_optimal_phidd(const double *J, const double *b, const double *H, const double *C,
                                const double *phidot, int m, int n, const cl_params *p,
                                double sigma_min, double lambda2, cl_workspace *ws, double *phidd,
                                double *ns_rate)
{
  int rc = particular_solution(J, b, m, n, sigma_min, p->eps, lambda2, ws, phidd);
  if (rc != CL_OK) {
    return rc;
  }
  if (m < n) {
    return optimise_in_null_space(H, C, phidot, m, n, p->k_ns, ws, phidd, ns_rate);
  }
  if (phidot != NULL) {
    *ns_rate = 0.0;
  }
  return CL_OK;
}

/* ---- the two solvers ---------------------------------------------------------------------- */

/* The common end of both solvers: tau = H phidd + C, the finiteness check, zeroed outputs on any
 * error, and the diagnostics. scratch holds m values. */
static int finish_solve(int rc, const double *J, const double *b, const double *H, const double *C,
                        int m, int n, double sigma_min, int sweeps, double eps, double lambda2,
                        double ns_rate, double *scratch, double *phidd, double *tau,
                        cl_diag *diag)
{
  if (rc == CL_OK) {
    torque(H, C, phidd, n, tau);
    if (!cl_all_finite(phidd, n) || !cl_all_finite(tau, n)) {
      rc = CL_ERR_NONFINITE;
    }
  }
  if (rc != CL_OK) {
    cl_zero(phidd, n);
    cl_zero(tau, n);
    if (diag != NULL) {
      diag->sigma_min = sigma_min;
      diag->svd_sweeps = sweeps;
    }
    return rc;
  }
  if (diag != NULL) {
    diag->sigma_min = sigma_min;
    diag->dls_active = sigma_min < eps;
    diag->lambda2 = lambda2;
    diag->ns_rate_norm = ns_rate;
    diag->tau_norm = cl_norm(tau, n);
    diag->task_residual = residual(J, phidd, b, m, n, scratch);
    diag->svd_sweeps = sweeps;
  }
  return CL_OK;
}

/* The pointer and dimension checks of both solvers: J is m x n with 1 <= m <= n (m = n for the
 * square eq. (25), where m <= CL_MAX_M follows from n <= CL_MAX_N as the two are equal). */
static int check_solve_args(const double *J, const double *b, const double *H, const double *C,
                            const cl_workspace *ws, const double *phidd, const double *tau, int m,
                            int n)
{
  if (J == NULL || b == NULL || H == NULL || C == NULL || ws == NULL || phidd == NULL ||
      tau == NULL) {
    return CL_ERR_NULL;
  }
  if (m < 1 || n < 1 || m > CL_MAX_M || n > CL_MAX_N || m > n) {
    return CL_ERR_DIM;
  }
  return CL_OK;
}

/* 1 if every input of a solve is finite (phidot may be NULL). */
static int solve_inputs_finite(const double *J, const double *b, const double *H, const double *C,
                               const double *phidot, int m, int n)
{
  return cl_all_finite(J, m * n) && cl_all_finite(b, m) && cl_all_finite(H, n * n) &&
         cl_all_finite(C, n) && (phidot == NULL || cl_all_finite(phidot, n));
}

typedef enum { SOLVE_RAC_SQUARE, SOLVE_TORQUE_OPTIMAL } solve_law;

/* The law's factorisation of J (eq. 25: LU; eqs. 26-31: QR of J^T), described in *f; 1 if it
 * exists (an LU with a zero pivot does not). */
static int factor(solve_law law, const double *J, int m, int n, cl_workspace *ws, cl_factors *f)
{
  f->lu = law == SOLVE_RAC_SQUARE;
  f->m = m;
  f->n = n;
  f->J = J;
  if (f->lu) {
    return lu_factor(J, n, ws);
  }
  qr_of_jt(J, m, n, ws);
  return 1;
}

/* The law's phidd, after factor and sigma_and_damping: eq. (25) (LU, or damped least squares
 * below eps; an LU that broke down is CL_ERR_SINGULAR) or eqs. (26)-(30). */
static int law_phidd(solve_law law, const double *J, const double *b, const double *H,
                     const double *C, const double *phidot, int m, int n, const cl_params *p,
                     int factored, double sigma_min, double lambda2, cl_workspace *ws,
                     double *phidd, double *ns_rate)
{
  if (law == SOLVE_TORQUE_OPTIMAL) {
    return torque_optimal_phidd(J, b, H, C, phidot, m, n, p, sigma_min, lambda2, ws, phidd,
                                ns_rate);
  }
  if (sigma_min < p->eps) {
    return dls_solve(J, b, n, n, lambda2, ws, phidd);
  }
  if (!factored) {
    return CL_ERR_SINGULAR;
  }
  lu_solve(b, n, ws, phidd);
  return CL_OK;
}

/* What both solvers do: the argument checks (CL_ERR_NULL and CL_ERR_DIM return with nothing
 * written), the parameters and the finiteness of the inputs, the law's factorisation of J,
 * sigma_min(J) and the damping (tracked when `track` is given), the law's phidd (eq. 25, or
 * eqs. 26-30), then finish_solve: tau = H phidd + C (eq. 23; eq. 31 for the torque-optimal
 * phidd), the checks of the outputs and the diagnostics. */
static int solve(solve_law law, const double *J, const double *b, const double *H, const double *C,
                 const double *phidot, int m, int n, const cl_params *params,
                 cl_sigma_track *track, cl_workspace *ws, double *phidd, double *tau,
                 cl_diag *diag)
{
  cl_params p;
  cl_factors f;
  double sigma_min = 0.0, lambda2 = 0.0, ns_rate = law == SOLVE_RAC_SQUARE ? 0.0 : -1.0;
  int sweeps = 0, factored = 0;
  int rc = check_solve_args(J, b, H, C, ws, phidd, tau, m, n);
  if (rc != CL_OK) {
    return rc;
  }
  diag_reset(diag);
  rc = get_params(params, &p);
  if (rc == CL_OK && law == SOLVE_TORQUE_OPTIMAL && p.k_ns > 0.0 && phidot == NULL) {
    rc = CL_ERR_NULL;
  }
  if (rc == CL_OK && !solve_inputs_finite(J, b, H, C, phidot, m, n)) {
    rc = CL_ERR_NONFINITE;
  }
  if (rc == CL_OK) {
    factored = factor(law, J, m, n, ws, &f);
    rc = sigma_and_damping(&f, factored, &p, track, ws, &sigma_min, &lambda2, &sweeps);
  }
  if (rc == CL_OK) {
    rc = law_phidd(law, J, b, H, C, phidot, m, n, &p, factored, sigma_min, lambda2, ws, phidd,
                   &ns_rate);
  }
  return finish_solve(rc, J, b, H, C, m, n, sigma_min, sweeps, p.eps, lambda2, ns_rate, ws->t1,
                      phidd, tau, diag);
}

int cl_rac_square(const double *J, const double *b, const double *H, const double *C, int n,
                  const cl_params *params, cl_workspace *ws, double *phidd, double *tau,
                  cl_diag *diag)
{
  return solve(SOLVE_RAC_SQUARE, J, b, H, C, NULL, n, n, params, NULL, ws, phidd, tau, diag);
}

int cl_torque_optimal(const double *J, const double *b, const double *H, const double *C,
                      const double *phidot, int m, int n, const cl_params *params,
                      cl_workspace *ws, double *phidd, double *tau, cl_diag *diag)
{
  return solve(SOLVE_TORQUE_OPTIMAL, J, b, H, C, phidot, m, n, params, NULL, ws, phidd, tau,
               diag);
}

int cl_rac_square_tracked(const double *J, const double *b, const double *H, const double *C,
                          int n, const cl_params *params, cl_sigma_track *sigma, cl_workspace *ws,
                          double *phidd, double *tau, cl_diag *diag)
{
  return solve(SOLVE_RAC_SQUARE, J, b, H, C, NULL, n, n, params, sigma, ws, phidd, tau, diag);
}

int cl_torque_optimal_tracked(const double *J, const double *b, const double *H, const double *C,
                              const double *phidot, int m, int n, const cl_params *params,
                              cl_sigma_track *sigma, cl_workspace *ws, double *phidd, double *tau,
                              cl_diag *diag)
{
  return solve(SOLVE_TORQUE_OPTIMAL, J, b, H, C, phidot, m, n, params, sigma, ws, phidd, tau,
               diag);
}

/* ---- null space and PD reference ---------------------------------------------------------- */

int cl_nullspace(const double *J, int m, int n, cl_workspace *ws, double *N)
{
  int i, k, r;
  if (J == NULL || ws == NULL || N == NULL) {
    return CL_ERR_NULL;
  }
  if (m < 1 || n < 1 || m > CL_MAX_M || n > CL_MAX_N || m >= n) {
    return CL_ERR_DIM;
  }
  r = n - m;
  if (!cl_all_finite(J, m * n)) {
    cl_zero(N, n * r);
    return CL_ERR_NONFINITE;
  }
  qr_of_jt(J, m, n, ws);
  nullspace_cols(m, n, ws);
  for (k = 0; k < r; ++k) {
    for (i = 0; i < n; ++i) {
      N[(size_t)i * r + k] = ws->nb[(size_t)k * n + i];
    }
  }
  return CL_OK;
}

int cl_pd_reference(int n, const double *a_d, const double *v_d, const double *v,
                    const double *e, double kp, double kd, double *a_ref)
{
  int i;
  if (a_d == NULL || v_d == NULL || v == NULL || e == NULL || a_ref == NULL) {
    return CL_ERR_NULL;
  }
  if (n < 1 || n > CL_MAX_M) {
    return CL_ERR_DIM;
  }
  if (!isfinite(kp) || !isfinite(kd) || !cl_all_finite(a_d, n) || !cl_all_finite(v_d, n) ||
      !cl_all_finite(v, n) || !cl_all_finite(e, n)) {
    cl_zero(a_ref, n);
    return CL_ERR_NONFINITE;
  }
  if (kp < 0.0 || kd < 0.0) {
    cl_zero(a_ref, n);
    return CL_ERR_PARAM;
  }
  for (i = 0; i < n; ++i) {
    a_ref[i] = a_d[i] + kd * (v_d[i] - v[i]) + kp * e[i];
  }
  if (!cl_all_finite(a_ref, n)) {
    cl_zero(a_ref, n);
    return CL_ERR_NONFINITE;
  }
  return CL_OK;
}
