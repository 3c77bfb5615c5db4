"""sim/metrics.py: slip, drop, per-phase forces and push displacements from a Log."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from sim import metrics, pick_place_metrics, scenarios
from sim.runner import Log

README = Path(__file__).resolve().parent.parent / "sim" / "README.md"


def _log(scenario, n=9000, dt=0.001) -> Log:
    t = np.arange(n) * dt
    z = lambda *shape: np.zeros((n, *shape))  # noqa: E731
    A = {
        "t": t,
        "q": z(14),
        "q_meas": z(14),
        "dq_meas": z(14),
        "tau_meas": z(14),
        "wrench": z(2, 6),
        "q_cmd": z(14),
        "internal_force_target": np.full(n, 20.0),
        "internal_force": np.full(n, 19.0),
        "tau_l_hat": z(14),
        "tau_l_true": z(14),
        "status": np.zeros(n, dtype=int),
        "qp_failures": np.zeros(n, dtype=int),
        "step_time": np.full(n, 10e-6),
        "box_pos": z(3),
        "box_rel": z(3),
        "grip_force": np.full((n, 2), 21.0),
        "grip_contacts": np.ones((n, 2), dtype=int),
        "load_pos": z(2, 3),
        "box_push": np.zeros(n, dtype=bool),
        "arm_push": np.zeros(n, dtype=bool),
        "saturated": np.zeros(n, dtype=bool),
        "plate_gap": np.full(n, 0.28),
        "q_servo": z(14),
    }
    limits = np.tile([-1.0, 1.0], (14, 1))
    limits[5] = [-0.8, 0.8]
    return Log(scenario.name, "synthetic", 0, False, limits, A)


def test_slip_is_relative_motion_after_the_handover():
    s = scenarios.get("optimized")
    log = _log(s)
    log.box_rel[:1500, 2] = -0.003  # before the box hangs on the grip alone: not slip
    log.box_rel[1500:, 2] = -0.003
    log.box_rel[5000:, 2] = -0.003 - np.linspace(0, 0.004, 4000)  # then 4 mm down
    log.box_pos[:] = 1.0  # world motion that the plates share is not slip
    m = metrics.compute(log, s)
    assert m["box_slip_mm"] == pytest.approx(4.0, rel=1e-3)
    assert m["box_slip_final_mm"] == pytest.approx(4.0, rel=1e-3)
    assert m["box_dropped"] is False and m["box_dropped_at_s"] is None


def test_drop_by_contact_loss_or_distance():
    s = scenarios.get("constant-12n")
    log = _log(s)
    log.grip_contacts[4000:4010, 0] = 0  # 10 ms without contact: still held
    assert metrics.compute(log, s)["box_dropped"] is False
    log.grip_contacts[5000:5100, 1] = 0  # 100 ms: gone
    m = metrics.compute(log, s)
    assert m["box_dropped"] is True and m["box_dropped_at_s"] == pytest.approx(5.019)
    log = _log(s)
    log.box_rel[3000:, 2] = -np.minimum(np.arange(6000) * 1e-3, 0.2)  # slides out, touching all the way
    m = metrics.compute(log, s)
    assert m["box_dropped_at_s"] == pytest.approx(3.101) and m["object_lost_true_t"] == pytest.approx(3.101)


def test_phases_pushes_torques_and_limits():
    s = scenarios.get("push-both")
    log = _log(s, n=8500)
    log.grip_force[:, :] = [30.0, 32.0]
    log.arm_push[2000:3000] = True
    log.box_push[2500:2800] = True
    log.box_pos[2000:3000, 0] = np.linspace(0, 0.010, 1000)  # 10 mm over the arm push, 5 mm before the box push
    log.tau_l_true[2000:3000, 2] = 3.0
    log.tau_l_hat[2000:3000, 2] = 2.5
    log.box_push[5000:5300] = True  # a box push alone
    log.box_pos[5000:5300, 2] = np.linspace(0, -0.003, 300)
    log.box_pos[5300:, 2] = -0.003
    log.tau_l_hat[5100, 9] = -0.4
    log.q[:, 5] = 0.5
    log.q[4000, 5] = 0.81
    log.q[4000, 0] = -1.05
    log.qp_failures[10] = 2
    log.step_time[:] = np.linspace(1e-6, 100e-6, log.t.size)
    m = metrics.compute(log, s)
    assert m["internal_force_n"]["settle"] == {"measured": 31.0, "controller": 19.0, "target": 20.0}
    assert m["box_disp_arm_push_mm"] == pytest.approx(5.0, abs=0.02)  # the box push and its settling left out
    assert m["box_disp_box_push_mm"] == pytest.approx(3.0, abs=0.02)  # the first box push is never alone
    assert m["tau_l_hat_peak_nm"] == 2.5 and m["tau_l_applied_peak_nm"] == 3.0
    assert m["tau_l_hat_peak_box_push_nm"] == 0.4 and m["tau_l_hat_error_peak_nm"] == 0.5
    assert m["tau_l_hat_error_startup_nm"] == 0.0
    assert m["q6_max_rad"] == 0.81 and m["q6_limit_rad"] == 0.8
    assert m["q_limit_violation_rad"] == pytest.approx(0.05)
    assert m["qp_failures"] == 2
    assert m["step_time_us"]["max"] == pytest.approx(100.0) and m["step_time_us"]["median"] == pytest.approx(50.5)


def test_no_target_is_null_and_json_is_strict():
    s = scenarios.get("optimized")
    log = _log(s)
    log.internal_force_target[:] = math.nan
    m = metrics.compute(log, s)
    assert m["internal_force_n"]["box_1.4kg"]["target"] is None
    assert m["box_disp_arm_push_mm"] is None and m["tau_l_hat_peak_box_push_nm"] is None
    json.dumps(m, allow_nan=False)
    assert "box slip" in metrics.summary(m)


def test_keys_are_the_documented_ones():
    m = metrics.compute(_log(scenarios.get("push-arm"), n=3000), scenarios.get("push-arm"))
    assert tuple(m) == metrics.KEYS
    table = README.read_text().split("## Metrics")[1].split("\n## ")[0]
    documented = set()
    for row in table.splitlines():
        if row.startswith("| `"):
            documented |= set(re.findall(r"`([a-z0-9_]+)`", row.split("|")[1]))
    assert documented == set(metrics.KEYS) | set(pick_place_metrics.KEYS)
    for key in (
        "box_slip_mm",
        "box_dropped",
        "internal_force_n",
        "box_disp_arm_push_mm",
        "tau_l_hat_peak_nm",
        "tau_l_applied_peak_nm",
        "q6_max_rad",
        "q6_limit_rad",
        "qp_failures",
        "step_time_us",
    ):
        assert key in m
    assert set(m["step_time_us"]) == {"median", "p99", "max"}


def test_tau_l_hat_error_leaves_the_startup_transient_apart():
    s = scenarios.get("push-arm")
    log = _log(s)
    log.tau_l_hat[15, 3] = 0.834  # the observer's start-up
    log.tau_l_hat[4000, 3] = 0.3
    m = metrics.compute(log, s)
    assert m["tau_l_hat_error_startup_nm"] == 0.834 and m["tau_l_hat_error_peak_nm"] == 0.3


def test_arm_push_displacement_ignores_the_box_returning_from_its_own_push_and_load_steps():
    s = scenarios.get("optimized")  # loads at 3 s and 6 s
    log = _log(s)
    log.arm_push[2500:8000] = True
    log.box_push[2600:2900] = True
    log.box_pos[2600:2900, 2] = 0.006  # the box push moves it 6 mm
    log.box_pos[2900:3300, 2] = np.linspace(0.006, 0.0, 400)  # and it returns after the push
    log.box_pos[3300:, 2] = -0.012  # the load's sag
    log.box_pos[7000:8000, 1] = 0.002  # 2 mm caused by the arm pull alone
    m = metrics.compute(log, s)
    assert m["box_disp_arm_push_mm"] == pytest.approx(math.hypot(2.0, 12.0), abs=1e-6)
    log.box_pos[7000:8000, 1] = 0.0
    assert metrics.compute(log, s)["box_disp_arm_push_mm"] == pytest.approx(12.0, abs=1e-6)  # the sag after the step


def test_final_offset_removes_the_designed_sag_of_the_loads():
    s = scenarios.get("optimized")
    log = _log(s)
    log.object_stiffness = (800.0, 800.0, 800.0, 40.0, 40.0, 40.0)
    log.load_masses = {"load_800g": 0.8, "load_200g": 0.2}
    sag = 1.0 * 9.81 / 800.0
    log.box_pos[3000:, 2] = -sag  # exactly the designed sag: no offset
    assert metrics.compute(log, s)["box_offset_final_mm"] == pytest.approx(0.0, abs=1e-9)
    log.box_pos[-1] = [0.003, 0.0, -sag - 0.004]  # 3 mm aside, 4 mm lower than designed
    assert metrics.compute(log, s)["box_offset_final_mm"] == pytest.approx(5.0)
    log.object_stiffness = None  # a backend without an object admittance: nothing removed
    assert metrics.compute(log, s)["box_offset_final_mm"] == pytest.approx(math.hypot(3.0, 4.0 + sag * 1e3))


def test_box_return_is_judged_after_the_pushes_followed_by_a_quiet_second():
    s = scenarios.get("push-box")  # six pushes 0.3 s apart: only the last is followed by 1 s of quiet
    log = _log(s, n=int(round(s.duration * 1000)))
    last = s.schedule.pushes[-1].pulse
    k = lambda t: int(round(t * 1000))  # noqa: E731
    log.box_pos[k(last.start) - 100 : k(last.start), 0] = 0.004  # still on its way back from the one before
    log.box_pos[k(last.start) : k(last.end), 1] = 0.010
    log.box_pos[k(last.end) :, 1] = 0.0015  # 1.5 mm from where it was before the pushes
    assert metrics.compute(log, s)["box_return_mm"] == pytest.approx(1.5)  # judged from the last quiet moment
    assert metrics.compute(log, scenarios.get("optimized"))["box_return_mm"] is None  # no box push


def test_contact_loss_gap_and_squeeze_per_load_phase():
    s = scenarios.get("optimized")
    log = _log(s)
    log.grip_contacts[500:600, 0] = 0  # before the release: not counted
    log.grip_contacts[4000:4012, 1] = 0  # 12 ms without the right plate: counted, no drop
    log.plate_gap[:] = 0.28
    log.plate_gap[4005] = 0.2712
    log.grip_force[:3000] = 13.0
    log.grip_force[3000:3500] = 20.0  # the load's ramp: left out of the mean
    log.grip_force[3500:6000] = 39.0
    log.grip_force[6000:] = 46.0
    m = metrics.compute(log, s)
    assert m["contact_lost_ms"] == pytest.approx(12.0) and m["box_dropped"] is False
    assert m["plate_gap_min_mm"] == pytest.approx(271.2)
    assert m["squeeze_mean_n"] == pytest.approx([13.0, 39.0, 46.0])
    assert m["object_lost_true_t"] is None and m["object_lost_detected_ms"] is None


def test_a_total_contact_loss_with_slip_is_a_drop_and_its_onset_the_true_loss():
    s = scenarios.get("push-both")
    log = _log(s, n=8500)
    log.grip_contacts[4000:4005] = 0  # 5 ms with no pad touching either plate
    log.box_rel[4000:, 2] = -np.minimum(np.arange(4500) * 1e-4, 0.027)  # 27 mm of slip, then caught
    m = metrics.compute(log, s)
    assert m["box_dropped"] is True and m["object_lost_true_t"] == pytest.approx(4.0)
    assert m["box_dropped_at_s"] == pytest.approx(4.201)  # when the slip passed 20 mm
    log.box_rel[4000:, 2] = -np.minimum(np.arange(4500) * 1e-4, 0.015)  # 15 mm: held
    assert metrics.compute(log, s)["box_dropped"] is False


def test_detection_delay_counts_from_the_true_loss(monkeypatch):
    from codegen.control import status

    s = scenarios.get("optimized")
    log = _log(s)
    log.grip_contacts[5000:, :] = 0  # lost for good at 5 s
    assert metrics.compute(log, s)["object_lost_detected_ms"] is None  # never reported
    monkeypatch.setitem(status.STATUS, "OBJECT_LOST", 99)
    log.status[5030:] = 99
    m = metrics.compute(log, s)
    assert m["object_lost_true_t"] == pytest.approx(5.0) and m["object_lost_detected_ms"] == pytest.approx(30.0)
    assert m["object_lost_reported_t"] == pytest.approx(5.03)
    log.status[2000:2001] = 99  # a false alarm long before: visible, not a detection
    m = metrics.compute(log, s)
    assert m["object_lost_reported_t"] == pytest.approx(2.0) and m["object_lost_detected_ms"] == pytest.approx(30.0)
