"""Generalized momentum observer, eq. (13), in discrete time, and the arm disturbance torque.

    r = K (M qdot - s),  s_k = s_{k-1} + dt (tau + C^T qdot - g - tau_f + r_{k-1}),  s_0 = M(q_0) qdot_0
    tau_ext_hat = r,   tau_l_hat = tau_ext_hat + J_c^T W_c   (W_c in base axes, eq. (12))

M qdot - 2C skew-symmetric makes C^T qdot the only velocity term (no joint acceleration).
tau: measured joint torque [N m]; tau_f: viscous + Coulomb friction model with a smooth sign.
"""

from __future__ import annotations

import casadi as ca


def friction_torque(dq, viscous, coulomb, v_scale):
    """tau_f [N m] (n)."""
    return viscous * dq + coulomb * ca.tanh(dq / v_scale)


def momentum_observer(M, C, g, tau, tau_f, dq, s, r_prev, K, dt):
    """Returns (tau_ext_hat (n) [N m], new s (n) [N m s])."""
    s_new = s + dt * (tau + C.T @ dq - g - tau_f + r_prev)
    r = K * (M @ dq - s_new)
    return r, s_new
