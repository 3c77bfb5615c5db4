"""Object admittance, eq. (8): the commanded object twist from the measured object wrench.

    xdot_a,c = xdot_a,d + B_a^-1 (-W_a - K_a x~_a),  x~_a = [p_a - p_a,d; log(R_a R_a,d^T)]

W_a is the total wrench the plates apply to the object (base axes, at the object origin), so
-W_a is what the object pushes back with: its weight (a disturbance, the mass is unknown) and
any push on it. Pose error: position [m] and rotation vector [rad] by the SO(3) log map, base axes.
"""

from __future__ import annotations

from codegen.control.so3 import log3


def pose_error(p, R, p_d, R_d):
    import casadi as ca

    return ca.vertcat(p - p_d, log3(R @ R_d.T))


def object_admittance(W_a, xt_a, K_a, B_a):
    """Commanded object twist [m/s; rad/s] (6), desired twist zero."""
    return (-W_a - K_a * xt_a) / B_a
