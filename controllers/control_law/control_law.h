/*
 * control_law.h -- control-law library of the controller FMUs (Yoshida, Kurazume & Umetani,
 * "Dual Arm Coordination in Space Free-Flying Robot", ICRA 1991, sections 3.1 and 3.2).
 *
 * Pure linear algebra and trajectory math. The controller FMUs compute the robot quantities
 * (generalized Jacobian J*, task acceleration bias, generalized inertia H*, nonlinear term C*)
 * with the rigid-body core and hand them to the functions below; this library does not depend on
 * the core's implementation (it shares only the core's inline math helpers, rbd_math.h). One
 * source file per concern:
 *
 *   trajectory.c   quintic rest-to-rest timing, straight-line path, phase-II "general quintic"
 *   rotation.c     rotation vector (log map) of a rotation matrix, orientation error
 *   singular.c     singular values of a small dense matrix (one-sided Jacobi, see below)
 *   sigma.c        sigma_min(J) from the solvers' own factorisation, certified, from call to
 *                  call (the *_tracked solvers)
 *   control_law.c  resolved acceleration (eq. 25), torque-optimal redundancy resolution
 *                  (eqs. 26-31), damped least squares near singularities, PD reference helper
 *
 * Conventions (the same as the rigid-body core, fmu_src/core/rbd.h)
 * -------------------------------------------------------------------
 * - SI units everywhere (m, kg, s, rad, N, N m); all vectors in the inertial (world) frame.
 * - Matrices are dense, row-major: A[r * ncols + c]. Rotation matrices map body to world
 *   coordinates (x_world = R x_body + p).
 * - No allocation and no global mutable state anywhere. The solvers take a caller-owned
 *   cl_workspace (fixed maximum sizes, 59 kB on x86-64: keep it in the FMU instance, not on a
 *   small stack). The workspace holds no state between calls: it is scratch only and may be copied,
 *   moved or shared between solves freely (but not used by two threads at once).
 * - Every function validates its arguments and returns a cl_status (0 = CL_OK, negative =
 *   error). A non-finite input (NaN or Inf) is an error (CL_ERR_NONFINITE), never a NaN output.
 *   On CL_ERR_NULL and CL_ERR_DIM nothing is written; on any other error the outputs whose sizes
 *   are known are set to zero, so that a caller that ignores the code still applies zero torque.
 *   No function reads or writes beyond the dimensions it was given. Outputs must not overlap
 *   inputs.
 *
 * Linear algebra
 * --------------
 * Factorisations are SUNDIALS' dense routines (<sundials/sundials_dense.h>, column-major
 * `sunrealtype **a`, a[j] = column j): SUNDlsMat_denseGETRF/GETRS (LU with partial pivoting),
 * SUNDlsMat_densePOTRF/POTRS (Cholesky), SUNDlsMat_denseGEQRF/ORMQR (Householder QR and the
 * product Q v). SUNDIALS offers no eigenvalue or singular-value routine, so the smallest singular
 * value of J is the one routine written here (singular.c): sigma_i(J) = sqrt(lambda_i(J J^T)),
 * computed by the cyclic Jacobi method applied one-sided (Hestenes 1958): plane rotations
 * orthogonalise the rows of J, which is the cyclic Jacobi eigenvalue iteration on the Gram matrix
 * J J^T carried out without forming J J^T, so small singular values keep their full relative
 * accuracy (forming J J^T would square the condition number). The controllers, which need
 * sigma_min at every period, track it instead from the LU/QR the law computes anyway (sigma.c,
 * the *_tracked solvers); the SVD remains the reference and the fallback.
 */
#ifndef CONTROL_LAW_H
#define CONTROL_LAW_H

#include <stddef.h>

#include <sundials/sundials_types.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CL_MAX_N 40 /* maximum number of joints (columns of J, size of H) */
#define CL_MAX_M 40 /* maximum number of task rows (rows of J); the solvers need m <= n */

typedef enum {
  CL_OK = 0,
  CL_ERR_NULL = -1,      /* a required pointer is NULL */
  CL_ERR_DIM = -2,       /* a dimension is out of range or inconsistent (e.g. m > n) */
  CL_ERR_NONFINITE = -3, /* an input contains NaN or Inf (or an intermediate overflowed) */
  CL_ERR_PARAM = -4,     /* an invalid parameter (negative gain, T <= 0, ...) */
  CL_ERR_SINGULAR = -5,  /* a factorisation broke down (singular J with eps = 0, H not positive
                            definite on the null space of J, ...) */
  CL_ERR_NOCONV = -6,    /* the Jacobi singular-value iteration did not converge */
  CL_ERR_DOMAIN = -7     /* the input is not a rotation matrix (|R^T R - I| > 1e-6 or det < 0) */
} cl_status;

/* Human-readable name of a status code (static string, never NULL). */
const char *cl_status_str(int status);

/* ---- trajectories (trajectory.c) ---------------------------------------------------------- */

/* Quintic rest-to-rest timing s(u) = 10 u^3 - 15 u^4 + 6 u^5, u = t / T clamped to [0, 1]:
 * s goes 0 -> 1 with zero velocity and acceleration at both ends. Outputs s, sdot = ds/dt (1/s),
 * sddot = d2s/dt2 (1/s^2); any output pointer may be NULL. Requires finite t and finite T > 0. */
int cl_quintic_timing(double t, double T, double *s, double *sdot, double *sddot);

/* Straight-line path with quintic timing: x_d = x0 + s(t) (x1 - x0), v_d = sdot (x1 - x0),
 * a_d = sddot (x1 - x0) (3-vectors). v and a may be NULL. */
int cl_line_path(const double x0[3], const double x1[3], double t, double T, double x[3],
                 double v[3], double a[3]);

/* "General quintic" of phase II, per coordinate i < n: the quintic polynomial in t that starts at
 * (x0[i], v0[i], a0[i]) at t = 0 and ends at (0, 0, 0) at t = T; constant 0 after T. With
 * u = t / T:  x(t) = x0 + v0 T u + a0 T^2 u^2 / 2 + c3 u^3 + c4 u^4 + c5 u^5 with
 *   c3 = -10 x0 - 6 v0 T - 1.5 a0 T^2,  c4 = 15 x0 + 8 v0 T + 1.5 a0 T^2,
 *   c5 = -6 x0 - 3 v0 T - 0.5 a0 T^2.
 * The paper's phase II uses it for the hand-to-grasp-point error e = p_t - p_hand2 with x0 and v0
 * the measured e and e_dot at the phase switch and a0 = 0 (pass a0 = NULL for zeros), so the
 * switch introduces no step in the reference and hence no torque spike. t < 0 is treated as
 * t = 0. v and a may be NULL. 1 <= n <= CL_MAX_N. */
int cl_general_quintic(int n, const double *x0, const double *v0, const double *a0, double t,
                       double T, double *x, double *v, double *a);

/* ---- rotations (rotation.c) --------------------------------------------------------------- */

/* Rotation vector (log map) w = theta * axis, theta in [0, pi], of the rotation matrix R.
 * Robust everywhere: R is converted to a unit quaternion by Shepperd's method (largest of the
 * four components first, no cancellation near theta = 0 or pi) and w = 2 atan2(|q_v|, q_w)
 * q_v / |q_v| with q_w >= 0 (series for small |q_v|). At exactly theta = pi either sign of the
 * axis is a valid answer. R must be a rotation matrix to 1e-6 (else CL_ERR_DOMAIN). */
int cl_rotvec_from_R(const double R[9], double w[3]);

/* Orientation error e_R = log(R_d R^T), expressed in the world frame: the rotation vector of the
 * rotation that takes the current orientation R to the desired R_d (R_d = exp([e_R]x) R). For R_d
 * constant its rate is d(e_R)/dt = -w to first order, so a_ref = a_d + kd (w_d - w) + kp e_R is a
 * PD law on the orientation error. */
int cl_orientation_error(const double R_d[9], const double R[9], double e[3]);

/* ---- singular values (singular.c) --------------------------------------------------------- */

typedef struct {
  double rows[CL_MAX_M * CL_MAX_N]; /* the rows being orthogonalised */
  double nrm2[CL_MAX_M];            /* their squared norms */
} cl_svd_workspace;

/* All min(m, n) singular values of A (m x n, row-major), in descending order, by one-sided
 * Jacobi (see the file header; the one routine not taken from SUNDIALS), sweeps in round-robin
 * pair order until no pair has |r_p . r_q| > max(m, n) * DBL_EPSILON * |r_p| |r_q| (at most 60
 * sweeps, else CL_ERR_NOCONV; 7-8 for 15-column matrices). Accuracy: agrees with
 * numpy.linalg.svd to ~1e-13 relative on random matrices, and small singular values keep
 * their relative accuracy up to ~1e-16 * cond(A). 1 <= m <= CL_MAX_M, 1 <= n <= CL_MAX_N.
 * *sweeps (may be NULL) gets the number of sweeps used, including the final one that finds no
 * pair to rotate. */
int cl_singular_values(const double *A, int m, int n, cl_svd_workspace *ws, double *sv,
                       int *sweeps);

/* ---- sigma_min tracked from call to call (sigma.c) ----------------------------------------- */

#define CL_SIGMA_BLOCK 3 /* the subspace the estimate follows: the 3 smallest singular vectors */

/* The caller-owned state of the *_tracked solvers: sigma_min(J) from one call to the next, for
 * a J that changes little between calls (a controller's task Jacobian from one period to the
 * next). Plain data (copy it with an FMU state: a restored run continues bit for bit). Start it
 * with cl_sigma_track_init; it adapts to any J (a J of another size starts it afresh).
 *
 * Each call takes sigma_min from the LU (eq. 25) or QR (eqs. 26-31) the solver computes anyway:
 * one to three steps of subspace inverse iteration from the previous call's subspace, with a
 * certified bracket of sigma_min (sigma.c). Where the bracket is narrower than 1e-10 sigma_min
 * and above params->eps (the solution is then not damped, exactly as the SVD test would decide),
 * the estimate is the diag->sigma_min reported (within 1e-10 sigma_min of the SVD's); otherwise
 * -- the first call, damped least squares, near the threshold, a J that jumped, more than
 * three nearly equal smallest singular values (the subspace then converges slowly) -- the full
 * one-sided Jacobi SVD (cl_singular_values) decides and is reported, exactly as in the untracked
 * solvers, and its singular vectors restart the subspace. The solution (phidd, tau, and every
 * diagnostic but sigma_min) is the untracked solvers' bit for bit. */
typedef struct {
  int exact;   /* 1: the full SVD at every call (the reference; cl_sigma_track_init) */
  int m, n, p; /* the subspace: m x p (p = 0: none yet), for J m x n */
  double basis[CL_MAX_M * CL_SIGMA_BLOCK]; /* its orthonormal basis, column-major */
  /* the reference of the inverse-free bound (sigma.c): a J, the subspace there, its bounds */
  int ref_valid;
  double ref_f, ref_theta_max;
  double ref_basis[CL_MAX_M * CL_SIGMA_BLOCK];
  double ref_J[CL_MAX_M * CL_MAX_N];
  /* what the last call did */
  int iterations; /* inverse-iteration steps */
  int svd;        /* 1 if the full SVD was computed */
  double lower;   /* the certified lower bound of sigma_min (0 where the SVD decided) */
} cl_sigma_track;

/* A fresh state: no subspace; exact = 1 makes every call compute the full SVD. */
void cl_sigma_track_init(cl_sigma_track *s, int exact);

/* *dst = *src, copying only the parts in use (a few kB at most; the struct holds 15 kB). */
void cl_sigma_track_copy(cl_sigma_track *dst, const cl_sigma_track *src);

/* 0 if s is a state the tracker can continue from (flags 0 or 1, sizes within the limits, the
 * bases finite and orthonormal, the bounds finite): else -1 with the reason in why (a restored
 * FMU state is checked with it). */
int cl_sigma_track_check(const cl_sigma_track *s, char *why, size_t size);

/* ---- resolved acceleration and torque optimisation (control_law.c) ------------------------ */

typedef struct {
  /* Singularity handling: if sigma_min(J) < eps the solvers switch from the exact solution to
   * damped least squares (DLS), phidd = J^T (J J^T + lambda^2 I)^-1 b, with the numerically
   * filtered damping law (Nakamura & Hanafusa 1986; Maciejewski & Klein 1988)
   *     lambda^2 = lambda_max^2 (1 - (sigma_min / eps)^2)   for sigma_min < eps, 0 otherwise,
   * which is continuous at sigma_min = eps (lambda -> 0) and damps fully at sigma_min = 0. The
   * gain along the smallest singular direction is sigma / (sigma^2 + lambda^2) <= 1 / (2 lambda);
   * with lambda_max >= eps it grows monotonically with sigma up to 1 / eps at the switch, so
   * |phidd| <= |b| / min(sigma_min, eps) -- bounded by |b| / eps -- whatever J is.
   * eps >= 0 (eps = 0 disables DLS: an exactly singular J then gives CL_ERR_SINGULAR, a
   * numerically singular one huge but finite outputs); lambda_max > 0 whenever eps > 0.
   * Units: those of J's singular values (m/rad and 1 for the paper's J*). The defaults only
   * guard against blow-up at a singularity and do not act in the paper's motions; a controller
   * that must pass near singular configurations needs larger values (e.g. eps ~ lambda_max ~
   * 0.05) and loses exact tracking there. */
  double eps;
  double lambda_max;
  /* Null-space joint-rate damping gain (1/s), >= 0; 0 (default) is the paper's law. Only used by
   * cl_torque_optimal: phidd += -k_ns N N^T phidot (N: orthonormal null-space basis of J). Local
   * torque optimisation lets the null-space joint velocity grow without bound over long motions
   * (Hollerbach & Suh 1987; Maciejewski 1991); this term damps it. Because J N = 0, the task
   * constraint J phidd = b is unchanged; tau = H phidd + C is recomputed, and it is then no
   * longer the exact torque minimum. */
  double k_ns;
} cl_params;

/* Defaults: eps = 1e-3, lambda_max = 1e-2, k_ns = 0. */
cl_params cl_params_default(void);

typedef struct {
  double sigma_min;     /* smallest singular value of J */
  int dls_active;       /* 1 if the damped least-squares solution was used (sigma_min < eps) */
  double lambda2;       /* the damping lambda^2 used (0 when dls_active == 0) */
  double ns_rate_norm;  /* |N N^T phidot|, null-space joint rate (rad/s); 0 for a square task,
                           -1 if phidot was not given */
  double tau_norm;      /* |tau| */
  double task_residual; /* |J phidd - b| (round-off, or the DLS tracking error) */
  int svd_sweeps;       /* Jacobi sweeps used for sigma_min */
} cl_diag;

/* Scratch for the solvers (column-major factor storage as SUNDIALS wants it). Its content is
 * not part of the API; only its size matters. */
typedef struct {
  sunrealtype a[CL_MAX_N * CL_MAX_N];  /* LU of J / QR of J^T (n x n, padded with zero columns) */
  sunrealtype g[CL_MAX_N * CL_MAX_N];  /* Gram matrix J J^T + lambda^2 I / QR of H N */
  sunrealtype nb[CL_MAX_N * CL_MAX_N]; /* null-space basis N (column-major, n x (n - m)) */
  sunrealtype *acols[CL_MAX_N];
  sunrealtype *gcols[CL_MAX_N];
  sunrealtype beta_a[CL_MAX_N];
  sunrealtype beta_g[CL_MAX_N];
  sunrealtype wrk[CL_MAX_N];
  sunrealtype sv[CL_MAX_N];
  sunrealtype t1[CL_MAX_N];
  sunrealtype t2[CL_MAX_N];
  sunrealtype t3[CL_MAX_N];
  sunrealtype t4[CL_MAX_N];
  sunindextype piv[CL_MAX_N];
  cl_svd_workspace svd;
  double sg_u[CL_MAX_M * CL_SIGMA_BLOCK]; /* sigma.c: the subspace U, */
  double sg_z[CL_MAX_M * CL_SIGMA_BLOCK]; /*   J^-1 U or R1^-T U, */
  double sg_w[CL_MAX_N * CL_SIGMA_BLOCK]; /*   J^T U or R1 U, */
  double sg_r[CL_MAX_M * CL_SIGMA_BLOCK]; /*   the residual A U - U G, */
  double sg_x[CL_MAX_N];                  /*   a column of the inverse */
  double sg_dinv[CL_MAX_M];               /*   1 / the diagonal of U (LU) or R1 (QR) */
} cl_workspace;

/* sizeof(cl_workspace), for callers that allocate it as raw memory (ctypes). */
size_t cl_workspace_size(void);

/* Resolved acceleration control, eq. (25), square task (m = n):
 *     phidd = J^-1 b,   tau = H phidd + C,
 * with b = a_ref - bias (the task reference acceleration minus the task acceleration bias, e.g.
 * Jdot* phidot), J (n x n), H (n x n), b, C (n). The inverse is applied with SUNDIALS' dense LU
 * (partial pivoting). If sigma_min(J) < params->eps the damped least-squares solution (see
 * cl_params) is used instead, via SUNDIALS' dense Cholesky of J J^T + lambda^2 I, and
 * diag->dls_active = 1. params == NULL means cl_params_default(); diag may be NULL.
 * 1 <= n <= CL_MAX_N. Outputs phidd (n) and tau (n). */
int cl_rac_square(const double *J, const double *b, const double *H, const double *C, int n,
                  const cl_params *params, cl_workspace *ws, double *phidd, double *tau,
                  cl_diag *diag);

/* Torque-optimal redundancy resolution, eqs. (26)-(31), m task rows, n joints, m <= n:
 *     minimise |tau| = |H phidd + C|  subject to  J phidd = b.
 * Method (all factorisations by SUNDIALS' Householder QR):
 *   1. QR of J^T = Q [R1; 0]. Minimum-norm particular solution phidd_p = J# b = Q1 R1^-T b, and
 *      an orthonormal basis of the null space of J, N = Q2 (the last n - m columns of Q).
 *   2. z = argmin |H (phidd_p + N z) + C|, a least-squares problem solved by a second QR, of H N.
 *   3. phidd = phidd_p + N z, tau = H phidd + C.
 * This is eq. (31) exactly: tau = (I - H [H (I - J# J)]#) tau0 with tau0 = H J# b + C (since
 * I - J# J = N N^T and (H N N^T)# = N (H N)#), computed without forming any pseudoinverse.
 * If sigma_min(J) < params->eps, phidd_p is the damped least-squares solution (Cholesky of
 * J J^T + lambda^2 I, see cl_params) and diag->dls_active = 1; step 2 is unchanged: N is still
 * orthonormal with J N = 0 to round-off. (If J is rank deficient its null space is larger than
 * n - m; N then spans an (n - m)-dimensional part of it, the remaining near-null directions lie
 * in the span of Q1, where the damping, not the optimisation, keeps phidd small.)
 * If params->k_ns > 0, phidd += -k_ns N N^T phidot and tau = H phidd + C (see cl_params).
 * phidot (n) may be NULL when k_ns == 0 (then diag->ns_rate_norm = -1). H must be positive
 * definite on the null space of J (a real inertia is), else CL_ERR_SINGULAR.
 * params == NULL means cl_params_default(); diag may be NULL. 1 <= m <= n <= CL_MAX_N
 * (m == n is allowed: the null space is empty and the result is the eq. (25) solution).
 * Outputs phidd (n) and tau (n). */
int cl_torque_optimal(const double *J, const double *b, const double *H, const double *C,
                      const double *phidot, int m, int n, const cl_params *params,
                      cl_workspace *ws, double *phidd, double *tau, cl_diag *diag);

/* cl_rac_square and cl_torque_optimal with sigma_min tracked from call to call (see
 * cl_sigma_track; sigma may be NULL: then they are the untracked solvers). diag->svd_sweeps is 0
 * where no SVD was computed. */
int cl_rac_square_tracked(const double *J, const double *b, const double *H, const double *C,
                          int n, const cl_params *params, cl_sigma_track *sigma, cl_workspace *ws,
                          double *phidd, double *tau, cl_diag *diag);
int cl_torque_optimal_tracked(const double *J, const double *b, const double *H, const double *C,
                              const double *phidot, int m, int n, const cl_params *params,
                              cl_sigma_track *sigma, cl_workspace *ws, double *phidd, double *tau,
                              cl_diag *diag);

/* Orthonormal null-space basis N (n x (n - m), row-major: N[i * (n - m) + k]) of J (m x n,
 * m < n), the same basis cl_torque_optimal uses: the last n - m columns of Q in the QR
 * factorisation of J^T. J N = 0 and N^T N = I to round-off whatever the rank of J. */
int cl_nullspace(const double *J, int m, int n, cl_workspace *ws, double *N);

/* PD task reference, the usual resolved-acceleration feedback:
 *     a_ref = a_d + kd (v_d - v) + kp e   (n-vectors; e = x_d - x, or cl_orientation_error).
 * kp, kd >= 0. 1 <= n <= CL_MAX_M. */
int cl_pd_reference(int n, const double *a_d, const double *v_d, const double *v,
                    const double *e, double kp, double kd, double *a_ref);

#ifdef __cplusplus
}
#endif
#endif /* CONTROL_LAW_H */
