/*
 * ctl.c: one controller tick, sequencing the generated functions and the QP solves (the QPs'
 * sizes, sparsity, workspaces and buffers are data: the generated ctl_qp_table, by QP id).
 * The controller's math is in the generated functions and the QPs are solved by qp_dual.c (exact,
 * its answers KKT-checked and its infeasibility proofs checked in the data) with OSQP's generated
 * solver as the fallback; this file orders the calls, checks statuses and applies the fallbacks
 * (they match codegen/control/reference.py tick for tick).
 */
#include "ctl.h"

#include <math.h>
#include <string.h>

#include CTL_FUNCTIONS_HEADER
#include CTL_QP_POOL_HEADER
#include "osqp.h"

/* QP k's data in this tick: its part (P, q, A, l, u) in the state's qp_data (offsets generated into
   ctl_qp_table). */
#define QP_DATA(s, k, part) ((s)->qp_data + ctl_qp_table[k].off_##part)
/* QP k's P, q, A, l, u: the outputs of the stage that poses it, in that order. */
#define QP_ALL(s, k) QP_DATA(s, k, P), QP_DATA(s, k, q), QP_DATA(s, k, A), QP_DATA(s, k, l), QP_DATA(s, k, u)
/* The QPs ctl_step sequences (the sequencing is the hand-written part: which stage poses which QP
   and what a QP's answer feeds). */
enum { QP_FRICTION = CTL_QP_FRICTION_ID, QP_LEVEL1 = CTL_QP_LEVEL1_ID, QP_LEVEL2 = CTL_QP_LEVEL2_ID };

#ifdef CTL_PROFILE
#include <time.h>
static long long profile_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
}
#define PROFILE_START \
  long long profile_t = (memset(out->profile_ns, 0, sizeof(out->profile_ns)), profile_now()), profile_t1
#define PROFILE_MARK(k) (profile_t1 = profile_now(), out->profile_ns[k] = profile_t1 - profile_t, profile_t = profile_t1)
#else
#define PROFILE_START
#define PROFILE_MARK(k) ((void)0)
#endif

/* Which CtlState holds set k of the OSQP workspaces (ctl_qp_*_pool[k]; 0: free). A set is
   claimed by a compare-and-swap where the compiler has one (GCC, Clang): instances may be set up
   from several threads (an FMU importer's). */
static const CtlState* volatile pool_owner[CTL_INSTANCES];

static int claim_slot(const CtlState* s, int k) {
#if defined(__GNUC__)
  return __sync_bool_compare_and_swap(&pool_owner[k], (const CtlState*)0, s);
#else
  if (pool_owner[k] != 0) return 0;
  pool_owner[k] = s;
  return 1;
#endif
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

static int is_finite(double v) { return v == v && v <= 1e300 && v >= -1e300; }

unsigned long ctl_state_size(void) { return (unsigned long)sizeof(CtlState); }

unsigned long ctl_struct_size(const char* name) {
  if (!name) return 0;
  if (strcmp(name, "CtlInput") == 0) return (unsigned long)sizeof(CtlInput);
  if (strcmp(name, "CtlOutput") == 0) return (unsigned long)sizeof(CtlOutput);
  if (strcmp(name, "CtlParams") == 0) return (unsigned long)sizeof(CtlParams);
  if (strcmp(name, "CtlState") == 0) return (unsigned long)sizeof(CtlState);
  return 0;
}

int ctl_profiled(void) {
#ifdef CTL_PROFILE
  return 1;
#else
  return 0;
#endif
}

void ctl_default_params(CtlParams* params) {
  memcpy(params->values, ctl_default_param_values, sizeof(params->values));
}

const char* ctl_status_message(int status) {
  if (status < 0 || status >= CTL_STATUS_COUNT) return "unknown status";
  return ctl_status_messages[status];
}

const char* ctl_qp_status_message(int qp_status) {
  if (qp_status < 0 || qp_status >= CTL_QP_STATUS_COUNT) return "unknown QP status";
  return ctl_qp_status_messages[qp_status];
}

void ctl_reset(CtlState* s) {
  memset(s->x, 0, sizeof(s->x));
  s->ticks = 0;
  if (s->owner) {
    /* back to the generated workspaces' starting point: zero iterates and the initial rho
       (adaptive rho would otherwise carry over from a previous run in the same process) */
    int k;
    for (k = 0; k < CTL_NQP; ++k) osqp_cold_start(ctl_qp_table[k].pool[s->slot]);
    for (k = 0; k < CTL_NQP; ++k) osqp_update_rho(ctl_qp_table[k].pool[s->slot], ctl_qp_table[k].rho);
  }
}

int ctl_init(CtlState* s, const CtlParams* params) {
  int k, slot = -1;
  for (k = 0; k < CTL_NP; ++k)
    if (!is_finite(params->values[k])) return CTL_INIT_BAD_PARAMS;
  /* a state initialised again keeps its set (s may be uninitialised memory: only its address
     is compared) */
  for (k = 0; k < CTL_INSTANCES && slot < 0; ++k)
    if (pool_owner[k] == s) slot = k;
  for (k = 0; k < CTL_INSTANCES && slot < 0; ++k)
    if (claim_slot(s, k)) slot = k;
  if (slot < 0) return CTL_INIT_POOL_FULL;
  memset(s, 0, sizeof(*s));
  s->owner = 1;
  s->slot = slot;
  ctl_reset(s);
  return CTL_INIT_OK;
}

const char* ctl_init_message(int result) {
  switch (result) {
    case CTL_INIT_OK: return "ok";
    case CTL_INIT_BAD_PARAMS: return "a parameter is not finite";
    case CTL_INIT_POOL_FULL:
      return "every one of the spec's instances (its OSQP workspace pool) is in use in this process: "
             "release one, or generate the spec with more `instances`";
    default: return "unknown ctl_init result";
  }
}

void ctl_release(CtlState* s) {
  int k;
  for (k = 0; k < CTL_INSTANCES; ++k)
    if (pool_owner[k] == s) pool_owner[k] = 0;
  s->owner = 0;
}

/* Calls a generated function on the state's work area: `args` and `res` list its inputs and
   outputs in order (a null entry skips an output). */
typedef int (*CtlGeneratedFn)(const double**, double**, long long int*, double*, int);
static void call(CtlGeneratedFn f, CtlState* s, const double* const* args, int n_args, double* const* res, int n_res) {
  int k;
  for (k = 0; k < n_args && k < CTL_SZ_ARG; ++k) s->arg[k] = args[k];
  for (k = 0; k < n_res && k < CTL_SZ_RES; ++k) s->res[k] = res[k];
  f(s->arg, s->res, s->iw, s->w, 0);
}
#define ARGS(...) (const double* const[]){__VA_ARGS__}, (int)(sizeof((const double* const[]){__VA_ARGS__}) / sizeof(double*))
#define RES(...) (double* const[]){__VA_ARGS__}, (int)(sizeof((double* const[]){__VA_ARGS__}) / sizeof(double*))

static void clamp_bounds(double* l, double* u, int m) {
  int k;
  for (k = 0; k < m; ++k) {
    if (l[k] < -OSQP_INFTY) l[k] = -OSQP_INFTY;
    if (u[k] > OSQP_INFTY) u[k] = OSQP_INFTY;
  }
}

/* One QP of the tick (generated, CTL_QP_POOL_HEADER): its OSQP workspaces (one per instance:
   pool[state->slot]), sizes, constant sparsity (CSC, P upper), rho and data offsets. */
typedef CtlQpInfo QpInfo;

/* QP k's OSQP workspace of this state's instance. */
static OSQPSolver* qp_solver(const CtlState* s, int k) { return ctl_qp_table[k].pool[s->slot]; }

/* KKT residual, relative to the terms it sums (kkt_scale), up to which an exact solve is taken:
   rounding leaves ~1e-12 of them; an absolute 1e-7 refused answers to wrenches of kN. */
static const double EXACT_KKT_TOL = 1e-7;
/* solve_exact's verdict when it has none (numerical failure): OSQP decides. */
enum { EXACT_UNDECIDED = -1 };

static double max3(double a, double b, double c) { return a > b ? (a > c ? a : c) : (b > c ? b : c); }

/* |w|_inf over the friction QP's feasible set (codegen/control/friction_qp.py): -f_max <= f_x <= 0
   (9c), the pyramid's vertices on the cone |f_t| = mu |f_x| (9d), |m_x| <= lam |f_x| (9e),
   |m_y| <= delta_z / 2 |f_x| (9f), |m_z| <= delta_y / 2 |f_x| (9g). */
static double friction_solution_bound(const double* p) {
  const double c = max3(1.0, p[CTL_P_MU], max3(p[CTL_P_LAM], 0.5 * p[CTL_P_DELTA_Y], 0.5 * p[CTL_P_DELTA_Z]));
  return p[CTL_P_NORMAL_FORCE_MAX] * c;
}

/* A bound on |x|_inf of QP k's feasible points, for checking an infeasibility proof: the HQP
   levels are boxed by single-variable rows; the friction QP by its cones. */
static double solution_bound(const CtlState* s, const QpInfo* qp, const double* p, const double* l,
                             const double* u) {
  const double rows = qpd_row_box_bound(&s->qpd, qp->n, qp->m, s->A_dense, l, u);
  if (qp != &ctl_qp_table[QP_FRICTION]) return rows;
  return rows < friction_solution_bound(p) ? rows : friction_solution_bound(p);
}

/* P (both triangles, `shift` added to its diagonal) and A of QP `qp` dense, for qp_dual.c. */
static void densify(CtlState* s, const QpInfo* qp, const double* P, const double* A, double shift) {
  const int n = qp->n, m = qp->m;
  int j, k;
  memset(s->P_dense, 0, sizeof(double) * (size_t)(n * n));
  memset(s->A_dense, 0, sizeof(double) * (size_t)(m * n));
  for (j = 0; j < n; ++j) {
    for (k = qp->P_colptr[j]; k < qp->P_colptr[j + 1]; ++k) {
      const int i = qp->P_row[k];
      s->P_dense[i + n * j] = P[k];
      s->P_dense[j + n * i] = P[k];
    }
    s->P_dense[j + n * j] += shift;
    for (k = qp->A_colptr[j]; k < qp->A_colptr[j + 1]; ++k) s->A_dense[qp->A_row[k] * n + j] = A[k];
  }
}

/* The second exact attempt shifts P's diagonal by this times its largest entry (plus one): P only
   semidefinite (rho = 0 in (15), a vanishing regularisation in (9)) or too ill-conditioned for
   the first. The shift moves the optimum by about that much; the KKT check of the unshifted QP
   decides whether the answer is taken. */
static const double RETRY_SHIFT = 1e-10;

static double largest_diagonal(const QpInfo* qp, const double* P) {
  double big = 0.0;
  int j, k;
  for (j = 0; j < qp->n; ++j)
    for (k = qp->P_colptr[j]; k < qp->P_colptr[j + 1]; ++k)
      if (qp->P_row[k] == j && P[k] > big) big = P[k];
  return big;
}

static double abs_max(const double* v, int n) {
  double big = 0.0;
  int k;
  for (k = 0; k < n; ++k)
    if (fabs(v[k]) > big) big = fabs(v[k]);
  return big;
}

/* 1 + the largest term of the KKT residuals of (x, y): |P||x|, |q|, |A||y| (entrywise maxima). */
static double kkt_scale(const CtlState* s, const QpInfo* qp, const double* P, const double* q, const double* A,
                        const double* x) {
  const double px = abs_max(P, qp->p_nnz) * abs_max(x, qp->n);
  const double ay = abs_max(A, qp->a_nnz) * abs_max(s->dual, qp->m);
  const double qm = abs_max(q, qp->n);
  return 1.0 + (px > ay ? (px > qm ? px : qm) : (ay > qm ? ay : qm));
}

/* One exact solve with P's diagonal shifted by `shift`: SOLVED when the KKT conditions of the
   unshifted QP hold, INFEASIBLE when the solver's proof holds in the data (it does not involve
   P), else EXACT_UNDECIDED. */
static int exact_attempt(CtlState* s, const QpInfo* qp, const double* p, const double* P, const double* q,
                         const double* A, const double* l, const double* u, double* x, int* steps, double shift) {
  const int n = qp->n, m = qp->m;
  int st;
  densify(s, qp, P, A, shift);
  st = qpd_solve(&s->qpd, n, m, s->P_dense, q, s->A_dense, l, u, x, s->dual, steps);
  if (st == QPD_INFEASIBLE && qpd_infeasibility_proven(&s->qpd, n, s->A_dense, solution_bound(s, qp, p, l, u))) {
    memset(x, 0, sizeof(double) * (size_t)n); /* no answer; the task stage does not read it */
    return CTL_QP_STATUS_INFEASIBLE;
  }
  if (st != QPD_SOLVED) return EXACT_UNDECIDED;
  if (shift != 0.0) densify(s, qp, P, A, 0.0);
  const double kkt = qpd_kkt_error(n, m, s->P_dense, q, s->A_dense, l, u, x, s->dual);
  return kkt <= EXACT_KKT_TOL * kkt_scale(s, qp, P, q, A, x) ? CTL_QP_STATUS_SOLVED : EXACT_UNDECIDED;
}

/* The QP solved exactly (qp_dual.c) from this tick's data, with a shifted P if the first attempt
   decides nothing: SOLVED (OSQP is then warm-started from the answer), INFEASIBLE (proven) or
   EXACT_UNDECIDED. steps: both attempts' together. */
static int solve_exact(CtlState* s, const QpInfo* qp, const double* p, const double* P, const double* q,
                       const double* A, const double* l, const double* u, double* x, int* steps) {
  int verdict = exact_attempt(s, qp, p, P, q, A, l, u, x, steps, 0.0), more = 0;
  if (verdict == EXACT_UNDECIDED) {
    const double shift = RETRY_SHIFT * (1.0 + largest_diagonal(qp, P));
    verdict = exact_attempt(s, qp, p, P, q, A, l, u, x, &more, shift);
    *steps += more;
  }
  if (verdict == CTL_QP_STATUS_SOLVED) osqp_warm_start(qp->pool[s->slot], x, s->dual);
  return verdict;
}

/* QP k by OSQP (warm-started from the last tick, iterations capped at CTL_QP_*_ITER_LIMIT); maps
   OSQP's status onto CtlQpStatus. */
static int solve_osqp(OSQPSolver* solver, const QpInfo* qp, CtlOutput* out, int k, const double* P, const double* q,
                      const double* A, const double* l, const double* u, double* x) {
  int i, status;
  if (osqp_update_data_mat(solver, P, OSQP_NULL, qp->p_nnz, A, OSQP_NULL, qp->a_nnz) != 0) return CTL_QP_STATUS_FAILED;
  if (osqp_update_data_vec(solver, q, l, u) != 0) return CTL_QP_STATUS_FAILED;
  osqp_solve(solver);
  out->qp_iter[k] = (int)solver->info->iter;
  switch (solver->info->status_val) {
    case OSQP_SOLVED: status = CTL_QP_STATUS_SOLVED; break;
    case OSQP_MAX_ITER_REACHED: status = CTL_QP_STATUS_MAX_ITER; break;
    case OSQP_PRIMAL_INFEASIBLE:
    case OSQP_PRIMAL_INFEASIBLE_INACCURATE: status = CTL_QP_STATUS_INFEASIBLE; break;
    default: status = CTL_QP_STATUS_FAILED; break;
  }
  for (i = 0; i < qp->n; ++i) x[i] = solver->solution->x[i];
  if (status != CTL_QP_STATUS_SOLVED) osqp_cold_start(solver);  /* a failed iterate is no warm start */
  return status;
}

/* Every number of the QP's data finite (l, u may be infinite): else no solver has an answer. */
/* Beyond this the solvers' products overflow (a viscous friction of 1e300 in the fuzz corpus made
   level 2's q 1e300 times a velocity): such data is no QP of a robot, and fails at once too. */
#define QP_DATA_MAX 1e100

static int usable(double v) { return is_finite(v) && fabs(v) <= QP_DATA_MAX; }

static int finite_data(const QpInfo* qp, const double* P, const double* q, const double* A, const double* l,
                       const double* u) {
  int k;
  for (k = 0; k < qp->p_nnz; ++k)
    if (!usable(P[k])) return 0;
  for (k = 0; k < qp->a_nnz; ++k)
    if (!usable(A[k])) return 0;
  for (k = 0; k < qp->n; ++k)
    if (!usable(q[k])) return 0;
  for (k = 0; k < qp->m; ++k)
    if (l[k] != l[k] || u[k] != u[k]) return 0;
  return 1;
}

/* Solves QP `k` with this tick's data: exactly when the spec's qp_solver allows it and the exact
   methods (solve_exact) decide (solved or proven infeasible), else by OSQP; data that
   is not finite or beyond QP_DATA_MAX (an overflow upstream) fails at once (OSQP ran to its cap
   on it). */
static int solve(CtlState* s, CtlOutput* out, int k, const double* p, double* x) {
  const QpInfo* qp = &ctl_qp_table[k];
  const double *P = QP_DATA(s, k, P), *q = QP_DATA(s, k, q), *A = QP_DATA(s, k, A);
  double *l = QP_DATA(s, k, l), *u = QP_DATA(s, k, u);
  clamp_bounds(l, u, qp->m);
  if (!finite_data(qp, P, q, A, l, u)) return CTL_QP_STATUS_FAILED;
  if (CTL_QP_EXACT) {
    const int verdict = solve_exact(s, qp, p, P, q, A, l, u, x, &out->qp_exact_steps[k]);
    if (verdict != EXACT_UNDECIDED) return verdict;
  }
  out->qp_exact_steps[k] = -1;
  return solve_osqp(qp_solver(s, k), qp, out, k, P, q, A, l, u, x);
}

static int worse(int a, int b) { return a > b ? a : b; }

/* A level's optimum without its bounds (computed by the generated stage) is the QP's exact
   optimum when l <= A x <= u holds: take it, and warm-start the solver from it for the next
   tick. Level 1 has A = I; level 2 has A = N (n x 2, dense columns of the generated pattern). */
static int within_bounds_identity(const double* x, const double* l, const double* u, int n) {
  int k;
  for (k = 0; k < n; ++k)
    if (!(x[k] >= l[k] && x[k] <= u[k])) return 0;
  return 1;
}

/* Level 1's KKT conditions (A = I) at the last level1_active solve: the free variables within
   their bounds, the gradient pointing out of the box at each held one (or within `rounding` of
   zero: the gradient's own rounding error; any gradient where both bounds are one). */
static int level1_kkt(const CtlState* s, double rounding) {
  const double *al = QP_DATA(s, QP_LEVEL1, l), *au = QP_DATA(s, QP_LEVEL1, u); /* level 1's bounds */
  int k;
  for (k = 0; k < CTL_N; ++k) {
    if (s->fixed[k] == 0.0) {
      if (!(s->dq1_act[k] >= al[k] && s->dq1_act[k] <= au[k])) return 0;
    } else if (al[k] == au[k]) {
      continue; /* both bounds hold it: any gradient */
    } else if (s->x_fixed[k] == au[k]) {
      if (!(s->grad[k] <= rounding)) return 0;
    } else if (!(s->grad[k] >= -rounding)) {
      return 0;
    }
  }
  return 1;
}

/* Relative rounding of level 1's gradient P x + q (x within the box, which bounds it). */
static const double LEVEL1_GRAD_ROUNDING = 1e-12;

/* Holds at its bound each free variable of the last level1_active solve outside it; returns
   how many. */
static int hold_violated(CtlState* s) {
  const double *al = QP_DATA(s, QP_LEVEL1, l), *au = QP_DATA(s, QP_LEVEL1, u); /* level 1's bounds */
  int k, held = 0;
  for (k = 0; k < CTL_N; ++k) {
    const int low = s->dq1_act[k] < al[k], high = s->dq1_act[k] > au[k];
    if (s->fixed[k] != 0.0 || !(low || high)) continue;
    s->fixed[k] = 1.0;
    s->x_fixed[k] = low ? al[k] : au[k];
    held++;
  }
  return held;
}

/* Lets go of every held variable whose gradient pulls it into the box by more than its rounding;
   returns how many. */
static int release_pulled_in(CtlState* s, double rounding) {
  const double *al = QP_DATA(s, QP_LEVEL1, l), *au = QP_DATA(s, QP_LEVEL1, u); /* level 1's bounds */
  int k, released = 0;
  for (k = 0; k < CTL_N; ++k) {
    const double in = s->x_fixed[k] == au[k] ? s->grad[k] : -s->grad[k]; /* > 0: towards the inside */
    if (s->fixed[k] == 0.0 || al[k] == au[k] || !(in > rounding)) continue;
    s->fixed[k] = 0.0;
    s->x_fixed[k] = 0.0;
    released++;
  }
  return released;
}

/* Level 1 (A = I) by active-set steps on the box, when its bound-free optimum violates a bound:
   hold at its bound every variable the last solution put outside it, let go of every held one
   the gradient pulls back in (by more than its rounding), solve the free ones exactly with the
   held ones fixed (generated level1_active), until the KKT conditions hold: then it is the exact
   optimum. The golden sequence needs one solve (max_solves 1: the dual solver takes what one
   does not decide); data whose scale defeats the dual solver gets LEVEL1_ACTIVE_STEPS
   (level1_beyond_dual). Returns 1 when accepted. */
enum { LEVEL1_ACTIVE_STEPS = 7 };
static int level1_active_set(CtlState* s, int max_solves) {
  const double *al = QP_DATA(s, QP_LEVEL1, l), *au = QP_DATA(s, QP_LEVEL1, u); /* level 1's bounds */
  const double box = abs_max(al, CTL_N) + abs_max(au, CTL_N);
  const double rounding =
      LEVEL1_GRAD_ROUNDING * (1.0 + abs_max(QP_DATA(s, QP_LEVEL1, q), CTL_N) + abs_max(QP_DATA(s, QP_LEVEL1, P), CTL_QP_LEVEL1_P_NNZ) * box);
  double x;
  int k, step;
  if (!(rounding < INFINITY)) return 0; /* data that is not finite: no answer */
  for (k = 0; k < CTL_N; ++k) {
    x = clampd(s->dq1_free[k], al[k], au[k]);
    s->fixed[k] = x != s->dq1_free[k] ? 1.0 : 0.0;
    s->x_fixed[k] = s->fixed[k] != 0.0 ? x : 0.0;
  }
  for (step = 0; step < max_solves; ++step) {
    call(CTL_FN_LEVEL1_ACTIVE, s, ARGS(QP_DATA(s, QP_LEVEL1, P), QP_DATA(s, QP_LEVEL1, q), s->fixed, s->x_fixed), RES(s->dq1_act, s->grad));
    if (level1_kkt(s, rounding)) return 1;
    if (!(release_pulled_in(s, rounding) + hold_violated(s))) return 0;
  }
  return 0;
}

/* The dual solver starts from the bound-free optimum and steps back into the box: where that
   optimum is this many times farther out than the bounds (a commanded velocity of 1e30 from
   gains near the top of their range), the steps cancel every digit the KKT check needs. */
static const double DUAL_SCALE_LIMIT = 1e6;

static int level1_beyond_dual(const CtlState* s) {
  const double *al = QP_DATA(s, QP_LEVEL1, l), *au = QP_DATA(s, QP_LEVEL1, u); /* level 1's bounds */
  const double box = abs_max(al, CTL_N) + abs_max(au, CTL_N);
  return !(abs_max(s->dq1_free, CTL_N) <= DUAL_SCALE_LIMIT * (1.0 + box));
}

static int within_bounds_null(const double* Nnz, const double* z, const double* l, const double* u) {
  /* N's nonzeros in CSC order: column 0 holds the first arm's joints, column 1 the second's */
  int k, col, i = 0;
  const int per_col = CTL_QP_LEVEL2_A_NNZ / 2;
  for (col = 0; col < 2; ++col)
    for (k = 0; k < per_col; ++k, ++i) {
      const int row = col * per_col + k;
      const double v = Nnz[i] * z[col];
      if (!(v >= l[row] && v <= u[row])) return 0;
    }
  for (k = 2 * per_col; k < CTL_QP_LEVEL2_M; ++k)
    if (!(0.0 >= l[k] && 0.0 <= u[k])) return 0;
  return 1;
}

static void fill_output(CtlOutput* out) { CTL_OUTPUT_FROM_Y(out); }

/* The first parameter that is NaN or outside its allowed range (the spec's), or -1; also a
   joint admittance damping with dt B_j / Lambda_j >= 2, where the discrete (14) diverges (as
   ControllerSpec.validate checks it). */
int ctl_param_in_range(int k, double v) {
  const double lo = ctl_param_lo[k];
  return v <= ctl_param_hi[k] && (ctl_param_lo_open[k] ? v > lo : v >= lo) && is_finite(v);
}

static int bad_param(const double* p) {
  int k;
  for (k = 0; k < CTL_NP; ++k)
    if (!ctl_param_in_range(k, p[k])) return k;
  for (k = 0; k < CTL_N; ++k)
    if (!(CTL_DT * p[CTL_P_B_J + k] < 2.0 * p[CTL_P_LAMBDA_J + k])) return CTL_P_B_J + k;
  return -1;
}

/* Every output finite and the command within the limits (the stages guarantee the latter;
   this is the last line before the servos). */
static int output_ok(const double* y) {
  int k;
  for (k = 0; k < CTL_NY; ++k)
    if (!is_finite(y[k])) return 0;
  for (k = 0; k < CTL_N; ++k)
    if (!(y[CTL_Y_Q_CMD + k] >= ctl_q_min[k] && y[CTL_Y_Q_CMD + k] <= ctl_q_max[k])) return 0;
  return 1;
}

/* A tick that holds: the last command (or, before the first good tick, the measured q where it
   is finite), clamped into the limits; zero velocity; the state does not move. */
static void hold(const CtlState* s, CtlOutput* out) {
  int k;
  const int initialized = s->x[CTL_X_INITIALIZED] > 0.5;
  memset(out->y, 0, sizeof(out->y));
  for (k = 0; k < CTL_N; ++k) {
    double q = initialized ? s->x[CTL_X_Q_REF + k] : s->u[CTL_U_Q + k];
    if (!is_finite(q)) q = 0.5 * (ctl_q_min[k] + ctl_q_max[k]);
    out->y[CTL_Y_Q_CMD + k] = clampd(q, ctl_q_min[k], ctl_q_max[k]);
  }
  if (initialized) { /* the friction estimate is the state's: a held tick does not forget it */
    out->y[CTL_Y_MU_ESTIMATE] = s->x[CTL_X_MU_HAT];
    out->y[CTL_Y_MU_CONFIDENCE] = s->x[CTL_X_MU_CONF];
  }
  fill_output(out);
}

int ctl_step(CtlState* s, const CtlParams* params, const CtlInput* in, CtlOutput* out) {
  const double* p = params->values;
  double ok = 0.0;
  int status = CTL_OK, k;
  PROFILE_START;

  for (k = 0; k < CTL_NQP; ++k) {
    out->qp_status[k] = CTL_QP_STATUS_SKIPPED;
    out->qp_iter[k] = 0;
    out->qp_exact_steps[k] = -1;
  }
  out->bad_input_index = -1;
  out->bad_param_index = -1;
  CTL_INPUT_TO_U(in, s->u);

  if (!s->owner) {
    hold(s, out);
    out->status = CTL_NOT_INITIALIZED;
    return out->status;
  }

  out->bad_param_index = bad_param(p);
  if (out->bad_param_index >= 0) {
    hold(s, out);
    out->status = CTL_PARAM_OUT_OF_RANGE;
    return out->status;
  }

  call(CTL_FN_CHECK, s, ARGS(s->u), RES(&s->check_out[0], &s->check_out[1]));
  PROFILE_MARK(0);
  if (s->check_out[0] != 0.0) {
    hold(s, out);
    out->status = s->check_out[0] == 1.0 ? CTL_INPUT_NOT_FINITE : CTL_INPUT_OUT_OF_RANGE;
    out->bad_input_index = (int)s->check_out[1];
    return out->status;
  }

  call(CTL_FN_SENSE, s, ARGS(s->u, s->x, p), RES(s->c1, QP_ALL(s, QP_FRICTION), &s->friction_on));
  PROFILE_MARK(1);
  if (p[CTL_P_CONSTANT_MODE] > 0.5) {
    memset(s->w_opt, 0, sizeof(s->w_opt));
  } else if (s->friction_on < 0.5) {
    /* no contact to share a load in this mode (OPEN, APPROACH, CLOSE before both plates touch,
       RELEASE): QP (9) is not posed, so nothing can be infeasible there */
    memset(s->w_opt, 0, sizeof(s->w_opt));
    ok = 3.0;
  } else {
    const int st = solve(s, out, QP_FRICTION, p, s->w_opt);
    out->qp_status[QP_FRICTION] = st;
    ok = st == CTL_QP_STATUS_SOLVED ? 1.0 : (st == CTL_QP_STATUS_INFEASIBLE ? 2.0 : 0.0); /* as the task stage reads it */
    if (st == CTL_QP_STATUS_INFEASIBLE) status = worse(status, CTL_FRICTION_QP_INFEASIBLE);
    else if (st != CTL_QP_STATUS_SOLVED) status = worse(status, CTL_FRICTION_QP_FAILED);
  }

  PROFILE_MARK(2);
  call(CTL_FN_TASK, s, ARGS(s->u, p, s->c1, s->w_opt, &ok), RES(s->c2, QP_ALL(s, QP_LEVEL1), s->dq1_free));
  PROFILE_MARK(3);
  /* the closed-form shortcuts are exact solves too: qp_solver "osqp" leaves every QP to OSQP */
  if (CTL_QP_EXACT && within_bounds_identity(s->dq1_free, QP_DATA(s, QP_LEVEL1, l), QP_DATA(s, QP_LEVEL1, u), CTL_N)) {
    memcpy(s->dq1, s->dq1_free, sizeof(s->dq1));
    osqp_warm_start(qp_solver(s, QP_LEVEL1), s->dq1, OSQP_NULL);
    out->qp_status[QP_LEVEL1] = CTL_QP_STATUS_SOLVED;
    out->qp_exact_steps[QP_LEVEL1] = 0;
  } else if (CTL_QP_EXACT && level1_active_set(s, level1_beyond_dual(s) ? LEVEL1_ACTIVE_STEPS : 1)) {
    memcpy(s->dq1, s->dq1_act, sizeof(s->dq1));
    osqp_warm_start(qp_solver(s, QP_LEVEL1), s->dq1, OSQP_NULL);
    out->qp_status[QP_LEVEL1] = CTL_QP_STATUS_SOLVED;
    out->qp_exact_steps[QP_LEVEL1] = 0;
  } else {
    out->qp_status[QP_LEVEL1] = solve(s, out, QP_LEVEL1, p, s->dq1);
  }
  PROFILE_MARK(4);
  if (out->qp_status[QP_LEVEL1] != CTL_QP_STATUS_SOLVED) {
    status = worse(status, CTL_LEVEL1_FAILED);
    memset(s->dq1, 0, sizeof(s->dq1));
    memset(s->z, 0, sizeof(s->z));
  } else {
    /* level 2 moves along the null space of J_c: dq = dq1 + N z (the command stage forms it) */
    call(CTL_FN_NULLSPACE, s, ARGS(s->c2, s->dq1), RES(QP_ALL(s, QP_LEVEL2), s->z_free));
    PROFILE_MARK(5);
    if (CTL_QP_EXACT && within_bounds_null(QP_DATA(s, QP_LEVEL2, A), s->z_free, QP_DATA(s, QP_LEVEL2, l), QP_DATA(s, QP_LEVEL2, u))) {
      memcpy(s->z, s->z_free, sizeof(s->z));
      osqp_warm_start(qp_solver(s, QP_LEVEL2), s->z, OSQP_NULL);
      out->qp_status[QP_LEVEL2] = CTL_QP_STATUS_SOLVED;
      out->qp_exact_steps[QP_LEVEL2] = 0;
    } else {
      out->qp_status[QP_LEVEL2] = solve(s, out, QP_LEVEL2, p, s->z);
    }
    if (out->qp_status[QP_LEVEL2] != CTL_QP_STATUS_SOLVED) {
      status = worse(status, CTL_LEVEL2_FAILED);
      memset(s->z, 0, sizeof(s->z));
    }
  }

  PROFILE_MARK(6);
  call(CTL_FN_COMMAND, s, ARGS(s->u, p, s->c2, s->dq1, s->z), RES(out->y, s->x_next));
  PROFILE_MARK(7);
  if (!output_ok(out->y)) {
    hold(s, out);
    out->status = CTL_OUTPUT_NOT_FINITE;
    return out->status;
  }
  memcpy(s->x, s->x_next, sizeof(s->x));
  s->ticks++;
  fill_output(out);
  /* a lost object (latched in the state) is what the robot must know first, unless level 1
     failed: that hold outranks it */
  if (out->y[CTL_Y_OBJECT_LOST] > 0.5 && status != CTL_LEVEL1_FAILED) status = CTL_OBJECT_LOST;
  out->status = status;
  return status;
}
