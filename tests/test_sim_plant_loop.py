"""sim/plant_loop: the closed loop's ticks in C equal the Python loop (sim/runner.py), tick for tick.

Needs build/runtime/libctl.so and build/sim/libplant_loop.so (`make test` builds both). Every Log
array is compared to 1e-9; on this machine they are bitwise equal (the C follows the Python's
operation order, built with -ffp-contract=off; only step_time, a measured duration, differs).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from sim import controllers, plant_loop, runner, scenarios
from sim.ctl_library import DEFAULT_LIBRARY
from sim.sensors import NOISE_SETS
from sim.variant import Variant


@pytest.fixture(autouse=True)
def _built():
    for lib in (DEFAULT_LIBRARY, plant_loop.LIBRARY):
        if not lib.exists():
            pytest.fail(f"{lib} is missing: run `make lib plant-loop` (make test does)")


def _run(name: str, duration: float, variant: Variant, loop: str) -> runner.Log:
    sc = scenarios.with_variant(scenarios.get(name), variant)
    ctl = controllers.make("c", sc)
    try:
        return runner.run(sc, ctl, duration, variant.seed, NOISE_SETS[variant.noise], None, variant, loop=loop)
    finally:
        ctl.close()  # gives its OSQP workspaces back to the library's pool


CASES = {
    "optimized": ("optimized", 6.2, Variant()),  # the release, both load placements and fades
    "push-both": ("push-both", 3.0, Variant()),  # box and arm pushes (tau_l_true), overlapping
    "push-box-variant": (
        "push-box",
        2.4,
        Variant(
            push_direction=(1.0, 1.0, 0.0), push_scale=1.5, mu=0.3, box_mass=0.6, latency_ms=3, noise="typical", seed=2
        ),
    ),  # fmt: skip
    "joint-limit": ("joint-limit", 2.3, Variant()),  # an arm push at a point of its body
}


@pytest.mark.parametrize("case", list(CASES))
def test_c_loop_equals_python_loop(case):
    name, duration, variant = CASES[case]
    py = _run(name, duration, variant, "python")
    c = _run(name, duration, variant, "c")
    assert py.arrays.keys() == c.arrays.keys()
    for key, ref in py.arrays.items():
        got = c.arrays[key]
        assert got.shape == ref.shape and got.dtype == ref.dtype, key
        if key != "step_time":
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9, err_msg=key)
    assert c.status_messages == py.status_messages
    assert np.all(c.step_time > 0)
    if case == "push-both":
        assert np.abs(c.tau_l_true).max() > 1.0 and c.box_push.any() and c.arm_push.any()
    if case == "optimized":
        assert c.load_pos[-1, :, 2].min() > c.box_pos[-1, 2]  # both loads were set on the box


def test_noise_drawn_at_once_equals_the_sensors_draws():
    # plant_loop draws every tick's noise in one standard_normal call: Generator.normal(0, s)
    # is 0.0 + s * standard_normal, element by element, in order.
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    seq = [np.concatenate([a.normal(0.0, 2e-5, 14), a.normal(0.0, 0.1, (2, 3)).ravel()]) for _ in range(3)]
    z = b.standard_normal((3, 20))
    np.testing.assert_array_equal(np.array(seq), np.hstack([0.0 + 2e-5 * z[:, :14], 0.0 + 0.1 * z[:, 14:]]))


def test_missing_library_falls_back_to_the_python_loop(monkeypatch, tmp_path, caplog):
    sc = scenarios.get("optimized")
    ctl = controllers.make("c", sc)
    try:
        assert plant_loop.unavailable(ctl) is None
        monkeypatch.setattr(plant_loop, "LIBRARY", tmp_path / "libplant_loop.so")
        assert "not found" in plant_loop.unavailable(ctl)
        with caplog.at_level(logging.DEBUG, logger="sim.runner"):
            log = runner.run(sc, ctl, 0.02)
        assert "closed loop in Python" in caplog.text and "not found" in caplog.text
        assert log.q.shape == (20, 14)
        with pytest.raises(RuntimeError, match="not found"):
            runner.run(sc, ctl, 0.02, loop="c")
    finally:
        ctl.close()
    hold = controllers.make("hold", sc)
    assert "not the C controller" in plant_loop.unavailable(hold)


def test_progress_is_reported_at_the_same_ticks():
    sc = scenarios.get("push-box")
    seen = {}
    for loop in ("python", "c"):
        ctl = controllers.make("c", sc)
        try:
            seen[loop] = []
            runner.run(sc, ctl, 0.45, progress=seen[loop].append, loop=loop)
        finally:
            ctl.close()
    assert seen["c"] == seen["python"] and seen["c"][-1] == 1.0 and len(seen["c"]) > 100
