"""Online estimate of the sliding friction coefficient from the wrist F/T readings alone.

WalkerX has no tactile or slip sensor at the plates. What the wrist sensors show of a slip is
the load: a sliding object is carried by mu f_n, less than its weight. Both plates in sum (a
plate's own sensor bias then counts half):

    ratio   = (|f_t,1| + |f_t,2|) / (f_n,1 + f_n,2)     (contact frames: f_n = -f_x)
    support = W_a,z                                      what the plates hold the object up with

low-passed over ratio_filter_s and support_filter_s; a tick on which one plate carries less than
half its share of the squeeze (its pads chatter off a sliding object) leaves the ratio as it was.
mu_hat estimates the TRUE coefficient; QP (9) is posed with mu_hat / friction_safety (the paper's
0.2 / 0.15 by default) and starts from mu_hat = mu * friction_safety, so the spec's mu is where
the QP starts. With the estimate on, QP (9)'s pyramid is turned so that a vertex lies on each
plate's measured tangential force (friction_qp.py): the estimate measures the round cone in that
direction.

The grasp (qp_mu): until the grasp's weight is known the QP takes friction_safety twice (never
asking more than GRASP_FORCE_SHARE of normal_force_max per plate). The start value is unverified
then, and a slide does not show: the sliding object is carried by what the friction holds, and the
squeeze led by that support stays where it slides while the QP's mu is above the true one (true
0.12 under the start 0.15: 14-17 mm down in the hand-over in 2 of 13 seeds). Below the true mu
the squeeze the support leads catches the slide.

Probing (CLAMP, the weight known, the support steady for probe_settle_s and not short of the
weight; again once the support moved probe_reprobe of itself from where the last probe began):
the QP's mu rises by probe_rate (relative, per second) from the ratio held now (not below
mu_hat / friction_safety: the grasp's extra factor is no friction to search), so the squeeze
falls towards where the friction no longer carries the object (never below probe_force_min;
internal_force_min is lifted for the probe only, the shaping holds no peak and the object
admittance does not comply with a support short of the weight: that is the object starting to
slide, and lifting the plates off it doubled the slip). The support then stays what it was at
the start (weight_f, the steadier low-pass) until the object slides. A drop of slip_fraction for
slip_dwell_s, or of twice that at once (the pads' chatter bounces the support back over the line
and restarts the dwell: 2.5 mm of slip in one probe), ends the probe: mu_hat is the largest ratio
the plates held in it before the support fell short by twice slip_fraction (after that the
sliding plates' forces jolt: a first probe read 17 % high), times 1 + probe_rate ratio_filter_s
(the ratio's low-pass lags the probe's ramp by that factor: without it the squeeze after the
estimate reached 1.354x what the object needs, with it at most 1.349x over 55 runs), confidence 1;
the squeeze returns to the safe one at once (stages.py: the shaping's low-pass skipped, its lead
kept, no peak held for squeeze_hold_s). Reaching probe_mu_max or the least squeeze without a slip gives a lower bound
(confidence 0.5); a rising support (a load, a push from above) or another mode ends the probe
without an estimate, and so does a rise of the plates' shear (a push from the side: a 5 N push
along x in pick-place's hold slid the box 5 mm under a probe) or of their normal-force
difference (a push along the squeeze, SQUEEZE_PUSH_MAX); a rise counts from slip_fraction of the
support but at least probe_disturb_min (a light object's slip_fraction, 0.09 N of a 0.4 kg box,
is the readings' noise). No probe starts under a side load (SIDE_LOAD_MAX) nor within
probe_settle_s of the last one's end, and none once PLACE has set the object down, until the
next LIFT (nor a slip: the table carries it). An upward push during a probe reads as a slip
(MuJoCo's sliding ratio dips 1-2 % at the onset, so the ratio cannot tell them apart): the
estimate then errs low, which squeezes more, and the next probe corrects it.

Slip outside a probe (CLAMP, LIFT): the support short of the weight by slip_fraction for
slip_dwell_s, the ratio not lower than it was before (an upward push at a held squeeze lowers
it with the support) and below the QP's mu (not the QP's own ratio being tracked). mu_hat drops
at once to the ratio measured, by one safety step at most (to the mu the QP was posed with):
the wrist sensors read an upward push whose squeeze follows it down the same way. The next step
waits squeeze_hold_s; a probe follows once the grasp is steady.

What the wrist sensors cannot show: an object sliding at a steady speed is carried by exactly
the friction, and a sensor bias is not the object's weight. The first probe, on the 0.4 kg box,
reads the bias of 0.2 N per axis on 4 N of shear: it errs by up to 15-20 % at typical noise (the
1.2 kg probe then corrects it, 2.8-3.3 s after the grasp).

friction_estimation = 0 is the paper's fixed mu: QP (9) is posed as before (unturned pyramid),
the estimate stays at its start.
"""

from __future__ import annotations

import casadi as ca

from codegen.control.grasp_modes import is_mode
from codegen.control.low_pass import low_pass

# A probe needs the load to hang: the plates' shear at most sqrt(1 + 0.5^2) of the support (a
# horizontal load of at most half the vertical one). Under a side push the slip is partly
# sideways, the support drops late: a probe under pick-place's 5 N push slid the box 6 mm.
SIDE_LOAD_MAX = 0.5
# A push along the squeeze presses one plate more and lets the other go by half of it: a probe
# ends when the plates' normal-force difference has grown by this part of their mean squeeze
# (push-box's 5 N along y under a probe took a plate off the box at 7.9 s). Against the weight,
# as the shear is, the readings' own difference ended every probe of the 0.4 kg box. Not once
# the support has begun to drop: the object's first slide jolts the plates' normal forces apart.
SQUEEZE_PUSH_MAX = 0.2

# The grasp's extra safety factor (qp_mu) plans at most this part of normal_force_max per plate.
GRASP_FORCE_SHARE = 0.8

# The estimator's state blocks, in the order estimate() returns them.
STATE = ("mu_hat", "mu_conf", "probe", "mu_probe", "probe_ref", "probe_peak", "probe_weight", "ratio_f", "support_f",
         "ratio_ref", "slip_t", "probe_age", "shear_f", "probe_shear", "set_down", "side_f", "probe_side",
         "probe_slid")  # fmt: skip


def fresh(p) -> dict:
    """The estimator's states at the start of a grasp (a new object: its friction unknown)."""
    out = {name: 0.0 for name in STATE}
    out["mu_hat"] = p["mu"] * p["friction_safety"]
    out["probe_age"] = p["squeeze_hold_s"]  # long enough ago: the shaping holds its peaks
    return out


def _safe_mu(x: dict, p: dict):
    """The mu QP (9) is posed with once the grasp's weight is known and no probe runs."""
    return x["mu_hat"] / p["friction_safety"]


def qp_mu(x: dict, p: dict):
    """The mu QP (9) is posed with, from the estimator's states x."""
    on = p["friction_estimation"] > 0.5
    # Until the grasp's weight is known the friction is the unverified start value, and a slide
    # does not show: the sliding object is carried by what the friction holds, the support the QP
    # is posed with follows it, and with a QP mu above the true one the squeeze stays where it
    # slides (true 0.12 under the start 0.15: 14-17 mm down in the hand-over). One more safety
    # factor until then keeps the QP's mu below the true one, where the squeeze catches the slide.
    # The factor asks no more than GRASP_FORCE_SHARE of normal_force_max (a 1.8 kg box at the
    # start 0.15 would make the QP infeasible in the hand-over: a warning for what is a margin).
    safe = _safe_mu(x, p)
    lowest = ca.fmin(safe, x["support_f"] / (2 * GRASP_FORCE_SHARE * p["normal_force_max"]))
    grasp = ca.fmax(safe / p["friction_safety"], lowest)
    # (a grasp's weight, not PLACE's: setting the object down restarts the weight estimate, and more
    # squeeze there left the plates carrying 1.4 N of a box on the table, above release_load_max)
    grasping = ca.logic_and(x["weight_at_grasp"] > 0.5, x["set_down"] < 0.5)
    mu_qp = ca.if_else(grasping, grasp, safe)
    return ca.if_else(on, ca.if_else(x["probe"] > 0.5, x["mu_probe"], mu_qp), p["mu"])


def cone_turns(W_c, p: dict):
    """Per contact (cos, sin) of the measured tangential force's direction in the contact plane,
    for QP (9)'s pyramid (friction_qp.py); unturned with the estimate off or below 0.1 N."""
    on = p["friction_estimation"] > 0.5
    out = []
    for k in (0, 6):
        f_t = ca.sqrt(W_c[k + 1] ** 2 + W_c[k + 2] ** 2)
        use = ca.logic_and(on, f_t > 0.1)
        out.append(
            (ca.if_else(use, W_c[k + 1] / ca.fmax(f_t, 0.1), 1.0), ca.if_else(use, W_c[k + 2] / ca.fmax(f_t, 0.1), 0.0))
        )
    return tuple(out)


def qp_force_min(x: dict, p: dict):
    """The least squeeze QP (9) may plan: probe_force_min while probing, else internal_force_min."""
    probing = (p["friction_estimation"] > 0.5) * (x["probe"] > 0.5)
    return ca.if_else(probing, ca.fmin(p["probe_force_min"], p["internal_force_min"]), p["internal_force_min"])


def estimate(W_c, support, x: dict, p: dict, dt: float, can_probe, can_slip) -> dict:
    """The estimator's next states from the measured contact wrenches W_c (12, contact frames)
    and vertical support W_a,z [N]; x holds its states and the grasp's (armed, lost, weight,
    weight_at_grasp, weight_f, weight_settled, mode_t); can_probe / can_slip: the mode allows a
    probe (CLAMP) / slip detection (CLAMP, LIFT). Also `slip` (1 the tick a slip outside a probe
    is found) and `probe_end` (1 the tick a probe found its estimate)."""
    on = p["friction_estimation"] > 0.5
    f_n = ca.fmax(-W_c[0] - W_c[6], 1e-3)
    f_t = ca.sqrt(W_c[1] ** 2 + W_c[2] ** 2) + ca.sqrt(W_c[7] ** 2 + W_c[8] ** 2)
    # a tick on which a plate lets go (its pads chatter as the object starts to slide) carries
    # no ratio: the other plate's shear over half the squeeze read as a spike of the friction
    pressing = ca.logic_and(-W_c[0] >= 0.25 * f_n, -W_c[6] >= 0.25 * f_n)
    ratio_f = ca.if_else(pressing, low_pass(x["ratio_f"], f_t / f_n, p["ratio_filter_s"], dt), x["ratio_f"])
    support_f = low_pass(x["support_f"], support, p["support_filter_s"], dt)
    shear_f = low_pass(x["shear_f"], f_t, p["support_filter_s"], dt)
    side_f = low_pass(x["side_f"], ca.fabs(W_c[0] - W_c[6]), p["support_filter_s"], dt)
    # set down by PLACE (a support under it) until the next LIFT: no probe, the table carries it
    set_down = ca.if_else(is_mode(x["mode"], "PLACE"), 1.0, ca.if_else(is_mode(x["mode"], "LIFT"), 0.0, x["set_down"]))
    weight = x["weight"]
    held = ca.logic_and(x["armed"] > 0.5, x["lost"] < 0.5)
    known = ca.logic_and(held, ca.logic_and(x["weight_at_grasp"] < 0.5, weight >= p["weight_min"]))
    mu_now = qp_mu(x, p)

    # ---- probe ------------------------------------------------------------------------
    probing = x["probe"] > 0.5
    # steady: the support, the mode and the last probe's end (an aborted probe that restarted at
    # once, under a push, took the ratio its raised squeeze held: a runaway to 57 N)
    steady = ca.logic_and(x["weight_settled"] >= p["probe_settle_s"], x["mode_t"] >= p["probe_settle_s"])
    steady = ca.logic_and(steady, x["probe_age"] >= p["probe_settle_s"])
    # a new load: the support (not the weight estimate, which adopts a load only after
    # weight_dwell_s) away from where the last probe ended
    changed = ca.fabs(x["weight_f"] - x["probe_weight"]) > p["probe_reprobe"] * x["weight_f"]
    # not while the support is short of the weight (an upward push, a slip): the probe compares
    # the support with what it was at its start
    carried = x["weight_f"] >= ca.fmax(weight * (1 - p["slip_fraction"]), p["weight_min"])
    carried = ca.logic_and(carried, x["shear_f"] <= (1 + SIDE_LOAD_MAX**2) ** 0.5 * x["support_f"])
    start = on * can_probe * known * steady * changed * carried * (set_down < 0.5) * ca.logic_not(probing)
    grown = ca.if_else(probing, x["mu_probe"] * (1 + p["probe_rate"] * dt), x["mu_probe"])
    # from the ratio held now: the squeeze starts where it is (a step down shakes the support)
    # (not below the mu the QP takes once the grasp's weight is known: the grasp's extra safety
    # factor, qp_mu, is no friction the probe need search)
    mu_probe = ca.if_else(start, ca.fmax(ratio_f, _safe_mu(x, p)), grown)
    # the support to compare with: the weight's low-pass (weight_filter_s), steadier than support_f
    probe_ref = ca.if_else(start, x["weight_f"], x["probe_ref"])
    drop = (probe_ref - support_f) / ca.fmax(probe_ref, 1e-3)
    # the ratio held: not once the support is short by twice the slip fraction (the object is
    # sliding, its plates' forces jolt: the first probe of a 0.4 kg box read 17 % high)
    slid_far = ca.if_else(start, 0.0, ca.fmax(x["probe_slid"], drop >= 2 * p["slip_fraction"]))
    peak = ca.if_else(start, ratio_f, ca.if_else(slid_far > 0.5, x["probe_peak"], ca.fmax(x["probe_peak"], ratio_f)))
    # An upward push in a probe reads as a slip (the estimate then errs low: more squeeze); the
    # ratio does not tell them apart in MuJoCo, where the sliding ratio dips by 1-2 % at the onset.
    slid = drop >= p["slip_fraction"]
    # a push from the side loads the plates' shear: the probe would lower the squeeze under it
    probe_shear = ca.if_else(start, shear_f, x["probe_shear"])
    # (a rise of at least probe_disturb_min: of a light object's support slip_fraction is the
    # readings' noise, 0.09 N of a 0.4 kg box ended a probe that had not found its slip)
    disturb = ca.fmax(p["slip_fraction"] * ca.fmax(probe_ref, 1e-3), p["probe_disturb_min"])
    pushed = shear_f - probe_shear >= disturb
    # ... and so does a push along the squeeze (SQUEEZE_PUSH_MAX), unless the support drops
    probe_side = ca.if_else(start, side_f, x["probe_side"])
    squeeze_push = ca.logic_and(side_f - probe_side >= SQUEEZE_PUSH_MAX * 0.5 * f_n, drop < 0.5 * p["slip_fraction"])
    pushed = ca.logic_or(pushed, squeeze_push)
    disturbed = ca.logic_or(support_f - probe_ref >= disturb, pushed)
    # lower bound: the QP's mu at its most, or the least squeeze reached (the weight shared by two plates)
    bound = ca.logic_or(mu_probe >= p["probe_mu_max"], probe_ref / (2 * mu_probe) <= p["probe_force_min"])
    in_probe = ca.logic_and(probing, ca.logic_not(start))
    slip_t_probe = ca.if_else(ca.logic_and(in_probe, slid), x["slip_t"] + dt, 0.0)
    # slid: for slip_dwell_s, or at once by twice the slip fraction (the pads' chatter as the object
    # slides bounces the support back over the line and restarts the dwell: 2.5 mm in one probe)
    found = ca.logic_and(in_probe, ca.logic_or(slip_t_probe >= p["slip_dwell_s"] - 0.5 * dt, slid_far > 0.5))
    bounded = ca.logic_and(in_probe, ca.logic_and(bound, ca.logic_not(found)))
    aborted = ca.logic_and(probing, ca.logic_or(ca.logic_not(on * can_probe * held), disturbed))
    aborted = ca.logic_and(aborted, ca.logic_not(found))
    ends = ca.logic_or(found, ca.logic_or(bounded, aborted))
    probe = ca.if_else(start, 1.0, ca.if_else(ends, 0.0, x["probe"]))

    # ---- slip outside a probe -----------------------------------------------------------
    short = (weight - support_f) / ca.fmax(weight, 1e-3)
    ratio_ref = ca.if_else(short < 0.5 * p["slip_fraction"], ratio_f, x["ratio_ref"])
    watch = on * can_slip * known * (set_down < 0.5) * ca.logic_not(probing) * ca.logic_not(start)
    sliding = ca.logic_and(short >= p["slip_fraction"], ratio_f >= ratio_ref * (1 - 0.5 * short))
    sliding = ca.logic_and(sliding, ratio_f < mu_now * (1 - p["slip_ratio_margin"]))
    # after a slip, slip_t restarts from -squeeze_hold_s: the next step down waits for the squeeze
    slip_t_hold = ca.if_else(watch * sliding, x["slip_t"] + dt, ca.fmin(x["slip_t"] + dt, 0.0))
    slip = ca.logic_and(watch, slip_t_hold >= p["slip_dwell_s"] - 0.5 * dt)

    # the ratio's low-pass lags the probe's ramp (relative rate probe_rate) by 1 + probe_rate ratio_filter_s
    lag = 1 + p["probe_rate"] * p["ratio_filter_s"]
    mu_hat = ca.if_else(ca.logic_or(found, bounded), ca.fmax(peak * lag, p["mu_estimate_min"]), x["mu_hat"])
    # A slip outside a probe lowers the estimate to the ratio measured, but by one safety step at
    # most (to the mu the QP was posed with): an upward push at a squeeze that follows it down
    # reads the same on the wrist sensors. A probe once steady again finds the friction.
    mu_hat = ca.if_else(slip, ca.fmin(mu_hat, ca.fmax(ca.fmax(ratio_f, mu_now), p["mu_estimate_min"])), mu_hat)
    conf = ca.if_else(ca.logic_or(found, slip), 1.0, ca.if_else(bounded, ca.fmax(x["mu_conf"], 0.5), x["mu_conf"]))
    probe_weight = ca.if_else(ca.logic_or(found, bounded), probe_ref, ca.if_else(slip, 0.0, x["probe_weight"]))
    return {
        "mu_hat": ca.if_else(on, mu_hat, x["mu_hat"]),
        "mu_conf": ca.if_else(on, conf, x["mu_conf"]),
        "probe": probe,
        "mu_probe": mu_probe,
        "probe_ref": probe_ref,
        "probe_peak": peak,
        "probe_weight": probe_weight,
        "ratio_f": ratio_f,
        "support_f": support_f,
        "ratio_ref": ratio_ref,
        "slip_t": ca.if_else(
            ca.logic_or(probing, start), slip_t_probe, ca.if_else(slip, -p["squeeze_hold_s"], slip_t_hold)
        ),
        "slip": slip,
        "probe_age": ca.if_else(ca.logic_or(start, probing), 0.0, x["probe_age"] + dt),
        "shear_f": shear_f,
        "probe_shear": probe_shear,
        "set_down": set_down,
        "side_f": side_f,
        "probe_side": probe_side,
        "probe_slid": slid_far,
        "probe_end": ca.logic_or(found, bounded),
    }
