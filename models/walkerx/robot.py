"""The WalkerX-like robot as the controller sees it: URDF, arm chains, frames, armature."""

from __future__ import annotations

from pathlib import Path

from codegen.robot.spec import RobotSpec
from models.walkerx import arms

URDF = Path(__file__).resolve().parent / "walkerx.urdf"


def robot_spec() -> RobotSpec:
    return RobotSpec(
        urdf=URDF,
        left_joints=tuple(arms.ARM_JOINTS["left"]),
        right_joints=tuple(arms.ARM_JOINTS["right"]),
        left_contact="left_contact",
        right_contact="right_contact",
        ft_frames=("left_ft", "right_ft"),
        armature=tuple(arms.ARMATURE) * 2,
    )
