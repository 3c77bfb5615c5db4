/* Controllers of two different specs linked into one program (spec_runner.c compiled once per
   spec, both specs' libctl.a): steps spec A on input rows 0.. and spec B on rows OFFSET_B..,
   interleaved tick by tick ("both") or one of them alone ("a", "b"), and writes each step's
   outputs (y, status as doubles; A's then B's on a tick of both) to OUT.
     two_specs INPUTS N_ROWS TICKS OFFSET_B a|b|both OUT */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "spec_runner.h"

extern const SpecRunner runner_a, runner_b;

int main(int argc, char** argv) {
  const SpecRunner* runners[2] = {&runner_a, &runner_b};
  double *rows, result[4096];
  long n_rows, ticks, offset[2], k;
  int use[2], r, cols;
  FILE *in, *out;
  if (argc != 7) {
    fprintf(stderr, "usage: two_specs INPUTS N_ROWS TICKS OFFSET_B a|b|both OUT\n");
    return 2;
  }
  n_rows = atol(argv[2]);
  ticks = atol(argv[3]);
  offset[0] = 0;
  offset[1] = atol(argv[4]);
  use[0] = strcmp(argv[5], "b") != 0;
  use[1] = strcmp(argv[5], "a") != 0;
  cols = runner_a.n_inputs;
  if (runner_b.n_inputs != cols || offset[1] + ticks > n_rows || ticks > n_rows || runner_a.n_outputs > 4096 ||
      runner_b.n_outputs > 4096) {
    fprintf(stderr, "two_specs: the specs' inputs differ or the rows are too few\n");
    return 2;
  }
  rows = malloc(sizeof(double) * (size_t)(n_rows * cols));
  in = fopen(argv[1], "rb");
  if (!rows || !in || fread(rows, sizeof(double), (size_t)(n_rows * cols), in) != (size_t)(n_rows * cols)) return 3;
  fclose(in);
  for (r = 0; r < 2; ++r)
    if (use[r] && runners[r]->open() != 0) {
      fprintf(stderr, "two_specs: ctl_init of %s failed\n", runners[r]->spec_name);
      return 4;
    }
  out = fopen(argv[6], "wb");
  if (!out) return 3;
  for (k = 0; k < ticks; ++k)
    for (r = 0; r < 2; ++r) {
      if (!use[r]) continue;
      runners[r]->step(rows + (offset[r] + k) * cols, result);
      fwrite(result, sizeof(double), (size_t)runners[r]->n_outputs, out);
    }
  fclose(out);
  for (r = 0; r < 2; ++r)
    if (use[r]) runners[r]->close();
  printf("%s (%d outputs) and %s (%d outputs): %ld ticks\n", runner_a.spec_name, runner_a.n_outputs,
         runner_b.spec_name, runner_b.n_outputs, ticks);
  free(rows);
  return 0;
}
