/*
 * fmu_instance.c: the state machine and variable access both FMI adapters share.
 * See fmu_instance.h for the contract.
 */
#include "fmu_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* The generated table and the generated controller must describe the same vectors. */
typedef char fmu_check_nu[(FMU_NU == CTL_NU) ? 1 : -1];
typedef char fmu_check_ny[(FMU_NY == CTL_NY) ? 1 : -1];
typedef char fmu_check_np[(FMU_NP == CTL_NP) ? 1 : -1];

static const char* phase_name(FmuPhase phase) {
  switch (phase) {
    case FMU_PHASE_INSTANTIATED: return "instantiated";
    case FMU_PHASE_INITIALIZATION: return "initialization mode";
    case FMU_PHASE_STEP: return "step mode";
    case FMU_PHASE_TERMINATED: return "terminated";
    case FMU_PHASE_ERROR: return "error (after an error only getters, reset and free are allowed)";
  }
  return "unknown";
}

static const char* kind_name(FmuKind kind) {
  switch (kind) {
    case FMU_TIME: return "the independent variable";
    case FMU_INPUT: return "an input";
    case FMU_OUTPUT: return "an output";
    case FMU_STATUS: return "an integer output";
    case FMU_PARAMETER: return "a tunable parameter";
  }
  return "unknown";
}

static void vlog(FmuInstance* inst, FmuStatus status, const char* category, const char* fmt, va_list ap) {
  char msg[1024];
  if (!inst->logger) return;
  if (status == FMU_OK && !inst->logging_on) return;
  vsnprintf(msg, sizeof(msg), fmt, ap);
  inst->logger(inst->logger_env, inst->name, status, category, msg);
}

static void log_msg(FmuInstance* inst, FmuStatus status, const char* category, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vlog(inst, status, category, fmt, ap);
  va_end(ap);
}

FmuStatus fmu_fail(FmuInstance* inst, FmuStatus status, const char* fn, const char* fmt, ...) {
  char msg[900];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof(msg), fmt, ap);
  va_end(ap);
  log_msg(inst, status, status >= FMU_ERROR ? "logStatusError" : "logStatusWarning", "%s: %s", fn, msg);
  if (status >= FMU_ERROR) inst->phase = FMU_PHASE_ERROR;
  return status;
}

void fmu_log_event(FmuInstance* inst, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vlog(inst, FMU_OK, "logEvents", fmt, ap);
  va_end(ap);
}

FmuStatus fmu_unsupported(FmuInstance* inst, const char* fn, const char* why) {
  log_msg(inst, FMU_ERROR, "logStatusError", "%s: not supported by this FMU (%s)", fn, why);
  return FMU_ERROR;  /* a refused call changes nothing: the phase stays */
}

int fmu_allowed(FmuInstance* inst, const char* fn, int mask) {
  char allowed[256] = "";
  int k;
  if (inst->phase & mask) return 1;
  for (k = FMU_PHASE_INSTANTIATED; k <= FMU_PHASE_ERROR; k <<= 1) {
    if (!(mask & k)) continue;
    if (allowed[0]) strncat(allowed, ", ", sizeof(allowed) - strlen(allowed) - 1);
    strncat(allowed, k == FMU_PHASE_ERROR ? "error" : phase_name((FmuPhase)k), sizeof(allowed) - strlen(allowed) - 1);
  }
  fmu_fail(inst, FMU_ERROR, fn, "not allowed in %s; allowed in: %s", phase_name(inst->phase), allowed);
  return 0;
}

double fmu_time(const FmuInstance* inst) { return inst->start_time + (double)inst->ticks * CTL_DT; }

static void fill_input(const FmuInstance* inst, CtlInput* in) {
  int j, k;
  in->t = fmu_time(inst);
  memcpy(in->q, inst->u + CTL_U_Q, sizeof(in->q));
  memcpy(in->dq, inst->u + CTL_U_DQ, sizeof(in->dq));
  memcpy(in->tau, inst->u + CTL_U_TAU, sizeof(in->tau));
  for (j = 0; j < 2; ++j)
    for (k = 0; k < 6; ++k) in->wrench[j][k] = inst->u[CTL_U_WRENCH + 6 * j + k];
  /* a request code that is not an integer (or NaN) reaches the input check as such: it holds */
  in->mode_request = inst->u[CTL_U_MODE_REQUEST] == inst->u[CTL_U_MODE_REQUEST] &&
                             fabs(inst->u[CTL_U_MODE_REQUEST]) < 1e6
                         ? (int)floor(inst->u[CTL_U_MODE_REQUEST] + 0.5)
                         : -1;
  for (j = 0; j < 2; ++j)
    for (k = 0; k < 6; ++k) in->pregrasp[j][k] = inst->u[CTL_U_PREGRASP + 6 * j + k];
  memcpy(in->move_offset, inst->u + CTL_U_MOVE_OFFSET, sizeof(in->move_offset));
}

static void take_statuses(FmuInstance* inst, int status) {
  int k;
  inst->status[0] = status;
  for (k = 0; k < CTL_NQP; ++k) inst->status[1 + k] = inst->out.qp_status[k];
}

/* Before the first tick the outputs are ctl_step's answer for a state that has not run: hold the
   measured q (clamped into the limits), zero velocity, status CTL_NOT_INITIALIZED. */
static void hold_outputs(FmuInstance* inst) {
  CtlInput in;
  fill_input(inst, &in);
  take_statuses(inst, ctl_step(&inst->scratch, &inst->params, &in, &inst->out));
}

static void reset_values(FmuInstance* inst) {
  ctl_default_params(&inst->params);
  memset(inst->u, 0, sizeof(inst->u));
  memset(&inst->out, 0, sizeof(inst->out));
  memset(inst->status, 0, sizeof(inst->status));
  inst->start_time = 0.0;
  inst->ticks = 0;
  inst->last_status = CTL_OK;
}

FmuStatus fmu_setup(FmuInstance* inst, const char* name, const char* token, FmuLogger logger, void* logger_env,
                    int logging_on, const char* fn) {
  int rc;
  inst->logger = logger;
  inst->logger_env = logger_env;
  inst->logging_on = logging_on;
  inst->phase = FMU_PHASE_ERROR;
  memset(inst->name, 0, sizeof(inst->name));
  strncpy(inst->name, name && name[0] ? name : FMU_MODEL_NAME, sizeof(inst->name) - 1);
  if (!name || !name[0]) {
    log_msg(inst, FMU_ERROR, "logStatusError", "%s: instanceName must be a non-empty string", fn);
    return FMU_ERROR;
  }
  if (!token || strcmp(token, FMU_TOKEN) != 0) {
    log_msg(inst, FMU_ERROR, "logStatusError",
            "%s: token \"%s\" does not match this binary's spec hash \"%s\" (modelDescription.xml and binary "
            "come from different specs)",
            fn, token ? token : "(null)", FMU_TOKEN);
    return FMU_ERROR;
  }
  reset_values(inst);
  memset(&inst->scratch, 0, sizeof(inst->scratch));
  rc = ctl_init(&inst->ctl, &inst->params);
  if (rc == CTL_INIT_POOL_FULL) {
    log_msg(inst, FMU_ERROR, "logStatusError",
            "%s: refused: %d instances of " FMU_MODEL_NAME
            " already run in this process, as many as the controller was generated for (its spec's `instances`, "
            "the pool of OSQP workspaces): free one first",
            fn, CTL_INSTANCES);
    return FMU_ERROR;
  }
  if (rc != CTL_INIT_OK) {
    log_msg(inst, FMU_ERROR, "logStatusError", "%s: ctl_init refused the default parameters (%d: %s)", fn, rc,
            ctl_init_message(rc));
    return FMU_ERROR;
  }
  inst->phase = FMU_PHASE_INSTANTIATED;
  fmu_log_event(inst, "%s: instantiated (spec %.16s, fixed step %g s)", fn, FMU_TOKEN, CTL_DT);
  return FMU_OK;
}

void fmu_release(FmuInstance* inst) { ctl_release(&inst->ctl); }

FmuStatus fmu_enter_initialization(FmuInstance* inst, double start_time, const char* fn) {
  if (!fmu_allowed(inst, fn, FMU_PHASE_INSTANTIATED)) return FMU_ERROR;
  if (!isfinite(start_time)) return fmu_fail(inst, FMU_ERROR, fn, "startTime %g is not finite", start_time);
  inst->start_time = start_time;
  inst->ticks = 0;
  inst->phase = FMU_PHASE_INITIALIZATION;
  fmu_log_event(inst, "%s: start time %g s", fn, start_time);
  return FMU_OK;
}

FmuStatus fmu_exit_initialization(FmuInstance* inst, const char* fn) {
  if (!fmu_allowed(inst, fn, FMU_PHASE_INITIALIZATION)) return FMU_ERROR;
  /* ctl_init again: the parameters as set now, the controller back to its first tick */
  if (ctl_init(&inst->ctl, &inst->params) != CTL_INIT_OK)
    return fmu_fail(inst, FMU_ERROR, fn, "ctl_init refused the parameters (a value is not finite)");
  hold_outputs(inst);
  inst->last_status = CTL_OK;
  inst->phase = FMU_PHASE_STEP;
  fmu_log_event(inst, "%s: step mode", fn);
  return FMU_OK;
}

FmuStatus fmu_do_step(FmuInstance* inst, double t, double h, double* reached, const char* fn) {
  CtlInput in;
  double ticks_d;
  long long k, n;
  int worst = CTL_OK;
  FmuStatus result = FMU_OK;
  if (reached) *reached = fmu_time(inst);
  if (!fmu_allowed(inst, fn, FMU_PHASE_STEP)) return FMU_ERROR;
  if (!isfinite(t) || !isfinite(h))
    return fmu_fail(inst, FMU_ERROR, fn, "currentCommunicationPoint %g and step %g must be finite", t, h);
  if (fabs(t - fmu_time(inst)) > FMU_DT_TOLERANCE)
    return fmu_fail(inst, FMU_ERROR, fn, "currentCommunicationPoint %.12g s is not the FMU's time %.12g s", t,
                    fmu_time(inst));
  ticks_d = floor(h / CTL_DT + 0.5);
  if (ticks_d < 1.0 || ticks_d > 1e12 || fabs(ticks_d * CTL_DT - h) > FMU_DT_TOLERANCE)
    return fmu_fail(inst, FMU_ERROR, fn,
                    "communication step %.12g s refused: the controller runs at a fixed %g s, use a whole "
                    "multiple of it (it is then sub-stepped with the inputs held)",
                    h, CTL_DT);
  n = (long long)ticks_d;
  for (k = 0; k < n; ++k) {
    int st;
    fill_input(inst, &in);
    st = ctl_step(&inst->ctl, &inst->params, &in, &inst->out);
    inst->ticks++;
    if (st == CTL_INPUT_NOT_FINITE || st == CTL_NOT_INITIALIZED || st == CTL_PARAM_OUT_OF_RANGE ||
        st == CTL_OUTPUT_NOT_FINITE) {
      take_statuses(inst, st);
      return fmu_fail(inst, FMU_ERROR, fn, "t = %.4f s: %s", in.t, ctl_status_message(st));
    }
    if (st != inst->last_status) {
      if (st != CTL_OK) {
        log_msg(inst, FMU_WARNING, "logStatusWarning", "%s: t = %.4f s: controller status %d: %s", fn, in.t, st,
                ctl_status_message(st));
        result = FMU_WARNING;
      } else {
        fmu_log_event(inst, "%s: t = %.4f s: controller status back to ok", fn, in.t);
      }
      inst->last_status = st;
    }
    if (st > worst) worst = st;
  }
  take_statuses(inst, worst);
  if (reached) *reached = fmu_time(inst);
  return result;
}

FmuStatus fmu_terminate(FmuInstance* inst, const char* fn) {
  if (!fmu_allowed(inst, fn, FMU_PHASE_STEP)) return FMU_ERROR;
  inst->phase = FMU_PHASE_TERMINATED;
  fmu_log_event(inst, "%s: terminated at t = %g s after %llu ticks", fn, fmu_time(inst), inst->ticks);
  return FMU_OK;
}

FmuStatus fmu_reset(FmuInstance* inst, const char* fn) {
  if (!fmu_allowed(inst, fn, FMU_PHASE_ANY)) return FMU_ERROR;
  reset_values(inst);
  if (ctl_init(&inst->ctl, &inst->params) != CTL_INIT_OK)
    return fmu_fail(inst, FMU_ERROR, fn, "ctl_init failed on the default parameters");
  inst->phase = FMU_PHASE_INSTANTIATED;
  fmu_log_event(inst, "%s: back to instantiated, default parameters", fn);
  return FMU_OK;
}

#define GET_PHASES (FMU_PHASE_INITIALIZATION | FMU_PHASE_STEP | FMU_PHASE_TERMINATED | FMU_PHASE_ERROR)
#define SET_PHASES (FMU_PHASE_INSTANTIATED | FMU_PHASE_INITIALIZATION | FMU_PHASE_STEP)

static int check_args(FmuInstance* inst, const unsigned int vr[], size_t n, const void* values, const char* fn) {
  size_t k;
  if (n > 0 && (!vr || !values)) {
    fmu_fail(inst, FMU_ERROR, fn, "valueReferences and values must not be NULL");
    return 0;
  }
  for (k = 0; k < n; ++k)
    if (vr[k] >= FMU_N_VARIABLES) {
      fmu_fail(inst, FMU_ERROR, fn, "value reference %u does not exist (0..%d)", vr[k], FMU_N_VARIABLES - 1);
      return 0;
    }
  return 1;
}

FmuStatus fmu_get_real(FmuInstance* inst, const unsigned int vr[], size_t n, double values[], const char* fn) {
  size_t k;
  if (!fmu_allowed(inst, fn, GET_PHASES)) return FMU_ERROR;
  if (!check_args(inst, vr, n, values, fn)) return FMU_ERROR;
  if (inst->phase == FMU_PHASE_INITIALIZATION) hold_outputs(inst);
  for (k = 0; k < n; ++k) {
    const FmuVariable* v = &fmu_variables[vr[k]];
    switch (v->kind) {
      case FMU_TIME: values[k] = fmu_time(inst); break;
      case FMU_INPUT: values[k] = inst->u[v->offset]; break;
      case FMU_OUTPUT: values[k] = inst->out.y[v->offset]; break;
      case FMU_PARAMETER: values[k] = inst->params.values[v->offset]; break;
      case FMU_STATUS:
        return fmu_fail(inst, FMU_ERROR, fn, "%s (vr %u) is an integer variable: use the integer getter", v->name,
                        vr[k]);
    }
  }
  return FMU_OK;
}

FmuStatus fmu_set_real(FmuInstance* inst, const unsigned int vr[], size_t n, const double values[], const char* fn) {
  size_t k;
  if (!fmu_allowed(inst, fn, SET_PHASES)) return FMU_ERROR;
  if (!check_args(inst, vr, n, values, fn)) return FMU_ERROR;
  /* check every value first: a refused call sets nothing */
  for (k = 0; k < n; ++k) {
    const FmuVariable* v = &fmu_variables[vr[k]];
    if (v->kind != FMU_INPUT && v->kind != FMU_PARAMETER)
      return fmu_fail(inst, FMU_ERROR, fn, "%s (vr %u) is %s: only inputs and parameters can be set", v->name,
                      vr[k], kind_name(v->kind));
    if (!isfinite(values[k]))
      return fmu_fail(inst, FMU_ERROR, fn, "%s (vr %u) = %g refused: %ss must be finite (nothing was set)",
                      v->name, vr[k], values[k], v->kind == FMU_INPUT ? "input" : "parameter");
  }
  for (k = 0; k < n; ++k) {
    const FmuVariable* v = &fmu_variables[vr[k]];
    if (v->kind == FMU_INPUT) inst->u[v->offset] = values[k];
    else inst->params.values[v->offset] = values[k];
  }
  return FMU_OK;
}

FmuStatus fmu_get_integer(FmuInstance* inst, const unsigned int vr[], size_t n, int values[], const char* fn) {
  size_t k;
  if (!fmu_allowed(inst, fn, GET_PHASES)) return FMU_ERROR;
  if (!check_args(inst, vr, n, values, fn)) return FMU_ERROR;
  if (inst->phase == FMU_PHASE_INITIALIZATION) hold_outputs(inst);
  for (k = 0; k < n; ++k) {
    const FmuVariable* v = &fmu_variables[vr[k]];
    if (v->kind != FMU_STATUS)
      return fmu_fail(inst, FMU_ERROR, fn, "%s (vr %u) is a real variable: use the real getter", v->name, vr[k]);
    values[k] = inst->status[v->offset];
  }
  return FMU_OK;
}

FmuStatus fmu_set_integer(FmuInstance* inst, const unsigned int vr[], size_t n, const char* fn) {
  if (!fmu_allowed(inst, fn, SET_PHASES)) return FMU_ERROR;
  if (n == 0) return FMU_OK;
  if (!check_args(inst, vr, n, vr, fn)) return FMU_ERROR;
  return fmu_fail(inst, FMU_ERROR, fn, "%s (vr %u) is an output: this FMU has no settable integer variables",
                  fmu_variables[vr[0]].name, vr[0]);
}
