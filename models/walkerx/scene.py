"""The MuJoCo scene around the WalkerX-like robot: servos, sensors, the box and its contacts.

Contact model (see README.md): each plate touches the box through four contact points, pad
spheres of radius PAD_RADIUS at the corners of the plate's contact face (their surfaces on the
face), paired only with the box, condim 3 (sliding friction mu* = 0.2), elliptic cones,
impratio 100. Moments in the face come from how the normal force spreads over the corners
(centre of pressure bounded by the face, (9f), (9g)); the torsion capacity is the corners'
sliding friction at their lever arm, mu* r = 0.0128 m, close to the paper's lambda*.
"""

from __future__ import annotations

import numpy as np

from models.description import RobotDescription, box_inertia
from models.mjcf_writer import robot_bodies
from models.walkerx import arms, grasp
from models.xmlfmt import num, nums

TIMESTEP = 0.0005  # physics step [s]; the controller runs at 1 ms
TRUE_MU = 0.2  # sliding friction plate-box
TRUE_LAMBDA = 0.0133  # torsional friction [m]
# Each plate touches the box through four pad spheres at the corners of its contact face
# (fractions of the half-sides along plate x = contact y and plate z = contact z): moments about
# the contact's y and z axes come from how the normal force spreads over them, so the centre of
# pressure is bounded by the face, as in (9f), (9g), without eating into the friction cone; the
# torsion capacity is the corners' sliding friction at their lever arm, mu* r = 0.2 x 0.064 m =
# 0.0128 m, the paper's lambda* = 0.0133 m to 4 %. Condim 3: sliding friction only per point.
PAD_CORNERS = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))
PAD_CONDIM = 3
PAD_TORSION = 0.0  # [m] per point: the torsion comes from the spread of the corners
PAD_ROLLING = 0.0  # [m] per point
# Frictional-to-normal impedance ratio of the elliptic cones (see README.md: creep).
IMPRATIO = 100.0
# [m] small: the contact point is the projection of the sphere's centre onto the box face, so
# it walks PAD_RADIUS * tilt when the plate tilts; 1 cm keeps it within 1 mm of the centre.
PAD_RADIUS = 0.01
CONTACT_SOLREF = (0.005, 1.0)
CONTACT_SOLIMP = (0.95, 0.99, 0.001)
# Position servos [N m/rad], [N m s/rad]: stiff and well damped on the reflected inertias.
SERVO_KP = [600.0, 600.0, 300.0, 300.0, 40.0, 40.0, 40.0]
SERVO_KV = [20.0, 20.0, 10.0, 10.0, 1.2, 1.2, 1.2]
FLOOR_Z = -1.0  # [m] below the torso origin
# Loads stacked on the box by the load scenarios (real bodies with free joints). They start
# parked on the floor out of the robot's reach; sim/disturbances.py sets each one down on the
# top of the box (the 200 g one on the 800 g one) at its scheduled time.
LOADS = (  # name, mass [kg], full size x, y, z [m], parked position [m]
    ("load_800g", 0.8, (0.12, 0.20, 0.05), (0.9, 0.5, FLOOR_Z + 0.025)),
    ("load_200g", 0.2, (0.10, 0.16, 0.03), (0.9, -0.5, FLOOR_Z + 0.015)),
)
LOAD_FRICTION = 1.0  # load-box and load-load (the box geom keeps MuJoCo's default 1)
LOAD_SOLREF = (0.005, 1.0)
# The table under the box (pick-place starts with the box resting on it): a static body whose
# top is the box's bottom face at the grasp. Out of collision in the file (contype 0): the
# paper's scenarios start with the box on its hand-over weld and never touch it; the simulation
# turns its collision on for a start from the table (sim/plant.py).
TABLE = "table"
TABLE_SIZE = (0.30, 0.40, 0.03)  # full x, y, z [m]
TABLE_FRICTION = 0.6  # box on table
# The hand-over: a weld of the box to the world, active in the keyframe, that holds the box in
# place while the plates build up their squeeze; the simulator releases it (a person letting go).
SUPPORT = "object_support"


def pad_names(side: str) -> list[str]:
    """The pad geoms of one plate ('left' or 'right'), one per corner of its contact face."""
    return [f"{side}_pad{k}" for k in range(len(PAD_CORNERS))]


def _attach(link: str) -> list[str]:
    for side, sign in (("left", 1.0), ("right", -1.0)):
        if link == f"{side}_plate":
            half = arms.PLATE_SIZE[1] / 2
            out = []
            for name, (cx, cz) in zip(pad_names(side), PAD_CORNERS):
                centre = (cx * arms.PLATE_SIZE[0] / 2, sign * (PAD_RADIUS - half), cz * arms.PLATE_SIZE[2] / 2)
                out.append(
                    f'<geom name="{name}" type="sphere" size="{num(PAD_RADIUS)}" pos="{nums(centre)}"'
                    ' contype="0" conaffinity="0" mass="0" group="3" rgba="0 0 0 0"/>'
                )
            return out
    return []


def scene_xml(
    desc: RobotDescription,
    joint_names: list[str],
    q_grasp: np.ndarray,
    box_pos: np.ndarray,
    box_quat: np.ndarray,
    header: str,
) -> str:
    joints = {j.name: j for j in desc.revolute_joints()}
    half = np.asarray(grasp.BOX_SIZE) / 2
    I = box_inertia(grasp.BOX_MASS, *grasp.BOX_SIZE)
    out = [
        f"<!-- {header} -->",
        '<mujoco model="walkerx_scene">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        # jacobian="sparse": the same equations in sparse linear algebra, 18 % less wall time of a
        # closed-loop run here (9.0x -> 10.6x real time); results move at rounding level only.
        f'  <option timestep="{num(TIMESTEP)}" integrator="implicitfast" cone="elliptic" impratio="{num(IMPRATIO)}"'
        ' jacobian="sparse"/>',
        '  <visual><global offwidth="1280" offheight="960"/></visual>',
        "  <worldbody>",
        '    <light name="sun" pos="0.5 0 1.5" dir="-0.3 0 -1" directional="true"/>',
        f'    <geom name="floor" type="plane" pos="0 0 {num(FLOOR_Z)}" size="2 2 0.05" rgba="0.8 0.8 0.8 1"/>',
    ]
    out += robot_bodies(desc, _attach, indent=4)
    out += [
        f'    <body name="object" pos="{nums(box_pos)}" quat="{nums(box_quat)}">',
        '      <freejoint name="object_free"/>',
        f'      <inertial pos="0 0 0" mass="{num(grasp.BOX_MASS)}" diaginertia="{nums((I[0][0], I[1][1], I[2][2]))}"/>',
        f'      <geom name="object_geom" type="box" size="{nums(half)}" mass="0" rgba="0.8 0.6 0.3 1"/>',
        '      <site name="object" pos="0 0 0" size="0.01"/>',
        "    </body>",
    ]
    for name, mass, size, parked in LOADS:
        Il = box_inertia(mass, *size)
        out += [
            f'    <body name="{name}" pos="{nums(parked)}">',
            f'      <freejoint name="{name}_free"/>',
            f'      <inertial pos="0 0 0" mass="{num(mass)}" diaginertia="{nums((Il[0][0], Il[1][1], Il[2][2]))}"/>',
            f'      <geom name="{name}_geom" type="box" size="{nums(np.asarray(size) / 2)}" mass="0"'
            f' friction="{num(LOAD_FRICTION)} 0.005 0.0001" solref="{nums(LOAD_SOLREF)}" rgba="0.3 0.5 0.8 1"/>',
            "    </body>",
        ]
    table_pos = np.asarray(box_pos, float) - np.array([0.0, 0.0, half[2] + TABLE_SIZE[2] / 2])
    out += [
        f'    <body name="{TABLE}" pos="{nums(table_pos)}">',
        f'      <geom name="{TABLE}_top" type="box" size="{nums(np.asarray(TABLE_SIZE) / 2)}"'
        f' contype="0" conaffinity="0" friction="{num(TABLE_FRICTION)} 0.005 0.0001" rgba="0.55 0.45 0.35 1"/>',
        "    </body>",
        "  </worldbody>",
        "  <equality>",
        f'    <weld name="{SUPPORT}" body1="object" active="true" solref="0.002 1"/>',
        "  </equality>",
        "  <contact>",
    ]
    for side in ("left", "right"):
        for k, pad in enumerate(pad_names(side)):
            out.append(
                f'    <pair name="{side}_grip{k}" geom1="{pad}" geom2="object_geom" condim="{PAD_CONDIM}"'
                f' friction="{nums((TRUE_MU, TRUE_MU, PAD_TORSION, PAD_ROLLING, PAD_ROLLING))}"'
                f' solref="{nums(CONTACT_SOLREF)}" solimp="{nums(CONTACT_SOLIMP)}"/>'
            )
    out += ["  </contact>", "  <actuator>"]
    for name in joint_names:
        j, k = joints[name], int(name[-1]) - 1
        out.append(
            f'    <position name="{name}" joint="{name}" kp="{num(SERVO_KP[k])}" kv="{num(SERVO_KV[k])}"'
            f' ctrlrange="{num(j.lower)} {num(j.upper)}" forcerange="{num(-j.effort)} {num(j.effort)}"/>'
        )
    out += ["  </actuator>", "  <sensor>"]
    for side in ("left", "right"):
        out.append(f'    <force name="{side}_ft_force" site="{side}_ft"/>')
        out.append(f'    <torque name="{side}_ft_torque" site="{side}_ft"/>')
    for name in joint_names:
        out.append(f'    <jointpos name="{name}_q" joint="{name}"/>')
    for name in joint_names:
        out.append(f'    <jointvel name="{name}_dq" joint="{name}"/>')
    for name in joint_names:
        out.append(f'    <jointactuatorfrc name="{name}_tau" joint="{name}"/>')
    qpos = list(q_grasp) + list(box_pos) + list(box_quat)
    for _, _, _, pos in LOADS:
        qpos += list(pos) + [1.0, 0.0, 0.0, 0.0]  # parked, upright
    out += [
        '    <framepos name="object_pos" objtype="site" objname="object"/>',
        '    <framequat name="object_quat" objtype="site" objname="object"/>',
        "  </sensor>",
        "  <keyframe>",
        f'    <key name="grasp" qpos="{nums(qpos)}" ctrl="{nums(q_grasp)}"/>',
        "  </keyframe>",
        "</mujoco>",
    ]
    return "\n".join(out) + "\n"
