"""Joint admittance, eq. (14), discretised with its own velocity state v:

    v_k = v_{k-1} + dt Lambda_j^-1 (tau_l_hat - B_j v_{k-1} - K_j (q - q_d)),   qdot~_c = v_k

(desired joint velocity and acceleration zero). Stable for dt * B_j / Lambda_j < 2.

The paper's B_j q~dot damps the measured joint velocity; here the admittance's own v is damped
(the two agree while the servos track). joint_damping_measured = 1 takes the measured dq.
Measured (generated C, MuJoCo): push-arm 1x and 2x, push-both with 3x noise, joint-limit: the
same to 0.13 mm of slip and 0.2 mm of box motion; with 5 ms of latency joint-limit slips 0.97 mm
on dq against 0.66 mm on v (dq lags the command by the servo and the latency). Default v.
"""

from __future__ import annotations


def joint_admittance(tau_l, v, q, q_d, Lambda_j, B_j, K_j, dt, dq=None, on_measured=0.0):
    """Returns the new admittance velocity [rad/s] (n): also the level-2 target qdot_c. With
    on_measured = 1 the damping acts on the measured joint velocity dq instead of v."""
    damped = v if dq is None else on_measured * dq + (1 - on_measured) * v
    return v + dt * (tau_l - B_j * damped - K_j * (q - q_d)) / Lambda_j
