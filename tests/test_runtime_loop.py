"""The runtime process against the MuJoCo robot server over UDP (loopback), in lock-step, against
the in-process run of the same generated C: push-both for 5 s simulated."""

from __future__ import annotations

import numpy as np
import pytest
from runtime_fixtures import build, check_limits

from sim import controllers, metrics, runner, scenarios
from sim.ctl_library import DEFAULT_LIBRARY
from sim.runtime_session import run_session
from sim.scenarios import BOX_PUSH_N

DURATION = 5.0  # [s] simulated
N_TICKS = int(DURATION * 1000)
K_A = 800.0  # [N/m] object stiffness of the spec
Q_MIN = np.array([-3.14, -0.1, -2.01, -2.36, -2.45, -0.8, -0.87, -3.14, -1.66, -2.01, -2.36, -2.45, -0.8, -0.87])
Q_MAX = np.array([0.87, 1.66, 2.01, 0.0, 2.45, 0.8, 0.87, 0.87, 0.1, 2.01, 0.0, 2.45, 0.8, 0.87])
V_MAX = 3.0
COMPARED = (
    "box_slip_mm", "box_slip_final_mm", "box_disp_arm_push_mm", "tau_l_hat_peak_nm", "tau_l_applied_peak_nm",
    "tau_l_hat_error_peak_nm", "q6_max_rad", "q_limit_violation_rad", "servo_saturated_s", "qp_failures",
    "status_nonzero_ticks",
)  # fmt: skip


@pytest.fixture(scope="module")
def in_process():
    """(Log, metrics) of push-both for DURATION with the `c` backend in this process."""
    if not DEFAULT_LIBRARY.exists():
        pytest.fail(f"{DEFAULT_LIBRARY} is missing: run `make lib` (make test does)")
    scenario = scenarios.get("push-both")
    ctl = controllers.make("c", scenario)
    try:
        log = runner.run(scenario, ctl, duration=DURATION)
    finally:
        ctl.close()
    return log, metrics.compute(log, scenario)


@pytest.fixture(scope="module")
def over_udp(tmp_path_factory):
    build()
    return run_session(tmp_path_factory.mktemp("push-both"), "push-both", DURATION, sync="lockstep")


def _outcomes(log_arrays: dict, m: dict) -> None:
    """test_sim_outcomes' push-both thresholds, on the part of the scenario within DURATION."""
    scenario = scenarios.get("push-both")
    t = log_arrays["t"][:N_TICKS]
    assert not m["box_dropped"]
    box = [p for p in scenario.schedule.pushes if p.kind == "box" and p.pulse.end <= DURATION]
    assert box, "a box push ends within the run"
    for push in box:
        axis = int(np.flatnonzero(push.wrench[:3])[0])
        sel = (t >= push.pulse.start) & (t < push.pulse.end)
        pos = log_arrays["box_pos"][:N_TICKS][sel, axis]
        assert (pos - pos[0]).max() * np.sign(push.wrench[axis]) * 1e3 > 0.5 * BOX_PUSH_N / K_A * 1e3, push.label
    assert m["tau_l_hat_peak_nm"] > 0.8 * m["tau_l_applied_peak_nm"], m
    after = t >= scenario.schedule.handover.end + 0.5
    err = np.abs(log_arrays["tau_l_hat"][:N_TICKS][after] - log_arrays["tau_l_true"][:N_TICKS][after]).max()
    assert err < 0.2 * m["tau_l_applied_peak_nm"], err
    assert m["box_disp_arm_push_mm"] < 3.0, m["box_disp_arm_push_mm"]


def test_the_runtime_ran_every_tick_cleanly(over_udp):
    s = over_udp
    assert s.runtime_rc == 0 and s.server_rc == 0, s.runtime_stderr + s.server_stdout
    st = s.stats
    assert st["control_ticks"] == N_TICKS
    assert st["safety"]["reason"] == "duration" and st["safety"]["state"] == "stopped"
    assert [t["to"] for t in st["safety"]["transitions"]] == ["run", "hold", "stopped"]
    rx = st["rx"]
    assert rx["malformed"] == rx["duplicate"] == rx["out_of_order"] == rx["stale"] == rx["lost"] == 0
    assert rx["accepted"] == s.server["states_sent"]
    # the safety filter was transparent while running: nothing clamped, nothing rate-limited
    assert st["safety"]["clamped_q"] == st["safety"]["rate_limited"] == st["safety"]["clamped_dq"] == 0
    assert st["controller"]["status_counts"]["0"] == N_TICKS
    for name in ("period", "wakeup_latency", "compute", "ctl_step"):
        assert st["timing"][name]["count"] > 0, name


def test_push_both_over_udp_matches_the_in_process_run(over_udp, in_process):
    log, m_in = in_process
    m_udp, arrays = over_udp.metrics, over_udp.log
    _outcomes(log.arrays, m_in)
    _outcomes(arrays, m_udp)
    for key in COMPARED:
        a, b = m_in[key], m_udp[key]
        assert (a is None and b is None) or abs(a - b) <= 1e-9 * max(1.0, abs(a)), (key, a, b)
    # the same doubles through the wire and the same C: the same trajectory, tick for tick
    for key in ("q_cmd", "q", "internal_force", "internal_force_target", "tau_l_hat", "box_pos"):
        diff = np.abs(log.arrays[key] - arrays[key][:N_TICKS]).max()
        assert diff <= 1e-9, (key, diff)


def test_every_command_sent_is_within_the_limits(over_udp):
    c = over_udp.commands
    check_limits(c["q_cmd"], c["dq_cmd"], Q_MIN, Q_MAX, V_MAX, what="received by the server")
    log = over_udp.csv()
    q = np.stack([log[f"q_cmd_{k}"] for k in range(14)], axis=1)
    dq = np.stack([log[f"dq_cmd_{k}"] for k in range(14)], axis=1)
    check_limits(q, dq, Q_MIN, Q_MAX, V_MAX, what="sent by the runtime")
    assert len(q) == over_udp.stats["tx"]["sent"] - over_udp.stats["tx"]["hello"]  # one row per command


def test_the_log_carries_the_friction_estimate(over_udp):
    log = over_udp.csv()
    # the spec's default: the estimate off, so it stays at its start mu * friction_safety = 0.2
    assert np.allclose(log["mu_estimate"], 0.2) and np.all(log["mu_confidence"] == 0.0)


def test_deadline_mode_against_a_free_running_robot(tmp_path):
    """The robot PC's mode: the server keeps its own 1 kHz clock, the runtime its deadlines.
    Wall-clock timing decides which states the runtime sees, so this asserts only what holds
    however loaded the machine is (the Python server late, ticks skipped): the run completes,
    nothing malformed or lost, every command within the limits."""
    build()
    tolerant = {"stale_cycles": 500, "qp_fail_cycles": 1000, "rt_priority": 80, "rx_wait_us": 500}
    s = run_session(tmp_path, "push-both", 1.0, sync="deadline", settings=tolerant)
    assert s.runtime_rc == 0, s.runtime_stderr
    st = s.stats
    assert st["safety"]["reason"] == "duration"  # 1 s in run; states skipped when late
    # the first good state steps the controller in STARTUP, then 1 s of RUN periods (fewer if late)
    assert 0 < st["control_ticks"] <= 1001
    assert st["rx"]["malformed"] == st["rx"]["lost"] == 0
    c = s.commands
    check_limits(c["q_cmd"], c["dq_cmd"], Q_MIN, Q_MAX, V_MAX, what="free-running")
