/*
 * protocol.c: the receiver's classification and the library's encoders (the offsets and the
 * codecs are protocol_layout.h, generated; the byte level is wire.h).
 */
#include "protocol.h"

#include <string.h>

uint32_t rt_crc32(const uint8_t* p, size_t n) { return rt_wire_crc32(p, n); }

/* The packets' codecs are generated with their layout (rt_<packet>_put/_get, protocol_layout.h). */
size_t rt_encode_state(const RtState* s, uint8_t* b) { return rt_state_put(s, b); }
size_t rt_encode_command(const RtCommand* c, uint8_t* b) { return rt_command_put(c, b); }
size_t rt_encode_op_reply(const RtOpReply* r, uint8_t* b) { return rt_op_reply_put(r, b); }
size_t rt_encode_op_request(const RtOpRequest* r, uint8_t* b) { return rt_op_request_put(r, b); }

size_t rt_encode_hello(uint32_t seq, uint64_t t_send_ns, uint8_t* b) {
  const RtHello h = {seq, t_send_ns};
  return rt_hello_put(&h, b);
}

int rt_decode_op_request(const uint8_t* b, size_t len, RtOpRequest* r) {
  const int result = rt_check_packet(b, len, RT_MSG_OP_REQUEST, RT_OP_REQUEST_SIZE);
  if (result == RT_RX_ACCEPTED) rt_op_request_get(b, r);
  return result;
}

void rt_rx_init(RtRx* rx) { memset(rx, 0, sizeof(*rx)); }

/* Seqs missing among the k oldest of the window (k <= RT_RX_WINDOW). */
static int missing_oldest(uint32_t seen, int k) {
  int j, n = 0;
  for (j = RT_RX_WINDOW - k; j < RT_RX_WINDOW; ++j) n += !((seen >> j) & 1u);
  return n;
}

/* A newer seq, d ahead of the last: the window slides by d; what leaves it unseen is lost. */
static void slide(RtRx* rx, uint32_t seq, int32_t d) {
  if (d >= RT_RX_WINDOW) {
    rx->lost += (unsigned long long)missing_oldest(rx->seen, RT_RX_WINDOW) + (unsigned long long)(d - RT_RX_WINDOW);
    rx->seen = 1u;
  } else {
    rx->lost += (unsigned long long)missing_oldest(rx->seen, d);
    rx->seen = (rx->seen << d) | 1u;
  }
  rx->last_seq = seq;
}

/* An older seq, k behind the last: within the window it arrived late, not lost. */
static void arrived_late(RtRx* rx, int32_t k) {
  if (k < RT_RX_WINDOW) rx->seen |= 1u << k;
}

static int classify(RtRx* rx, const uint8_t* b, size_t len) {
  uint32_t seq;
  int32_t d;
  const int result = rt_check_packet(b, len, RT_MSG_STATE, RT_STATE_SIZE);
  if (result != RT_RX_ACCEPTED) return result;
  seq = rt_get_u32(b + RT_HDR_SEQ);
  if (rx->have_last) {
    d = (int32_t)(seq - rx->last_seq); /* modulo 2^32: wraps around */
    if (d == 0) return RT_RX_DUPLICATE;
    if (d < 0) {
      if (d != INT32_MIN) arrived_late(rx, -d);
      return RT_RX_OUT_OF_ORDER;
    }
    slide(rx, seq, d); /* a stale packet came in order: the gap after it is not its loss */
    if (rt_get_u64(b + RT_STATE_T_SAMPLE_NS) <= rx->last_t_sample_ns) return RT_RX_STALE;
  }
  return RT_RX_ACCEPTED;
}

int rt_rx_feed(RtRx* rx, const uint8_t* b, size_t len) {
  int r = classify(rx, b, len);
  RtState* s = &rx->last;
  rx->count[r]++;
  if (r != RT_RX_ACCEPTED) return r;
  rt_state_get(b, s);
  s->in.t = (double)s->t_sample_ns * 1e-9;
  if (!rx->have_last) rx->seen = 0xFFFFFFFFu; /* nothing before the first state is missing */
  rx->have_last = 1;
  rx->last_seq = s->seq;
  rx->last_t_sample_ns = s->t_sample_ns;
  return r;
}

unsigned long long rt_rx_malformed(const RtRx* rx) {
  return rx->count[RT_RX_BAD_SIZE] + rx->count[RT_RX_BAD_MAGIC] + rx->count[RT_RX_BAD_VERSION] +
         rx->count[RT_RX_BAD_TYPE] + rx->count[RT_RX_BAD_CRC];
}

const char* rt_rx_result_name(int r) {
  static const char* const names[RT_RX_RESULT_COUNT] = RT_RX_RESULT_NAMES;
  return r >= 0 && r < RT_RX_RESULT_COUNT ? names[r] : "unknown";
}

unsigned long rt_rx_size(void) { return (unsigned long)sizeof(RtRx); }

unsigned long rt_struct_size(const char* name) {
  static const struct {
    const char* name;
    unsigned long size;
  } sizes[] = {{"RtState", sizeof(RtState)},
               {"RtRx", sizeof(RtRx)},
               {"RtCommand", sizeof(RtCommand)},
               {"RtOpRequest", sizeof(RtOpRequest)},
               {"RtHello", sizeof(RtHello)},
               {"RtOpReply", sizeof(RtOpReply)}};
  size_t k;
  for (k = 0; name && k < sizeof(sizes) / sizeof(sizes[0]); ++k)
    if (strcmp(name, sizes[k].name) == 0) return sizes[k].size;
  return 0;
}
unsigned long long rt_rx_count(const RtRx* rx, int r) { return r >= 0 && r < RT_RX_RESULT_COUNT ? rx->count[r] : 0; }
unsigned long long rt_rx_lost(const RtRx* rx) { return rx->lost; }

unsigned long long rt_rx_lost_final(const RtRx* rx) {
  return rx->lost + (rx->have_last ? (unsigned long long)missing_oldest(rx->seen, RT_RX_WINDOW - 1) : 0);
}
