"""Baxter (models/baxter): the URDF from example-robot-data composed with the F/T sensors and
plates, the MuJoCo scene built from it against the controller's model (frames, masses, gravity,
the mass matrix), the grasp, the numbers the gain docstrings quote, and the generated C against
the Python reference on 1000 ticks of the MuJoCo scene closed loop (slow: it builds the C).

The closed loop of the C test is the scene itself, stepped here without sim/ (so that a change
of sim/ does not move the comparison): ctrl = the C's q_cmd, two 0.5 ms physics steps per 1 ms tick; q from the
joint sensors, dq their backward difference, tau the actuator torques, the F/T sensors weight
compensated (sim/sensors.py's FTCalibration). The box sits on its hand-over weld while the
squeeze builds up, is released at 0.4 s (its weight fading in over 0.2 s, as sim/disturbances.py
does), pushed down (4 N, ramped in over 50 ms) from 0.75 to 0.95 s. Every tick
the reference starts from the C's state (as tests/test_dual_ur5.py), within
tests/test_codegen_equivalence.py's tolerances. The issue's closed-loop targets run through sim/
with the robot selected (slow): optimized holds (slip <= 2 mm, the mean squeeze of each load
phase within 10 % of m g / (2 mu), mu the controller's 0.15), push-arm moves the box < 3 mm,
push-box follows the pushes and returns, joint-limit stops left_w1 on its limit.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from test_codegen_equivalence import TOLERANCE

from models import clamp_scene
from models.baxter import grasp, robot, scene
from models.baxter.controller import controller_spec
from models.baxter.robot import robot_spec
from models.baxter.sim_robot import JOINT_LIMIT_DIRECTION, ROBOT

ROOT = Path(__file__).resolve().parents[1]
SIDES = ("left", "right")


@pytest.fixture(scope="module")
def model_data():
    spec = robot_spec()
    model, idx = spec.numeric_model()
    data = model.createData()
    q = pin.neutral(model)
    q[idx] = grasp.NOMINAL_Q
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    return spec, model, data, idx, q


@pytest.fixture(scope="module")
def mj():
    m = mujoco.MjModel.from_xml_path(str(scene.scene_path()))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("grasp").id)
    mujoco.mj_forward(m, d)
    return m, d


def _dofs(m):
    return [m.jnt_dofadr[m.joint(n).id] for n in ROBOT.joints]


def test_no_urdf_or_scene_is_copied_into_the_repository():
    files = [p.name for p in (ROOT / "models" / "baxter").iterdir()]
    assert "robot.py" in files and not [f for f in files if f.endswith((".urdf", ".xacro", ".xml"))]
    assert robot_spec().urdf.is_relative_to(ROOT / "build") and ROBOT.scene().is_relative_to(ROOT / "build")
    source = pin.buildModelFromUrdf(str(robot.baxter_urdf()))
    both = pin.buildModelFromUrdf(str(robot_spec().urdf))
    mass = [sum(mm.inertias[j].mass for j in range(mm.njoints)) for mm in (source, both)]
    assert abs(mass[1] - mass[0] - 2 * (robot.FT_MASS + robot.PLATE_MASS)) < 1e-9


def test_the_scene_is_rewritten_only_when_its_text_changes():
    path = scene.scene_path()
    before = path.stat().st_mtime_ns
    scene.scene_path.cache_clear()
    assert scene.scene_path() == path and path.stat().st_mtime_ns == before
    assert path.read_text() == scene.scene_text()


def test_the_nominal_grasp_is_the_solvers_on_the_faces_away_from_the_limits(model_data):
    spec, model, data, idx, q = model_data
    for side, (p, R) in grasp.contact_targets().items():
        placed = data.oMf[model.getFrameId(f"{side}_contact")]
        assert np.abs(placed.translation - p).max() < 1e-5 and np.abs(placed.rotation - R).max() < 1e-5
    assert np.abs(grasp.solve() - np.array(grasp.NOMINAL_Q)).max() < 1e-5
    lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
    assert np.minimum(q[idx] - lo, hi - q[idx]).min() > grasp.MIN_MARGIN
    opened = grasp.open_posture(0.02)
    qo = pin.neutral(model)
    qo[idx] = opened
    pin.framesForwardKinematics(model, data, qo)
    for side, (p, _) in grasp.contact_targets(0.02).items():
        assert np.abs(data.oMf[model.getFrameId(f"{side}_contact")].translation - p).max() < 1e-5
    pin.framesForwardKinematics(model, data, q)


def test_keyframe_puts_the_contact_sites_on_the_box_faces_x_out(mj):
    m, d = mj
    box = m.body("object").id
    Rb = d.xmat[box].reshape(3, 3)
    half = np.array(grasp.BOX_SIZE) / 2
    for side, sign in zip(SIDES, (1.0, -1.0)):
        site = d.site(f"{side}_contact")
        local = Rb.T @ (site.xpos - d.xpos[box])
        assert np.abs(local - [0.0, sign * half[1], 0.0]).max() < 2e-6
        assert np.abs(Rb.T @ site.xmat.reshape(3, 3)[:, 0] - [0.0, sign, 0.0]).max() < 1e-5
    assert int(d.eq_active[m.eq(clamp_scene.SUPPORT).id]) == 1


def test_mujoco_frames_match_the_controller_model_at_the_keyframe(mj, model_data):
    m, d = mj
    spec, model, data, idx, q = model_data
    for name in ("left_ft", "right_ft", "left_contact", "right_contact"):
        site, frame = d.site(name), data.oMf[model.getFrameId(name)]
        assert np.abs(site.xpos - frame.translation).max() < 1e-6, name
        assert np.abs(site.xmat.reshape(3, 3) - frame.rotation).max() < 1e-6, name


def test_mujoco_dynamics_match_the_controller_model(mj, model_data):
    """Masses, gravity torques and the joint-space inertia (with the armature) at the grasp: the
    plates and sensors are in both; the 1e-8 is models/urdf_reader.py's DUMMY_INERTIA."""
    m, d = mj
    spec, model, data, idx, q = model_data
    dof = _dofs(m)
    assert abs(m.body_subtreemass[m.body("base").id] - sum(model.inertias[j].mass for j in range(model.njoints))) < 1e-9
    g = pin.computeGeneralizedGravity(model, data, q)
    assert np.abs(d.qfrc_bias[dof] - g).max() < 1e-9
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    Mp = pin.crba(model, data, q)
    Mp = np.triu(Mp) + np.triu(Mp, 1).T + np.diag(spec.armature)
    assert np.abs(M[np.ix_(dof, dof)] - Mp).max() < 1e-7
    for side in SIDES:
        body = m.site(f"{side}_ft").bodyid[0]
        assert abs(m.body_subtreemass[body] - robot.FT_MASS - robot.PLATE_MASS) < 1e-12


def test_scene_names_and_contact_model(mj):
    m, _ = mj
    assert m.opt.timestep == 0.0005 and m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.impratio == 100.0
    for n in ROBOT.joints:
        a = m.actuator(n)
        j = m.joint(n)
        assert a.trnid[0] == j.id and a.gainprm[0] > 0
        for suffix in ("_q", "_dq", "_tau"):
            m.sensor(n + suffix)
    for side in SIDES:
        m.sensor(f"{side}_ft_force"), m.sensor(f"{side}_ft_torque")
        for k, pad in enumerate(clamp_scene.pad_names(side)):
            pair = m.pair(f"{side}_grip{k}")
            assert m.geom(int(pair.geom1[0])).name == pad and m.geom(int(pair.geom2[0])).name == "object_geom"
            assert int(pair.dim[0]) == 3 and pair.friction[0] == 0.2
    for name in ("load_800g", "load_200g", "table"):
        m.body(name)
    assert m.geom("table_top").contype == 0
    for link in ROBOT.links.values():
        m.body(link)
    efforts = {"s0": 50.0, "s1": 50.0, "e0": 50.0, "e1": 50.0, "w0": 15.0, "w1": 15.0, "w2": 15.0}
    for n in ROBOT.joints:
        assert m.actuator(n).forcerange[1] == efforts[n.split("_")[1]]


def test_the_servos_hold_the_grasp_under_gravity():
    m = mujoco.MjModel.from_xml_path(str(scene.scene_path()))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("grasp").id)
    adr = [m.jnt_qposadr[m.joint(n).id] for n in ROBOT.joints]
    q0 = d.qpos[adr].copy()
    worst = 0.0
    for _ in range(2000):  # 1 s
        mujoco.mj_step(m, d)
        worst = max(worst, float(np.abs(d.qpos[adr] - q0).max()))
    assert worst < 1e-4
    assert np.abs(d.qvel[_dofs(m)]).max() < 1e-4


def _stiffness_and_coupling(spec, q, kp):
    model, idx = spec.numeric_model()
    data = model.createData()
    qp = pin.neutral(model)
    qp[idx] = q
    pin.computeJointJacobians(model, data, qp)
    J = pin.getFrameJacobian(model, data, model.getFrameId("left_contact"), pin.LOCAL)[:, idx][:, :7]
    C = J @ np.diag(1.0 / np.asarray(kp, float)) @ J.T
    return 1.0 / np.diag(C), C[:, 0], J


def test_the_numbers_the_gain_docstrings_quote():
    from models.walkerx import scene as wx_scene
    from models.walkerx import sim_robot as wx_sim
    from models.walkerx.robot import robot_spec as wx_spec

    kp = [scene.EFFORT_TO_KP * e for e in (50.0,) * 4 + (15.0,) * 3]
    K, coupling, J = _stiffness_and_coupling(robot_spec(), np.array(grasp.NOMINAL_Q), kp)
    assert np.allclose(K, [4346.0, 2334.8, 2219.4, 442.8, 446.1, 400.0], rtol=2e-3)
    assert abs(coupling[5] - 420e-6) < 5e-6  # the plate's yaw per N of squeeze [rad/N]
    assert abs(J[0, 0] - 0.536) < 1e-3 and np.abs(J[0, 4:]).max() < 1e-9  # s0's lever, the wrists' none
    Kw, _, _ = _stiffness_and_coupling(wx_spec(), wx_sim.open_posture(0.0), wx_scene.SERVO_KP)
    assert np.allclose(Kw, [6256.6, 2848.4, 3981.7, 32.9, 35.6, 37.8], rtol=2e-3)
    B_r = np.array(controller_spec().B_r)
    rule = np.array([60.0, 5.0, 5.0, 0.25]) * K[:4] / Kw[:4] * [1.0, 2.0, 2.0, 1.0]  # the shear doubled
    assert np.allclose(B_r[:4], rule, rtol=0.03)


def test_the_joint_limit_pull_drives_the_self_motion_to_left_w1s_upper_limit(model_data):
    """Along the left arm's self-motion at the grasp (the contact frame held), in the direction
    the pull pushes it: left_w1 meets its upper limit first, after about 2.30 rad of travel, the
    others at least 1.0 rad from theirs, and the pull projects 0.11-0.16 N m per N onto it."""
    spec, model, data, idx, q_full = model_data
    jl = ROBOT.joint_limit
    assert jl.joint == "left_w1" and abs(np.linalg.norm(JOINT_LIMIT_DIRECTION) - 1.0) < 2e-3
    fid, bid = model.getFrameId("left_contact"), model.getFrameId(jl.link)
    lo, hi = model.lowerPositionLimit[idx][:7], model.upperPositionLimit[idx][:7]
    direction = np.array(JOINT_LIMIT_DIRECTION)

    def fk(q7):
        qp = q_full.copy()
        qp[idx[:7]] = q7
        pin.computeJointJacobians(model, data, qp)
        pin.framesForwardKinematics(model, data, qp)

    q = np.array(grasp.NOMINAL_Q[:7])
    fk(q)
    target = data.oMf[fid].copy()
    travel, prev, projections, others = 0.0, None, [], np.inf
    while True:
        for _ in range(3):  # back onto the grasp
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, idx[:7]]
            q = q + np.linalg.pinv(J) @ pin.log6(data.oMf[fid].actInv(target)).vector
            fk(q)
        margin = np.minimum(q - lo, hi - q)
        if (margin < 0).any():
            break
        others = min(others, np.delete(margin, 5).min())
        n = np.linalg.svd(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, idx[:7]])[2][-1]
        Jb = pin.getFrameJacobian(model, data, bid, pin.LOCAL_WORLD_ALIGNED)[:3, idx[:7]]
        if prev is None:
            n = n if (Jb.T @ direction) @ n > 0 else -n
        elif n @ prev < 0:
            n = -n
        prev = n
        projections.append(float((Jb.T @ direction) @ n))
        q = q + 0.002 * n
        travel += 0.002
    assert int(np.argmin(margin)) == 5 and hi[5] - q[5] < 0  # left_w1, its upper limit
    assert abs(travel - 2.30) < 0.02 and others > 1.0
    assert 0.10 < min(projections) and max(projections) < 0.17


def test_the_spec_validates_with_the_frame_convention_and_locked_joints():
    spec = controller_spec()
    assert spec.robot.nominal_q == grasp.NOMINAL_Q and dict(spec.robot.locked_joints)["head_pan"] == 0.0
    assert len(spec.robot.joints) == 14 and spec.robot.joints == ROBOT.joints
    assert spec.dt == 0.001


# ----------------------------------------------------------------------------------------------
# The generated C against the Python reference, closed loop in the MuJoCo scene.

TICKS = 1000
RELEASE, RAMP, PUSH = 400, 200, (750, 950)  # ticks
PUSH_N = 4.0  # [N] down on the box, ramped in over 50 ms


@pytest.fixture(scope="module")
def library():
    from codegen.emit.lib_build import build_library
    from sim.ctl_library import CtlLibrary

    out = ROOT / "build" / "baxter-c"
    lib = CtlLibrary(build_library(controller_spec(), out), out / "gen")
    assert lib.n == 14
    return lib


@pytest.fixture(scope="module")
def c_run(library):
    from codegen.control.reference import ReferenceController
    from codegen.control.signals import param_values
    from codegen.control.stages import build
    from codegen.robot.functions import load
    from sim.sensors import FTCalibration

    spec = controller_spec()
    cf = build(spec, load(spec.robot))
    params = cf.p.pack_numeric(param_values(spec) | {"start_clamped": 1})
    ref = ReferenceController(cf, params)
    c = library.controller(params)
    m = mujoco.MjModel.from_xml_path(str(scene.scene_path()))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("grasp").id)
    mujoco.mj_forward(m, d)
    cal = FTCalibration(m)
    qadr = [m.jnt_qposadr[m.joint(n).id] for n in ROBOT.joints]
    tau_adr = [m.sensor(f"{n}_tau").adr[0] for n in ROBOT.joints]
    box = m.body("object").id
    weight = float(m.body_subtreemass[box] * -m.opt.gravity[2])
    operator = {"mode_request": 0, "pregrasp": np.zeros((6, 2)), "move_offset": np.zeros(3)}
    rows, q_prev, box_z = [], None, []
    try:
        for k in range(TICKS):
            q = d.qpos[qadr].copy()
            dq = d.qvel[_dofs(m)].copy() if q_prev is None else (q - q_prev) / spec.dt
            q_prev = q
            tau, w = d.sensordata[tau_adr].copy(), cal.wrench(d)
            u = cf.u.pack_numeric({"q": q, "dq": dq, "tau": tau, "wrench": w.T, **operator})
            y, _, info = ref.step(u, c.state_vector())
            out = c.step(q, dq, tau, w, k * spec.dt)
            out["y"] = cf.y.unpack(out["y"])
            rows.append((cf.y.unpack(y), info, out))
            if k == RELEASE:
                d.eq_active[m.eq(clamp_scene.SUPPORT).id] = 0
            carried = min(1.0, max(0.0, (k - RELEASE) / RAMP))  # the weight fades in after the release
            push = -PUSH_N * min(1.0, (k - PUSH[0]) / 50) if PUSH[0] <= k < PUSH[1] else 0.0
            d.xfrc_applied[box] = [0.0, 0.0, (1.0 - carried) * weight + push, 0.0, 0.0, 0.0]
            d.ctrl[:] = out["q_cmd"]
            for _ in range(2):
                mujoco.mj_step(m, d)
            box_z.append(float(d.xpos[box][2]))
    finally:
        c.close()
    return rows, np.array(box_z)


@pytest.mark.slow
@pytest.mark.parametrize("field", sorted(TOLERANCE))
def test_c_matches_the_reference_closed_loop_in_mujoco(c_run, field):
    rows, _ = c_run
    err = np.array([np.max(np.abs(np.atleast_1d(r[field]) - np.atleast_1d(o[field]))) for r, _, o in rows])
    bad = np.nonzero(err > TOLERANCE[field])[0]
    assert not len(bad), f"{field}: |C - reference| = {err[bad[0]]:.3e} > {TOLERANCE[field]:g} first at tick {bad[0]}"
    print(f"baxter {field}: max |C - reference| {err.max():.3e} (tolerance {TOLERANCE[field]:g}) over {len(err)} ticks")


@pytest.mark.slow
def test_the_closed_loop_holds_the_box_and_its_statuses_match(c_run):
    from codegen.control.grasp_modes import MODE
    from codegen.control.stages import QP_NAMES

    rows, box_z = c_run
    for k, (_, info, out) in enumerate(rows):
        assert out["qp_status"] == [info["qp_status"][n] for n in QP_NAMES], k
        assert out["status"] == info["status"] == 0, k
        assert out["mode"] == MODE["CLAMP"], k
    squeeze = np.array([o["internal_force"] for _, _, o in rows])
    lowest = squeeze[RELEASE:].min()
    z = box_z[RELEASE - 1], box_z[PUSH[0] - 1], box_z[PUSH[1] - 1]
    print(f"squeeze min after the release {lowest:.2f} N; box z: release {z[0]:.4f}, push {z[1]:.4f}, end {z[2]:.4f} m")
    assert squeeze[RELEASE:].min() > 5.0  # the plates keep the box
    assert abs(box_z[PUSH[0] - 1] - box_z[RELEASE - 1]) < 3e-3  # released: it stays in the grip
    assert box_z[PUSH[1] - 1] < box_z[PUSH[0] - 1] - 1e-3  # pushed down: the grip follows (K_a, 0.2 s)


# ----------------------------------------------------------------------------------------------
# The paper's scenarios through sim/ with Baxter selected (the targets).


@pytest.fixture
def baxter_selected(monkeypatch):
    from sim import robot as sim_robot

    monkeypatch.setenv(sim_robot.ENV, "baxter")
    return sim_robot.active()


def _run(name: str) -> dict:
    from sim import experiment

    return experiment.run(name, "c").metrics


@pytest.mark.slow
def test_optimized_holds_with_the_squeeze_the_loads_need(baxter_selected):
    m = _run("optimized")
    assert not m["box_dropped"] and m["box_slip_mm"] <= 2.0
    need = [mass * 9.81 / (2 * controller_spec().mu) for mass in (0.4, 1.2, 1.4)]
    ratios = np.array(m["squeeze_mean_n"]) / need
    print(f"optimized: slip {m['box_slip_mm']:.3f} mm, squeeze / (m g / (2 mu)) {np.round(ratios, 3)}")
    assert np.abs(ratios - 1.0).max() < 0.10


@pytest.mark.slow
def test_push_arm_leaves_the_box_and_push_box_moves_it(baxter_selected):
    arm, box = _run("push-arm"), _run("push-box")
    print(f"push-arm: box {arm['box_disp_arm_push_mm']:.2f} mm; push-box: box {box['box_disp_box_push_mm']:.2f} mm")
    assert not arm["box_dropped"] and arm["box_disp_arm_push_mm"] < 3.0
    assert not box["box_dropped"] and box["box_slip_mm"] < 1.0
    assert box["box_disp_box_push_mm"] > 4.0 and box["box_return_mm"] < 1.0  # it follows, then comes back


@pytest.mark.slow
def test_joint_limit_stops_left_w1_on_its_limit(baxter_selected):
    m = _run("joint-limit")
    assert not m["box_dropped"] and m["box_slip_mm"] < 2.0
    assert m["q6_limit_rad"] == 2.094 and m["q6_limit_rad"] - 0.01 < m["q6_max_rad"] <= m["q6_limit_rad"] + 1e-3
