/*
 * log_ring.h: the input/output log. The loop copies one record per cycle into a single-producer
 * single-consumer ring (never blocks: a full ring drops the record and counts it); a normal-
 * priority thread drains it into a CSV file and prints the safety layer's transitions and the
 * grasp mode changes to stderr as they happen.
 */
#ifndef RT_LOG_RING_H
#define RT_LOG_RING_H

#include <pthread.h>
#include <stdint.h>
#include <stdio.h>

#include "ctl.h"
#include "operator.h"
#include "safety.h"

typedef struct {
  unsigned long long cycle;
  double t;          /* sample time of the state used [s] (robot clock) */
  uint32_t seq;      /* its sequence number */
  int fresh;         /* 1: the controller stepped on a fresh state this cycle */
  int state, mode, ctl_status;
  int grasp_mode, grasp_status, mode_request; /* the controller's mode, its status, the request put in */
  double q[CTL_N], dq[CTL_N], tau[CTL_N], wrench[12];
  double q_cmd[CTL_N], dq_cmd[CTL_N]; /* as sent */
  double internal_force_target, internal_force;
  double mu_estimate, mu_confidence; /* the controller's friction estimate and its confidence */
  int64_t latency_ns, compute_ns;
} RtLogRecord;

#define RT_LOG_CAPACITY 4096 /* records; a power of two */

typedef struct {
  RtLogRecord rec[RT_LOG_CAPACITY];
  unsigned long head, tail; /* head: written by the loop; tail: by the writer thread */
  unsigned long long dropped, written;
  FILE* file;
  const RtSafety* safety;
  const RtOperator* op;
  int printed, op_printed, stop, started;
  pthread_t thread;
} RtLog;

/* Starts the writer thread; path "" writes no CSV (the thread still reports the safety
   transitions and the grasp mode changes of op, if not 0, on stderr). */
int rt_log_start(RtLog* log, const char* path, const RtSafety* safety, const RtOperator* op);
/* The loop's call: copies the record in, or counts it dropped. Returns 0 if queued. */
int rt_log_push(RtLog* log, const RtLogRecord* r);
/* Drains what is queued, prints pending transitions, joins the thread and closes the file. */
void rt_log_stop(RtLog* log);

#endif /* RT_LOG_RING_H */
