/* aba.c -- articulated-body algorithm, floating base (Featherstone, RBDA ch. 7 and 9.3).
 *
 * This is the plant's right-hand side. All spatial quantities are in world axes about r0
 * (rbd_math.h), so an articulated inertia is added to its parent WITHOUT a coordinate transform,
 * the base motion subspace is the identity, and the joint motion subspaces come straight from the
 * world joint axes of rbd_fk. Articulated inertias are packed symmetric 6x6 (21 doubles), and
 * the articulated inertia of a body after its joint (Ia = IA - U U^T / D) is never stored: it is
 * added to the parent directly, and Ia c = IA c - U (U.c) / D.
 */
#include <math.h>
#include <string.h>

#include "linalg.h"
#include "rbd.h"
#include "rbd_math.h"

int rbd_aba(const rbd_model *model, rbd_data *data, const double *u, const double *Q,
            double *udot) {
  const int nb = model->nbodies;
  double(*v)[6] = data->v;
  double(*a)[6] = data->a;
  double(*c)[6] = data->c;
  double(*pA)[6] = data->pA;
  double(*IA)[21] = data->IA;
  double(*U)[6] = data->U;
  double(*S)[6] = data->S;
  double *D = data->D;
  double L0[36], a0[6];
  int i, k;

  /* ---- pass 1: velocities, bias terms, rigid-body inertias -------------------------------- */
  for (i = 0; i < nb; ++i) {
    const rbd_inertia *in = &model->bodies[i].inertia;
    double cr[3], h[6];
    if (i == 0) {
      for (k = 0; k < 6; ++k) v[0][k] = u[k];
    } else {
      const double *vp = v[model->bodies[i].parent];
      const double qd = u[5 + i];
      double vJ[6];
      rbd_joint_S(model, data, i, S[i]);
      sp_scale(S[i], qd, vJ);
      sp_add(vp, vJ, v[i]);
      sp_crm(vp, vJ, c[i]); /* = v_i x vJ */
    }
    rbd_com_rel(data, i, cr);
    sym6_inertia(in->mass, cr, data->Iw[i], IA[i]);
    sp_inertia_apply(in->mass, cr, data->Iw[i], v[i], h);
    sp_crf(v[i], h, pA[i]);
  }
  for (k = 0; k < 6; ++k) pA[0][k] -= Q[k];

  /* ---- pass 2: articulated inertias, leaves to root --------------------------------------- */
  for (i = nb - 1; i > 0; --i) {
    const int par = model->bodies[i].parent;
    const double *restrict Ii = IA[i];
    double *restrict Ip = IA[par];
    double *restrict pp = pA[par];
    double Uv[6], IAc[6], Dinv, s;
    sym6_mulv2(Ii, S[i], c[i], Uv, IAc);
    D[i] = sp_dot(S[i], Uv);
    if (!(D[i] > 0.0) || !isfinite(D[i])) return -1;
    Dinv = 1.0 / D[i];
    data->u[i] = Q[5 + i] - sp_dot(S[i], pA[i]);
    sym6_add_rank1(Ip, Ii, Uv, Dinv); /* parent += IA - U U^T / D */
    /* parent bias += pA + Ia c + U u / D = pA + IA c + U (u - U.c) / D */
    s = (data->u[i] - sp_dot(Uv, c[i])) * Dinv;
    sp_add_bias(pp, pA[i], IAc, Uv, s);
    memcpy(U[i], Uv, sizeof Uv);
  }

  /* ---- root: IA0 a0 = -pA0 (SUNDIALS Cholesky) ------------------------------------------ */
  sym6_unpack(IA[0], L0);
  if (rbd_la_potrf(L0, 6) != 0) return -1;
  for (k = 0; k < 6; ++k) a0[k] = -pA[0][k];
  rbd_la_potrs(L0, 6, a0);
  for (k = 0; k < 6; ++k) {
    if (!isfinite(a0[k])) return -1;
    a[0][k] = a0[k];
  }

  /* ---- pass 3: accelerations, root to leaves ---------------------------------------------- */
  for (i = 1; i < nb; ++i) {
    const double *ap = a[model->bodies[i].parent];
    double *ai = a[i];
    double qdd;
    sp_add(ap, c[i], ai);
    qdd = (data->u[i] - sp_dot(U[i], ai)) / D[i];
    sp_axpy(ai, S[i], qdd);
    udot[5 + i] = qdd;
  }
  /* base: classical acceleration of the base origin = spatial acceleration + w0 x v0 */
  udot[0] = a0[0] + (u[4] * u[2] - u[5] * u[1]);
  udot[1] = a0[1] + (u[5] * u[0] - u[3] * u[2]);
  udot[2] = a0[2] + (u[3] * u[1] - u[4] * u[0]);
  udot[3] = a0[3];
  udot[4] = a0[4];
  udot[5] = a0[5];
  return 0;
}
