"""The closed loop: plant, sensors, disturbances and a controller, one 1 ms tick at a time.

Each tick k (t = k * 1 ms): read the sensors, time `controller.step`, log the command and the
ground truth of the same instant, then run the plant for one controller period with
ctrl = q_cmd while the schedule applies its forces before every physics step.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.controller import NJ, Controller
from sim.disturbances import LOADS, Disturbances
from sim.plant import Plant
from sim.scenarios import Scenario
from sim.sensors import NO_NOISE, SensorNoise, Sensors
from sim.variant import Variant


@dataclass
class Log:
    """Time series of one run, one row per controller tick (n ticks).

    t (n,) [s]; q (n, 14) true joint positions [rad]; q_meas, dq_meas (n, 14) [rad], [rad/s];
    tau_meas (n, 14) [N m]; wrench (n, 2, 6) F/T readings; q_cmd (n, 14) [rad];
    internal_force_target, internal_force (n,) [N] (as the controller reports them);
    tau_l_hat (n, 14) [N m]; tau_l_true (n, 14) [N m] (J^T W of the arm pushes);
    status, qp_failures (n,); step_time (n,) [s] wall time of controller.step;
    box_pos (n, 3) box centre [m] (world); box_rel (n, 3) box centre minus the midpoint of the
    two contact sites [m]; grip_force (n, 2) true normal force of each pad on the box [N];
    load_pos (n, 2, 3) [m]; box_push, arm_push (n,) bool: a push of that kind is acting;
    saturated (n,) bool: some servo is at its force limit; plate_gap (n,) [m]: distance
    between the two contact sites; q_servo (n, 14) [rad]: the command the servos received this
    tick (q_cmd of latency_ms ticks before). object_stiffness: the controller's K_a (6,) if it has one
    (the metrics remove the loads' designed sag with it); latency_ms: the loop's added latency.
    """

    scenario: str
    controller: str
    seed: int
    noisy: bool
    q_limits: np.ndarray  # (14, 2) [rad]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    status_messages: list[str] = field(default_factory=list)
    object_stiffness: tuple | None = None
    latency_ms: int = 0
    load_masses: dict = field(default_factory=dict)  # name -> [kg]
    gravity: float = 9.81  # [m/s^2]

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None


def plate_pads(model: mujoco.MjModel) -> tuple[frozenset[int], frozenset[int]]:
    """Geom ids of the left and of the right plate's pads (the geoms named side_pad*)."""
    names = [model.geom(i).name for i in range(model.ngeom)]
    return tuple(frozenset(i for i, n in enumerate(names) if n.startswith(f"{side}_pad")) for side in ("left", "right"))


def grip_normal_forces(model: mujoco.MjModel, data: mujoco.MjData, pads, box_geom: int):
    """(2,) normal force [N] of the left and right plate on the box (summed over each plate's
    pads), (2,) number of contacts; pads: the two sets of pad geom ids (plate_pads)."""
    f, n = np.zeros(2), np.zeros(2, dtype=int)
    r = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        for k, plate in enumerate(pads):
            if (c.geom1 in plate and c.geom2 == box_geom) or (c.geom2 in plate and c.geom1 == box_geom):
                mujoco.mj_contactForce(model, data, i, r)
                f[k] += r[0]
                n[k] += 1
    return f, n


def run(
    scenario: Scenario,
    controller: Controller,
    duration: float | None = None,
    seed: int = 0,
    noise: SensorNoise = NO_NOISE,
    progress: Callable[[float], None] | None = None,
    variant: Variant | None = None,
) -> Log:
    """Run `scenario` closed loop against `controller` for `duration` [s] (default: the
    scenario's); noise: sensor noise and bias drawn from `seed`; variant: its true pad friction
    and box mass are set in the scene and its latency added to the loop (its schedule and
    controller changes are the scenario's: scenarios.with_variant). Returns the Log."""
    duration = scenario.duration if duration is None else float(duration)
    if not duration > 0:
        raise ValueError(f"duration must be > 0 s, got {duration}")
    plant = Plant()
    m, d = plant.model, plant.data
    variant = Variant() if variant is None else variant
    variant.apply_to_model(m)
    sensors = Sensors(m, noise, seed, plant.control_dt)
    dist = Disturbances(m, scenario.schedule)
    n = int(round(duration / plant.control_dt))
    pads = plate_pads(m)
    box_geom = m.geom("object_geom").id
    sites = (m.site("left_contact").id, m.site("right_contact").id)
    box_site = m.site("object").id
    loads = [m.body(name).id for name in LOADS]
    frc_lo, frc_hi = m.actuator_forcerange[plant.actuators].T

    A = {
        "t": np.zeros(n),
        "q": np.zeros((n, NJ)),
        "q_meas": np.zeros((n, NJ)),
        "dq_meas": np.zeros((n, NJ)),
        "tau_meas": np.zeros((n, NJ)),
        "wrench": np.zeros((n, 2, 6)),
        "q_cmd": np.zeros((n, NJ)),
        "internal_force_target": np.zeros(n),
        "internal_force": np.zeros(n),
        "tau_l_hat": np.zeros((n, NJ)),
        "tau_l_true": np.zeros((n, NJ)),
        "status": np.zeros(n, dtype=int),
        "qp_failures": np.zeros(n, dtype=int),
        "step_time": np.zeros(n),
        "box_pos": np.zeros((n, 3)),
        "box_rel": np.zeros((n, 3)),
        "grip_force": np.zeros((n, 2)),
        "grip_contacts": np.zeros((n, 2), dtype=int),
        "load_pos": np.zeros((n, len(loads), 3)),
        "box_push": np.zeros(n, dtype=bool),
        "arm_push": np.zeros(n, dtype=bool),
        "saturated": np.zeros(n, dtype=bool),
        "plate_gap": np.zeros(n),
        "q_servo": np.zeros((n, NJ)),
    }
    log = Log(
        scenario.name,
        getattr(controller, "name", type(controller).__name__),
        seed,
        noise != NO_NOISE,
        m.jnt_range[[m.actuator_trnid[a][0] for a in plant.actuators]].copy(),
        A,
        object_stiffness=getattr(getattr(controller, "spec", None), "K_a", None),
        latency_ms=variant.latency_ms,
        load_masses={name: float(m.body_mass[b]) for name, b in zip(LOADS, loads)},
        gravity=float(-m.opt.gravity[2]),
    )

    plant.reset()
    dist.reset()
    sensors.reset_noise()
    reading = sensors.read(d, 0.0)
    controller.reset(reading)
    # Commands on their way to the servos: the one applied this tick was computed latency_ms ago.
    in_flight = deque([d.ctrl[plant.actuators].copy()] * variant.latency_ms)
    every = max(1, n // 200)
    for k in range(n):
        t = plant.t
        if k > 0:
            reading = sensors.read(d, t)
        t0 = time.perf_counter()
        cmd = controller.step(reading)
        A["step_time"][k] = time.perf_counter() - t0

        A["t"][k] = t
        A["q"][k] = sensors.true_q(d)
        A["q_meas"][k], A["dq_meas"][k], A["tau_meas"][k], A["wrench"][k] = (
            reading.q,
            reading.dq,
            reading.tau,
            reading.wrench,
        )
        A["q_cmd"][k] = cmd.q_cmd
        A["internal_force_target"][k] = cmd.internal_force_target
        A["internal_force"][k] = cmd.internal_force
        A["tau_l_hat"][k] = cmd.tau_l_hat
        A["status"][k], A["qp_failures"][k] = cmd.status, cmd.qp_failures
        if cmd.status != 0 and (not log.status_messages or log.status_messages[-1] != cmd.status_message):
            log.status_messages.append(f"t={t:.3f} s: {cmd.status_message}")
        A["tau_l_true"][k] = dist.arm_torque(d, t)
        A["box_pos"][k] = d.site_xpos[box_site]
        A["box_rel"][k] = d.site_xpos[box_site] - 0.5 * (d.site_xpos[sites[0]] + d.site_xpos[sites[1]])
        A["plate_gap"][k] = np.linalg.norm(d.site_xpos[sites[0]] - d.site_xpos[sites[1]])
        A["grip_force"][k], A["grip_contacts"][k] = grip_normal_forces(m, d, pads, box_geom)
        A["load_pos"][k] = d.xpos[loads]
        A["box_push"][k], A["arm_push"][k] = dist.active(t, "box"), dist.active(t, "arm")
        f = d.actuator_force[plant.actuators]
        A["saturated"][k] = bool(np.any((f <= frc_lo + 1e-9) | (f >= frc_hi - 1e-9)))

        in_flight.append(cmd.q_cmd)
        A["q_servo"][k] = in_flight.popleft()
        plant.tick(A["q_servo"][k], dist.apply)
        if progress is not None and (k % every == 0 or k == n - 1):
            progress((k + 1) / n)
    return log
