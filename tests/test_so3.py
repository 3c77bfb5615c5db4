"""SO(3) log/exp maps used for the orientation errors."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from codegen.control.so3 import exp3, log3, midpoint

w = ca.SX.sym("w", 3)
R = ca.SX.sym("R", 3, 3)
EXP = ca.Function("exp3", [w], [exp3(w)])
LOG = ca.Function("log3", [R], [log3(R)])


def test_exp_log_match_pinocchio():
    rng = np.random.default_rng(20)
    for scale in (1e-9, 1e-4, 0.5, 2.5):
        for _ in range(30):
            v = rng.normal(size=3)
            v *= scale / np.linalg.norm(v)
            Rn = np.array(EXP(v))
            assert np.abs(Rn - pin.exp3(v)).max() < 1e-12
            assert np.abs(np.array(LOG(Rn)).ravel() - v).max() < 1e-9 * max(1, scale)


def test_midpoint_halves_the_rotation():
    rng = np.random.default_rng(21)
    R_mid = ca.SX.sym("A", 3, 3), ca.SX.sym("B", 3, 3)
    mid = ca.Function("mid", list(R_mid), [midpoint(*R_mid)])
    for _ in range(30):
        A, d = pin.exp3(rng.normal(size=3)), rng.normal(size=3)
        d *= min(1.0, 2.5 / np.linalg.norm(d))  # below pi: the geodesic is the short way
        B = A @ pin.exp3(d)
        M = np.array(mid(A, B))
        assert np.abs(M - A @ pin.exp3(d / 2)).max() < 1e-12
