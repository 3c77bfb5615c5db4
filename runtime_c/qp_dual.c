/*
 * qp_dual.c: Goldfarb-Idnani dual active-set QP solver (see qp_dual.h).
 *
 * Notation: P = L L^T; J starts as L^-T, so J J^T = P^-1 always (only orthogonal rotations are
 * applied to it). With the active normals N (n x q): J^T N = [R; 0], R upper triangular. For a
 * normal n+, d = J^T n+ splits into d1 (first q) and d2: z = J2 d2 is the primal step that keeps
 * the active constraints, r = R^-1 d1 how the active multipliers change per unit of n+'s.
 */
#include "qp_dual.h"

#include <math.h>
#include <string.h>

#define J_(i, j) w->J[(i) + QPD_N_MAX * (j)]
#define R_(i, j) w->R[(i) + QPD_N_MAX * (j)]

/* Feasibility tolerance on n_j^T x - b_j [units of the row]: far below the 1e-6 N the friction
   cones must hold to, far above rounding at these magnitudes (tens of N). */
static const double FEAS_TOL = 1e-9;
/* A normal whose part outside the active normals' span (|d2| / |d|) is below this is taken as
   dependent on them: no primal step along it, and it cannot join the active set. */
static const double DEPENDENT_TOL = 1e-9;

static double dot(const double* a, const double* b, int n) {
  double s = 0.0;
  int k;
  for (k = 0; k < n; ++k) s += a[k] * b[k];
  return s;
}

/* P = L L^T in place of J's storage, then J = L^-T. Returns 0 if P is not positive definite. */
static int factor(QpdWork* w, int n, const double* P) {
  double L[QPD_N_MAX * QPD_N_MAX];
  int i, j, k;
  for (j = 0; j < n; ++j) {
    double s = P[j + n * j];
    for (k = 0; k < j; ++k) s -= L[j + QPD_N_MAX * k] * L[j + QPD_N_MAX * k];
    if (!(s > 0.0)) return 0;
    L[j + QPD_N_MAX * j] = sqrt(s);
    for (i = j + 1; i < n; ++i) {
      double t = P[i + n * j];
      for (k = 0; k < j; ++k) t -= L[i + QPD_N_MAX * k] * L[j + QPD_N_MAX * k];
      L[i + QPD_N_MAX * j] = t / L[j + QPD_N_MAX * j];
    }
  }
  /* J = L^-T: column j of J^T = L^-1 e_j ... solve L X = I column by column, J = X^T */
  memset(w->J, 0, sizeof(w->J));
  for (j = 0; j < n; ++j) {
    for (i = j; i < n; ++i) {
      double t = (i == j) ? 1.0 : 0.0;
      for (k = j; k < i; ++k) t -= L[i + QPD_N_MAX * k] * J_(j, k);
      J_(j, i) = t / L[i + QPD_N_MAX * i]; /* X[i, j] stored transposed */
    }
  }
  return 1;
}

/* d = J^T n+, z = J2 d2, r = R^-1 d1 for q active constraints. Returns z^T n+ = |d2|^2, or 0
   when n+ depends on the active normals. */
static double directions(QpdWork* w, int n, int q) {
  double dd = 0.0, d2 = 0.0;
  const int* nz = w->nz_col[w->np_row];
  const int cnt = w->nz_count[w->np_row];
  int i, k;
  for (k = 0; k < n; ++k) {
    double s = 0.0;
    for (i = 0; i < cnt; ++i) s += J_(nz[i], k) * w->np[nz[i]];
    w->d[k] = s;
    dd += s * s;
    if (k >= q) d2 += s * s;
  }
  for (i = 0; i < n; ++i) w->z[i] = 0.0;
  for (k = q; k < n; ++k) /* column by column: J is stored by columns */
    for (i = 0; i < n; ++i) w->z[i] += J_(i, k) * w->d[k];
  for (i = q - 1; i >= 0; --i) {
    double s = w->d[i];
    for (k = i + 1; k < q; ++k) s -= R_(i, k) * w->r[k];
    w->r[i] = s / R_(i, i);
  }
  return d2 > DEPENDENT_TOL * DEPENDENT_TOL * dd ? d2 : 0.0;
}

/* Rotates J's columns a, b by (c, s): col_a <- c a + s b, col_b <- -s a + c b. */
static void rotate_J(QpdWork* w, int n, int a, int b, double c, double s) {
  int i;
  for (i = 0; i < n; ++i) {
    const double ja = J_(i, a), jb = J_(i, b);
    J_(i, a) = c * ja + s * jb;
    J_(i, b) = -s * ja + c * jb;
  }
}

/* Appends the constraint whose d = J^T n+ was just computed. Returns 0 when n+ depends on the
   active normals. */
static int add_constraint(QpdWork* w, int n, int* q) {
  int j, i;
  const double dd = dot(w->d, w->d, n);
  for (j = n - 1; j > *q; --j) {
    const double a = w->d[j - 1], b = w->d[j];
    double h;
    if (b == 0.0) continue;
    h = sqrt(a * a + b * b); /* an overflow (absurd data) ends in the KKT check failing */
    w->d[j - 1] = h;
    w->d[j] = 0.0;
    rotate_J(w, n, j - 1, j, a / h, b / h);
  }
  if (!(w->d[*q] * w->d[*q] > DEPENDENT_TOL * DEPENDENT_TOL * dd)) return 0;
  for (i = 0; i <= *q; ++i) R_(i, *q) = w->d[i];
  ++*q;
  return 1;
}

/* Drops active position l and restores R to triangular with rotations (applied to J too). */
static void drop_constraint(QpdWork* w, int n, int* q, int l) {
  int i, j, k;
  w->in_active[w->active[l]] = 0;
  for (k = l; k < *q - 1; ++k) {
    w->active[k] = w->active[k + 1];
    w->mult[k] = w->mult[k + 1];
    for (i = 0; i < n; ++i) R_(i, k) = R_(i, k + 1);
  }
  --*q;
  for (j = l; j < *q; ++j) {
    const double a = R_(j, j), b = R_(j + 1, j);
    double h, c, s;
    if (b == 0.0) continue;
    h = sqrt(a * a + b * b); /* an overflow (absurd data) ends in the KKT check failing */
    c = a / h;
    s = b / h;
    R_(j, j) = h;
    R_(j + 1, j) = 0.0;
    for (k = j + 1; k < *q; ++k) {
      const double ra = R_(j, k), rb = R_(j + 1, k);
      R_(j, k) = c * ra + s * rb;
      R_(j + 1, k) = -s * ra + c * rb;
    }
    rotate_J(w, n, j, j + 1, c, s);
  }
}

static void load_normal(QpdWork* w, int n, const double* A, int c) {
  int k;
  const double* a = A + (long)w->row[c] * n;
  for (k = 0; k < n; ++k) w->np[k] = w->side[c] * a[k];
  w->np_row = w->row[c];
}

static double slack(const QpdWork* w, int n, const double* A, const double* x, int c) {
  const int r = w->row[c], cnt = w->nz_count[r];
  const int* nz = w->nz_col[r];
  const double* a = A + (long)r * n;
  double s = 0.0;
  int k;
  for (k = 0; k < cnt; ++k) s += a[nz[k]] * x[nz[k]];
  return w->side[c] * s - w->b[c];
}

/* Relative rounding allowed in the proof's sums (n+1 <= 15 terms: a few 1e-16 each). */
static const double PROOF_ROUNDING = 1e-12;

/* Farkas: with lambda = 1 on the violated constraint and -r_i >= 0 on the active inequalities,
   every feasible x has e^T x >= gap for e = sum lambda_j n_j and gap = sum lambda_j b_j. In exact
   arithmetic e = 0 < gap: a contradiction. Here e is rounding, so the proof stands when gap beats
   |e|_1 x_bound and the sums' own rounding: no feasible x with |x|_inf <= x_bound can exist (an
   infinite x_bound leaves only proofs whose e is exactly zero). */
int qpd_infeasibility_proven(const QpdWork* w, int n, const double* A, double x_bound) {
  double e[QPD_N_MAX] = {0}, gap = 0.0, scale_n = 0.0, scale_b = 0.0, e1 = 0.0, e_allowed;
  int i, k;
  for (i = -1; i < w->n_active; ++i) {
    const int c = i < 0 ? w->cert_con : w->active[i];
    const double lambda = i < 0 ? 1.0 : -w->r[i];
    const double* a = A + (long)w->row[c] * n;
    if (c >= w->n_eq && !(lambda >= 0.0)) return 0; /* an inequality would have to push back */
    for (k = 0; k < n; ++k) {
      const double t = lambda * w->side[c] * a[k];
      e[k] += t;
      scale_n += fabs(t);
    }
    gap += lambda * w->b[c];
    scale_b += fabs(lambda * w->b[c]);
  }
  for (k = 0; k < n; ++k) e1 += fabs(e[k]);
  /* a violated equality among equalities only: every multiplier is free in sign, so is the gap's */
  if (w->cert_con < w->n_eq) gap = fabs(gap);
  e_allowed = e1 + PROOF_ROUNDING * scale_n;
  return gap > (e_allowed > 0.0 ? x_bound * e_allowed : 0.0) + PROOF_ROUNDING * scale_b;
}

double qpd_row_box_bound(const QpdWork* w, int n, int m, const double* A, const double* l, const double* u) {
  double best[QPD_N_MAX], bound = 0.0;
  int i, k;
  for (i = 0; i < n; ++i) best[i] = INFINITY;
  for (k = 0; k < m; ++k) {
    const int i0 = w->nz_col[k][0];
    if (w->nz_count[k] != 1 || !(l[k] > -QPD_INFINITY && u[k] < QPD_INFINITY)) continue;
    best[i0] = fmin(best[i0], fmax(fabs(l[k]), fabs(u[k])) / fabs(A[(long)k * n + i0]));
  }
  for (i = 0; i < n; ++i) bound = fmax(bound, best[i]);
  return bound;
}

unsigned long qpd_work_size(void) { return (unsigned long)sizeof(QpdWork); }

int qpd_solve(QpdWork* w, int n, int m, const double* P, const double* q_lin, const double* A, const double* l,
              const double* u, double* x, double* y, int* iterations) {
  int i, k, q = 0, steps = 0;
  const int step_limit = QPD_C_MAX + QPD_N_MAX;
  *iterations = 0;
  if (n > QPD_N_MAX || m > QPD_M_MAX || n <= 0 || m < 0) return QPD_BAD_SIZE;
  if (!factor(w, n, P)) return QPD_NOT_CONVEX;

  for (k = 0; k < m; ++k) {
    w->nz_count[k] = 0;
    for (i = 0; i < n; ++i)
      if (A[(long)k * n + i] != 0.0) w->nz_col[k][w->nz_count[k]++] = i;
  }
  /* the constraint list: equalities first, then each finite side of the other rows */
  w->n_con = 0;
  for (k = 0; k < m; ++k)
    if (l[k] == u[k]) {
      w->row[w->n_con] = k, w->side[w->n_con] = 1.0, w->b[w->n_con] = u[k];
      ++w->n_con;
    }
  w->n_eq = w->n_con;
  for (k = 0; k < m; ++k) {
    if (l[k] == u[k]) continue;
    if (l[k] > -QPD_INFINITY) w->row[w->n_con] = k, w->side[w->n_con] = 1.0, w->b[w->n_con] = l[k], ++w->n_con;
    if (u[k] < QPD_INFINITY) w->row[w->n_con] = k, w->side[w->n_con] = -1.0, w->b[w->n_con] = -u[k], ++w->n_con;
  }
  memset(w->in_active, 0, sizeof(int) * (size_t)w->n_con);

  /* unconstrained minimum x = -J J^T q */
  for (k = 0; k < n; ++k) w->d[k] = -dot(&J_(0, k), q_lin, n);
  for (i = 0; i < n; ++i) {
    double s = 0.0;
    for (k = 0; k < n; ++k) s += J_(i, k) * w->d[k];
    x[i] = s;
  }

  /* equalities: full steps onto each, their multipliers free in sign */
  for (k = 0; k < w->n_eq; ++k) {
    double t;
    load_normal(w, n, A, k);
    {
      const double zn = directions(w, n, q), sk = slack(w, n, A, x, k);
      if (!(zn > 0.0)) {
        /* a combination of the equalities before it: redundant where it holds, else the proof */
        if (fabs(sk) <= FEAS_TOL) continue;
        w->cert_con = k;
        w->n_active = q;
        return QPD_INFEASIBLE;
      }
      t = -sk / zn;
    }
    for (i = 0; i < n; ++i) x[i] += t * w->z[i];
    for (i = 0; i < q; ++i) w->mult[i] -= t * w->r[i];
    w->mult[q] = t;
    w->active[q] = k;
    if (!add_constraint(w, n, &q)) return QPD_DEPENDENT;
    w->in_active[k] = 1;
  }

  for (;;) {
    /* the most violated inequality */
    int p = -1;
    double sp = -FEAS_TOL, mult_p = 0.0;
    for (k = w->n_eq; k < w->n_con; ++k) {
      if (w->in_active[k]) continue;
      {
        const double s = slack(w, n, A, x, k);
        if (s < sp) sp = s, p = k;
      }
    }
    if (p < 0) break;
    load_normal(w, n, A, p);
    for (;;) {
      double t1 = INFINITY, t2 = INFINITY, t;
      int drop = -1;
      if (++steps > step_limit) return QPD_ITER_LIMIT;
      const double zn = directions(w, n, q);
      for (i = 0; i < q; ++i)
        if (w->active[i] >= w->n_eq && w->r[i] > 0.0 && w->mult[i] / w->r[i] < t1) t1 = w->mult[i] / w->r[i], drop = i;
      if (zn > 0.0) t2 = -sp / zn;
      t = t1 < t2 ? t1 : t2;
      if (!(t < INFINITY)) {
        /* n+ depends on the active normals and no multiplier can give way: the proof */
        w->cert_con = p;
        w->n_active = q;
        *iterations = steps;
        return QPD_INFEASIBLE;
      }
      for (i = 0; i < q; ++i) w->mult[i] -= t * w->r[i];
      mult_p += t;
      if (t2 < INFINITY) {
        for (i = 0; i < n; ++i) x[i] += t * w->z[i];
      }
      if (t2 <= t1) {
        /* full step: p becomes active */
        w->mult[q] = mult_p;
        w->active[q] = p;
        if (!add_constraint(w, n, &q)) return QPD_DEPENDENT;
        w->in_active[p] = 1;
        break;
      }
      /* partial step: a blocking multiplier reached zero; drop it and go on towards p */
      w->mult[drop] = 0.0;
      drop_constraint(w, n, &q, drop);
      sp = slack(w, n, A, x, p); /* still < 0: the partial step stopped short of p */
    }
  }

  /* OSQP's duals: P x + q + A^T y = 0 and n_j = side_j a_row: y_row = -side_j mult_j */
  memset(y, 0, sizeof(double) * (size_t)m);
  for (i = 0; i < q; ++i) y[w->row[w->active[i]]] -= w->side[w->active[i]] * w->mult[i];
  *iterations = steps;
  return QPD_SOLVED;
}

double qpd_kkt_error(int n, int m, const double* P, const double* q, const double* A, const double* l,
                     const double* u, const double* x, const double* y) {
  double err = 0.0, g[QPD_N_MAX];
  int i, k;
  for (i = 0; i < n; ++i) g[i] = q[i];
  for (k = 0; k < n; ++k) /* column by column: P is stored by columns */
    for (i = 0; i < n; ++i) g[i] += P[i + n * k] * x[k];
  for (k = 0; k < m; ++k) {
    const double* a = A + (long)k * n;
    const double ax = dot(a, x, n);
    double e = 0.0;
    for (i = 0; i < n; ++i) g[i] += a[i] * y[k];
    if (ax < l[k]) e = l[k] - ax;
    if (ax > u[k]) e = ax - u[k];
    /* a negative dual pushes on the lower bound, a positive one on the upper */
    if (y[k] < 0.0) e = fmax(e, l[k] > -QPD_INFINITY ? -y[k] * fabs(ax - l[k]) : INFINITY);
    if (y[k] > 0.0) e = fmax(e, u[k] < QPD_INFINITY ? y[k] * fabs(u[k] - ax) : INFINITY);
    if (!(e <= err)) err = e; /* NaN propagates as a failure */
  }
  for (i = 0; i < n; ++i)
    if (!(fabs(g[i]) <= err)) err = fabs(g[i]);
  return err;
}
