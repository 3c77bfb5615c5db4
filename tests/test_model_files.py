"""The URDF and the MJCF scene come from one description and load in both tools."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from models.walkerx import generate

JOINTS = [f"{s}_j{i}" for s in ("left", "right") for i in range(1, 8)]


def test_files_match_their_source():
    rendered = generate.render()
    for path, text in rendered.items():
        assert path.read_text() == text, f"{path.name} is stale: run python -m models.walkerx.generate"


def test_every_file_says_it_is_generated():
    for path in (generate.URDF, generate.SCENE):
        head = path.read_text().splitlines()[:2]
        assert any("do not edit" in line for line in head), path.name


def test_names_other_tools_rely_on():
    model = pin.buildModelFromUrdf(str(generate.URDF))
    assert [model.names[i] for i in range(1, model.njoints)] == JOINTS
    for frame in ("left_contact", "right_contact", "left_ft", "right_ft"):
        assert model.existFrame(frame), frame
    mj = mujoco.MjModel.from_xml_path(str(generate.SCENE))
    for name in JOINTS:
        assert mj.joint(name).type == mujoco.mjtJoint.mjJNT_HINGE
        assert mj.actuator(name).trntype == mujoco.mjtTrn.mjTRN_JOINT
    for site in ("left_contact", "right_contact", "left_ft", "right_ft", "object"):
        mj.site(site)  # raises KeyError if missing
    assert mj.body("object").id > 0


def test_scene_sensors_and_contacts():
    mj = mujoco.MjModel.from_xml_path(str(generate.SCENE))
    kinds = {mj.sensor(i).name: mj.sensor_type[i] for i in range(mj.nsensor)}
    for side in ("left", "right"):
        assert kinds[f"{side}_ft_force"] == mujoco.mjtSensor.mjSENS_FORCE
        assert kinds[f"{side}_ft_torque"] == mujoco.mjtSensor.mjSENS_TORQUE
    for name in JOINTS:
        assert kinds[f"{name}_tau"] == mujoco.mjtSensor.mjSENS_JOINTACTFRC
    assert mj.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert mj.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    # impratio 100 (was 10): frictional constraints 10x harder than at 10, which cut the soft
    # contacts' steady creep of the held box about tenfold (models/walkerx/README.md).
    assert mj.opt.impratio == 100
    # The plates touch the box through their four corner pads only, sliding friction = the
    # paper's true mu* = 0.2, whose spread gives the torsion capacity mu* r close to lambda*.
    assert mj.npair == 8
    for k in range(8):
        assert mj.pair_dim[k] == 3
        assert abs(mj.pair_friction[k][0] - 0.2) < 1e-12
    for side in ("left", "right"):
        corners = np.array([mj.geom(f"{side}_pad{k}").pos for k in range(4)])
        r = np.linalg.norm(corners[:, [0, 2]], axis=1)
        assert abs(0.2 * r.mean() - 0.0133) < 0.001  # mu* r = 0.0128 m vs lambda* = 0.0133 m
    assert abs(mj.body("object").mass[0] - 0.4) < 1e-12


def test_grasp_keyframe_puts_the_plates_on_the_box():
    mj = mujoco.MjModel.from_xml_path(str(generate.SCENE))
    data = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, data, mj.key("grasp").id)
    mujoco.mj_forward(mj, data)
    box = data.site("object").xpos
    half_width = mj.geom("object_geom").size[1]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        p = data.site(f"{side}_contact").xpos
        x_axis = data.site(f"{side}_contact").xmat.reshape(3, 3)[:, 0]
        assert abs((p - box)[1] - sign * half_width) < 1e-5, side  # on the box face
        assert abs(x_axis[1] - sign) < 1e-5, side  # x normal to the face, out of the box
    # Joints sit inside their ranges at the grasp.
    for name in JOINTS:
        lo, hi = mj.joint(name).range
        assert lo < data.joint(name).qpos[0] < hi, name
