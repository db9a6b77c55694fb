/* gjm.c -- the paper's quantities: elimination of the free-floating base, H* and C* of eq. (23)
 * (SpaceDyn's calc_gh), the Generalized Jacobian Matrix J* of eq. (22) (calc_gj), its dynamically
 * consistent acceleration bias, and the base angular-velocity task J_omega of eq. (19). */
#include <string.h>

#include "linalg.h"
#include "rbd.h"

int rbd_base_elim_compute(const rbd_model *model, const double *M, const double *c,
                          rbd_base_elim *elim) {
  const int nv = model->nv;
  const int n = model->ndof;
  double L[36], b[6];
  int r, j;
  elim->ndof = n;
  for (r = 0; r < 6; ++r)
    for (j = 0; j < 6; ++j) L[r + 6 * j] = M[r * nv + j]; /* column-major Mbb */
  if (rbd_la_potrf(L, 6) != 0) {
    memset(elim->X, 0, sizeof elim->X);
    memset(elim->y, 0, sizeof elim->y);
    return -1;
  }
  for (j = 0; j < n; ++j) {
    for (r = 0; r < 6; ++r) b[r] = M[r * nv + 6 + j];
    rbd_la_potrs(L, 6, b);
    for (r = 0; r < 6; ++r) elim->X[r * n + j] = b[r];
  }
  for (r = 0; r < 6; ++r) b[r] = c ? c[r] : 0.0;
  rbd_la_potrs(L, 6, b);
  for (r = 0; r < 6; ++r) elim->y[r] = b[r];
  return 0;
}

void rbd_calc_gh(const rbd_model *model, const double *M, const double *c,
                 const rbd_base_elim *elim, double *Hstar, double *Cstar) {
  const int nv = model->nv;
  const int n = model->ndof;
  int i, j, k;
  if (Hstar) {
    /* H* = Mmm - Mmb X is symmetric (Mmb Mbb^-1 Mbm): compute the upper triangle, mirror it */
    for (i = 0; i < n; ++i) {
      const double *Mi = M + (size_t)(6 + i) * (size_t)nv;
      for (j = i; j < n; ++j) {
        double s = Mi[6 + j];
        for (k = 0; k < 6; ++k) s -= Mi[k] * elim->X[k * n + j];
        Hstar[i * n + j] = s;
        Hstar[j * n + i] = s;
      }
    }
  }
  if (Cstar) {
    for (i = 0; i < n; ++i) {
      const double *Mi = M + (size_t)(6 + i) * (size_t)nv;
      double s = c ? c[6 + i] : 0.0;
      for (k = 0; k < 6; ++k) s -= Mi[k] * elim->y[k];
      Cstar[i] = s;
    }
  }
}

void rbd_calc_gj(const rbd_model *model, const rbd_base_elim *elim, const double *J,
                 double *Jstar) {
  const int nv = model->nv;
  const int n = model->ndof;
  int r, j, k;
  for (r = 0; r < 6; ++r) {
    const double *Jr = J + r * nv;
    for (j = 0; j < n; ++j) {
      double s = Jr[6 + j];
      for (k = 0; k < 6; ++k) s -= Jr[k] * elim->X[k * n + j];
      Jstar[r * n + j] = s;
    }
  }
}

void rbd_calc_gj_bias(const rbd_model *model, const rbd_base_elim *elim, const double *J,
                      const double Jdotu[6], double bias[6]) {
  const int nv = model->nv;
  int r, k;
  for (r = 0; r < 6; ++r) {
    double s = Jdotu[r];
    for (k = 0; k < 6; ++k) s -= J[r * nv + k] * elim->y[k];
    bias[r] = s;
  }
}

void rbd_calc_jw(const rbd_model *model, const rbd_base_elim *elim, double *Jw, double bias[3]) {
  const int n = model->ndof;
  int r, j;
  if (Jw)
    for (r = 0; r < 3; ++r)
      for (j = 0; j < n; ++j) Jw[r * n + j] = -elim->X[(3 + r) * n + j];
  if (bias)
    for (r = 0; r < 3; ++r) bias[r] = -elim->y[3 + r];
}
