/* test_util.h -- minimal assertion helpers and a deterministic RNG for the core's C unit tests. */
#ifndef RBD_TEST_UTIL_H
#define RBD_TEST_UTIL_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

static int g_checks = 0;
static int g_failures = 0;

#define CHECK(cond, ...)                                                   \
  do {                                                                     \
    ++g_checks;                                                            \
    if (!(cond)) {                                                         \
      ++g_failures;                                                        \
      fprintf(stderr, "%s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond); \
      fprintf(stderr, __VA_ARGS__);                                        \
      fputc('\n', stderr);                                                 \
    }                                                                      \
  } while (0)

#define CHECK_CLOSE(a, b, tol, what)                                                         \
  do {                                                                                       \
    const double a_ = (a), b_ = (b);                                                         \
    CHECK(fabs(a_ - b_) <= (tol), "%s: %.17g vs %.17g (diff %.3g, tol %.3g)", what, a_, b_, \
          fabs(a_ - b_), (double)(tol));                                                     \
  } while (0)

static inline int test_summary(const char *name) {
  printf("%s: %d checks, %d failed\n", name, g_checks, g_failures);
  return g_failures ? 1 : 0;
}

typedef struct {
  uint64_t s;
} test_rng;

static inline double rng_uniform(test_rng *r) { /* [0, 1) */
  r->s = r->s * 6364136223846793005ull + 1442695040888963407ull;
  return (double)(r->s >> 11) * (1.0 / 9007199254740992.0);
}

static inline double rng_range(test_rng *r, double lo, double hi) { return lo + (hi - lo) * rng_uniform(r); }

static inline double rng_normal(test_rng *r) {
  double u1 = rng_uniform(r), u2 = rng_uniform(r);
  if (u1 < 1e-300) u1 = 1e-300;
  return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

static inline void rng_unit_quat(test_rng *r, double q[4]) {
  double n = 0.0;
  int k;
  for (k = 0; k < 4; ++k) {
    q[k] = rng_normal(r);
    n += q[k] * q[k];
  }
  n = sqrt(n);
  for (k = 0; k < 4; ++k) q[k] /= n;
}

/* max |a - b| / max(1, max |b|) over n entries */
static inline double rel_err(const double *a, const double *b, int n) {
  double d = 0.0, s = 0.0;
  int i;
  for (i = 0; i < n; ++i) {
    if (fabs(a[i] - b[i]) > d) d = fabs(a[i] - b[i]);
    if (fabs(b[i]) > s) s = fabs(b[i]);
  }
  return d / (s > 1.0 ? s : 1.0);
}

#endif
