"""A bounded tick on every input (qp_solver 'exact-then-osqp', the default): the exact methods
decide every QP of an infeasible sequence and of the fuzz corpus, so OSQP (the fallback, capped
to fit the cycle) runs on none of them; the infeasible verdicts are qpOASES' too."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from codegen.control.reference import ReferenceController
from codegen.control.signals import pack_input
from codegen.control.stages import QP_NAMES
from codegen.control.status import QP, STATUS
from sim import sequences

ROOT = Path(__file__).resolve().parents[1]
FUZZ = ROOT / "runtime_c" / "fuzz"
TICKS = 1500  # of the overloaded golden sequence (the squeeze, then a box push)


@pytest.fixture(scope="module")
def overloaded_runs(controller_functions):
    from sim.ctl_library import CtlLibrary

    f = controller_functions
    g = sequences.golden()
    h = sequences.overloaded({k: v[:TICKS] if k != "params" else v for k, v in g.items()}, f)
    ref, c = ReferenceController(f, h["params"]), CtlLibrary().controller(h["params"])
    rows = []
    try:
        for k in range(TICKS):
            u = pack_input(f.u, {"q": h["q"][k], "dq": h["dq"][k], "tau": h["tau"][k], "wrench": h["wrench"][k].T})
            y, _, info = ref.step(u, c.state_vector())  # one step of each from the C state
            out = c.step(h["q"][k], h["dq"][k], h["tau"][k], h["wrench"][k], h["t"][k])
            rows.append((f.y.unpack(y), info, out))
    finally:
        c.close()
    return rows


def test_an_overload_is_infeasible_on_every_tick_for_both_solvers(overloaded_runs):
    for k, (_, info, out) in enumerate(overloaded_runs):
        assert out["qp_status"] == [info["qp_status"][name] for name in QP_NAMES], k
        assert out["qp_status"][0] == QP["INFEASIBLE"] and out["status"] == info["status"], k
        assert out["status"] == STATUS["FRICTION_QP_INFEASIBLE"], k


def test_no_tick_of_the_overload_calls_osqp(overloaded_runs):
    assert all(not any(out["qp_iter"]) for _, _, out in overloaded_runs)
    assert min(out["qp_exact_steps"][0] for _, _, out in overloaded_runs) > 0  # the dual solver decided


def test_the_overloaded_ticks_match_the_reference(overloaded_runs, controller_functions):
    f_max = controller_functions.spec.normal_force_max
    for k, (ref, _, out) in enumerate(overloaded_runs):
        assert np.max(np.abs(ref["dq_cmd"].ravel() - out["dq_cmd"])) < 1e-4, k
        assert abs(ref["internal_force_target"][0] - out["internal_force_target"]) < 1e-3, k
    assert overloaded_runs[-1][2]["internal_force_target"] == pytest.approx(f_max)  # squeezing with the most


def _replay_corpus() -> list[tuple[list[int], list[int]]]:
    """(qp_status, qp_iter) of every tick of the ctl_step corpus replayed by the harness (fuzz_replay.c)."""
    subprocess.run(["make", "-s", "-C", str(FUZZ), "replay"], check=True, capture_output=True)
    corpus = sorted(str(p) for p in (FUZZ / "corpus" / "ctl_step").iterdir())
    r = subprocess.run(
        [str(ROOT / "build" / "fuzz" / "fuzz_ctl_step_replay"), *corpus],
        capture_output=True, text=True, check=True, env={"FUZZ_VERBOSE": "1"},
    )  # fmt: skip
    ticks = re.findall(r"qp_status ([\d ]+), qp_iter ([\d ]+)", r.stderr)  # CTL_NQP numbers each
    return [([int(v) for v in st.split()], [int(v) for v in it.split()]) for st, it in ticks]


def test_no_tick_of_the_fuzz_corpus_calls_osqp():
    """Gains near the top of their range (a commanded velocity of 1e30), semidefinite QPs (rho or
    the regularisation at 0), kN wrenches: each QP solved, proven infeasible or failed at once on
    data that is not finite, never handed to OSQP."""
    ticks = _replay_corpus()
    assert all(len(st) == len(it) == len(QP_NAMES) for st, it in ticks)
    reached = [st for st, _ in ticks if st[0] != QP["SKIPPED"] or st[1] != QP["SKIPPED"]]
    assert len(reached) > 1000  # the corpus reaches the QPs (not only the input check)
    assert sum(st[0] == QP["INFEASIBLE"] for st in reached) > 100
    assert all(not any(it) for _, it in ticks), "OSQP ran on a tick of the fuzz corpus"
