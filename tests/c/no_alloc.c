/* Links libctl.a with malloc, calloc, realloc and free wrapped (-Wl,--wrap=...): counts every
   call made from the controller's objects during ctl_init and N ticks of ctl_step. Prints
   "allocations: <count>" and exits 0 when the count is 0. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl.h"

static long calls = 0;
void* __real_malloc(size_t n);
void* __real_calloc(size_t a, size_t b);
void* __real_realloc(void* p, size_t n);
void __real_free(void* p);
void* __wrap_malloc(size_t n) { ++calls; return __real_malloc(n); }
void* __wrap_calloc(size_t a, size_t b) { ++calls; return __real_calloc(a, b); }
void* __wrap_realloc(void* p, size_t n) { ++calls; return __real_realloc(p, n); }
void __wrap_free(void* p) { ++calls; __real_free(p); }

static CtlState state;

int main(int argc, char** argv) {
  CtlParams params;
  CtlInput in;
  CtlOutput out;
  int k, ticks = argc > 1 ? atoi(argv[1]) : 2000;
  FILE* f = argc > 2 ? fopen(argv[2], "rb") : 0;
  ctl_default_params(&params);
  if (ctl_init(&state, &params) != CTL_INIT_OK) return 2;
  memset(&in, 0, sizeof(in));
  for (k = 0; k < ticks; ++k) {
    /* inputs: rows of (q, dq, tau, wrench) doubles from a file, or a fixed posture */
    if (f && fread(in.q, sizeof(double), 3 * CTL_N + 12, f) != (size_t)(3 * CTL_N + 12)) rewind(f);
    ctl_step(&state, &params, &in, &out);
  }
  printf("allocations: %ld over %d ticks (last status %d)\n", calls, ticks, out.status);
  return calls == 0 ? 0 : 1;
}
