/* test_dynamics.c -- consistency of the core's algorithms with each other and with conservation
 * laws: M symmetric positive definite, ABA vs CRBA + RNEA, momentum and energy rates along the
 * exact flow (central differences, no integration), Jacobians and biases vs finite differences,
 * the base elimination / GJM identities, payload attachment, rotation helpers, degenerate models. */
#include <stdlib.h>

#include "linalg.h"
#include "rbd.h"
#include "test_harness.h"

#define NV_MAX RBD_MAX_NV

static rbd_model g_ref, g_pay, g_gen, g_tmp;
static rbd_data g_d, g_d2;

typedef struct {
  double r0[3], quat[4], phi[RBD_MAX_DOF], u[NV_MAX];
} state;

static void random_state(test_rng *rng, const rbd_model *m, state *s, double vscale) {
  int k;
  for (k = 0; k < 3; ++k) s->r0[k] = rng_range(rng, -2.0, 2.0);
  rng_unit_quat(rng, s->quat);
  for (k = 0; k < m->ndof; ++k) s->phi[k] = rng_range(rng, -3.14159, 3.14159);
  for (k = 0; k < m->nv; ++k) s->u[k] = vscale * rng_range(rng, -1.0, 1.0);
}

static void qmul(const double a[4], const double b[4], double out[4]) {
  out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

/* s + h * (velocity), u + h * udot: the first-order step whose symmetric error cancels in central
 * differences. The base rotates with the world-frame angular velocity: R(h) = exp(h [w0]) R. */
static void shift(const rbd_model *m, const state *s, const double *udot, double h, state *out) {
  double e[4], th, n;
  int k;
  *out = *s;
  for (k = 0; k < 3; ++k) out->r0[k] = s->r0[k] + h * s->u[k];
  n = sqrt(s->u[3] * s->u[3] + s->u[4] * s->u[4] + s->u[5] * s->u[5]);
  th = h * n;
  e[0] = cos(0.5 * th);
  for (k = 0; k < 3; ++k) e[1 + k] = n > 0 ? sin(0.5 * th) * s->u[3 + k] / n : 0.0;
  qmul(e, s->quat, out->quat);
  for (k = 0; k < m->ndof; ++k) out->phi[k] = s->phi[k] + h * s->u[6 + k];
  if (udot)
    for (k = 0; k < m->nv; ++k) out->u[k] = s->u[k] + h * udot[k];
}

static void eval(const rbd_model *m, rbd_data *d, const state *s) {
  rbd_fk(m, d, s->r0, s->quat, s->phi);
  rbd_fk_vel(m, d, s->u);
}

static void matvec(const double *A, int rows, int cols, const double *x, double *y) {
  int r, c;
  for (r = 0; r < rows; ++r) {
    double t = 0.0;
    for (c = 0; c < cols; ++c) t += A[r * cols + c] * x[c];
    y[r] = t;
  }
}

static double g_max_aba_err, g_max_rate_err;

static void check_model_dynamics(const char *name, const rbd_model *m, unsigned seed, int nstates) {
  test_rng rng;
  int it;
  rng.s = seed;
  for (it = 0; it < nstates; ++it) {
    static double M[NV_MAX * NV_MAX], L[NV_MAX * NV_MAX];
    double c[NV_MAX], Q[NV_MAX], udot[NV_MAX], Mu[NV_MAX], r[NV_MAX], Q2[NV_MAX];
    double P[3], Lm[3], T, err;
    state s;
    const int nv = m->nv;
    int i, j, ret;
    random_state(&rng, m, &s, 1.0);
    eval(m, &g_d, &s);
    rbd_crba(m, &g_d, M);

    /* symmetric and positive definite */
    for (i = 0; i < nv; ++i)
      for (j = 0; j < i; ++j) CHECK_MSG(M[i * nv + j] == M[j * nv + i], "%s: M not symmetric at %d,%d", name, i, j);
    memcpy(L, M, sizeof(double) * (size_t)(nv * nv));
    CHECK_MSG(rbd_la_potrf(L, nv) == 0, "%s: M not positive definite", name);

    /* kinetic energy and momentum from M */
    matvec(M, nv, nv, s.u, Mu);
    T = rbd_kinetic_energy(m, &g_d);
    {
      double uMu = 0.0;
      for (i = 0; i < nv; ++i) uMu += s.u[i] * Mu[i];
      CHECK_MSG(fabs(T - 0.5 * uMu) <= 1e-12 * (fabs(T) + 1.0), "%s: T %.17g vs u'Mu/2 %.17g", name, T, 0.5 * uMu);
    }
    rbd_momentum(m, &g_d, P, Lm);
    {
      /* base rows of M u: P and the angular momentum about r0; L_O = L_r0 + r0 x P */
      double LO[3];
      LO[0] = Mu[3] + s.r0[1] * Mu[2] - s.r0[2] * Mu[1];
      LO[1] = Mu[4] + s.r0[2] * Mu[0] - s.r0[0] * Mu[2];
      LO[2] = Mu[5] + s.r0[0] * Mu[1] - s.r0[1] * Mu[0];
      CHECK_MSG(rel_err(P, Mu, 3) < 1e-12, "%s: P vs (M u)_v", name);
      CHECK_MSG(rel_err(Lm, LO, 3) < 1e-12, "%s: L vs (M u)_w + r0 x P", name);
    }

    /* ABA against CRBA + RNEA */
    for (i = 0; i < nv; ++i) Q[i] = 20.0 * rng_range(&rng, -1.0, 1.0);
    rbd_rnea(m, &g_d, s.u, NULL, c);
    ret = rbd_aba(m, &g_d, s.u, Q, udot);
    CHECK_MSG(ret == 0, "%s: aba failed", name);
    matvec(M, nv, nv, udot, r);
    for (i = 0; i < nv; ++i) r[i] += c[i];
    err = rel_err(r, Q, nv);
    if (err > g_max_aba_err) g_max_aba_err = err;
    CHECK_MSG(err < 1e-10, "%s: M udot + c vs Q: %.3g", name, err);
    rbd_rnea(m, &g_d, s.u, udot, Q2);
    CHECK_MSG(rel_err(Q2, Q, nv) < 1e-10, "%s: rnea(aba(Q)) vs Q: %.3g", name, rel_err(Q2, Q, nv));
  }
}

/* With no external base wrench, momentum (about the inertial origin) is conserved and the kinetic
 * energy changes at the rate of the joint power tau . phidot: central differences along the exact
 * flow udot = ABA(u, tau). */
static void check_conservation(const char *name, const rbd_model *m, unsigned seed, int nstates) {
  test_rng rng;
  int it;
  rng.s = seed;
  for (it = 0; it < nstates; ++it) {
    double Q[NV_MAX], udot[NV_MAX], Pp[3], Lp[3], Pm[3], Lm[3], P0[3], L0[3], dP[3], dL[3];
    double Tp, Tm, power = 0.0, h = 1e-5, scaleP, scaleL;
    state s, sp, sm;
    int i;
    random_state(&rng, m, &s, 1.0);
    eval(m, &g_d, &s);
    for (i = 0; i < 6; ++i) Q[i] = 0.0;
    for (i = 6; i < m->nv; ++i) Q[i] = 20.0 * rng_range(&rng, -1.0, 1.0);
    CHECK_MSG(rbd_aba(m, &g_d, s.u, Q, udot) == 0, "%s: aba", name);
    for (i = 6; i < m->nv; ++i) power += Q[i] * s.u[i];
    rbd_momentum(m, &g_d, P0, L0);
    shift(m, &s, udot, h, &sp);
    shift(m, &s, udot, -h, &sm);
    eval(m, &g_d, &sp);
    rbd_momentum(m, &g_d, Pp, Lp);
    Tp = rbd_kinetic_energy(m, &g_d);
    eval(m, &g_d, &sm);
    rbd_momentum(m, &g_d, Pm, Lm);
    Tm = rbd_kinetic_energy(m, &g_d);
    for (i = 0; i < 3; ++i) {
      dP[i] = (Pp[i] - Pm[i]) / (2 * h);
      dL[i] = (Lp[i] - Lm[i]) / (2 * h);
    }
    /* scale: momentum rates that a unit of the neglected (non-conserving) terms would produce */
    scaleP = vec_norm(P0, 3) + rbd_model_total_mass(m);
    scaleL = vec_norm(L0, 3) + rbd_model_total_mass(m);
    CHECK_MSG(vec_norm(dP, 3) < 1e-6 * scaleP, "%s: dP/dt = %.3g (scale %.3g)", name, vec_norm(dP, 3), scaleP);
    CHECK_MSG(vec_norm(dL, 3) < 1e-6 * scaleL, "%s: dL/dt = %.3g (scale %.3g)", name, vec_norm(dL, 3), scaleL);
    if (vec_norm(dL, 3) / scaleL > g_max_rate_err) g_max_rate_err = vec_norm(dL, 3) / scaleL;
    CHECK_MSG(fabs((Tp - Tm) / (2 * h) - power) < 1e-6 * (fabs(power) + 1.0), "%s: dT/dt %.10g vs power %.10g", name,
              (Tp - Tm) / (2 * h), power);
  }
}

/* rotation difference vee(log(Ra Rb^T)) for nearby rotations */
static void rot_diff(const double Ra[9], const double Rb[9], double w[3]) {
  double D[9];
  int r, c, k;
  for (r = 0; r < 3; ++r)
    for (c = 0; c < 3; ++c) {
      D[3 * r + c] = 0.0;
      for (k = 0; k < 3; ++k) D[3 * r + c] += Ra[3 * r + k] * Rb[3 * c + k];
    }
  w[0] = 0.5 * (D[7] - D[5]);
  w[1] = 0.5 * (D[2] - D[6]);
  w[2] = 0.5 * (D[3] - D[1]);
}

static void check_jacobians(const char *name, const rbd_model *m, const char *const *frames, int nf, unsigned seed,
                            int nstates) {
  test_rng rng;
  int it, fi;
  rng.s = seed;
  for (it = 0; it < nstates; ++it) {
    state s, sp, sm;
    double udot[NV_MAX];
    int i;
    random_state(&rng, m, &s, 1.0);
    for (i = 0; i < m->nv; ++i) udot[i] = rng_range(&rng, -1.0, 1.0);
    for (fi = 0; fi < nf; ++fi) {
      const int f = rbd_model_find_frame(m, frames[fi]);
      const int body = f >= 0 ? m->frames[f].body : 0;
      static double J[6 * NV_MAX], Jp[6 * NV_MAX], Jm[6 * NV_MAX];
      double R[9], p[3], Rp[9], pp[3], Rm[9], pm[3], Ju[6], fd[6], bias[6], acc[6], vp[6], vm[6], w[3];
      const double h = 1e-5;
      CHECK_MSG(f >= 0, "%s: frame %s", name, frames[fi]);
      if (f < 0) continue;
      eval(m, &g_d, &s);
      rbd_frame_pose(m, &g_d, f, R, p);
      rbd_point_jacobian(m, &g_d, body, p, J);
      rbd_point_bias_acc(m, &g_d, body, p, bias);
      matvec(J, 6, m->nv, s.u, Ju);
      /* the body's own velocity fields agree with the Jacobian */
      {
        double v_pt[3], d[3];
        d[0] = p[0] - g_d.p[body][0];
        d[1] = p[1] - g_d.p[body][1];
        d[2] = p[2] - g_d.p[body][2];
        v_pt[0] = g_d.v_org[body][0] + g_d.w[body][1] * d[2] - g_d.w[body][2] * d[1];
        v_pt[1] = g_d.v_org[body][1] + g_d.w[body][2] * d[0] - g_d.w[body][0] * d[2];
        v_pt[2] = g_d.v_org[body][2] + g_d.w[body][0] * d[1] - g_d.w[body][1] * d[0];
        CHECK_MSG(rel_err(Ju, v_pt, 3) < 1e-12, "%s %s: J u vs fk_vel point velocity", name, frames[fi]);
        CHECK_MSG(rel_err(Ju + 3, g_d.w[body], 3) < 1e-12, "%s %s: J u vs fk_vel w", name, frames[fi]);
      }
      /* velocity: central difference of the pose */
      shift(m, &s, NULL, h, &sp);
      shift(m, &s, NULL, -h, &sm);
      eval(m, &g_d2, &sp);
      rbd_frame_pose(m, &g_d2, f, Rp, pp);
      eval(m, &g_d2, &sm);
      rbd_frame_pose(m, &g_d2, f, Rm, pm);
      for (i = 0; i < 3; ++i) fd[i] = (pp[i] - pm[i]) / (2 * h);
      rot_diff(Rp, Rm, w);
      for (i = 0; i < 3; ++i) fd[3 + i] = w[i] / (2 * h);
      CHECK_MSG(rel_err(Ju, fd, 6) < 1e-7, "%s %s: J u vs d/dt pose: %.3g", name, frames[fi], rel_err(Ju, fd, 6));
      /* acceleration: d/dt (J u) = J udot + Jdot u, central difference along (q, u) + h (qdot, udot) */
      shift(m, &s, udot, h, &sp);
      shift(m, &s, udot, -h, &sm);
      eval(m, &g_d2, &sp);
      rbd_frame_pose(m, &g_d2, f, Rp, pp);
      rbd_point_jacobian(m, &g_d2, body, pp, Jp);
      matvec(Jp, 6, m->nv, sp.u, vp);
      eval(m, &g_d2, &sm);
      rbd_frame_pose(m, &g_d2, f, Rm, pm);
      rbd_point_jacobian(m, &g_d2, body, pm, Jm);
      matvec(Jm, 6, m->nv, sm.u, vm);
      matvec(J, 6, m->nv, udot, acc);
      for (i = 0; i < 6; ++i) {
        acc[i] += bias[i];
        fd[i] = (vp[i] - vm[i]) / (2 * h);
      }
      CHECK_MSG(rel_err(acc, fd, 6) < 1e-7, "%s %s: J udot + bias vs d/dt (J u): %.3g", name, frames[fi],
                rel_err(acc, fd, 6));
    }
  }
}

/* The paper's quantities: zero momentum, GJM hand velocity, H* and C* vs ABA. */
static void check_gjm(const char *name, const rbd_model *m, const char *frame, unsigned seed, int nstates) {
  test_rng rng;
  int it;
  rng.s = seed;
  for (it = 0; it < nstates; ++it) {
    static double M[NV_MAX * NV_MAX], J[6 * NV_MAX], Js[6 * RBD_MAX_DOF], H[RBD_MAX_DOF * RBD_MAX_DOF];
    static rbd_base_elim elim;
    double c[NV_MAX], C[RBD_MAX_DOF], P[3], L[3], Ju[6], Jsq[6], Q[NV_MAX], udot[NV_MAX], phidd[RBD_MAX_DOF];
    double Jw[3 * RBD_MAX_DOF], bw[3], R[9], p[3];
    const int n = m->ndof, nv = m->nv;
    state s;
    int i, j, k, f;
    random_state(&rng, m, &s, 1.0);
    eval(m, &g_d, &s);
    rbd_crba(m, &g_d, M);
    rbd_rnea(m, &g_d, s.u, NULL, c);
    CHECK_MSG(rbd_base_elim_compute(m, M, c, &elim) == 0, "%s: base elim", name);
    /* zero-momentum base velocity */
    for (i = 0; i < 6; ++i) {
      s.u[i] = 0.0;
      for (j = 0; j < n; ++j) s.u[i] -= elim.X[i * n + j] * s.u[6 + j];
    }
    eval(m, &g_d, &s);
    rbd_momentum(m, &g_d, P, L);
    CHECK_MSG(vec_norm(P, 3) < 1e-11 * rbd_model_total_mass(m) && vec_norm(L, 3) < 1e-11 * rbd_model_total_mass(m),
              "%s: zero momentum: |P| %.3g |L| %.3g", name, vec_norm(P, 3), vec_norm(L, 3));
    /* GJM hand velocity */
    f = rbd_model_find_frame(m, frame);
    CHECK_MSG(f >= 0, "%s: frame %s", name, frame);
    if (f < 0) return;
    rbd_frame_pose(m, &g_d, f, R, p);
    rbd_point_jacobian(m, &g_d, m->frames[f].body, p, J);
    rbd_calc_gj(m, &elim, J, Js);
    matvec(J, 6, nv, s.u, Ju);
    matvec(Js, 6, n, s.u + 6, Jsq);
    CHECK_MSG(rel_err(Jsq, Ju, 6) < 1e-11, "%s: J* phidot vs hand velocity", name);
    rbd_calc_jw(m, &elim, Jw, bw);
    matvec(Jw, 3, n, s.u + 6, Jsq);
    CHECK_MSG(rel_err(Jsq, s.u + 3, 3) < 1e-11, "%s: J_omega phidot vs w0", name);
    /* tau = H* phiddot + C* reproduces phiddot through ABA with zero base wrench */
    rbd_crba(m, &g_d, M);
    rbd_rnea(m, &g_d, s.u, NULL, c);
    CHECK_MSG(rbd_base_elim_compute(m, M, c, &elim) == 0, "%s: base elim", name);
    rbd_calc_gh(m, M, c, &elim, H, C);
    for (j = 0; j < n; ++j) phidd[j] = rng_range(&rng, -1.0, 1.0);
    for (i = 0; i < 6; ++i) Q[i] = 0.0;
    for (i = 0; i < n; ++i) {
      Q[6 + i] = C[i];
      for (j = 0; j < n; ++j) Q[6 + i] += H[i * n + j] * phidd[j];
      for (j = 0; j < i; ++j) CHECK_MSG(H[i * n + j] == H[j * n + i], "%s: H* symmetric", name);
    }
    CHECK_MSG(rbd_aba(m, &g_d, s.u, Q, udot) == 0, "%s: aba", name);
    CHECK_MSG(rel_err(udot + 6, phidd, n) < 1e-9, "%s: ABA(H* phiddot + C*) vs phiddot: %.3g", name,
              rel_err(udot + 6, phidd, n));
    for (k = 0; k < 6; ++k) {
      double ub = -elim.y[k];
      for (j = 0; j < n; ++j) ub -= elim.X[k * n + j] * phidd[j];
      CHECK_CLOSE(udot[k], ub, 1e-9 * (fabs(ub) + 1.0)); /* base acceleration -(X phiddot + y) */
    }
    /* GJM bias: hand acceleration = J* phiddot + bias */
    {
      double Jdu[6], gb[6], acc[6], acc2[6];
      rbd_fk_vel(m, &g_d, s.u);
      rbd_frame_pose(m, &g_d, f, R, p);
      rbd_point_jacobian(m, &g_d, m->frames[f].body, p, J);
      rbd_point_bias_acc(m, &g_d, m->frames[f].body, p, Jdu);
      rbd_calc_gj(m, &elim, J, Js);
      rbd_calc_gj_bias(m, &elim, J, Jdu, gb);
      matvec(Js, 6, n, phidd, acc);
      for (i = 0; i < 6; ++i) acc[i] += gb[i];
      matvec(J, 6, nv, udot, acc2);
      for (i = 0; i < 6; ++i) acc2[i] += Jdu[i];
      CHECK_MSG(rel_err(acc, acc2, 6) < 1e-9, "%s: J* phiddot + bias vs J udot + Jdot u", name);
      rbd_calc_jw(m, &elim, Jw, bw);
      matvec(Jw, 3, n, phidd, acc);
      for (i = 0; i < 3; ++i) acc[i] += bw[i];
      CHECK_MSG(rel_err(acc, udot + 3, 3) < 1e-9, "%s: J_omega phiddot + bias vs w0dot", name);
    }
  }
}

/* The payload API is the same as merging a link through a fixed joint in the URDF. */
static void test_payload(void) {
  static char buf[65536];
  static double M1[NV_MAX * NV_MAX], M2[NV_MAX * NV_MAX];
  char err[512];
  FILE *f = fopen(RBD_TEST_URDF, "rb");
  size_t n;
  char *end;
  test_rng rng;
  state s;
  int ret, b;
  CHECK_MSG(f != NULL, "open reference");
  if (!f) return;
  n = fread(buf, 1, sizeof buf - 4096, f);
  fclose(f);
  buf[n] = '\0';
  end = strstr(buf, "</robot>");
  CHECK_MSG(end != NULL, "</robot>");
  if (!end) return;
  /* box: mass 20, rotated by rpy (0.3, -0.2, 0.5), centre 0.35 m ahead of arm1_link6's frame */
  snprintf(end, sizeof buf - (size_t)(end - buf),
           "<joint name='grasp' type='fixed'><parent link='arm1_link6'/><child link='target'/>"
           "<origin xyz='0.35 0.02 -0.01' rpy='0.3 -0.2 0.5'/></joint>"
           "<link name='target'><inertial><mass value='20'/><inertia ixx='%.17g' ixy='0' ixz='0' iyy='%.17g' "
           "iyz='0' izz='%.17g'/></inertial></link></robot>",
           20.0 * (0.36 + 0.16) / 12.0, 20.0 * (0.09 + 0.16) / 12.0, 20.0 * (0.09 + 0.36) / 12.0);
  ret = rbd_model_parse_urdf(&g_tmp, buf, err, sizeof err);
  CHECK_MSG(ret == 0, "reference + target: %s", err);
  if (ret) return;
  b = rbd_model_find_joint(&g_pay, "arm1_joint6");
  CHECK_EQ_INT(b, 6); /* arm1_joint6 body */
  CHECK_CLOSE(rbd_model_total_mass(&g_pay), 599.0, 1e-12);
  rng.s = 99;
  random_state(&rng, &g_pay, &s, 1.0);
  eval(&g_tmp, &g_d, &s);
  rbd_crba(&g_tmp, &g_d, M1);
  eval(&g_pay, &g_d, &s);
  rbd_crba(&g_pay, &g_d, M2);
  CHECK_MSG(rel_err(M2, M1, g_pay.nv * g_pay.nv) < 1e-13, "payload API vs URDF fixed link: %.3g",
            rel_err(M2, M1, g_pay.nv * g_pay.nv));
}

static void test_quaternion_round_trip(void) {
  test_rng rng;
  int it, k;
  rng.s = 7;
  for (it = 0; it < 200; ++it) {
    double q[4], R[9], q2[4], R2[9], dot = 0.0;
    rng_unit_quat(&rng, q);
    if (it % 4 == 1) { /* near 180 degrees about a random axis */
      q[0] = 1e-9 * rng_range(&rng, -1, 1);
    }
    if (it % 4 == 2) { q[0] = 1.0; q[1] = q[2] = q[3] = 1e-9 * rng_range(&rng, -1, 1); }
    rbd_quat_to_R(q, R);
    {
      double s = 0.0;
      for (k = 0; k < 4; ++k) s += q[k] * q[k];
      for (k = 0; k < 4; ++k) q[k] /= sqrt(s);
    }
    rbd_R_to_quat(R, q2);
    rbd_quat_to_R(q2, R2);
    for (k = 0; k < 4; ++k) dot += q[k] * q2[k];
    CHECK_MSG(fabs(fabs(dot) - 1.0) < 1e-14, "quaternion round trip %d: |q.q2| = %.17g", it, dot);
    CHECK_CMP(q2[0], >=, 0.0);
    CHECK_REL(R2, R, 9, 1e-14);
  }
}

/* rpy = Rz(yaw) Ry(pitch) Rx(roll) */
static void test_rpy_composition(void) {
  double R[9], Rx[9], Ry[9], Rz[9], T[9], E[9];
  int r, c;
  rbd_rpy_to_R(0.4, 0.0, 0.0, Rx);
  rbd_rpy_to_R(0.0, -0.7, 0.0, Ry);
  rbd_rpy_to_R(0.0, 0.0, 1.1, Rz);
  rbd_rpy_to_R(0.4, -0.7, 1.1, R);
  for (r = 0; r < 3; ++r)
    for (c = 0; c < 3; ++c) T[3 * r + c] = Ry[3 * r] * Rx[c] + Ry[3 * r + 1] * Rx[3 + c] + Ry[3 * r + 2] * Rx[6 + c];
  for (r = 0; r < 3; ++r)
    for (c = 0; c < 3; ++c) E[3 * r + c] = Rz[3 * r] * T[c] + Rz[3 * r + 1] * T[3 + c] + Rz[3 * r + 2] * T[6 + c];
  CHECK_REL(R, E, 9, 1e-15);
  CHECK_CLOSE(Rx[7], sin(0.4), 1e-16);
  CHECK_CLOSE(Rz[3], sin(1.1), 1e-16);
  CHECK_CLOSE(Ry[2], sin(-0.7), 1e-16);
}

/* inertia helpers: parallel axis theorem by hand */
static void test_inertia_helpers(void) {
  rbd_inertia a, b, s;
  const double size[3] = {1.0, 2.0, 3.0};
  rbd_inertia_box(12.0, size, &a);
  CHECK_CLOSE(a.I[0], 13.0, 1e-14);
  CHECK_CLOSE(a.I[4], 10.0, 1e-14);
  CHECK_CLOSE(a.I[8], 5.0, 1e-14);
  b = a;
  a.com[0] = 1.0;
  b.com[0] = -1.0;
  rbd_inertia_add(&a, &b, &s);
  CHECK_CLOSE(s.mass, 24.0, 0);
  CHECK_CLOSE(s.com[0], 0.0, 0);
  CHECK_CLOSE(s.I[0], 26.0, 1e-13);
  CHECK_CLOSE(s.I[4], 20.0 + 24.0, 1e-13);
  CHECK_CLOSE(s.I[8], 10.0 + 24.0, 1e-13);
}

/* A massless jointed leaf: the URDF reader refuses it; made by hand (zeroing the inertia of a
 * parsed model), ABA reports it instead of dividing by zero. */
static void test_degenerate(void) {
  const char *xml =
      "<robot name='d'><link name='base'><inertial><mass value='10'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' "
      "iyz='0' izz='1'/></inertial></link>"
      "<joint name='j' type='revolute'><parent link='base'/><child link='ghost'/><axis xyz='0 0 1'/></joint>"
      "<link name='ghost'%s</robot>";
  const char *leaf = "><inertial><mass value='1'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' "
                     "izz='1'/></inertial></link>";
  char err[256], doc[1024];
  double u[7] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7}, Q[7] = {0, 0, 0, 0, 0, 0, 1}, udot[7];
  const double r0[3] = {0, 0, 0}, q0[4] = {1, 0, 0, 0}, phi[1] = {0.3};
  int ret;
  snprintf(doc, sizeof doc, xml, "/>");
  ret = rbd_model_parse_urdf(&g_tmp, doc, err, sizeof err);
  CHECK_MSG(ret == RBD_ERR_URDF && strstr(err, "'ghost'") && strstr(err, "non-positive mass"),
            "a massless jointed leaf is refused: %s", err);
  snprintf(doc, sizeof doc, xml, leaf);
  ret = rbd_model_parse_urdf(&g_tmp, doc, err, sizeof err);
  CHECK_MSG(ret == 0, "with a mass it parses: %s", err);
  if (ret) return;
  memset(&g_tmp.bodies[1].inertia, 0, sizeof g_tmp.bodies[1].inertia);
  rbd_fk(&g_tmp, &g_d, r0, q0, phi);
  CHECK_EQ_INT(rbd_aba(&g_tmp, &g_d, u, Q, udot), -1); /* ABA reports the degenerate leaf */
}

static const char *k_generic =
    "<robot name='generic'>"
    "<link name='base'><inertial><origin xyz='0.05 -0.02 0.01' rpy='0.1 0.2 0.3'/><mass value='40'/>"
    "<inertia ixx='3' ixy='0.1' ixz='-0.2' iyy='4' iyz='0.05' izz='5'/></inertial></link>"
    "<joint name='slide' type='prismatic'><parent link='base'/><child link='carriage'/>"
    "<origin xyz='0.3 0.1 -0.2' rpy='0.5 -0.4 1.2'/><axis xyz='1 2 -0.5'/></joint>"
    "<link name='carriage'><inertial><origin xyz='0.1 0 0' rpy='0 0 0'/><mass value='3'/>"
    "<inertia ixx='0.1' ixy='0' ixz='0' iyy='0.2' iyz='0' izz='0.15'/></inertial></link>"
    "<joint name='bolt' type='fixed'><parent link='carriage'/><child link='bracket'/>"
    "<origin xyz='0.2 0.05 0' rpy='0 0.7 0'/></joint>"
    "<link name='bracket'><inertial><origin xyz='0 0 0.05' rpy='0.3 0 0'/><mass value='1.5'/>"
    "<inertia ixx='0.02' ixy='0.001' ixz='0' iyy='0.03' iyz='0' izz='0.01'/></inertial></link>"
    "<joint name='hinge' type='revolute'><parent link='bracket'/><child link='arm'/>"
    "<origin xyz='0 0.1 0.1' rpy='-0.2 0.1 0.4'/><axis xyz='0.3 -0.5 0.8'/></joint>"
    "<link name='arm'><inertial><origin xyz='0.25 0 0' rpy='0 0 0.2'/><mass value='4'/>"
    "<inertia ixx='0.01' ixy='0' ixz='0' iyy='0.3' iyz='0' izz='0.3'/></inertial></link>"
    "<joint name='tip_fixed' type='fixed'><parent link='arm'/><child link='tip'/><origin xyz='0.5 0 0' rpy='0 0 0'/></joint>"
    "<link name='tip'/>"
    "<joint name='wrist' type='continuous'><parent link='arm'/><child link='hand'/>"
    "<origin xyz='0.5 0 0' rpy='0 0 -0.3'/><axis xyz='0 -1 0'/></joint>"
    "<link name='hand'><inertial><origin xyz='0.05 0.01 0' rpy='0 0 0'/><mass value='1'/>"
    "<inertia ixx='0.002' ixy='0' ixz='0' iyy='0.003' iyz='0' izz='0.003'/></inertial></link>"
    "<joint name='ext' type='prismatic'><parent link='hand'/><child link='finger'/>"
    "<origin xyz='0.1 0 0' rpy='0 0 0'/><axis xyz='0 0 1'/></joint>"
    "<link name='finger'><inertial><origin xyz='0 0 0.02' rpy='0 0 0'/><mass value='0.3'/>"
    "<inertia ixx='0.0001' ixy='0' ixz='0' iyy='0.0001' iyz='0' izz='0.0001'/></inertial></link>"
    "<joint name='side' type='revolute'><parent link='base'/><child link='wheel'/>"
    "<origin xyz='-0.2 0 0.1' rpy='0 0 0'/><axis xyz='0 0 -1'/></joint>"
    "<link name='wheel'><inertial><mass value='2'/><inertia ixx='0.05' ixy='0' ixz='0' iyy='0.05' iyz='0' izz='0.1'/>"
    "</inertial></link>"
    "</robot>";

static void test_load_models(void) {
  char err[512];
  int ret = rbd_model_load_urdf(&g_ref, RBD_TEST_URDF, err, sizeof err);
  CHECK_MSG(ret == 0, "load reference: %s", err);
  if (ret) return;
  g_pay = g_ref;
  {
    rbd_inertia box;
    double R[9];
    const double size[3] = {0.3, 0.6, 0.4}, p[3] = {0.35, 0.02, -0.01};
    rbd_inertia_box(20.0, size, &box);
    rbd_rpy_to_R(0.3, -0.2, 0.5, R);
    rbd_inertia_transform(&box, R, p, &box);
    rbd_model_add_payload(&g_pay, rbd_model_find_joint(&g_pay, "arm1_joint6"), &box);
  }
  ret = rbd_model_parse_urdf(&g_gen, k_generic, err, sizeof err);
  CHECK_MSG(ret == 0, "generic model: %s", err);
  CHECK_MSG(g_gen.nbodies == 6 && g_gen.bodies[1].joint_type == RBD_JOINT_PRISMATIC &&
                g_gen.bodies[4].joint_type == RBD_JOINT_PRISMATIC,
            "generic model structure");
}

static void test_model_dynamics(void) {
  check_model_dynamics("reference", &g_ref, 1, 50);
  check_model_dynamics("payload", &g_pay, 2, 50);
  check_model_dynamics("generic", &g_gen, 3, 50);
}

static void test_conservation(void) {
  check_conservation("reference", &g_ref, 11, 20);
  check_conservation("payload", &g_pay, 12, 20);
  check_conservation("generic", &g_gen, 13, 20);
}

static void test_jacobians(void) {
  static const char *const hands[2] = {"arm1_hand", "arm2_hand"};
  static const char *const gen_frames[3] = {"tip", "finger", "bracket"};
  check_jacobians("reference", &g_ref, hands, 2, 21, 20);
  check_jacobians("payload", &g_pay, hands, 2, 22, 10);
  check_jacobians("generic", &g_gen, gen_frames, 3, 23, 20);
}

static void test_gjm(void) {
  check_gjm("reference", &g_ref, "arm1_hand", 31, 20);
  check_gjm("payload", &g_pay, "arm2_hand", 32, 20);
  check_gjm("generic", &g_gen, "tip", 33, 20);
}

int main(void) {
  if (!RUN_TEST(test_load_models)) return TEST_REPORT();
  RUN_TEST(test_model_dynamics);
  RUN_TEST(test_conservation);
  RUN_TEST(test_jacobians);
  RUN_TEST(test_gjm);
  RUN_TEST(test_payload);
  RUN_TEST(test_quaternion_round_trip);
  RUN_TEST(test_rpy_composition);
  RUN_TEST(test_inertia_helpers);
  RUN_TEST(test_degenerate);
  printf("max ABA residual %.3g, max relative dL/dt %.3g\n", g_max_aba_err, g_max_rate_err);
  return TEST_REPORT();
}
