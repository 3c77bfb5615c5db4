"""The simulation's robot descriptor (models/sim_robot.py) and its selection (sim/robot.py)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from models.sim_robot import LINK_ROLES, SimRobot
from sim import cli, robot, scenarios

ROOT = Path(__file__).resolve().parent.parent


def test_walkerx_is_the_default_and_its_descriptor_matches_its_spec():
    r = robot.load("walkerx")
    assert robot.DEFAULT == "walkerx" and "walkerx" in robot.known()
    assert r.joints == r.controller_spec().robot.joints
    assert r.generated == ROOT / "generated" / "walkerx" and (r.generated / "manifest.json").exists()
    assert r.library == ROOT / "build" / "walkerx" / "libctl.so"
    assert r.scene().exists() and r.fmu_name == "WalkerXController"


def test_an_unknown_robot_is_refused_naming_the_known_ones(monkeypatch, capsys):
    with pytest.raises(robot.UnknownRobotError, match="choose from: .*walkerx"):
        robot.load("nosuchrobot")
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "optimized", "--robot", "nosuchrobot"])
    assert e.value.code == 2
    assert "argument --robot: unknown robot 'nosuchrobot'" in capsys.readouterr().err


def test_select_sets_the_environment_that_worker_processes_inherit(monkeypatch):
    monkeypatch.delenv(robot.ENV, raising=False)
    assert robot.active().name == "walkerx"
    robot.select("walkerx")
    assert robot.active().name == "walkerx"
    import os

    assert os.environ[robot.ENV] == "walkerx"
    monkeypatch.setenv(robot.ENV, "nosuchrobot")
    with pytest.raises(robot.UnknownRobotError):
        robot.active()


def test_a_descriptor_without_every_pushed_link_role_is_refused():
    r = robot.load("walkerx")
    links = {k: v for k, v in r.links.items() if k != "left_elbow"}
    with pytest.raises(ValueError, match="links has no left_elbow"):
        dataclasses.replace(r, links=links)


def test_the_scenarios_push_the_robots_own_links_and_pull_its_joint_limit_joint():
    r = robot.load("walkerx")
    renamed = {role: f"{role}_body" for role in LINK_ROLES}
    pull = dataclasses.replace(r.joint_limit, link="elbow_body", direction=(0.0, 1.0, 0.0), force_n=50.0)
    other = dataclasses.replace(r, name="other", links=renamed, joint_limit=pull)
    built = scenarios._build(other)
    bodies = {p.body for p in built["push-arm"].schedule.pushes}
    assert bodies == {"left_forearm_body", "right_forearm_body", "left_upper_arm_body", "right_upper_arm_body"}
    assert {p.body for p in built["push-arms-opposite"].schedule.pushes} == {"left_forearm_body", "right_forearm_body"}
    (jl,) = built["joint-limit"].schedule.pushes
    assert jl.body == "elbow_body" and jl.wrench[:3] == (0.0, 50.0, 0.0)
    # a robot without a joint-limit pull has no joint-limit scenario
    assert "joint-limit" not in scenarios._build(dataclasses.replace(other, joint_limit=None))


def test_the_makefile_reads_descriptor_fields_through_sim_robot():
    out = subprocess.run(
        [sys.executable, "-m", "sim.robot", "walkerx", "fmu_name"], cwd=ROOT, capture_output=True, text=True
    )
    assert out.returncode == 0 and out.stdout.strip() == "WalkerXController"
    bad = subprocess.run(
        [sys.executable, "-m", "sim.robot", "walkerx", "no_field"], cwd=ROOT, capture_output=True, text=True
    )
    assert bad.returncode == 2 and "no_field" in bad.stderr


def test_the_simulation_refuses_a_robot_whose_arms_are_not_two_of_seven_joints(tmp_path, monkeypatch):
    r = robot.load("walkerx")
    six = dataclasses.replace(r, joints=r.joints[:6] + r.joints[7:13])
    assert isinstance(six, SimRobot) and six.nj == 12
    monkeypatch.setattr(robot.importlib, "import_module", lambda name: type("M", (), {"ROBOT": six}))
    monkeypatch.setattr(robot, "known", lambda: ["walkerx"])
    robot.load.cache_clear()
    try:
        with pytest.raises(robot.UnknownRobotError, match="12 joints; the simulation runs two arms of 7"):
            robot.load("walkerx")
    finally:
        robot.load.cache_clear()
