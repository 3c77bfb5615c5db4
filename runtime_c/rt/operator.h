/*
 * operator.h: the operator's requests of the grasp lifecycle (GRASP, LIFT, PLACE, RELEASE, STOP;
 * codegen/control/grasp_modes.py) over a UDP socket of their own, `operator_port`, beside the
 * robot link; the packets are in protocol.h, the contract in README.md ("The operator").
 *
 * A request is checked (its code, and its values against the controller's own input check, so
 * that no operator packet can make ctl_step reject its input and trip the safe hold), queued
 * (answered QUEUED at once), put into the CtlInput of the next control tick for that tick only
 * (mode_request back to 0 on the tick after: the controller acts on a code's change to nonzero),
 * and answered ANSWERED with the controller's verdict once that tick ran. One request waits at a
 * time (another is answered BUSY); outside RUN every request is answered NOT_RUNNING. The grasp
 * mode changing by itself (CLOSE without contact -> OPEN, NO_CONTACT; CLAMP reached; ...) and the
 * safety state leaving RUN are sent to the operator as EVENTs. Nothing here blocks or allocates.
 */
#ifndef RT_OPERATOR_H
#define RT_OPERATOR_H

#include <netinet/in.h>
#include <stddef.h>
#include <stdint.h>

#include "ctl.h"
#include "protocol.h"

/* The OPERATOR_REPLY result codes (RT_OP_QUEUED ... RT_OP_INVALID) are generated into
   protocol_layout.h from codegen/emit/protocol_table.py, with their names and meanings. */

/* The request, mode and mode status codes are the spec's (CTL_REQUEST_*, CTL_MODE_*,
   CTL_MODE_STATUS_*: grasp_modes.py, generated into its config header). */
#define RT_MODE_EVENTS_MAX 64

/* What the controller and the safety layer are doing, for a reply. */
typedef struct {
  int grasp_mode, grasp_status, mode_answer, ctl_status, safety_state, safety_reason;
  uint32_t state_seq;
  uint64_t tick, t_state_ns;
} RtOpView;

/* A change of the grasp mode or its status, in the order they happened (stats, stderr). */
typedef struct {
  unsigned long long tick;
  int from_mode, from_status, mode, status;
  int request; /* the code answered on this tick, 0 if none (the mode changed by itself) */
} RtModeEvent;

typedef struct {
  int fd; /* -1: no operator socket (operator_port = 0) */
  struct in_addr allowed;
  struct sockaddr_in reply_to; /* the sender of the last valid request: replies and events go there */
  int have_reply_to;
  uint32_t tx_seq;
  /* the request waiting for its tick; the one in this tick's input; the code of the last tick */
  int pending, active;
  uint32_t last_code;
  RtOpRequest pend, act;
  struct sockaddr_in pend_from, act_from;
  /* what the operator was last told, for the events */
  int told, told_mode, told_status, told_safety;
  /* mode changes (published to the log thread with release/acquire) */
  int have_mode, cur_mode, cur_status;
  volatile int n_events;
  unsigned long long events_dropped;
  RtModeEvent events[RT_MODE_EVENTS_MAX];
  /* counters */
  unsigned long long datagrams, foreign, truncated, malformed, send_errors;
  unsigned long long results[RT_OP_RESULT_COUNT];
  unsigned long long requests_applied, mode_status_count[CTL_MODE_STATUS_COUNT];
} RtOperator;

/* Binds local_address:port for the operator (port 0: no operator socket, fd -1), requests taken
   from operator_address only; 0, or -1 with err set. */
int rt_op_open(RtOperator* op, const char* local_address, int port, const char* operator_address, char* err,
               size_t errlen);
void rt_op_close(RtOperator* op);
/* Takes every operator datagram waiting (at most 64) and answers each: QUEUED, BUSY,
   NOT_RUNNING, INVALID (malformed and foreign ones are counted, never answered). view: now;
   view->tick is the next control tick. */
void rt_op_poll(RtOperator* op, const RtOpView* view);
/* A control tick is about to run on `in`: sets in->mode_request (the waiting request's code, or
   0) and, for GRASP, in->pregrasp, for LIFT and PLACE, in->move_offset (kept otherwise). */
void rt_op_apply(RtOperator* op, CtlInput* in);
/* After the tick ran and its command went out: the ANSWERED reply, the mode events. */
void rt_op_after_tick(RtOperator* op, const RtOpView* view);
/* End of every cycle: a waiting request when the runtime is no longer running is answered
   NOT_RUNNING; the operator is told (EVENT) when the safety state changed. */
void rt_op_end_cycle(RtOperator* op, const RtOpView* view);

/* 0 if request r may go into the controller's input, else 1 (r->request unknown or flags set) or
   2 + the CTL_U_* index of the first value the controller's input check rejects. */
int rt_op_check(const RtOpRequest* r);

const char* rt_op_result_name(int result);
const char* rt_request_name(int code);
const char* rt_grasp_mode_name(int mode);
const char* rt_mode_status_name(int status);
const char* rt_mode_status_message(int status);
/* "tick 1234: CLOSE -> OPEN (NO_CONTACT: CLOSE found no contact ...)", "tick 200: GRASP: OPEN -> APPROACH
   (ACCEPTED)", "tick 517: APPROACH -> CLOSE" */
void rt_mode_event_describe(const RtModeEvent* e, char* buf, unsigned long n);

unsigned long rt_op_size(void);

#endif /* RT_OPERATOR_H */
