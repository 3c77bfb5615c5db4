"""The grasp lifecycle's mode machine (codegen/control/grasp_modes.py) in the generated C, on
inputs made up tick by tick (no plant): requests accepted and refused, their guards, the events
that end a mode, and the spec's check of its transition table."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from codegen.control.grasp_modes import MODE, MODE_STATUS_CODE, REQUEST
from codegen.control.spec import SpecError
from codegen.control.status import QP, STATUS
from models.walkerx.controller import controller_spec


@pytest.fixture(scope="module")
def lib():
    from sim.ctl_library import CtlLibrary

    return CtlLibrary()


def _params(lib, **values):
    p = lib.default_params()
    for name, v in values.items():
        p[lib.layouts["p"][name][0]] = v
    return p


def _poses(controller_functions, q):
    """The contact frames' poses [p; rotation vector] at q, left then right (2, 6)."""
    from scipy.spatial.transform import Rotation

    f = controller_functions
    rs = f.spec.robot
    out = []
    for frame in (rs.left_contact, rs.right_contact):
        p, R = f.robot.frame[frame](q)
        out.append(np.r_[np.array(p).ravel(), Rotation.from_matrix(np.array(R)).as_rotvec()])
    return np.array(out)


class Ticks:
    """One controller stepped on a fixed reading (q still, wrench as given), t advancing."""

    def __init__(self, lib, params, q, wrench=None):
        self.c, self.q, self.k = lib.controller(params), np.asarray(q, float), 0
        self.wrench = np.zeros((2, 6)) if wrench is None else np.asarray(wrench, float)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.c.close()  # one controller per process holds the OSQP workspaces

    def step(self, n=1, request=None, **kw):
        if request is not None:
            self.c.request(REQUEST[request], kw.get("pregrasp"), kw.get("move_offset"))
        out = None
        for _ in range(n):
            out = self.c.step(self.q, np.zeros(14), np.zeros(14), self.wrench, 1e-3 * self.k)
            self.k += 1
            self.c.request(0)
        return out


def test_starts_open_and_holds_without_any_qp_failure(lib, controller_functions, grasp_q):
    with Ticks(lib, lib.default_params(), grasp_q) as t:
        J = np.array(controller_functions.robot.J_c(grasp_q))
        for _ in range(50):
            out = t.step()
            assert out["status"] == STATUS["OK"] and out["mode"] == MODE["OPEN"]
            assert out["qp_status"][0] == QP["SKIPPED"]  # no friction QP without a contact
            # the hands held (the elbows may comply in the null space: tau reads 0, not gravity)
            assert np.abs(J @ out["dq_cmd"]).max() < 1e-6
        assert out["mode_status"] == MODE_STATUS_CODE["NONE"] and out["internal_force_target"] == 0.0


def test_a_request_not_allowed_is_refused_and_changes_nothing(lib, grasp_q):
    with Ticks(lib, lib.default_params(), grasp_q) as t:
        t.step(5)
        before = t.c.state_vector()
        out = t.step(request="LIFT", move_offset=(0, 0, 0.05))
        assert out["mode"] == MODE["OPEN"] and out["mode_status"] == MODE_STATUS_CODE["REFUSED"]
        assert out["mode_answer"] == REQUEST["LIFT"]
        after = t.c.state_vector()
        lay = lib.layouts["x"]
        changed = {n for n, (o, r, c) in lay.items() if not np.array_equal(before[o : o + r * c], after[o : o + r * c])}
        # the mode, its data and the clamp's set-points stay (the observer and the null-space motion
        # of the made-up readings go on, as they do every tick)
        kept = {"mode", "goal", "move_from", "move_offset", "move_time", "touched", "p_a_d", "R_a_d", "target"}
        assert not changed & kept, changed & kept
        assert {"mode_status", "mode_answer", "last_request"} <= changed


def test_grasp_approaches_then_closes_then_stops_without_contact(lib, controller_functions, grasp_q):
    """GRASP at the current poses: APPROACH is there at once, CLOSE moves the plates in at
    close_speed; the (made-up) sensors never read contact, so after close_travel it stops: OPEN,
    NO_CONTACT."""
    spec = controller_spec()
    with Ticks(lib, lib.default_params(), grasp_q) as t:
        t.step()
        out = t.step(request="GRASP", pregrasp=_poses(controller_functions, grasp_q))
        assert out["mode"] == MODE["APPROACH"] and out["mode_status"] == MODE_STATUS_CODE["ACCEPTED"]
        out = t.step()
        assert out["mode"] == MODE["CLOSE"]
        # the plates move along their normals into the object: the contact points close on each other
        n1 = np.array(controller_functions.robot.frame[spec.robot.left_contact](grasp_q)[1])[:, 0]
        J = np.array(controller_functions.robot.J_c(grasp_q))
        v = J @ out["dq_cmd"]
        np.testing.assert_allclose(v[0:3], -spec.close_speed * n1, atol=1e-4)
        ticks = int(round(spec.close_travel / spec.close_speed / spec.dt))
        out = t.step(ticks - 2)
        assert out["mode"] == MODE["CLOSE"]
        out = t.step(3)
        assert out["mode"] == MODE["OPEN"] and out["mode_status"] == MODE_STATUS_CODE["NO_CONTACT"]
        assert np.abs(J @ out["dq_cmd"]).max() < 1e-6  # the hands held


def test_a_held_request_is_one_request(lib, controller_functions, grasp_q):
    with Ticks(lib, lib.default_params(), grasp_q) as t:
        t.c.request(REQUEST["GRASP"], _poses(controller_functions, grasp_q))
        for _ in range(20):  # the code stays in the input: accepted once, never refused after
            out = t.c.step(grasp_q, np.zeros(14), np.zeros(14), np.zeros((2, 6)), 0.0)
            assert out["mode_status"] == MODE_STATUS_CODE["ACCEPTED"]
        assert out["mode"] == MODE["CLOSE"]


def test_stop_ends_an_approach(lib, controller_functions, grasp_q):
    far = _poses(controller_functions, grasp_q) + np.r_[0.0, 0.1, 0.0, 0, 0, 0]  # 10 cm away
    with Ticks(lib, lib.default_params(), grasp_q) as t:
        assert t.step(request="GRASP", pregrasp=far)["mode"] == MODE["APPROACH"]
        assert np.abs(t.step(5)["dq_cmd"]).max() > 1e-2  # moving
        out = t.step(request="STOP")
        assert out["mode"] == MODE["OPEN"] and out["mode_status"] == MODE_STATUS_CODE["ACCEPTED"]
        J = np.array(controller_functions.robot.J_c(grasp_q))
        assert np.abs(J @ out["dq_cmd"]).max() < 1e-6  # the hands held


def test_approach_that_cannot_arrive_stops(lib, controller_functions, grasp_q):
    """The (made-up) arms never move, so APPROACH never arrives: after approach_time_max, OPEN."""
    far = _poses(controller_functions, grasp_q) + np.r_[0.0, 0.1, 0.0, 0, 0, 0]
    with Ticks(lib, _params(lib, approach_time_max=0.05), grasp_q) as t:
        t.step(request="GRASP", pregrasp=far)
        out = t.step(60)
        assert out["mode"] == MODE["OPEN"] and out["mode_status"] == MODE_STATUS_CODE["NOT_REACHED"]


def test_lift_too_far_and_release_while_loaded_are_refused(lib, grasp_q, squeeze_wrench):
    """Started clamped on a squeezed object: a LIFT beyond move_offset_max is refused; a RELEASE
    while the plates carry the object (a vertical load on them) too."""
    with Ticks(lib, _params(lib, start_clamped=1), grasp_q, squeeze_wrench(12.0, 0.0).T) as t:
        out = t.step(200)  # the load filter (weight_filter_s) settles
        assert out["mode"] == MODE["CLAMP"]
        out = t.step(request="LIFT", move_offset=(0.0, 0.0, 0.5))
        assert out["mode"] == MODE["CLAMP"] and out["mode_status"] == MODE_STATUS_CODE["REFUSED_TOO_FAR"]
        out = t.step(request="RELEASE")  # the plates carry nothing: accepted
        assert out["mode"] == MODE["RELEASE"] and out["mode_status"] == MODE_STATUS_CODE["ACCEPTED"]
    # the plates carry 0.6 kg (5.9 N): the object hangs on them
    with Ticks(lib, _params(lib, start_clamped=1), grasp_q, squeeze_wrench(12.0, 0.6).T) as loaded:
        loaded.step(200)
        out = loaded.step(request="RELEASE")
        assert out["mode"] == MODE["CLAMP"] and out["mode_status"] == MODE_STATUS_CODE["REFUSED_LOADED"]


@pytest.mark.parametrize(
    "table, needle",
    [
        ((("GRASP", "CLAMP", "LIFT"),), "GRASP leads from OPEN to APPROACH"),
        ((("LIFT", "CLAMP", "HOVER"),), "mode 'HOVER'"),
        ((("JUMP", "CLAMP", "LIFT"),), "request 'JUMP'"),
        ((("LIFT", "CLAMP", "LIFT"), ("LIFT", "CLAMP", "PLACE")), "a second entry"),
        ((), "non-empty"),
    ],
)
def test_bad_transition_tables_are_rejected(table, needle):
    with pytest.raises(SpecError, match="mode_transitions") as e:
        dataclasses.replace(controller_spec(), mode_transitions=table).validate()
    assert needle in str(e.value)


def test_a_table_without_release_refuses_it(grasp_q):
    """The table is the spec's: without its RELEASE entry the generated controller refuses it
    (checked on the reference built from that spec)."""
    from codegen.control.reference import ReferenceController
    from codegen.control.stages import build
    from codegen.robot.functions import load

    table = tuple(e for e in controller_spec().mode_transitions if e[0] != "RELEASE")
    spec = controller_spec(mode_transitions=table, start_clamped=1)
    f = build(spec, load(spec.robot))
    ref = ReferenceController(f)
    u = f.u.pack_numeric({b.name: np.zeros(b.shape) for b in f.u.blocks} | {"q": grasp_q})
    x = ref.initial_state()
    _, x, _ = ref.step(u, x)
    u[f.u.offset("mode_request")] = REQUEST["RELEASE"]
    y, x, _ = ref.step(u, x)
    ys = f.y.unpack(y)
    assert ys["mode"][0] == MODE["CLAMP"] and ys["mode_status"][0] == MODE_STATUS_CODE["REFUSED"]
