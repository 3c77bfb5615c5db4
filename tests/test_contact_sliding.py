"""What MuJoCo's soft contacts do when a squeezed box starts to slide, with the pads' contact model
of every clamping scene (models/clamp_scene.py), and no controller: a 0.4 kg box between two
plates on slide joints, each pressed by a constant-rate falling force through four corner pads.

The README's friction-estimate section and models/walkerx/controller.py put the probes' single
ticks without contact (contact_lost_ms) down to this: while the box sticks every pad touches it,
and from the first tens of micrometres of its slide a plate loses all its pads on single steps
(the soft contact's penetration at these forces is micrometres). A MuJoCo version or contact
model that changes this should make those statements be measured again.
"""

from __future__ import annotations

import mujoco
import numpy as np

from models.clamp_scene import CONTACT_SOLIMP, CONTACT_SOLREF, IMPRATIO, PAD_RADIUS, TIMESTEP
from models.xmlfmt import num, nums
from sim.runner import GripForces

BOX_MASS = 0.4  # [kg]
BOX_HALF = (0.1, 0.14, 0.1)  # [m], the plates squeeze along y
MU = 0.3
PAD_XZ = ((0.04, 0.05), (-0.04, 0.05), (0.04, -0.05), (-0.04, -0.05))  # [m] on each plate
RATE = 1.6  # [1/s] relative fall of the squeeze, as a friction probe lowers it


def _model() -> mujoco.MjModel:
    plates = ""
    for side, y in (("left", 1.0), ("right", -1.0)):
        pads = "".join(
            f'<geom name="{side}_pad{k}" type="sphere" size="{num(PAD_RADIUS)}" pos="{x} 0 {z}" mass="0"'
            ' contype="0" conaffinity="0"/>'
            for k, (x, z) in enumerate(PAD_XZ)
        )
        plates += (
            f'<body name="{side}" pos="0 {y * (BOX_HALF[1] + PAD_RADIUS)} 0">'
            f'<joint name="{side}j" type="slide" axis="0 1 0" damping="50"/>'
            f'<inertial pos="0 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>{pads}</body>'
        )
    pairs = "".join(
        f'<pair geom1="{side}_pad{k}" geom2="object_geom" condim="3" friction="{MU} {MU} 0 0 0"'
        f' solref="{nums(CONTACT_SOLREF)}" solimp="{nums(CONTACT_SOLIMP)}"/>'
        for side in ("left", "right")
        for k in range(len(PAD_XZ))
    )
    xml = (
        f'<mujoco><option timestep="{num(TIMESTEP)}" integrator="implicitfast" cone="elliptic"'
        f' impratio="{num(IMPRATIO)}"/><worldbody>{plates}'
        f'<body name="boxb"><freejoint/><geom name="object_geom" type="box" size="{nums(BOX_HALF)}"'
        f' mass="{BOX_MASS}" contype="0" conaffinity="0"/></body></worldbody>'
        f'<contact>{pairs}</contact><actuator><motor joint="leftj"/><motor joint="rightj"/></actuator></mujoco>'
    )
    return mujoco.MjModel.from_xml_string(xml)


def test_a_sliding_box_loses_a_plates_contacts_on_single_steps():
    m = _model()
    d = mujoco.MjData(m)
    grip = GripForces(m)  # what the closed loop's contact_lost_ms counts
    z_adr = m.jnt_qposadr[2] + 2  # the box's height
    need = BOX_MASS * 9.81 / (2 * MU)  # per plate
    hold_s = 0.5
    z0 = None
    stuck_touching, first_loss_slide = [], None
    for k in range(int(2.0 / TIMESTEP)):
        t = k * TIMESTEP
        force = 2 * need * np.exp(-RATE * max(0.0, t - hold_s))
        d.ctrl[:] = (-force, force)  # each plate pushed towards the box
        mujoco.mj_step(m, d)
        touching = grip(d)[1].min()  # the pads of the plate with fewer in contact
        if t < 0.4:
            continue
        if z0 is None:
            z0 = d.qpos[z_adr]
        slid = z0 - d.qpos[z_adr]
        if force >= 1.1 * need:
            stuck_touching.append(touching)
        if touching == 0 and first_loss_slide is None:
            first_loss_slide = slid
        if slid > 0.005:
            break
    assert slid > 0.005, "the box did not slide once the squeeze fell below what it needs"
    assert min(stuck_touching) == 4, "a plate lost a pad while the squeeze held the box with 10 % to spare"
    assert first_loss_slide is not None, "no step without a plate's contacts in a 5 mm slide"
    assert 0.0 < first_loss_slide < 2e-4, f"the first step without contact came after {first_loss_slide * 1e3:.3f} mm"
