"""codegen/control/grasp_loss.py: arming, a collapsed squeeze for loss_dwell, plates closing past
the grasp, the latch; and what the controller does on a loss (squeeze zero, arms held)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.control.grasp_loss import grasp_loss

P = {"grasp_arm_fraction": 0.8, "loss_force_fraction": 0.3, "loss_dwell": 0.01, "loss_gap_margin": 0.005}
DT = 0.001


def _step(squeeze, target, gap, x):
    out = grasp_loss(ca.DM(squeeze), ca.DM(target), ca.DM(gap), {k: ca.DM(v) for k, v in x.items()},
                     {k: ca.DM(v) for k, v in P.items()}, DT)  # fmt: skip
    return {k: float(v) for k, v in out.items()}


X0 = {"armed": 0.0, "gap0": 0.0, "level": 13.0, "collapsed": 0.0, "lost": 0.0}


def test_no_loss_before_the_squeeze_has_built_up():
    x = dict(X0)
    for _ in range(100):  # open hands, or plates touching with no squeeze yet
        x = _step(0.0, 10.0, 0.28, x)
    assert x["armed"] == 0.0 and x["lost"] == 0.0
    x = _step(8.0, 10.0, 0.28, x)  # 80 % of the target: armed, the gap recorded
    assert x["armed"] == 1.0 and x["gap0"] == pytest.approx(0.28) and x["lost"] == 0.0


def test_a_collapse_shorter_than_the_dwell_is_not_a_loss_a_longer_one_is_latched():
    x = _step(13.0, 13.0, 0.28, dict(X0))
    for _ in range(9):  # 9 ms below 30 %
        x = _step(2.0, 13.0, 0.28, x)
    assert x["lost"] == 0.0
    x = _step(13.0, 13.0, 0.28, x)
    assert x["collapsed"] == 0.0
    for _ in range(10):
        x = _step(2.0, 13.0, 0.28, x)
    assert x["lost"] == 1.0
    x = _step(13.0, 13.0, 0.28, x)  # squeezing again does not unlatch it
    assert x["lost"] == 1.0


def test_plates_closing_past_the_grasp_is_a_loss_at_once():
    x = _step(13.0, 13.0, 0.28, dict(X0))
    x = _step(13.0, 13.0, 0.2760, x)
    assert x["lost"] == 0.0
    x = _step(13.0, 13.0, 0.2749, x)
    assert x["lost"] == 1.0


def test_the_controller_reports_the_loss_holds_and_keeps_the_plates_apart():
    from sim import experiment
    from sim.variant import Variant

    r = experiment.run("optimized", "c", Variant(mu=0.10))
    m, log = r.metrics, r.log
    from codegen.control.status import STATUS

    assert m["box_dropped"] and m["object_lost_reported_t"] is not None
    k = int(np.argmax(log.status == STATUS["OBJECT_LOST"]))
    assert np.all(log.status[k:] == STATUS["OBJECT_LOST"])  # latched
    assert np.all(log.internal_force_target[k:] == 0.0)  # no squeeze asked for
    assert m["plate_gap_min_mm"] >= 270.0  # the box is 280 mm wide: the plates never close on each other
    # the plates hold their gap to within the servos' relaxing once the load is gone (3.8 mm here);
    # the joint admittance (14) stays in force and lets the arms back towards their rest posture
    # in the self-motion (about 0.1 rad)
    assert log.plate_gap[k:].min() >= log.plate_gap[k] - 0.005


def test_a_target_jumping_above_a_rising_squeeze_is_not_a_loss():
    x = _step(13.0, 13.0, 0.28, dict(X0))
    for k in range(50):  # the target jumps to 80 N (QP (9) infeasible); the squeeze follows it up
        x = _step(13.0 + k, 80.0, 0.28, x)
    assert x["lost"] == 0.0
