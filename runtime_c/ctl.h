/*
 * ctl.h: the clamping controller's step, the only public header of the controller.
 *
 * One tick (1 kHz) sequences the generated functions and the spec's QPs (CTL_NQP, generated as
 * a table: CTL_QP_POOL_HEADER's ctl_qp_table), each solved exactly
 * (closed-form shortcuts and active-set steps, then qp_dual.h, which also proves infeasibility)
 * with OSQP's embedded solver as the fallback, capped to fit the cycle (the spec's qp_solver
 * 'osqp' leaves every QP to OSQP alone, CTL_QP_EXACT 0):
 * input check -> sense -> friction QP (9) -> task -> level-1 QP (15) -> nullspace -> level-2
 * QP (16) -> command. Nothing allocates and nothing prints. The only global state is the pool
 * of OSQP workspaces (static memory of OSQP's embedded code, CTL_INSTANCES of each QP, the
 * spec's `instances`): ctl_init hands one set to a CtlState, ctl_release takes it back, so up to
 * CTL_INSTANCES controllers of a spec run independently in one process (ctl_init refuses one more:
 * CTL_INIT_POOL_FULL).
 *
 * Every function here is compiled once per spec and named after it (the macros below: ctl_step
 * is walkerx_ctl_step for the spec walkerx), like the generated tables and workspaces
 * (codegen/emit/config_code.py): controllers of different specs link into one program, each
 * used from translation units that include its own generated folder.
 *
 * Units: SI ([rad], [rad/s], [N m], [N]). Joint order: left j1..j7, right j1..j7. Wrenches are
 * [fx, fy, fz, mx, my, mz] in each F/T sensor's frame: the wrench the environment applies to
 * the end effector, with the sensor and plate weight compensated.
 */
#ifndef CTL_H
#define CTL_H

#include "ctl_generated.h"
#include "qp_dual.h"

#define ctl_default_params CTL_PREFIXED(ctl_default_params)
#define ctl_init CTL_PREFIXED(ctl_init)
#define ctl_init_message CTL_PREFIXED(ctl_init_message)
#define ctl_reset CTL_PREFIXED(ctl_reset)
#define ctl_release CTL_PREFIXED(ctl_release)
#define ctl_step CTL_PREFIXED(ctl_step)
#define ctl_status_message CTL_PREFIXED(ctl_status_message)
#define ctl_param_in_range CTL_PREFIXED(ctl_param_in_range)
#define ctl_state_size CTL_PREFIXED(ctl_state_size)
#define ctl_qp_status_message CTL_PREFIXED(ctl_qp_status_message)
#define ctl_struct_size CTL_PREFIXED(ctl_struct_size)
#define ctl_profiled CTL_PREFIXED(ctl_profiled)

#ifdef __cplusplus
extern "C" {
#endif

/* CtlInput (t and every block of the input layout u) and CtlOutput (the y blocks read by name,
   the tick's statuses, y) are generated from the signal layouts into <spec>_io.h (included by
   ctl_generated.h; codegen/control/io_structs.py): the manifest lists their members for bindings,
   which check their layout against ctl_struct_size. */

typedef struct {
  double values[CTL_NP];  /* tunable parameters; offsets CTL_P_*, names in ctl_param_info */
} CtlParams;

typedef struct {
  double x[CTL_NX];                 /* controller state (offsets CTL_X_*) */
  double x_next[CTL_NX];            /* the next state, taken only when the command is finite */
  double u[CTL_NU];
  double c1[CTL_NC1], c2[CTL_NC2];
  /* every QP's data (P and A nonzeros, q, l, u), as the stages write it: QP k's parts start at
     ctl_qp_table[k].off_* (CTL_QP_<QP>_OFF_*, generated); ctl_qp_data(s, k, part) in ctl.c */
  double qp_data[CTL_QP_DATA_SIZE];
  double w_opt[CTL_QP_FRICTION_N], dq1[CTL_N], z[CTL_QP_LEVEL2_N];
  double dq1_free[CTL_N], z_free[CTL_QP_LEVEL2_N];  /* the levels' optima without bounds */
  double fixed[CTL_N], x_fixed[CTL_N], dq1_act[CTL_N], grad[CTL_N];  /* level 1's active-set step */
  double check_out[2];
  double friction_on;               /* the sense stage's verdict: QP (9) runs in this tick's mode */
  /* the QP being solved, dense, for the exact solve (qp_dual.h), and its duals */
  double P_dense[QPD_N_MAX * QPD_N_MAX], A_dense[QPD_M_MAX * QPD_N_MAX], dual[QPD_M_MAX];
  QpdWork qpd;
  /* casadi work area, sized by the generated functions' *_work */
  const double* arg[CTL_SZ_ARG];
  double* res[CTL_SZ_RES];
  long long int iw[CTL_SZ_IW + 1];
  double w[CTL_SZ_W];
  unsigned long long ticks;
  int owner;                        /* 1 while this state holds a set of OSQP workspaces */
  int slot;                         /* which set (0 .. CTL_INSTANCES - 1), while owner */
} CtlState;

typedef enum {
  CTL_INIT_OK = 0,
  CTL_INIT_BAD_PARAMS = -2, /* a parameter is not finite */
  CTL_INIT_POOL_FULL = -3   /* CTL_INSTANCES CtlStates hold every set of OSQP workspaces: ctl_release one */
} CtlInitResult;

/* Default parameters of the spec the code was generated from. */
void ctl_default_params(CtlParams* params);
/* Takes a free set of OSQP workspaces (or keeps the one this state holds) and resets the
   controller; see CtlInitResult. With GCC or Clang (a compare-and-swap takes the set) it may be
   called from several threads at once for different states. */
int ctl_init(CtlState* state, const CtlParams* params);
/* What a CtlInitResult means. */
const char* ctl_init_message(int result);
/* Back to the state before the first tick (the next tick re-reads its set-points). */
void ctl_reset(CtlState* state);
/* Gives the OSQP workspaces back to the pool (nothing when it holds none). */
void ctl_release(CtlState* state);
/* One tick; returns out->status. On a bad input, a parameter outside its range (checked every
   tick: they may change between ticks), a level-1 failure or a non-finite result it holds the
   last command; it never writes a q_cmd outside the joint limits. */
int ctl_step(CtlState* state, const CtlParams* params, const CtlInput* in, CtlOutput* out);
const char* ctl_status_message(int status);
/* 1 when parameter k (offset CTL_P_*) may take the value v: finite and within the spec's range
   (ctl_param_lo/hi), the test ctl_step applies to every parameter each tick. */
int ctl_param_in_range(int k, double v);
/* sizeof(CtlState), for bindings that allocate it (CtlState is large: keep it off small stacks). */
unsigned long ctl_state_size(void);
/* sizeof of "CtlInput", "CtlOutput", "CtlParams" or "CtlState" (0 for another name), as compiled:
   a binding built from the manifest checks its mirror against it at load. */
unsigned long ctl_struct_size(const char* name);
/* 1 when compiled with CTL_PROFILE (CtlOutput then has profile_ns: the manifest's `only_if`). */
int ctl_profiled(void);
const char* ctl_qp_status_message(int qp_status);

#ifdef __cplusplus
}
#endif

#endif /* CTL_H */
