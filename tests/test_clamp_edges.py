"""The stable-clamping fixes in closed loop (generated C, MuJoCo), each against its switch: the
QP's load sharing in W_r,d (internal_wrench_full), the force-controlled torsion about the plate
normal (K_r, B_r of models/walkerx/controller.py) and the squeeze for the measured load
(squeeze_for_measured, off by default)."""

from __future__ import annotations

import pytest

from models.walkerx.controller import controller_spec
from sim import experiment
from sim.variant import Variant, parse_params


def _run(scenario: str, sets: list[str], **variant) -> dict:
    params = parse_params(sets, controller_spec()) if sets else ()
    return experiment.run(scenario, "c", Variant(mu=0.2, params=params, **variant)).metrics


def test_a_push_along_the_squeeze_axis_holds_with_the_qps_load_sharing():
    push = {"push_scale": 2.0, "push_direction": (0.0, 1.0, 0.0)}  # 10 N along the plates' normal
    shared = _run("push-box", [], **push)
    assert not shared["box_dropped"] and shared["box_slip_mm"] < 1.0 and shared["contact_lost_ms"] == 0
    squeeze_only = _run("push-box", ["internal_wrench_full=0"], **push)
    assert squeeze_only["box_slip_mm"] > 3.0  # the lighter-pressed plate at its true cone (12.4 mm measured)


def test_an_arm_twisting_its_plate_does_not_make_the_arms_fight_through_the_box():
    soft = _run("push-arms-opposite", [], arm_push_scale=2.0)
    assert soft["box_slip_mm"] < 1.0 and soft["contact_lost_ms"] == 0
    stiff = _run("push-arms-opposite", ["K_r=0,0,0,200,200,200", "B_r=60,5,5,40,40,40"], arm_push_scale=2.0)
    assert stiff["box_slip_mm"] > 3.0  # the old stiff relative orientation (6.7 mm measured)


@pytest.mark.parametrize("on", [0, 1])
def test_the_squeeze_for_the_measured_load_raises_the_squeeze_under_arm_pulls(on):
    m = _run("push-arm", [f"squeeze_for_measured={on}"], arm_push_scale=2.0)
    assert m["box_slip_mm"] < 1.0
    if on:
        off = _run("push-arm", ["squeeze_for_measured=0"], arm_push_scale=2.0)
        assert m["squeeze_mean_n"][0] > off["squeeze_mean_n"][0] + 0.5  # 14.8 against 13.3 N measured
