"""sim/disturbances.py: pushes at their scheduled time only, the hand-over, loads placed on the box."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.disturbances import Disturbances, Handover, LoadPlacement, Pulse, Push, Schedule
from sim.hold import HoldController
from sim.plant import Plant
from sim.sensors import Sensors


def test_pulse_shape():
    p = Pulse(start=1.0, ramp=0.2, hold=0.5)
    assert p.end == pytest.approx(1.9)
    assert p(0.99) == 0.0 and p(1.0) == 0.0 and p(1.9) == 0.0 and p(2.5) == 0.0
    assert p(1.1) == pytest.approx(0.5)
    assert p(1.2) == pytest.approx(1.0) and p(1.5) == 1.0 and p(1.7) == pytest.approx(1.0)
    assert p(1.8) == pytest.approx(0.5)
    ts = np.linspace(0.9, 2.0, 1101)
    v = np.array([p(t) for t in ts])
    assert np.abs(np.diff(v)).max() < 0.01  # no steps


def _plant_with(schedule):
    plant = Plant()
    plant.reset()
    return plant, Disturbances(plant.model, schedule)


def test_box_push_only_in_its_window():
    push = Push("object", (0.0, 0.0, 4.0, 0.0, 0.0, 0.0), Pulse(0.01, 0.005, 0.01), "box")
    plant, dist = _plant_with(Schedule(Handover(release=10.0), pushes=(push,)))
    box = plant.model.body("object").id
    q = plant.data.qpos[plant.qadr].copy()
    seen = []
    for _ in range(40):
        t = plant.t
        plant.tick(q, dist.apply)
        seen.append((t, plant.data.xfrc_applied[box, 2]))
        assert np.abs(np.delete(plant.data.xfrc_applied, box, axis=0)).max() == 0.0
    ts, fz = np.array(seen).T
    inside = (ts + 0.0005 > 0.01) & (ts + 0.0005 < push.pulse.end)
    assert np.all(fz[~inside] == 0.0), fz
    assert fz[(ts >= 0.015) & (ts < 0.025)] == pytest.approx(4.0)
    assert dist.active(0.02, "box") and not dist.active(0.02, "arm") and not dist.active(0.05, "box")
    # The push does not reach the arms' generalized forces: the box is its own tree.
    assert np.all(dist.arm_torque(plant.data, 0.02) == 0.0)


def test_arm_push_is_jacobian_transpose_of_the_wrench_at_its_point():
    point = (0.0, 0.02, -0.05)
    push = Push("left_link5", (0.0, 0.0, 15.0, 0.0, 0.0, 0.0), Pulse(0.0, 0.001, 1.0), "arm", point=point)
    plant, dist = _plant_with(Schedule(Handover(release=10.0), pushes=(push,)))
    m, d = plant.model, plant.data
    t = 0.5
    dist.apply(d, t)
    b = m.body("left_link5").id
    p_world = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.array(point)
    # xfrc_applied acts at the COM: the force plus its moment about the COM.
    np.testing.assert_allclose(d.xfrc_applied[b, :3], [0, 0, 15.0])
    np.testing.assert_allclose(d.xfrc_applied[b, 3:], np.cross(p_world - d.xipos[b], [0, 0, 15.0]), atol=1e-12)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, None, p_world, b)
    expected = (jacp.T @ np.array([0, 0, 15.0]))[plant.dofadr]
    np.testing.assert_allclose(dist.arm_torque(d, t), expected, atol=1e-10)
    assert np.abs(expected[7:]).max() == 0.0 and np.abs(expected[:5]).max() > 1.0  # left arm, proximal joints
    # And MuJoCo applies it: the smooth generalized force moves by the same amount.
    mujoco.mj_forward(m, d)
    with_push = d.qfrc_smooth[plant.dofadr].copy()
    d.xfrc_applied[:] = 0.0
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(with_push - d.qfrc_smooth[plant.dofadr], expected, atol=1e-9)


def test_handover_releases_the_weld_and_fades_the_weight_in():
    plant, dist = _plant_with(Schedule(Handover(release=0.01, ramp=0.02)))
    box = plant.model.body("object").id
    weight = 0.4 * 9.81
    q = plant.data.qpos[plant.qadr].copy()
    dist.apply(plant.data, 0.0)
    assert plant.box_supported() and plant.data.xfrc_applied[box, 2] == 0.0
    dist.apply(plant.data, 0.01)
    assert not plant.box_supported()
    assert plant.data.xfrc_applied[box, 2] == pytest.approx(weight)
    dist.apply(plant.data, 0.02)
    assert plant.data.xfrc_applied[box, 2] == pytest.approx(weight / 2)
    dist.apply(plant.data, 0.03)
    assert plant.data.xfrc_applied[box, 2] == 0.0
    plant.tick(q, dist.apply)  # still released after the next tick
    assert not plant.box_supported()


def test_loads_end_up_resting_on_the_box():
    """Squeeze the box (kept on its weld), set the 800 g load on it and the 200 g one on that."""
    schedule = Schedule(
        Handover(release=100.0),
        loads=(LoadPlacement("load_800g", "object", 0.3, 0.2), LoadPlacement("load_200g", "load_800g", 0.6, 0.2)),
    )
    plant, dist = _plant_with(schedule)
    m, d = plant.model, plant.data
    sensors = Sensors(m)
    ctl = HoldController(offset_m=0.008, ramp_s=0.3)
    ctl.reset(sensors.read(d, 0.0))
    ids = {n: m.body(n).id for n in ("object", "load_800g", "load_200g")}
    parked = d.xpos[ids["load_200g"]].copy()
    for _ in range(500):
        plant.tick(ctl.step(sensors.read(d, plant.t)).q_cmd, dist.apply)
    np.testing.assert_allclose(d.xpos[ids["load_200g"]], parked, atol=1e-4)  # still parked on the floor
    for _ in range(700):
        plant.tick(ctl.step(sensors.read(d, plant.t)).q_cmd, dist.apply)
    box, l8, l2 = (d.xpos[ids[n]] for n in ("object", "load_800g", "load_200g"))
    assert l8[2] - box[2] == pytest.approx(0.075 + 0.025, abs=1e-3)
    assert l2[2] - l8[2] == pytest.approx(0.025 + 0.015, abs=1e-3)
    assert np.abs((l8 - box)[:2]).max() < 2e-3 and np.abs((l2 - l8)[:2]).max() < 2e-3
    adr = {n: m.jnt_dofadr[m.body_jntadr[ids[n]]] for n in ids}
    for n in ("load_800g", "load_200g"):
        assert np.abs(d.qvel[adr[n] : adr[n] + 6]).max() < 1e-2, n  # at rest
    assert np.all(d.xfrc_applied[[ids["load_800g"], ids["load_200g"]]] == 0.0)  # the hand has let go
    touching = {(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon]}
    assert any("load_800g_geom" in p and "object_geom" in p for p in touching)
    assert any("load_800g_geom" in p and "load_200g_geom" in p for p in touching)


def test_bad_schedule_entries_are_rejected():
    plant = Plant()
    with pytest.raises(ValueError, match="cannot place"):
        Disturbances(plant.model, Schedule(Handover(1.0), loads=(LoadPlacement("load_800g", "load_800g", 1.0),)))
    with pytest.raises(ValueError, match="kind"):
        Push("object", (0.0,) * 6, Pulse(0, 1, 1), "elbow")
