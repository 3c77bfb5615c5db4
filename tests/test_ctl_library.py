"""sim/ctl_library.py: several controllers of one library in one process, each an instance of its
own (its CtlState and its set of the pool of OSQP workspaces), up to the spec's `instances`.

The instances step interleaved, each on its own stretch of the golden sequence with its own
parameters, and must equal tick for tick (bit for bit) the same stretch run alone in a freshly
loaded copy of the library. With qp_solver 'osqp' every QP is OSQP's, warm-started from the
last tick: instances sharing a workspace would see each other's iterates. The default mode
solves exactly and OSQP stays the untouched fallback, so there the run checks the states.
"""

from __future__ import annotations

import ctypes
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from sim.ctl_library import DEFAULT_GENERATED, DEFAULT_LIBRARY, CtlError, CtlLibrary

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / "closed_loop_inputs.npz"
TICKS = 400
STRETCH = 2000  # instance k runs ticks k * STRETCH ... + TICKS of the golden sequence


def _built(qp_solver: str) -> tuple[Path, Path]:
    """(libctl.so, generated folder) of the spec with qp_solver: make lib's for the default, else
    the one codegen/emit/lib_build.py builds into build/<qp_solver>-mode (as the equivalence test)."""
    from codegen.emit.lib_build import build_library
    from models.walkerx.controller import controller_spec

    if qp_solver == controller_spec().qp_solver:
        if not DEFAULT_LIBRARY.exists():
            pytest.fail(f"{DEFAULT_LIBRARY} is missing: build it with `make lib` (make test does)")
        return DEFAULT_LIBRARY, DEFAULT_GENERATED
    out = ROOT / "build" / f"{qp_solver}-mode"
    return build_library(dataclasses.replace(controller_spec(), qp_solver=qp_solver), out), out / "gen"


def _fresh(built: tuple[Path, Path], folder: Path, name: str) -> CtlLibrary:
    """A copy of the library loaded anew: its pool of workspaces as generated (dlopen of a path
    already loaded would hand back the same one)."""
    copy = folder / f"{name}.so"
    shutil.copyfile(built[0], copy)
    return CtlLibrary(copy, built[1])


@pytest.fixture(scope="module")
def golden():
    return dict(np.load(GOLDEN))


def _params(lib: CtlLibrary, golden: dict, k: int) -> np.ndarray:
    """Instance k's parameters: the recording's, with a softer squeeze loop for odd k."""
    p = golden["params"].copy()
    if k % 2:
        p[lib.layouts["p"]["k_p"][0]] *= 0.5
    return p


def _tick(ctl, g: dict, i: int) -> np.ndarray:
    out = ctl.step(g["q"][i], g["dq"][i], g["tau"][i], g["wrench"][i], g["t"][i])
    return np.concatenate([out["y"], [out["status"]], out["qp_status"], out["qp_iter"], out["qp_exact_steps"]])


@pytest.mark.parametrize("qp_solver", ["exact-then-osqp", "osqp"])
def test_instances_stepping_interleaved_each_equal_their_run_alone(qp_solver, golden, tmp_path):
    built = _built(qp_solver)
    lib = _fresh(built, tmp_path, "together")
    n = lib.instances
    assert n >= 2
    ctls = [lib.controller(_params(lib, golden, k)) for k in range(n)]
    together = [[] for _ in range(n)]
    for j in range(TICKS):
        for k, ctl in enumerate(ctls):
            together[k].append(_tick(ctl, golden, k * STRETCH + j))
    for ctl in ctls:
        ctl.close()
    for k in range(n):
        alone_lib = _fresh(built, tmp_path, f"alone{k}")
        ctl = alone_lib.controller(_params(alone_lib, golden, k))
        alone = [_tick(ctl, golden, k * STRETCH + j) for j in range(TICKS)]
        ctl.close()
        a, b = np.array(together[k]), np.array(alone)
        if qp_solver == "osqp":
            assert a[:, -6:-3].sum() > 0  # OSQP iterated: the workspaces were in use
        bad = np.nonzero(np.any(a != b, axis=1))[0]
        assert not len(bad), f"instance {k} of {n} differs from its run alone first at tick {bad[0]}"


def test_one_more_than_the_spec_s_instances_is_refused_with_the_reason(golden):
    lib = CtlLibrary()
    n = lib.instances
    ctls = [lib.controller() for _ in range(n)]
    try:
        with pytest.raises(CtlError, match=rf"every one of the spec's instances .* is in use .*\({n} instances\)"):
            lib.controller()
        # ctl_init again on a state that holds a set keeps it, however often
        init = lib.function("ctl_init")
        for _ in range(n + 1):
            assert init(ctls[0].state, ctypes.byref(ctls[0].params)) == 0
        ctls[1].close()
        ctls[1] = lib.controller()  # a released set is free again
        out = ctls[1].step(golden["q"][0], golden["dq"][0], golden["tau"][0], golden["wrench"][0], golden["t"][0])
        assert out["status"] == 0
    finally:
        for ctl in ctls:
            ctl.close()


def test_the_n_plus_first_init_returns_pool_full_and_its_message():
    lib = CtlLibrary()
    ctls = [lib.controller() for _ in range(lib.instances)]
    try:
        state = ctypes.create_string_buffer(lib.state_size)
        params = lib.Params()
        params.values[:] = lib.default_params()
        rc = lib.function("ctl_init")(state, ctypes.byref(params))
        assert rc == -3  # CTL_INIT_POOL_FULL
        why = lib.function("ctl_init_message")(rc).decode()
        assert "release one, or generate the spec with more `instances`" in why
        step = lib.function("ctl_step")
        out, inp = lib.Output(), lib.Input()
        assert step(state, ctypes.byref(params), ctypes.byref(inp), ctypes.byref(out)) == 7  # CTL_NOT_INITIALIZED
    finally:
        for ctl in ctls:
            ctl.close()
