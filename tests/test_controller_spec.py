"""The controller spec: a bad value stops with its field and allowed range; the hash is stable."""

from __future__ import annotations

import math

import pytest

from codegen.control.signals import param_layout, param_values
from codegen.control.spec import SpecError
from models.walkerx.controller import constant_12n_spec, controller_spec


@pytest.mark.parametrize(
    "change, message",
    [
        ({"mu": 0.0}, r"^mu: 0.0 is outside the allowed range \(0, 2\] \[1\]"),
        ({"mu": math.nan}, r"^mu: nan is not a number"),
        ({"dt": 0.05}, r"^dt: 0.05 is outside the allowed range \(0, 0.01\] \[s\]"),
        ({"K_a": (1.0, 2.0)}, r"^K_a: 2 values, expected 6"),
        ({"B_a": (1.0, 1.0, -1.0, 1.0, 1.0, 1.0)}, r"^B_a\[2\]: -1.0 is outside the allowed range \(0, inf\]"),
        ({"K_obs": (50.0,) * 13}, r"^K_obs: 13 values, expected 14"),
        ({"lam": 2.0}, r"^lam: 2.0 is outside the allowed range \[0, 1\] \[m\]"),
        ({"internal_force_mode": "maximal"}, r"^internal_force_mode: 'maximal', allowed 'optimized' or 'constant'"),
        ({"internal_force_min": 90.0}, r"^internal_force_min: 90.0 exceeds normal_force_max 80.0"),
        (
            {"object_rotation_in_left": ((1, 0, 0), (0, 1, 0), (0, 0, 2))},
            r"^object_rotation_in_left: must be a 3x3 rotation",
        ),
        ({"name": "walker x"}, r"^name: 'walker x' must be a C identifier"),
        ({"cone_faces": 3}, r"^cone_faces: 3 is outside the allowed range \[4, 32\]"),
        ({"qp_solver": "qpoases"}, r"^qp_solver: 'qpoases', allowed 'exact-then-osqp' or 'osqp'$"),
        ({"instances": 0}, r"^instances: 0 is outside the allowed range \[1, 64\] \[1\]"),
        ({"instances": 65}, r"^instances: 65 is outside the allowed range \[1, 64\] \[1\]"),
        ({"instances": 2.0}, r"^instances: 2.0 is not an integer; allowed \[1, 64\] \[1\]"),
    ],
)
def test_bad_field_is_named_with_its_range(change, message):
    with pytest.raises(SpecError, match=message):
        controller_spec(**change)


def test_hash_is_stable_and_tracks_changes():
    a, b = controller_spec(), controller_spec()
    assert a.hash() == b.hash() and len(a.hash()) == 64
    assert controller_spec(k_p=0.6).hash() != a.hash()
    assert constant_12n_spec().hash() != a.hash()


def test_params_cover_every_tunable_field():
    spec = constant_12n_spec()
    layout, values = param_layout(spec), param_values(spec)
    tunable = {name for name, _, meta in spec.numeric_fields() if meta["tunable"]}
    assert tunable == {b.name for b in layout.blocks} - {"constant_mode"}
    assert values["constant_mode"] == 1.0 and values["constant_internal_force"] == 12.0
    assert layout.pack_numeric(values).shape == (layout.size,)


def test_per_joint_defaults_fit_the_robot_and_arms_of_6_or_7_joints_only():
    """K_obs, Lambda_j, B_j, K_j default to one value per joint of the spec's robot (plain tuples:
    WalkerX's hash is what it was); arms of other lengths than 6 or 7 are refused."""
    import dataclasses

    spec = controller_spec()
    for name in ("K_obs", "Lambda_j", "B_j", "K_j"):
        assert type(getattr(spec, name)) is tuple and len(getattr(spec, name)) == 14
    short = dataclasses.replace(
        spec.robot, left_joints=spec.robot.left_joints[:5], right_joints=spec.robot.right_joints[:5], armature=()
    )
    short.validate()  # a valid robot spec: the contact frames are carried by the (locked) wrists
    with pytest.raises(SpecError, match=r"^robot.left_joints: 5 joints; the controller takes arms of 6 or 7 joints"):
        controller_spec(robot=short, viscous_friction=(0.0,) * 10, coulomb_friction=(0.0,) * 10)
