"""A robot's kinematic tree as plain data: the one source both the URDF and the MJCF come from.

Conventions: lengths [m], masses [kg], inertias [kg m^2] about the link's centre of mass in
link axes, angles [rad]. Every joint frame is placed in its parent link's frame by a
translation `xyz` and a rotation `rpy` (URDF's fixed-axis roll-pitch-yaw).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Geom:
    """A primitive shape on a link: 'box' (size = full side lengths [3]),
    'cylinder' (size = (radius, length), axis along local z) or 'sphere' (size = (radius,))."""

    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0)


@dataclass(frozen=True)
class Link:
    """A rigid body: mass [kg], centre of mass `com` [m] and inertia `inertia` [kg m^2]
    (3x3, about the com, link axes). Massless links (frames) have mass 0."""

    name: str
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[tuple[float, float, float], ...] = ((0.0,) * 3,) * 3
    geoms: tuple[Geom, ...] = ()
    sites: tuple[str, ...] = ()  # MJCF sites at the link origin (same name as a URDF frame)


@dataclass(frozen=True)
class Joint:
    """A joint from `parent` to `child`. kind 'revolute' or 'fixed'. For revolute joints:
    `axis` (unit, child axes), position limits `lower`/`upper` [rad], `effort` [N m],
    `velocity` [rad/s], viscous `damping` [N m s/rad], Coulomb `friction` [N m] and the rotor
    inertia reflected through the gear, `armature` [kg m^2]."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0


@dataclass(frozen=True)
class RobotDescription:
    """Links and joints of a fixed-base robot; `root` is the base link (the base frame)."""

    name: str
    root: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...] = field(default_factory=tuple)

    def link(self, name: str) -> Link:
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"no link named {name!r} in {self.name}")

    def children(self, link: str) -> list[Joint]:
        return [j for j in self.joints if j.parent == link]

    def revolute_joints(self) -> list[Joint]:
        return [j for j in self.joints if j.kind == "revolute"]

    def validate(self) -> None:
        """Raises ValueError naming the first inconsistent field."""
        names = [link.name for link in self.links]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: duplicate link names")
        children = [j.child for j in self.joints]
        if len(set(children)) != len(children):
            raise ValueError(f"{self.name}: a link has two parent joints")
        for j in self.joints:
            if j.parent not in names or j.child not in names:
                raise ValueError(f"joint {j.name}: parent {j.parent!r} or child {j.child!r} is not a link")
            if j.kind not in ("revolute", "fixed"):
                raise ValueError(f"joint {j.name}: kind must be 'revolute' or 'fixed', got {j.kind!r}")
            if j.kind == "revolute":
                if not j.lower < j.upper:
                    raise ValueError(f"joint {j.name}: lower {j.lower} must be < upper {j.upper}")
                if j.effort <= 0 or j.velocity <= 0:
                    raise ValueError(f"joint {j.name}: effort and velocity must be > 0")
                if abs(np.linalg.norm(j.axis) - 1.0) > 1e-12:
                    raise ValueError(f"joint {j.name}: axis {j.axis} must be a unit vector")
        for link in self.links:
            if link.mass < 0:
                raise ValueError(f"link {link.name}: mass {link.mass} must be >= 0")
            inertia = np.array(link.inertia)
            if link.mass > 0 and np.linalg.eigvalsh(inertia).min() <= 0:
                raise ValueError(f"link {link.name}: inertia must be positive definite")


def rpy_to_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix -> unit quaternion (w, x, y, z), w >= 0 (MuJoCo's order)."""
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    x = math.copysign(math.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2.0, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2.0, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2.0, R[1, 0] - R[0, 1])
    return (w, x, y, z)


def cylinder_inertia(mass: float, radius: float, length: float) -> tuple[tuple[float, float, float], ...]:
    """Solid cylinder along z about its centre [kg m^2]."""
    ixx = mass * (3 * radius**2 + length**2) / 12.0
    return ((ixx, 0.0, 0.0), (0.0, ixx, 0.0), (0.0, 0.0, mass * radius**2 / 2.0))


def box_inertia(mass: float, sx: float, sy: float, sz: float) -> tuple[tuple[float, float, float], ...]:
    """Solid box with full side lengths sx, sy, sz about its centre [kg m^2]."""
    return (
        (mass * (sy**2 + sz**2) / 12.0, 0.0, 0.0),
        (0.0, mass * (sx**2 + sz**2) / 12.0, 0.0),
        (0.0, 0.0, mass * (sx**2 + sy**2) / 12.0),
    )
