"""SO(3) helpers in casadi SX: skew, exp and log maps, geodesic midpoint.

The log map is the orientation error of the admittances (8), (11): never Euler differences.
"""

from __future__ import annotations

import casadi as ca

_SMALL = 1e-6  # [rad] below this the series expansions are exact to double precision


def skew(w):
    """[w]_x (3x3) with skew(w) @ v = w x v."""
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]),
        ca.horzcat(w[2], 0, -w[0]),
        ca.horzcat(-w[1], w[0], 0),
    )


def vee(S):
    return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])


def log3(R):
    """Rotation vector w (3) with exp3(w) = R, for angles in [0, pi)."""
    c = ca.fmin(ca.fmax((ca.trace(R) - 1) / 2, -1.0), 1.0)
    theta = ca.acos(c)
    small = theta < _SMALL
    s = ca.if_else(small, 1.0, ca.sin(theta))
    factor = ca.if_else(small, 0.5 + theta**2 / 12, theta / (2 * s))
    return factor * vee(R - R.T)


def exp3(w):
    """Rodrigues: rotation matrix of the rotation vector w (3)."""
    theta2 = ca.dot(w, w)
    theta = ca.sqrt(theta2 + 1e-300)
    small = theta < _SMALL
    a = ca.if_else(small, 1 - theta2 / 6, ca.sin(theta) / theta)
    b = ca.if_else(small, 0.5 - theta2 / 24, (1 - ca.cos(theta)) / ca.if_else(small, 1.0, theta2))
    W = skew(w)
    return ca.SX.eye(3) + a * W + b * (W @ W)


def midpoint(RA, RB):
    """The rotation halfway from RA to RB on the geodesic: RA exp(log(RA^T RB) / 2)."""
    return RA @ exp3(log3(RA.T @ RB) / 2)
