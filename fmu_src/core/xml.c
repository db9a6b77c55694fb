/*
 * xml.c -- the strict XML tokenizer of xml.h: one function per lexical construct, the open
 * elements on a fixed stack in the caller's xml_reader.
 */
#include "xml.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define NAME_SHOWN 48 /* buffer for a name in a message (xml_span_print cuts at 40) */

/* ---- messages ------------------------------------------------------------------------------ */

int xml_line(const xml_reader *r, const char *at) {
  int line = 1;
  const char *s;
  if (!at) return 0;
  for (s = r->doc; s < at && *s; ++s)
    if (*s == '\n') ++line;
  return line;
}

void xml_vmessage(xml_reader *r, const char *at, const char *fmt, va_list ap) {
  size_t used = 0;
  if (!r->err || r->errlen == 0) return;
  r->err[0] = '\0';
  if (at) {
    int n = snprintf(r->err, r->errlen, "line %d: ", xml_line(r, at));
    if (n > 0) used = (size_t)n < r->errlen ? (size_t)n : r->errlen - 1;
  }
  vsnprintf(r->err + used, r->errlen - used, fmt, ap);
}

static int fail(xml_reader *r, const char *at, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  xml_vmessage(r, at, fmt, ap);
  va_end(ap);
  return XML_ERROR;
}

/* ---- characters, names, spans -------------------------------------------------------------- */

int xml_is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

static int is_name_start(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':' ||
         (unsigned char)c >= 0x80;
}

static int is_name_char(char c) {
  return is_name_start(c) || (c >= '0' && c <= '9') || c == '-' || c == '.';
}

static const char *skip_space(const char *p) {
  while (xml_is_space(*p)) ++p;
  return p;
}

/* End of the name starting at p (p itself if no name starts there). */
static const char *parse_name(const char *p) {
  if (!is_name_start(*p)) return p;
  while (is_name_char(*p)) ++p;
  return p;
}

static int starts_with(const char *p, const char *pre) { return strncmp(p, pre, strlen(pre)) == 0; }

static int same_span(xml_span a, xml_span b) { return a.n == b.n && memcmp(a.s, b.s, a.n) == 0; }

int xml_span_eq(xml_span a, const char *s) {
  const size_t n = strlen(s);
  return a.n == n && memcmp(a.s, s, n) == 0;
}

void xml_span_print(xml_span a, char *out, size_t outlen) {
  size_t n = a.n < 40 ? a.n : 40;
  if (n >= outlen) n = outlen - 1;
  memcpy(out, a.s, n);
  out[n] = '\0';
  if (a.n > n && n >= 3) memcpy(out + n - 3, "...", 3);
}

/* ---- markup that is not an element: comments, CDATA, processing instructions, DOCTYPE ------- */

static int skip_comment(xml_reader *r, const char *lt) {
  const char *e = strstr(lt + 4, "-->");
  if (!e) return fail(r, lt, "malformed XML: unterminated comment '<!--'");
  r->cur = e + 3;
  return 0;
}

static int skip_cdata(xml_reader *r, const char *lt) {
  const char *e = strstr(lt + 9, "]]>");
  if (r->depth == 0) return fail(r, lt, "malformed XML: CDATA outside the root element");
  if (!e) return fail(r, lt, "malformed XML: unterminated '<![CDATA['");
  r->cur = e + 3;
  return 0;
}

static int skip_processing_instruction(xml_reader *r, const char *lt) {
  const char *e = strstr(lt + 2, "?>");
  if (!e) return fail(r, lt, "malformed XML: unterminated processing instruction '<?'");
  r->cur = e + 2;
  return 0;
}

/* The '>' that ends a declaration whose body starts at p, outside quotes and an internal subset
 * [...]; the terminating NUL if there is none. */
static const char *declaration_end(const char *p) {
  int bracket = 0;
  char quote = 0;
  for (; *p; ++p) {
    if (quote) {
      if (*p == quote) quote = 0;
    } else if (*p == '"' || *p == '\'') {
      quote = *p;
    } else if (*p == '[') {
      ++bracket;
    } else if (*p == ']') {
      --bracket;
    } else if (*p == '>' && bracket <= 0) {
      break;
    }
  }
  return p;
}

/* <!DOCTYPE ...>, possibly with an internal subset: only before the root element. */
static int skip_declaration(xml_reader *r, const char *lt) {
  const char *e;
  if (r->depth != 0 || r->seen_root) return fail(r, lt, "malformed XML: unexpected '<!' markup");
  e = declaration_end(lt + 2);
  if (!*e) return fail(r, lt, "malformed XML: unterminated '<!' declaration");
  r->cur = e + 1;
  return 0;
}

typedef struct {
  const char *prefix;
  int (*skip)(xml_reader *r, const char *lt);
} markup;

/* Tried in this order ("<!" last: it is a prefix of the first two). */
static const markup k_markup[] = {{"<!--", skip_comment},
                                  {"<![CDATA[", skip_cdata},
                                  {"<?", skip_processing_instruction},
                                  {"<!", skip_declaration}};

static const markup *find_markup(const char *lt) {
  size_t k;
  for (k = 0; k < sizeof k_markup / sizeof k_markup[0]; ++k)
    if (starts_with(lt, k_markup[k].prefix)) return &k_markup[k];
  return NULL;
}

/* ---- attributes ---------------------------------------------------------------------------- */

/* Reads the attribute after *pp in already validated attribute text ending at end: 1 with its
 * name and raw value (and *pp moved past the closing quote), or 0 when there is none left. */
static int next_attr(const char **pp, const char *end, xml_span *name, xml_span *value) {
  const char *p = *pp;
  char quote;
  while (p < end && xml_is_space(*p)) ++p;
  if (p >= end) return 0;
  name->s = p;
  p = parse_name(p);
  name->n = (size_t)(p - name->s);
  while (*p != '"' && *p != '\'') ++p;
  quote = *p++;
  value->s = p;
  while (*p != quote) ++p;
  value->n = (size_t)(p - value->s);
  *pp = p + 1;
  return 1;
}

int xml_attr(const xml_token *t, const char *name, xml_span *value) {
  const char *p = t->attrs;
  xml_span an, v;
  while (next_attr(&p, t->attrs_end, &an, &v)) {
    if (xml_span_eq(an, name)) {
      *value = v;
      return 1;
    }
  }
  return 0;
}

/* Whether an attribute named like `an` comes before it in the tag (from `first`). */
static int attr_before(const char *first, xml_span an) {
  xml_span name, value;
  while (next_attr(&first, an.s, &name, &value))
    if (same_span(name, an)) return 1;
  return 0;
}

/* The closing quote of the value starting after the opening one at p (quote = *p), or NULL after
 * an error ('<' in the value, no closing quote). anm, tag: names for the message. */
static const char *value_end(xml_reader *r, const char *p, const char *anm, const char *tag) {
  const char quote = *p;
  const char *v;
  for (v = p + 1; *v && *v != quote; ++v) {
    if (*v == '<') {
      fail(r, v, "malformed XML: '<' in the value of attribute '%s' of <%s>", anm, tag);
      return NULL;
    }
  }
  if (!*v) {
    fail(r, p, "malformed XML: unterminated value of attribute '%s' of <%s>", anm, tag);
    return NULL;
  }
  return v;
}

/* Checks the attribute name="value" at p in the tag t (named tag): returns the character after
 * it, or NULL after an error. */
static const char *read_attr(xml_reader *r, const xml_token *t, const char *p, const char *tag) {
  xml_span an;
  char anm[NAME_SHOWN];
  const char *v;
  an.s = p;
  p = parse_name(p);
  an.n = (size_t)(p - an.s);
  if (an.n == 0) {
    fail(r, p, "malformed XML: invalid character '%c' in tag <%s>", *p, tag);
    return NULL;
  }
  xml_span_print(an, anm, sizeof anm);
  p = skip_space(p);
  if (*p != '=') {
    fail(r, p, "malformed XML: attribute '%s' of <%s> has no '=' and value", anm, tag);
    return NULL;
  }
  p = skip_space(p + 1);
  if (*p != '"' && *p != '\'') {
    fail(r, p, "malformed XML: value of attribute '%s' of <%s> must be quoted", anm, tag);
    return NULL;
  }
  v = value_end(r, p, anm, tag);
  if (!v) return NULL;
  if (attr_before(t->attrs, an)) {
    fail(r, an.s, "malformed XML: duplicate attribute '%s' in <%s>", anm, tag);
    return NULL;
  }
  return v + 1;
}

/* ---- tags ---------------------------------------------------------------------------------- */

/* The '>' or "/>" at p closes the start tag t (named tag). */
static int close_tag(xml_reader *r, xml_token *t, const char *p, const char *tag) {
  t->attrs_end = p;
  if (*p == '>') {
    t->type = XML_START;
    r->cur = p + 1;
    return 0;
  }
  if (p[1] != '>') return fail(r, p, "malformed XML: expected '/>' in tag <%s>", tag);
  t->type = XML_EMPTY;
  r->cur = p + 2;
  return 0;
}

/* <name attr="value" ...> or <name .../> at lt. */
static int read_start_tag(xml_reader *r, const char *lt, xml_token *t) {
  const char *ne = parse_name(lt + 1);
  const char *p;
  char tag[NAME_SHOWN];
  int nattrs;
  if (ne == lt + 1) {
    if (lt[1] == '\0') return fail(r, lt, "malformed XML: document ends after '<'");
    return fail(r, lt, "malformed XML: invalid character '%c' after '<'", lt[1]);
  }
  t->name.s = lt + 1;
  t->name.n = (size_t)(ne - (lt + 1));
  t->attrs = ne;
  xml_span_print(t->name, tag, sizeof tag);
  for (p = ne, nattrs = 0;; ++nattrs) {
    const char *before_space = p;
    p = skip_space(p);
    if (*p == '>' || *p == '/') return close_tag(r, t, p, tag);
    if (*p == '\0') return fail(r, lt, "malformed XML: unterminated tag <%s>", tag);
    if (p == before_space)
      return fail(r, p, "malformed XML: expected whitespace, '>' or '/>' in tag <%s>, found '%c'", tag, *p);
    if (nattrs == XML_MAX_ATTRS)
      return fail(r, p, "tag <%s> has more than %d attributes (the reader's limit)", tag, XML_MAX_ATTRS);
    p = read_attr(r, t, p, tag);
    if (!p) return XML_ERROR;
  }
}

/* </name> at lt. */
static int read_end_tag(xml_reader *r, const char *lt, xml_token *t) {
  const char *ne = parse_name(lt + 2);
  const char *p;
  if (ne == lt + 2) return fail(r, lt, "malformed XML: expected an element name after '</'");
  t->type = XML_END;
  t->name.s = lt + 2;
  t->name.n = (size_t)(ne - (lt + 2));
  t->attrs = t->attrs_end = ne;
  p = skip_space(ne);
  if (*p != '>') {
    char tag[NAME_SHOWN];
    xml_span_print(t->name, tag, sizeof tag);
    return fail(r, lt, "malformed XML: expected '>' to close the end tag </%s>", tag);
  }
  r->cur = p + 1;
  return 0;
}

/* ---- the element stack --------------------------------------------------------------------- */

static int open_element(xml_reader *r, xml_token *t) {
  if (r->depth == 0) {
    if (r->seen_root) return fail(r, t->at, "malformed XML: more than one root element");
    r->seen_root = 1;
  }
  if (r->depth >= XML_MAX_DEPTH) return fail(r, t->at, "malformed XML: elements nested too deeply");
  t->depth = r->depth;
  if (t->type == XML_START) {
    r->open[r->depth].name = t->name;
    r->open[r->depth].at = t->at;
    ++r->depth;
  }
  return 0;
}

static int close_element(xml_reader *r, xml_token *t) {
  const xml_open_element *e;
  char a[NAME_SHOWN], b[NAME_SHOWN];
  xml_span_print(t->name, a, sizeof a);
  if (r->depth == 0) return fail(r, t->at, "malformed XML: unexpected end tag </%s>", a);
  e = &r->open[r->depth - 1];
  if (!same_span(e->name, t->name)) {
    xml_span_print(e->name, b, sizeof b);
    return fail(r, t->at, "malformed XML: end tag </%s> does not match <%s> (line %d)", a, b, xml_line(r, e->at));
  }
  --r->depth;
  t->depth = r->depth;
  t->elem_at = e->at;
  return 0;
}

/* ---- the reader ---------------------------------------------------------------------------- */

void xml_init(xml_reader *r, const char *doc, char *err, size_t errlen) {
  memset(r, 0, sizeof *r);
  r->doc = r->cur = doc;
  r->err = err;
  r->errlen = errlen;
  if (doc && (unsigned char)doc[0] == 0xEF && (unsigned char)doc[1] == 0xBB && (unsigned char)doc[2] == 0xBF)
    r->cur = doc + 3;
}

/* Only whitespace may stand outside the root element. */
static int check_text_outside(xml_reader *r, const char *end) {
  const char *q;
  for (q = r->cur; q < end; ++q)
    if (!xml_is_space(*q)) return fail(r, q, "malformed XML: text outside the root element");
  return 0;
}

static int end_of_document(xml_reader *r, xml_token *t, const char *end) {
  r->cur = end;
  t->type = XML_EOF;
  t->name.s = t->attrs = t->attrs_end = t->at = t->elem_at = end;
  t->name.n = 0;
  t->depth = 0;
  if (r->depth > 0) {
    const xml_open_element *e = &r->open[r->depth - 1];
    char tag[NAME_SHOWN];
    xml_span_print(e->name, tag, sizeof tag);
    return fail(r, end, "malformed XML: document ends inside <%s> (opened at line %d)", tag, xml_line(r, e->at));
  }
  return 0;
}

static int read_tag(xml_reader *r, const char *lt, xml_token *t) {
  t->at = t->elem_at = lt;
  if (lt[1] == '/') return read_end_tag(r, lt, t) || close_element(r, t) ? XML_ERROR : 0;
  return read_start_tag(r, lt, t) || open_element(r, t) ? XML_ERROR : 0;
}

int xml_next(xml_reader *r, xml_token *t) {
  for (;;) {
    const char *lt = strchr(r->cur, '<');
    const char *text_end = lt ? lt : r->cur + strlen(r->cur);
    const markup *m;
    if (r->depth == 0 && check_text_outside(r, text_end)) return XML_ERROR;
    if (!lt) return end_of_document(r, t, text_end);
    m = find_markup(lt);
    if (!m) return read_tag(r, lt, t);
    if (m->skip(r, lt)) return XML_ERROR;
  }
}

/* ---- attribute values ---------------------------------------------------------------------- */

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
  if (*k + n >= cap) return XML_DECODE_TOO_LONG;
  for (i = 0; i < n; ++i) out[(*k)++] = b[i];
  return XML_DECODE_OK;
}

static int digit_value(char d, int hex) {
  if (d >= '0' && d <= '9') return d - '0';
  if (hex && d >= 'a' && d <= 'f') return d - 'a' + 10;
  if (hex && d >= 'A' && d <= 'F') return d - 'A' + 10;
  return -1;
}

/* #N or #xH (the text between '&' and ';'): a code point from 1 to 0x10FFFF. */
static int char_reference(xml_span ref, unsigned long *cp) {
  const int hex = ref.s[1] == 'x';
  size_t j = hex ? 2 : 1;
  unsigned long v = 0;
  if (j >= ref.n) return XML_DECODE_BAD_REFERENCE;
  for (; j < ref.n; ++j) {
    const int d = digit_value(ref.s[j], hex);
    if (d < 0) return XML_DECODE_BAD_REFERENCE;
    v = v * (hex ? 16u : 10u) + (unsigned long)d;
    if (v > 0x10FFFF) return XML_DECODE_BAD_REFERENCE;
  }
  if (v == 0) return XML_DECODE_BAD_REFERENCE;
  *cp = v;
  return XML_DECODE_OK;
}

/* The code point of the reference ref (the text between '&' and ';'). */
static int reference_value(xml_span ref, unsigned long *cp) {
  static const struct {
    const char *name;
    char c;
  } k_entities[] = {{"lt", '<'}, {"gt", '>'}, {"amp", '&'}, {"quot", '"'}, {"apos", '\''}};
  size_t e;
  for (e = 0; e < sizeof k_entities / sizeof k_entities[0]; ++e) {
    if (xml_span_eq(ref, k_entities[e].name)) {
      *cp = (unsigned long)k_entities[e].c;
      return XML_DECODE_OK;
    }
  }
  if (ref.n >= 2 && ref.s[0] == '#') return char_reference(ref, cp);
  return XML_DECODE_BAD_REFERENCE;
}

/* Decodes the reference whose '&' is value.s[*i] and moves *i past its ';'. */
static int decode_reference(xml_span value, size_t *i, char *out, size_t *k, size_t cap) {
  const char *amp = value.s + *i;
  const char *semi = memchr(amp, ';', value.n - *i);
  xml_span ref;
  unsigned long cp = 0;
  int ret;
  if (!semi) return XML_DECODE_NO_SEMICOLON;
  ref.s = amp + 1;
  ref.n = (size_t)(semi - ref.s);
  ret = reference_value(ref, &cp);
  if (!ret) ret = put_utf8(cp, out, k, cap);
  if (!ret) *i = (size_t)(semi - value.s) + 1;
  return ret;
}

int xml_decode(xml_span value, char *out, size_t cap, const char **at) {
  size_t k = 0, i = 0;
  while (i < value.n) {
    int ret;
    if (value.s[i] == '&') {
      ret = decode_reference(value, &i, out, &k, cap);
    } else if (k + 1 >= cap) {
      ret = XML_DECODE_TOO_LONG;
    } else {
      out[k++] = value.s[i++];
      ret = XML_DECODE_OK;
    }
    if (ret) {
      *at = value.s + i;
      return ret;
    }
  }
  out[k] = '\0';
  return XML_DECODE_OK;
}

/* ---- numbers ------------------------------------------------------------------------------- */

typedef struct {
  uint64_t mant; /* the first 19 significant digits */
  int ndig;      /* significant digits in mant */
  int exp10;     /* value = mant * 10^exp10 */
  int any;       /* a digit was read */
} decimal;

static int is_digit(char c) { return c >= '0' && c <= '9'; }

static const char *read_sign(const char *p, const char *end, int *neg) {
  *neg = 0;
  if (p < end && (*p == '+' || *p == '-')) {
    *neg = *p == '-';
    ++p;
  }
  return p;
}

/* Digits of the integer part (fraction = 0) or of the fraction (fraction = 1). */
static const char *read_digits(const char *p, const char *end, int fraction, decimal *d) {
  for (; p < end && is_digit(*p); ++p) {
    d->any = 1;
    if (d->ndig < 19) {
      d->mant = d->mant * 10u + (uint64_t)(*p - '0');
      if (d->mant != 0) ++d->ndig;
      if (fraction) --d->exp10;
    } else if (!fraction) {
      ++d->exp10;
    }
  }
  return p;
}

/* [+-] digits after the 'e' or 'E'; NULL if there is no digit. */
static const char *read_exponent(const char *p, const char *end, int *exp10) {
  int neg, e = 0, edig = 0;
  p = read_sign(p, end, &neg);
  for (; p < end && is_digit(*p); ++p) {
    if (e < 100000) e = e * 10 + (*p - '0');
    ++edig;
  }
  if (!edig) return NULL;
  *exp10 += neg ? -e : e;
  return p;
}

static const double k_pow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                 1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* mant * 10^exp10: exact operands and one rounding on the fast path (mant <= 2^53, |exp10| <= 22). */
static double scale(uint64_t mant, int exp10) {
  if (mant == 0) return 0.0;
  if (mant <= ((uint64_t)1 << 53) && exp10 >= -22 && exp10 <= 22)
    return exp10 >= 0 ? (double)mant * k_pow10[exp10] : (double)mant / k_pow10[-exp10];
  if (exp10 < -300) return (double)mant * pow(10.0, exp10 + 300) * 1e-300;
  return (double)mant * pow(10.0, exp10);
}

int xml_number(const char *s, const char *end, const char **next, double *out) {
  decimal d = {0, 0, 0, 0};
  int neg;
  double v;
  const char *p = read_sign(s, end, &neg);
  p = read_digits(p, end, 0, &d);
  if (p < end && *p == '.') p = read_digits(p + 1, end, 1, &d);
  if (!d.any) return -1;
  if (p < end && (*p == 'e' || *p == 'E')) {
    p = read_exponent(p + 1, end, &d.exp10);
    if (!p) return -1;
  }
  v = scale(d.mant, d.exp10);
  if (!isfinite(v)) return -1;
  *out = neg ? -v : v;
  *next = p;
  return 0;
}
