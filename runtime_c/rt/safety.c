/*
 * safety.c: checks, the safe-hold state machine and the command filter (see safety.h).
 */
#include "safety.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "atomic.h"
#include "protocol.h"

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
static int finite(double v) { return v == v && v <= 1e308 && v >= -1e308; }

unsigned long rt_safety_size(void) { return (unsigned long)sizeof(RtSafety); }
int rt_safety_state(const RtSafety* s) { return s->state; }
int rt_safety_reason(const RtSafety* s) { return s->reason; }
int rt_safety_channel(const RtSafety* s) { return s->channel; }

void rt_safety_init(RtSafety* s, const RtConfig* c) {
  memset(s, 0, sizeof(*s));
  memcpy(s->q_min, c->q_min, sizeof(s->q_min));
  memcpy(s->q_max, c->q_max, sizeof(s->q_max));
  memcpy(s->v_max, c->v_max, sizeof(s->v_max));
  s->dt = CTL_DT;
  s->q_margin = c->q_margin;
  s->dq_max = c->dq_max;
  s->tau_max = c->tau_max;
  s->force_max = c->force_max;
  s->moment_max = c->moment_max;
  s->q_rate_margin = c->q_rate_margin;
  s->dq_rate_tol = c->dq_rate_tol;
  s->stale_cycles = c->stale_cycles;
  s->frozen_cycles = c->frozen_cycles;
  s->qp_fail_cycles = c->qp_fail_cycles;
  s->link_window = c->link_window < RT_LINK_WINDOW_MAX ? c->link_window : RT_LINK_WINDOW_MAX;
  s->link_loss_max = c->link_loss_max;
  s->hold_cycles = (int)floor(c->hold_s / CTL_DT + 0.5);
  s->stop_cycles = c->stop_cycles;
  s->state = RT_STARTUP;
  s->channel = -1;
}

void rt_safety_begin_cycle(RtSafety* s, unsigned long long cycle) { s->cycle = cycle; }

static void transition(RtSafety* s, int to, int reason, int channel, double value) {
  int n = s->n_transitions;
  if (n < RT_MAX_TRANSITIONS) {
    RtTransition* t = &s->transitions[n];
    t->cycle = s->cycle;
    t->from = s->state;
    t->to = to;
    t->reason = reason;
    t->channel = channel;
    t->value = value;
    RT_STORE_RELEASE(&s->n_transitions, n + 1);
  }
  s->state = to;
}

void rt_safety_trip(RtSafety* s, int reason, int channel, double value) {
  if (s->state == RT_RUN) {
    s->reason = reason, s->channel = channel, s->value = value;
    transition(s, RT_HOLD, reason, channel, value);
  } else if (s->state == RT_STARTUP) {
    s->reason = reason, s->channel = channel, s->value = value;
    transition(s, RT_STOPPED, reason, channel, value);
  }
}

static void flatten(const CtlInput* in, double* u) { CTL_INPUT_TO_U(in, u); }

/* The index of the first non-finite value, or -1. */
static int first_not_finite(const double* u) {
  int i;
  for (i = 0; i < CTL_NU; ++i)
    if (!finite(u[i])) return i;
  return -1;
}

/* The first sensor value outside its plausible range, or -1 (the operator's request and its
   poses are the controller's to check: a bad one holds it with INPUT_OUT_OF_RANGE). */
static int first_out_of_range(const RtSafety* s, const double* u) {
  int i;
  for (i = 0; i < CTL_U_WRENCH + 12; ++i) {
    double lo, hi;
    if (i < CTL_U_DQ) {
      lo = ctl_q_min[i] - s->q_margin, hi = ctl_q_max[i] + s->q_margin;
    } else if (i < CTL_U_TAU) {
      lo = -s->dq_max, hi = s->dq_max;
    } else if (i < CTL_U_WRENCH) {
      lo = -s->tau_max, hi = s->tau_max;
    } else {
      double m = (i - CTL_U_WRENCH) % 6 < 3 ? s->force_max : s->moment_max;
      lo = -m, hi = m;
    }
    if (u[i] < lo || u[i] > hi) return i;
  }
  return -1;
}

/* The time between the last state checked and this one [s]: the robot's clock, but no more than
   the seqs say (one per period), so a clock that jumps ahead does not widen the rate check. */
static double since_prev(const RtSafety* s, const RtState* st) {
  const double by_seq = (double)(uint32_t)(st->seq - s->prev_seq) * s->dt;
  const double by_clock = st->t_sample_ns > s->prev_t_ns ? (double)(st->t_sample_ns - s->prev_t_ns) * 1e-9 : by_seq;
  const double t = by_clock < by_seq ? by_clock : by_seq;
  return t > 0.0 ? t : s->dt;
}

/* Whether the joints moved plausibly since the last state that passed: each at most
   q_rate_margin times the robot's velocity limit, and its dq within dq_rate_tol (per period
   between them: the difference averages over the gap) of the velocity that motion implies.
   A reading that jumps inside the limits passes the range check but not this one. Trips and
   returns 0 if not. */
static int check_rate(RtSafety* s, const RtState* st, const double* u) {
  const double t = since_prev(s, st), periods = t / s->dt > 1.0 ? t / s->dt : 1.0;
  int j;
  if (!s->have_prev) return 1;
  for (j = 0; j < CTL_N; ++j) {
    const double moved = u[CTL_U_Q + j] - s->prev_u[CTL_U_Q + j], v = moved / t;
    if (s->q_rate_margin > 0.0 && fabs(moved) > s->q_rate_margin * ctl_v_max[j] * t) {
      rt_safety_trip(s, RT_REASON_SENSOR_RATE, CTL_U_Q + j, v);
      return 0;
    }
    if (s->dq_rate_tol > 0.0 && fabs(u[CTL_U_DQ + j] - v) > s->dq_rate_tol * periods) {
      rt_safety_trip(s, RT_REASON_SENSOR_RATE, CTL_U_DQ + j, v);
      return 0;
    }
  }
  return 1;
}

/* Counts the sensor groups repeating bit for bit: joint state, left F/T, right F/T. Trips and
   returns 0 after frozen_cycles repeats of one. */
static int check_frozen(RtSafety* s, const double* u) {
  static const int group_start[3] = {0, CTL_U_WRENCH, CTL_U_WRENCH + 6};
  static const int group_size[3] = {CTL_U_WRENCH, 6, 6};
  int g;
  if (s->frozen_cycles <= 0 || !s->have_prev) return 1;
  for (g = 0; g < 3; ++g) {
    const size_t bytes = sizeof(double) * (size_t)group_size[g];
    if (memcmp(u + group_start[g], s->prev_u + group_start[g], bytes) != 0) {
      s->frozen_count[g] = 0;
    } else if (++s->frozen_count[g] >= s->frozen_cycles) {
      rt_safety_trip(s, RT_REASON_SENSOR_FROZEN, group_start[g], (double)s->frozen_count[g]);
      return 0;
    }
  }
  return 1;
}

/* This state passed: the reference of the next rate and frozen checks; in STARTUP also the pose
   a stop would command. */
static void keep(RtSafety* s, const RtState* st, const double* u) {
  int j;
  memcpy(s->prev_u, u, sizeof(s->prev_u));
  s->prev_seq = st->seq;
  s->prev_t_ns = st->t_sample_ns;
  s->have_prev = 1;
  s->stale_count = 0;
  if (s->state != RT_STARTUP) return;
  for (j = 0; j < CTL_N; ++j) s->q_last[j] = clampd(u[CTL_U_Q + j], s->q_min[j], s->q_max[j]);
  s->have_last = 1;
}

int rt_safety_check_input(RtSafety* s, const RtState* st) {
  double u[CTL_NU];
  int i;
  if (s->state != RT_RUN && s->state != RT_STARTUP) return 0;
  flatten(&st->in, u);
  if ((i = first_not_finite(u)) >= 0) {
    rt_safety_trip(s, RT_REASON_SENSOR_NOT_FINITE, i, u[i]);
    return 0;
  }
  if ((i = first_out_of_range(s, u)) >= 0) {
    rt_safety_trip(s, RT_REASON_SENSOR_OUT_OF_RANGE, i, u[i]);
    return 0;
  }
  if (!check_rate(s, st, u)) return 0;
  if (!(st->robot_flags & RT_FLAG_SERVOS_ENABLED)) {
    /* STARTUP waits for the servos (a robot streams before it enables them), without counting
       its sensors at rest as frozen; RUN holds: the robot no longer follows the commands */
    if (s->state == RT_RUN) rt_safety_trip(s, RT_REASON_SERVOS_DISABLED, -1, (double)st->robot_flags);
    memset(s->frozen_count, 0, sizeof(s->frozen_count));
    if (s->state == RT_STARTUP) keep(s, st, u);
    return 0;
  }
  if (!check_frozen(s, u)) return 0;
  keep(s, st, u);
  if (s->state == RT_STARTUP) transition(s, RT_RUN, RT_REASON_NONE, -1, 0.0);
  return 1;
}

void rt_safety_no_input(RtSafety* s) {
  if (s->state != RT_RUN) return;
  s->stale_total++;
  if (++s->stale_count >= s->stale_cycles)
    rt_safety_trip(s, RT_REASON_NO_FRESH_STATE, -1, (double)s->stale_count);
}

void rt_safety_link(RtSafety* s, int missing) {
  if (s->state != RT_RUN) return;
  if (missing > 65535) missing = 65535;
  s->link_sum += missing - s->link_missing[s->link_pos];
  s->link_missing[s->link_pos] = (unsigned short)missing;
  s->link_pos = (s->link_pos + 1) % s->link_window;
  if (s->link_loss_max > 0 && s->link_sum > s->link_loss_max)
    rt_safety_trip(s, RT_REASON_LINK_LOSS, -1, (double)s->link_sum);
}

void rt_safety_check_output(RtSafety* s, const CtlOutput* out) {
  int k, failed = 0;
  if (s->state != RT_RUN) return;
  if (out->status == CTL_INPUT_NOT_FINITE || out->status == CTL_INPUT_OUT_OF_RANGE) {
    rt_safety_trip(s, RT_REASON_CONTROLLER_INPUT, out->bad_input_index, (double)out->status);
    return;
  }
  if (out->status == CTL_PARAM_OUT_OF_RANGE) {
    rt_safety_trip(s, RT_REASON_CONTROLLER_PARAM, out->bad_param_index, (double)out->status);
    return;
  }
  if (out->status == CTL_OUTPUT_NOT_FINITE) {
    rt_safety_trip(s, RT_REASON_OUTPUT_NOT_FINITE, -1, (double)out->status);
    return;
  }
  if (out->status == CTL_LEVEL1_FAILED || out->status == CTL_NOT_INITIALIZED) {
    rt_safety_trip(s, RT_REASON_LEVEL1_FAILED, -1, (double)out->status);
    return;
  }
  if (out->status == CTL_OBJECT_LOST) {
    /* The controller's command of the loss tick restarts from the measured pose (no squeeze): the
       hold goes there. The last running command carries the servos' lead under the squeeze and
       would close the plates on each other by it. */
    rt_safety_trip(s, RT_REASON_OBJECT_LOST, -1, (double)out->status);
    for (k = 0; k < CTL_N; ++k) s->q_hold[k] = finite(out->q_cmd[k]) ? out->q_cmd[k] : s->q_last[k];
    s->have_hold = 1;
    return;
  }
  for (k = 0; k < CTL_N; ++k) {
    if (!finite(out->q_cmd[k])) {
      rt_safety_trip(s, RT_REASON_OUTPUT_NOT_FINITE, k, out->q_cmd[k]);
      return;
    }
    if (!finite(out->dq_cmd[k])) {
      rt_safety_trip(s, RT_REASON_OUTPUT_NOT_FINITE, CTL_N + k, out->dq_cmd[k]);
      return;
    }
  }
  /* Once the grasp is established an infeasible friction QP has the controller's answer (the
     plates' most, normal_force_max, status FRICTION_QP_INFEASIBLE): not a failure; if the object
     then goes, OBJECT_LOST says so. Before it (plates not facing an object) it is one. */
  for (k = 0; k < CTL_NQP; ++k)
    if (out->qp_status[k] != CTL_QP_STATUS_SOLVED && out->qp_status[k] != CTL_QP_STATUS_SKIPPED &&
        !(k == CTL_QP_FRICTION_ID && out->qp_status[k] == CTL_QP_STATUS_INFEASIBLE && out->y[CTL_Y_GRASP_ARMED] > 0.5))
      failed = 1;
  if (!failed) {
    s->qp_fail_count = 0;
    return;
  }
  s->qp_fail_total++;
  if (++s->qp_fail_count >= s->qp_fail_cycles)
    rt_safety_trip(s, RT_REASON_QP_FAILURES, -1, (double)s->qp_fail_count);
}

/* STOPPED before any state passed the checks: no pose is known, so none is made up. */
static void brake(RtSafety* s, RtSafeCommand* cmd) {
  int k;
  cmd->mode = RT_MODE_BRAKE;
  for (k = 0; k < CTL_N; ++k) cmd->q_cmd[k] = cmd->dq_cmd[k] = NAN;
  s->stop_count++;
}

void rt_safety_command(RtSafety* s, const CtlOutput* out, RtSafeCommand* cmd) {
  int k;
  const int run = s->state == RT_RUN && out != 0;
  if (!s->have_last) {
    brake(s, cmd);
    return;
  }
  cmd->mode = s->state == RT_HOLD ? RT_MODE_HOLD : (s->state == RT_STOPPED ? RT_MODE_STOP : RT_MODE_RUN);
  for (k = 0; k < CTL_N; ++k) {
    const double step = s->v_max[k] * s->dt;
    double q = run ? out->q_cmd[k] : (s->have_hold ? s->q_hold[k] : s->q_last[k]);
    double dq = run ? out->dq_cmd[k] : 0.0;
    double qc, qr, dqc;
    if (!finite(q)) q = s->q_last[k];
    if (!finite(dq)) dq = 0.0;
    qc = clampd(q, s->q_min[k], s->q_max[k]);
    qr = clampd(qc, s->q_last[k] - step, s->q_last[k] + step);
    dqc = clampd(dq, -s->v_max[k], s->v_max[k]);
    s->clamped_q += qc != q;
    s->rate_limited += qr != qc;
    s->clamped_dq += dqc != dq;
    cmd->q_cmd[k] = qr;
    cmd->dq_cmd[k] = dqc;
    s->q_last[k] = qr;
  }
  if (s->state == RT_HOLD && ++s->hold_count >= s->hold_cycles)
    transition(s, RT_STOPPED, s->reason, s->channel, s->value);
  else if (s->state == RT_STOPPED && cmd->mode == RT_MODE_STOP)
    s->stop_count++;
}

int rt_safety_done(const RtSafety* s) { return s->state == RT_STOPPED && s->stop_count >= s->stop_cycles; }

const char* rt_safety_state_name(int state) {
  static const char* const names[RT_STATE_COUNT] = RT_SAFETY_STATE_NAMES;
  return state >= 0 && state < RT_STATE_COUNT ? names[state] : "unknown";
}

const char* rt_safety_reason_name(int r) {
  static const char* const names[RT_REASON_COUNT] = RT_REASON_NAMES;
  return r >= 0 && r < RT_REASON_COUNT ? names[r] : "unknown";
}

const char* rt_safety_reason_message(int r) {
  static const char* const msgs[RT_REASON_COUNT] = RT_REASON_MESSAGES;
  return r >= 0 && r < RT_REASON_COUNT ? msgs[r] : "unknown";
}

void rt_input_channel_name(int i, char* buf, unsigned long n) {
  static const char* const axes[6] = {"fx", "fy", "fz", "mx", "my", "mz"};
  const int half = CTL_N / 2;
  if (i < 0 || i >= CTL_NU) {
    snprintf(buf, n, "-");
  } else if (i < CTL_U_WRENCH) {
    static const char* const what[3] = {"q", "dq", "tau"};
    const int j = i % CTL_N;
    snprintf(buf, n, "%s[%d] (%s_j%d)", what[i / CTL_N], j, j < half ? "left" : "right", j % half + 1);
  } else {
    const int j = (i - CTL_U_WRENCH) / 6, k = (i - CTL_U_WRENCH) % 6;
    snprintf(buf, n, "wrench[%d][%d] (%s F/T %s)", j, k, j ? "right" : "left", axes[k]);
  }
}

void rt_safety_describe(const RtSafety* s, int k, char* buf, unsigned long n) {
  static const char* const groups[3] = {"joint state", "left F/T", "right F/T"};
  const RtTransition* t = &s->transitions[k];
  char ch[64], what[200];
  int len = snprintf(buf, n, "cycle %llu: %s -> %s", t->cycle, rt_safety_state_name(t->from),
                     rt_safety_state_name(t->to));
  if (t->reason == RT_REASON_NONE || len < 0 || (unsigned long)len >= n) return;
  rt_input_channel_name(t->channel, ch, sizeof(ch));
  switch (t->reason) {
    case RT_REASON_SENSOR_NOT_FINITE:
    case RT_REASON_SENSOR_OUT_OF_RANGE: snprintf(what, sizeof(what), "%s = %.17g", ch, t->value); break;
    case RT_REASON_SENSOR_FROZEN:
      snprintf(what, sizeof(what), "%s unchanged for %.0f cycles",
               groups[t->channel == CTL_U_WRENCH ? 1 : (t->channel > CTL_U_WRENCH ? 2 : 0)], t->value);
      break;
    case RT_REASON_CONTROLLER_INPUT:
    case RT_REASON_LEVEL1_FAILED:
      snprintf(what, sizeof(what), "ctl_step: %s%s%s", ctl_status_message((int)t->value), t->channel >= 0 ? ", " : "",
               t->channel >= 0 ? ch : "");
      break;
    case RT_REASON_QP_FAILURES:
    case RT_REASON_NO_FRESH_STATE: snprintf(what, sizeof(what), "%.0f cycles", t->value); break;
    case RT_REASON_SENSOR_RATE:
      if (t->channel < CTL_U_DQ)
        snprintf(what, sizeof(what), "%s moved at %.6g rad/s since the last state (limit: q_rate_margin %g x %g rad/s)",
                 ch, t->value, s->q_rate_margin, ctl_v_max[t->channel]);
      else
        snprintf(what, sizeof(what), "%s differs by more than dq_rate_tol = %g rad/s from q's change (%.6g rad/s)", ch,
                 s->dq_rate_tol, t->value);
      break;
    case RT_REASON_SERVOS_DISABLED: snprintf(what, sizeof(what), "robot_flags = 0x%x", (unsigned)t->value); break;
    case RT_REASON_LINK_LOSS:
      snprintf(what, sizeof(what), "%.0f states missing in the last %d cycles", t->value, s->link_window);
      break;
    case RT_REASON_OUTPUT_NOT_FINITE:
      snprintf(what, sizeof(what), "%s[%d] = %.17g", t->channel < CTL_N ? "q_cmd" : "dq_cmd", t->channel % CTL_N,
               t->value);
      break;
    default: what[0] = 0; break;
  }
  snprintf(buf + len, n - (unsigned long)len, ": %s (%s)%s%s", rt_safety_reason_message(t->reason),
           rt_safety_reason_name(t->reason), what[0] ? ": " : "", what);
}
