"""Weight feed-forward for the object admittance (8): the object's weight, estimated from the F/T
readings, is taken out of the wrench the admittance complies with, so the object keeps its pose
under its own weight (the paper's (8) sags by m g / K_a,z) and still yields to pushes as before.

Only the vertical force is a weight (the robot base's z axis points up, as in the URDF and
Pinocchio's default gravity). W_a,z is what the plates hold the object up with:

    f          W_a,z low-passed over weight_filter_s (sensor noise off the estimate)
    settled    time [s] f has stayed within weight_band of `anchor`, the value it had when it last
               left that band
    f0         f when the grasp armed (loss detection): what the plates carried before the lift
    at_grasp   1 from the grasp until the weight is known: f then tracks the weight as it comes
               onto the plates (a lift, a hand-over) and the estimate follows f at once; it ends
               once f has risen weight_min above f0 and settled for weight_grasp_s (an object
               lighter than weight_min keeps it: its vertical pushes are then fed forward too,
               and it holds its height against them). While the plates squeeze an object that
               is still supported, f drifts by up to about 1 N (the servos' deflection): this is
               no lift.
    estimate   after the grasp it moves towards f (time constant weight_adopt_s) only once f has
               settled for weight_dwell_s: a load set down stays, a push ramps and ends sooner.
               A vertical push held steady longer than weight_dwell_s is taken for a load.

weight_feedforward = 0 is the paper's (8): no estimate is fed forward.
"""

from __future__ import annotations

import casadi as ca

from codegen.control.low_pass import low_pass


def weight_feedforward(W_a_z, armed, x: dict, p: dict, dt: float) -> dict:
    """The next weight_f, weight_anchor, weight_f0 [N], weight_settled [s], weight_at_grasp,
    weight [N] from the measured W_a,z [N], whether the grasp is armed (0/1, this tick; x["armed"]
    is the last tick's), the state x and the parameters p (casadi dicts). `feed` is the vertical force [N] to take out
    of W_a (0 when switched off)."""
    f = low_pass(x["weight_f"], W_a_z, p["weight_filter_s"], dt)
    leaves = ca.fabs(f - x["weight_anchor"]) > p["weight_band"]
    anchor = ca.if_else(leaves, f, x["weight_anchor"])
    settled = ca.if_else(leaves, 0.0, x["weight_settled"] + dt)
    armed_now = armed > 0.5
    f0 = ca.if_else(x["armed"] > 0.5, x["weight_f0"], f)  # taken on the tick the grasp armed
    lifted = ca.fabs(f - f0) >= p["weight_min"]
    grasp_done = ca.logic_and(settled >= p["weight_grasp_s"] - 0.5 * dt, lifted)
    # at_grasp starts at 1 (the state's reset) and drops once, when the grasp's weight is known
    known = ca.logic_and(armed_now, grasp_done)
    at_grasp = ca.if_else(ca.logic_and(x["weight_at_grasp"] > 0.5, ca.logic_not(known)), 1.0, 0.0)
    adopted = low_pass(x["weight"], f, p["weight_adopt_s"], dt)
    slow = ca.if_else(settled >= p["weight_dwell_s"] - 0.5 * dt, adopted, x["weight"])
    weight = ca.if_else(at_grasp > 0.5, f, slow)
    weight = ca.if_else(armed_now, weight, 0.0)
    return {
        "weight_f": f,
        "weight_anchor": anchor,
        "weight_settled": settled,
        "weight_f0": ca.if_else(armed_now, f0, 0.0),
        "weight_at_grasp": at_grasp,
        "weight": weight,
        "feed": (p["weight_feedforward"] > 0.5) * weight,
    }
