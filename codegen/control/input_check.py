"""Plausibility check of one tick's sensor input, as a casadi Function (generated to C too):

    check(u) -> (code, index)   code 0 ok, 1 not finite, 2 out of range; index: first bad
                                element of u (its offset in the input layout), -1 if none

Ranges: q within the position limits widened by q_slack; |dq| <= dq_factor * velocity limit;
|tau| <= tau_factor * effort; |f| <= force_max [N], |m| <= moment_max [N m] per F/T axis; the
mode request a known code, the pre-grasp poses and the LIFT / PLACE offset within reach.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from codegen.control.grasp_modes import REQUESTS
from codegen.control.layout import Layout

Q_SLACK = 0.2  # [rad]
DQ_FACTOR = 10.0
TAU_FACTOR = 5.0
FORCE_MAX = 1000.0  # [N]
MOMENT_MAX = 100.0  # [N m]
# The operator's inputs: request codes of grasp_modes.REQUESTS; pre-grasp positions within
# POSE_REACH of the base per axis, rotation vectors within ROTATION_MAX per axis; offsets within
# OFFSET_MAX per axis (the spec's move_offset_max is the finer guard).
POSE_REACH = 5.0  # [m]
ROTATION_MAX = 2 * np.pi  # [rad]
OFFSET_MAX = 1.0  # [m]
_FINITE = 1e300


def input_bounds(U: Layout, q_min, q_max, v_max, effort) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.zeros(U.size), np.zeros(U.size)

    def put(name, a, b):
        k = U.offset(name)
        size = U.block(name).size
        lo[k : k + size], hi[k : k + size] = a, b

    put("q", q_min - Q_SLACK, q_max + Q_SLACK)
    put("dq", -DQ_FACTOR * v_max, DQ_FACTOR * v_max)
    put("tau", -TAU_FACTOR * effort, TAU_FACTOR * effort)
    wlim = np.tile(np.r_[[FORCE_MAX] * 3, [MOMENT_MAX] * 3], 2)
    put("wrench", -wlim, wlim)
    put("mode_request", 0, len(REQUESTS) - 1)
    plim = np.tile(np.r_[[POSE_REACH] * 3, [ROTATION_MAX] * 3], 2)
    put("pregrasp", -plim, plim)
    put("move_offset", -OFFSET_MAX, OFFSET_MAX)
    return lo, hi


def input_check(U: Layout, lo: np.ndarray, hi: np.ndarray) -> ca.Function:
    u = U.sym()
    big = float(U.size)
    not_finite = [ca.logic_not(ca.fabs(u[k]) <= _FINITE) for k in range(U.size)]
    outside = [ca.logic_or(u[k] < lo[k], u[k] > hi[k]) for k in range(U.size)]
    first_nf = ca.mmin(ca.vertcat(*[ca.if_else(f, k, big) for k, f in enumerate(not_finite)]))
    first_out = ca.mmin(ca.vertcat(*[ca.if_else(f, k, big) for k, f in enumerate(outside)]))
    code = ca.if_else(first_nf < big, 1, ca.if_else(first_out < big, 2, 0))
    index = ca.if_else(first_nf < big, first_nf, ca.if_else(first_out < big, first_out, -1))
    return ca.Function("check", [u], [code, index], ["u"], ["code", "index"])
