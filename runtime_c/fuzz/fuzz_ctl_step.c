/*
 * fuzz_ctl_step.c: libFuzzer harness of ctl_step (README.md has the input format in words).
 *
 * One input = a few ticks from a fresh controller (ctl_reset of the one static CtlState). Each
 * tick decodes a CtlInput and possibly changes the CtlParams, in one of several modes, so that
 * the fuzzer reaches both the input check (NaN, inf, huge, just outside a range) and the QPs
 * (inputs near plausible clamping postures recorded in tests/golden, small velocities,
 * wrenches of tens of N, parameters near the defaults). Every tick's output is checked:
 *   - the return value is out->status, in [0, CTL_STATUS_COUNT) (a value this harness does not
 *     name is tolerated: a status added after it was written); qp_status in range, qp_iter in
 *     [0, the QP's iteration limit];
 *   - every output is finite: q_cmd, dq_cmd, tau_l_hat, tau_ext_hat, internal_force*,
 *     priority_violation and all of y (and the named fields equal their slots of y);
 *   - q_cmd is within [ctl_q_min, ctl_q_max];
 *   - the input check: a sensor value failing |v| <= 1e300 (NaN, inf, huge: the generated
 *     check's threshold) gives CTL_INPUT_NOT_FINITE with bad_input_index at the first one; else
 *     one outside its plausible range (codegen/control/input_check.py) gives
 *     CTL_INPUT_OUT_OF_RANGE with the index of the first; a good input never gives either and
 *     has bad_input_index -1 (values within 1e-9 of a bound may go either way);
 *   - a holding tick (bad input, not initialised) commands zero velocity, at the position last
 *     commanded by a tick that ran (exactly), and two holding ticks in a row command the same.
 * Environment: FUZZ_PARAMS=spec keeps every parameter within the range ControllerSpec allows
 * (codegen/control/spec.py; to tell in-range findings from out-of-range ones); FUZZ_VERBOSE=1
 * prints every tick (to replay a finding); FUZZ_FAIL_STATUS=N makes status N a violation;
 * FUZZ_RECORD_DIR=dir keeps the first inputs of each status this harness does not name;
 * FUZZ_STATS=1 prints the ticks per status at exit.
 * -DFUZZ_SELFTEST plants a violation (a q_cmd above its limit on the first OK tick) to show the
 * checks fire.
 */
#include <math.h>

#include "ctl.h"
#include "fuzz_common.h"

int LLVMFuzzerInitialize(int* argc, char*** argv);
int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

#define MAX_TICKS 8
#define BORDER 1e-9

/* Plausible ticks of the closed loop (tests/golden/closed_loop_inputs.npz at t = 0, 1.5, 4.8 and
   6.6 s: the grasp, the squeeze, the 800 g load, the left arm pulled towards left_j6's limit). */
typedef struct {
  double q[CTL_N], dq[CTL_N], tau[CTL_N], wrench[12];
} Anchor;
static const Anchor anchors[4] = {
    {{-0.273873, 0.21444, -0.073166, -1.887125, 0.182677, 0.134485, 0.569986, -0.273873, -0.21444, 0.073166,
      -1.887125, -0.182677, -0.134485, 0.569986},
     {0},
     {-3.776315, 0.767991, 0.592789, -1.993847, 0.229004, 0.148594, -0.005494, -3.776315, -0.767991, -0.592789,
      -1.993847, -0.229004, -0.148594, -0.005494},
     {-0.612184, 2.137211, 0.227706, 0.010185, -0.00033, 0.07256, -0.612184, -2.137211, 0.227706, -0.010185,
      -0.00033, -0.07256}},
    {{-0.26538, 0.213403, -0.074139, -1.877946, 0.182475, 0.133459, 0.552719, -0.265384, -0.213403, 0.074144,
      -1.877932, -0.182493, -0.133459, 0.552708},
     {0.025499, -0.00128, -0.004048, 0.026335, 0.001111, -0.001269, -0.054795, 0.025062, 0.001022, 0.004284,
      0.026392, -0.001095, 0.001356, -0.054461},
     {-4.005657, -1.468789, -1.753789, -2.634006, 0.1442, 0.322423, -0.035658, -4.003298, 1.465549, 1.753848,
      -2.631199, -0.140704, -0.321022, -0.036017},
     {-2.003618, 13.36895, -0.008134, -0.214455, -0.000282, 0.048602, -1.989456, -13.368883, -0.002352, 0.215603,
      0.000098, -0.051243}},
    {{-0.253031, 0.212132, -0.076494, -1.862982, 0.182424, 0.132397, 0.530204, -0.248822, -0.209245, 0.073572,
      -1.860746, -0.180816, -0.129054, 0.516456},
     {0.056888, -0.01702, 0.000398, 0.073912, -0.004649, -0.018581, -0.129802, 0.056788, 0.01369, 0.001706,
      0.067916, 0.008435, 0.013432, -0.123836},
     {-4.726794, -5.401415, -5.459395, -4.047165, 0.171913, 0.68069, -0.059004, -4.694801, 5.380439, 5.601243,
      -4.009775, -0.140293, -0.653266, -0.023188},
     {-5.528176, 36.716532, -0.05291, -0.512055, 0.017407, -0.097018, -5.514681, -36.726973, 0.00733, 0.509975,
      -0.01784, 0.04546}},
    {{-0.505172, 0.764125, -0.744652, -1.848647, 0.783789, 0.721976, 0.164359, -0.233423, -0.206807, 0.076418,
      -1.842414, -0.181238, -0.127428, 0.48529},
     {-0.354594, 0.270761, -0.569598, 0.005294, 0.535357, 0.290848, -0.392958, -0.000698, -0.000448, -0.00614,
      -0.008322, 0.005469, 0.004086, 0.012381},
     {0.230951, -20.706771, -1.13757, -5.977333, 0.441301, 0.667984, 0.069428, -5.283223, 5.605509, 5.860511,
      -4.684953, -0.118, -0.67547, -0.090377},
     {-5.89369, 39.417549, -0.012046, -0.556159, -0.114513, -0.08238, -5.909583, -39.460725, -0.015638, 0.547165,
      0.115038, 0.021867}},
};

/* The input check's plausible ranges (codegen/control/input_check.py: q within the limits
   widened by 0.2 rad, |dq| <= 10 v_max, |tau| <= 5 effort (the URDF's efforts), |f| <= 1000 N,
   |m| <= 100 N m), filled in at start-up. */
static const double effort[CTL_N] = {30.0, 25.0, 15.0, 15.0, 2.5, 2.5, 2.5, 30.0, 25.0, 15.0, 15.0, 2.5, 2.5, 2.5};
static double u_lo[CTL_NU], u_hi[CTL_NU];

/* ControllerSpec's allowed range of each tunable parameter (codegen/control/spec.py), by name. */
static double p_lo[CTL_NP], p_hi[CTL_NP];

static CtlState state; /* large: static, and ctl_init takes the OSQP workspaces once */
static CtlParams defaults;
static int params_in_spec, verbose, fail_status = -1;
static const char* record_dir;
static unsigned long long status_ticks[CTL_STATUS_COUNT];
static const uint8_t* cur_data;
static size_t cur_size;

/* at exit: how many ticks ended in each status (FUZZ_STATS=1) */
static void print_stats(void) {
  int k;
  fprintf(stderr, "fuzz_ctl_step: ticks by status:");
  for (k = 0; k < CTL_STATUS_COUNT; ++k) fprintf(stderr, " %d:%llu", k, status_ticks[k]);
  fprintf(stderr, "\n");
}

/* A status this harness does not name (added to ctl.h after it): tolerated; with
   FUZZ_RECORD_DIR the first inputs giving each are written there (status<N>-<size>-<hash>). */
static void record_unknown(int st) {
  static int written[CTL_STATUS_COUNT];
  char path[512];
  uint32_t h = 2166136261u;
  size_t k;
  FILE* f;
  if (!record_dir || written[st] >= 20) return;
  for (k = 0; k < cur_size; ++k) h = (h ^ cur_data[k]) * 16777619u;
  snprintf(path, sizeof(path), "%s/status%d-%zu-%08x", record_dir, st, cur_size, h);
  f = fopen(path, "wb");
  if (!f) return;
  fwrite(cur_data, 1, cur_size, f);
  fclose(f);
  written[st]++;
}

static const CtlParamInfo* param_block(int k) {
  int b;
  for (b = 0; b < CTL_N_PARAM_BLOCKS; ++b)
    if (k >= ctl_param_info[b].offset && k < ctl_param_info[b].offset + ctl_param_info[b].size)
      return &ctl_param_info[b];
  return &ctl_param_info[0];
}

/* Extra coverage for libFuzzer (its extra-counters section, one feature per non-zero byte): the
   outcomes of a tick (statuses, iteration counts, output magnitudes, parameter classes), so the
   fuzzer keeps inputs that push the numbers somewhere new, not only the ones that take new
   branches (the generated code is straight-line). */
#define N_EXTRA 2048
__attribute__((section("__libfuzzer_extra_counters"))) static uint8_t extra[N_EXTRA];
static void feature(int group, int bucket, int n) {
  if (bucket < 0) bucket = 0;
  if (bucket >= n) bucket = n - 1;
  extra[(group * 131 + bucket) % N_EXTRA]++;
}
static int log2_bucket(double v) { /* 0 for 0, else the binary exponent of |v| shifted to [1, 130] */
  int e;
  if (!(v == v)) return 131;
  if (v == 0.0) return 0;
  if (!(fabs(v) <= DBL_MAX)) return 130;
  frexp(v, &e);
  e = e / 8 + 66;
  return e < 1 ? 1 : e > 129 ? 129 : e;
}
static int value_class(double v) {
  if (v != v) return 0;
  if (!(fabs(v) <= DBL_MAX)) return v > 0 ? 1 : 2;
  if (v == 0.0) return 3;
  if (v < 0) return 4;
  if (v < 1e-6) return 5;
  if (v > 1e6) return 6;
  return 7;
}

int LLVMFuzzerInitialize(int* argc, char*** argv) {
  int k;
  const char* e = getenv("FUZZ_PARAMS");
  (void)argc, (void)argv;
  params_in_spec = e && strcmp(e, "spec") == 0;
  verbose = getenv("FUZZ_VERBOSE") && atoi(getenv("FUZZ_VERBOSE")) > 0;
  if (getenv("FUZZ_FAIL_STATUS")) fail_status = atoi(getenv("FUZZ_FAIL_STATUS"));
  record_dir = getenv("FUZZ_RECORD_DIR");
  if (getenv("FUZZ_STATS")) atexit(print_stats);
  for (k = 0; k < CTL_N; ++k) {
    u_lo[CTL_U_Q + k] = ctl_q_min[k] - 0.2, u_hi[CTL_U_Q + k] = ctl_q_max[k] + 0.2;
    u_lo[CTL_U_DQ + k] = -10.0 * ctl_v_max[k], u_hi[CTL_U_DQ + k] = 10.0 * ctl_v_max[k];
    u_lo[CTL_U_TAU + k] = -5.0 * effort[k], u_hi[CTL_U_TAU + k] = 5.0 * effort[k];
  }
  for (k = 0; k < 12; ++k) {
    const double m = k % 6 < 3 ? 1000.0 : 100.0;
    u_lo[CTL_U_WRENCH + k] = -m, u_hi[CTL_U_WRENCH + k] = m;
  }
  /* the operator's inputs (codegen/control/input_check.py): a request code 0..5, pre-grasp
     positions within 5 m and rotation vectors within 2 pi per axis, offsets within 1 m */
  u_lo[CTL_U_MODE_REQUEST] = 0.0, u_hi[CTL_U_MODE_REQUEST] = 5.0;
  for (k = 0; k < 12; ++k) {
    const double m = k % 6 < 3 ? 5.0 : 6.283185307179586;
    u_lo[CTL_U_PREGRASP + k] = -m, u_hi[CTL_U_PREGRASP + k] = m;
  }
  for (k = 0; k < 3; ++k) u_lo[CTL_U_MOVE_OFFSET + k] = -1.0, u_hi[CTL_U_MOVE_OFFSET + k] = 1.0;
  /* the spec's ranges, as generated (ctl_param_lo/hi/lo_open): FUZZ_PARAMS=spec stays inside them */
  for (k = 0; k < CTL_NP; ++k) {
    p_lo[k] = ctl_param_lo_open[k] ? nextafter(ctl_param_lo[k], INFINITY) : ctl_param_lo[k];
    p_hi[k] = ctl_param_hi[k] < INFINITY ? ctl_param_hi[k] : DBL_MAX;
  }
  ctl_default_params(&defaults);
  /* the anchors are readings of a clamp: the controller starts in CLAMP on them (the spec's
     default, OPEN, would pose no friction QP); the requests the inputs carry reach the other modes */
  defaults.values[CTL_P_START_CLAMPED] = 1.0;
  if (ctl_init(&state, &defaults) != CTL_INIT_OK) FUZZ_FAIL("ctl_init with the default parameters failed");
  return 0;
}

/* ------------------------------------------------------------------ decoding */

static const double specials[] = {
    NAN, -NAN, INFINITY, -INFINITY, DBL_MAX, -DBL_MAX, 1e300, -1e300, 1.0000000000000002e300, 1e301,
    DBL_MIN, 4.9406564584124654e-324, -0.0, 0.0, 1.0, -1.0, 1e-12, 1e12, 1e100, -1e100,
};
#define N_SPECIALS ((int)(sizeof(specials) / sizeof(specials[0])))

/* a value at or just beside the bounds of input channel i, or a special value */
static double special_input(FuzzReader* r, int i) {
  const uint8_t s = fr_u8(r);
  const double lo = u_lo[i], hi = u_hi[i];
  switch (s % 12) {
    case 0: return lo;
    case 1: return hi;
    case 2: return nextafter(lo, -INFINITY);
    case 3: return nextafter(hi, INFINITY);
    case 4: return lo - 1e-6;
    case 5: return hi + 1e-6;
    case 6: return lo + 1e-6;
    case 7: return hi - 1e-6;
    default: return specials[(s / 12) % N_SPECIALS];
  }
}

static double amplitude(uint8_t s, double big) { return big * ldexp(1.0, -(int)(s & 15)); }

/* base: a perturbed anchor; each group (q, dq, tau, wrench) has its own amplitude */
static void decode_near(FuzzReader* r, const Anchor* a, double* u) {
  const double aq = amplitude(fr_u8(r), 0.5), adq = amplitude(fr_u8(r), 3.0), atau = amplitude(fr_u8(r), 20.0);
  const uint8_t sw = fr_u8(r);
  const double af = amplitude(sw, 80.0), am = amplitude(sw >> 4, 8.0);
  int k;
  for (k = 0; k < CTL_N; ++k) u[CTL_U_Q + k] = a->q[k] + aq * fr_unit(r);
  for (k = 0; k < CTL_N; ++k) u[CTL_U_DQ + k] = a->dq[k] + adq * fr_unit(r);
  for (k = 0; k < CTL_N; ++k) u[CTL_U_TAU + k] = a->tau[k] + atau * fr_unit(r);
  for (k = 0; k < 12; ++k) u[CTL_U_WRENCH + k] = a->wrench[k] + (k % 6 < 3 ? af : am) * fr_unit(r);
}

/* How far channel k drifts: the sensors by their scales; the operator's poses and offsets
   little (they are set, not measured); its request code is set, not drifted (decode_drift). */
static double drift_amplitude(int k, double aq, double adq, double atau, double aw) {
  if (k < CTL_U_DQ) return aq;
  if (k < CTL_U_TAU) return adq;
  if (k < CTL_U_WRENCH) return atau;
  if (k < CTL_U_MODE_REQUEST) return aw;
  return k == CTL_U_MODE_REQUEST ? 0.0 : 1e-3 * aw;
}

/* the previous tick's input, moved a little (the controller's state evolves over the ticks); a
   chosen request channel takes a code 0..6 (6: none such) */
static void decode_drift(FuzzReader* r, double* u) {
  const uint8_t s = fr_u8(r);
  const double aq = amplitude(s, 0.01), adq = amplitude(s, 0.2), atau = amplitude(s, 2.0), aw = amplitude(s, 10.0);
  int k, idx;
  const int n = fr_u8(r) % 8; /* how many channels move (0: all, a little) */
  if (n == 0) {
    for (k = 0; k < CTL_NU; ++k) {
      const double a = drift_amplitude(k, aq, adq, atau, aw);
      if (is_finite_double(u[k])) u[k] += a * fr_unit(r);
    }
    return;
  }
  for (k = 0; k < n; ++k) {
    idx = fr_u8(r) % CTL_NU;
    if (idx == CTL_U_MODE_REQUEST) {
      u[idx] = (double)(fr_u8(r) % 7);
      continue;
    }
    u[idx] += 16.0 * drift_amplitude(idx, aq, adq, atau, aw) * fr_unit(r);
  }
}

/* CtlInput.mode_request is an int: the code a value decodes to (-1, out of range, when it has
   none), written back into u so that the expectations below judge what the controller gets. */
static void request_as_int(double* u) {
  const double v = u[CTL_U_MODE_REQUEST];
  u[CTL_U_MODE_REQUEST] = v == v && fabs(v) < 1e6 ? (double)(int)v : -1.0;
}

static void to_input(const double* u, double t, CtlInput* in) {
  int k;
  in->t = t;
  memcpy(in->q, u + CTL_U_Q, sizeof(in->q));
  memcpy(in->dq, u + CTL_U_DQ, sizeof(in->dq));
  memcpy(in->tau, u + CTL_U_TAU, sizeof(in->tau));
  for (k = 0; k < 12; ++k) in->wrench[k / 6][k % 6] = u[CTL_U_WRENCH + k];
  in->mode_request = (int)u[CTL_U_MODE_REQUEST]; /* integral already (request_as_int) */
  for (k = 0; k < 12; ++k) in->pregrasp[k / 6][k % 6] = u[CTL_U_PREGRASP + k];
  memcpy(in->move_offset, u + CTL_U_MOVE_OFFSET, sizeof(in->move_offset));
}

static int pick_param(FuzzReader* r) {
  /* a block, then an element of it (the vector blocks have 6 or 14 entries) */
  const CtlParamInfo* b = &ctl_param_info[fr_u8(r) % CTL_N_PARAM_BLOCKS];
  return b->offset + fr_u8(r) % b->size;
}

static void change_params(FuzzReader* r, int op, CtlParams* p) {
  const int n = 1 + fr_u8(r) % 4;
  int k, i;
  for (k = 0; k < n; ++k) {
    i = pick_param(r);
    const uint8_t f = fr_u8(r);
    switch (op) {
      case 1: /* near the default: times 2^[-8, 8), or around 0 for a zero default */
        if (defaults.values[i] != 0.0) p->values[i] = defaults.values[i] * ldexp(1.0 + (f & 15) / 16.0, (f >> 4) - 8);
        else p->values[i] = (f & 1) ? (double)(f >> 1) / 16.0 : 0.0;
        break;
      case 2: /* special values, or small multiples of the default (0, negative) */
        p->values[i] = f < 128 ? specials[f % N_SPECIALS] : (f & 1 ? -1.0 : 1.0) * defaults.values[i] * ((f >> 1) & 63);
        break;
      default: /* any double */
        p->values[i] = fr_f64(r);
        break;
    }
  }
  if (op == 1 && (fr_u8(r) & 7) == 0) memcpy(p, &defaults, sizeof(*p)); /* sometimes back to the defaults */
}

static void clamp_params_to_spec(CtlParams* p) {
  int k;
  for (k = 0; k < CTL_NP; ++k) {
    double v = p->values[k];
    if (v != v) v = defaults.values[k];
    if (v < p_lo[k]) v = p_lo[k];
    if (v > p_hi[k]) v = p_hi[k];
    p->values[k] = v;
  }
  if (p->values[CTL_P_INTERNAL_FORCE_MIN] > p->values[CTL_P_NORMAL_FORCE_MAX])
    p->values[CTL_P_INTERNAL_FORCE_MIN] = p->values[CTL_P_NORMAL_FORCE_MAX];
}

/* ------------------------------------------------------------------ checks */

static int known_status(int st) {
  switch (st) {
    case CTL_OK: case CTL_FRICTION_QP_FAILED: case CTL_FRICTION_QP_INFEASIBLE: case CTL_LEVEL2_FAILED:
    case CTL_LEVEL1_FAILED: case CTL_INPUT_OUT_OF_RANGE: case CTL_INPUT_NOT_FINITE: case CTL_NOT_INITIALIZED:
    case CTL_OBJECT_LOST:
      return 1;
    default: return 0;
  }
}

static int input_status(int st) { return st == CTL_INPUT_NOT_FINITE || st == CTL_INPUT_OUT_OF_RANGE; }
static int holding_status(int st) { return input_status(st) || st == CTL_NOT_INITIALIZED; }

static int near_bound(double v, double b) { return fabs(v - b) <= BORDER * (fabs(b) > 1.0 ? fabs(b) : 1.0); }

/* 2: clearly outside its range, 1: within BORDER of a bound (either answer is right), 0: inside */
static int outside(const double* u, int i) {
  const double v = u[i];
  if (near_bound(v, u_lo[i]) || near_bound(v, u_hi[i])) return 1;
  return (v < u_lo[i] || v > u_hi[i]) ? 2 : 0;
}

static const int qp_iter_limit[CTL_NQP] = CTL_QP_ITER_LIMITS;

static void describe(const char* what, const double* u, const CtlParams* p, int tick, const CtlOutput* out) {
  int k;
  fprintf(stderr, "tick %d (%s): status %d (%s), bad_input_index %d, qp_status", tick, what, out->status,
          ctl_status_message(out->status), out->bad_input_index);
  for (k = 0; k < CTL_NQP; ++k) fprintf(stderr, " %d", out->qp_status[k]);
  fprintf(stderr, ", qp_iter");
  for (k = 0; k < CTL_NQP; ++k) fprintf(stderr, " %d", out->qp_iter[k]);
  fprintf(stderr, "\n");
  fprintf(stderr, "  u:");
  for (k = 0; k < CTL_NU; ++k) fprintf(stderr, " %.17g", u[k]);
  fprintf(stderr, "\n  params differing from the defaults:");
  for (k = 0; k < CTL_NP; ++k)
    if (!same_bits(p->values[k], defaults.values[k]))
      fprintf(stderr, " %s[%d]=%.17g (values[%d])", param_block(k)->name, k - param_block(k)->offset, p->values[k], k);
  fprintf(stderr, "\n");
}

/* prev: the last tick's output if prev_valid; good: the last output since the reset that ran the
   command stage (valid if good_valid) */
static void check_tick(const double* u, const CtlParams* p, int tick, int ret, const CtlOutput* out,
                       const CtlOutput* prev, int prev_valid, const CtlOutput* good, int good_valid) {
  int k;
  const int st = out->status;
#define FAIL_IF(cond, ...)                  \
  do {                                      \
    if (cond) {                             \
      describe("failed", u, p, tick, out);  \
      FUZZ_FAIL(__VA_ARGS__);               \
    }                                       \
  } while (0)
  FAIL_IF(ret != st, "ctl_step returned %d but out->status is %d", ret, st);
  FAIL_IF(st < 0 || st >= CTL_STATUS_COUNT, "status %d outside [0, %d)", st, CTL_STATUS_COUNT);
  FAIL_IF(st == fail_status, "status %d (%s): FUZZ_FAIL_STATUS", st, ctl_status_message(st));
  status_ticks[st]++;
  if (!known_status(st)) record_unknown(st);
  for (k = 0; k < CTL_NQP; ++k) {
    FAIL_IF(out->qp_status[k] < 0 || out->qp_status[k] >= CTL_QP_STATUS_COUNT, "qp_status[%d] = %d outside [0, %d)",
            k, out->qp_status[k], CTL_QP_STATUS_COUNT);
    FAIL_IF(out->qp_iter[k] < 0 || out->qp_iter[k] > qp_iter_limit[k], "qp_iter[%d] = %d outside [0, %d]", k,
            out->qp_iter[k], qp_iter_limit[k]);
  }
  for (k = 0; k < CTL_NY; ++k) FAIL_IF(!is_finite_double(out->y[k]), "y[%d] = %g is not finite", k, out->y[k]);
  for (k = 0; k < CTL_N; ++k) {
    FAIL_IF(!is_finite_double(out->q_cmd[k]), "q_cmd[%d] = %g is not finite", k, out->q_cmd[k]);
    FAIL_IF(!is_finite_double(out->dq_cmd[k]), "dq_cmd[%d] = %g is not finite", k, out->dq_cmd[k]);
    FAIL_IF(!is_finite_double(out->tau_l_hat[k]), "tau_l_hat[%d] = %g is not finite", k, out->tau_l_hat[k]);
    FAIL_IF(!is_finite_double(out->tau_ext_hat[k]), "tau_ext_hat[%d] = %g is not finite", k, out->tau_ext_hat[k]);
    FAIL_IF(!(out->q_cmd[k] >= ctl_q_min[k] && out->q_cmd[k] <= ctl_q_max[k]),
            "q_cmd[%d] = %.17g outside the joint limits [%.17g, %.17g]", k, out->q_cmd[k], ctl_q_min[k],
            ctl_q_max[k]);
    FAIL_IF(!same_bits(out->q_cmd[k], out->y[CTL_Y_Q_CMD + k]) ||
                !same_bits(out->dq_cmd[k], out->y[CTL_Y_DQ_CMD + k]) ||
                !same_bits(out->tau_l_hat[k], out->y[CTL_Y_TAU_L_HAT + k]) ||
                !same_bits(out->tau_ext_hat[k], out->y[CTL_Y_TAU_EXT_HAT + k]),
            "joint %d: the named outputs differ from their slots of y", k);
  }
  FAIL_IF(!is_finite_double(out->internal_force_target), "internal_force_target = %g is not finite",
          out->internal_force_target);
  FAIL_IF(!is_finite_double(out->internal_force), "internal_force = %g is not finite", out->internal_force);
  FAIL_IF(!is_finite_double(out->priority_violation), "priority_violation = %g is not finite",
          out->priority_violation);
  FAIL_IF(!same_bits(out->internal_force_target, out->y[CTL_Y_INTERNAL_FORCE_TARGET]) ||
              !same_bits(out->internal_force, out->y[CTL_Y_INTERNAL_FORCE]) ||
              !same_bits(out->priority_violation, out->y[CTL_Y_PRIORITY_VIOLATION]) ||
              !same_bits(out->mu_estimate, out->y[CTL_Y_MU_ESTIMATE]) ||
              !same_bits(out->mu_confidence, out->y[CTL_Y_MU_CONFIDENCE]),
          "the named scalar outputs differ from their slots of y");
  /* the friction estimate is a friction coefficient even on a held tick (the state's) */
  FAIL_IF(!(out->mu_estimate >= 0.0 && out->mu_estimate <= 1e300),
          "mu_estimate = %g is not a friction coefficient", out->mu_estimate);

  if (holding_status(st)) {
    for (k = 0; k < CTL_N; ++k)
      FAIL_IF(out->dq_cmd[k] != 0.0, "holding (status %d) but dq_cmd[%d] = %g", st, k, out->dq_cmd[k]);
    if (good_valid && prev_valid && holding_status(prev->status))
      for (k = 0; k < CTL_N; ++k)
        FAIL_IF(!same_bits(out->q_cmd[k], prev->q_cmd[k]), "two holding ticks, but q_cmd[%d] moved %.17g -> %.17g", k,
                prev->q_cmd[k], out->q_cmd[k]);
    if (good_valid && st != CTL_NOT_INITIALIZED)
      for (k = 0; k < CTL_N; ++k)
        FAIL_IF(!same_bits(out->q_cmd[k], good->q_cmd[k]), "holding, but q_cmd[%d] = %.17g is not the last command %.17g",
                k, out->q_cmd[k], good->q_cmd[k]);
  }

  if (st != CTL_NOT_INITIALIZED && known_status(st)) { /* the input check */
    int nf = -1, clear = -1, border = 0, i = out->bad_input_index;
    for (k = 0; k < CTL_NU; ++k)
      if (!(fabs(u[k]) <= 1e300)) {
        nf = k;
        break;
      }
    for (k = 0; k < CTL_NU && nf < 0; ++k) {
      const int o = outside(u, k);
      if (o == 2) {
        clear = k;
        break;
      }
      border |= o;
    }
    if (nf >= 0) {
      FAIL_IF(st != CTL_INPUT_NOT_FINITE, "u[%d] = %g is not finite, but status is %d (not CTL_INPUT_NOT_FINITE)", nf,
              u[nf], st);
      FAIL_IF(i != nf, "u[%d] = %g is the first non-finite value, but bad_input_index is %d", nf, u[nf], i);
    } else if (clear >= 0) {
      FAIL_IF(st != CTL_INPUT_OUT_OF_RANGE, "u[%d] = %.17g is outside [%.17g, %.17g], but status is %d", clear,
              u[clear], u_lo[clear], u_hi[clear], st);
      FAIL_IF(!(i == clear || (i >= 0 && i < clear && outside(u, i) == 1)),
              "u[%d] = %.17g is the first value out of range, but bad_input_index is %d", clear, u[clear], i);
    } else if (border && st == CTL_INPUT_OUT_OF_RANGE) {
      FAIL_IF(!(i >= 0 && i < CTL_NU && outside(u, i) == 1), "out of range at bad_input_index %d, not a bound", i);
    } else {
      FAIL_IF(input_status(st), "a good input, but status %d (bad_input_index %d)", st, i);
      FAIL_IF(i != -1, "a good input, but bad_input_index %d", i);
    }
  } else if (st == CTL_NOT_INITIALIZED) {
    FAIL_IF(out->bad_input_index != -1, "not initialised, but bad_input_index %d", out->bad_input_index);
  }
#undef FAIL_IF
}

static void feedback(int tick, const CtlOutput* out, const CtlParams* p) {
  enum { G = 2 + 2 * CTL_NQP }; /* the groups after the QPs' */
  int k;
  double m = 0.0;
  feature(0, out->status + 1, 16);
  feature(1, tick * 16 + out->status, 130);
  for (k = 0; k < CTL_NQP; ++k) {
    feature(2 + k, out->qp_status[k], 8);
    feature(2 + CTL_NQP + k, log2_bucket((double)out->qp_iter[k]) - 60, 40);
  }
  for (k = 0; k < CTL_NY; ++k) m = fabs(out->y[k]) > m ? fabs(out->y[k]) : m;
  feature(G + 0, log2_bucket(m), 132);
  for (k = 0, m = 0.0; k < CTL_N; ++k) m = fabs(out->dq_cmd[k]) > m ? fabs(out->dq_cmd[k]) : m;
  feature(G + 1, log2_bucket(m), 132);
  for (k = 0, m = 0.0; k < CTL_N; ++k) m = fabs(out->tau_ext_hat[k]) > m ? fabs(out->tau_ext_hat[k]) : m;
  feature(G + 2, log2_bucket(m), 132);
  feature(G + 3, log2_bucket(out->internal_force_target), 132);
  feature(G + 4, log2_bucket(out->priority_violation), 132);
  for (k = 0; k < CTL_NP; ++k)
    if (!same_bits(p->values[k], defaults.values[k]))
      feature(G + 5, (int)(param_block(k) - ctl_param_info) * 8 + value_class(p->values[k]), 8 * CTL_N_PARAM_BLOCKS);
}

/* ------------------------------------------------------------------ the input */

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzReader r;
  static CtlParams params;
  static CtlOutput out, prev, good;
  static CtlInput in;
  double u[CTL_NU] = {0}; /* what an anchor does not set (the operator's inputs) starts at none */
  double t = 0.0;
  int tick, n_ticks, k, ret, prev_valid = 0, good_valid = 0, initialised = 1;
  const Anchor* anchor;
  uint8_t head;
#ifdef FUZZ_SELFTEST
  int planted = 0;
#endif

  cur_data = data, cur_size = size;
  fr_init(&r, data, size);
  head = fr_u8(&r);
  n_ticks = 1 + head % MAX_TICKS;
  anchor = &anchors[(head >> 3) & 3];
  memcpy(&params, &defaults, sizeof(params));
  if (head & 0x20) params.values[CTL_P_CONSTANT_MODE] = 1.0;
  ctl_reset(&state);
  for (k = 0; k < CTL_N; ++k) {
    u[CTL_U_Q + k] = anchor->q[k], u[CTL_U_DQ + k] = anchor->dq[k], u[CTL_U_TAU + k] = anchor->tau[k];
  }
  for (k = 0; k < 12; ++k) u[CTL_U_WRENCH + k] = anchor->wrench[k];

  for (tick = 0; tick < n_ticks; ++tick) {
    const uint8_t op = fr_u8(&r);
    /* the input */
    switch (op & 3) {
      case 0: decode_near(&r, anchor, u); break;
      case 1: decode_drift(&r, u); break;
      case 2: { /* raw doubles: some channels, or (0xff) all of them */
        const uint8_t n = fr_u8(&r);
        if (n == 0xff) {
          for (k = 0; k < CTL_NU; ++k) u[k] = fr_f64(&r);
        } else {
          for (k = 0; k <= n % 8; ++k) {
            const int i = fr_u8(&r) % CTL_NU;
            u[i] = fr_f64(&r);
          }
        }
        break;
      }
      default: { /* near an anchor, with special values or values at the bounds */
        const uint8_t n = fr_u8(&r);
        decode_near(&r, &anchors[n & 3], u);
        for (k = 0; k <= (n >> 2) % 4; ++k) {
          const int i = fr_u8(&r) % CTL_NU;
          u[i] = special_input(&r, i);
        }
        break;
      }
    }
    /* the parameters */
    if ((op >> 2) & 3) change_params(&r, (op >> 2) & 3, &params);
    if (params_in_spec) clamp_params_to_spec(&params);
    /* time: normally one period on */
    t = (op & 0x80) ? fr_f64(&r) : t + CTL_DT;
    request_as_int(u);
    to_input(u, t, &in);
    /* the controller's life cycle */
    if (op & 0x10) {
      const uint8_t l = fr_u8(&r);
      switch (l % 4) {
        case 0: ctl_reset(&state); prev_valid = good_valid = 0; break;
        case 1: ctl_release(&state); initialised = 0; break;
        case 2: /* re-initialise with the current parameters (refused if one is not finite) */
          ret = ctl_init(&state, &params);
          k = 1;
          for (int i = 0; i < CTL_NP; ++i) k &= is_finite_double(params.values[i]) && fabs(params.values[i]) <= 1e300;
          if (ret != (k ? CTL_INIT_OK : CTL_INIT_BAD_PARAMS))
            FUZZ_FAIL("ctl_init returned %d with %s parameters", ret, k ? "finite" : "non-finite");
          if (ret != CTL_INIT_OK) ctl_release(&state);
          initialised = ret == CTL_INIT_OK;
          prev_valid = good_valid = 0;
          break;
        default: break;
      }
    }
    ret = ctl_step(&state, &params, &in, &out);
#ifdef FUZZ_SELFTEST
    if (!planted && out.status == CTL_OK) {
      out.q_cmd[3] = out.y[CTL_Y_Q_CMD + 3] = ctl_q_max[3] + 1e-6; /* the planted violation */
      planted = 1;
    }
#endif
    if (verbose) describe("verbose", u, &params, tick, &out);
    if (!initialised && out.status != CTL_NOT_INITIALIZED)
      FUZZ_FAIL("ctl_step on a released state returned %d, not CTL_NOT_INITIALIZED", out.status);
    check_tick(u, &params, tick, ret, &out, &prev, prev_valid, &good, good_valid);
    feedback(tick, &out, &params);
    memcpy(&prev, &out, sizeof(prev));
    prev_valid = 1;
    if (known_status(out.status) && !holding_status(out.status)) {
      memcpy(&good, &out, sizeof(good));
      good_valid = 1;
    }
    if (!initialised) { /* take the workspaces back for the next tick */
      if (ctl_init(&state, &defaults) != CTL_INIT_OK) FUZZ_FAIL("ctl_init after ctl_release failed");
      initialised = 1;
      prev_valid = good_valid = 0;
    }
  }
  return 0;
}
