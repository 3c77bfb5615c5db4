/*
 * protocol.c: encoding, CRC and the receiver's classification (the offsets are protocol_layout.h).
 * Byte by byte, so the wire format does not depend on the host's byte order or alignment.
 */
#include "protocol.h"

#include <string.h>

/* CRC-32 (reflected polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF), four bits at a time. */
static const uint32_t crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
    0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};

uint32_t rt_crc32(const uint8_t* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  size_t k;
  for (k = 0; k < n; ++k) {
    c ^= p[k];
    c = (c >> 4) ^ crc_nibble[c & 15u];
    c = (c >> 4) ^ crc_nibble[c & 15u];
  }
  return ~c;
}

static void put_u16(uint8_t* b, uint16_t v) {
  b[0] = (uint8_t)v;
  b[1] = (uint8_t)(v >> 8);
}
static void put_u32(uint8_t* b, uint32_t v) {
  int k;
  for (k = 0; k < 4; ++k) b[k] = (uint8_t)(v >> (8 * k));
}
static void put_u64(uint8_t* b, uint64_t v) {
  int k;
  for (k = 0; k < 8; ++k) b[k] = (uint8_t)(v >> (8 * k));
}
static void put_f64(uint8_t* b, double v) {
  uint64_t u;
  memcpy(&u, &v, sizeof(u));
  put_u64(b, u);
}
static void put_f64s(uint8_t* b, const double* v, int n) {
  int k;
  for (k = 0; k < n; ++k) put_f64(b + 8 * k, v[k]);
}
static uint16_t get_u16(const uint8_t* b) { return (uint16_t)(b[0] | (b[1] << 8)); }
static uint32_t get_u32(const uint8_t* b) {
  return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}
static uint64_t get_u64(const uint8_t* b) { return (uint64_t)get_u32(b) | ((uint64_t)get_u32(b + 4) << 32); }
static double get_f64(const uint8_t* b) {
  uint64_t u = get_u64(b);
  double v;
  memcpy(&v, &u, sizeof(v));
  return v;
}
static void get_f64s(const uint8_t* b, double* v, int n) {
  int k;
  for (k = 0; k < n; ++k) v[k] = get_f64(b + 8 * k);
}

static void put_header(uint8_t* b, uint16_t type, uint32_t length, uint32_t seq) {
  put_u32(b + RT_HDR_MAGIC, RT_PROTO_MAGIC);
  put_u16(b + RT_HDR_VERSION, RT_PROTO_VERSION);
  put_u16(b + RT_HDR_TYPE, type);
  put_u32(b + RT_HDR_LENGTH, length);
  put_u32(b + RT_HDR_SEQ, seq);
}

static size_t seal(uint8_t* b, size_t length) {
  put_u32(b + length - 4, rt_crc32(b, length - 4));
  return length;
}

size_t rt_encode_state(const RtState* s, uint8_t* b) {
  put_header(b, RT_MSG_STATE, RT_STATE_SIZE, s->seq);
  put_u64(b + RT_STATE_T_SAMPLE_NS, s->t_sample_ns);
  put_u64(b + RT_STATE_T_SEND_NS, s->t_send_ns);
  put_f64s(b + RT_STATE_Q, s->in.q, RT_STATE_Q_COUNT);
  put_f64s(b + RT_STATE_DQ, s->in.dq, RT_STATE_DQ_COUNT);
  put_f64s(b + RT_STATE_TAU, s->in.tau, RT_STATE_TAU_COUNT);
  put_f64s(b + RT_STATE_WRENCH, &s->in.wrench[0][0], RT_STATE_WRENCH_COUNT);
  put_u32(b + RT_STATE_ROBOT_FLAGS, s->robot_flags);
  return seal(b, RT_STATE_SIZE);
}

size_t rt_encode_command(const RtCommand* c, uint8_t* b) {
  put_header(b, RT_MSG_COMMAND, RT_COMMAND_SIZE, c->seq);
  put_u64(b + RT_COMMAND_T_SEND_NS, c->t_send_ns);
  put_u64(b + RT_COMMAND_T_STATE_NS, c->t_state_ns);
  put_u32(b + RT_COMMAND_STATE_SEQ, c->state_seq);
  put_u32(b + RT_COMMAND_MODE, c->mode);
  put_u32(b + RT_COMMAND_SAFETY_REASON, c->safety_reason);
  put_u32(b + RT_COMMAND_CTL_STATUS, (uint32_t)c->ctl_status);
  put_f64s(b + RT_COMMAND_Q_CMD, c->q_cmd, RT_COMMAND_Q_CMD_COUNT);
  put_f64s(b + RT_COMMAND_DQ_CMD, c->dq_cmd, RT_COMMAND_DQ_CMD_COUNT);
  put_f64s(b + RT_COMMAND_TAU_L_HAT, c->tau_l_hat, RT_COMMAND_TAU_L_HAT_COUNT);
  put_f64(b + RT_COMMAND_INTERNAL_FORCE_TARGET, c->internal_force_target);
  put_f64(b + RT_COMMAND_INTERNAL_FORCE, c->internal_force);
  put_u32(b + RT_COMMAND_GRASP_MODE, c->grasp_mode);
  put_u32(b + RT_COMMAND_GRASP_STATUS, c->grasp_status);
  return seal(b, RT_COMMAND_SIZE);
}

size_t rt_encode_op_reply(const RtOpReply* r, uint8_t* b) {
  put_header(b, RT_MSG_OP_REPLY, RT_OP_REPLY_SIZE, r->seq);
  put_u32(b + RT_OP_REPLY_REQUEST_SEQ, r->request_seq);
  put_u32(b + RT_OP_REPLY_REQUEST, r->request);
  put_u32(b + RT_OP_REPLY_RESULT, r->result);
  put_u32(b + RT_OP_REPLY_GRASP_MODE, r->grasp_mode);
  put_u32(b + RT_OP_REPLY_GRASP_STATUS, r->grasp_status);
  put_u32(b + RT_OP_REPLY_MODE_ANSWER, r->mode_answer);
  put_u32(b + RT_OP_REPLY_SAFETY_STATE, r->safety_state);
  put_u32(b + RT_OP_REPLY_SAFETY_REASON, r->safety_reason);
  put_u32(b + RT_OP_REPLY_CTL_STATUS, (uint32_t)r->ctl_status);
  put_u32(b + RT_OP_REPLY_STATE_SEQ, r->state_seq);
  put_u64(b + RT_OP_REPLY_TICK, r->tick);
  put_u64(b + RT_OP_REPLY_T_STATE_NS, r->t_state_ns);
  return seal(b, RT_OP_REPLY_SIZE);
}

size_t rt_encode_op_request(const RtOpRequest* r, uint8_t* b) {
  put_header(b, RT_MSG_OP_REQUEST, RT_OP_REQUEST_SIZE, r->seq);
  put_u32(b + RT_OP_REQUEST_REQUEST, r->request);
  put_u32(b + RT_OP_REQUEST_FLAGS, r->flags);
  put_f64s(b + RT_OP_REQUEST_PREGRASP, &r->pregrasp[0][0], RT_OP_REQUEST_PREGRASP_COUNT);
  put_f64s(b + RT_OP_REQUEST_MOVE_OFFSET, r->move_offset, RT_OP_REQUEST_MOVE_OFFSET_COUNT);
  return seal(b, RT_OP_REQUEST_SIZE);
}

int rt_decode_op_request(const uint8_t* b, size_t len, RtOpRequest* r) {
  if (len < RT_HEADER_SIZE) return RT_RX_BAD_SIZE;
  if (get_u32(b + RT_HDR_MAGIC) != RT_PROTO_MAGIC) return RT_RX_BAD_MAGIC;
  if (get_u16(b + RT_HDR_VERSION) != RT_PROTO_VERSION) return RT_RX_BAD_VERSION;
  if (get_u16(b + RT_HDR_TYPE) != RT_MSG_OP_REQUEST) return RT_RX_BAD_TYPE;
  if (len != RT_OP_REQUEST_SIZE || get_u32(b + RT_HDR_LENGTH) != RT_OP_REQUEST_SIZE) return RT_RX_BAD_SIZE;
  if (get_u32(b + len - 4) != rt_crc32(b, len - 4)) return RT_RX_BAD_CRC;
  r->seq = get_u32(b + RT_HDR_SEQ);
  r->request = get_u32(b + RT_OP_REQUEST_REQUEST);
  r->flags = get_u32(b + RT_OP_REQUEST_FLAGS);
  get_f64s(b + RT_OP_REQUEST_PREGRASP, &r->pregrasp[0][0], RT_OP_REQUEST_PREGRASP_COUNT);
  get_f64s(b + RT_OP_REQUEST_MOVE_OFFSET, r->move_offset, RT_OP_REQUEST_MOVE_OFFSET_COUNT);
  return RT_RX_ACCEPTED;
}

size_t rt_encode_hello(uint32_t seq, uint64_t t_send_ns, uint8_t* b) {
  put_header(b, RT_MSG_HELLO, RT_HELLO_SIZE, seq);
  put_u64(b + RT_HELLO_T_SEND_NS, t_send_ns);
  return seal(b, RT_HELLO_SIZE);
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
  if (len < RT_HEADER_SIZE) return RT_RX_BAD_SIZE;
  if (get_u32(b + RT_HDR_MAGIC) != RT_PROTO_MAGIC) return RT_RX_BAD_MAGIC;
  if (get_u16(b + RT_HDR_VERSION) != RT_PROTO_VERSION) return RT_RX_BAD_VERSION;
  if (get_u16(b + RT_HDR_TYPE) != RT_MSG_STATE) return RT_RX_BAD_TYPE;
  if (len != RT_STATE_SIZE || get_u32(b + RT_HDR_LENGTH) != RT_STATE_SIZE) return RT_RX_BAD_SIZE;
  if (get_u32(b + len - 4) != rt_crc32(b, len - 4)) return RT_RX_BAD_CRC;
  seq = get_u32(b + RT_HDR_SEQ);
  if (rx->have_last) {
    d = (int32_t)(seq - rx->last_seq); /* modulo 2^32: wraps around */
    if (d == 0) return RT_RX_DUPLICATE;
    if (d < 0) {
      if (d != INT32_MIN) arrived_late(rx, -d);
      return RT_RX_OUT_OF_ORDER;
    }
    slide(rx, seq, d); /* a stale packet came in order: the gap after it is not its loss */
    if (get_u64(b + RT_STATE_T_SAMPLE_NS) <= rx->last_t_sample_ns) return RT_RX_STALE;
  }
  return RT_RX_ACCEPTED;
}

int rt_rx_feed(RtRx* rx, const uint8_t* b, size_t len) {
  int r = classify(rx, b, len);
  RtState* s = &rx->last;
  rx->count[r]++;
  if (r != RT_RX_ACCEPTED) return r;
  s->seq = get_u32(b + RT_HDR_SEQ);
  s->t_sample_ns = get_u64(b + RT_STATE_T_SAMPLE_NS);
  s->t_send_ns = get_u64(b + RT_STATE_T_SEND_NS);
  s->in.t = (double)s->t_sample_ns * 1e-9;
  get_f64s(b + RT_STATE_Q, s->in.q, RT_STATE_Q_COUNT);
  get_f64s(b + RT_STATE_DQ, s->in.dq, RT_STATE_DQ_COUNT);
  get_f64s(b + RT_STATE_TAU, s->in.tau, RT_STATE_TAU_COUNT);
  get_f64s(b + RT_STATE_WRENCH, &s->in.wrench[0][0], RT_STATE_WRENCH_COUNT);
  s->robot_flags = get_u32(b + RT_STATE_ROBOT_FLAGS);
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
