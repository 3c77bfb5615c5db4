"""A lost object through the whole robot side: the runtime process against the MuJoCo robot
server (lock-step, loopback), the envelope campaign's forced losses: the box's true pad friction
0.10 or 0.12 under the controller's 0.15 (the 800 g load makes it slide out), or a 3 kg box,
more than the safe cones hold at normal_force_max. The controller reports OBJECT_LOST and the runtime's safety
layer goes to HOLD with the reason object_lost, then stops; the plates never close on each other."""

from __future__ import annotations

import json

import numpy as np
import pytest
from runtime_fixtures import build

from sim.rt_protocol import MODE_HOLD, MODE_RUN
from sim.runtime_session import run_session

DURATION = 4.0  # [s] the 800 g load comes at 3 s


@pytest.mark.parametrize("variant", [{"mu": 0.10}, {"mu": 0.12}, {"box_mass": 3.0}], ids=str)
def test_a_lost_object_holds_the_runtime_with_reason_object_lost(tmp_path, variant):
    build()
    s = run_session(tmp_path, "optimized", DURATION, sync="lockstep", **variant)
    assert s.runtime_rc == 3, s.runtime_stderr  # a safety stop
    st = json.loads((tmp_path / "runtime_stats.json").read_text())
    assert (st["safety"]["state"], st["safety"]["reason"]) == ("stopped", "object_lost"), st["safety"]
    assert [t["to"] for t in st["safety"]["transitions"]] == ["run", "hold", "stopped"]
    assert "(object_lost)" in s.runtime_stderr

    m = json.loads((tmp_path / "server" / "metrics.json").read_text())
    assert m["box_dropped"]
    assert m["plate_gap_min_mm"] >= 270.0  # the box is 280 mm wide
    log = np.load(tmp_path / "server" / "log.npz")
    cmd = np.load(tmp_path / "server" / "commands.npz")
    mode = cmd["mode"]
    first_hold = int(np.argmax(mode == MODE_HOLD))
    assert first_hold > 0 and np.all(mode[:first_hold] == MODE_RUN)
    lost_t = m["object_lost_true_t"]
    assert lost_t is not None and log["t"][cmd["tick"][first_hold]] - lost_t <= 0.050  # within 50 ms of the true loss
    # in this HOLD the runtime passes on the controller's own hold (from the measured pose), and
    # it moves the arms little
    q = cmd["q_cmd"][first_hold:]
    assert np.abs(q - q[0]).max() < 0.2
