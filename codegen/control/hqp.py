"""The two levels of the hierarchical QP, eqs. (15) and (16), in OSQP form
min 1/2 x^T P x + q^T x s.t. l <= A x <= u, x = qdot (n) [rad/s].

Bounds (15): b_m = max(qdot_min, (q_min - q_ref)/dt), b_M = min(qdot_max, (q_max - q_ref)/dt),
where q_ref is the last position command (the robot is position-controlled, q_cmd = q_ref +
dt qdot), so every command stays inside the position limits; they are then narrowed so that
q_cmd leads the measured q by at most max_command_lead, never past the limits' band.

Level 1 (15): min |J_c qdot - xdot_cmd|^2 + rho |qdot|^2, b_m <= qdot <= b_M
    P = J_c^T J_c + rho I, q = -J_c^T xdot_cmd, A = I
Level 2 (16): min |qdot - qdot_c|^2, J_c qdot = J_c qdot_1*, b_m <= qdot <= b_M, solved on
    the null space of J_c: qdot = qdot_1* + N z, N = [n_left, n_right] (n x 2), the unit null
    vector of each arm's 6x7 contact Jacobian (generalized cross product of its rows). The
    equality then holds exactly whatever the solver's tolerance, and the QP has 2 variables:
    P = N^T N, q = N^T (qdot_1* - qdot_c), A = N, l = min(b_m - qdot_1*, 0), u = max(b_M - qdot_1*, 0).
J_c and xdot_cmd in base axes (J_c is LOCAL_WORLD_ALIGNED).

Arms of 6 joints (a UR5) have no null space: a 6x6 contact Jacobian maps qdot onto the whole
contact twist, so J_c qdot = J_c qdot_1* leaves nothing to choose. Level 2 then degenerates
cleanly: that arm's null vector is the zero vector (as for a 7-joint arm at a singularity), so
N keeps its shape n x 2 and its sparsity (the runtime, the generated code and the QP
workspaces are the same for 6 and 7 joints), the QP's P is 1e-12 I, q = 0, A = 0, z = 0 is its
exact optimum (level2_exact returns it, the runtime takes it without a solve), and the command
is level 1's result: qdot = qdot_1* (priority violation 0). The joint admittance (14) still
runs but steers nothing: on such an arm the null-space task is void. Other arm lengths are
refused (ControllerSpec.validate): below 6 joints the contact task is not achievable, above 7
the null space is more than one vector.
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


ARM_JOINTS = (6, 7)  # the arm lengths level 2 handles: no null space, or one null vector


def arm_null_vector(J_arm):
    """Unit vector spanning the null space of a 6x7 Jacobian (zero at a singularity): the
    generalized cross product of its rows, n_k = (-1)^k det(J without column k). A 6x6
    Jacobian has no null space: the zero vector (level 2 then keeps level 1's answer)."""
    rows, cols = J_arm.shape
    if (rows, cols) == (6, 6):
        return ca.SX.zeros(cols)
    if (rows, cols) != (6, 7):
        raise ValueError(
            f"level 2 needs each arm's contact Jacobian to be 6x7 (one redundant joint) or 6x6 (none),"
            f" got {rows}x{cols}"
        )
    n = ca.vertcat(*[(-1) ** k * ca.det(ca.horzcat(J_arm[:, :k], J_arm[:, k + 1 :])) for k in range(cols)])
    norm = ca.norm_2(n)
    return ca.if_else(norm > 1e-12, n / ca.fmax(norm, 1e-12), ca.SX.zeros(cols))


def null_basis(J_c, n_left: int):
    """N (n x 2): the left arm's null vector in the left joints, the right arm's in the right."""
    n = J_c.shape[1]
    nl = arm_null_vector(J_c[0:6, 0:n_left])
    nr = arm_null_vector(J_c[6:12, n_left:n])
    return ca.vertcat(ca.horzcat(nl, ca.SX(n_left, 1)), ca.horzcat(ca.SX(n - n_left, 1), nr))


def level1_free(J_c, xdot_cmd, rho, n_left: int):
    """Level 1's optimum without its bounds, J^T (J J^T + rho I)^-1 xdot per arm (J_c is block
    diagonal): where it satisfies every bound it is the QP's exact optimum (KKT with no active
    bound), so the runtime takes it and skips the iterative solve."""
    n = J_c.shape[1]
    parts = []
    for rows, cols in ((slice(0, 6), slice(0, n_left)), (slice(6, 12), slice(n_left, n))):
        J = J_c[rows, cols]
        parts.append(J.T @ ca.solve(J @ J.T + rho * ca.SX.eye(6), xdot_cmd[rows]))
    return ca.vertcat(*parts)


def box_qp_with_fixed(P_upper, q, fixed, x_fixed):
    """min 1/2 x^T P x + q^T x with the variables where fixed = 1 held at x_fixed, the rest free
    (P given by its upper triangle). Returns (x, gradient P x + q). Where the fixed variables
    sit on bounds that the free optimum violated, every other variable is within its bounds
    and the gradient points out of the box at each fixed one (KKT), x is the box-constrained
    QP's exact optimum; the runtime checks that and falls back to OSQP otherwise."""
    P = P_upper + P_upper.T - ca.diag(ca.diag(P_upper))
    free = 1 - fixed
    D, F = ca.diag(free), ca.diag(fixed)
    x = ca.solve(D @ P @ D + F, D @ (-q - P @ (F @ x_fixed)) + F @ x_fixed)
    return x, P @ x + q


def level2_exact(N, dq1, dq_c, l, u, void=()):
    """Level 2's exact optimum. With unit null vectors N^T N = I, so the objective separates
    per arm and each arm's z is one number: its bound-free optimum n^T (dq_c - dq1) clamped
    into the interval where l <= n z <= u (which holds z = 0). The runtime checks the bounds
    and falls back to OSQP if they fail (a singular arm, rounding). Columns in `void` (the arms
    of 6 joints, whose null vector is zero by construction) have z = 0."""
    z_free = N.T @ (dq_c - dq1)
    out = []
    for j in range(N.shape[1]):
        if j in void:
            out.append(ca.SX(0.0))
            continue
        n = N[:, j]
        lo, hi = -ca.inf, ca.inf
        for k in range(N.shape[0]):
            if n[k].is_zero():
                continue
            a, b = l[k] / n[k], u[k] / n[k]
            pos = n[k] > 0
            lo = ca.fmax(lo, ca.if_else(pos, a, b))
            hi = ca.fmin(hi, ca.if_else(pos, b, a))
        out.append(ca.fmin(ca.fmax(z_free[j], lo), hi))
    return ca.vertcat(*out)


def level2_data(N, dq1, dq_c, b_m, b_M):
    P = ca.triu(N.T @ N + 1e-12 * ca.SX.eye(N.shape[1]))  # N^T N = I unless an arm is singular
    # z = 0 (stay at level 1's answer) is always feasible, also where level 1's solver left
    # dq1 a tolerance outside a bound: the bounds are widened to include it.
    return P, N.T @ (dq1 - dq_c), N, ca.fmin(b_m - dq1, 0), ca.fmax(b_M - dq1, 0)
