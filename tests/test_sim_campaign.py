"""sim/campaign.py: a campaign file expands to the same runs every time; rules; clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim import campaign
from sim.campaign import GRID26, CampaignError, parse


def _c(**group):
    return {"rules": {"box_slip_mm": "<= 3"}, "group": [{"name": "g", "scenarios": ["push-box"], **group}]}


def test_grid_is_every_combination_with_fixed_fields():
    c = parse(_c(grid={"mu": [0.2, 0.3], "noise": ["none", "typical"]}, fixed={"latency_ms": 2}))
    assert len(c.runs) == 4
    pairs = {(r.variant.mu, r.variant.noise) for r in c.runs}
    assert pairs == {(0.2, "none"), (0.2, "typical"), (0.3, "none"), (0.3, "typical")}
    assert all(r.variant.latency_ms == 2 for r in c.runs)
    assert [r.run_id for r in c.runs] == ["g-0000", "g-0001", "g-0002", "g-0003"]


def test_draws_are_seeded_and_the_expansion_deterministic():
    random = {"push_scale": {"uniform": [0, 2]}, "push_direction": {"choice": "grid26"}, "seed": {"integers": [0, 9]}}
    g = {"draws": 5, "draw_seed": 3, "random": random}
    a, b = parse(_c(**g)), parse(_c(**g))
    assert [r.key for r in a.runs] == [r.key for r in b.runs]
    assert len({r.key for r in a.runs}) == 5
    for r in a.runs:
        assert 0 <= r.variant.push_scale <= 2 and 0 <= r.variant.seed <= 9
        assert any(np.allclose(r.variant.push_direction, d) for d in GRID26)
    c = parse(_c(**{**g, "draw_seed": 4}))
    assert [r.key for r in c.runs] != [r.key for r in a.runs]


def test_grid26_is_the_3x3x3_grid_without_its_centre():
    assert len(GRID26) == 26 and len(set(GRID26)) == 26
    assert all(math.isclose(np.linalg.norm(d), 1.0) for d in GRID26)
    assert (0.0, 0.0, -1.0) in GRID26 and tuple(1 / math.sqrt(3) for _ in range(3)) in GRID26


def test_rules_pass_fail_and_null():
    c = parse(_c(rules={"box_dropped": "== false"}, grid={"mu": [0.2]}))
    rules = {r.metric: r for r in c.runs[0].rules}
    assert set(rules) == {"box_slip_mm", "box_dropped"}  # the campaign's and the group's
    assert rules["box_slip_mm"].passes({"box_slip_mm": 2.9}) and not rules["box_slip_mm"].passes({"box_slip_mm": 3.1})
    assert not rules["box_slip_mm"].passes({"box_slip_mm": None})  # a metric a run cannot show fails
    dropped = rules["box_dropped"]
    assert dropped.passes({"box_dropped": False}) and not dropped.passes({"box_dropped": True})
    own = parse(_c(rules={"plate_gap_min_mm": ">= 270"}, inherit_rules=False, grid={"mu": [0.2]}))
    assert [r.metric for r in own.runs[0].rules] == ["plate_gap_min_mm"]


@pytest.mark.parametrize(
    "d, words",
    [
        ({"group": []}, ["at least one group"]),
        (_c(grid={"friction": [0.2]}), ["friction", "allowed"]),
        (_c(grid={"mu": [9.0]}), ["mu", "(0.0, 2.0]"]),
        (_c(rules={"box_slip_mm": "about 3"}), ["box_slip_mm", "OP VALUE"]),
        ({"group": [{"name": "g", "scenarios": ["push-everything"]}]}, ["push-everything", "push-box"]),
        ({"group": [{"name": "g", "scenarios": ["push-box"], "controllers": ["matlab"]}]}, ["matlab", "hold"]),
        (_c(grid={"mu": [0.2, 0.2]}), ["same run"]),
        (_c(duration=-1), ["duration", "(0, 3600]"]),
        (_c(random={"mu": {"gauss": [0, 1]}}, draws=2), ["gauss", "uniform"]),
        ({"groups": []}, ["groups", "allowed"]),
    ],
)
def test_bad_campaigns_name_the_entry(d, words):
    with pytest.raises(CampaignError) as e:
        parse(d)
    for w in words:
        assert w in str(e.value)


def test_shipped_campaigns():
    quick, full = campaign.load("envelope-quick"), campaign.load("envelope")
    assert 1 <= len(quick.runs) <= 40 and len(full.runs) >= 500
    v = [r.variant for r in full.runs]
    mus = [x.mu for x in v if x.mu is not None]
    assert min(mus) <= 0.10 and max(mus) >= 0.6
    masses = [x.box_mass for x in v if x.box_mass is not None]
    assert min(masses) <= 0.2 and max(masses) >= 1.0
    dirs = {x.push_direction for x in v if x.push_direction is not None}
    assert all(any(np.allclose(d, x) for x in dirs) for d in GRID26)
    assert max(x.push_scale for x in v) >= 2.0 and max(x.arm_push_scale for x in v) >= 2.0  # 10 N, 40 N
    assert {x.noise for x in v} == {"none", "typical", "typical-3x"} and len({x.seed for x in v}) >= 3
    scen = {r.scenario for r in full.runs}
    assert {"optimized", "push-box", "push-arms-same", "push-arms-opposite", "push-both", "loads-push"} <= scen
    with pytest.raises(CampaignError, match="envelope-quick"):
        campaign.load("nope")
