"""sim/plots.py: each figure style writes a PNG."""

from __future__ import annotations

import numpy as np
import pytest

from sim import controllers, plots, runner, scenarios


@pytest.mark.parametrize("name", ["optimized", "push-both", "joint-limit"])
def test_figure_is_written(tmp_path, name):
    s = scenarios.get(name)
    log = runner.run(s, controllers.make("hold", s), duration=0.3)
    log.tau_l_hat[:, 3] = np.sin(log.t)  # something to draw
    path = plots.plot(log, s, tmp_path / "sub" / f"{name}.png")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert s.figure in plots.FIGURES
