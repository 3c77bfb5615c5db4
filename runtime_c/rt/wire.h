/*
 * wire.h: the protocol's byte level, shared by the runtime and every C peer (the generated
 * packet codecs of protocol_layout.h, sim/robot_server_c): little-endian stores and loads byte by
 * byte (so the wire does not depend on the host's byte order or alignment), the header, and the
 * CRC-32 that seals a packet (IEEE 802.3, as zlib.crc32).
 */
#ifndef RT_WIRE_H
#define RT_WIRE_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

static inline void rt_put_u16(uint8_t* b, uint16_t v) {
  b[0] = (uint8_t)v;
  b[1] = (uint8_t)(v >> 8);
}
static inline void rt_put_u32(uint8_t* b, uint32_t v) {
  int k;
  for (k = 0; k < 4; ++k) b[k] = (uint8_t)(v >> (8 * k));
}
static inline void rt_put_u64(uint8_t* b, uint64_t v) {
  int k;
  for (k = 0; k < 8; ++k) b[k] = (uint8_t)(v >> (8 * k));
}
static inline void rt_put_f64(uint8_t* b, double v) {
  uint64_t u;
  memcpy(&u, &v, sizeof(u));
  rt_put_u64(b, u);
}
static inline void rt_put_f64s(uint8_t* b, const double* v, int n) {
  int k;
  for (k = 0; k < n; ++k) rt_put_f64(b + 8 * k, v[k]);
}
static inline uint16_t rt_get_u16(const uint8_t* b) { return (uint16_t)(b[0] | (b[1] << 8)); }
static inline uint32_t rt_get_u32(const uint8_t* b) {
  return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}
static inline uint64_t rt_get_u64(const uint8_t* b) {
  return (uint64_t)rt_get_u32(b) | ((uint64_t)rt_get_u32(b + 4) << 32);
}
static inline double rt_get_f64(const uint8_t* b) {
  uint64_t u = rt_get_u64(b);
  double v;
  memcpy(&v, &u, sizeof(v));
  return v;
}
static inline void rt_get_f64s(const uint8_t* b, double* v, int n) {
  int k;
  for (k = 0; k < n; ++k) v[k] = rt_get_f64(b + 8 * k);
}

/* CRC-32 (reflected polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF), four bits at a time. */
static inline uint32_t rt_wire_crc32(const uint8_t* p, size_t n) {
  static const uint32_t nibble[16] = {
      0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
      0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};
  uint32_t c = 0xFFFFFFFFu;
  size_t k;
  for (k = 0; k < n; ++k) {
    c ^= p[k];
    c = (c >> 4) ^ nibble[c & 15u];
    c = (c >> 4) ^ nibble[c & 15u];
  }
  return ~c;
}

/* The CRC over every byte before the last 4, written into them; the packet's length. */
static inline size_t rt_seal(uint8_t* b, size_t length) {
  rt_put_u32(b + length - 4, rt_wire_crc32(b, length - 4));
  return length;
}

/* 1 when the last 4 bytes of the n-byte packet are the CRC of the rest. */
static inline int rt_crc_ok(const uint8_t* b, size_t n) {
  return n >= 4 && rt_get_u32(b + n - 4) == rt_wire_crc32(b, n - 4);
}

#endif /* RT_WIRE_H */
