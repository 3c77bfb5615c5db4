"""Friction-cone QP (9): the least squeeze inside the safe cones, solved exactly (qpOASES)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.control import friction_qp
from codegen.control.grasp_map import grasp_matrices
from codegen.control.reference import ExactQP
from codegen.control.status import QP

G0 = 9.81


@pytest.fixture(scope="module")
def problem(walkerx, grasp_q, controller_functions):
    """QP data at the grasp posture as a function of the measured total object wrench W_a."""
    spec = controller_functions.spec
    p1, R1 = (ca.DM(v) for v in walkerx.frame["left_contact"](grasp_q))
    p2, R2 = (ca.DM(v) for v in walkerx.frame["right_contact"](grasp_q))
    G, E, _, _ = grasp_matrices(ca.SX(p1), ca.SX(R1), ca.SX(p2), ca.SX(R2), ca.SX((p1 + p2) / 2))
    W_a = ca.SX.sym("W_a", 6)
    data = friction_qp.friction_qp_data(
        G, E, W_a, spec.mu, spec.lam, spec.delta_y, spec.delta_z, spec.normal_force_max, 0.0,
        spec.regularisation, spec.cone_faces,
    )  # fmt: skip
    f = ca.Function("fqp", [W_a], list(data) + [E[0, :].T])
    solver = ExactQP("fqp", f.sparsity_out(0), f.sparsity_out(2))
    return f, solver, spec


def solve(problem, W_a):
    f, solver, _ = problem
    P, q, A, l, u, e = f(W_a)
    w, status, _ = solver.solve(P, q, A, l, u)
    return w, status, float(np.array(e).ravel() @ w), (P, q, A, l, u, e)


def _vertical(mass):
    return np.array([0, 0, mass * G0, 0, 0, 0])  # the plates hold the object up


def test_pure_vertical_load_needs_mg_over_2mu(problem):
    _, _, spec = problem
    for mass in (0.4, 1.2, 1.4):
        w, status, squeeze, _ = solve(problem, _vertical(mass))
        assert status == QP["SOLVED"]
        assert squeeze == pytest.approx(mass * G0 / (2 * spec.mu), rel=1e-5)  # eps |W|^2 shifts it ~1e-6
    assert solve(problem, _vertical(1.4))[2] == pytest.approx(45.78, abs=0.01)  # walker-reference.md


def test_answer_is_on_the_safe_cone_boundary(problem):
    _, _, spec = problem
    w, _, squeeze, _ = solve(problem, _vertical(1.2))
    for k in range(2):
        f = w[6 * k : 6 * k + 3]
        assert f[0] < 0
        assert np.hypot(f[1], f[2]) == pytest.approx(spec.mu * -f[0], rel=1e-5)  # eps |W|^2 shifts it 3e-6


def test_a_smaller_squeeze_is_infeasible(problem):
    _, _, squeeze, (P, q, A, l, u, e) = solve(problem, _vertical(1.2))
    A2 = ca.vertcat(A, ca.DM(e).T)
    tighter = ExactQP("tighter", ca.DM(P).sparsity(), A2.sparsity())
    for factor, want in ((0.99, QP["INFEASIBLE"]), (1.01, QP["SOLVED"])):
        _, status, _ = tighter.solve(
            P, q, A2, np.r_[np.array(l).ravel(), -1e20], np.r_[np.array(u).ravel(), factor * squeeze]
        )
        assert status == want, factor


def test_squeeze_grows_with_the_load_as_the_cone_predicts(problem):
    s = [solve(problem, _vertical(m))[2] for m in (0.4, 1.2, 1.4)]
    assert s[1] / s[0] == pytest.approx(3.0, rel=1e-6)
    assert s[2] / s[1] == pytest.approx(1.4 / 1.2, rel=1e-6)


def test_torsion_binds_under_a_moment_about_the_squeeze_axis(problem):
    """A moment about base y (the contacts' normal) can only be held by torsion: 2 lambda F."""
    _, _, spec = problem
    moment = 0.5  # [N m] -> 25 N of squeeze, more than the 0.4 kg weight needs (13.1 N)
    w, status, squeeze, _ = solve(problem, _vertical(0.4) + np.array([0, 0, 0, 0, moment, 0]))
    assert status == QP["SOLVED"]
    assert squeeze == pytest.approx(moment / (2 * spec.lam), rel=1e-5)
    for k in range(2):
        assert abs(w[6 * k + 3]) == pytest.approx(spec.lam * -w[6 * k], rel=1e-6)


def test_centre_of_pressure_binds_under_a_moment_about_the_vertical(problem):
    _, _, spec = problem
    base = solve(problem, _vertical(0.4))[2]
    w, status, squeeze, _ = solve(problem, _vertical(0.4) + np.array([0, 0, 0, 0, 0, 3.0]))
    assert status == QP["SOLVED"] and squeeze > 1.5 * base
    # contact y is base -z at the grasp, so the moment about the vertical is each contact's m_y
    for k in range(2):
        assert abs(w[6 * k + 4]) == pytest.approx(spec.delta_z / 2 * -w[6 * k], rel=1e-5)


def test_too_much_load_is_reported_infeasible(problem):
    _, _, spec = problem
    limit = 2 * spec.mu * spec.normal_force_max / G0  # [kg]
    assert solve(problem, _vertical(0.98 * limit))[1] == QP["SOLVED"]
    assert solve(problem, _vertical(1.05 * limit))[1] == QP["INFEASIBLE"]
