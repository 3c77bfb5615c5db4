"""The paper's outcomes (what its Figs. 3, 5 and 7 show of each scenario), closed loop in MuJoCo with the generated C.

Each scenario runs once (about a simulated minute in all, roughly as long in wall time) against
the `c` backend, i.e. build/runtime/libctl.so built from generated/walkerx (`make test` builds
it first); the tests then check the log and the metrics of sim/metrics.py.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from sim import controllers, metrics, runner, scenarios
from sim.ctl_library import DEFAULT_LIBRARY
from sim.scenarios import ARM_PUSH_N, BOX_PUSH_N, LOAD_800_AT

G = 9.81
K_A = 800.0  # [N/m] object stiffness of the spec (models/walkerx/controller.py), for expectations


@functools.cache
def outcome(name: str):
    """(scenario, Log, metrics) of one closed-loop run of `name` with the generated C."""
    if not DEFAULT_LIBRARY.exists():
        pytest.fail(f"{DEFAULT_LIBRARY} is missing: build the generated C controller with `make lib` (make test does)")
    scenario = scenarios.get(name)
    ctl = controllers.make("c", scenario)
    try:
        log = runner.run(scenario, ctl)
    finally:
        ctl.close()  # gives its OSQP workspaces back to the library's pool
    return scenario, log, metrics.compute(log, scenario)


def _slip_mm(log, t0: float, t1: float) -> float:
    """Largest box motion relative to the plates [mm] in [t0, t1), from its value at t0."""
    sel = (log.t >= t0) & (log.t < t1)
    rel = log.box_rel[sel]
    return float(np.linalg.norm(rel - rel[0], axis=1).max() * 1e3)


def test_constant_12n_slips_after_the_800g_load():
    scenario, log, m = outcome("constant-12n")
    # Held at 12 N through the 400 g phase ...
    assert _slip_mm(log, scenario.schedule.handover.end, LOAD_800_AT) < 1.0
    assert abs(m["internal_force_n"]["box_0.4kg"]["measured"] - 12.0) < 0.5
    # ... and the 800 g load makes it slip by more than 20 mm or drop.
    assert m["box_dropped"] or m["box_slip_mm"] > 20.0, m
    if m["box_dropped"]:
        assert m["box_dropped_at_s"] > LOAD_800_AT


def test_optimized_holds_1_4kg_and_the_squeeze_steps_up():
    _, _, m = outcome("optimized")
    assert not m["box_dropped"]
    assert m["box_slip_mm"] < 2.0, m["box_slip_mm"]
    f = {k: m["internal_force_n"][k]["measured"] for k in ("box_0.4kg", "box_1.2kg", "box_1.4kg")}
    assert f["box_0.4kg"] < f["box_1.2kg"] < f["box_1.4kg"], f
    # The friction QP (9) asks for the weight over 2 mu = 0.3 at each load (Fig. 3b).
    for key, mass in (("box_0.4kg", 0.4), ("box_1.2kg", 1.2), ("box_1.4kg", 1.4)):
        need = mass * G / (2 * 0.15)
        assert abs(f[key] - need) < 0.05 * need + 0.5, (key, f[key], need)
    assert m["qp_failures"] == 0


def test_push_arm_box_barely_moves_and_tau_l_hat_is_large():
    _, _, m = outcome("push-arm")
    assert not m["box_dropped"]
    assert m["box_disp_arm_push_mm"] < 3.0, m["box_disp_arm_push_mm"]
    # tau_l_hat follows the true arm torques (peak about 4.6 N m from the 20 N pulls).
    assert m["tau_l_applied_peak_nm"] > 0.1 * ARM_PUSH_N
    assert m["tau_l_hat_peak_nm"] > 0.8 * m["tau_l_applied_peak_nm"], m


def test_push_box_follows_and_tau_l_hat_stays_small():
    _, log, m = outcome("push-box")
    _, _, arm = outcome("push-arm")
    assert not m["box_dropped"]
    # Object admittance: the box moves with each push, about F / K_a = 6 mm.
    assert m["box_disp_box_push_mm"] > 0.5 * BOX_PUSH_N / K_A * 1e3, m["box_disp_box_push_mm"]
    assert m["box_slip_mm"] < 2.0  # it moves with the plates, not through them
    assert m["tau_l_hat_peak_box_push_nm"] < 0.1 * arm["tau_l_hat_peak_nm"], (m, arm["tau_l_hat_peak_nm"])


def _box_push_windows(scenario):
    return [p for p in scenario.schedule.pushes if p.kind == "box"]


def test_push_both_each_disturbance_gets_its_own_response():
    scenario, log, m = outcome("push-both")
    assert not m["box_dropped"]
    # The box follows every box push although an arm pull acts at the same time ...
    for push in _box_push_windows(scenario):
        axis = int(np.flatnonzero(push.wrench[:3])[0])
        sel = (log.t >= push.pulse.start) & (log.t < push.pulse.end)
        moved = (log.box_pos[sel, axis] - log.box_pos[sel][0, axis]) * np.sign(push.wrench[axis])
        assert moved.max() * 1e3 > 0.5 * BOX_PUSH_N / K_A * 1e3, push.label
    # ... and tau_l_hat answers the arm pulls alone: it tracks the true tau_l of the pulls,
    # the box pushes inside them do not leak into it.
    assert m["tau_l_hat_peak_nm"] > 0.8 * m["tau_l_applied_peak_nm"], m
    after = log.t >= scenario.schedule.handover.end + 0.5
    err = np.abs(log.tau_l_hat[after] - log.tau_l_true[after]).max()
    assert err < 0.2 * m["tau_l_applied_peak_nm"], err
    assert m["box_disp_arm_push_mm"] < 3.0, m["box_disp_arm_push_mm"]


def test_joint_limit_is_never_exceeded():
    _, log, m = outcome("joint-limit")
    assert m["q6_limit_rad"] == pytest.approx(0.8)
    assert m["q6_max_rad"] <= m["q6_limit_rad"] + 1e-3, m["q6_max_rad"]
    assert m["q_limit_violation_rad"] <= 1e-3
    assert not m["box_dropped"]


def test_joint_limit_push_drives_j6_onto_its_limit():
    # Fig. 7: the pull would carry left_j6 past 0.8 rad (its null-space motion alone, with the
    # scenario's K_j, settles beyond it); j6 reaches the limit and stays there through the hold.
    scenario, log, m = outcome("joint-limit")
    limit = m["q6_limit_rad"]
    assert m["q6_max_rad"] > limit - 0.01, m["q6_max_rad"]
    push = scenario.schedule.pushes[0].pulse
    hold = (log.t >= push.start + push.ramp) & (log.t < push.end - push.ramp)
    # The command sits on the limit (the HQP's bound) ...
    commanded = log.q_cmd[hold, metrics.limit_joint()[0]] > limit - 1e-4
    assert commanded.mean() > 0.9, f"left_j6 commanded at its limit {commanded.mean():.0%} of the hold"
    assert log.q_cmd[:, metrics.limit_joint()[0]].max() <= limit + 1e-9
    # ... and the measured joint follows it to within the servo's deflection under the pull.
    near = log.q[hold, metrics.limit_joint()[0]] > limit - 0.01
    assert near.mean() > 0.9, f"left_j6 within 0.01 rad of its limit {near.mean():.0%} of the hold"
