"""Property-based tests of the Python reference controller (hypothesis, derandomized).

Good ticks: for sensor inputs near the grasp posture (q within the joint limits, bounded
velocities, torques and wrenches) and any accepted run-time parameters, a few ticks give finite
outputs and states, q_cmd within the joint limits and no priority violation when level 1 solved.
Bad ticks: a NaN/inf or out-of-range sensor value holds the last command, says which status and
points at the (first) offending element.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from codegen.control.input_check import input_bounds
from codegen.control.reference import ReferenceController
from codegen.control.signals import pack_input, param_layout, param_values
from codegen.control.status import QP, STATUS
from models.walkerx.controller import controller_spec

SETTINGS = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=300,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
# Drawn parameters stay within their allowed ranges, at most BIG for an unbounded one and at
# least TINY above an open lower bound (the extremes, inf and dt B_j / Lambda_j >= 2, are rejected:
# the tests after the good ticks).
BIG, TINY = 1e6, 1e-6
# Statuses of a tick that ran (possibly with a QP fallback), not one that held.
RAN = {STATUS[k] for k in ("OK", "FRICTION_QP_FAILED", "FRICTION_QP_INFEASIBLE", "LEVEL2_FAILED", "LEVEL1_FAILED")}
RAN.add(STATUS["OBJECT_LOST"])  # a tick that ran and found the object gone (drawn loss parameters may say so)


@pytest.fixture(scope="module")
def ref(controller_functions):
    return ReferenceController(controller_functions)


@pytest.fixture(scope="module")
def grasp(controller_functions, grasp_q):
    f = controller_functions
    assert np.all(grasp_q >= f.q_min) and np.all(grasp_q <= f.q_max)
    return grasp_q


# ---- strategies ---------------------------------------------------------------------------------
def _value(meta, integer: bool):
    lo, hi = meta["lo"], meta["hi"]
    if integer:
        return st.integers(int(lo) + bool(meta["lo_open"]), int(hi))
    lo = lo + TINY if meta["lo_open"] else lo
    return st.floats(lo, min(hi, BIG), allow_nan=False, allow_infinity=False)


@st.composite
def tunable_changes(draw, spec):
    """Spec changes of every run-time parameter, each drawn within its allowed range (the fields
    named by param_layout, so new parameters are drawn too)."""
    meta = {name: (value, m) for name, value, m in spec.numeric_fields()}
    changes = {}
    for block in param_layout(spec).blocks:
        if block.name == "constant_mode":
            changes["internal_force_mode"] = draw(st.sampled_from(["optimized", "constant"]))
            continue
        default, m = meta[block.name]
        integer = isinstance(default, int) and not isinstance(default, bool)
        if isinstance(default, tuple):
            # one value for the whole vector or one per element: both reach the range's ends
            one = draw(st.booleans())
            if one:
                changes[block.name] = (draw(_value(m, integer)),) * len(default)
            else:
                changes[block.name] = tuple(draw(_value(m, integer)) for _ in default)
        else:
            changes[block.name] = draw(_value(m, integer))
    if changes["internal_force_min"] > changes["normal_force_max"]:  # the cross-field rules
        changes["internal_force_min"] = changes["normal_force_max"]
    dt = spec.dt
    changes["B_j"] = tuple(min(b, 0.5 * lam / dt) for lam, b in zip(changes["Lambda_j"], changes["B_j"]))
    return changes


def _params(f, changes) -> np.ndarray:
    spec = dataclasses.replace(f.spec, **changes)
    spec.validate()  # accepted
    return f.p.pack_numeric(param_values(spec))


@st.composite
def sensor_input(draw, f, q0):
    """One tick's u near the grasp: q within the limits, bounded dq, tau and wrenches."""
    n = f.robot.n

    def vec(size, bound):
        return np.array(draw(st.lists(st.floats(-bound, bound), min_size=size, max_size=size)))

    q = np.clip(q0 + vec(n, 0.1), f.q_min, f.q_max)
    dq = vec(n, 0.5)
    tau = vec(n, 1.0) * 0.5 * f.robot.limits.effort
    wrench = (vec(12, 1.0) * np.tile([50.0] * 3 + [5.0] * 3, 2)).reshape(6, 2, order="F")  # [N], [N m]
    return pack_input(f.u, {"q": q, "dq": dq, "tau": tau, "wrench": wrench})


# ---- good ticks ---------------------------------------------------------------------------------
def _check_good_ticks(ref, f, params, inputs):
    ref.params = params
    try:
        x = ref.initial_state()
        for k, u in enumerate(inputs):
            y, x, info = ref.step(u, x)
            ys = f.y.unpack(y)
            bad = [b.name for b in f.y.blocks if not np.all(np.isfinite(ys[b.name]))]
            assert not bad, f"tick {k}: non-finite outputs {bad} (status {info['status']}, {info['qp_status']})"
            assert np.all(np.isfinite(x)), f"tick {k}: non-finite state"
            assert info["status"] in RAN, f"tick {k}: status {info['status']} (a hold)"
            assert np.all(ys["q_cmd"] >= f.q_min) and np.all(ys["q_cmd"] <= f.q_max), f"tick {k}: q_cmd outside"
            if info["qp_status"]["level1"] == QP["SOLVED"]:
                assert info["priority_violation"] < 1e-6, f"tick {k}: priority violation"
    finally:
        ref.params = f.p.pack_numeric(param_values(f.spec))


@SETTINGS
@given(data=st.data())
def test_ticks_near_the_grasp_are_finite_within_limits_and_keep_priority(ref, controller_functions, grasp, data):
    f = controller_functions
    params = _params(f, data.draw(tunable_changes(f.spec), label="params"))
    inputs = data.draw(st.lists(sensor_input(f, grasp), min_size=2, max_size=5), label="inputs")
    _check_good_ticks(ref, f, params, inputs)


def _grasp_input(f, q):
    n = f.robot.n
    return pack_input(f.u, {"q": q, "dq": np.zeros(n), "tau": np.zeros(n), "wrench": np.zeros((6, 2))})


def _unbounded_tunables():
    spec = controller_spec()
    meta = {name: m for name, _, m in spec.numeric_fields()}
    return [b.name for b in param_layout(spec).blocks if b.name in meta and math.isinf(meta[b.name]["hi"])]


@pytest.mark.parametrize("name", _unbounded_tunables())
def test_an_infinite_parameter_is_rejected_by_the_spec_and_at_run_time(ref, controller_functions, grasp, name):
    """An unbounded range still needs a finite value: coulomb_friction = inf made tau_ext_hat NaN
    (inf * tanh(0)) before the spec refused it."""
    from codegen.control.spec import SpecError

    f = controller_functions
    default = getattr(f.spec, name)
    value = (math.inf,) * len(default) if isinstance(default, tuple) else math.inf
    with pytest.raises(SpecError, match=rf"^{name}(\[0\])?: inf is not a number, or not finite"):
        dataclasses.replace(f.spec, **{name: value}).validate()
    params = f.p.pack_numeric(param_values(f.spec))
    params[f.p.offset(name)] = math.inf  # set at run time, past the spec
    ref.params = params
    try:
        _, _, info = ref.step(_grasp_input(f, grasp), ref.initial_state())
    finally:
        ref.params = f.p.pack_numeric(param_values(f.spec))
    assert info["status"] == STATUS["PARAM_OUT_OF_RANGE"] and info["bad_param"] == f.p.offset(name)


def test_an_unstable_joint_admittance_is_rejected_by_the_spec_and_at_run_time(ref, controller_functions, grasp):
    """Lambda_j[13] = 1e-200 made v_j[13] -2.7e193 after one tick, then inf and NaN (dt B_j /
    Lambda_j >= 2: the explicit update (14) diverges). The spec names B_j; at run time the tick
    holds naming it."""
    from codegen.control.spec import SpecError

    f = controller_functions
    n = f.robot.n
    with pytest.raises(SpecError, match=rf"^B_j\[{n - 1}\]: dt B_j / Lambda_j = .* must be below 2"):
        dataclasses.replace(f.spec, Lambda_j=(0.3,) * (n - 1) + (1e-200,)).validate()
    params = f.p.pack_numeric(param_values(f.spec))
    params[f.p.offset("Lambda_j") + n - 1] = 1e-200
    ref.params = params
    try:
        _, _, info = ref.step(_grasp_input(f, grasp), ref.initial_state())
    finally:
        ref.params = f.p.pack_numeric(param_values(f.spec))
    assert info["status"] == STATUS["PARAM_OUT_OF_RANGE"] and info["bad_param"] == f.p.offset("B_j") + n - 1
    _check_good_ticks(ref, f, _params(f, {"Lambda_j": (0.3,) * (n - 1) + (0.01,)}), [_grasp_input(f, grasp)] * 3)


# ---- bad ticks ----------------------------------------------------------------------------------
@st.composite
def bad_elements(draw, f, lo, hi):
    """{index of u: bad value}: NaN, +-inf, or a finite value outside the plausible range."""
    out = {}
    for _ in range(draw(st.integers(1, 3))):
        k = draw(st.integers(0, f.u.size - 1))
        kind = draw(st.sampled_from(["nan", "inf", "-inf", "below", "above"]))
        if kind in ("nan", "inf", "-inf"):
            out[k] = float(kind)
        else:
            step = draw(st.floats(1e-3, 1e3)) * max(1.0, abs(hi[k] if kind == "above" else lo[k]))
            out[k] = hi[k] + step if kind == "above" else lo[k] - step
    return out


@SETTINGS
@given(data=st.data())
def test_bad_sensor_value_holds_and_names_the_element(ref, controller_functions, grasp, data):
    f = controller_functions
    lo, hi = input_bounds(f.u, f.q_min, f.q_max, f.v_max, f.robot.limits.effort)
    good = data.draw(st.lists(sensor_input(f, grasp), min_size=0, max_size=2), label="good ticks first")
    u_bad = data.draw(sensor_input(f, grasp), label="bad tick")
    bad = data.draw(bad_elements(f, lo, hi), label="bad elements")
    for k, v in bad.items():
        u_bad[k] = v

    x = ref.initial_state()
    for u in good:
        y, x, _ = ref.step(u, x)
    y2, x2, info = ref.step(u_bad, x)

    not_finite = sorted(k for k, v in bad.items() if not math.isfinite(v))
    if not_finite:
        want_status, want_index = STATUS["INPUT_NOT_FINITE"], not_finite[0]
    else:
        want_status, want_index = STATUS["INPUT_OUT_OF_RANGE"], min(bad)
    assert info["status"] == want_status
    assert info["input_check"] == (1 if not_finite else 2, want_index)
    assert all(s == QP["SKIPPED"] for s in info["qp_status"].values())
    ys = f.y.unpack(y2)
    if good:
        assert np.array_equal(ys["q_cmd"], f.y.unpack(y)["q_cmd"])  # the last command, held
    else:  # before the first good tick: the measured q where finite, else mid-range; clamped
        q = f.u.unpack(u_bad)["q"]
        held = np.clip(np.where(np.isfinite(q), q, (f.q_min + f.q_max) / 2), f.q_min, f.q_max)
        assert np.array_equal(ys["q_cmd"], held)
    assert np.all(np.isfinite(ys["q_cmd"])) and np.all(ys["q_cmd"] >= f.q_min) and np.all(ys["q_cmd"] <= f.q_max)
    assert np.all(ys["dq_cmd"] == 0)
    assert np.array_equal(x2, x)  # nothing integrates on a bad tick
