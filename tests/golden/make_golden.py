"""Writes tests/golden/closed_loop_inputs.npz: the controller inputs of one closed-loop run.

    python tests/golden/make_golden.py

The Python reference controller drives the MuJoCo plant through, in turn: the squeeze and
hand-over, pushes on the box (x, then z), pulls on both forearms, an 800 g load stacked on the
box, and the joint-limit scenario's 80 N pull on the left elbow along its self-motion path
(joint-admittance stiffness 2 N m/rad, as in that scenario), which drives left_j6 into its
0.8 rad limit, holds it there and lets go. Every tick's SensorReading is recorded (q, dq, tau,
wrench), 1 kHz, 9000 ticks, with the parameter vector the run used. The generated-vs-reference
tests replay these inputs through both controllers with those parameters.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from models.walkerx.sim_robot import ROBOT
from sim import controllers, runner
from sim.disturbances import Handover, LoadPlacement, Pulse, Push, Schedule
from sim.scenarios import ControllerSettings, Phase, Scenario

OUT = Path(__file__).resolve().parent / "closed_loop_inputs.npz"
DURATION = 9.0


def scenario() -> Scenario:
    elbow = tuple(80.0 * c for c in ROBOT.joint_limit.direction)
    pushes = (
        Push("object", (5.0, 0.0, 0.0, 0.0, 0.0, 0.0), Pulse(2.0, 0.3, 0.3), "box", label="box x"),
        Push("object", (0.0, 0.0, 5.0, 0.0, 0.0, 0.0), Pulse(2.7, 0.3, 0.3), "box", label="box z"),
        Push("left_link5", (0.0, 0.0, 15.0, 0.0, 0.0, 0.0), Pulse(3.4, 0.5, 0.3), "arm", label="left forearm up"),
        Push("right_link5", (0.0, 0.0, -15.0, 0.0, 0.0, 0.0), Pulse(3.4, 0.5, 0.3), "arm", label="right forearm down"),
        Push("left_link4", (*elbow, 0.0, 0.0, 0.0), Pulse(5.2, 1.0, 1.8), "arm", point=(0.0, 0.0, 0.0), label="elbow"),
    )
    loads = (LoadPlacement("load_800g", "object", 4.4),)
    schedule = Schedule(Handover(release=1.0, ramp=0.5), pushes=pushes, loads=loads)
    settings = ControllerSettings(K_j=ROBOT.joint_limit.stiffness)
    return Scenario(
        "golden", "golden input sequence", DURATION, schedule, (Phase("all", 0.0, DURATION),), "fig5", settings
    )


def main() -> None:
    sc = scenario()
    ctl = controllers.make("reference", sc)
    log = runner.run(sc, ctl, duration=DURATION)
    slip = 1e3 * np.abs(log.box_rel - log.box_rel[0]).max()
    print(f"{len(log.t)} ticks; left_j6 max {log.q_meas[:, 5].max():.4f} rad; box slip {slip:.2f} mm")
    np.savez_compressed(
        OUT, t=log.t, q=log.q_meas, dq=log.dq_meas, tau=log.tau_meas, wrench=log.wrench, status=log.status,
        params=ctl.ctl.params,
    )  # fmt: skip
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
