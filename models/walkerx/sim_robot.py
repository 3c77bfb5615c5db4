"""WalkerX as the simulation sees it (models/sim_robot.py): the committed scene and URDF that
models/walkerx/generate.py writes, the links the scenarios push, the joint-limit pull."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from models.sim_robot import JointLimitPull, SimRobot
from models.walkerx import arms, grasp

HERE = Path(__file__).resolve().parent
SCENE = HERE / "walkerx_scene.xml"
URDF = HERE / "walkerx.urdf"
JOINTS = tuple(arms.ARM_JOINTS["left"] + arms.ARM_JOINTS["right"])


@functools.lru_cache(maxsize=8)
def open_posture(opening: float) -> np.ndarray:
    """(14,) joint angles [rad] with both plates `opening` [m] out from the box faces."""
    return grasp.grasp_posture(URDF.read_text(), list(JOINTS), opening)


ROBOT = SimRobot(
    name="walkerx",
    controller="models.walkerx.controller:controller_spec",
    scene=lambda: SCENE,
    joints=JOINTS,
    contact_targets=grasp.contact_targets,
    open_posture=open_posture,
    box_size=grasp.BOX_SIZE,
    links={
        "left_forearm": "left_link5",
        "right_forearm": "right_link5",
        "left_upper_arm": "left_link3",
        "right_upper_arm": "right_link3",
        "left_elbow": "left_link4",
    },
    # The left arm is redundant: its self-motion at the grasp (the elbow swinging out about the
    # shoulder-wrist line) raises left_j6 to 0.8 rad after 1.52 rad of joint travel, no other
    # joint within 0.30 rad of a limit on the way (models/walkerx/README.md). The pull acts along
    # the mean direction of the elbow's path over that travel, so it projects 5.3 to 8.9 N m onto
    # the self-motion all the way (tests/test_sim_scenarios.py checks the direction on the
    # model). With K_j = 2 N m/rad the joint admittance's equilibrium would lie past the limit
    # (44 N would just reach 0.8 rad): the HQP's bounds stop j6 on it (Fig. 7).
    joint_limit=JointLimitPull(
        link="left_link4",
        direction=(0.194, 0.782, 0.593),
        force_n=80.0,
        joint="left_j6",
        stiffness=2.0,
        why="the mean direction of the left elbow's path along the self-motion that raises left_j6",
    ),
    fmu_name="WalkerXController",
)
