"""Generated C (build/runtime/libctl.so) equals the Python reference on the golden sequence.

Both controllers take the recorded inputs of tests/golden/closed_loop_inputs.npz (9000 ticks:
squeeze, box pushes, arm pulls, a load, a pull that drives left_j6 into its limit) with the
parameters the recording used. Every tick the
reference starts from the C controller's state (CtlState.x), so each comparison is one step of
the generated code and its solvers against the exact one, not the drift of two integrations
(a 1e-7 rad difference in the last command moves a position-limit bound (q_max - q_ref)/dt by
1e-4 rad/s). Tolerances: dq_cmd 1e-4 rad/s, W*_r,dx 1e-3 N, tau_l_hat 1e-6 N m,
statuses equal, priority violation of the C below 1e-6.

Both qp_solver modes of the spec run it: 'exact-then-osqp' (the committed generated/, built by
make lib) and 'osqp' (OSQP's embedded solver alone, generated and built into build/osqp-mode by
codegen/emit/lib_build.py). Both meet the same tolerances: for 'osqp' the friction QP runs at
eps 2e-7 / 2e-8 (osqp_code.OSQP_ALONE), since W_r,d = E w* carries its error into level 1
through the internal admittance (at 1e-5 / 2e-6, 18 of the 9000 ticks missed dq_cmd by up to
6.0e-3 rad/s, at the start-up and 2.36-2.37 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codegen.control.reference import ReferenceController
from codegen.control.signals import pack_input
from codegen.control.stages import QP_NAMES

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).resolve().parent / "golden" / "closed_loop_inputs.npz"
TOLERANCE = {"dq_cmd": 1e-4, "internal_force_target": 1e-3, "tau_l_hat": 1e-6}
QP_SOLVERS = ("exact-then-osqp", "osqp")


def _library(qp_solver: str):
    """The C controller built with the spec's qp_solver: make lib's for the default, else one
    generated and built into build/<qp_solver>-mode (never into generated/)."""
    import dataclasses

    from codegen.emit.lib_build import build_library
    from models.walkerx.controller import controller_spec
    from sim.ctl_library import CtlLibrary

    if qp_solver == controller_spec().qp_solver:
        return CtlLibrary()
    out = ROOT / "build" / f"{qp_solver}-mode"
    return CtlLibrary(build_library(dataclasses.replace(controller_spec(), qp_solver=qp_solver), out), out / "gen")


@pytest.fixture(scope="module", params=QP_SOLVERS)
def runs(request, controller_functions):
    f = controller_functions
    g = dict(np.load(GOLDEN))  # NpzFile decompresses on every access
    ref = ReferenceController(f, g["params"])
    lib = _library(request.param)
    assert lib.manifest["qp_solver"] == request.param
    c = lib.controller(g["params"])
    rows = []
    try:
        for k in range(len(g["t"])):
            u = pack_input(f.u, {"q": g["q"][k], "dq": g["dq"][k], "tau": g["tau"][k], "wrench": g["wrench"][k].T})
            x = c.state_vector()
            y, _, info = ref.step(u, x)
            out = c.step(g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k], g["t"][k])
            rows.append((f.y.unpack(y), info, out))
    finally:
        c.close()
    return rows


def _first_failure(values, tol):
    bad = np.nonzero(values > tol)[0]
    return int(bad[0]) if len(bad) else None


@pytest.mark.parametrize("field", sorted(TOLERANCE))
def test_field_matches_the_reference(runs, field, request):
    tol = TOLERANCE[field]  # OSQP alone (osqp_code.OSQP_ALONE) meets the exact solves' tolerances too
    err = np.array([np.max(np.abs(np.atleast_1d(ref[field]) - np.atleast_1d(out[field]))) for ref, _, out in runs])
    tick = _first_failure(err, tol)
    assert tick is None, f"{field}: |C - reference| = {err[tick]:.3e} > {tol:g} first at tick {tick}"
    print(f"{field}: max |C - reference| {err.max():.3e} (tolerance {tol:g})")


def test_statuses_match(runs):
    for k, (_, info, out) in enumerate(runs):
        ref_qp = [info["qp_status"][name] for name in QP_NAMES]
        assert out["qp_status"] == ref_qp, f"QP statuses at tick {k}: C {out['qp_status']}, reference {ref_qp}"
        assert out["status"] == info["status"], f"status at tick {k}: C {out['status']}, reference {info['status']}"


def test_priority_is_kept_in_c(runs):
    viol = np.array([out["priority_violation"] for _, _, out in runs])
    tick = _first_failure(viol, 1e-6)
    assert tick is None, f"priority violation {viol[tick]:.3e} > 1e-6 first at tick {tick}"


def test_each_mode_solves_the_way_it_says(runs, request):
    """osqp: OSQP solved every QP (no exact step); exact-then-osqp: no tick needed OSQP."""
    steps = np.array([out["qp_exact_steps"] for _, _, out in runs])
    iters = np.array([out["qp_iter"] for _, _, out in runs])
    if request.node.callspec.params["runs"] == "osqp":
        assert (steps == -1).all() and (iters[:, 0] > 0).all()
    else:
        assert (steps >= 0).all() and not iters.any()


def test_the_sequence_exercises_what_it_should(runs):
    g = dict(np.load(GOLDEN))
    assert len(g["t"]) >= 5000
    targets = np.array([ref["internal_force_target"][0] for ref, _, _ in runs])
    assert targets.max() > 2.5 * targets[2000]  # the load change raised the squeeze
    tau_l = np.array([np.abs(ref["tau_l_hat"]).max() for ref, _, _ in runs])
    assert tau_l[3400:4200].max() > 3 * tau_l[1800:2000].max()  # the arm pulls show in tau_l_hat
    q_cmd6 = np.array([ref["q_cmd"][5] for ref, _, _ in runs])
    assert q_cmd6.max() == pytest.approx(0.8, abs=1e-9)  # left_j6 commanded onto its limit
    assert g["q"][:, 5].max() > 0.79


def test_bad_inputs_hold_the_same_way(controller_functions):
    """NaN and out-of-range sensor values: same status, same offending element, same held command."""
    from sim.ctl_library import CtlLibrary

    f = controller_functions
    g = dict(np.load(GOLDEN))
    ref = ReferenceController(f)
    c = CtlLibrary().controller(ref.params)
    x = ref.initial_state()
    bad = {0: ("wrench", 4, np.nan), 120: ("wrench", 4, np.nan), 121: ("q", 3, 5.0), 122: ("tau", 9, -np.inf)}
    try:
        for k in range(200):
            q, dq, tau, w = g["q"][k].copy(), g["dq"][k].copy(), g["tau"][k].copy(), g["wrench"][k].copy()
            if k in bad:
                block, i, v = bad[k]
                {"q": q, "tau": tau}.get(block, w.reshape(-1))[i] = v
            u = pack_input(f.u, {"q": q, "dq": dq, "tau": tau, "wrench": w.T})
            y, x, info = ref.step(u, x)
            out = c.step(q, dq, tau, w)
            assert out["status"] == info["status"], k
            assert out["bad_input_index"] == info["input_check"][1], k
            assert np.allclose(out["q_cmd"], f.y.unpack(y)["q_cmd"], atol=1e-6), k  # held: last command
            assert np.all(out["q_cmd"] >= f.q_min) and np.all(out["q_cmd"] <= f.q_max), k
    finally:
        c.close()
