"""The two HQP levels (15), (16), solved exactly: priority, null-space following, bounds."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.control import hqp
from codegen.control.reference import ExactQP
from codegen.control.status import QP

DT = 0.001


@pytest.fixture(scope="module")
def levels(walkerx):
    n = walkerx.n
    q, q_ref = ca.SX.sym("q", n), ca.SX.sym("q_ref", n)
    xdot, dq1, dq_c = ca.SX.sym("xdot", 12), ca.SX.sym("dq1", n), ca.SX.sym("dq_c", n)
    lim = walkerx.limits
    J = ca.sparsify(walkerx.J_c(q))
    b_m, b_M = hqp.velocity_bounds(q, q_ref, lim.lower, lim.upper, lim.velocity, 0.15, DT)
    l1 = ca.Function("l1", [q, q_ref, xdot], list(hqp.level1_data(J, xdot, b_m, b_M, 1e-4)) + [b_m, b_M])
    N = hqp.null_basis(J, 7)
    l2 = ca.Function("l2", [q, q_ref, dq1, dq_c], list(hqp.level2_data(N, dq1, dq_c, b_m, b_M)) + [N])
    s1 = ExactQP("l1", l1.sparsity_out(0), l1.sparsity_out(2))
    s2 = ExactQP("l2", l2.sparsity_out(0), l2.sparsity_out(2))
    return l1, l2, s1, s2


def _solve(levels, q, q_ref, xdot, dq_c):
    l1, l2, s1, s2 = levels
    *d1, b_m, b_M = l1(q, q_ref, xdot)
    dq1, st1, _ = s1.solve(*d1)
    *d2, N = l2(q, q_ref, dq1, dq_c)
    z, st2, _ = s2.solve(*d2)
    assert st1 == QP["SOLVED"] and st2 == QP["SOLVED"]
    return dq1, dq1 + np.array(N) @ z, np.array(b_m).ravel(), np.array(b_M).ravel()


def test_level2_keeps_the_task_and_follows_the_target_in_the_null_space(levels, walkerx, grasp_q):
    rng = np.random.default_rng(30)
    for _ in range(30):
        q = np.clip(grasp_q + 0.1 * rng.normal(size=walkerx.n), walkerx.limits.lower, walkerx.limits.upper)
        xdot, dq_c = 0.05 * rng.normal(size=12), 0.3 * rng.normal(size=walkerx.n)
        dq1, dq, b_m, b_M = _solve(levels, q, q, xdot, dq_c)
        J = np.array(walkerx.J_c(q))
        assert np.linalg.norm(J @ (dq - dq1)) <= 1e-8 * max(1.0, np.linalg.norm(J @ dq1))
        if np.all(dq > b_m + 1e-9) and np.all(dq < b_M - 1e-9):  # no bound active:
            N = np.eye(walkerx.n) - np.linalg.pinv(J) @ J  # the null-space projection of the target
            assert np.abs(dq - (dq1 + N @ (dq_c - dq1))).max() < 1e-8


def test_bounds_hold_including_the_position_limits(levels, walkerx, grasp_q):
    rng = np.random.default_rng(31)
    lim = walkerx.limits
    hits = 0
    for _ in range(30):
        q_ref = grasp_q.copy()
        k = rng.integers(walkerx.n)
        q_ref[k] = lim.upper[k] - 1e-4 * rng.random()  # a joint at its upper limit
        xdot, dq_c = 0.2 * rng.normal(size=12), 3 * rng.normal(size=walkerx.n)
        dq1, dq, b_m, b_M = _solve(levels, q_ref, q_ref, xdot, dq_c)
        for v in (dq1, dq):
            assert np.all(v >= b_m - 1e-9) and np.all(v <= b_M + 1e-9)
            assert np.all(np.abs(v) <= lim.velocity + 1e-9)
            q_next = q_ref + DT * v
            assert np.all(q_next <= lim.upper + 1e-9) and np.all(q_next >= lim.lower - 1e-9)
        hits += dq[k] > (lim.upper[k] - q_ref[k]) / DT - 1e-9
    assert hits > 0  # the limit did bind in some cases


def test_null_basis_spans_each_arms_null_space(walkerx, grasp_q):
    q = ca.SX.sym("q", walkerx.n)
    basis = ca.Function("N", [q], [hqp.null_basis(ca.sparsify(walkerx.J_c(q)), 7)])
    rng = np.random.default_rng(32)
    for _ in range(30):
        qn = grasp_q + 0.2 * rng.normal(size=walkerx.n)
        N, J = np.array(basis(qn)), np.array(walkerx.J_c(qn))
        assert np.abs(J @ N).max() < 1e-12
        assert np.allclose(N.T @ N, np.eye(2), atol=1e-12)
        assert np.all(N[7:, 0] == 0) and np.all(N[:7, 1] == 0)


def test_bounds_keep_the_command_close_to_the_measurement(walkerx):
    lim = walkerx.limits
    n = walkerx.n
    q = (lim.lower + lim.upper) / 2
    f = ca.Function(
        "b", [], list(hqp.velocity_bounds(ca.DM(q), ca.DM(q + 0.2), lim.lower, lim.upper, lim.velocity, 0.15, DT))
    )
    b_m, b_M = (np.array(v).ravel() for v in f().values())
    # A command leading the measurement by 0.2 rad (> 0.15) must come back, as fast as allowed.
    assert len(b_m) == n
    assert np.all(b_m == -lim.velocity) and np.all(b_M == -lim.velocity)


def test_an_arm_of_six_joints_has_a_zero_null_vector_and_level2_keeps_level1():
    """6x6: no null space, the null vector is zero (not an error); level 2's exact answer is 0
    for that arm (the void column) while the other arm's stays what it was; 5 or 8 joints are
    refused with the shapes that are allowed."""
    rng = np.random.default_rng(3)
    J6 = ca.DM(rng.normal(size=(6, 6)))
    assert np.all(np.array(ca.evalf(hqp.arm_null_vector(ca.SX(J6)))) == 0.0)
    for cols in (5, 8):
        with pytest.raises(ValueError, match=r"6x7 \(one redundant joint\) or 6x6 \(none\), got 6x" + str(cols)):
            hqp.arm_null_vector(ca.SX(ca.DM(rng.normal(size=(6, cols)))))
    n = 13  # a 7-joint left arm beside a 6-joint right one: each column separately
    N = ca.SX.sym("N", n, 2)
    dq1, dq_c, l, u = (ca.SX.sym(s, n) for s in ("dq1", "dq_c", "l", "u"))
    f = ca.Function("z", [N, dq1, dq_c, l, u], [hqp.level2_exact(N, dq1, dq_c, l, u)])
    f_void = ca.Function("z", [N, dq1, dq_c, l, u], [hqp.level2_exact(N, dq1, dq_c, l, u, void=(1,))])
    Nv = np.zeros((n, 2))
    Nv[:7, 0] = rng.normal(size=7)
    Nv[:7, 0] /= np.linalg.norm(Nv[:7, 0])
    args = (Nv, rng.normal(size=n), rng.normal(size=n), -np.ones(n), np.ones(n))
    z, z_void = np.array(f(*args)).ravel(), np.array(f_void(*args)).ravel()
    assert z_void[1] == 0.0 and z_void[0] == z[0]
    assert not np.isfinite(z[1])  # what the void flag avoids: a zero column read as a constraint 0 z in [l, u]
