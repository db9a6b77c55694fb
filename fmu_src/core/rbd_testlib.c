/* rbd_testlib.c -- small accessors for the ctypes binding of the Python tests (tests/rbd_ctypes.py).
 * Only compiled into the shared library rbd_core_testlib, never into the FMUs. */
#include <string.h>

#include "rbd.h"

size_t rbd_model_sizeof(void) { return sizeof(rbd_model); }
size_t rbd_data_sizeof(void) { return sizeof(rbd_data); }
size_t rbd_base_elim_sizeof(void) { return sizeof(rbd_base_elim); }
size_t rbd_inertia_sizeof(void) { return sizeof(rbd_inertia); }
int rbd_max_bodies(void) { return RBD_MAX_BODIES; }

int rbd_model_nbodies(const rbd_model *m) { return m->nbodies; }
int rbd_model_ndof(const rbd_model *m) { return m->ndof; }
int rbd_model_nv(const rbd_model *m) { return m->nv; }
int rbd_model_nframes(const rbd_model *m) { return m->nframes; }
const char *rbd_model_name(const rbd_model *m) { return m->name; }
const char *rbd_model_body_link_name(const rbd_model *m, int body) { return m->bodies[body].link_name; }
const char *rbd_model_body_joint_name(const rbd_model *m, int body) { return m->bodies[body].joint_name; }
int rbd_model_body_parent(const rbd_model *m, int body) { return m->bodies[body].parent; }
int rbd_model_body_joint_type(const rbd_model *m, int body) { return (int)m->bodies[body].joint_type; }
const char *rbd_model_frame_name(const rbd_model *m, int frame) { return m->frames[frame].name; }
int rbd_model_frame_body(const rbd_model *m, int frame) { return m->frames[frame].body; }
void rbd_model_get_body_inertia(const rbd_model *m, int body, rbd_inertia *out) { *out = m->bodies[body].inertia; }
void rbd_model_set_body_inertia(rbd_model *m, int body, const rbd_inertia *in) { m->bodies[body].inertia = *in; }

/* Pointer to a public per-body array of rbd_data, [RBD_MAX_BODIES][k] doubles, or NULL. */
const double *rbd_data_field(const rbd_data *d, const char *name) {
  if (strcmp(name, "R") == 0) return &d->R[0][0];
  if (strcmp(name, "p") == 0) return &d->p[0][0];
  if (strcmp(name, "axis") == 0) return &d->axis[0][0];
  if (strcmp(name, "com") == 0) return &d->com[0][0];
  if (strcmp(name, "Iw") == 0) return &d->Iw[0][0];
  if (strcmp(name, "v_com") == 0) return &d->v_com[0][0];
  if (strcmp(name, "w") == 0) return &d->w[0][0];
  if (strcmp(name, "v_org") == 0) return &d->v_org[0][0];
  return NULL;
}

const double *rbd_base_elim_X(const rbd_base_elim *e) { return e->X; }
const double *rbd_base_elim_y(const rbd_base_elim *e) { return e->y; }
