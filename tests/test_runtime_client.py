"""A robot client written from runtime_c/rt/README.md alone: the packet and code tables
are read from the README, a client is built from them with the standard library (struct, socket,
zlib), checked against the C encoder and receiver, and run against the real ctl_runtime: the
servos-enabled flag gates RUN, a one-sample joint jump inside the limits holds at the last
running pose (sensor_rate), and a bad first state brakes without a position."""

from __future__ import annotations

import ctypes
import math
import socket
import struct
import subprocess
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from runtime_fixtures import ROOT, RtCommand, RtRx, build, rt_lib

from codegen.control.status import CONTROLLER_STATUS

README = ROOT / "runtime_c" / "rt" / "README.md"
GOLDEN = ROOT / "tests" / "golden" / "closed_loop_inputs.npz"
TYPES = {"u16": "H", "u32": "I", "i32": "i", "u64": "Q", "f64": "d"}


def readme_tables() -> dict[str, list[dict[str, str]]]:
    """Every table of the README, under the first word of the heading above it: a list of rows,
    each a dict column -> cell."""
    out: dict[str, list[dict[str, str]]] = {}
    heading, head = "", None
    for line in README.read_text().splitlines():
        if line.startswith("#"):
            heading, head = line.lstrip("#").split()[0], None
        elif line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if head is None:
                head = cells
                out[heading] = []
            elif not set(cells[0]) <= {"-", " "}:
                out[heading].append(dict(zip(head, cells)))
        else:
            head = None
    return out


class Layout:
    """A packet's fields from a README table (header first): name -> (offset, struct code, count)."""

    def __init__(self, type_code: int, *tables: list[dict[str, str]]):
        self.type = type_code
        self.fields = {r["field"]: (int(r["offset"]), TYPES[r["type"]], int(r["count"])) for t in tables for r in t}
        offset, code, count = self.fields["crc32"]
        self.size = offset + struct.calcsize("<" + code * count)

    def encode(self, seq: int, **values) -> bytes:
        buf = bytearray(self.size)
        values = dict(values, magic=0x54525857, version=1, type=self.type, length=self.size, seq=seq)
        for name, (offset, code, count) in self.fields.items():
            if name != "crc32":
                v = values.get(name, 0)
                struct.pack_into(f"<{count}{code}", buf, offset, *(np.ravel(v) if count > 1 else [v]))
        struct.pack_into("<I", buf, self.fields["crc32"][0], zlib.crc32(bytes(buf[:-4])))
        return bytes(buf)

    def decode(self, buf: bytes) -> dict:
        assert len(buf) == self.size and struct.unpack_from("<I", buf, self.size - 4)[0] == zlib.crc32(buf[:-4])
        out = {}
        for name, (offset, code, count) in self.fields.items():
            v = struct.unpack_from(f"<{count}{code}", buf, offset)
            out[name] = np.array(v) if count > 1 else v[0]
        return out


TABLES = readme_tables()
STATE = Layout(1, TABLES["header"], TABLES["STATE"])
COMMAND = Layout(2, TABLES["header"], TABLES["COMMAND"])
HELLO = Layout(3, TABLES["header"], TABLES["HELLO"])
MODE = {r["name"]: int(r["mode"]) for r in TABLES["Modes:"]}
REASON = {r["name"]: int(r["code"]) for r in TABLES["safety_reason"]}


def test_the_readme_tables_are_the_c_protocol():
    # the sizes, and fields that tile each packet without gaps or overlaps
    assert (STATE.size, COMMAND.size, HELLO.size) == (472, 412, 28)
    for layout in (STATE, COMMAND, HELLO):
        end = 0
        for name, (offset, code, count) in sorted(layout.fields.items(), key=lambda f: f[1][0]):
            assert offset == end, name
            end = offset + struct.calcsize("<" + code * count)
    # a state the README's client encodes is what the C receiver decodes
    lib, rng = rt_lib(), np.random.default_rng(17)
    (q, dq, tau), w = rng.normal(size=(3, 14)), rng.normal(size=12)
    packet = STATE.encode(77, t_sample_ns=123_456_789, t_send_ns=5, q=q, dq=dq, tau=tau, wrench=w, robot_flags=1)
    rx = RtRx()
    lib.rt_rx_init(ctypes.byref(rx))
    assert lib.rt_rx_feed(ctypes.byref(rx), packet, len(packet)) == 0  # accepted
    s = rx.last
    assert (s.seq, s.t_sample_ns, s.t_send_ns, s.robot_flags) == (77, 123_456_789, 5, 1)
    np.testing.assert_array_equal(np.array(s.input.q), q)
    np.testing.assert_array_equal(np.array(s.input.tau), tau)
    np.testing.assert_array_equal(np.array([list(s.input.wrench[0]), list(s.input.wrench[1])]).ravel(), w)
    # a command the C encodes is what the README's client decodes
    c = RtCommand(seq=9, state_seq=8, mode=3, safety_reason=15, ctl_status=-2, t_send_ns=2**40, t_state_ns=7)
    c.q_cmd[:], c.dq_cmd[:], c.tau_l_hat[:] = rng.normal(size=(3, 14))
    c.internal_force_target, c.internal_force = 45.5, -1.25
    c.grasp_mode, c.grasp_status = 6, 8
    buf = ctypes.create_string_buffer(COMMAND.size)
    assert lib.rt_encode_command(ctypes.byref(c), buf) == COMMAND.size
    d = COMMAND.decode(buf.raw)
    assert (d["seq"], d["state_seq"], d["mode"], d["safety_reason"], d["ctl_status"]) == (9, 8, 3, 15, -2)
    assert (d["t_send_ns"], d["t_state_ns"], d["internal_force_target"], d["internal_force"]) == (2**40, 7, 45.5, -1.25)
    assert (d["grasp_mode"], d["grasp_status"]) == (6, 8)
    np.testing.assert_array_equal(d["q_cmd"], np.array(c.q_cmd))
    # the codes
    names = [lib.rt_safety_reason_name(k).decode() for k in range(len(REASON) + 1)]
    assert list(REASON) == names[:-1] and names[-1] == "unknown" and list(REASON.values()) == list(range(len(REASON)))
    status = [(int(r["code"]), r["name"]) for r in TABLES["ctl_status"]]
    assert status == [(k, name) for k, (name, _) in enumerate(CONTROLLER_STATUS)]
    assert MODE == {"RUN": 0, "HOLD": 1, "STOP": 2, "BRAKE": 3}


class Robot:
    """The robot side over loopback: binds its port, sends states from it, reads commands."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.runtime: tuple[str, int] | None = None
        self.seq, self.hellos = 0, 0
        golden = np.load(GOLDEN)
        self.golden = {k: golden[k] for k in ("t", "q", "dq", "tau", "wrench")}

    def wait_hello(self, timeout: float = 10.0) -> None:
        self.sock.settimeout(timeout)
        buf, self.runtime = self.sock.recvfrom(2048)
        assert HELLO.decode(buf)["type"] == 3

    def send(self, k: int, flags: int = 1, **override) -> int:
        """Golden state k (its fields replaced by `override`); returns its seq."""
        g = {name: v[k] for name, v in self.golden.items()}
        g.update(override)
        self.seq += 1
        t_ns = int(round(g["t"] * 1e9))
        fields = dict(t_sample_ns=t_ns, t_send_ns=t_ns, q=g["q"], dq=g["dq"], tau=g["tau"], wrench=g["wrench"])
        self.sock.sendto(STATE.encode(self.seq, robot_flags=flags, **fields), self.runtime)
        return self.seq

    def commands(self, timeout: float, until_seq: int | None = None) -> list[dict]:
        """Commands received within `timeout` [s] (HELLOs counted), or until one answers until_seq."""
        out, deadline = [], time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            self.sock.settimeout(left)
            try:
                buf = self.sock.recv(2048)
            except TimeoutError:
                break
            if struct.unpack_from("<H", buf, 6)[0] == 3:
                self.hellos += 1
                continue
            out.append(COMMAND.decode(buf))
            if until_seq is not None and out[-1]["state_seq"] == until_seq:
                break
        return out

    def step(self, k: int, flags: int = 1, **override) -> dict:
        """Lock-step: send golden state k, return the command answering it."""
        seq = self.send(k, flags, **override)
        got = self.commands(2.0, until_seq=seq)
        assert got and got[-1]["state_seq"] == seq, f"no command answered state {seq}"
        return got[-1]


@pytest.fixture
def session(tmp_path):
    """(robot, the runtime process, stats path) for a lock-step runtime on loopback."""
    robot = Robot()
    stats = tmp_path / "stats.json"
    cfg = tmp_path / "robot.cfg"
    cfg.write_text(
        f"robot_port = {robot.port}\nsync = lockstep\nrt_priority = 0\nlock_memory = 0\nhold_s = 0.05\n"
        f"startup_timeout_s = 10\nstats_json = {stats}\n"
    )
    proc = subprocess.Popen([str(build()), str(cfg)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        robot.wait_hello()
        yield robot, proc, stats
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        robot.sock.close()


def _finish(robot: Robot, proc: subprocess.Popen) -> list[dict]:
    """The commands until the runtime exits (it holds, then stops)."""
    rest = robot.commands(3.0)
    assert proc.wait(timeout=10) == 3, proc.stderr.read()
    return rest


def test_with_the_servos_disabled_the_runtime_waits_then_runs_then_holds(session):
    """Issue 17, finding 3: with robot_flags 0 the runtime went to RUN and kept commanding."""
    robot, proc, _ = session
    for k in range(150):  # 150 ms of states with the servos off: nothing but HELLOs comes back
        robot.send(k, flags=0)
        assert robot.commands(0.001) == [], f"a command while the servos are disabled (state {k})"
    assert robot.hellos >= 5  # still saying HELLO every 10 ms
    run = [robot.step(k, flags=1) for k in range(150, 250)]
    assert all(c["mode"] == MODE["RUN"] and c["safety_reason"] == 0 for c in run)
    held = robot.step(250, flags=0)
    assert (held["mode"], held["safety_reason"]) == (MODE["HOLD"], REASON["servos_disabled"])
    rest = _finish(robot, proc)
    for c in [held, *rest]:
        np.testing.assert_array_equal(c["q_cmd"], run[-1]["q_cmd"])  # where RUN left it, at rest
        assert not np.any(c["dq_cmd"])
    assert [c["mode"] for c in rest][-10:] == [MODE["STOP"]] * 10


def test_a_joint_jumping_inside_the_limits_holds_at_the_last_running_pose(session):
    """Issue 17, finding 1: q[3] from -1.887 to +0.03 rad in one sample (inside q_max 0 + 0.05)
    with dq near 0 was accepted, and q_cmd moved 0.47 rad toward it within 0.2 s."""
    robot, proc, stats = session
    run = [robot.step(k) for k in range(300)]
    assert all(c["mode"] == MODE["RUN"] for c in run)
    q = robot.golden["q"][300].copy()
    assert q[3] == pytest.approx(-1.887, abs=1e-3)
    q[3] = 0.03
    held = robot.step(300, q=q)
    assert (held["mode"], held["safety_reason"]) == (MODE["HOLD"], REASON["sensor_rate"])
    rest = _finish(robot, proc)
    for c in [held, *rest]:
        np.testing.assert_array_equal(c["q_cmd"], run[-1]["q_cmd"])
    assert "q[3] (left_j4) moved at" in proc.stderr.read()


def test_a_bad_first_state_brakes_without_a_position(session):
    """Issue 17, finding 2: the stop commands after a bad first state carried the middle of the
    limits for the non-finite joint; now there is no pose to command: BRAKE, q_cmd NaN."""
    robot, proc, _ = session
    q = robot.golden["q"][0].copy()
    q[2] = math.nan
    robot.send(0, q=q)
    got = _finish(robot, proc)
    assert [c["mode"] for c in got] == [MODE["BRAKE"]] * 10  # stop_cycles, then it exits
    for c in got:
        assert c["safety_reason"] == REASON["sensor_not_finite"]
        assert np.all(np.isnan(c["q_cmd"])) and np.all(np.isnan(c["dq_cmd"]))


def test_the_readme_names_every_file_it_points_a_client_to():
    text = README.read_text()
    for path in ("sim/robot_server.py", "tests/test_runtime_client.py", "tests/golden/closed_loop_inputs.npz"):
        assert path in text and Path(ROOT / path).exists(), path
