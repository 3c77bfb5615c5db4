"""Pinocchio (URDF) and MuJoCo (MJCF) describe the same robot: frames, masses, inertias,
limits and the joint-space dynamics agree at random configurations."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from models.walkerx import arms, generate

JOINTS = [f"{s}_j{i}" for s in ("left", "right") for i in range(1, 8)]
FRAMES = ("left_contact", "right_contact", "left_ft", "right_ft")


@pytest.fixture(scope="module")
def pair():
    model = pin.buildModelFromUrdf(str(generate.URDF))
    model.armature[:] = np.array(arms.ARMATURE * 2)
    mj = mujoco.MjModel.from_xml_path(str(generate.SCENE))
    return model, model.createData(), mj, mujoco.MjData(mj)


def _random_q(model, rng):
    return rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)


def _set(mj, data, q):
    for k, name in enumerate(JOINTS):
        data.qpos[mj.jnt_qposadr[mj.joint(name).id]] = q[k]


def test_frame_placements_agree(pair):
    model, data, mj, mjd = pair
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(120):
        q = _random_q(model, rng)
        pin.framesForwardKinematics(model, data, q)
        _set(mj, mjd, q)
        mujoco.mj_kinematics(mj, mjd)
        for f in FRAMES:
            oMf = data.oMf[model.getFrameId(f)]
            site = mjd.site(f)
            worst = max(worst, np.abs(oMf.translation - site.xpos).max())
            worst = max(worst, np.abs(oMf.rotation - site.xmat.reshape(3, 3)).max())
    assert worst < 1e-9, f"largest placement mismatch {worst:.3e}"


def test_masses_inertias_limits_agree(pair):
    model, _, mj, _ = pair
    for name in JOINTS:
        jid, mid = model.getJointId(name), mj.joint(name).id
        assert model.lowerPositionLimit[jid - 1] == pytest.approx(mj.jnt_range[mid][0], abs=1e-15), name
        assert model.upperPositionLimit[jid - 1] == pytest.approx(mj.jnt_range[mid][1], abs=1e-15), name
        assert model.effortLimit[jid - 1] == pytest.approx(mj.actuator(name).forcerange[1], abs=1e-15), name
        # Pinocchio merges the fixed F/T and plate links into link 7; MuJoCo keeps them apart.
        body = mj.jnt_bodyid[mid]
        subtree = [b for b in range(mj.nbody) if _is_welded_below(mj, b, body)]
        mj_mass = sum(mj.body_mass[b] for b in subtree)
        assert model.inertias[jid].mass == pytest.approx(mj_mass, abs=1e-12), name
    assert model.upperPositionLimit[model.getJointId("left_j6") - 1] == pytest.approx(0.8)


def _is_welded_below(mj, b, body):
    """b is `body` or hangs below it without any joint in between."""
    while b != body:
        if mj.body_jntnum[b] > 0 or b == 0:
            return False
        b = mj.body_parentid[b]
    return True


def test_joint_space_dynamics_agree(pair):
    """M(q) (with armature) and g(q) are the same in both: this covers every inertia tensor."""
    model, data, mj, mjd = pair
    rng = np.random.default_rng(2)
    for _ in range(100):
        q = _random_q(model, rng)
        _set(mj, mjd, q)
        mjd.qvel[:] = 0.0
        mujoco.mj_forward(mj, mjd)
        M_mj = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, mjd, M_mj)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        dofs = [mj.jnt_dofadr[mj.joint(n).id] for n in JOINTS]
        assert np.abs(M - M_mj[np.ix_(dofs, dofs)]).max() < 1e-12
        g = pin.computeGeneralizedGravity(model, data, q)
        assert np.abs(g - mjd.qfrc_bias[dofs]).max() < 1e-12
