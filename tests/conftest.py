"""Shared fixtures: the WalkerX robot layer is exported once per session (cached in build/)."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.robot.functions import load
from models.walkerx.robot import robot_spec


@pytest.fixture(scope="session")
def walkerx_spec():
    return robot_spec()


@pytest.fixture(scope="session")
def walkerx(walkerx_spec):
    return load(walkerx_spec)


@pytest.fixture(scope="session")
def controller_functions(walkerx):
    from codegen.control.stages import build
    from models.walkerx.controller import controller_spec

    return build(controller_spec(), walkerx)


@pytest.fixture(scope="session")
def grasp_q():
    """The grasp posture of the scene's keyframe (controller joint order) [rad]."""
    import mujoco

    from models.walkerx import generate

    mj = mujoco.MjModel.from_xml_path(str(generate.SCENE))
    key = mj.key("grasp")
    return np.array([key.qpos[mj.jnt_qposadr[mj.joint(n).id]] for n in generate.JOINT_NAMES])


@pytest.fixture(scope="session")
def fmus():
    """{2: build/fmu/WalkerXController.fmu, 3: ..._fmi3.fmu}, (re)built once per session (what
    `make fmu` does; objects are reused when up to date)."""
    from pathlib import Path

    from codegen.emit.fmu_build import build
    from models.walkerx.controller import controller_spec

    root = Path(__file__).resolve().parents[1]
    gen, build_dir = root / "generated" / "walkerx", root / "build"
    return build(controller_spec(), "WalkerXController", build_dir / "fmu", gen, build_dir / "osqp")
