/*
 * fuzz_packet.c: libFuzzer harness of the runtime's UDP protocol (runtime_c/rt/protocol.c): the
 * STATE receiver (rt_rx_feed), the encoders (STATE, COMMAND, HELLO) and the safety layer's
 * check of what the receiver passes on (README.md has the input format in words).
 *
 * The first byte picks a mode:
 *   0  the rest is one datagram, fed to a fresh receiver (any bytes, any length);
 *   1  the rest is a sequence of datagrams fed to one receiver, each with a control byte that
 *      may repair its header (magic, version, type STATE, length 472), set its seq or
 *      t_sample_ns relative to the last accepted one, and reseal its CRC, so that the fuzzer
 *      gets past the CRC to the sequence logic (duplicate, out of order, stale, lost) and to
 *      arbitrary reals in accepted states;
 *   2  encoders: a STATE, a COMMAND and a HELLO built from the bytes, encoded, checked against
 *      an independent decoder, fed to the receiver, and a one-bit corruption of the STATE.
 * Invariants (abort with a message on stderr):
 *   - the receiver's answer equals an independent classification written from protocol.h (own
 *     CRC-32, bit by bit) and is counted exactly once; lost counts the seqs skipped that did
 *     not arrive before falling RT_RX_WINDOW behind the newest (kept here as a list of the
 *     missing seqs, not a bitmap), and rt_rx_lost_final adds those still missing;
 *   - an accepted datagram is 472 bytes with the right magic, version, type, length and CRC;
 *     its decoded fields are its bytes, bit for bit (NaN payloads and infinities included: the
 *     receiver passes reals on as they are, the safety layer judges them), and re-encoding the
 *     decoded state gives the datagram back byte for byte;
 *   - a rejected datagram leaves the last accepted state untouched;
 *   - the safety layer (default settings) trips sensor_not_finite on the first NaN/Inf (or
 *     beyond +-1e308) of an accepted state, else sensor_out_of_range on the first value outside
 *     its range, else waits (robot_flags bit 0 clear: servos disabled) or lets the controller
 *     step; it never has a stop position outside the limits;
 *   - encode -> decode round-trips exactly; a STATE with one bit flipped is never accepted;
 *     COMMAND and HELLO are rejected by the STATE receiver as bad_type.
 * -DFUZZ_SELFTEST plants a receiver bug (a datagram with a bad CRC reported as accepted).
 */
#include <math.h>

#include "config.h"
#include "fuzz_common.h"
#include "protocol.h"
#include "safety.h"

int LLVMFuzzerInitialize(int* argc, char*** argv);
int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

#define MAX_DATAGRAMS 16

/* ------------------------------------------------------------------ an independent reference */

static uint32_t ref_crc32(const uint8_t* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  size_t k;
  int b;
  for (k = 0; k < n; ++k) {
    c ^= p[k];
    for (b = 0; b < 8; ++b) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}
static uint16_t rd16(const uint8_t* b) { return (uint16_t)(b[0] | (b[1] << 8)); }
static uint32_t rd32(const uint8_t* b) { return (uint32_t)rd16(b) | ((uint32_t)rd16(b + 2) << 16); }
static uint64_t rd64(const uint8_t* b) { return (uint64_t)rd32(b) | ((uint64_t)rd32(b + 4) << 32); }
static double rdf(const uint8_t* b) {
  uint64_t u = rd64(b);
  double v;
  memcpy(&v, &u, sizeof(v));
  return v;
}
static void wr16(uint8_t* b, uint16_t v) { b[0] = (uint8_t)v, b[1] = (uint8_t)(v >> 8); }
static void wr32(uint8_t* b, uint32_t v) { wr16(b, (uint16_t)v), wr16(b + 2, (uint16_t)(v >> 16)); }
static void wr64(uint8_t* b, uint64_t v) { wr32(b, (uint32_t)v), wr32(b + 4, (uint32_t)(v >> 32)); }

/* what the receiver must have: have_last, last_seq, last_t_sample_ns, lost, and the seqs
   skipped that may still arrive (within the window behind last_seq) */
typedef struct {
  int have_last;
  uint32_t last_seq;
  uint64_t last_t;
  unsigned long long lost;
  int n_missing;
  uint32_t missing[RT_RX_WINDOW];
} Shadow;

/* last_seq moves fwd ahead: the missing seqs that fall out of the window are lost, the skipped
   ones join the missing (or are lost at once if already out of it) */
static void ref_advance(Shadow* sh, uint32_t seq, uint32_t fwd) {
  uint32_t j;
  int k, kept = 0;
  for (k = 0; k < sh->n_missing; ++k) {
    if (seq - sh->missing[k] >= RT_RX_WINDOW) sh->lost++;
    else sh->missing[kept++] = sh->missing[k];
  }
  sh->n_missing = kept;
  for (j = 1; j < fwd; ++j) {
    if (j < RT_RX_WINDOW) sh->missing[sh->n_missing++] = seq - j;
    else {
      sh->lost += fwd - j; /* j .. fwd-1 behind: all out of the window */
      break;
    }
  }
}

/* an older seq: if it was missing, it arrived (late, not lost) */
static void ref_late(Shadow* sh, uint32_t seq) {
  int k;
  for (k = 0; k < sh->n_missing; ++k)
    if (sh->missing[k] == seq) {
      sh->missing[k] = sh->missing[--sh->n_missing];
      return;
    }
}

static int crc_ok(const uint8_t* b, size_t len) { return rd32(b + len - 4) == ref_crc32(b, len - 4); }

static int ref_classify(Shadow* sh, const uint8_t* b, size_t len) {
  uint32_t seq, fwd;
  if (len < 16) return RT_RX_BAD_SIZE;
  if (rd32(b) != 0x54525857u) return RT_RX_BAD_MAGIC;
  if (rd16(b + 4) != 1) return RT_RX_BAD_VERSION;
  if (rd16(b + 6) != 1) return RT_RX_BAD_TYPE;
  if (len != 472 || rd32(b + 8) != 472) return RT_RX_BAD_SIZE;
  if (!crc_ok(b, len)) return RT_RX_BAD_CRC;
  seq = rd32(b + 12);
  if (sh->have_last) {
    fwd = seq - sh->last_seq; /* modulo 2^32: newer if less than half way round */
    if (fwd == 0) return RT_RX_DUPLICATE;
    if (fwd >= 0x80000000u) {
      ref_late(sh, seq);
      return RT_RX_OUT_OF_ORDER;
    }
    ref_advance(sh, seq, fwd);
    sh->last_seq = seq;
    if (rd64(b + 16) <= sh->last_t) return RT_RX_STALE;
  }
  sh->have_last = 1;
  sh->last_seq = seq;
  sh->last_t = rd64(b + 16);
  return RT_RX_ACCEPTED;
}

/* ------------------------------------------------------------------ checks */

static RtConfig config;
static double u_lo[CTL_NU], u_hi[CTL_NU];

int LLVMFuzzerInitialize(int* argc, char*** argv) {
  int k;
  static const uint8_t check[] = "123456789";
  (void)argc, (void)argv;
  FUZZ_CHECK(rt_crc32(check, 9) == 0xCBF43926u && ref_crc32(check, 9) == 0xCBF43926u,
             "CRC-32 of \"123456789\" is not 0xCBF43926");
  FUZZ_CHECK(RT_STATE_SIZE == 472 && RT_COMMAND_SIZE == 412 && RT_HELLO_SIZE == 28 && CTL_N == 14,
             "packet sizes differ from protocol.h's table");
  rt_config_defaults(&config);
  for (k = 0; k < CTL_NU; ++k) {
    double lo, hi;
    if (k < CTL_U_DQ) lo = ctl_q_min[k] - config.q_margin, hi = ctl_q_max[k] + config.q_margin;
    else if (k < CTL_U_TAU) lo = -config.dq_max, hi = config.dq_max;
    else if (k < CTL_U_WRENCH) lo = -config.tau_max, hi = config.tau_max;
    else lo = -((k - CTL_U_WRENCH) % 6 < 3 ? config.force_max : config.moment_max), hi = -lo;
    u_lo[k] = lo, u_hi[k] = hi;
  }
  return 0;
}

static void check_decoded(const RtState* s, const uint8_t* b) {
  int k;
  uint8_t again[RT_STATE_SIZE];
  FUZZ_CHECK(s->seq == rd32(b + 12), "decoded seq %u, the packet says %u", s->seq, rd32(b + 12));
  FUZZ_CHECK(s->t_sample_ns == rd64(b + 16) && s->t_send_ns == rd64(b + 24), "decoded times differ from the packet");
  FUZZ_CHECK(same_bits(s->in.t, (double)s->t_sample_ns * 1e-9), "in.t %.17g is not t_sample_ns * 1e-9", s->in.t);
  for (k = 0; k < CTL_N; ++k) {
    FUZZ_CHECK(same_bits(s->in.q[k], rdf(b + 32 + 8 * k)), "q[%d] is not the packet's bits", k);
    FUZZ_CHECK(same_bits(s->in.dq[k], rdf(b + 144 + 8 * k)), "dq[%d] is not the packet's bits", k);
    FUZZ_CHECK(same_bits(s->in.tau[k], rdf(b + 256 + 8 * k)), "tau[%d] is not the packet's bits", k);
  }
  for (k = 0; k < 12; ++k)
    FUZZ_CHECK(same_bits(s->in.wrench[k / 6][k % 6], rdf(b + 368 + 8 * k)), "wrench[%d][%d] is not the packet's bits",
               k / 6, k % 6);
  FUZZ_CHECK(s->robot_flags == rd32(b + 464), "robot_flags differ from the packet");
  FUZZ_CHECK(rt_encode_state(s, again) == RT_STATE_SIZE, "rt_encode_state did not return %d", RT_STATE_SIZE);
  FUZZ_CHECK(memcmp(again, b, RT_STATE_SIZE) == 0, "re-encoding the decoded state does not give the packet back");
}

/* the safety layer on an accepted state (the first it sees): not finite -> sensor_not_finite,
   out of range -> sensor_out_of_range (the first channel), servos disabled -> wait in start-up,
   else the controller may step */
static void check_safety(const RtState* st) {
  static RtSafety safety;
  const CtlInput* in = &st->in;
  const int servos = (st->robot_flags & 1u) != 0;
  const int sensors = CTL_U_WRENCH + 12; /* the state packet's values; the operator's are not in it */
  double u[CTL_NU];
  int k, nf = -1, out = -1, ok;
  memcpy(u + CTL_U_Q, in->q, sizeof(in->q));
  memcpy(u + CTL_U_DQ, in->dq, sizeof(in->dq));
  memcpy(u + CTL_U_TAU, in->tau, sizeof(in->tau));
  memcpy(u + CTL_U_WRENCH, in->wrench, sizeof(in->wrench));
  for (k = 0; k < sensors && nf < 0; ++k)
    if (!(fabs(u[k]) <= 1e308)) nf = k;
  for (k = 0; k < sensors && out < 0 && nf < 0; ++k)
    if (u[k] < u_lo[k] || u[k] > u_hi[k]) out = k;
  rt_safety_init(&safety, &config);
  ok = rt_safety_check_input(&safety, st);
  if (nf >= 0)
    FUZZ_CHECK(!ok && rt_safety_reason(&safety) == RT_REASON_SENSOR_NOT_FINITE && rt_safety_channel(&safety) == nf,
               "u[%d] = %g not finite: safety said ok %d, reason %d, channel %d", nf, u[nf], ok,
               rt_safety_reason(&safety), rt_safety_channel(&safety));
  else if (out >= 0)
    FUZZ_CHECK(!ok && rt_safety_reason(&safety) == RT_REASON_SENSOR_OUT_OF_RANGE && rt_safety_channel(&safety) == out,
               "u[%d] = %.17g out of range: safety said ok %d, reason %d, channel %d", out, u[out], ok,
               rt_safety_reason(&safety), rt_safety_channel(&safety));
  else if (!servos)
    FUZZ_CHECK(!ok && rt_safety_state(&safety) == RT_STARTUP, "servos disabled, but safety said ok %d, state %d", ok,
               rt_safety_state(&safety));
  else
    FUZZ_CHECK(ok && rt_safety_state(&safety) == RT_RUN, "a plausible state, but safety said ok %d, reason %d", ok,
               rt_safety_reason(&safety));
  FUZZ_CHECK(!ok || rt_safety_state(&safety) == RT_RUN, "safety let the state through but is not running");
  FUZZ_CHECK(ok || rt_safety_state(&safety) == RT_STOPPED || (!servos && nf < 0 && out < 0),
             "a faulty first state must stop, state %d", rt_safety_state(&safety));
  FUZZ_CHECK(safety.have_last == (nf < 0 && out < 0), "a stop position known %d after a state %s", safety.have_last,
             nf < 0 && out < 0 ? "that passed" : "that failed");
  for (k = 0; k < CTL_N && safety.have_last; ++k) /* what a stop would command: within the limits */
    FUZZ_CHECK(safety.q_last[k] >= ctl_q_min[k] && safety.q_last[k] <= ctl_q_max[k], "stop position q[%d] = %g", k,
               safety.q_last[k]);
}

/* feeds one datagram to rx, checks everything about the answer; returns it */
static int feed(RtRx* rx, Shadow* sh, const uint8_t* b, size_t len) {
  static RtState before;
  unsigned long long counts[RT_RX_RESULT_COUNT];
  const Shadow old = *sh;
  int k, r, want;
  memcpy(&before, &rx->last, sizeof(before));
  memcpy(counts, rx->count, sizeof(counts));
  r = rt_rx_feed(rx, b, len);
  want = ref_classify(sh, b, len);
#ifdef FUZZ_SELFTEST
  if (r == RT_RX_BAD_CRC) r = RT_RX_ACCEPTED; /* the planted bug: a parser that ignores the CRC */
#endif
  FUZZ_CHECK(r >= 0 && r < RT_RX_RESULT_COUNT, "rt_rx_feed returned %d", r);
  if (r == RT_RX_ACCEPTED) {
    FUZZ_CHECK(len == 472, "accepted a datagram of %zu bytes", len);
    FUZZ_CHECK(rd32(b) == RT_PROTO_MAGIC, "accepted a datagram with magic 0x%08x", rd32(b));
    FUZZ_CHECK(rd16(b + 4) == RT_PROTO_VERSION, "accepted a datagram of version %u", rd16(b + 4));
    FUZZ_CHECK(rd16(b + 6) == RT_MSG_STATE, "accepted a datagram of type %u", rd16(b + 6));
    FUZZ_CHECK(rd32(b + 8) == 472, "accepted a datagram with length field %u", rd32(b + 8));
    FUZZ_CHECK(crc_ok(b, len), "accepted a datagram with a bad CRC (0x%08x, computed 0x%08x)", rd32(b + len - 4),
               ref_crc32(b, len - 4));
  }
  FUZZ_CHECK(r == want, "rt_rx_feed said %s (%d), the reference %s (%d) (%zu bytes)", rt_rx_result_name(r), r,
             rt_rx_result_name(want), want, len);
  for (k = 0; k < RT_RX_RESULT_COUNT; ++k)
    FUZZ_CHECK(rx->count[k] == counts[k] + (k == r) && rt_rx_count(rx, k) == rx->count[k], "count[%s] is %llu, was %llu",
               rt_rx_result_name(k), rx->count[k], counts[k]);
  FUZZ_CHECK(rt_rx_malformed(rx) == rx->count[1] + rx->count[2] + rx->count[3] + rx->count[4] + rx->count[5],
             "rt_rx_malformed is not the sum of the malformed counts");
  FUZZ_CHECK(rx->lost == sh->lost && rt_rx_lost(rx) == sh->lost, "lost %llu, expected %llu", rx->lost, sh->lost);
  FUZZ_CHECK(rt_rx_lost_final(rx) == sh->lost + (unsigned long long)sh->n_missing,
             "lost_final %llu, expected %llu + %d still missing", rt_rx_lost_final(rx), sh->lost, sh->n_missing);
  FUZZ_CHECK(rx->have_last == sh->have_last && (!sh->have_last || rx->last_seq == sh->last_seq),
             "receiver's last seq %u, expected %u", rx->last_seq, sh->last_seq);
  if (r == RT_RX_ACCEPTED) {
    FUZZ_CHECK(rx->last_t_sample_ns == sh->last_t, "last_t_sample_ns not the accepted one's");
    check_decoded(&rx->last, b);
    check_safety(&rx->last);
  } else {
    FUZZ_CHECK(memcmp(&before, &rx->last, sizeof(before)) == 0, "a rejected datagram (%s) changed the last state",
               rt_rx_result_name(r));
    FUZZ_CHECK(rx->last_t_sample_ns == old.last_t || !old.have_last, "a rejected datagram changed last_t_sample_ns");
  }
  return r;
}

/* ------------------------------------------------------------------ modes */

static void mode_sequence(FuzzReader* r) {
  static RtRx rx;
  static uint8_t buf[RT_MAX_PACKET + 64];
  Shadow sh = {0};
  int n;
  rt_rx_init(&rx);
  for (n = 0; n < MAX_DATAGRAMS && fr_left(r); ++n) {
    const uint8_t c = fr_u8(r);
    size_t len = fr_u16(r) % (RT_MAX_PACKET + 64), k;
    for (k = 0; k < len; ++k) buf[k] = fr_u8(r);
    if (c & 1) { /* a STATE header of the right size */
      if (len < 472) memset(buf + len, 0, 472 - len);
      len = 472;
      wr32(buf, RT_PROTO_MAGIC), wr16(buf + 4, RT_PROTO_VERSION), wr16(buf + 6, RT_MSG_STATE), wr32(buf + 8, 472);
    }
    if ((c & 4) && len >= 16) wr32(buf + 12, sh.last_seq + (uint32_t)(int32_t)(int8_t)fr_u8(r));
    if ((c & 8) && len >= 24) wr64(buf + 16, sh.last_t + (uint64_t)(int64_t)(int8_t)fr_u8(r) * 1000000u);
    if ((c & 16) && len >= 24) wr64(buf + 16, fr_u64(r)); /* any sample time */
    if ((c & 2) && len >= 4) wr32(buf + len - 4, rt_crc32(buf, len - 4));
    feed(&rx, &sh, buf, len);
  }
}

static void mode_encoders(FuzzReader* r) {
  static RtState s;
  static RtCommand c;
  static RtRx rx;
  static uint8_t b[RT_MAX_PACKET];
  Shadow sh = {0};
  int k;
  size_t n;
  uint32_t seq;
  uint64_t t;
  /* STATE */
  memset(&s, 0, sizeof(s));
  s.seq = fr_u32(r), s.t_sample_ns = fr_u64(r), s.t_send_ns = fr_u64(r), s.robot_flags = fr_u32(r);
  s.in.t = fr_f64(r); /* not sent: the receiver sets it from t_sample_ns */
  for (k = 0; k < CTL_N; ++k) s.in.q[k] = fr_f64(r), s.in.dq[k] = fr_f64(r), s.in.tau[k] = fr_f64(r);
  for (k = 0; k < 12; ++k) s.in.wrench[k / 6][k % 6] = fr_f64(r);
  n = rt_encode_state(&s, b);
  FUZZ_CHECK(n == RT_STATE_SIZE, "rt_encode_state returned %zu", n);
  FUZZ_CHECK(rd32(b) == RT_PROTO_MAGIC && rd16(b + 4) == RT_PROTO_VERSION && rd16(b + 6) == RT_MSG_STATE &&
                 rd32(b + 8) == n && rd32(b + 12) == s.seq && crc_ok(b, n),
             "encoded STATE header or CRC wrong");
  rt_rx_init(&rx);
  FUZZ_CHECK(feed(&rx, &sh, b, n) == RT_RX_ACCEPTED, "a freshly encoded STATE was not accepted");
  FUZZ_CHECK(rx.last.seq == s.seq && rx.last.t_sample_ns == s.t_sample_ns && rx.last.t_send_ns == s.t_send_ns &&
                 rx.last.robot_flags == s.robot_flags,
             "STATE round trip: header fields differ");
  for (k = 0; k < CTL_N; ++k)
    FUZZ_CHECK(same_bits(rx.last.in.q[k], s.in.q[k]) && same_bits(rx.last.in.dq[k], s.in.dq[k]) &&
                   same_bits(rx.last.in.tau[k], s.in.tau[k]),
               "STATE round trip: joint %d differs", k);
  FUZZ_CHECK(memcmp(rx.last.in.wrench, s.in.wrench, sizeof(s.in.wrench)) == 0, "STATE round trip: wrench differs");
  { /* one bit flipped: never accepted (CRC-32 catches every single-bit error) */
    const uint16_t bit = fr_u16(r) % (8 * RT_STATE_SIZE);
    Shadow fresh = {0};
    b[bit / 8] ^= (uint8_t)(1u << (bit % 8));
    rt_rx_init(&rx);
    FUZZ_CHECK(feed(&rx, &fresh, b, n) != RT_RX_ACCEPTED, "a STATE with bit %u flipped was accepted", bit);
  }
  /* COMMAND */
  c.seq = fr_u32(r), c.state_seq = fr_u32(r), c.mode = fr_u32(r), c.safety_reason = fr_u32(r);
  c.ctl_status = (int32_t)fr_u32(r), c.t_send_ns = fr_u64(r), c.t_state_ns = fr_u64(r);
  for (k = 0; k < CTL_N; ++k) c.q_cmd[k] = fr_f64(r), c.dq_cmd[k] = fr_f64(r), c.tau_l_hat[k] = fr_f64(r);
  c.internal_force_target = fr_f64(r), c.internal_force = fr_f64(r);
  c.grasp_mode = fr_u32(r), c.grasp_status = fr_u32(r);
  n = rt_encode_command(&c, b);
  FUZZ_CHECK(n == RT_COMMAND_SIZE, "rt_encode_command returned %zu", n);
  FUZZ_CHECK(rd32(b) == RT_PROTO_MAGIC && rd16(b + 4) == RT_PROTO_VERSION && rd16(b + 6) == RT_MSG_COMMAND &&
                 rd32(b + 8) == n && rd32(b + 12) == c.seq && crc_ok(b, n),
             "encoded COMMAND header or CRC wrong");
  FUZZ_CHECK(rd64(b + 16) == c.t_send_ns && rd64(b + 24) == c.t_state_ns && rd32(b + 32) == c.state_seq &&
                 rd32(b + 36) == c.mode && rd32(b + 40) == c.safety_reason && (int32_t)rd32(b + 44) == c.ctl_status,
             "COMMAND round trip: header fields differ");
  for (k = 0; k < CTL_N; ++k)
    FUZZ_CHECK(same_bits(rdf(b + 48 + 8 * k), c.q_cmd[k]) && same_bits(rdf(b + 160 + 8 * k), c.dq_cmd[k]) &&
                   same_bits(rdf(b + 272 + 8 * k), c.tau_l_hat[k]),
               "COMMAND round trip: joint %d differs", k);
  FUZZ_CHECK(same_bits(rdf(b + 384), c.internal_force_target) && same_bits(rdf(b + 392), c.internal_force),
             "COMMAND round trip: internal forces differ");
  FUZZ_CHECK(rd32(b + 400) == c.grasp_mode && rd32(b + 404) == c.grasp_status, "COMMAND round trip: grasp mode differs");
  rt_rx_init(&rx);
  memset(&sh, 0, sizeof(sh));
  FUZZ_CHECK(feed(&rx, &sh, b, n) == RT_RX_BAD_TYPE, "the STATE receiver did not reject a COMMAND as bad_type");
  /* HELLO */
  seq = fr_u32(r), t = fr_u64(r);
  n = rt_encode_hello(seq, t, b);
  FUZZ_CHECK(n == RT_HELLO_SIZE, "rt_encode_hello returned %zu", n);
  FUZZ_CHECK(rd32(b) == RT_PROTO_MAGIC && rd16(b + 4) == RT_PROTO_VERSION && rd16(b + 6) == RT_MSG_HELLO &&
                 rd32(b + 8) == n && rd32(b + 12) == seq && rd64(b + 16) == t && crc_ok(b, n),
             "HELLO round trip differs");
  FUZZ_CHECK(feed(&rx, &sh, b, n) == RT_RX_BAD_TYPE, "the STATE receiver did not reject a HELLO as bad_type");
}

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static RtRx rx;
  FuzzReader r;
  Shadow sh = {0};
  int k;
  if (size == 0) return 0;
  fr_init(&r, data + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      rt_rx_init(&rx);
      feed(&rx, &sh, data + 1, size - 1);
      break;
    case 1: mode_sequence(&r); break;
    default: mode_encoders(&r); break;
  }
  for (k = -2; k < RT_RX_RESULT_COUNT + 2; ++k)
    FUZZ_CHECK(rt_rx_result_name(k) != NULL, "rt_rx_result_name(%d) is NULL", k);
  return 0;
}
