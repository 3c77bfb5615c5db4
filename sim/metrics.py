"""The metrics of one run, as a JSON-ready dict (keys, units and meaning in sim/README.md).

Ground truth comes from the plant (contacts, body poses, the applied disturbances); what the
controller reports (its internal force, target, tau_l_hat, QP failures) comes from its
commands. NaN (a quantity a backend does not report) and "not applicable" become null.
"""

from __future__ import annotations

import math

import numpy as np

from codegen.control.grasp_modes import MODE
from sim.runner import Log
from sim.scenarios import Scenario


def limit_joint() -> tuple[int, str]:
    """(index in controller order, name) of the joint the active robot's joint-limit scenario
    drives onto its upper limit (the q6_* metrics; WalkerX: left_j6, index 5)."""
    from sim import robot

    r = robot.active()
    name = r.joint_limit.joint if r.joint_limit is not None else r.joints[5]
    return r.joints.index(name), name


DROP_DISTANCE = 0.10  # [m] box centre this far from the plates' midpoint: no longer between them
CONTACT_LOST = 0.02  # [s] no contact on either pad this long: released
LOST_SLIP = 0.020  # [m] a total contact loss with this much slip is a drop, even if the plates catch it
STARTUP = 0.2  # [s] the observer's start-up transient: tau_l_hat's error is reported apart before this
SETTLE = 1.0  # [s] after a box push or a load step the box is still settling: not arm-caused motion
RETURN = 1.0  # [s] after a box push the box is back where it was (box_return_mm)
MU_SETTLE_BAND = 0.15  # the friction estimate has settled once it stays within 15 % of the true mu
LOAD_SETTLE = 0.5  # [s] the start of a load phase (its load's hand ramp) is left out of its mean squeeze
KEYS = (
    "scenario",
    "controller",
    "duration_s",
    "seed",
    "noise",
    "box_slip_mm",
    "box_slip_final_mm",
    "box_dropped",
    "box_dropped_at_s",
    "internal_force_n",
    "box_disp_arm_push_mm",
    "box_disp_box_push_mm",
    "tau_l_hat_peak_nm",
    "tau_l_applied_peak_nm",
    "tau_l_hat_peak_box_push_nm",
    "tau_l_hat_error_peak_nm",
    "tau_l_hat_error_startup_nm",
    "q6_max_rad",
    "q6_limit_rad",
    "q_limit_violation_rad",
    "servo_saturated_s",
    "qp_failures",
    "status_nonzero_ticks",
    "status_messages",
    "step_time_us",
    "box_offset_final_mm",
    "box_return_mm",
    "contact_lost_ms",
    "plate_gap_min_mm",
    "object_lost_true_t",
    "object_lost_detected_ms",
    "object_lost_reported_t",
    "squeeze_mean_n",
    "squeeze_need_ratio",
    "mu_true",
    "mu_estimate",
    "mu_estimate_error",
    "mu_estimate_settle_s",
    "squeeze_need_ratio_settled",
)


def _num(x) -> float | None:
    x = float(x)
    return None if math.isnan(x) or math.isinf(x) else x


def _mean(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return _num(np.mean(x)) if x.size else None


def _peak(x: np.ndarray) -> float | None:
    return _num(np.abs(x).max()) if x.size else None


def _windows(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges where mask is True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[0::2], edges[1::2]))


def _disp_mm(box_pos: np.ndarray, pushing: np.ndarray, other: np.ndarray) -> float | None:
    """Largest box displacement [mm] within each window of `pushing`, from the window's start,
    over the instants when `other` (the other kind of push) is not acting; None if none."""
    worst = None
    for a, b in _windows(pushing):
        sel = ~other[a:b]
        if sel.any():
            d = np.linalg.norm(box_pos[a:b][sel] - box_pos[a], axis=1).max() * 1e3
            worst = d if worst is None else max(worst, d)
    return None if worst is None else float(worst)


def loss(log: Log, release: float, held_from: float) -> tuple[float | None, float | None]:
    """(dropped_at, lost_at) [s] after the box's release at `release` [s]; (None, None) if it
    stayed in the grasp. Dropped when a plate has no pad in contact for CONTACT_LOST s, when the
    box centre is DROP_DISTANCE from where it sat between the plates at the release, or when no
    pad of either plate touches it and its slip since `held_from` exceeds LOST_SLIP (dropped: when
    both have happened); the earliest of these counts. Lost: the tick after the plates last both
    touched it, if they never do again by the end of the run; else the onset of that event
    (when the contact loss began, or when the box was DROP_DISTANCE out)."""
    t = log.t
    after = t >= release
    if not after.any():
        return None, None
    dt = t[1] - t[0] if t.size > 1 else 1e-3
    events = []  # (dropped index, lost index)
    one_lost = (log.grip_contacts.min(axis=1) == 0) & after
    need = max(1, int(round(CONTACT_LOST / dt)))
    events += [(a + need - 1, a) for a, b in _windows(one_lost) if b - a >= need]
    rel = np.linalg.norm(log.box_rel - log.box_rel[np.argmax(after)], axis=1)
    far = np.flatnonzero((rel > DROP_DISTANCE) & after)
    if far.size:
        events.append((far[0], far[0]))
    all_lost = np.flatnonzero((log.grip_contacts.max(axis=1) == 0) & after)
    k0 = int(np.argmax(t >= held_from)) if (t >= held_from).any() else int(np.argmax(after))
    slipped = np.flatnonzero(np.linalg.norm(log.box_rel[k0:] - log.box_rel[k0], axis=1) > LOST_SLIP) + k0
    if all_lost.size and slipped.size:
        events.append((max(all_lost[0], slipped[0]), all_lost[0]))
    if not events:
        return None, None
    drop, lost = min(events)
    # A box that went for good left the grasp when the plates last held it between them (before
    # that it may chatter on them for a while, sliding); one caught again, at the event's onset.
    both = np.flatnonzero((log.grip_contacts.min(axis=1) > 0) & after)
    last = both[-1] if both.size else int(np.argmax(after)) - 1
    if last < t.size - 1:
        lost = last + 1
    return float(t[drop]), float(t[lost])


def _disturbance_masks(log: Log, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """(box_settling, load_step) bool masks: a box push acts or ended less than SETTLE ago; a
    load is being set down or placed less than SETTLE ago."""
    t = log.t
    box_settling = log.box_push.copy()
    for _, b in _windows(log.box_push):
        box_settling[b : b + int(np.searchsorted(t[b:], t[b - 1] + SETTLE))] = True
    load_step = np.zeros(t.size, dtype=bool)
    for lp in scenario.schedule.loads:
        load_step |= (t >= lp.at) & (t < lp.at + lp.ramp + SETTLE)
    return box_settling, load_step


def _first_disturbance(scenario: Scenario) -> float:
    """When the first push or load begins [s] (the handover's end if none)."""
    s = scenario.schedule
    starts = [p.pulse.start for p in s.pushes] + [lp.at for lp in s.loads]
    return min(starts) if starts else s.handover.end


def _box_offset_mm(log: Log, scenario: Scenario) -> float | None:
    """|box position at the end - before the first disturbance| [mm], less the designed sag of
    the loads placed (their weight over the object admittance's K_a,z: the paper's (8) has no
    feed-forward of it)."""
    t = log.t
    before = np.flatnonzero(t < _first_disturbance(scenario))
    if not before.size:
        return None
    offset = log.box_pos[-1] - log.box_pos[before[-1]]
    if log.object_stiffness is not None:
        added = sum(log.load_masses.get(lp.load, 0.0) for lp in scenario.schedule.loads if lp.at <= t[-1])
        offset[2] += added * log.gravity / log.object_stiffness[2]
    return float(np.linalg.norm(offset) * 1e3)


def _box_return_mm(log: Log, scenario: Scenario) -> float | None:
    """The largest |box position RETURN after a box push ends - before it| [mm], over the box
    pushes followed by RETURN of quiet (no push or load placement; the run lasting). "Before" is
    the last quiet moment: before the first of the disturbances that came less than RETURN apart
    (push-box's come 0.3 s apart: the box is still on its way back from the one before). None if
    no push qualifies."""
    t, sched = log.t, scenario.schedule
    events = [(p.pulse.start, p.pulse.end) for p in sched.pushes] + [(lp.at, lp.at) for lp in sched.loads]
    dt = t[1] - t[0] if t.size > 1 else 1e-3
    worst = None
    for push in (p for p in sched.pushes if p.kind == "box"):
        end = push.pulse.end
        if any(end < s <= end + RETURN for s, _ in events) or end + RETURN > t[-1] + 1.5 * dt:
            continue  # another disturbance too soon, or the run ends first (scenarios end RETURN after)
        start = push.pulse.start
        while True:  # back to the last quiet moment
            earlier = [s for s, e in events if s < start and e > start - RETURN]
            if not earlier:
                break
            start = min(earlier)
        if start <= t[0]:
            continue
        before, after = np.searchsorted(t, start) - 1, min(np.searchsorted(t, end + RETURN), t.size - 1)
        d = float(np.linalg.norm(log.box_pos[after] - log.box_pos[before]) * 1e3)
        worst = d if worst is None else max(worst, d)
    return worst


def _load_phases(scenario: Scenario, end: float) -> list[tuple[float, float]]:
    """[start, end) of each load phase (the phases named box_*), or the whole hold if none."""
    phases = [(p.start, p.end) for p in scenario.phases if p.name.startswith("box_")]
    return phases or [(scenario.schedule.handover.end, end)]


def compute(log: Log, scenario: Scenario) -> dict:
    """All metrics of one run (see sim/README.md); a run through the grasp lifecycle (operator
    requests) adds sim/pick_place_metrics.py's, and its slip and drop are the carry's."""
    m = _compute(log, scenario)
    if scenario.operator:
        from sim import pick_place_metrics, robot

        m.update(pick_place_metrics.compute(log, scenario, robot.active().box_size[1] / 2))
        slips = [v for v in (m["lift_slip_mm"], m["hold_slip_mm"]) if v is not None]
        m["box_slip_mm"], m["box_slip_final_mm"] = (max(slips) if slips else None), None
        m["box_dropped_at_s"] = None
    return m


def _compute(log: Log, scenario: Scenario) -> dict:
    t = log.t
    held = t >= scenario.schedule.handover.end
    if held.any():
        k0 = int(np.argmax(held))
        slip = np.linalg.norm(log.box_rel[k0:] - log.box_rel[k0], axis=1) * 1e3
        box_slip, box_slip_final = float(slip.max()), float(slip[-1])
    else:
        box_slip = box_slip_final = None
    drop, lost = loss(log, scenario.schedule.handover.release, scenario.schedule.handover.end)

    phases = {}
    for ph in scenario.phases:
        sel = (t >= ph.start) & (t < ph.end)
        if not sel.any():
            continue
        # The settled part of the phase: its second half.
        idx = np.flatnonzero(sel)
        late = idx[len(idx) // 2 :]
        phases[ph.name] = {
            "measured": _mean(log.grip_force[late].mean(axis=1)),
            "controller": _mean(log.internal_force[late]),
            "target": _mean(log.internal_force_target[late]),
        }

    box_only = log.box_push & ~log.arm_push
    box_settling, load_step = _disturbance_masks(log, scenario)
    startup = t < STARTUP
    after_release = t >= scenario.schedule.handover.release
    dt_ms = (t[1] - t[0] if t.size > 1 else 1e-3) * 1e3
    reported = _reported(log)
    squeeze = log.grip_force.mean(axis=1)
    squeeze_means, need_ratios, starts = [], [], []
    for a, b in _load_phases(scenario, float(t[-1]) if t.size else 0.0):
        sel = (t >= min(a + LOAD_SETTLE, b)) & (t < b)
        if sel.any():
            squeeze_means.append(_mean(squeeze[sel]))
            need = _squeeze_needed(log, scenario, a)
            need_ratios.append(squeeze_means[-1] / need if need and squeeze_means[-1] is not None else None)
            starts.append(a)
    lo, hi = log.q_limits[:, 0], log.q_limits[:, 1]
    j6 = limit_joint()[0]
    violation = np.maximum(log.q - hi, lo - log.q).max() if t.size else 0.0
    step_us = log.step_time * 1e6
    dt = t[1] - t[0] if t.size > 1 else 1e-3
    return {
        "scenario": log.scenario,
        "controller": log.controller,
        "duration_s": float(t[-1] + dt) if t.size else 0.0,
        "seed": log.seed,
        "noise": log.noisy,
        "box_slip_mm": box_slip,
        "box_slip_final_mm": box_slip_final,
        "box_dropped": drop is not None,
        "box_dropped_at_s": drop,
        "internal_force_n": phases,
        "box_disp_arm_push_mm": _disp_mm(log.box_pos, log.arm_push, box_settling | load_step),
        "box_disp_box_push_mm": _disp_mm(log.box_pos, log.box_push, log.arm_push | load_step),
        "tau_l_hat_peak_nm": _peak(log.tau_l_hat),
        "tau_l_applied_peak_nm": _peak(log.tau_l_true),
        "tau_l_hat_peak_box_push_nm": _peak(log.tau_l_hat[box_only]) if box_only.any() else None,
        "tau_l_hat_error_peak_nm": _peak((log.tau_l_hat - log.tau_l_true)[~startup]),
        "tau_l_hat_error_startup_nm": _peak((log.tau_l_hat - log.tau_l_true)[startup]),
        "q6_max_rad": float(log.q[:, j6].max()),
        "q6_limit_rad": float(hi[j6]),
        "q_limit_violation_rad": float(max(violation, 0.0)),
        "servo_saturated_s": float(log.saturated.sum() * dt),
        "qp_failures": int(log.qp_failures.sum()),
        "status_nonzero_ticks": int((log.status != 0).sum()),
        "status_messages": log.status_messages[:20],
        "step_time_us": {
            "median": float(np.median(step_us)),
            "p99": float(np.percentile(step_us, 99)),
            "max": float(step_us.max()),
        },
        "box_offset_final_mm": _box_offset_mm(log, scenario),
        "box_return_mm": _box_return_mm(log, scenario),
        "contact_lost_ms": float(((log.grip_contacts.min(axis=1) == 0) & after_release).sum() * dt_ms),
        "plate_gap_min_mm": float(log.plate_gap.min() * 1e3) if t.size else None,
        "object_lost_true_t": lost,
        "object_lost_detected_ms": _detection_ms(t, reported, lost),
        "object_lost_reported_t": float(t[reported[0]]) if reported.size else None,
        "squeeze_mean_n": squeeze_means,
        "squeeze_need_ratio": need_ratios,
        **_friction_estimate(log, scenario, list(zip(starts, need_ratios))),
    }


def _squeeze_needed(log: Log, scenario: Scenario, start: float) -> float | None:
    """m g / (2 mu) [N] of the load phase starting at `start`: the squeeze the true friction needs
    for the box and the loads set down by then (None without the scene's mu or masses)."""
    if not log.true_mu or log.box_mass is None:
        return None
    mass = log.box_mass + sum(log.load_masses.get(p.load, 0.0) for p in scenario.schedule.loads if p.at <= start + 1e-9)
    return mass * log.gravity / (2 * log.true_mu)


def _friction_estimate(log: Log, scenario: Scenario, phase_ratios: list) -> dict:
    """The controller's friction estimate against the scene's: at the end, its relative error, the
    time from the grasp (the hand-over's release, or the first tick in CLAMP from open hands)
    after which it stays within MU_SETTLE_BAND of the true value (None: not by the end), and the
    largest squeeze_need_ratio of the load phases that start after that."""
    mu_true, est = log.true_mu, log.arrays.get("mu_estimate")
    out = {"mu_true": mu_true, "mu_estimate": None, "mu_estimate_error": None, "mu_estimate_settle_s": None,
           "squeeze_need_ratio_settled": None}  # fmt: skip
    if est is None or not np.isfinite(est).any():
        return out
    k_end = int(np.flatnonzero(np.isfinite(est))[-1])
    out["mu_estimate"] = float(est[k_end])
    if not mu_true:
        return out
    out["mu_estimate_error"] = float(est[k_end] / mu_true - 1.0)
    if scenario.operator:
        clamped = np.flatnonzero(log.mode == MODE["CLAMP"])
        if not clamped.size:
            return out
        t_grasp = float(log.t[clamped[0]])
    else:
        t_grasp = scenario.schedule.handover.release
    outside = np.flatnonzero(~(np.abs(est / mu_true - 1.0) <= MU_SETTLE_BAND))
    if outside.size and outside[-1] == est.size - 1:
        return out
    t_in = float(log.t[outside[-1] + 1]) if outside.size else float(log.t[0])
    out["mu_estimate_settle_s"] = max(0.0, t_in - t_grasp)
    after = [r for a, r in phase_ratios if a >= t_in - 1e-9 and r is not None]
    out["squeeze_need_ratio_settled"] = max(after) if after else None
    return out


def _reported(log: Log) -> np.ndarray:
    """Tick indices where the controller reports the object lost (status OBJECT_LOST); none if
    the controller has no such status."""
    from codegen.control.status import STATUS

    code = STATUS.get("OBJECT_LOST")
    return np.flatnonzero(log.status == code) if code is not None else np.zeros(0, dtype=int)


def _detection_ms(t: np.ndarray, reported: np.ndarray, lost: float | None) -> float | None:
    """Delay [ms] from the true loss to the controller's first report of it (a report up to
    CONTACT_LOST before the loss counts, as 0 or less); None if it never reports it."""
    if lost is None:
        return None
    after = reported[t[reported] >= lost - CONTACT_LOST]
    return float((t[after[0]] - lost) * 1e3) if after.size else None


def summary(metrics: dict) -> str:
    """A few human-readable lines of the metrics."""

    def f(x, fmt, unit=""):
        return "n/a" if x is None else format(x, fmt) + unit

    lines = [
        f"{metrics['scenario']} with {metrics['controller']}: {metrics['duration_s']:.3f} s simulated",
        f"  box slip {f(metrics['box_slip_mm'], '.2f')} mm (final {f(metrics['box_slip_final_mm'], '.2f')} mm),"
        f" dropped {metrics['box_dropped']}"
        + (f" at {metrics['box_dropped_at_s']:.3f} s" if metrics["box_dropped"] else ""),
    ]
    for name, v in metrics["internal_force_n"].items():
        lines.append(
            f"  internal force [{name}]: measured {f(v['measured'], '.2f', ' N')},"
            f" controller {f(v['controller'], '.2f', ' N')}, target {f(v['target'], '.2f', ' N')}"
        )
    lines += [
        f"  box displacement: arm pushes {f(metrics['box_disp_arm_push_mm'], '.2f', ' mm')},"
        f" box pushes {f(metrics['box_disp_box_push_mm'], '.2f', ' mm')}",
        f"  tau_l_hat peak {f(metrics['tau_l_hat_peak_nm'], '.3f', ' N m')}"
        f" (applied {f(metrics['tau_l_applied_peak_nm'], '.3f', ' N m')})",
        f"  {limit_joint()[1]} max {metrics['q6_max_rad']:.4f} rad (limit {metrics['q6_limit_rad']:.4f} rad),"
        f" limit violation {metrics['q_limit_violation_rad']:.2e} rad",
        f"  servo saturated {metrics['servo_saturated_s']:.3f} s, QP failures {metrics['qp_failures']},"
        f" status != 0 in {metrics['status_nonzero_ticks']} ticks",
        "  controller step [us]: median {median:.1f}, p99 {p99:.1f}, max {max:.1f}".format(**metrics["step_time_us"]),
    ]
    if metrics.get("mu_estimate") is not None:
        lines.append(
            f"  friction estimate {metrics['mu_estimate']:.3f} (true {f(metrics['mu_true'], '.3f')}), settled"
            f" {f(metrics['mu_estimate_settle_s'], '.2f', ' s')} after the grasp; squeeze per load phase "
            + ", ".join(f"{v:.1f}" for v in metrics["squeeze_mean_n"] if v is not None)
            + " N"
        )
    if "grasp_time_s" in metrics:  # the grasp lifecycle's
        lines += [
            f"  grasp {f(metrics['grasp_time_s'], '.2f', ' s')} after GRASP, contact peak"
            f" {f(metrics['contact_peak_ratio'], '.2f', 'x')} the target;"
            f" lift slip {f(metrics['lift_slip_mm'], '.2f', ' mm')},"
            f" hold slip {f(metrics['hold_slip_mm'], '.2f', ' mm')}",
            f"  placed {f(metrics['place_error_mm'], '.2f', ' mm')} from where it was picked; release clearance"
            f" {f(metrics['release_clearance_mm'], '.1f', ' mm')}; mode failures {metrics['mode_failures']};"
            " modes " + " > ".join(name for _, name in metrics["modes"]),
        ]
    return "\n".join(lines)
