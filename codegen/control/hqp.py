"""The two levels of the hierarchical QP, eqs. (15) and (16), in OSQP form
min 1/2 x^T P x + q^T x s.t. l <= A x <= u, x = qdot (n) [rad/s].

Bounds (15): b_m = max(qdot_min, (q_min - q_ref)/dt), b_M = min(qdot_max, (q_max - q_ref)/dt),
where q_ref is the last position command (the robot is position-controlled, q_cmd = q_ref +
dt qdot), so every command stays inside the position limits; they are then narrowed so that
q_cmd leads the measured q by at most max_command_lead, never past the limits' band.

Level 1 (15): min |J_c qdot - xdot_cmd|^2 + rho |qdot|^2, b_m <= qdot <= b_M
    P = J_c^T J_c + rho I, q = -J_c^T xdot_cmd, A = I
Level 2 (16): min |qdot - qdot_c|^2, J_c qdot = J_c qdot_1*, b_m <= qdot <= b_M
    P = I, q = -qdot_c, A = [J_c; I]
J_c and xdot_cmd in base axes (J_c is LOCAL_WORLD_ALIGNED).
"""

from __future__ import annotations

import casadi as ca


def velocity_bounds(q, q_ref, q_min, q_max, v_max, lead, dt):
    """(b_m, b_M) [rad/s] (n), with b_m <= 0 <= b_M whenever q_ref is within the limits."""
    lo = ca.fmax(-v_max, (q_min - q_ref) / dt)
    hi = ca.fmin(v_max, (q_max - q_ref) / dt)
    lo2 = ca.fmax(lo, ca.fmin(hi, (q - lead - q_ref) / dt))
    hi2 = ca.fmin(hi, ca.fmax(lo2, (q + lead - q_ref) / dt))
    return lo2, hi2


def level1_data(J_c, xdot_cmd, b_m, b_M, rho):
    n = J_c.shape[1]
    P = ca.triu(J_c.T @ J_c + rho * ca.SX.eye(n))
    return P, -J_c.T @ xdot_cmd, ca.SX.eye(n), b_m, b_M


def level2_data(J_c, dq1, dq_c, b_m, b_M):
    n = J_c.shape[1]
    task = J_c @ dq1
    return ca.SX.eye(n), -dq_c, ca.vertcat(J_c, ca.SX.eye(n)), ca.vertcat(task, b_m), ca.vertcat(task, b_M)
