"""Friction-cone QP, eq. (9): the least squeeze that keeps both contacts in the safe cones.

Decision variable w = W_c = [W_1; W_2] (12), each [f; m] in its contact frame (x normal, out of
the object, so a push on the object has f_x <= 0). In OSQP form
    min 1/2 w^T P w + q^T w   s.t.  l <= A w <= u
    P = 2 (e e^T + eps I), e^T = row x of E-bar: the squared squeeze (E-bar W_c)_x^2 + eps |W_c|^2
    rows 0..5   G w = W_a (the measured total object wrench, so the load stays carried)
    row 6       e^T w >= f_min: the least squeeze ever targeted (keeps contact with no load; it
                also keeps the optimum off the degenerate vertex w = 0, where ADMM stalls)
    per contact, in contact axes (15 rows each):
      -f_max <= f_x <= 0                                  (9c), with the most a plate may push
      n_k . (f_y, f_z) + mu cos(pi/K) f_x <= 0, k < K      (9d) the K-face pyramid inscribed in the
                                                          cone, vertices on the contact y and z axes
      +-m_x + lambda f_x <= 0                             (9e) torsion
      +-m_y + delta_z / 2 f_x <= 0                        (9f) centre of pressure inside the plate
      +-m_z + delta_y / 2 f_x <= 0                        (9g)
The answer W*_r,dx = e^T w*. An infeasible QP (more load than the safe cones can hold within
f_max) is reported by the solver's status, never as a number; the task stage then squeezes with
f_max, the most friction the plates can give (status FRICTION_QP_INFEASIBLE, a warning).
"""

from __future__ import annotations

import math

import casadi as ca

ROWS_PER_CONTACT_EXTRA = 7  # normal (1) + torsion (2) + centre of pressure (4)


def n_rows(cone_faces: int) -> int:
    return 7 + 2 * (cone_faces + ROWS_PER_CONTACT_EXTRA)


def contact_rows(mu, lam, delta_y, delta_z, f_max, cone_faces: int):
    """(rows (15x6 for K = 8), lower, upper) of one contact's constraints on [f; m]."""
    rows, lo, hi = [], [], []

    def row(fx=0, fy=0, fz=0, mx=0, my=0, mz=0):
        return ca.horzcat(fx, fy, fz, mx, my, mz)

    rows.append(row(fx=1))
    lo.append(-f_max)
    hi.append(0)
    shrink = math.cos(math.pi / cone_faces)
    for k in range(cone_faces):
        th = (2 * k + 1) * math.pi / cone_faces  # a vertex, not a face, on each contact axis
        rows.append(row(fx=mu * shrink, fy=math.cos(th), fz=math.sin(th)))
        lo.append(-ca.inf)
        hi.append(0)
    for sign in (1, -1):
        rows.append(row(fx=lam, mx=sign))
        lo.append(-ca.inf)
        hi.append(0)
    for sign in (1, -1):
        rows.append(row(fx=delta_z / 2, my=sign))
        lo.append(-ca.inf)
        hi.append(0)
    for sign in (1, -1):
        rows.append(row(fx=delta_y / 2, mz=sign))
        lo.append(-ca.inf)
        hi.append(0)
    return ca.vertcat(*rows), ca.vertcat(*lo), ca.vertcat(*hi)


def friction_qp_data(G, E, W_a, mu, lam, delta_y, delta_z, f_max, f_min, eps, cone_faces: int):
    """(P upper triangle 12x12, q 12, A, l, u) with a sparsity that does not depend on values."""
    e = E[0, :].T
    P = ca.sparsify(ca.triu(2 * (e @ e.T + eps * ca.SX.eye(12))))
    C, lo, hi = contact_rows(mu, lam, delta_y, delta_z, f_max, cone_faces)
    Z = ca.SX(C.shape[0], 6)  # structural zeros: each contact's rows touch its own wrench only
    A = ca.sparsify(ca.vertcat(G, e.T, ca.horzcat(C, Z), ca.horzcat(Z, C)))
    l = ca.vertcat(W_a, f_min, lo, lo)
    u = ca.vertcat(W_a, ca.inf, hi, hi)
    return P, ca.SX.zeros(12, 1), A, l, u
