"""Joint admittance, eq. (14), discretised with its own velocity state v:

    v_k = v_{k-1} + dt Lambda_j^-1 (tau_l_hat - B_j v_{k-1} - K_j (q - q_d)),   qdot~_c = v_k

(desired joint velocity and acceleration zero). Stable for dt * B_j / Lambda_j < 2.
"""

from __future__ import annotations


def joint_admittance(tau_l, v, q, q_d, Lambda_j, B_j, K_j, dt):
    """Returns the new admittance velocity [rad/s] (n): also the level-2 target qdot_c."""
    return v + dt * (tau_l - B_j * v - K_j * (q - q_d)) / Lambda_j
