"""Baxter as the simulation sees it (models/sim_robot.py): the scene built from the composed
URDF (models/baxter/scene.py), the links the scenarios push, the joint-limit pull.

Pushed links, by role (Baxter's link names: s0 turns the upper shoulder, s1 the lower shoulder,
e0 the upper elbow = the upper arm, e1 the lower elbow, w0 the upper forearm = the forearm):
forearm `<side>_upper_forearm`, upper arm `<side>_upper_elbow`, elbow `left_lower_elbow`, each
pushed at its body origin (the joint of its name).

Joint limit (the paper's Fig. 7): the left arm's self-motion at the grasp (the elbow swinging
about the shoulder-wrist line, the plate held) has two directions. One raises left_w1 to its
upper limit 2.094 rad (from 1.395) after 2.30 rad of joint travel, no other joint within
1.09 rad of a limit on the way; the other raises left_s1 to its upper limit 1.047 after
2.52 rad, left_w1 passing within 0.32 rad of its own. The pull takes the first: left_w1 is the
only joint the self-motion meets, as WalkerX's left_j6 (a wrist joint too, its upper limit).
It acts on the elbow (`left_lower_elbow`'s origin, the e1 joint) along the mean direction of its
path over that travel (0.33 m, inward and forward, slightly up), which projects 0.11 to 0.16 N m
per N onto the self-motion all the way (tests/test_baxter.py checks both on the model): 80 N
gives 9-12 N m, and with K_j = 2 N m/rad the joint admittance's equilibrium lies past the
limit (2.30 rad of travel need 35 N), so the HQP's bounds stop left_w1 on it, as on WalkerX.
"""

from __future__ import annotations

from models.baxter import grasp, robot, scene
from models.sim_robot import JointLimitPull, SimRobot

JOINTS = tuple(robot.JOINTS["left"] + robot.JOINTS["right"])
JOINT_LIMIT_DIRECTION = (0.548, -0.775, 0.317)

ROBOT = SimRobot(
    name="baxter",
    controller="models.baxter.controller:controller_spec",
    scene=scene.scene_path,
    joints=JOINTS,
    contact_targets=grasp.contact_targets,
    open_posture=grasp.open_posture,
    box_size=grasp.BOX_SIZE,
    links={
        "left_forearm": "left_upper_forearm",
        "right_forearm": "right_upper_forearm",
        "left_upper_arm": "left_upper_elbow",
        "right_upper_arm": "right_upper_elbow",
        "left_elbow": "left_lower_elbow",
    },
    joint_limit=JointLimitPull(
        link="left_lower_elbow",
        direction=JOINT_LIMIT_DIRECTION,
        force_n=80.0,
        joint="left_w1",
        stiffness=2.0,
        why="the mean direction of the left elbow's path along the self-motion that raises left_w1 to its upper limit"
        " (Baxter's other self-motion direction would raise left_s1, passing left_w1 within 0.32 rad of its limit)",
    ),
    fmu_name="BaxterController",
)
