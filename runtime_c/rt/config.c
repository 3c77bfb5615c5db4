/*
 * config.c: settings table, key = value parser, validation (the format is in config.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "config.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef enum { F_INT, F_REAL, F_TEXT, F_SYNC, F_VEC } FieldKind;

typedef struct {
  const char* name;
  FieldKind kind;
  size_t offset;
  int size;        /* F_TEXT: buffer size; F_VEC: number of values */
  double lo, hi;   /* allowed range of F_INT, F_REAL, F_VEC values */
  const char* unit;
  const char* doc;
} Field;

#define OFF(f) offsetof(RtConfig, f)
#define BIG 1e300
static const Field fields[] = {
    {"spec_hash", F_TEXT, OFF(spec_hash), 72, 0, 0, "",
     "the controller spec this file was written for (generated/<robot>/manifest.json spec_hash): any other than "
     "this build's is refused; leave it out to skip the check"},
    {"robot_address", F_TEXT, OFF(robot_address), 64, 0, 0, "", "the robot's IPv4 address (states come from it)"},
    {"robot_port", F_INT, OFF(robot_port), 1, 1, 65535, "", "the robot's UDP port"},
    {"local_address", F_TEXT, OFF(local_address), 64, 0, 0, "", "the address the runtime binds"},
    {"local_port", F_INT, OFF(local_port), 1, 0, 65535, "", "the UDP port the runtime binds (0: any free one)"},
    {"operator_port", F_INT, OFF(operator_port), 1, 0, 65535, "",
     "the UDP port on local_address for the operator's requests (GRASP, LIFT, PLACE, RELEASE, STOP; README "
     "'The operator'); 0: no operator socket"},
    {"operator_address", F_TEXT, OFF(operator_address), 64, 0, 0, "",
     "the IPv4 address operator requests must come from (any port); others are counted and dropped"},
    {"sync", F_SYNC, OFF(sync), 1, 0, 0, "",
     "deadline: 1 kHz on absolute deadlines, newest state at each wake-up; lockstep: wait for every state (simulation)"},
    {"rx_wait_us", F_INT, OFF(rx_wait_us), 1, 0, 900, "us", "deadline mode: how long to wait for a state after waking"},
    {"lockstep_wait_ms", F_INT, OFF(lockstep_wait_ms), 1, 1, 10000, "ms",
     "lockstep mode: how long a cycle waits for its state before it counts as without one"},
    {"duration_s", F_REAL, OFF(duration_s), 1, 0, 1e9, "s", "run this long, then the final hold (lockstep: ctl_step ticks, deadline: wall time in run); 0: until SIGINT/SIGTERM"},
    {"startup_timeout_s", F_REAL, OFF(startup_timeout_s), 1, 0.01, 3600, "s", "exit if no robot state comes within this"},
    {"rt_priority", F_INT, OFF(rt_priority), 1, 0, 99, "", "SCHED_FIFO priority (0: normal scheduling)"},
    {"cpu", F_INT, OFF(cpu), 1, -1, 1023, "", "CPU to pin the loop to (-1: any)"},
    {"lock_memory", F_INT, OFF(lock_memory), 1, 0, 1, "", "1: mlockall the process"},
    {"stale_cycles", F_INT, OFF(stale_cycles), 1, 1, 100000, "", "safe hold after this many cycles without a fresh state"},
    {"frozen_cycles", F_INT, OFF(frozen_cycles), 1, 0, 100000, "",
     "safe hold when a sensor group repeats its values bit for bit this many cycles (0: off)"},
    {"qp_fail_cycles", F_INT, OFF(qp_fail_cycles), 1, 1, 100000, "",
     "safe hold after this many consecutive ticks with a failed friction or level-2 QP (level 1: at once)"},
    {"link_window", F_INT, OFF(link_window), 1, 1, 10000, "", "cycles over which missing states are counted"},
    {"link_loss_max", F_INT, OFF(link_loss_max), 1, 0, 10000, "",
     "safe hold when more states than this are missing within link_window (0: off)"},
    {"hold_s", F_REAL, OFF(hold_s), 1, 0, 3600, "s", "safe hold: how long to hold the last safe position before stopping"},
    {"stop_cycles", F_INT, OFF(stop_cycles), 1, 1, 10000, "", "stop commands sent before the runtime exits"},
    {"q_margin", F_REAL, OFF(q_margin), 1, 0, 1, "rad", "a measured q beyond the limits by more than this is out of range"},
    {"dq_max", F_REAL, OFF(dq_max), 1, 0, BIG, "rad/s", "largest plausible measured |dq|"},
    {"tau_max", F_REAL, OFF(tau_max), 1, 0, BIG, "N m", "largest plausible measured |tau|"},
    {"force_max", F_REAL, OFF(force_max), 1, 0, BIG, "N", "largest plausible F/T force component"},
    {"moment_max", F_REAL, OFF(moment_max), 1, 0, BIG, "N m", "largest plausible F/T moment component"},
    {"q_rate_margin", F_REAL, OFF(q_rate_margin), 1, 0, 1000, "",
     "a measured q may move at most this times the robot's velocity limit times the time since the last state "
     "checked (0: off; else at least 1)"},
    {"dq_rate_tol", F_REAL, OFF(dq_rate_tol), 1, 0, BIG, "rad/s",
     "a measured dq may differ from the difference of the measured q by this, per period between the states (0: off)"},
    {"q_min", F_VEC, OFF(q_min), CTL_N, -BIG, BIG, "rad", "position command lower limits (within the robot's)"},
    {"q_max", F_VEC, OFF(q_max), CTL_N, -BIG, BIG, "rad", "position command upper limits (within the robot's)"},
    {"v_max", F_VEC, OFF(v_max), CTL_N, -BIG, BIG, "rad/s", "command velocity and rate limits (within the robot's)"},
    {"stats_json", F_TEXT, OFF(stats_json), 256, 0, 0, "", "timing and safety statistics written here at exit (empty: none)"},
    {"log_csv", F_TEXT, OFF(log_csv), 256, 0, 0, "", "inputs and outputs of every log_every-th cycle (empty: none)"},
    {"log_every", F_INT, OFF(log_every), 1, 1, 1000000, "", "log decimation"},
};
#define N_FIELDS ((int)(sizeof(fields) / sizeof(fields[0])))
typedef char fields_fit_in_set_line[N_FIELDS <= RT_CONFIG_MAX_FIELDS ? 1 : -1];

unsigned long rt_config_size(void) { return (unsigned long)sizeof(RtConfig); }

void rt_config_defaults(RtConfig* c) {
  memset(c, 0, sizeof(*c));
  ctl_default_params(&c->params);
  strcpy(c->spec_hash, CTL_SPEC_HASH);
  strcpy(c->robot_address, "127.0.0.1");
  c->robot_port = 47000;
  strcpy(c->local_address, "127.0.0.1");
  c->local_port = 0;
  c->operator_port = 0;
  strcpy(c->operator_address, "127.0.0.1");
  c->sync = RT_SYNC_DEADLINE;
  c->rx_wait_us = 300;
  c->lockstep_wait_ms = 50;
  c->duration_s = 0.0;
  c->startup_timeout_s = 5.0;
  c->rt_priority = 80;
  c->cpu = -1;
  c->lock_memory = 1;
  c->stale_cycles = 20;
  c->frozen_cycles = 100;
  c->qp_fail_cycles = 5;
  c->link_window = 1000;
  c->link_loss_max = 20;
  c->hold_s = 1.0;
  c->stop_cycles = 10;
  c->q_margin = 0.05;
  c->dq_max = 10.0;
  c->tau_max = 300.0;
  c->force_max = 500.0;
  c->moment_max = 50.0;
  /* a joint at up to twice the robot's limit (lost states widen the check by the time they took);
     dq within 0.5 rad/s of the motion: 15x the noise of a 19-bit encoder differentiated over 1 ms */
  c->q_rate_margin = 2.0;
  c->dq_rate_tol = 0.5;
  memcpy(c->q_min, ctl_q_min, sizeof(c->q_min));
  memcpy(c->q_max, ctl_q_max, sizeof(c->q_max));
  memcpy(c->v_max, ctl_v_max, sizeof(c->v_max));
  c->log_every = 1;
}

static int fail(char* err, size_t n, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  if (err && n) vsnprintf(err, n, fmt, ap);
  va_end(ap);
  return -1;
}

static const char* skip_space(const char* s) {
  while (*s && (isspace((unsigned char)*s) || *s == ',')) ++s;
  return s;
}

#define NUMBER_FORMAT "decimal numbers such as 2, -0.5 or 1e-3"

static const char* skip_digits(const char* s) {
  while (isdigit((unsigned char)*s)) ++s;
  return s;
}

/* Whether [s, end) is a decimal number, [+-]digits[.digits][e[+-]digits]: strtod also takes hex
   ("0x10"), "inf" and "nan", which a config file should not mean by accident. */
static int is_decimal(const char* s, const char* end) {
  const char* m;
  if (*s == '+' || *s == '-') ++s;
  m = s;
  s = skip_digits(s);
  if (*s == '.') s = skip_digits(s + 1);
  if (s - m == 0 || (s - m == 1 && *m == '.')) return 0; /* no digit before the exponent */
  if (*s == 'e' || *s == 'E') {
    const char* e = s + 1 + (s[1] == '+' || s[1] == '-');
    s = skip_digits(e);
    if (s == e) return 0;
  }
  return s == end;
}

/* Parses up to max finite numbers separated by spaces or commas; returns the count or -1. */
static int parse_numbers(const char* text, double* out, int max, const char* key, char* err, size_t n) {
  int count = 0;
  const char* s = skip_space(text);
  while (*s) {
    char* end;
    double v;
    errno = 0;
    v = strtod(s, &end);
    if (end == s || (*end && !isspace((unsigned char)*end) && *end != ','))
      return fail(err, n, "%s: '%s' is not a number (expected " NUMBER_FORMAT ")", key, text);
    if (!isfinite(v) || errno == ERANGE) return fail(err, n, "%s: '%s' is not a finite number", key, text);
    if (!is_decimal(s, end)) return fail(err, n, "%s: '%s' is not a number (expected " NUMBER_FORMAT ")", key, text);
    if (count == max) return fail(err, n, "%s: more than %d values", key, max);
    out[count++] = v;
    s = skip_space(end);
  }
  if (count == 0) return fail(err, n, "%s: no value", key);
  return count;
}

/* Assigns values to dst[0..size) (all of them, or one for all) or to dst[index] (index >= 0). */
static int assign(double* dst, int size, int index, const char* key, const char* text, double lo, double hi,
                  char* err, size_t n) {
  double v[CTL_NP > CTL_N ? CTL_NP : CTL_N];
  int k, count, want = index >= 0 ? 1 : size;
  if (index >= size) return fail(err, n, "%s: index %d out of range (size %d)", key, index, size);
  count = parse_numbers(text, v, want, key, err, n);
  if (count < 0) return -1;
  if (count != want && count != 1)
    return fail(err, n, "%s: expected %d values (or 1 for all), got %d", key, want, count);
  for (k = 0; k < count; ++k)
    if (v[k] < lo || v[k] > hi) return fail(err, n, "%s: %.17g is outside [%g, %g]", key, v[k], lo, hi);
  if (index >= 0) dst[index] = v[0];
  else
    for (k = 0; k < size; ++k) dst[k] = v[count == 1 ? 0 : k];
  return 0;
}

/* A parameter block (or one element): parsed, then each value checked against the spec's range
   (ctl_param_in_range, ctl_step's own test); a bad value leaves the block as it was. */
static int set_param(RtConfig* c, const CtlParamInfo* p, int index, const char* key, const char* text, char* err,
                     size_t n) {
  double keep[CTL_NP];
  double* dst = c->params.values + p->offset;
  int k;
  memcpy(keep, dst, sizeof(double) * (size_t)p->size);
  if (assign(dst, p->size, index, key, text, -BIG, BIG, err, n) != 0) return -1;
  for (k = 0; k < p->size; ++k) {
    const int o = p->offset + k;
    if (!ctl_param_in_range(o, dst[k])) {
      const double v = dst[k];
      memcpy(dst, keep, sizeof(double) * (size_t)p->size);
      return fail(err, n, "%s[%d]: %.17g is outside %s%g, %g] [%s]", p->name, k, v, ctl_param_lo_open[o] ? "(" : "[",
                  ctl_param_lo[o], ctl_param_hi[o], p->unit);
    }
  }
  return 0;
}

/* An integer field: decimal digits with an optional sign, nothing else ("5.", "1e1" and "0x10"
   are refused: an integer setting written like a real is likely a mistake), within [lo, hi]. */
static int set_int(int* dst, const Field* f, const char* key, const char* value, char* err, size_t n) {
  const char* digits = value + (value[0] == '+' || value[0] == '-');
  const char* end = skip_digits(digits);
  long v;
  if (end == digits || *end)
    return fail(err, n, "%s: '%s' is not an integer (expected decimal digits, in [%.0f, %.0f])", key, value, f->lo,
                f->hi);
  errno = 0;
  v = strtol(value, 0, 10);
  if (errno == ERANGE || v < f->lo || v > f->hi)
    return fail(err, n, "%s: %s is outside [%.0f, %.0f]", key, value, f->lo, f->hi);
  *dst = (int)v;
  return 0;
}

static void trim(char* s) {
  size_t a = 0, b = strlen(s);
  while (a < b && isspace((unsigned char)s[a])) ++a;
  while (b > a && isspace((unsigned char)s[b - 1])) --b;
  memmove(s, s + a, b - a);
  s[b - a] = 0;
}

/* rt_config_set, recording where a runtime setting came from (line: of c->path, or -1: --set). */
static int set_from(RtConfig* c, const char* key_in, const char* value_in, int line, char* err, size_t n) {
  char key[96], value[512], *br;
  int k, index = -1;
  if (strlen(key_in) >= sizeof(key)) return fail(err, n, "%.40s...: field name too long", key_in);
  if (strlen(value_in) >= sizeof(value)) return fail(err, n, "%s: value too long", key_in);
  strcpy(key, key_in);
  strcpy(value, value_in);
  trim(key);
  trim(value);
  br = strchr(key, '[');
  if (br) {
    char* end;
    long i = strtol(br + 1, &end, 10);
    if (end == br + 1 || strcmp(end, "]") != 0 || i < 0)
      return fail(err, n, "%s: bad index (expected field[i], i from 0)", key_in);
    index = (int)i;
    *br = 0;
  }
  for (k = 0; k < CTL_N_PARAM_BLOCKS; ++k) {
    const CtlParamInfo* p = &ctl_param_info[k];
    if (strcmp(key, p->name) == 0) return set_param(c, p, index, key_in, value, err, n);
  }
  for (k = 0; k < N_FIELDS; ++k) {
    const Field* f = &fields[k];
    char* at = (char*)c + f->offset;
    if (strcmp(key, f->name) != 0) continue;
    if (index >= 0 && f->kind != F_VEC) return fail(err, n, "%s: not a vector", key_in);
    c->set_line[k] = line;
    switch (f->kind) {
      case F_TEXT:
        if ((int)strlen(value) >= f->size) return fail(err, n, "%s: longer than %d characters", key, f->size - 1);
        strcpy(at, value);
        return 0;
      case F_SYNC:
        if (strcmp(value, "deadline") == 0) *(int*)at = RT_SYNC_DEADLINE;
        else if (strcmp(value, "lockstep") == 0) *(int*)at = RT_SYNC_LOCKSTEP;
        else return fail(err, n, "%s: '%s' is neither deadline nor lockstep", key, value);
        return 0;
      case F_INT: return set_int((int*)at, f, key, value, err, n);
      case F_REAL:
        return assign((double*)at, 1, -1, key, value, f->lo, f->hi, err, n);
      case F_VEC:
        return assign((double*)at, f->size, index, key_in, value, f->lo, f->hi, err, n);
    }
  }
  return fail(err, n, "%s: unknown field (not a runtime setting nor a parameter of ctl_param_info; --print-config "
              "lists them)", key);
}

int rt_config_set(RtConfig* c, const char* key, const char* value, char* err, size_t n) {
  return set_from(c, key, value, -1, err, n);
}

int rt_config_load(RtConfig* c, const char* path, char* err, size_t n) {
  enum { MAX_KEYS = 512 };
  static char seen[MAX_KEYS][96];
  static int seen_line[MAX_KEYS];
  char line[1024], e[400];
  int lineno = 0, n_seen = 0, k;
  FILE* f = fopen(path, "r");
  if (!f) return fail(err, n, "%s: cannot open: %s", path, strerror(errno));
  if (strlen(path) < sizeof(c->path)) strcpy(c->path, path);
  while (fgets(line, sizeof(line), f)) {
    char *eq, *hash;
    ++lineno;
    if (!strchr(line, '\n') && !feof(f)) {
      fclose(f);
      return fail(err, n, "%s:%d: line longer than %d characters", path, lineno, (int)sizeof(line) - 2);
    }
    hash = strchr(line, '#');
    if (hash) *hash = 0;
    trim(line);
    if (!line[0]) continue;
    eq = strchr(line, '=');
    if (!eq) {
      fclose(f);
      return fail(err, n, "%s:%d: '%s': expected 'field = value'", path, lineno, line);
    }
    *eq = 0;
    trim(line);
    for (k = 0; k < n_seen; ++k)
      if (strcmp(seen[k], line) == 0) {
        fclose(f);
        return fail(err, n, "%s:%d: %s: set twice (first on line %d)", path, lineno, line, seen_line[k]);
      }
    if (set_from(c, line, eq + 1, lineno, e, sizeof(e)) != 0) {
      fclose(f);
      return fail(err, n, "%s:%d: %s", path, lineno, e);
    }
    if (n_seen < MAX_KEYS && strlen(line) < sizeof(seen[0])) {
      strcpy(seen[n_seen], line);
      seen_line[n_seen++] = lineno;
    }
  }
  if (ferror(f)) { /* a folder opens on Linux, then reading it fails (EISDIR): not an empty file */
    const int e_read = errno;
    fclose(f);
    return fail(err, n, "%s: cannot read: %s (expected a text file of 'field = value' lines)", path, strerror(e_read));
  }
  fclose(f);
  return 0;
}

int rt_address_allowed(const char* address) {
  struct in_addr a;
  if (inet_pton(AF_INET, address, &a) != 1) return 0;
#ifdef RT_ALLOW_NETWORK
  return 1;
#else
  return (ntohl(a.s_addr) >> 24) == 127;
#endif
}

const char* rt_network_allowed(void) {
#ifdef RT_ALLOW_NETWORK
  return "any IPv4 address";
#else
  return "loopback only";
#endif
}

/* The prefix naming where a runtime setting came from: "robot.cfg:7: " (line 7 of the file),
   "--set " (the command line) or "robot.cfg: " (its default). */
static const char* origin(const RtConfig* c, const char* field, char* buf, size_t n) {
  int k;
  for (k = 0; k < N_FIELDS && strcmp(fields[k].name, field) != 0; ++k) {
  }
  if (k < N_FIELDS && c->set_line[k] > 0) snprintf(buf, n, "%s:%d: ", c->path, c->set_line[k]);
  else if (k < N_FIELDS && c->set_line[k] < 0) snprintf(buf, n, "--set ");
  else if (c->path[0]) snprintf(buf, n, "%s: ", c->path);
  else buf[0] = 0;
  return buf;
}

/* The hint of a refused address: a loopback-only binary is rebuilt with the flag (the build
   notices the flag changed), and --check says which build it is. */
#define NETWORK_HINT                                                                                  \
  "this ctl_runtime was built for loopback only (127.0.0.0/8): rebuild it with `make RT_ALLOW_NETWORK=1` " \
  "and check that `ctl_runtime --check` says 'network: any IPv4 address'"

static int validate_address(const RtConfig* c, const char* field, const char* address, char* err, size_t n) {
  struct in_addr a;
  char o[300];
  if (inet_pton(AF_INET, address, &a) != 1)
    return fail(err, n, "%s%s: '%s' is not a dotted IPv4 address (expected e.g. 192.168.1.10)",
                origin(c, field, o, sizeof(o)), field, address);
  if (!rt_address_allowed(address))
    return fail(err, n, "%s%s: %s is not a loopback address; %s", origin(c, field, o, sizeof(o)), field, address,
                NETWORK_HINT);
  return 0;
}

static int validate_limits(const RtConfig* c, int k, char* err, size_t n) {
  char o[300];
  if (c->q_min[k] < ctl_q_min[k])
    return fail(err, n, "%sq_min[%d]: %.17g is below the robot's limit %.17g (allowed: [%.17g, q_max[%d]))",
                origin(c, "q_min", o, sizeof(o)), k, c->q_min[k], ctl_q_min[k], ctl_q_min[k], k);
  if (c->q_max[k] > ctl_q_max[k])
    return fail(err, n, "%sq_max[%d]: %.17g is above the robot's limit %.17g (allowed: (q_min[%d], %.17g])",
                origin(c, "q_max", o, sizeof(o)), k, c->q_max[k], ctl_q_max[k], k, ctl_q_max[k]);
  if (!(c->q_min[k] < c->q_max[k]))
    return fail(err, n, "%sq_min[%d]: %.17g is not below q_max[%d] = %.17g", origin(c, "q_min", o, sizeof(o)), k,
                c->q_min[k], k, c->q_max[k]);
  if (!(c->v_max[k] > 0.0) || c->v_max[k] > ctl_v_max[k])
    return fail(err, n, "%sv_max[%d]: %.17g is outside (0, %.17g], the robot's limit", origin(c, "v_max", o, sizeof(o)),
                k, c->v_max[k], ctl_v_max[k]);
  return 0;
}

/* CPUs online now (sysconf); a pin to one beyond them would only fail at start with a warning. */
static long cpus_online(void) {
  const long n = sysconf(_SC_NPROCESSORS_ONLN);
  return n > 0 ? n : 1;
}

int rt_config_validate(const RtConfig* c, char* err, size_t n) {
  char o[300];
  int k;
  if (strcmp(c->spec_hash, CTL_SPEC_HASH) != 0) /* its parameters would mean another controller's */
    return fail(err, n, "%sspec_hash: the config is for spec %.16s, this ctl_runtime runs %s spec %s (write it "
                "for this one: ctl_runtime --print-config, or build the runtime of that spec)",
                origin(c, "spec_hash", o, sizeof(o)), c->spec_hash, CTL_ROBOT_NAME, CTL_SPEC_HASH);
  if (validate_address(c, "robot_address", c->robot_address, err, n) != 0) return -1;
  if (validate_address(c, "local_address", c->local_address, err, n) != 0) return -1;
  if (validate_address(c, "operator_address", c->operator_address, err, n) != 0) return -1;
  if (c->operator_port != 0 && c->operator_port == c->local_port)
    return fail(err, n, "%soperator_port: %d is local_port's, the robot link's (allowed: 0 or another port)",
                origin(c, "operator_port", o, sizeof(o)), c->operator_port);
  if (c->operator_port != 0 && c->operator_port == c->robot_port && strcmp(c->robot_address, c->local_address) == 0)
    return fail(err, n, "%soperator_port: %d is robot_port on the same address, the robot's (allowed: 0 or another "
                "port)", origin(c, "operator_port", o, sizeof(o)), c->operator_port);
  for (k = 0; k < CTL_N; ++k)
    if (validate_limits(c, k, err, n) != 0) return -1;
  if (c->link_loss_max > c->link_window)
    return fail(err, n, "%slink_loss_max: %d is more than link_window = %d (allowed: [0, link_window])",
                origin(c, "link_loss_max", o, sizeof(o)), c->link_loss_max, c->link_window);
  if (c->cpu >= cpus_online())
    return fail(err, n, "%scpu: %d is outside [-1, %ld] (this machine has %ld CPUs online; -1: any)",
                origin(c, "cpu", o, sizeof(o)), c->cpu, cpus_online() - 1, cpus_online());
  if (c->q_rate_margin > 0.0 && c->q_rate_margin < 1.0)
    return fail(err, n, "%sq_rate_margin: %.17g is outside {0} or [1, 1000] (below 1 trips on motion within the limit)",
                origin(c, "q_rate_margin", o, sizeof(o)), c->q_rate_margin);
  return 0;
}

/* Whether the file path can be written: its folder exists and is writable, and it is no folder. */
static int check_writable(const RtConfig* c, const char* field, const char* path, char* err, size_t n) {
  char dir[256], o[300];
  const char *slash = strrchr(path, '/'), *why = 0;
  struct stat st;
  if (!path[0]) return 0;
  if (!slash) strcpy(dir, ".");
  else if (slash == path) strcpy(dir, "/");
  else snprintf(dir, sizeof(dir), "%.*s", (int)(slash - path), path);
  if (stat(path, &st) == 0) {
    if (S_ISDIR(st.st_mode))
      return fail(err, n, "%s%s: '%s' is a folder (expected a file path)", origin(c, field, o, sizeof(o)), field, path);
    if (access(path, W_OK) != 0)
      return fail(err, n, "%s%s: cannot write '%s': %s", origin(c, field, o, sizeof(o)), field, path, strerror(errno));
    return 0;
  }
  if (stat(dir, &st) != 0) why = strerror(errno);
  else if (!S_ISDIR(st.st_mode)) why = "not a folder";
  else if (access(dir, W_OK | X_OK) != 0) why = strerror(errno);
  if (why)
    return fail(err, n, "%s%s: cannot create '%s': %s: %s (expected a file in an existing, writable folder)",
                origin(c, field, o, sizeof(o)), field, path, dir, why);
  return 0;
}

int rt_config_check_outputs(const RtConfig* c, char* err, size_t n) {
  if (check_writable(c, "stats_json", c->stats_json, err, n) != 0) return -1;
  return check_writable(c, "log_csv", c->log_csv, err, n);
}

/* The shortest of %.15g, %.16g, %.17g that reads back as the same double. */
static void write_values(FILE* f, const double* v, int size) {
  int k, digits;
  char buf[40];
  for (k = 0; k < size; ++k) {
    for (digits = 15; digits < 17; ++digits) {
      snprintf(buf, sizeof(buf), "%.*g", digits, v[k]);
      if (strtod(buf, 0) == v[k]) break;
    }
    snprintf(buf, sizeof(buf), "%.*g", digits, v[k]);
    fprintf(f, "%s%s", k ? " " : "", buf);
  }
}

void rt_config_write(const RtConfig* c, FILE* f) {
  int k;
  fprintf(f, "# ctl_runtime configuration for %s (spec %.16s): runtime settings, then the controller's\n"
             "# parameters (ctl_param_info). Format: field = value; field[i] = value; '#' starts a comment.\n\n",
          CTL_ROBOT_NAME, CTL_SPEC_HASH);
  for (k = 0; k < N_FIELDS; ++k) {
    const Field* fd = &fields[k];
    const char* at = (const char*)c + fd->offset;
    fprintf(f, "# %s%s%s%s\n%s = ", fd->doc, fd->unit[0] ? " [" : "", fd->unit, fd->unit[0] ? "]" : "", fd->name);
    switch (fd->kind) {
      case F_TEXT: fprintf(f, "%s", at); break;
      case F_SYNC: fprintf(f, "%s", *(const int*)at == RT_SYNC_LOCKSTEP ? "lockstep" : "deadline"); break;
      case F_INT: fprintf(f, "%d", *(const int*)at); break;
      case F_REAL: write_values(f, (const double*)at, 1); break;
      case F_VEC: write_values(f, (const double*)at, fd->size); break;
    }
    fprintf(f, "\n");
  }
  fprintf(f, "\n# controller parameters\n");
  for (k = 0; k < CTL_N_PARAM_BLOCKS; ++k) {
    const CtlParamInfo* p = &ctl_param_info[k];
    fprintf(f, "# %s [%s]\n%s = ", p->doc, p->unit, p->name);
    write_values(f, c->params.values + p->offset, p->size);
    fprintf(f, "\n");
  }
}
