"""The metrics of one run, as a JSON-ready dict (keys, units and meaning in sim/README.md).

Ground truth comes from the plant (contacts, body poses, the applied disturbances); what the
controller reports (its internal force, target, tau_l_hat, QP failures) comes from its
commands. NaN (a quantity a backend does not report) and "not applicable" become null.
"""

from __future__ import annotations

import math

import numpy as np

from sim.runner import Log
from sim.scenarios import Scenario

J6 = 5  # left_j6 in controller order
DROP_DISTANCE = 0.10  # [m] box centre this far from the plates' midpoint: no longer between them
CONTACT_LOST = 0.02  # [s] no contact on either pad this long: released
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
    "q6_max_rad",
    "q6_limit_rad",
    "q_limit_violation_rad",
    "servo_saturated_s",
    "qp_failures",
    "status_nonzero_ticks",
    "status_messages",
    "step_time_us",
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


def dropped_at(log: Log, release: float) -> float | None:
    """Time [s] the box left the plates after its release at `release` [s] (None: it never
    did): no contact on either pad for CONTACT_LOST s, or its centre DROP_DISTANCE from where it
    sat between the plates at the release."""
    after = log.t >= release
    lost = (log.grip_contacts.min(axis=1) == 0) & after
    far = (np.linalg.norm(log.box_rel - log.box_rel[np.argmax(after)], axis=1) > DROP_DISTANCE) & after
    dt = log.t[1] - log.t[0] if log.t.size > 1 else 1e-3
    need = max(1, int(round(CONTACT_LOST / dt)))
    for a, b in _windows(lost):
        if b - a >= need:
            far[a + need - 1] = True
    idx = np.flatnonzero(far)
    return float(log.t[idx[0]]) if idx.size else None


def compute(log: Log, scenario: Scenario) -> dict:
    """All metrics of one run (see sim/README.md)."""
    t = log.t
    held = t >= scenario.schedule.handover.end
    if held.any():
        k0 = int(np.argmax(held))
        slip = np.linalg.norm(log.box_rel[k0:] - log.box_rel[k0], axis=1) * 1e3
        box_slip, box_slip_final = float(slip.max()), float(slip[-1])
    else:
        box_slip = box_slip_final = None
    drop = dropped_at(log, scenario.schedule.handover.release)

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
    lo, hi = log.q_limits[:, 0], log.q_limits[:, 1]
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
        "box_disp_arm_push_mm": _disp_mm(log.box_pos, log.arm_push, log.box_push),
        "box_disp_box_push_mm": _disp_mm(log.box_pos, log.box_push, log.arm_push),
        "tau_l_hat_peak_nm": _peak(log.tau_l_hat),
        "tau_l_applied_peak_nm": _peak(log.tau_l_true),
        "tau_l_hat_peak_box_push_nm": _peak(log.tau_l_hat[box_only]) if box_only.any() else None,
        "tau_l_hat_error_peak_nm": _peak(log.tau_l_hat - log.tau_l_true),
        "q6_max_rad": float(log.q[:, J6].max()),
        "q6_limit_rad": float(hi[J6]),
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
    }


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
        f"  left_j6 max {metrics['q6_max_rad']:.4f} rad (limit {metrics['q6_limit_rad']:.4f} rad),"
        f" limit violation {metrics['q_limit_violation_rad']:.2e} rad",
        f"  servo saturated {metrics['servo_saturated_s']:.3f} s, QP failures {metrics['qp_failures']},"
        f" status != 0 in {metrics['status_nonzero_ticks']} ticks",
        "  controller step [us]: median {median:.1f}, p99 {p99:.1f}, max {max:.1f}".format(**metrics["step_time_us"]),
    ]
    return "\n".join(lines)
