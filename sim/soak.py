"""The soak run: push-both with a random, seeded disturbance schedule for minutes on end,
through the runtime process (build/runtime/ctl_runtime) and the MuJoCo robot server on loopback.

    python -m sim.soak [--minutes 10 | --seconds S] [--seed N] [--out DIR] [--fault nan|frozen|none]
        [--fault-every S] [--mode lockstep|free] [--server c|python] [--loads] [--max-hold S]
        [--max-slip-mm MM] [--max-stale-pct P] [--work DIR] [--runtime PATH] [--set FIELD=VALUE]...
        [--hidden-fault-at S]

The schedule (`random_schedule`, seeded): from FIRST_EVENT to the end, two independent streams,
one of box pushes (5 N at most along a random axis and sign, as push-box and push-both) and one
of arm pulls (20 N at most, on a random forearm or upper arm, up or down, as push-arm and
push-both), each pulse with a random magnitude, raised-cosine ramps no quicker and holds no
longer than the scenarios' (`--max-hold` lengthens them), a random gap before the next, so the
two overlap at random; `--loads` adds the 800 g
load and the 200 g one on it at random times (1.4 kg in all, what `optimized` holds: the
controller's mu 0.15 and normal_force_max 80 N give 2 x 0.15 x 80 = 24 N of friction against
13.7 N of weight plus a 5 N push).

Faults: the runtime's safe hold latches (runtime_c/rt/safety.c: RUN -> HOLD -> STOPPED, then
it exits), so a fault cannot be injected mid-run and recovered from. The soak therefore injects
its fault (`--fault`, default a NaN in the right F/T's fz for one tick) at the end of a run,
where the runtime must answer it with a hold at that very tick, and `--fault-every S` splits the
soak into consecutive runs of S s, each a fresh runtime and a fresh robot (the grasp, the
hand-over) ending with its fault: a few faults at known times. "No safe hold except where a
fault was injected" then means: every run's only hold is the answer to its declared fault (the
reason the fault implies, within a few ticks of it; with `--fault none`, the end of duration_s),
and every declared fault was answered.

Mode (the clock): `lockstep` (default here; `make soak CLOCK=lockstep`: every state answered
before the plant moves on, deterministic, slower than real time) or `free` (`make soak`: the
wall clock; the robot server ticks every 1 ms of CLOCK_MONOTONIC and the runtime runs on its
deadlines, sync = deadline, SCHED_FIFO 80 on CPU 1). Free running uses the C robot server
(sim/robot_server_c: the plant loop in C, the server pinned to CPU 0), which holds 1 kHz here;
`--server python` the Python one, which does not (sim/README.md). Free running then fails on
more than `--max-stale-pct` (1 %) of the periods without a fresh state at the runtime.

Writes DIR/soak.json (default results/): the schedule, ticks, holds and what explains them,
the runtime's timing (histograms merged over the runs), box slip and drift, the q_cmd margin to
the limits, QP failures, pass/fail and the reasons; the runs' raw outputs stay in --work
(default build/soak). Exit status 0 on pass, 1 on failure.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import functools
import json
import math
import os
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim import robot
from sim.disturbances import LoadPlacement, Pulse, Push, Schedule, schedule_to_dict
from sim.runtime_session import RUNTIME, Session, SessionError, run_session
from sim.scenarios import ARM_PUSH_N, ARM_RAMP, BOX_PUSH_N, BOX_RAMP, FIRST_EVENT, HANDOVER, HOLD_FROM

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "push-both"
DT = 1e-3  # [s] the control period
FAULTS = ("nan", "frozen", "none")
FAULT_REASON = {"nan": "sensor_not_finite", "frozen": "sensor_frozen"}
MODES = ("lockstep", "free")

# The random schedule: [lo, hi) ranges [s] and [N].
BOX_MAGNITUDE = (0.3 * BOX_PUSH_N, BOX_PUSH_N)
ARM_MAGNITUDE = (0.3 * ARM_PUSH_N, ARM_PUSH_N)
BOX_RAMPS = (BOX_RAMP, BOX_RAMP + 0.5)  # push-box's 0.3 s is the quickest
ARM_RAMPS = (ARM_RAMP, ARM_RAMP + 0.5)  # push-both's 0.5 s is the quickest
BOX_HOLDS = (0.2, 0.5)  # push-box holds 0.5 s, push-both 0.4 s
ARM_HOLDS = (0.3, 0.9)  # push-arm holds 0.6 s, push-both 0.9 s
GAPS = (0.3, 3.0)
ARM_ROLES = ("left_forearm", "right_forearm", "left_upper_arm", "right_upper_arm")  # the robot's links pushed
QUIET_END = 0.5  # [s] no push in the last part of a run (the fault comes to a settled grip)
QUIET_AFTER = 0.5  # [s] box drift is read this long after the last push ended
TREND_MIN_S = 30.0  # [s] the drift trend (a line fitted to the quiet instants) needs this span
MIN_RUN = 5.0  # [s] shortest run (--fault-every)

# Pass criteria
SLIP_WARN_MM = 2.0  # [mm] box slip on the plates beyond the scenarios' bound (push-box, optimized): a warning
MAX_Q_VIOLATION = 1e-3  # [rad] true joint beyond its range
MIN_STEP_FRACTION = 0.99  # free running: share of the periods in RUN with a controller step (1 - the stale bound)
MAX_STALE_FRACTION = 0.01  # free running: share of the periods without a fresh state (the issue's goal)
SERVERS = ("c", "python")  # free running's robot server (runtime_session.SERVERS)
CLOCKS = {"lockstep": "lock-step", "free": "wall"}  # soak.json's `clock` of each mode
# server.json's wall-clock counters (sim/robot_server_c) summed over the runs
SERVER_COUNTERS = ("commands_superseded", "overruns", "stalls", "answers_missing", "ticks_paced")


@dataclass(frozen=True)
class Fault:
    """A fault the server injects at `at` [s of its run]; declared: the soak expects its hold."""

    kind: str
    at: float
    declared: bool = True

    @property
    def reason(self) -> str:
        return FAULT_REASON[self.kind]

    def window(self, frozen_cycles: int) -> float:
        """[s] after `at` within which the hold must come."""
        return (frozen_cycles * DT if self.kind == "frozen" else 0.0) + 0.02


@dataclass
class Segment:
    """One run of the runtime against a fresh robot: soak time [offset, offset + duration)."""

    index: int
    offset: float
    duration: float
    schedule: Schedule
    fault: Fault | None = None


# -- the schedule


def _stream(rng: np.random.Generator, end: float, ramps, holds, make) -> list[Push]:
    """Pulses one after the other from FIRST_EVENT + U(0, 1) s until `end` [s], each drawn with its
    push (`make(rng, pulse)`) before the gap to the next: a shorter run's stream is a prefix of a
    longer one's."""
    out, t = [], FIRST_EVENT + rng.uniform(0.0, 1.0)
    for _ in range(1_000_000):  # bounded; ends by time
        pulse = Pulse(round(float(t), 3), round(float(rng.uniform(*ramps)), 3), round(float(rng.uniform(*holds)), 3))
        push = make(rng, pulse)
        if pulse.end > end:
            break
        out.append(push)
        t = pulse.end + rng.uniform(*GAPS)
    return out


def _box_push(rng: np.random.Generator, pulse: Pulse) -> Push:
    axis, sign = int(rng.integers(3)), float(rng.choice((-1.0, 1.0)))
    w = [0.0] * 6
    w[axis] = round(sign * rng.uniform(*BOX_MAGNITUDE), 3)
    return Push("object", tuple(w), pulse, "box", label=f"box {'-' if sign < 0 else '+'}{'xyz'[axis]}")


def _arm_pull(rng: np.random.Generator, pulse: Pulse) -> Push:
    body, sign = robot.active().links[str(rng.choice(ARM_ROLES))], float(rng.choice((-1.0, 1.0)))
    fz = round(sign * rng.uniform(*ARM_MAGNITUDE), 3)
    part = "forearm" if body.endswith("5") else "upper arm"
    label = f"{body.split('_')[0]} {part} {'up' if sign > 0 else 'down'}"
    return Push(body, (0.0, 0.0, fz, 0.0, 0.0, 0.0), pulse, "arm", label=label)


def random_schedule(seed, duration: float, loads: bool = False, max_hold: float | None = None) -> Schedule:
    """push-both's kind of disturbances at random for a run of `duration` [s] (module doc); seed:
    an int or a sequence of them (box pushes, arm pulls and loads draw from their own streams);
    max_hold [s]: the longest hold of either kind instead of the scenarios' (BOX_HOLDS, ARM_HOLDS)."""
    rng_box, rng_arm, rng_load = (np.random.default_rng([*np.atleast_1d(seed).tolist(), k]) for k in range(3))
    end = duration - QUIET_END
    box_holds = BOX_HOLDS if max_hold is None else (BOX_HOLDS[0], max_hold)
    arm_holds = ARM_HOLDS if max_hold is None else (ARM_HOLDS[0], max_hold)
    pushes = _stream(rng_box, end, BOX_RAMPS, box_holds, _box_push)
    pushes += _stream(rng_arm, end, ARM_RAMPS, arm_holds, _arm_pull)
    pushes.sort(key=lambda p: p.pulse.start)
    placed = []
    if loads and end > FIRST_EVENT + 4.0:
        span = 0.3 * (end - FIRST_EVENT - 3.0)  # both within the first third or so
        t800 = round(float(rng_load.uniform(FIRST_EVENT + 1.0, FIRST_EVENT + 1.0 + span)), 3)
        t200 = round(float(rng_load.uniform(t800 + 1.0, t800 + 1.0 + span)), 3)
        placed = [LoadPlacement("load_800g", "object", t800), LoadPlacement("load_200g", "load_800g", t200)]
    return Schedule(HANDOVER, pushes=tuple(pushes), loads=tuple(placed))


def plan(
    duration: float,
    seed: int,
    fault: str = "nan",
    fault_every: float = 0.0,
    loads: bool = False,
    hidden_fault_at: float | None = None,
    max_hold: float | None = None,
) -> list[Segment]:
    """The runs of a soak of `duration` [s]: one, or one per `fault_every` s, each with its own
    random schedule (seeded by (seed, index)) and, unless fault == 'none', its fault at its end.
    hidden_fault_at [s of soak time]: a NaN injected there but not declared (it takes the place
    of that run's declared fault: the server injects one fault per run)."""
    if fault not in FAULTS:
        raise ValueError(f"unknown fault {fault!r}; choose from: {', '.join(FAULTS)}")
    if duration < MIN_RUN:
        raise ValueError(f"the soak must last at least {MIN_RUN} s, got {duration}")
    if fault_every and fault_every < MIN_RUN:
        raise ValueError(f"--fault-every must be at least {MIN_RUN} s, got {fault_every}")
    n = max(1, math.ceil(duration / fault_every - 1e-9)) if fault_every else 1
    edges = [min(duration, k * fault_every) for k in range(n)] + [duration] if fault_every else [0.0, duration]
    if len(edges) > 2 and edges[-1] - edges[-2] < MIN_RUN:  # a short remainder joins the run before it
        del edges[-2]
    out = []
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        length = round(b - a, 3)
        sched = random_schedule([seed, k], length, loads, max_hold)
        f = None if fault == "none" else Fault(fault, length)
        if hidden_fault_at is not None and a <= hidden_fault_at < b:
            f = Fault("nan", round(hidden_fault_at - a, 3), declared=False)
        out.append(Segment(k, round(a, 3), length, sched, f))
    return out


# -- running


def _limits(runtime: Path, config: Path) -> dict[str, np.ndarray]:
    """q_min, q_max, v_max of the runtime with this config (its --print-config)."""
    text = subprocess.run([str(runtime), "--print-config", str(config)], capture_output=True, text=True).stdout
    out = {}
    for line in text.splitlines():
        key, _, value = line.partition("=")
        if key.strip() in ("q_min", "q_max", "v_max", "frozen_cycles", "hold_s"):
            out[key.strip()] = np.array([float(v) for v in value.split("#")[0].split()])
    return out


def run_segment(
    seg: Segment, folder: Path, mode: str, seed: int, settings: dict, runtime: Path, server: str = "c"
) -> Session:
    folder.mkdir(parents=True, exist_ok=True)
    sched_path = folder / "schedule.json"
    sched_path.write_text(json.dumps(schedule_to_dict(seg.schedule), indent=1))
    s = {"log_every": 100}
    if mode == "free":
        s.update(rt_priority=80, cpu=1)
    s.update(settings)
    hold_s = float(s.get("hold_s", 0.2))
    f = seg.fault
    if f is None:
        runtime_duration, server_duration = seg.duration, None
    else:  # the runtime would run on past the fault; the server stops a little after the hold
        runtime_duration = seg.duration + 1.0
        frozen = int(s.get("frozen_cycles", 100)) * DT if f.kind == "frozen" else 0.0
        server_duration = f.at + frozen + hold_s + (0.5 if mode == "lockstep" else 1.5)
        server_duration = max(server_duration, min(runtime_duration, seg.duration + 0.5))
    return run_session(
        folder,
        SCENARIO,
        runtime_duration,
        sync="lockstep" if mode == "lockstep" else "deadline",
        server_duration=server_duration,
        fault="none" if f is None else f.kind,
        fault_at=0.0 if f is None else f.at,
        seed=seed,
        settings=s,
        runtime=runtime,
        timeout=seg.duration * (4.0 if mode == "lockstep" else 2.0) + 180.0,
        schedule=sched_path,
        server="python" if mode == "lockstep" else server,
    )


# -- analysis


RT_HIST_BINS = 5000  # timing.h; checked against the library's sizeof(RtHist) at load


class _RtHist(ctypes.Structure):
    """runtime_c/rt/timing.h's RtHist."""

    _fields_ = [
        ("bins", ctypes.c_ulonglong * RT_HIST_BINS),
        ("overflow", ctypes.c_ulonglong),
        ("count", ctypes.c_ulonglong),
        ("min_ns", ctypes.c_int64),
        ("max_ns", ctypes.c_int64),
        ("sum_ns", ctypes.c_double),
    ]


@functools.cache
def _timing_lib() -> ctypes.CDLL:
    """The runtime's own histogram code (timing.c in build/<robot>/libctl_rt.so, `make runtime`)."""
    path = robot.active().library.parent / "libctl_rt.so"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run `make runtime` first")
    lib = ctypes.CDLL(str(path))
    lib.rt_hist_size.restype = ctypes.c_ulong
    if lib.rt_hist_size() != ctypes.sizeof(_RtHist):
        raise RuntimeError(
            f"{path}: RtHist is {lib.rt_hist_size()} bytes, sim/soak.py's mirror {ctypes.sizeof(_RtHist)}"
        )
    lib.rt_hist_init.argtypes = [ctypes.POINTER(_RtHist)]
    lib.rt_hist_merge.argtypes = [ctypes.POINTER(_RtHist), ctypes.POINTER(_RtHist)]
    lib.rt_hist_quantile_us.argtypes = [ctypes.POINTER(_RtHist), ctypes.c_double]
    lib.rt_hist_quantile_us.restype = ctypes.c_double
    return lib


def _hist_from_json(h: dict) -> _RtHist:
    """A run's histogram back from its stats JSON (rt_hist_json: the non-empty 1 us bins)."""
    out = _RtHist()
    for k, c in h.get("histogram_us", []):
        out.bins[int(k)] = int(c)
    out.overflow, out.count = int(h.get("overflow", 0)), int(h["count"])
    out.min_ns, out.max_ns = round(h["min_us"] * 1e3), round(h["max_us"] * 1e3)
    out.sum_ns = h["mean_us"] * 1e3 * h["count"]
    return out


def _hist_merge(hists: list[dict]) -> dict:
    """Merged runtime histograms (1 us bins), merged and read by timing.c itself."""
    hists = [h for h in hists if h.get("count")]
    if not hists:
        return {"count": 0}
    lib, merged = _timing_lib(), _RtHist()
    lib.rt_hist_init(ctypes.byref(merged))
    for h in hists:
        lib.rt_hist_merge(ctypes.byref(merged), ctypes.byref(_hist_from_json(h)))
    out = {"count": merged.count, "min_us": merged.min_ns * 1e-3, "mean_us": merged.sum_ns / merged.count * 1e-3}
    for name, q in (("p50_us", 0.5), ("p90_us", 0.9), ("p99_us", 0.99), ("p999_us", 0.999)):
        out[name] = lib.rt_hist_quantile_us(ctypes.byref(merged), q)
    return {**out, "max_us": merged.max_ns * 1e-3, "overflow": merged.overflow}


def _windows(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[0::2], edges[1::2]))


def analyse_segment(seg: Segment, s: Session, runtime: Path, mode: str) -> dict:
    """What one run did: its hold and what explains it, ticks, box, limits, QP, timing inputs."""
    st, srv, m = s.stats, s.server, s.metrics
    log, cmds = s.log, s.commands
    lim = _limits(runtime, s.folder / "runtime.cfg")
    frozen_cycles = int(lim.get("frozen_cycles", [100])[0])
    safety = st.get("safety", {})
    out = {
        "index": seg.index,
        "offset_s": seg.offset,
        "duration_s": seg.duration,
        "runtime_rc": s.runtime_rc,
        "server_rc": s.server_rc,
        "fault": None if seg.fault is None else vars(seg.fault) | {"at_soak_s": round(seg.offset + seg.fault.at, 3)},
        "final_state": safety.get("state"),
        "final_reason": safety.get("reason"),
        "control_ticks": int(st.get("control_ticks", 0)),
        "server_ticks": int(srv.get("ticks", 0)),
        "wall_s": st.get("wall_s"),
    }
    events, t_hold = _holds(seg, s.folder, cmds, safety, frozen_cycles)
    out["holds"] = events
    out["fault_answered"] = None
    if seg.fault is not None and seg.fault.declared:
        out["fault_answered"] = any(e["explained_by"] and e["explained_by"].startswith("injected") for e in events)
    # how far the run got: lock-step steps the controller on every state (1 ms each) until the
    # hold; free running, the time of the newest state when the hold began
    if mode == "lockstep" or t_hold is None:
        t_end = out["control_ticks"] * DT
    else:
        t_end = t_hold
    out["hold_at_s"] = t_hold
    out["ran_s"] = round(t_end, 3)
    expected = int(round(t_end / DT))
    out["expected_ticks"] = expected
    out["step_fraction"] = out["control_ticks"] / expected if expected else 0.0
    box, grip_force = _box_motion(seg, log, m, t_end)
    if grip_force is not None:
        out["grip_force_n"] = grip_force
    out["box"] = box
    out["limits"] = _command_limits(seg, lim, cmds, log, m, safety)
    out |= _counters(st, srv, cmds, safety, mode, expected)
    return out


def _holds(seg: Segment, folder: Path, cmds: dict, safety: dict, frozen_cycles: int) -> tuple[list[dict], float | None]:
    """The run's hold events, each with what explains it (None: nothing), and the hold's time [s of the run]."""
    # the hold (a latched runtime holds once at most) and when: the state the first HOLD answers
    events = []
    first_hold = np.flatnonzero(cmds.get("mode", np.zeros(0, int)) == 1)
    t_hold = float((cmds["state_seq"][first_hold[0]] - 1) * DT) if first_hold.size else None
    for tr in safety.get("transitions", []):
        if tr["to"] == "hold" or (tr["from"] == "startup" and tr["to"] == "stopped"):
            ev = {"segment": seg.index, "reason": tr["reason"], "text": tr["text"], "cycle": tr["cycle"]}
            ev["t_run_s"] = t_hold if tr["to"] == "hold" else 0.0
            ev["t_s"] = None if ev["t_run_s"] is None else round(seg.offset + ev["t_run_s"], 3)
            f = seg.fault
            ev["explained_by"] = None
            if tr["to"] == "hold" and tr["reason"] == "duration":
                ev["explained_by"] = "end of duration_s (planned)"
            elif (
                f is not None
                and f.declared
                and tr["to"] == "hold"
                and tr["reason"] == f.reason
                and t_hold is not None
                and f.at - 1e-9 <= t_hold <= f.at + f.window(frozen_cycles)
            ):
                ev["explained_by"] = f"injected {f.kind} at {seg.offset + f.at:.3f} s"
            events.append(ev)
    # a hold for want of states: how long the wall-clock server was stalled when its states stopped
    timing_npz = folder / "server" / "timing.npz"
    if t_hold is not None and timing_npz.exists():
        z = np.load(timing_npz)
        k = int(round(t_hold / DT))
        for ev in events:
            if ev["reason"] == "no_fresh_state":
                late, answer = z["send_late_ns"][k : k + 3], z["answer_ns"][max(0, k - 1) : k + 2]
                ev["server_stall_ms"] = float(max([0.0, *(late * 1e-6), *(answer[answer >= 0] * 1e-6)]))
    return events, t_hold


def _box_motion(seg: Segment, log: dict, m: dict, t_end: float) -> tuple[dict, dict | None]:
    """The box over the controlled part of the run [HOLD_FROM, t_end): dropped, slip on the plates, drift
    at rest, displacement under each kind of push; and the grip force's range (None: no log)."""
    box = {"dropped": bool(m.get("box_dropped")), "dropped_at_s": m.get("box_dropped_at_s")}
    grip_force = None
    if "t" in log and t_end > FIRST_EVENT:
        t = log["t"]
        run = (t >= HOLD_FROM) & (t < t_end)
        k0 = int(np.argmax(run))
        slip = np.linalg.norm(log["box_rel"][run] - log["box_rel"][k0], axis=1) * 1e3
        box["slip_max_mm"], box["slip_final_mm"] = float(slip.max()), float(slip[-1])
        pushing = log["box_push"] | log["arm_push"]
        recent = np.convolve(pushing.astype(float), np.ones(int(QUIET_AFTER / DT)), mode="full")[: len(t)] > 0
        # drift: the box at rest (no push for QUIET_AFTER s) against where it sat at the end of the
        # settling, or a second after the last load came (a load sinks the box by m g / K_a)
        t_ref = max([FIRST_EVENT] + [lp.at + lp.ramp + 1.0 for lp in seg.schedule.loads])
        quiet = ~recent & (t >= t_ref) & (t < t_end)
        ref = log["box_pos"][int(np.argmax(t >= t_ref))]
        box["drift_ref_s"] = t_ref
        if quiet.any():
            d = (log["box_pos"][quiet] - ref) * 1e3
            dn = np.linalg.norm(d, axis=1)
            tq = t[quiet]
            slope = np.polyfit(tq / 60.0, d, 1)[0] if tq[-1] - tq[0] >= TREND_MIN_S else None
            box |= {
                "drift_quiet_max_mm": float(dn.max()),
                "drift_final_mm": float(dn[-1]),
                "drift_trend_mm_per_min": None if slope is None else float(np.linalg.norm(slope)),
                "quiet_s": float(quiet.sum() * DT),
            }
        for kind, mask, other in (("box", log["box_push"], log["arm_push"]), ("arm", log["arm_push"], log["box_push"])):
            worst = 0.0
            for a, b in _windows(mask & run):
                sel = ~other[a:b]
                if sel.any():
                    d = np.linalg.norm(log["box_pos"][a:b][sel] - log["box_pos"][a], axis=1)
                    worst = max(worst, float(d.max()))
            box[f"disp_{kind}_push_max_mm"] = worst * 1e3
        grip_force = {
            "min": float(log["grip_force"][run & (t >= FIRST_EVENT)].mean(axis=1).min()),
            "max": float(log["grip_force"][run & (t >= FIRST_EVENT)].mean(axis=1).max()),
        }
    return box, grip_force


def _command_limits(seg: Segment, lim: dict, cmds: dict, log: dict, m: dict, safety: dict) -> dict:
    """The limits: every command the robot received, and the plant's joints."""
    q_min, q_max, v_max = lim.get("q_min"), lim.get("q_max"), lim.get("v_max")
    lims = {}
    if q_min is None or q_max is None or v_max is None:
        pass  # no runtime config (the run did not start)
    elif "q_cmd" in cmds and len(cmds["q_cmd"]):
        q, dq = cmds["q_cmd"], cmds["dq_cmd"]
        margin = np.minimum(q - q_min, q_max - q)
        i, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
        step = np.abs(np.diff(q, axis=0))
        lims["q_cmd_margin_rad"] = {
            "min": float(margin[i, j]),
            "joint": robot.active().joints[j],
            "t_s": round(seg.offset + float(cmds["state_seq"][i] - 1) * DT, 3),
            "per_joint": [float(v) for v in margin.min(axis=0)],
        }
        lims["q_cmd_outside"] = int(np.sum(margin < 0))
        lims["dq_cmd_beyond_v_max"] = int(np.sum(np.abs(dq) > v_max))
        lims["q_cmd_rate_beyond_v_max"] = int(np.sum(step > v_max * DT * (1 + 1e-9) + 1e-15))
    if "q" in log and q_min is not None:
        qt = log["q"]
        mt = np.minimum(qt - q_min, q_max - qt)
        lims["q_margin_rad"] = {"min": float(mt.min()), "joint": robot.active().joints[int(np.argmin(mt.min(axis=0)))]}
    lims["q_limit_violation_rad"] = m.get("q_limit_violation_rad")
    for k in ("clamped_q", "rate_limited", "clamped_dq"):
        lims[k] = safety.get(k)
    return lims


def _counters(st: dict, srv: dict, cmds: dict, safety: dict, mode: str, expected: int) -> dict:
    """The run's QP statuses, the runtime's timing and reception counters, the stale periods and the
    robot server's counters and timing."""
    counts = st.get("controller", {}).get("status_counts", {})
    out = {
        "qp": {
            "fail_ticks": safety.get("qp_fail_ticks"),
            "status_nonzero_ticks": int(sum(v for k, v in counts.items() if k != "0")),
            "status_counts": {k: v for k, v in counts.items() if v},
        }
    }
    out["timing_raw"] = st.get("timing", {})
    out["rx"] = st.get("rx", {})
    out["stale_cycles"] = safety.get("stale_cycles")
    out["stale_fraction"] = (out["stale_cycles"] or 0) / expected if expected else None
    if mode == "free":  # when they came (CI and shared machines have their busy spells)
        out["stale_per_10s"] = stale_windows(cmds)
    keys = ("states_sent", "commands_received", "command_timeouts", "commands_late")
    out["server"] = {k: srv.get(k) for k in keys + (SERVER_COUNTERS if srv.get("clock") == "wall" else ())}
    out["server_wall_s"] = srv.get("wall_s")
    # the wall-clock server's view: its lateness at the send, the answer's arrival, its own work [us]
    out["server_timing"] = {k: srv[k] for k in ("send_late_us", "answer_us", "work_us", "realtime") if k in srv}
    return out


def _summarise(
    segs: list[Segment],
    results: list[dict],
    mode: str,
    max_slip_mm: float | None,
    max_stale_fraction: float = MAX_STALE_FRACTION,
) -> dict:
    """Totals over the runs, pass/fail and its reasons, and warnings (which do not fail it)."""
    reasons, warnings = [], []
    holds = [e for r in results for e in r["holds"]]
    for e in holds:
        if not e["explained_by"]:
            when = "?" if e["t_s"] is None else f"{e['t_s']:.3f} s"
            stall = e.get("server_stall_ms")
            reasons.append(
                f"unexplained safe hold at {when} (run {e['segment']}): {e['reason']}: {e['text']}"
                + (f" (the robot server was stalled {stall:.0f} ms there)" if stall and stall >= 1.0 else "")
            )
    faults = []
    for seg, r in zip(segs, results):
        if r.get("error"):
            reasons.append(f"run {seg.index}: {r['error']}")
        f = seg.fault
        if f is not None:
            faults.append(_fault_record(seg, r))
            if f.declared and not faults[-1]["answered"]:
                reasons.append(f"injected {f.kind} at {seg.offset + f.at:.3f} s was not answered by a hold")
        reasons += _run_reasons(seg, r, mode, max_stale_fraction)
        motion_reasons, motion_warnings = _motion_checks(seg, r, max_slip_mm)
        reasons += motion_reasons
        warnings += motion_warnings
    return _totals(results, holds, faults) | {"pass": not reasons, "reasons": reasons, "warnings": warnings}


def _fault_record(seg: Segment, r: dict) -> dict:
    """The run's fault and whether a hold answered it."""
    f = seg.fault
    ans = [e for e in r["holds"] if e["explained_by"] and e["explained_by"].startswith("injected")]
    return {
        "kind": f.kind,
        "at_s": round(seg.offset + f.at, 3),
        "declared": f.declared,
        "expected_reason": f.reason,
        "answered": bool(ans),
        "hold_at_s": ans[0]["t_s"] if ans else None,
    }


def _run_reasons(seg: Segment, r: dict, mode: str, max_stale_fraction: float) -> list[str]:
    """What failed in how the run went: its end, the processes' exits, the states and the steps."""
    reasons = []
    if r["ran_s"] < seg.duration - 0.5 * DT - (0.05 if mode == "free" else 0.0):
        reasons.append(f"run {seg.index} ended at {r['ran_s']:.3f} s of its {seg.duration:.3f} s")
    if r["server_rc"] != 0:
        reasons.append(f"run {seg.index}: robot server exit {r['server_rc']}")
    exp_rc = 0 if (seg.fault is None or not seg.fault.declared) else 3
    if r["runtime_rc"] != exp_rc and all(e["explained_by"] for e in r["holds"]):
        reasons.append(f"run {seg.index}: runtime exit {r['runtime_rc']} (expected {exp_rc})")
    if mode == "lockstep":
        if r["server"]["command_timeouts"]:
            reasons.append(f"run {seg.index}: {r['server']['command_timeouts']} command timeouts")
    elif r["stale_fraction"] is not None and r["stale_fraction"] > max_stale_fraction:
        reasons.append(
            f"run {seg.index}: {r['stale_cycles']} of {r['expected_ticks']} periods without a fresh state "
            f"({100 * r['stale_fraction']:.2f} % > {100 * max_stale_fraction:g} %)"
        )
    elif r["step_fraction"] < (min_step := min(MIN_STEP_FRACTION, 1.0 - max_stale_fraction)):
        reasons.append(
            f"run {seg.index}: the controller stepped on {100 * r['step_fraction']:.1f} % of the "
            f"{r['expected_ticks']} periods (< {100 * min_step:.0f} %): {r['stale_cycles']} cycles "
            f"without a fresh state (the robot late), {r['timing_raw'].get('overruns')} overruns (the runtime late)"
        )
    for k in ("malformed", "lost", "stale"):
        if r["rx"].get(k):
            reasons.append(f"run {seg.index}: {r['rx'][k]} {k} states")
    return reasons


def _motion_checks(seg: Segment, r: dict, max_slip_mm: float | None) -> tuple[list[str], list[str]]:
    """What failed (reasons) or is beyond the short scenarios' bound (warnings) in the box's and the
    joints' motion."""
    reasons, warnings = [], []
    b = r["box"]
    if b["dropped"]:
        reasons.append(f"run {seg.index}: box dropped at {b['dropped_at_s']} s")
    slip = b.get("slip_max_mm") or 0.0
    if max_slip_mm is not None and slip > max_slip_mm:
        reasons.append(f"run {seg.index}: box slip {slip:.2f} mm > {max_slip_mm} mm")
    elif slip > SLIP_WARN_MM:
        trend = b.get("drift_trend_mm_per_min")
        warnings.append(
            f"run {seg.index}: box slip on the plates {slip:.2f} mm (final {b['slip_final_mm']:.2f} mm) > "
            f"{SLIP_WARN_MM} mm, the bound of the short scenarios"
            + (f"; the box at rest drifts {trend:.2f} mm/min" if trend is not None else "")
        )
    L = r["limits"]
    if L.get("q_cmd_outside") or L.get("dq_cmd_beyond_v_max") or L.get("q_cmd_rate_beyond_v_max"):
        reasons.append(
            f"run {seg.index}: commands beyond the limits: {L.get('q_cmd_outside')} q, "
            f"{L.get('dq_cmd_beyond_v_max')} dq, {L.get('q_cmd_rate_beyond_v_max')} rate"
        )
    if (L.get("q_limit_violation_rad") or 0.0) > MAX_Q_VIOLATION:
        reasons.append(f"run {seg.index}: a joint {L['q_limit_violation_rad']:.4f} rad beyond its range")
    return reasons, warnings


def _totals(results: list[dict], holds: list[dict], faults: list[dict]) -> dict:
    """The report's totals over the runs: ticks, holds, faults, timing (the histograms merged), the
    states, the server, the box, the limits and the QP."""

    def total(key, sub=None):
        return sum((r[key] if sub is None else r[key].get(sub)) or 0 for r in results)

    timing = {
        "overruns": sum(r["timing_raw"].get("overruns", 0) for r in results),
        "missed_deadlines": sum(r["timing_raw"].get("missed_deadlines", 0) for r in results),
    }
    for name in ("period", "wakeup_latency", "rx_wait", "compute", "ctl_step"):
        timing[name] = _hist_merge([r["timing_raw"].get(name, {}) for r in results])
    cycles = timing["wakeup_latency"].get("count", 0)
    timing["overrun_fraction"] = timing["overruns"] / cycles if cycles else None
    expected = total("expected_ticks")
    margins = [r["limits"]["q_cmd_margin_rad"] for r in results if "q_cmd_margin_rad" in r["limits"]]
    qm = [r["limits"]["q_margin_rad"] for r in results if "q_margin_rad" in r["limits"]]

    def worst(key, agg=max):
        vals = [r["box"][key] for r in results if r["box"].get(key) is not None]
        return agg(vals) if vals else None

    return {
        "ticks": {
            "control": total("control_ticks"),
            "expected": total("expected_ticks"),
            "server": total("server_ticks"),
            "step_fraction": total("control_ticks") / max(1, total("expected_ticks")),
        },
        "duration_s": round(sum(r["ran_s"] for r in results), 3),
        "holds": {
            "count": len(holds),
            "explained": sum(1 for e in holds if e["explained_by"]),
            "unexplained": sum(1 for e in holds if not e["explained_by"]),
            "events": holds,
        },
        "faults": faults,
        "timing": timing,
        "rx": {k: sum(r["rx"].get(k, 0) for r in results) for k in results[0]["rx"]} if results[0]["rx"] else {},
        "stale_cycles": total("stale_cycles"),
        "stale_fraction": total("stale_cycles") / expected if expected else None,
        "server": {k: sum((r["server"].get(k) or 0) for r in results) for k in results[0]["server"]},
        "server_timing": _worst_server_timing([r.get("server_timing", {}) for r in results]),
        "box": {
            "dropped": any(r["box"]["dropped"] for r in results),
            "slip_max_mm": worst("slip_max_mm"),
            "slip_final_mm": [r["box"].get("slip_final_mm") for r in results],
            "drift_quiet_max_mm": worst("drift_quiet_max_mm"),
            "drift_final_mm": [r["box"].get("drift_final_mm") for r in results],
            "drift_trend_mm_per_min": worst("drift_trend_mm_per_min"),
            "disp_box_push_max_mm": worst("disp_box_push_max_mm"),
            "disp_arm_push_max_mm": worst("disp_arm_push_max_mm"),
        },
        "limits": {
            "q_cmd_margin_rad": min(margins, key=lambda v: v["min"]) if margins else None,
            "q_margin_rad": min(qm, key=lambda v: v["min"]) if qm else None,
            "q_limit_violation_rad": max((r["limits"].get("q_limit_violation_rad") or 0.0) for r in results),
            "q_cmd_outside": total("limits", "q_cmd_outside"),
            "clamped_q": total("limits", "clamped_q"),
            "rate_limited": total("limits", "rate_limited"),
            "clamped_dq": total("limits", "clamped_dq"),
        },
        "qp": {
            "fail_ticks": total("qp", "fail_ticks"),
            "status_nonzero_ticks": total("qp", "status_nonzero_ticks"),
        },
    }


def _worst_server_timing(per_run: list[dict]) -> dict:
    """The wall-clock server's timing over the runs: each quantile the worst run's [us]."""
    out = {}
    for name in ("send_late_us", "answer_us", "work_us"):
        hs = [h[name] for h in per_run if h.get(name, {}).get("count")]
        if hs:
            out[name] = {"count": sum(h["count"] for h in hs)} | {
                k: max(h[k] for h in hs) for k in ("p50", "p99", "p999", "max")
            }
    granted = sorted({h["realtime"] for h in per_run if h.get("realtime")})
    if granted:
        out["realtime"] = "; ".join(granted)
    return out


def machine_counters() -> dict:
    """The machine's CPU time by kind (/proc/stat, USER_HZ ticks) and its pressure stall totals
    (/proc/pressure: [us]), where Linux has them; {} elsewhere."""
    out = {}
    with contextlib.suppress(OSError, ValueError, IndexError):
        fields = Path("/proc/stat").read_text().split("\n")[0].split()[1:]
        ticks = [int(v) for v in fields]
        out["cpu_ticks"], out["steal_ticks"] = sum(ticks[:8]), ticks[7]
    for kind in ("cpu", "memory", "io"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            line = Path(f"/proc/pressure/{kind}").read_text().split("\n")[0]  # some avg10=... total=US
            out[f"{kind}_some_us"] = int(line.rsplit("total=", 1)[1])
    out["t"] = time.monotonic()
    return out


def machine_load(a: dict, b: dict) -> dict:
    """How busy the machine was between two machine_counters(): the share of CPU time stolen by
    the hypervisor, and of the wall time some task waited for a CPU, memory or I/O (PSI)."""
    out = {"loadavg_end": list(os.getloadavg())}
    if "cpu_ticks" in a and "cpu_ticks" in b and b["cpu_ticks"] > a["cpu_ticks"]:
        out["steal_fraction"] = (b["steal_ticks"] - a["steal_ticks"]) / (b["cpu_ticks"] - a["cpu_ticks"])
    wall_us = (b["t"] - a["t"]) * 1e6
    for kind in ("cpu", "memory", "io"):
        k = f"{kind}_some_us"
        if k in a and k in b and wall_us > 0:
            out[f"{kind}_pressure_fraction"] = (b[k] - a[k]) / wall_us
    return out


def stale_windows(cmds: dict, window_s: float = 10.0) -> list[int]:
    """Free running: the runtime's cycles without a fresh state per `window_s` of the robot's time,
    as its commands show them: a cycle with no new state answers the state the last one did."""
    if "state_seq" not in cmds or not len(cmds["state_seq"]):
        return []
    run = cmds["mode"] == 0
    seq = cmds["state_seq"][run]
    repeat = np.concatenate([[False], seq[1:] == seq[:-1]])
    t = (seq - 1) * DT
    n = int(math.ceil((t.max() + DT) / window_s))
    return np.bincount((t[repeat] // window_s).astype(int), minlength=n).tolist()


HEARTBEAT_S = 30.0  # [s] wall time between progress lines while a run goes


def last_logged_time(log_csv: Path) -> float | None:
    """The robot time `t` [s] of the last complete row of the runtime's log (None: no row yet)."""
    try:
        with open(log_csv, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 4096))
            tail = f.read()
    except OSError:
        return None
    rows = tail.split(b"\n")[:-1]  # the text after the last newline may be half written
    for row in reversed(rows):
        try:
            return float(row.split(b",")[1])
        except (IndexError, ValueError):  # the header, or a row cut by the seek
            continue
    return None


@contextlib.contextmanager
def heartbeat(echo, label: str, log_csv: Path, duration: float, every: float = HEARTBEAT_S):
    """Says every `every` s how far a run is (the robot's time in the runtime's log): a soak's run
    takes many minutes with nothing else to show."""
    stop, t0 = threading.Event(), time.monotonic()

    def beat():
        while not stop.wait(every):
            t = last_logged_time(log_csv)
            at = "starting" if t is None else f"{t:.0f} of {duration:.0f} s simulated"
            echo(f"soak: {label}: {at}, {(time.monotonic() - t0) / 60:.1f} min wall")

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def run_soak(
    out: Path | None = ROOT / "results",
    duration: float = 600.0,
    seed: int = 0,
    mode: str = "lockstep",
    fault: str = "nan",
    fault_every: float = 0.0,
    loads: bool = False,
    work: Path = ROOT / "build" / "soak",
    settings: dict | None = None,
    runtime: Path = RUNTIME,
    hidden_fault_at: float | None = None,
    max_slip_mm: float | None = None,
    max_hold: float | None = None,
    echo=print,
    server: str = "c",
    max_stale_fraction: float = MAX_STALE_FRACTION,
) -> dict:
    """Runs the soak and returns its report (also written to out/soak.json unless out is None)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if server not in SERVERS:
        raise ValueError(f"server must be one of {SERVERS}, got {server!r}")
    segs = plan(duration, seed, fault, fault_every, loads, hidden_fault_at, max_hold)
    work = Path(work)
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    t0 = time.monotonic()
    machine0 = machine_counters()
    results = [_run_and_analyse(seg, len(segs), work, mode, seed, settings, runtime, server, echo) for seg in segs]
    report = {
        "soak": {
            "scenario": SCENARIO,
            "duration_planned_s": duration,
            "seed": seed,
            "mode": mode,
            "clock": CLOCKS[mode],
            "server": "python" if mode == "lockstep" else server,
            "fault": fault,
            "fault_every_s": fault_every,
            "loads": loads,
            "max_hold_s": max_hold,
            "hidden_fault_at_s": hidden_fault_at,
            "settings": dict(settings or {}),
            "runtime": str(runtime),
            "work": str(work),
            "started_utc": started,
            "wall_s": round(time.monotonic() - t0, 2),
            "machine": {"cpus": os.cpu_count(), "loadavg": list(os.getloadavg())}
            | machine_load(machine0, machine_counters()),
            "criteria": {
                "max_slip_mm": max_slip_mm,
                "slip_warning_mm": SLIP_WARN_MM,
                "max_q_violation_rad": MAX_Q_VIOLATION,
                "min_step_fraction_free": min(MIN_STEP_FRACTION, 1.0 - max_stale_fraction),
                "max_stale_fraction_free": max_stale_fraction,
            },
        },
        **_summarise(segs, results, mode, max_slip_mm, max_stale_fraction),
        "schedule": _schedule_report(seed, max_hold, segs),
        "runs": [{k: v for k, v in r.items() if k != "timing_raw"} for r in results],
    }
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "soak.json").write_text(json.dumps(report, indent=1))
    return report


def _run_and_analyse(
    seg: Segment, n_runs: int, work: Path, mode: str, seed: int, settings: dict | None, runtime: Path, server: str, echo
) -> dict:
    """One run in a fresh work/run_NN folder, saying what it does and did, and its analysis."""
    folder = work / f"run_{seg.index:02d}"
    if folder.exists():
        shutil.rmtree(folder)
    n_push = len(seg.schedule.pushes)
    echo(
        f"soak: run {seg.index + 1}/{n_runs}: {seg.duration:.1f} s ({mode}), {n_push} pushes, "
        f"{len(seg.schedule.loads)} loads, fault {seg.fault.kind if seg.fault else 'none'}"
        + (f" at {seg.fault.at:.3f} s" if seg.fault else "")
        + f"; outputs in {folder}"
    )
    try:
        with heartbeat(echo, f"run {seg.index + 1}", folder / "runtime_log.csv", seg.duration):
            s = run_segment(seg, folder, mode, seed, dict(settings or {}), Path(runtime), server)
            error = None
    except SessionError as exc:  # a process hung or did not start: analyse what it left
        s, error = Session(folder, None, None, "", ""), str(exc)
    r = analyse_segment(seg, s, Path(runtime), mode)
    r["error"] = error
    h = "; ".join(f"{e['reason']} at {e['t_s']} s" for e in r["holds"]) or "none"
    echo(f"soak: run {seg.index + 1}: {r['control_ticks']} ticks, runtime exit {r['runtime_rc']}, holds: {h}")
    return r


def _schedule_report(seed: int, max_hold: float | None, segs: list[Segment]) -> dict:
    """The report's schedule: the seed, the generator's ranges and each run's pushes and loads."""
    return {
        "seed": seed,
        "generator": {
            "box_magnitude_n": BOX_MAGNITUDE,
            "arm_magnitude_n": ARM_MAGNITUDE,
            "box_ramp_s": BOX_RAMPS,
            "arm_ramp_s": ARM_RAMPS,
            "box_hold_s": BOX_HOLDS if max_hold is None else (BOX_HOLDS[0], max_hold),
            "arm_hold_s": ARM_HOLDS if max_hold is None else (ARM_HOLDS[0], max_hold),
            "gap_s": GAPS,
            "arm_links": [robot.active().links[r] for r in ARM_ROLES],
        },
        "runs": [
            {"index": s.index, "offset_s": s.offset, "duration_s": s.duration, **schedule_to_dict(s.schedule)}
            for s in segs
        ],
    }


def summary(report: dict) -> str:
    """A few lines of the report."""
    s, t, b, L, tm = report["soak"], report["ticks"], report["box"], report["limits"], report["timing"]

    def f(x, fmt=".2f"):
        return "n/a" if x is None else format(x, fmt)

    lat, step = tm["wakeup_latency"], tm["ctl_step"]
    qm = L["q_cmd_margin_rad"] or {}
    lines = [
        f"soak {s['scenario']} ({s['clock']} clock, seed {s['seed']}): {report['duration_s']:.1f} s simulated in "
        f"{s['wall_s']:.0f} s wall, {len(report['runs'])} run(s), {t['control']} controller ticks of {t['expected']}",
        f"  holds: {report['holds']['count']} ({report['holds']['explained']} explained, "
        f"{report['holds']['unexplained']} unexplained): "
        + ("; ".join(f"{e['reason']} at {e['t_s']} s" for e in report["holds"]["events"]) or "none"),
        f"  timing: {tm['overruns']} overruns, {tm['missed_deadlines']} missed deadlines; wake-up latency "
        f"p50 {f(lat.get('p50_us'), '.0f')} p99 {f(lat.get('p99_us'), '.0f')} max {f(lat.get('max_us'), '.0f')} us; "
        f"ctl_step p50 {f(step.get('p50_us'), '.0f')} p99 {f(step.get('p99_us'), '.0f')} "
        f"max {f(step.get('max_us'), '.0f')} us",
        *(
            [
                f"  wall clock: {report['stale_cycles']} stale cycles "
                f"({f(100 * (report['stale_fraction'] or 0), '.3f')} % "
                f"of the periods), {tm['overruns']} runtime overruns; the robot server: "
                f"{report['server'].get('overruns')} overruns in {report['server'].get('stalls')} stalls, "
                f"{report['server'].get('commands_late')} commands late"
                f" ({(report['server_timing'].get('realtime') or 'python server')})",
                f"  the machine: load {s['machine']['loadavg'][0]:.1f} at the start, "
                f"{s['machine'].get('loadavg_end', [0])[0]:.1f} at the end; "
                f"{f(100 * (s['machine'].get('steal_fraction') or 0), '.1f')} % of the CPU time stolen, "
                f"a task waiting for a CPU {f(100 * (s['machine'].get('cpu_pressure_fraction') or 0), '.0f')} %, "
                f"for memory {f(100 * (s['machine'].get('memory_pressure_fraction') or 0), '.0f')} % of the time; "
                f"stale cycles in the worst 10 s: {max(max(r.get('stale_per_10s') or [0]) for r in report['runs'])}",
            ]
            if s["clock"] == "wall"
            else []
        ),
        f"  box: slip max {f(b['slip_max_mm'])} mm, drift (quiet) max {f(b['drift_quiet_max_mm'])} mm, "
        f"trend {f(b['drift_trend_mm_per_min'], '.3f')} mm/min, dropped {b['dropped']}",
        f"  limits: q_cmd margin {f(qm.get('min'), '.4f')} rad ({qm.get('joint')}); QP failure ticks "
        f"{report['qp']['fail_ticks']}, status != 0 on {report['qp']['status_nonzero_ticks']} ticks",
        "  PASS" if report["pass"] else "  FAIL:\n" + "\n".join(f"    - {r}" for r in report["reasons"]),
    ]
    lines += [f"  warning: {w}" for w in report["warnings"]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.soak", description=__doc__.split("\n\n")[0])
    d = p.add_mutually_exclusive_group()
    d.add_argument("--minutes", type=float, default=10.0, help="simulated (and roughly wall) minutes (default 10)")
    d.add_argument("--seconds", type=float, default=None, help="the duration in seconds instead")
    p.add_argument("--seed", type=int, default=0, help="seed of the random schedule")
    p.add_argument("--out", type=Path, default=ROOT / "results", help="folder for soak.json (default results/)")
    p.add_argument("--fault", choices=FAULTS, default="nan", help="fault injected at the end of each run")
    p.add_argument("--fault-every", type=float, default=0.0, metavar="S", help="one run (and fault) per S s")
    p.add_argument("--mode", choices=MODES, default="lockstep", help="the clock: lockstep (default) or free (wall)")
    p.add_argument("--server", choices=SERVERS, default="c", help="free running's robot server (default c)")
    p.add_argument(
        "--max-stale-pct", type=float, default=100 * MAX_STALE_FRACTION, metavar="P",
        help="free running: fail beyond P %% of the periods without a fresh state (default 1)",
    )  # fmt: skip
    p.add_argument("--loads", action="store_true", help="place the 800 g and 200 g loads at random times")
    p.add_argument("--work", type=Path, default=ROOT / "build" / "soak", help="folder for the runs' raw outputs")
    p.add_argument("--runtime", type=Path, default=RUNTIME, help="the ctl_runtime binary")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="runtime config field")
    p.add_argument(
        "--max-slip-mm", type=float, default=None, help="fail beyond this box slip [mm] (default: a warning beyond 2)"
    )
    p.add_argument(
        "--max-hold", type=float, default=None, metavar="S", help="longest push hold [s] (default: the scenarios')"
    )
    p.add_argument(
        "--hidden-fault-at", type=float, default=None, metavar="S",
        help="inject a NaN at S s without declaring it (checks the soak itself: its hold must be flagged)",
    )  # fmt: skip
    args = p.parse_args(argv)
    duration = args.seconds if args.seconds is not None else args.minutes * 60.0
    settings = {}
    for kv in args.set:
        if "=" not in kv:
            p.error(f"--set {kv}: expected FIELD=VALUE")
        k, v = kv.split("=", 1)
        settings[k.strip()] = v.strip()
    try:
        plan(duration, args.seed, args.fault, args.fault_every, args.loads, args.hidden_fault_at, args.max_hold)
    except ValueError as exc:
        p.error(str(exc))
    report = run_soak(
        args.out, duration, args.seed, args.mode, args.fault, args.fault_every, args.loads, args.work,
        settings, args.runtime, args.hidden_fault_at, args.max_slip_mm, args.max_hold, print, args.server,
        args.max_stale_pct / 100,
    )  # fmt: skip
    print(summary(report))
    print(f"soak: wrote {Path(args.out) / 'soak.json'}")
    return 0 if report["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
