"""Generated C equals the Python reference in every mode of the grasp lifecycle.

The recorded inputs of tests/golden/pick_place_inputs.npz (13,500 ticks of the pick-place
scenario: OPEN, APPROACH, CLOSE, CLAMP, LIFT, PLACE, RELEASE, with the operator's requests) go
through both controllers; every tick the reference starts from the C controller's state, as in
test_codegen_equivalence.py, with its tolerances: dq_cmd 1e-4 rad/s, W*_r,dx 1e-3 N, statuses and
modes equal.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codegen.control.grasp_modes import MODES
from codegen.control.reference import ReferenceController
from codegen.control.stages import QP_NAMES

GOLDEN = Path(__file__).resolve().parent / "golden" / "pick_place_inputs.npz"
TOLERANCE = {"dq_cmd": 1e-4, "internal_force_target": 1e-3}


@pytest.fixture(scope="module")
def runs(controller_functions):
    from sim.ctl_library import CtlLibrary

    f = controller_functions
    g = dict(np.load(GOLDEN))
    ref = ReferenceController(f, g["params"])
    c = CtlLibrary().controller(g["params"])
    rows = []
    try:
        for k in range(len(g["t"])):
            operator = {
                "mode_request": g["mode_request"][k],
                "pregrasp": g["pregrasp"][k].T,
                "move_offset": g["move_offset"][k],
            }
            sensors = {"q": g["q"][k], "dq": g["dq"][k], "tau": g["tau"][k], "wrench": g["wrench"][k].T}
            u = f.u.pack_numeric({**sensors, **operator})
            x = c.state_vector()
            y, _, info = ref.step(u, x)
            c.request(int(g["mode_request"][k]), g["pregrasp"][k], g["move_offset"][k])
            out = c.step(g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k], g["t"][k])
            rows.append((f.y.unpack(y), info, out))
    finally:
        c.close()
    return g, rows


def test_every_mode_is_in_the_recording(runs):
    g, _ = runs
    assert set(g["mode"].tolist()) == set(range(len(MODES)))


def test_c_replays_the_recording(runs):
    """The C run now is the recorded one (the library is the one the recording was made with)."""
    g, rows = runs
    assert [out["mode"] for _, _, out in rows] == g["mode"].tolist()
    assert [out["status"] for _, _, out in rows] == g["status"].tolist()


def test_modes_and_statuses_equal(runs):
    _, rows = runs
    for k, (y, info, out) in enumerate(rows):
        assert int(y["mode"][0]) == out["mode"] and int(y["mode_status"][0]) == out["mode_status"], k
        assert info["status"] == out["status"], k
        for i, name in enumerate(QP_NAMES):
            assert info["qp_status"][name] == out["qp_status"][i], (k, name)


@pytest.mark.parametrize("name", sorted(TOLERANCE))
def test_outputs_equal_in_every_mode(runs, name):
    g, rows = runs
    err = np.array([np.abs(np.ravel(y[name]) - np.ravel(out[name])).max() for y, _, out in rows])
    for m in range(len(MODES)):
        sel = g["mode"] == m
        assert err[sel].max() <= TOLERANCE[name], f"{name} in {MODES[m]}: {err[sel].max():.3g}"


def test_no_friction_qp_before_contact(runs):
    """QP (9) is not posed in OPEN, APPROACH and RELEASE: skipped, never infeasible there."""
    g, rows = runs
    for m in ("OPEN", "APPROACH", "RELEASE"):
        ticks = np.flatnonzero(g["mode"] == MODES.index(m))
        assert ticks.size and all(rows[k][2]["qp_status"][0] == 4 for k in ticks), m
