"""Two 6-joint UR5 arms (models/dual_ur5): the robot layer from example-robot-data's URDF with
offset contact frames, and the generated C against the Python reference on 1000 ticks.

The closed loops of the C tests use a simple plant, not MuJoCo (there is no dual-UR5 scene):
the joints follow the C's position command through a 20 ms first-order servo lag; the box
between the plates is a spring (20 kN/m) that pushes each plate out along its contact normal,
its weight shared by the plates; the F/T sensors read those forces at the sensor origin in
sensor axes, the joint torques are g(q) less the plates' forces through J^T. Two sequences of
1000 ticks (2 s at dt = 2 ms): `clamped` (start_clamped: a load, a push on the box, a pull on
the left arm) and `from-open-hands` (GRASP, CLOSE, CLAMP, LIFT with the operator's requests).
Every tick the reference starts from the C's state (as tests/test_codegen_equivalence.py),
within that file's tolerances.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_codegen_equivalence import TOLERANCE

from codegen.control.grasp_modes import MODE, REQUEST
from codegen.control.reference import ReferenceController
from codegen.control.signals import param_values
from codegen.control.stages import QP_NAMES, build
from codegen.control.status import QP
from codegen.robot.functions import load
from models.dual_ur5 import grasp
from models.dual_ur5.controller import controller_spec
from models.dual_ur5.robot import CONTACT_IN_TOOL0, PLATE_OFFSET, robot_spec, ur5_urdf

ROOT = Path(__file__).resolve().parents[1]
TICKS = 1000
SERVO_TAU = 0.02  # joint servo lag [s]
BOX_STIFFNESS = 20000.0  # [N/m], the box's squeeze spring
BOX_PRELOAD = 12.0  # [N] at the nominal plate gap (the spring's rest width is that much wider)


@pytest.fixture(scope="module")
def ur5():
    return load(robot_spec())


def test_no_urdf_is_copied_into_the_repository():
    """The UR5 comes from the installed package; the two-arm URDF is composed under build/."""
    files = [p.name for p in (ROOT / "models" / "dual_ur5").iterdir()]
    assert "robot.py" in files and not [f for f in files if f.endswith((".urdf", ".xacro", ".xml"))]
    spec = robot_spec()
    assert Path(spec.urdf).is_relative_to(ROOT / "build")
    single = pin.buildModelFromUrdf(str(ur5_urdf()))
    both = pin.buildModelFromUrdf(str(spec.urdf))
    assert both.nq == 2 * single.nq == 12
    mass = [sum(m.inertias[j].mass for j in range(1, m.njoints)) for m in (single, both)]
    assert abs(mass[1] - 2 * mass[0]) < 1e-12


def test_nominal_posture_puts_the_plates_on_the_box_faces(ur5):
    q = np.array(grasp.NOMINAL_Q)
    for side, (p, R) in grasp.contact_targets().items():
        p_c, R_c = (np.array(v) for v in ur5.frame[f"{side}_contact"](q))
        assert np.abs(p_c.ravel() - p).max() < 1e-5
        assert np.abs(R_c - R).max() < 1e-5
    assert np.abs(grasp.solve() - q).max() < 1e-5  # the committed posture is the solver's


def test_offset_frames_match_numeric_pinocchio_on_the_urdf_itself(ur5):
    """The exporter's offset frames (symbolic) against tool0 of the plain URDF times the offset
    (numeric, without RobotSpec.numeric_model): placements and LOCAL_WORLD_ALIGNED Jacobians."""
    model = pin.buildModelFromUrdf(str(ur5.spec.urdf))
    data = model.createData()
    idx = [model.joints[model.getJointId(n)].idx_q for n in ur5.spec.joints]
    offset = pin.SE3(np.array(CONTACT_IN_TOOL0), np.array([0.0, 0.0, PLATE_OFFSET]))
    rng = np.random.default_rng(16)
    for _ in range(10):
        q = rng.uniform(-3.0, 3.0, 12)
        qp = pin.neutral(model)
        qp[idx] = q
        pin.computeJointJacobians(model, data, qp)
        pin.framesForwardKinematics(model, data, qp)
        for side in ("left", "right"):
            oMc = data.oMf[model.getFrameId(f"{side}_tool0")] * offset
            p, R = (np.array(v) for v in ur5.frame[f"{side}_contact"](q))
            assert np.abs(p.ravel() - oMc.translation).max() < 1e-12
            assert np.abs(R - oMc.rotation).max() < 1e-12
            # the Jacobian of a point fixed to the flange: v_c = v_tool0 + w x (p_c - p_tool0)
            J0 = pin.getFrameJacobian(model, data, model.getFrameId(f"{side}_tool0"), pin.LOCAL_WORLD_ALIGNED)[:, idx]
            r = oMc.translation - data.oMf[model.getFrameId(f"{side}_tool0")].translation
            Jc = J0.copy()
            Jc[:3] -= pin.skew(r) @ J0[3:]
            assert np.abs(np.array(ur5.jacobian[f"{side}_contact"](q)) - Jc).max() < 1e-12
            p_ft, _ = ur5.frame[f"{side}_ft"](q)
            p_tool0 = data.oMf[model.getFrameId(f"{side}_tool0")].translation
            assert np.abs(np.array(p_ft).ravel() - p_tool0).max() < 1e-12


def test_level2_has_no_null_space_to_use(ur5):
    """6-joint arms: the null basis is zero, level 2's exact answer is z = 0 and dq = dq1."""
    cf = build(controller_spec(), ur5)
    assert cf.c2.block("N").shape == (12, 2)
    c2 = np.random.default_rng(1).normal(size=cf.c2.size)
    c2[cf.c2.offset("N") : cf.c2.offset("N") + 24] = 0.0
    dq1 = np.random.default_rng(2).normal(size=12)
    *_, z_free = cf.nullspace(c2, dq1)
    assert np.all(np.array(z_free) == 0.0)


def _wrenches(robot, q, squeeze, weight, push):
    """F/T readings (2, 6) of the plates' forces at q: each plate pushed out along its contact
    normal by `squeeze`, down by half the weight and along the push [N] (halved), at the
    contact point, read at the sensor origin in sensor axes; and the joint torques they cost."""
    w, tau = np.zeros((2, 6)), np.zeros(12)
    for k, side in enumerate(("left", "right")):
        p_c, R_c = (np.array(v) for v in robot.frame[f"{side}_contact"](q))
        p_s, R_s = (np.array(v) for v in robot.frame[f"{side}_ft"](q))
        f = squeeze * R_c[:, 0] + np.array([0.0, 0.0, -weight / 2]) + push / 2
        m = np.cross(p_c.ravel() - p_s.ravel(), f)
        w[k] = np.r_[R_s.T @ f, R_s.T @ m]
        J = np.array(robot.jacobian[f"{side}_contact"](q))
        tau -= J[:3].T @ f  # the motors hold the plate against the force
    return w, tau


def _plate_gap(robot, q) -> float:
    p = [np.array(robot.frame[f"{side}_contact"](q)[0]).ravel() for side in ("left", "right")]
    return float(np.linalg.norm(p[0] - p[1]))


def _clamped(robot, dt):
    """On the box from the first tick (start_clamped): a load, a push on the box, an arm pull.
    Yields (q, dq, tau, wrench, t, request), receives the C's q_cmd and mode."""
    q, dq = np.array(grasp.NOMINAL_Q), np.zeros(12)
    gap0 = _plate_gap(robot, q)
    for k in range(TICKS):
        squeeze = max(0.0, BOX_PRELOAD + BOX_STIFFNESS * (gap0 - _plate_gap(robot, q)))
        mass = grasp.BOX_MASS + (0.8 if k >= 300 else 0.0)  # a load put into the box
        push = np.array([6.0, 0.0, 0.0]) if 550 <= k < 700 else np.zeros(3)
        w, tau_plates = _wrenches(robot, q, squeeze, mass * 9.81, push)
        pull = np.zeros(12)
        if 780 <= k < 900:  # a hand pulls the left arm sideways (joint torques only)
            pull[1], pull[2] = 4.0, -2.0
        tau = np.array(robot.g(q)).ravel() + tau_plates + pull
        q_cmd, _ = yield q, dq, tau, w, k * dt, None
        q_new = q + (q_cmd - q) * (dt / SERVO_TAU)
        dq, q = (q_new - q) / dt, q_new


OPENING = 0.01  # each plate this far out of the box at the start of the grasp sequence [m]


def _from_open_hands(robot, dt):
    """Open hands OPENING either side of the box resting on a table: GRASP (the pre-grasp poses
    where the plates are: APPROACH ends at once), CLOSE until both plates touch and the squeeze
    ramps up, CLAMP, then LIFT 3 cm: the plates take the box's weight over from the table."""
    q, dq = grasp.solve(OPENING), np.zeros(12)
    width = _plate_gap(robot, grasp.NOMINAL_Q)
    poses = [[np.array(v) for v in robot.frame[f"{side}_contact"](q)] for side in ("left", "right")]
    pregrasp = np.array([np.r_[p.ravel(), pin.log3(R)] for p, R in poses])
    lift_at = None
    mode = 0
    for k in range(TICKS):
        request = None
        if k == 5:
            request = (REQUEST["GRASP"], pregrasp, np.zeros(3))
        elif lift_at is None and mode == MODE["CLAMP"]:
            lift_at = k + 50
        if k == lift_at:
            request = (REQUEST["LIFT"], pregrasp, np.array([0.0, 0.0, 0.03]))
        elif lift_at is not None and k == lift_at + 1:
            request = (REQUEST["NONE"], pregrasp, np.array([0.0, 0.0, 0.03]))
        squeeze = max(0.0, BOX_STIFFNESS * (width - _plate_gap(robot, q)))
        carried = 0.0 if lift_at is None or k < lift_at else min(1.0, (k - lift_at) * dt / 0.2)
        w, tau_plates = _wrenches(robot, q, squeeze, carried * grasp.BOX_MASS * 9.81, np.zeros(3))
        tau = np.array(robot.g(q)).ravel() + tau_plates
        q_cmd, mode = yield q, dq, tau, w, k * dt, request
        q_new = q + (q_cmd - q) * (dt / SERVO_TAU)
        dq, q = (q_new - q) / dt, q_new


SEQUENCES = {"clamped": (_clamped, 1), "from-open-hands": (_from_open_hands, 0)}


@pytest.fixture(scope="module")
def library():
    from codegen.emit.lib_build import build_library
    from sim.ctl_library import CtlLibrary

    out = ROOT / "build" / "dual_ur5-c"
    lib = CtlLibrary(build_library(controller_spec(), out), out / "gen")
    assert lib.n == 12
    return lib


@pytest.fixture(scope="module", params=sorted(SEQUENCES))
def c_runs(request, ur5, library):
    spec = controller_spec()
    cf = build(spec, ur5)
    sequence, start_clamped = SEQUENCES[request.param]
    params = cf.p.pack_numeric(param_values(spec) | {"start_clamped": start_clamped})
    ref = ReferenceController(cf, params)
    c = library.controller(params)
    rows = []
    plant = sequence(ur5, spec.dt)
    operator = {"mode_request": 0, "pregrasp": np.zeros((6, 2)), "move_offset": np.zeros(3)}
    try:
        q, dq, tau, w, t, req = next(plant)
        while True:
            if req is not None:
                operator = {"mode_request": req[0], "pregrasp": req[1].T, "move_offset": req[2]}
                c.request(*req)
            u = cf.u.pack_numeric({"q": q, "dq": dq, "tau": tau, "wrench": w.T, **operator})
            y, _, info = ref.step(u, c.state_vector())
            out = c.step(q, dq, tau, w, t)
            out["y"] = cf.y.unpack(out["y"])
            rows.append((cf.y.unpack(y), info, out))
            try:
                q, dq, tau, w, t, req = plant.send((np.array(out["q_cmd"]), out["mode"]))
            except StopIteration:
                break
    finally:
        c.close()
    assert len(rows) == TICKS
    return request.param, rows


@pytest.mark.parametrize("field", sorted(TOLERANCE))
def test_c_matches_the_reference(c_runs, field):
    name, rows = c_runs
    err = np.array([np.max(np.abs(np.atleast_1d(r[field]) - np.atleast_1d(o[field]))) for r, _, o in rows])
    bad = np.nonzero(err > TOLERANCE[field])[0]
    assert not len(bad), f"{field}: |C - reference| = {err[bad[0]]:.3e} > {TOLERANCE[field]:g} first at tick {bad[0]}"
    print(f"{name} {field}: max |C - reference| {err.max():.3e} (tolerance {TOLERANCE[field]:g}) over {len(err)} ticks")


def test_c_statuses_match_and_level2_keeps_level1(c_runs):
    _, rows = c_runs
    for k, (ref, info, out) in enumerate(rows):
        assert out["qp_status"] == [info["qp_status"][n] for n in QP_NAMES], k
        assert out["status"] == info["status"], k
        assert (out["mode"], out["mode_status"]) == (int(ref["mode"][0]), int(ref["mode_status"][0])), k
        assert out["qp_status"][2] == QP["SOLVED"], k
        assert np.array_equal(out["y"]["dq_cmd"], out["y"]["dq_1"]), k
        assert out["priority_violation"] == 0.0, k  # no null space: the command is level 1's
    steps = np.array([o["qp_exact_steps"] for _, _, o in rows])
    iters = np.array([o["qp_iter"] for _, _, o in rows])
    ran = np.array([o["qp_status"] for _, _, o in rows]) != QP["SKIPPED"]  # QP (9) before contact
    assert (steps[ran] >= 0).all() and not iters.any()  # every QP posed solved exactly, OSQP never reached


def test_the_sequences_exercise_what_they_should(c_runs):
    name, rows = c_runs
    target = np.array([r["internal_force_target"][0] for r, _, _ in rows])
    modes = [o["mode"] for _, _, o in rows]
    assert np.abs(np.array([o["dq_cmd"] for _, _, o in rows])).max() > 1e-3  # the arms were commanded to move
    if name == "clamped":
        assert set(modes) == {MODE["CLAMP"]}
        assert target[900] > 1.5 * target[250]  # the load raised the squeeze
        assert all(info["qp_status"]["friction"] == QP["SOLVED"] for _, info, _ in rows)
    else:
        assert {MODE["OPEN"], MODE["CLOSE"], MODE["CLAMP"], MODE["LIFT"]} <= set(modes)
        assert modes[0] == MODE["OPEN"] and modes[-1] == MODE["LIFT"]
        assert target[-1] > 5.0  # squeezing the lifted box


def test_the_spec_is_sized_for_12_joints():
    spec = controller_spec()
    assert len(spec.robot.joints) == 12
    for name in ("K_obs", "Lambda_j", "B_j", "K_j"):  # the spec's per-joint defaults
        assert type(getattr(spec, name)) is tuple and len(getattr(spec, name)) == 12
    assert spec.robot.nominal_q == grasp.NOMINAL_Q  # validate checked the frame convention there
