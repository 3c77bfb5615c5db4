"""Writes tests/golden/pick_place_inputs.npz: the controller inputs of the pick-place run.

    python tests/golden/make_pick_place.py      (after make lib)

The generated C drives the MuJoCo plant through the whole grasp lifecycle of the `pick-place`
scenario (open hands, GRASP, LIFT, hold with a box push and an arm pull, PLACE, RELEASE): every
tick's sensor reading and operator inputs (mode_request, pregrasp, move_offset) are recorded,
with the modes the C reported and the parameter vector of the run. tests/test_mode_equivalence.py
replays them through the C controller and the Python reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim import controllers, runner, scenarios
from sim.operator import request_ticks

OUT = Path(__file__).resolve().parent / "pick_place_inputs.npz"


def operator_inputs(scenario, n: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n,) mode_request, (n, 2, 6) pregrasp, (n, 3) move_offset in the controller's input at each tick."""
    code, pre, off = np.zeros(n), np.zeros((n, 2, 6)), np.zeros((n, 3))
    for r in request_ticks(scenario.operator, dt):
        code[r.tick :] = r.code
        if r.pregrasp is not None:
            pre[r.tick :] = r.pregrasp
        if r.move_offset is not None:
            off[r.tick :] = r.move_offset
    return code, pre, off


def main() -> None:
    sc = scenarios.get("pick-place")
    ctl = controllers.make("c", sc)
    log = runner.run(sc, ctl)
    code, pre, off = operator_inputs(sc, len(log.t), log.t[1] - log.t[0])
    np.savez_compressed(
        OUT, t=log.t, q=log.q_meas, dq=log.dq_meas, tau=log.tau_meas, wrench=log.wrench, status=log.status,
        mode=log.mode, mode_status=log.mode_status, mode_request=code, pregrasp=pre, move_offset=off,
        params=np.array(ctl.ctl.params.values),
    )  # fmt: skip
    print(f"{len(log.t)} ticks, modes {sorted(set(log.mode.tolist()))}; wrote {OUT}")


if __name__ == "__main__":
    main()
