/* jacobian.c -- Jacobian of a point on a body and its acceleration bias Jdot*u. */
#include <string.h>

#include "rbd.h"
#include "rbd_math.h"

void rbd_point_jacobian(const rbd_model *model, const rbd_data *data, int body,
                        const double p_world[3], double *J) {
  const int nv = model->nv;
  double r[3];
  int i;
  memset(J, 0, sizeof(double) * 6 * (size_t)nv);
  /* base columns: v = v0 + w0 x (p - r0), w = w0 */
  v3_sub(p_world, data->p[0], r);
  J[0 * nv + 0] = 1.0;
  J[1 * nv + 1] = 1.0;
  J[2 * nv + 2] = 1.0;
  /* -[r]x in the linear rows of the w0 columns */
  J[0 * nv + 4] = r[2];
  J[0 * nv + 5] = -r[1];
  J[1 * nv + 3] = -r[2];
  J[1 * nv + 5] = r[0];
  J[2 * nv + 3] = r[1];
  J[2 * nv + 4] = -r[0];
  J[3 * nv + 3] = 1.0;
  J[4 * nv + 4] = 1.0;
  J[5 * nv + 5] = 1.0;
  for (i = body; i > 0; i = model->bodies[i].parent) {
    const int col = 5 + i;
    const double *k = data->axis[i];
    if (model->bodies[i].joint_type == RBD_JOINT_PRISMATIC) {
      J[0 * nv + col] = k[0];
      J[1 * nv + col] = k[1];
      J[2 * nv + col] = k[2];
    } else {
      double d[3], kd[3];
      v3_sub(p_world, data->p[i], d);
      v3_cross(k, d, kd);
      J[0 * nv + col] = kd[0];
      J[1 * nv + col] = kd[1];
      J[2 * nv + col] = kd[2];
      J[3 * nv + col] = k[0];
      J[4 * nv + col] = k[1];
      J[5 * nv + col] = k[2];
    }
  }
}

/* Spatial velocity (world axes, about r0) of body i from the public fields of rbd_fk_vel. */
static void spatial_vel(const rbd_data *data, int i, double v[6]) {
  double d[3];
  v3_sub(data->p[0], data->p[i], d); /* r0 - p_i */
  v3_copy(data->v_org[i], v);
  v3_cross_add(data->w[i], d, v);
  v3_copy(data->w[i], v + 3);
}

void rbd_point_bias_acc(const rbd_model *model, rbd_data *data, int body,
                        const double p_world[3], double bias[6]) {
  double a[6], vb[6], r[3], vp[3], t[6];
  int i;
  (void)model;
  /* spatial acceleration of the body at udot = 0: base a0 = (-w0 x v0, 0), and each joint adds
   * c_i = v_i x (S_i qd_i) = v_parent x v_i (all about r0). */
  v3_cross(data->v_org[0], data->w[0], a); /* -w0 x v0 = v0 x w0 */
  a[3] = a[4] = a[5] = 0.0;
  for (i = body; i > 0; i = model->bodies[i].parent) {
    double vi[6], vpar[6];
    spatial_vel(data, i, vi);
    spatial_vel(data, model->bodies[i].parent, vpar);
    sp_crm(vpar, vi, t);
    a[0] += t[0];
    a[1] += t[1];
    a[2] += t[2];
    a[3] += t[3];
    a[4] += t[4];
    a[5] += t[5];
  }
  /* classical acceleration of the point: a_lin + alpha x r + w x v_point, r = p - r0 */
  spatial_vel(data, body, vb);
  v3_sub(p_world, data->p[0], r);
  v3_copy(vb, vp);
  v3_cross_add(vb + 3, r, vp);
  v3_copy(a, bias);
  v3_cross_add(a + 3, r, bias);
  v3_cross_add(vb + 3, vp, bias);
  v3_copy(a + 3, bias + 3);
}
