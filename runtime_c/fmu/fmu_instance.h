/*
 * fmu_instance.h: the FMU's state machine and variable access, shared by the FMI 2.0 and FMI 3.0
 * adapters (fmu_fmi2.c, fmu_fmi3.c). An adapter over ctl_step, not a second controller: a
 * communication step of k * CTL_DT runs ctl_step k times with the inputs held.
 *
 * Variables are addressed by value reference through the generated table fmu_variables
 * (fmu_variables.h, written by codegen/emit/fmu_description.py from the controller's layouts).
 *
 * Up to CTL_INSTANCES instances per process (canBeInstantiatedOnlyOncePerProcess="false"): each
 * holds one set of the controller's OSQP workspaces (a generated pool, the spec's `instances`);
 * ctl_init refuses one more, and fmu_setup then logs why and the adapter returns NULL.
 *
 * Statuses are FMI's (OK, Warning, Discard, Error, Fatal = 0..4 in both versions). After an
 * Error the instance accepts only getters, reset and free. Nothing here crashes on a bad call:
 * every pointer and value reference is checked and every refusal is logged with its reason.
 */
#ifndef FMU_INSTANCE_H
#define FMU_INSTANCE_H

#include <stddef.h>

#include "ctl.h"
#include "fmu_variables.h"

typedef enum { FMU_OK = 0, FMU_WARNING = 1, FMU_DISCARD = 2, FMU_ERROR = 3, FMU_FATAL = 4 } FmuStatus;

typedef enum {
  FMU_PHASE_INSTANTIATED = 1,
  FMU_PHASE_INITIALIZATION = 2,
  FMU_PHASE_STEP = 4,
  FMU_PHASE_TERMINATED = 8,
  FMU_PHASE_ERROR = 16
} FmuPhase;

#define FMU_PHASE_ANY (FMU_PHASE_INSTANTIATED | FMU_PHASE_INITIALIZATION | FMU_PHASE_STEP | FMU_PHASE_TERMINATED | FMU_PHASE_ERROR)

/* Called with a finished message; category is one of the modelDescription's LogCategories. */
typedef void (*FmuLogger)(void* env, const char* instance_name, FmuStatus status, const char* category,
                          const char* message);

typedef struct {
  char name[128];
  FmuLogger logger;
  void* logger_env;
  int logging_on;           /* logEvents messages; warnings and errors are always logged */
  FmuPhase phase;
  CtlState ctl;             /* holds a set of OSQP workspaces from fmu_setup to fmu_release */
  CtlState scratch;         /* never initialised: ctl_step on it gives the hold command */
  CtlParams params;
  double u[FMU_NU];         /* inputs, in the controller's input layout */
  CtlOutput out;
  int status[FMU_N_STATUS]; /* status, qp_status[CTL_NQP] */
  double start_time;        /* [s] */
  unsigned long long ticks; /* ticks since the start time */
  int last_status;          /* for logging status changes only */
} FmuInstance;

/* Sets up an instance in zeroed memory the adapter allocated and takes a set of OSQP workspaces;
   FMU_ERROR and a logged reason on a bad name or token or when CTL_INSTANCES instances hold
   them all (the adapter then frees the memory without fmu_release). */
FmuStatus fmu_setup(FmuInstance* inst, const char* name, const char* token, FmuLogger logger, void* logger_env,
                    int logging_on, const char* fn);
/* Gives the OSQP workspaces back; the adapter then frees the memory. */
void fmu_release(FmuInstance* inst);

/* 1 if inst is in one of the phases of mask; else logs "fn: not allowed ..." and returns 0. */
int fmu_allowed(FmuInstance* inst, const char* fn, int mask);
/* Logs and, for Error and Fatal, moves the instance to the error phase; returns status. */
FmuStatus fmu_fail(FmuInstance* inst, FmuStatus status, const char* fn, const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
void fmu_log_event(FmuInstance* inst, const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

FmuStatus fmu_enter_initialization(FmuInstance* inst, double start_time, const char* fn);
FmuStatus fmu_exit_initialization(FmuInstance* inst, const char* fn);
/* Runs the ticks of [t, t + h): h must be a whole number (>= 1) of CTL_DT and t the FMU's time. */
FmuStatus fmu_do_step(FmuInstance* inst, double t, double h, double* reached, const char* fn);
FmuStatus fmu_terminate(FmuInstance* inst, const char* fn);
FmuStatus fmu_reset(FmuInstance* inst, const char* fn);
double fmu_time(const FmuInstance* inst);

FmuStatus fmu_get_real(FmuInstance* inst, const unsigned int vr[], size_t n, double values[], const char* fn);
FmuStatus fmu_set_real(FmuInstance* inst, const unsigned int vr[], size_t n, const double values[], const char* fn);
FmuStatus fmu_get_integer(FmuInstance* inst, const unsigned int vr[], size_t n, int values[], const char* fn);
FmuStatus fmu_set_integer(FmuInstance* inst, const unsigned int vr[], size_t n, const char* fn);
/* For functions of the FMI API this FMU does not support. */
FmuStatus fmu_unsupported(FmuInstance* inst, const char* fn, const char* why);

#endif /* FMU_INSTANCE_H */
