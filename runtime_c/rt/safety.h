/*
 * safety.h: the layer between ctl_step and the robot.
 *
 * States (RtSafetyState) and transitions:
 *
 *   STARTUP --first fresh state that passes the checks, servos enabled--> RUN
 *   STARTUP --a state that passes the checks, servos disabled--> STARTUP (waits; its pose kept)
 *   STARTUP --a fault in a state--> STOPPED           (nothing commanded yet: nothing to hold)
 *   RUN --any trip (RtReason)--> HOLD                 (latched; the reason is kept)
 *   HOLD --hold_s elapsed--> STOPPED                  (stop commands, then the runtime exits)
 *
 * Trips in RUN: a sensor value NaN/Inf or outside its plausible range, a joint moving faster
 * than plausible since the last state checked or its dq disagreeing with that motion, the
 * robot's servos disabled (robot_flags bit 0 clear), a sensor group repeating bit for bit for
 * frozen_cycles, ctl_step reporting a bad input or a failed level-1 QP, a failed friction or
 * level-2 QP for qp_fail_cycles ticks in a row, stale_cycles cycles without a fresh state, more
 * than link_loss_max states lost within link_window cycles, a non-finite controller output, a
 * signal, the end of duration_s, or a stop request.
 *
 * HOLD commands the last position sent while running (it was within the limits, and it keeps
 * the squeeze on the object), at zero velocity; STOPPED sends the same position with
 * RT_MODE_STOP. STOPPED from STARTUP sends the last measured pose that passed the checks
 * (clamped to the limits) with RT_MODE_STOP or, if no state has passed them, RT_MODE_BRAKE with
 * q_cmd and dq_cmd NaN: there is no position to go to. Every command in every state goes
 * through the same filter: q_cmd clamped to [q_min, q_max], moved at most v_max * dt from the
 * last command sent, dq_cmd clamped to +-v_max. Nothing here allocates or prints.
 */
#ifndef RT_SAFETY_H
#define RT_SAFETY_H

#include "config.h"
#include "ctl.h"
#include "protocol.h"

/* RtSafetyState (RT_STARTUP ... RT_STOPPED) and RtReason (RT_REASON_*) are the protocol's codes,
   generated into protocol_layout.h from codegen/emit/protocol_table.py with their names. */

#define RT_MAX_TRANSITIONS 8
#define RT_FLAG_SERVOS_ENABLED 1u /* robot_flags bit 0 */
#define RT_LINK_WINDOW_MAX 10000

typedef struct {
  unsigned long long cycle;
  int from, to, reason;
  int channel;   /* input index (CTL_U_* layout) of the bad value, or -1 */
  double value;  /* the bad value or the count that tripped */
} RtTransition;

typedef struct {
  /* settings (from RtConfig) */
  double q_min[CTL_N], q_max[CTL_N], v_max[CTL_N], dt;
  double q_margin, dq_max, tau_max, force_max, moment_max, q_rate_margin, dq_rate_tol;
  int stale_cycles, frozen_cycles, qp_fail_cycles, link_window, link_loss_max, hold_cycles, stop_cycles;
  /* state */
  int state, reason, channel;
  double value;
  double q_last[CTL_N];             /* last position command sent (STARTUP: last good measured pose) */
  int have_last;                    /* 0: no state passed the checks and nothing was commanded */
  double q_hold[CTL_N];             /* where HOLD and STOP go (rate-limited): q_last, or after */
  int have_hold;                    /* object_lost the controller's command of the loss tick */
  int stale_count, qp_fail_count, hold_count, stop_count;
  int frozen_count[3];              /* joint state, left F/T, right F/T */
  double prev_u[CTL_NU];            /* the last state that passed the checks, */
  uint32_t prev_seq;                /* its seq */
  uint64_t prev_t_ns;               /* and its t_sample_ns */
  int have_prev;
  unsigned short link_missing[RT_LINK_WINDOW_MAX];
  int link_pos, link_sum;
  unsigned long long cycle;
  /* counters */
  unsigned long long clamped_q, rate_limited, clamped_dq, stale_total, qp_fail_total;
  volatile int n_transitions;
  RtTransition transitions[RT_MAX_TRANSITIONS];
} RtSafety;

/* The command the filter produced. */
typedef struct {
  double q_cmd[CTL_N], dq_cmd[CTL_N];
  int mode; /* RT_MODE_* */
} RtSafeCommand;

void rt_safety_init(RtSafety* s, const RtConfig* c);
/* Start of a cycle: the cycle number (for the transition log). */
void rt_safety_begin_cycle(RtSafety* s, unsigned long long cycle);
/* A fresh state: checks it (finite, ranges, rate against the last state that passed, servos
   enabled, frozen). Returns 1 if the controller may step on it. */
int rt_safety_check_input(RtSafety* s, const RtState* state);
/* A cycle without a fresh state. */
void rt_safety_no_input(RtSafety* s);
/* States lost this cycle (sequence gaps), for the link monitor. */
void rt_safety_link(RtSafety* s, int missing);
/* ctl_step's result: statuses, finiteness. */
void rt_safety_check_output(RtSafety* s, const CtlOutput* out);
/* Trip into safe hold (from RUN), or STOPPED (from STARTUP); later trips are ignored (latched). */
void rt_safety_trip(RtSafety* s, int reason, int channel, double value);
/* The filtered command of this cycle; out: ctl_step's output if the controller stepped this
   cycle (RUN only), else 0 (the last command is repeated at zero velocity). Also advances the
   HOLD and STOPPED timers. */
void rt_safety_command(RtSafety* s, const CtlOutput* out, RtSafeCommand* cmd);
/* Whether the runtime should exit (STOPPED and stop_cycles stop commands sent). */
int rt_safety_done(const RtSafety* s);

const char* rt_safety_state_name(int state);
const char* rt_safety_reason_name(int reason);    /* short identifier, e.g. "sensor_not_finite" */
const char* rt_safety_reason_message(int reason); /* a sentence */
/* "wrench[1][2] (right F/T fz)" for an input index of the CTL_U_* layout. */
void rt_input_channel_name(int channel, char* buf, unsigned long n);
/* A line describing transition k (not for the real-time path). */
void rt_safety_describe(const RtSafety* s, int k, char* buf, unsigned long n);

/* For bindings (tests): sizeof(RtSafety), the state, the reason and its input channel. */
unsigned long rt_safety_size(void);
int rt_safety_state(const RtSafety* s);
int rt_safety_reason(const RtSafety* s);
int rt_safety_channel(const RtSafety* s);

#endif /* RT_SAFETY_H */
