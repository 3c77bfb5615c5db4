"""A variant of a scenario: the true world and the controller's tunables changed from the CLI or
a campaign, without touching the scenario's definition.

| field | what it changes |
| --- | --- |
| `mu` | the true sliding friction of the pads on the box (MuJoCo's pad-box pairs); the controller keeps its `mu` |
| `box_mass` | the box's own mass [kg], its inertia scaled with it (the hand-over fades out its new weight) |
| `push_scale` | every box push's wrench times this |
| `push_direction` | every box push's force along this unit vector (base axes), its magnitude kept |
| `arm_push_scale` | every arm push's wrench times this |
| `noise` | a named sensor-noise set (sim/sensors.py `NOISE_SETS`) |
| `latency_ms` | whole ticks between a reading and the servos receiving its command |
| `params` | controller parameters by spec name, each checked against the spec's range |
| `seed` | the noise seed |

`Variant.to_dict()` is what the metrics JSON records (`variant`) and a campaign row holds.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.disturbances import Push, Schedule
from sim.sensors import NOISE_SETS

MU_RANGE = (0.0, 2.0)  # [-] true friction that MuJoCo models sensibly
BOX_MASS_RANGE = (0.01, 20.0)  # [kg]
SCALE_RANGE = (0.0, 100.0)  # [-] push scales
LATENCY_RANGE = (0, 100)  # [ticks] = [ms]


class VariantError(ValueError):
    """A variant field is invalid; the message names the field and its allowed range."""


def _in(name: str, value: float, lo: float, hi: float, unit: str, lo_open: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
        raise VariantError(
            f"{name}: {value!r} is outside the allowed range {'(' if lo_open else '['}{lo}, {hi}] {unit}"
        )
    return v


@dataclass(frozen=True)
class Variant:
    mu: float | None = None
    box_mass: float | None = None
    push_scale: float = 1.0
    push_direction: tuple[float, float, float] | None = None
    arm_push_scale: float = 1.0
    noise: str = "none"
    latency_ms: int = 0
    params: tuple[tuple[str, float | tuple], ...] = field(default_factory=tuple)
    seed: int = 0

    def __post_init__(self):
        if self.mu is not None:
            object.__setattr__(self, "mu", _in("mu", self.mu, *MU_RANGE, "", lo_open=True))
        if self.box_mass is not None:
            object.__setattr__(self, "box_mass", _in("box_mass", self.box_mass, *BOX_MASS_RANGE, "kg"))
        object.__setattr__(self, "push_scale", _in("push_scale", self.push_scale, *SCALE_RANGE, ""))
        object.__setattr__(self, "arm_push_scale", _in("arm_push_scale", self.arm_push_scale, *SCALE_RANGE, ""))
        if self.push_direction is not None:
            d = np.asarray(self.push_direction, dtype=float)
            if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
                raise VariantError(f"push_direction: {self.push_direction!r} must be 3 finite numbers, not all zero")
            object.__setattr__(self, "push_direction", tuple(float(x) for x in d / np.linalg.norm(d)))
        if self.noise not in NOISE_SETS:
            raise VariantError(f"noise: {self.noise!r} is not a noise set; choose from: {', '.join(NOISE_SETS)}")
        lat = self.latency_ms
        if isinstance(lat, bool) or not float(lat).is_integer() or not LATENCY_RANGE[0] <= lat <= LATENCY_RANGE[1]:
            raise VariantError(
                f"latency_ms: {lat!r} must be a whole number of ticks in [{LATENCY_RANGE[0]}, {LATENCY_RANGE[1]}] ms"
            )
        object.__setattr__(self, "latency_ms", int(lat))
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "params", tuple((str(k), v) for k, v in self.params))

    # -- the world ---------------------------------------------------------------------------
    def schedule(self, schedule: Schedule) -> Schedule:
        """`schedule` with the box and arm pushes scaled and the box pushes redirected."""
        pushes = tuple(self._push(p) for p in schedule.pushes)
        return dataclasses.replace(schedule, pushes=pushes)

    def _push(self, p: Push) -> Push:
        w = np.asarray(p.wrench, dtype=float)
        if p.kind == "arm":
            return dataclasses.replace(p, wrench=tuple(w * self.arm_push_scale))
        if self.push_direction is not None:
            w = np.concatenate([np.linalg.norm(w[:3]) * np.asarray(self.push_direction), w[3:]])
        return dataclasses.replace(p, wrench=tuple(float(x) for x in w * self.push_scale))

    def apply_to_model(self, model: mujoco.MjModel) -> None:
        """Set the true pad friction and the box's mass in a freshly loaded scene."""
        if self.mu is not None:
            for pair in pad_pairs(model):
                model.pair_friction[pair, :2] = self.mu  # both tangential directions (condim 3)
        if self.box_mass is not None:
            box = model.body("object").id
            ratio = self.box_mass / model.body_mass[box]
            model.body_mass[box] = self.box_mass
            model.body_inertia[box] *= ratio
            data = mujoco.MjData(model)
            mujoco.mj_setConst(model, data)  # subtree masses: the hand-over fades out the new weight

    # -- records ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready: every field, params as {name: value}."""
        d = dataclasses.asdict(self)
        d["push_direction"] = None if self.push_direction is None else list(self.push_direction)
        d["params"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.params}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Variant:
        """The Variant of a to_dict() dict (or a campaign's run); unknown keys are an error."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise VariantError(f"unknown variant field(s) {', '.join(unknown)}; allowed: {', '.join(sorted(names))}")
        d = dict(d)
        if d.get("push_direction") is not None:
            d["push_direction"] = tuple(d["push_direction"])
        params = d.get("params") or {}
        d["params"] = tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in dict(params).items())
        return cls(**d)


def pad_pairs(model: mujoco.MjModel) -> list[int]:
    """Ids of the explicit contact pairs between a plate pad (geoms side_pad*) and the box."""
    box = model.geom("object_geom").id
    out = []
    for i in range(model.npair):
        g = {int(model.pair_geom1[i]), int(model.pair_geom2[i])}
        if box in g and any(model.geom(k).name.split("_pad")[0] in ("left", "right") for k in g - {box}):
            out.append(i)
    if not out:
        raise VariantError("mu: the scene has no pad-box contact pairs to set the friction of")
    return out


def parse_params(items: list[str], spec) -> tuple[tuple[str, float | tuple], ...]:
    """NAME=VALUE strings (from --set) -> ((name, value), ...), each checked against `spec`'s
    range (a vector field takes one value for every element or a comma-separated list)."""
    from codegen.control.spec import SpecError

    out = []
    for item in items:
        name, eq, text = item.partition("=")
        name = name.strip()
        if not eq or not name:
            raise VariantError(f"--set {item!r}: expected NAME=VALUE")
        try:
            out.append((name, _value(name, text, spec)))
        except SpecError as exc:
            raise VariantError(str(exc)) from None
    check_params(tuple(out), spec)
    return tuple(out)


def tunable_names(spec) -> list[str]:
    """The controller parameters a variant may set: the run-time tunables and the force mode."""
    from codegen.control.signals import param_layout

    return [b.name for b in param_layout(spec).blocks if b.name != "constant_mode"] + ["internal_force_mode"]


def _value(name: str, text: str, spec) -> float | tuple | str:
    if name not in tunable_names(spec):
        fixed = {f.name for f in dataclasses.fields(spec)}
        why = "is fixed at generation (change the spec and regenerate)" if name in fixed else "is not a parameter"
        raise VariantError(f"--set {name}: {why}; tunable: {', '.join(tunable_names(spec))}")
    if name == "internal_force_mode":
        return text.strip()
    parts = [s.strip() for s in text.split(",")]
    try:
        values = [float(s) for s in parts]
    except ValueError:
        raise VariantError(f"--set {name}={text!r}: not a number (or a comma-separated list of numbers)") from None
    if spec.is_vector(name):
        n = len(getattr(spec, name))
        if len(values) == 1:
            values = values * n
        if len(values) != n:
            raise VariantError(f"--set {name}: {len(values)} values, expected 1 or {n}")
        return tuple(values)
    if len(values) != 1:
        raise VariantError(f"--set {name}: one value expected, got {len(values)}")
    if next(f for f in dataclasses.fields(spec) if f.name == name).metadata.get("integer"):
        if not values[0].is_integer():
            raise VariantError(f"--set {name}={text!r}: an integer is expected")
        return int(values[0])
    return values[0]


def check_params(params: tuple, spec) -> None:
    """Raise VariantError naming the field and its range if `params` make `spec` invalid."""
    from codegen.control.spec import SpecError

    for name, _ in params:
        if name not in tunable_names(spec):
            raise VariantError(
                f"params: {name!r} is not a tunable parameter; tunable: {', '.join(tunable_names(spec))}"
            )
    try:
        dataclasses.replace(spec, **dict(params)).validate()
    except SpecError as exc:
        raise VariantError(str(exc)) from None
