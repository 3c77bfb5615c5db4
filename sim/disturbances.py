"""Disturbances on a schedule: pushes on the box and on arm links, the box hand-over, loads.

- `Push`: a wrench (world axes) on a named body at a point fixed in that body, through
  MuJoCo's `xfrc_applied` (which acts at the body's centre of mass, so the moment of the
  force about the COM is added). Its magnitude follows a `Pulse`: a raised-cosine ramp up,
  a hold, a raised-cosine ramp down, so no step excites the contacts.
- `Handover`: the box starts on a weld to the world (a person holding it) while the plates
  build up their squeeze; at `release` the weld goes and an upward force equal to the box's
  weight takes its place and fades to zero over `ramp`, so the weight comes onto the grip
  smoothly, as when a person lets go.
- `LoadPlacement`: load stacking with real bodies. The scene holds two loads (0.8 kg, 0.2 kg)
  with free joints, parked on the floor out of reach. At `at` the load is set on the top face
  of its support (the box, or the load below it), aligned with it, moving with it and just
  touching it; an upward force equal to its weight (the hand setting it down) fades out over
  `ramp`. Why real bodies rather than a mass change: the weight then arrives where a real load
  sits (through contacts on the top face, its COM above the box), it tips and slides with the
  box, it can fall off with it, and the controller cannot tell it from the box except through
  the wrenches it measures, as on the robot.

  While parked, a load is out of collision and held by gravity compensation (`body_gravcomp`
  1), so it costs the solver nothing; `_place` restores its collision and gravity before it
  sets the load down. Parked, it touches nothing that reaches the box or the arms (MuJoCo
  solves each constraint island on its own): their motion is the same as with the load
  resting on the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim import robot as robots

LOADS = ("load_800g", "load_200g")


@dataclass(frozen=True)
class Pulse:
    """Magnitude profile in [0, 1]: 0 before `start`, raised-cosine up over `ramp`, 1 for
    `hold`, raised-cosine down over `ramp`, 0 after. Times [s]."""

    start: float
    ramp: float
    hold: float

    @property
    def end(self) -> float:
        return self.start + 2 * self.ramp + self.hold

    def __call__(self, t: float) -> float:
        x = t - self.start
        if x <= 0.0 or t >= self.end:
            return 0.0
        if x < self.ramp:
            return 0.5 - 0.5 * math.cos(math.pi * x / self.ramp)
        if x <= self.ramp + self.hold:
            return 1.0
        y = self.end - t
        return 0.5 - 0.5 * math.cos(math.pi * y / self.ramp)

    def active(self, t):
        """start < t < end, for a time [s] or an array of them."""
        return (self.start < t) & (t < self.end)


def _cross(a, b) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs ~40 us of argument handling per call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def fade_out(t: float, start: float, ramp: float) -> float:
    """1 at `start`, raised-cosine down to 0 at start + ramp; 0 before start and after [-]."""
    x = t - start
    if x < 0.0 or x >= ramp:
        return 0.0
    return 0.5 + 0.5 * math.cos(math.pi * x / ramp)


@dataclass(frozen=True)
class Push:
    """A wrench on `body`, at peak `wrench` = [fx, fy, fz, mx, my, mz] (world axes, [N], [N m]),
    the force acting at `point` (body frame [m]; None = the body's COM), shaped by `pulse`.
    kind: 'box' or 'arm' (which disturbance class it belongs to, for the metrics)."""

    body: str
    wrench: tuple[float, float, float, float, float, float]
    pulse: Pulse
    kind: str
    point: tuple[float, float, float] | None = None
    label: str = ""

    def __post_init__(self):
        if self.kind not in ("box", "arm"):
            raise ValueError(f"Push.kind must be 'box' or 'arm', got {self.kind!r}")
        if len(self.wrench) != 6:
            raise ValueError(f"Push.wrench must have 6 entries, got {len(self.wrench)}")


@dataclass(frozen=True)
class Handover:
    """Release of the box's support weld at `release` [s], its weight fading in over `ramp` [s]."""

    release: float
    ramp: float = 0.5

    @property
    def end(self) -> float:
        return self.release + self.ramp


@dataclass(frozen=True)
class LoadPlacement:
    """Set `load` on top of `onto` ('object' or a load) at `at` [s]; its weight fades in over `ramp` [s]."""

    load: str
    onto: str
    at: float
    ramp: float = 0.5


@dataclass
class Schedule:
    """Everything scheduled in one scenario."""

    handover: Handover
    pushes: tuple[Push, ...] = ()
    loads: tuple[LoadPlacement, ...] = field(default_factory=tuple)


def _box_half_height(model: mujoco.MjModel, body: int) -> float:
    g = [
        i
        for i in range(model.ngeom)
        if model.geom_bodyid[i] == body and model.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX
    ]
    if len(g) != 1:
        raise ValueError(f"body {model.body(body).name!r} must have exactly one box geom")
    return float(model.geom_size[g[0]][2])


class Disturbances:
    """Applies a `Schedule` to MuJoCo data; call `apply(data, t)` before every physics step.

    It parks the loads in `model` (out of collision, gravity compensated) until their placement:
    one Disturbances per model.
    """

    def __init__(self, model: mujoco.MjModel, schedule: Schedule):
        self.model, self.schedule = model, schedule
        self.support = model.eq("object_support").id
        self.box = model.body("object").id
        self.g = float(-model.opt.gravity[2])
        self.push_body = [model.body(p.body).id for p in schedule.pushes]
        self.push_wrenches = [np.array(p.wrench, dtype=float) for p in schedule.pushes]
        self.windows = [(p.pulse.start, p.pulse.end) for p in schedule.pushes]  # Pulse.active's bounds
        self.arm_pushes = [k for k, p in enumerate(schedule.pushes) if p.kind == "arm"]
        self.arm_dofs = np.array([model.jnt_dofadr[model.joint(n).id] for n in robots.active().joints])
        self.load_body = {name: model.body(name).id for name in LOADS}
        self.load_geoms = {name: np.flatnonzero(model.geom_bodyid == b) for name, b in self.load_body.items()}
        self.unparked = (model.geom_contype.copy(), model.geom_conaffinity.copy(), model.body_gravcomp.copy())
        for lp in schedule.loads:
            if lp.load not in self.load_body or lp.onto not in ("object", *LOADS) or lp.onto == lp.load:
                raise ValueError(f"cannot place {lp.load!r} onto {lp.onto!r}")
        self.reset()

    def reset(self) -> None:
        self.placed: set[str] = set()
        self.released = False
        for name in LOADS:
            self._park(name, True)

    def _park(self, load: str, parked: bool) -> None:
        """Take `load` out of collision and hold it by gravity compensation, or restore both."""
        m, g, b = self.model, self.load_geoms[load], self.load_body[load]
        contype, conaffinity, gravcomp = self.unparked
        m.geom_contype[g] = 0 if parked else contype[g]
        m.geom_conaffinity[g] = 0 if parked else conaffinity[g]
        m.body_gravcomp[b] = 1.0 if parked else gravcomp[b]

    def push_wrench(self, data: mujoco.MjData, k: int, t: float) -> np.ndarray:
        """(6,) the wrench of push k at time t reduced to its body's COM, world axes."""
        p = self.schedule.pushes[k]
        s = p.pulse(t)
        if s == 0.0:
            return np.zeros(6)
        w = s * self.push_wrenches[k]
        if p.point is not None:
            b = self.push_body[k]
            R = data.xmat[b].reshape(3, 3)
            r = data.xpos[b] + R @ np.asarray(p.point) - data.xipos[b]
            w[3:] += _cross(r, w[:3])
        return w

    def apply(self, data: mujoco.MjData, t: float) -> None:
        """Set data.xfrc_applied (and the weld, the loads' placement) for time t [s]."""
        xfrc = data.xfrc_applied
        xfrc[:] = 0.0
        h = self.schedule.handover
        if not self.released and t >= h.release:
            self.release(data)
        s = fade_out(t, h.release, h.ramp)
        if s:  # (the zero forces of the other instants need not be added)
            xfrc[self.box, 2] += self.model.body_subtreemass[self.box] * self.g * s
        for lp in self.schedule.loads:
            b = self.load_body[lp.load]
            if lp.load not in self.placed and t >= lp.at:
                self.place(data, lp)
            s = fade_out(t, lp.at, lp.ramp)
            if s:
                xfrc[b, 2] += self.model.body_mass[b] * self.g * s
        for k, (start, end) in enumerate(self.windows):
            if start < t < end:
                xfrc[self.push_body[k]] += self.push_wrench(data, k, t)

    # The discrete events (apply's; the C loop of sim/plant_loop calls them at the same instants).
    def release(self, data: mujoco.MjData) -> None:
        """Release the box's support weld."""
        data.eq_active[self.support] = 0
        self.released = True

    def place(self, data: mujoco.MjData, lp: LoadPlacement) -> None:
        """Set lp's load down on its support (once per load)."""
        self._place(data, lp)
        self.placed.add(lp.load)

    def _place(self, data: mujoco.MjData, lp: LoadPlacement) -> None:
        """Put the load on the top face of its support: aligned with it, touching, moving with it."""
        m = self.model
        self._park(lp.load, False)
        load = self.load_body[lp.load]
        support = self.box if lp.onto == "object" else self.load_body[lp.onto]
        R = data.xmat[support].reshape(3, 3)
        up = _box_half_height(m, support) + _box_half_height(m, load)
        pos = data.xpos[support] + R @ np.array([0.0, 0.0, up])
        jnt = m.body_jntadr[load]
        sj = m.body_jntadr[support]
        qa, va = m.jnt_qposadr[jnt], m.jnt_dofadr[jnt]
        sqa, sva = m.jnt_qposadr[sj], m.jnt_dofadr[sj]
        data.qpos[qa : qa + 3] = pos
        data.qpos[qa + 3 : qa + 7] = data.qpos[sqa + 3 : sqa + 7]
        # Free joint: linear velocity in world axes, angular in body axes (same axes as the support).
        w_local = data.qvel[sva + 3 : sva + 6]
        w_world = R @ w_local
        data.qvel[va : va + 3] = data.qvel[sva : sva + 3] + np.cross(w_world, pos - data.xpos[support])
        data.qvel[va + 3 : va + 6] = w_local
        mujoco.mj_kinematics(m, data)

    def arm_torque(self, data: mujoco.MjData, t: float) -> np.ndarray:
        """(14,) the true external joint torques from the arm pushes at time t [N m]:
        tau_l = sum_k J_k^T W_k (the quantity the controller's tau_l_hat estimates)."""
        acting = [k for k in self.arm_pushes if self.windows[k][0] < t < self.windows[k][1]]
        if not acting:
            return np.zeros(len(self.arm_dofs))
        qfrc = np.zeros(self.model.nv)
        for k in acting:
            w, b = self.push_wrench(data, k, t), self.push_body[k]
            mujoco.mj_applyFT(self.model, data, w[:3], w[3:], data.xipos[b], b, qfrc)
        return qfrc[self.arm_dofs]

    def active(self, t, kind: str):
        """Is any push of this kind ('box' or 'arm') acting at time t [s]? For an array of
        times, a bool array."""
        on = np.zeros(np.shape(t), dtype=bool)
        for p in self.schedule.pushes:
            if p.kind == kind:
                on |= p.pulse.active(t)
        return on


def schedule_to_dict(schedule: Schedule) -> dict:
    """A JSON-ready dict of `schedule` (times [s], wrenches [N], [N m]); schedule_from_dict reads it back."""
    return {
        "handover": {"release": schedule.handover.release, "ramp": schedule.handover.ramp},
        "pushes": [
            {
                "body": p.body,
                "wrench": list(p.wrench),
                "pulse": {"start": p.pulse.start, "ramp": p.pulse.ramp, "hold": p.pulse.hold},
                "kind": p.kind,
                "point": None if p.point is None else list(p.point),
                "label": p.label,
            }
            for p in schedule.pushes
        ],
        "loads": [{"load": lp.load, "onto": lp.onto, "at": lp.at, "ramp": lp.ramp} for lp in schedule.loads],
    }


def schedule_from_dict(d: dict) -> Schedule:
    """The Schedule of a schedule_to_dict dict (missing 'pushes' or 'loads': none)."""
    pushes = tuple(
        Push(
            p["body"],
            tuple(float(v) for v in p["wrench"]),
            Pulse(float(p["pulse"]["start"]), float(p["pulse"]["ramp"]), float(p["pulse"]["hold"])),
            p["kind"],
            None if p.get("point") is None else tuple(float(v) for v in p["point"]),
            p.get("label", ""),
        )
        for p in d.get("pushes", ())
    )
    loads = tuple(
        LoadPlacement(lp["load"], lp["onto"], float(lp["at"]), float(lp.get("ramp", 0.5))) for lp in d.get("loads", ())
    )
    h = d["handover"]
    return Schedule(Handover(float(h["release"]), float(h.get("ramp", 0.5))), pushes=pushes, loads=loads)
