/*
 * udp_io.h: the robot I/O over UDP (IPv4). Non-blocking; datagrams from any address other than
 * the robot's are counted and dropped. This build binds and sends to loopback addresses only
 * (rt_address_allowed) unless built with RT_ALLOW_NETWORK.
 */
#ifndef RT_UDP_IO_H
#define RT_UDP_IO_H

#include <netinet/in.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
  int fd;
  struct sockaddr_in robot;
  unsigned long long sent, send_errors, received, foreign, truncated;
} RtUdp;

/* Binds local_address:local_port and remembers the robot's address; 0 or -1 (err set). */
int rt_udp_open(RtUdp* u, const char* local_address, int local_port, const char* robot_address, int robot_port,
                char* err, size_t errlen);
/* The port bound (useful with local_port = 0). */
int rt_udp_local_port(const RtUdp* u);
/* Sends one datagram to the robot; 0 or -1 (counted). */
int rt_udp_send(RtUdp* u, const uint8_t* buf, size_t len);
/* Receives one datagram from the robot without blocking: its length, 0 if none is waiting. */
long rt_udp_recv(RtUdp* u, uint8_t* buf, size_t cap);
/* Waits until a datagram is waiting or the CLOCK_MONOTONIC time until_ns; 1 if one is. */
int rt_udp_wait(RtUdp* u, int64_t until_ns);
/* Waits until a datagram is waiting on one of fds[0..n) (fd -1: none) or until_ns; returns the
   bit mask of those with one (bit k: fds[k]), 0 on timeout or a signal. */
int rt_wait_fds(const int* fds, int n, int64_t until_ns);
void rt_udp_close(RtUdp* u);

#endif /* RT_UDP_IO_H */
