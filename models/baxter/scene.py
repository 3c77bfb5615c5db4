"""Baxter's MuJoCo scene, made from the composed URDF (models/baxter/robot.py) when stale.

    python -m models.baxter.scene      write build/models/baxter/baxter_scene.xml if it changed

The bodies come from the URDF's kinematics and inertias (models/urdf_reader.py ->
models/mjcf_writer.py): the package's meshes are DAE, which MuJoCo cannot load, so the visual
geoms are the URDF's primitive collision shapes plus a box for the torso, none of them in
collision (as WalkerX's). head_pan and the finger joints are fixed at their locked values
(robot.LOCKED), as the controller's model holds them. At each gripper endpoint hang the F/T
sensor body (site `<side>_ft`) and the plate body below it, rigidly, with the plate's four pads
and the contact site `<side>_contact` on its face: the same links, masses and frames as the
controller's URDF. Box, pads, loads, table, servos, sensors and keyframe: models/clamp_scene.py,
with WalkerX's contact model (true mu 0.2, condim 3, elliptic cones, impratio 100, 0.5 ms).

Servos (position actuators, kp [N m/rad], kv [N m s/rad]): kp = EFFORT_TO_KP x the joint's
effort limit, 2000 on the 50 N m shoulder and elbow joints and 600 on the 15 N m wrist joints
(the effort reached 25 mrad off the command); kv = kp / 15 s, a 67 ms first-order position
response: damping ratio 0.88 on s0 (its reflected inertia 2.84 kg m^2 at the grasp), 1.2-3.6 on the others
(with WalkerX's kp / 30 s, 0.44 on s0: while the plates squeezed the welded box the arms rang at
40-50 Hz, the squeeze swinging 10-42 N and the shear +-3 N; now 10.0-10.2 N, 0.2 N; MuJoCo);
forcerange the URDF's effort limits. Twice WalkerX's ratio (20,
its servos reach their effort 0.05 rad off), for a reason of Baxter's geometry: the squeeze runs
0.54 m from s0's (vertical) axis, so s0's servo deflection yaws each plate by 0.54 / kp_s0 per N
of squeeze (the compliance coupling J K^-1 J^T at the grasp: 420 urad/N about the contact z at
kp 2000, 840 at kp 1000; tests/test_baxter.py), and the 1 cm pads at the plate corners lift at
a few mrad of tilt. With kp = 20 x effort the 800 g load step raised the squeeze 13 -> 45 N, the
plates yawed 15-20 mrad, the pads came off two corners and the box tipped out of the grip
(MuJoCo, optimized, dropped at 3.9 s, whatever the moment-loop damping); with 40 x effort it
holds (models/baxter/controller.py).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from models import clamp_grasp, clamp_scene, robot_data
from models.baxter import grasp, robot
from models.clamp_scene import PAD_CORNERS, PAD_RADIUS, pad_geoms
from models.urdf_reader import read_urdf
from models.xmlfmt import nums

SCENE = robot.CACHE / "baxter_scene.xml"
JOINTS = robot.JOINTS["left"] + robot.JOINTS["right"]
EFFORT_TO_KP = 40.0  # [1/rad]
KV_OVER_KP = 1.0 / 15.0  # [s]
FLOOR_Z = -0.93  # [m] below the base frame (Baxter on its pedestal)
# The loads start parked on the floor beyond the arms' reach (sim/disturbances.py places them).
LOADS_PARKED = ((1.5, 0.5, FLOOR_Z + 0.025), (1.5, -0.5, FLOOR_Z + 0.015))
TABLE_SIZE = (0.30, 0.40, 0.03)  # full x, y, z [m]
ARM_COLOR = (0.65, 0.15, 0.15, 1.0)
TORSO_BOX = ((0.30, 0.36, 0.60), (-0.06, 0.0, 0.10))  # visual box of the torso: size, centre [m]


def description():
    """The RobotDescription of the composed URDF, the locked joints fixed at their values."""
    sites = {f"{side}_ft": (f"{side}_ft",) for side in ("left", "right")}
    armature = {j: a for side in ("left", "right") for j, a in zip(robot.JOINTS[side], robot.ARMATURE)}
    return read_urdf(robot.urdf_text(), dict(robot.LOCKED), ARM_COLOR, sites, armature)


def _attach(link: str) -> list[str]:
    if link == "torso":
        size, centre = TORSO_BOX
        return [
            f'<geom name="torso_box" type="box" size="{nums(np.asarray(size) / 2)}" pos="{nums(centre)}"'
            ' rgba="0.3 0.3 0.32 1" contype="0" conaffinity="0" mass="0" group="1"/>'
        ]
    for side in ("left", "right"):
        if link == f"{side}_ft":
            return [
                f'<geom name="{side}_ft_geom" type="cylinder" size="{nums((robot.FT_RADIUS, robot.FT_LENGTH / 2))}"'
                ' rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0" mass="0" group="1"/>'
            ]
        if link == f"{side}_plate":
            t, sy, sz = robot.PLATE_SIZE  # plate axes = contact axes, the face at x = -t / 2
            centres = [(PAD_RADIUS - t / 2, cy * sy / 2, cz * sz / 2) for cy, cz in PAD_CORNERS]
            return [
                f'<geom name="{side}_plate_geom" type="box" size="{nums(np.asarray(robot.PLATE_SIZE) / 2)}"'
                ' rgba="0.25 0.3 0.35 1" contype="0" conaffinity="0" mass="0" group="1"/>',
                *pad_geoms(side, centres),
            ]
    return []


def box_pose(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Box centre [m] and orientation (w, x, y, z) midway between the two contact frames at q."""
    import pinocchio as pin

    model, idx = robot.robot_spec(nominal=False).numeric_model()
    data = model.createData()
    qp = pin.neutral(model)
    qp[idx] = q
    pin.framesForwardKinematics(model, data, qp)
    p = [data.oMf[model.getFrameId(f"{side}_contact")].translation for side in ("left", "right")]
    return np.round((p[0] + p[1]) / 2, 6), np.array([1.0, 0.0, 0.0, 0.0])


def scene_text() -> str:
    q = np.array(grasp.NOMINAL_Q)
    box_pos, box_quat = box_pose(q)
    servo = {}
    for j in description().revolute_joints():
        kp = EFFORT_TO_KP * j.effort
        servo[j.name] = (kp, kp * KV_OVER_KP)
    header = (
        f"generated by models/baxter/scene.py from {robot_data.origin(robot.BAXTER_URDF)}"
        " and models/baxter/{robot,grasp,scene}.py; do not edit"
    )
    return clamp_scene.scene_xml(
        model_name="baxter_scene",
        desc=description(),
        attach=_attach,
        joint_names=list(JOINTS),
        servo=servo,
        q_grasp=q,
        box_pos=box_pos,
        box_quat=box_quat,
        box_size=grasp.BOX_SIZE,
        box_mass=grasp.BOX_MASS,
        floor_z=FLOOR_Z,
        loads_parked=LOADS_PARKED,
        table_size=TABLE_SIZE,
        light_pos="0.6 0 1.5",
        header=header,
    )


@functools.lru_cache(maxsize=1)
def scene_path() -> Path:
    """build/models/baxter/baxter_scene.xml, rewritten only when its text changes."""
    return clamp_grasp.write_if_changed(SCENE, scene_text())


if __name__ == "__main__":
    print(scene_path())
