"""Internal-wrench PID, eq. (10), and internal admittance, eq. (11).

(10)  W*_r,d = W_r,d + S_x (k_p f~ + k_i int f~ dt - k_d xdot_r,x),  f~ = W*_r,dx - W_r,x,
      with W_r,d = E w* (QP (9)'s internal wrench, its squeeze W*_r,dx shaped; internal_wrench_full
      = 0: S_x W*_r,dx, no internal tangential force or moment wanted), velocity
      feedback instead of the noisy wrench derivative, and the integral clamped so that
      |k_i int f~| <= pid_integral_limit (anti-windup).
(11)  xdot_r,c = B_r^-1 (-(W_r - W*_r,d) - K_r x~_r).
      The paper prints +W~_r; with its own convention (W is what the plates apply to the object,
      as in (8), where -W_a appears) a positive relative velocity squeezes harder, so compliance
      needs -W~_r: the sign used here, the one whose closed loop is stable.
Internal wrenches in Sigma_1 axes [N; N m]; S_x selects the squeeze (our index 0).
"""

from __future__ import annotations

import casadi as ca


def internal_wrench_pid(target, W_r, xdot_r, integral, dt, k_p, k_i, k_d, limit, rest):
    """Returns (W*_r,d (6), new integral [N s]); `rest` (5) are W_r,d's other components."""
    err = target - W_r[0]
    bound = limit / ca.fmax(k_i, 1e-12)
    new_integral = ca.fmin(ca.fmax(integral + dt * err, -bound), bound)
    correction = k_p * err + k_i * new_integral - k_d * xdot_r[0]
    W_rd_star = ca.vertcat(target + correction, rest)
    return W_rd_star, new_integral


def internal_admittance(W_r, W_rd_star, xt_r, K_r, B_r):
    """Commanded relative twist of Sigma_2 w.r.t. Sigma_1 [m/s; rad/s] (6), Sigma_1 axes."""
    return (-(W_r - W_rd_star) - K_r * xt_r) / B_r
