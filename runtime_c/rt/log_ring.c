/*
 * log_ring.c: the ring and its writer thread (see log_ring.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "log_ring.h"

#include <errno.h>
#include <signal.h>
#include <string.h>
#include <time.h>

#include "atomic.h"

static void write_header(FILE* f) {
  int k;
  fprintf(f, "cycle,t,seq,fresh,state,mode,ctl_status,grasp_mode,grasp_status,mode_request");
  for (k = 0; k < CTL_N; ++k) fprintf(f, ",q_%d", k);
  for (k = 0; k < CTL_N; ++k) fprintf(f, ",dq_%d", k);
  for (k = 0; k < CTL_N; ++k) fprintf(f, ",tau_%d", k);
  for (k = 0; k < 12; ++k) fprintf(f, ",wrench_%d_%d", k / 6, k % 6);
  for (k = 0; k < CTL_N; ++k) fprintf(f, ",q_cmd_%d", k);
  for (k = 0; k < CTL_N; ++k) fprintf(f, ",dq_cmd_%d", k);
  fprintf(f, ",internal_force_target,internal_force,mu_estimate,mu_confidence,latency_us,compute_us\n");
}

static void write_values(FILE* f, const double* v, int n) {
  int k;
  for (k = 0; k < n; ++k) fprintf(f, ",%.17g", v[k]);
}

static void write_record(FILE* f, const RtLogRecord* r) {
  fprintf(f, "%llu,%.9f,%u,%d,%s,%d,%d,%d,%d,%d", r->cycle, r->t, (unsigned)r->seq, r->fresh,
          rt_safety_state_name(r->state), r->mode, r->ctl_status, r->grasp_mode, r->grasp_status, r->mode_request);
  write_values(f, r->q, CTL_N);
  write_values(f, r->dq, CTL_N);
  write_values(f, r->tau, CTL_N);
  write_values(f, r->wrench, 12);
  write_values(f, r->q_cmd, CTL_N);
  write_values(f, r->dq_cmd, CTL_N);
  fprintf(f, ",%.17g,%.17g,%.17g,%.17g,%.3f,%.3f\n", r->internal_force_target, r->internal_force, r->mu_estimate,
          r->mu_confidence, (double)r->latency_ns * 1e-3, (double)r->compute_ns * 1e-3);
}

static void report_transitions(RtLog* log) {
  const int n = RT_LOAD_ACQUIRE(&((RtSafety*)log->safety)->n_transitions);
  char line[400];
  while (log->printed < n) {
    rt_safety_describe(log->safety, log->printed++, line, sizeof(line));
    fprintf(stderr, "ctl_runtime: safety: %s\n", line);
  }
  if (!log->op) return;
  {
    const int m = RT_LOAD_ACQUIRE(&((RtOperator*)log->op)->n_events);
    while (log->op_printed < m) {
      rt_mode_event_describe(&log->op->events[log->op_printed++], line, sizeof(line));
      fprintf(stderr, "ctl_runtime: mode: %s\n", line);
    }
  }
}

/* Drains the ring; returns the number of records written. */
static unsigned long drain(RtLog* log) {
  const unsigned long head = RT_LOAD_ACQUIRE(&log->head);
  unsigned long tail = log->tail, n = 0;
  while (tail != head) {
    if (log->file) write_record(log->file, &log->rec[tail % RT_LOG_CAPACITY]);
    ++tail, ++n;
    RT_STORE_RELEASE(&log->tail, tail);
  }
  log->written += n;
  return n;
}

static void* writer(void* arg) {
  RtLog* log = (RtLog*)arg;
  const struct timespec pause = {0, 2000000}; /* 2 ms */
  sigset_t all;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, 0); /* signals go to the loop's thread */
  for (;;) {
    const int stop = RT_LOAD_ACQUIRE(&log->stop);
    unsigned long n = drain(log);
    report_transitions(log);
    if (stop && n == 0) break;
    if (n == 0) nanosleep(&pause, 0);
  }
  return 0;
}

int rt_log_start(RtLog* log, const char* path, const RtSafety* safety, const RtOperator* op) {
  log->head = log->tail = 0;
  log->dropped = log->written = 0;
  log->safety = safety;
  log->op = op;
  log->printed = log->op_printed = 0;
  log->stop = 0;
  log->file = 0;
  if (path && path[0]) {
    log->file = fopen(path, "w");
    if (!log->file) {
      fprintf(stderr, "ctl_runtime: log_csv: cannot open %s: %s\n", path, strerror(errno));
      return -1;
    }
    write_header(log->file);
  }
  if (pthread_create(&log->thread, 0, writer, log) != 0) {
    fprintf(stderr, "ctl_runtime: cannot start the log thread\n");
    if (log->file) fclose(log->file);
    log->file = 0;
    return -1;
  }
  log->started = 1;
  return 0;
}

int rt_log_push(RtLog* log, const RtLogRecord* r) {
  const unsigned long head = log->head, tail = RT_LOAD_ACQUIRE(&log->tail);
  if (head - tail >= RT_LOG_CAPACITY) {
    log->dropped++;
    return -1;
  }
  memcpy(&log->rec[head % RT_LOG_CAPACITY], r, sizeof(*r));
  RT_STORE_RELEASE(&log->head, head + 1);
  return 0;
}

void rt_log_stop(RtLog* log) {
  if (!log->started) return;
  RT_STORE_RELEASE(&log->stop, 1);
  pthread_join(log->thread, 0);
  log->started = 0;
  if (log->file) fclose(log->file);
  log->file = 0;
}
