/*
 * urdf.c -- a small, careful reader for the URDF subset robots use (see rbd.h).
 *
 * Two stages:
 *  1. The strict XML tokenizer of xml.h delivers element events to a context-sensitive reader
 *     that records <robot>, <link> (with <inertial>: <origin>, <mass>, <inertia>) and <joint>
 *     (with <parent>, <child>, <origin>, <axis>, <limit>): one handler per element, found in the
 *     table of the enclosing element's children. Every other element is skipped with its
 *     subtree; <mimic> is refused. Values are checked as they are read (rbd.h: bounded numbers,
 *     positive semi-definite link inertias, unit axes, identifier names of moving joints).
 *  2. The recorded links and joints are checked (names, tree structure) and turned into bodies:
 *     depth-first from the root link, children in file order, fixed joints merged into their
 *     parent body, every link becoming an rbd_frame; then every body must be physical
 *     (rbd_inertia_physical).
 *
 * The parser allocates nothing; rbd_model_load_urdf reads the file into a heap buffer that it
 * frees before it returns (load time only). No global mutable state, and numbers are read by
 * xml_number, which is locale-independent (strtod would honour LC_NUMERIC of the host
 * application).
 */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L /* open, lseek, read: never block on a FIFO */
#endif
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if !defined(_WIN32)
#include <fcntl.h>
#include <sys/types.h>
#include <unistd.h>
#endif

#include "rbd.h"
#include "rbd_math.h"
#include "xml.h"

#define MAX_LINKS RBD_MAX_FRAMES
#define MAX_JOINTS RBD_MAX_FRAMES
#define WHAT_LEN (RBD_NAME_LEN + 64) /* "<inertial><origin> of link 'name'" and the like */
#define NAME_SHOWN 48                /* an element name in a message (xml_span_print cuts at 40) */

enum { U_REVOLUTE = 1, U_PRISMATIC = 2, U_FIXED = 3 };

typedef struct {
  char name[RBD_NAME_LEN];
  const char *at; /* position of the <link> tag, for messages */
  int has_inertial;
  int has_mass, has_inertia, has_origin;
  rbd_inertia inertia; /* in the link frame */
  double mass;
  double Icom[9];           /* as read, in the <inertial><origin> frame */
  double R_in[9], p_in[3]; /* <inertial><origin> */
  int parent_joint;
  int visited;
} ulink;

typedef struct {
  char name[RBD_NAME_LEN];
  const char *at;
  int type;
  char parent[RBD_NAME_LEN];
  char child[RBD_NAME_LEN];
  int has_parent, has_child, has_origin, has_axis, has_limit;
  int iparent, ichild;
  double R[9], p[3], axis[3];
  double effort, velocity; /* <limit>, 0: none */
} ujoint;

typedef struct parser parser;

/* How the reader treats an element: its handlers (either may be NULL) and the elements it reads
 * inside it (NULL: the children are skipped). The end handler gets the end tag, or the
 * empty-element tag itself. */
typedef struct element {
  const char *name;
  int (*start)(parser *P, const xml_token *t);
  int (*end)(parser *P, const xml_token *t);
  const struct element *children; /* ends with a NULL name */
} element;

struct parser {
  xml_reader xml;
  const element *open[XML_MAX_DEPTH]; /* per open element; NULL: skipped with its subtree */
  char robot_name[RBD_NAME_LEN];
  ulink links[MAX_LINKS];
  int nlinks;
  ujoint joints[MAX_JOINTS];
  int njoints;
};

/* ---- errors ------------------------------------------------------------------------------- */

/* Formats "line N: message" (or just the message when at is NULL) into the caller's buffer;
 * returns code. */
static int fail(parser *P, int code, const char *at, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  xml_vmessage(&P->xml, at, fmt, ap);
  va_end(ap);
  return code;
}

/* ---- attribute values --------------------------------------------------------------------- */

/* Decodes an attribute value (entity references) into out[cap]. Returns 0, or an error code with
 * a message naming the attribute `an` of element `what`. */
static int decode_value(parser *P, xml_span v, const char *an, const char *what, char *out, size_t cap) {
  const char *at = v.s;
  switch (xml_decode(v, out, cap, &at)) {
    case XML_DECODE_OK:
      return 0;
    case XML_DECODE_NO_SEMICOLON:
      return fail(P, RBD_ERR_XML, at, "malformed XML: '&' without ';' in attribute '%s' of %s", an, what);
    case XML_DECODE_BAD_REFERENCE:
      return fail(P, RBD_ERR_XML, at, "malformed XML: unknown entity reference in attribute '%s' of %s", an, what);
    default:
      return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s is too long (at most %d characters)", an, what,
                  (int)cap - 1);
  }
}

/* Required attribute, decoded into out[cap]. */
static int get_text(parser *P, const xml_token *t, const char *an, const char *what, char *out, size_t cap,
                    xml_span *raw) {
  if (!xml_attr(t, an, raw)) return fail(P, RBD_ERR_URDF, t->at, "missing attribute '%s' of %s", an, what);
  return decode_value(P, *raw, an, what, out, cap);
}

/* Required, non-empty name attribute. */
static int get_name(parser *P, const xml_token *t, const char *an, const char *what, char *out) {
  xml_span v;
  const int ret = get_text(P, t, an, what, out, RBD_NAME_LEN, &v);
  if (ret) return ret;
  if (out[0] == '\0') return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s is empty", an, what);
  return 0;
}

static const char *skip_space(const char *p, const char *end) {
  while (p < end && xml_is_space(*p)) ++p;
  return p;
}

/* Exactly n numbers separated by whitespace in the value v of attribute an. */
static int read_numbers(parser *P, xml_span v, const char *an, const char *what, int n, double *out) {
  const char *p = v.s, *end = v.s + v.n;
  const char *plural = n == 1 ? "" : "s";
  char shown[NAME_SHOWN];
  int k;
  xml_span_print(v, shown, sizeof shown);
  for (k = 0; k < n; ++k) {
    const char *next;
    p = skip_space(p, end);
    if (p == end)
      return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s: expected %d number%s, got %d in '%s'", an, what, n,
                  plural, k, shown);
    if (xml_number(p, end, &next, &out[k]) != 0 || (next < end && !xml_is_space(*next)))
      return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s: '%s' is not a valid number%s", an, what, shown,
                  n == 1 ? "" : " list");
    if (!(fabs(out[k]) <= RBD_URDF_MAX_ABS))
      return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s: %g is not a physical value (|value| > %g)", an, what,
                  out[k], RBD_URDF_MAX_ABS);
    p = next;
  }
  if (skip_space(p, end) != end)
    return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s: expected %d number%s, got more in '%s'", an, what, n,
                plural, shown);
  return 0;
}

/* n numbers in attribute an. Returns 0, an error code (> 0), or ABSENT if the attribute is
 * missing and not required (out is left alone: the caller's default stays). */
#define ABSENT (-1)
static int get_numbers(parser *P, const xml_token *t, const char *an, const char *what, int n, double *out,
                       int required) {
  xml_span v;
  if (xml_attr(t, an, &v)) return read_numbers(P, v, an, what, n, out);
  if (required) return fail(P, RBD_ERR_URDF, t->at, "missing attribute '%s' of %s", an, what);
  return ABSENT;
}

/* One number >= 0 in attribute an (required, or else left alone when absent). Returns 0 or an
 * error code. */
static int get_nonnegative(parser *P, const xml_token *t, const char *an, const char *what, double *out,
                           int required) {
  const int ret = get_numbers(P, t, an, what, 1, out, required);
  if (ret > 0) return ret;
  if (*out < 0.0) return fail(P, RBD_ERR_URDF, t->at, "attribute '%s' of %s: %g is negative", an, what, *out);
  return 0;
}

/* <origin xyz rpy> (both optional, default zero) */
static int read_origin(parser *P, const xml_token *t, const char *what, double R[9], double p[3]) {
  double rpy[3] = {0.0, 0.0, 0.0};
  int ret;
  p[0] = p[1] = p[2] = 0.0;
  ret = get_numbers(P, t, "xyz", what, 3, p, 0);
  if (ret > 0) return ret;
  ret = get_numbers(P, t, "rpy", what, 3, rpy, 0);
  if (ret > 0) return ret;
  rbd_rpy_to_R(rpy[0], rpy[1], rpy[2], R);
  return 0;
}

/* ---- element handlers --------------------------------------------------------------------- */

static int find_link(const parser *P, const char *name) {
  int i;
  for (i = 0; i < P->nlinks; ++i)
    if (strcmp(P->links[i].name, name) == 0) return i;
  return -1;
}

static int find_joint_rec(const parser *P, const char *name) {
  int i;
  for (i = 0; i < P->njoints; ++i)
    if (strcmp(P->joints[i].name, name) == 0) return i;
  return -1;
}

static ulink *current_link(parser *P) { return &P->links[P->nlinks - 1]; }
static ujoint *current_joint(parser *P) { return &P->joints[P->njoints - 1]; }

/* An element (described by tag, e.g. "<mass>") that may appear once inside link or joint `name`
 * (owner "link" or "joint"): marks it seen, or fails on the second one. */
static int only_one(parser *P, const xml_token *t, int *seen, const char *owner, const char *name,
                    const char *tag) {
  if (*seen) return fail(P, RBD_ERR_URDF, t->at, "%s '%s': more than one %s", owner, name, tag);
  *seen = 1;
  return 0;
}

/* only_one for element `tag` of link or joint `name`, and what = "<tag> of owner 'name'" for the
 * messages about its attributes. */
static int open_once(parser *P, const xml_token *t, int *seen, const char *owner, const char *name,
                     const char *tag, char what[WHAT_LEN]) {
  const int ret = only_one(P, t, seen, owner, name, tag);
  snprintf(what, WHAT_LEN, "%s of %s '%s'", tag, owner, name);
  return ret;
}

static int robot_start(parser *P, const xml_token *t) {
  return get_name(P, t, "name", "<robot>", P->robot_name);
}

static int link_start(parser *P, const xml_token *t) {
  ulink *L;
  int ret;
  if (P->nlinks >= MAX_LINKS) return fail(P, RBD_ERR_LIMIT, t->at, "too many links (at most %d)", MAX_LINKS);
  L = &P->links[P->nlinks];
  memset(L, 0, sizeof *L);
  L->at = t->at;
  L->parent_joint = -1;
  ret = get_name(P, t, "name", "<link>", L->name);
  if (ret) return ret;
  if (find_link(P, L->name) >= 0) return fail(P, RBD_ERR_URDF, t->at, "duplicate link name '%s'", L->name);
  ++P->nlinks;
  return 0;
}

static int inertial_start(parser *P, const xml_token *t) {
  ulink *L = current_link(P);
  const int ret = only_one(P, t, &L->has_inertial, "link", L->name, "<inertial>");
  if (!ret) m3_identity(L->R_in);
  return ret;
}

static int inertial_origin_start(parser *P, const xml_token *t) {
  ulink *L = current_link(P);
  char what[WHAT_LEN];
  const int ret = only_one(P, t, &L->has_origin, "link", L->name, "<origin> in <inertial>");
  if (ret) return ret;
  snprintf(what, sizeof what, "<inertial><origin> of link '%s'", L->name);
  return read_origin(P, t, what, L->R_in, L->p_in);
}

static int mass_start(parser *P, const xml_token *t) {
  ulink *L = current_link(P);
  char what[WHAT_LEN];
  const int ret = open_once(P, t, &L->has_mass, "link", L->name, "<mass>", what);
  return ret ? ret : get_nonnegative(P, t, "value", what, &L->mass, 1);
}

/* <inertia ixx ixy ixz iyy iyz izz>, all required: the symmetric tensor Icom. */
static int inertia_start(parser *P, const xml_token *t) {
  static const char *const names[6] = {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"};
  ulink *L = current_link(P);
  char what[WHAT_LEN];
  double v[6];
  int k, ret = open_once(P, t, &L->has_inertia, "link", L->name, "<inertia>", what);
  if (ret) return ret;
  for (k = 0; k < 6; ++k) {
    ret = get_numbers(P, t, names[k], what, 1, &v[k], 1);
    if (ret) return ret;
  }
  L->Icom[0] = v[0];
  L->Icom[1] = L->Icom[3] = v[1];
  L->Icom[2] = L->Icom[6] = v[2];
  L->Icom[4] = v[3];
  L->Icom[5] = L->Icom[7] = v[4];
  L->Icom[8] = v[5];
  return 0;
}

/* A link's own tensor must be positive semi-definite (its body, with the links fixed to it, is
 * checked to be a rigid body once the tree is built). */
static int check_link_tensor(parser *P, const xml_token *t, const ulink *L) {
  double ev[3];
  rbd_sym3_eigenvalues(L->Icom, ev); /* finite: the numbers are bounded */
  if (ev[0] >= -RBD_INERTIA_SYM_RTOL * fabs(ev[2])) return 0;
  return fail(P, RBD_ERR_URDF, t->elem_at,
              "link '%s': <inertia> is not positive semi-definite (principal moments %g, %g, %g kg m^2)", L->name,
              ev[0], ev[1], ev[2]);
}

/* </inertial>: mass and inertia are required; the inertia goes to the link frame. */
static int inertial_end(parser *P, const xml_token *t) {
  ulink *L = current_link(P);
  if (!L->has_mass) return fail(P, RBD_ERR_URDF, t->elem_at, "link '%s': <inertial> has no <mass>", L->name);
  if (!L->has_inertia) return fail(P, RBD_ERR_URDF, t->elem_at, "link '%s': <inertial> has no <inertia>", L->name);
  L->inertia.mass = L->mass;
  v3_copy(L->p_in, L->inertia.com);
  m3_congruence_sym(L->R_in, L->Icom, L->inertia.I);
  return check_link_tensor(P, t, L);
}

/* The type attribute of <joint>: revolute, continuous, prismatic or fixed. */
static int read_joint_type(parser *P, const xml_token *t, ujoint *J) {
  static const struct {
    const char *name;
    int type; /* 0: known but not supported */
  } k_types[] = {{"revolute", U_REVOLUTE}, {"continuous", U_REVOLUTE}, {"prismatic", U_PRISMATIC},
                 {"fixed", U_FIXED},       {"floating", 0},            {"planar", 0}};
  char what[WHAT_LEN], type[32];
  xml_span raw;
  size_t k;
  int ret;
  snprintf(what, sizeof what, "<joint> '%s'", J->name);
  ret = get_text(P, t, "type", what, type, sizeof type, &raw);
  if (ret) return ret;
  for (k = 0; k < sizeof k_types / sizeof k_types[0]; ++k) {
    if (strcmp(type, k_types[k].name) != 0) continue;
    if (k_types[k].type == 0)
      return fail(P, RBD_ERR_URDF, t->at,
                  "joint '%s': type '%s' is not supported (only revolute, continuous, prismatic and fixed "
                  "joints; the root link is the free-floating base)",
                  J->name, type);
    J->type = k_types[k].type;
    return 0;
  }
  return fail(P, RBD_ERR_URDF, t->at, "joint '%s': unknown joint type '%s'", J->name, type);
}

/* [A-Za-z_][A-Za-z0-9_]*: a name that can stand in an FMI structured variable name unquoted. */
static int is_identifier(const char *s) {
  const char *p;
  if (!((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || *s == '_')) return 0;
  for (p = s + 1; *p; ++p)
    if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') || *p == '_')) return 0;
  return 1;
}

static int joint_start(parser *P, const xml_token *t) {
  ujoint *J;
  int ret;
  if (P->njoints >= MAX_JOINTS) return fail(P, RBD_ERR_LIMIT, t->at, "too many joints (at most %d)", MAX_JOINTS);
  J = &P->joints[P->njoints];
  memset(J, 0, sizeof *J);
  J->at = t->at;
  m3_identity(J->R);
  J->axis[0] = 1.0;
  ret = get_name(P, t, "name", "<joint>", J->name);
  if (ret) return ret;
  if (find_joint_rec(P, J->name) >= 0) return fail(P, RBD_ERR_URDF, t->at, "duplicate joint name '%s'", J->name);
  ret = read_joint_type(P, t, J);
  if (ret) return ret;
  if (J->type != U_FIXED && !is_identifier(J->name))
    return fail(P, RBD_ERR_URDF, t->at,
                "joint '%s': the name of a moving joint must be an identifier (letters, digits and '_', not "
                "starting with a digit): it names FMI variables such as '%s.r[1]'",
                J->name, J->name);
  ++P->njoints;
  return 0;
}

/* <parent link> or <child link> (tag "<parent>" or "<child>") into out. */
static int read_joint_link(parser *P, const xml_token *t, const char *tag, int *seen, char *out) {
  ujoint *J = current_joint(P);
  char what[WHAT_LEN];
  const int ret = open_once(P, t, seen, "joint", J->name, tag, what);
  if (ret) return ret;
  return get_name(P, t, "link", what, out);
}

static int parent_start(parser *P, const xml_token *t) {
  ujoint *J = current_joint(P);
  return read_joint_link(P, t, "<parent>", &J->has_parent, J->parent);
}

static int child_start(parser *P, const xml_token *t) {
  ujoint *J = current_joint(P);
  return read_joint_link(P, t, "<child>", &J->has_child, J->child);
}

static int joint_origin_start(parser *P, const xml_token *t) {
  ujoint *J = current_joint(P);
  char what[WHAT_LEN];
  const int ret = open_once(P, t, &J->has_origin, "joint", J->name, "<origin>", what);
  if (ret) return ret;
  return read_origin(P, t, what, J->R, J->p);
}

/* <axis xyz>: absent, the default (1, 0, 0) stays; normalised unless the joint is fixed. */
static int axis_start(parser *P, const xml_token *t) {
  ujoint *J = current_joint(P);
  char what[WHAT_LEN];
  double n;
  int ret = open_once(P, t, &J->has_axis, "joint", J->name, "<axis>", what);
  if (ret) return ret;
  ret = get_numbers(P, t, "xyz", what, 3, J->axis, 0);
  if (ret > 0) return ret;
  if (J->type == U_FIXED) return 0;
  /* scaled by the largest component first, so that a tiny (even subnormal) axis keeps its direction */
  n = fmax(fabs(J->axis[0]), fmax(fabs(J->axis[1]), fabs(J->axis[2])));
  if (!(n > 0.0)) return fail(P, RBD_ERR_URDF, t->at, "joint '%s': <axis> attribute 'xyz' is the zero vector", J->name);
  J->axis[0] /= n;
  J->axis[1] /= n;
  J->axis[2] /= n;
  v3_scale(1.0 / v3_norm(J->axis), J->axis, J->axis);
  return 0;
}

/* <limit effort velocity> (lower and upper are not read): finite, >= 0; absent or 0, no limit. */
static int limit_start(parser *P, const xml_token *t) {
  ujoint *J = current_joint(P);
  char what[WHAT_LEN];
  int ret = open_once(P, t, &J->has_limit, "joint", J->name, "<limit>", what);
  if (!ret) ret = get_nonnegative(P, t, "effort", what, &J->effort, 0);
  if (!ret) ret = get_nonnegative(P, t, "velocity", what, &J->velocity, 0);
  return ret;
}

static int mimic_start(parser *P, const xml_token *t) {
  return fail(P, RBD_ERR_URDF, t->at, "joint '%s': <mimic> joints are not supported", current_joint(P)->name);
}

/* </joint>: parent and child are required. */
static int joint_end(parser *P, const xml_token *t) {
  const ujoint *J = current_joint(P);
  if (!J->has_parent) return fail(P, RBD_ERR_URDF, t->elem_at, "joint '%s': missing <parent>", J->name);
  if (!J->has_child) return fail(P, RBD_ERR_URDF, t->elem_at, "joint '%s': missing <child>", J->name);
  return 0;
}

/* ---- the elements read -------------------------------------------------------------------- */

static const element k_inertial_children[] = {{"origin", inertial_origin_start, NULL, NULL},
                                              {"mass", mass_start, NULL, NULL},
                                              {"inertia", inertia_start, NULL, NULL},
                                              {NULL, NULL, NULL, NULL}};

static const element k_link_children[] = {{"inertial", inertial_start, inertial_end, k_inertial_children},
                                          {NULL, NULL, NULL, NULL}};

static const element k_joint_children[] = {{"parent", parent_start, NULL, NULL}, {"child", child_start, NULL, NULL},
                                           {"origin", joint_origin_start, NULL, NULL},
                                           {"axis", axis_start, NULL, NULL},
                                           {"limit", limit_start, NULL, NULL},
                                           {"mimic", mimic_start, NULL, NULL},
                                           {NULL, NULL, NULL, NULL}};

static const element k_robot_children[] = {{"link", link_start, NULL, k_link_children},
                                           {"joint", joint_start, joint_end, k_joint_children},
                                           {NULL, NULL, NULL, NULL}};

static const element k_robot = {"robot", robot_start, NULL, k_robot_children};

static const element *find_child(const element *parent, xml_span name) {
  const element *c;
  if (!parent || !parent->children) return NULL;
  for (c = parent->children; c->name; ++c)
    if (xml_span_eq(name, c->name)) return c;
  return NULL;
}

static int element_start(parser *P, const xml_token *t) {
  const element *e;
  if (t->depth > 0) {
    e = find_child(P->open[t->depth - 1], t->name);
  } else if (xml_span_eq(t->name, k_robot.name)) {
    e = &k_robot;
  } else {
    char nm[NAME_SHOWN];
    xml_span_print(t->name, nm, sizeof nm);
    return fail(P, RBD_ERR_URDF, t->at, "root element is <%s>, expected <robot>", nm);
  }
  P->open[t->depth] = e;
  return e && e->start ? e->start(P, t) : 0;
}

static int element_end(parser *P, const xml_token *t) {
  const element *e = P->open[t->depth];
  return e && e->end ? e->end(P, t) : 0;
}

static int read_document(parser *P) {
  xml_token t;
  for (;;) {
    int ret;
    if (xml_next(&P->xml, &t) != 0) return RBD_ERR_XML;
    if (t.type == XML_EOF) break;
    ret = t.type == XML_END ? element_end(P, &t) : element_start(P, &t);
    if (!ret && t.type == XML_EMPTY) ret = element_end(P, &t);
    if (ret) return ret;
  }
  if (!P->xml.seen_root) return fail(P, RBD_ERR_XML, NULL, "malformed XML: no root element (expected <robot>)");
  return 0;
}

/* ---- tree building ------------------------------------------------------------------------ */

static int add_frame(parser *P, rbd_model *m, int link, int body, const double R[9], const double p[3]) {
  rbd_frame *f;
  if (m->nframes >= RBD_MAX_FRAMES)
    return fail(P, RBD_ERR_LIMIT, P->links[link].at, "too many frames (at most %d)", RBD_MAX_FRAMES);
  f = &m->frames[m->nframes++];
  memcpy(f->name, P->links[link].name, RBD_NAME_LEN);
  f->body = body;
  memcpy(f->R, R, sizeof f->R);
  memcpy(f->p, p, sizeof f->p);
  return 0;
}

/* Visits link `link`, which is placed at (R, p) in the frame of body `body`. */
static int visit(parser *P, rbd_model *m, int link, int body, const double R[9], const double p[3]) {
  int j, ret;
  P->links[link].visited = 1;
  ret = add_frame(P, m, link, body, R, p);
  if (ret) return ret;
  for (j = 0; j < P->njoints; ++j) {
    const ujoint *J = &P->joints[j];
    double Rc[9], pc[3], t[3];
    const ulink *C;
    if (J->iparent != link) continue;
    C = &P->links[J->ichild];
    m3_mul(R, J->R, Rc);
    m3_vec(R, J->p, t);
    v3_add(p, t, pc);
    if (J->type == U_FIXED) {
      if (C->has_inertial) {
        rbd_inertia moved;
        rbd_inertia_transform(&C->inertia, Rc, pc, &moved);
        rbd_inertia_add(&m->bodies[body].inertia, &moved, &m->bodies[body].inertia);
      }
      ret = visit(P, m, J->ichild, body, Rc, pc);
    } else {
      rbd_body *b;
      int nb;
      static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
      static const double Z3[3] = {0, 0, 0};
      if (m->nbodies >= RBD_MAX_BODIES)
        return fail(P, RBD_ERR_LIMIT, J->at,
                    "too many bodies: joint '%s' would be moving body %d, at most RBD_MAX_BODIES = %d (including "
                    "the base) are supported",
                    J->name, m->nbodies, RBD_MAX_BODIES);
      nb = m->nbodies++;
      b = &m->bodies[nb];
      memcpy(b->link_name, C->name, RBD_NAME_LEN);
      memcpy(b->joint_name, J->name, RBD_NAME_LEN);
      b->parent = body;
      b->joint_type = J->type == U_PRISMATIC ? RBD_JOINT_PRISMATIC : RBD_JOINT_REVOLUTE;
      memcpy(b->R_joint, Rc, sizeof Rc);
      memcpy(b->p_joint, pc, sizeof pc);
      v3_copy(J->axis, b->axis);
      b->inertia = C->inertia; /* zero if the link has no <inertial> */
      b->effort_limit = J->effort;
      b->velocity_limit = J->velocity;
      ret = visit(P, m, J->ichild, nb, I3, Z3);
    }
    if (ret) return ret;
  }
  return 0;
}

/* Body i (its link and the links fixed to it) must be a rigid body: mass > 0 and a physical
 * inertia, since every body of the free-floating tree moves. */
static int check_body_inertia(parser *P, const rbd_model *m, int i, int root) {
  const rbd_body *b = &m->bodies[i];
  double ev[3];
  const int code = rbd_inertia_physical(&b->inertia, ev);
  char who[WHAT_LEN + 32];
  const char *at;
  if (code == RBD_INERTIA_OK) return 0;
  if (i == 0) {
    snprintf(who, sizeof who, "link '%s' (the free-floating base)", b->link_name);
    at = P->links[root].at;
  } else {
    snprintf(who, sizeof who, "link '%s' (moving body of joint '%s')", b->link_name, b->joint_name);
    at = P->joints[P->links[find_link(P, b->link_name)].parent_joint].at;
  }
  if (code == RBD_INERTIA_MASS)
    return fail(P, RBD_ERR_URDF, at,
                "%s: non-positive mass %g kg (every body needs mass > 0: an <inertial> of its own or of a link fixed "
                "to it)",
                who, b->inertia.mass);
  return fail(P, RBD_ERR_URDF, at,
              "%s: %s: principal moments %g, %g, %g kg m^2 about its centre of mass, mass %g kg (the links fixed to "
              "it included)",
              who, rbd_inertia_problem(code), ev[0], ev[1], ev[2], b->inertia.mass);
}

static int build_model(parser *P, rbd_model *m) {
  int i, j, root = -1, ret;
  static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  static const double Z3[3] = {0, 0, 0};
  if (P->nlinks == 0) return fail(P, RBD_ERR_URDF, NULL, "<robot> '%s' has no <link>", P->robot_name);
  for (j = 0; j < P->njoints; ++j) {
    ujoint *J = &P->joints[j];
    J->iparent = find_link(P, J->parent);
    if (J->iparent < 0)
      return fail(P, RBD_ERR_URDF, J->at, "joint '%s': parent link '%s' not found", J->name, J->parent);
    J->ichild = find_link(P, J->child);
    if (J->ichild < 0)
      return fail(P, RBD_ERR_URDF, J->at, "joint '%s': child link '%s' not found", J->name, J->child);
    if (J->ichild == J->iparent)
      return fail(P, RBD_ERR_URDF, J->at, "joint '%s' connects link '%s' to itself (a cycle)", J->name, J->child);
    if (P->links[J->ichild].parent_joint >= 0)
      return fail(P, RBD_ERR_URDF, J->at, "link '%s' has two parents: joints '%s' and '%s'", J->child,
                  P->joints[P->links[J->ichild].parent_joint].name, J->name);
    P->links[J->ichild].parent_joint = j;
  }
  for (i = 0; i < P->nlinks; ++i) {
    if (P->links[i].parent_joint >= 0) continue;
    if (root >= 0)
      return fail(P, RBD_ERR_URDF, P->links[i].at,
                  "more than one root link ('%s' and '%s'): the links do not form a single tree",
                  P->links[root].name, P->links[i].name);
    root = i;
  }
  if (root < 0)
    return fail(P, RBD_ERR_URDF, NULL, "no root link: every link has a parent, the joints form a cycle");

  memcpy(m->name, P->robot_name, RBD_NAME_LEN);
  m->nbodies = 1;
  memcpy(m->bodies[0].link_name, P->links[root].name, RBD_NAME_LEN);
  m->bodies[0].joint_name[0] = '\0';
  m->bodies[0].parent = -1;
  m->bodies[0].joint_type = RBD_JOINT_FREE;
  m3_identity(m->bodies[0].R_joint);
  m->bodies[0].inertia = P->links[root].inertia;
  ret = visit(P, m, root, 0, I3, Z3);
  if (ret) return ret;
  for (i = 0; i < P->nlinks; ++i)
    if (!P->links[i].visited)
      return fail(P, RBD_ERR_URDF, P->links[i].at,
                  "cycle in the kinematic tree: link '%s' is not reachable from the root link '%s'",
                  P->links[i].name, P->links[root].name);
  for (i = 0; i < m->nbodies; ++i) {
    ret = check_body_inertia(P, m, i, root);
    if (ret) return ret;
  }
  m->ndof = m->nbodies - 1;
  m->nv = 6 + m->ndof;
  return 0;
}


/* ---- public ------------------------------------------------------------------------------- */

int rbd_model_parse_urdf(rbd_model *model, const char *xml, char *err, size_t errlen) {
  parser P;
  int ret;
  if (err && errlen) err[0] = '\0';
  if (!model) return RBD_ERR_URDF;
  memset(model, 0, sizeof *model);
  memset(&P, 0, sizeof P);
  xml_init(&P.xml, xml, err, errlen);
  if (!xml) return fail(&P, RBD_ERR_XML, NULL, "no URDF document (NULL)");
  ret = read_document(&P);
  if (!ret) ret = build_model(&P, model);
  if (ret) memset(model, 0, sizeof *model);
  return ret;
}

static void message(char *err, size_t errlen, const char *fmt, ...) {
  va_list ap;
  if (!err || errlen == 0) return;
  va_start(ap, fmt);
  vsnprintf(err, errlen, fmt, ap);
  va_end(ap);
}

/* The NUL-terminated document of n bytes in buf (heap): a NUL inside is refused. */
static int accept_text(const char *path, char *buf, size_t n, char **doc, char *err, size_t errlen) {
  buf[n] = '\0';
  if (strlen(buf) != n) {
    free(buf);
    message(err, errlen, "%s: not a text file (contains a NUL byte)", path);
    return RBD_ERR_XML;
  }
  *doc = buf;
  return 0;
}

#if !defined(_WIN32)
/* Reads the file into *doc (heap, NUL-terminated, freed by the caller). The document goes to the
 * heap: this is load time (instantiation), never the hot path, and importers may call
 * fmi2Instantiate on threads with small stacks. Opened without blocking, and its size taken by
 * seeking: what cannot be seeked (a FIFO would block the importer forever, a socket) is refused
 * at once, and so is a file of more than RBD_URDF_MAX_BYTES. (Not fstat: its symbol would raise
 * the glibc the FMUs need to 2.33.) */
static int read_file(const char *path, char **doc, char *err, size_t errlen) {
  char *buf;
  size_t n = 0;
  off_t size;
  const int fd = open(path, O_RDONLY | O_NONBLOCK);
  if (fd < 0) {
    message(err, errlen, "cannot open URDF file '%s': %s", path, strerror(errno));
    return RBD_ERR_IO;
  }
  if (lseek(fd, 0, SEEK_SET) != 0) {
    close(fd);
    message(err, errlen, "URDF file '%s' is not a regular file (it cannot be seeked: a FIFO or a socket?)", path);
    return RBD_ERR_IO;
  }
  {
    char probe;
    if (read(fd, &probe, 1) < 0) { /* a directory */
      message(err, errlen, "cannot read URDF file '%s': %s", path, strerror(errno));
      close(fd);
      return RBD_ERR_IO;
    }
  }
  size = lseek(fd, 0, SEEK_END);
  if (size < 0 || lseek(fd, 0, SEEK_SET) != 0) {
    close(fd);
    message(err, errlen, "cannot read URDF file '%s': its size is unknown", path);
    return RBD_ERR_IO;
  }
  if (size > RBD_URDF_MAX_BYTES) {
    close(fd);
    message(err, errlen, "URDF file '%s' is too large (%lld bytes, at most %ld)", path, (long long)size,
            RBD_URDF_MAX_BYTES);
    return RBD_ERR_IO;
  }
  buf = (char *)malloc((size_t)size + 1);
  if (!buf) {
    close(fd);
    message(err, errlen, "cannot read URDF file '%s': out of memory", path);
    return RBD_ERR_IO;
  }
  while (n < (size_t)size) { /* a file that grows meanwhile is read up to its size when opened */
    const ssize_t got = read(fd, buf + n, (size_t)size - n);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) {
      message(err, errlen, "cannot read URDF file '%s': %s", path, got < 0 ? strerror(errno) : "it ended early");
      close(fd);
      free(buf);
      return RBD_ERR_IO;
    }
    n += (size_t)got;
  }
  close(fd);
  return accept_text(path, buf, n, doc, err, errlen);
}
#else
/* Without POSIX: stdio, with the same size bound. */
static int read_file(const char *path, char **doc, char *err, size_t errlen) {
  FILE *f = fopen(path, "rb");
  char *buf = NULL;
  long size;
  size_t n;
  if (!f) {
    message(err, errlen, "cannot open URDF file '%s': %s", path, strerror(errno));
    return RBD_ERR_IO;
  }
  if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || size > RBD_URDF_MAX_BYTES || fseek(f, 0, SEEK_SET) != 0 ||
      !(buf = (char *)malloc((size_t)size + 1))) {
    fclose(f);
    message(err, errlen, "cannot read URDF file '%s': too large or not seekable", path);
    return RBD_ERR_IO;
  }
  n = fread(buf, 1, (size_t)size, f);
  if (ferror(f) || n != (size_t)size) {
    fclose(f);
    free(buf);
    message(err, errlen, "cannot read URDF file '%s'", path);
    return RBD_ERR_IO;
  }
  fclose(f);
  return accept_text(path, buf, n, doc, err, errlen);
}
#endif

int rbd_model_load_urdf(rbd_model *model, const char *path, char *err, size_t errlen) {
  char *doc = NULL;
  char msg[512];
  int ret;
  if (err && errlen) err[0] = '\0';
  if (model) memset(model, 0, sizeof *model);
  if (!path) {
    message(err, errlen, "no URDF path (NULL)");
    return RBD_ERR_IO;
  }
  ret = read_file(path, &doc, err, errlen);
  if (ret) return ret;
  ret = rbd_model_parse_urdf(model, doc, msg, sizeof msg);
  free(doc);
  if (ret) message(err, errlen, "%s: %s", path, msg);
  return ret;
}
