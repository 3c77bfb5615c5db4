"""sim/controllers.py and sim/hold.py: the backend registry and the position-hold baseline."""

from __future__ import annotations

import numpy as np
import pytest

from sim import controllers, runner, scenarios
from sim.controller import ControllerCommand
from sim.controllers import UnknownControllerError
from sim.hold import HoldController


def test_unknown_controller_names_the_known_ones():
    with pytest.raises(UnknownControllerError) as e:
        controllers.make("matlab", scenarios.get("optimized"))
    assert "matlab" in str(e.value) and "hold" in str(e.value)


def test_register_and_make():
    made = []

    def factory(scenario):
        made.append(scenario.name)
        return HoldController()

    controllers.register("test-hold", factory)
    try:
        assert "test-hold" in controllers.names()
        ctl = controllers.make("test-hold", scenarios.get("push-arm"))
        assert isinstance(ctl, HoldController) and made == ["push-arm"]
    finally:
        controllers._REGISTRY.pop("test-hold")
    assert controllers.default() in controllers.names()


def test_hold_squeezes_and_reports_what_it_measures():
    s = scenarios.get("optimized")
    ctl = controllers.make("hold", s)
    assert ctl.name == "hold" and ctl.ramp_s == s.controller.squeeze_s
    log = runner.run(s, ctl, duration=1.6)
    k = np.searchsorted(log.t, 1.55)
    true = log.grip_force[k].mean()
    assert true > 15.0  # it squeezes
    assert log.internal_force[k] == pytest.approx(true, rel=0.02)  # and measures it through the F/T sensors
    assert np.all(log.tau_l_hat == 0.0) and np.all(np.isnan(log.internal_force_target))
    assert np.abs(log.box_rel[k] - log.box_rel[np.searchsorted(log.t, 1.5)]).max() < 5e-4  # holds the box
    # Before the ramp, the command is the grasp posture itself.
    np.testing.assert_allclose(log.q_cmd[0], log.q[0], atol=1e-9)


def test_hold_command_shape():
    s = scenarios.get("push-box")
    plant_log = runner.run(s, controllers.make("hold", s), duration=0.01)
    assert plant_log.q_cmd.shape == (10, 14)
    cmd = ControllerCommand(np.zeros(14), np.zeros(14), 1.0, 1.0, np.zeros(14))
    assert cmd.status == 0 and cmd.qp_failures == 0
