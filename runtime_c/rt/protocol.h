/*
 * protocol.h: the UDP protocol between the runtime and the robot (or sim/robot_server.py).
 *
 * Every datagram is one packet, little-endian, IEEE-754 binary64 for reals, with a 16-byte
 * header and a CRC-32 (IEEE 802.3, as zlib.crc32) of all bytes before it as its last 4 bytes.
 * Sizes are for CTL_N = 14 joints.
 *
 *   header (every packet)        offset  type     meaning
 *     magic                      0       u32      0x54525857, the bytes "WXRT"
 *     version                    4       u16      RT_PROTO_VERSION
 *     type                       6       u16      RT_MSG_STATE, RT_MSG_COMMAND or RT_MSG_HELLO
 *     length                     8       u32      length of the whole packet [bytes]
 *     seq                        12      u32      sender's sequence number, +1 per packet sent
 *
 *   STATE (robot -> runtime, 472 bytes)
 *     t_sample_ns                16      u64      robot clock when the sensors were sampled [ns]
 *     t_send_ns                  24      u64      robot clock when the packet was sent [ns]
 *     q[14]                      32      f64      joint positions [rad]
 *     dq[14]                     144     f64      joint velocities [rad/s]
 *     tau[14]                    256     f64      joint torques [N m]
 *     wrench[2][6]               368     f64      left, right F/T [fx fy fz mx my mz] [N, N m]
 *     robot_flags                464     u32      robot-side flags (bit 0: servos enabled)
 *     crc32                      468     u32
 *
 *   COMMAND (runtime -> robot, 412 bytes)
 *     t_send_ns                  16      u64      runtime clock at sending [ns]
 *     t_state_ns                 24      u64      t_sample_ns of the state it answers
 *     state_seq                  32      u32      seq of the state it answers
 *     mode                       36      u32      RT_MODE_RUN, _HOLD, _STOP or _BRAKE (q_cmd NaN)
 *     safety_reason              40      u32      RtReason (0 while running)
 *     ctl_status                 44      i32      CtlStatus of the last ctl_step
 *     q_cmd[14]                  48      f64      position command [rad], within the limits
 *     dq_cmd[14]                 160     f64      velocity command [rad/s] (0 in hold and stop)
 *     tau_l_hat[14]              272     f64      estimated arm disturbance torques [N m]
 *     internal_force_target      384     f64      W*_r,dx [N]
 *     internal_force             392     f64      measured W_r,x [N]
 *     grasp_mode                 400     u32      the controller's grasp mode (CtlOutput.mode)
 *     grasp_status               404     u32      its mode_status (CtlOutput.mode_status)
 *     crc32                      408     u32
 *
 *   HELLO (runtime -> robot, 28 bytes): "start streaming states to this address"
 *     t_send_ns                  16      u64
 *     crc32                      24      u32
 *
 *   OPERATOR_REQUEST (operator -> runtime's operator port, 148 bytes; operator.h)
 *     request                    16      u32      RT_REQUEST_* (grasp_modes.REQUESTS, 1..5)
 *     flags                      20      u32      0
 *     pregrasp[2][6]             24      f64      GRASP: left, right contact poses [p; rotation vector]
 *     move_offset[3]             120     f64      LIFT / PLACE: the object's displacement [m]
 *     crc32                      144     u32
 *
 *   OPERATOR_REPLY (runtime -> operator, 76 bytes)
 *     request_seq                16      u32      seq of the request answered (0: an event)
 *     request                    20      u32      its request code (0: an event)
 *     result                     24      u32      RT_OP_* (queued, answered, event, refusals)
 *     grasp_mode                 28      u32      the controller's mode after `tick`
 *     grasp_status               32      u32      its mode_status
 *     mode_answer                36      u32      the request code grasp_status answers
 *     safety_state               40      u32      RtSafetyState (startup, run, hold, stopped)
 *     safety_reason              44      u32      RtReason
 *     ctl_status                 48      i32      CtlStatus of `tick`
 *     state_seq                  52      u32      seq of the robot state `tick` ran on (0: none yet)
 *     tick                       56      u64      control tick (ctl_step calls before it)
 *     t_state_ns                 64      u64      t_sample_ns of that state
 *     crc32                      72      u32
 *
 * The receiver (RtRx) classifies every datagram: malformed (short or wrong length, magic,
 * version, type or CRC), duplicate (the seq last accepted), out of order (an older seq), stale
 * (a newer seq whose t_sample_ns does not advance: old data resent) or accepted; all but
 * accepted are counted and dropped. seq is a u32 compared modulo 2^32 (it wraps; "newer" is
 * less than 2^31 ahead). A seq skipped by a newer one is lost only once it falls out of the
 * reorder window (RT_RX_WINDOW seqs behind the newest): one that arrives late within the window
 * is dropped as out of order but not lost, so reordering alone never counts as loss.
 */
#ifndef RT_PROTOCOL_H
#define RT_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "ctl.h"

#define RT_PROTO_MAGIC 0x54525857u
#define RT_PROTO_VERSION 1
#define RT_HEADER_SIZE 16
#define RT_STATE_SIZE (32 + 8 * (3 * CTL_N + 12) + 8)
#define RT_COMMAND_SIZE (48 + 8 * (3 * CTL_N + 2) + 8 + 4)
#define RT_HELLO_SIZE 28
#define RT_OP_REQUEST_SIZE 148
#define RT_OP_REPLY_SIZE 76
#define RT_MAX_PACKET 1024
#define RT_RX_WINDOW 32 /* seqs: how late a state may arrive and not count as lost (32 ms at 1 kHz) */

enum { RT_MSG_STATE = 1, RT_MSG_COMMAND = 2, RT_MSG_HELLO = 3, RT_MSG_OP_REQUEST = 4, RT_MSG_OP_REPLY = 5 };
/* COMMAND modes: RUN follow q_cmd/dq_cmd; HOLD hold q_cmd (the runtime is in its safe hold);
   STOP hold q_cmd and stop (the runtime is about to exit); BRAKE stop where you are: q_cmd and
   dq_cmd are NaN (a fault before any state passed the checks: no pose to command). */
enum { RT_MODE_RUN = 0, RT_MODE_HOLD = 1, RT_MODE_STOP = 2, RT_MODE_BRAKE = 3 };

/* A decoded STATE packet. */
typedef struct {
  uint32_t seq;
  uint64_t t_sample_ns, t_send_ns;
  uint32_t robot_flags;
  CtlInput in; /* in.t = t_sample_ns [s] */
} RtState;

/* A COMMAND packet before encoding. */
typedef struct {
  uint32_t seq, state_seq, mode, safety_reason;
  int32_t ctl_status;
  uint64_t t_send_ns, t_state_ns;
  double q_cmd[CTL_N], dq_cmd[CTL_N], tau_l_hat[CTL_N];
  double internal_force_target, internal_force;
  uint32_t grasp_mode, grasp_status; /* CtlOutput.mode, .mode_status */
} RtCommand;

/* A decoded OPERATOR_REQUEST. */
typedef struct {
  uint32_t seq, request, flags;
  double pregrasp[2][6], move_offset[3];
} RtOpRequest;

/* An OPERATOR_REPLY before encoding. */
typedef struct {
  uint32_t seq, request_seq, request, result, grasp_mode, grasp_status, mode_answer, safety_state, safety_reason;
  int32_t ctl_status;
  uint32_t state_seq;
  uint64_t tick, t_state_ns;
} RtOpReply;

/* What the receiver made of one datagram. */
typedef enum {
  RT_RX_ACCEPTED = 0,
  RT_RX_BAD_SIZE = 1,   /* shorter than a header, or length field / size not a STATE's */
  RT_RX_BAD_MAGIC = 2,
  RT_RX_BAD_VERSION = 3,
  RT_RX_BAD_TYPE = 4,
  RT_RX_BAD_CRC = 5,
  RT_RX_DUPLICATE = 6,  /* the seq last accepted */
  RT_RX_OUT_OF_ORDER = 7, /* older than the seq last accepted */
  RT_RX_STALE = 8,      /* newer seq, but its sample is not newer than the last accepted one */
  RT_RX_RESULT_COUNT
} RtRxResult;

/* The state receiver: counters and the last accepted state. */
typedef struct {
  unsigned long long count[RT_RX_RESULT_COUNT];
  unsigned long long lost;  /* sequence numbers skipped and not come within the window */
  int have_last;
  uint32_t last_seq;
  uint32_t seen;            /* bit k: seq last_seq - k has arrived (k < RT_RX_WINDOW) */
  uint64_t last_t_sample_ns;
  RtState last;             /* valid after the first RT_RX_ACCEPTED */
} RtRx;

uint32_t rt_crc32(const uint8_t* data, size_t n);
void rt_rx_init(RtRx* rx);
/* Classifies one datagram, counts it and, if accepted, decodes it into rx->last. */
int rt_rx_feed(RtRx* rx, const uint8_t* buf, size_t len);
/* Malformed datagrams (sizes, magic, version, type, CRC) so far. */
unsigned long long rt_rx_malformed(const RtRx* rx);
const char* rt_rx_result_name(int result);

/* Encoders: write the packet into buf (at least RT_*_SIZE bytes); return its length. */
size_t rt_encode_command(const RtCommand* c, uint8_t* buf);
size_t rt_encode_hello(uint32_t seq, uint64_t t_send_ns, uint8_t* buf);
size_t rt_encode_state(const RtState* s, uint8_t* buf); /* the robot's side: tests and tools */
size_t rt_encode_op_reply(const RtOpReply* r, uint8_t* buf);
size_t rt_encode_op_request(const RtOpRequest* r, uint8_t* buf); /* the operator's side: tests */
/* Decodes an OPERATOR_REQUEST: RT_RX_ACCEPTED, or the RT_RX_BAD_* of what is wrong with it (the
   same checks as a STATE's: size and length field, magic, version, type, CRC). */
int rt_decode_op_request(const uint8_t* buf, size_t len, RtOpRequest* r);

/* For bindings (tests): sizeof(RtRx), the counters. */
unsigned long rt_rx_size(void);
unsigned long long rt_rx_count(const RtRx* rx, int result);
unsigned long long rt_rx_lost(const RtRx* rx);
/* lost plus the seqs still missing within the window: the loss if the stream ended now. */
unsigned long long rt_rx_lost_final(const RtRx* rx);

#endif /* RT_PROTOCOL_H */
