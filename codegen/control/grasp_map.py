"""Grasp map G, internal-wrench map E-bar and Q = [G; E-bar], eqs. (3)-(6).

Contact wrenches W_i = [f_i; m_i] are the wrenches each plate applies to the object, in its
contact frame Sigma_i at the contact point. W_a = G W_c is the total object wrench at the
object origin p_a in base axes; W_r = E-bar W_c is the internal wrench in Sigma_1, so that
(E-bar W_c)_x > 0 is the squeeze. The contact kinematics (6) use the dual twists: xdot_i is
the twist of Sigma_i in its own axes, xdot_a that of the object point in base axes and
xdot_r the relative twist of Sigma_2 with respect to Sigma_1 in Sigma_1 axes.
"""

from __future__ import annotations

import casadi as ca

from codegen.control.so3 import midpoint, skew


def wrench_transform(R, p):
    """aX_b^* (6x6): a wrench [f; m] given in frame b -> frame a, with b's placement in a = (R, p)."""
    Z = ca.SX(3, 3)  # structural zeros
    return ca.vertcat(ca.horzcat(R, Z), ca.horzcat(skew(p) @ R, R))


def inverse_wrench_transform(R, p):
    """(aX_b^*)^-1 = bX_a^*: placement of a in b is (R^T, -R^T p)."""
    return wrench_transform(R.T, -R.T @ p)


def object_pose(p1, R1, p2, R2, R1a, R2a):
    """Object frame from the two contact frames: origin at the contact midpoint, orientation the
    geodesic midpoint of the two estimates R_i R_ia [m], (3x3)."""
    return (p1 + p2) / 2, midpoint(R1 @ R1a, R2 @ R2a)


def grasp_matrices(p1, R1, p2, R2, pa):
    """G (6x12), E-bar (6x12), Q (12x12) and Q^-1 from the contact placements (base frame) and
    the object origin pa [m]. Q^-1 is analytic: with W2' = 1X2* W2 (both in Sigma_1),
    W_a' = aX1*^-1 W_a = W1 + W2' and W_r = (W2' - W1) / 2."""
    Xa1 = wrench_transform(R1, p1 - pa)
    Xa2 = wrench_transform(R2, p2 - pa)
    X12 = wrench_transform(R1.T @ R2, R1.T @ (p2 - p1))
    I6 = ca.SX.eye(6)
    G = ca.horzcat(Xa1, Xa2)
    E = ca.horzcat(-0.5 * I6, 0.5 * X12)
    Q = ca.vertcat(G, E)
    Xa1_inv = inverse_wrench_transform(R1, p1 - pa)
    X12_inv = inverse_wrench_transform(R1.T @ R2, R1.T @ (p2 - p1))
    Q_inv = ca.vertcat(
        ca.horzcat(0.5 * Xa1_inv, -I6),
        ca.horzcat(0.5 * X12_inv @ Xa1_inv, X12_inv),
    )
    return G, E, Q, Q_inv
