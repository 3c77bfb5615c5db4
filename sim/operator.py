"""The operator's side of the grasp lifecycle: requests on a time line (GRASP with its pre-grasp
poses, LIFT and PLACE with their offsets, RELEASE, STOP; codegen/control/grasp_modes.py), and the
active robot's poses a scenario asks for (the open start, the pre-grasp poses, from the box's
pose on the table as the operator sees it).

A request goes into the controller's input for one tick and is taken back the next (the
controller acts on a request code when it changes to nonzero).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from codegen.control.grasp_modes import REQUEST, REQUESTS


@dataclass(frozen=True)
class OperatorRequest:
    """At `at` [s] the operator asks for `request` (a name of grasp_modes.REQUESTS but NONE).
    pregrasp: GRASP's ((6,), (6,)) left and right contact poses [x, y, z, rotation vector] in the
    robot's base frame [m], [rad]; move_offset: LIFT's / PLACE's (3,) object displacement [m]."""

    at: float
    request: str
    pregrasp: tuple | None = None
    move_offset: tuple | None = None

    def __post_init__(self):
        if self.request not in REQUESTS[1:]:
            raise ValueError(f"OperatorRequest.request: {self.request!r}, allowed {', '.join(REQUESTS[1:])}")
        if self.request == "GRASP" and self.pregrasp is None:
            raise ValueError("OperatorRequest: GRASP needs its pre-grasp poses")
        if self.request in ("LIFT", "PLACE") and self.move_offset is None:
            raise ValueError(f"OperatorRequest: {self.request} needs its move_offset")

    @property
    def code(self) -> int:
        return REQUEST[self.request]


@dataclass(frozen=True)
class RequestTick:
    """What the controller's request inputs are set to from tick `tick` on."""

    tick: int
    code: int
    pregrasp: np.ndarray | None
    move_offset: np.ndarray | None


def request_ticks(requests, dt: float) -> list[RequestTick]:
    """The requests as input changes per tick: each one set on its tick and taken back (code 0)
    on the next."""
    out: list[RequestTick] = []
    for r in sorted(requests, key=lambda r: r.at):
        k = int(round(r.at / dt))
        if out and k <= out[-1].tick:
            raise ValueError(f"operator requests at {r.at} s: at most one request per tick, one tick apart")
        pre = None if r.pregrasp is None else np.array(r.pregrasp, dtype=float).reshape(2, 6)
        off = None if r.move_offset is None else np.array(r.move_offset, dtype=float).reshape(3)
        out += [RequestTick(k, r.code, pre, off), RequestTick(k + 1, 0, None, None)]
    return out


def contact_poses(opening: float) -> tuple[tuple, tuple]:
    """The left and right contact poses [x, y, z, rotation vector] `opening` [m] out from the box
    faces along the plate normals (the box at its nominal pose on the table)."""
    from sim import robot

    poses = []
    for side in ("left", "right"):
        p, R = robot.active().contact_targets(opening)[side]
        poses.append(tuple(float(v) for v in np.r_[p, Rotation.from_matrix(R).as_rotvec()]))
    return tuple(poses)


def open_posture(opening: float) -> np.ndarray:
    """(14,) joint angles [rad] with both plates `opening` [m] out from the box faces."""
    from sim import robot

    return robot.active().open_posture(opening)
