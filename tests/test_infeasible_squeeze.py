"""When QP (9) is infeasible (more load than the safe cones hold below normal_force_max) the
controller squeezes with normal_force_max, the most friction its plates can give, and says so
with the warning FRICTION_QP_INFEASIBLE (it used to keep its last, smaller target)."""

from __future__ import annotations

import numpy as np

from codegen.control.status import STATUS
from models.walkerx.controller import controller_spec
from sim import experiment
from sim.variant import Variant


def test_a_box_too_heavy_for_the_safe_cones_is_squeezed_with_normal_force_max_and_held():
    # 3 kg needs 98 N per plate at the assumed mu 0.15 (beyond 80 N), 49 N at the true 0.3
    r = experiment.run("optimized", "c", Variant(mu=0.3, box_mass=3.0), 4.0)
    log, m = r.log, r.metrics
    f_max = controller_spec().normal_force_max
    warned = log.status == STATUS["FRICTION_QP_INFEASIBLE"]
    assert warned.sum() > 1000  # every tick once the weight is on the plates
    # the shaping's low-pass reaches f_max to the last bits of its rounding
    assert np.all(np.abs(log.internal_force_target[warned] - f_max) <= 1e-9)
    assert not m["box_dropped"] and m["box_slip_mm"] < 3.0
    assert m["squeeze_mean_n"][0] > 0.95 * f_max
