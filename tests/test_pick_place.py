"""The whole task from open hands in MuJoCo (scenario pick-place, issue targets): GRASP, LIFT 5 cm,
hold 3 s with a box push and an arm pull, PLACE, RELEASE, with the generated C, without noise and
with typical sensor noise on 5 seeds; and the same outcome through the FMU."""

from __future__ import annotations

import pytest

from sim import experiment
from sim.variant import Variant

TARGETS = {  # metric: (limit, at most or at least)
    "contact_peak_ratio": (1.5, "max"),
    "grasp_time_s": (1.5, "max"),
    "lift_slip_mm": (2.0, "max"),
    "hold_slip_mm": (3.0, "max"),
    "place_error_mm": (3.0, "max"),
    "release_clearance_mm": (20.0, "min"),
}
MODES = ["OPEN", "APPROACH", "CLOSE", "CLAMP", "LIFT", "CLAMP", "PLACE", "CLAMP", "RELEASE", "OPEN"]


def _check(m: dict) -> list[str]:
    bad = [
        f"{k} {m[k]}"
        for k, (lim, how) in TARGETS.items()
        if m[k] is None or (m[k] > lim if how == "max" else m[k] < lim)
    ]
    if m["box_dropped"] or m["mode_failures"] or m["qp_failures"]:
        bad.append(f"dropped {m['box_dropped']}, mode failures {m['mode_failures']}, QP failures {m['qp_failures']}")
    if [name for _, name in m["modes"]] != MODES:
        bad.append(f"modes {m['modes']}")
    return bad


@pytest.fixture(scope="module")
def clean():
    return experiment.run("pick-place", "c", Variant(), None).metrics


def test_pick_place_without_noise(clean):
    assert not _check(clean), _check(clean)


@pytest.mark.parametrize("seed", range(5))
def test_pick_place_with_typical_noise(seed):
    m = experiment.run("pick-place", "c", Variant(noise="typical", seed=seed), None).metrics
    assert not _check(m), (seed, _check(m))


def test_pick_place_through_the_fmu_is_the_same(clean, fmus):
    m = experiment.run("pick-place", "fmu", Variant(), None).metrics
    assert [name for _, name in m["modes"]] == [name for _, name in clean["modes"]]
    for k in TARGETS:
        assert m[k] == pytest.approx(clean[k], rel=1e-6, abs=1e-6), k


def test_the_paper_scenarios_keep_the_hand_over_start():
    """The paper's scenarios start clamped on the welded box (start_clamped = 1): no mode change."""
    m = experiment.run("optimized", "c", Variant(), 2.0).metrics
    assert "modes" not in m and not m["box_dropped"] and m["qp_failures"] == 0
