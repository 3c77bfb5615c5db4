"""Bad robot specs stop with a message that names the field; the generic code runs on Baxter.

Also the robot-spec features a robot other than WalkerX needs: offset frames (a contact frame
defined on a URDF frame of another convention), the frame-convention check at the nominal
grasp, names the generator cannot use, locked joints' values (Baxter's head and grippers)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from codegen.robot.exporter import BINARY, ExporterError
from codegen.robot.functions import load
from codegen.robot.spec import IDENTIFIER, IDENTITY, OffsetFrame, RobotSpec, RobotSpecError


def _bad(spec, **change):
    return dataclasses.replace(spec, **change)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"urdf": Path("/nonexistent/robot.urdf")}, "urdf"),
        ({"left_joints": ("left_j1", "left_j2", "nope", "left_j4", "left_j5", "left_j6", "left_j7")}, "left_joints"),
        ({"right_joints": ("right_j1", "right_j2")}, "right_joints"),
        (
            {"right_joints": ("right_j2", "right_j1", "right_j3", "right_j4", "right_j5", "right_j6", "right_j7")},
            "right_joints",
        ),
        ({"left_contact": "left_palm"}, "left_contact"),
        ({"right_contact": "left_contact"}, "right_contact"),
        ({"ft_frames": ("wrist_cam",)}, "ft_frames"),
        ({"armature": (0.1, 0.1)}, "armature"),
        ({"armature": (-0.1,) * 14}, "armature[0]"),
        ({"offset_frames": ("left_plate",)}, "offset_frames[0]"),
        ({"offset_frames": (OffsetFrame("left-tip", "left_plate"),)}, "offset_frames[0].name"),
        ({"offset_frames": (OffsetFrame("left_plate", "left_ft"),)}, "offset_frames[0].name"),
        ({"offset_frames": (OffsetFrame("tip", "left_ft"), OffsetFrame("tip", "left_ft"))}, "offset_frames[1].name"),
        ({"offset_frames": (OffsetFrame("tip", "left_palm"),)}, "offset_frames[0].parent"),
        ({"offset_frames": (OffsetFrame("tip", "left_ft", (0.0, 0.1)),)}, "offset_frames[0].translation"),
        ({"offset_frames": (OffsetFrame("tip", "left_ft", (0.0, 0.0, float("nan"))),)}, "offset_frames[0].translation"),
        ({"offset_frames": (OffsetFrame("tip", "left_ft", rotation=((1, 0, 0), (0, 1, 0), (0, 0, -1))),)},
         "offset_frames[0].rotation"),
        ({"offset_frames": (OffsetFrame("tip", "left_ft", rotation=((1, 0.1, 0), (0, 1, 0), (0, 0, 1))),)},
         "offset_frames[0].rotation"),
        ({"left_contact": "left_contact_joint-x"}, "left_contact"),
        ({"ft_frames": ("left_ft", "right__ft")}, "ft_frames"),
        ({"locked_joints": (("left_j1", 0.1),)}, "locked_joints[0]"),
        ({"locked_joints": (("head_pan", 0.1),)}, "locked_joints[0]"),
        ({"locked_joints": ("head_pan",)}, "locked_joints[0]"),
        ({"nominal_q": (0.0,) * 13}, "nominal_q"),
        ({"nominal_q": (0.0,) * 3 + (0.5,) + (0.0,) * 10}, "nominal_q[3]"),
    ],
)  # fmt: skip
def test_bad_spec_names_the_field(walkerx_spec, change, field):
    with pytest.raises(RobotSpecError, match=rf"^{field.replace('[', '.').replace(']', '.')}"):
        _bad(walkerx_spec, **change).validate()


def test_exporter_rejects_unknown_names_itself(walkerx, tmp_path):
    """The C++ exporter checks too, for callers that skip the Python validation."""
    import subprocess

    assert BINARY.exists()
    proc = subprocess.run(
        [str(BINARY), str(walkerx.spec.urdf), str(tmp_path), "left_j1,left_jX", "left_contact"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "unknown joint 'left_jX'" in proc.stderr
    assert ExporterError  # the Python wrapper raises this on a non-zero exit


@pytest.mark.parametrize("first, second", [("left", "right"), ("right", "left")])
def test_baxter_from_example_robot_data(first, second):
    """Nothing WalkerX-specific in codegen/: Baxter (a head joint and gripper joints to lock)
    exports and matches numeric Pinocchio, also with its arms given in the other order, so that
    the map from the spec's joint order to Pinocchio's is exercised."""
    import cmeel

    urdf = (
        Path(cmeel.__file__).parent.parent
        / "cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/baxter.urdf"
    )
    if not urdf.exists():  # pin[build] brings example-robot-data; look for it where pip put it
        urdf = next(Path(pin.__file__).parents[3].rglob("baxter_description/urdf/baxter.urdf"))
    arm = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    spec = RobotSpec(
        urdf=urdf,
        left_joints=tuple(f"{first}_{j}" for j in arm),
        right_joints=tuple(f"{second}_{j}" for j in arm),
        left_contact=f"{first}_gripper",
        right_contact=f"{second}_gripper",
    )
    robot = load(spec)
    full = pin.buildModelFromUrdf(str(urdf))
    locked = [j for j in range(1, full.njoints) if full.names[j] not in spec.joints]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    data = model.createData()
    idx = [model.joints[model.getJointId(n)].idx_q for n in spec.joints]
    assert (idx == sorted(idx)) == (first == "left")
    rng = np.random.default_rng(6)
    for _ in range(20):
        q = rng.uniform(robot.limits.lower, robot.limits.upper)
        qp = np.zeros(model.nq)
        qp[idx] = q
        pin.computeJointJacobians(model, data, qp)
        pin.framesForwardKinematics(model, data, qp)
        for k, name in enumerate((spec.left_contact, spec.right_contact)):
            fid = model.getFrameId(name)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, idx]
            assert np.abs(np.array(robot.J_c(q))[6 * k : 6 * k + 6] - J).max() < 1e-9
            assert np.abs(np.array(robot.frame[name](q)[0]).ravel() - data.oMf[fid].translation).max() < 1e-9
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.abs(np.array(robot.M(q)) - M[np.ix_(idx, idx)]).max() < 1e-9


def test_generator_names_are_what_casadi_accepts():
    """Every name validate lets through makes valid casadi Function names (frame_<name>,
    jacobian_<name>); the UR-style name of the issue does not, and validate says so first."""
    import casadi as ca

    for name in ("left_contact", "l_gripper_l_finger_tip", "ft2", "A_b_c"):
        assert IDENTIFIER.fullmatch(name)
        assert ca.Function.check_name(f"frame_{name}") and ca.Function.check_name(f"jacobian_{name}")
    for name in ("wrist_3_link-ft_frame", "_x", "a__b", "a b", "2x", "a,b", "a_"):
        assert not IDENTIFIER.fullmatch(name)


def test_a_frame_name_the_generator_cannot_use_is_rejected_with_what_is_allowed():
    from models.dual_ur5.robot import robot_spec

    spec = robot_spec(nominal=False)
    bad = dataclasses.replace(spec, ft_frames=("left_wrist_3_link-tool0_fixed_joint", "right_ft"))
    with pytest.raises(RobotSpecError, match=r"^ft_frames: frame name 'left_wrist_3_link-tool0_fixed_joint'") as err:
        bad.validate()
    assert "allowed are ASCII letters and digits" in str(err.value) and "offset_frames" in str(err.value)
    # the same URDF frame through an offset frame of a valid name exports (as the dual UR5's F/T frames)
    assert [f.parent for f in spec.offset_frames if f.name == "left_ft"] == ["left_wrist_3_link-tool0_fixed_joint"]
    spec.validate()


def _rotation_z(deg: float):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))


def test_the_frame_convention_holds_at_walkerx_grasp(walkerx_spec, grasp_q):
    dataclasses.replace(walkerx_spec, nominal_q=tuple(grasp_q)).validate()


@pytest.mark.parametrize(
    "side, rotation, message",
    [
        ("left", ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)), r"^left_contact: .* x axis points along .*"
         r"180 deg from out of the object.*the frame's -x axis"),
        ("right", ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0)), r"^right_contact: .* x axis points along .*"
         r"90 deg from out of the object.*the frame's \+z axis"),
        ("left", _rotation_z(30.0), r"^left_contact, right_contact: .* 30.0 deg from opposed"),
    ],
)  # fmt: skip
def test_a_wrong_frame_convention_names_the_axis(walkerx_spec, grasp_q, side, rotation, message):
    """A contact frame turned by an offset (applied in the numeric check as in the exporter):
    x along the plate's inward normal, along its plane, or 30 deg off opposed."""
    turned = OffsetFrame(f"{side}_turned", f"{side}_contact", rotation=rotation)
    spec = dataclasses.replace(
        walkerx_spec, offset_frames=(turned,), nominal_q=tuple(grasp_q), **{f"{side}_contact": turned.name}
    )
    with pytest.raises(RobotSpecError, match=message):
        spec.validate()
    dataclasses.replace(spec, nominal_q=()).validate()  # without a nominal posture: not checked


def test_ur5_tool0_as_contact_is_caught_and_says_which_axis_is_the_normal():
    """UR's tool0 has z along the flange normal: taken as the contact frame it fails the check,
    and the message says the normal out of the object is its -z axis."""
    from models.dual_ur5.robot import robot_spec

    spec = dataclasses.replace(robot_spec(), left_contact="left_tool0")
    with pytest.raises(RobotSpecError, match=r"^left_contact: .* here that is the frame's -z axis"):
        spec.validate()


def _baxter_urdf() -> Path:
    from models import robot_data

    return robot_data.package_file("baxter_description/urdf/baxter.urdf")


BAXTER_ARM = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")


def _baxter(**changes) -> RobotSpec:
    spec = RobotSpec(
        urdf=_baxter_urdf(),
        left_joints=tuple(f"left_{j}" for j in BAXTER_ARM),
        right_joints=tuple(f"right_{j}" for j in BAXTER_ARM),
        left_contact="l_gripper_l_finger_tip",
        right_contact="r_gripper_l_finger_tip",
        ft_frames=("screen", "head"),
    )
    return dataclasses.replace(spec, **changes)


@pytest.mark.parametrize(
    "locked, message",
    [
        ((("l_gripper_l_finger_joint", 0.03),), r"^locked_joints\[0\]: l_gripper_l_finger_joint = 0.03 is outside its"
         r" URDF limits \[0.0, 0.020833\] \[m\]"),
        ((("head_pan", -1.5),), r"^locked_joints\[0\]: head_pan = -1.5 is outside its URDF limits"
         r" \[-1.3963, 1.3963\] \[rad\]"),
        ((("head_pan", float("inf")),), r"^locked_joints\[0\]: head_pan = inf is not a finite number"),
        ((("head_pan", 0.1), ("head_pan", 0.2)), r"^locked_joints\[1\]: joint 'head_pan' is set twice"),
        ((("left_w2", 0.1),), r"^locked_joints\[0\]: joint 'left_w2' is in left_joints"),
        ((("head_tilt", 0.1),), r"^locked_joints\[0\]: unknown joint 'head_tilt'"),
    ],
)  # fmt: skip
def test_locked_joint_values_are_checked_against_the_urdf_limits(locked, message):
    with pytest.raises(RobotSpecError, match=message):
        _baxter(locked_joints=locked).validate()


def test_locked_joint_values_reach_the_symbolic_model():
    """Baxter with its grippers opened and its head turned: the finger tips (carried by the
    arms) and the head's screen (by no arm: a constant) match numeric Pinocchio of the whole
    URDF at those values, and differ from the fingers at 0 by the opening."""
    locked = (("l_gripper_l_finger_joint", 0.015), ("r_gripper_l_finger_joint", 0.01), ("head_pan", 0.5))
    spec = _baxter(locked_joints=locked)
    robot, closed = load(spec), load(_baxter())
    full = pin.buildModelFromUrdf(str(spec.urdf))
    data = full.createData()
    idx = [full.joints[full.getJointId(n)].idx_q for n in spec.joints]
    rng = np.random.default_rng(16)
    for _ in range(5):
        q = rng.uniform(robot.limits.lower, robot.limits.upper)
        qf = pin.neutral(full)
        qf[idx] = q
        for name, value in locked:
            qf[full.joints[full.getJointId(name)].idx_q] = value
        pin.computeJointJacobians(full, data, qf)
        pin.framesForwardKinematics(full, data, qf)
        for name in spec.frames:
            fid = full.getFrameId(name)
            p, R = (np.array(v) for v in robot.frame[name](q))
            assert np.abs(p.ravel() - data.oMf[fid].translation).max() < 1e-9, name
            assert np.abs(R - data.oMf[fid].rotation).max() < 1e-9, name
            J = pin.getFrameJacobian(full, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, idx]
            assert np.abs(np.array(robot.jacobian[name](q)) - J).max() < 1e-9, name
        shift = np.linalg.norm(
            np.array(robot.frame["l_gripper_l_finger_tip"](q)[0] - closed.frame["l_gripper_l_finger_tip"](q)[0])
        )
        assert shift == pytest.approx(0.015, abs=1e-12)
    spec_bad = _baxter(locked_joints=(("l_gripper_l_finger_joint", 0.021),))
    with pytest.raises(RobotSpecError, match=r"^locked_joints\[0\]"):
        load(spec_bad)  # the exporter's caller validates first


def test_the_exporter_checks_locks_and_offset_frames_itself(walkerx, tmp_path):
    import subprocess

    base = [str(BINARY), str(walkerx.spec.urdf), str(tmp_path), "left_j1,left_j2", "left_contact"]
    for extra, message in (
        (["--lock", "left_j1,0.2"], "joint 'left_j1' is in an arm chain"),
        (["--lock", "nope,0.2"], "unknown joint 'nope'"),
        (["--frame", "x,left_ft,0,0,0,1,0,0,0,1,0,0,0,-1"], "not orthonormal with det +1"),
        (["--frame", "x,nope,0,0,0,1,0,0,0,1,0,0,0,1"], "unknown parent frame 'nope'"),
        (["--frame", "left_ft,left_ft,0,0,0,1,0,0,0,1,0,0,0,1"], "exists in"),
        (["--frame", "x,left_ft,0,0,z,1,0,0,0,1,0,0,0,1"], "not a finite number"),
    ):
        proc = subprocess.run(base + extra, capture_output=True, text=True)
        assert proc.returncode == 2 and message in proc.stderr, (extra, proc.stderr)


def test_offset_frames_do_not_change_the_spec_hash_when_unused(walkerx_spec):
    """The new fields enter the JSON only when set: the committed WalkerX spec hashes as before."""
    import json

    d = json.loads(walkerx_spec.to_json())
    assert not {"offset_frames", "locked_joints", "nominal_q", "convention_tolerance"} & set(d)
    moved = dataclasses.replace(walkerx_spec, offset_frames=(OffsetFrame("tip", "left_ft", (0, 0, 0.01), IDENTITY),))
    assert json.loads(moved.to_json())["offset_frames"][0]["name"] == "tip"
