/*
 * xml.h -- a small, strict XML tokenizer (the URDF reader's first stage, urdf.c).
 *
 * In the manner of jsmn: the caller owns a small reader struct and calls xml_next() for one
 * element event after another; nothing is allocated, nothing is global, the document is never
 * modified and every name and value is a span pointing into it.
 *
 * What it reads: elements with attributes (values in '...' or "..."), comments, processing
 * instructions, CDATA sections (inside the root element), one DOCTYPE declaration with an
 * internal subset before the root element, and a UTF-8 byte order mark. Comments, processing
 * instructions, CDATA, the DOCTYPE and the text between elements are skipped; text outside the
 * root element must be whitespace. It checks that the document is well-formed: names, quoting,
 * no duplicate attribute, no '<' in a value, end tags matching their start tags, exactly one root
 * element, at most XML_MAX_DEPTH elements open at once and XML_MAX_ATTRS attributes per element
 * (which keeps reading linear in the document's length). On the first error it writes
 * "line N: malformed XML: ..." into the caller's buffer and returns XML_ERROR.
 *
 * Attribute values stay raw (entity and character references undecoded) until xml_decode(); a
 * number in a value is read by xml_number() (independent of the C locale).
 */
#ifndef XML_H
#define XML_H

#include <stdarg.h>
#include <stddef.h>

#define XML_MAX_DEPTH 64 /* elements open at once (nesting depth) */
#define XML_MAX_ATTRS 64 /* attributes of one element: the duplicate check compares each with
                            those before it, so a tag costs at most 64 times its length */
#define XML_ERROR (-1)   /* return value of xml_next() on malformed XML */

typedef struct {
  const char *s;
  size_t n;
} xml_span;

typedef enum { XML_EOF = 0, XML_START, XML_EMPTY, XML_END } xml_type;

/* One element event: a start tag <a ...>, an empty-element tag <a .../>, an end tag </a>, or the
 * end of the document. */
typedef struct {
  xml_type type;
  xml_span name;
  int depth;             /* number of enclosing elements (0 for the root element) */
  const char *attrs;     /* first character after the element name */
  const char *attrs_end; /* the '/' of '/>' or the '>' (for XML_END: == attrs) */
  const char *at;        /* the '<' of this tag; for XML_EOF the end of the document */
  const char *elem_at;   /* the '<' of the element's start tag (for XML_END: of the tag it closes) */
} xml_token;

typedef struct {
  xml_span name;
  const char *at; /* the '<' of its start tag */
} xml_open_element;

typedef struct {
  const char *doc; /* the document (line numbers count from here) */
  const char *cur; /* next character to read */
  char *err;       /* the caller's message buffer (may be NULL) */
  size_t errlen;
  int depth;     /* elements open */
  int seen_root; /* the root element has started */
  xml_open_element open[XML_MAX_DEPTH];
} xml_reader;

/* Starts reading the NUL-terminated document doc (a UTF-8 byte order mark is skipped); messages
 * go to err[errlen], always NUL-terminated (err may be NULL). */
void xml_init(xml_reader *r, const char *doc, char *err, size_t errlen);

/* Reads the next element event into t. Returns 0 (t->type == XML_EOF at the end of a
 * well-formed document: the root element closed, nothing but whitespace, comments and
 * processing instructions after it) or XML_ERROR with a message. A document without any element
 * reaches XML_EOF with r->seen_root == 0: the caller decides what to say. */
int xml_next(xml_reader *r, xml_token *t);

/* Finds attribute `name` of a start or empty-element tag returned by xml_next. Returns 1 and its
 * raw value (between the quotes) in *value, or 0. */
int xml_attr(const xml_token *t, const char *name, xml_span *value);

/* Results of xml_decode. */
enum { XML_DECODE_OK = 0, XML_DECODE_NO_SEMICOLON, XML_DECODE_BAD_REFERENCE, XML_DECODE_TOO_LONG };

/* Decodes a raw attribute value into out[cap] (NUL-terminated): the entity references &lt; &gt;
 * &amp; &quot; &apos; and the character references &#N; &#xH; (1 to 0x10FFFF, written as UTF-8).
 * Returns XML_DECODE_OK or the first problem, with *at set to its '&' (for TOO_LONG: to the
 * character that does not fit, leaving room for the NUL). */
int xml_decode(xml_span value, char *out, size_t cap, const char **at);

/* Locale-independent decimal number in [s, end): [+-] digits [. digits] [(e|E) [+-] digits], at
 * least one digit before the exponent. Correctly rounded for up to 15 significant digits and
 * |exponent| <= 22 (Clinger's fast path), within an ulp or two otherwise. Returns 0 and sets *out
 * and *next (the first character not read), or -1 (no number there, or it overflows). */
int xml_number(const char *s, const char *end, const char **next, double *out);

/* Line (1-based) of position at in the document, 0 for NULL. */
int xml_line(const xml_reader *r, const char *at);

/* Writes "line N: <message>" (just the message when at is NULL) into the reader's buffer. */
void xml_vmessage(xml_reader *r, const char *at, const char *fmt, va_list ap);

int xml_is_space(char c);
int xml_span_eq(xml_span a, const char *s);
/* At most 40 characters of a span for messages ("..." marks a cut), NUL-terminated in out. */
void xml_span_print(xml_span a, char *out, size_t outlen);

#endif
