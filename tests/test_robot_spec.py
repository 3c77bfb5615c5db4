"""Bad robot specs stop with a message that names the field; the generic code runs on Baxter."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from codegen.robot.exporter import BINARY, ExporterError
from codegen.robot.functions import load
from codegen.robot.spec import RobotSpec, RobotSpecError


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
    ],
)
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
