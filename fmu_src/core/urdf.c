/*
 * urdf.c -- a small, careful reader for the URDF subset robots use (see rbd.h).
 *
 * Two stages:
 *  1. A strict XML tokenizer (elements, attributes with quoted values, entity references in
 *     attribute values, comments, processing instructions, CDATA, a DOCTYPE) drives a
 *     context-sensitive reader that records <robot>, <link> (with <inertial>) and <joint> (with
 *     <parent>, <child>, <origin>, <axis>). Every other element is skipped with its subtree.
 *  2. The recorded links and joints are checked (names, tree structure) and turned into bodies:
 *     depth-first from the root link, children in file order, fixed joints merged into their
 *     parent body, every link becoming an rbd_frame.
 *
 * The parser allocates nothing; rbd_model_load_urdf reads the file into a heap buffer that it
 * frees before it returns (load time only). No global mutable state, and a locale-independent
 * number parser (strtod would honour LC_NUMERIC of the host application).
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rbd.h"
#include "rbd_math.h"

#define MAX_LINKS RBD_MAX_FRAMES
#define MAX_JOINTS RBD_MAX_FRAMES
#define MAX_DEPTH 64

typedef struct {
  const char *s;
  size_t n;
} span;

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
  int has_parent, has_child, has_origin, has_axis;
  int iparent, ichild;
  double R[9], p[3], axis[3];
} ujoint;

typedef enum { TK_EOF = 0, TK_START, TK_EMPTY, TK_END } tk_type;

typedef struct {
  tk_type type;
  span name;
  const char *attrs;     /* first character after the element name */
  const char *attrs_end; /* the '/' of '/>' or the '>' */
  const char *at;        /* the '<' */
} token;

typedef enum { C_ROBOT, C_LINK, C_INERTIAL, C_JOINT, C_LEAF, C_IGNORE } ctx_kind;

typedef struct {
  span name;
  ctx_kind kind;
  const char *at;
} frame_entry;

typedef struct {
  const char *doc;
  const char *cur;
  char *err;
  size_t errlen;
  int depth;
  int seen_root;
  frame_entry stack[MAX_DEPTH];
  char robot_name[RBD_NAME_LEN];
  ulink links[MAX_LINKS];
  int nlinks;
  ujoint joints[MAX_JOINTS];
  int njoints;
  int body_has_inertial[RBD_MAX_BODIES];
} parser;

/* ---- errors ------------------------------------------------------------------------------- */

static int line_of(const parser *P, const char *at) {
  int line = 1;
  const char *s;
  if (!at) return 0;
  for (s = P->doc; s < at && *s; ++s)
    if (*s == '\n') ++line;
  return line;
}

/* Formats "line N: message" (or just the message when at is NULL) into P->err; returns code. */
static int fail(parser *P, int code, const char *at, const char *fmt, ...) {
  va_list ap;
  size_t used = 0;
  if (!P->err || P->errlen == 0) return code;
  P->err[0] = '\0';
  if (at) {
    int n = snprintf(P->err, P->errlen, "line %d: ", line_of(P, at));
    if (n > 0) used = (size_t)n < P->errlen ? (size_t)n : P->errlen - 1;
  }
  va_start(ap, fmt);
  vsnprintf(P->err + used, P->errlen - used, fmt, ap);
  va_end(ap);
  return code;
}

/* ---- characters, names, numbers ----------------------------------------------------------- */

static int is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
static int is_name_start(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':' ||
         (unsigned char)c >= 0x80;
}
static int is_name_char(char c) {
  return is_name_start(c) || (c >= '0' && c <= '9') || c == '-' || c == '.';
}

static int span_eq(span a, const char *s) {
  const size_t n = strlen(s);
  return a.n == n && memcmp(a.s, s, n) == 0;
}

/* Print at most 40 characters of a span for messages. */
static void span_print(span a, char *out, size_t outlen) {
  size_t n = a.n < 40 ? a.n : 40;
  if (n >= outlen) n = outlen - 1;
  memcpy(out, a.s, n);
  out[n] = '\0';
  if (a.n > n && n >= 3) memcpy(out + n - 3, "...", 3);
}

static const double k_pow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                 1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* Locale-independent decimal number: [+-] digits [. digits] [(e|E) [+-] digits]. Correctly
 * rounded for up to 15 significant digits and |exponent| <= 22 (Clinger's fast path), within an
 * ulp or two otherwise. Returns 0 on success and sets *next. */
static int parse_double(const char *s, const char *end, const char **next, double *out) {
  const char *p = s;
  int neg = 0, any = 0, ndig = 0, exp10 = 0;
  uint64_t mant = 0;
  double v;
  if (p < end && (*p == '+' || *p == '-')) {
    neg = *p == '-';
    ++p;
  }
  while (p < end && *p >= '0' && *p <= '9') {
    any = 1;
    if (ndig < 19) {
      mant = mant * 10u + (uint64_t)(*p - '0');
      if (mant != 0) ++ndig;
    } else {
      ++exp10;
    }
    ++p;
  }
  if (p < end && *p == '.') {
    ++p;
    while (p < end && *p >= '0' && *p <= '9') {
      any = 1;
      if (ndig < 19) {
        mant = mant * 10u + (uint64_t)(*p - '0');
        if (mant != 0) ++ndig;
        --exp10;
      }
      ++p;
    }
  }
  if (!any) return -1;
  if (p < end && (*p == 'e' || *p == 'E')) {
    int eneg = 0, e = 0, edig = 0;
    ++p;
    if (p < end && (*p == '+' || *p == '-')) {
      eneg = *p == '-';
      ++p;
    }
    while (p < end && *p >= '0' && *p <= '9') {
      if (e < 100000) e = e * 10 + (*p - '0');
      ++edig;
      ++p;
    }
    if (!edig) return -1;
    exp10 += eneg ? -e : e;
  }
  if (mant == 0) {
    v = 0.0;
  } else if (mant <= ((uint64_t)1 << 53) && exp10 >= -22 && exp10 <= 22) {
    v = exp10 >= 0 ? (double)mant * k_pow10[exp10] : (double)mant / k_pow10[-exp10];
  } else if (exp10 < -300) {
    v = (double)mant * pow(10.0, exp10 + 300) * 1e-300;
  } else {
    v = (double)mant * pow(10.0, exp10);
  }
  if (!isfinite(v)) return -1;
  *out = neg ? -v : v;
  *next = p;
  return 0;
}

/* ---- tokenizer ---------------------------------------------------------------------------- */

static const char *parse_name(const char *p) {
  if (!is_name_start(*p)) return p;
  while (is_name_char(*p)) ++p;
  return p;
}

static int starts_with(const char *p, const char *pre) { return strncmp(p, pre, strlen(pre)) == 0; }

/* Reads the next element event into t. Comments, processing instructions, CDATA, DOCTYPE and text
 * are consumed here. Returns 0 or an error code. */
static int next_token(parser *P, token *t) {
  for (;;) {
    const char *s = P->cur;
    const char *lt = strchr(s, '<');
    const char *text_end = lt ? lt : s + strlen(s);
    const char *q;
    if (P->depth == 0) {
      for (q = s; q < text_end; ++q)
        if (!is_ws(*q)) return fail(P, RBD_ERR_XML, q, "malformed XML: text outside the root element");
    }
    if (!lt) {
      P->cur = text_end;
      t->type = TK_EOF;
      t->at = text_end;
      return 0;
    }
    if (starts_with(lt, "<!--")) {
      const char *e = strstr(lt + 4, "-->");
      if (!e) return fail(P, RBD_ERR_XML, lt, "malformed XML: unterminated comment '<!--'");
      P->cur = e + 3;
      continue;
    }
    if (starts_with(lt, "<![CDATA[")) {
      const char *e = strstr(lt + 9, "]]>");
      if (P->depth == 0) return fail(P, RBD_ERR_XML, lt, "malformed XML: CDATA outside the root element");
      if (!e) return fail(P, RBD_ERR_XML, lt, "malformed XML: unterminated '<![CDATA['");
      P->cur = e + 3;
      continue;
    }
    if (starts_with(lt, "<?")) {
      const char *e = strstr(lt + 2, "?>");
      if (!e) return fail(P, RBD_ERR_XML, lt, "malformed XML: unterminated processing instruction '<?'");
      P->cur = e + 2;
      continue;
    }
    if (starts_with(lt, "<!")) { /* <!DOCTYPE ...> possibly with an internal subset [...] */
      const char *e = lt + 2;
      int bracket = 0;
      char quote = 0;
      if (P->depth != 0 || P->seen_root)
        return fail(P, RBD_ERR_XML, lt, "malformed XML: unexpected '<!' markup");
      for (; *e; ++e) {
        if (quote) {
          if (*e == quote) quote = 0;
        } else if (*e == '"' || *e == '\'') {
          quote = *e;
        } else if (*e == '[') {
          ++bracket;
        } else if (*e == ']') {
          --bracket;
        } else if (*e == '>' && bracket <= 0) {
          break;
        }
      }
      if (!*e) return fail(P, RBD_ERR_XML, lt, "malformed XML: unterminated '<!' declaration");
      P->cur = e + 1;
      continue;
    }
    t->at = lt;
    if (lt[1] == '/') {
      const char *ne = parse_name(lt + 2);
      const char *p;
      if (ne == lt + 2) return fail(P, RBD_ERR_XML, lt, "malformed XML: expected an element name after '</'");
      t->type = TK_END;
      t->name.s = lt + 2;
      t->name.n = (size_t)(ne - (lt + 2));
      t->attrs = t->attrs_end = ne;
      p = ne;
      while (is_ws(*p)) ++p;
      if (*p != '>') {
        char nm[48];
        span_print(t->name, nm, sizeof nm);
        return fail(P, RBD_ERR_XML, lt, "malformed XML: expected '>' to close the end tag </%s>", nm);
      }
      P->cur = p + 1;
      return 0;
    } else {
      const char *ne = parse_name(lt + 1);
      const char *p;
      char nm[48];
      int after_value = 0;
      if (ne == lt + 1) {
        if (lt[1] == '\0') return fail(P, RBD_ERR_XML, lt, "malformed XML: document ends after '<'");
        return fail(P, RBD_ERR_XML, lt, "malformed XML: invalid character '%c' after '<'", lt[1]);
      }
      t->name.s = lt + 1;
      t->name.n = (size_t)(ne - (lt + 1));
      span_print(t->name, nm, sizeof nm);
      t->attrs = ne;
      p = ne;
      for (;;) {
        const char *ws0 = p;
        span an;
        char quote;
        const char *v;
        while (is_ws(*p)) ++p;
        if (*p == '>') {
          t->type = TK_START;
          t->attrs_end = p;
          P->cur = p + 1;
          return 0;
        }
        if (*p == '/') {
          if (p[1] != '>') return fail(P, RBD_ERR_XML, p, "malformed XML: expected '/>' in tag <%s>", nm);
          t->type = TK_EMPTY;
          t->attrs_end = p;
          P->cur = p + 2;
          return 0;
        }
        if (*p == '\0') return fail(P, RBD_ERR_XML, lt, "malformed XML: unterminated tag <%s>", nm);
        if (p == ws0 && (after_value || p == ne))
          return fail(P, RBD_ERR_XML, p, "malformed XML: expected whitespace, '>' or '/>' in tag <%s>, found '%c'",
                      nm, *p);
        an.s = p;
        p = parse_name(p);
        an.n = (size_t)(p - an.s);
        if (an.n == 0) return fail(P, RBD_ERR_XML, p, "malformed XML: invalid character '%c' in tag <%s>", *p, nm);
        while (is_ws(*p)) ++p;
        {
          char anm[48];
          span_print(an, anm, sizeof anm);
          if (*p != '=')
            return fail(P, RBD_ERR_XML, p, "malformed XML: attribute '%s' of <%s> has no '=' and value", anm, nm);
          ++p;
          while (is_ws(*p)) ++p;
          if (*p != '"' && *p != '\'')
            return fail(P, RBD_ERR_XML, p, "malformed XML: value of attribute '%s' of <%s> must be quoted", anm, nm);
          quote = *p++;
          for (v = p; *v && *v != quote; ++v)
            if (*v == '<')
              return fail(P, RBD_ERR_XML, v, "malformed XML: '<' in the value of attribute '%s' of <%s>", anm, nm);
          if (!*v) return fail(P, RBD_ERR_XML, p - 1, "malformed XML: unterminated value of attribute '%s' of <%s>", anm, nm);
          /* duplicate attribute? */
          {
            const char *scan = ne;
            for (;;) {
              span bn;
              char bq;
              while (is_ws(*scan)) ++scan;
              if (scan >= an.s) break;
              bn.s = scan;
              scan = parse_name(scan);
              bn.n = (size_t)(scan - bn.s);
              if (bn.n == an.n && memcmp(bn.s, an.s, an.n) == 0)
                return fail(P, RBD_ERR_XML, an.s, "malformed XML: duplicate attribute '%s' in <%s>", anm, nm);
              while (*scan != '"' && *scan != '\'') ++scan;
              bq = *scan++;
              while (*scan != bq) ++scan;
              ++scan;
            }
          }
        }
        p = v + 1;
        after_value = 1;
      }
    }
  }
}

/* Finds attribute `name` in a (validated) start tag. Returns 1 and its raw value if present. */
static int find_attr(const token *t, const char *name, span *val) {
  const char *p = t->attrs;
  while (p < t->attrs_end) {
    span an;
    char q;
    const char *v;
    while (p < t->attrs_end && is_ws(*p)) ++p;
    if (p >= t->attrs_end) break;
    an.s = p;
    p = parse_name(p);
    an.n = (size_t)(p - an.s);
    while (*p != '"' && *p != '\'') ++p;
    q = *p++;
    v = p;
    while (*p != q) ++p;
    if (span_eq(an, name)) {
      val->s = v;
      val->n = (size_t)(p - v);
      return 1;
    }
    ++p;
  }
  return 0;
}

static int put_utf8(unsigned long cp, char *out, size_t *k, size_t cap) {
  char b[4];
  size_t n, i;
  if (cp < 0x80) {
    b[0] = (char)cp;
    n = 1;
  } else if (cp < 0x800) {
    b[0] = (char)(0xC0 | (cp >> 6));
    b[1] = (char)(0x80 | (cp & 0x3F));
    n = 2;
  } else if (cp < 0x10000) {
    b[0] = (char)(0xE0 | (cp >> 12));
    b[1] = (char)(0x80 | ((cp >> 6) & 0x3F));
    b[2] = (char)(0x80 | (cp & 0x3F));
    n = 3;
  } else {
    b[0] = (char)(0xF0 | (cp >> 18));
    b[1] = (char)(0x80 | ((cp >> 12) & 0x3F));
    b[2] = (char)(0x80 | ((cp >> 6) & 0x3F));
    b[3] = (char)(0x80 | (cp & 0x3F));
    n = 4;
  }
  if (*k + n >= cap) return -1;
  for (i = 0; i < n; ++i) out[(*k)++] = b[i];
  return 0;
}

/* Decodes an attribute value (entity references) into out[cap]. Returns 0, or an error code with
 * a message naming the attribute `an` of element `what`. */
static int decode_value(parser *P, span v, const char *an, const char *what, char *out, size_t cap) {
  size_t k = 0, i = 0;
  while (i < v.n) {
    char c = v.s[i];
    if (c == '&') {
      const char *semi = memchr(v.s + i, ';', v.n - i);
      span ent;
      if (!semi)
        return fail(P, RBD_ERR_XML, v.s + i, "malformed XML: '&' without ';' in attribute '%s' of %s", an, what);
      ent.s = v.s + i + 1;
      ent.n = (size_t)(semi - ent.s);
      if (span_eq(ent, "lt")) c = '<';
      else if (span_eq(ent, "gt")) c = '>';
      else if (span_eq(ent, "amp")) c = '&';
      else if (span_eq(ent, "quot")) c = '"';
      else if (span_eq(ent, "apos")) c = '\'';
      else if (ent.n >= 2 && ent.s[0] == '#') {
        unsigned long cp = 0;
        size_t j = 1;
        int hex = ent.s[1] == 'x';
        if (hex) ++j;
        if (j >= ent.n) goto bad_entity;
        for (; j < ent.n; ++j) {
          const char d = ent.s[j];
          int dv;
          if (d >= '0' && d <= '9') dv = d - '0';
          else if (hex && d >= 'a' && d <= 'f') dv = d - 'a' + 10;
          else if (hex && d >= 'A' && d <= 'F') dv = d - 'A' + 10;
          else goto bad_entity;
          cp = cp * (hex ? 16u : 10u) + (unsigned long)dv;
          if (cp > 0x10FFFF) goto bad_entity;
        }
        if (cp == 0) goto bad_entity;
        if (put_utf8(cp, out, &k, cap) != 0) goto too_long;
        i = (size_t)(semi - v.s) + 1;
        continue;
      } else {
        goto bad_entity;
      }
      i = (size_t)(semi - v.s) + 1;
    } else {
      ++i;
    }
    if (k + 1 >= cap) goto too_long;
    out[k++] = c;
  }
  out[k] = '\0';
  return 0;
bad_entity:
  return fail(P, RBD_ERR_XML, v.s + i, "malformed XML: unknown entity reference in attribute '%s' of %s", an, what);
too_long:
  return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s is too long (at most %d characters)", an, what,
              (int)cap - 1);
}

/* Required string attribute (a name). */
static int get_name(parser *P, const token *t, const char *an, const char *what, char *out) {
  span v;
  int ret;
  if (!find_attr(t, an, &v)) return fail(P, RBD_ERR_URDF, t->at, "missing attribute '%s' of %s", an, what);
  ret = decode_value(P, v, an, what, out, RBD_NAME_LEN);
  if (ret) return ret;
  if (out[0] == '\0') return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s is empty", an, what);
  return 0;
}

/* n numbers separated by whitespace. Returns 0, an error code (> 0), or ABSENT if the attribute is
 * missing and not required (out is left alone: the caller's default stays). */
#define ABSENT (-1)
static int get_numbers(parser *P, const token *t, const char *an, const char *what, int n, double *out,
                       int required) {
  span v;
  const char *p, *end;
  int k;
  char shown[48];
  if (!find_attr(t, an, &v)) {
    if (required) return fail(P, RBD_ERR_URDF, t->at, "missing attribute '%s' of %s", an, what);
    return ABSENT;
  }
  span_print(v, shown, sizeof shown);
  p = v.s;
  end = v.s + v.n;
  for (k = 0; k < n; ++k) {
    const char *next;
    while (p < end && is_ws(*p)) ++p;
    if (p == end)
      return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s: expected %d number%s, got %d in '%s'", an, what, n,
                  n == 1 ? "" : "s", k, shown);
    if (parse_double(p, end, &next, &out[k]) != 0 || (next < end && !is_ws(*next)))
      return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s: '%s' is not a valid number%s", an, what, shown,
                  n == 1 ? "" : " list");
    p = next;
  }
  while (p < end && is_ws(*p)) ++p;
  if (p != end)
    return fail(P, RBD_ERR_URDF, v.s, "attribute '%s' of %s: expected %d number%s, got more in '%s'", an, what, n,
                n == 1 ? "" : "s", shown);
  return 0;
}

/* <origin xyz rpy> (both optional, default zero) */
static int read_origin(parser *P, const token *t, const char *what, double R[9], double p[3]) {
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

/* Handles a start tag given its parent context; sets *kind for the new element. */
static int on_start(parser *P, const token *t, ctx_kind parent, int top_level, ctx_kind *kind) {
  char what[RBD_NAME_LEN + 64];
  int ret;
  *kind = C_IGNORE;
  if (top_level) {
    if (P->seen_root) return fail(P, RBD_ERR_XML, t->at, "malformed XML: more than one root element");
    P->seen_root = 1;
    if (!span_eq(t->name, "robot")) {
      char nm[48];
      span_print(t->name, nm, sizeof nm);
      return fail(P, RBD_ERR_URDF, t->at, "root element is <%s>, expected <robot>", nm);
    }
    ret = get_name(P, t, "name", "<robot>", P->robot_name);
    if (ret) return ret;
    *kind = C_ROBOT;
    return 0;
  }
  switch (parent) {
    case C_ROBOT:
      if (span_eq(t->name, "link")) {
        ulink *L;
        if (P->nlinks >= MAX_LINKS)
          return fail(P, RBD_ERR_LIMIT, t->at, "too many links (at most %d)", MAX_LINKS);
        L = &P->links[P->nlinks];
        memset(L, 0, sizeof *L);
        L->at = t->at;
        L->parent_joint = -1;
        ret = get_name(P, t, "name", "<link>", L->name);
        if (ret) return ret;
        if (find_link(P, L->name) >= 0)
          return fail(P, RBD_ERR_URDF, t->at, "duplicate link name '%s'", L->name);
        ++P->nlinks;
        *kind = C_LINK;
      } else if (span_eq(t->name, "joint")) {
        ujoint *J;
        span ty;
        char type[32];
        if (P->njoints >= MAX_JOINTS)
          return fail(P, RBD_ERR_LIMIT, t->at, "too many joints (at most %d)", MAX_JOINTS);
        J = &P->joints[P->njoints];
        memset(J, 0, sizeof *J);
        J->at = t->at;
        m3_identity(J->R);
        J->axis[0] = 1.0;
        ret = get_name(P, t, "name", "<joint>", J->name);
        if (ret) return ret;
        if (find_joint_rec(P, J->name) >= 0)
          return fail(P, RBD_ERR_URDF, t->at, "duplicate joint name '%s'", J->name);
        snprintf(what, sizeof what, "<joint> '%s'", J->name);
        if (!find_attr(t, "type", &ty)) return fail(P, RBD_ERR_URDF, t->at, "missing attribute 'type' of %s", what);
        ret = decode_value(P, ty, "type", what, type, sizeof type);
        if (ret) return ret;
        if (strcmp(type, "revolute") == 0 || strcmp(type, "continuous") == 0) J->type = U_REVOLUTE;
        else if (strcmp(type, "prismatic") == 0) J->type = U_PRISMATIC;
        else if (strcmp(type, "fixed") == 0) J->type = U_FIXED;
        else if (strcmp(type, "floating") == 0 || strcmp(type, "planar") == 0)
          return fail(P, RBD_ERR_URDF, t->at,
                      "joint '%s': type '%s' is not supported (only revolute, continuous, prismatic and fixed "
                      "joints; the root link is the free-floating base)",
                      J->name, type);
        else
          return fail(P, RBD_ERR_URDF, t->at, "joint '%s': unknown joint type '%s'", J->name, type);
        ++P->njoints;
        *kind = C_JOINT;
      }
      return 0;
    case C_LINK: {
      ulink *L = &P->links[P->nlinks - 1];
      if (span_eq(t->name, "inertial")) {
        if (L->has_inertial) return fail(P, RBD_ERR_URDF, t->at, "link '%s': more than one <inertial>", L->name);
        L->has_inertial = 1;
        m3_identity(L->R_in);
        *kind = C_INERTIAL;
      }
      return 0;
    }
    case C_INERTIAL: {
      ulink *L = &P->links[P->nlinks - 1];
      *kind = C_LEAF;
      if (span_eq(t->name, "origin")) {
        snprintf(what, sizeof what, "<inertial><origin> of link '%s'", L->name);
        if (L->has_origin) return fail(P, RBD_ERR_URDF, t->at, "link '%s': more than one <origin> in <inertial>", L->name);
        L->has_origin = 1;
        return read_origin(P, t, what, L->R_in, L->p_in);
      }
      if (span_eq(t->name, "mass")) {
        snprintf(what, sizeof what, "<mass> of link '%s'", L->name);
        if (L->has_mass) return fail(P, RBD_ERR_URDF, t->at, "link '%s': more than one <mass>", L->name);
        L->has_mass = 1;
        ret = get_numbers(P, t, "value", what, 1, &L->mass, 1);
        if (ret) return ret;
        if (L->mass < 0.0)
          return fail(P, RBD_ERR_URDF, t->at, "link '%s': <mass> value %g is negative", L->name, L->mass);
        return 0;
      }
      if (span_eq(t->name, "inertia")) {
        static const char *const names[6] = {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"};
        double v[6];
        int k;
        snprintf(what, sizeof what, "<inertia> of link '%s'", L->name);
        if (L->has_inertia) return fail(P, RBD_ERR_URDF, t->at, "link '%s': more than one <inertia>", L->name);
        L->has_inertia = 1;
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
      *kind = C_IGNORE;
      return 0;
    }
    case C_JOINT: {
      ujoint *J = &P->joints[P->njoints - 1];
      *kind = C_LEAF;
      if (span_eq(t->name, "parent") || span_eq(t->name, "child")) {
        const int is_parent = t->name.n == 6;
        snprintf(what, sizeof what, "<%s> of joint '%s'", is_parent ? "parent" : "child", J->name);
        if (is_parent ? J->has_parent : J->has_child)
          return fail(P, RBD_ERR_URDF, t->at, "joint '%s': more than one <%s>", J->name, is_parent ? "parent" : "child");
        if (is_parent) J->has_parent = 1;
        else J->has_child = 1;
        return get_name(P, t, "link", what, is_parent ? J->parent : J->child);
      }
      if (span_eq(t->name, "origin")) {
        snprintf(what, sizeof what, "<origin> of joint '%s'", J->name);
        if (J->has_origin) return fail(P, RBD_ERR_URDF, t->at, "joint '%s': more than one <origin>", J->name);
        J->has_origin = 1;
        return read_origin(P, t, what, J->R, J->p);
      }
      if (span_eq(t->name, "axis")) {
        snprintf(what, sizeof what, "<axis> of joint '%s'", J->name);
        if (J->has_axis) return fail(P, RBD_ERR_URDF, t->at, "joint '%s': more than one <axis>", J->name);
        J->has_axis = 1;
        ret = get_numbers(P, t, "xyz", what, 3, J->axis, 0); /* absent: keep (1, 0, 0) */
        if (ret > 0) return ret;
        if (J->type != U_FIXED) {
          const double n = v3_norm(J->axis);
          if (!(n > 0.0))
            return fail(P, RBD_ERR_URDF, t->at, "joint '%s': <axis> attribute 'xyz' is the zero vector", J->name);
          v3_scale(1.0 / n, J->axis, J->axis);
        }
        return 0;
      }
      if (span_eq(t->name, "mimic"))
        return fail(P, RBD_ERR_URDF, t->at, "joint '%s': <mimic> joints are not supported", J->name);
      *kind = C_IGNORE;
      return 0;
    }
    default:
      *kind = C_IGNORE;
      return 0;
  }
}

static int on_end(parser *P, const frame_entry *e) {
  if (e->kind == C_INERTIAL) {
    ulink *L = &P->links[P->nlinks - 1];
    if (!L->has_mass) return fail(P, RBD_ERR_URDF, e->at, "link '%s': <inertial> has no <mass>", L->name);
    if (!L->has_inertia) return fail(P, RBD_ERR_URDF, e->at, "link '%s': <inertial> has no <inertia>", L->name);
    L->inertia.mass = L->mass;
    v3_copy(L->p_in, L->inertia.com);
    m3_congruence_sym(L->R_in, L->Icom, L->inertia.I);
  } else if (e->kind == C_JOINT) {
    ujoint *J = &P->joints[P->njoints - 1];
    if (!J->has_parent) return fail(P, RBD_ERR_URDF, e->at, "joint '%s': missing <parent>", J->name);
    if (!J->has_child) return fail(P, RBD_ERR_URDF, e->at, "joint '%s': missing <child>", J->name);
  }
  return 0;
}

static int read_document(parser *P) {
  token t;
  int ret;
  for (;;) {
    ret = next_token(P, &t);
    if (ret) return ret;
    if (t.type == TK_EOF) break;
    if (t.type == TK_END) {
      frame_entry *e;
      if (P->depth == 0) {
        char nm[48];
        span_print(t.name, nm, sizeof nm);
        return fail(P, RBD_ERR_XML, t.at, "malformed XML: unexpected end tag </%s>", nm);
      }
      e = &P->stack[P->depth - 1];
      if (e->name.n != t.name.n || memcmp(e->name.s, t.name.s, t.name.n) != 0) {
        char a[48], b[48];
        span_print(t.name, a, sizeof a);
        span_print(e->name, b, sizeof b);
        return fail(P, RBD_ERR_XML, t.at, "malformed XML: end tag </%s> does not match <%s> (line %d)", a, b,
                    line_of(P, e->at));
      }
      ret = on_end(P, e);
      if (ret) return ret;
      --P->depth;
    } else {
      ctx_kind kind;
      const ctx_kind parent = P->depth ? P->stack[P->depth - 1].kind : C_IGNORE;
      if (P->depth > 0 && (parent == C_IGNORE || parent == C_LEAF)) kind = C_IGNORE;
      else {
        ret = on_start(P, &t, parent, P->depth == 0, &kind);
        if (ret) return ret;
      }
      if (P->depth >= MAX_DEPTH) return fail(P, RBD_ERR_XML, t.at, "malformed XML: elements nested too deeply");
      P->stack[P->depth].name = t.name;
      P->stack[P->depth].kind = kind;
      P->stack[P->depth].at = t.at;
      ++P->depth;
      if (t.type == TK_EMPTY) {
        ret = on_end(P, &P->stack[P->depth - 1]);
        if (ret) return ret;
        --P->depth;
      }
    }
  }
  if (P->depth > 0) {
    char nm[48];
    span_print(P->stack[P->depth - 1].name, nm, sizeof nm);
    return fail(P, RBD_ERR_XML, P->cur, "malformed XML: document ends inside <%s> (opened at line %d)", nm,
                line_of(P, P->stack[P->depth - 1].at));
  }
  if (!P->seen_root) return fail(P, RBD_ERR_XML, NULL, "malformed XML: no root element (expected <robot>)");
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
        P->body_has_inertial[body] = 1;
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
      P->body_has_inertial[nb] = C->has_inertial;
      ret = visit(P, m, J->ichild, nb, I3, Z3);
    }
    if (ret) return ret;
  }
  return 0;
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
  P->body_has_inertial[0] = P->links[root].has_inertial;
  ret = visit(P, m, root, 0, I3, Z3);
  if (ret) return ret;
  for (i = 0; i < P->nlinks; ++i)
    if (!P->links[i].visited)
      return fail(P, RBD_ERR_URDF, P->links[i].at,
                  "cycle in the kinematic tree: link '%s' is not reachable from the root link '%s'",
                  P->links[i].name, P->links[root].name);
  for (i = 0; i < m->nbodies; ++i) {
    const double mass = m->bodies[i].inertia.mass;
    if (P->body_has_inertial[i] && !(mass > 0.0)) {
      if (i == 0)
        return fail(P, RBD_ERR_URDF, P->links[root].at, "link '%s' (the free-floating base): non-positive mass %g",
                    m->bodies[0].link_name, mass);
      return fail(P, RBD_ERR_URDF, P->joints[P->links[find_link(P, m->bodies[i].link_name)].parent_joint].at,
                  "link '%s' (moving body of joint '%s'): non-positive mass %g", m->bodies[i].link_name,
                  m->bodies[i].joint_name, mass);
    }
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
  P.err = err;
  P.errlen = errlen;
  if (!xml) return fail(&P, RBD_ERR_XML, NULL, "no URDF document (NULL)");
  P.doc = P.cur = xml;
  /* skip a UTF-8 byte order mark */
  if ((unsigned char)xml[0] == 0xEF && (unsigned char)xml[1] == 0xBB && (unsigned char)xml[2] == 0xBF)
    P.cur = xml + 3;
  ret = read_document(&P);
  if (!ret) ret = build_model(&P, model);
  if (ret) memset(model, 0, sizeof *model);
  return ret;
}

int rbd_model_load_urdf(rbd_model *model, const char *path, char *err, size_t errlen) {
  /* The document goes to the heap: this is load time (instantiation), never the hot path, and
   * importers may call fmi2Instantiate on threads with small stacks. */
  char *doc = NULL;
  char msg[512];
  FILE *f;
  long size;
  size_t n;
  int ret;
  if (err && errlen) err[0] = '\0';
  if (model) memset(model, 0, sizeof *model);
  if (!path) {
    if (err && errlen) snprintf(err, errlen, "no URDF path (NULL)");
    return RBD_ERR_IO;
  }
  f = fopen(path, "rb");
  if (!f) {
    if (err && errlen) snprintf(err, errlen, "cannot open URDF file '%s': %s", path, strerror(errno));
    return RBD_ERR_IO;
  }
  if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0 ||
      !(doc = (char *)malloc((size_t)size + 1))) {
    fclose(f);
    if (err && errlen) snprintf(err, errlen, "cannot read URDF file '%s': too large or not seekable", path);
    return RBD_ERR_IO;
  }
  n = fread(doc, 1, (size_t)size, f);
  if (ferror(f) || n != (size_t)size) {
    fclose(f);
    free(doc);
    if (err && errlen) snprintf(err, errlen, "cannot read URDF file '%s'", path);
    return RBD_ERR_IO;
  }
  fclose(f);
  doc[n] = '\0';
  if (strlen(doc) != n) {
    free(doc);
    if (err && errlen) snprintf(err, errlen, "%s: not a text file (contains a NUL byte)", path);
    return RBD_ERR_XML;
  }
  ret = rbd_model_parse_urdf(model, doc, msg, sizeof msg);
  free(doc);
  if (ret && err && errlen) snprintf(err, errlen, "%s: %s", path, msg);
  return ret;
}
