"""Momentum observer (13) on the model integrated with Pinocchio's forward dynamics."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from codegen.control.observer import momentum_observer

K, DT, SUBSTEPS = 50.0, 0.001, 10


def test_estimate_converges_to_a_constant_external_torque(walkerx, grasp_q):
    spec, n = walkerx.spec, walkerx.n
    model = pin.buildModelFromUrdf(str(spec.urdf))
    model.armature[:] = np.array(spec.armature)
    data = model.createData()
    q_, dq_, tau_, s_, r_ = (ca.SX.sym(k, n) for k in ("q", "dq", "tau", "s", "r"))
    obs = ca.Function(
        "obs", [q_, dq_, tau_, s_, r_],
        list(momentum_observer(walkerx.M(q_), walkerx.C(q_, dq_), walkerx.g(q_), tau_, 0, dq_, s_, r_, K, DT)),
    )  # fmt: skip
    rng = np.random.default_rng(40)
    tau_ext = rng.uniform(-1, 1, n) * np.r_[[3, 3, 2, 2, 0.3, 0.3, 0.3] * 2]
    q, dq = grasp_q.copy(), np.zeros(n)
    s, r = np.array(walkerx.M(q)) @ dq, np.zeros(n)
    worst_late = 0.0
    for k in range(int(0.15 / DT)):
        # a PD + gravity controller keeps the arms moving near the grasp
        tau = pin.computeGeneralizedGravity(model, data, q) + 20 * (grasp_q + 0.1 * np.sin(3 * k * DT) - q) - 2 * dq
        r, s = (np.array(v).ravel() for v in obs(q, dq, tau, s, r))
        if k * DT >= 5 / K:
            worst_late = max(worst_late, np.abs(r - tau_ext).max() / np.abs(tau_ext).max())
        for _ in range(SUBSTEPS):  # the plant, integrated finer than the observer samples it
            ddq = pin.aba(model, data, q, dq, tau + tau_ext)
            dq = dq + DT / SUBSTEPS * ddq
            q = q + DT / SUBSTEPS * dq
    assert worst_late < 0.02, f"error {worst_late:.3%} after 5/K s"
