/* structure.c -- the plant's ModelStructure (structure.h).
 *
 * At communication points (<Outputs>) every output is a function of the state, so none depends
 * on an input, except: `power` = tau . qd depends on the torques, `actuator.saturated` (how many
 * torques actuator.saturate clips) on those of the joints with an effort limit, and a grasp edge
 * is applied at the communication point where it is set (model.c), so every velocity and what is
 * computed from the velocities (KE, KE_lost, power) and `captured` depend on `grasp`. Positions,
 * the momentum (which the capture keeps), the energy integrals and the solver's counters do not.
 *
 * In Initialization Mode (<InitialUnknowns>) the outputs follow the parameters: the state is the
 * one of the *_start values, the torques enter `power` and `actuator.saturated` only (and so does
 * actuator.saturate when a joint has an effort limit), and `grasp` acts from the first
 * communication point on. A dependency is structural -- it holds for every value of the
 * parameters -- and is left out only where the robot model makes it vanish identically: a point
 * on the axis of the revolute joint that turns it (the next joint's position, a centre of mass on
 * its joint's axis) and a body symmetric about that axis. The hands' outputs list every joint:
 * hand{1,2}.link, a String parameter, may name any link. */
#include <math.h>
#include <string.h>

#include "config.h"
#include "rbd_math.h"
#include "structure.h"

/* ---- sets of knowns ----------------------------------------------------------------------- */

/* The knowns (value references) one unknown depends on, being collected. */
typedef struct {
  unsigned char on[PLANT_MAX_VARS];
} known_set;

static void ks_clear(known_set *s) { memset(s->on, 0, sizeof s->on); }

/* Elements [0, n) of the group at first. */
static void ks_range(known_set *s, int first, int n) {
  int k;
  if (first < 0) return;
  for (k = 0; k < n; ++k) s->on[first + k] = 1;
}

/* Element i of the group at first. */
static void ks_elem(known_set *s, int first, int i) {
  if (first >= 0) s->on[first + i] = 1;
}

/* The two elements of the 3-vector at first other than i (what component i of a cross product
 * with that vector depends on). */
static void ks_others(known_set *s, int first, int i) {
  ks_elem(s, first, (i + 1) % 3);
  ks_elem(s, first, (i + 2) % 3);
}

/* The set becomes unknown vr's dependencies in Initialization Mode. */
static int ks_declare(fmu_instance *inst, const known_set *s, int vr) {
  fmi2ValueReference list[PLANT_MAX_VARS];
  int k, n = 0;
  for (k = 0; k < inst->vt.nvars && k < PLANT_MAX_VARS; ++k)
    if (s->on[k]) list[n++] = (fmi2ValueReference)k;
  return fmu_var_add_deps(inst, vr, list, n, FMU_DEP_INIT);
}

/* Initial unknowns [out, out + n) that are element-wise copies of knowns [in, in + n). */
static int declare_copies(fmu_instance *inst, int out, int in, int n) {
  int k, rc = 0;
  for (k = 0; k < n; ++k) {
    fmi2ValueReference dep = (fmi2ValueReference)(in + k);
    rc |= fmu_var_add_deps(inst, out + k, &dep, 1, FMU_DEP_INIT);
  }
  return rc;
}

/* Initial unknowns [out, out + n) that each depend on the whole set. */
static int declare_each(fmu_instance *inst, const known_set *s, int out, int n) {
  int k, rc = 0;
  for (k = 0; k < n; ++k) rc |= ks_declare(inst, s, out + k);
  return rc;
}

/* ---- what the robot model makes vanish ----------------------------------------------------- */

/* Whether body b is body j or below it. */
static int in_subtree(const rbd_model *m, int b, int j) {
  for (; b >= 0; b = m->bodies[b].parent)
    if (b == j) return 1;
  return 0;
}

/* Whether the joint of body j moves the point p of body j (in j's frame): a prismatic joint moves
 * every point, a revolute one those off its axis (which passes through the body frame origin). */
static int joint_moves_point(const rbd_model *m, int j, const double p[3]) {
  const rbd_body *b = &m->bodies[j];
  double c[3];
  if (b->joint_type != RBD_JOINT_REVOLUTE) return 1;
  v3_cross(b->axis, p, c);
  return sqrt(v3_dot(c, c)) > 1e-12 * (1.0 + sqrt(v3_dot(p, p)));
}

/* Whether a body's inertia about its centre of mass is symmetric about the unit axis a:
 * I = lambda a a^T + alpha (E - a a^T). */
static int axisymmetric(const rbd_inertia *in, const double a[3]) {
  const double *I = in->I;
  double lambda = 0.0, alpha, scale = fabs(I[0]) + fabs(I[4]) + fabs(I[8]);
  int r, c;
  for (r = 0; r < 3; ++r)
    for (c = 0; c < 3; ++c) lambda += a[r] * I[3 * r + c] * a[c];
  alpha = 0.5 * (I[0] + I[4] + I[8] - lambda);
  for (r = 0; r < 3; ++r)
    for (c = 0; c < 3; ++c) {
      double model = lambda * a[r] * a[c] + alpha * ((r == c ? 1.0 : 0.0) - a[r] * a[c]);
      if (fabs(I[3 * r + c] - model) > 1e-12 * scale) return 0;
    }
  return 1;
}

/* Whether a body strictly below body j has mass (its centre of mass is off j's axis at a generic
 * configuration). */
static int mass_below(const rbd_model *m, int j) {
  int b;
  for (b = 0; b < m->nbodies; ++b)
    if (b != j && in_subtree(m, b, j) && m->bodies[b].inertia.mass > 0) return 1;
  return 0;
}

/* Whether turning joint j (body j) moves a centre of mass: the centre of mass of the robot and
 * its linear momentum depend on that joint's angle and rate. */
static int moves_mass(const rbd_model *m, int j) {
  const rbd_body *b = &m->bodies[j];
  return mass_below(m, j) || (b->inertia.mass > 0 && joint_moves_point(m, j, b->inertia.com));
}

/* Whether joint j's angle changes the world inertia of its subtree: the angular momentum and the
 * kinetic energy depend on it. */
static int moves_inertia(const rbd_model *m, int j) {
  const rbd_body *b = &m->bodies[j];
  return moves_mass(m, j) ||
         (b->joint_type == RBD_JOINT_REVOLUTE && !axisymmetric(&b->inertia, b->axis));
}

/* Whether joint j's rate carries mass: the angular momentum and the kinetic energy depend on it. */
static int carries_mass(const rbd_model *m, int j) {
  return m->bodies[j].inertia.mass > 0 || mass_below(m, j);
}

/* The number of joints with an effort limit (the only ones actuator.saturate clips) and, if
 * limited is not NULL, their indices (0-based). */
static int effort_limits(const rbd_model *m, int *limited) {
  int j, n = 0;
  for (j = 1; j < m->nbodies; ++j)
    if (m->bodies[j].effort_limit > 0.0) {
      if (limited) limited[n] = j - 1;
      ++n;
    }
  return n;
}

/* ---- the initial unknowns ------------------------------------------------------------------- */

/* Joint angles (test = moves_mass / moves_inertia) or rates (carries_mass) into the set. */
static void ks_joints(known_set *s, const rbd_model *m, int first,
                      int (*test)(const rbd_model *, int)) {
  int j;
  for (j = 1; j < m->nbodies; ++j)
    if (test(m, j)) ks_elem(s, first, j - 1);
}

/* The target's quantities: copies of its *_start values; the grasp points' velocities
 * v_t + w_t x (g - r_t). */
static int declare_target(fmu_instance *inst, const plant_vrs *vr) {
  known_set s;
  int rc = 0, k, i;
  rc |= declare_copies(inst, vr->target_r, vr->target_r_start, 3);
  rc |= declare_copies(inst, vr->target_v, vr->target_v_start, 3);
  rc |= declare_copies(inst, vr->target_w, vr->target_w_start, 3);
  ks_clear(&s);
  ks_range(&s, vr->target_quat_start, 4);
  rc |= declare_each(inst, &s, vr->target_quat, 4);
  for (k = 0; k < 2; ++k) {
    rc |= declare_copies(inst, vr->grasp_r[k], vr->grasp_r_start[k], 3);
    for (i = 0; i < 3; ++i) {
      ks_clear(&s);
      ks_elem(&s, vr->target_v_start, i);
      ks_others(&s, vr->target_w_start, i);
      ks_others(&s, vr->grasp_r_start[k], i);
      ks_others(&s, vr->target_r_start, i);
      rc |= ks_declare(inst, &s, vr->grasp_v[k] + i);
    }
  }
  return rc;
}

/* Hand k's pose and velocity, for any link hand{k}.link may name: every joint's angle and rate,
 * the base orientation; position component i the base's; velocity component i the base's linear
 * velocity i and the other two components of its angular velocity (w0 x (p - r0)). */
static int declare_hand(fmu_instance *inst, const plant_vrs *vr, int n, int k) {
  known_set s;
  int rc = 0, i;
  for (i = 0; i < 3; ++i) {
    ks_clear(&s);
    ks_elem(&s, vr->hand_link[k], 0);
    ks_range(&s, vr->base_quat_start, 4);
    ks_range(&s, vr->q_start, n);
    if (i == 0) rc |= declare_each(inst, &s, vr->hand_quat[k], 4);
    ks_elem(&s, vr->base_r_start, i);
    rc |= ks_declare(inst, &s, vr->hand_r[k] + i);
    s.on[vr->base_r_start + i] = 0;
    ks_range(&s, vr->qd_start, n);
    ks_elem(&s, vr->base_w_start, i);
    rc |= ks_declare(inst, &s, vr->hand_w[k] + i);
    s.on[vr->base_w_start + i] = 0;
    ks_elem(&s, vr->base_v_start, i);
    ks_others(&s, vr->base_w_start, i);
    rc |= ks_declare(inst, &s, vr->hand_v[k] + i);
  }
  return rc;
}

/* The position of joint j (its body frame origin): the base pose and the angles of the joints
 * above it; the joint right above it only when its origin is off that joint's axis. */
static int declare_joint_positions(fmu_instance *inst, const rbd_model *m, const plant_vrs *vr) {
  known_set s;
  int rc = 0, j, i;
  for (j = 1; j < m->nbodies; ++j)
    for (i = 0; i < 3; ++i) {
      int a, parent = m->bodies[j].parent;
      ks_clear(&s);
      ks_elem(&s, vr->base_r_start, i);
      ks_range(&s, vr->base_quat_start, 4);
      for (a = parent; a > 0; a = m->bodies[a].parent)
        if (a != parent || joint_moves_point(m, a, m->bodies[j].p_joint))
          ks_elem(&s, vr->q_start, a - 1);
      rc |= ks_declare(inst, &s, vr->joint_r + 3 * (j - 1) + i);
    }
  return rc;
}

/* Centre of mass (component i: the base position's and the target centre's), linear momentum
 * (component i: the base's linear velocity i, the other components of its angular velocity, the
 * target's velocity i) of robot and target. */
static int declare_com_and_momentum(fmu_instance *inst, const rbd_model *m, const plant_vrs *vr) {
  known_set s;
  int rc = 0, i;
  for (i = 0; i < 3; ++i) {
    ks_clear(&s);
    ks_range(&s, vr->base_quat_start, 4);
    ks_joints(&s, m, vr->q_start, moves_mass);
    ks_elem(&s, vr->target_mass, 0);
    ks_elem(&s, vr->base_r_start, i);
    ks_elem(&s, vr->target_r_start, i);
    rc |= ks_declare(inst, &s, vr->com + i);
    s.on[vr->base_r_start + i] = s.on[vr->target_r_start + i] = 0;
    ks_joints(&s, m, vr->qd_start, moves_mass);
    ks_elem(&s, vr->base_v_start, i);
    ks_others(&s, vr->base_w_start, i);
    ks_elem(&s, vr->target_v_start, i);
    rc |= ks_declare(inst, &s, vr->P + i);
  }
  return rc;
}

/* What the angular momentum and the kinetic energy share: the orientations, the world inertias
 * (joint angles that change them), every rate that carries mass, the target's inertia, angular
 * velocity and orientation. */
static void ks_inertial(known_set *s, const rbd_model *m, const plant_vrs *vr) {
  ks_range(s, vr->base_quat_start, 4);
  ks_joints(s, m, vr->q_start, moves_inertia);
  ks_joints(s, m, vr->qd_start, carries_mass);
  ks_range(s, vr->base_w_start, 3);
  ks_elem(s, vr->target_mass, 0);
  ks_range(s, vr->target_size, 3);
  ks_range(s, vr->target_quat_start, 4);
  ks_range(s, vr->target_w_start, 3);
}

/* Angular momentum about the inertial origin (component i of r x m v: the other components of
 * the base position and velocity, of the target's centre and velocity) and kinetic energy. */
static int declare_energy_and_angular_momentum(fmu_instance *inst, const rbd_model *m,
                                               const plant_vrs *vr) {
  known_set s;
  int rc = 0, i;
  for (i = 0; i < 3; ++i) {
    ks_clear(&s);
    ks_inertial(&s, m, vr);
    ks_others(&s, vr->base_r_start, i);
    ks_others(&s, vr->base_v_start, i);
    ks_others(&s, vr->target_r_start, i);
    ks_others(&s, vr->target_v_start, i);
    rc |= ks_declare(inst, &s, vr->L + i);
  }
  ks_clear(&s);
  ks_inertial(&s, m, vr);
  ks_range(&s, vr->base_v_start, 3);
  ks_range(&s, vr->target_v_start, 3);
  rc |= ks_declare(inst, &s, vr->ke);
  return rc;
}

/* Everything in Initialization Mode. */
static int declare_initial(fmu_instance *inst, const rbd_model *m, const plant_vrs *vr) {
  const int n = m->ndof;
  known_set s;
  int rc = 0, k;
  rc |= declare_copies(inst, vr->base_r, vr->base_r_start, 3);
  rc |= declare_copies(inst, vr->base_v, vr->base_v_start, 3);
  rc |= declare_copies(inst, vr->base_w, vr->base_w_start, 3);
  rc |= declare_copies(inst, vr->q, vr->q_start, n);
  rc |= declare_copies(inst, vr->qd, vr->qd_start, n);
  ks_clear(&s);
  ks_range(&s, vr->base_quat_start, 4);
  rc |= declare_each(inst, &s, vr->base_quat, 4);
  rc |= declare_target(inst, vr);
  for (k = 0; k < 2; ++k) rc |= declare_hand(inst, vr, n, k);
  rc |= declare_joint_positions(inst, m, vr);
  rc |= declare_com_and_momentum(inst, m, vr);
  rc |= declare_energy_and_angular_momentum(inst, m, vr);
  ks_clear(&s);
  ks_range(&s, vr->qd_start, n);
  if (effort_limits(m, NULL) > 0) ks_elem(&s, vr->saturate, 0);
  rc |= ks_declare(inst, &s, vr->power);
  ks_clear(&s);
  if (effort_limits(m, NULL) > 0) ks_elem(&s, vr->saturate, 0);
  rc |= ks_declare(inst, &s, vr->saturated);
  /* solver.method and solver.maxStep act from the first step on: no output or calculated
   * parameter depends on them in Initialization Mode */
  rc |= declare_copies(inst, vr->rtol_eff, vr->rtol, 1);
  rc |= declare_copies(inst, vr->atol_eff, vr->atol, 1);
  return rc;
}

/* ---- at communication points ---------------------------------------------------------------- */

/* The outputs a capture changes (the velocities, KE, KE_lost, `captured`; `power` is declared
 * with the torques) depend on `grasp` at communication points. */
static int declare_grasp(fmu_instance *inst, const plant_vrs *vr, int n) {
  const fmi2ValueReference grasp = (fmi2ValueReference)vr->grasp;
  const int groups[][2] = {
      {vr->base_v, 3},      {vr->base_w, 3},      {vr->qd, n},          {vr->hand_v[0], 3},
      {vr->hand_w[0], 3},   {vr->hand_v[1], 3},   {vr->hand_w[1], 3},   {vr->target_v, 3},
      {vr->target_w, 3},    {vr->grasp_v[0], 3},  {vr->grasp_v[1], 3},  {vr->captured, 1},
      {vr->ke, 1},          {vr->ke_lost, 1},     {vr->power, 1}};
  int g, k, rc = 0;
  for (g = 0; g < (int)(sizeof groups / sizeof groups[0]); ++g)
    for (k = 0; k < groups[g][1]; ++k)
      rc |= fmu_var_add_deps(inst, groups[g][0] + k, &grasp, 1, FMU_DEP_STEP);
  return rc;
}

int plant_declare_dependencies(fmu_instance *inst, const rbd_model *robot, const plant_vrs *vr) {
  fmi2ValueReference tau[RBD_MAX_DOF], limited_tau[RBD_MAX_DOF];
  int limited[RBD_MAX_DOF];
  const int n = robot->ndof, nlimited = effort_limits(robot, limited);
  int k, rc = 0;
  for (k = 0; k < inst->vt.nvars; ++k) {
    fmu_causality c = inst->vt.vars[k].causality;
    if (c == FMU_OUTPUT || c == FMU_CALCULATED_PARAMETER) fmu_var_set_no_deps(inst, k, 1);
  }
  for (k = 0; k < n; ++k) tau[k] = (fmi2ValueReference)(vr->tau + k);
  rc |= fmu_var_add_deps(inst, vr->power, tau, n, FMU_DEP_ALWAYS);
  for (k = 0; k < nlimited; ++k) limited_tau[k] = (fmi2ValueReference)(vr->tau + limited[k]);
  rc |= fmu_var_add_deps(inst, vr->saturated, limited_tau, nlimited, FMU_DEP_ALWAYS);
  rc |= declare_grasp(inst, vr, n);
  rc |= declare_initial(inst, robot, vr);
  return rc || inst->vt.overflow ? -1 : 0;
}
