"""The WalkerX-like robot as data: a fixed torso with two 7-DOF arms, F/T sensors and plates.

Every number and where it comes from is listed in models/walkerx/README.md. Base frame: the
torso, x forward, y to the robot's left, z up; the shoulders sit on its y axis. In the zero
configuration the arms hang straight down and every link frame is parallel to the torso.
The left arm is the mirror image of the right one in the x-z plane, so a joint about x or z
has its range negated and swapped on the left; a joint about y keeps it.
"""

from __future__ import annotations

import math

from models.description import Geom, Joint, Link, RobotDescription, box_inertia, cylinder_inertia

SHOULDER_HALF_WIDTH = 0.20  # [m]
UPPER_ARM = 0.22  # shoulder to elbow [m]
FOREARM = 0.20  # elbow to wrist point [m]
J5_FROM_ELBOW = 0.06  # forearm-yaw joint along the forearm [m]
# The plate hangs beside the wrist on a bracket, its contact face WRIST_TO_FACE from the wrist
# point towards the box: the squeeze then runs through the wrist point (where j5-j7 meet) and
# along the elbow axis, so it loads only the shoulder; the F/T sensor sits on the bracket.
FT_FROM_WRIST = 0.03  # F/T sensor frame from the wrist point towards the box [m]
WRIST_TO_FACE = 0.08  # contact face from the wrist point towards the box [m]
PLATE_SIZE = (0.08, 0.012, 0.10)  # plate x (contact y), thickness (contact x), z (contact z) [m]

# Walker (2019/2020) right-arm ranges [rad]; j6 from the paper's Fig. 7 (upper limit 0.8).
RIGHT_RANGES = [(-3.14, 0.87), (-1.66, 0.10), (-2.01, 2.01), (-2.36, 0.0), (-2.45, 2.45), (-0.8, 0.8), (-0.87, 0.87)]
AXES = [
    (0.0, 1.0, 0.0),
    (1.0, 0.0, 0.0),
    (0.0, 0.0, 1.0),
    (0.0, 1.0, 0.0),
    (0.0, 0.0, 1.0),
    (1.0, 0.0, 0.0),
    (0.0, 1.0, 0.0),
]
MASSES = [0.373, 1.059, 1.311, 1.025, 0.523, 0.167, 0.056]  # j1..j7 links [kg]
EFFORTS = [30.0, 25.0, 15.0, 15.0, 2.5, 2.5, 2.5]  # [N m]
VELOCITY = 3.0  # [rad/s]
ARMATURE = [0.08, 0.08, 0.04, 0.04, 0.01, 0.01, 0.01]  # reflected rotor inertia [kg m^2]
DAMPING = [0.5, 0.5, 0.3, 0.3, 0.05, 0.05, 0.05]  # viscous joint friction [N m s/rad]
FRICTION = [0.2, 0.2, 0.15, 0.15, 0.03, 0.03, 0.03]  # Coulomb joint friction [N m]
FT_MASS, FT_RADIUS, FT_LENGTH = 0.245, 0.035, 0.02
PLATE_MASS = 0.28

# (xyz of the joint in the parent link, shape of the link as a cylinder (radius, length)
#  centred below its joint, com below the joint [m]).
_LINKS = [
    ((0.0, SHOULDER_HALF_WIDTH, 0.0), (0.045, 0.06), 0.0),
    ((0.0, 0.0, 0.0), (0.045, 0.06), -0.02),
    ((0.0, 0.0, 0.0), (0.04, UPPER_ARM), -UPPER_ARM / 2),
    ((0.0, 0.0, -UPPER_ARM), (0.038, J5_FROM_ELBOW), -J5_FROM_ELBOW / 2),
    ((0.0, 0.0, -J5_FROM_ELBOW), (0.033, FOREARM - J5_FROM_ELBOW), -(FOREARM - J5_FROM_ELBOW) / 2),
    ((0.0, 0.0, -(FOREARM - J5_FROM_ELBOW)), (0.025, 0.03), 0.0),
    ((0.0, 0.0, 0.0), (0.02, 0.02), -0.01),
]

ARM_COLOR = (0.75, 0.75, 0.78, 1.0)
PLATE_COLOR = (0.25, 0.3, 0.35, 1.0)


def _arm(side: str) -> tuple[list[Link], list[Joint]]:
    mirror = side == "left"
    sign = 1.0 if mirror else -1.0
    links, joints = [], []
    parent = "torso"
    for k in range(7):
        xyz, (radius, length), com_z = _LINKS[k]
        xyz = (xyz[0], sign * xyz[1], xyz[2])
        lower, upper = RIGHT_RANGES[k]
        if mirror and AXES[k][1] == 0.0:  # about x or z: the mirror negates the angle
            lower, upper = -upper, -lower
        name = f"{side}_link{k + 1}"
        shape_z = -length / 2 if k not in (0, 5) else 0.0
        links.append(
            Link(
                name,
                MASSES[k],
                (0.0, 0.0, com_z),
                cylinder_inertia(MASSES[k], radius, length),
                (Geom("cylinder", (radius, length), (0.0, 0.0, shape_z), ARM_COLOR),),
            )
        )
        joints.append(
            Joint(
                f"{side}_j{k + 1}",
                "revolute",
                parent,
                name,
                xyz,
                (0.0, 0.0, 0.0),
                AXES[k],
                lower,
                upper,
                EFFORTS[k],
                VELOCITY,
                DAMPING[k],
                FRICTION[k],
                ARMATURE[k],
            )
        )
        parent = name
    ft = Link(
        f"{side}_ft",
        FT_MASS,
        (0.0, 0.0, 0.0),
        cylinder_inertia(FT_MASS, FT_RADIUS, FT_LENGTH),
        (Geom("cylinder", (FT_RADIUS, FT_LENGTH), (0.0, 0.0, 0.0), (0.2, 0.2, 0.2, 1.0)),),
        (f"{side}_ft",),
    )
    inward = -sign  # towards the box in the zero configuration (the arm's own -y mirror)
    joints.append(Joint(f"{side}_ft_joint", "fixed", parent, ft.name, (0.0, inward * FT_FROM_WRIST, 0.0)))
    plate = Link(
        f"{side}_plate",
        PLATE_MASS,
        (0.0, 0.0, 0.0),
        box_inertia(PLATE_MASS, *PLATE_SIZE),
        (Geom("box", PLATE_SIZE, (0.0, 0.0, 0.0), PLATE_COLOR),),
    )
    joints.append(
        Joint(
            f"{side}_plate_joint",
            "fixed",
            ft.name,
            plate.name,
            (0.0, inward * (WRIST_TO_FACE - FT_FROM_WRIST - PLATE_SIZE[1] / 2), 0.0),
        )
    )
    # The contact frame: centre of the face towards the box, x normal to it pointing out of
    # the box into the plate, so the plate pushes the box along -x (the paper's (9c)).
    contact = Link(f"{side}_contact")
    half_thickness = PLATE_SIZE[1] / 2
    joints.append(
        Joint(
            f"{side}_contact_joint",
            "fixed",
            plate.name,
            contact.name,
            (0.0, -sign * half_thickness, 0.0),
            (0.0, 0.0, sign * math.pi / 2),
        )
    )
    return links + [ft, plate, contact], joints


def walkerx() -> RobotDescription:
    """The WalkerX-like dual-arm robot (torso fixed)."""
    torso = Link(
        "torso",
        8.0,
        (0.0, 0.0, -0.15),
        box_inertia(8.0, 0.16, 0.30, 0.40),
        (Geom("box", (0.16, 0.30, 0.40), (0.0, 0.0, -0.15), (0.5, 0.55, 0.6, 1.0)),),
    )
    left_links, left_joints = _arm("left")
    right_links, right_joints = _arm("right")
    return RobotDescription("walkerx", "torso", (torso, *left_links, *right_links), (*left_joints, *right_joints))


ARM_JOINTS = {side: [f"{side}_j{k}" for k in range(1, 8)] for side in ("left", "right")}
