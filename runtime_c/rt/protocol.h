/*
 * protocol.h: the UDP protocol between the runtime and the robot (or sim/robot_server.py).
 *
 * Every datagram is one packet, little-endian, IEEE-754 binary64 for reals, with a 16-byte
 * header and a CRC-32 (IEEE 802.3, as zlib.crc32) of all bytes before it as its last 4 bytes.
 * The packets' fields, offsets, sizes, constants, decoded structs and codecs are
 * protocol_layout.h, generated (with the tables of README.md and the formats of
 * sim/rt_protocol.py) from codegen/emit/protocol_table.py: edit the table and run
 * `make generate`, never the layout by hand. A STATE field the table maps into CtlInput (its
 * `member`) reaches the controller with no other edit here.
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
#include "protocol_layout.h"

/* COMMAND modes (RT_MODE_*, protocol_layout.h): RUN follow q_cmd/dq_cmd; HOLD hold q_cmd (the
   runtime is in its safe hold); STOP hold q_cmd and stop (the runtime is about to exit); BRAKE
   stop where you are: q_cmd and dq_cmd are NaN (a fault before any state passed the checks: no
   pose to command). */

/* The decoded packets (RtState, RtCommand, RtHello, RtOpRequest, RtOpReply) and their codecs
   (rt_<packet>_put, rt_<packet>_get, rt_check_packet) are generated into protocol_layout.h. */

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
/* sizeof of the structs a binding mirrors ("RtState", "RtRx", "RtCommand", "RtHello",
   "RtOpRequest", "RtOpReply"; 0 for another name): a ctypes mirror checks its layout against it at load. */
unsigned long rt_struct_size(const char* name);
unsigned long long rt_rx_count(const RtRx* rx, int result);
unsigned long long rt_rx_lost(const RtRx* rx);
/* lost plus the seqs still missing within the window: the loss if the stream ended now. */
unsigned long long rt_rx_lost_final(const RtRx* rx);

#endif /* RT_PROTOCOL_H */
