"""The clamping-controller spec for Baxter (models/baxter/robot.py).

    python -m codegen.emit.generate models.baxter.controller:controller_spec --out generated/baxter
    make lib GEN=generated/baxter                       -> build/baxter/libctl.so

How the gains were chosen (WalkerX's, models/walkerx/controller.py, rescaled where Baxter's arms
differ; time constants on the model at dt = 1 ms):
- Sample time: dt = 1 ms, the MuJoCo scene's controller period (Baxter's joint position
  interface takes commands at up to 1 kHz).
- Servo stiffness at the plate: the scene's position servos (kp = 20 rad^-1 x effort: 1000 N m/rad
  on s0-e1, 300 on w0-w2, models/baxter/scene.py) give at the nominal grasp, through the arm's
  Jacobian (1 / (J K_q^-1 J^T) in contact axes), 2.17 kN/m along the plate normal, 1.17 and
  1.11 kN/m along its y and z, 221, 223 and 200 N m/rad about x, y, z; WalkerX's servos give
  6.26, 2.85, 3.98 kN/m and 33, 36, 38 N m/rad there (tests/test_baxter.py recomputes both).
- Internal force (10), (11): the force-controlled directions (K_r = 0) are first-order loops
  whose time constant is B_r over that servo stiffness, so B_r is WalkerX's times the stiffness
  ratio, keeping WalkerX's response times: along the normal 60 x 2.17 / 6.26 = 21 N s/m (30 ms
  on WalkerX's own measure), the shear 5 x 1.17 / 2.85 = 2.0 and 5 x 1.11 / 3.98 = 1.4 N s/m,
  the torsion 0.25 x 221 / 33 = 1.7 N m s/rad. The relative tilt about y and z is held stiffly
  as on WalkerX (K_r = 200 N m/rad, B_r = 40 N m s/rad: 0.2 s, a task-space behaviour that does
  not depend on the servos). PID k_p 0.5, k_i 5 1/s, k_d 5 N s/m as WalkerX.
- Object admittance (8): the spec's defaults, K_a/B_a = 5 1/s (0.2 s), the same 0.4 kg box
  (10 N moves it 12.5 mm); the weight fed forward (the spec's defaults).
- Friction QP (9): mu 0.15, lam 0.01 m (the spec's), the plate's 80 x 100 mm face
  (delta_y, delta_z); normal_force_max 80 N: the squeeze costs 0.54 N m per N on s0 at the
  grasp (tests/test_baxter.py), 43 N m of its 50 at 80 N; the wrist joints carry none of it
  (the plate normal runs along w2's axis through the wrist). The paper's 1.4 kg needs 46 N.
- Joint friction model (13): the URDF's viscous damping 0.7 N m s/rad on every arm joint (the
  scene's joints have it too), no Coulomb friction (the URDF gives 0). Observer K = 50 1/s as
  WalkerX. Armature: robot.ARMATURE, in the spec and the scene alike.
- Joint admittance (14): the spec's defaults (Lambda 0.3 kg m^2, B 4 N m s/rad, K 10 N m/rad),
  WalkerX's; dt B / Lambda = 0.013.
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
        B_r=(21.0, 2.0, 1.4, 1.7, 40.0, 40.0),
        viscous_friction=(VISCOUS,) * 14,
        coulomb_friction=(0.0,) * 14,
        delta_y=robot.PLATE_SIZE[1],
        delta_z=robot.PLATE_SIZE[2],
    )
    spec = dataclasses.replace(spec, **changes)
    spec.validate()
    return spec


assert np.allclose(np.array(_R1a) @ grasp.CONTACT_ROTATION["left"], np.eye(3))
