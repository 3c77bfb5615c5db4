"""The symbolic robot layer (Pinocchio on casadi::SX) against numeric Pinocchio."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest


@pytest.fixture(scope="module")
def numeric(walkerx):
    spec = walkerx.spec
    model = pin.buildModelFromUrdf(str(spec.urdf))
    idx = [model.joints[model.getJointId(n)].idx_q for n in spec.joints]
    for k, i in enumerate(idx):
        model.armature[i] = spec.armature[k]
    return model, model.createData(), np.array(idx)


def _states(walkerx, n=100, seed=3):
    rng = np.random.default_rng(seed)
    lim = walkerx.limits
    for _ in range(n):
        yield rng.uniform(lim.lower, lim.upper), rng.uniform(-lim.velocity, lim.velocity)


def _to_pin(idx, x):
    out = np.zeros(len(idx))
    out[idx] = x
    return out


def test_frames_and_jacobians(walkerx, numeric):
    model, data, idx = numeric
    worst = 0.0
    for q, _ in _states(walkerx):
        qp = _to_pin(idx, q)
        pin.computeJointJacobians(model, data, qp)
        pin.framesForwardKinematics(model, data, qp)
        for name in walkerx.spec.frames:
            fid = model.getFrameId(name)
            p, R = walkerx.frame[name](q)
            worst = max(worst, np.abs(np.array(p).ravel() - data.oMf[fid].translation).max())
            worst = max(worst, np.abs(np.array(R) - data.oMf[fid].rotation).max())
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, idx]
            worst = max(worst, np.abs(np.array(walkerx.jacobian[name](q)) - J).max())
    assert worst < 1e-9, f"largest mismatch {worst:.3e}"


def test_dynamics(walkerx, numeric):
    model, data, idx = numeric
    ix = np.ix_(idx, idx)
    for q, v in _states(walkerx):
        qp, vp = _to_pin(idx, q), _to_pin(idx, v)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.abs(np.array(walkerx.M(q)) - M[ix]).max() < 1e-9
        nle = pin.nonLinearEffects(model, data, qp, vp)
        assert np.abs(np.array(walkerx.nle(q, v)).ravel() - nle[idx]).max() < 1e-9
        g = pin.computeGeneralizedGravity(model, data, qp)
        assert np.abs(np.array(walkerx.g(q)).ravel() - g[idx]).max() < 1e-9
        C = pin.computeCoriolisMatrix(model, data, qp, vp)
        assert np.abs(np.array(walkerx.C(q, v)) - C[ix]).max() < 1e-9
        # nle = C v + g ties the three together.
        Cv = np.array(walkerx.C(q, v)) @ v
        assert np.abs(Cv + np.array(walkerx.g(q)).ravel() - np.array(walkerx.nle(q, v)).ravel()).max() < 1e-9


def test_mdot_minus_2c_is_skew(walkerx):
    """The momentum observer relies on it. Mdot = dM/dq . v, exactly, by casadi's jtimes."""
    n = walkerx.n
    q, v = ca.SX.sym("q", n), ca.SX.sym("v", n)
    Mdot = ca.Function("Mdot", [q, v], [ca.jtimes(walkerx.M(q), q, v)])
    for qn, vn in _states(walkerx, n=100, seed=4):
        S = np.array(Mdot(qn, vn)) - 2 * np.array(walkerx.C(qn, vn))
        assert np.abs(S + S.T).max() < 1e-9


def test_contact_jacobian_by_finite_differences(walkerx):
    """J_c q_dot is the velocity of each contact frame: [linear; angular] in base axes."""
    eps = 1e-6
    spec = walkerx.spec
    for q, v in _states(walkerx, n=20, seed=5):
        J = np.array(walkerx.J_c(q))
        for k, name in enumerate((spec.left_contact, spec.right_contact)):
            p0, R0 = (np.array(x) for x in walkerx.frame[name](q - eps * v))
            p1, R1 = (np.array(x) for x in walkerx.frame[name](q + eps * v))
            lin = (p1.ravel() - p0.ravel()) / (2 * eps)
            ang = pin.log3(R1 @ R0.T) / (2 * eps)
            assert np.abs(J[6 * k : 6 * k + 3] @ v - lin).max() < 1e-6
            assert np.abs(J[6 * k + 3 : 6 * k + 6] @ v - ang).max() < 1e-6


def test_limits_in_controller_order(walkerx):
    lim = walkerx.limits
    assert lim.upper[5] == pytest.approx(0.8) and lim.upper[12] == pytest.approx(0.8)  # left_j6, right_j6
    assert np.all(lim.lower < lim.upper)
    assert np.all(lim.velocity > 0) and np.all(lim.effort > 0)
