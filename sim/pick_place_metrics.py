"""The metrics of a run through the grasp lifecycle (a scenario with operator requests: pick-place),
added to sim/metrics.py's (keys and meaning in sim/README.md). Times come from the operator's
requests; the ground truth from the plant (pad normal forces, contacts, the box's pose).

    contact_peak_ratio   peak pad normal force (either plate) from GRASP to LIFT / the squeeze
                         target when the grasp was established
    grasp_time_s         GRASP to the grasp established: the controller in CLAMP (CLOSE's ramp
                         is over) and both pads' normal forces within GRASP_BAND of the target
    lift_slip_mm         the box's largest motion relative to the plates while LIFT runs
    hold_slip_mm         the same from the lift's end to PLACE
    place_error_mm       |the box's position at the end - at LIFT| (where it was picked from)
    release_clearance_mm at the end, the nearest plate's contact face to the box face; 0 while a
                         pad still touches the box
    box_dropped          the plates lost the box between LIFT and the end of PLACE, or the
                         controller reported it lost
    mode_failures        ticks with a failure status: the controller's status, or a refused
                         request or a mode event that stopped a mode (grasp_modes.MODE_STATUS)
    modes                [[t, mode name], ...] each mode the controller entered
"""

from __future__ import annotations

import numpy as np

from codegen.control.grasp_modes import MODE, MODE_STATUS_CODE, MODES
from sim.metrics import CONTACT_LOST, _windows  # the hand-over's drop rule: a plate off this long
from sim.runner import Log
from sim.scenarios import Scenario

GRASP_BAND = 0.05  # the grasp is established with the squeeze within 5 % of its target
FAILED_MODE_STATUS = ("REFUSED", "REFUSED_LOADED", "REFUSED_TOO_FAR", "NO_CONTACT", "NOT_REACHED", "LOST", "NOT_PLACED")
KEYS = (
    "contact_peak_ratio",
    "grasp_time_s",
    "lift_slip_mm",
    "hold_slip_mm",
    "place_error_mm",
    "release_clearance_mm",
    "box_dropped",
    "mode_failures",
    "modes",
)


def _request_time(scenario: Scenario, name: str) -> float | None:
    times = [r.at for r in scenario.operator if r.request == name]
    return times[0] if times else None


def _index(t: np.ndarray, at: float | None) -> int | None:
    return None if at is None or at > t[-1] else int(np.searchsorted(t, at - 1e-9))


def _slip_mm(log: Log, a: int, b: int) -> float | None:
    if b <= a:
        return None
    return float(np.linalg.norm(log.box_rel[a:b] - log.box_rel[a], axis=1).max() * 1e3)


def _mode_end(log: Log, k: int, mode: str) -> int:
    """The first tick at or after k (once the mode has started) where the controller has left `mode`."""
    inside = np.flatnonzero(log.mode[k:] == MODE[mode])
    if not inside.size:
        return k
    after = np.flatnonzero(log.mode[k + inside[0] :] != MODE[mode])
    return k + inside[0] + (after[0] if after.size else len(log.t) - k - inside[0])


def compute(log: Log, scenario: Scenario, box_half_width: float) -> dict:
    """The pick-place metrics of `log`; box_half_width [m]: the box face's distance from its centre
    along the squeeze axis (world y)."""
    t, n = log.t, len(log.t)
    k_grasp, k_lift = _index(t, _request_time(scenario, "GRASP")), _index(t, _request_time(scenario, "LIFT"))
    k_place, k_release = _index(t, _request_time(scenario, "PLACE")), _index(t, _request_time(scenario, "RELEASE"))
    out = dict.fromkeys(KEYS)
    target, grip = log.internal_force_target, log.grip_force
    if k_grasp is not None:
        end = k_lift if k_lift is not None else n
        squeezing = (log.mode[k_grasp:end] == MODE["CLAMP"]) & (target[k_grasp:end] > 0)
        within = np.abs(grip[k_grasp:end] - target[k_grasp:end, None]).max(axis=1) <= GRASP_BAND * target[k_grasp:end]
        done = np.flatnonzero(squeezing & within)
        if done.size:
            k_done = k_grasp + int(done[0])
            out["grasp_time_s"] = float(t[k_done] - t[k_grasp])
            out["contact_peak_ratio"] = float(grip[k_grasp:end].max() / target[k_done])
    if k_lift is not None:
        k_lifted = _mode_end(log, k_lift, "LIFT")
        out["lift_slip_mm"] = _slip_mm(log, k_lift, k_lifted + 1)
        out["hold_slip_mm"] = _slip_mm(log, k_lifted, k_place if k_place is not None else n)
        out["place_error_mm"] = float(np.linalg.norm(log.box_pos[-1] - log.box_pos[k_lift]) * 1e3)
        carried_end = _mode_end(log, k_place, "PLACE") if k_place is not None else n
        one_off = log.grip_contacts[k_lift:carried_end].min(axis=1) == 0
        need = max(1, int(round(CONTACT_LOST / (t[1] - t[0]))))
        out["box_dropped"] = any(b - a >= need for a, b in _windows(one_off))
    from codegen.control.status import STATUS

    out["box_dropped"] = bool(out["box_dropped"]) or bool(np.any(log.status == STATUS["OBJECT_LOST"]))
    if k_release is not None:
        left, right = log.contact_pos[-1, 0], log.contact_pos[-1, 1]
        box = log.box_pos[-1]
        gaps = (left[1] - box[1] - box_half_width, box[1] - right[1] - box_half_width)
        touching = log.grip_contacts[-1].max() > 0
        out["release_clearance_mm"] = 0.0 if touching else float(min(gaps) * 1e3)
    failed = np.isin(log.mode_status, [MODE_STATUS_CODE[s] for s in FAILED_MODE_STATUS])
    out["mode_failures"] = int(((log.status != 0) | failed).sum())
    changes = np.flatnonzero(np.diff(log.mode) != 0) + 1
    out["modes"] = [[float(t[k]), MODES[log.mode[k]]] for k in np.r_[0, changes] if log.mode[k] >= 0]
    return out
