/*
 * udp_io.c: the UDP backend of the robot interface (see udp_io.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "udp_io.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include "config.h"
#include "timing.h"

static int set_address(struct sockaddr_in* a, const char* address, int port) {
  memset(a, 0, sizeof(*a));
  a->sin_family = AF_INET;
  a->sin_port = htons((uint16_t)port);
  return inet_pton(AF_INET, address, &a->sin_addr) == 1 ? 0 : -1;
}

int rt_udp_open(RtUdp* u, const char* local_address, int local_port, const char* robot_address, int robot_port,
                char* err, size_t n) {
  struct sockaddr_in local;
  int flags, size = 1 << 20;
  memset(u, 0, sizeof(*u));
  u->fd = -1;
  if (!rt_address_allowed(local_address) || !rt_address_allowed(robot_address)) {
    snprintf(err, n, "address not allowed by this build (loopback only)");
    return -1;
  }
  if (set_address(&local, local_address, local_port) != 0 || set_address(&u->robot, robot_address, robot_port) != 0) {
    snprintf(err, n, "bad IPv4 address");
    return -1;
  }
  u->fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (u->fd < 0) {
    snprintf(err, n, "socket: %s", strerror(errno));
    return -1;
  }
  setsockopt(u->fd, SOL_SOCKET, SO_RCVBUF, &size, sizeof(size));
  if (bind(u->fd, (struct sockaddr*)&local, sizeof(local)) != 0) {
    snprintf(err, n, "bind %s:%d: %s", local_address, local_port, strerror(errno));
    close(u->fd);
    u->fd = -1;
    return -1;
  }
  flags = fcntl(u->fd, F_GETFL, 0);
  if (flags < 0 || fcntl(u->fd, F_SETFL, flags | O_NONBLOCK) != 0) {
    snprintf(err, n, "fcntl O_NONBLOCK: %s", strerror(errno));
    close(u->fd);
    u->fd = -1;
    return -1;
  }
  return 0;
}

int rt_udp_local_port(const RtUdp* u) {
  struct sockaddr_in a;
  socklen_t len = sizeof(a);
  if (getsockname(u->fd, (struct sockaddr*)&a, &len) != 0) return -1;
  return ntohs(a.sin_port);
}

int rt_udp_send(RtUdp* u, const uint8_t* buf, size_t len) {
  ssize_t r = sendto(u->fd, buf, len, 0, (const struct sockaddr*)&u->robot, sizeof(u->robot));
  if (r != (ssize_t)len) {
    u->send_errors++;
    return -1;
  }
  u->sent++;
  return 0;
}

long rt_udp_recv(RtUdp* u, uint8_t* buf, size_t cap) {
  int k;
  for (k = 0; k < 64; ++k) { /* bounded: foreign datagrams are skipped, at most 64 a call */
    struct sockaddr_in from;
    socklen_t len = sizeof(from);
    ssize_t r = recvfrom(u->fd, buf, cap, MSG_TRUNC, (struct sockaddr*)&from, &len);
    if (r < 0) return 0; /* EAGAIN (nothing waiting), or an ICMP error from an earlier send */
    u->received++;
    if (from.sin_addr.s_addr != u->robot.sin_addr.s_addr || from.sin_port != u->robot.sin_port) {
      u->foreign++;
      continue;
    }
    if ((size_t)r > cap) { /* longer than any packet: report it as such, the parser rejects it */
      u->truncated++;
      return (long)cap;
    }
    return (long)r;
  }
  return 0;
}

int rt_udp_wait(RtUdp* u, int64_t until_ns) {
  const int64_t left = until_ns - rt_now_ns();
  fd_set set;
  struct timeval tv;
  if (left <= 0) return 0;
  FD_ZERO(&set);
  FD_SET(u->fd, &set);
  tv.tv_sec = (time_t)(left / 1000000000LL);
  tv.tv_usec = (suseconds_t)((left % 1000000000LL) / 1000);
  return select(u->fd + 1, &set, 0, 0, &tv) > 0; /* 0 on timeout and on EINTR (a signal: the loop looks) */
}

int rt_wait_fds(const int* fds, int n, int64_t until_ns) {
  const int64_t left = until_ns - rt_now_ns();
  fd_set set;
  struct timeval tv;
  int k, top = -1, ready = 0;
  if (left <= 0) return 0;
  FD_ZERO(&set);
  for (k = 0; k < n; ++k)
    if (fds[k] >= 0) {
      FD_SET(fds[k], &set);
      if (fds[k] > top) top = fds[k];
    }
  tv.tv_sec = (time_t)(left / 1000000000LL);
  tv.tv_usec = (suseconds_t)((left % 1000000000LL) / 1000);
  if (top < 0 || select(top + 1, &set, 0, 0, &tv) <= 0) return 0;
  for (k = 0; k < n; ++k)
    if (fds[k] >= 0 && FD_ISSET(fds[k], &set)) ready |= 1 << k;
  return ready;
}

void rt_udp_close(RtUdp* u) {
  if (u->fd >= 0) close(u->fd);
  u->fd = -1;
}
