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

#define RS_NJ 14
#define RS_MAGIC 0x54525857u
#define RS_VERSION 1
#define RS_STATE 1
#define RS_COMMAND 2
#define RS_HELLO 3
#define RS_STATE_SIZE 472
#define RS_COMMAND_SIZE 412
#define RS_MODE_STOP 2
#define RS_MODE_BRAKE 3
#define RS_FAULT_NONE 0
#define RS_FAULT_NAN 1
#define RS_FAULT_FROZEN 2

/* The plant loop's controller input and output (offsets handed to it from Python). */
typedef struct {
  double t, q[RS_NJ], dq[RS_NJ], tau[RS_NJ], wrench[12];
} RsIn;

typedef struct {
  double q_cmd[RS_NJ], tau_l_hat[RS_NJ], internal_force_target, internal_force;
  int status, qp_status[3];
  int mode, mode_status; /* the COMMAND's grasp_mode and grasp_status (-1, 0 before one) */
} RsOut;

typedef struct {
  uint32_t seq, state_seq, mode, reason;
  int32_t status;
  double q_cmd[RS_NJ], dq_cmd[RS_NJ], tau_l_hat[RS_NJ], ift, ifc;
  uint32_t grasp_mode, grasp_status;
} RsCommand;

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
  RsCommand last;
} RsServer;

static int64_t now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static uint32_t crc_table[256];
static int crc_ready;

/* IEEE 802.3 CRC-32 (zlib.crc32), the protocol's */
static uint32_t crc32_ieee(const uint8_t* p, size_t n) {
  if (!crc_ready) {
    for (uint32_t i = 0; i < 256; i++) {
      uint32_t c = i;
      for (int k = 0; k < 8; k++) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      crc_table[i] = c;
    }
    crc_ready = 1;
  }
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; i++) c = crc_table[(c ^ p[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

/* little-endian stores and loads (the protocol's byte order; memcpy keeps them aligned-safe) */
static void put_u16(uint8_t* p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put_u32(uint8_t* p, uint32_t v) { for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i)); }
static void put_u64(uint8_t* p, uint64_t v) { for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i)); }
static uint32_t get_u32(const uint8_t* p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint16_t get_u16(const uint8_t* p) { return (uint16_t)(p[0] | p[1] << 8); }
static void put_f64s(uint8_t* p, const double* v, int n) {
  for (int i = 0; i < n; i++) {
    uint64_t u;
    memcpy(&u, v + i, 8);
    put_u64(p + 8 * i, u);
  }
}
static void get_f64s(const uint8_t* p, double* v, int n) {
  for (int i = 0; i < n; i++) {
    uint64_t u = 0;
    for (int b = 0; b < 8; b++) u |= (uint64_t)p[8 * i + b] << (8 * b);
    memcpy(v + i, &u, 8);
  }
}

static void encode_state(uint8_t* p, uint32_t seq, uint64_t t_sample, uint64_t t_send, const RsIn* in,
                         const double wrench[12]) {
  put_u32(p, RS_MAGIC);
  put_u16(p + 4, RS_VERSION);
  put_u16(p + 6, RS_STATE);
  put_u32(p + 8, RS_STATE_SIZE);
  put_u32(p + 12, seq);
  put_u64(p + 16, t_sample);
  put_u64(p + 24, t_send);
  put_f64s(p + 32, in->q, RS_NJ);
  put_f64s(p + 144, in->dq, RS_NJ);
  put_f64s(p + 256, in->tau, RS_NJ);
  put_f64s(p + 368, wrench, 12);
  put_u32(p + 464, 1u); /* servos enabled */
  put_u32(p + 468, crc32_ieee(p, 468));
}

/* 1: a well-formed COMMAND; 0: not one (malformed); -1: a HELLO */
static int decode(const uint8_t* p, ssize_t n, RsCommand* c) {
  if (n >= 16 && get_u32(p) == RS_MAGIC && get_u16(p + 6) == RS_HELLO) return -1;
  if (n != RS_COMMAND_SIZE || get_u32(p) != RS_MAGIC || get_u16(p + 4) != RS_VERSION ||
      get_u16(p + 6) != RS_COMMAND || get_u32(p + 8) != RS_COMMAND_SIZE || get_u32(p + 408) != crc32_ieee(p, 408))
    return 0;
  c->seq = get_u32(p + 12);
  c->state_seq = get_u32(p + 32);
  c->mode = get_u32(p + 36);
  c->reason = get_u32(p + 40);
  c->status = (int32_t)get_u32(p + 44);
  get_f64s(p + 48, c->q_cmd, RS_NJ);
  get_f64s(p + 160, c->dq_cmd, RS_NJ);
  get_f64s(p + 272, c->tau_l_hat, RS_NJ);
  get_f64s(p + 384, &c->ift, 1);
  get_f64s(p + 392, &c->ifc, 1);
  c->grasp_mode = get_u32(p + 400);
  c->grasp_status = get_u32(p + 404);
  return 1;
}

static void record(RsServer* S, const RsCommand* c) {
  if (S->n_rec >= S->rec_cap) {
    S->records_dropped++;
    return;
  }
  int i = S->n_rec++;
  S->rec_tick[i] = S->tick;
  S->rec_seq[i] = c->seq;
  S->rec_state_seq[i] = c->state_seq;
  S->rec_mode[i] = (int32_t)c->mode;
  S->rec_reason[i] = (int32_t)c->reason;
  S->rec_status[i] = c->status;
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
    RsCommand c;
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
    if (c.mode == RS_MODE_STOP || c.mode == RS_MODE_BRAKE) {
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
    uint8_t pkt[RS_STATE_SIZE];
    struct sockaddr_in to;
    memset(&to, 0, sizeof(to));
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = S->runtime_addr;
    to.sin_port = S->runtime_port;
    const int64_t sent = now_ns();
    /* t_sample: the simulated time, one tick per ms (exact, increasing: what the checks use) */
    encode_state(pkt, seq, (uint64_t)k * (uint64_t)S->period_ns, (uint64_t)sent, in, w);
    if (sendto(S->fd, pkt, sizeof(pkt), 0, (struct sockaddr*)&to, sizeof(to)) == RS_STATE_SIZE) S->states_sent++;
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
  if (S->have_cmd && S->last.mode == RS_MODE_BRAKE) {
    if (!S->braking) memcpy(S->brake_q, in->q, sizeof(S->brake_q)), S->braking = 1;
    q = S->brake_q;
  } else if (S->have_cmd) {
    q = S->last.q_cmd;
  }
  memcpy(out->q_cmd, q, sizeof(out->q_cmd));
  if (S->have_cmd && S->last.mode != RS_MODE_BRAKE) {
    memcpy(out->tau_l_hat, S->last.tau_l_hat, sizeof(out->tau_l_hat));
    out->internal_force_target = S->last.ift;
    out->internal_force = S->last.ifc;
    out->status = S->last.status;
  } else {
    memset(out->tau_l_hat, 0, sizeof(out->tau_l_hat));
    out->internal_force_target = out->internal_force = NAN;
    out->status = 0;
  }
  out->qp_status[0] = out->qp_status[1] = out->qp_status[2] = 0;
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
