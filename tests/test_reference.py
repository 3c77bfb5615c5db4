"""The reference controller: one tick's sequence, its fallbacks and what it reports."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from codegen.control.reference import ReferenceController
from codegen.control.signals import pack_input, param_values
from codegen.control.stages import build
from codegen.control.status import QP, STATUS
from models.walkerx.controller import constant_12n_spec


@pytest.fixture(scope="module")
def ref(controller_functions):
    """The reference started clamped (start_clamped = 1): these ticks are a clamp's from the first."""
    f = controller_functions
    return ReferenceController(f, f.p.pack_numeric(param_values(f.spec) | {"start_clamped": 1}))


def _u(f, q, dq=None, tau=None, wrench=None):
    n = len(q)
    return pack_input(
        f.u,
        {
            "q": q,
            "dq": np.zeros(n) if dq is None else dq,
            "tau": np.zeros(n) if tau is None else tau,
            "wrench": np.zeros((6, 2)) if wrench is None else wrench,
        },
    )


def test_ticks_are_within_limits_and_keep_priority(ref, controller_functions, grasp_q, squeeze_wrench):
    f = controller_functions
    x = ref.initial_state()
    q = grasp_q.copy()
    for k in range(20):
        y, x_new, info = ref.step(_u(f, q, wrench=squeeze_wrench(5.0 + k, 0.4)), x)
        ys, xs = f.y.unpack(y), f.x.unpack(x_new)
        assert info["status"] == STATUS["OK"] and all(s == QP["SOLVED"] for s in info["qp_status"].values())
        assert np.all(ys["q_cmd"] >= f.q_min) and np.all(ys["q_cmd"] <= f.q_max)
        assert info["priority_violation"] < 1e-9
        q_ref_before = f.x.unpack(x)["q_ref"] if k else grasp_q
        assert np.allclose(ys["q_cmd"], q_ref_before + f.spec.dt * ys["dq_cmd"], atol=1e-12)
        assert np.allclose(xs["q_ref"], ys["q_cmd"])
        x = x_new
    # The squeeze target settles on the friction QP's answer, 0.4 kg at mu = 0.15, once its shaping
    # (low-pass, lead, the held peak let down) has passed.
    for _ in range(1500):
        y, x, info = ref.step(_u(f, q, wrench=squeeze_wrench(5.0 + 19, 0.4)), x)
    ys = f.y.unpack(y)
    assert ys["internal_force_target"][0] == pytest.approx(0.4 * 9.81 / (2 * 0.15), rel=1e-3)
    assert ys["internal_force"][0] == pytest.approx(24.0, rel=1e-4)  # contact normal ~ base y (q rounded)


@pytest.mark.parametrize(
    "block, index, value, status",
    [
        ("wrench", 3, np.nan, "INPUT_NOT_FINITE"),
        ("q", 5, 4.0, "INPUT_OUT_OF_RANGE"),
        ("tau", 0, np.inf, "INPUT_NOT_FINITE"),
    ],
)
def test_bad_sensor_value_holds_and_says_which(ref, controller_functions, grasp_q, block, index, value, status):
    f = controller_functions
    x = ref.initial_state()
    y, x, _ = ref.step(_u(f, grasp_q), x)
    held = f.y.unpack(y)["q_cmd"]
    u = _u(f, grasp_q)
    u[f.u.offset(block) + index] = value
    y2, x2, info = ref.step(u, x)
    assert info["status"] == STATUS[status]
    assert info["input_check"][1] == f.u.offset(block) + index  # the offending element
    assert np.array_equal(f.y.unpack(y2)["q_cmd"], held) and np.all(f.y.unpack(y2)["dq_cmd"] == 0)
    assert np.array_equal(x2, x)  # nothing integrates on a bad tick


def test_infeasible_load_squeezes_with_normal_force_max(ref, controller_functions, grasp_q, squeeze_wrench):
    f = controller_functions
    x = ref.initial_state()
    y, x, info = ref.step(_u(f, grasp_q, wrench=squeeze_wrench(20.0, 1.0)), x)
    assert f.y.unpack(y)["internal_force_target"][0] < f.spec.normal_force_max
    before = f.x.unpack(x)["target_f"][0]
    y, x, info = ref.step(_u(f, grasp_q, wrench=squeeze_wrench(20.0, 5.0)), x)  # 5 kg: beyond 2 mu f_max
    assert info["qp_status"]["friction"] == QP["INFEASIBLE"]
    assert info["status"] == STATUS["FRICTION_QP_INFEASIBLE"]  # a warning: the tick ran
    # the shaped target heads for normal_force_max, the most the plates give (its low-pass: one step)
    a = f.spec.dt / f.spec.squeeze_filter_s
    assert f.x.unpack(x)["target_f"][0] == pytest.approx(before + a * (f.spec.normal_force_max - before))


def test_constant_mode_targets_12_newton(walkerx, grasp_q, squeeze_wrench):
    f = build(dataclasses.replace(constant_12n_spec(), start_clamped=1), walkerx)
    ref = ReferenceController(f)
    y, _, info = ref.step(_u(f, grasp_q, wrench=squeeze_wrench(5.0, 1.2)), ref.initial_state())
    assert f.y.unpack(y)["internal_force_target"][0] == 12.0
    assert info["qp_status"]["friction"] == QP["SKIPPED"]
    assert param_values(f.spec)["constant_mode"] == 1.0


def test_rigid_grasp_motion_has_no_relative_twist(ref, controller_functions, walkerx, grasp_q):
    """Joint velocities that move both plates as one rigid body: (6) must give xdot_r = 0."""
    f = controller_functions
    J = np.array(walkerx.J_c(grasp_q))
    p1 = np.array(walkerx.frame["left_contact"](grasp_q)[0]).ravel()
    p2 = np.array(walkerx.frame["right_contact"](grasp_q)[0]).ravel()
    pa = (p1 + p2) / 2
    v, w = np.array([0.01, -0.02, 0.03]), np.array([0.1, 0.05, -0.2])
    twist = np.r_[v + np.cross(w, p1 - pa), w, v + np.cross(w, p2 - pa), w]  # contact origins, base axes
    dq = np.linalg.lstsq(J, twist, rcond=None)[0]
    assert np.abs(J @ dq - twist).max() < 1e-10
    c1 = np.array(f.sense(_u(f, grasp_q, dq=dq), ref.initial_state(), ref.params)[0]).ravel()
    assert np.abs(f.c1.unpack(c1)["xdot_r"]).max() < 1e-10
