"""One experiment: a scenario, a controller backend and a Variant -> the closed loop's Log and metrics.

`python -m sim run` and every run of a campaign (sim/sweep.py) go through `run`, so a row of a
campaign and the metrics JSON of the same variant from the command line are the same numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sim import controllers, metrics, runner, scenarios
from sim.runner import Log
from sim.scenarios import Scenario
from sim.sensors import NOISE_SETS
from sim.variant import Variant

RECORD_KEYS = ("variant", "spec_hash")  # what a run's metrics JSON has beyond metrics.KEYS


@dataclass
class Result:
    scenario: Scenario  # with the variant applied
    log: Log
    metrics: dict  # metrics.compute, plus `variant` and `spec_hash`


def run(
    scenario: str,
    controller: str,
    variant: Variant | None = None,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> Result:
    """Run `scenario` (a name) with backend `controller` under `variant` for `duration` [s]
    (default: the scenario's)."""
    variant = Variant() if variant is None else variant
    sc = scenarios.with_variant(scenarios.get(scenario), variant)
    ctl = controllers.make(controller, sc)
    try:
        log = runner.run(sc, ctl, duration, variant.seed, NOISE_SETS[variant.noise], progress, variant)
    finally:
        close = getattr(ctl, "close", None)
        if close is not None:
            close()  # its OSQP workspaces back to the library's pool (spec.instances at once)
    m = metrics.compute(log, sc)
    m["variant"] = variant.to_dict()
    m["spec_hash"] = getattr(ctl, "spec_hash", None)
    return Result(sc, log, m)
