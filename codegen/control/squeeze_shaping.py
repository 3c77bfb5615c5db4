"""Shaping of the squeeze target W*_r,dx from QP (9): safe through transients, economical at rest.

    target_f     the QP's target low-passed over squeeze_filter_s (sensor noise off the target);
                 `snap` (a friction probe ending) lets it rise to the QP's target at once: the
                 object may be sliding, and the low-pass cost 25 ms of the return (2 mm of slip)
    rate_f       its rate, low-passed over the same time
    want         target_f + squeeze_lead_s * max(0, rate_f): the force loop (10), (11) lags a
                 rising load by about its 30 ms time constant, so the squeeze is led
    target_peak  rises with `want` at once; once `want` falls more than squeeze_hold_band below
                 it, it is held for squeeze_hold_s (the end of a load's rise, a push ramping off:
                 the box is still settling), then let down at squeeze_fall_rate. With the friction
                 estimate on (friction_estimate.py), within the band it is let down at once: the
                 sensors' noise moves `want` by a few tenths of a newton, and holding those peaks
                 kept the squeeze 1 % above its target in the load phases of optimized (typical
                 noise); the fixed mu keeps them (band 0), part of its margin at the edge.
                 It is the shaped target.
At rest `want` equals the QP's target, so the steady squeeze stays m g / (2 mu).
"""

from __future__ import annotations

import casadi as ca

from codegen.control.low_pass import low_pass


def squeeze_shaping(raw, x: dict, p: dict, dt: float, snap=0.0) -> dict:
    """The next target_f, rate_f, target_peak (the shaped target) [N] and peak_age [s] from the
    QP's target `raw` [N], the state x and the parameters p (casadi dicts); also `want` [N], the
    led target without the held peak. snap (0/1): target_f takes `raw` at once (its rate kept)."""
    snapped = snap > 0.5
    target_f = ca.if_else(snapped, raw, low_pass(x["target_f"], raw, p["squeeze_filter_s"], dt))
    rate_f = ca.if_else(
        snapped, x["rate_f"], low_pass(x["rate_f"], (target_f - x["target_f"]) / dt, p["squeeze_filter_s"], dt)
    )
    want = target_f + p["squeeze_lead_s"] * ca.fmax(0.0, rate_f)
    rising = want >= x["target_peak"]
    age = ca.if_else(rising, 0.0, x["peak_age"] + dt)
    let_down = ca.fmax(want, x["target_peak"] - p["squeeze_fall_rate"] * dt)
    # the band only with the friction estimate on: with the fixed mu the held noise peaks are part
    # of the thin margin at the edge (true mu 0.155 slid 8.3 mm without them, 0.44 mm with)
    band = p["squeeze_hold_band"] * (p["friction_estimation"] > 0.5)
    hold = ca.logic_and(age <= p["squeeze_hold_s"], x["target_peak"] - want > band)
    peak = ca.if_else(rising, want, ca.if_else(hold, x["target_peak"], let_down))
    return {"target_f": target_f, "rate_f": rate_f, "target_peak": peak, "peak_age": age, "want": want}
