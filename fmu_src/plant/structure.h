/* structure.h -- the plant's ModelStructure: which output depends on which input (at
 * communication points) and on which input or parameter (in Initialization Mode).
 *
 * build() in model.c adds the variables and notes the value reference of the first element of
 * each group here; plant_declare_dependencies derives every dependency from the robot model
 * (its kinematic tree, joint axes, centres of mass and inertias), so another URDF gets its own
 * exact structure without a change here. */
#ifndef PLANT_STRUCTURE_H
#define PLANT_STRUCTURE_H

#include "fmu.h"
#include "rbd.h"

/* Value references of the first element of each variable group (-1: absent). */
typedef struct {
  /* inputs */
  int tau, grasp;
  /* parameters */
  int q_start, qd_start, base_r_start, base_quat_start, base_v_start, base_w_start;
  int target_mass, target_size, target_r_start, target_quat_start, target_v_start,
      target_w_start;
  int grasp_r_start[2], hand_link[2], rtol, atol, saturate;
  /* outputs */
  int base_r, base_quat, base_v, base_w, q, qd;
  int hand_r[2], hand_quat[2], hand_v[2], hand_w[2];
  int target_r, target_quat, target_v, target_w;
  int grasp_r[2], grasp_v[2];
  int joint_r; /* joint i's position: joint_r + 3 i + c */
  int captured, P, L, com, ke, ke_lost, e_abs, tau_sq, work;
  int n_steps, n_rhs, proj_v, proj_w, power, saturated;
  /* calculated parameters */
  int rtol_eff, atol_eff;
} plant_vrs;

/* Declare the dependencies of every output and calculated parameter (fmu_var_set_deps and
 * fmu_var_add_deps). Returns 0, or -1 when the dependency pool overflowed (logged). */
int plant_declare_dependencies(fmu_instance *inst, const rbd_model *robot, const plant_vrs *vr);

#endif
