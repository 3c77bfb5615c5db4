/*
 * main.c: ctl_runtime, the 1 kHz controller process for the robot PC.
 *
 *   ctl_runtime [--check] [--set FIELD=VALUE]... CONFIG
 *   ctl_runtime --print-config [CONFIG]
 *
 * Each cycle: sleep to the next absolute deadline (clock_nanosleep, TIMER_ABSTIME); take the
 * newest robot state (deadline mode: what has arrived, waiting at most rx_wait_us; lockstep
 * mode: wait for it, up to lockstep_wait_ms); check it; ctl_step; check its output; filter the
 * command (limits, rate) and send it; queue a log record. The safety layer (safety.h) decides
 * what is commanded when anything goes wrong; SIGINT/SIGTERM lead into its safe hold too. The
 * operator's requests (operator.h, operator_port) are taken every cycle and while waiting for a
 * state, and go into the input of the next tick.
 *
 * Exit codes: 0 the run ended by duration_s or a signal; 2 bad configuration or arguments (an
 * unwritable stats_json or log_csv included); 3 a fault tripped the safe hold; 4 no robot (socket
 * or start-up timeout); 5 the run ended cleanly but stats_json could not be written.
 */
#if defined(__linux__)
#define _GNU_SOURCE
#else
#define _POSIX_C_SOURCE 200809L
#endif
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "config.h"
#include "ctl.h"
#include "log_ring.h"
#include "operator.h"
#include "protocol.h"
#include "safety.h"
#include "timing.h"
#include "udp_io.h"

/* Large state lives here, not on the stack (and is locked with the rest by mlockall). */
static RtConfig cfg;
static CtlState ctl;
static CtlOutput out, last_out;
static RtSafety safety;
static RtRx rx;
static RtUdp udp;
static RtLog rt_log;
static RtOperator op;
static unsigned long long ctl_ticks; /* ctl_step calls so far */
static RtHist h_period, h_latency, h_rx_wait, h_compute, h_step;

static volatile sig_atomic_t got_signal = 0;
static void on_signal(int sig) { got_signal = sig; }

typedef struct {
  char mlock[160], sched[200], cpu[160];
  unsigned long long overruns, missed_deadlines, superseded, hello_sent;
  unsigned long long status_count[CTL_STATUS_COUNT];
  double wall_s;
} RunInfo;
static RunInfo info;

static void usage(FILE* f) {
  fprintf(f,
          "usage: ctl_runtime [--check] [--set FIELD=VALUE]... CONFIG\n"
          "       ctl_runtime --print-config [CONFIG]\n"
          "  --check         validate the configuration and exit (0: valid, 2: the error names file, line, field)\n"
          "  --set F=V       override a field of CONFIG (same syntax as a line of the file)\n"
          "  --print-config  write every field with its value and documentation\n");
}

static void prefault_stack(void) {
  volatile char buf[256 * 1024];
  size_t k;
  for (k = 0; k < sizeof(buf); k += 4096) buf[k] = 0;
}

static void setup_realtime(void) {
  if (cfg.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) snprintf(info.mlock, sizeof(info.mlock), "locked");
    else {
      snprintf(info.mlock, sizeof(info.mlock), "not locked (mlockall: %s)", strerror(errno));
      fprintf(stderr, "ctl_runtime: warning: memory %s: page faults may delay cycles\n", info.mlock);
    }
  } else {
    snprintf(info.mlock, sizeof(info.mlock), "not locked (lock_memory = 0)");
  }
  prefault_stack();
  snprintf(info.cpu, sizeof(info.cpu), "any");
  if (cfg.cpu >= 0) {
#if defined(__linux__)
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cfg.cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) == 0) snprintf(info.cpu, sizeof(info.cpu), "%d", cfg.cpu);
    else {
      snprintf(info.cpu, sizeof(info.cpu), "any (pinning to %d failed: %s)", cfg.cpu, strerror(errno));
      fprintf(stderr, "ctl_runtime: warning: CPU %s\n", info.cpu);
    }
#else
    snprintf(info.cpu, sizeof(info.cpu), "any (CPU pinning is not available on this system)");
    fprintf(stderr, "ctl_runtime: warning: %s\n", info.cpu);
#endif
  }
  if (cfg.rt_priority > 0) {
    struct sched_param sp;
    memset(&sp, 0, sizeof(sp));
    sp.sched_priority = cfg.rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      snprintf(info.sched, sizeof(info.sched), "SCHED_FIFO %d", cfg.rt_priority);
    } else {
      snprintf(info.sched, sizeof(info.sched), "SCHED_OTHER (SCHED_FIFO %d refused: %s)", cfg.rt_priority,
               strerror(errno));
      fprintf(stderr,
              "ctl_runtime: warning: no real-time scheduling (%s); running anyway, timing will suffer "
              "(grant CAP_SYS_NICE / rtprio, or set rt_priority = 0 to silence this)\n",
              info.sched);
    }
  } else {
    snprintf(info.sched, sizeof(info.sched), "SCHED_OTHER (rt_priority = 0)");
  }
}

/* Takes every datagram waiting (at most 64); returns 1 if a fresh state was accepted. */
static int drain(int fresh) {
  static uint8_t buf[RT_MAX_PACKET];
  int k;
  for (k = 0; k < 64; ++k) {
    const long n = rt_udp_recv(&udp, buf, sizeof(buf));
    if (n <= 0) break;
    if (rt_rx_feed(&rx, buf, (size_t)n) == RT_RX_ACCEPTED) {
      if (fresh) info.superseded++;
      fresh = 1;
    }
  }
  return fresh;
}

/* What the operator is told: the last tick's controller output, the safety state now. */
static void op_view(RtOpView* v, const CtlOutput* o, unsigned long long tick) {
  v->grasp_mode = o->mode;
  v->grasp_status = o->mode_status;
  v->mode_answer = o->mode_answer;
  v->ctl_status = o->status;
  v->safety_state = safety.state;
  v->safety_reason = safety.reason;
  v->state_seq = rx.have_last ? rx.last.seq : 0;
  v->t_state_ns = rx.have_last ? rx.last.t_sample_ns : 0;
  v->tick = tick;
}

/* The operator's requests waiting now (answered at once; the next tick takes a queued one). */
static void poll_operator(void) {
  RtOpView v;
  op_view(&v, &last_out, ctl_ticks);
  rt_op_poll(&op, &v);
}

/* Waits for a fresh state until the time until_ns, taking operator requests meanwhile (a
   lock-step robot that is the operator too sends its request before the state of its tick). */
static int wait_state(int64_t until_ns) {
  const int fds[2] = {udp.fd, op.fd};
  int k, fresh = 0;
  for (k = 0; k < 10000 && !fresh; ++k) { /* bounded in count; in time by until_ns */
    const int ready = rt_wait_fds(fds, 2, until_ns);
    if (!ready) {
      if (rt_now_ns() >= until_ns || got_signal) break;
      continue;
    }
    if (ready & 2) poll_operator();
    if (ready & 1) fresh = drain(0);
  }
  return fresh;
}

static void send_command(const RtSafeCommand* c, int stepped, uint32_t* tx_seq) {
  static RtCommand cmd;
  static uint8_t buf[RT_COMMAND_SIZE];
  const CtlOutput* o = stepped ? &out : &last_out;
  cmd.seq = (*tx_seq)++;
  cmd.state_seq = rx.have_last ? rx.last.seq : 0;
  cmd.t_state_ns = rx.have_last ? rx.last.t_sample_ns : 0;
  cmd.mode = (uint32_t)c->mode;
  cmd.safety_reason = (uint32_t)safety.reason;
  cmd.ctl_status = o->status;
  memcpy(cmd.q_cmd, c->q_cmd, sizeof(cmd.q_cmd));
  memcpy(cmd.dq_cmd, c->dq_cmd, sizeof(cmd.dq_cmd));
  memcpy(cmd.tau_l_hat, o->tau_l_hat, sizeof(cmd.tau_l_hat));
  cmd.internal_force_target = o->internal_force_target;
  cmd.internal_force = o->internal_force;
  cmd.grasp_mode = (uint32_t)o->mode;
  cmd.grasp_status = (uint32_t)o->mode_status;
  cmd.t_send_ns = (uint64_t)rt_now_ns();
  rt_udp_send(&udp, buf, rt_encode_command(&cmd, buf));
}

static void log_cycle(unsigned long long cycle, int stepped, const RtSafeCommand* c, int64_t latency, int64_t compute) {
  static RtLogRecord r;
  const CtlInput* in = &rx.last.in;
  const CtlOutput* o = stepped ? &out : &last_out;
  r.cycle = cycle;
  r.t = in->t;
  r.seq = rx.last.seq;
  r.fresh = stepped;
  r.state = safety.state;
  r.mode = c->mode;
  r.ctl_status = o->status;
  r.grasp_mode = o->mode;
  r.grasp_status = o->mode_status;
  r.mode_request = stepped ? in->mode_request : 0;
  memcpy(r.q, in->q, sizeof(r.q));
  memcpy(r.dq, in->dq, sizeof(r.dq));
  memcpy(r.tau, in->tau, sizeof(r.tau));
  memcpy(r.wrench, &in->wrench[0][0], sizeof(r.wrench));
  memcpy(r.q_cmd, c->q_cmd, sizeof(r.q_cmd));
  memcpy(r.dq_cmd, c->dq_cmd, sizeof(r.dq_cmd));
  r.internal_force_target = o->internal_force_target;
  r.internal_force = o->internal_force;
  r.mu_estimate = o->mu_estimate;
  r.mu_confidence = o->mu_confidence;
  r.latency_ns = latency;
  r.compute_ns = compute;
  rt_log_push(&rt_log, &r);
}

/* The loop; returns when the safety layer is done (or start-up failed). */
/* The loop's own state from cycle to cycle (the rest is file scope: cfg, ctl, safety, rx, ...). */
typedef struct {
  int64_t period, t_start, startup_until;
  int64_t next, last_wake, t_run; /* the cycle's deadline, the last wake-up, RUN's start (deadline mode) */
  unsigned long long steps, steps_limit;
  uint32_t tx_seq;
  int signalled;
} Loop;

/* Sleeps to the cycle's deadline; the wake-up time (its latency and period go to the histograms). */
static int64_t sleep_to_deadline(Loop* L) {
  struct timespec ts;
  int64_t wake;
  rt_ns_to_timespec(L->next, &ts);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, 0) == EINTR && rt_now_ns() < L->next && !got_signal) {
  }
  wake = rt_now_ns();
  rt_hist_add(&h_latency, wake - L->next);
  if (L->last_wake) rt_hist_add(&h_period, wake - L->last_wake);
  L->last_wake = wake;
  return wake;
}

/* A signal's first cycle: hold (the safety layer stops after it); 1 when nothing was commanded
   yet, so there is nothing to hold and the loop ends at once. */
static int take_signal(Loop* L) {
  if (!got_signal || L->signalled) return 0;
  L->signalled = 1;
  if (safety.state == RT_STARTUP) {
    safety.reason = RT_REASON_SIGNAL;
    return 1;
  }
  rt_safety_trip(&safety, RT_REASON_SIGNAL, -1, (double)got_signal);
  return 0;
}

/* Whether a fresh state came this cycle: the socket drained, the operator polled, and in RUN a
   bounded wait for the state (lock-step: lockstep_wait_ms; else rx_wait_us). */
static int receive(int64_t wake) {
  int fresh = drain(0);
  poll_operator();
  if (!fresh && safety.state == RT_RUN) {
    if (cfg.sync == RT_SYNC_LOCKSTEP) fresh = wait_state(wake + (int64_t)cfg.lockstep_wait_ms * 1000000LL);
    else if (cfg.rx_wait_us > 0) fresh = wait_state(wake + (int64_t)cfg.rx_wait_us * 1000LL);
  }
  return fresh;
}

/* The safety checks of this cycle's input and link, then in RUN with a good fresh state one
   ctl_step; 1 when it stepped and its output passed the output checks (else the cycle holds). */
static int check_and_step(Loop* L, int fresh, unsigned long long lost_before) {
  int ok = 0;
  if (fresh) ok = rt_safety_check_input(&safety, &rx.last);
  else rt_safety_no_input(&safety);
  /* the link monitor counts the seqs that left the reorder window unseen this cycle */
  if (safety.state == RT_RUN) rt_safety_link(&safety, (int)(rx.lost - lost_before));
  if (safety.state != RT_RUN || !fresh || !ok) return 0;
  {
    int64_t t0;
    rt_op_apply(&op, &rx.last.in); /* the queued request, for this tick only */
    t0 = rt_now_ns();
    ctl_step(&ctl, &cfg.params, &rx.last.in, &out);
    ++ctl_ticks;
    rt_hist_add(&h_step, rt_now_ns() - t0);
  }
  info.status_count[out.status >= 0 && out.status < CTL_STATUS_COUNT ? out.status : CTL_NOT_INITIALIZED]++;
  if (cfg.sync == RT_SYNC_LOCKSTEP) ++L->steps;
  rt_safety_check_output(&safety, &out);
  return safety.state == RT_RUN; /* tripped on this output: hold instead */
}

/* STARTUP: a HELLO every 10 cycles until the first good state (1: no command this cycle), or the
   trip when startup_timeout_s passes (servos still disabled, or no state at all). */
static int startup(Loop* L, int64_t wake, unsigned long long cycle) {
  if (safety.state != RT_STARTUP) return 0;
  if (wake >= L->startup_until && safety.have_last) /* states came, the servos stayed disabled */
    rt_safety_trip(&safety, RT_REASON_SERVOS_DISABLED, -1, (double)rx.last.robot_flags);
  else if (wake >= L->startup_until)
    rt_safety_trip(&safety, RT_REASON_STARTUP_TIMEOUT, -1, cfg.startup_timeout_s);
  else {
    if (cycle % 10 == 0) {
      uint8_t hello[RT_HELLO_SIZE];
      rt_udp_send(&udp, hello, rt_encode_hello(L->tx_seq++, (uint64_t)rt_now_ns(), hello));
      info.hello_sent++;
    }
    return 1;
  }
  return 0;
}

/* The cycle's COMMAND (the step's, or the safety layer's hold / stop), the duration limit, the
   operator's view of the tick and the cycle's log line. */
static void command(Loop* L, unsigned long long cycle, int stepped, int64_t wake, int64_t t_have) {
  RtSafeCommand c;
  int64_t t_sent;
  if (cfg.sync == RT_SYNC_DEADLINE && safety.state == RT_RUN) { /* deadline mode: periods since the start */
    if (!L->t_run) L->t_run = wake;
    L->steps = (unsigned long long)((wake - L->t_run) / L->period) + 1;
  }
  rt_safety_command(&safety, stepped ? &out : 0, &c);
  send_command(&c, stepped, &L->tx_seq);
  if (stepped) memcpy(&last_out, &out, sizeof(out));
  t_sent = rt_now_ns();
  if (stepped) rt_hist_add(&h_compute, t_sent - t_have);
  if (L->steps_limit && L->steps >= L->steps_limit) rt_safety_trip(&safety, RT_REASON_DURATION, -1, cfg.duration_s);
  if (stepped) {
    RtOpView v;
    op_view(&v, &out, ctl_ticks - 1);
    rt_op_after_tick(&op, &v);
  }
  if (cfg.log_csv[0] != 0 && cycle % (unsigned long long)cfg.log_every == 0)
    log_cycle(cycle, stepped, &c, wake - L->next, stepped ? t_sent - t_have : 0);
}

/* The next deadline; a cycle that ran past it skips the deadlines already gone (an overrun). */
static void advance_deadline(Loop* L) {
  const int64_t now = rt_now_ns();
  L->next += L->period;
  if (now >= L->next) {
    const int64_t behind = (now - L->next) / L->period + 1;
    info.overruns++;
    info.missed_deadlines += (unsigned long long)(behind - 1);
    L->next += behind * L->period;
  }
}

/* The 1 kHz loop: per cycle sleep, receive, check and step, command, until the safety layer is done. */
static void run(void) {
  Loop L;
  unsigned long long cycle;
  memset(&L, 0, sizeof(L));
  L.period = (int64_t)llround(CTL_DT * 1e9);
  L.steps_limit = cfg.duration_s > 0 ? (unsigned long long)llround(cfg.duration_s / CTL_DT) : 0;
  L.t_start = rt_now_ns();
  L.startup_until = L.t_start + (int64_t)llround(cfg.startup_timeout_s * 1e9);
  L.next = L.t_start + L.period;
  L.tx_seq = 1;

  for (cycle = 0;; ++cycle) {
    const unsigned long long lost_before = rx.lost;
    int64_t wake, t_have;
    int fresh, stepped;

    wake = sleep_to_deadline(&L);
    rt_safety_begin_cycle(&safety, cycle);
    if (take_signal(&L)) break;
    fresh = receive(wake);
    t_have = rt_now_ns();
    if (fresh) rt_hist_add(&h_rx_wait, t_have - wake);
    stepped = check_and_step(&L, fresh, lost_before);
    if (!startup(&L, wake, cycle)) {
      if (safety.reason == RT_REASON_STARTUP_TIMEOUT) break; /* nothing was ever commanded */
      command(&L, cycle, stepped, wake, t_have);
    }
    {
      RtOpView v;
      op_view(&v, &last_out, ctl_ticks);
      rt_op_end_cycle(&op, &v);
    }
    if (rt_safety_done(&safety)) break;
    advance_deadline(&L);
  }
  info.wall_s = (double)(rt_now_ns() - L.t_start) * 1e-9;
}

static void json_string(FILE* f, const char* s) {
  fputc('"', f);
  for (; *s; ++s) {
    if (*s == '"' || *s == '\\') fputc('\\', f);
    if ((unsigned char)*s >= 0x20) fputc(*s, f);
  }
  fputc('"', f);
}

static void json_number(FILE* f, double v) {
  if (isfinite(v)) fprintf(f, "%.17g", v);
  else fprintf(f, "null");
}

static void write_stats(FILE* f) {
  int k;
  char line[400];
  fprintf(f, "{\n  \"robot\": \"%s\", \"spec_hash\": \"%s\", \"sync\": \"%s\",\n", CTL_ROBOT_NAME, CTL_SPEC_HASH,
          cfg.sync == RT_SYNC_LOCKSTEP ? "lockstep" : "deadline");
  fprintf(f, "  \"cycles\": %llu, \"control_ticks\": %llu, \"wall_s\": %.6f,\n", (unsigned long long)safety.cycle + 1,
          (unsigned long long)h_step.count, info.wall_s);
  fprintf(f, "  \"realtime\": {\"memory\": ");
  json_string(f, info.mlock);
  fprintf(f, ", \"scheduler\": ");
  json_string(f, info.sched);
  fprintf(f, ", \"cpu\": ");
  json_string(f, info.cpu);
  fprintf(f, "},\n  \"timing\": {\n    \"overruns\": %llu, \"missed_deadlines\": %llu,\n    \"period\": ", info.overruns,
          info.missed_deadlines);
  rt_hist_json(&h_period, f);
  fprintf(f, ",\n    \"wakeup_latency\": ");
  rt_hist_json(&h_latency, f);
  fprintf(f, ",\n    \"rx_wait\": ");
  rt_hist_json(&h_rx_wait, f);
  fprintf(f, ",\n    \"compute\": ");
  rt_hist_json(&h_compute, f);
  fprintf(f, ",\n    \"ctl_step\": ");
  rt_hist_json(&h_step, f);
  fprintf(f, "\n  },\n  \"rx\": {");
  for (k = 0; k < RT_RX_RESULT_COUNT; ++k) fprintf(f, "\"%s\": %llu, ", rt_rx_result_name(k), rx.count[k]);
  fprintf(f, "\"malformed\": %llu, \"lost\": %llu, \"superseded\": %llu, \"datagrams\": %llu, \"foreign\": %llu, "
             "\"truncated\": %llu},\n",
          rt_rx_malformed(&rx), rt_rx_lost_final(&rx), info.superseded, udp.received, udp.foreign, udp.truncated);
  fprintf(f, "  \"tx\": {\"sent\": %llu, \"errors\": %llu, \"hello\": %llu},\n", udp.sent, udp.send_errors,
          info.hello_sent);
  rt_input_channel_name(safety.channel, line, sizeof(line));
  fprintf(f, "  \"safety\": {\"state\": \"%s\", \"reason\": \"%s\", \"message\": ", rt_safety_state_name(safety.state),
          rt_safety_reason_name(safety.reason));
  json_string(f, rt_safety_reason_message(safety.reason));
  fprintf(f, ", \"channel\": ");
  json_string(f, line);
  fprintf(f, ", \"value\": ");
  json_number(f, safety.value);
  fprintf(f, ",\n    \"clamped_q\": %llu, \"rate_limited\": %llu, \"clamped_dq\": %llu, \"stale_cycles\": %llu, "
             "\"qp_fail_ticks\": %llu, \"link_missing_in_window\": %d,\n    \"transitions\": [",
          safety.clamped_q, safety.rate_limited, safety.clamped_dq, safety.stale_total, safety.qp_fail_total,
          safety.link_sum);
  for (k = 0; k < safety.n_transitions; ++k) {
    const RtTransition* t = &safety.transitions[k];
    rt_safety_describe(&safety, k, line, sizeof(line));
    fprintf(f, "%s\n      {\"cycle\": %llu, \"from\": \"%s\", \"to\": \"%s\", \"reason\": \"%s\", \"text\": ",
            k ? "," : "", t->cycle, rt_safety_state_name(t->from), rt_safety_state_name(t->to),
            rt_safety_reason_name(t->reason));
    json_string(f, line);
    fprintf(f, "}");
  }
  fprintf(f, "]},\n  \"controller\": {\"status_counts\": {");
  for (k = 0; k < CTL_STATUS_COUNT; ++k) fprintf(f, "%s\"%d\": %llu", k ? ", " : "", k, info.status_count[k]);
  fprintf(f, "},\n    \"grasp_mode\": \"%s\", \"grasp_status\": \"%s\", \"mode_events_dropped\": %llu, \"mode_events\": [",
          rt_grasp_mode_name(last_out.mode), rt_mode_status_name(last_out.mode_status), op.events_dropped);
  for (k = 0; k < op.n_events; ++k) {
    const RtModeEvent* e = &op.events[k];
    rt_mode_event_describe(e, line, sizeof(line));
    fprintf(f, "%s\n      {\"tick\": %llu, \"from\": \"%s\", \"to\": \"%s\", \"status\": \"%s\", \"request\": \"%s\", "
               "\"text\": ",
            k ? "," : "", e->tick, rt_grasp_mode_name(e->from_mode), rt_grasp_mode_name(e->mode),
            rt_mode_status_name(e->status), rt_request_name(e->request));
    json_string(f, line);
    fprintf(f, "}");
  }
  fprintf(f, "]},\n  \"operator\": {\"port\": %d, \"datagrams\": %llu, \"foreign\": %llu, \"malformed\": %llu, "
             "\"truncated\": %llu, \"requests_applied\": %llu, \"send_errors\": %llu, \"replies\": {",
          cfg.operator_port, op.datagrams, op.foreign, op.malformed, op.truncated, op.requests_applied, op.send_errors);
  for (k = 1; k < RT_OP_RESULT_COUNT; ++k)
    fprintf(f, "%s\"%s\": %llu", k > 1 ? ", " : "", rt_op_result_name(k), op.results[k]);
  fprintf(f, "}, \"answers\": {");
  for (k = 0; k < CTL_MODE_STATUS_COUNT; ++k)
    fprintf(f, "%s\"%s\": %llu", k ? ", " : "", rt_mode_status_name(k), op.mode_status_count[k]);
  fprintf(f, "}},\n  \"log\": {\"path\": ");
  json_string(f, cfg.log_csv);
  fprintf(f, ", \"records\": %llu, \"dropped\": %llu}\n}\n", rt_log.written, rt_log.dropped);
}

static void print_summary(void) {
  fprintf(stderr, "ctl_runtime: %llu cycles, %llu control ticks in %.3f s; final state %s (%s)\n",
          (unsigned long long)safety.cycle + 1, (unsigned long long)h_step.count, info.wall_s,
          rt_safety_state_name(safety.state), rt_safety_reason_message(safety.reason));
  fprintf(stderr, "  period          ");
  rt_hist_line(&h_period, stderr);
  fprintf(stderr, "  wake-up latency ");
  rt_hist_line(&h_latency, stderr);
  fprintf(stderr, "  compute         ");
  rt_hist_line(&h_compute, stderr);
  fprintf(stderr, "  ctl_step        ");
  rt_hist_line(&h_step, stderr);
  fprintf(stderr, "  overruns %llu, missed deadlines %llu\n", info.overruns, info.missed_deadlines);
  fprintf(stderr, "  rx: %llu accepted, %llu malformed, %llu duplicate, %llu out of order, %llu stale, %llu lost, "
                  "%llu superseded, %llu foreign\n",
          rx.count[RT_RX_ACCEPTED], rt_rx_malformed(&rx), rx.count[RT_RX_DUPLICATE], rx.count[RT_RX_OUT_OF_ORDER],
          rx.count[RT_RX_STALE], rt_rx_lost_final(&rx), info.superseded, udp.foreign);
  if (cfg.operator_port) /* the socket is closed by now */
    fprintf(stderr, "  operator: %llu requests applied; replies %llu queued, %llu answered, %llu events, %llu not running, "
                    "%llu busy, %llu invalid; %llu malformed, %llu foreign\n",
            op.requests_applied, op.results[RT_OP_QUEUED], op.results[RT_OP_ANSWERED], op.results[RT_OP_EVENT],
            op.results[RT_OP_NOT_RUNNING], op.results[RT_OP_BUSY], op.results[RT_OP_INVALID], op.malformed, op.foreign);
  fprintf(stderr, "  grasp mode at the end %s (%s)\n", rt_grasp_mode_name(last_out.mode),
          rt_mode_status_name(last_out.mode_status));
  fprintf(stderr, "  safety: %llu q clamped, %llu rate-limited, %llu dq clamped; log: %llu records, %llu dropped\n",
          safety.clamped_q, safety.rate_limited, safety.clamped_dq, rt_log.written, rt_log.dropped);
}

/* Writes stats_json (if set); 0 if written (or not asked for), -1 with a message on stderr. */
static int save_stats(void) {
  FILE* f;
  int bad;
  if (!cfg.stats_json[0]) return 0;
  f = fopen(cfg.stats_json, "w");
  if (!f) {
    fprintf(stderr, "ctl_runtime: error: stats_json: cannot write %s: %s\n", cfg.stats_json, strerror(errno));
    return -1;
  }
  write_stats(f);
  bad = fflush(f) != 0 || ferror(f); /* a full disk shows here, not at fprintf */
  if (bad) fprintf(stderr, "ctl_runtime: error: stats_json: writing %s failed: %s\n", cfg.stats_json, strerror(errno));
  if (fclose(f) != 0 && !bad) {
    fprintf(stderr, "ctl_runtime: error: stats_json: writing %s failed: %s\n", cfg.stats_json, strerror(errno));
    bad = 1;
  }
  return bad ? -1 : 0;
}

/* 0 the run ended as asked (duration, signal); 4 no robot; 3 a fault. */
static int exit_code(void) {
  if (safety.reason == RT_REASON_DURATION || safety.reason == RT_REASON_SIGNAL) return 0;
  if (safety.reason == RT_REASON_STARTUP_TIMEOUT) return 4;
  return 3;
}

/* The command line's first pass: the flags and the config file (the --set values are taken in
   the second pass, over the file). -1 to go on, else the exit code. */
static int parse_args(int argc, char** argv, const char** path, int* check, int* print) {
  int k;
  for (k = 1; k < argc; ++k) {
    if (strcmp(argv[k], "--check") == 0) *check = 1;
    else if (strcmp(argv[k], "--print-config") == 0) *print = 1;
    else if (strcmp(argv[k], "--help") == 0 || strcmp(argv[k], "-h") == 0) {
      usage(stdout);
      return 0;
    } else if (strcmp(argv[k], "--set") == 0) {
      if (++k == argc) {
        usage(stderr);
        return 2;
      }
    } else if (argv[k][0] == '-') {
      fprintf(stderr, "ctl_runtime: unknown option %s\n", argv[k]);
      usage(stderr);
      return 2;
    } else if (*path) {
      fprintf(stderr, "ctl_runtime: one CONFIG only (got %s and %s)\n", *path, argv[k]);
      return 2;
    } else {
      *path = argv[k];
    }
  }
  if (!*path && !*print) {
    usage(stderr);
    return 2;
  }
  return -1;
}

/* The second pass: every --set FIELD=VALUE over the file's values. 0, or 2 with the error printed. */
static int apply_sets(int argc, char** argv) {
  char err[600];
  int k;
  for (k = 1; k < argc; ++k)
    if (strcmp(argv[k], "--set") == 0) {
      char field[128];
      const char* eq = strchr(argv[++k], '=');
      size_t n = eq ? (size_t)(eq - argv[k]) : 0;
      if (!eq || n >= sizeof(field)) {
        fprintf(stderr, "ctl_runtime: error: --set %s: expected FIELD=VALUE\n", argv[k]);
        return 2;
      }
      memcpy(field, argv[k], n);
      field[n] = 0;
      if (rt_config_set(&cfg, field, eq + 1, err, sizeof(err)) != 0) {
        fprintf(stderr, "ctl_runtime: error: --set: %s\n", err);
        return 2;
      }
    }
  return 0;
}

/* The config: defaults, the file, the --set values, validated; --print-config and --check end
   here. -1 to run, else the exit code. */
static int configure(int argc, char** argv) {
  const char* path = 0;
  int check = 0, print = 0, rc;
  char err[600];
  rt_config_defaults(&cfg);
  if ((rc = parse_args(argc, argv, &path, &check, &print)) >= 0) return rc;
  if (path && rt_config_load(&cfg, path, err, sizeof(err)) != 0) {
    fprintf(stderr, "ctl_runtime: error: %s\n", err);
    return 2;
  }
  if (apply_sets(argc, argv) != 0) return 2;
  if (rt_config_validate(&cfg, err, sizeof(err)) != 0) {
    fprintf(stderr, "ctl_runtime: error: %s\n", err);
    return 2;
  }
  if (print) {
    rt_config_write(&cfg, stdout);
    return 0;
  }
  if (rt_config_check_outputs(&cfg, err, sizeof(err)) != 0) { /* before the run, not after it */
    fprintf(stderr, "ctl_runtime: error: %s\n", err);
    return 2;
  }
  if (check) {
    printf("ctl_runtime: %s: valid (%s, spec %s, sync %s, network: %s)\n", path, CTL_ROBOT_NAME, CTL_SPEC_HASH,
           cfg.sync == RT_SYNC_LOCKSTEP ? "lockstep" : "deadline", rt_network_allowed());
    return 0;
  }
  return -1;
}

/* Everything the loop needs, before it starts: the signal handlers, the controller, the robot's
   and the operator's sockets, the histograms, the log thread, the real-time set-up. -1 when all
   is ready, else the exit code (what was opened is closed again). */
static int start(void) {
  struct sigaction sa;
  char err[600];
  int rc;
  memset(&sa, 0, sizeof(sa));
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, 0);
  sigaction(SIGTERM, &sa, 0);

  if ((rc = ctl_init(&ctl, &cfg.params)) != CTL_INIT_OK) {
    fprintf(stderr, "ctl_runtime: error: ctl_init failed (%d: %s)\n", rc, ctl_init_message(rc));
    return 2;
  }
  if (rt_udp_open(&udp, cfg.local_address, cfg.local_port, cfg.robot_address, cfg.robot_port, err, sizeof(err)) != 0) {
    fprintf(stderr, "ctl_runtime: error: robot link: %s\n", err);
    return 4;
  }
  if (rt_op_open(&op, cfg.local_address, cfg.operator_port, cfg.operator_address, err, sizeof(err)) != 0) {
    fprintf(stderr, "ctl_runtime: error: operator_port: %s\n", err);
    rt_udp_close(&udp);
    return 4;
  }
  rt_rx_init(&rx);
  rt_safety_init(&safety, &cfg);
  rt_hist_init(&h_period);
  rt_hist_init(&h_latency);
  rt_hist_init(&h_rx_wait);
  rt_hist_init(&h_compute);
  rt_hist_init(&h_step);
  if (rt_log_start(&rt_log, cfg.log_csv, &safety, &op) != 0) return 2;
  setup_realtime(); /* after the log thread started: it keeps normal scheduling */
  fprintf(stderr, "ctl_runtime: %s spec %s, %s:%d <-> robot %s:%d, sync %s, memory %s, %s\n", CTL_ROBOT_NAME,
          CTL_SPEC_HASH, cfg.local_address, rt_udp_local_port(&udp), cfg.robot_address, cfg.robot_port,
          cfg.sync == RT_SYNC_LOCKSTEP ? "lockstep" : "deadline", info.mlock, info.sched);
  if (op.fd >= 0)
    fprintf(stderr, "ctl_runtime: operator requests on %s:%d from %s\n", cfg.local_address, cfg.operator_port,
            cfg.operator_address);
  return -1;
}

/* After the loop: everything closed, the summary printed, the stats saved; the exit code. */
static int finish(void) {
  int rc;
  ctl_release(&ctl);
  rt_udp_close(&udp);
  rt_op_close(&op);
  rt_log_stop(&rt_log);
  print_summary();
  rc = exit_code();
  if (save_stats() != 0 && rc == 0) rc = 5; /* a clean run whose record is missing is not clean */
  return rc;
}

int main(int argc, char** argv) {
  int rc;
  if ((rc = configure(argc, argv)) >= 0) return rc;
  if ((rc = start()) >= 0) return rc;
  run();
  return finish();
}
