"""ctl_step's own guards (runtime_c/ctl.c), through the built library: parameters checked every
tick against the spec's ranges, the exact QP solves and OSQP as their fallback."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codegen.control.reference import ReferenceController
from codegen.control.signals import pack_input
from codegen.control.status import QP, STATUS

GOLDEN = Path(__file__).resolve().parent / "golden" / "closed_loop_inputs.npz"


@pytest.fixture(scope="module")
def golden():
    return dict(np.load(GOLDEN))


@pytest.fixture
def ctl(golden):
    from sim.ctl_library import CtlLibrary

    c = CtlLibrary().controller(golden["params"])
    yield c
    c.close()


def _tick(c, g, k):
    return c.step(g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k], g["t"][k])


def test_a_parameter_out_of_range_holds_names_it_and_recovers(ctl, golden, controller_functions):
    f, g = controller_functions, golden
    for k in range(300):
        out = _tick(ctl, g, k)
    assert out["status"] == STATUS["OK"]
    x_before, q_last = ctl.state_vector(), out["q_cmd"].copy()
    bad = g["params"].copy()
    index = f.p.offset("B_a") + 2
    bad[index] = -1.0  # B_a must be > 0
    ctl.set_params(bad)
    out = _tick(ctl, g, 300)
    assert out["status"] == STATUS["PARAM_OUT_OF_RANGE"] and out["bad_param_index"] == index
    assert np.array_equal(out["q_cmd"], q_last) and not out["dq_cmd"].any()
    assert np.array_equal(ctl.state_vector(), x_before)  # the state did not move
    bad[index] = np.nan
    assert _tick(ctl, g, 300)["bad_param_index"] == index
    # the reference holds the same way
    ref = ReferenceController(f, bad)
    u = pack_input(f.u, {"q": g["q"][300], "dq": g["dq"][300], "tau": g["tau"][300], "wrench": g["wrench"][300].T})
    y, x_next, info = ref.step(u, x_before)
    assert info["status"] == STATUS["PARAM_OUT_OF_RANGE"] and info["bad_param"] == index
    assert np.array_equal(f.y.unpack(y)["q_cmd"].ravel(), q_last) and np.array_equal(x_next, x_before)
    ctl.set_params(g["params"])
    assert _tick(ctl, g, 300)["status"] == STATUS["OK"]


def test_the_range_check_uses_open_and_closed_bounds(ctl, golden, controller_functions):
    f, g = controller_functions, golden
    p = g["params"].copy()
    p[f.p.offset("K_a")] = 0.0  # K_a >= 0: allowed
    p[f.p.offset("rho")] = 1.0  # rho <= 1: allowed
    ctl.set_params(p)
    assert _tick(ctl, g, 0)["bad_param_index"] == -1
    p[f.p.offset("mu")] = 0.0  # mu > 0
    ctl.set_params(p)
    assert _tick(ctl, g, 1)["bad_param_index"] == f.p.offset("mu")


def test_every_qp_is_solved_exactly_on_the_golden_sequence(ctl, golden):
    steps = np.array([_tick(ctl, golden, k)["qp_exact_steps"] for k in range(len(golden["t"]))])
    assert (steps[:, 0] >= 0).all(), "the friction QP fell back to OSQP"
    assert steps[:, 0].max() <= 2 * 37 + 12


def test_an_infeasible_friction_qp_is_decided_by_the_exact_solver(ctl, golden, controller_functions):
    """Less allowed push than the load needs: the exact solver proves it infeasible (checked in
    the data) and OSQP is not called; the controller squeezes with the most a plate may push."""
    f, g = controller_functions, golden
    for k in range(1500):
        out = _tick(ctl, g, k)
    assert out["internal_force_target"] > 10.0
    p = g["params"].copy()
    p[f.p.offset("normal_force_max")] = 1.0
    p[f.p.offset("internal_force_min")] = 0.5
    ctl.set_params(p)
    out = _tick(ctl, g, 1500)
    assert out["qp_status"][0] == QP["INFEASIBLE"] and out["qp_exact_steps"][0] > 0 and out["qp_iter"][0] == 0
    assert out["status"] == STATUS["FRICTION_QP_INFEASIBLE"]
    assert out["internal_force_target"] == pytest.approx(1.0, abs=1e-12)
