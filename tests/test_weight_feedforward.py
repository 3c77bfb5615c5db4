"""codegen/control/weight_feedforward.py: the weight taken at the grasp, a load adopted once it has
settled, a push not; and in closed loop the box keeping its height under its loads."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.control.weight_feedforward import weight_feedforward

P = {"weight_feedforward": 1, "weight_filter_s": 0.05, "weight_band": 0.5, "weight_min": 1.5,
     "weight_grasp_s": 0.2, "weight_dwell_s": 1.0, "weight_adopt_s": 0.3}  # fmt: skip
DT = 0.001
X0 = {"weight_f": 0.0, "weight_anchor": 0.0, "weight_settled": 0.0, "weight_f0": 0.0, "weight_at_grasp": 1.0,
      "weight": 0.0, "armed": 0.0}  # fmt: skip


def _run(forces, armed=1.0, x=None, p=P):
    """Steps through the measured W_a,z values `forces` [N]; returns the last state and the
    estimates [N] per tick."""
    x = dict(X0) if x is None else x
    est = []
    for f in forces:
        out = weight_feedforward(ca.DM(f), ca.DM(armed), {k: ca.DM(v) for k, v in x.items()},
                                 {k: ca.DM(v) for k, v in p.items()}, DT)  # fmt: skip
        x = {k: float(v) for k, v in out.items() if k != "feed"}
        x["armed"] = float(armed)  # the grasp's latch, as the stage keeps it
        est.append((x["weight"], float(out["feed"])))
    return x, np.array(est)


def _hold(f, seconds):
    return [f] * int(round(seconds / DT))


def test_nothing_is_fed_forward_before_the_grasp():
    _, est = _run(_hold(3.9, 1.0), armed=0.0)
    assert np.all(est == 0.0)


def test_the_weight_is_taken_as_it_comes_on_at_the_grasp_then_known():
    # squeezing a supported object (a drift under weight_min is no lift), then the lift
    forces = list(np.linspace(0.3, 0.9, 800)) + list(np.linspace(0.9, 3.9, 500)) + _hold(3.9, 0.5)
    x, est = _run(forces)
    assert est[1299, 0] == pytest.approx(3.9, abs=0.4)  # followed while it came on (a 50 ms filter)
    assert x["weight_at_grasp"] == 0.0 and x["weight"] == pytest.approx(3.9, abs=0.01)
    # a 5 N push on a 0.5 s plateau (0.3 s ramps) is not adopted: the box still yields to it
    push = list(3.9 + 5 * np.sin(np.linspace(0, np.pi / 2, 300)) ** 2) + _hold(8.9, 0.5)
    push += list(3.9 + 5 * np.cos(np.linspace(0, np.pi / 2, 300)) ** 2) + _hold(3.9, 2.0)
    x2, est2 = _run(push, x=dict(x))
    assert np.abs(est2[:, 0] - 3.9).max() < 0.05
    # a load set down stays: adopted once it has settled for weight_dwell_s, then within 2 %
    x3, est3 = _run(_hold(11.75, 3.0), x=dict(x2))
    k_adopt = int(np.argmax(np.abs(est3[:, 0] - 3.9) > 0.05))
    assert 1.0 <= k_adopt * DT <= 1.2  # the 50 ms filter settles into the band (0.14 s), then the dwell
    assert x3["weight"] == pytest.approx(11.75, rel=0.02)


def test_switched_off_it_estimates_but_feeds_nothing():
    p = dict(P, weight_feedforward=0)
    forces = list(np.linspace(0.0, 3.9, 500)) + _hold(3.9, 1.0)
    x, est = _run(forces, p=p)
    assert x["weight"] == pytest.approx(3.9, abs=0.01) and np.all(est[:, 1] == 0.0)


@pytest.mark.parametrize("on", [1, 0])
def test_closed_loop_the_box_keeps_its_height_under_its_loads(on):
    from sim import experiment
    from sim.variant import Variant

    r = experiment.run("optimized", "c", Variant(params=(("weight_feedforward", on),)))
    t, z = r.log.t, r.log.box_pos[:, 2]
    before = z[np.searchsorted(t, 1.99)]  # the box's weight on the plates, before the loads
    drop_mm = (before - z[-1]) * 1e3
    sag_mm = (0.8 + 0.2) * 9.81 / 800.0 * 1e3  # the loads' weight over K_a,z: the paper's (8)
    if on:
        assert abs(drop_mm) < 1.0 and r.metrics["box_offset_final_mm"] < 1.0
    else:
        assert drop_mm == pytest.approx(sag_mm, rel=0.15)
