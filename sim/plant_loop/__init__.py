"""The closed loop's ticks in C (plant_loop.c, built by `make plant-loop` into
build/sim/libplant_loop.so): the same sensors, controller call, latency FIFO, disturbances and
physics as the Python loop in sim/runner.py, which stays the reference it is tested against.

It drives MuJoCo's C library from the mujoco wheel on the Python MjModel/MjData, and the C
controller through the `ctl_step` of the already loaded libctl.so (a CBackend's CController).
`unavailable(controller)` says why a run cannot use it (None: it can); `run_ticks` fills the raw
per-tick arrays the runner assembles the Log from.
"""

from __future__ import annotations

import ctypes
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from codegen.control.status import QP
from sim.controller import NJ

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "build" / "sim" / "libplant_loop.so"
MAX_PUSHES, MAX_LOADS = 4096, 8  # plant_loop.c's PL_MAX_PUSHES, PL_MAX_LOADS

D, I, P = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
DP, IP = ctypes.POINTER(D), ctypes.POINTER(I)
EVENT = ctypes.CFUNCTYPE(None, I, I)


class PlPush(ctypes.Structure):
    _fields_ = [
        ("start", D), ("ramp", D), ("hold", D), ("end", D), ("wrench", D * 6), ("point", D * 3),
        ("body", I), ("has_point", I), ("is_arm", I),
    ]  # fmt: skip


class PlLoad(ctypes.Structure):
    _fields_ = [("body", I), ("at", D), ("ramp", D), ("load", I)]


class PlLoop(ctypes.Structure):
    _fields_ = [
        ("step", P), ("state", P), ("params", P), ("inp", P), ("out", P),
        ("in_t", I), ("in_q", I), ("in_dq", I), ("in_tau", I), ("in_wrench", I),
        ("out_q_cmd", I), ("out_tau_l_hat", I), ("out_ift", I), ("out_if", I), ("out_status", I), ("out_qp_status", I),
        ("nqp", I), ("qp_solved", I), ("qp_skipped", I),
        ("nsub", I), ("control_dt", D), ("actuators", I * NJ), ("latency", I), ("ctrl0", D * NJ),
        ("q_adr", I * NJ), ("dq_adr", I * NJ), ("tau_adr", I * NJ), ("ft_site", I * 2), ("ft_adr", (I * 6) * 2),
        ("ft_mass_com", (D * 4) * 2), ("gravity", D * 3), ("q_resolution", D),
        ("q_bias_on", I), ("tau_bias_on", I), ("w_bias_on", I),
        ("bias_q", D * NJ), ("bias_tau", D * NJ), ("bias_w", D * 12),
        ("noise_q", DP), ("noise_tau", DP), ("noise_force", DP), ("noise_torque", DP),
        ("box", I), ("support_released", I), ("g", D), ("release", D), ("handover_ramp", D),
        ("npush", I), ("nload", I), ("push", PlPush * MAX_PUSHES), ("load", PlLoad * MAX_LOADS),
        ("placed", I * MAX_LOADS), ("any_arm_push", I), ("arm_dofs", I * NJ),
        ("plate", P), ("sites", I * 3), ("load_bodies", I * 2),
        ("q", DP), ("q_meas", DP), ("dq_meas", DP), ("tau_meas", DP), ("wrench", DP), ("q_cmd", DP),
        ("ift", DP), ("ifc", DP), ("tau_l_hat", DP), ("tau_l_true", DP),
        ("step_time", DP), ("site_pos", DP), ("load_pos", DP), ("actuator_force", DP), ("grip_force", DP),
        ("q_servo", DP), ("status", IP), ("qp_failures", IP), ("grip_contacts", IP),
        ("event", EVENT), ("qfrc", DP),
        ("nreq", I), ("next_req", I), ("req_tick", IP), ("out_mode", I), ("out_mode_status", I),
        ("mode", IP), ("mode_status", IP), ("out_mu", I), ("out_mu_conf", I), ("mu_estimate", DP),
        ("mu_confidence", DP),
    ]  # fmt: skip


_lib = None


def _library() -> ctypes.CDLL:
    global _lib
    if _lib is None or _lib[0] != LIBRARY:
        lib = ctypes.CDLL(str(LIBRARY))
        lib.pl_run.restype = I
        lib.pl_run.argtypes = [ctypes.POINTER(PlLoop), P, P, I, I]
        _lib = (LIBRARY, lib)
    return _lib[1]


def unavailable(controller) -> str | None:
    """Why `controller` cannot run in the C loop, or None when it can: the C controller
    (CBackend), or a controller with its own C step function (`plant_loop_step()`, see
    `_binding`: the wall-clock robot server, sim/robot_server_c)."""
    pc = sys.modules.get("sim.paper_controller")  # loaded whenever a CBackend exists
    own = hasattr(controller, "plant_loop_step")
    if not own and (pc is None or type(controller) is not pc.CBackend):
        return f"controller {type(controller).__name__} is not the C controller (CBackend)"
    if not LIBRARY.exists():
        return f"{LIBRARY} not found (make plant-loop)"
    return None


def _dp(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(DP)


def _ip(a: np.ndarray):
    return a.ctypes.data_as(IP)


def run_ticks(
    controller, plant, sensors, dist, grip, sites, loads, latency: int, n: int, raw: dict, progress_at: list[int],
    progress: Callable[[float], None] | None, requests=(),
) -> None:  # fmt: skip
    """Run ticks 0..n-1 from the plant's reset state (controller reset, Disturbances reset,
    noise not yet drawn) and fill `raw` with the per-tick arrays (runner._assemble's names).
    requests: the operator's request ticks (sim/operator.RequestTick), set before their tick's step.
    progress((k + 1) / n) after each tick k of progress_at."""
    m, d = plant.model, plant.data
    step, state, params, inp, out = _binding(controller)
    L = PlLoop()
    L.step = step
    L.state, L.params = state, params
    L.inp, L.out = ctypes.addressof(inp), ctypes.addressof(out)
    Inp, Out = type(inp), type(out)
    L.in_t, L.in_q, L.in_dq, L.in_tau, L.in_wrench = (getattr(Inp, f).offset for f in ("t", "q", "dq", "tau", "wrench"))
    L.out_q_cmd, L.out_tau_l_hat = Out.q_cmd.offset, Out.tau_l_hat.offset
    L.out_ift, L.out_if = Out.internal_force_target.offset, Out.internal_force.offset
    L.out_status, L.out_qp_status = Out.status.offset, Out.qp_status.offset
    L.nqp, L.qp_solved, L.qp_skipped = Out.qp_status.size // ctypes.sizeof(ctypes.c_int), QP["SOLVED"], QP["SKIPPED"]
    L.out_mode, L.out_mode_status = Out.mode.offset, Out.mode_status.offset
    # a controller without a friction estimate (the wall-clock robot server's): -1, logged NaN
    L.out_mu, L.out_mu_conf = (
        getattr(Out, f).offset if hasattr(Out, f) else -1 for f in ("mu_estimate", "mu_confidence")
    )
    if Inp.q.size != 8 * NJ or Inp.wrench.size != 8 * 12:
        raise RuntimeError("plant loop: the controller's input does not have 14 joints and 2 wrenches")

    L.nsub, L.control_dt = plant.n_sub, plant.control_dt
    L.actuators[:] = [int(a) for a in plant.actuators]
    L.latency = latency
    L.ctrl0[:] = d.ctrl[plant.actuators].tolist()

    # the sensors: the noise drawn as Sensors.read draws it, from the same generator state
    noise = sensors.noise
    sensors.reset_noise()
    L.q_adr[:], L.dq_adr[:], L.tau_adr[:] = (a.tolist() for a in (sensors.q_adr, sensors.dq_adr, sensors.tau_adr))
    cal = sensors.calibration
    L.ft_site[:] = cal.site.tolist()
    for s in range(2):
        L.ft_adr[s][:] = cal.adr[s].tolist()
        L.ft_mass_com[s][:] = cal.mass_com[s]
    L.gravity[:] = cal.gravity
    L.q_resolution = noise.q_resolution if noise.q_resolution > 0 else 0.0
    L.q_bias_on, L.tau_bias_on = noise.q_bias_std > 0, noise.tau_bias_std > 0
    L.w_bias_on = noise.force_bias_std > 0 or noise.torque_bias_std > 0
    L.bias_q[:], L.bias_tau[:] = sensors.bias_q.tolist(), sensors.bias_tau.tolist()
    L.bias_w[:] = sensors.bias_wrench.ravel().tolist()
    # Generator.normal(0, s, size) is 0.0 + s * standard_normal, element by element in order
    # (checked bitwise by tests/test_sim_plant_loop.py): one draw of every tick's noise at once.
    channels = [(noise.q_std, NJ), (noise.tau_std, NJ), (noise.force_std, 6), (noise.torque_std, 6)]
    width = sum(w for s, w in channels if s > 0)
    z = sensors.rng.standard_normal((n, width)) if width else None
    arrays, col = [], 0
    for s, w in channels:
        if s > 0:
            arrays.append(np.ascontiguousarray(0.0 + s * z[:, col : col + w]))
            col += w
        else:
            arrays.append(None)
    L.noise_q, L.noise_tau, L.noise_force, L.noise_torque = (_dp(a) for a in arrays)

    # the disturbances
    sched = dist.schedule
    pushes = sched.pushes
    if len(pushes) > MAX_PUSHES or len(sched.loads) > MAX_LOADS:
        raise RuntimeError(f"plant loop: at most {MAX_PUSHES} pushes and {MAX_LOADS} load placements")
    L.box, L.support_released, L.g = dist.box, int(dist.released), dist.g
    L.release, L.handover_ramp = sched.handover.release, sched.handover.ramp
    L.npush, L.nload = len(pushes), len(sched.loads)
    for k, p in enumerate(pushes):
        q = L.push[k]
        q.start, q.ramp, q.hold, q.end = p.pulse.start, p.pulse.ramp, p.pulse.hold, p.pulse.end
        q.wrench[:] = dist.push_wrenches[k].tolist()
        q.has_point = p.point is not None
        q.point[:] = [float(v) for v in p.point] if p.point is not None else [0.0] * 3
        q.body, q.is_arm = dist.push_body[k], p.kind == "arm"
    load_index = {name: i for i, name in enumerate(dist.load_body)}
    for i, lp in enumerate(sched.loads):
        L.load[i].body, L.load[i].at, L.load[i].ramp = dist.load_body[lp.load], lp.at, lp.ramp
        L.load[i].load = load_index[lp.load]
    for name in dist.placed:
        L.placed[load_index[name]] = 1
    L.any_arm_push = bool(dist.arm_pushes)
    L.arm_dofs[:] = dist.arm_dofs.tolist()
    plate = np.full((m.ngeom, m.ngeom), -1, dtype=np.int8)
    for g1, row in enumerate(grip.plate):
        plate[g1] = row
    L.plate = plate.ctypes.data
    L.sites[:], L.load_bodies[:] = sites, loads

    # the log
    f64 = {
        "q": (NJ,), "q_meas": (NJ,), "dq_meas": (NJ,), "tau_meas": (NJ,), "wrench": (2, 6), "q_cmd": (NJ,),
        "internal_force_target": (), "internal_force": (), "tau_l_hat": (NJ,), "step_time": (), "site_pos": (3, 3),
        "load_pos": (2, 3), "actuator_force": (NJ,), "grip_force": (2,), "q_servo": (NJ,), "mu_estimate": (),
        "mu_confidence": (),
    }  # fmt: skip
    for name, shape in f64.items():
        raw[name] = np.zeros((n, *shape))
    raw["tau_l_true"] = np.zeros((n, NJ))
    for name, shape in {"status": (), "qp_failures": (), "grip_contacts": (2,), "mode": (), "mode_status": ()}.items():
        raw[name] = np.zeros((n, *shape), dtype=np.intc)
    L.q, L.q_meas, L.dq_meas, L.tau_meas, L.wrench, L.q_cmd = (
        _dp(raw[k]) for k in ("q", "q_meas", "dq_meas", "tau_meas", "wrench", "q_cmd")
    )
    L.ift, L.ifc, L.tau_l_hat = _dp(raw["internal_force_target"]), _dp(raw["internal_force"]), _dp(raw["tau_l_hat"])
    L.tau_l_true = _dp(raw["tau_l_true"]) if dist.arm_pushes else None
    L.step_time, L.site_pos, L.load_pos = _dp(raw["step_time"]), _dp(raw["site_pos"]), _dp(raw["load_pos"])
    L.actuator_force, L.grip_force, L.q_servo = _dp(raw["actuator_force"]), _dp(raw["grip_force"]), _dp(raw["q_servo"])
    L.status, L.qp_failures, L.grip_contacts = _ip(raw["status"]), _ip(raw["qp_failures"]), _ip(raw["grip_contacts"])
    L.mode, L.mode_status = _ip(raw["mode"]), _ip(raw["mode_status"])
    L.mu_estimate, L.mu_confidence = _dp(raw["mu_estimate"]), _dp(raw["mu_confidence"])
    req_tick = np.array([r.tick for r in requests], dtype=np.intc)
    L.nreq, L.next_req, L.req_tick = len(requests), 0, _ip(req_tick)
    qfrc = np.zeros(m.nv)
    L.qfrc = _dp(qfrc)

    # the discrete events: Python does them (Disturbances.release, Disturbances.place)
    errors: list[BaseException] = []

    def event(kind: int, index: int) -> None:
        try:
            if kind == 0:
                dist.release(d)
            elif kind == 1:
                dist.place(d, sched.loads[index])
            else:
                r = requests[index]
                controller.request(r.code, r.pregrasp, r.move_offset)
        except BaseException as exc:  # noqa: BLE001 (raised after the C call returns)
            errors.append(exc)

    L.event = EVENT(event)
    run = _library().pl_run
    mp, dp = ctypes.c_void_p(m._address), ctypes.c_void_p(d._address)
    k0 = 0
    for end in progress_at if progress is not None else [n - 1]:
        rc = run(ctypes.byref(L), mp, dp, k0, end + 1)
        if errors:
            raise errors[0]
        if rc:
            k = rc - 1
            raise ValueError(f"q_cmd must be 14 finite joint positions, got {raw['q_servo'][k]!r} (tick {k})")
        plant.ticks = end + 1
        if progress is not None:
            progress((end + 1) / n)
        k0 = end + 1
    if hasattr(controller, "step_times"):
        controller.step_times.extend(raw["step_time"].tolist())


def _binding(controller) -> tuple:
    """(step function address, state address, params address, input, output) of the C step the
    loop calls: ctl_step of a CBackend, or the controller's own `plant_loop_step()` (input and
    output: ctypes structures with ctl.h's field names for the fields the loop uses)."""
    if hasattr(controller, "plant_loop_step"):
        return controller.plant_loop_step()
    ctl = controller.ctl
    step = ctypes.cast(ctl.lib.function("ctl_step"), P).value
    return step, ctypes.addressof(ctl.state), ctypes.addressof(ctl.params), ctl.inp, ctl.out
