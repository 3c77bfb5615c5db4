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

typedef struct {
  CtlParams params;
  /* network (IPv4; this build accepts loopback addresses only unless built with RT_ALLOW_NETWORK) */
  char robot_address[64];
  int robot_port;
  char local_address[64];
  int local_port;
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
  double q_min[CTL_N], q_max[CTL_N], v_max[CTL_N];
  /* outputs */
  char stats_json[256];
  char log_csv[256];
  int log_every;
} RtConfig;

void rt_config_defaults(RtConfig* c);
/* Sets one field from its text; 0 on success, else -1 with err naming the field. */
int rt_config_set(RtConfig* c, const char* key, const char* value, char* err, size_t errlen);
/* Reads a file (a key may appear once); 0 on success, else -1 with err "path:line: field: why". */
int rt_config_load(RtConfig* c, const char* path, char* err, size_t errlen);
/* Checks the fields together (limits within the robot's, ...); 0 if valid. */
int rt_config_validate(const RtConfig* c, char* err, size_t errlen);
/* Writes every field with its value and documentation, as a loadable file. */
void rt_config_write(const RtConfig* c, FILE* f);
/* Whether a dotted IPv4 address is allowed by this build (127.0.0.0/8, or any with RT_ALLOW_NETWORK). */
int rt_address_allowed(const char* address);

unsigned long rt_config_size(void);

#endif /* RT_CONFIG_H */
