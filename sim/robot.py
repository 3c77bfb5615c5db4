"""The robot the simulation runs: its descriptor (models/<name>/sim_robot.py), chosen by name.

    from sim import robot
    robot.select("baxter")     # the CLI's --robot; also sets DUALARM_ROBOT for worker processes
    robot.active().joints      # the selected robot's (walkerx unless selected)

The choice lives in the environment variable DUALARM_ROBOT so that campaign workers (forked,
spawned or on a ray cluster) run the robot their parent chose.

    python -m sim.robot NAME FIELD    print a descriptor field (the Makefile's ROBOT= variables)
"""

from __future__ import annotations

import functools
import importlib
import os
import sys
from pathlib import Path

from models.sim_robot import SimRobot

ENV = "DUALARM_ROBOT"
DEFAULT = "walkerx"
MODELS = Path(__file__).resolve().parent.parent / "models"
RESULTS = MODELS.parent / "results"
# The simulation's C loops (sim/plant_loop, sim/robot_server_c) and the runtime's protocol carry
# two arms of 7 joints; a robot with other arms runs at the C level only (models/dual_ur5).
SIM_JOINTS = 14


class UnknownRobotError(ValueError):
    """No robot descriptor of that name; the message lists the known ones."""


def known() -> list[str]:
    """The robots with a descriptor (models/<name>/sim_robot.py)."""
    return sorted(p.parent.name for p in MODELS.glob("*/sim_robot.py"))


@functools.cache
def load(name: str) -> SimRobot:
    """The descriptor of robot `name` (UnknownRobotError names the known ones)."""
    if name not in known():
        raise UnknownRobotError(
            f"unknown robot {name!r}: no models/{name}/sim_robot.py; choose from: {', '.join(known())}"
        )
    robot = importlib.import_module(f"models.{name}.sim_robot").ROBOT
    if not isinstance(robot, SimRobot) or robot.name != name:
        raise UnknownRobotError(f"models/{name}/sim_robot.py: ROBOT must be a SimRobot named {name!r}")
    if robot.nj != SIM_JOINTS:
        raise UnknownRobotError(
            f"robot {name}: {robot.nj} joints; the simulation runs two arms of 7 joints ({SIM_JOINTS})"
        )
    return robot


def select(name: str) -> SimRobot:
    """Make `name` the active robot of this process and of the processes it starts."""
    robot = load(name)
    os.environ[ENV] = name
    return robot


def active() -> SimRobot:
    """The robot selected (DUALARM_ROBOT), walkerx by default."""
    return load(os.environ.get(ENV) or DEFAULT)


def make_command(target: str, name: str | None = None) -> str:
    """The make command that builds `target` for robot `name` (None: the active one), e.g. for
    an error that says what to run: `make lib`, `make lib ROBOT=baxter`."""
    name = active().name if name is None else name
    return f"make {target}" if name == DEFAULT else f"make {target} ROBOT={name}"


def results_dir() -> Path:
    """results/ for the default robot, results/<robot>/ for another (the demo's, the campaigns')."""
    name = active().name
    return RESULTS if name == DEFAULT else RESULTS / name


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__.strip().splitlines()[-1].strip(), file=sys.stderr)
        return 2
    try:
        value = getattr(load(args[0]), args[1])
    except (UnknownRobotError, AttributeError) as exc:
        print(f"sim.robot: {exc}", file=sys.stderr)
        return 2
    print(value)
    return 0


if __name__ == "__main__":
    sys.exit(main())
