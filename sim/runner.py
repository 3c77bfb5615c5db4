"""The closed loop: plant, sensors, disturbances and a controller, one 1 ms tick at a time.

Each tick k (t = k * 1 ms): read the sensors, time `controller.step`, log the command and the
ground truth of the same instant, then run the plant for one controller period with
ctrl = q_cmd while the schedule applies its forces before every physics step.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from codegen.control.status import message
from sim import plant_loop
from sim.controller import NJ, Controller
from sim.disturbances import LOADS, Disturbances
from sim.operator import open_posture, request_ticks
from sim.plant import Plant
from sim.scenarios import Scenario
from sim.sensors import NO_NOISE, SensorNoise, Sensors
from sim.variant import Variant

_log = logging.getLogger(__name__)


@dataclass
class Log:
    """Time series of one run, one row per controller tick (n ticks).

    t (n,) [s]; q (n, 14) true joint positions [rad]; q_meas, dq_meas (n, 14) [rad], [rad/s];
    tau_meas (n, 14) [N m]; wrench (n, 2, 6) F/T readings; q_cmd (n, 14) [rad];
    internal_force_target, internal_force (n,) [N] (as the controller reports them);
    tau_l_hat (n, 14) [N m]; tau_l_true (n, 14) [N m] (J^T W of the arm pushes);
    status, qp_failures (n,); step_time (n,) [s] wall time of controller.step;
    box_pos (n, 3) box centre [m] (world); box_rel (n, 3) box centre minus the midpoint of the
    two contact sites [m]; contact_pos (n, 2, 3) the left and right contact sites [m] (world);
    grip_force (n, 2) true normal force of each pad on the box [N];
    load_pos (n, 2, 3) [m]; box_push, arm_push (n,) bool: a push of that kind is acting;
    saturated (n,) bool: some servo is at its force limit; plate_gap (n,) [m]: distance
    between the two contact sites; q_servo (n, 14) [rad]: the command the servos received this
    tick (q_cmd of latency_ms ticks before); mode, mode_status (n,): the controller's grasp
    lifecycle (-1: a controller without modes); request (n,): the operator's request input;
    mu_estimate, mu_confidence (n,): the controller's friction estimate (friction_estimate.py; NaN
    from a controller without one).
    object_stiffness: the controller's K_a (6,) if it
    lets the object sag under loads, no weight feed-forward (the metrics remove that designed sag
    with it); latency_ms: the loop's added latency.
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
    true_mu: float | None = None  # the pads' sliding friction in the scene (MuJoCo's pad-box pairs)
    box_mass: float | None = None  # [kg] the box's (the object's) mass in the scene

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None


def plate_pads(model: mujoco.MjModel) -> tuple[frozenset[int], frozenset[int]]:
    """Geom ids of the left and of the right plate's pads (the geoms named side_pad*)."""
    names = [model.geom(i).name for i in range(model.ngeom)]
    return tuple(frozenset(i for i, n in enumerate(names) if n.startswith(f"{side}_pad")) for side in ("left", "right"))


def pad_friction(model: mujoco.MjModel) -> float | None:
    """The sliding friction of the pad-box contact pairs (their mean; None without pairs)."""
    pads = set().union(*plate_pads(model))
    mu = [
        model.pair_friction[k, 0]
        for k in range(model.npair)
        if model.pair_geom1[k] in pads or model.pair_geom2[k] in pads
    ]
    return float(np.mean(mu)) if mu else None


class GripForces:
    """True normal force of each plate on the box, from the contacts (elliptic cones: a
    contact's normal force is the first of its efc_force rows, what mj_contactForce reads).

    `GripForces(model)(data)` -> (2,) normal force [N] of the left and right plate on the box
    (summed over each plate's pads), (2,) number of contacts.
    """

    def __init__(self, model: mujoco.MjModel):
        if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            raise ValueError("GripForces reads elliptic cones' contact forces")
        box = model.geom("object_geom").id
        # plate[geom1][geom2]: 0 or 1 for a left or right pad and the box, else -1
        self.plate = [[-1] * model.ngeom for _ in range(model.ngeom)]
        for k, pads in enumerate(plate_pads(model)):
            for g in pads:
                self.plate[g][box] = self.plate[box][g] = k

    def __call__(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        c, efc_force = data.contact, data.efc_force
        force, count = [0.0, 0.0], [0, 0]
        for g1, g2, adr in zip(c.geom1.tolist(), c.geom2.tolist(), c.efc_address.tolist()):
            k = self.plate[g1][g2]
            if k >= 0:
                count[k] += 1
                if adr >= 0:  # -1: no constraint rows (mj_contactForce gives 0)
                    force[k] += efc_force[adr]
        return np.array(force), np.array(count)


def _sag_stiffness(spec) -> tuple | None:
    """K_a of a controller that lets the object sag under added loads (its weight not fed forward)."""
    if spec is None or getattr(spec, "weight_feedforward", 0):
        return None
    return spec.K_a


def run(
    scenario: Scenario,
    controller: Controller,
    duration: float | None = None,
    seed: int = 0,
    noise: SensorNoise = NO_NOISE,
    progress: Callable[[float], None] | None = None,
    variant: Variant | None = None,
    loop: str = "auto",
) -> Log:
    """Run `scenario` closed loop against `controller` for `duration` [s] (default: the
    scenario's); noise: sensor noise and bias drawn from `seed`; variant: its true pad friction
    and box mass are set in the scene and its latency added to the loop (its schedule and
    controller changes are the scenario's: scenarios.with_variant). loop: 'auto' runs the ticks in
    C (sim/plant_loop) when the controller is the C controller and build/sim/libplant_loop.so is
    built, else in Python; 'python' and 'c' insist. Returns the Log."""
    if loop not in ("auto", "python", "c"):
        raise ValueError(f"loop must be 'auto', 'python' or 'c', got {loop!r}")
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
    grip = GripForces(m)
    sites = [m.site(name).id for name in ("object", "left_contact", "right_contact")]
    loads = [m.body(name).id for name in LOADS]
    frc_lo, frc_hi = m.actuator_forcerange[plant.actuators].T
    arm_pushes = any(p.kind == "arm" for p in scenario.schedule.pushes)
    log = Log(
        scenario.name,
        getattr(controller, "name", type(controller).__name__),
        seed,
        noise != NO_NOISE,
        m.jnt_range[[m.actuator_trnid[a][0] for a in plant.actuators]].copy(),
        object_stiffness=_sag_stiffness(getattr(controller, "spec", None)),
        latency_ms=variant.latency_ms,
        load_masses={name: float(m.body_mass[b]) for name, b in zip(LOADS, loads)},
        gravity=float(-m.opt.gravity[2]),
        true_mu=pad_friction(m),
        box_mass=float(m.body_mass[m.body("object").id]),
    )

    plant.reset(None if scenario.start_opening is None else open_posture(scenario.start_opening))
    dist.reset()
    sensors.reset_noise()
    reading = sensors.read(d, 0.0)
    controller.reset(reading)
    requests = request_ticks(scenario.operator, plant.control_dt)
    if requests and not hasattr(controller, "request"):
        raise ValueError(f"{scenario.name} needs a controller with the grasp modes; {log.controller} has none")
    every = max(1, n // 200)
    reason = plant_loop.unavailable(controller) if loop != "python" else "loop='python'"
    if reason is None:
        progress_at = sorted(set(range(0, n, every)) | {n - 1})
        raw: dict[str, np.ndarray] = {}
        plant_loop.run_ticks(controller, plant, sensors, dist, grip, sites, loads, variant.latency_ms, n, raw,
                             progress_at, progress, requests)  # fmt: skip
        for k in np.flatnonzero(raw["status"]):  # what the Python loop lists (CBackend's messages)
            text = message(int(raw["status"][k]))
            if not log.status_messages or log.status_messages[-1] != text:
                log.status_messages.append(f"t={k * plant.control_dt:.3f} s: {text}")
    elif loop == "c":
        raise RuntimeError(f"the C loop cannot run this: {reason}")
    else:
        _log.debug("closed loop in Python: %s", reason)
        raw = _python_loop(controller, plant, sensors, dist, grip, sites, loads, variant.latency_ms, n, reading,
                           arm_pushes, every, progress, log.status_messages, requests)  # fmt: skip
    _assemble(log, raw, n, plant, dist, frc_lo, frc_hi, arm_pushes, requests)
    return log


def _python_loop(controller, plant, sensors, dist, grip, sites, loads, latency, n, reading, arm_pushes, every,
                 progress, messages: list[str], requests=()) -> dict[str, np.ndarray]:  # fmt: skip
    """The reference loop: ticks 0..n-1 from the reset state, the first reading taken. Returns the
    per-tick arrays _assemble makes the Log of (the C loop, sim/plant_loop, fills the same)."""
    d = plant.data
    # Per tick: the readings, the commands and raw copies of the state; the Log's arrays are made
    # of them after the loop (one numpy call per tick and quantity is what costs here). The
    # command's arrays are copied at once: a backend may reuse them.
    readings, commands, step_time, tau_l_true, grips = [], [], [], [], []
    true_q, site_pos, body_pos, actuator_force = [], [], [], []
    q_cmd, tau_l_hat, q_servo = np.zeros((n, NJ)), np.zeros((n, NJ)), np.zeros((n, NJ))
    # Commands on their way to the servos: the one applied this tick was computed latency_ms ago.
    in_flight = deque([d.ctrl[plant.actuators].copy()] * latency)
    pending = deque(requests)
    for k in range(n):
        t = plant.t
        if k > 0:
            reading = sensors.read(d, t)
        while pending and pending[0].tick <= k:
            r = pending.popleft()
            controller.request(r.code, r.pregrasp, r.move_offset)
        t0 = time.perf_counter()
        cmd = controller.step(reading)
        step_time.append(time.perf_counter() - t0)
        readings.append(reading)
        commands.append(cmd)
        q_cmd[k], tau_l_hat[k] = cmd.q_cmd, cmd.tau_l_hat
        if cmd.status != 0 and (not messages or messages[-1] != cmd.status_message):
            messages.append(f"t={t:.3f} s: {cmd.status_message}")
        if arm_pushes:
            tau_l_true.append(dist.arm_torque(d, t))
        true_q.append(sensors.true_q(d))
        site_pos.append(d.site_xpos.copy())
        body_pos.append(d.xpos.copy())
        actuator_force.append(d.actuator_force.copy())
        grips.append(grip(d))

        in_flight.append(q_cmd[k])
        q_servo[k] = in_flight.popleft()
        plant.tick(q_servo[k], dist.apply)
        if progress is not None and (k % every == 0 or k == n - 1):
            progress((k + 1) / n)

    return dict(
        q=np.array(true_q),
        q_meas=np.array([r.q for r in readings]),
        dq_meas=np.array([r.dq for r in readings]),
        tau_meas=np.array([r.tau for r in readings]),
        wrench=np.array([r.wrench for r in readings]),
        q_cmd=q_cmd,
        internal_force_target=np.array([c.internal_force_target for c in commands], dtype=float),
        internal_force=np.array([c.internal_force for c in commands], dtype=float),
        tau_l_hat=tau_l_hat,
        tau_l_true=np.array(tau_l_true) if arm_pushes else np.zeros((n, NJ)),
        status=np.array([c.status for c in commands], dtype=int),
        qp_failures=np.array([c.qp_failures for c in commands], dtype=int),
        mode=np.array([c.mode for c in commands], dtype=int),
        mode_status=np.array([c.mode_status for c in commands], dtype=int),
        mu_estimate=np.array([c.mu_estimate for c in commands], dtype=float),
        mu_confidence=np.array([c.mu_confidence for c in commands], dtype=float),
        step_time=np.array(step_time),
        site_pos=np.array(site_pos)[:, sites],
        load_pos=np.array(body_pos)[:, loads],
        actuator_force=np.array(actuator_force)[:, plant.actuators],
        grip_force=np.array([f for f, _ in grips]),
        grip_contacts=np.array([c for _, c in grips], dtype=int),
        q_servo=q_servo,
    )


def _request_series(requests, n: int) -> np.ndarray:
    """(n,) the request code in the controller's input at each tick."""
    out = np.zeros(n, dtype=int)
    for r in requests:
        if r.tick < n:
            out[r.tick :] = r.code
    return out


def _assemble(log: Log, raw: dict, n: int, plant: Plant, dist: Disturbances, frc_lo, frc_hi, arm_pushes,
              requests=()) -> None:  # fmt: skip
    """The Log's arrays from a loop's per-tick arrays."""
    t = np.arange(n) * plant.control_dt  # = plant.t of each tick
    site_pos, f = raw["site_pos"], raw["actuator_force"]
    log.arrays.update(
        t=t,
        q=raw["q"],
        q_meas=raw["q_meas"],
        dq_meas=raw["dq_meas"],
        tau_meas=raw["tau_meas"],
        wrench=raw["wrench"],
        q_cmd=raw["q_cmd"],
        internal_force_target=raw["internal_force_target"],
        internal_force=raw["internal_force"],
        tau_l_hat=raw["tau_l_hat"],
        tau_l_true=raw["tau_l_true"],
        status=raw["status"].astype(int),
        qp_failures=raw["qp_failures"].astype(int),
        mode=raw["mode"].astype(int),
        mode_status=raw["mode_status"].astype(int),
        mu_estimate=raw["mu_estimate"],
        mu_confidence=raw["mu_confidence"],
        request=_request_series(requests, n),
        step_time=raw["step_time"],
        box_pos=site_pos[:, 0],
        contact_pos=site_pos[:, 1:3],
        box_rel=site_pos[:, 0] - 0.5 * (site_pos[:, 1] + site_pos[:, 2]),
        grip_force=raw["grip_force"],
        grip_contacts=raw["grip_contacts"].astype(int),
        load_pos=raw["load_pos"],
        box_push=dist.active(t, "box"),
        arm_push=dist.active(t, "arm"),
        saturated=np.any((f <= frc_lo + 1e-9) | (f >= frc_hi - 1e-9), axis=1),
        plate_gap=np.linalg.norm(site_pos[:, 1] - site_pos[:, 2], axis=1),
        q_servo=raw["q_servo"],
    )
