"""`hold`: a position-hold baseline controller (NOT the paper's controller).

It keeps the grasp posture and squeezes by commanding each contact frame a fixed distance
into the box, mapped to joints through the pseudo-inverse of the stacked contact Jacobian at
the initial posture (numeric Pinocchio on the robot's controller model: its RobotSpec); the offset ramps in
over the scenario's squeeze time. The squeeze it gets is whatever the servos' stiffness makes
of that offset (no force loop), it does not comply with any disturbance and estimates no
external torques (tau_l_hat = 0). It reports the internal normal force it measures with the
F/T sensors. Use: developing and testing the simulator, and a "what a stiff position-held
grip does" comparison for the paper's controller.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from sim import robot as robots
from sim.controller import NJ, ControllerCommand, SensorReading

CONTACTS = ("left_contact", "right_contact")
FTS = ("left_ft", "right_ft")


def internal_normal_force(model: pin.Model, data: pin.Data, q: np.ndarray, wrench: np.ndarray) -> float:
    """Mean of the two plates' normal contact forces [N] (> 0 when squeezing), from the F/T
    wrenches (2, 6) in sensor axes: the box pushes each plate along its contact frame's +x."""
    pin.framesForwardKinematics(model, data, q)
    fn = []
    for c, s, w in zip(CONTACTS, FTS, wrench):
        R_c = data.oMf[model.getFrameId(c)].rotation
        R_s = data.oMf[model.getFrameId(s)].rotation
        fn.append(float((R_c.T @ R_s @ w[:3])[0]))
    return 0.5 * (fn[0] + fn[1])


class HoldController:
    """Position hold + fixed inward offset. offset_m: how far each contact frame is commanded
    into the box [m]; ramp_s: over how long the offset ramps in [s]."""

    name = "hold"

    def __init__(self, offset_m: float = 0.008, ramp_s: float = 1.0):
        if offset_m < 0 or ramp_s <= 0:
            raise ValueError("hold: offset_m must be >= 0 and ramp_s > 0")
        self.offset_m, self.ramp_s = offset_m, ramp_s
        spec = robots.active().controller_spec().robot
        self.model, idx = spec.numeric_model()
        self.data = self.model.createData()
        if self.model.nq != NJ or list(idx) != list(range(NJ)):
            raise ValueError(f"hold: {spec.urdf} gives {self.model.nq} joints, expected {NJ} in the spec's order")
        self.q0 = np.zeros(NJ)
        self.dq_squeeze = np.zeros(NJ)

    def reset(self, reading: SensorReading) -> None:
        self.q0 = np.asarray(reading.q, dtype=float).copy()
        self.t0 = reading.t
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, self.q0)
        pin.framesForwardKinematics(m, d, self.q0)
        J = np.vstack([pin.getFrameJacobian(m, d, m.getFrameId(c), pin.LOCAL_WORLD_ALIGNED) for c in CONTACTS])
        dx = np.zeros(12)
        for k, c in enumerate(CONTACTS):
            # Into the box = against the contact frame's x axis (which points out of the box).
            dx[6 * k : 6 * k + 3] = -self.offset_m * d.oMf[m.getFrameId(c)].rotation[:, 0]
        self.dq_squeeze = np.linalg.pinv(J) @ dx

    def step(self, reading: SensorReading) -> ControllerCommand:
        x = min(max((reading.t - self.t0) / self.ramp_s, 0.0), 1.0)
        s = 0.5 - 0.5 * math.cos(math.pi * x)
        ds = 0.5 * math.pi * math.sin(math.pi * x) / self.ramp_s if 0.0 < x < 1.0 else 0.0
        return ControllerCommand(
            q_cmd=self.q0 + s * self.dq_squeeze,
            dq_cmd=ds * self.dq_squeeze,
            internal_force_target=math.nan,
            internal_force=internal_normal_force(self.model, self.data, reading.q, reading.wrench),
            tau_l_hat=np.zeros(NJ),
        )


def make_hold(scenario) -> HoldController:
    """Factory for the registry: the squeeze ramps in over the scenario's squeeze time."""
    return HoldController(ramp_s=scenario.controller.squeeze_s)
