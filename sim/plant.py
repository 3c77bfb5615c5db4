"""The MuJoCo plant: the robot's scene (sim/robot.py) stepped at its 0.5 ms physics step under a 1 ms controller.

One `Plant.tick(q_cmd)` is one controller period: ctrl = q_cmd (MuJoCo clamps it to the
joint ranges, as the servo does), then as many physics steps as fit in the period; before
each physics step a hook (the disturbance schedule) may set external forces for that instant.

Timing of the readings: MuJoCo evaluates sensors and contacts at the start of a physics step,
so after a tick `data.sensordata`, `data.contact` and the site poses describe the state one
physics step (0.5 ms) before the tick's end. The simulator reads them as they are: the robot's
sensors have 0.5 ms of latency, and every logged quantity comes from that same evaluation.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from sim import robot as robots

ROOT = Path(__file__).resolve().parent.parent
KEYFRAME = "grasp"
SUPPORT = "object_support"  # the hand-over weld that holds the box until it is released
TABLE_GEOM = "table_top"  # the table under the box, in collision only for a start from the table
CONTROL_DT = 0.001  # [s]


class PlantError(RuntimeError):
    """The scene does not fit the simulator (missing names, incompatible time steps)."""


class Plant:
    """MuJoCo model + data of the scene, stepped one controller period at a time.

    model, data: MuJoCo's. control_dt [s]; n_sub: physics steps per controller period.
    qadr, dofadr: (14,) qpos/qvel addresses of the arm joints (controller order). scene: the
    MuJoCo file (None: the active robot's), with the active robot's joints.
    """

    def __init__(self, scene: Path | None = None, control_dt: float = CONTROL_DT):
        robot = robots.active()
        scene = Path(robot.scene() if scene is None else scene)
        self.joints = robot.joints
        self.model = mujoco.MjModel.from_xml_path(str(scene))
        self.data = mujoco.MjData(self.model)
        h = self.model.opt.timestep
        n_sub = round(control_dt / h)
        if n_sub < 1 or abs(n_sub * h - control_dt) > 1e-12:
            raise PlantError(f"physics step {h} s must divide the controller period {control_dt} s")
        self.control_dt, self.n_sub = control_dt, n_sub
        try:
            joints = [self.model.joint(n) for n in self.joints]
            self.actuators = np.array([self.model.actuator(n).id for n in self.joints])
            self.key = self.model.key(KEYFRAME).id
            self.support = self.model.eq(SUPPORT).id
            self.box = self.model.body("object").id
            self.table = self.model.geom(TABLE_GEOM).id
        except KeyError as exc:
            raise PlantError(f"{scene.name}: {exc}") from exc
        self.qadr = np.array([self.model.jnt_qposadr[j.id] for j in joints])
        self.dofadr = np.array([self.model.jnt_dofadr[j.id] for j in joints])
        self.ticks = 0

    @property
    def t(self) -> float:
        """Time of the controller tick [s] (exact multiple of control_dt)."""
        return self.ticks * self.control_dt

    def reset(self, arms: np.ndarray | None = None) -> None:
        """Keyframe `grasp`: plates on the box faces, servos at the grasp, box on its support weld.
        With `arms` (14,) [rad]: the arms and servos there instead, the box resting on the table
        (its collision on), no weld (a start from open hands)."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self.key)
        on_table = arms is not None
        # the broadphase prunes by the body's masks too (compiled as the OR of its geoms')
        table_body = m.geom_bodyid[self.table]
        m.geom_contype[self.table] = m.geom_conaffinity[self.table] = 1 if on_table else 0
        m.body_contype[table_body] = m.body_conaffinity[table_body] = 1 if on_table else 0
        if on_table:
            arms = np.asarray(arms, dtype=float)
            d.qpos[self.qadr] = arms
            d.ctrl[self.actuators] = arms
            d.eq_active[self.support] = 0
        d.xfrc_applied[:] = 0.0
        mujoco.mj_forward(m, d)
        self.ticks = 0

    def tick(self, q_cmd: np.ndarray, before_step: Callable[[mujoco.MjData, float], None] | None = None) -> None:
        """One controller period with servo command q_cmd (14,) [rad]; before_step(data, t) runs
        before each physics step at its time t [s]."""
        q_cmd = np.asarray(q_cmd, dtype=float)
        if q_cmd.shape != (len(self.joints),) or not np.isfinite(q_cmd).all():
            raise ValueError(f"q_cmd must be {len(self.joints)} finite joint positions, got {q_cmd!r}")
        m, d = self.model, self.data
        d.ctrl[self.actuators] = q_cmd
        t0, h = self.t, m.opt.timestep
        for k in range(self.n_sub):
            if before_step is not None:
                before_step(d, t0 + k * h)
            mujoco.mj_step(m, d)
        self.ticks += 1

    def box_supported(self) -> bool:
        return bool(self.data.eq_active[self.support])
