/* count_ctl: one ctl_step per row of a recorded input sequence, from ctl_init, for counting its
   instructions under callgrind (bench/run.py: --toggle-collect and --dump-after of the spec's
   ctl_step symbol, walkerx_ctl_step, so each dump is one tick). Built against the plain library (no CTL_PROFILE timers).
   usage: count_ctl INPUTS.bin NTICKS PARAMS.bin
   INPUTS.bin: rows of q, dq, tau (CTL_N each), wrench (12) as little-endian doubles;
   PARAMS.bin: CTL_NP doubles (the parameters the sequence was recorded with). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl.h"

static CtlState state;

static int read_doubles(const char* path, double* v, size_t n) {
  FILE* f = fopen(path, "rb");
  const int ok = f && fread(v, sizeof(double), n, f) == n;
  if (f) fclose(f);
  return ok;
}

int main(int argc, char** argv) {
  CtlParams params;
  CtlInput in;
  CtlOutput out;
  const size_t row = 3 * CTL_N + 12;
  size_t n, k;
  double* inputs;
  if (argc != 4) {
    fprintf(stderr, "usage: count_ctl INPUTS.bin NTICKS PARAMS.bin\n");
    return 2;
  }
  n = (size_t)atol(argv[2]);
  inputs = malloc(sizeof(double) * row * n);
  if (!inputs || !read_doubles(argv[1], inputs, row * n) || !read_doubles(argv[3], params.values, CTL_NP)) return 3;
  if (ctl_init(&state, &params) != CTL_INIT_OK) return 4;
  memset(&in, 0, sizeof(in));
  for (k = 0; k < n; ++k) {
    memcpy(in.q, inputs + row * k, sizeof(double) * row);
    in.t = 0.001 * (double)k;
    ctl_step(&state, &params, &in, &out);
  }
  free(inputs);
  return 0;
}
