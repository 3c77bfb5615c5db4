"""The robot's sensors, read from MuJoCo: joint positions, velocities, torques, wrist wrenches.

- q: the `jointpos` sensors (encoders), plus optional noise, bias and quantisation.
- dq: as the robot has it: the backward difference of the measured positions over the
  controller period (what a servo drive reports from its encoder), not MuJoCo's exact qvel.
- tau: the `jointactuatorfrc` sensors (the actuator force, which includes the servo's gravity
  compensation, as the robot estimates it from the motor currents), plus noise and bias.
- wrench: the F/T sensors, calibrated like a real deployment: MuJoCo's `force`/`torque`
  sensors give the wrench the parent (link 7) exerts on the sensor body and everything below
  it (sensor + plate), at the sensor site, in site axes. In equilibrium that balances the
  payload's weight and the environment, so the environment's wrench on the end effector is

      f_env = -f_mj - m g_s,      m_env = -m_mj - c_s x (m g_s)

  with m the sensor + plate mass, c_s their centre of mass and g_s gravity, both in sensor
  axes (the "weight compensation" of a calibrated sensor; inertial forces stay in the reading
  as they do on a real sensor). Holding nothing at rest it reads ~0; squeezing the box, the
  box pushes the left plate along world +y.

Noise and bias are optional and seeded: white Gaussian noise each tick, and a constant bias per
channel drawn once per run (the offset a sensor has between calibrations).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from sim import robot as robots
from sim.controller import FT_SENSORS, NJ, SensorReading


@dataclass(frozen=True)
class SensorNoise:
    """Noise standard deviations (per tick) and bias standard deviations (drawn once).

    q_std, q_bias_std [rad]; q_resolution [rad] encoder quantisation (0: none);
    tau_std, tau_bias_std [N m]; force_std, force_bias_std [N]; torque_std, torque_bias_std [N m].
    """

    q_std: float = 0.0
    q_bias_std: float = 0.0
    q_resolution: float = 0.0
    tau_std: float = 0.0
    tau_bias_std: float = 0.0
    force_std: float = 0.0
    force_bias_std: float = 0.0
    torque_std: float = 0.0
    torque_bias_std: float = 0.0


NO_NOISE = SensorNoise()
# Of the order of a 19-bit absolute encoder, current-based joint torque and a small 6-axis F/T.
TYPICAL_NOISE = SensorNoise(
    q_std=2e-5,
    q_resolution=2 * np.pi / 2**19,
    tau_std=0.05,
    tau_bias_std=0.05,
    force_std=0.1,
    force_bias_std=0.2,
    torque_std=0.005,
    torque_bias_std=0.01,
)


def scaled(noise: SensorNoise, factor: float) -> SensorNoise:
    """Every noise and bias standard deviation times `factor` (the encoder resolution kept)."""
    return SensorNoise(**{k: v if k == "q_resolution" else v * factor for k, v in noise.__dict__.items()})


# The named sets a variant chooses from (`--noise NAME`; `--noise` alone is typical).
NOISE_SETS = {"none": NO_NOISE, "typical": TYPICAL_NOISE, "typical-3x": scaled(TYPICAL_NOISE, 3.0)}


@dataclass(frozen=True)
class Payload:
    """What an F/T sensor carries: mass [kg] and centre of mass [m] in sensor-site axes."""

    mass: float
    com: np.ndarray


def _subtree(model: mujoco.MjModel, root: int) -> list[int]:
    out = []
    for b in range(model.nbody):
        a = b
        while a not in (root, 0):
            a = model.body_parentid[a]
        if a == root:
            out.append(b)
    return out


def ft_payload(model: mujoco.MjModel, site: str) -> Payload:
    """Mass and centre of mass of the bodies below the F/T sensor at `site` (sensor + plate),
    from the model's masses and COMs (what the calibration would identify)."""
    sid = model.site(site).id
    root = model.site_bodyid[sid]
    if any(model.body_jntnum[b] > 0 for b in _subtree(model, root)):
        raise ValueError(f"{site}: the bodies below the sensor must be rigidly attached")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    R = data.site_xmat[sid].reshape(3, 3)
    com = R.T @ (data.subtree_com[root] - data.site_xpos[sid])
    return Payload(float(model.body_subtreemass[root]), com)


class FTCalibration:
    """Weight compensation of both F/T sensors (sensor + plate)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.payload = [ft_payload(model, s) for s in FT_SENSORS]
        self.site = np.array([model.site(s).id for s in FT_SENSORS])
        force = [model.sensor(f"{s}_force").adr[0] for s in FT_SENSORS]
        torque = [model.sensor(f"{s}_torque").adr[0] for s in FT_SENSORS]
        # (2, 6) sensordata addresses of each sensor's [force, torque]
        self.adr = np.array([[*range(f, f + 3), *range(t, t + 3)] for f, t in zip(force, torque)])
        self.mass_com = [(p.mass, *p.com.tolist()) for p in self.payload]
        self.gravity = model.opt.gravity.tolist()

    def wrench(self, data: mujoco.MjData) -> np.ndarray:
        """(2, 6) environment wrench on each end effector [N, N m], sensor axes, at the sensor
        origin, weight compensated; noise free. In Python floats: a few dozen products cost less
        than the numpy calls on 3-vectors would."""
        g0, g1, g2 = self.gravity
        rows = []
        for R, raw, (m, c0, c1, c2) in zip(
            data.site_xmat[self.site].tolist(), data.sensordata[self.adr].tolist(), self.mass_com
        ):
            w0 = m * (R[0] * g0 + R[3] * g1 + R[6] * g2)  # weight = m R^T g
            w1 = m * (R[1] * g0 + R[4] * g1 + R[7] * g2)
            w2 = m * (R[2] * g0 + R[5] * g1 + R[8] * g2)
            fx, fy, fz, mx, my, mz = raw
            moment = (c1 * w2 - c2 * w1, c2 * w0 - c0 * w2, c0 * w1 - c1 * w0)  # c x weight
            rows.append([-fx - w0, -fy - w1, -fz - w2, -mx - moment[0], -my - moment[1], -mz - moment[2]])
        return np.array(rows)


class Sensors:
    """Turns the MuJoCo state into the robot's `SensorReading`, with optional seeded noise.

    noise: SensorNoise; seed: the noise generator's seed; dt: the controller period [s] (for
    the velocity difference). The joints read are the active robot's (sim/robot.py).
    """

    def __init__(self, model: mujoco.MjModel, noise: SensorNoise = NO_NOISE, seed: int = 0, dt: float = 0.001):
        self.model, self.noise, self.seed, self.dt = model, noise, seed, dt
        self.calibration = FTCalibration(model)
        joints = robots.active().joints
        self.q_adr = np.array([model.sensor(f"{n}_q").adr[0] for n in joints])
        self.dq_adr = np.array([model.sensor(f"{n}_dq").adr[0] for n in joints])
        self.tau_adr = np.array([model.sensor(f"{n}_tau").adr[0] for n in joints])
        self.reset_noise()

    def reset_noise(self) -> None:
        n = self.noise
        self.rng = np.random.default_rng(self.seed)
        self.bias_q = self.rng.normal(0.0, n.q_bias_std, NJ) if n.q_bias_std > 0 else np.zeros(NJ)
        self.bias_tau = self.rng.normal(0.0, n.tau_bias_std, NJ) if n.tau_bias_std > 0 else np.zeros(NJ)
        bias_w = np.zeros((2, 6))
        if n.force_bias_std > 0:
            bias_w[:, :3] = self.rng.normal(0.0, n.force_bias_std, (2, 3))
        if n.torque_bias_std > 0:
            bias_w[:, 3:] = self.rng.normal(0.0, n.torque_bias_std, (2, 3))
        self.bias_wrench = bias_w
        self.q_prev: np.ndarray | None = None

    # Noise-free values, for the logs and the metrics (fancy indexing makes copies).
    def true_q(self, data: mujoco.MjData) -> np.ndarray:
        return data.sensordata[self.q_adr]

    def true_dq(self, data: mujoco.MjData) -> np.ndarray:
        return data.sensordata[self.dq_adr]

    def true_tau(self, data: mujoco.MjData) -> np.ndarray:
        return data.sensordata[self.tau_adr]

    def read(self, data: mujoco.MjData, t: float) -> SensorReading:
        """The reading at controller time t [s]. The first call after reset_noise() reports
        the exact joint velocities (the robot starts at rest); later calls difference q.
        Zero biases and noise are not added (the result is the same, without the work)."""
        n, rng = self.noise, self.rng
        q = self.true_q(data)
        if n.q_bias_std > 0:
            q += self.bias_q
        if n.q_std > 0:
            q += rng.normal(0.0, n.q_std, NJ)
        if n.q_resolution > 0:
            q = np.round(q / n.q_resolution) * n.q_resolution
        dq = self.true_dq(data) if self.q_prev is None else (q - self.q_prev) / self.dt
        self.q_prev = q
        tau = self.true_tau(data)
        if n.tau_bias_std > 0:
            tau += self.bias_tau
        if n.tau_std > 0:
            tau += rng.normal(0.0, n.tau_std, NJ)
        wrench = self.calibration.wrench(data)
        if n.force_bias_std > 0 or n.torque_bias_std > 0:
            wrench += self.bias_wrench
        if n.force_std > 0:
            wrench[:, :3] += rng.normal(0.0, n.force_std, (2, 3))
        if n.torque_std > 0:
            wrench[:, 3:] += rng.normal(0.0, n.torque_std, (2, 3))
        return SensorReading(t=float(t), q=q, dq=dq, tau=tau, wrench=wrench)
