/*
 * config.h: the runtime's settings and the controller's parameters, from a key = value file.
 *
 *   # comment
 *   K_a = 800 800 800 40 40 40      # a parameter of ctl_param_info: all its values, or one for all
 *   K_obs[3] = 40                   # one element
 *   sync = lockstep                 # a runtime setting (rt_config_write lists them, with docs)
 *
 * Parameters not given keep the generated defaults. Every error names the field (and the file
 * line): "robot.cfg:7: q_max[3]: 0.5 is above the robot's limit 0". Nothing here runs in the loop.
 */
#ifndef RT_CONFIG_H
#define RT_CONFIG_H

#include <stddef.h>
#include <stdio.h>

#include "ctl.h"

enum { RT_SYNC_DEADLINE = 0, RT_SYNC_LOCKSTEP = 1 };
#define RT_CONFIG_MAX_FIELDS 64

typedef struct {
  CtlParams params;
  /* the spec the file was written for (a manifest's spec_hash); must be this build's CTL_SPEC_HASH */
  char spec_hash[72];
  /* network (IPv4; this build accepts loopback addresses only unless built with RT_ALLOW_NETWORK) */
  char robot_address[64];
  int robot_port;
  char local_address[64];
  int local_port;
  /* the operator's requests (operator.h): a socket of their own on local_address (0: none) */
  int operator_port;
  char operator_address[64];
  /* loop */
  int period_us;
  int sync;             /* RT_SYNC_* */
  int rx_wait_us;
  int lockstep_wait_ms;
  double duration_s;
  double startup_timeout_s;
  int rt_priority;
  int cpu;
  int lock_memory;
  /* safety */
  int stale_cycles, frozen_cycles, qp_fail_cycles, link_window, link_loss_max, stop_cycles;
  double hold_s;
  double q_margin, dq_max, tau_max, force_max, moment_max;
  double q_rate_margin, dq_rate_tol;
  double q_min[CTL_N], q_max[CTL_N], v_max[CTL_N];
  /* outputs */
  char stats_json[256];
  char log_csv[256];
  int log_every;
  /* where each runtime setting came from, for the error messages: the file, and per field (in
     the order of rt_config_write) its line there, 0 if not set, -1 if set by --set */
  char path[256];
  int set_line[RT_CONFIG_MAX_FIELDS];
} RtConfig;

void rt_config_defaults(RtConfig* c);
/* Sets one field from its text (as --set does); 0 on success, else -1 with err naming the field. */
int rt_config_set(RtConfig* c, const char* key, const char* value, char* err, size_t errlen);
/* Reads a file (a key may appear once); 0 on success, else -1 with err "path:line: field: why". */
int rt_config_load(RtConfig* c, const char* path, char* err, size_t errlen);
/* Checks the fields together (limits within the robot's, the CPU online, ...); 0 if valid, else
   -1 with err "path:line: field: why (allowed ...)". */
int rt_config_validate(const RtConfig* c, char* err, size_t errlen);
/* Whether stats_json and log_csv can be written (their folder exists and is writable, they are
   not folders): checked by --check and at start, so a run never ends unable to write them. */
int rt_config_check_outputs(const RtConfig* c, char* err, size_t errlen);
/* Writes every field with its value and documentation, as a loadable file. */
void rt_config_write(const RtConfig* c, FILE* f);
/* Whether a dotted IPv4 address is allowed by this build (127.0.0.0/8, or any with RT_ALLOW_NETWORK). */
int rt_address_allowed(const char* address);
/* "loopback only" or "any IPv4 address": what this build allows (--check prints it). */
const char* rt_network_allowed(void);

unsigned long rt_config_size(void);

#endif /* RT_CONFIG_H */
