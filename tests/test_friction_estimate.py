"""codegen/control/friction_estimate.py: probes that find the friction where the support drops, slips
that lower it by one safety step, pushes that do not; and in closed loop (MuJoCo, generated C) the
issue's targets: the estimate, the squeeze it saves, the slip, a preset that is too high."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.control import friction_estimate as fe
from codegen.control.spec import SpecError
from models.walkerx.controller import controller_spec

DT = 0.001
SAFETY = 0.2 / 0.15
P = {"friction_estimation": 1, "friction_safety": SAFETY, "mu": 0.15, "internal_force_min": 10.0,
     "mu_estimate_min": 0.05, "probe_rate": 1.6, "probe_force_min": 2.0, "probe_mu_max": 1.5, "probe_settle_s": 0.3,
     "probe_reprobe": 0.2, "ratio_filter_s": 0.01, "support_filter_s": 0.02, "slip_fraction": 0.025,
     "slip_dwell_s": 0.01, "slip_ratio_margin": 0.05, "weight_band": 0.5, "weight_min": 1.5,
     "squeeze_hold_s": 0.5, "normal_force_max": 80.0, "probe_disturb_min": 0.25}  # fmt: skip


def _grasp(weight: float, p=P) -> dict:
    """The estimator's fresh states with a grasp whose weight [N] is known and steady."""
    x = {k: float(v) for k, v in fe.fresh({k: ca.DM(v) for k, v in p.items()}).items()}
    x.update(ratio_f=p["mu"], support_f=weight)  # held at the QP's ratio: the squeeze W / (2 mu)
    x.update(armed=1.0, lost=0.0, weight=weight, weight_f=weight, weight_at_grasp=0.0, weight_settled=10.0, mode_t=10.0)
    x.update(mode=3.0, shear_f=weight, probe_shear=weight)  # CLAMP; the shear carrying the weight
    return x


def _wrenches(f_n: float, support: float, side: float = 0.0) -> ca.DM:
    """Both plates pressing with f_n [N] and carrying half the support each (contact y axis); a
    push `side` [N] along the squeeze presses one plate that much more than the other."""
    W = np.zeros(12)
    W[0], W[6] = -(f_n + side / 2), -(f_n - side / 2)
    W[1], W[7] = -support / 2, support / 2
    return ca.DM(W)


def _step(x: dict, f_n: float, support: float, p=P, probe_mode=1.0, slip_mode=1.0, side=0.0) -> tuple[dict, dict]:
    pc = {k: ca.DM(v) for k, v in p.items()}
    out = fe.estimate(_wrenches(f_n, support, side), ca.DM(support), {k: ca.DM(v) for k, v in x.items()}, pc, DT,
                      ca.DM(probe_mode), ca.DM(slip_mode))  # fmt: skip
    new = dict(x)
    new.update({k: float(out[k]) for k in fe.STATE})
    return new, {"slip": float(out["slip"]), "probe_end": float(out["probe_end"]), "qp_mu": float(fe.qp_mu(new, pc))}


def _object(weight: float, mu: float, qp_mu: float, squeeze_max: float = 80.0) -> tuple[float, float]:
    """An ideal force loop on a rigid object: the squeeze QP (9) asks for (never below what the
    probe allows) and the support the friction gives: the weight while it sticks, 2 mu f_n once
    it slides."""
    f_n = min(max(weight / (2 * qp_mu), 2.0), squeeze_max)
    return f_n, min(weight, 2 * mu * f_n)


@pytest.mark.parametrize("mu_true", [0.12, 0.2, 0.3, 0.5])
def test_a_probe_finds_the_friction_where_the_support_drops(mu_true):
    weight = 11.77
    x = _grasp(weight)
    x["ratio_f"] = min(P["mu"], mu_true)  # what the plates carry with: a sliding object at most mu
    qp_mu, found_at = P["mu"], None
    for k in range(int(4.0 / DT)):
        f_n, support = _object(weight, mu_true, qp_mu)
        x, info = _step(x, f_n, support)
        qp_mu = info["qp_mu"]
        if info["probe_end"]:
            found_at = k * DT
            break
    assert found_at is not None and found_at < 1.5  # from 0.15: 0.5 takes ln(0.5 / 0.15) / 1.6 = 0.75 s
    assert x["mu_conf"] == 1.0 and x["probe"] == 0.0
    assert x["mu_hat"] == pytest.approx(mu_true, rel=0.02)  # the ratio the plates held at most
    assert qp_mu == pytest.approx(x["mu_hat"] / SAFETY)  # the QP back at the safe cone at once
    assert x["probe_weight"] == pytest.approx(weight, rel=0.01)


def test_a_push_along_the_squeeze_ends_a_probe_without_an_estimate():
    """A probe lowers the squeeze: a push along the squeeze axis then lets one plate go (push-box's
    5 N along y under a probe took a plate off the box). It ends the probe once the push reaches
    SQUEEZE_PUSH_MAX of the squeeze (the less-pressed plate keeps about 90 % of it), well before
    the probe would have found the slip, without an estimate, the QP back at the safe cone."""
    weight, mu_true = 11.77, 0.3
    x = _grasp(weight)
    x["ratio_f"] = P["mu"]
    qp_mu, ended = P["mu"], None
    for k in range(int(1.0 / DT)):
        side = 5.0 * min(1.0, max(0.0, (k - 100) / 300))  # from 0.1 s into the probe, over 0.3 s
        f_n, support = _object(weight, mu_true, qp_mu)
        x, info = _step(x, f_n, support, side=side)
        qp_mu = info["qp_mu"]
        if k == 50:
            assert x["probe"] == 1.0  # it started
        if x["probe"] == 0.0 and k > 50:
            ended = k
            break
    # without the push the probe finds the slip at ln(0.3 / 0.15) / 1.6 = 0.43 s
    assert ended is not None and ended * DT < 0.4
    assert side <= fe.SQUEEZE_PUSH_MAX * f_n + 0.5  # [N] (the side's low-pass lags the ramp by 0.3 N)
    assert not info["probe_end"] and x["mu_conf"] == 0.0 and x["mu_hat"] == pytest.approx(0.2)
    assert qp_mu == pytest.approx(0.15)


def test_no_probe_again_until_the_load_changes_by_probe_reprobe():
    x = _grasp(11.77)
    x.update(probe_weight=11.77, mu_hat=0.3, ratio_f=0.225)
    for _ in range(500):
        x, info = _step(x, 11.77 / (2 * 0.225), 11.77)
    assert x["probe"] == 0.0
    x.update(weight_f=15.0)  # an added load on the plates (its 21 % more than the probed support)
    x, info = _step(x, 11.77 / (2 * 0.225), 15.0)
    assert x["probe"] == 1.0


def test_the_estimate_off_poses_the_qp_with_the_specs_mu_and_keeps_its_start():
    off = dict(P, friction_estimation=0)
    x = _grasp(11.77, off)
    for _ in range(800):  # the support drops as in a slip
        x, info = _step(x, 20.0, 9.0, off)
        assert info["qp_mu"] == pytest.approx(0.15)
    assert x["mu_hat"] == pytest.approx(0.2) and x["probe"] == 0.0 and x["mu_conf"] == 0.0


def test_an_upward_push_at_a_held_squeeze_is_not_a_slip():
    x = _grasp(11.77)
    x.update(probe_weight=11.77, mu_hat=0.3, ratio_f=0.225, ratio_ref=0.225)  # probed: no probe starts
    f_n = 11.77 / (2 * 0.225)
    for k in range(1000):  # a 5 N push from below ramping in over 0.3 s, the squeeze held
        x, info = _step(x, f_n, 11.77 - 5.0 * min(1.0, k / 300))
        assert not info["slip"]
    assert x["mu_hat"] == 0.3


def test_a_slip_outside_a_probe_lowers_the_estimate_by_one_safety_step_at_a_time():
    weight, mu_true = 11.77, 0.08  # far below the start's 0.2 / 0.15
    x = _grasp(weight)
    x.update(probe_weight=weight)  # a probe is not due: the slip path alone
    qp_mu, steps = P["mu"], []
    for k in range(int(1.5 / DT)):
        f_n, support = _object(weight, mu_true, qp_mu)
        x, info = _step(x, f_n, support, probe_mode=0.0)
        qp_mu = info["qp_mu"]
        if info["slip"]:
            steps.append((k * DT, x["mu_hat"]))
    # 0.2 -> 0.15 (the QP's mu then), then 0.1125 once the squeeze had squeeze_hold_s to rise
    assert [round(m, 4) for _, m in steps[:2]] == [0.15, 0.1125]
    assert steps[1][0] - steps[0][0] >= P["squeeze_hold_s"]
    assert x["mu_conf"] == 1.0


def test_no_probe_starts_while_the_support_is_short_of_the_weight():
    x = _grasp(11.77)
    x.update(weight_f=6.0)  # a push from below held for 0.5 s: steady, but not the weight
    x, _ = _step(x, 20.0, 6.0)
    assert x["probe"] == 0.0


def test_a_probe_that_reaches_the_least_squeeze_gives_a_lower_bound():
    weight = 3.92  # 0.4 kg on plates of true mu 1.2: the squeeze reaches probe_force_min first
    x = _grasp(weight)
    qp_mu = P["mu"]
    for _ in range(int(3.0 / DT)):
        f_n, support = _object(weight, 1.2, qp_mu)
        x, info = _step(x, f_n, support)
        qp_mu = info["qp_mu"]
        if info["probe_end"]:
            break
    assert x["probe"] == 0.0 and x["mu_conf"] == 0.5
    assert x["mu_hat"] == pytest.approx(weight / (2 * P["probe_force_min"]), rel=0.05)  # the ratio held


def test_until_the_grasps_weight_is_known_the_qp_takes_one_more_safety_factor():
    """A sliding object is carried by what the friction holds, so with the QP's mu above the true one
    the support-led squeeze never catches a slide in the hand-over: one more factor until the weight
    is known, but never more than GRASP_FORCE_SHARE of normal_force_max."""
    pc = {k: ca.DM(v) for k, v in P.items()}
    x = {k: ca.DM(v) for k, v in _grasp(3.92).items()}
    x["weight_at_grasp"] = ca.DM(1.0)
    assert float(fe.qp_mu(x, pc)) == pytest.approx(0.15 / SAFETY)  # the start 0.2 over the factor twice
    x["support_f"] = ca.DM(40.0)  # 0.1125 would need 178 N per plate
    assert float(fe.qp_mu(x, pc)) == pytest.approx(0.15)  # 40 / (2 0.8 80) = 0.31 caps it at the safe one
    x["support_f"] = ca.DM(16.0)
    assert float(fe.qp_mu(x, pc)) == pytest.approx(16.0 / (2 * fe.GRASP_FORCE_SHARE * 80.0))
    x["set_down"] = ca.DM(1.0)  # PLACE restarts the weight estimate: a set-down, not a grasp
    assert float(fe.qp_mu(x, pc)) == pytest.approx(0.15)
    x["weight_at_grasp"], x["set_down"] = ca.DM(0.0), ca.DM(0.0)
    assert float(fe.qp_mu(x, pc)) == pytest.approx(0.15)


def test_a_tick_on_which_a_plate_lets_go_carries_no_ratio():
    x = _grasp(11.77)
    x.update(probe_weight=11.77, mu_hat=0.3, ratio_f=0.2)
    pc = {k: ca.DM(v) for k, v in P.items()}
    W = _wrenches(25.0, 11.77)
    W[0] = -3.0  # the left plate's pads chatter off the object: 3 of 28 N
    out = fe.estimate(W, ca.DM(11.77), {k: ca.DM(v) for k, v in x.items()}, pc, DT, ca.DM(1.0), ca.DM(1.0))
    assert float(out["ratio_f"]) == 0.2
    out = fe.estimate(_wrenches(25.0, 11.77), ca.DM(11.77), {k: ca.DM(v) for k, v in x.items()}, pc, DT,
                      ca.DM(1.0), ca.DM(1.0))  # fmt: skip
    assert float(out["ratio_f"]) > 0.2  # both pressing: the filter moves towards 11.77 / 50


def _held(x: dict, qp_mu: float, weight: float, support: float, ticks: int) -> tuple[dict, float, dict]:
    """`ticks` ticks of a held object of `weight` [N], squeezed as QP (9) asks, reading `support`."""
    for _ in range(ticks):
        x, info = _step(x, weight / (2 * qp_mu), support)
        qp_mu = info["qp_mu"]
    return x, qp_mu, info


def _probing(weight: float, ticks: int) -> tuple[dict, float]:
    """A probe started on a steady grasp of `weight` [N] and run `ticks` ticks on a held object."""
    x, qp_mu, _ = _held(_grasp(weight), P["mu"], weight, weight, ticks)
    assert x["probe"] == 1.0
    return x, qp_mu


def test_a_light_objects_support_rising_by_its_noise_does_not_end_a_probe():
    weight = 3.92  # 0.4 kg: slip_fraction of it is 0.1 N, within the readings' noise
    x, qp_mu = _probing(weight, 50)
    x, qp_mu, _ = _held(x, qp_mu, weight, weight + 0.15, 100)
    assert x["probe"] == 1.0  # a 0.15 N rise: still probing
    x, qp_mu, info = _held(x, qp_mu, weight, weight + 0.4, 100)
    assert x["probe"] == 0.0 and not info["probe_end"] and x["mu_conf"] == 0.0  # probe_disturb_min: a push


def test_a_support_short_by_twice_slip_fraction_ends_the_probe_at_once_with_the_ratio_held_before():
    """The pads chatter as the object starts to slide: the support bounces back over the slip line
    (restarting the dwell) and the ratio jolts up. The probe ends on the first tick the support is
    short by twice slip_fraction, with the largest ratio held before it, corrected for the ratio's
    low-pass lag on the probe's ramp."""
    weight = 11.77
    x, qp_mu = _probing(weight, 100)
    held, f_n, ticks = x["probe_peak"], weight / (2 * qp_mu), 0
    while ticks < 20:  # the support 40 % down, the ratio 20 % up: support_f falls 2 % a tick
        x, info = _step(x, 0.5 * f_n, 0.6 * weight)
        ticks += 1
        if info["probe_end"]:
            break
        held = x["probe_peak"]
    assert info["probe_end"] and ticks <= 5  # slip_dwell_s alone would take 12 ticks
    assert x["probe"] == 0.0 and x["mu_conf"] == 1.0
    assert x["ratio_f"] > held  # the ratio jolting up as it slides is not taken
    assert x["mu_hat"] == pytest.approx(held * (1 + P["probe_rate"] * P["ratio_filter_s"]))


def test_the_spec_rejects_a_safety_factor_below_one_naming_the_field():
    with pytest.raises(SpecError, match="friction_safety"):
        controller_spec(friction_safety=0.9)
    with pytest.raises(SpecError, match="friction_estimation"):
        controller_spec(friction_estimation=2)


# ---- closed loop: MuJoCo, the generated C, typical sensor noise ------------------------------


def _run(mu: float, seed: int, box_mass: float | None = None, estimate: int = 1, **params):
    from sim import metrics, runner, scenarios
    from sim.paper_controller import CBackend, spec_for
    from sim.sensors import TYPICAL_NOISE
    from sim.variant import Variant

    v = Variant(mu=mu, box_mass=box_mass, params=(("friction_estimation", estimate), *params.items()))
    sc = scenarios.with_variant(scenarios.get("optimized"), v)
    ctl = CBackend(spec_for(sc))
    try:
        log = runner.run(sc, ctl, seed=seed, noise=TYPICAL_NOISE, variant=v)
    finally:
        ctl.close()
    return log, metrics.compute(log, sc)


def test_closed_loop_a_friction_of_0_3_is_found_and_the_squeeze_follows_it():
    log, m = _run(0.3, seed=2)
    assert not m["box_dropped"] and m["box_slip_mm"] <= 3.0  # the probes' slips, all of them
    assert m["mu_true"] == pytest.approx(0.3)
    assert abs(m["mu_estimate_error"]) <= 0.15 and m["mu_estimate_settle_s"] <= 3.0
    need = [mass * 9.81 / (2 * 0.3) for mass in (1.2, 1.4)]  # the load phases after the estimate
    for squeeze, n in zip(m["squeeze_mean_n"][1:], need):
        assert 10.0 <= squeeze <= 1.35 * n  # the fixed mu = 0.15 squeezes 2x what is needed
    assert np.isfinite(log.mu_estimate).all() and set(np.unique(log.mu_confidence)) <= {0.0, 0.5, 1.0}


def test_closed_loop_a_preset_above_the_true_friction_is_caught_before_a_drop():
    # the paper's preset 0.15 on a true 0.12 drops the box 1.3 s after the hand-over
    _, m = _run(0.12, seed=1)
    assert not m["box_dropped"] and m["box_slip_mm"] <= 10.0
    assert abs(m["mu_estimate_error"]) <= 0.15


def test_closed_loop_a_heavier_load_holds_with_less_squeeze_than_the_fixed_mu():
    # 2.0 kg at the end (box 1.0 kg and the loads): the fixed 0.15 squeezes 66 N of the 80 N
    # the plates may, the estimate about 43 N
    _, fixed = _run(0.3, seed=1, box_mass=1.0, estimate=0)
    _, est = _run(0.3, seed=1, box_mass=1.0)
    assert not fixed["box_dropped"] and not est["box_dropped"] and est["box_slip_mm"] <= 3.0
    assert est["squeeze_mean_n"][-1] <= 0.75 * fixed["squeeze_mean_n"][-1]
    assert est["qp_failures"] == 0


def test_the_generated_c_equals_the_reference_through_probes_and_slips(controller_functions):
    """The readings of a closed loop with the estimate on (true mu 0.3: two probes, their slips)
    replayed through both: each tick the reference steps from the C state, so each comparison is
    one step of the generated code against the CasADi spec."""
    from codegen.control.reference import ReferenceController
    from codegen.control.signals import pack_input, param_values
    from sim import scenarios
    from sim.ctl_library import CtlLibrary
    from sim.paper_controller import spec_for
    from sim.variant import Variant

    log, _ = _run(0.3, seed=2)
    f = controller_functions
    v = Variant(mu=0.3, params=(("friction_estimation", 1),))
    params = f.p.pack_numeric(param_values(spec_for(scenarios.with_variant(scenarios.get("optimized"), v))))
    ref, c = ReferenceController(f, params), CtlLibrary().controller(params)
    n = int(6.0 / DT)  # both probes (0.4 kg, 1.2 kg)
    est, probe, worst = [], [], {"dq_cmd": 0.0, "target": 0.0, "mu": 0.0}
    try:
        for k in range(n):
            q, dq, tau, w = log.q_meas[k], log.dq_meas[k], log.tau_meas[k], log.wrench[k]
            y, _, info = ref.step(pack_input(f.u, {"q": q, "dq": dq, "tau": tau, "wrench": w.T}), c.state_vector())
            out = c.step(q, dq, tau, w, log.t[k])
            ys = f.y.unpack(y)
            assert out["status"] == info["status"], k
            worst["dq_cmd"] = max(worst["dq_cmd"], float(np.abs(ys["dq_cmd"].ravel() - out["dq_cmd"]).max()))
            worst["target"] = max(
                worst["target"], abs(float(ys["internal_force_target"][0]) - out["internal_force_target"])
            )
            worst["mu"] = max(worst["mu"], abs(float(ys["mu_estimate"][0]) - out["mu_estimate"]))
            assert float(ys["friction_probe"][0]) == out["y"][f.y.offset("friction_probe")], k
            est.append(out["mu_estimate"])
            probe.append(out["y"][f.y.offset("friction_probe")])
    finally:
        c.close()
    assert worst["dq_cmd"] < 1e-4 and worst["target"] < 1e-3 and worst["mu"] < 1e-9, worst
    # the replay went through what it should: two probes, each ending in an estimate
    starts = np.flatnonzero(np.diff(np.array(probe)) > 0.5)
    assert len(starts) == 2 and len(set(np.round(est, 9))) >= 3
    assert np.array(est)[-1] == pytest.approx(log.mu_estimate[n - 1])  # the closed loop's own
