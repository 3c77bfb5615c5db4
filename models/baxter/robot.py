"""Baxter as the controller sees it (RobotSpec), from example-robot-data's URDF.

The URDF is example-robot-data's baxter_description/urdf/baxter.urdf (the pinned dev dependency,
6.0.0), read where pip installed it and never copied into the repository. `urdf_path()`
composes at generation time, into build/models/baxter/baxter.urdf (rewritten only when its text
changes; the spec hashes its content), that URDF plus per side the tool this repository adds:
an F/T sensor and a plate held at the electric gripper's endpoint `<side>_gripper` (between the
closed fingertips, z the approach axis), so that the controller's model carries their masses as
the MuJoCo scene does (models/baxter/scene.py builds its bodies from the same composed URDF).

Tool frames, per side (links added by composition, fixed joints):
- `<side>_ft`: the sensor's centre, FT_LENGTH / 2 along the endpoint's z; axes the endpoint's.
- `<side>_plate`: the plate's centre, behind the sensor along z; axes the contact frame's.
- `<side>_contact`: the centre of the plate's face towards the object, x the plate normal out
  of the object (x = -z of the endpoint, y = y, z = x of the endpoint): the controller's
  convention, which Baxter's z-approach gripper frames do not follow themselves.
Locked joints: head_pan at 0 and the four finger joints at 0 (closed on the sensor's adapter).
Armature: the URDF has none; ARMATURE is an estimate of the reflected rotor inertias (the
same values are in the MuJoCo scene, so model and plant agree).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from codegen.robot.spec import RobotSpec
from models import clamp_grasp, robot_data
from models.description import box_inertia, cylinder_inertia
from models.urdf_reader import matrix_to_rpy

ROOT = Path(__file__).resolve().parents[2]
CACHE = ROOT / "build" / "models" / "baxter"
BAXTER_URDF = "baxter_description/urdf/baxter.urdf"

ARM = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
JOINTS = {side: tuple(f"{side}_{j}" for j in ARM) for side in ("left", "right")}
GRIPPER = {"left": "l_gripper", "right": "r_gripper"}
LOCKED = (
    ("head_pan", 0.0),
    ("l_gripper_l_finger_joint", 0.0),
    ("l_gripper_r_finger_joint", 0.0),
    ("r_gripper_l_finger_joint", 0.0),
    ("r_gripper_r_finger_joint", 0.0),
)
# Reflected rotor inertia per arm joint [kg m^2] (an estimate: Baxter's data sheet has none).
ARMATURE = (0.05, 0.05, 0.05, 0.05, 0.01, 0.01, 0.01)

FT_MASS, FT_RADIUS, FT_LENGTH = 0.245, 0.035, 0.02  # the sensor, as WalkerX's [kg], [m]
PLATE_MASS = 0.28  # [kg]
PLATE_SIZE = (0.012, 0.08, 0.10)  # thickness (contact x), contact y, contact z [m]
# columns: the contact frame's x, y, z in the gripper endpoint's axes (x = -z: out of the object)
CONTACT_IN_GRIPPER = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0))


def baxter_urdf() -> Path:
    """example-robot-data's Baxter URDF where pip installed the package."""
    return robot_data.package_file(BAXTER_URDF)


def _r(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def _link(robot: ET.Element, name: str, mass: float = 0.0, inertia=None) -> None:
    link = ET.SubElement(robot, "link", name=name)
    if mass > 0:
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(mass))
        ET.SubElement(inertial, "inertia", **{k: repr(float(inertia[i][j])) for k, i, j in _IJ})


_IJ = (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2), ("iyy", 1, 1), ("iyz", 1, 2), ("izz", 2, 2))


def _fixed(robot: ET.Element, name: str, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type="fixed")
    ET.SubElement(joint, "origin", xyz=_r(xyz), rpy=_r(rpy))
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)


def urdf_text() -> str:
    """The package's Baxter URDF with the F/T sensor and the plate at each gripper."""
    source = baxter_urdf()
    robot = ET.parse(source).getroot()
    origin = robot_data.origin(BAXTER_URDF)
    robot.insert(0, ET.Comment(f" composed by models/baxter/robot.py from {origin} (+ F/T sensors, plates) "))
    plate_rpy = matrix_to_rpy(np.array(CONTACT_IN_GRIPPER))
    for side in ("left", "right"):
        _link(robot, f"{side}_ft", FT_MASS, cylinder_inertia(FT_MASS, FT_RADIUS, FT_LENGTH))
        _fixed(robot, f"{side}_ft_joint", f"{side}_gripper", f"{side}_ft", (0.0, 0.0, FT_LENGTH / 2))
        _link(robot, f"{side}_plate", PLATE_MASS, box_inertia(PLATE_MASS, *PLATE_SIZE))
        _fixed(
            robot,
            f"{side}_plate_joint",
            f"{side}_ft",
            f"{side}_plate",
            (0.0, 0.0, FT_LENGTH / 2 + PLATE_SIZE[0] / 2),
            plate_rpy,
        )
        _link(robot, f"{side}_contact")
        _fixed(robot, f"{side}_contact_joint", f"{side}_plate", f"{side}_contact", (-PLATE_SIZE[0] / 2, 0.0, 0.0))
    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode") + "\n"


def urdf_path() -> Path:
    """build/models/baxter/baxter.urdf, written when missing or stale."""
    return clamp_grasp.write_if_changed(CACHE / "baxter.urdf", urdf_text())


def robot_spec(nominal: bool = True) -> RobotSpec:
    """Baxter's RobotSpec; nominal: with the grasp posture (grasp.NOMINAL_Q) for the
    frame-convention check."""
    from models.baxter import grasp

    return RobotSpec(
        urdf=urdf_path(),
        left_joints=JOINTS["left"],
        right_joints=JOINTS["right"],
        left_contact="left_contact",
        right_contact="right_contact",
        ft_frames=("left_ft", "right_ft"),
        armature=ARMATURE * 2,
        locked_joints=LOCKED,
        nominal_q=tuple(grasp.NOMINAL_Q) if nominal else (),
    )
