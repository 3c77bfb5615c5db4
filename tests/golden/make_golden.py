"""Writes tests/golden/closed_loop_inputs.npz: the controller inputs of one closed-loop run.

    python tests/golden/make_golden.py

The Python reference controller drives the MuJoCo plant through, in turn: the squeeze and
hand-over, a push on the box (x, then z), pulls on both forearms, an 800 g load stacked on the
box, and an 80 N outward pull on the left elbow that saturates the servos. The recording stops
at 5.3 s, just before the box drops (at about 5.34 s): after the drop the pull drives left_j6
into its 0.8 rad limit with degenerate sets of active bounds, on which OSQP's ADMM does not
converge within its iteration cap while qpOASES does (statuses differ), see the codegen
issue's note. Every tick's SensorReading is recorded (q, dq, tau, wrench), 1 kHz, 5300 ticks. The
generated-vs-reference tests replay these inputs through both controllers (open loop: each
integrates its own state), so the file stays valid when gains change.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim import controllers, runner
from sim.disturbances import Handover, LoadPlacement, Pulse, Push, Schedule
from sim.scenarios import Phase, Scenario

OUT = Path(__file__).resolve().parent / "closed_loop_inputs.npz"
DURATION = 5.3


def scenario() -> Scenario:
    pushes = (
        Push("object", (5.0, 0.0, 0.0, 0.0, 0.0, 0.0), Pulse(2.0, 0.1, 0.3), "box", label="box x"),
        Push("object", (0.0, 0.0, 5.0, 0.0, 0.0, 0.0), Pulse(2.6, 0.1, 0.3), "box", label="box z"),
        Push("left_link5", (0.0, 0.0, 15.0, 0.0, 0.0, 0.0), Pulse(3.2, 0.1, 0.3), "arm", label="left forearm up"),
        Push("right_link5", (0.0, 0.0, -15.0, 0.0, 0.0, 0.0), Pulse(3.2, 0.1, 0.3), "arm", label="right forearm down"),
        Push("left_link4", (0.0, 80.0, 0.0, 0.0, 0.0, 0.0), Pulse(5.0, 0.3, 1.4), "arm", label="left elbow out"),
    )
    loads = (LoadPlacement("load_800g", "object", 4.2),)
    schedule = Schedule(Handover(release=1.0, ramp=0.5), pushes=pushes, loads=loads)
    return Scenario("golden", "golden input sequence", DURATION, schedule, (Phase("all", 0.0, DURATION),), "fig5")


def main() -> None:
    sc = scenario()
    ctl = controllers.make("reference", sc)
    log = runner.run(sc, ctl, duration=DURATION)
    q6 = log.q_meas[:, 5]
    slip = 1e3 * np.abs(log.box_rel - log.box_rel[0]).max()
    print(f"{len(log.t)} ticks; left_j6 max {q6.max():.4f} rad; box slip {slip:.2f} mm")
    np.savez_compressed(
        OUT,
        t=log.t, q=log.q_meas, dq=log.dq_meas, tau=log.tau_meas, wrench=log.wrench,
        status=log.status,
    )  # fmt: skip
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
