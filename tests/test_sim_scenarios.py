"""sim/scenarios.py: the six named scenarios of the paper, the campaigns' three, their schedules."""

from __future__ import annotations

import pytest

from models.walkerx.controller import controller_spec
from sim import scenarios
from sim.paper_controller import spec_for
from sim.scenarios import FIRST_EVENT, SQUEEZE, UnknownScenarioError

NAMES = ["constant-12n", "optimized", "push-box", "push-arm", "push-both", "joint-limit"]
NAMES += ["push-arms-same", "push-arms-opposite", "loads-push", "pick-place"]


def test_names_are_fixed():
    assert list(scenarios.SCENARIOS) == NAMES


def test_unknown_scenario_names_the_known_ones():
    with pytest.raises(UnknownScenarioError) as e:
        scenarios.get("push-everything")
    assert "push-everything" in str(e.value)
    for name in NAMES:
        assert name in str(e.value)


HANDOVER_NAMES = [n for n in NAMES if n != "pick-place"]


@pytest.mark.parametrize("name", HANDOVER_NAMES)
def test_squeeze_first_then_events_inside_the_run(name):
    s = scenarios.get(name)
    h = s.schedule.handover
    assert h.release == SQUEEZE and h.end <= FIRST_EVENT
    for p in s.schedule.pushes:
        assert FIRST_EVENT <= p.pulse.start and p.pulse.end <= s.duration, p.label
    for lp in s.schedule.loads:
        assert FIRST_EVENT <= lp.at and lp.at + lp.ramp < s.duration
    starts = [ph.start for ph in s.phases]
    assert starts == sorted(starts) and s.phases[0].start == 0.0 and s.phases[-1].end <= s.duration
    assert s.figure in ("fig3", "fig5", "fig7")


def test_pick_place_starts_open_and_its_disturbances_come_while_the_box_is_held():
    s = scenarios.get("pick-place")
    assert s.start_opening == scenarios.PICK_OPENING and s.controller.start_clamped == 0
    assert [r.request for r in s.operator] == ["GRASP", "LIFT", "PLACE", "RELEASE"]
    lift, place = (next(r.at for r in s.operator if r.request == name) for name in ("LIFT", "PLACE"))
    lift_end = lift + 1.875 * scenarios.LIFT_M / controller_spec().move_speed  # the quintic's duration
    for p in s.schedule.pushes:
        assert lift_end < p.pulse.start and p.pulse.end < place, p.label
    assert s.schedule.handover.ramp == 0.0 and s.figure == "pick-place"
    starts = [ph.start for ph in s.phases]
    assert starts == sorted(starts) and s.phases[-1].end <= s.duration


def test_what_each_scenario_does():
    c, o = scenarios.get("constant-12n"), scenarios.get("optimized")
    # what the controller is given (through spec_for, as every backend), not the settings' defaults
    assert (spec_for(c).internal_force_mode, spec_for(c).constant_internal_force) == ("constant", 12.0)
    assert spec_for(o).internal_force_mode == "optimized"
    for s in (c, o):
        assert [(lp.load, lp.onto) for lp in s.schedule.loads] == [("load_800g", "object"), ("load_200g", "load_800g")]
        assert s.schedule.loads[0].at < s.schedule.loads[1].at
    kinds = {n: {p.kind for p in scenarios.get(n).schedule.pushes} for n in NAMES[2:6]}
    assert kinds == {"push-box": {"box"}, "push-arm": {"arm"}, "push-both": {"box", "arm"}, "joint-limit": {"arm"}}
    box_axes = {p.label for p in scenarios.get("push-box").schedule.pushes}
    assert {"box x", "box y", "box z"} <= box_axes
    arm_bodies = {p.body for p in scenarios.get("push-arm").schedule.pushes}
    assert {"left_link3", "left_link5", "right_link3", "right_link5"} <= arm_bodies  # upper arms, forearms
    (jl,) = scenarios.get("joint-limit").schedule.pushes
    assert jl.body.startswith("left_") and max(abs(v) for v in jl.wrench) >= 50.0


@pytest.mark.parametrize("name", NAMES)
def test_the_controller_assumes_less_friction_than_the_scene_has(name):
    """The safe side: a controller assuming more friction than the pads have squeezes too little."""
    import mujoco

    from sim.robot import active
    from sim.variant import pad_pairs

    m = mujoco.MjModel.from_xml_path(str(active().scene()))
    true_mu = m.pair_friction[pad_pairs(m), 0].min()
    assert 0.0 < spec_for(scenarios.get(name)).mu < true_mu


def test_joint_limit_push_drives_the_self_motion_that_raises_left_j6():
    """The push's joint torque projects positively on the left arm's null-space motion with
    dq6 > 0 (the motion joint compliance under the clamp task would follow)."""
    import mujoco
    import numpy as np

    from sim.disturbances import Disturbances
    from sim.plant import Plant

    s = scenarios.get("joint-limit")
    plant = Plant()
    plant.reset()
    m, d = plant.model, plant.data
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, jacr, m.site("left_contact").id)
    J = np.vstack([jacp, jacr])[:, plant.dofadr[:7]]
    n = np.linalg.svd(J)[2][-1]
    n *= np.sign(n[5])
    assert np.abs(J @ n).max() < 1e-9 and n[5] > 0.25
    (push,) = s.schedule.pushes
    tau = Disturbances(m, s.schedule).arm_torque(d, push.pulse.start + push.pulse.ramp + 1.0)
    assert n @ tau[:7] > 4.0  # [N m] along the self-motion
    assert np.all(tau[7:] == 0.0)


def test_both_arms_pulled_at_once_in_the_same_or_opposite_directions():
    for name, opposite in (("push-arms-same", False), ("push-arms-opposite", True)):
        pushes = scenarios.get(name).schedule.pushes
        assert len(pushes) == 4 and {p.body for p in pushes} == {"left_link5", "right_link5"}
        for a, b in zip(pushes[0::2], pushes[1::2]):
            assert a.pulse == b.pulse  # at once
            assert a.wrench[2] == (-b.wrench[2] if opposite else b.wrench[2]) and abs(a.wrench[2]) == 20.0


def test_loads_push_sets_each_load_down_during_a_downward_push():
    s = scenarios.get("loads-push")
    assert [lp.at for lp in s.schedule.loads] == [lp.at for lp in scenarios.get("optimized").schedule.loads]
    for lp, p in zip(s.schedule.loads, s.schedule.pushes):
        assert p.kind == "box" and p.pulse.start == lp.at and p.wrench[2] == -5.0
