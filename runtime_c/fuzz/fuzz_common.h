/*
 * fuzz_common.h: what both harnesses share: a byte reader over the fuzzer's input (reads past
 * the end give zeros, so every input decodes to something) and the failure report.
 */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <float.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  const uint8_t* p;
  size_t n, pos;
} FuzzReader;

static inline void fr_init(FuzzReader* r, const uint8_t* p, size_t n) {
  r->p = p;
  r->n = n;
  r->pos = 0;
}
static inline int fr_left(const FuzzReader* r) { return r->pos < r->n; }
static inline uint8_t fr_u8(FuzzReader* r) { return r->pos < r->n ? r->p[r->pos++] : 0; }
static inline uint16_t fr_u16(FuzzReader* r) {
  uint16_t lo = fr_u8(r);
  return (uint16_t)(lo | ((uint16_t)fr_u8(r) << 8));
}
static inline uint32_t fr_u32(FuzzReader* r) {
  uint32_t lo = fr_u16(r);
  return lo | ((uint32_t)fr_u16(r) << 16);
}
static inline uint64_t fr_u64(FuzzReader* r) {
  uint64_t lo = fr_u32(r);
  return lo | ((uint64_t)fr_u32(r) << 32);
}
static inline double fr_f64(FuzzReader* r) {
  uint64_t u = fr_u64(r);
  double v;
  memcpy(&v, &u, sizeof(v));
  return v;
}
/* a signed byte as a value in [-1, 1] */
static inline double fr_unit(FuzzReader* r) { return (double)(int8_t)fr_u8(r) / 127.0; }

static inline int is_finite_double(double v) { return v == v && v <= DBL_MAX && v >= -DBL_MAX; }
static inline int same_bits(double a, double b) { return memcmp(&a, &b, sizeof(a)) == 0; }

/* An invariant broke: say which (and where) on stderr, then abort so libFuzzer saves the input. */
#define FUZZ_FAIL(...)                                                   \
  do {                                                                   \
    fprintf(stderr, "\nFUZZ INVARIANT VIOLATED (%s:%d): ", __FILE__, __LINE__); \
    fprintf(stderr, __VA_ARGS__);                                        \
    fprintf(stderr, "\n");                                               \
    abort();                                                             \
  } while (0)
#define FUZZ_CHECK(cond, ...)        \
  do {                               \
    if (!(cond)) FUZZ_FAIL(__VA_ARGS__); \
  } while (0)

#endif /* FUZZ_COMMON_H */
