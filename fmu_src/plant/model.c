/* model.c -- the plant FMU: floating-base dynamics of the space robot and a free target box.
 *
 * Continuous state x (integrated by CVODE, Adams-Moulton with fixed-point iteration, since the
 * dynamics are not stiff):
 *   base position r0 (3, m), base unit quaternion (4, w x y z), joint angles phi (n, rad),
 *   u = (v0, w0, phidot) (6 + n, world-frame base velocities, joint rates),
 *   target position (3), quaternion (4), velocity of its centre (3), angular velocity (3),
 *   E_abs = int sum |tau_i phidot_i| dt (J), int |tau|^2 dt (N^2 m^2 s), W = int tau.phidot dt (J).
 * Discrete state: captured flag and the target's pose on hand 1's body. When captured, the target
 * is part of that body (its inertia merged into `joined`), and the target states are frozen.
 *
 * Each fmi2DoStep re-initialises CVODE at t (the torques are a new, constant input over
 * [t, t + h)), so the integration of a step depends only on the plain-data state: a copied FMU
 * state continues bit for bit. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "config.h"
#include "fmu.h"
#include "linalg.h"
#include "rbd.h"
#include "rbd_math.h"
#include "scenario_defaults.h"

#define NX_MAX (29 + 2 * RBD_MAX_DOF)

typedef struct {
  /* ---- robot models ---- */
  rbd_model robot;   /* as read from resources/robot.urdf */
  rbd_model joined;  /* robot with the captured target merged into hand 1's body */
  int n;             /* joint DOF */
  int hand_frame[2];
  int hand_body[2];
  /* ---- parameters ---- */
  char hand_link[2][FMU_STRING_LEN];
  double q_start[RBD_MAX_DOF], qd_start[RBD_MAX_DOF];
  double base_r_start[3], base_quat_start[4], base_v_start[3], base_w_start[3];
  double target_mass, target_size[3];
  double target_r_start[3], target_quat_start[4], target_v_start[3], target_w_start[3];
  double grasp_start[2][3];  /* world positions of the grasp points at the start */
  double rtol, atol, max_step;
  /* ---- inputs ---- */
  double tau[RBD_MAX_DOF];
  int grasp;
  /* ---- state ---- */
  int nx;
  double x[NX_MAX];
  int captured;
  double tgt_R_in_body[9], tgt_p_in_body[3]; /* target frame on hand 1's body while captured */
  double grasp_local[2][3];                  /* grasp points in the target frame */
  rbd_inertia target_inertia;                /* in the target frame */
  double ke_lost;
  double P_ref[3], L_ref[3];  /* robot momentum (about the inertial origin) the projection keeps */
  double Lt_ref[3];           /* free target's angular momentum about its centre */
  double solver_steps, solver_rhs, proj_corr;
  /* ---- outputs ---- */
  double base_r[3], base_quat[4], base_v[3], base_w[3];
  double q[RBD_MAX_DOF], qd[RBD_MAX_DOF];
  double hand_r[2][3], hand_quat[2][4], hand_v[2][3], hand_w[2][3];
  double target_r[3], target_quat[4], target_v[3], target_w[3];
  double grasp_r[2][3], grasp_v[2][3];
  double joint_r[RBD_MAX_DOF][3];  /* joint positions (body frame origins), for drawing */
  int captured_out;
  double P[3], L[3], com[3], ke, power, e_abs, tau_sq, work;
} plant_vars;

typedef struct {
  SUNContext ctx;
  N_Vector y;
  void *cvode;
  SUNNonlinearSolver nls;
  fmu_instance *inst;
  rbd_data rd;
  double Q[RBD_MAX_NV], udot[RBD_MAX_NV];
  double M[RBD_MAX_NV * RBD_MAX_NV];
  double J[6 * RBD_MAX_NV];
  double rhs[RBD_MAX_NV];
} plant_runtime;

/* state layout */
#define IX_R0 0
#define IX_Q0 3
#define IX_PHI 7
#define IX_U(n) (7 + (n))
#define IX_T(n) (13 + 2 * (n))
#define IX_E(n) (26 + 2 * (n))

/* ---- small 3-D helpers (the others come from the core's rbd_math.h) ------------------- */

/* qdot = 1/2 [0, w] (x) q, w in world axes */
static void quat_rate(const double q[4], const double w[3], double qd[4]) {
  qd[0] = 0.5 * (-w[0] * q[1] - w[1] * q[2] - w[2] * q[3]);
  qd[1] = 0.5 * (w[0] * q[0] + w[1] * q[3] - w[2] * q[2]);
  qd[2] = 0.5 * (-w[0] * q[3] + w[1] * q[0] + w[2] * q[1]);
  qd[3] = 0.5 * (w[0] * q[2] - w[1] * q[1] + w[2] * q[0]);
}

static const rbd_model *active_model(const plant_vars *d) {
  return d->captured ? &d->joined : &d->robot;
}

/* Positions and velocities of the active model's bodies at the state d->x, into rt->rd. */
static const rbd_model *state_kinematics(const plant_vars *d, plant_runtime *rt) {
  const rbd_model *m = active_model(d);
  rbd_fk(m, &rt->rd, d->x + IX_R0, d->x + IX_Q0, d->x + IX_PHI);
  rbd_fk_vel(m, &rt->rd, d->x + IX_U(d->n));
  return m;
}

/* Angular momentum I_w w of the target with orientation R and angular velocity w. */
static void target_angular_momentum(const plant_vars *d, const double R[9], const double w[3],
                                    double L[3]) {
  double Iw[9];
  m3_congruence_sym(R, d->target_inertia.I, Iw);
  m3_vec(Iw, w, L);
}

/* ---- target ----------------------------------------------------------------------------- */

/* Target pose and velocity, from its own states or (captured) from hand 1's body. */
static void target_motion(const plant_vars *d, plant_runtime *rt, const double *x, double R[9],
                          double p[3], double v[3], double w[3]) {
  const int n = d->n;
  if (!d->captured) {
    const double *t = x + IX_T(n);
    double q[4] = {t[3], t[4], t[5], t[6]};
    (void)q4_normalize(q, q);
    rbd_quat_to_R(q, R);
    memcpy(p, t, 3 * sizeof(double));
    memcpy(v, t + 7, 3 * sizeof(double));
    memcpy(w, t + 10, 3 * sizeof(double));
  } else {
    const int b = d->hand_body[0];
    double rp[3];
    m3_mul(rt->rd.R[b], d->tgt_R_in_body, R);
    m3_vec(rt->rd.R[b], d->tgt_p_in_body, rp);
    p[0] = rt->rd.p[b][0] + rp[0];
    p[1] = rt->rd.p[b][1] + rp[1];
    p[2] = rt->rd.p[b][2] + rp[2];
    /* needs rbd_fk_vel: v = v_org + w x (p - p_org) */
    memcpy(w, rt->rd.w[b], 3 * sizeof(double));
    v3_cross(w, rp, v);
    v[0] += rt->rd.v_org[b][0];
    v[1] += rt->rd.v_org[b][1];
    v[2] += rt->rd.v_org[b][2];
  }
}

/* ---- right-hand side ------------------------------------------------------------------- */

static int rhs(sunrealtype t, N_Vector yv, N_Vector ydotv, void *user) {
  plant_runtime *rt = (plant_runtime *)user;
  plant_vars *d = (plant_vars *)rt->inst->vars;
  const rbd_model *m = active_model(d);
  const int n = d->n;
  const double *x = N_VGetArrayPointer(yv);
  double *xd = N_VGetArrayPointer(ydotv);
  const double *u = x + IX_U(n);
  double e_abs = 0.0, tau_sq = 0.0, work = 0.0;
  int i;
  (void)t;
  rbd_fk(m, &rt->rd, x + IX_R0, x + IX_Q0, x + IX_PHI);
  memset(rt->Q, 0, 6 * sizeof(double));
  memcpy(rt->Q + 6, d->tau, (size_t)n * sizeof(double));
  if (rbd_aba(m, &rt->rd, u, rt->Q, xd + IX_U(n)) != 0) return -1; /* unrecoverable */
  memcpy(xd + IX_R0, u, 3 * sizeof(double));
  {
    double q[4] = {x[IX_Q0], x[IX_Q0 + 1], x[IX_Q0 + 2], x[IX_Q0 + 3]};
    quat_rate(q, u + 3, xd + IX_Q0);
  }
  memcpy(xd + IX_PHI, u + 6, (size_t)n * sizeof(double));
  /* target: a free rigid body (torque-free Euler equations in world axes) */
  {
    const double *tx = x + IX_T(n);
    double *txd = xd + IX_T(n);
    if (d->captured) {
      memset(txd, 0, 13 * sizeof(double));
    } else {
      double q[4] = {tx[3], tx[4], tx[5], tx[6]}, R[9], Iw[9], Lw[3], wxL[3];
      const double *w = tx + 10;
      memcpy(txd, tx + 7, 3 * sizeof(double));
      quat_rate(q, w, txd + 3);
      txd[7] = txd[8] = txd[9] = 0.0;
      (void)q4_normalize(q, q);
      rbd_quat_to_R(q, R);
      m3_congruence_sym(R, d->target_inertia.I, Iw);
      m3_vec(Iw, w, Lw);
      v3_cross(w, Lw, wxL);
      /* Iw wdot = -w x (Iw w): the 3x3 SPD system by Cholesky (Iw is symmetric, so row- and
       * column-major coincide) */
      {
        double *b = txd + 10;
        b[0] = -wxL[0];
        b[1] = -wxL[1];
        b[2] = -wxL[2];
        if (rbd_la_potrf(Iw, 3) != 0) return -1;
        rbd_la_potrs(Iw, 3, b);
      }
    }
  }
  for (i = 0; i < n; ++i) {
    double p = d->tau[i] * u[6 + i];
    e_abs += fabs(p);
    work += p;
    tau_sq += d->tau[i] * d->tau[i];
  }
  xd[IX_E(n)] = e_abs;
  xd[IX_E(n) + 1] = tau_sq;
  xd[IX_E(n) + 2] = work;
  for (i = 0; i < d->nx; ++i)
    if (!isfinite(xd[i])) return 1; /* recoverable: CVODE retries with a smaller step */
  return 0;
}

/* ---- outputs ----------------------------------------------------------------------------- */

static void compute_outputs(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const rbd_model *m = state_kinematics(d, rt);
  const int n = d->n;
  const double *x = d->x;
  const double *u = x + IX_U(n);
  double tR[9], tp[3], tv[3], tw[3];
  double mt = d->target_mass, mr = rbd_model_total_mass(m);
  int k, i;
  memcpy(d->base_r, x + IX_R0, sizeof d->base_r);
  memcpy(d->base_quat, x + IX_Q0, sizeof d->base_quat);
  memcpy(d->base_v, u, sizeof d->base_v);
  memcpy(d->base_w, u + 3, sizeof d->base_w);
  memcpy(d->q, x + IX_PHI, (size_t)n * sizeof(double));
  memcpy(d->qd, u + 6, (size_t)n * sizeof(double));
  for (k = 0; k < 2; ++k) {
    const int b = d->hand_body[k];
    double R[9], rp[3];
    rbd_frame_pose(m, &rt->rd, d->hand_frame[k], R, d->hand_r[k]);
    rbd_R_to_quat(R, d->hand_quat[k]);
    for (i = 0; i < 3; ++i) rp[i] = d->hand_r[k][i] - rt->rd.p[b][i];
    memcpy(d->hand_w[k], rt->rd.w[b], 3 * sizeof(double));
    v3_cross(rt->rd.w[b], rp, d->hand_v[k]);
    for (i = 0; i < 3; ++i) d->hand_v[k][i] += rt->rd.v_org[b][i];
  }
  target_motion(d, rt, x, tR, tp, tv, tw);
  memcpy(d->target_r, tp, sizeof tp);
  rbd_R_to_quat(tR, d->target_quat);
  memcpy(d->target_v, tv, sizeof tv);
  memcpy(d->target_w, tw, sizeof tw);
  for (k = 0; k < 2; ++k) {
    double gp[3], wxg[3];
    m3_vec(tR, d->grasp_local[k], gp);
    v3_cross(tw, gp, wxg);
    for (i = 0; i < 3; ++i) {
      d->grasp_r[k][i] = tp[i] + gp[i];
      d->grasp_v[k][i] = tv[i] + wxg[i];
    }
  }
  for (i = 0; i < n; ++i) memcpy(d->joint_r[i], rt->rd.p[i + 1], 3 * sizeof(double));
  d->captured_out = d->captured;
  /* conserved quantities of robot (+ target while free) */
  rbd_momentum(m, &rt->rd, d->P, d->L);
  rbd_com(m, &rt->rd, d->com);
  d->ke = rbd_kinetic_energy(m, &rt->rd);
  if (!d->captured) {
    double Lt[3], rxp[3], pt[3];
    target_angular_momentum(d, tR, tw, Lt);
    for (i = 0; i < 3; ++i) pt[i] = mt * tv[i];
    v3_cross(tp, pt, rxp);
    for (i = 0; i < 3; ++i) {
      d->P[i] += pt[i];
      d->L[i] += Lt[i] + rxp[i];
      d->com[i] = (mr * d->com[i] + mt * tp[i]) / (mr + mt);
    }
    d->ke += 0.5 * mt * (tv[0] * tv[0] + tv[1] * tv[1] + tv[2] * tv[2]) +
             0.5 * (tw[0] * Lt[0] + tw[1] * Lt[1] + tw[2] * Lt[2]);
  }
  d->power = 0.0;
  for (i = 0; i < n; ++i) d->power += d->tau[i] * u[6 + i];
  d->e_abs = x[IX_E(n)];
  d->tau_sq = x[IX_E(n) + 1];
  d->work = x[IX_E(n) + 2];
}

static int process_grasp_edge(fmu_instance *inst, double t);
static fmi2Status state_from_parameters(fmu_instance *inst, int quiet);

/* Outputs on demand. In Initialization Mode they follow the parameters. At a communication
 * point a new edge of the grasp input is an event at that instant: the capture (or release) is
 * applied before the outputs are read, so whoever reads them next (a new controller) sees the
 * state after the impulse. */
static fmi2Status update_outputs(fmu_instance *inst) {
  if (inst->state == FMU_STATE_INITIALIZATION) {
    state_from_parameters(inst, 1);
    return fmi2OK;
  }
  if (process_grasp_edge(inst, inst->time) == 0) compute_outputs(inst);
  return fmi2OK;
}

/* ---- capture and release ----------------------------------------------------------------- */

static void robot_momentum_ref(fmu_instance *inst);

/* Perfectly inelastic capture: M_c u+ = S^T M_s v-, with M_c = M_joined,
 * S^T M_s v- = M_robot u- + J_t^T [m v_t; I_w w_t] (J_t: Jacobian of the target's centre as a
 * point on hand 1's body). Linear and angular momentum are unchanged. */
static int capture(fmu_instance *inst, double t) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const int n = d->n, nv = 6 + n, b = d->hand_body[0];
  double *x = d->x;
  double *u = x + IX_U(n);
  double tR[9], tp[3], tv[3], tw[3], ht[6], ke_before, dist = 0.0;
  int i, j;
  compute_outputs(inst); /* FK/velocities of the separate system, and its kinetic energy */
  ke_before = d->ke;
  for (i = 0; i < 3; ++i) dist += (d->hand_r[0][i] - d->grasp_r[0][i]) * (d->hand_r[0][i] - d->grasp_r[0][i]);
  dist = sqrt(dist);
  target_motion(d, rt, x, tR, tp, tv, tw);
  /* the target becomes a body fixed to hand 1's body at its current pose there */
  rbd_placement_in_body(&rt->rd, b, tR, tp, d->tgt_R_in_body, d->tgt_p_in_body);
  rbd_model_append_body(&d->joined, &d->robot, b, &d->target_inertia, d->tgt_R_in_body,
                        d->tgt_p_in_body);
  /* S^T M_s v- */
  rbd_crba(&d->robot, &rt->rd, rt->M);
  mat_vec(rt->M, nv, nv, u, rt->rhs);
  for (i = 0; i < 3; ++i) ht[i] = d->target_mass * tv[i];
  target_angular_momentum(d, tR, tw, ht + 3);
  rbd_point_jacobian(&d->robot, &rt->rd, b, tp, rt->J);
  for (j = 0; j < nv; ++j) {
    double s = 0.0;
    for (i = 0; i < 6; ++i) s += rt->J[i * nv + j] * ht[i];
    rt->rhs[j] += s;
  }
  /* M_c u+ = rhs (Cholesky; M_c is symmetric, so row- and column-major coincide) */
  rbd_fk(&d->joined, &rt->rd, x + IX_R0, x + IX_Q0, x + IX_PHI);
  rbd_crba(&d->joined, &rt->rd, rt->M);
  if (rbd_la_potrf(rt->M, nv) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "capture at t=%g: the joined mass matrix is not positive definite", t);
    return -1;
  }
  rbd_la_potrs(rt->M, nv, rt->rhs);
  memcpy(u, rt->rhs, (size_t)nv * sizeof(double));
  d->captured = 1;
  robot_momentum_ref(inst);
  compute_outputs(inst);
  d->ke_lost += ke_before - d->ke;
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS,
          "t=%g: target captured by hand 1 (hand-to-grasp-point distance %.3g m); kinetic "
          "energy %.6g J -> %.6g J",
          t, dist, ke_before, d->ke);
  if (dist > 0.01)
    fmu_log(inst, fmi2Warning, FMU_LOG_STATUS_WARNING,
            "t=%g: capture with hand 1 %.3g m away from its grasp point", t, dist);
  return 0;
}

/* Release: the target leaves hand 1 with the velocity of its frame; no impulse. */
static void release(fmu_instance *inst, double t) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const int n = d->n;
  double tR[9], tp[3], tv[3], tw[3], q[4];
  double *tx = d->x + IX_T(n);
  compute_outputs(inst);
  target_motion(d, rt, d->x, tR, tp, tv, tw);
  rbd_R_to_quat(tR, q);
  memcpy(tx, tp, 3 * sizeof(double));
  memcpy(tx + 3, q, 4 * sizeof(double));
  memcpy(tx + 7, tv, 3 * sizeof(double));
  memcpy(tx + 10, tw, 3 * sizeof(double));
  d->captured = 0;
  robot_momentum_ref(inst);
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS, "t=%g: target released by hand 1", t);
}

/* A rising edge of the grasp input captures the target, a falling edge releases it. */
static int process_grasp_edge(fmu_instance *inst, double t) {
  plant_vars *d = (plant_vars *)inst->vars;
  if (d->grasp && !d->captured) return capture(inst, t);
  if (!d->grasp && d->captured) release(inst, t);
  return 0;
}

/* ---- invariants ----------------------------------------------------------------------------
 *
 * Free floating, the robot's linear and angular momentum are invariants of the exact flow (and
 * so is a free target's angular momentum). After each step the integrated state is projected
 * back onto them, as the unit quaternions are renormalised: the correction changes only the base
 * velocity, u_b += Mbb^-1 (h_ref - M_b u), which is the smallest correction in the kinetic-energy
 * metric (M^-1 M_b^T = [I; 0]). Its size, accumulated in solver.projection, is the integrator's
 * own momentum drift (about 1e-13 m/s, rad/s per step at the default tolerances). */
static void robot_momentum_ref(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const rbd_model *m = state_kinematics(d, rt);
  const double *tx = d->x + IX_T(d->n);
  rbd_momentum(m, &rt->rd, d->P_ref, d->L_ref);
  if (!d->captured) {
    double R[9];
    rbd_quat_to_R(tx + 3, R);
    target_angular_momentum(d, R, tx + 10, d->Lt_ref);
  }
}

static int project_invariants(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const rbd_model *m = active_model(d);
  const int n = d->n, nv = 6 + n;
  double *x = d->x, *u = x + IX_U(n);
  double delta[6], Mu[6], a[36], corr = 0.0;
  int i, j;
  (void)q4_normalize(x + IX_Q0, x + IX_Q0);
  rbd_fk(m, &rt->rd, x + IX_R0, x + IX_Q0, x + IX_PHI);
  rbd_crba(m, &rt->rd, rt->M);
  /* reference (P, L about the base origin) = (P_ref, L_ref - r0 x P_ref) */
  v3_cross(x + IX_R0, d->P_ref, delta + 3);
  for (i = 0; i < 3; ++i) {
    delta[i] = d->P_ref[i];
    delta[3 + i] = d->L_ref[i] - delta[3 + i];
  }
  /* delta -= M_b u, then M_bb delta = delta (Cholesky of the top-left 6x6 block of M) */
  mat_vec(rt->M, 6, nv, u, Mu);
  for (i = 0; i < 6; ++i) {
    delta[i] -= Mu[i];
    for (j = 0; j < 6; ++j) a[6 * j + i] = rt->M[i * nv + j];
  }
  if (rbd_la_potrf(a, 6) != 0) return -1;
  rbd_la_potrs(a, 6, delta);
  for (i = 0; i < 6; ++i) {
    u[i] += delta[i];
    corr += delta[i] * delta[i];
  }
  if (!d->captured) {
    double *tx = x + IX_T(n), R[9], Iw[9], b[3];
    (void)q4_normalize(tx + 3, tx + 3);
    rbd_quat_to_R(tx + 3, R);
    m3_congruence_sym(R, d->target_inertia.I, Iw);
    memcpy(b, d->Lt_ref, sizeof b);
    if (rbd_la_potrf(Iw, 3) != 0) return -1; /* symmetric: row- = column-major */
    rbd_la_potrs(Iw, 3, b);
    for (i = 0; i < 3; ++i) {
      corr += (b[i] - tx[10 + i]) * (b[i] - tx[10 + i]);
      tx[10 + i] = b[i];
    }
  }
  d->proj_corr += sqrt(corr);
  return 0;
}

/* ---- FMI callbacks ----------------------------------------------------------------------- */

static int build(fmu_instance *inst, const char *resource_dir) {
  plant_vars *d = (plant_vars *)inst->vars;
  char path[1200], err[256];
  const char *jn[RBD_MAX_DOF];
  const scn_defaults *scn = &SCN_DEFAULTS;
  int n, i, k, vr, vr_tau, vr_grasp;
  fmi2ValueReference tau_vrs[RBD_MAX_DOF + 1];
  snprintf(path, sizeof path, "%s%s", resource_dir, PLANT_ROBOT_RESOURCE);
  if (rbd_model_load_urdf(&d->robot, path, err, sizeof err) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "cannot load robot %s: %s", path, err);
    return -1;
  }
  n = d->n = d->robot.ndof;
  d->joined = d->robot;
  d->nx = IX_E(n) + 3;
  for (i = 0; i < n; ++i) jn[i] = d->robot.bodies[i + 1].joint_name;
  /* start values */
  snprintf(d->hand_link[0], FMU_STRING_LEN, "%s", PLANT_HAND1_LINK);
  snprintf(d->hand_link[1], FMU_STRING_LEN, "%s", PLANT_HAND2_LINK);
  if (n == SCN_Q_START_N) memcpy(d->q_start, scn->q_start, sizeof scn->q_start);
  memcpy(d->base_r_start, scn->base_position, sizeof d->base_r_start);
  memcpy(d->base_quat_start, scn->base_quat_wxyz, sizeof d->base_quat_start);
  d->target_mass = scn->target_mass;
  memcpy(d->target_size, scn->target_size, sizeof d->target_size);
  memcpy(d->target_r_start, scn->target_center, sizeof d->target_r_start);
  memcpy(d->target_quat_start, scn->target_quat_wxyz, sizeof d->target_quat_start);
  memcpy(d->grasp_start[0], scn->grasp_point_arm1, sizeof d->grasp_start[0]);
  memcpy(d->grasp_start[1], scn->grasp_point_arm2, sizeof d->grasp_start[1]);
  d->rtol = PLANT_RTOL;
  d->atol = PLANT_ATOL;
  d->max_step = PLANT_MAX_STEP;

  /* inputs */
  vr_tau = fmu_var_add_real_array(inst, "tau", n, FMU_INPUT, FMU_CONTINUOUS, "N.m", NULL,
                                  "Joint torque (arm joints, then reaction wheels)", jn, d->tau);
  for (i = 0; i < n; ++i) tau_vrs[i] = (fmi2ValueReference)(vr_tau + i);
  vr_grasp = fmu_var_add(inst, "grasp", FMU_BOOLEAN, FMU_INPUT, FMU_DISCRETE, NULL, NULL,
              "Grasp command for hand 1: on a rising edge the target is captured "
              "(perfectly inelastic, momentum kept), on a falling edge released",
              &d->grasp);
  /* parameters */
  fmu_var_add_real_array(inst, "q_start", n, FMU_PARAMETER, FMU_FIXED, "rad", "deg",
                         "Initial joint angle", jn, d->q_start);
  fmu_var_add_real_array(inst, "qd_start", n, FMU_PARAMETER, FMU_FIXED, "rad/s", NULL,
                         "Initial joint rate", jn, d->qd_start);
  fmu_var_add_real_array(inst, "base.r_start", 3, FMU_PARAMETER, FMU_FIXED, "m", NULL,
                         "Initial base position, inertial frame", NULL, d->base_r_start);
  fmu_var_add_real_array(inst, "base.quat_start", 4, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                         "Initial base orientation, unit quaternion (w, x, y, z)", NULL,
                         d->base_quat_start);
  fmu_var_add_real_array(inst, "base.v_start", 3, FMU_PARAMETER, FMU_FIXED, "m/s", NULL,
                         "Initial base linear velocity, inertial frame", NULL, d->base_v_start);
  fmu_var_add_real_array(inst, "base.w_start", 3, FMU_PARAMETER, FMU_FIXED, "rad/s", NULL,
                         "Initial base angular velocity, inertial frame", NULL, d->base_w_start);
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "kg", NULL, "Target box mass",
                   &d->target_mass, "target.mass");
  fmu_var_add_real_array(inst, "target.size", 3, FMU_PARAMETER, FMU_FIXED, "m", NULL,
                         "Target box edge lengths along its x, y, z axes", NULL, d->target_size);
  fmu_var_add_real_array(inst, "target.r_start", 3, FMU_PARAMETER, FMU_FIXED, "m", NULL,
                         "Initial target centre, inertial frame", NULL, d->target_r_start);
  fmu_var_add_real_array(inst, "target.quat_start", 4, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                         "Initial target orientation, unit quaternion (w, x, y, z)", NULL,
                         d->target_quat_start);
  fmu_var_add_real_array(inst, "target.v_start", 3, FMU_PARAMETER, FMU_FIXED, "m/s", NULL,
                         "Initial target velocity, inertial frame", NULL, d->target_v_start);
  fmu_var_add_real_array(inst, "target.w_start", 3, FMU_PARAMETER, FMU_FIXED, "rad/s", NULL,
                         "Initial target angular velocity, inertial frame", NULL,
                         d->target_w_start);
  for (k = 0; k < 2; ++k) {
    char name[32];
    snprintf(name, sizeof name, "grasp%d.r_start", k + 1);
    fmu_var_add_real_array(inst, name, 3, FMU_PARAMETER, FMU_FIXED, "m", NULL,
                           k == 0 ? "Grasp point for hand 1 on the target at the start, inertial frame"
                                  : "Grasp point for hand 2 on the target at the start, inertial frame",
                           NULL, d->grasp_start[k]);
    snprintf(name, sizeof name, "hand%d.link", k + 1);
    fmu_var_add(inst, name, FMU_STRING, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
                k == 0 ? "URDF link of hand 1 (the capturing hand)" : "URDF link of hand 2",
                d->hand_link[k]);
  }
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                   "CVODE relative tolerance", &d->rtol, "solver.rtol");
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                   "CVODE absolute tolerance (all states, SI units)", &d->atol, "solver.atol");
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "s", NULL,
                   "CVODE maximum internal step (0: none)", &d->max_step, "solver.maxStep");

  /* outputs (none depends directly on an input, except power) */
  vr = fmu_var_add_real_array(inst, "base.r", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                              "Base position, inertial frame", NULL, d->base_r);
  fmu_var_add_real_array(inst, "base.quat", 4, FMU_OUTPUT, FMU_CONTINUOUS, "1", NULL,
                         "Base orientation, unit quaternion (w, x, y, z)", NULL, d->base_quat);
  fmu_var_add_real_array(inst, "base.v", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m/s", NULL,
                         "Base linear velocity, inertial frame", NULL, d->base_v);
  fmu_var_add_real_array(inst, "base.w", 3, FMU_OUTPUT, FMU_CONTINUOUS, "rad/s", NULL,
                         "Base angular velocity, inertial frame", NULL, d->base_w);
  fmu_var_add_real_array(inst, "q", n, FMU_OUTPUT, FMU_CONTINUOUS, "rad", "deg",
                         "Joint angle", jn, d->q);
  fmu_var_add_real_array(inst, "qd", n, FMU_OUTPUT, FMU_CONTINUOUS, "rad/s", NULL,
                         "Joint rate", jn, d->qd);
  for (k = 0; k < 2; ++k) {
    char name[32];
    snprintf(name, sizeof name, "hand%d.r", k + 1);
    fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                           "Hand position, inertial frame", NULL, d->hand_r[k]);
    snprintf(name, sizeof name, "hand%d.quat", k + 1);
    fmu_var_add_real_array(inst, name, 4, FMU_OUTPUT, FMU_CONTINUOUS, "1", NULL,
                           "Hand orientation, unit quaternion (w, x, y, z)", NULL,
                           d->hand_quat[k]);
    snprintf(name, sizeof name, "hand%d.v", k + 1);
    fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m/s", NULL,
                           "Hand linear velocity, inertial frame", NULL, d->hand_v[k]);
    snprintf(name, sizeof name, "hand%d.w", k + 1);
    fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "rad/s", NULL,
                           "Hand angular velocity, inertial frame", NULL, d->hand_w[k]);
  }
  fmu_var_add_real_array(inst, "target.r", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                         "Target centre, inertial frame", NULL, d->target_r);
  fmu_var_add_real_array(inst, "target.quat", 4, FMU_OUTPUT, FMU_CONTINUOUS, "1", NULL,
                         "Target orientation, unit quaternion (w, x, y, z)", NULL,
                         d->target_quat);
  fmu_var_add_real_array(inst, "target.v", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m/s", NULL,
                         "Target centre velocity, inertial frame", NULL, d->target_v);
  fmu_var_add_real_array(inst, "target.w", 3, FMU_OUTPUT, FMU_CONTINUOUS, "rad/s", NULL,
                         "Target angular velocity, inertial frame", NULL, d->target_w);
  for (k = 0; k < 2; ++k) {
    char name[32];
    snprintf(name, sizeof name, "grasp%d.r", k + 1);
    fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                           k == 0 ? "Grasp point of hand 1 on the target, inertial frame"
                                  : "Grasp point of hand 2 on the target, inertial frame",
                           NULL, d->grasp_r[k]);
    snprintf(name, sizeof name, "grasp%d.v", k + 1);
    fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m/s", NULL,
                           k == 0 ? "Velocity of the grasp point of hand 1, inertial frame"
                                  : "Velocity of the grasp point of hand 2, inertial frame",
                           NULL, d->grasp_v[k]);
  }
  for (i = 0; i < n; ++i) {
    char name[RBD_NAME_LEN + 8], desc[RBD_NAME_LEN + 64];
    snprintf(name, sizeof name, "%s.r", jn[i]);
    snprintf(desc, sizeof desc, "Position of joint %s (its child link frame), inertial frame",
             jn[i]);
    fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL, desc, NULL,
                           d->joint_r[i]);
  }
  fmu_var_add(inst, "captured", FMU_BOOLEAN, FMU_OUTPUT, FMU_DISCRETE, NULL, NULL,
              "True while the target is held by hand 1", &d->captured_out);
  fmu_var_add_real_array(inst, "P", 3, FMU_OUTPUT, FMU_CONTINUOUS, "kg.m/s", NULL,
                         "Total linear momentum (robot and target), eq. (9)", NULL, d->P);
  fmu_var_add_real_array(inst, "L", 3, FMU_OUTPUT, FMU_CONTINUOUS, "kg.m2/s", NULL,
                         "Total angular momentum about the inertial origin, eq. (10)", NULL, d->L);
  fmu_var_add_real_array(inst, "com", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                         "Centre of mass of robot and target, inertial frame", NULL, d->com);
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "J", NULL,
                   "Kinetic energy of robot and target", &d->ke, "KE");
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "J", NULL,
                   "Kinetic energy dissipated by captures so far", &d->ke_lost, "KE_lost");
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "J", NULL,
                   "Absolute actuator energy: integral of sum_i |tau_i qd_i| dt", &d->e_abs,
                   "E_abs");
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "N2.m2.s", NULL,
                   "Integral of |tau|^2 dt", &d->tau_sq, "tau_sq_int");
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "J", NULL,
                   "Signed actuator work: integral of tau . qd dt (equals the change of kinetic "
                   "energy plus KE_lost)",
                   &d->work, "work");
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "1", NULL,
                   "CVODE internal steps taken so far", &d->solver_steps, "solver.nSteps");
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "1", NULL,
                   "CVODE right-hand-side evaluations so far", &d->solver_rhs, "solver.nRHS");
  fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "1", NULL,
                   "Sum over steps of the velocity correction (m/s, rad/s) that projects the "
                   "state back onto constant momentum: the integrator's own momentum drift",
                   &d->proj_corr, "solver.projection");
  /* Direct dependencies: a grasp edge is applied at the communication point where it is set,
   * so every velocity (and what follows from them) depends on `grasp`; poses, momentum, the
   * energy integrals and the solver counters do not. `power` also depends on tau. */
  if (vr_grasp < 0) return -1;
  tau_vrs[n] = (fmi2ValueReference)vr_grasp;
  {
    int last = inst->vt.nvars, j;
    for (j = vr; j < last; ++j) {
      const char *nm = inst->vt.vars[j].name;
      int velocity = strstr(nm, ".v[") || strstr(nm, ".w[") || strncmp(nm, "qd[", 3) == 0 ||
                     strcmp(nm, "captured") == 0 || strcmp(nm, "KE") == 0 ||
                     strcmp(nm, "KE_lost") == 0;
      fmu_var_set_deps(inst, j, tau_vrs + n, velocity ? 1 : 0);
    }
  }
  vr = fmu_var_add_real(inst, FMU_OUTPUT, FMU_CONTINUOUS, "W", NULL,
                        "Actuator power tau . qd", &d->power, "power");
  if (vr >= 0) fmu_var_set_deps(inst, vr, tau_vrs, n + 1);
  return inst->vt.overflow ? -1 : 0;
}

/* CVODE's own error messages go to the importer's logger (category logSolver / errors). */
static void cvode_err(int code, const char *module, const char *function, char *msg, void *user) {
  fmu_instance *inst = ((plant_runtime *)user)->inst;
  fmu_log(inst, code < 0 ? fmi2Error : fmi2Warning,
          code < 0 ? FMU_LOG_STATUS_ERROR : FMU_LOG_STATUS_WARNING, "%s %s: %s", module,
          function, msg);
}

static int runtime_create(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)fmu_calloc(inst, 1, sizeof *rt);
  if (!rt) return -1;
  inst->runtime = rt;
  rt->inst = inst;
  if (SUNContext_Create(NULL, &rt->ctx) != 0) return -1;
  rt->y = N_VNew_Serial(d->nx, rt->ctx);
  if (!rt->y) return -1;
  N_VConst(0.0, rt->y);
  rt->cvode = CVodeCreate(CV_ADAMS, rt->ctx);
  if (!rt->cvode) return -1;
  if (CVodeInit(rt->cvode, rhs, 0.0, rt->y) != CV_SUCCESS) return -1;
  rt->nls = SUNNonlinSol_FixedPoint(rt->y, 0, rt->ctx);
  if (!rt->nls || CVodeSetNonlinearSolver(rt->cvode, rt->nls) != CV_SUCCESS) return -1;
  CVodeSetUserData(rt->cvode, rt);
  CVodeSetErrHandlerFn(rt->cvode, cvode_err, rt);
  CVodeSetMaxNumSteps(rt->cvode, PLANT_MAX_NUM_STEPS);
  return 0;
}

static void runtime_free(fmu_instance *inst) {
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  if (!rt) return;
  if (rt->cvode) CVodeFree(&rt->cvode);
  if (rt->nls) SUNNonlinSolFree(rt->nls);
  if (rt->y) N_VDestroy(rt->y);
  if (rt->ctx) SUNContext_Free(&rt->ctx);
  fmu_free(inst, rt);
  inst->runtime = NULL;
}

static int check_vec(fmu_instance *inst, int quiet, const char *name, const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) {
      if (!quiet) fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "parameter %s[%d] is not finite", name, i + 1);
      return -1;
    }
  return 0;
}

/* The hand frames and bodies from hand*.link, and the checks of the parameters. Returns 0, or -1
 * (logged unless quiet) if one is invalid. */
static int check_parameters(fmu_instance *inst, int quiet) {
  plant_vars *d = (plant_vars *)inst->vars;
  const int n = d->n;
  int k, i;
  for (k = 0; k < 2; ++k) {
    d->hand_frame[k] = rbd_model_find_link(&d->robot, d->hand_link[k], &d->hand_body[k]);
    if (d->hand_frame[k] < 0) {
      if (!quiet)
        fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
              "hand%d.link: the robot has no link named '%s'", k + 1, d->hand_link[k]);
      return -1;
    }
  }
  if (check_vec(inst, quiet, "q_start", d->q_start, n) || check_vec(inst, quiet, "qd_start", d->qd_start, n) ||
      check_vec(inst, quiet, "base.r_start", d->base_r_start, 3) ||
      check_vec(inst, quiet, "base.quat_start", d->base_quat_start, 4) ||
      check_vec(inst, quiet, "target.r_start", d->target_r_start, 3) ||
      check_vec(inst, quiet, "target.quat_start", d->target_quat_start, 4))
    return -1;
  if (!(d->target_mass > 0) || !(d->target_size[0] > 0 && d->target_size[1] > 0 && d->target_size[2] > 0)) {
    if (!quiet)
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "target.mass (%g kg) and target.size (%g, %g, %g m) must be positive", d->target_mass,
            d->target_size[0], d->target_size[1], d->target_size[2]);
    return -1;
  }
  if (!(d->rtol > 0) || !(d->atol > 0) || !(d->max_step >= 0)) {
    if (!quiet)
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "solver.rtol (%g) and solver.atol (%g) must be positive, solver.maxStep (%g) >= 0",
            d->rtol, d->atol, d->max_step);
    return -1;
  }
  {
    double s0 = 0, s1 = 0;
    for (i = 0; i < 4; ++i) {
      s0 += d->base_quat_start[i] * d->base_quat_start[i];
      s1 += d->target_quat_start[i] * d->target_quat_start[i];
    }
    if (!(s0 > 1e-12) || !(s1 > 1e-12)) {
      if (!quiet)
        fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
                "base.quat_start and target.quat_start must be non-zero quaternions");
      return -1;
    }
  }
  return 0;
}

/* The initial state from the parameters (fmi2ExitInitializationMode, and the outputs while in
 * Initialization Mode). quiet: do not log invalid parameters (an output read in
 * Initialization Mode just shows zeros until they are valid). */
static fmi2Status state_from_parameters(fmu_instance *inst, int quiet) {
  plant_vars *d = (plant_vars *)inst->vars;
  const int n = d->n;
  double *x = d->x, tq[4], R[9];
  int k;
  if (check_parameters(inst, quiet) != 0) return fmi2Error;
  memset(x, 0, sizeof d->x);
  memcpy(x + IX_R0, d->base_r_start, 3 * sizeof(double));
  memcpy(x + IX_Q0, d->base_quat_start, 4 * sizeof(double));
  (void)q4_normalize(x + IX_Q0, x + IX_Q0);
  memcpy(x + IX_PHI, d->q_start, (size_t)n * sizeof(double));
  memcpy(x + IX_U(n), d->base_v_start, 3 * sizeof(double));
  memcpy(x + IX_U(n) + 3, d->base_w_start, 3 * sizeof(double));
  memcpy(x + IX_U(n) + 6, d->qd_start, (size_t)n * sizeof(double));
  memcpy(tq, d->target_quat_start, sizeof tq);
  (void)q4_normalize(tq, tq);
  memcpy(x + IX_T(n), d->target_r_start, 3 * sizeof(double));
  memcpy(x + IX_T(n) + 3, tq, 4 * sizeof(double));
  memcpy(x + IX_T(n) + 7, d->target_v_start, 3 * sizeof(double));
  memcpy(x + IX_T(n) + 10, d->target_w_start, 3 * sizeof(double));
  rbd_inertia_box(d->target_mass, d->target_size, &d->target_inertia);
  rbd_quat_to_R(tq, R);
  for (k = 0; k < 2; ++k) {
    double dp[3] = {d->grasp_start[k][0] - d->target_r_start[0],
                    d->grasp_start[k][1] - d->target_r_start[1],
                    d->grasp_start[k][2] - d->target_r_start[2]};
    m3_tvec(R, dp, d->grasp_local[k]);
  }
  d->captured = 0;
  d->joined = d->robot;
  d->ke_lost = 0.0;
  d->solver_steps = d->solver_rhs = d->proj_corr = 0.0;
  robot_momentum_ref(inst);
  compute_outputs(inst);
  return fmi2OK;
}

static fmi2Status exit_initialization(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  fmi2Status s = state_from_parameters(inst, 0);
  if (s == fmi2OK)
    fmu_log(inst, fmi2OK, FMU_LOG_EVENTS,
            "initialised: %d joints, robot mass %g kg, target mass %g kg, rtol %g, atol %g",
            d->n, rbd_model_total_mass(&d->robot), d->target_mass,
            inst->tolerance_defined ? inst->tolerance : d->rtol, d->atol);
  return s;
}

static fmi2Status do_step(fmu_instance *inst, double t, double h) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const int n = d->n;
  sunrealtype tret = t;
  long nsteps = 0, nrhs = 0;
  int flag, i;
  for (i = 0; i < n; ++i)
    if (!isfinite(d->tau[i])) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: input tau[%d] is not finite", t, i + 1);
      return fmi2Error;
    }
  if (process_grasp_edge(inst, t) != 0) return fmi2Error;
  memcpy(N_VGetArrayPointer(rt->y), d->x, (size_t)d->nx * sizeof(double));
  if (CVodeReInit(rt->cvode, t, rt->y) != CV_SUCCESS ||
      CVodeSStolerances(rt->cvode, inst->tolerance_defined ? inst->tolerance : d->rtol,
                        d->atol) != CV_SUCCESS ||
      CVodeSetMaxStep(rt->cvode, d->max_step) != CV_SUCCESS ||
      CVodeSetStopTime(rt->cvode, t + h) != CV_SUCCESS) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: CVODE could not be re-initialised", t);
    return fmi2Error;
  }
  flag = CVode(rt->cvode, t + h, rt->y, &tret, CV_NORMAL);
  CVodeGetNumSteps(rt->cvode, &nsteps);
  CVodeGetNumRhsEvals(rt->cvode, &nrhs);
  if (flag < 0) {
    char *flag_name = CVodeGetReturnFlagName(flag); /* SUNDIALS allocates it; freed here */
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: CVODE failed over [%g, %g] at t=%g: %s (flag %d); the state is left at the "
            "start of the step",
            t, t, t + h, (double)tret, flag_name ? flag_name : "?", flag);
    free(flag_name);
    return fmi2Error;
  }
  memcpy(d->x, N_VGetArrayPointer(rt->y), (size_t)d->nx * sizeof(double));
  if (project_invariants(inst) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: the base inertia is not positive definite (degenerate model)", t);
    return fmi2Error;
  }
  d->solver_steps += (double)nsteps;
  d->solver_rhs += (double)nrhs;
  return fmi2OK;
}

/* ---- restoring a saved state ----------------------------------------------------------------- */

/* What a restored state holds beyond the variables (the layer checks the generic kinds). */
#define PLANT_FIELD(f, kind) FMU_STATE_FIELD(plant_vars, f, kind)
static const fmu_state_field STATE_FIELDS[] = {
    PLANT_FIELD(robot, FMU_FIELD_MODEL),      PLANT_FIELD(joined, FMU_FIELD_MODEL),
    PLANT_FIELD(n, FMU_FIELD_FIXED),          PLANT_FIELD(nx, FMU_FIELD_FIXED),
    PLANT_FIELD(hand_frame, FMU_FIELD_INDEX), PLANT_FIELD(hand_body, FMU_FIELD_INDEX),
    PLANT_FIELD(captured, FMU_FIELD_FLAGS),   PLANT_FIELD(x, FMU_FIELD_DOUBLES),
    PLANT_FIELD(tgt_R_in_body, FMU_FIELD_DOUBLES), PLANT_FIELD(tgt_p_in_body, FMU_FIELD_DOUBLES),
    PLANT_FIELD(grasp_local, FMU_FIELD_DOUBLES), PLANT_FIELD(target_inertia, FMU_FIELD_DOUBLES),
    PLANT_FIELD(P_ref, FMU_FIELD_DOUBLES),    PLANT_FIELD(L_ref, FMU_FIELD_DOUBLES),
    PLANT_FIELD(Lt_ref, FMU_FIELD_DOUBLES),   {NULL, 0, 0, FMU_FIELD_DOUBLES}};

static double norm4(const double q[4]) {
  return sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
}

/* After ExitInitializationMode: the parameters in range, the target a rigid body, unit
 * quaternions. */
static const char *initialised_problem(const plant_vars *d) {
  double ev[3];
  const double qb = norm4(d->x + IX_Q0), qt = norm4(d->x + IX_T(d->n) + 3);
  if (!(d->rtol > 0.0 && d->atol > 0.0 && d->max_step >= 0.0))
    return "solver.rtol, solver.atol or solver.maxStep out of range";
  if (!(d->target_mass > 0.0) || rbd_inertia_physical(&d->target_inertia, ev) != RBD_INERTIA_OK)
    return "the target's mass or inertia is not that of a rigid body";
  if (!(fabs(qb - 1.0) < 1e-6) || !(fabs(qt - 1.0) < 1e-6))
    return "the base or target quaternion in x is not a unit quaternion";
  return NULL;
}

/* A candidate state (fmu_model_def.validate_state; n and nx are checked by the layer): the
 * robot is this FMU's (it never changes after build: byte for byte that of resources/robot.urdf),
 * the joined model a consistent model of the same tree, the hand frames and bodies in range and
 * consistent, and once initialised the parameters in range. */
static int validate_state(const fmu_instance *inst, const void *data, int mode, char *why,
                          size_t size) {
  const plant_vars *d = (const plant_vars *)data;
  const plant_vars *built = (const plant_vars *)inst->vars_at_start;
  const char *problem = NULL;
  char msg[200] = "";
  int k;
  if (memcmp(&d->robot, &built->robot, sizeof d->robot) != 0)
    return snprintf(why, size, "robot: not the model of this FMU's resources/robot.urdf"), -1;
  if (rbd_model_validate(&d->joined, msg, sizeof msg) != 0 ||
      !rbd_model_same_structure(&d->joined, &d->robot))
    return snprintf(why, size, "joined: %s", msg[0] ? msg : "another tree than the robot's"), -1;
  for (k = 0; k < 2; ++k)
    if (d->hand_frame[k] < 0 || d->hand_frame[k] >= d->robot.nframes ||
        d->hand_body[k] != d->robot.frames[d->hand_frame[k]].body)
      return snprintf(why, size, "hand %d: frame %d and body %d are not a link of the robot",
                      k + 1, d->hand_frame[k], d->hand_body[k]), -1;
  if (mode & FMU_INITIALISED_STATES) problem = initialised_problem(d);
  if (problem) return snprintf(why, size, "%s", problem), -1;
  return 0;
}

const fmu_model_def FMU_MODEL = {
    PLANT_MODEL_IDENTIFIER,
    PLANT_MODEL_NAME,
    PLANT_DESCRIPTION,
    PLANT_VERSION,
    {"logSolver", NULL, NULL, NULL},
    sizeof(plant_vars),
    PLANT_MAX_VARS,
    build,
    runtime_create,
    runtime_free,
    exit_initialization,
    do_step,
    update_outputs,
    NULL,
    validate_state,
    STATE_FIELDS,
};
