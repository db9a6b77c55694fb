/* momentum.c -- centre of mass, linear and angular momentum (eqs. 9-10), kinetic energy. */
#include "rbd.h"
#include "rbd_math.h"

void rbd_com(const rbd_model *model, const rbd_data *data, double r_g[3]) {
  double m = 0.0, s[3] = {0.0, 0.0, 0.0};
  int i;
  /* accumulate relative to the base origin for accuracy far from the inertial origin */
  for (i = 0; i < model->nbodies; ++i) {
    const double mi = model->bodies[i].inertia.mass;
    double c[3];
    rbd_com_rel(data, i, c);
    m += mi;
    s[0] += mi * c[0];
    s[1] += mi * c[1];
    s[2] += mi * c[2];
  }
  if (m > 0.0) {
    r_g[0] = data->p[0][0] + s[0] / m;
    r_g[1] = data->p[0][1] + s[1] / m;
    r_g[2] = data->p[0][2] + s[2] / m;
  } else {
    v3_copy(data->p[0], r_g);
  }
}

void rbd_momentum(const rbd_model *model, const rbd_data *data, double P[3], double L[3]) {
  int i;
  P[0] = P[1] = P[2] = 0.0;
  L[0] = L[1] = L[2] = 0.0;
  for (i = 0; i < model->nbodies; ++i) {
    const double mi = model->bodies[i].inertia.mass;
    double pi[3], t[3];
    v3_scale(mi, data->v_com[i], pi);
    v3_add(P, pi, P);
    m3_vec(data->Iw[i], data->w[i], t); /* I_i w_i */
    v3_add(L, t, L);
    v3_cross_add(data->com[i], pi, L); /* r_i x m_i rdot_i */
  }
}

double rbd_kinetic_energy(const rbd_model *model, const rbd_data *data) {
  double T = 0.0;
  int i;
  for (i = 0; i < model->nbodies; ++i) {
    double t[3];
    m3_vec(data->Iw[i], data->w[i], t);
    T += model->bodies[i].inertia.mass * v3_dot(data->v_com[i], data->v_com[i]) +
         v3_dot(data->w[i], t);
  }
  return 0.5 * T;
}
