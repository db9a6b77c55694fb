/*
 * rbd.h -- rigid-body core for free-floating kinematic trees (the "space robot" core).
 *
 * Shared by the plant FMU and the controller FMUs. Plain data, no global state, no allocation:
 * a model (`rbd_model`, read from a URDF) and a data block (`rbd_data`, everything computed from a
 * configuration) are separate, as in Pinocchio. One source file per algorithm:
 *
 *   urdf.c        rbd_model_parse_urdf / rbd_model_load_urdf (URDF subset reader)
 *   xml.c         the XML tokenizer under the URDF reader (xml.h; jsmn-style, no allocation)
 *   model.c       model queries, payload and body attachment, inertia helpers
 *   kinematics.c  rbd_fk, rbd_fk_vel (forward position and velocity kinematics), frame poses
 *   jacobian.c    rbd_point_jacobian, rbd_point_bias_acc (Jacobian of a point on a body, Jdot*u)
 *   crba.c        rbd_crba (composite-rigid-body joint-space inertia of the floating-base system),
 *                 rbd_base_inertia (its base block alone)
 *   rnea.c        rbd_rnea (recursive Newton-Euler inverse dynamics; the nonlinear term)
 *   aba.c         rbd_aba (articulated-body floating-base forward dynamics)
 *   momentum.c    rbd_com, rbd_momentum, rbd_kinetic_energy
 *   gjm.c         the paper's quantities: base elimination, H*, C* (SpaceDyn calc_gh), J* (calc_gj),
 *                 J_omega, and the dynamically consistent task acceleration bias
 *   linalg.c      Cholesky of a contiguous block (SUNDIALS' dense POTRF / POTRS)
 *   validate.c    eigenvalues of a symmetric 3x3, the physical-inertia test, the structural
 *                 check of a model (rbd_model_validate)
 *
 * Conventions (SI units everywhere: m, kg, s, rad, N, N m)
 * ------------------------------------------------------------------
 * - Body 0 is the base (free-floating). Bodies are numbered in depth-first order of the URDF tree,
 *   children visited in the order their joints appear in the file, so parent[i] < i. Fixed joints
 *   are merged: the child's inertia joins its parent and the child link becomes a *frame* on the
 *   parent body (e.g. "arm1_hand" is a frame on the body of "arm1_link6").
 * - Every body i > 0 has exactly one 1-DOF joint (revolute, continuous or prismatic) and its joint
 *   coordinate is phi[i-1]. For the reference robot this is the order of eq. (24): arm 1 joints 1-6,
 *   arm 2 joints 1-6, reaction wheels x, y, z.
 * - Generalized velocity u (length nv = 6 + ndof) = (v0[3], w0[3], phidot[ndof]):
 *   v0 = linear velocity of the base frame origin, w0 = base angular velocity, both in the inertial
 *   (world) frame, as in the paper (section 2.1: "all vectors are described in the inertial frame").
 *   udot is the plain time derivative of u: udot[0..2] is the acceleration of the base origin.
 * - Generalized force Q (length nv) = (f0[3], n0[3], tau[ndof]): the force on the base (world frame)
 *   and the moment about the base frame origin (world frame) that are dual to (v0, w0), then joint
 *   torques / forces.
 * - Matrices are dense, row-major: A[r * ncols + c].
 * - Rotation matrices map body coordinates to world coordinates: x_world = R x_body + p.
 * - Quaternions are (w, x, y, z), unit norm, and represent the same rotation as R.
 * - No gravity: the system is in orbital free fall.
 * - All functions are reentrant: the model is read-only, everything else lives in rbd_data or the
 *   caller's arrays. Nothing allocates, except rbd_model_load_urdf, which reads the file into a
 *   heap buffer and frees it before returning (load time only).
 */
#ifndef RBD_H
#define RBD_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RBD_MAX_BODIES 40            /* base + at most 39 jointed bodies */
#define RBD_MAX_DOF (RBD_MAX_BODIES - 1)
#define RBD_MAX_NV (6 + RBD_MAX_DOF)
#define RBD_MAX_FRAMES 64
#define RBD_NAME_LEN 64

typedef enum {
  RBD_JOINT_FREE = 0,      /* only the base */
  RBD_JOINT_REVOLUTE = 1,  /* URDF revolute and continuous */
  RBD_JOINT_PRISMATIC = 2
} rbd_joint_type;

/* Rigid-body inertia: mass, centre of mass and inertia tensor about the centre of mass, both
 * expressed in the body frame. */
typedef struct {
  double mass;      /* kg */
  double com[3];    /* m */
  double I[9];      /* kg m^2, about the centre of mass, row-major, symmetric */
} rbd_inertia;

typedef struct {
  char link_name[RBD_NAME_LEN];   /* URDF link that defines the body frame */
  char joint_name[RBD_NAME_LEN];  /* URDF joint between parent and this body ("" for the base) */
  int parent;                     /* parent body index, -1 for the base */
  rbd_joint_type joint_type;
  double R_joint[9];              /* joint frame in parent body frame (URDF <origin rpy>) */
  double p_joint[3];              /* (URDF <origin xyz>), m */
  double axis[3];                 /* unit joint axis in the joint (= body) frame */
  rbd_inertia inertia;            /* of the body with all links merged into it by fixed joints */
  double effort_limit;            /* URDF <limit effort>: N m (revolute) or N (prismatic); 0: none */
  double velocity_limit;          /* URDF <limit velocity>: rad/s or m/s; 0: none */
} rbd_body;

/* A frame rigidly attached to a body: every URDF link (also merged ones) is one. */
typedef struct {
  char name[RBD_NAME_LEN];
  int body;
  double R[9];                    /* frame orientation in the body frame */
  double p[3];                    /* frame origin in the body frame, m */
} rbd_frame;

typedef struct {
  char name[RBD_NAME_LEN];        /* URDF robot name */
  int nbodies;                    /* including the base */
  int ndof;                       /* nbodies - 1 */
  int nv;                         /* 6 + ndof */
  rbd_body bodies[RBD_MAX_BODIES];
  int nframes;
  rbd_frame frames[RBD_MAX_FRAMES];
} rbd_model;

/* Everything computed from one configuration (and velocity). The public fields are filled by the
 * named function. The workspaces after them belong to the algorithms: each holds one quantity of
 * Featherstone's algorithms (RBDA; the names of Pinocchio's Data), for every body i, in world axes
 * about the base origin r0 (the spatial conventions of rbd_math.h); they are valid only while
 * the algorithm that fills them runs (another algorithm may overwrite them). */
typedef struct {
  /* public, filled by rbd_fk: */
  double R[RBD_MAX_BODIES][9];      /* body orientation in world */
  double p[RBD_MAX_BODIES][3];      /* body frame origin (= joint position p_i) in world, m */
  double axis[RBD_MAX_BODIES][3];   /* joint axis k_i in world (zero for the base) */
  double com[RBD_MAX_BODIES][3];    /* body centre of mass r_i in world, m */
  double Iw[RBD_MAX_BODIES][9];     /* inertia about the centre of mass in world axes, kg m^2 */
  /* public, filled by rbd_fk_vel (needs rbd_fk): */
  double v_com[RBD_MAX_BODIES][3];  /* centre-of-mass velocity, world, m/s */
  double w[RBD_MAX_BODIES][3];      /* angular velocity, world, rad/s */
  double v_org[RBD_MAX_BODIES][3];  /* velocity of the body frame origin, world, m/s */
  /* workspaces of rbd_rnea, rbd_crba, rbd_aba (layout may change): */
  double S[RBD_MAX_BODIES][6];      /* motion subspace of body i's joint (all three) */
  double v[RBD_MAX_BODIES][6];      /* spatial velocity of body i (rnea, aba) */
  double a[RBD_MAX_BODIES][6];      /* spatial acceleration of body i (rnea, aba) */
  double f[RBD_MAX_BODIES][6];      /* spatial force across joint i, summed up the tree (rnea) */
  double Ic[RBD_MAX_BODIES][36];    /* composite rigid-body inertia of the subtree at i, dense
                                       6x6 (crba) */
  double c[RBD_MAX_BODIES][6];      /* velocity-product acceleration v_i x (S_i qd_i) (aba) */
  double pA[RBD_MAX_BODIES][6];     /* articulated bias force (aba) */
  double IA[RBD_MAX_BODIES][21];    /* articulated-body inertia, packed symmetric 6x6 (aba) */
  double U[RBD_MAX_BODIES][6];      /* U_i = IA_i S_i (aba) */
  double D[RBD_MAX_BODIES];         /* D_i = S_i . U_i (aba) */
  double u[RBD_MAX_BODIES];         /* u_i = Q_i - S_i . pA_i, the joint force left over (aba) */
} rbd_data;

/* ---- model (urdf.c, model.c) ------------------------------------------------------------- */

/* Error codes of the URDF reader (any non-zero value is a failure). */
#define RBD_ERR_IO 1    /* the file cannot be opened or read */
#define RBD_ERR_XML 2   /* malformed XML */
#define RBD_ERR_URDF 3  /* well-formed XML but not a supported URDF (missing attribute, bad number,
                           unknown joint type, two parents, cycle, missing link, bad mass, ...) */
#define RBD_ERR_LIMIT 4 /* more links, frames or bodies than RBD_MAX_FRAMES / RBD_MAX_BODIES */

/* What the URDF reader accepts beyond well-formed syntax (every violation is an RBD_ERR_URDF
 * naming the link or joint and the line):
 * - every number it reads is finite and at most RBD_URDF_MAX_ABS in magnitude (SI units: no robot
 *   comes near 1e12 m, kg or kg m^2, and with such bounds the products of the dynamics -- m r^2
 *   and their squares in the Cholesky factors -- stay far below overflow; 1e300 would not);
 * - every body (a moving link with the links fixed to it, and the base) has mass > 0 and a
 *   physical inertia (rbd_inertia_physical); every <inertial> has mass >= 0 and a positive
 *   semi-definite tensor;
 * - a joint axis is normalised; a zero axis, or one whose norm is not finite, is refused;
 * - a moving joint's name is an identifier ([A-Za-z_][A-Za-z0-9_]*): the FMUs name variables
 *   after it (e.g. "<joint>.r[1]"), which must follow FMI's structured naming convention;
 * - <limit effort velocity> are finite and >= 0 (0 or absent: no limit); lower / upper are
 *   not read;
 * - the file (rbd_model_load_urdf) is opened without blocking and must be seekable (a FIFO or a
 *   socket is refused at once instead of blocking the importer), of at most RBD_URDF_MAX_BYTES,
 *   readable (not a directory) and without a NUL byte; the document is read in linear time (the
 *   tokenizer allows at most XML_MAX_ATTRS attributes per element, xml.h). */
#define RBD_URDF_MAX_ABS 1e12
#define RBD_URDF_MAX_BYTES (64L * 1024L * 1024L)

/* Parse a URDF document held in memory (NUL-terminated) / read from a file. Returns 0 on success;
 * on failure one of the non-zero RBD_ERR_* codes, a zeroed model, and a human-readable message
 * naming the offending element or attribute (with its line number) in err, always
 * NUL-terminated within errlen (err may be NULL). */
int rbd_model_parse_urdf(rbd_model *model, const char *xml, char *err, size_t errlen);
int rbd_model_load_urdf(rbd_model *model, const char *path, char *err, size_t errlen);

/* Index of the body whose joint is named joint_name, or -1. */
int rbd_model_find_joint(const rbd_model *model, const char *joint_name);
/* Index of the frame of that link name (every URDF link has a frame), or -1. */
int rbd_model_find_frame(const rbd_model *model, const char *link_name);
/* Frame of a link and the body it is fixed to: returns the frame index as rbd_model_find_frame
 * does (-1 if the model has no such link) and stores that frame's body in *body (-1 if there is
 * no such link). body may be NULL. A link fixed to the base gives body 0. */
int rbd_model_find_link(const rbd_model *model, const char *link_name, int *body);
double rbd_model_total_mass(const rbd_model *model);

/* Rigidly attach a payload to a body: its inertia, given in the body frame, is merged into the
 * body's inertia (mass, centre of mass and inertia tensor combined exactly). */
void rbd_model_add_payload(rbd_model *model, int body, const rbd_inertia *payload);

/* joined = model with a rigid body fixed to `body` (as Pinocchio's appendBodyToJoint): the new
 * body's inertia is given in its own frame, whose pose in `body`'s frame is (R_body, p_body)
 * (rbd_placement_in_body gives it from world poses). Its inertia is transformed into the body
 * frame (rbd_inertia_transform) and merged into the body (rbd_model_add_payload); the frames and
 * joints of the model are unchanged. joined may be model (attach in place). */
void rbd_model_append_body(rbd_model *joined, const rbd_model *model, int body,
                           const rbd_inertia *inertia, const double R_body[9],
                           const double p_body[3]);

/* Solid box of the given mass and edge lengths (x, y, z), centre of mass at the frame origin. */
void rbd_inertia_box(double mass, const double size[3], rbd_inertia *out);
/* Express an inertia given in frame A in frame B, where frame A's pose in B is (R_BA, p_BA). */
void rbd_inertia_transform(const rbd_inertia *in, const double R_BA[9], const double p_BA[3],
                           rbd_inertia *out);
/* Combine two inertias expressed in the same frame. */
void rbd_inertia_add(const rbd_inertia *a, const rbd_inertia *b, rbd_inertia *out);

/* ---- validation (validate.c) ------------------------------------------------------------- */

/* Eigenvalues of the symmetric part of the 3x3 matrix A (row-major), ascending, by cyclic
 * Jacobi rotations (accurate to a few ulps of the largest). Returns 0, or -1 if A is not finite. */
int rbd_sym3_eigenvalues(const double A[9], double ev[3]);

/* Results of rbd_inertia_physical. */
enum {
  RBD_INERTIA_OK = 0,
  RBD_INERTIA_NOT_FINITE, /* mass, com or a tensor entry is NaN or infinite */
  RBD_INERTIA_MASS,       /* mass <= 0 */
  RBD_INERTIA_ASYMMETRIC, /* I[r][c] != I[c][r] beyond round-off */
  RBD_INERTIA_INDEFINITE, /* smallest principal moment <= RBD_INERTIA_PD_RTOL x the largest */
  RBD_INERTIA_TRIANGLE    /* I1 + I2 < I3 (1 - RBD_INERTIA_TRIANGLE_RTOL), I1 <= I2 <= I3 */
};
#define RBD_INERTIA_SYM_RTOL 1e-9
#define RBD_INERTIA_PD_RTOL 1e-15
/* URDF files round their moments: 1e-3 accepts a disc (I1 + I2 = I3) written with 4 significant
 * digits and still refuses every tensor that no mass distribution has. */
#define RBD_INERTIA_TRIANGLE_RTOL 1e-3
/* Whether an inertia is that of a rigid body: finite, mass > 0, symmetric, positive definite
 * and with principal moments (ev, ascending, 0 when not computed) that satisfy the triangle
 * inequality. Returns RBD_INERTIA_OK or the first problem found. */
int rbd_inertia_physical(const rbd_inertia *inertia, double ev[3]);
/* The problem a code of rbd_inertia_physical names, as a phrase ("a non-positive mass"). */
const char *rbd_inertia_problem(int code);

/* Tolerance of the unit axes and rotation matrices a model holds. */
#define RBD_ROTATION_TOL 1e-9
/* Whether m is a model as the URDF reader builds it: counts within the RBD_MAX_* bounds
 * (nbodies >= 1, ndof = nbodies - 1, nv = 6 + ndof, nbodies <= nframes), names NUL-terminated,
 * parent[0] = -1 with the free joint and 0 <= parent[i] < i with a revolute or prismatic joint,
 * joint placements and frame placements rigid transforms, unit axes, limits >= 0, frame bodies
 * in range, every body physical (rbd_inertia_physical), every number finite. Returns 0, or -1
 * with a message in why[n] (why may be NULL). Used on models read from untrusted bytes (a
 * restored FMU state) before any index in them is followed. */
int rbd_model_validate(const rbd_model *m, char *why, size_t n);
/* 1 if a and b have the same tree (counts, parents, joint types, frame bodies), else 0. */
int rbd_model_same_structure(const rbd_model *a, const rbd_model *b);

/* ---- kinematics (kinematics.c, jacobian.c) ----------------------------------------------- */

/* Forward kinematics from base position r0 (m), base orientation quat0 (w,x,y,z; normalised
 * here), and joint coordinates phi (ndof). Fills R, p, axis, com, Iw. */
void rbd_fk(const rbd_model *model, rbd_data *data, const double r0[3], const double quat0[4],
            const double *phi);
/* Velocities of all bodies from u (nv). Needs rbd_fk. Fills v_com, w, v_org. */
void rbd_fk_vel(const rbd_model *model, rbd_data *data, const double *u);

/* World pose of a frame (needs rbd_fk). */
void rbd_frame_pose(const rbd_model *model, const rbd_data *data, int frame, double R[9],
                    double p[3]);

/* Pose in the frame of `body` of a frame given in world coordinates (R_world, p_world), from
 * data after rbd_fk (the inverse of rbd_frame_pose): R_body = R_b^T R_world,
 * p_body = R_b^T (p_world - p_b). For a point only, pass R_world = R_body = NULL. */
void rbd_placement_in_body(const rbd_data *data, int body, const double R_world[9],
                           const double p_world[3], double R_body[9], double p_body[3]);

/* Jacobian (6 x nv, row-major) of a point fixed to `body` whose current world position is
 * p_world: rows 0-2 give its linear velocity, rows 3-5 the body's angular velocity (world), so
 * (v_point, w_body) = J u. Needs rbd_fk. */
void rbd_point_jacobian(const rbd_model *model, const rbd_data *data, int body,
                        const double p_world[3], double *J);
/* Acceleration bias Jdot * u of the same point (6): its linear and the body's angular acceleration
 * when udot = 0. Needs rbd_fk and rbd_fk_vel. */
void rbd_point_bias_acc(const rbd_model *model, rbd_data *data, int body,
                        const double p_world[3], double bias[6]);

/* ---- dynamics (crba.c, rnea.c, aba.c) ---------------------------------------------------- */

/* Joint-space inertia M (nv x nv, row-major, symmetric) of the whole floating system, w.r.t. u.
 * Needs rbd_fk. */
void rbd_crba(const rbd_model *model, rbd_data *data, double *M);
/* The base block M_bb (6 x 6, row-major, exactly symmetric) of rbd_crba's M alone: the composite
 * inertia of the whole system about the base origin r0 in world axes, in one pass over the
 * bodies. With M_b u = (P, L - r0 x P) (rbd_momentum) it gives the 6 base rows of M u without
 * M. Needs rbd_fk. */
void rbd_base_inertia(const rbd_model *model, const rbd_data *data, double Mbb[36]);
/* Inverse dynamics: Q = M(q) udot + c(q, u). Needs rbd_fk. udot may be NULL (= 0), which gives the
 * nonlinear (centrifugal and Coriolis) term c. */
void rbd_rnea(const rbd_model *model, rbd_data *data, const double *u, const double *udot,
              double *Q);
/* Forward dynamics: udot with M udot + c = Q, by the articulated-body algorithm. Needs rbd_fk.
 * Returns 0, or -1 if an articulated inertia is not positive (a degenerate model). */
int rbd_aba(const rbd_model *model, rbd_data *data, const double *u, const double *Q,
            double *udot);

/* ---- conserved quantities (momentum.c) --------------------------------------------------- */

/* System centre of mass r_g (world, m). Needs rbd_fk. */
void rbd_com(const rbd_model *model, const rbd_data *data, double r_g[3]);
/* Total linear momentum P (kg m/s) and angular momentum L about the inertial origin (kg m^2/s),
 * eqs. (9)-(10). Needs rbd_fk_vel. */
void rbd_momentum(const rbd_model *model, const rbd_data *data, double P[3], double L[3]);
/* Kinetic energy (J). Needs rbd_fk_vel. */
double rbd_kinetic_energy(const rbd_model *model, const rbd_data *data);

/* ---- the paper's quantities (gjm.c) ------------------------------------------------------ */

/* Elimination of the base under zero external base wrench. With M = [Mbb Mbm; Mmb Mmm] and
 * c = [cb; cm] (b: the 6 base rows, m: the ndof joint rows):
 *   X = Mbb^-1 Mbm (6 x ndof),  y = Mbb^-1 cb (6).
 * Then, with zero base wrench, udot_b = -(X phiddot + y), and with zero momentum u_b = -X phidot. */
typedef struct {
  int ndof;
  double X[6 * RBD_MAX_DOF];
  double y[6];
} rbd_base_elim;

/* X is row-major: X[r * ndof + j]. c may be NULL (y = 0). Returns 0, or -1 if Mbb is not
 * positive definite. Uses SUNDIALS' dense Cholesky. */
int rbd_base_elim_compute(const rbd_model *model, const double *M, const double *c,
                          rbd_base_elim *elim);
/* H* = Mmm - Mmb X (ndof x ndof), C* = cm - Mmb y (ndof): eq. (23), tau = H* phiddot + C*.
 * H* is returned exactly symmetric. Either output may be NULL; c may be NULL (= 0). */
void rbd_calc_gh(const rbd_model *model, const double *M, const double *c,
                 const rbd_base_elim *elim, double *Hstar, double *Cstar);
/* Generalized Jacobian J* = Jm - Jb X (6 x ndof), eq. (22), of the task with Jacobian J (6 x nv). */
void rbd_calc_gj(const rbd_model *model, const rbd_base_elim *elim, const double *J,
                 double *Jstar);
/* Dynamically consistent task acceleration bias: task acceleration = J* phiddot + bias with
 * bias = Jdot u - Jb y, valid for any momentum; it equals Jdot* phidot of eq. (25) when the
 * momentum is zero. Jdotu from rbd_point_bias_acc. */
void rbd_calc_gj_bias(const rbd_model *model, const rbd_base_elim *elim, const double *J,
                      const double Jdotu[6], double bias[6]);
/* Base angular velocity task, eq. (19): w0 = J_omega phidot (3 x ndof) at zero momentum, and
 * its dynamically consistent acceleration bias (3): w0dot = J_omega phiddot + bias. That is
 * J_omega = -X[3..5][:] and bias = -y[3..5]. Either output may be NULL. */
void rbd_calc_jw(const rbd_model *model, const rbd_base_elim *elim, double *Jw, double bias[3]);

/* ---- small 3-D helpers (rbd_math.h has the inline ones) ---------------------------------- */
/* q (w, x, y, z) need not be normalised (a zero or non-finite q gives the identity). */
void rbd_quat_to_R(const double q[4], double R[9]);
/* Shepperd's method (m3_shepperd in rbd_math.h); the result is unit and has w >= 0. */
void rbd_R_to_quat(const double R[9], double q[4]);
/* URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll). */
void rbd_rpy_to_R(double roll, double pitch, double yaw, double R[9]);

#ifdef __cplusplus
}
#endif
#endif /* RBD_H */
