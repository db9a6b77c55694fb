/*
 * linalg.h -- thin wrappers around SUNDIALS' dense LU / Cholesky / QR routines
 * (sundials/sundials_dense.h, SUNDlsMat_dense*), for the core and for the controllers.
 *
 * SUNDIALS works on column-pointer arrays (a[j] = column j). The factorization wrappers here take
 * one contiguous COLUMN-MAJOR block of n*n (or m*n) doubles, A[r + c * ld] with ld = the number of
 * rows, and build the column pointers on the stack. (For a symmetric matrix row- and column-major
 * storage coincide.) Sizes are limited to RBD_LA_MAX (the pointer arrays are fixed-size); larger
 * requests return -2. No allocation, no global state.
 *
 * The row-major convenience solvers at the end copy their input into a caller-provided work array.
 */
#ifndef RBD_LINALG_H
#define RBD_LINALG_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RBD_LA_MAX 128

/* Cholesky A = L L^T of an n x n symmetric positive definite matrix in column-major storage a
 * (only the lower triangle is read; it is overwritten by L). Returns 0, -1 if A is not positive
 * definite, -2 if n is out of range. */
int rbd_la_potrf(double *a, int n);
/* Solve A x = b in place (b: n) with the factor from rbd_la_potrf. */
void rbd_la_potrs(const double *a, int n, double *b);

/* LU with partial pivoting of an n x n column-major matrix a, in place; piv: n ints.
 * Returns 0, -1 if A is singular (exact zero pivot), -2 if n is out of range. */
int rbd_la_getrf(double *a, int n, int *piv);
/* Solve A x = b in place with the factors from rbd_la_getrf. */
void rbd_la_getrs(const double *a, int n, const int *piv, double *b);

/* Householder QR A = Q R of an m x n (m >= n) column-major matrix a, in place; beta: n doubles.
 * Returns 0, or -2 if the sizes are out of range. */
int rbd_la_geqrf(double *a, int m, int n, double *beta);
/* w (m) = Q v (v: n), Q the m x n thin factor from rbd_la_geqrf (SUNDIALS' ORMQR). */
int rbd_la_ormqr(const double *a, int m, int n, const double *beta, const double *v, double *w);
/* b (m) <- Q^T b, the full m x m orthogonal Q of rbd_la_geqrf applied transposed (the reflectors
 * are applied in forward order; SUNDIALS provides only Q v). */
void rbd_la_qtmul(const double *a, int m, int n, const double *beta, double *b);

/* ---- row-major convenience solvers --------------------------------------------------------- */

/* Solve A X = B for a symmetric positive definite n x n A (row-major) and an n x nrhs B
 * (row-major, overwritten by X). work: n*n doubles. Returns 0, -1 if not positive definite. */
int rbd_la_solve_spd(int n, const double *A, int nrhs, double *B, double *work);
/* Solve A X = B for a general square A by LU (same layout as rbd_la_solve_spd). work: n*n doubles.
 * Returns 0, -1 if singular. */
int rbd_la_solve_lu(int n, const double *A, int nrhs, double *B, double *work);
/* Least-squares solution x (n) of min |A x - b| for a full-column-rank m x n A (row-major, m >= n)
 * by QR. b: m (not modified). work: m*n + 2*m + n doubles. Returns 0, -1 if R has a zero diagonal
 * element (rank deficient), -2 on bad sizes. */
int rbd_la_lstsq(int m, int n, const double *A, const double *b, double *x, double *work);

#ifdef __cplusplus
}
#endif
#endif /* RBD_LINALG_H */
