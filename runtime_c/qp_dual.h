/*
 * qp_dual.h: the exact solution of a small dense strictly convex QP
 *     min 1/2 x^T P x + q^T x   s.t.   l <= A x <= u      (rows with l = u are equalities)
 * by the dual active-set method of Goldfarb and Idnani (Math. Programming 27, 1983).
 *
 * It starts from the unconstrained minimum and adds the most violated constraint until none is
 * violated, keeping every multiplier of the right sign: a finite number of steps to the exact
 * optimum, or a proof of infeasibility. ctl.c solves each of its QPs (CTL_NQP) with it (after the
 * closed-form shortcuts) and checks the answer (qpd_kkt_error) or the proof
 * (qpd_infeasibility_proven) before taking it; OSQP solves only when neither holds. ADMM
 * needed hundreds to thousands of iterations on the friction QP (9) around load steps (and
 * thousands to call it infeasible); this takes at most a few dozen steps.
 *
 * Sizes are fixed at compile time (QPD_N_MAX, QPD_M_MAX); nothing allocates.
 */
#ifndef QP_DUAL_H
#define QP_DUAL_H

#include "ctl_generated.h"

/* Compiled once per spec (QPD_N_MAX is the spec's): each function is the spec's symbol. */
#define qpd_solve CTL_PREFIXED(qpd_solve)
#define qpd_infeasibility_proven CTL_PREFIXED(qpd_infeasibility_proven)
#define qpd_row_box_bound CTL_PREFIXED(qpd_row_box_bound)
#define qpd_work_size CTL_PREFIXED(qpd_work_size)
#define qpd_kkt_error CTL_PREFIXED(qpd_kkt_error)

#ifdef __cplusplus
extern "C" {
#endif

/* large enough for each of the controller's QPs (the generated maxima) */
#define QPD_N_MAX CTL_QP_N_MAX /* the spec's largest QP (generated) */
#define QPD_M_MAX CTL_QP_M_MAX
#define QPD_C_MAX (2 * QPD_M_MAX) /* a two-sided row gives two one-sided constraints */

/* A bound at or beyond this magnitude is absent (OSQP's infinity is 1e30). */
#define QPD_INFINITY 1e20

typedef enum {
  QPD_SOLVED = 0,
  QPD_INFEASIBLE = 1,   /* no x satisfies the constraints (check the proof: qpd_infeasibility_proven) */
  QPD_NOT_CONVEX = 2,   /* P is not positive definite */
  QPD_DEPENDENT = 3,    /* a constraint's normal could not join the active ones (rounding) */
  QPD_ITER_LIMIT = 4,   /* more steps than QPD_C_MAX + QPD_N_MAX (rounding), no answer */
  QPD_BAD_SIZE = 5      /* n or m exceeds the compiled maxima */
} QpdStatus;

typedef struct {
  double J[QPD_N_MAX * QPD_N_MAX];   /* L^-T rotated so its first columns span the active normals */
  double R[QPD_N_MAX * QPD_N_MAX];   /* upper triangular: J^T N_active = [R; 0] */
  double d[QPD_N_MAX], z[QPD_N_MAX], r[QPD_N_MAX], np[QPD_N_MAX];
  double mult[QPD_N_MAX];            /* multipliers of the active constraints, in active order */
  int active[QPD_N_MAX];             /* active constraints (indices into the list below) */
  int in_active[QPD_C_MAX];
  /* the constraint list: n_j^T x >= b_j (or = b_j), n_j = side_j * A[row_j, :] */
  int row[QPD_C_MAX];
  /* each row's nonzero columns (rows of the controller's QPs touch few variables) */
  int nz_count[QPD_M_MAX], nz_col[QPD_M_MAX][QPD_N_MAX];
  int np_row;                        /* the row of the normal in np */
  double side[QPD_C_MAX], b[QPD_C_MAX];
  int n_eq, n_con;
  /* after QPD_INFEASIBLE, the proof: constraint cert_con is violated and its normal is the active
     normals (n_active of them) times r, r <= 0 on the inequalities (qpd_infeasibility_proven) */
  int cert_con, n_active;
} QpdWork;

/* P: n x n, full (both triangles), column-major. A: m x n, row-major. y: OSQP's duals (m), so
   that P x + q + A^T y = 0 with y < 0 at an active lower and y > 0 at an active upper bound.
   iterations: constraints added and dropped (also on QPD_INFEASIBLE). Returns a QpdStatus; x and y
   only on QPD_SOLVED. */
int qpd_solve(QpdWork* w, int n, int m, const double* P, const double* q, const double* A, const double* l,
              const double* u, double* x, double* y, int* iterations);

/* After QPD_INFEASIBLE: 1 when the solver's proof of infeasibility holds in the data itself (A as
   given to qpd_solve), 0 when rounding may have made it. x_bound: a bound on |x|_inf of every
   feasible x (qpd_row_box_bound, or what the caller knows of its QP); INFINITY proves nothing. */
int qpd_infeasibility_proven(const QpdWork* w, int n, const double* A, double x_bound);

/* The bound on |x|_inf that the rows with a single nonzero imply (each variable's tightest such
   row with both sides finite), or INFINITY when some variable has none. After a qpd_solve of the
   same A (its row patterns are in w). */
double qpd_row_box_bound(const QpdWork* w, int n, int m, const double* A, const double* l, const double* u);

/* sizeof(QpdWork), for bindings. */
unsigned long qpd_work_size(void);

/* The largest KKT residual of (x, y): bound violation of A x, stationarity |P x + q + A^T y|,
   a dual of the wrong sign, complementarity |y_k| * (distance to the bound it pushes on). */
double qpd_kkt_error(int n, int m, const double* P, const double* q, const double* A, const double* l,
                     const double* u, const double* x, const double* y);

#ifdef __cplusplus
}
#endif

#endif /* QP_DUAL_H */
