"""sim/robot_server_c: the wall-clock robot's C tick (robot_server.c's rs_step) driven directly,
against a socket playing the runtime: its STATE packets are the protocol's (sim.rt_protocol
decodes them, every value bit for bit), the ticks are 1 ms of CLOCK_MONOTONIC apart and `lead`
before the runtime's deadlines, it applies the COMMAND answering its state, counts what is not
one, injects the NaN on its tick and stops talking after STOP. And the HELLO phase."""

from __future__ import annotations

import ctypes
import socket
import struct
import subprocess
import time
import zlib

import numpy as np
import pytest

from sim import robot_server_c as rsc
from sim import rt_protocol as proto
from sim.controller import NJ

LOOP = "127.0.0.1"


@pytest.fixture(scope="module", autouse=True)
def built():
    subprocess.run(["make", "-s", "robot-server-c"], cwd=rsc.ROOT, check=True, capture_output=True, text=True)


def command(seq: int, state_seq: int, q_cmd, mode: int = proto.MODE_RUN, status: int = 0, grasp=(3, 1)) -> bytes:
    """A COMMAND packet (runtime_c/rt/README.md's table); grasp: its grasp_mode, grasp_status."""
    head = struct.pack("<IHHII", proto.MAGIC, proto.VERSION, proto.COMMAND, proto.COMMAND_SIZE, seq)
    body = struct.pack("<QQIIIi", time.monotonic_ns(), state_seq * 1_000_000, state_seq, mode, 0, status)
    body += struct.pack(f"<{3 * NJ + 2}d", *q_cmd, *np.zeros(NJ), *np.full(NJ, 0.5), 12.0, 11.0)
    body += struct.pack("<II", *grasp)
    buf = head + body
    return buf + struct.pack("<I", zlib.crc32(buf))


@pytest.fixture
def pair():
    robot = rsc.bind_loopback()
    runtime = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    runtime.bind((LOOP, 0))
    runtime.settimeout(2.0)
    yield robot, runtime
    robot.close()
    runtime.close()


def reading(k: int) -> rsc.RsIn:
    rng = np.random.default_rng(k)
    r = rsc.RsIn()
    r.t = k * 1e-3
    for name, n in (("q", NJ), ("dq", NJ), ("tau", NJ), ("wrench", 12)):
        getattr(r, name)[:] = rng.standard_normal(n).tolist()
    return r


def test_the_tick_sends_the_protocols_state_paced_and_applies_the_answer(pair):
    robot_sock, rt = pair
    phase = 123_456
    w = rsc.WallClockRobot(robot_sock, rt.getsockname(), phase, 8, "nan", 0.002, cpu=-1, priority=0, lock=False)
    step = w.lib.rs_step
    step.argtypes = [ctypes.c_void_p] * 4
    S, out = w.s, w.out

    def tick(k):
        step(ctypes.addressof(S), None, ctypes.addressof(r := reading(k)), ctypes.addressof(out))
        buf, src = rt.recvfrom(2048)
        assert src == robot_sock.getsockname()
        return r, proto.decode_state(buf), time.monotonic_ns()

    r0, s0, _ = tick(0)  # no answer within the period: the first pose is held
    assert s0["seq"] == 1 and s0["t_sample_ns"] == 0 and s0["robot_flags"] == 1
    for name in ("q", "dq", "tau"):
        assert np.array_equal(s0[name], np.array(getattr(r0, name)))
    assert np.array_equal(np.ravel(s0["wrench"]), np.array(r0.wrench))
    assert list(out.q_cmd) == list(r0.q) and S.commands_late == 1
    # the deadlines: lead before the runtime's (phase), 1 ms apart; the send stamps them
    assert (S.t0_ns + rsc.LEAD_US * 1e3 - phase) % rsc.PERIOD_NS == 0
    assert 0 <= s0["t_send_ns"] - S.t0_ns < 20_000_000  # not before it (late on a busy machine: no RT here)

    q1 = np.linspace(-0.5, 0.5, NJ)
    rt.sendto(b"not a command", robot_sock.getsockname())
    rt.sendto(command(7, 2, q1), robot_sock.getsockname())  # the answer to the next state, already there
    r1, s1, _ = tick(1)
    assert s1["seq"] == 2 and s1["t_sample_ns"] == 1_000_000
    assert s1["t_send_ns"] >= S.t0_ns + rsc.PERIOD_NS  # paced: not sent before its deadline
    assert list(out.q_cmd) == q1.tolist() and out.internal_force_target == 12.0 and list(out.tau_l_hat) == [0.5] * NJ
    assert (out.mode, out.mode_status) == (3, 1)  # the COMMAND's grasp mode and status, for the loop's log
    assert (S.commands_received, S.malformed, S.commands_late) == (1, 1, 1)

    _, s2, _ = tick(2)  # the fault's tick: the right F/T's fz, in the packet only
    assert np.isnan(s2["wrench"][1][2]) and np.isfinite(np.delete(np.ravel(s2["wrench"]), 8)).all()
    rt.sendto(command(8, 4, q1 + 0.1, mode=proto.MODE_STOP), robot_sock.getsockname())
    tick(3)
    assert S.stopped and S.stop_tick == 4 and np.allclose(list(out.q_cmd), q1 + 0.1)
    step(ctypes.addressof(S), None, ctypes.addressof(reading(4)), ctypes.addressof(out))
    rt.settimeout(0.05)
    with pytest.raises(TimeoutError):  # after STOP nothing more is sent
        rt.recvfrom(2048)
    cmds = w.commands()
    assert cmds["state_seq"].tolist() == [2, 4] and cmds["mode"].tolist() == [0, 2] and cmds["tick"].tolist() == [1, 3]
    info = w.info()
    assert info["states_sent"] == 4 and info["ticks_paced"] == 4 and info["send_late_us"]["count"] == 4


def test_the_runtimes_phase_is_read_from_its_hellos(pair):
    robot_sock, rt = pair
    seq = 0

    def hello(t_ns):
        nonlocal seq
        seq += 1
        head = struct.pack("<IHHII", proto.MAGIC, proto.VERSION, proto.HELLO, proto.HELLO_SIZE, seq)
        buf = head + struct.pack("<Q", t_ns)
        rt.sendto(buf + struct.pack("<I", zlib.crc32(buf)), robot_sock.getsockname())

    # deadlines at 999_950 ns mod 1 ms, woken 10-400 us late: some stamps wrap past the ms
    for late in (400_000, 60, 30_000, 10_050):
        hello(5 * rsc.PERIOD_NS + 999_950 + late)
    addr, phase = rsc.hello_phase(robot_sock, 2.0, gather=0.05)
    assert addr == rt.getsockname() and phase == (999_950 + 60) % rsc.PERIOD_NS
