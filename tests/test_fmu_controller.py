"""sim/fmu_controller.py: the `fmu` backend co-simulates the controller FMU with the MuJoCo plant,
reaches the paper's push-both outcomes, and matches the `c` backend tick by tick."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from codegen.control.signals import param_layout, param_values
from sim import controllers, metrics, runner, scenarios
from sim.ctl_library import DEFAULT_LIBRARY, CtlLibrary
from sim.fmu_controller import FmuController
from sim.paper_controller import spec_for
from sim.scenarios import BOX_PUSH_N

ROOT = Path(__file__).resolve().parents[1]
K_A = 800.0  # [N/m] object stiffness of the spec, for expectations (as in test_sim_outcomes)


class Lockstep:
    """Drives the plant with the FMU while the generated C (libctl.so) steps on the very same
    readings; records, per tick, the largest |fmu - c| over every output, and the statuses."""

    name = "fmu"

    def __init__(self, fmu: FmuController, c):
        self.fmu, self.c = fmu, c
        self.diff: list[float] = []
        self.status_equal = True

    def reset(self, reading):
        self.fmu.reset(reading)
        self.c.reset()

    def step(self, reading):
        cmd = self.fmu.step(reading)
        out = self.c.step(reading.q, reading.dq, reading.tau, reading.wrench, reading.t)
        f = self.fmu.last
        self.diff.append(float(np.max(np.abs(f["y"] - out["y"]))))
        self.status_equal &= f["status"] == out["status"] and f["qp_status"] == out["qp_status"]
        return cmd


def _lockstep(scenario, fmi: int, tmp_path: Path, duration: float | None = None):
    """The C side loads its own copy of libctl.so: its pool of OSQP workspaces as generated, as
    the FMU's binary has (a workspace earlier tests have run keeps their last problem's data)."""
    if not DEFAULT_LIBRARY.exists():
        pytest.fail(f"{DEFAULT_LIBRARY} is missing: build it with `make lib` (make test does)")
    spec = spec_for(scenario)
    copy = tmp_path / "libctl_fresh.so"
    shutil.copyfile(DEFAULT_LIBRARY, copy)
    c = CtlLibrary(copy).controller(param_layout(spec).pack_numeric(param_values(spec)))
    fmu = FmuController(spec, fmi=fmi)
    tee = Lockstep(fmu, c)
    try:
        log = runner.run(scenario, tee, duration)
    finally:
        fmu.close()
        c.close()
    return tee, log


def test_fmu_is_a_registered_backend(fmus):
    assert "fmu" in controllers.names()
    ctl = controllers.make("fmu", scenarios.get("optimized"))
    try:
        assert isinstance(ctl, FmuController) and ctl.name == "fmu" and ctl.fmi == 2
        dims = json.loads((ROOT / "generated" / "walkerx" / "manifest.json").read_text())["dimensions"]
        assert len(ctl.output_vrs) == dims["ny"] and len(ctl.param_vrs) == dims["np"]  # every output, every tunable
    finally:
        ctl.close()


def test_push_both_through_the_fmu_matches_c_tick_by_tick_and_reaches_the_outcomes(fmus, tmp_path):
    scenario = scenarios.get("push-both")
    tee, log = _lockstep(scenario, 2, tmp_path)
    # The same C on the same readings: bit-identical outputs and statuses every tick.
    assert len(tee.diff) == len(log.t) and max(tee.diff) == 0.0, f"largest |fmu - c| {max(tee.diff):g}"
    assert tee.status_equal
    # ... and the closed loop driven by the FMU reaches push-both's outcomes (tests/test_sim_outcomes.py).
    m = metrics.compute(log, scenario)
    assert not m["box_dropped"]
    for push in (p for p in scenario.schedule.pushes if p.kind == "box"):
        axis = int(np.flatnonzero(push.wrench[:3])[0])
        sel = (log.t >= push.pulse.start) & (log.t < push.pulse.end)
        moved = (log.box_pos[sel, axis] - log.box_pos[sel][0, axis]) * np.sign(push.wrench[axis])
        assert moved.max() * 1e3 > 0.5 * BOX_PUSH_N / K_A * 1e3, push.label
    assert m["tau_l_hat_peak_nm"] > 0.8 * m["tau_l_applied_peak_nm"], m
    after = log.t >= scenario.schedule.handover.end + 0.5
    assert np.abs(log.tau_l_hat[after] - log.tau_l_true[after]).max() < 0.2 * m["tau_l_applied_peak_nm"]
    assert m["box_disp_arm_push_mm"] < 3.0, m["box_disp_arm_push_mm"]


def test_fmi3_fmu_matches_c_tick_by_tick(fmus, tmp_path):
    tee, log = _lockstep(scenarios.get("constant-12n"), 3, tmp_path, duration=0.6)
    assert max(tee.diff) == 0.0 and tee.status_equal
    assert np.all(log.status == 0)


def test_sim_cli_runs_push_both_with_the_fmu_backend(fmus):
    r = subprocess.run(
        [sys.executable, "-m", "sim", "run", "push-both", "--controller", "fmu", "--duration", "0.3", "--quiet"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "push-both with fmu" in r.stdout
