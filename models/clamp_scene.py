"""The parts of a clamping scene every robot shares (models/sim_robot.py names them): the box
and its hand-over weld, the pads and their contact pairs, the loads, the table, the position
servos, the sensors and the keyframe `grasp`. A robot's scene module supplies its body tree
(models/mjcf_writer.py), where the pads sit on its plates, its servo gains and the box pose.

Contact model (models/walkerx/README.md): each plate touches the box through four contact
points, pad spheres of radius PAD_RADIUS at the corners of the plate's contact face (their
surfaces on the face), paired only with the box, condim 3 (sliding friction mu* = 0.2),
elliptic cones, impratio 100.
"""

from __future__ import annotations

import numpy as np

from models.description import RobotDescription, box_inertia
from models.mjcf_writer import joint_order, robot_bodies
from models.xmlfmt import num, nums

TIMESTEP = 0.0005  # physics step [s]; the controller runs at 1 ms
TRUE_MU = 0.2  # sliding friction plate-box
TRUE_LAMBDA = 0.0133  # torsional friction [m]
# The four pad spheres at the corners of a plate's contact face, as fractions of the face's
# half-sides along the contact's y and z axes.
PAD_CORNERS = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))
PAD_CONDIM = 3
PAD_TORSION = 0.0  # [m] per point: the torsion comes from the spread of the corners
PAD_ROLLING = 0.0  # [m] per point
IMPRATIO = 100.0  # frictional-to-normal impedance ratio of the elliptic cones
PAD_RADIUS = 0.01  # [m]
CONTACT_SOLREF = (0.005, 1.0)
CONTACT_SOLIMP = (0.95, 0.99, 0.001)
LOAD_MASSES = (("load_800g", 0.8, (0.12, 0.20, 0.05)), ("load_200g", 0.2, (0.10, 0.16, 0.03)))  # name, kg, size
LOAD_FRICTION = 1.0  # load-box and load-load (the box geom keeps MuJoCo's default 1)
LOAD_SOLREF = (0.005, 1.0)
# The table under the box: a static body whose top is the box's bottom face at the grasp, out of
# collision in the file (contype 0; sim/plant.py turns it on for a start from the table).
TABLE = "table"
TABLE_FRICTION = 0.6  # box on table
# The hand-over: a weld of the box to the world, active in the keyframe, that holds the box in
# place while the plates build up their squeeze; the simulator releases it (a person letting go).
SUPPORT = "object_support"


def pad_names(side: str) -> list[str]:
    """The pad geoms of one plate ('left' or 'right'), one per corner of its contact face."""
    return [f"{side}_pad{k}" for k in range(len(PAD_CORNERS))]


def pad_geoms(side: str, centres) -> list[str]:
    """MJCF lines of one plate's pad spheres at `centres` (one per PAD_CORNERS entry, in the
    plate body's frame: each centre PAD_RADIUS behind the contact face)."""
    return [
        f'<geom name="{name}" type="sphere" size="{num(PAD_RADIUS)}" pos="{nums(centre)}"'
        ' contype="0" conaffinity="0" mass="0" group="3" rgba="0 0 0 0"/>'
        for name, centre in zip(pad_names(side), centres)
    ]


def scene_xml(
    *,
    model_name: str,
    desc: RobotDescription,
    attach,
    joint_names: list[str],
    servo: dict,
    q_grasp: np.ndarray,
    box_pos: np.ndarray,
    box_quat: np.ndarray,
    box_size: tuple[float, float, float],
    box_mass: float,
    floor_z: float,
    loads_parked: tuple,
    table_size: tuple[float, float, float],
    light_pos: str,
    header: str,
) -> str:
    """The scene's MJCF text. servo: joint -> (kp, kv); the ctrl and force ranges are the
    joint's range and effort. loads_parked: each load's parked position (LOAD_MASSES order)."""
    joints = {j.name: j for j in desc.revolute_joints()}
    half = np.asarray(box_size) / 2
    I = box_inertia(box_mass, *box_size)
    out = [
        f"<!-- {header} -->",
        f'<mujoco model="{model_name}">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        # jacobian="sparse": the same equations in sparse linear algebra, 18 % less wall time of a
        # closed-loop run here (9.0x -> 10.6x real time); results move at rounding level only.
        f'  <option timestep="{num(TIMESTEP)}" integrator="implicitfast" cone="elliptic" impratio="{num(IMPRATIO)}"'
        ' jacobian="sparse"/>',
        '  <visual><global offwidth="1280" offheight="960"/></visual>',
        "  <worldbody>",
        f'    <light name="sun" pos="{light_pos}" dir="-0.3 0 -1" directional="true"/>',
        f'    <geom name="floor" type="plane" pos="0 0 {num(floor_z)}" size="2 2 0.05" rgba="0.8 0.8 0.8 1"/>',
    ]
    out += robot_bodies(desc, attach, indent=4)
    out += [
        f'    <body name="object" pos="{nums(box_pos)}" quat="{nums(box_quat)}">',
        '      <freejoint name="object_free"/>',
        f'      <inertial pos="0 0 0" mass="{num(box_mass)}" diaginertia="{nums((I[0][0], I[1][1], I[2][2]))}"/>',
        f'      <geom name="object_geom" type="box" size="{nums(half)}" mass="0" rgba="0.8 0.6 0.3 1"/>',
        '      <site name="object" pos="0 0 0" size="0.01"/>',
        "    </body>",
    ]
    for (name, mass, size), parked in zip(LOAD_MASSES, loads_parked):
        Il = box_inertia(mass, *size)
        out += [
            f'    <body name="{name}" pos="{nums(parked)}">',
            f'      <freejoint name="{name}_free"/>',
            f'      <inertial pos="0 0 0" mass="{num(mass)}" diaginertia="{nums((Il[0][0], Il[1][1], Il[2][2]))}"/>',
            f'      <geom name="{name}_geom" type="box" size="{nums(np.asarray(size) / 2)}" mass="0"'
            f' friction="{num(LOAD_FRICTION)} 0.005 0.0001" solref="{nums(LOAD_SOLREF)}" rgba="0.3 0.5 0.8 1"/>',
            "    </body>",
        ]
    table_pos = np.asarray(box_pos, float) - np.array([0.0, 0.0, half[2] + table_size[2] / 2])
    out += [
        f'    <body name="{TABLE}" pos="{nums(table_pos)}">',
        f'      <geom name="{TABLE}_top" type="box" size="{nums(np.asarray(table_size) / 2)}"'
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
        j, (kp, kv) = joints[name], servo[name]
        out.append(
            f'    <position name="{name}" joint="{name}" kp="{num(kp)}" kv="{num(kv)}"'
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
    tree = joint_order(desc)  # the robot's qpos in MuJoCo's order (the tree's), its other joints fixed
    if sorted(tree) != sorted(joint_names):
        raise ValueError(f"{model_name}: the description's joints {tree} are not the controller's {joint_names}")
    grasp_of = dict(zip(joint_names, q_grasp))
    qpos = [grasp_of[n] for n in tree] + list(box_pos) + list(box_quat)
    for pos in loads_parked:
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
