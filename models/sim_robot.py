"""What the simulation needs of a robot besides its controller spec: the robot descriptor.

Each robot the simulation runs has a `models/<name>/sim_robot.py` with `ROBOT = SimRobot(...)`;
sim/robot.py loads it by name (`python -m sim run SCENARIO --robot NAME`, `make demo ROBOT=NAME`).
Nothing in sim/, deploy/ or the FMU build names a robot; they read this.

The MuJoCo scene follows these names (sim/plant.py, sensors.py, runner.py, disturbances.py):
- one position actuator per controller joint, named as the joint, and the sensors
  `<joint>_q` (jointpos), `<joint>_dq` (jointvel), `<joint>_tau` (jointactuatorfrc);
- per side (`left`, `right`): the F/T site `<side>_ft` with the sensors `<side>_ft_force` and
  `<side>_ft_torque`, the bodies below it rigidly attached (sensor and plate); the contact site
  `<side>_contact` on the plate's face (x out of the object, the controller's contact frame);
  the pad geoms `<side>_pad<k>` paired with `object_geom`;
- the box: body `object` with a free joint, geom `object_geom`, site `object`, and the weld
  `object_support` (the hand-over, active in the keyframe);
- the loads `load_800g`, `load_200g` (free bodies parked out of reach), the table geom
  `table_top` (contype 0 in the file) right under the box at the grasp;
- the keyframe `grasp`: the plates on the box faces, the servos there, the box on its weld.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SIDES = ("left", "right")
# The bodies the arm-pull scenarios push (sim/scenarios.py), by role.
LINK_ROLES = ("left_forearm", "right_forearm", "left_upper_arm", "right_upper_arm", "left_elbow")


@dataclass(frozen=True)
class JointLimitPull:
    """The joint-limit scenario (Fig. 7) for this robot: a pull of `force_n` [N] along
    `direction` (world, unit) on body `link` at its origin drives the redundant arm's
    self-motion until joint `joint` meets its upper limit; `stiffness` is the scenario's K_j
    [N m/rad]; `why` says how the direction was chosen (printed in the scenario's docs)."""

    link: str
    direction: tuple[float, float, float]
    force_n: float
    joint: str
    stiffness: float
    why: str = ""


@dataclass(frozen=True)
class SimRobot:
    """One robot as the simulation sees it.

    name: the robot's folder under models/ and the default spec name (generated/<name>,
    build/<name>/). controller: "module:function" of its ControllerSpec factory (keyword
    changes -> spec). scene: builds (when stale) and returns the MuJoCo scene path. joints:
    the controller's joint order (left arm, then right), as the spec's RobotSpec.
    contact_targets(opening) -> {side: (position (3,), rotation (3, 3))}: the contact frames on
    the box faces at its nominal pose (the grasp), `opening` [m] out along their normals.
    open_posture(opening) -> (n,) joint angles with the plates there. box_size: x, y (between
    the plates), z [m]. links: LINK_ROLES -> MuJoCo body names. joint_limit: the joint-limit
    scenario (None: the robot has none). fmu_name: the FMU's model identifier.
    """

    name: str
    controller: str
    scene: Callable[[], Path]
    joints: tuple[str, ...]
    contact_targets: Callable[[float], dict]
    open_posture: Callable[[float], np.ndarray]
    box_size: tuple[float, float, float]
    links: dict
    joint_limit: JointLimitPull | None
    fmu_name: str

    def __post_init__(self):
        missing = [r for r in LINK_ROLES if r not in self.links]
        if missing:
            roles = ", ".join(LINK_ROLES)
            raise ValueError(f"SimRobot {self.name}: links has no {', '.join(missing)} (roles: {roles})")
        if len(self.joints) % 2:
            raise ValueError(f"SimRobot {self.name}: {len(self.joints)} joints, expected two arms of equal length")

    @property
    def nj(self) -> int:
        return len(self.joints)

    @property
    def generated(self) -> Path:
        """The committed generated controller (`make generate ROBOT=<name>`)."""
        return ROOT / "generated" / self.name

    @property
    def library(self) -> Path:
        """The C controller's shared library (`make lib ROBOT=<name>`)."""
        return ROOT / "build" / self.name / "libctl.so"

    @property
    def runtime(self) -> Path:
        """The 1 kHz controller process (`make runtime ROBOT=<name>`)."""
        return self.library.parent / "ctl_runtime"

    def controller_spec(self, **changes):
        """The robot's ControllerSpec with `changes` (field -> value)."""
        import importlib

        module, _, function = self.controller.partition(":")
        return getattr(importlib.import_module(module), function)(**changes)
