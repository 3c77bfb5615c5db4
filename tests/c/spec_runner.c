/* A SpecRunner (spec_runner.h) over the spec whose generated folder is on the include path. */
#include <string.h>

#include "ctl.h"
#include "spec_runner.h"

static CtlState state; /* large: static */
static CtlParams params;

static int runner_open(void) {
  ctl_default_params(&params);
  return ctl_init(&state, &params);
}

static int runner_step(const double* row, double* result) {
  CtlInput in;
  CtlOutput out;
  int k;
  memset(&in, 0, sizeof(in)); /* inputs beyond the sensors' (if the spec has any) at zero */
  in.t = row[0];
  memcpy(in.q, row + 1, sizeof(in.q));
  memcpy(in.dq, row + 1 + CTL_N, sizeof(in.dq));
  memcpy(in.tau, row + 1 + 2 * CTL_N, sizeof(in.tau));
  for (k = 0; k < 12; ++k) in.wrench[k / 6][k % 6] = row[1 + 3 * CTL_N + k];
  ctl_step(&state, &params, &in, &out);
  memcpy(result, out.y, sizeof(out.y));
  result[CTL_NY] = out.status;
  return out.status;
}

static void runner_close(void) { ctl_release(&state); }

const SpecRunner SPEC_RUNNER = {CTL_ROBOT_NAME, 1 + 3 * CTL_N + 12, CTL_NY + 1, runner_open, runner_step, runner_close};
