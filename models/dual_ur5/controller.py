"""The clamping-controller spec for two UR5 arms facing each other (models/dual_ur5/robot.py).

    python -m codegen.emit.generate models.dual_ur5.controller:controller_spec --out /tmp/ur5gen

How the gains were chosen. There is no MuJoCo scene of this robot yet (the issue's simulation
items), so these are estimates from the model and the data sheet, meant to be retuned closed
loop; what is C-level here (generation, build, the C against the Python reference) is tested
(tests/test_dual_ur5.py).
- Sample time: dt = 2 ms, the 500 Hz of a UR e-Series' real-time interface (servoj over RTDE);
  a CB3 streams at 125 Hz (dt = 8 ms, within the spec's range, with the gains below slower by
  the same factor where they are per tick).
- Arms of 6 joints: no null space (codegen/control/hqp.py), so level 2 keeps level 1's answer
  and the joint admittance (14) steers nothing; its spec defaults (Lambda_j 0.3 kg m^2, B_j
  4 N m s/rad, K_j 10 N m/rad, dt B_j / Lambda_j = 0.027) are left: it only has to stay stable.
- Object admittance (8): the WalkerX time constant K_a/B_a = 5 1/s (0.2 s), the same 0.4 kg
  box (the spec's K_a, B_a defaults): 10 N moves it 12.5 mm. The weight is fed forward.
- Internal force (10), (11): a force loop along the squeeze (K_r,x = 0). Its time constant is
  B_r,x over the stiffness the two plates see; a position-controlled UR5 holds its pose about
  4x stiffer at the flange than the WalkerX-like arm (about 8 kN/m against 2 kN/m, an estimate
  from its harmonic drives' ~10^4 N m/rad at the base over a 0.5 m lever), so B_r,x = 240 N s/m
  keeps WalkerX's 30 ms response (60 N s/m at 2 kN/m); the PID (k_p 0.5, k_i 5 1/s) as WalkerX.
  Shear and torsion force-controlled, the plates' relative tilt held stiffly, as WalkerX and for
  the same reason (a stiff relative position makes the arms fight through a rigid box), the
  damping scaled by the same 4.
- Observer (13): K = 50 1/s (a 20 ms estimate), as WalkerX. The URDF carries no joint friction
  and no rotor inertia (UR publishes neither): viscous and Coulomb friction 0, armature 0, so
  the observer reads the joints' friction and the rotors' inertia torques as external torque;
  identify them on the robot before trusting tau_ext_hat (the controller's own loops act on
  the F/T sensors, not on it).
- Friction QP (9): mu 0.15, lam 0.01 m, plates 80 x 100 mm (delta_y, delta_z) as WalkerX;
  normal_force_max 80 N: the squeeze runs along the forearm-to-flange line into the shoulder
  and elbow (150 N m each); the wrists (28 N m) carry only its 50 mm offset moments.
- max_command_lead 0.15 rad, rho 1e-4: as WalkerX (the UR5's velocity limit is 3.15 rad/s).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from codegen.control.spec import ControllerSpec
from models.dual_ur5 import grasp
from models.dual_ur5.robot import robot_spec

# Object axes = world axes at the nominal grasp: its rotation in each contact frame is the
# transpose of that contact frame's orientation there.
_R1a = tuple(map(tuple, grasp.CONTACT_ROTATION["left"].T))
_R2a = tuple(map(tuple, grasp.CONTACT_ROTATION["right"].T))
SERVO_STIFFNESS_RATIO = 4.0  # UR5 flange stiffness over the WalkerX-like arm's (estimate, above)


def controller_spec(**changes) -> ControllerSpec:
    """The dual-UR5 controller spec; keyword arguments replace fields (validated)."""
    r = SERVO_STIFFNESS_RATIO
    spec = ControllerSpec(
        name="dual_ur5",
        robot=robot_spec(),
        object_rotation_in_left=_R1a,
        object_rotation_in_right=_R2a,
        dt=0.002,
        K_r=(0.0, 0.0, 0.0, 0.0, 200.0 * r, 200.0 * r),
        B_r=(60.0 * r, 5.0 * r, 5.0 * r, 0.25 * r, 40.0 * r, 40.0 * r),
        viscous_friction=(0.0,) * 12,
        coulomb_friction=(0.0,) * 12,
        delta_y=0.08,
        delta_z=0.10,
    )
    spec = dataclasses.replace(spec, **changes)
    spec.validate()
    return spec


assert np.allclose(np.array(_R1a) @ grasp.CONTACT_ROTATION["left"], np.eye(3))
