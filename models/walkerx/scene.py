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

from models import clamp_scene
from models.clamp_scene import (  # noqa: F401  (the shared contact model, re-exported)
    CONTACT_SOLIMP,
    CONTACT_SOLREF,
    IMPRATIO,
    LOAD_FRICTION,
    LOAD_SOLREF,
    PAD_CONDIM,
    PAD_CORNERS,
    PAD_RADIUS,
    PAD_ROLLING,
    PAD_TORSION,
    SUPPORT,
    TABLE,
    TABLE_FRICTION,
    TIMESTEP,
    TRUE_LAMBDA,
    TRUE_MU,
    pad_geoms,
    pad_names,
)
from models.description import RobotDescription
from models.walkerx import arms, grasp

# Each plate touches the box through four pad spheres at the corners of its contact face
# (fractions of the half-sides along plate x = contact y and plate z = contact z): moments about
# the contact's y and z axes come from how the normal force spreads over them, so the centre of
# pressure is bounded by the face, as in (9f), (9g), without eating into the friction cone; the
# torsion capacity is the corners' sliding friction at their lever arm, mu* r = 0.2 x 0.064 m =
# 0.0128 m, the paper's lambda* = 0.0133 m to 4 %. Condim 3: sliding friction only per point.
# Pads of radius 1 cm: the contact point is the projection of the sphere's centre onto the box
# face, so it walks PAD_RADIUS * tilt when the plate tilts; 1 cm keeps it within 1 mm.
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
assert tuple(load[:3] for load in LOADS) == clamp_scene.LOAD_MASSES
# The table under the box (pick-place starts with the box resting on it): a static body whose
# top is the box's bottom face at the grasp. Out of collision in the file (contype 0): the
# paper's scenarios start with the box on its hand-over weld and never touch it; the simulation
# turns its collision on for a start from the table (sim/plant.py).
TABLE_SIZE = (0.30, 0.40, 0.03)  # full x, y, z [m]


def _attach(link: str) -> list[str]:
    for side, sign in (("left", 1.0), ("right", -1.0)):
        if link == f"{side}_plate":
            half = arms.PLATE_SIZE[1] / 2
            centres = [
                (cx * arms.PLATE_SIZE[0] / 2, sign * (PAD_RADIUS - half), cz * arms.PLATE_SIZE[2] / 2)
                for cx, cz in PAD_CORNERS
            ]
            return pad_geoms(side, centres)
    return []


def scene_xml(
    desc: RobotDescription,
    joint_names: list[str],
    q_grasp: np.ndarray,
    box_pos: np.ndarray,
    box_quat: np.ndarray,
    header: str,
) -> str:
    return clamp_scene.scene_xml(
        model_name="walkerx_scene",
        desc=desc,
        attach=_attach,
        joint_names=joint_names,
        servo={n: (SERVO_KP[int(n[-1]) - 1], SERVO_KV[int(n[-1]) - 1]) for n in joint_names},
        q_grasp=q_grasp,
        box_pos=box_pos,
        box_quat=box_quat,
        box_size=grasp.BOX_SIZE,
        box_mass=grasp.BOX_MASS,
        floor_z=FLOOR_Z,
        loads_parked=tuple(load[3] for load in LOADS),
        table_size=TABLE_SIZE,
        light_pos="0.5 0 1.5",
        header=header,
    )
