/* bench_ctl: times ctl_step over TICKS ticks of a recorded input sequence (cycled, ctl_reset at
   each wrap), built with -DCTL_PROFILE for the per-block breakdown.
   usage: bench_ctl INPUTS.bin NTICKS_IN_FILE TICKS OUT_TIMES.bin OUT_QPDATA.bin PARAMS.bin [PERIOD_US [EVICT_MB]]
   PERIOD_US > 0: one tick per period on absolute deadlines, sleeping in between, as ctl_runtime
   runs them (back to back otherwise); EVICT_MB > 0: before each tick, write that many MB of
   other memory (another process's work between two ticks).
   INPUTS.bin: rows of q, dq, tau (CTL_N each), wrench (12) as little-endian doubles.
   OUT_TIMES.bin: per tick, 9 int64 (total ns, then the 8 blocks), CTL_NQP int32 OSQP iterations,
   the CTL_NQP int32 steps of the exact solves (-1: OSQP solved it) and the double priority violation.
   OUT_QPDATA.bin: for the first pass, each QP's data (P, q, A, l, u nonzeros) and solution,
   for the qpOASES comparison. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ctl.h"

static CtlState state;

static long long now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static void put(FILE* f, const double* v, int n) { fwrite(v, sizeof(double), (size_t)n, f); }

/* Sleeps until *deadline, then moves it one period on. */
static void wait_period(struct timespec* deadline, long period_ns) {
  clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, deadline, NULL);
  deadline->tv_nsec += period_ns;
  while (deadline->tv_nsec >= 1000000000L) deadline->tv_nsec -= 1000000000L, deadline->tv_sec++;
}

/* Writes every cache line of buf: the caches then hold it instead of the controller. */
static void evict(volatile unsigned char* buf, size_t n) {
  size_t k;
  for (k = 0; k < n; k += 64) buf[k] = (unsigned char)(buf[k] + 1);
}

int main(int argc, char** argv) {
  CtlParams params;
  CtlInput in;
  CtlOutput out;
  const int row = 3 * CTL_N + 12;
  int n_in, ticks, k;
  long period_ns = 0;
  size_t evict_bytes = 0;
  unsigned char* other = NULL;
  struct timespec deadline;
  double* inputs;
  FILE *f, *times, *qp;
  if (argc < 7 || argc > 9) {
    fprintf(stderr, "usage: bench_ctl INPUTS.bin NTICKS_IN_FILE TICKS OUT_TIMES.bin OUT_QPDATA.bin PARAMS.bin"
                    " [PERIOD_US [EVICT_MB]]\n");
    return 2;
  }
  if (argc > 7) period_ns = 1000L * atol(argv[7]);
  if (argc > 8) evict_bytes = (size_t)atol(argv[8]) << 20;
  if (evict_bytes && !(other = calloc(evict_bytes, 1))) return 3;
  n_in = atoi(argv[2]);
  ticks = atoi(argv[3]);
  inputs = malloc(sizeof(double) * (size_t)row * (size_t)n_in);
  f = fopen(argv[1], "rb");
  if (!f || fread(inputs, sizeof(double), (size_t)row * n_in, f) != (size_t)row * n_in) return 3;
  fclose(f);
  times = fopen(argv[4], "wb");
  qp = fopen(argv[5], "wb");
  /* the sequence's own parameters (the golden run's: clamped from the start), not the spec's
     defaults, which start with open hands and pose no friction QP */
  f = fopen(argv[6], "rb");
  if (!f || fread(params.values, sizeof(double), CTL_NP, f) != CTL_NP) return 3;
  fclose(f);
  if (ctl_init(&state, &params) != CTL_INIT_OK) return 4;
  memset(&in, 0, sizeof(in));
  clock_gettime(CLOCK_MONOTONIC, &deadline);
  for (k = 0; k < ticks; ++k) {
    long long t0, rec[9];
    int j;
    if (k % n_in == 0) ctl_reset(&state);
    memcpy(in.q, inputs + (size_t)row * (k % n_in), sizeof(double) * row);
    if (period_ns) wait_period(&deadline, period_ns);
    if (other) evict(other, evict_bytes);
    t0 = now_ns();
    ctl_step(&state, &params, &in, &out);
    rec[0] = now_ns() - t0;
    for (j = 0; j < 8; ++j) rec[j + 1] = out.profile_ns[j];
    fwrite(rec, sizeof(long long), 9, times);
    fwrite(out.qp_iter, sizeof(int), CTL_NQP, times);
    fwrite(out.qp_exact_steps, sizeof(int), CTL_NQP, times);
    fwrite(&out.priority_violation, sizeof(double), 1, times);
    if (k < n_in) {
      /* each QP's data (P, q, A, l, u: one run of qp_data) and its answer, by QP id */
      const double* answer[CTL_NQP] = {state.w_opt, state.dq1, state.z};
      static const int starts[CTL_NQP + 1] = CTL_QP_DATA_STARTS, n[CTL_NQP] = CTL_QP_NS;
      int q;
      for (q = 0; q < CTL_NQP; ++q) {
        put(qp, state.qp_data + starts[q], starts[q + 1] - starts[q]);
        put(qp, answer[q], n[q]);
      }
    }
  }
  fclose(times);
  fclose(qp);
  free(inputs);
  free(other);
  printf("ran %d ticks\n", ticks);
  return 0;
}
