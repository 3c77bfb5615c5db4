"""sim/sensors.py: the compensated F/T reading is the contact wrench on the end effector."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from models.walkerx import arms
from models.walkerx.scene import pad_names
from sim.hold import HoldController
from sim.plant import Plant
from sim.sensors import SensorNoise, Sensors, ft_payload


def _contact_wrench(model, data, side: str, site: str) -> np.ndarray:
    """(6,) wrench the box exerts on the pads of the `side` plate, from mj_contactForce, at
    `site`, site axes."""
    pads = {model.geom(name).id for name in pad_names(side)}
    p_s = data.site_xpos[model.site(site).id]
    R_s = data.site_xmat[model.site(site).id].reshape(3, 3)
    f, m = np.zeros(3), np.zeros(3)
    r = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        pid = c.geom1 if c.geom1 in pads else c.geom2 if c.geom2 in pads else None
        if pid is None:
            continue
        mujoco.mj_contactForce(model, data, i, r)
        frame = c.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), two tangents
        f_c, m_c = frame.T @ r[:3], frame.T @ r[3:]  # on geom2, world axes
        if c.geom1 == pid:  # the pad is geom1: it gets the opposite
            f_c, m_c = -f_c, -m_c
        f += f_c
        m += m_c + np.cross(c.pos - p_s, f_c)
    return np.concatenate([R_s.T @ f, R_s.T @ m])


@pytest.fixture(scope="module")
def squeezed():
    """The plant after 1.2 s of the hold baseline squeezing the welded box."""
    plant = Plant()
    plant.reset()
    sensors = Sensors(plant.model)
    ctl = HoldController(offset_m=0.008, ramp_s=0.6)
    ctl.reset(sensors.read(plant.data, 0.0))
    for _ in range(1200):
        plant.tick(ctl.step(sensors.read(plant.data, plant.t)).q_cmd)
    return plant, sensors


def test_payload_is_sensor_plus_plate():
    plant = Plant()
    for site in ("left_ft", "right_ft"):
        assert ft_payload(plant.model, site).mass == pytest.approx(arms.FT_MASS + arms.PLATE_MASS)


@pytest.mark.parametrize("wrist", [(0.0, 0.0, 0.0), (0.6, -0.5, 0.4)])
def test_reads_zero_without_contact_at_rest(wrist):
    """With the box out of reach the raw sensor carries the payload's weight and the
    compensated reading is ~0, at two wrist orientations (checks mass and COM)."""
    plant = Plant()
    plant.reset()
    m, d = plant.model, plant.data
    d.eq_active[plant.support] = 0
    adr = m.jnt_qposadr[m.joint("object_free").id]
    d.qpos[adr : adr + 3] = [1.5, 0.0, -0.9]  # the box far away, on the floor
    q = d.qpos[plant.qadr].copy()
    q[[4, 5, 6]] += wrist
    q[[11, 12, 13]] += wrist
    d.qpos[plant.qadr] = q
    mujoco.mj_forward(m, d)
    for _ in range(400):
        plant.tick(q)
    w = Sensors(m).read(d, plant.t).wrench
    raw_f = d.sensordata[m.sensor("left_ft_force").adr[0] :][:3]
    raw_m = d.sensordata[m.sensor("left_ft_torque").adr[0] :][:3]
    assert np.linalg.norm(raw_f) == pytest.approx((arms.FT_MASS + arms.PLATE_MASS) * 9.81, rel=1e-3)
    assert np.linalg.norm(raw_m) > 0.02  # the payload's COM is off the sensor origin
    assert np.abs(w[:, :3]).max() < 1e-3, w
    assert np.abs(w[:, 3:]).max() < 1e-4, w


def test_wrench_equals_contact_wrench(squeezed):
    plant, sensors = squeezed
    m, d = plant.model, plant.data
    w = sensors.calibration.wrench(d)
    for k, (side, site) in enumerate((("left", "left_ft"), ("right", "right_ft"))):
        ref = _contact_wrench(m, d, side, site)
        assert np.linalg.norm(ref[:3]) > 10.0, "the plates should be squeezing the box"
        np.testing.assert_allclose(w[k, :3], ref[:3], atol=0.02 + 0.005 * np.linalg.norm(ref[:3]), err_msg=site)
        np.testing.assert_allclose(w[k, 3:], ref[3:], atol=0.002 + 0.005 * np.linalg.norm(ref[3:]), err_msg=site)


def test_squeeze_sign_convention(squeezed):
    """The box pushes the left plate along world +y and the right one along world -y."""
    plant, sensors = squeezed
    d = plant.data
    w = sensors.calibration.wrench(d)
    for k, (site, sign) in enumerate((("left_ft", 1.0), ("right_ft", -1.0))):
        f_world = d.site_xmat[plant.model.site(site).id].reshape(3, 3) @ w[k, :3]
        assert sign * f_world[1] > 10.0, (site, f_world)
        assert abs(f_world[1]) > 3 * np.abs(f_world[[0, 2]]).max(), (site, f_world)


def test_joint_channels(squeezed):
    plant, sensors = squeezed
    d = plant.data
    r = sensors.read(d, plant.t)
    np.testing.assert_allclose(r.q, sensors.true_q(d))
    # jointactuatorfrc: the servo force including its gravity compensation.
    np.testing.assert_allclose(r.tau, d.qfrc_actuator[plant.dofadr], atol=1e-9)
    assert r.q.shape == r.dq.shape == r.tau.shape == (14,) and r.wrench.shape == (2, 6)


def test_velocity_is_the_difference_of_measured_positions():
    plant = Plant()
    plant.reset()
    s = Sensors(plant.model, SensorNoise(q_std=1e-4), seed=3)
    q = plant.data.qpos[plant.qadr].copy() + 0.05
    r0 = s.read(plant.data, 0.0)
    plant.tick(q)
    r1 = s.read(plant.data, plant.t)
    np.testing.assert_allclose(r1.dq, (r1.q - r0.q) / 0.001)


def test_noise_and_bias_are_seeded():
    plant = Plant()
    plant.reset()
    noise = SensorNoise(q_std=1e-3, tau_std=0.1, tau_bias_std=0.5, force_std=0.1, force_bias_std=1.0)
    a = [Sensors(plant.model, noise, seed=7).read(plant.data, 0.0) for _ in range(2)]
    b = Sensors(plant.model, noise, seed=8).read(plant.data, 0.0)
    np.testing.assert_array_equal(a[0].tau, a[1].tau)
    np.testing.assert_array_equal(a[0].wrench, a[1].wrench)
    assert np.abs(a[0].tau - b.tau).max() > 1e-3
    clean = Sensors(plant.model).read(plant.data, 0.0)
    assert np.abs(a[0].q - clean.q).max() > 0
    # The bias is drawn once: the mean error over many readings is the bias, not zero.
    s = Sensors(plant.model, SensorNoise(tau_bias_std=0.5), seed=1)
    errs = np.array([s.read(plant.data, 0.0).tau - clean.tau for _ in range(5)])
    np.testing.assert_allclose(errs, np.broadcast_to(s.bias_tau, errs.shape))
    assert np.abs(s.bias_tau).max() > 0.05
