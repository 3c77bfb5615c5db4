"""codegen/control/grip_need.py (the squeeze the measured shear and torsion need) and the joint
admittance's choice of damped velocity (joint_damping_measured)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.control.grip_need import grip_need
from codegen.control.joint_admittance import joint_admittance

P = {"mu": 0.15, "lam": 0.01, "squeeze_filter_s": 0.001}  # a filter of one tick: the value at once
DT = 0.001


def _need(W_c, W_r_x):
    out = grip_need(ca.DM(W_c), ca.DM(W_r_x), {"need_f": ca.DM.zeros(2)}, {k: ca.DM(v) for k, v in P.items()}, DT)
    return float(out["need"]), np.array(out["need_f"]).ravel()


def _plate(f_n, f_y=0.0, f_z=0.0, m_n=0.0):
    return [-f_n, f_y, f_z, m_n, 0.0, 0.0]  # contact frame: x the normal out of the object


def test_equal_sharing_needs_the_cone_squeeze():
    # 0.4 kg shared equally: 1.96 N each; m g / (2 mu) = 13.07 N whatever the squeeze is now
    for squeeze in (10.0, 13.07, 20.0):
        need, _ = _need(_plate(squeeze, f_z=1.962) + _plate(squeeze, f_z=-1.962), squeeze)
        assert need == pytest.approx(1.962 / 0.15, rel=1e-9)


def test_torsion_adds_to_what_a_plate_needs_and_the_worse_plate_decides():
    # push-arm at 2x (measured): 1.96 N of shear and 0.065 N m of torsion on one plate
    need, lacks = _need(_plate(13.4, f_z=1.96, m_n=0.065) + _plate(13.4, f_z=-1.96), 13.4)
    assert need == pytest.approx(1.96 / 0.15 + 0.065 / 0.01, rel=1e-9)
    assert lacks[0] > lacks[1]
    # unequal normal forces (a push along the squeeze axis): the lighter-pressed plate decides
    need, _ = _need(_plate(9.8, f_z=1.96) + _plate(19.8, f_z=-1.96), 14.8)
    assert need == pytest.approx(14.8 + 1.96 / 0.15 - 9.8, rel=1e-9)


@pytest.mark.parametrize("on_measured", [0.0, 1.0])
def test_joint_admittance_damps_the_velocity_it_is_told(on_measured):
    v, dq = np.array([0.2]), np.array([-0.3])
    new = joint_admittance(0.0, v, 0.0, 0.0, 0.3, 4.0, 0.0, DT, dq, on_measured)
    damped = dq if on_measured else v
    assert float(new[0]) == pytest.approx(float(v[0] - DT * 4.0 * damped[0] / 0.3), rel=1e-12)
