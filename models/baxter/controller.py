"""The clamping-controller spec for Baxter (models/baxter/robot.py).

    python -m codegen.emit.generate models.baxter.controller:controller_spec --out generated/baxter
    make lib GEN=generated/baxter                       -> build/baxter/libctl.so

How the gains were chosen (WalkerX's, models/walkerx/controller.py, rescaled where Baxter's arms
differ; time constants on the model at dt = 1 ms):
- Sample time: dt = 1 ms, the MuJoCo scene's controller period (Baxter's joint position
  interface takes commands at up to 1 kHz).
- Servo stiffness at the plate: the scene's position servos (kp = 40 rad^-1 x effort: 2000 N m/rad
  on s0-e1, 600 on w0-w2, models/baxter/scene.py says why twice WalkerX's ratio) give at the
  nominal grasp, through the arm's Jacobian (1 / (J K_q^-1 J^T) in contact axes), 4.35 kN/m
  along the plate normal, 2.33 and 2.22 kN/m along its y and z, 443, 446 and 400 N m/rad about
  x, y, z; WalkerX's servos give 6.26, 2.85, 3.98 kN/m and 33, 36, 38 N m/rad there
  (tests/test_baxter.py recomputes both).
- Internal force (10), (11): the force-controlled directions (K_r = 0) are first-order loops
  whose time constant is B_r over that servo stiffness, so B_r is WalkerX's times the stiffness
  ratio, keeping WalkerX's response times: along the normal 60 x 4.35 / 6.26 = 42 N s/m, the
  torsion 0.25 x 443 / 33 = 3.4 N m s/rad. The shear twice that rule, 2 x 5 x 2.33 / 2.85 = 8.2
  and 2 x 5 x 2.22 / 3.98 = 5.6 N s/m: at the rule's 4.1 and 2.8 the envelope's 5 ms of latency
  (push-both) made the shear loops ring until the box was lost (2 ms: 0.66 mm of slip, 3 ms:
  26 mm); doubled, 5 ms holds (0.02 mm) and nothing else moved by more than rounding. The
  relative tilt about y and z is held stiffly as on WalkerX (K_r = 200 N m/rad)
  but four times as fast (B_r = 10 N m s/rad: 50 ms instead of 0.2 s): the squeeze yaws Baxter's
  plates through s0's servo deflection (models/baxter/scene.py), and the tilt loop has to take
  that out while a load step raises the squeeze. Measured (generated C, MuJoCo): with B_r = 40
  the 800 g step of optimized tilted the plates until the pads lost two corners and the box
  tipped out of the grip (dropped at 3.9 s); with 20 optimized held but loads-push (the 800 g
  set down during a 5 N downward push, the squeeze 13 -> 73 N) tipped the box 20 mm in the grip;
  with 10 (and 5) both hold (slip 0.03 mm) and push-arm moves the box 0.42 mm.
  PID k_p 0.5, k_i 5 1/s, k_d 5 N s/m as WalkerX.
- Object admittance (8): the spec's defaults, K_a/B_a = 5 1/s (0.2 s), the same 0.4 kg box
  (10 N moves it 12.5 mm); the weight fed forward (the spec's defaults).
- Friction QP (9): mu 0.15, lam 0.01 m (the spec's), the plate's 80 x 100 mm face
  (delta_y, delta_z); normal_force_max 80 N: the squeeze costs 0.54 N m per N on s0 at the
  grasp (tests/test_baxter.py), 43 N m of its 50 at 80 N; the wrist joints carry none of it
  (the plate normal runs along w2's axis through the wrist). The paper's 1.4 kg needs 46 N.
- Joint friction model (13): the URDF's viscous damping 0.7 N m s/rad on every arm joint (the
  scene's joints have it too), no Coulomb friction (the URDF gives 0). Observer K = 50 1/s as
  WalkerX. Armature: robot.ARMATURE, in the spec and the scene alike.
- Joint admittance (14): Lambda 0.6 kg m^2, B 12 N m s/rad, K 10 N m/rad (the spec's K): dt B /
  Lambda = 0.02, natural frequency 4.1 rad/s, overdamped (2.4). WalkerX's (0.3, 4) let the
  joint-limit scenario's 80 N elbow pull (9-12 N m on the self-motion, K_j = 2) swing the arm at
  over 1 rad/s; Baxter's heavier arm (its velocity limits 1.5 rad/s on s0-e1, WalkerX's 3) then
  lagged its commands, the plates tilted off the pads and the box slid 36 mm in the grip
  (MuJoCo). B = 8 gave 2.1 mm, B = 12 with Lambda 0.6 gives 0.5 mm (WalkerX 0.6 mm), left_w1
  still reaching its limit (2.0929 of 2.094 rad) and the other scenarios unchanged.
- max_command_lead 0.15 rad, rho 1e-4, squeeze shaping and grasp loss: the spec's defaults.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from codegen.control.spec import ControllerSpec
from models.baxter import grasp, robot
from models.baxter.robot import robot_spec

# Object axes = base axes at the nominal grasp: its rotation in each contact frame is the
# transpose of that contact frame's orientation there.
_R1a = tuple(map(tuple, grasp.CONTACT_ROTATION["left"].T))
_R2a = tuple(map(tuple, grasp.CONTACT_ROTATION["right"].T))
VISCOUS = 0.7  # [N m s/rad], the URDF's <dynamics damping> of every arm joint


def controller_spec(**changes) -> ControllerSpec:
    """Baxter's controller spec; keyword arguments replace fields (validated)."""
    spec = ControllerSpec(
        name="baxter",
        robot=robot_spec(),
        object_rotation_in_left=_R1a,
        object_rotation_in_right=_R2a,
        dt=0.001,
        K_r=(0.0, 0.0, 0.0, 0.0, 200.0, 200.0),
        B_r=(42.0, 8.2, 5.6, 3.4, 10.0, 10.0),
        viscous_friction=(VISCOUS,) * 14,
        coulomb_friction=(0.0,) * 14,
        delta_y=robot.PLATE_SIZE[1],
        delta_z=robot.PLATE_SIZE[2],
        B_j=(12.0,) * 14,
        Lambda_j=(0.6,) * 14,
    )
    spec = dataclasses.replace(spec, **changes)
    spec.validate()
    return spec


assert np.allclose(np.array(_R1a) @ grasp.CONTACT_ROTATION["left"], np.eye(3))
