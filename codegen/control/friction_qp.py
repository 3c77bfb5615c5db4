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
With the friction estimate on (friction_estimate.py) each contact's pyramid is turned about its
normal so that a vertex lies on the measured tangential force: the estimate measures the round
cone in that direction, and the unturned pyramid would ask up to 1 / cos(pi / K) (8 % for K = 8)
more squeeze for a load between its vertices (measured: a 0.56 N horizontal F/T bias turned the
load 5 degrees off the vertex, 3.4 % more squeeze).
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


def contact_rows(mu, lam, delta_y, delta_z, f_max, cone_faces: int, turn=(1.0, 0.0)):
    """(rows (15x6 for K = 8), lower, upper) of one contact's constraints on [f; m]; turn =
    (cos, sin) of the pyramid's rotation about the normal (a vertex on that direction)."""
    rows, lo, hi = [], [], []

    def row(fx=0, fy=0, fz=0, mx=0, my=0, mz=0):
        return ca.horzcat(fx, fy, fz, mx, my, mz)

    rows.append(row(fx=1))
    lo.append(-f_max)
    hi.append(0)
    shrink = math.cos(math.pi / cone_faces)
    for k in range(cone_faces):
        th = (2 * k + 1) * math.pi / cone_faces  # a vertex, not a face, on each contact axis
        c, s = turn
        cy, cz = math.cos(th) * c - math.sin(th) * s, math.sin(th) * c + math.cos(th) * s
        rows.append(row(fx=mu * shrink, fy=cy, fz=cz))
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


def friction_qp_data(G, E, W_a, mu, lam, delta_y, delta_z, f_max, f_min, eps, cone_faces: int, turns=None):
    """(P upper triangle 12x12, q 12, A, l, u) with a sparsity that does not depend on values.
    turns: per contact (cos, sin) of its pyramid's rotation about the normal (None: unturned,
    vertices on the contact y and z axes)."""
    e = E[0, :].T
    P = ca.sparsify(ca.triu(2 * (e @ e.T + eps * ca.SX.eye(12))))
    turns = turns or ((1.0, 0.0), (1.0, 0.0))
    C1, lo, hi = contact_rows(mu, lam, delta_y, delta_z, f_max, cone_faces, turns[0])
    C2, _, _ = contact_rows(mu, lam, delta_y, delta_z, f_max, cone_faces, turns[1])
    Z = ca.SX(C1.shape[0], 6)  # structural zeros: each contact's rows touch its own wrench only
    A = ca.sparsify(ca.vertcat(G, e.T, ca.horzcat(C1, Z), ca.horzcat(Z, C2)))
    l = ca.vertcat(W_a, f_min, lo, lo)
    u = ca.vertcat(W_a, ca.inf, hi, hi)
    return P, ca.SX.zeros(12, 1), A, l, u
