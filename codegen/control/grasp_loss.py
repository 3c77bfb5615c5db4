"""Grasp-loss detection: armed once the grip is established, then latched lost when the squeeze
collapses while its target stands, or when the plates close past where they held the object.

The squeeze here is the lesser of the two plates' normal forces: a clamp holds only while both
press (with one plate off the object the internal force W_r,x still reads half the other's).

    armed      once that squeeze >= grasp_arm_fraction * W*_r,dx (the squeeze has built up); the
               distance of the contact points then is the object's width at the grasp, gap0
    level      the squeeze low-passed over LEVEL_S: what the plates were pressing with
    collapsed  time [s] the squeeze has stayed below loss_force_fraction * min(W*_r,dx, level)
               (a target that jumps up, e.g. to normal_force_max, is not a collapse of a squeeze
               that is still rising towards it)
    lost       armed and (collapsed >= loss_dwell or gap < gap0 - loss_gap_margin); latched

With the object gone the F/T sensors read no squeeze while (10) still asks for one, so the
internal admittance (11) would drive the plates onto each other: the caller zeroes the squeeze
and the commanded object and relative motion once `lost` is set.
"""

from __future__ import annotations

import casadi as ca

from codegen.control.low_pass import low_pass

LEVEL_S = 0.1  # [s] time constant of the squeeze level (a loss drops the squeeze within a few ms)


def grasp_loss(squeeze, target, gap, x: dict, p: dict, dt: float) -> dict:
    """The next armed, gap0, level [N], collapsed [s], lost from the measured squeeze [N] (the lesser plate
    normal force), its target
    [N], the contact points' distance [m], the state x and the parameters p (casadi dicts)."""
    was_armed = x["armed"] > 0.5
    arm_now = ca.logic_and(ca.logic_not(was_armed), squeeze >= p["grasp_arm_fraction"] * target)
    level = low_pass(x["level"], squeeze, LEVEL_S, dt)
    collapsing = ca.logic_and(was_armed, squeeze < p["loss_force_fraction"] * ca.fmin(target, x["level"]))
    collapsed = ca.if_else(collapsing, x["collapsed"] + dt, 0.0)
    closed = ca.logic_and(was_armed, gap < x["gap0"] - p["loss_gap_margin"])
    dwelt = ca.logic_and(collapsing, collapsed >= p["loss_dwell"] - 0.5 * dt)
    lost = ca.logic_or(x["lost"] > 0.5, ca.logic_or(closed, dwelt))
    return {
        "armed": ca.if_else(ca.logic_or(was_armed, arm_now), 1.0, 0.0),
        "gap0": ca.if_else(arm_now, gap, x["gap0"]),
        "collapsed": collapsed,
        "level": level,
        "lost": ca.if_else(lost, 1.0, 0.0),
    }
