"""The operator's requests through ctl_runtime (runtime_c/rt/operator.c): the README's
OPERATOR_REQUEST / OPERATOR_REPLY tables against the C and grasp_modes.py, and real runs of
ctl_runtime against the MuJoCo robot (the robot server's RemoteRuntime in this process, playing
the operator too): open hands at rest run without a trip; a refused request, malformed and
invalid operator packets change nothing; a CLOSE without contact stops and reports; the whole
pick-place through ctl_runtime and the robot server ends as the C controller's run does."""

from __future__ import annotations

import ctypes
import dataclasses
import json
import math
import struct
import subprocess
import zlib

import numpy as np
import pytest
from runtime_fixtures import RtOpReply, RtOpRequest, build, rt_lib
from test_runtime_client import TABLES, Layout

from codegen.control.grasp_modes import MODE, MODE_STATUS, MODE_STATUS_CODE, MODES, REQUEST, REQUESTS
from models.walkerx.grasp import BOX_SIZE
from sim import metrics, rt_protocol, runner, scenarios
from sim.controllers import make
from sim.operator import OperatorRequest, contact_poses
from sim.robot_server import RemoteRuntime, bind_loopback, wait_for_hello
from sim.runtime_config import write_config
from sim.runtime_session import PICK_PLACE_KEYS, free_udp_port, run_session

OP_REQUEST = Layout(4, TABLES["header"], TABLES["OPERATOR_REQUEST"])
OP_REPLY = Layout(5, TABLES["header"], TABLES["OPERATOR_REPLY"])


def _lib():
    lib = rt_lib()
    for name in ("rt_op_result_name", "rt_request_name", "rt_grasp_mode_name", "rt_mode_status_name",
                 "rt_mode_status_message"):  # fmt: skip
        getattr(lib, name).restype = ctypes.c_char_p
    lib.rt_encode_op_reply.restype = ctypes.c_size_t
    lib.rt_decode_op_request.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_void_p]
    return lib


def test_the_readme_operator_tables_are_the_c_protocol():
    assert (OP_REQUEST.size, OP_REPLY.size) == (rt_protocol.OP_REQUEST_SIZE, rt_protocol.OP_REPLY_SIZE) == (148, 76)
    for layout in (OP_REQUEST, OP_REPLY):  # the fields tile each packet
        end = 0
        for name, (offset, code, count) in sorted(layout.fields.items(), key=lambda f: f[1][0]):
            assert offset == end, name
            end = offset + struct.calcsize("<" + code * count)
    lib, rng = _lib(), np.random.default_rng(3)
    # a request the README's operator encodes is what the C decodes, and what sim/rt_protocol.py encodes
    pre, off = rng.normal(size=12), rng.normal(size=3)
    packet = OP_REQUEST.encode(41, request=REQUEST["GRASP"], pregrasp=pre, move_offset=off)
    assert packet == rt_protocol.encode_op_request(41, REQUEST["GRASP"], pre.reshape(2, 6), off)
    r = RtOpRequest()
    assert lib.rt_decode_op_request(packet, len(packet), ctypes.byref(r)) == 0
    assert (r.seq, r.request, r.flags) == (41, 1, 0)
    np.testing.assert_array_equal(np.ravel(r.pregrasp), pre)
    np.testing.assert_array_equal(np.array(r.move_offset), off)
    bad = bytearray(packet)
    bad[30] ^= 1
    assert lib.rt_decode_op_request(bytes(bad), len(bad), ctypes.byref(r)) == 5  # bad_crc
    assert lib.rt_decode_op_request(packet[:-1], len(packet) - 1, ctypes.byref(r)) == 1  # bad_size
    # a reply the C encodes is what the README's operator decodes, and sim/rt_protocol.py
    fields = dict(request_seq=41, request=2, result=2, grasp_mode=3, grasp_status=2, mode_answer=2, safety_state=1)
    rep = RtOpReply(seq=7, ctl_status=-1, state_seq=2**31, tick=2**40 + 3, t_state_ns=9, **fields)
    buf = ctypes.create_string_buffer(OP_REPLY.size)
    assert lib.rt_encode_op_reply(ctypes.byref(rep), buf) == OP_REPLY.size
    d = OP_REPLY.decode(buf.raw)
    assert (d["type"], d["seq"], d["request_seq"], d["result"], d["grasp_status"], d["ctl_status"]) == (
        5,
        7,
        41,
        2,
        2,
        -1,
    )
    assert (d["state_seq"], d["tick"], d["t_state_ns"]) == (2**31, 2**40 + 3, 9)
    p = rt_protocol.decode_op_reply(buf.raw)
    assert (p.request_seq, p.result_name, p.grasp_mode, p.mode_answer, p.tick) == (41, "answered", 3, 2, 2**40 + 3)


def test_the_readme_codes_are_grasp_modes_and_the_runtimes():
    lib = _lib()
    results = {int(r["code"]): r["name"] for r in TABLES["result"]}
    assert results == rt_protocol.RESULTS
    assert [lib.rt_op_result_name(k).decode() for k in results] == list(results.values())
    assert [(int(r["code"]), r["name"]) for r in TABLES["request"]] == list(enumerate(REQUESTS))
    assert [(int(r["code"]), r["name"]) for r in TABLES["grasp_mode"]] == list(enumerate(MODES))
    status = [(int(r["code"]), r["name"]) for r in TABLES["grasp_status"]]
    assert status == [(k, name) for k, (name, _) in enumerate(MODE_STATUS)]
    for table, name_of in (("request", "rt_request_name"), ("grasp_mode", "rt_grasp_mode_name"),
                           ("grasp_status", "rt_mode_status_name")):  # fmt: skip
        assert [getattr(lib, name_of)(int(r["code"])).decode() for r in TABLES[table]] == [
            r["name"] for r in TABLES[table]
        ]
    for k, (_, text) in enumerate(MODE_STATUS):  # the runtime prints the controller's own words
        assert lib.rt_mode_status_message(k).decode() == text
        assert TABLES["grasp_status"][k]["meaning"].startswith(text.split(":")[0])


def test_a_request_is_checked_against_the_controllers_input_ranges():
    lib = _lib()
    lib.rt_op_check.argtypes = [ctypes.c_void_p]

    def check(code, pregrasp=(), move_offset=(), flags=0):
        r = RtOpRequest(seq=1, request=code, flags=flags)
        np.ctypeslib.as_array(r.pregrasp).ravel()[: len(pregrasp)] = list(pregrasp)
        r.move_offset[: len(move_offset)] = list(move_offset)
        return lib.rt_op_check(ctypes.byref(r))

    poses = np.ravel(contact_poses(0.012))
    assert check(REQUEST["GRASP"], poses) == 0 and check(REQUEST["LIFT"], move_offset=(0, 0, 0.05)) == 0
    assert check(0) == check(6) == check(REQUEST["STOP"], flags=1) == 1
    pregrasp_at, offset_at = 2 + 55, 2 + 67  # 2 + the CTL_U_* index of the first bad value
    assert check(REQUEST["GRASP"], [*poses[:3], math.nan, *poses[4:]]) == pregrasp_at + 3
    assert check(REQUEST["GRASP"], [*poses[:6], 10.0, *poses[7:]]) == pregrasp_at + 6  # beyond 5 m
    assert check(REQUEST["PLACE"], move_offset=(0, 2.0, 0)) == offset_at + 1  # beyond 1 m
    assert check(REQUEST["RELEASE"], [math.nan] * 12, [math.inf] * 3) == 0  # what it does not use is not read


def test_an_operator_port_in_use_stops_the_start(tmp_path):
    taken = bind_loopback(0)
    try:
        cfg = write_config(tmp_path / "rt.cfg", None, operator_port=taken.getsockname()[1], rt_priority=0,
                           lock_memory=0)  # fmt: skip
        r = subprocess.run([str(build()), str(cfg)], capture_output=True, text=True, timeout=30)
    finally:
        taken.close()
    assert r.returncode == 4 and "ctl_runtime: error: operator_port: bind 127.0.0.1:" in r.stderr, r.stderr


# -- live runs: ctl_runtime (lock-step) against the MuJoCo robot in this process


class Operator(RemoteRuntime):
    """The robot server's runtime client, sending `extra` operator datagrams on chosen ticks
    (before that tick's state, after its request if it has one)."""

    def __init__(self, *args, extra: dict | None = None, **kw):
        super().__init__(*args, **kw)
        self.extra = extra or {}

    def step(self, reading):
        for packet in self.extra.get(self.tick, ()):
            self.op_sock.sendto(packet, self.operator_addr)
        return super().step(reading)


@dataclasses.dataclass
class Live:
    log: runner.Log
    remote: Operator
    rc: int
    stats: dict
    stderr: str

    def replies(self, **match) -> list[dict]:
        return [r for r in self.remote.replies if all(r[k] == v for k, v in match.items())]


def live(folder, operator=(), duration=2.0, extra=None, early=()) -> Live:
    """pick-place's start (open hands 5 cm from the box on the table) with these operator
    requests, `duration` [s] of control ticks; early: requests sent before the first state."""
    folder.mkdir(parents=True, exist_ok=True)
    sc = dataclasses.replace(scenarios.get("pick-place"), operator=tuple(operator), duration=duration)
    sock, op_port = bind_loopback(0), free_udp_port()
    stats = folder / "stats.json"
    cfg = write_config(
        folder / "rt.cfg", sc, robot_port=sock.getsockname()[1], operator_port=op_port, sync="lockstep",
        duration_s=duration, rt_priority=0, lock_memory=0, hold_s=0.1, startup_timeout_s=30.0,
        frozen_cycles=0,  # the plant's sensors are noiseless: at rest they repeat bit for bit (runtime_session.py)
        stats_json=str(stats), log_csv=str(folder / "log.csv"),
    )  # fmt: skip
    err = open(folder / "runtime.err", "w")
    proc = subprocess.Popen([str(build()), str(cfg)], stdout=err, stderr=subprocess.STDOUT)
    try:
        addr = wait_for_hello(sock, 30.0)
        remote = Operator(sock, addr, "lockstep", cmd_timeout=5.0, operator_addr=("127.0.0.1", op_port), extra=extra)
        for code, pregrasp in early:
            remote.request(code, pregrasp)
        log = runner.run(sc, remote, duration=duration + 0.3, loop="python")
        rc = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        sock.close()
        err.close()
    remote.op_sock.close()
    return Live(log, remote, rc, json.loads(stats.read_text()), (folder / "runtime.err").read_text())


def _ran_clean(run: Live, duration: float) -> None:
    """Ran `duration` s in RUN and ended by its duration: no trip, no failed tick."""
    t = run.stats["safety"]["transitions"]
    assert run.rc == 0, run.stderr
    assert [(x["from"], x["to"], x["reason"]) for x in t[:2]] == [
        ("startup", "run", "none"),
        ("run", "hold", "duration"),
    ]
    assert run.stats["control_ticks"] == round(duration * 1000)
    assert run.stats["safety"]["qp_fail_ticks"] == 0 and run.stats["safety"]["rate_limited"] == 0
    counts = run.stats["controller"]["status_counts"]
    assert counts["0"] == run.stats["control_ticks"], counts  # every tick OK
    n = round(duration * 1000)
    cmds = run.remote.commands()
    assert np.all(cmds["mode"][:n] == rt_protocol.MODE_RUN) and np.all(cmds["reason"][:n] == 0)


@pytest.fixture(scope="module")
def idle(tmp_path_factory) -> Live:
    return live(tmp_path_factory.mktemp("idle"), duration=2.0)


def test_open_hands_run_2_s_without_a_trip(idle):
    """Issue 14: with open hands (no contact wrench) the runtime tripped qp_failures within 5
    ticks; in OPEN there is no friction QP to fail."""
    _ran_clean(idle, 2.0)
    n = 2000
    assert np.all(idle.log.mode[:n] == MODE["OPEN"]) and np.all(idle.log.mode_status[:n] == MODE_STATUS_CODE["NONE"])
    assert idle.stats["controller"]["grasp_mode"] == "OPEN" and idle.stats["controller"]["mode_events"] == []
    assert np.all(idle.log.grip_contacts[:n] == 0)
    # the hands held: the contact sites within 0.2 mm of where they started
    moved = np.linalg.norm(idle.log.contact_pos[:n] - idle.log.contact_pos[0], axis=2).max()
    assert moved < 2e-4, moved


def test_a_refused_request_and_bad_operator_packets_change_nothing(idle, tmp_path):
    good = rt_protocol.encode_op_request(90, REQUEST["STOP"])
    wrong_crc = good[:-4] + struct.pack("<I", zlib.crc32(good[:-4]) ^ 1)
    state = rt_protocol.encode_state(1, 1, np.zeros(14), np.zeros(14), np.zeros(14), np.zeros((2, 6)))
    malformed = [b"\x00" * 7, wrong_crc, good[:-1], state]  # short, CRC, size, another type
    poses = np.array(contact_poses(0.012))
    far = poses.copy()
    far[0, 0] = 10.0  # beyond the controller's reach check (5 m)
    nan = poses.copy()
    nan[1, 4] = math.nan
    invalid = [rt_protocol.encode_op_request(91, REQUEST["GRASP"], far),
               rt_protocol.encode_op_request(92, REQUEST["GRASP"], nan),
               rt_protocol.encode_op_request(93, 9)]  # fmt: skip
    run = live(
        tmp_path, operator=[OperatorRequest(0.3, "LIFT", move_offset=(0.0, 0.0, 0.05))], duration=2.0,
        extra={500: malformed, 600: invalid}, early=[(REQUEST["GRASP"], poses)],
    )  # fmt: skip
    _ran_clean(run, 2.0)
    # before the first state: not running, nothing done
    (startup,) = run.replies(request_seq=1)
    assert (startup["result_name"], startup["safety_state"], startup["request"]) == ("not_running", 0, REQUEST["GRASP"])
    # LIFT in OPEN: queued for tick 300, answered REFUSED on it, the mode still OPEN
    lift = run.replies(request=REQUEST["LIFT"])
    assert [r["result_name"] for r in lift] == ["queued", "answered"]
    assert [r["tick"] for r in lift] == [300, 300] and lift[1]["state_seq"] == 301
    assert (lift[1]["grasp_status"], lift[1]["grasp_mode"], lift[1]["mode_answer"]) == (
        MODE_STATUS_CODE["REFUSED"], MODE["OPEN"], REQUEST["LIFT"])  # fmt: skip
    assert np.all(run.log.mode_status[300:2000] == MODE_STATUS_CODE["REFUSED"])
    assert np.all(run.log.mode_status[:300] == MODE_STATUS_CODE["NONE"])
    # malformed: counted, never answered; invalid: answered, never put in
    assert run.stats["operator"]["malformed"] == len(malformed)
    assert sorted(r["request_seq"] for r in run.replies(result_name="invalid")) == [91, 92, 93]
    others = run.replies(result_name="event")  # only the safety state's: RUN after the first reply, HOLD at the end
    assert len(run.remote.replies) == 1 + 2 + 3 + len(others)
    assert {r["grasp_mode"] for r in others} == {MODE["OPEN"]} and others[0]["safety_state"] == 1
    assert run.stats["operator"]["requests_applied"] == 1
    replies = dict(run.stats["operator"]["replies"], event=None)
    assert replies == {"queued": 1, "answered": 1, "event": None, "not_running": 1, "busy": 0, "invalid": 3}
    assert run.stats["operator"]["answers"]["REFUSED"] == 1
    # nothing changed: the commands are the idle run's, bit for bit
    n = 2000
    np.testing.assert_array_equal(run.log.q_cmd[:n], idle.log.q_cmd[:n])
    np.testing.assert_array_equal(run.log.mode[:n], idle.log.mode[:n])
    assert "LIFT: OPEN -> OPEN (REFUSED)" in run.stderr


def test_a_close_without_contact_stops_in_open_and_reports(tmp_path):
    """GRASP with pre-grasp poses 15 cm out from the faces: CLOSE runs out of close_travel (5 cm)
    without a contact: OPEN, NO_CONTACT, the hands held, the runtime running on."""
    busy = rt_protocol.encode_op_request(77, REQUEST["STOP"])
    run = live(tmp_path, operator=[OperatorRequest(0.2, "GRASP", pregrasp=contact_poses(0.15))], duration=5.0,
               extra={200: [busy]})  # fmt: skip
    _ran_clean(run, 5.0)
    grasp = run.replies(request=REQUEST["GRASP"])
    assert [(r["result_name"], r["tick"]) for r in grasp] == [("queued", 200), ("answered", 200)]
    assert (grasp[1]["grasp_mode"], grasp[1]["grasp_status"]) == (MODE["APPROACH"], MODE_STATUS_CODE["ACCEPTED"])
    assert [r["result_name"] for r in run.replies(request_seq=77)] == ["busy"]  # one request waits at a time
    events = [(MODES[r["grasp_mode"]], MODE_STATUS[r["grasp_status"]][0]) for r in run.replies(result_name="event")]
    assert events[:2] == [("CLOSE", "ACCEPTED"), ("OPEN", "NO_CONTACT")], events
    later = run.replies(result_name="event")[2:]  # the safety state leaving RUN at the end (duration)
    assert later and all(r["safety_state"] != 1 for r in later) and set(events[2:]) == {("OPEN", "NO_CONTACT")}
    (no_contact,) = [r for r in run.replies(result_name="event") if r["grasp_status"] == MODE_STATUS_CODE["NO_CONTACT"]
                     and r["safety_state"] == 1]  # fmt: skip
    k = no_contact["tick"]
    log = run.log
    assert log.mode[k] == MODE["OPEN"] and log.mode[k - 1] == MODE["CLOSE"]
    assert np.all(log.mode_status[k:5000] == MODE_STATUS_CODE["NO_CONTACT"])
    assert np.all(log.grip_contacts[:5000] == 0)  # never touched the box
    # the hands held where CLOSE stopped: the sites still, the plates apart
    settle = k + 300
    assert settle < 5000
    moved = np.linalg.norm(log.contact_pos[settle:5000] - log.contact_pos[settle], axis=2).max()
    assert moved < 5e-4, moved
    assert log.plate_gap[k] > BOX_SIZE[1] + 0.1  # still ~10 cm out on each side
    controller = run.stats["controller"]
    assert (controller["grasp_mode"], controller["grasp_status"]) == ("OPEN", "NO_CONTACT")
    events = [(e["from"], e["to"], e["status"]) for e in controller["mode_events"]]
    assert events == [
        ("OPEN", "APPROACH", "ACCEPTED"),
        ("APPROACH", "CLOSE", "ACCEPTED"),
        ("CLOSE", "OPEN", "NO_CONTACT"),
    ]
    assert f"tick {k}: CLOSE -> OPEN (NO_CONTACT: CLOSE found no contact" in run.stderr


# -- the whole task through ctl_runtime and the robot server


@pytest.fixture(scope="module")
def c_pick_place() -> dict:
    sc = scenarios.get("pick-place")
    return metrics.compute(runner.run(sc, make("c", sc)), sc)


def test_pick_place_through_the_runtime_and_the_robot_server(tmp_path, c_pick_place):
    sc = scenarios.get("pick-place")
    s = run_session(tmp_path, "pick-place", sc.duration, sync="lockstep", timeout=600)
    assert (s.runtime_rc, s.server_rc) == (0, 0), s.runtime_stderr
    m = s.metrics
    # issue 14's targets
    assert m["grasp_time_s"] <= 1.5 and m["contact_peak_ratio"] <= 1.5
    assert m["lift_slip_mm"] <= 2.0 and m["place_error_mm"] <= 3.0 and m["release_clearance_mm"] >= 20.0
    assert m["box_dropped"] is False and m["mode_failures"] == 0
    # the C controller's outcome: the runtime's rate filter trims one tick of CLOSE's command (see
    # the report), so the two runs part there by a few micrometres, not more
    c = c_pick_place
    assert m["grasp_time_s"] == pytest.approx(c["grasp_time_s"], abs=0.005)
    assert m["contact_peak_ratio"] == pytest.approx(c["contact_peak_ratio"], abs=0.01)
    for key in ("lift_slip_mm", "hold_slip_mm", "place_error_mm"):
        assert m[key] == pytest.approx(c[key], abs=0.05), key
    assert m["release_clearance_mm"] == pytest.approx(c["release_clearance_mm"], abs=0.5)
    assert (m["box_dropped"], m["mode_failures"]) == (c["box_dropped"], c["mode_failures"])
    assert [name for _, name in m["modes"]] == [name for _, name in c["modes"]]
    # every request queued and accepted on its tick, the modes reported as they changed
    answered = [r for r in s.operator if r["result_name"] == "answered"]
    assert [(REQUESTS[r["request"]], r["tick"], MODE_STATUS[r["grasp_status"]][0]) for r in answered] == [
        (q.request, round(q.at * 1000), "ACCEPTED") for q in sc.operator]  # fmt: skip
    assert s.stats["operator"]["requests_applied"] == len(sc.operator)
    assert [x["reason"] for x in s.stats["safety"]["transitions"]] == ["none", "duration", "duration"]
    assert s.stats["controller"]["grasp_mode"] == "OPEN"
    assert set(PICK_PLACE_KEYS) <= set(m)
