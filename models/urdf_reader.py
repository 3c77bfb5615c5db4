"""URDF text -> RobotDescription (models/description.py), for a MuJoCo scene of a robot whose
URDF comes from elsewhere (a package) and whose meshes MuJoCo cannot load.

Kinematics and inertias are read as they are. Joints other than revolute and fixed (prismatic,
continuous), and revolute joints named in `locked`, become fixed joints at their locked value
(0 when not named): the description has the controller's joints only. Visual geoms are the
URDF's primitive collision shapes (box, cylinder, sphere) that need no rotation; meshes and
rotated shapes are left out (a robot module may add primitives of its own through the scene's
`attach`). Links with a mass but a degenerate inertia (some URDFs give zeros to dummy links)
get DUMMY_INERTIA on the diagonal.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from models.description import Geom, Joint, Link, RobotDescription, rpy_to_matrix

DUMMY_INERTIA = 1e-8  # [kg m^2]


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple[float, ...]:
    if text is None:
        return (default,) * n
    values = tuple(float(v) for v in text.split())
    if len(values) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return values


def _origin(el: ET.Element) -> tuple[tuple[float, ...], tuple[float, ...]]:
    o = el.find("origin")
    if o is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return _floats(o.get("xyz"), 3), _floats(o.get("rpy"), 3)


def matrix_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """Inverse of rpy_to_matrix (R = Rz(yaw) Ry(pitch) Rx(roll)), pitch in [-pi/2, pi/2]."""
    pitch = math.asin(-max(-1.0, min(1.0, R[2, 0])))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def _link(el: ET.Element, rgba, sites) -> Link:
    name = el.get("name")
    mass, com, inertia = 0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3
    inertial = el.find("inertial")
    if inertial is not None and inertial.find("mass") is not None:
        mass = float(inertial.find("mass").get("value"))
        com, rpy = _origin(inertial)
        i = inertial.find("inertia")
        ixx, ixy, ixz, iyy, iyz, izz = (float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
        I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        R = rpy_to_matrix(rpy)
        I = R @ I @ R.T  # about the com in link axes
        if mass > 0 and np.linalg.eigvalsh(I).min() <= 0:
            I = np.eye(3) * DUMMY_INERTIA
        inertia = tuple(tuple(float(v) for v in row) for row in I)
    geoms = []
    for col in el.findall("collision"):
        xyz, rpy = _origin(col)
        shape = col.find("geometry")[0]
        if any(abs(a) > 1e-9 for a in rpy):
            continue
        if shape.tag == "box":
            geoms.append(Geom("box", _floats(shape.get("size"), 3), xyz, rgba))
        elif shape.tag == "cylinder":
            geoms.append(Geom("cylinder", (float(shape.get("radius")), float(shape.get("length"))), xyz, rgba))
        elif shape.tag == "sphere" and float(shape.get("radius")) >= 0.01:
            geoms.append(Geom("sphere", (float(shape.get("radius")),), xyz, rgba))
    return Link(name, mass, com, inertia, tuple(geoms), tuple(sites.get(name, ())))


def read_urdf(
    text: str,
    locked: dict[str, float] | None = None,
    rgba=(0.6, 0.6, 0.65, 1.0),
    sites: dict[str, tuple[str, ...]] | None = None,
    armature: dict[str, float] | None = None,
) -> RobotDescription:
    """The RobotDescription of URDF `text`. locked: joint -> value [rad or m] for the joints
    made fixed (every non-revolute movable joint is; 0 unless given). sites: link -> MJCF site
    names at its origin. armature: joint -> reflected rotor inertia [kg m^2] (URDF has none)."""
    locked, sites, armature = dict(locked or {}), dict(sites or {}), dict(armature or {})
    root = ET.fromstring(text)
    links = [_link(el, rgba, sites) for el in root.findall("link")]
    joints = []
    for el in root.findall("joint"):
        name, kind = el.get("name"), el.get("type")
        xyz, rpy = _origin(el)
        parent, child = el.find("parent").get("link"), el.find("child").get("link")
        axis = np.array(_floats(el.find("axis").get("xyz") if el.find("axis") is not None else None, 3))
        if kind == "revolute" and name not in locked:
            limit, dyn = el.find("limit"), el.find("dynamics")
            joints.append(
                Joint(
                    name,
                    "revolute",
                    parent,
                    child,
                    xyz,
                    rpy,
                    tuple(float(a) for a in axis),
                    float(limit.get("lower")),
                    float(limit.get("upper")),
                    float(limit.get("effort")),
                    float(limit.get("velocity")),
                    float(dyn.get("damping", 0.0)) if dyn is not None else 0.0,
                    float(dyn.get("friction", 0.0)) if dyn is not None else 0.0,
                    armature.get(name, 0.0),
                )
            )
            continue
        value = locked.pop(name, 0.0)
        if kind != "fixed" and value != 0.0:
            R = rpy_to_matrix(rpy)
            if kind == "prismatic":
                xyz = tuple(float(v) for v in np.asarray(xyz) + R @ axis * value)
            else:
                rpy = matrix_to_rpy(R @ _axis_rotation(axis / np.linalg.norm(axis), value))
        joints.append(Joint(name, "fixed", parent, child, xyz, rpy))
    if locked:
        raise ValueError(f"locked: no joint named {', '.join(sorted(locked))}")
    children = {j.child for j in joints}
    roots = [link.name for link in links if link.name not in children]
    if len(roots) != 1:
        raise ValueError(f"URDF {root.get('name')}: {len(roots)} root links {roots}, expected one")
    desc = RobotDescription(root.get("name"), roots[0], tuple(links), tuple(joints))
    desc.validate()
    return desc
