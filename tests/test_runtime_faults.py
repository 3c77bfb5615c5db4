"""Fault cases of the runtime against the robot server (lock-step, loopback): 5 % packet loss with
reordering and duplicates, reordering alone, a frozen F/T sensor, a NaN in a wrench, the server
killed mid-run, and SIGTERM. In each case no command outside the limits is sent and the runtime reaches the safe
hold, saying why. The assertions are on counts and states (lock-step makes them exact), never on
wall-clock time."""

from __future__ import annotations

import numpy as np
import pytest
from runtime_fixtures import build, check_limits

from sim.runtime_session import run_session

Q_MIN = np.array([-3.14, -0.1, -2.01, -2.36, -2.45, -0.8, -0.87, -3.14, -1.66, -2.01, -2.36, -2.45, -0.8, -0.87])
Q_MAX = np.array([0.87, 1.66, 2.01, 0.0, 2.45, 0.8, 0.87, 0.87, 0.1, 2.01, 0.0, 2.45, 0.8, 0.87])
V_MAX = 3.0
HOLD_CYCLES, STOP_CYCLES = 200, 10  # hold_s = 0.2 s (runtime_session's setting), stop_cycles default
FAULT_AT = 2.0  # [s]
MODE_RUN, MODE_HOLD, MODE_STOP = 0, 1, 2
RX_WINDOW = 32  # RT_RX_WINDOW (protocol.h): a state this late or later is lost

CASES = {
    "lossy": dict(duration=3.0, fault="lossy", fault_at=1.5),
    "reorder": dict(duration=2.5, fault="reorder", fault_at=0.5),
    "frozen": dict(duration=3.0, fault="frozen", fault_at=FAULT_AT),
    "nan": dict(duration=3.0, fault="nan", fault_at=FAULT_AT),
    "kill": dict(duration=3.0, fault="kill", fault_at=FAULT_AT),
    "sigterm": dict(duration=4.0, signal_at=1.5),
}


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    build()
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = run_session(tmp_path_factory.mktemp(name), "push-both", sync="lockstep", **CASES[name])
        return cache[name]

    return get


def _commands_sent(s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    log = s.csv()
    q = np.stack([log[f"q_cmd_{k}"] for k in range(14)], axis=1)
    dq = np.stack([log[f"dq_cmd_{k}"] for k in range(14)], axis=1)
    return log["mode"].astype(int), q, dq


def _safe_hold(s, reason: str, rc: int = 3) -> dict:
    """The common part: exit code, the reason, run -> hold -> stopped, and the commands."""
    st = s.stats
    assert s.runtime_rc == rc, s.runtime_stderr
    assert (st["safety"]["state"], st["safety"]["reason"]) == ("stopped", reason), st["safety"]
    assert [t["to"] for t in st["safety"]["transitions"]] == ["run", "hold", "stopped"]
    assert "run -> hold: " in st["safety"]["transitions"][1]["text"]
    assert f"({reason})" in s.runtime_stderr  # reported as it happened
    # every command sent (the runtime's log has one row per command) is within the limits ...
    mode, q, dq = _commands_sent(s)
    assert st["log"]["dropped"] == 0 and len(mode) == st["tx"]["sent"] - st["tx"]["hello"]
    check_limits(q, dq, Q_MIN, Q_MAX, V_MAX, what="sent by the runtime")
    # ... run, then hold at the last running position at rest, then stop there
    first_hold = int(np.argmax(mode == MODE_HOLD))
    assert np.all(mode[:first_hold] == MODE_RUN)
    assert list(np.bincount(mode[first_hold:], minlength=3)) == [0, HOLD_CYCLES, STOP_CYCLES]
    assert np.all(np.diff(mode[first_hold:]) >= 0)
    np.testing.assert_array_equal(q[first_hold:], np.broadcast_to(q[first_hold - 1], q[first_hold:].shape))
    assert not np.any(dq[first_hold:])
    # and what the robot received (when it lived to tell)
    c = s.commands
    if c:
        check_limits(c["q_cmd"], c["dq_cmd"], Q_MIN, Q_MAX, V_MAX, what="received by the server")
        assert MODE_HOLD in c["mode"] and MODE_STOP in c["mode"]
    return st


def _expected_rx(seqs) -> dict:
    """The receiver's classification of a stream of sequence numbers (protocol.h): lost are the
    seqs that never came, or came RX_WINDOW or more behind the newest."""
    out = dict(accepted=0, duplicate=0, out_of_order=0, lost=0)
    last, arrived = None, set()
    for s in seqs:
        if last is not None and s == last:
            out["duplicate"] += 1
        elif last is not None and s < last:
            out["out_of_order"] += 1
            if last - s < RX_WINDOW:
                arrived.add(s)
        else:
            out["accepted"] += 1
            last = s
            arrived.add(s)
    out["lost"] = sum(s not in arrived for s in range(seqs[0], last + 1))
    return out


def test_packet_loss_reordering_and_duplicates_are_counted_then_the_link_monitor_holds(sessions):
    s = sessions("lossy")
    st = _safe_hold(s, "link_loss")
    srv, rx = s.server, st["rx"]
    assert srv["states_dropped"] > 0 and srv["states_reordered"] > 0 and srv["states_duplicated"] > 0
    assert srv["commands_lost"] > 0
    # the runtime counted exactly what the server did to the stream
    assert {k: rx[k] for k in ("accepted", "duplicate", "out_of_order", "lost")} == _expected_rx(s.sent_seqs)
    assert rx["duplicate"] == srv["states_duplicated"] and rx["out_of_order"] == srv["states_reordered"]
    assert rx["lost"] == srv["states_dropped"]  # a state sent after its successor still arrived
    assert rx["malformed"] == rx["stale"] == 0
    # it kept control through isolated losses until more than link_loss_max (20) in a window
    assert st["safety"]["value"] == 21 and st["control_ticks"] > 1500
    assert not s.metrics["box_dropped"]  # the safe hold keeps the grip


def test_reordering_alone_loses_nothing_and_keeps_running(sessions):
    """Issue 17, finding 4: a swapped pair counted as a lost state, so about 21 swaps in a second
    tripped link_loss although every state arrived."""
    s = sessions("reorder")
    st, srv = s.stats, s.server
    assert s.runtime_rc == 0, s.runtime_stderr
    assert st["safety"]["reason"] == "duration" and st["control_ticks"] == 2500
    assert srv["states_reordered"] > 40 and srv["states_dropped"] == 0  # ~30 a second for 2 s
    rx = st["rx"]
    assert rx["out_of_order"] == srv["states_reordered"] and rx["lost"] == 0
    assert {k: rx[k] for k in ("accepted", "duplicate", "out_of_order", "lost")} == _expected_rx(s.sent_seqs)


def test_a_frozen_ft_sensor_is_caught_after_frozen_cycles(sessions):
    s = sessions("frozen")
    st = _safe_hold(s, "sensor_frozen")
    assert st["safety"]["channel"] == "wrench[0][0] (left F/T fx)"
    assert "left F/T unchanged for 100 cycles" in st["safety"]["transitions"][1]["text"]
    # frozen from tick 2000: ticks 2001..2099 repeat it, the 100th repeat (tick 2100) trips
    assert st["control_ticks"] == int(FAULT_AT * 1000) + 100
    assert not s.metrics["box_dropped"]


def test_a_nan_in_a_wrench_holds_at_once(sessions):
    s = sessions("nan")
    st = _safe_hold(s, "sensor_not_finite")
    assert st["safety"]["channel"] == "wrench[1][2] (right F/T fz)" and st["safety"]["value"] is None
    assert st["control_ticks"] == int(FAULT_AT * 1000)  # the controller never saw the NaN
    assert st["controller"]["status_counts"]["0"] == st["control_ticks"]
    assert not s.metrics["box_dropped"]


def test_the_server_killed_mid_run_leads_to_a_hold_after_stale_cycles(sessions):
    s = sessions("kill")
    assert s.server_rc == -9  # SIGKILL
    st = _safe_hold(s, "no_fresh_state")
    assert st["control_ticks"] == int(FAULT_AT * 1000)  # every state sent before the kill
    assert st["safety"]["value"] == 20  # stale cycles in a row at the trip
    # the run's total also counts isolated late states before the kill (a loaded machine has some)
    assert st["safety"]["stale_cycles"] >= 20
    assert st["rx"]["lost"] == st["rx"]["malformed"] == 0


def test_sigterm_holds_first_then_stops_and_exits_cleanly(sessions):
    s = sessions("sigterm")
    st = _safe_hold(s, "signal", rc=0)
    assert s.server_rc == 0 and s.server["stop_tick"] is not None
    assert st["control_ticks"] < 4000  # it did not run to its duration
