"""Two UR5 arms facing each other across a box, as the controller sees them (RobotSpec).

The arms are example-robot-data's UR5 (the pinned dev dependency, 6.0.0): its
ur_description/urdf/ur5_robot.urdf is read where pip installed it and never copied into the
repository. `urdf_path()` composes the two-arm URDF text from it at generation time (every link
and joint prefixed left_ / right_, both bases fixed to one `world` link) into
build/models/dual_ur5/dual_ur5.urdf, rewritten only when its text changes (the spec hashes the
URDF's content, so the same package gives the same spec).

Base frame (world): z up, the box centre on the z axis, the left arm's base at +y, the right's
at -y, each turned to face the other (its base x axis towards the box). The UR5's tool0 frame
has z along the flange normal (the approach axis); the controller's contact frame needs x as
the plate normal out of the object, so the contact frames are offset frames on tool0 (no
modified URDF): PLATE_OFFSET along tool0's z (flange, F/T sensor, plate), axes x = -z_tool0,
y = y_tool0, z = x_tool0. The F/T frames are offset frames too, on the UR name
`<side>_wrist_3_link-tool0_fixed_joint` (a name that cannot name a generated function itself).
The plates' and sensors' masses are not in the model (example-robot-data has none).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from codegen.robot.spec import OffsetFrame, RobotSpec
from models import clamp_grasp, robot_data

ROOT = Path(__file__).resolve().parents[2]
CACHE = ROOT / "build" / "models" / "dual_ur5"
UR5_URDF = "ur_description/urdf/ur5_robot.urdf"

BASE_HALF_DISTANCE = 0.5  # each base from the box centre, along y [m]
PLATE_OFFSET = 0.05  # contact face from the flange along tool0's z: F/T sensor and plate [m]
ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
JOINTS = {side: tuple(f"{side}_{j}" for j in ARM) for side in ("left", "right")}
# columns: the contact frame's x, y, z in tool0's axes (x = -z_tool0: out of the object)
CONTACT_IN_TOOL0 = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0))


def ur5_urdf() -> Path:
    """example-robot-data's UR5 URDF where pip installed the package."""
    return robot_data.package_file(UR5_URDF)


def _arm_elements(root: ET.Element, side: str) -> list[ET.Element]:
    """The UR5's links and joints, every name prefixed, its own world link and joint left out."""
    out = []
    for el in root:
        if el.tag == "link" and el.get("name") != "world":
            out.append(el)
        elif el.tag == "joint" and el.get("name") != "world_joint":
            out.append(el)
    for el in out:
        el.set("name", f"{side}_{el.get('name')}")
        for ref in ("parent", "child"):
            sub = el.find(ref)
            if sub is not None:
                sub.set("link", f"{side}_{sub.get('link')}")
    return out


def urdf_text() -> str:
    """The two-arm URDF: example-robot-data's UR5 twice, both bases on `world`, facing each other."""
    source = ur5_urdf()
    robot = ET.Element("robot", name="dual_ur5")
    origin = robot_data.origin(UR5_URDF)
    robot.append(ET.Comment(f" composed by models/dual_ur5/robot.py from {origin}; do not edit "))
    ET.SubElement(robot, "link", name="world")
    for side, y, yaw in (("left", BASE_HALF_DISTANCE, -math.pi / 2), ("right", -BASE_HALF_DISTANCE, math.pi / 2)):
        for el in _arm_elements(ET.parse(source).getroot(), side):
            robot.append(el)
        mount = ET.SubElement(robot, "joint", name=f"{side}_mount", type="fixed")
        ET.SubElement(mount, "parent", link="world")
        ET.SubElement(mount, "child", link=f"{side}_base_link")
        ET.SubElement(mount, "origin", xyz=f"0 {y!r} 0", rpy=f"0 0 {yaw!r}")
    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode") + "\n"


def urdf_path() -> Path:
    """build/models/dual_ur5/dual_ur5.urdf, written when missing or stale."""
    return clamp_grasp.write_if_changed(CACHE / "dual_ur5.urdf", urdf_text())


def offset_frames() -> tuple[OffsetFrame, ...]:
    frames = []
    for side in ("left", "right"):
        frames.append(OffsetFrame(f"{side}_contact", f"{side}_tool0", (0.0, 0.0, PLATE_OFFSET), CONTACT_IN_TOOL0))
        frames.append(OffsetFrame(f"{side}_ft", f"{side}_wrist_3_link-tool0_fixed_joint"))
    return tuple(frames)


def robot_spec(nominal: bool = True) -> RobotSpec:
    """The dual-UR5 RobotSpec; nominal: with the grasp posture (grasp.NOMINAL_Q) for the
    frame-convention check."""
    from models.dual_ur5 import grasp

    return RobotSpec(
        urdf=urdf_path(),
        left_joints=JOINTS["left"],
        right_joints=JOINTS["right"],
        left_contact="left_contact",
        right_contact="right_contact",
        ft_frames=("left_ft", "right_ft"),
        offset_frames=offset_frames(),
        nominal_q=tuple(grasp.NOMINAL_Q) if nominal else (),
    )
