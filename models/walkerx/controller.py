"""The clamping-controller spec for the WalkerX-like robot.

How the gains were chosen (time constants on the model at dt = 1 ms; closed-loop checks are in
the simulation tests):
- Object admittance (8): K_a/B_a = 5 1/s (0.2 s) in translation and rotation, soft enough to
  follow a hand's push (10 N -> 12.5 mm); without the weight feed-forward (below) the 0.4 kg box
  would sag 4.9 mm under its weight.
- Internal force (10), (11): the squeeze direction has no stiffness (K_r,x = 0), so it is a
  force loop: with the servos' stiffness of about 2 kN/m per arm at the plate, B_r,x = 60 N s/m
  gives a 30 ms first-order force response; the PID (k_p 0.5, k_i 5 1/s) removes the residual
  error in about 0.2 s; k_d = 5 N s/m damps the relative motion.
  The internal shear (y, z) is force-controlled too (K_r = 0, B_r = 5 N s/m, a fast loop): with
  a rigid box the plates' relative position is not free, and a stiffness on it turned any
  relative drift (servo deflection under an arm pull, a slip) into unequal load sharing: one
  plate then carried up to 2/3 of the weight at 95 % of its true friction and slipped, in steps,
  at every arm pull (MuJoCo push-arm: 8 mm with K_r = 400 N/m, B_r = 200 N s/m).
  The internal moments about the plates' y and z axes keep their relative orientation stiffly
  (K_r = 200 N m/rad, B_r = 40 N m s/rad, 0.2 s): with K_r = 20 N m/rad the moment loop let the
  pads' centre of pressure run to a plate edge when the squeeze fell after a push, and the box
  tipped out (MuJoCo push-box, end of the downward push). The torsion about the normal (x) is
  force-controlled instead (K_r = 0, B_r = 0.25 N m s/rad): a pull on one arm twists its plate,
  and a stiff relative orientation made the two arms fight through the box; the pads' corners
  carry torsion and shear at once, and at 2x push-arm 1.96 N of shear with 0.065 N m of torsion
  on 13.4 N slipped (9.8 + 4.9 N of the true cone's 13.4): 5.7 mm of slip at 2x push-arm and
  6.7 mm at 2x push-arms-opposite with K_r = 200, B_r = 40; 0.03 and 0.01 mm now.
- W_r,d = E w* (internal_wrench_full, codegen/control/internal_admittance.py): QP (9) shares the
  weight unequally between the plates when a push along the squeeze axis loads one plate more;
  with only S_x W*_r,dx the shear loop kept the sharing equal, the lighter-pressed plate carried
  half the weight at the true cone (10 N push along y: 9.8 N on it, 1.96 N of shear) and the box
  slid 12.4 mm. With the QP's sharing: 0.06 mm, and every one of the 26 push directions at 10 N
  holds (10 of 26 slipped more than 3 mm).
- Weight feed-forward (codegen/control/weight_feedforward.py), the spec's defaults: the weight
  known 0.2 s after it settles at the grasp, a later load adopted 1 s after it settles, over
  0.3 s. Measured: optimized's final box offset 0.05 mm (the paper's (8) sags 4.9 mm for the box
  and 9.8 + 2.5 mm more for the loads); box pushes with their 0.5 s plateaus are not adopted.
- Observer (13): K = 50 1/s, a 20 ms estimate: fast against pushes, slow against sensor noise.
- Joint admittance (14): Lambda 0.3 kg m^2, B 4 N m s/rad, K 10 N m/rad: natural frequency
  5.8 rad/s, damping ratio 0.37 on the null space, dt B/Lambda = 0.013 (far from 2).
- rho = 1e-4: removes the singular directions' blow-up without biasing the task (1e-4 of J^T J).
- Squeeze shaping (codegen/control/squeeze_shaping.py), the spec's defaults: the QP's target
  low-passed over 20 ms, led by 0.05 s times its rise, its peak held 0.5 s then let down at
  20 N/s. Measured (generated C, MuJoCo, controller mu 0.15): true mu 0.155 now holds through the
  1.4 kg of optimized (slip 0.44 mm; it dropped at 4.4 s), 10 N box pushes hold (push-box x2:
  1.1 mm); a lead of 0.08 s held 0.155 at 0.06 mm but raised tau_l_hat during box pushes to 11 %
  of push-arm's peak (0.05 s: 9.4 %); the mean squeeze of optimized's load phases stays within
  2 % of m g / (2 mu), within 9 % with typical sensor noise.
- Grasp loss (codegen/control/grasp_loss.py), the spec's defaults: armed at 80 % of the target,
  lost after 10 ms with a plate below 30 % of it or the plates 5 mm nearer than at the grasp.
  Measured (generated C, MuJoCo): with the box gone the plates' servo lead (their deflection
  under the squeeze, about 6 mm each) closes them within 20 ms, so the command restarts from the
  measured pose on the loss: true mu 0.10, 0.12 and a 3 kg box then leave the plates 274-277 mm
  apart (box 280 mm; 1.7-14 mm before), where the paper's controller closed them on each other.
  A sliding box chatters on the plates (single ticks without contact): 10 ms rides that out.
- Friction estimate (codegen/control/friction_estimate.py; off by default, friction_estimation
  = 1), the spec's defaults. Measured (generated C, MuJoCo, typical noise, campaigns/friction.toml):
  a probe rate of 1.6/s reaches a true 0.5 from the 0.4 kg box's held ratio 0.14 in 0.8 s, before
  the first load (0.8/s: the load came first, no estimate); a slip is a 2.5 % drop of the
  support over 20 ms (the 0.4 kg box's 3.9 N carry 0.022 N of filtered noise: 3.5 sigma; at 2 %
  with the probe's own start as reference a false slip ended one probe at once); the ratio over
  10 ms (20 ms lagged the estimate 1 % low, 5 ms let the light box's noise through, +6-24 %);
  no compliance with a support short of the weight during a probe (the plates followed the
  "upward push" off the sliding box: 2.2 mm in one probe, now 0.4-1.0 mm each); the shaping's
  peaks within squeeze_hold_band (0.5 N) of the target not held (the held noise peaks cost 1 %
  of squeeze in the load phases; the fixed mu keeps them: true mu 0.155 slid 8.3 mm without
  them, 0.44 mm with); the held ratio times 1 + probe_rate ratio_filter_s (the filter's lag on
  the probe's ramp: without it the squeeze after the estimate reached 1.354x the need, with it
  at most 1.35x over 55 runs); the probe ended at once by twice slip_fraction (the chatter's
  bouncing support restarted the dwell: 2.5 mm in one probe, now at most 2.0 mm for both
  probes); a rise ends a probe from probe_disturb_min = 0.25 N up (0.09 N, slip_fraction of
  the 0.4 kg box, ended first probes on noise). Results (campaigns/friction.toml, 5 seeds, and
  seeds 6-13 at 0.2-0.5): the estimate at the end within -2.5 / +9 % of the true 0.2-0.5,
  settled 0-1.6 s after the grasp, or 2.9-3.1 s where the 0.4 kg probe read more than 15 % off
  (bias 0.2 N per axis on 4 N of shear; the 1.2 kg probe corrects it; 3 of 55 runs over 3 s,
  and 10 of 40 at 0.4-0.5 on seeds 6-25, campaigns/friction-wide.toml, up to 3.19 s);
  slip 0.5-1.6 mm (both probes); the mean squeeze of the load phases after the estimate
  1.27-1.35x m g / (2 mu) (the fixed 0.15 squeezes 1.37-1.40x at 0.2, 2.05-2.10x at 0.3 and
  3.42-3.48x at 0.5); a preset above the true 0.12 is caught in 13 of 13 seeds (slip 0.9-2.7 mm,
  estimate 0.117-0.128: the grasp's extra safety factor keeps the hand-over from sliding, 14-17 mm
  in 2 seeds without it). A probe's slip makes the box chatter on the pads at light squeeze
  (0-10 ms of ticks with one plate's pads all off the box, never a grasp loss; 18 of 24 push
  runs of friction-wide have such ticks, which the stable-clamping targets count). The chatter is
  MuJoCo's: a minimal model (tests/test_contact_sliding.py: a 0.4 kg box between two force-driven
  plates, four sphere pads each, no controller) loses all of a plate's contacts on single steps
  from the slide's first 40 um.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from codegen.control.spec import ControllerSpec
from models.walkerx import arms, grasp
from models.walkerx.robot import robot_spec

# Object axes = base axes at the nominal grasp, so the object frame's rotation in each contact
# frame is the transpose of that contact frame's orientation there.
_R1a = tuple(map(tuple, grasp.CONTACT_ROTATION["left"].T))
_R2a = tuple(map(tuple, grasp.CONTACT_ROTATION["right"].T))


def controller_spec(**changes) -> ControllerSpec:
    """The WalkerX controller spec; keyword arguments replace fields (validated)."""
    spec = ControllerSpec(
        name="walkerx",
        K_r=(0.0, 0.0, 0.0, 0.0, 200.0, 200.0),
        B_r=(60.0, 5.0, 5.0, 0.25, 40.0, 40.0),
        robot=robot_spec(),
        object_rotation_in_left=_R1a,
        object_rotation_in_right=_R2a,
        viscous_friction=tuple(arms.DAMPING) * 2,
        coulomb_friction=tuple(arms.FRICTION) * 2,
        delta_y=arms.PLATE_SIZE[0],
        delta_z=arms.PLATE_SIZE[2],
    )
    spec = dataclasses.replace(spec, **changes)
    spec.validate()
    return spec


def constant_12n_spec() -> ControllerSpec:
    """The paper's comparison case: the internal force held at 12 N instead of QP (9)."""
    return controller_spec(internal_force_mode="constant", constant_internal_force=12.0)


assert np.allclose(np.array(_R1a) @ grasp.CONTACT_ROTATION["left"], np.eye(3))
