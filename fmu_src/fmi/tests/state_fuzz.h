/* state_fuzz.h -- the FMU-state fuzz test of every FMU of this package (plant, controllers), run
 * under ASan/UBSan: serialised states taken at several points of a short run are corrupted and
 * handed to DeSerializeFMUstate + SetFMUstate, then DoStep and GetReal.
 *
 * Two kinds of case:
 *  - targeted corruptions, each breaking one documented invariant of a state (fmu_core.h:
 *    the header; fmu.h: the variables and the model's state_fields by kind -- all but OPAQUE
 *    ones, which the random flips reach; rbd.h: an rbd_model's counts, indices, unit axes,
 *    rigid transforms, physical bodies): NaN or an
 *    infinity in a double, INT_MIN, INT_MAX, -1 or a count + 1 in an int, 2 in a flag, a string
 *    without its NUL, another mode, a time before the start. Such a state is INCONSISTENT: both
 *    DeSerializeFMUstate (from bytes) and SetFMUstate (the state object changed in memory) must
 *    return an error, and the live instance must be left exactly as it was. Corruptions that may
 *    give another consistent state (an index + 1 or -1, which may be a sentinel, 1e300 in a
 *    double) are expected either way;
 *  - random corruptions: 1 to 4 bytes flipped anywhere, or anywhere but in the robot models. A
 *    flip may give another consistent state (a double to another finite value) and be accepted.
 * Whatever is accepted is then stepped and read: that must be memory-safe (ASan), and the data
 * the instance holds must be the candidate's, byte for byte. A rejected case must leave the
 * instance unchanged. The counts are printed (cases, rejections, acceptances, steps that
 * failed). */
#ifndef STATE_FUZZ_H
#define STATE_FUZZ_H

#include <limits.h>
#include <stddef.h>
#include <time.h>

#include "fmi_test.h"
#include "fmu_core.h"
#include "rbd.h"

#define FUZZ_MAX_SNAPSHOTS 8
#define FUZZ_STEP 1e-4 /* the step after an accepted state */

typedef struct {
  long cases, targeted, must_reject, rejected, accepted;
  long steps_ok, steps_failed, gets_ok, gets_failed;
  double seconds;
} fuzz_stats;

/* One corruption: len bytes at offset (of the serialised state) replaced by bytes, or filled with
 * fill when fill_len > 0. */
typedef struct {
  size_t offset;
  unsigned char bytes[8];
  int len;
  int fill_len;
  unsigned char fill;
  int must_reject;
  char what[96];
} fuzz_edit;

typedef struct {
  api_instance c;
  fmu_instance *inst;
  int nsnap;
  unsigned char *snap[FUZZ_MAX_SNAPSHOTS]; /* serialised */
  api_state good[FUZZ_MAX_SNAPSHOTS];
  size_t size;
  unsigned char *before; /* the live data before a case */
  fuzz_stats st;
  uint64_t rng;
} fuzz_run;

/* ---- snapshots ------------------------------------------------------------------------------ */

/* The instance's current state, serialised, as snapshot k (and as a state object to restore). */
static inline void fuzz_snapshot(fuzz_run *f) {
  api_state s = NULL;
  unsigned char *bytes;
  size_t size = 0;
  REQUIRE(f->nsnap < FUZZ_MAX_SNAPSHOTS);
  REQUIRE(api_get_state(f->c, &s) == API_OK);
  REQUIRE(api_state_size(f->c, s, &size) == API_OK);
  bytes = (unsigned char *)malloc(size);
  REQUIRE(bytes != NULL);
  REQUIRE(api_serialize(f->c, s, (api_byte *)bytes, size) == API_OK);
  f->size = size;
  f->snap[f->nsnap] = bytes;
  f->good[f->nsnap] = s;
  ++f->nsnap;
}

static inline void fuzz_free(fuzz_run *f) {
  int k;
  for (k = 0; k < f->nsnap; ++k) {
    free(f->snap[k]);
    api_free_state(f->c, &f->good[k]);
  }
  free(f->before);
}

/* The offset of the model's state field `name` in its plain data (0, a failed check, if none). */
static inline size_t fmu_field_offset(api_instance c, const char *name) {
  const fmu_state_field *fl;
  for (fl = ((fmu_instance *)c)->def->state_fields; fl && fl->name; ++fl)
    if (strcmp(fl->name, name) == 0) return fl->offset;
  CHECK_MSG(0, "no state field %s", name);
  return 0;
}

/* ---- edits ------------------------------------------------------------------------------------ */

static inline fuzz_edit fuzz_value(size_t offset, const void *value, int len, int must,
                                   const char *what, long index) {
  fuzz_edit e;
  memset(&e, 0, sizeof e);
  e.offset = offset;
  memcpy(e.bytes, value, (size_t)len);
  e.len = len;
  e.must_reject = must;
  if (index >= 0)
    snprintf(e.what, sizeof e.what, "%s[%ld]", what, index);
  else
    snprintf(e.what, sizeof e.what, "%s", what);
  return e;
}

static inline fuzz_edit fuzz_int(size_t offset, int v, int must, const char *what, long index) {
  int32_t x = (int32_t)v;
  fuzz_edit e = fuzz_value(offset, &x, (int)sizeof x, must, what, index);
  size_t n = strlen(e.what);
  snprintf(e.what + n, sizeof e.what - n, " = %d", v);
  return e;
}

static inline fuzz_edit fuzz_double(size_t offset, double v, int must, const char *what,
                                    long index) {
  fuzz_edit e = fuzz_value(offset, &v, (int)sizeof v, must, what, index);
  size_t n = strlen(e.what);
  snprintf(e.what + n, sizeof e.what - n, " = %g", v);
  return e;
}

static inline fuzz_edit fuzz_fill(size_t offset, int len, unsigned char byte, const char *what) {
  fuzz_edit e;
  memset(&e, 0, sizeof e);
  e.offset = offset;
  e.fill_len = len;
  e.fill = byte;
  e.must_reject = 1;
  snprintf(e.what, sizeof e.what, "%s without a NUL", what);
  return e;
}

static inline void fuzz_apply(const fuzz_edit *e, unsigned char *buf) {
  if (e->fill_len > 0)
    memset(buf + e->offset, e->fill, (size_t)e->fill_len);
  else
    memcpy(buf + e->offset, e->bytes, (size_t)e->len);
}

/* A growing list of edits. */
typedef struct {
  fuzz_edit *e;
  int n, cap;
} fuzz_edits;

static inline void fuzz_push(fuzz_edits *L, fuzz_edit e) {
  if (L->n == L->cap) {
    int cap = L->cap ? 2 * L->cap : 256;
    fuzz_edit *p = (fuzz_edit *)realloc(L->e, (size_t)cap * sizeof *p);
    if (!p) return;
    L->e = p;
    L->cap = cap;
  }
  L->e[L->n++] = e;
}

static inline int fuzz_read_int(const unsigned char *buf, size_t offset) {
  int32_t x;
  memcpy(&x, buf + offset, sizeof x);
  return (int)x;
}

static inline double fuzz_read_double(const unsigned char *buf, size_t offset) {
  double x;
  memcpy(&x, buf + offset, sizeof x);
  return x;
}

#define HDR(field) offsetof(fmu_state_header, field)

/* The header: identity, mode, clock, experiment. */
static inline void fuzz_header_edits(const unsigned char *snap, fuzz_edits *L) {
  const double t = fuzz_read_double(snap, HDR(time));
  unsigned char x = (unsigned char)(snap[HDR(magic)] ^ 1u);
  uint64_t size;
  static const int modes[] = {0, -1, 3, 1 << 7, 1 << 20, 6};
  size_t k;
  fuzz_push(L, fuzz_value(HDR(magic), &x, 1, 1, "magic", -1));
  x = (unsigned char)(snap[HDR(guid) + 5] ^ 0x20u);
  fuzz_push(L, fuzz_value(HDR(guid) + 5, &x, 1, 1, "guid", -1));
  memcpy(&size, snap + HDR(vars_size), sizeof size);
  size += 1;
  fuzz_push(L, fuzz_value(HDR(vars_size), &size, (int)sizeof size, 1, "vars_size + 1", -1));
  for (k = 0; k < sizeof modes / sizeof modes[0]; ++k)
    fuzz_push(L, fuzz_int(HDR(fsm_state), modes[k], 1, "fsm_state", -1));
  fuzz_push(L, fuzz_double(HDR(time), NAN, 1, "time", -1));
  fuzz_push(L, fuzz_double(HDR(time), INFINITY, 1, "time", -1));
  fuzz_push(L, fuzz_double(HDR(time), fuzz_read_double(snap, HDR(start_time)) - 1.0, 1, "time",
                           -1));
  fuzz_push(L, fuzz_double(HDR(start_time), NAN, 1, "start_time", -1));
  fuzz_push(L, fuzz_double(HDR(start_time), t + 1.0, 1, "start_time", -1));
  fuzz_push(L, fuzz_double(HDR(stop_time), NAN, 1, "stop_time", -1));
  fuzz_push(L, fuzz_double(HDR(stop_time), -INFINITY, 1, "stop_time", -1));
  fuzz_push(L, fuzz_double(HDR(tolerance), NAN, 1, "tolerance", -1));
  fuzz_push(L, fuzz_double(HDR(tolerance), fuzz_read_int(snap, HDR(tolerance_defined)) ? -1e-6 : NAN,
                           1, "tolerance", -1));
  fuzz_push(L, fuzz_int(HDR(stop_time_defined), 2, 1, "stop_time_defined", -1));
  fuzz_push(L, fuzz_int(HDR(stop_time_defined), -1, 1, "stop_time_defined", -1));
  fuzz_push(L, fuzz_int(HDR(tolerance_defined), 7, 1, "tolerance_defined", -1));
  fuzz_push(L, fuzz_int(HDR(reserved), 1, 1, "reserved", -1));
  if (!fuzz_read_int(snap, HDR(tolerance_defined))) /* defined with the saved 0: out of range */
    fuzz_push(L, fuzz_int(HDR(tolerance_defined), 1, 1, "tolerance_defined (tolerance 0)", -1));
}

/* The variables of the table: Reals NaN / inf (inconsistent) or 1e300, Booleans 2 / -1, Strings
 * without a NUL, Integers -1 and INT_MAX (the model decides). */
static inline void fuzz_variable_edits(const fmu_instance *inst, fuzz_edits *L) {
  const size_t base = sizeof(fmu_state_header);
  int k;
  for (k = 0; k < inst->vt.nvars; ++k) {
    const fmu_var *v = &inst->vt.vars[k];
    const size_t off = base + v->offset;
    switch (v->type) {
      case FMU_REAL:
        fuzz_push(L, fuzz_double(off, NAN, 1, v->name, -1));
        if (k % 3 == 0) fuzz_push(L, fuzz_double(off, -INFINITY, 1, v->name, -1));
        if (k % 5 == 0) fuzz_push(L, fuzz_double(off, 1e300, 0, v->name, -1));
        break;
      case FMU_BOOLEAN:
        fuzz_push(L, fuzz_int(off, 2, 1, v->name, -1));
        fuzz_push(L, fuzz_int(off, -1, 1, v->name, -1));
        break;
      case FMU_STRING:
        fuzz_push(L, fuzz_fill(off, FMU_STRING_LEN, 'x', v->name));
        break;
      default:
        fuzz_push(L, fuzz_int(off, -1, 0, v->name, -1));
        fuzz_push(L, fuzz_int(off, INT_MAX, 0, v->name, -1));
    }
  }
}

#define MDL(field) offsetof(rbd_model, field)
#define BODY(b, field) (MDL(bodies) + (size_t)(b) * sizeof(rbd_body) + offsetof(rbd_body, field))
#define FRAME(f, field) (MDL(frames) + (size_t)(f) * sizeof(rbd_frame) + offsetof(rbd_frame, field))

/* An rbd_model at offset off of the serialised state snap: every count, index, joint type, unit axis, rigid transform and
 * physical body is an invariant (rbd_model_validate). */
static inline void fuzz_model_edits(const unsigned char *snap, size_t off, const char *name,
                                    fuzz_edits *L) {
  const int nb = fuzz_read_int(snap, off + MDL(nbodies));
  const int nf = fuzz_read_int(snap, off + MDL(nframes));
  char what[64];
  int b, f;
  static const int bad_counts[] = {0, -1, RBD_MAX_BODIES + 1, INT_MAX};
  size_t k;
  for (k = 0; k < sizeof bad_counts / sizeof bad_counts[0]; ++k) {
    snprintf(what, sizeof what, "%s.nbodies", name);
    fuzz_push(L, fuzz_int(off + MDL(nbodies), bad_counts[k], 1, what, -1));
  }
  snprintf(what, sizeof what, "%s.nbodies - 1", name);
  fuzz_push(L, fuzz_int(off + MDL(nbodies), nb - 1, 0, what, -1));
  snprintf(what, sizeof what, "%s.ndof", name);
  fuzz_push(L, fuzz_int(off + MDL(ndof), nb, 1, what, -1));
  snprintf(what, sizeof what, "%s.nv", name);
  fuzz_push(L, fuzz_int(off + MDL(nv), nb + 6, 1, what, -1));
  snprintf(what, sizeof what, "%s.nframes", name);
  fuzz_push(L, fuzz_int(off + MDL(nframes), -1, 1, what, -1));
  fuzz_push(L, fuzz_int(off + MDL(nframes), RBD_MAX_FRAMES + 1, 1, what, -1));
  for (b = 0; b < nb && b < RBD_MAX_BODIES; ++b) {
    snprintf(what, sizeof what, "%s.bodies[%d].parent", name, b);
    fuzz_push(L, fuzz_int(off + BODY(b, parent), b, 1, what, -1));
    fuzz_push(L, fuzz_int(off + BODY(b, parent), -2, 1, what, -1));
    fuzz_push(L, fuzz_int(off + BODY(b, parent), 1000, 1, what, -1));
    snprintf(what, sizeof what, "%s.bodies[%d].joint_type", name, b);
    fuzz_push(L, fuzz_int(off + BODY(b, joint_type), 5, 1, what, -1));
    snprintf(what, sizeof what, "%s.bodies[%d].inertia.mass", name, b);
    fuzz_push(L, fuzz_double(off + BODY(b, inertia.mass), NAN, 1, what, -1));
    fuzz_push(L, fuzz_double(off + BODY(b, inertia.mass), -1.0, 1, what, -1));
    snprintf(what, sizeof what, "%s.bodies[%d].inertia.I[4]", name, b);
    fuzz_push(L, fuzz_double(off + BODY(b, inertia.I[4]), -1.0, 1, what, -1));
    snprintf(what, sizeof what, "%s.bodies[%d].R_joint[0]", name, b);
    fuzz_push(L, fuzz_double(off + BODY(b, R_joint[0]), 2.0, 1, what, -1));
    snprintf(what, sizeof what, "%s.bodies[%d].p_joint[1]", name, b);
    fuzz_push(L, fuzz_double(off + BODY(b, p_joint[1]), INFINITY, 1, what, -1));
    snprintf(what, sizeof what, "%s.bodies[%d].effort_limit", name, b);
    fuzz_push(L, fuzz_double(off + BODY(b, effort_limit), -1.0, 1, what, -1));
    snprintf(what, sizeof what, "%s.bodies[%d].joint_name", name, b);
    fuzz_push(L, fuzz_fill(off + BODY(b, joint_name), RBD_NAME_LEN, 'j', what));
    if (b > 0) {
      snprintf(what, sizeof what, "%s.bodies[%d].axis[0]", name, b);
      fuzz_push(L, fuzz_double(off + BODY(b, axis[0]), NAN, 1, what, -1));
      fuzz_push(L, fuzz_double(off + BODY(b, axis[0]), 2.0, 1, what, -1));
    }
  }
  for (f = 0; f < nf && f < RBD_MAX_FRAMES; f += 3) {
    snprintf(what, sizeof what, "%s.frames[%d].body", name, f);
    fuzz_push(L, fuzz_int(off + FRAME(f, body), -1, 1, what, -1));
    fuzz_push(L, fuzz_int(off + FRAME(f, body), nb, 1, what, -1));
    snprintf(what, sizeof what, "%s.frames[%d].p[0]", name, f);
    fuzz_push(L, fuzz_double(off + FRAME(f, p[0]), NAN, 1, what, -1));
  }
}

/* The model's state_fields, by kind (snap: the serialised state). */
static inline void fuzz_field_edits(const fmu_instance *inst, const unsigned char *snap,
                                    fuzz_edits *L) {
  const size_t base = sizeof(fmu_state_header);
  const fmu_state_field *fl;
  for (fl = inst->def->state_fields; fl && fl->name; ++fl) {
    const size_t off = base + fl->offset;
    const size_t nint = fl->size / sizeof(int32_t);
    size_t i;
    switch (fl->kind) {
      case FMU_FIELD_DOUBLES:
        for (i = 0; i < fl->size / sizeof(double); ++i) {
          fuzz_push(L, fuzz_double(off + i * sizeof(double), NAN, 1, fl->name, (long)i));
          if (i % 4 == 0)
            fuzz_push(L, fuzz_double(off + i * sizeof(double), 1e300, 0, fl->name, (long)i));
        }
        break;
      case FMU_FIELD_FIXED:
        fuzz_push(L, fuzz_int(off, fuzz_read_int(snap, off) + 1, 1, fl->name, 0));
        fuzz_push(L, fuzz_int(off, -1, 1, fl->name, 0));
        break;
      case FMU_FIELD_FLAGS:
        for (i = 0; i < nint; ++i) {
          fuzz_push(L, fuzz_int(off + 4 * i, 2, 1, fl->name, (long)i));
          fuzz_push(L, fuzz_int(off + 4 * i, -1, 1, fl->name, (long)i));
        }
        break;
      case FMU_FIELD_STRING:
        fuzz_push(L, fuzz_fill(off, (int)fl->size, 'u', fl->name));
        break;
      case FMU_FIELD_INDEX:
        for (i = 0; i < nint; ++i) {
          fuzz_push(L, fuzz_int(off + 4 * i, -1, 0, fl->name, (long)i)); /* maybe a sentinel */
          fuzz_push(L, fuzz_int(off + 4 * i, INT_MAX, 1, fl->name, (long)i));
          fuzz_push(L, fuzz_int(off + 4 * i, INT_MIN, 1, fl->name, (long)i));
          fuzz_push(L, fuzz_int(off + 4 * i, fuzz_read_int(snap, off + 4 * i) + 1, 0, fl->name,
                                (long)i));
        }
        break;
      case FMU_FIELD_MODEL:
        fuzz_model_edits(snap, off, fl->name, L);
        break;
      case FMU_FIELD_OPAQUE: /* the random flips reach it */
        break;
    }
  }
}

/* ---- one case ------------------------------------------------------------------------------------ */

static inline uint64_t fuzz_next(fuzz_run *f) { return (uint64_t)(splitmix_uniform(&f->rng) * 9007199254740992.0); }

/* The bytes a random case may flip: anywhere, or (half of the cases) outside the robot models. */
static inline size_t fuzz_random_offset(fuzz_run *f) {
  const fmu_state_field *fl;
  size_t off;
  int tries;
  if (fuzz_next(f) % 2 == 0) return (size_t)(fuzz_next(f) % f->size);
  for (tries = 0; tries < 100; ++tries) {
    int in_model = 0;
    off = (size_t)(fuzz_next(f) % f->size);
    for (fl = f->inst->def->state_fields; fl && fl->name; ++fl) {
      const size_t a = sizeof(fmu_state_header) + fl->offset;
      if (fl->kind == FMU_FIELD_MODEL && off >= a && off < a + fl->size) in_model = 1;
    }
    if (!in_model) return off;
  }
  return 0;
}

/* The live instance as it was before the case. */
static inline int fuzz_unchanged(const fuzz_run *f, double time, fmu_state mode) {
  return memcmp(f->inst->vars, f->before, f->inst->def->vars_size) == 0 &&
         f->inst->time == time && f->inst->state == mode;
}

/* An accepted state: the instance holds the candidate's data; step and read every Real
 * (memory safety; the statuses are counted, any is allowed). */
static inline void fuzz_exercise(fuzz_run *f, const unsigned char *buf) {
  api_vr vr[64];
  double out[64];
  int k = 0, n;
  CHECK(memcmp(f->inst->vars, buf + sizeof(fmu_state_header), f->inst->def->vars_size) == 0);
  if (api_step(f->c, f->inst->time, FUZZ_STEP) == API_OK)
    ++f->st.steps_ok;
  else
    ++f->st.steps_failed;
  while (k < f->inst->vt.nvars) {
    for (n = 0; n < 64 && k < f->inst->vt.nvars; ++k)
      if (f->inst->vt.vars[k].type == FMU_REAL) vr[n++] = (api_vr)k; /* FMI 2.0: vr = index */
    if (n == 0) break;
    if (api_get_real(f->c, vr, (size_t)n, out) == API_OK)
      ++f->st.gets_ok;
    else
      ++f->st.gets_failed;
  }
}

/* One case on snapshot k with edit e (NULL: random flips). */
static inline void fuzz_case(fuzz_run *f, int k, const fuzz_edit *e, unsigned char *buf) {
  const double time = f->inst->time;
  const fmu_state mode = f->inst->state;
  api_state s = NULL;
  int status, i;
  memcpy(buf, f->snap[k], f->size);
  if (e) {
    fuzz_apply(e, buf);
  } else {
    const int nflips = 1 + (int)(fuzz_next(f) % 4);
    for (i = 0; i < nflips; ++i) buf[fuzz_random_offset(f)] ^= (unsigned char)(1 + fuzz_next(f) % 255);
  }
  memcpy(f->before, f->inst->vars, f->inst->def->vars_size);
  ++f->st.cases;
  last_msg[0] = '\0';
  status = api_deserialize(f->c, (const api_byte *)buf, f->size, &s);
  if (status != API_OK) {
    ++f->st.rejected;
    CHECK_MSG(fuzz_unchanged(f, time, mode), "rejected %s changed the instance", e ? e->what : "flip");
    CHECK_MSG(strstr(last_msg, "rejected") || strstr(last_msg, "not a state"), "message: %s", last_msg);
    return;
  }
  CHECK_MSG(!(e && e->must_reject), "accepted an inconsistent state: %s", e->what);
  ++f->st.accepted;
  CHECK_EQ_INT(api_set_state(f->c, s), API_OK);
  fuzz_exercise(f, buf);
  api_free_state(f->c, &s);
  CHECK_EQ_INT(api_set_state(f->c, f->good[k]), API_OK);
}

/* The same inconsistent edit applied to a state object in memory: SetFMUstate must refuse it. */
static inline void fuzz_set_path(fuzz_run *f, int k, const fuzz_edit *e) {
  const double time = f->inst->time;
  const fmu_state mode = f->inst->state;
  api_state s = NULL;
  REQUIRE(api_deserialize(f->c, (const api_byte *)f->snap[k], f->size, &s) == API_OK);
  fuzz_apply(e, (unsigned char *)s);
  memcpy(f->before, f->inst->vars, f->inst->def->vars_size);
  CHECK_MSG(api_set_state(f->c, s) == API_ERROR, "SetFMUstate accepted %s", e->what);
  CHECK_MSG(fuzz_unchanged(f, time, mode), "refused %s changed the instance", e->what);
  api_free_state(f->c, &s);
}

/* All targeted edits on every snapshot, then random_cases random ones (FUZZ_CASES in the
 * environment overrides it). Prints the statistics. */
static inline void fuzz_run_all(fuzz_run *f, long random_cases, const char *label) {
  const clock_t start = clock();
  unsigned char *buf = (unsigned char *)malloc(f->size);
  const char *env = getenv("FUZZ_CASES");
  long i;
  int k;
  REQUIRE(buf != NULL && f->nsnap > 0);
  f->inst = (fmu_instance *)f->c;
  f->before = (unsigned char *)malloc(f->inst->def->vars_size);
  REQUIRE(f->before != NULL);
  if (env) random_cases = atol(env);
  for (k = 0; k < f->nsnap; ++k) {
    fuzz_edits L = {NULL, 0, 0};
    fuzz_header_edits(f->snap[k], &L);
    fuzz_variable_edits(f->inst, &L);
    fuzz_field_edits(f->inst, f->snap[k], &L);
    for (i = 0; i < L.n; ++i) {
      ++f->st.targeted;
      if (L.e[i].must_reject) {
        ++f->st.must_reject;
        fuzz_set_path(f, k, &L.e[i]);
      }
      fuzz_case(f, k, &L.e[i], buf);
    }
    free(L.e);
  }
  for (i = 0; i < random_cases; ++i) fuzz_case(f, (int)(fuzz_next(f) % (uint64_t)f->nsnap), NULL, buf);
  f->st.seconds = (double)(clock() - start) / CLOCKS_PER_SEC;
  printf("%s state fuzz: %ld cases (%ld targeted, %ld of them inconsistent by construction; %ld "
         "random) on %d snapshots: %ld rejected, %ld accepted (steps %ld ok, %ld failed; gets %ld "
         "ok, %ld failed), 0 crashes, %.1f s\n",
         label, f->st.cases, f->st.targeted, f->st.must_reject, f->st.cases - f->st.targeted,
         f->nsnap, f->st.rejected, f->st.accepted, f->st.steps_ok, f->st.steps_failed,
         f->st.gets_ok, f->st.gets_failed, f->st.seconds);
  free(buf);
}

#endif /* STATE_FUZZ_H */
