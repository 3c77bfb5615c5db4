"""The controller interface every backend in sim/ is driven through (a contract).

The robot hands the controller one `SensorReading` every 1 ms tick and gets one
`ControllerCommand` back. Joint order everywhere: the robot's controller joints, left arm then
right arm (sim/robot.py; WalkerX: left_j1..left_j7, right_j1..right_j7).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

NJ = 14  # two arms of 7 joints (sim/robot.py SIM_JOINTS)
FT_SENSORS = ("left_ft", "right_ft")


@dataclass
class SensorReading:
    """What the robot hands the controller every 1 ms tick.

    t: [s]. q: (14,) joint positions [rad]. dq: (14,) joint velocities [rad/s] (as the robot
    has them: backward differences of the measured positions over the tick, see sim/sensors.py).
    tau: (14,) measured joint torques [N m] (MuJoCo jointactuatorfrc: the actuator force,
    including the servo's gravity compensation). wrench: (2, 6) per F/T sensor (left_ft,
    right_ft), [fx, fy, fz, mx, my, mz] in the sensor frame (sites left_ft/right_ft): the wrench
    the ENVIRONMENT exerts on the end effector (sensor body + plate), reduced to the sensor
    origin, with the sensor + plate weight compensated. Holding nothing it reads ~0; squeezing
    the box, left_ft's force points along world +y (expressed in sensor axes).
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    wrench: np.ndarray


@dataclass
class ControllerCommand:
    """What the controller returns every tick.

    q_cmd: (14,) position command to the servos [rad] (-> MuJoCo ctrl). dq_cmd: (14,) [rad/s]
    (logged; the servo model is a position servo). internal_force_target: W*_r,dx [N].
    internal_force: the measured internal normal force W_r,x [N]. tau_l_hat: (14,) estimated
    external joint torques from disturbances on the arms [N m]. status: 0 = ok.
    qp_failures: QP failures this tick (0..3). mode, mode_status: the grasp lifecycle's active
    mode and its last outcome (codegen/control/grasp_modes.py); -1 from a controller without modes.
    """

    q_cmd: np.ndarray
    dq_cmd: np.ndarray
    internal_force_target: float
    internal_force: float
    tau_l_hat: np.ndarray
    status: int = 0
    status_message: str = "ok"
    qp_failures: int = 0
    mode: int = -1
    mode_status: int = 0
    mu_estimate: float = float("nan")
    mu_confidence: float = float("nan")


class Controller(Protocol):
    """A controller backend (hold baseline, Python reference, generated C, FMU, UDP runtime)."""

    name: str

    def reset(self, reading: SensorReading) -> None: ...

    def step(self, reading: SensorReading) -> ControllerCommand: ...

    # Controllers with the grasp lifecycle also have
    #   request(code, pregrasp=None, move_offset=None): the operator's request inputs from the
    #   next step on (sim/operator.py); code 0 takes a request back.
