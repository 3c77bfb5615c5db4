"""The MuJoCo robot on the wall clock: the robot server's free-running mode with every tick in C.

    python -m sim.robot_server_c SCENARIO [--duration S] [--fault none|nan|frozen] [--fault-at S]
        [--port P] [--port-file PATH] [--out DIR] [--metrics-duration S] [--schedule PATH]
        [--cpu N] [--priority P] [--lead-us US] [--wait-us US] [--spin-us US]

sim/robot_server.py's free mode runs a tick of MuJoCo and Python in about 0.6 ms here and so
cannot hold 1 kHz. This server runs the same closed loop (sim.runner.run through the C plant
loop, sim/plant_loop: the same sensors, disturbances and physics, bit for bit the Python loop)
with a C step function (robot_server.c, built by `make robot-server-c` into
build/sim/librobot_server.so) in the controller's place: per tick it waits for its deadline on
CLOCK_MONOTONIC, sends the reading as a STATE packet, waits (at most `--wait-us` after the send)
for the runtime's COMMAND answering it and applies the newest command. Its deadlines are
`--lead-us` before the runtime's, whose phase it reads from the HELLOs' send times. The loop
runs pinned to `--cpu` (0) at SCHED_FIFO `--priority` (70) when the system allows it (the
runtime goes on the other CPU: its config's `cpu`); what was granted is in server.json.

Same command line, outputs (--out: metrics.json, log.npz, commands.npz, server.json,
sent_seqs.npy) and STOP/BRAKE handling as sim/robot_server.py's free mode (whose protocol
handling stays the reference); faults: none, nan (the right F/T's fz NaN for one tick), frozen
(the left F/T repeated). server.json adds the wall-clock side: overruns (ticks that started past
their deadline), stalls (runs of such ticks: each a stall of the server or the machine),
commands_late (no answer to the tick's state by --wait-us after its deadline: the runtime late,
as the robot sees it) and quantiles of the send lateness, the answer time and the tick's own
work; timing.npz has them per tick.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import socket
import struct
import time
from pathlib import Path

import numpy as np

from codegen.control.qps import QP_NAMES
from sim import disturbances, metrics, runner, scenarios
from sim import rt_protocol as proto
from sim.controller import NJ
from sim.robot_server import LOOPBACK, bind_loopback, slice_log
from sim.variant import Variant

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "build" / "sim" / "librobot_server.so"
FAULTS = {"none": 0, "nan": 1, "frozen": 2}
PERIOD_NS = 1_000_000
# A state goes out LEAD_US before the runtime's deadline: the server may be late by that plus the
# runtime's rx_wait_us (300) before a runtime cycle finds no fresh state. The answer comes about
# LEAD_US + 80 us after the send; WAIT_US after the deadline the tick gives up on it and steps the
# physics (about 110 us, p99 250 us) with the command it has, inside the period.
LEAD_US, WAIT_US = 300.0, 750.0
HELLO_GATHER_S = 0.06  # [s] HELLOs read for the runtime's phase (one every 10 ms)

D, I, I32, I64 = ctypes.c_double, ctypes.c_int, ctypes.c_int32, ctypes.c_int64
U16, U32 = ctypes.c_uint16, ctypes.c_uint32
P64, P32, PD = ctypes.POINTER(I64), ctypes.POINTER(I32), ctypes.POINTER(D)


class RsIn(ctypes.Structure):
    _fields_ = [("t", D), ("q", D * NJ), ("dq", D * NJ), ("tau", D * NJ), ("wrench", D * 12)]


class RsOut(ctypes.Structure):
    _fields_ = [
        ("q_cmd", D * NJ), ("tau_l_hat", D * NJ), ("internal_force_target", D), ("internal_force", D),
        ("status", I), ("qp_status", I * len(QP_NAMES)), ("mode", I), ("mode_status", I),
    ]  # fmt: skip


COUNTERS = (
    "states_sent", "commands_received", "commands_late", "commands_superseded", "overruns", "stalls",
    "malformed", "foreign", "hellos", "records_dropped",
)  # fmt: skip


class RsServer(ctypes.Structure):  # robot_server.c's RsServer, field for field
    _fields_ = [
        ("fd", I), ("runtime_addr", U32), ("runtime_port", U16),
        ("period_ns", I64), ("phase_ns", I64), ("lead_ns", I64), ("wait_ns", I64), ("spin_ns", I64), ("start_ns", I64),
        ("dt", D), ("fault", I), ("fault_at", D),
        ("cpu", I), ("priority", I), ("lock", I), ("granted", ctypes.c_char * 256),
        ("ticks_cap", I), ("late_ns", P64), ("answer_ns", P64), ("work_ns", P64),
        ("rec_cap", I), ("n_rec", I), ("rec_tick", P32), ("rec_mode", P32), ("rec_reason", P32), ("rec_status", P32),
        ("rec_seq", P64), ("rec_state_seq", P64), ("rec_q_cmd", PD), ("rec_dq_cmd", PD),
        *((name, ctypes.c_longlong) for name in COUNTERS),
        ("stop_tick", I), ("ticks_paced", I),
        ("tick", I), ("stopped", I), ("have_cmd", I), ("braking", I), ("behind", I),
        ("t0_ns", I64), ("last_end_ns", I64),
        ("hold_q", D * NJ), ("brake_q", D * NJ), ("frozen", D * 6), ("frozen_set", I),
        ("last", proto.LAYOUTS["COMMAND"].ctypes_struct()),  # RtCommand
    ]  # fmt: skip


_lib = None


def library() -> ctypes.CDLL:
    global _lib
    if _lib is None:
        if not LIBRARY.exists():
            raise RuntimeError(f"{LIBRARY} not found: run `make robot-server-c`")
        lib = ctypes.CDLL(str(LIBRARY))
        lib.rs_realtime.restype = I
        lib.rs_realtime.argtypes = [I, I, I, ctypes.c_char_p, I]
        lib.rs_normal.restype = None
        lib.rs_sizeof.restype = I
        if lib.rs_sizeof() != ctypes.sizeof(RsServer):
            size, mirror = lib.rs_sizeof(), ctypes.sizeof(RsServer)
            raise RuntimeError(f"{LIBRARY}: RsServer is {size} bytes, its mirror here {mirror}: rebuild it")
        _lib = lib
    return _lib


def hello_phase(sock: socket.socket, timeout: float, gather: float = HELLO_GATHER_S) -> tuple[tuple[str, int], int]:
    """The address of the first runtime that says HELLO (from 127.0.0.1) within `timeout` [s], and
    the phase of its deadlines [ns mod 1 ms]: each HELLO goes out just after a deadline, stamped
    with CLOCK_MONOTONIC (time.monotonic_ns here), so the earliest stamp mod 1 ms of those within
    `gather` s is the deadline plus the runtime's smallest wake-up latency."""
    deadline, addr, phases = time.monotonic() + timeout, None, []
    for _ in range(100_000):
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            buf, src = sock.recvfrom(2048)
        except TimeoutError:
            break
        if src[0] != LOOPBACK or (addr is not None and src != addr):
            continue
        try:
            proto.decode_hello(buf)
        except proto.ProtocolError:
            continue
        phases.append(struct.unpack_from("<Q", buf, 16)[0] % PERIOD_NS)
        if addr is None:
            addr, deadline = src, time.monotonic() + gather
    if addr is None:
        raise TimeoutError(f"no HELLO from a runtime within {timeout} s")
    # the earliest on the circle: offsets from the first, wrapped to [-0.5, 0.5) ms
    p0 = phases[0]
    off = [(p - p0 + PERIOD_NS // 2) % PERIOD_NS - PERIOD_NS // 2 for p in phases]
    return addr, (p0 + min(off)) % PERIOD_NS


class WallClockRobot:
    """robot_server.c's rs_step as the controller of sim.runner.run (the C loop only)."""

    name = "runtime"

    def __init__(
        self, sock: socket.socket, addr: tuple[str, int], phase_ns: int, ticks: int, fault: str = "none",
        fault_at: float = 0.0, lead_us: float = LEAD_US, wait_us: float = WAIT_US, spin_us: float = 50.0,
        cpu: int = 0, priority: int = 70, lock: bool = True,
    ):  # fmt: skip
        if fault not in FAULTS:
            raise ValueError(f"the wall-clock server injects {', '.join(FAULTS)}, not {fault!r}")
        self.lib = library()
        self.sock = sock
        S = self.s = RsServer()
        S.fd = sock.fileno()
        S.runtime_addr = struct.unpack("<I", socket.inet_aton(addr[0]))[0]  # network order, as stored
        S.runtime_port = socket.htons(addr[1])
        S.period_ns, S.phase_ns = PERIOD_NS, int(phase_ns)
        S.lead_ns, S.wait_ns, S.spin_ns = int(lead_us * 1e3), int(wait_us * 1e3), int(spin_us * 1e3)
        S.dt, S.fault, S.fault_at = PERIOD_NS * 1e-9, FAULTS[fault], float(fault_at)
        self.ticks = np.full((3, ticks), -1, dtype=np.int64)  # late, answer, work [ns]
        S.ticks_cap = ticks
        S.late_ns, S.answer_ns, S.work_ns = (self.ticks[i].ctypes.data_as(P64) for i in range(3))
        cap = ticks + 20_000  # one command per runtime cycle: the run's ms and its start-up's
        self.rec = {k: np.zeros(cap, dtype=np.int32) for k in ("tick", "mode", "reason", "status")}
        self.rec |= {k: np.zeros(cap, dtype=np.int64) for k in ("seq", "state_seq")}
        self.rec |= {k: np.zeros((cap, NJ)) for k in ("q_cmd", "dq_cmd")}
        S.rec_cap = cap
        for k in ("tick", "mode", "reason", "status"):
            setattr(S, f"rec_{k}", self.rec[k].ctypes.data_as(P32))
        for k in ("seq", "state_seq"):
            setattr(S, f"rec_{k}", self.rec[k].ctypes.data_as(P64))
        S.rec_q_cmd, S.rec_dq_cmd = self.rec["q_cmd"].ctypes.data_as(PD), self.rec["dq_cmd"].ctypes.data_as(PD)
        S.stop_tick = -1
        S.cpu, S.priority, S.lock = cpu, priority, int(lock)
        self.inp, self.out = RsIn(), RsOut()

    def reset(self, reading) -> None:
        pass  # rs_step keeps the first reading's pose until a command comes

    def step(self, reading):
        raise RuntimeError("the wall-clock robot runs in the C loop only (runner.run(..., loop='c'))")

    def plant_loop_step(self) -> tuple:
        step = ctypes.cast(self.lib.rs_step, ctypes.c_void_p).value
        return step, ctypes.addressof(self.s), 0, self.inp, self.out

    def normal(self) -> None:
        """Back to normal scheduling (rs_step went real-time at tick 0, for the loop only)."""
        self.lib.rs_normal()

    def commands(self) -> dict[str, np.ndarray]:
        """Every command received (robot_server.RemoteRuntime.commands' arrays)."""
        n = self.s.n_rec
        out = {k: v[:n].copy() for k, v in self.rec.items()}
        out["applied"] = np.ones(n, dtype=bool)
        return out

    def info(self) -> dict:
        """server.json's wall-clock fields: counters and the per-tick timing's quantiles [us]."""
        S = self.s
        out = {k: int(getattr(S, k)) for k in COUNTERS}
        out |= {"command_timeouts": 0, "stop_tick": None if S.stop_tick < 0 else int(S.stop_tick)}
        out |= {"ticks_paced": int(S.ticks_paced), "realtime": S.granted.decode()}
        out |= {"lead_us": S.lead_ns * 1e-3, "wait_us": S.wait_ns * 1e-3, "phase_ns": int(S.phase_ns)}
        paced = min(int(S.ticks_paced), self.ticks.shape[1])
        for name, row in zip(("send_late", "answer", "work"), self.ticks[:, :paced]):
            v = row[row >= 0] * 1e-3
            q = {"p50": 50.0, "p99": 99.0, "p999": 99.9}
            out[f"{name}_us"] = {"count": int(v.size)} | (
                {k: float(np.percentile(v, p)) for k, p in q.items()} | {"max": float(v.max())} if v.size else {}
            )
        out["answers_missing"] = int(np.sum(self.ticks[1, :paced] < 0))
        return out


def serve(args: argparse.Namespace) -> int:
    scenario = scenarios.get(args.scenario)
    duration = scenario.duration if args.duration is None else args.duration
    if args.schedule is not None:
        schedule = disturbances.schedule_from_dict(json.loads(Path(args.schedule).read_text()))
        scenario = scenarios.with_schedule(scenario, schedule, duration)
    library()  # fail before the runtime is started against us
    sock = bind_loopback(args.port)
    port = sock.getsockname()[1]
    if args.port_file:
        tmp = Path(str(args.port_file) + ".tmp")
        tmp.write_text(f"{port}\n")
        tmp.replace(args.port_file)
    print(f"robot server (C, wall clock): {scenario.name}, {duration} s, fault {args.fault}, on {LOOPBACK}:{port}")
    addr, phase = hello_phase(sock, args.hello_timeout)
    n = int(round(duration / 0.001))
    robot = WallClockRobot(
        sock, addr, phase, n, args.fault, args.fault_at, args.lead_us, args.wait_us, args.spin_us, args.cpu,
        args.priority, not args.no_lock,
    )  # fmt: skip
    print(f"robot server: runtime at {addr[0]}:{addr[1]}, its deadlines at {phase} ns mod 1 ms", flush=True)
    t0 = time.monotonic()
    try:
        log = runner.run(
            scenario, robot, duration=duration, variant=Variant(mu=args.mu, box_mass=args.box_mass), loop="c"
        )
    finally:
        robot.normal()
    wall = time.monotonic() - t0
    sock.close()
    info = robot.info()
    print(
        f"robot server: {len(log.t)} ticks in {wall:.2f} s; {info['states_sent']} states sent, "
        f"{info['commands_received']} commands received ({info['commands_late']} late), "
        f"{info['overruns']} overruns, stop at tick {info['stop_tick']}; {info['realtime']}",
        flush=True,
    )
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        k = int(round((args.metrics_duration or duration) / 0.001))
        m = metrics.compute(slice_log(log, k), scenario)
        (out / "metrics.json").write_text(json.dumps(m, indent=1, sort_keys=True))
        np.savez_compressed(out / "log.npz", **log.arrays)
        np.savez_compressed(out / "commands.npz", **robot.commands())
        info.update(ticks=len(log.t), wall_s=wall, mode="free", clock="wall", server="c")
        info.update(fault=args.fault, fault_at=args.fault_at)
        (out / "server.json").write_text(json.dumps(info, indent=1, sort_keys=True))
        np.save(out / "sent_seqs.npy", np.arange(1, info["states_sent"] + 1, dtype=np.int64))
        late, answer, work = robot.ticks[:, : robot.s.ticks_paced]
        np.savez_compressed(out / "timing.npz", send_late_ns=late, answer_ns=answer, work_ns=work)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.robot_server_c", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", choices=list(scenarios.SCENARIOS))
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    p.add_argument("--mode", choices=("free",), default="free", help="free running only (the wall clock)")
    p.add_argument("--fault", choices=list(FAULTS), default="none")
    p.add_argument("--fault-at", type=float, default=2.5, help="when the fault starts [s]")
    p.add_argument("--seed", type=int, default=0, help="unused (no random faults here); accepted as robot_server's")
    p.add_argument("--port", type=int, default=0, help="UDP port on 127.0.0.1 (0: a free one)")
    p.add_argument("--port-file", type=Path, default=None, help="write the bound port here")
    p.add_argument("--hello-timeout", type=float, default=30.0, help="[s] to wait for the runtime")
    p.add_argument("--out", type=Path, default=None, help="folder for metrics.json, log.npz, commands.npz")
    p.add_argument("--metrics-duration", type=float, default=None, help="[s] of the run the metrics cover")
    p.add_argument("--schedule", type=Path, default=None, help="JSON schedule to run instead of the scenario's")
    p.add_argument("--mu", type=float, default=None, help="true pad friction (default: the scene's 0.2)")
    p.add_argument("--box-mass", type=float, default=None, help="[kg] the box's mass (default: the scene's 0.4)")
    p.add_argument("--cpu", type=int, default=0, help="CPU to pin the loop to (-1: any)")
    p.add_argument("--priority", type=int, default=70, help="SCHED_FIFO priority of the loop (0: none)")
    p.add_argument("--lead-us", type=float, default=LEAD_US, help="[us] send this long before the runtime's deadline")
    p.add_argument("--wait-us", type=float, default=WAIT_US, help="[us] wait for the answer till this after it")
    p.add_argument("--spin-us", type=float, default=50.0, help="[us] spin, not sleep, this last part before a deadline")
    p.add_argument("--no-lock", action="store_true", help="do not lock the memory (mlockall) for the loop")
    return serve(p.parse_args(argv))
