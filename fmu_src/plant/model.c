/* model.c -- the plant FMU: floating-base dynamics of the space robot and a free target box.
 *
 * Continuous state x (integrated over each communication step by the method solver.method:
 * ARKODE ERKStep, an explicit Runge-Kutta pair with error control, or CVODE Adams-Moulton with
 * fixed-point iteration; the dynamics are not stiff):
 *   base position r0 (3, m), base unit quaternion (4, w x y z), joint angles phi (n, rad),
 *   u = (v0, w0, phidot) (6 + n, world-frame base velocities, joint rates),
 *   target position (3), quaternion (4), velocity of its centre (3), angular velocity (3),
 *   E_abs = int sum |tau_i phidot_i| dt (J), int |tau|^2 dt (N^2 m^2 s), W = int tau.phidot dt (J).
 * Discrete state: captured flag and the target's pose on hand 1's body. When captured, the target
 * is part of that body (its inertia merged into `joined`), and the target states are frozen.
 *
 * Each fmi2DoStep re-initialises the integrator at t (the torques are a new, constant input over
 * [t, t + h)) with the first internal step h, so the integration of a step depends only on the
 * plain-data state: a copied FMU state continues bit for bit. An explicit method has no history
 * to rebuild, so a restart costs nothing, and at the default tolerances it takes one internal
 * step per period. The outputs are computed once, at the end of the step, from the kinematics
 * the momentum projection computes; a get after setting the torques only updates `power`. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "config.h"
#include "fmu.h"
#include "linalg.h"
#include "rbd.h"
#include "rbd_math.h"
#include "scenario_defaults.h"
#include "structure.h"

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
  char method_name[FMU_STRING_LEN];          /* solver.method */
  int method;                                /* its index in METHODS (check_method) */
  int saturate;                              /* actuator.saturate */
  /* ---- inputs ---- */
  double tau[RBD_MAX_DOF];
  int grasp;
  double tau_applied[RBD_MAX_DOF]; /* tau, clipped to the effort limits with actuator.saturate */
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
  double solver_steps, solver_rhs;
  double proj_v, proj_w;      /* accumulated base-velocity corrections, m/s and rad/s */
  double rtol_eff, atol_eff;  /* the tolerances the integrator uses (tolerance policy) */
  /* ---- outputs ---- */
  double base_r[3], base_quat[4], base_v[3], base_w[3];
  double q[RBD_MAX_DOF], qd[RBD_MAX_DOF];
  double hand_r[2][3], hand_quat[2][4], hand_v[2][3], hand_w[2][3];
  double target_r[3], target_quat[4], target_v[3], target_w[3];
  double grasp_r[2][3], grasp_v[2][3];
  double joint_r[RBD_MAX_DOF][3];  /* joint positions (body frame origins), for drawing */
  int captured_out;
  double P[3], L[3], com[3], ke, power, e_abs, tau_sq, work;
  double saturated; /* actuator.saturated: joints whose torque is clipped */
} plant_vars;

/* Everything rbd_fk's results depend on besides the robot (read at instantiation, the same in
 * every state of the FMU): which model is active (the robot, or the robot with the target
 * merged into a body at a pose) and the positions (r0, quaternion, joint angles). */
typedef struct {
  int valid, captured, body;
  double pos[7 + RBD_MAX_DOF];
  double tgt_R[9], tgt_p[3];
  rbd_inertia tgt;
} fk_key;

typedef struct {
  SUNContext ctx;
  N_Vector y;
  void *cvode;
  SUNNonlinearSolver nls;
  void *erk;        /* ARKODE ERKStep memory, for the method METHODS[erk_method] */
  int erk_method;
  fmu_instance *inst;
  rbd_data rd;
  fk_key rd_key;    /* what rd's rbd_fk part was computed from (fk_at) */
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

/* Whether rt->rd holds rbd_fk of the active model at the positions of x (fk_at). */
static int fk_current(const plant_vars *d, const plant_runtime *rt, const double *x) {
  const fk_key *k = &rt->rd_key;
  if (!k->valid || k->captured != d->captured ||
      memcmp(k->pos, x, (size_t)(7 + d->n) * sizeof(double)) != 0)
    return 0;
  return !d->captured ||
         (k->body == d->hand_body[0] && memcmp(k->tgt_R, d->tgt_R_in_body, sizeof k->tgt_R) == 0 &&
          memcmp(k->tgt_p, d->tgt_p_in_body, sizeof k->tgt_p) == 0 &&
          memcmp(&k->tgt, &d->target_inertia, sizeof k->tgt) == 0);
}

/* rbd_fk of the active model at the positions of the state x into rt->rd, unless rt->rd holds
 * it already: the first right-hand side of a step is at the state whose kinematics the previous
 * step's projection and outputs computed. A memo only (rbd_fk is a function of the key), so the
 * results are the same bits either way. */
static const rbd_model *fk_at(const plant_vars *d, plant_runtime *rt, const double *x) {
  const rbd_model *m = active_model(d);
  fk_key *k = &rt->rd_key;
  if (fk_current(d, rt, x)) return m;
  rbd_fk(m, &rt->rd, x + IX_R0, x + IX_Q0, x + IX_PHI);
  k->valid = 1;
  k->captured = d->captured;
  memcpy(k->pos, x, (size_t)(7 + d->n) * sizeof(double));
  k->body = d->hand_body[0];
  memcpy(k->tgt_R, d->tgt_R_in_body, sizeof k->tgt_R);
  memcpy(k->tgt_p, d->tgt_p_in_body, sizeof k->tgt_p);
  k->tgt = d->target_inertia;
  return m;
}

/* Positions and velocities of the active model's bodies at the state d->x, into rt->rd. */
static const rbd_model *state_kinematics(const plant_vars *d, plant_runtime *rt) {
  const rbd_model *m = fk_at(d, rt, d->x);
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
  const int n = d->n;
  const double *x = N_VGetArrayPointer(yv);
  double *xd = N_VGetArrayPointer(ydotv);
  const rbd_model *m = fk_at(d, rt, x);
  const double *u = x + IX_U(n);
  double e_abs = 0.0, tau_sq = 0.0, work = 0.0;
  int i;
  (void)t;
  memset(rt->Q, 0, 6 * sizeof(double));
  memcpy(rt->Q + 6, d->tau_applied, (size_t)n * sizeof(double));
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
    double p = d->tau_applied[i] * u[6 + i];
    e_abs += fabs(p);
    work += p;
    tau_sq += d->tau_applied[i] * d->tau_applied[i];
  }
  xd[IX_E(n)] = e_abs;
  xd[IX_E(n) + 1] = tau_sq;
  xd[IX_E(n) + 2] = work;
  /* recoverable: the integrator retries with a smaller step */
  return rbd_all_finite(xd, d->nx) ? 0 : 1;
}

/* ---- outputs ----------------------------------------------------------------------------- */

/* The torques the actuators apply: the inputs, each clipped to +-its URDF effort limit when
 * actuator.saturate is on (a joint without a limit, effort 0, is never clipped); the outputs
 * that depend on the torques directly: the count of clipped joints and the actuator power
 * tau . phidot of the applied torques. */
static void actuator_outputs(plant_vars *d) {
  const double *u = d->x + IX_U(d->n);
  int i, clipped = 0;
  d->power = 0.0;
  for (i = 0; i < d->n; ++i) {
    const double limit = d->robot.bodies[i + 1].effort_limit, tau = d->tau[i];
    double applied = tau;
    if (d->saturate && limit > 0.0 && fabs(tau) > limit) {
      applied = tau > 0.0 ? limit : -limit;
      ++clipped;
    }
    d->tau_applied[i] = applied;
    d->power += applied * u[6 + i];
  }
  d->saturated = (double)clipped;
}

/* Every output from the state d->x and its kinematics, already in rt->rd (rbd_fk and rbd_fk_vel
 * of the active model). */
static void outputs_from_kinematics(plant_vars *d, plant_runtime *rt) {
  const rbd_model *m = active_model(d);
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
  actuator_outputs(d);
  d->e_abs = x[IX_E(n)];
  d->tau_sq = x[IX_E(n) + 1];
  d->work = x[IX_E(n) + 2];
}

static void compute_outputs(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  state_kinematics(d, rt);
  outputs_from_kinematics(d, rt);
}

static int process_grasp_edge(fmu_instance *inst, double t);
static fmi2Status state_from_parameters(fmu_instance *inst, int quiet);

/* Outputs on demand. In Initialization Mode they follow the parameters. In Step Mode every
 * output but `power` was computed when the state last changed (at the end of a step, at a
 * capture or release, or it came with a restored FMU state), so a get after setting the torques
 * only updates `power`. A new edge of the grasp input is an event at this communication point:
 * the capture (or release) is applied, and the outputs recomputed, before they are read, so
 * whoever reads them next (a new controller) sees the state after the impulse. */
static fmi2Status update_outputs(fmu_instance *inst) {
  if (inst->state == FMU_STATE_INITIALIZATION) {
    state_from_parameters(inst, 1);
    return fmi2OK;
  }
  if (process_grasp_edge(inst, inst->time) == 0) actuator_outputs((plant_vars *)inst->vars);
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
  rt->rd_key.valid = 0; /* d->captured is set below */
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
  state_kinematics(d, rt);
  target_motion(d, rt, d->x, tR, tp, tv, tw);
  rbd_R_to_quat(tR, q);
  memcpy(tx, tp, 3 * sizeof(double));
  memcpy(tx + 3, q, 4 * sizeof(double));
  memcpy(tx + 7, tv, 3 * sizeof(double));
  memcpy(tx + 10, tw, 3 * sizeof(double));
  d->captured = 0;
  robot_momentum_ref(inst);
  compute_outputs(inst);
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS, "t=%g: target released by hand 1", t);
}

/* A rising edge of the grasp input captures the target, a falling edge releases it; either
 * recomputes the outputs. */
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
 * metric (M^-1 M_b^T = [I; 0]). Its size, accumulated in solver.projection_v (the linear part)
 * and solver.projection_w (the angular part, with a free target's), is the integrator's own
 * momentum drift (about 2e-18 m/s, rad/s per step with the Runge-Kutta methods). */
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
  const int n = d->n;
  double *x = d->x, *u = x + IX_U(n);
  double delta[6], Mu[6], P[3], L[3], a[36], corr_v = 0.0, corr_w = 0.0;
  const rbd_model *m;
  int i;
  (void)q4_normalize(x + IX_Q0, x + IX_Q0);
  m = state_kinematics(d, rt);
  /* M_b u is the momentum about the base origin, (P, L - r0 x P); the reference likewise is
   * (P_ref, L_ref - r0 x P_ref) */
  rbd_momentum(m, &rt->rd, P, L);
  v3_cross(x + IX_R0, P, Mu + 3);
  v3_cross(x + IX_R0, d->P_ref, delta + 3);
  for (i = 0; i < 3; ++i) {
    Mu[i] = P[i];
    Mu[3 + i] = L[i] - Mu[3 + i];
    delta[i] = d->P_ref[i];
    delta[3 + i] = d->L_ref[i] - delta[3 + i];
  }
  /* delta -= M_b u, then M_bb delta = delta (Cholesky of the base block of M) */
  rbd_base_inertia(m, &rt->rd, a);
  for (i = 0; i < 6; ++i) delta[i] -= Mu[i];
  if (rbd_la_potrf(a, 6) != 0) return -1; /* symmetric: row- = column-major */
  rbd_la_potrs(a, 6, delta);
  for (i = 0; i < 6; ++i) {
    u[i] += delta[i];
    if (i < 3)
      corr_v += delta[i] * delta[i];
    else
      corr_w += delta[i] * delta[i];
  }
  rbd_fk_vel(m, &rt->rd, u); /* the kinematics of the projected state, for the outputs */
  if (!d->captured) {
    double *tx = x + IX_T(n), R[9], Iw[9], b[3];
    (void)q4_normalize(tx + 3, tx + 3);
    rbd_quat_to_R(tx + 3, R);
    m3_congruence_sym(R, d->target_inertia.I, Iw);
    memcpy(b, d->Lt_ref, sizeof b);
    if (rbd_la_potrf(Iw, 3) != 0) return -1; /* symmetric: row- = column-major */
    rbd_la_potrs(Iw, 3, b);
    for (i = 0; i < 3; ++i) {
      corr_w += (b[i] - tx[10 + i]) * (b[i] - tx[10 + i]);
      tx[10 + i] = b[i];
    }
  }
  d->proj_v += sqrt(corr_v);
  d->proj_w += sqrt(corr_w);
  return 0;
}

/* ---- integrators --------------------------------------------------------------------------
 *
 * solver.method names one of these. An ERKStep method is an explicit Runge-Kutta pair whose
 * embedded lower-order solution gives the local error estimate ARKODE controls; with the first
 * step h it takes one internal step per period when that estimate passes the tolerances. */
typedef struct {
  const char *name;
  ARKODE_ERKTableID table; /* ARKODE_ERK_NONE: CVODE */
  const char *what;
} plant_method;

static const plant_method METHODS[] = {
    {"BS3", ARKODE_BOGACKI_SHAMPINE_4_2_3,
     "ARKODE ERKStep Bogacki-Shampine 3(2), 4 stages, 4 RHS per internal step"},
    {"DP5", ARKODE_DORMAND_PRINCE_7_4_5,
     "ARKODE ERKStep Dormand-Prince 5(4), 7 stages, 7 RHS per internal step"},
    {"V65", ARKODE_VERNER_8_5_6,
     "ARKODE ERKStep Verner 6(5), 8 stages, 8 RHS per internal step"},
    {"CVODE", ARKODE_ERK_NONE,
     "CVODE Adams-Moulton with fixed-point iteration, variable order from 1 at every step"},
};
#define N_METHODS ((int)(sizeof METHODS / sizeof METHODS[0]))

static int find_method(const char *name) {
  int k;
  for (k = 0; k < N_METHODS; ++k)
    if (strcmp(name, METHODS[k].name) == 0) return k;
  return -1;
}

/* "NAME (what), ..." of every method, for the description and the error messages. */
static void method_list(char *buf, size_t size) {
  size_t used = 0;
  int k;
  buf[0] = '\0';
  for (k = 0; k < N_METHODS && used < size; ++k) {
    int w = snprintf(buf + used, size - used, "%s%s (%s)", k ? "; " : "", METHODS[k].name,
                     METHODS[k].what);
    if (w < 0) break;
    used += (size_t)w;
  }
}

/* ---- FMI callbacks ----------------------------------------------------------------------- */

/* The robot from resources/ and the start values of the parameters (the scenario's). */
static int load_robot(fmu_instance *inst, const char *resource_dir) {
  plant_vars *d = (plant_vars *)inst->vars;
  const scn_defaults *scn = &SCN_DEFAULTS;
  char path[1200], err[256];
  snprintf(path, sizeof path, "%s%s", resource_dir, PLANT_ROBOT_RESOURCE);
  if (rbd_model_load_urdf(&d->robot, path, err, sizeof err) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "cannot load robot %s: %s", path, err);
    return -1;
  }
  d->n = d->robot.ndof;
  d->joined = d->robot;
  d->nx = IX_E(d->n) + 3;
  snprintf(d->hand_link[0], FMU_STRING_LEN, "%s", PLANT_HAND1_LINK);
  snprintf(d->hand_link[1], FMU_STRING_LEN, "%s", PLANT_HAND2_LINK);
  if (d->n == SCN_Q_START_N) memcpy(d->q_start, scn->q_start, sizeof scn->q_start);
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
  snprintf(d->method_name, FMU_STRING_LEN, "%s", PLANT_METHOD);
  d->method = find_method(d->method_name);
  if (d->method < 0) return -1;
  d->saturate = scn->saturate != 0.0;
  return 0;
}

/* A 3-vector Real variable "<prefix>%d.<field>" of hand / grasp point k. */
static int add_vec3(fmu_instance *inst, const char *fmt, int k, fmu_causality causality,
                    const char *unit, const char *description, double *value) {
  char name[32];
  snprintf(name, sizeof name, fmt, k + 1);
  return fmu_var_add_real_array(inst, name, 3, causality,
                                causality == FMU_PARAMETER ? FMU_FIXED : FMU_CONTINUOUS, unit,
                                NULL, description, NULL, value);
}

static void add_inputs(fmu_instance *inst, const char *const *jn, plant_vrs *vr) {
  plant_vars *d = (plant_vars *)inst->vars;
  vr->tau = fmu_var_add_real_array(inst, "tau", d->n, FMU_INPUT, FMU_CONTINUOUS, "N.m", NULL,
                                   "Joint torque (arm joints, then reaction wheels)", jn, d->tau);
  vr->grasp = fmu_var_add(inst, "grasp", FMU_BOOLEAN, FMU_INPUT, FMU_DISCRETE, NULL, NULL,
                          "Grasp command for hand 1: on a rising edge the target is captured "
                          "(perfectly inelastic, momentum kept), on a falling edge released",
                          &d->grasp);
}

static void add_parameters(fmu_instance *inst, const char *const *jn, plant_vrs *vr) {
  plant_vars *d = (plant_vars *)inst->vars;
  int k;
  vr->q_start = fmu_var_add_real_array(inst, "q_start", d->n, FMU_PARAMETER, FMU_FIXED, "rad",
                                       "deg", "Initial joint angle", jn, d->q_start);
  vr->qd_start = fmu_var_add_real_array(inst, "qd_start", d->n, FMU_PARAMETER, FMU_FIXED,
                                        "rad/s", NULL, "Initial joint rate", jn, d->qd_start);
  vr->base_r_start = fmu_var_add_real_array(inst, "base.r_start", 3, FMU_PARAMETER, FMU_FIXED,
                                            "m", NULL, "Initial base position, inertial frame",
                                            NULL, d->base_r_start);
  vr->base_quat_start = fmu_var_add_real_array(
      inst, "base.quat_start", 4, FMU_PARAMETER, FMU_FIXED, "1", NULL,
      "Initial base orientation, unit quaternion (w, x, y, z)", NULL, d->base_quat_start);
  vr->base_v_start = fmu_var_add_real_array(inst, "base.v_start", 3, FMU_PARAMETER, FMU_FIXED,
                                            "m/s", NULL,
                                            "Initial base linear velocity, inertial frame", NULL,
                                            d->base_v_start);
  vr->base_w_start = fmu_var_add_real_array(inst, "base.w_start", 3, FMU_PARAMETER, FMU_FIXED,
                                            "rad/s", NULL,
                                            "Initial base angular velocity, inertial frame", NULL,
                                            d->base_w_start);
  vr->target_mass = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "kg", NULL,
                                     "Target box mass", &d->target_mass, "target.mass");
  vr->target_size = fmu_var_add_real_array(inst, "target.size", 3, FMU_PARAMETER, FMU_FIXED, "m",
                                           NULL, "Target box edge lengths along its x, y, z axes",
                                           NULL, d->target_size);
  vr->target_r_start = fmu_var_add_real_array(inst, "target.r_start", 3, FMU_PARAMETER,
                                              FMU_FIXED, "m", NULL,
                                              "Initial target centre, inertial frame", NULL,
                                              d->target_r_start);
  vr->target_quat_start = fmu_var_add_real_array(
      inst, "target.quat_start", 4, FMU_PARAMETER, FMU_FIXED, "1", NULL,
      "Initial target orientation, unit quaternion (w, x, y, z)", NULL, d->target_quat_start);
  vr->target_v_start = fmu_var_add_real_array(inst, "target.v_start", 3, FMU_PARAMETER,
                                              FMU_FIXED, "m/s", NULL,
                                              "Initial target velocity, inertial frame", NULL,
                                              d->target_v_start);
  vr->target_w_start = fmu_var_add_real_array(inst, "target.w_start", 3, FMU_PARAMETER,
                                              FMU_FIXED, "rad/s", NULL,
                                              "Initial target angular velocity, inertial frame",
                                              NULL, d->target_w_start);
  for (k = 0; k < 2; ++k) {
    char name[32];
    vr->grasp_r_start[k] = add_vec3(
        inst, "grasp%d.r_start", k, FMU_PARAMETER, "m",
        k == 0 ? "Grasp point for hand 1 on the target at the start, inertial frame"
               : "Grasp point for hand 2 on the target at the start, inertial frame",
        d->grasp_start[k]);
    snprintf(name, sizeof name, "hand%d.link", k + 1);
    vr->hand_link[k] = fmu_var_add(
        inst, name, FMU_STRING, FMU_PARAMETER, FMU_FIXED, NULL, NULL,
        k == 0 ? "URDF link of hand 1 (the capturing hand)" : "URDF link of hand 2",
        d->hand_link[k]);
  }
  vr->rtol = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                              "Integrator relative tolerance, unless the experiment defines a "
                              "tolerance (see solver.rtol_effective)",
                              &d->rtol, "solver.rtol");
  vr->atol = fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "1", NULL,
                              "Integrator absolute tolerance, one number for every state in its SI "
                              "unit (m, rad, m/s, rad/s, J, N2.m2.s)",
                              &d->atol, "solver.atol");
  fmu_var_add_real(inst, FMU_PARAMETER, FMU_FIXED, "s", NULL,
                   "Integrator maximum internal step (0: none)", &d->max_step, "solver.maxStep");
  {
    char desc[1024];
    int len = snprintf(desc, sizeof desc, "Integration method over each step, one of: ");
    method_list(desc + len, sizeof desc - (size_t)len);
    fmu_var_add(inst, "solver.method", FMU_STRING, FMU_PARAMETER, FMU_FIXED, NULL, NULL, desc,
                d->method_name);
  }
}

/* The base's, the joints' and the hands' outputs. */
static void add_robot_outputs(fmu_instance *inst, const char *const *jn, plant_vrs *vr) {
  plant_vars *d = (plant_vars *)inst->vars;
  int k;
  vr->base_r = fmu_var_add_real_array(inst, "base.r", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                                      "Base position, inertial frame", NULL, d->base_r);
  vr->base_quat = fmu_var_add_real_array(inst, "base.quat", 4, FMU_OUTPUT, FMU_CONTINUOUS, "1",
                                         NULL, "Base orientation, unit quaternion (w, x, y, z)",
                                         NULL, d->base_quat);
  vr->base_v = fmu_var_add_real_array(inst, "base.v", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m/s", NULL,
                                      "Base linear velocity, inertial frame", NULL, d->base_v);
  vr->base_w = fmu_var_add_real_array(inst, "base.w", 3, FMU_OUTPUT, FMU_CONTINUOUS, "rad/s",
                                      NULL, "Base angular velocity, inertial frame", NULL,
                                      d->base_w);
  vr->q = fmu_var_add_real_array(inst, "q", d->n, FMU_OUTPUT, FMU_CONTINUOUS, "rad", "deg",
                                 "Joint angle", jn, d->q);
  vr->qd = fmu_var_add_real_array(inst, "qd", d->n, FMU_OUTPUT, FMU_CONTINUOUS, "rad/s", NULL,
                                  "Joint rate", jn, d->qd);
  for (k = 0; k < 2; ++k) {
    char name[32];
    vr->hand_r[k] = add_vec3(inst, "hand%d.r", k, FMU_OUTPUT, "m",
                             "Hand position, inertial frame", d->hand_r[k]);
    snprintf(name, sizeof name, "hand%d.quat", k + 1);
    vr->hand_quat[k] = fmu_var_add_real_array(inst, name, 4, FMU_OUTPUT, FMU_CONTINUOUS, "1",
                                              NULL,
                                              "Hand orientation, unit quaternion (w, x, y, z)",
                                              NULL, d->hand_quat[k]);
    vr->hand_v[k] = add_vec3(inst, "hand%d.v", k, FMU_OUTPUT, "m/s",
                             "Hand linear velocity, inertial frame", d->hand_v[k]);
    vr->hand_w[k] = add_vec3(inst, "hand%d.w", k, FMU_OUTPUT, "rad/s",
                             "Hand angular velocity, inertial frame", d->hand_w[k]);
  }
}

/* The target's and the grasp points' outputs, then the joint positions. */
static void add_target_outputs(fmu_instance *inst, const char *const *jn, plant_vrs *vr) {
  plant_vars *d = (plant_vars *)inst->vars;
  int k, i;
  vr->target_r = fmu_var_add_real_array(inst, "target.r", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m",
                                        NULL, "Target centre, inertial frame", NULL, d->target_r);
  vr->target_quat = fmu_var_add_real_array(inst, "target.quat", 4, FMU_OUTPUT, FMU_CONTINUOUS,
                                           "1", NULL,
                                           "Target orientation, unit quaternion (w, x, y, z)",
                                           NULL, d->target_quat);
  vr->target_v = fmu_var_add_real_array(inst, "target.v", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m/s",
                                        NULL, "Target centre velocity, inertial frame", NULL,
                                        d->target_v);
  vr->target_w = fmu_var_add_real_array(inst, "target.w", 3, FMU_OUTPUT, FMU_CONTINUOUS,
                                        "rad/s", NULL, "Target angular velocity, inertial frame",
                                        NULL, d->target_w);
  for (k = 0; k < 2; ++k) {
    vr->grasp_r[k] = add_vec3(inst, "grasp%d.r", k, FMU_OUTPUT, "m",
                              k == 0 ? "Grasp point of hand 1 on the target, inertial frame"
                                     : "Grasp point of hand 2 on the target, inertial frame",
                              d->grasp_r[k]);
    vr->grasp_v[k] = add_vec3(inst, "grasp%d.v", k, FMU_OUTPUT, "m/s",
                              k == 0 ? "Velocity of the grasp point of hand 1, inertial frame"
                                     : "Velocity of the grasp point of hand 2, inertial frame",
                              d->grasp_v[k]);
  }
  for (i = 0; i < d->n; ++i) {
    char name[RBD_NAME_LEN + 8], desc[RBD_NAME_LEN + 64];
    int first;
    snprintf(name, sizeof name, "%s.r", jn[i]);
    snprintf(desc, sizeof desc, "Position of joint %s (its child link frame), inertial frame",
             jn[i]);
    first = fmu_var_add_real_array(inst, name, 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL, desc,
                                   NULL, d->joint_r[i]);
    if (i == 0) vr->joint_r = first;
  }
}

/* The scalar Real outputs, in the order of the description: the solver's counts and accumulated
 * corrections change only at communication points (discrete), KE_lost only at a capture. */
typedef struct {
  const char *name;
  fmu_variability variability;
  const char *unit;
  const char *description;
  size_t at;    /* offsetof(plant_vars, ...) */
  size_t vr_at; /* offsetof(plant_vrs, ...) */
} scalar_output;

#define SCALAR(name, variability, unit, description, field, vr_field)                        \
  {(name), (variability), (unit), (description), offsetof(plant_vars, field),                 \
   offsetof(plant_vrs, vr_field)}
static const scalar_output SCALAR_OUTPUTS[] = {
    SCALAR("KE", FMU_CONTINUOUS, "J", "Kinetic energy of robot and target", ke, ke),
    SCALAR("KE_lost", FMU_DISCRETE, "J", "Kinetic energy dissipated by captures so far",
           ke_lost, ke_lost),
    SCALAR("E_abs", FMU_CONTINUOUS, "J",
           "Absolute actuator energy: integral of sum_i |tau_i qd_i| dt", e_abs, e_abs),
    SCALAR("tau_sq_int", FMU_CONTINUOUS, "N2.m2.s", "Integral of |tau|^2 dt", tau_sq, tau_sq),
    SCALAR("work", FMU_CONTINUOUS, "J",
           "Signed actuator work: integral of tau . qd dt (equals the change of kinetic energy "
           "plus KE_lost)",
           work, work),
    SCALAR("solver.nSteps", FMU_DISCRETE, "1", "Integrator internal steps taken so far (a count)",
           solver_steps, n_steps),
    SCALAR("solver.nRHS", FMU_DISCRETE, "1",
           "Integrator right-hand-side evaluations so far (a count)", solver_rhs, n_rhs),
    SCALAR("solver.projection_v", FMU_DISCRETE, "m/s",
           "Sum over steps of the base linear-velocity correction that projects the state back "
           "onto constant momentum: the integrator's own linear momentum drift",
           proj_v, proj_v),
    SCALAR("power", FMU_CONTINUOUS, "W", "Actuator power tau . qd", power, power),
    SCALAR("solver.projection_w", FMU_DISCRETE, "rad/s",
           "Sum over steps of the angular-velocity correction (the base's and a free target's) "
           "that projects the state back onto constant angular momentum: the integrator's own "
           "drift",
           proj_w, proj_w),
};

/* Momentum, energy and the solver's outputs. */
static void add_balance_outputs(fmu_instance *inst, plant_vrs *vr) {
  plant_vars *d = (plant_vars *)inst->vars;
  int k;
  vr->captured = fmu_var_add(inst, "captured", FMU_BOOLEAN, FMU_OUTPUT, FMU_DISCRETE, NULL, NULL,
                             "True while the target is held by hand 1", &d->captured_out);
  vr->P = fmu_var_add_real_array(inst, "P", 3, FMU_OUTPUT, FMU_CONTINUOUS, "kg.m/s", NULL,
                                 "Total linear momentum (robot and target), eq. (9)", NULL, d->P);
  vr->L = fmu_var_add_real_array(inst, "L", 3, FMU_OUTPUT, FMU_CONTINUOUS, "kg.m2/s", NULL,
                                 "Total angular momentum about the inertial origin, eq. (10)",
                                 NULL, d->L);
  vr->com = fmu_var_add_real_array(inst, "com", 3, FMU_OUTPUT, FMU_CONTINUOUS, "m", NULL,
                                   "Centre of mass of robot and target, inertial frame", NULL,
                                   d->com);
  for (k = 0; k < (int)(sizeof SCALAR_OUTPUTS / sizeof SCALAR_OUTPUTS[0]); ++k) {
    const scalar_output *o = &SCALAR_OUTPUTS[k];
    *(int *)((char *)vr + o->vr_at) =
        fmu_var_add_real(inst, FMU_OUTPUT, o->variability, o->unit, NULL, o->description,
                         (double *)((char *)d + o->at), "%s", o->name);
  }
}

/* The tolerances the integrator uses (the policy is in effective_tolerances). */
static void add_effective_tolerances(fmu_instance *inst, plant_vrs *vr) {
  plant_vars *d = (plant_vars *)inst->vars;
  vr->rtol_eff = fmu_var_add_real(inst, FMU_CALCULATED_PARAMETER, FMU_FIXED, "1", NULL,
                                  "The relative tolerance the integrator uses: the "
                                  "experiment's tolerance when the importer defines one, "
                                  "else solver.rtol",
                                  &d->rtol_eff, "solver.rtol_effective");
  vr->atol_eff = fmu_var_add_real(inst, FMU_CALCULATED_PARAMETER, FMU_FIXED, "1", NULL,
                                  "The absolute tolerance the integrator uses: solver.atol",
                                  &d->atol_eff, "solver.atol_effective");
}

/* The actuators' saturation: the switch and how many joints it clips (after every other variable,
 * so that their value references are those of a plant without it). */
static void add_actuator(fmu_instance *inst, plant_vrs *vr) {
  plant_vars *d = (plant_vars *)inst->vars;
  vr->saturate = fmu_var_add(inst, "actuator.saturate", FMU_BOOLEAN, FMU_PARAMETER, FMU_FIXED,
                             NULL, NULL,
                             "Clip each torque input to +-its joint's URDF effort limit (<limit "
                             "effort>) before it acts; a joint without one is never clipped",
                             &d->saturate);
  vr->saturated = fmu_var_add_real(inst, FMU_OUTPUT, FMU_DISCRETE, "1", NULL,
                                   "Number of joints whose torque input actuator.saturate clips "
                                   "over the step from this communication point (a count)",
                                   &d->saturated, "actuator.saturated");
}

static int build(fmu_instance *inst, const char *resource_dir) {
  plant_vars *d = (plant_vars *)inst->vars;
  const char *jn[RBD_MAX_DOF];
  plant_vrs vr;
  int i;
  if (load_robot(inst, resource_dir) != 0) return -1;
  for (i = 0; i < d->n; ++i) jn[i] = d->robot.bodies[i + 1].joint_name;
  /* The plant has no end of its own: its stopTime is the individual run's, the scenario's
   * reference run, which the rac_controller's description states too, so that an importer that
   * connects the two and follows both descriptions runs that run. The step is the control
   * period (the torques are held over it), the tolerance solver.rtol's default. */
  fmu_set_default_experiment(inst, 0.0, SCN_INDIVIDUAL_DURATION, SCN_PERIOD, PLANT_RTOL);
  add_inputs(inst, jn, &vr);
  add_parameters(inst, jn, &vr);
  add_robot_outputs(inst, jn, &vr);
  add_target_outputs(inst, jn, &vr);
  add_balance_outputs(inst, &vr);
  add_effective_tolerances(inst, &vr);
  add_actuator(inst, &vr);
  if (inst->vt.overflow) return -1;
  return plant_declare_dependencies(inst, &d->robot, &vr);
}

/* SUNDIALS' own error messages (ARKODE's, CVODE's) go to the importer's logger (category logSolver / errors). */
static void cvode_err(int code, const char *module, const char *function, char *msg, void *user) {
  fmu_instance *inst = ((plant_runtime *)user)->inst;
  fmu_log(inst, code < 0 ? fmi2Error : fmi2Warning,
          code < 0 ? FMU_LOG_STATUS_ERROR : FMU_LOG_STATUS_WARNING, "%s %s: %s", module,
          function, msg);
}

/* The ERKStep memory for METHODS[k], created when the method changes (a restored FMU state can
 * bring another one): ERKStep sizes its stage workspace by the first table it integrates with. */
static int erk_ready(plant_runtime *rt, int k) {
  if (rt->erk && rt->erk_method == k) return 0;
  if (rt->erk) ERKStepFree(&rt->erk);
  rt->erk_method = -1;
  rt->erk = ERKStepCreate(rhs, 0.0, rt->y, rt->ctx);
  if (!rt->erk || ERKStepSetTableNum(rt->erk, METHODS[k].table) != ARK_SUCCESS ||
      ERKStepSetUserData(rt->erk, rt) != ARK_SUCCESS ||
      ERKStepSetErrHandlerFn(rt->erk, cvode_err, rt) != ARK_SUCCESS ||
      ERKStepSetMaxNumSteps(rt->erk, PLANT_MAX_NUM_STEPS) != ARK_SUCCESS ||
      ERKStepSetInterpolantDegree(rt->erk, 1) != ARK_SUCCESS)
    return -1;
  rt->erk_method = k;
  return 0;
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
  rt->erk_method = -1;
  /* the default method's memory now, not in the first step */
  return METHODS[d->method].table == ARKODE_ERK_NONE ? 0 : erk_ready(rt, d->method);
}

static void runtime_free(fmu_instance *inst) {
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  if (!rt) return;
  if (rt->cvode) CVodeFree(&rt->cvode);
  if (rt->erk) ERKStepFree(&rt->erk);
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

/* ---- tolerance policy ------------------------------------------------------------------------
 *
 * The importer's tolerance (fmi2SetupExperiment, fmi3EnterInitializationMode), when it defines
 * one, is honoured as FMI says: it is the integrator's relative tolerance, in place of
 * solver.rtol; the absolute tolerance stays solver.atol. The tolerances in use are the
 * calculated parameters solver.rtol_effective and solver.atol_effective, logged once when
 * initialisation ends, with a warning (and fmi2Warning) when the importer's tolerance is looser
 * than the description's DefaultExperiment tolerance (solver.rtol's default), since the results
 * then differ from the package's reference runs. */
static void effective_tolerances(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  d->rtol_eff = inst->tolerance_defined ? inst->tolerance : d->rtol;
  d->atol_eff = d->atol;
}

static fmi2Status warn_if_loose(fmu_instance *inst) {
  const plant_vars *d = (const plant_vars *)inst->vars;
  const double reference = inst->vt.experiment.tolerance;
  if (!inst->tolerance_defined || !(d->rtol_eff > reference)) return fmi2OK;
  fmu_log(inst, fmi2Warning, FMU_LOG_STATUS_WARNING,
          "the experiment's tolerance %g is looser than this FMU's default %g (DefaultExperiment "
          "tolerance, solver.rtol): the integrator works at rtol %g and the results differ from "
          "the reference runs; leave the tolerance undefined or pass %g",
          d->rtol_eff, reference, d->rtol_eff, reference);
  return fmi2Warning;
}

/* d->method from solver.method: 0, or -1 (logged unless quiet) for an unknown name. */
static int check_method(fmu_instance *inst, int quiet) {
  plant_vars *d = (plant_vars *)inst->vars;
  char list[512];
  d->method = find_method(d->method_name);
  if (d->method >= 0) return 0;
  method_list(list, sizeof list);
  if (!quiet)
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "solver.method '%s' is none of: %s",
            d->method_name, list);
  return -1;
}

/* The initial state from the parameters (fmi2ExitInitializationMode, and the outputs while in
 * Initialization Mode). quiet: do not log invalid parameters (an output read in
 * Initialization Mode just shows zeros until they are valid). */
static fmi2Status state_from_parameters(fmu_instance *inst, int quiet) {
  plant_vars *d = (plant_vars *)inst->vars;
  const int n = d->n;
  double *x = d->x, tq[4], R[9];
  int k;
  if (check_parameters(inst, quiet) != 0 || check_method(inst, quiet) != 0) return fmi2Error;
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
  d->solver_steps = d->solver_rhs = d->proj_v = d->proj_w = 0.0;
  effective_tolerances(inst);
  robot_momentum_ref(inst);
  compute_outputs(inst);
  return fmi2OK;
}

static fmi2Status exit_initialization(fmu_instance *inst) {
  plant_vars *d = (plant_vars *)inst->vars;
  fmi2Status s = state_from_parameters(inst, 0);
  if (s != fmi2OK) return s;
  fmu_log(inst, fmi2OK, FMU_LOG_EVENTS,
          "initialised: %d joints, robot mass %g kg, target mass %g kg; method %s (%s), "
          "rtol %g (%s), atol %g (solver.atol)",
          d->n, rbd_model_total_mass(&d->robot), d->target_mass, METHODS[d->method].name,
          METHODS[d->method].what, d->rtol_eff,
          inst->tolerance_defined ? "the experiment's tolerance" : "solver.rtol", d->atol_eff);
  return warn_if_loose(inst);
}

/* What integrate_erk / integrate_cvode return when the integrator could not be set up (below
 * every ARKODE and CVODE return flag). */
#define SETUP_FAILED (-1000)

/* rt->y from t to t + h by ERKStep, first internal step h (or solver.maxStep). Returns the
 * ARKODE flag (< 0: failed, or SETUP_FAILED); *tret is where it stopped. */
static int integrate_erk(fmu_instance *inst, double t, double h, double *tret, long *nsteps,
                         long *nrhs) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const double h0 = d->max_step > 0.0 && d->max_step < h ? d->max_step : h;
  sunrealtype tr = t;
  int flag;
  if (erk_ready(rt, d->method) != 0 || ERKStepReInit(rt->erk, rhs, t, rt->y) != ARK_SUCCESS ||
      ERKStepSStolerances(rt->erk, d->rtol_eff, d->atol_eff) != ARK_SUCCESS ||
      ERKStepSetMaxStep(rt->erk, d->max_step) != ARK_SUCCESS ||
      ERKStepSetInitStep(rt->erk, h0) != ARK_SUCCESS ||
      ERKStepSetStopTime(rt->erk, t + h) != ARK_SUCCESS)
    return SETUP_FAILED;
  flag = ERKStepEvolve(rt->erk, t + h, rt->y, &tr, ARK_NORMAL);
  ERKStepGetNumSteps(rt->erk, nsteps);
  ERKStepGetNumRhsEvals(rt->erk, nrhs);
  *tret = (double)tr;
  return flag;
}

/* The same by CVODE (Adams-Moulton), re-initialised at t. */
static int integrate_cvode(fmu_instance *inst, double t, double h, double *tret, long *nsteps,
                           long *nrhs) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  sunrealtype tr = t;
  int flag;
  if (CVodeReInit(rt->cvode, t, rt->y) != CV_SUCCESS ||
      CVodeSStolerances(rt->cvode, d->rtol_eff, d->atol_eff) != CV_SUCCESS ||
      CVodeSetMaxStep(rt->cvode, d->max_step) != CV_SUCCESS ||
      CVodeSetStopTime(rt->cvode, t + h) != CV_SUCCESS)
    return SETUP_FAILED;
  flag = CVode(rt->cvode, t + h, rt->y, &tr, CV_NORMAL);
  CVodeGetNumSteps(rt->cvode, nsteps);
  CVodeGetNumRhsEvals(rt->cvode, nrhs);
  *tret = (double)tr;
  return flag;
}

/* |v| and max_i |v_i| of the n torques, for the failure message. */
static double vec_norm(const double *v, int n) {
  double s = 0.0;
  int i;
  for (i = 0; i < n; ++i) s += v[i] * v[i];
  return sqrt(s);
}

static double vec_max_abs(const double *v, int n) {
  double m = 0.0;
  int i;
  for (i = 0; i < n; ++i) m = fabs(v[i]) > m ? fabs(v[i]) : m;
  return m;
}

/* d->x over [t, t + h) by solver.method; 0, or -1 after logging why (d->x unchanged). */
static int integrate(fmu_instance *inst, double t, double h, long *nsteps, long *nrhs) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const plant_method *pm;
  double tret = t;
  int flag, cvode;
  if (d->method < 0 || d->method >= N_METHODS) { /* only a corrupted FMU state has that */
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: no integration method %d", t,
            d->method);
    return -1;
  }
  pm = &METHODS[d->method];
  cvode = pm->table == ARKODE_ERK_NONE;
  memcpy(N_VGetArrayPointer(rt->y), d->x, (size_t)d->nx * sizeof(double));
  flag = (cvode ? integrate_cvode : integrate_erk)(inst, t, h, &tret, nsteps, nrhs);
  if (flag == SETUP_FAILED) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: the integrator %s could not be set up",
            t, pm->name);
    return -1;
  }
  if (flag < 0) {
    /* SUNDIALS allocates the name; freed here */
    char *flag_name = cvode ? CVodeGetReturnFlagName(flag) : ERKStepGetReturnFlagName(flag);
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: %s failed over [%g, %g] at t=%g: %s (flag %d) with the torques given, |tau| = "
            "%g N m (max |tau_i| %g N m): a diverging controller? The state is left at the start "
            "of the step",
            t, cvode ? "CVODE" : "ARKODE ERKStep", t, t + h, tret,
            flag_name ? flag_name : "?", flag, vec_norm(d->tau, d->n), vec_max_abs(d->tau, d->n));
    free(flag_name);
    return -1;
  }
  memcpy(d->x, N_VGetArrayPointer(rt->y), (size_t)d->nx * sizeof(double));
  return 0;
}

static fmi2Status do_step(fmu_instance *inst, double t, double h) {
  plant_vars *d = (plant_vars *)inst->vars;
  plant_runtime *rt = (plant_runtime *)inst->runtime;
  const int n = d->n;
  long nsteps = 0, nrhs = 0;
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(d->tau[i])) {
      fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR, "t=%g: input tau[%d] is not finite", t, i + 1);
      return fmi2Error;
    }
  if (process_grasp_edge(inst, t) != 0) return fmi2Error;
  actuator_outputs(d); /* the torques applied over the step */
  if (integrate(inst, t, h, &nsteps, &nrhs) != 0) return fmi2Error;
  if (project_invariants(inst) != 0) {
    fmu_log(inst, fmi2Error, FMU_LOG_STATUS_ERROR,
            "t=%g: the base inertia is not positive definite (degenerate model)", t);
    return fmi2Error;
  }
  d->solver_steps += (double)nsteps;
  d->solver_rhs += (double)nrhs;
  outputs_from_kinematics(d, rt);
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
    PLANT_FIELD(Lt_ref, FMU_FIELD_DOUBLES),   PLANT_FIELD(method, FMU_FIELD_INDEX),
    {NULL, 0, 0, FMU_FIELD_DOUBLES}};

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
  if (d->method < 0 || d->method != find_method(d->method_name))
    return "the integration method index does not match solver.method";
  if (!(d->rtol_eff > 0.0 && d->atol_eff > 0.0))
    return "the effective tolerances are not positive";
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
  if (d->method < -1 || d->method >= N_METHODS)
    return snprintf(why, size, "method: %d is not an integration method index", d->method), -1;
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
