/*
 * operator.c: the operator socket, its requests and replies (see operator.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "operator.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "atomic.h"
#include "config.h"
#include CTL_FUNCTIONS_HEADER

unsigned long rt_op_size(void) { return (unsigned long)sizeof(RtOperator); }

int rt_op_open(RtOperator* op, const char* local_address, int port, const char* operator_address, char* err,
               size_t n) {
  struct sockaddr_in local;
  int flags;
  memset(op, 0, sizeof(*op));
  op->fd = -1;
  op->tx_seq = 1;
  op->told_safety = -1;
  if (port == 0) return 0;
  if (!rt_address_allowed(local_address) || !rt_address_allowed(operator_address)) {
    snprintf(err, n, "address not allowed by this build (loopback only)");
    return -1;
  }
  memset(&local, 0, sizeof(local));
  local.sin_family = AF_INET;
  local.sin_port = htons((uint16_t)port);
  if (inet_pton(AF_INET, local_address, &local.sin_addr) != 1 || inet_pton(AF_INET, operator_address, &op->allowed) != 1) {
    snprintf(err, n, "bad IPv4 address");
    return -1;
  }
  op->fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (op->fd < 0) {
    snprintf(err, n, "socket: %s", strerror(errno));
    return -1;
  }
  if (bind(op->fd, (struct sockaddr*)&local, sizeof(local)) != 0) {
    snprintf(err, n, "bind %s:%d: %s", local_address, port, strerror(errno));
    rt_op_close(op);
    return -1;
  }
  flags = fcntl(op->fd, F_GETFL, 0);
  if (flags < 0 || fcntl(op->fd, F_SETFL, flags | O_NONBLOCK) != 0) {
    snprintf(err, n, "fcntl O_NONBLOCK: %s", strerror(errno));
    rt_op_close(op);
    return -1;
  }
  return 0;
}

void rt_op_close(RtOperator* op) {
  if (op->fd >= 0) close(op->fd);
  op->fd = -1;
}

/* The controller's own input check (generated, CTL_FN_CHECK) on the request's values, beside
   sensor values inside its ranges: a request it would reject never reaches ctl_step. */
int rt_op_check(const RtOpRequest* r) {
  static double u[CTL_NU], w[CTL_SZ_W + 1];
  static long long int iw[CTL_SZ_IW + 1];
  const double* arg[CTL_SZ_ARG];
  double code = 0.0, index = -1.0, *res[CTL_SZ_RES];
  int j, k;
  if (r->request < 1 || r->request >= CTL_REQUEST_COUNT || r->flags != 0) return 1;
  memset(u, 0, sizeof(u));
  for (k = 0; k < CTL_N; ++k) u[CTL_U_Q + k] = 0.5 * (ctl_q_min[k] + ctl_q_max[k]);
  u[CTL_U_MODE_REQUEST] = (double)r->request;
  if (r->request == CTL_REQUEST_GRASP)
    for (j = 0; j < 2; ++j)
      for (k = 0; k < 6; ++k) u[CTL_U_PREGRASP + 6 * j + k] = r->pregrasp[j][k];
  if (r->request == CTL_REQUEST_LIFT || r->request == CTL_REQUEST_PLACE)
    for (k = 0; k < 3; ++k) u[CTL_U_MOVE_OFFSET + k] = r->move_offset[k];
  memset(arg, 0, sizeof(arg));
  memset(res, 0, sizeof(res));
  arg[0] = u;
  res[0] = &code;
  res[1] = &index;
  CTL_FN_CHECK(arg, res, iw, w, 0);
  return code != 0.0 ? 2 + (int)index : 0;
}

static void send_reply(RtOperator* op, const struct sockaddr_in* to, const RtOpView* v, uint32_t result,
                       const RtOpRequest* r) {
  static uint8_t buf[RT_OP_REPLY_SIZE];
  RtOpReply rep;
  memset(&rep, 0, sizeof(rep));
  rep.seq = op->tx_seq++;
  rep.request_seq = r ? r->seq : 0;
  rep.request = r ? r->request : 0;
  rep.result = result;
  rep.grasp_mode = (uint32_t)v->grasp_mode;
  rep.grasp_status = (uint32_t)v->grasp_status;
  rep.mode_answer = (uint32_t)v->mode_answer;
  rep.safety_state = (uint32_t)v->safety_state;
  rep.safety_reason = (uint32_t)v->safety_reason;
  rep.ctl_status = v->ctl_status;
  rep.state_seq = v->state_seq;
  rep.tick = v->tick;
  rep.t_state_ns = v->t_state_ns;
  if (result < RT_OP_RESULT_COUNT) op->results[result]++;
  if (sendto(op->fd, buf, rt_encode_op_reply(&rep, buf), 0, (const struct sockaddr*)to, sizeof(*to)) !=
      (ssize_t)RT_OP_REPLY_SIZE)
    op->send_errors++;
  op->told = 1;
  op->told_mode = v->grasp_mode;
  op->told_status = v->grasp_status;
  op->told_safety = v->safety_state;
}

void rt_op_poll(RtOperator* op, const RtOpView* v) {
  static uint8_t buf[RT_MAX_PACKET];
  int k;
  if (op->fd < 0) return;
  for (k = 0; k < 64; ++k) { /* bounded: the rest waits for the next cycle */
    struct sockaddr_in from;
    socklen_t len = sizeof(from);
    RtOpRequest r;
    RtOpView queued;
    const ssize_t got = recvfrom(op->fd, buf, sizeof(buf), MSG_TRUNC, (struct sockaddr*)&from, &len);
    if (got < 0) return;
    op->datagrams++;
    if (from.sin_addr.s_addr != op->allowed.s_addr) {
      op->foreign++;
      continue;
    }
    if ((size_t)got > sizeof(buf)) op->truncated++;
    if (rt_decode_op_request(buf, (size_t)got > sizeof(buf) ? sizeof(buf) : (size_t)got, &r) != RT_RX_ACCEPTED) {
      op->malformed++;
      continue;
    }
    op->reply_to = from;
    op->have_reply_to = 1;
    if (rt_op_check(&r) != 0) {
      send_reply(op, &from, v, RT_OP_INVALID, &r);
    } else if (v->safety_state != 1 /* RT_RUN */) {
      send_reply(op, &from, v, RT_OP_NOT_RUNNING, &r);
    } else if (op->pending) {
      send_reply(op, &from, v, RT_OP_BUSY, &r);
    } else {
      op->pending = 1;
      op->pend = r;
      op->pend_from = from;
      queued = *v;
      queued.tick = v->tick + (op->last_code != 0); /* a tick at 0 comes first after a request */
      send_reply(op, &from, &queued, RT_OP_QUEUED, &r);
    }
  }
}

void rt_op_apply(RtOperator* op, CtlInput* in) {
  int k;
  if (op->last_code != 0 || !op->pending) { /* the tick after a request takes it back */
    in->mode_request = 0;
    op->last_code = 0;
    return;
  }
  in->mode_request = (int)op->pend.request;
  if (op->pend.request == CTL_REQUEST_GRASP) memcpy(in->pregrasp, op->pend.pregrasp, sizeof(in->pregrasp));
  if (op->pend.request == CTL_REQUEST_LIFT || op->pend.request == CTL_REQUEST_PLACE)
    for (k = 0; k < 3; ++k) in->move_offset[k] = op->pend.move_offset[k];
  op->last_code = op->pend.request;
  op->act = op->pend;
  op->act_from = op->pend_from;
  op->active = 1;
  op->pending = 0;
  op->requests_applied++;
}

/* A change of the mode or its status, or a request answered: one event for the log thread. */
static void record_mode(RtOperator* op, const RtOpView* v, int request) {
  const int n = op->n_events;
  const int changed = v->grasp_mode != op->cur_mode || v->grasp_status != op->cur_status;
  if (op->have_mode && (changed || request)) {
    if (n < RT_MODE_EVENTS_MAX) {
      RtModeEvent* e = &op->events[n];
      e->tick = v->tick;
      e->from_mode = op->cur_mode;
      e->from_status = op->cur_status;
      e->mode = v->grasp_mode;
      e->status = v->grasp_status;
      e->request = request;
      RT_STORE_RELEASE(&op->n_events, n + 1);
    } else {
      op->events_dropped++;
    }
  }
  op->have_mode = 1;
  op->cur_mode = v->grasp_mode;
  op->cur_status = v->grasp_status;
}

void rt_op_after_tick(RtOperator* op, const RtOpView* v) {
  const int answered = op->active;
  if (v->grasp_status >= 0 && v->grasp_status < CTL_MODE_STATUS_COUNT && answered)
    op->mode_status_count[v->grasp_status]++;
  record_mode(op, v, answered ? (int)op->act.request : 0);
  if (op->fd < 0) return;
  if (answered) {
    op->active = 0;
    send_reply(op, &op->act_from, v, RT_OP_ANSWERED, &op->act);
  } else if (op->have_reply_to && op->told && (v->grasp_mode != op->told_mode || v->grasp_status != op->told_status)) {
    send_reply(op, &op->reply_to, v, RT_OP_EVENT, 0);
  }
}

void rt_op_end_cycle(RtOperator* op, const RtOpView* v) {
  if (op->fd < 0) return;
  if (v->safety_state != 1 /* RT_RUN */) {
    if (op->active) { /* its tick tripped the safe hold: the controller's answer was not taken */
      op->active = 0;
      send_reply(op, &op->act_from, v, RT_OP_NOT_RUNNING, &op->act);
    }
    if (op->pending) {
      op->pending = 0;
      send_reply(op, &op->pend_from, v, RT_OP_NOT_RUNNING, &op->pend);
    }
  }
  if (op->have_reply_to && op->told && v->safety_state != op->told_safety) send_reply(op, &op->reply_to, v, RT_OP_EVENT, 0);
}

const char* rt_op_result_name(int r) {
  static const char* const names[RT_OP_RESULT_COUNT] = RT_OP_RESULT_NAMES;
  return r >= 0 && r < RT_OP_RESULT_COUNT ? names[r] : "unknown";
}

/* grasp_modes.py's REQUESTS, MODES and MODE_STATUS, generated into the spec's config header */
const char* rt_request_name(int k) {
  static const char* const names[CTL_REQUEST_COUNT] = CTL_REQUEST_NAMES;
  return k >= 0 && k < CTL_REQUEST_COUNT ? names[k] : "unknown";
}

const char* rt_grasp_mode_name(int k) {
  static const char* const names[CTL_MODE_COUNT] = CTL_MODE_NAMES;
  return k >= 0 && k < CTL_MODE_COUNT ? names[k] : "unknown";
}

static const char* const status_names[CTL_MODE_STATUS_COUNT] = CTL_MODE_STATUS_NAMES;
static const char* const status_messages[CTL_MODE_STATUS_COUNT] = CTL_MODE_STATUS_MESSAGES;

const char* rt_mode_status_name(int k) { return k >= 0 && k < CTL_MODE_STATUS_COUNT ? status_names[k] : "unknown"; }
const char* rt_mode_status_message(int k) {
  return k >= 0 && k < CTL_MODE_STATUS_COUNT ? status_messages[k] : "unknown";
}

void rt_mode_event_describe(const RtModeEvent* e, char* buf, unsigned long n) {
  int len;
  if (e->request)
    len = snprintf(buf, n, "tick %llu: %s: %s -> %s (%s)", e->tick, rt_request_name(e->request),
                   rt_grasp_mode_name(e->from_mode), rt_grasp_mode_name(e->mode), rt_mode_status_name(e->status));
  else
    len = snprintf(buf, n, "tick %llu: %s -> %s", e->tick, rt_grasp_mode_name(e->from_mode), rt_grasp_mode_name(e->mode));
  if (len < 0 || (unsigned long)len >= n) return;
  if (!e->request && e->status != e->from_status) /* the mode's own outcome: NO_CONTACT, LOST, ... */
    snprintf(buf + len, n - (unsigned long)len, " (%s: %s)", rt_mode_status_name(e->status),
             rt_mode_status_message(e->status));
}
