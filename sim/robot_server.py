"""A MuJoCo robot that speaks the runtime's UDP protocol, on loopback (127.0.0.1) only.

    python -m sim.robot_server SCENARIO [--duration S] [--mode lockstep|free]
        [--fault none|lossy|reorder|frozen|nan|kill] [--fault-at S] [--port P] [--port-file PATH]
        [--out DIR] [--metrics-duration S] [--schedule PATH] [--operator-port P]

It binds 127.0.0.1:P (0: a free port, written to --port-file), waits for the runtime's HELLO and
then runs the scenario closed loop (`sim.runner.run`) with the runtime process as the controller
(`RemoteRuntime`): every 1 ms tick sends the sensor reading as a STATE packet and applies a
COMMAND.

- lockstep: the tick waits for the command that answers its state (up to --cmd-timeout-ms),
  so the plant advances with the runtime packet by packet, however long either takes.
- free: the robot keeps its own 1 kHz clock (a state every 1 ms of wall time) and applies the
  newest command received, as a real robot does (the timing run).

The runtime's STOP command ends the exchange: the plant runs on holding the last command, and
no more states are sent; BRAKE (no position: q_cmd NaN) ends it too, holding the pose measured
then. Faults (from --fault-at): `lossy` drops 5 % of the states and of the commands, sends 2 %
of the states after their successor and 1 % twice; `reorder` sends 3 % of the states after
their successor and nothing else (every state arrives); `frozen` repeats the left F/T reading;
`nan` puts a NaN into the right F/T's fz for one tick; `kill` prints a line "kill point" and
waits (up to 30 s) to be killed. --mark-at prints a line "mark" (and goes on).
--schedule PATH runs the scenario's controller settings with the schedule in that JSON file
(sim.disturbances.schedule_to_dict; the soak's random schedules, sim/soak.py) instead of its own.

A scenario with operator requests (pick-place) needs --operator-port, the runtime's operator_port:
the server is the operator too. On the tick of each request (sim/operator.py's time line) it sends
an OPERATOR_REQUEST there from a socket of its own and waits for the runtime's QUEUED before it
sends that tick's state, so the request goes into exactly that tick's input whatever the timing
(lock-step runs are deterministic); lock-step, it then waits for the ANSWERED after the tick's
command. Every reply and event is recorded (operator.json).

--out DIR receives metrics.json (sim.metrics of the first --metrics-duration seconds),
log.npz (the run's Log arrays), commands.npz (every command received) and server.json (what the
server did: packets sent, faults injected, the sequence numbers sent in order) and, with
--operator-port, operator.json (every OPERATOR_REPLY received, with the server's tick).
"""

from __future__ import annotations

import argparse
import json
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim import disturbances, metrics, runner, scenarios
from sim import rt_protocol as proto
from sim.controller import NJ, ControllerCommand, SensorReading
from sim.variant import Variant

LOOPBACK = "127.0.0.1"
FAULTS = ("none", "lossy", "reorder", "frozen", "nan", "kill")


@dataclass
class FaultPlan:
    """What to break from time `at` [s]; rates are per packet, drawn from `seed`."""

    kind: str = "none"
    at: float = 0.0
    seed: int = 0
    state_loss: float = 0.05
    state_reorder: float = 0.02
    state_duplicate: float = 0.01
    command_loss: float = 0.05
    swap_only: float = 0.03  # `reorder`: the share of states sent after their successor

    def __post_init__(self):
        if self.kind not in FAULTS:
            raise ValueError(f"unknown fault {self.kind!r}; choose from: {', '.join(FAULTS)}")
        self.rng = np.random.default_rng(self.seed)

    def state_rates(self) -> tuple[float, float, float]:
        """(loss, reorder, duplicate) of the states under this plan, once it is on."""
        if self.kind == "reorder":
            return 0.0, self.swap_only, 0.0
        return self.state_loss, self.state_reorder, self.state_duplicate


@dataclass
class Counters:
    states_sent: int = 0
    states_dropped: int = 0
    states_reordered: int = 0
    states_duplicated: int = 0
    commands_received: int = 0
    commands_lost: int = 0  # received, then discarded by the fault plan
    commands_late: int = 0  # answering an older state than the one waited for
    command_timeouts: int = 0
    malformed: int = 0
    foreign: int = 0
    stop_tick: int | None = None  # first tick after the runtime's STOP
    requests_sent: int = 0
    replies_received: int = 0
    reply_timeouts: int = 0
    sent_seqs: list[int] = field(default_factory=list)


class RemoteRuntime:
    """The runtime process as a sim Controller, over a bound UDP socket (see the module doc)."""

    name = "runtime"

    def __init__(
        self,
        sock: socket.socket,
        runtime_addr: tuple[str, int],
        mode: str = "lockstep",
        faults: FaultPlan | None = None,
        cmd_timeout: float = 2.0,
        dt: float = 0.001,
        operator_addr: tuple[str, int] | None = None,
    ):
        if mode not in ("lockstep", "free"):
            raise ValueError(f"mode must be lockstep or free, got {mode!r}")
        self.sock, self.addr, self.mode, self.dt = sock, runtime_addr, mode, dt
        self.faults = faults or FaultPlan()
        self.cmd_timeout = cmd_timeout
        self.count = Counters()
        self.records: list[dict] = []
        self.tick = 0
        self.last: proto.Command | None = None
        self.held_back: bytes | None = None
        self.frozen: np.ndarray | None = None
        self.stopped = False
        self.brake_q: np.ndarray | None = None  # the pose measured at the first BRAKE
        self.silent = 0
        self.t0: float | None = None
        self.mark_at: float | None = None  # print a line "mark" at this time [s]
        # the operator's side: a socket of its own to the runtime's operator_port
        self.operator_addr = operator_addr
        self.op_sock = bind_loopback(0) if operator_addr is not None else None
        self.op_seq = 0
        self.pregrasp, self.move_offset = np.zeros((2, 6)), np.zeros(3)
        self.awaiting: int | None = None  # seq of the request whose ANSWERED is due
        self.replies: list[dict] = []

    def reset(self, reading: SensorReading) -> None:
        self.hold_q = np.asarray(reading.q, float).copy()

    # -- the operator
    def request(self, code: int, pregrasp=None, move_offset=None) -> None:
        """The operator's request on this tick (sim/operator.py; code 0, the runner taking it back
        on the next tick, is the runtime's own doing). pregrasp and move_offset are kept when None,
        as the in-process backends keep them. Waits (bounded) for the runtime's first reply."""
        if pregrasp is not None:
            self.pregrasp = np.reshape(np.asarray(pregrasp, float), (2, 6))
        if move_offset is not None:
            self.move_offset = np.reshape(np.asarray(move_offset, float), 3)
        if code == 0:
            return
        if self.op_sock is None:
            raise RuntimeError("an operator request, but the runtime has no operator port (--operator-port)")
        self.op_seq += 1
        self.op_sock.sendto(proto.encode_op_request(self.op_seq, int(code), self.pregrasp, self.move_offset),
                            self.operator_addr)  # fmt: skip
        self.count.requests_sent += 1
        first = self._reply_for(self.op_seq)
        if first is not None and first.result == proto.QUEUED:
            self.awaiting = self.op_seq

    def _take_reply(self, timeout: float) -> proto.OpReply | None:
        """One operator reply (waiting up to `timeout` [s]; 0: only if one is there), recorded."""
        if timeout > 0:
            self.op_sock.settimeout(timeout)
        else:
            self.op_sock.setblocking(False)
        try:
            buf, addr = self.op_sock.recvfrom(2048)
        except (BlockingIOError, TimeoutError):
            return None
        try:
            rep = proto.decode_op_reply(buf)
        except proto.ProtocolError:
            self.count.malformed += 1
            return None
        self.count.replies_received += 1
        self.replies.append({"tick": self.tick, "result_name": rep.result_name, **vars(rep)})
        return rep

    def _reply_for(self, seq: int) -> proto.OpReply | None:
        """The next reply to request `seq` (others met on the way are recorded), up to cmd_timeout."""
        deadline = time.monotonic() + self.cmd_timeout
        for _ in range(100_000):  # bounded in count, and in time by the deadline
            left = deadline - time.monotonic()
            if left <= 0:
                break
            rep = self._take_reply(left)
            if rep is not None and rep.request_seq == seq and rep.result != proto.EVENT:
                return rep
        self.count.reply_timeouts += 1
        return None

    def _operator_replies(self) -> None:
        """After a tick's command: lock-step, the ANSWERED of a request put into this tick; then
        whatever else has come (events)."""
        if self.op_sock is None:
            return
        if self.awaiting is not None and self.mode == "lockstep" and not self.stopped:
            self._reply_for(self.awaiting)
            self.awaiting = None
        for _ in range(64):
            rep = self._take_reply(0.0)
            if rep is None:
                break
            if rep.request_seq == self.awaiting and rep.result != proto.QUEUED:
                self.awaiting = None

    # -- faults on what is sent
    def _sensed(self, r: SensorReading) -> SensorReading:
        f = self.faults
        if f.kind == "frozen" and r.t >= f.at:
            if self.frozen is None:
                self.frozen = np.array(r.wrench[0], float)
            w = np.array(r.wrench, float)
            w[0] = self.frozen
            return SensorReading(r.t, r.q, r.dq, r.tau, w)
        if f.kind == "nan" and abs(r.t - f.at) < 0.5 * self.dt:
            w = np.array(r.wrench, float)
            w[1, 2] = np.nan
            return SensorReading(r.t, r.q, r.dq, r.tau, w)
        return r

    def _send(self, packet: bytes, seq: int) -> None:
        self.sock.sendto(packet, self.addr)
        self.count.states_sent += 1
        self.count.sent_seqs.append(seq)

    def _send_state(self, r: SensorReading, seq: int) -> bool:
        """Sends this tick's state (or not, per the fault plan); True if it went out now."""
        f = self.faults
        packet = proto.encode_state(seq, int(round(r.t * 1e9)), r.q, r.dq, r.tau, r.wrench)
        held, self.held_back = self.held_back, None
        if f.kind in ("lossy", "reorder") and r.t >= f.at:
            loss, reorder, duplicate = f.state_rates()
            u = f.rng.random()
            if held is None and u < loss:
                self.count.states_dropped += 1
                return False
            if held is None and u < loss + reorder:
                self.held_back = packet  # goes out after the next one
                self.count.states_reordered += 1
                return False
            self._send(packet, seq)
            if held is not None:
                self._send(held, seq - 1)
            elif u < loss + reorder + duplicate:
                self._send(packet, seq)
                self.count.states_duplicated += 1
            return True
        self._send(packet, seq)
        if held is not None:
            self._send(held, seq - 1)
        return True

    # -- commands
    def _receive(self, timeout: float) -> tuple[bool, proto.Command | None]:
        """One datagram (waiting up to `timeout` [s]; 0: only if one is there): (got one, the
        command to apply or None)."""
        if timeout > 0:
            self.sock.settimeout(timeout)
        else:
            self.sock.setblocking(False)
        try:
            buf, addr = self.sock.recvfrom(2048)
        except (BlockingIOError, TimeoutError):
            return False, None
        if addr != self.addr:
            self.count.foreign += 1
            return True, None
        if proto.packet_type(buf) == proto.HELLO:
            return True, None
        try:
            cmd = proto.decode_command(buf)
        except proto.ProtocolError:
            self.count.malformed += 1
            return True, None
        self.count.commands_received += 1
        f = self.faults
        lost = f.kind == "lossy" and self.tick * self.dt >= f.at and f.rng.random() < f.command_loss
        self.count.commands_lost += lost
        self.records.append(
            {
                "tick": self.tick,
                "seq": cmd.seq,
                "state_seq": cmd.state_seq,
                "mode": cmd.mode,
                "reason": cmd.safety_reason,
                "status": cmd.ctl_status,
                "q_cmd": cmd.q_cmd,
                "dq_cmd": cmd.dq_cmd,
                "applied": not lost,
            }
        )
        if cmd.mode in (proto.MODE_STOP, proto.MODE_BRAKE) and not self.stopped:
            self.stopped = True
            self.count.stop_tick = self.tick + 1
        return True, None if lost else cmd

    def _wait_for(self, seq: int) -> None:
        """Lockstep: apply the command answering state `seq`; after cmd_timeout, keep the last."""
        deadline = time.monotonic() + self.cmd_timeout
        for _ in range(100_000):  # bounded in count, and in time by the deadline
            left = deadline - time.monotonic()
            if left <= 0:
                self.count.command_timeouts += 1
                self.silent += 1
                return
            _, cmd = self._receive(left)
            if cmd is not None and cmd.state_seq == seq:
                self.last, self.silent = cmd, 0
                return
            if cmd is not None:
                self.count.commands_late += 1
            if self.stopped:
                return

    def _drain(self) -> None:
        """Free running: take every command waiting (at most 64), apply the newest."""
        for _ in range(64):
            got, cmd = self._receive(0.0)
            if not got:
                return
            if cmd is not None:
                self.last, self.silent = cmd, 0

    def _pace(self) -> None:
        """Free running: wait for this tick's wall-clock time (1 ms per tick from the first)."""
        if self.t0 is None:
            self.t0 = time.monotonic()
        due = self.t0 + self.tick * self.dt
        left = due - time.monotonic()
        if left > 3e-4:
            time.sleep(left - 3e-4)
        while time.monotonic() < due:
            pass

    def step(self, reading: SensorReading) -> ControllerCommand:
        seq = self.tick + 1
        talking = not self.stopped and self.silent < 3
        if talking:
            if self.mode == "free":
                self._pace()
            if self.mark_at is not None and abs(reading.t - self.mark_at) < 0.5 * self.dt:
                print("mark", flush=True)
            if self.faults.kind == "kill" and abs(reading.t - self.faults.at) < 0.5 * self.dt:
                print("kill point", flush=True)
                time.sleep(30.0)
            sent = self._send_state(self._sensed(reading), seq)
            if self.mode == "lockstep":
                if sent:
                    self._wait_for(seq)
            else:
                self._drain()
            self._operator_replies()
        self.tick += 1
        c = self.last
        if c is not None and c.mode == proto.MODE_BRAKE and self.brake_q is None:
            self.brake_q = np.asarray(reading.q, float).copy()  # no position commanded: stop where it is
        if c is None or c.mode == proto.MODE_BRAKE:
            q = self.hold_q if self.brake_q is None else self.brake_q
            return ControllerCommand(q.copy(), np.zeros(NJ), np.nan, np.nan, np.zeros(NJ), 0, "ok", 0)
        return ControllerCommand(
            c.q_cmd.copy(),
            c.dq_cmd.copy(),
            float(c.internal_force_target),
            float(c.internal_force),
            c.tau_l_hat.copy(),
            int(c.ctl_status),
            "ok" if c.mode == proto.MODE_RUN else proto.MODES.get(c.mode, "?"),
            mode=int(c.grasp_mode),
            mode_status=int(c.grasp_status),
        )

    def commands(self) -> dict[str, np.ndarray]:
        """Every command received, as arrays (one row each)."""
        keys = ("tick", "seq", "state_seq", "mode", "reason", "status", "applied")
        out = {k: np.array([r[k] for r in self.records]) for k in keys}
        out["q_cmd"] = np.array([r["q_cmd"] for r in self.records]).reshape(-1, NJ)
        out["dq_cmd"] = np.array([r["dq_cmd"] for r in self.records]).reshape(-1, NJ)
        return out


def bind_loopback(port: int = 0) -> socket.socket:
    """A UDP socket bound to 127.0.0.1:port (0: a free port)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    sock.bind((LOOPBACK, port))
    return sock


def wait_for_hello(sock: socket.socket, timeout: float) -> tuple[str, int]:
    """The address of the first runtime that says HELLO (from 127.0.0.1) within `timeout` [s]."""
    deadline = time.monotonic() + timeout
    for _ in range(100_000):
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            buf, addr = sock.recvfrom(2048)
        except TimeoutError:
            break
        if addr[0] != LOOPBACK:
            continue
        try:
            proto.decode_hello(buf)
        except proto.ProtocolError:
            continue
        return addr
    raise TimeoutError(f"no HELLO from a runtime within {timeout} s")


def slice_log(log: runner.Log, n: int) -> runner.Log:
    """The first n ticks of a Log."""
    return runner.Log(
        log.scenario,
        log.controller,
        log.seed,
        log.noisy,
        log.q_limits,
        {k: v[:n] for k, v in log.arrays.items()},
        list(log.status_messages),
    )


def serve(args: argparse.Namespace) -> int:
    scenario = scenarios.get(args.scenario)
    duration = scenario.duration if args.duration is None else args.duration
    if args.schedule is not None:
        schedule = disturbances.schedule_from_dict(json.loads(Path(args.schedule).read_text()))
        scenario = scenarios.with_schedule(scenario, schedule, duration)
    sock = bind_loopback(args.port)
    port = sock.getsockname()[1]
    if args.port_file:
        tmp = Path(str(args.port_file) + ".tmp")
        tmp.write_text(f"{port}\n")
        tmp.replace(args.port_file)
    print(
        f"robot server: {scenario.name}, {duration} s, {args.mode}, fault {args.fault}, on {LOOPBACK}:{port}",
        flush=True,
    )
    addr = wait_for_hello(sock, args.hello_timeout)
    faults = FaultPlan(args.fault, args.fault_at, args.seed)
    op_addr = (LOOPBACK, args.operator_port) if args.operator_port else None
    remote = RemoteRuntime(sock, addr, args.mode, faults, args.cmd_timeout_ms * 1e-3, operator_addr=op_addr)
    remote.mark_at = args.mark_at
    t0 = time.monotonic()
    log = runner.run(scenario, remote, duration=duration, variant=Variant(mu=args.mu, box_mass=args.box_mass))
    wall = time.monotonic() - t0
    sock.close()
    if remote.op_sock is not None:
        remote.op_sock.close()
    c = remote.count
    print(
        f"robot server: {len(log.t)} ticks in {wall:.2f} s; {c.states_sent} states sent, "
        f"{c.commands_received} commands received, stop at tick {c.stop_tick}",
        flush=True,
    )
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        n = int(round((args.metrics_duration or duration) / 0.001))
        m = metrics.compute(slice_log(log, n), scenario)
        (out / "metrics.json").write_text(json.dumps(m, indent=1, sort_keys=True))
        np.savez_compressed(out / "log.npz", **log.arrays)
        np.savez_compressed(out / "commands.npz", **remote.commands())
        info = {k: v for k, v in vars(c).items() if k != "sent_seqs"}
        info.update(ticks=len(log.t), wall_s=wall, mode=args.mode, fault=args.fault, fault_at=args.fault_at)
        (out / "server.json").write_text(json.dumps(info, indent=1, sort_keys=True))
        np.save(out / "sent_seqs.npy", np.array(c.sent_seqs, dtype=np.int64))
        if op_addr is not None:
            (out / "operator.json").write_text(json.dumps(remote.replies, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.robot_server", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", choices=list(scenarios.SCENARIOS))
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    p.add_argument("--mode", choices=("lockstep", "free"), default="lockstep")
    p.add_argument("--fault", choices=FAULTS, default="none")
    p.add_argument("--fault-at", type=float, default=2.5, help="when the fault starts [s]")
    p.add_argument("--mark-at", type=float, default=None, help="print a line 'mark' at this time [s]")
    p.add_argument("--seed", type=int, default=0, help="seed of the fault plan")
    p.add_argument("--port", type=int, default=0, help="UDP port on 127.0.0.1 (0: a free one)")
    p.add_argument("--port-file", type=Path, default=None, help="write the bound port here")
    p.add_argument("--hello-timeout", type=float, default=30.0, help="[s] to wait for the runtime")
    p.add_argument("--cmd-timeout-ms", type=float, default=2000.0, help="lockstep: [ms] to wait for a command")
    p.add_argument("--out", type=Path, default=None, help="folder for metrics.json, log.npz, commands.npz")
    p.add_argument("--metrics-duration", type=float, default=None, help="[s] of the run the metrics cover")
    p.add_argument("--schedule", type=Path, default=None, help="JSON schedule to run instead of the scenario's")
    p.add_argument("--mu", type=float, default=None, help="true pad friction (default: the scene's 0.2)")
    p.add_argument(
        "--operator-port", type=int, default=0, help="the runtime's operator_port (0: none; requests need it)"
    )
    p.add_argument("--box-mass", type=float, default=None, help="[kg] the box's mass (default: the scene's 0.4)")
    args = p.parse_args(argv)
    return serve(args)


if __name__ == "__main__":
    sys.exit(main())
