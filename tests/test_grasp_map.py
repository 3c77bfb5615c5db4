"""Grasp map, internal-wrench map and contact kinematics, eqs. (3)-(6)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.control.grasp_map import grasp_matrices, object_pose
from codegen.control.so3 import exp3


def _rot(w):
    return np.array(ca.Function("e", [], [exp3(ca.SX(w))])()["o0"])


@pytest.fixture(scope="module")
def gm():
    p1, p2, pa = (ca.SX.sym(n, 3) for n in ("p1", "p2", "pa"))
    R1, R2 = ca.SX.sym("R1", 3, 3), ca.SX.sym("R2", 3, 3)
    return ca.Function("gm", [p1, R1, p2, R2, pa], list(grasp_matrices(p1, R1, p2, R2, pa)))


def _placements(rng):
    R1 = _rot(rng.normal(size=3))
    R2 = R1 @ _rot([0, 0, np.pi]) @ _rot(0.2 * rng.normal(size=3))  # roughly facing each other
    p1, p2 = rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.3
    pa = (p1 + p2) / 2 + 0.01 * rng.normal(size=3)
    return p1, R1, p2, R2, pa


def test_internal_wrench_exerts_no_net_wrench(gm):
    rng = np.random.default_rng(10)
    for _ in range(50):
        G, E, Q, Q_inv = (np.array(m) for m in gm(*_placements(rng)))
        W_r = rng.normal(size=6)
        W_c = Q_inv @ np.r_[np.zeros(6), W_r]  # purely internal contact wrenches
        assert np.abs(G @ W_c).max() < 1e-12
        assert np.abs(E @ W_c - W_r).max() < 1e-12


def test_q_inverse_and_virtual_work(gm):
    rng = np.random.default_rng(11)
    for _ in range(50):
        G, E, Q, Q_inv = (np.array(m) for m in gm(*_placements(rng)))
        assert np.abs(Q @ Q_inv - np.eye(12)).max() < 1e-12
        W_c, xdot_c = rng.normal(size=12), rng.normal(size=12)
        xdot = Q_inv.T @ xdot_c  # (6)
        assert xdot @ (Q @ W_c) == pytest.approx(xdot_c @ W_c, rel=1e-12, abs=1e-12)


def test_squeeze_is_positive_internal_force(gm):
    """Two plates facing each other, each pushing the object along -x of its own frame."""
    R1 = np.array([[0.0, 0, -1], [1, 0, 0], [0, -1, 0]])  # the WalkerX left contact at the grasp
    R2 = np.array([[0.0, 0, -1], [-1, 0, 0], [0, 1, 0]])
    p1, p2 = np.array([0.3, 0.14, -0.2]), np.array([0.3, -0.14, -0.2])
    G, E, Q, Q_inv = (np.array(m) for m in gm(p1, R1, p2, R2, (p1 + p2) / 2))
    F = 7.0
    W_c = np.r_[-F, 0, 0, 0, 0, 0, -F, 0, 0, 0, 0, 0]
    assert np.abs(G @ W_c).max() < 1e-12
    assert (E @ W_c)[0] == pytest.approx(F)


def test_object_pose_is_the_midpoint(grasp_q, walkerx, controller_functions):
    spec = controller_functions.spec
    p1, R1 = (np.array(v) for v in walkerx.frame["left_contact"](grasp_q))
    p2, R2 = (np.array(v) for v in walkerx.frame["right_contact"](grasp_q))
    R1a, R2a = np.array(spec.object_rotation_in_left), np.array(spec.object_rotation_in_right)
    f = ca.Function("op", [], list(object_pose(ca.DM(p1), ca.DM(R1), ca.DM(p2), ca.DM(R2), ca.DM(R1a), ca.DM(R2a))))
    pa, Ra = (np.array(v) for v in f().values())
    assert np.abs(pa.ravel() - (p1 + p2).ravel() / 2).max() < 1e-12
    assert np.abs(Ra - np.eye(3)).max() < 1e-5  # object axes = base axes at the grasp
