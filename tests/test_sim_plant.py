"""sim/plant.py: the scene at the grasp keyframe, 0.5 ms physics under a 1 ms controller."""

from __future__ import annotations

import numpy as np
import pytest

from sim.plant import Plant
from sim.robot import active


def test_timing_and_keyframe():
    plant = Plant()
    assert plant.model.opt.timestep == pytest.approx(0.0005)
    assert plant.n_sub == 2 and plant.control_dt == pytest.approx(0.001)
    plant.reset()
    key = plant.model.key("grasp")
    np.testing.assert_allclose(plant.data.qpos[plant.qadr], key.qpos[plant.qadr])
    np.testing.assert_allclose(plant.data.ctrl[plant.actuators], key.qpos[plant.qadr])
    assert plant.box_supported()
    names = [plant.model.joint(int(plant.model.actuator_trnid[a][0])).name for a in plant.actuators]
    assert names == list(active().joints)


def test_tick_applies_the_command_and_calls_the_hook_per_physics_step():
    plant = Plant()
    plant.reset()
    q = plant.data.qpos[plant.qadr].copy()
    q[3] += 0.01
    calls = []
    plant.tick(q, lambda data, t: calls.append((t, data.time)))
    assert [c[0] for c in calls] == pytest.approx([0.0, 0.0005])
    assert [c[1] for c in calls] == pytest.approx([0.0, 0.0005])  # the hook runs before each step
    assert plant.t == pytest.approx(0.001) and plant.data.time == pytest.approx(0.001)
    np.testing.assert_allclose(plant.data.ctrl[plant.actuators], q)
    for _ in range(300):
        plant.tick(q)
    assert abs(plant.data.qpos[plant.qadr][3] - q[3]) < 2e-3  # the servo got there


def test_command_is_clamped_to_the_joint_range_and_checked():
    plant = Plant()
    plant.reset()
    q = plant.data.qpos[plant.qadr].copy()
    q[5] = 2.0  # left_j6 far past its 0.8 rad limit
    for _ in range(500):
        plant.tick(q)
    assert plant.data.qpos[plant.qadr][5] <= 0.8 + 5e-3
    with pytest.raises(ValueError, match="14 finite"):
        plant.tick(np.full(14, np.nan))
    with pytest.raises(ValueError, match="14 finite"):
        plant.tick(np.zeros(13))
