/*
 * robot_server.c: the wall-clock side of the MuJoCo robot server (sim/robot_server_c).
 *
 * The plant loop (sim/plant_loop/plant_loop.c) calls a controller's step function once per
 * 1 ms tick, between reading the sensors and stepping the physics. rs_step is such a step
 * function whose "controller" is ctl_runtime on the other end of a UDP socket: it waits for the
 * tick's wall-clock deadline (CLOCK_MONOTONIC, absolute: clock_nanosleep, then a short spin),
 * sends the reading as a STATE packet (runtime_c/rt/README.md), waits until `wait_ns` after the
 * deadline for the COMMAND answering it (taking every datagram waiting, never blocking past that)
 * and hands the newest command to the plant. So the plant advances one tick per millisecond of
 * wall time, as a robot does, and nothing in the tick runs Python.
 *
 * The deadlines sit `lead_ns` before the runtime's own (their phase is read from its HELLOs'
 * send times, the same CLOCK_MONOTONIC): each state is there when the runtime wakes, and a
 * server late by less than lead_ns + the runtime's rx_wait_us still makes its cycle. A tick
 * that starts past its deadline runs at once (the deadlines are absolute: the server catches
 * up, since simulated time must stay one tick per period); it is counted as an overrun.
 *
 * After a STOP or BRAKE command the server stops talking and stops pacing (the plant holds,
 * as RemoteRuntime in sim/robot_server.py does); faults: a NaN in the right F/T's fz for one
 * tick, or the left F/T frozen from `fault_at`.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <time.h>

#include "protocol_layout.h" /* the packets, their codecs (generated from the protocol's one table) */

#define RS_NJ CTL_N
#define RS_FAULT_NONE 0
#define RS_FAULT_NAN 1
#define RS_FAULT_FROZEN 2

/* The plant loop's controller input and output (offsets handed to it from Python). */
typedef struct {
  double t, q[RS_NJ], dq[RS_NJ], tau[RS_NJ], wrench[12];
} RsIn;

typedef struct {
  double q_cmd[RS_NJ], tau_l_hat[RS_NJ], internal_force_target, internal_force;
  int status, qp_status[CTL_NQP];
  int mode, mode_status; /* the COMMAND's grasp_mode and grasp_status (-1, 0 before one) */
} RsOut;

typedef struct {
  /* set from Python */
  int fd;                        /* UDP socket bound to the robot's address */
  uint32_t runtime_addr;         /* the runtime's IPv4 address and port, network order */
  uint16_t runtime_port;
  int64_t period_ns, phase_ns;   /* the runtime's deadlines: t = phase_ns (mod period_ns) */
  int64_t lead_ns, wait_ns, spin_ns, start_ns; /* wait_ns: from the deadline; start_ns: 0 (now) */
  double dt;
  int fault;
  double fault_at;
  int cpu, priority, lock;       /* rs_realtime's, applied at tick 0 (the loop only) */
  char granted[256];             /* what it was granted */
  /* per tick (capacity ticks): wall time at the send minus the deadline, from the send to the
     answer's arrival (-1: none in time), from the end of this tick's step to the next one's
     start (sensors, physics, log) [ns] */
  int ticks_cap;
  int64_t *late_ns, *answer_ns, *work_ns;
  /* every command received (capacity records) */
  int rec_cap, n_rec;
  int32_t *rec_tick, *rec_mode, *rec_reason, *rec_status;
  int64_t *rec_seq, *rec_state_seq;
  double *rec_q_cmd, *rec_dq_cmd;
  /* counters */
  long long states_sent, commands_received, commands_late, commands_superseded, overruns, stalls;
  long long malformed, foreign, hellos, records_dropped;
  int stop_tick;                 /* first tick after STOP/BRAKE, -1 */
  int ticks_paced;               /* ticks that waited for their deadline (talking) */
  /* state */
  int tick, stopped, have_cmd, braking, behind; /* behind: the last tick started late */
  int64_t t0_ns, last_end_ns;
  double hold_q[RS_NJ], brake_q[RS_NJ], frozen[6];
  int frozen_set;
  RtCommand last;
} RsServer;

static int64_t now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void encode_state(uint8_t* p, uint32_t seq, uint64_t t_sample, uint64_t t_send, const RsIn* in,
                         const double wrench[12]) {
  RtState st;
  memset(&st, 0, sizeof(st));
  st.seq = seq;
  st.t_sample_ns = t_sample;
  st.t_send_ns = t_send;
  memcpy(st.in.q, in->q, sizeof(st.in.q));
  memcpy(st.in.dq, in->dq, sizeof(st.in.dq));
  memcpy(st.in.tau, in->tau, sizeof(st.in.tau));
  memcpy(st.in.wrench, wrench, sizeof(st.in.wrench));
  st.robot_flags = 1u; /* servos enabled */
  rt_state_put(&st, p);
}

/* 1: a well-formed COMMAND; 0: not one (malformed); -1: a HELLO */
static int decode(const uint8_t* p, ssize_t n, RtCommand* c) {
  if (rt_check_packet(p, (size_t)n, RT_MSG_HELLO, RT_HELLO_SIZE) == RT_RX_ACCEPTED) return -1;
  if (rt_check_packet(p, (size_t)n, RT_MSG_COMMAND, RT_COMMAND_SIZE) != RT_RX_ACCEPTED) return 0;
  rt_command_get(p, c);
  return 1;
}

static void record(RsServer* S, const RtCommand* c) {
  if (S->n_rec >= S->rec_cap) {
    S->records_dropped++;
    return;
  }
  int i = S->n_rec++;
  S->rec_tick[i] = S->tick;
  S->rec_seq[i] = c->seq;
  S->rec_state_seq[i] = c->state_seq;
  S->rec_mode[i] = (int32_t)c->mode;
  S->rec_reason[i] = (int32_t)c->safety_reason;
  S->rec_status[i] = c->ctl_status;
  memcpy(S->rec_q_cmd + RS_NJ * i, c->q_cmd, sizeof(c->q_cmd));
  memcpy(S->rec_dq_cmd + RS_NJ * i, c->dq_cmd, sizeof(c->dq_cmd));
}

/* Every datagram waiting, without blocking; the newest command becomes S->last. Returns 1 if
   one answering state `seq` came. */
static int drain(RsServer* S, uint32_t seq) {
  uint8_t buf[2048];
  int answered = 0, got = 0;
  for (int i = 0; i < 256 && !S->stopped; i++) {
    struct sockaddr_in from;
    socklen_t len = sizeof(from);
    ssize_t n = recvfrom(S->fd, buf, sizeof(buf), MSG_DONTWAIT, (struct sockaddr*)&from, &len);
    if (n < 0) break; /* EAGAIN: nothing more (or an error: the next tick tries again) */
    if (from.sin_addr.s_addr != S->runtime_addr || from.sin_port != S->runtime_port) {
      S->foreign++;
      continue;
    }
    RtCommand c;
    int kind = decode(buf, n, &c);
    if (kind < 0) {
      S->hellos++;
      continue;
    }
    if (kind == 0) {
      S->malformed++;
      continue;
    }
    S->commands_received++;
    record(S, &c);
    if (got++) S->commands_superseded++;
    S->last = c;
    S->have_cmd = 1;
    if (c.state_seq == seq) answered = 1;
    if (c.mode == RT_MODE_STOP || c.mode == RT_MODE_BRAKE) {
      S->stopped = 1;
      S->stop_tick = S->tick + 1;
    }
  }
  return answered;
}

static void sleep_until(int64_t t) {
  struct timespec ts = {(time_t)(t / 1000000000LL), (long)(t % 1000000000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, 0) == EINTR) {
  }
}

/* The first deadline: `lead_ns` before one of the runtime's, at least 2 ms from now. */
static int64_t first_deadline(const RsServer* S) {
  int64_t t = S->start_ns > 0 ? S->start_ns : now_ns() + 2000000LL;
  int64_t want = ((S->phase_ns - S->lead_ns) % S->period_ns + S->period_ns) % S->period_ns;
  int64_t r = t % S->period_ns;
  return t - r + want + (want < r ? S->period_ns : 0);
}

int rs_realtime(int cpu, int priority, int lock, char* msg, int len);
void rs_normal(void);

/* The plant loop's step function (PlStepFn): one tick of the robot on the wall clock. */
int rs_step(void* state, const void* params, void* vin, void* vout) {
  (void)params;
  RsServer* S = (RsServer*)state;
  const RsIn* in = (const RsIn*)vin;
  RsOut* out = (RsOut*)vout;
  const int k = S->tick;
  const int64_t entered = now_ns();
  if (k == 0) {
    memcpy(S->hold_q, in->q, sizeof(S->hold_q));
    rs_realtime(S->cpu, S->priority, S->lock, S->granted, (int)sizeof(S->granted));
    S->t0_ns = first_deadline(S);
  } else if (k - 1 < S->ticks_cap && S->last_end_ns) {
    S->work_ns[k - 1] = entered - S->last_end_ns;
  }
  if (!S->stopped) {
    const uint32_t seq = (uint32_t)k + 1u;
    const int64_t due = S->t0_ns + (int64_t)k * S->period_ns;
    if (entered > due) { /* the last tick ran past this deadline: go at once */
      S->overruns++;
      S->stalls += !S->behind; /* the first late tick of a run of them: one stall, however long */
      S->behind = 1;
    } else {
      S->behind = 0;
      if (due - entered > S->spin_ns) sleep_until(due - S->spin_ns);
      while (now_ns() < due) {
      }
    }
    double w[12];
    memcpy(w, in->wrench, sizeof(w));
    if (S->fault == RS_FAULT_NAN && fabs(in->t - S->fault_at) < 0.5 * S->dt) w[8] = NAN; /* right fz */
    if (S->fault == RS_FAULT_FROZEN && in->t >= S->fault_at) {
      if (!S->frozen_set) memcpy(S->frozen, w, sizeof(S->frozen)), S->frozen_set = 1;
      memcpy(w, S->frozen, sizeof(S->frozen));
    }
    uint8_t pkt[RT_STATE_SIZE];
    struct sockaddr_in to;
    memset(&to, 0, sizeof(to));
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = S->runtime_addr;
    to.sin_port = S->runtime_port;
    const int64_t sent = now_ns();
    /* t_sample: the simulated time, one tick per ms (exact, increasing: what the checks use) */
    encode_state(pkt, seq, (uint64_t)k * (uint64_t)S->period_ns, (uint64_t)sent, in, w);
    if (sendto(S->fd, pkt, sizeof(pkt), 0, (struct sockaddr*)&to, sizeof(to)) == RT_STATE_SIZE) S->states_sent++;
    if (k < S->ticks_cap) S->late_ns[k] = sent - due, S->answer_ns[k] = -1;
    S->ticks_paced++;
    /* wait for the answer until wait_ns after the deadline: a late tick waits less, one past
       it not at all (catching up at once; the answer is applied when it comes) */
    const int64_t until = due + S->wait_ns;
    int answered = drain(S, seq);
    while (!answered && !S->stopped) {
      int64_t left = until - now_ns();
      if (left <= 0) break;
      struct pollfd pfd = {S->fd, POLLIN, 0};
      struct timespec ts = {(time_t)(left / 1000000000LL), (long)(left % 1000000000LL)};
      if (ppoll(&pfd, 1, &ts, 0) <= 0) continue; /* timeout (the loop ends) or EINTR */
      answered = drain(S, seq);
    }
    if (answered && k < S->ticks_cap) S->answer_ns[k] = now_ns() - sent;
    if (!answered && !S->stopped) S->commands_late++;
    if (S->stopped) rs_normal(); /* the rest of the run is not paced */
  }
  S->tick++;
  /* the command to the servos: the newest; none yet: the first pose; BRAKE: where it is */
  const double* q = S->hold_q;
  if (S->have_cmd && S->last.mode == RT_MODE_BRAKE) {
    if (!S->braking) memcpy(S->brake_q, in->q, sizeof(S->brake_q)), S->braking = 1;
    q = S->brake_q;
  } else if (S->have_cmd) {
    q = S->last.q_cmd;
  }
  memcpy(out->q_cmd, q, sizeof(out->q_cmd));
  if (S->have_cmd && S->last.mode != RT_MODE_BRAKE) {
    memcpy(out->tau_l_hat, S->last.tau_l_hat, sizeof(out->tau_l_hat));
    out->internal_force_target = S->last.internal_force_target;
    out->internal_force = S->last.internal_force;
    out->status = S->last.ctl_status;
  } else {
    memset(out->tau_l_hat, 0, sizeof(out->tau_l_hat));
    out->internal_force_target = out->internal_force = NAN;
    out->status = 0;
  }
  memset(out->qp_status, 0, sizeof(out->qp_status));
  out->mode = S->have_cmd ? (int)S->last.grasp_mode : -1;
  out->mode_status = S->have_cmd ? (int)S->last.grasp_status : 0;
  S->last_end_ns = now_ns();
  return out->status;
}

/* SCHED_FIFO at `priority` (0: leave the policy) pinned to `cpu` (-1: any), for the calling
   thread, and (lock) the process's memory locked, present and future: the loop's log arrays
   are allocated after this, so their pages are made when they are, not by a first write in a
   tick (numpy asks for 2 MB pages: zeroing one took milliseconds of a tick). What was done, or
   refused, goes to msg. Returns 0 if everything asked was granted. */
int rs_realtime(int cpu, int priority, int lock, char* msg, int len) {
  int rc = 0, n = 0;
  msg[0] = 0;
  if (lock) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) n += snprintf(msg + n, (size_t)(len - n), "memory locked, ");
    else rc = -1, n += snprintf(msg + n, (size_t)(len - n), "memory not locked (%s), ", strerror(errno));
  }
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) == 0) n += snprintf(msg + n, (size_t)(len - n), "cpu %d", cpu);
    else rc = -1, n += snprintf(msg + n, (size_t)(len - n), "cpu any (pinning to %d: %s)", cpu, strerror(errno));
  }
  if (priority > 0 && n < len) {
    struct sched_param sp = {.sched_priority = priority};
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) snprintf(msg + n, (size_t)(len - n), ", SCHED_FIFO %d", priority);
    else rc = -1, snprintf(msg + n, (size_t)(len - n), ", SCHED_OTHER (SCHED_FIFO %d: %s)", priority, strerror(errno));
  }
  return rc;
}

/* Back to SCHED_OTHER on any CPU, memory unlocked (the loop is over: what follows is Python's
   bookkeeping). */
void rs_normal(void) {
  struct sched_param sp = {.sched_priority = 0};
  munlockall();
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int i = 0; i < CPU_SETSIZE; i++) CPU_SET(i, &set);
  sched_setscheduler(0, SCHED_OTHER, &sp);
  sched_setaffinity(0, sizeof(set), &set);
}

/* sizeof(RsServer): Python checks its ctypes mirror against it */
int rs_sizeof(void) { return (int)sizeof(RsServer); }
