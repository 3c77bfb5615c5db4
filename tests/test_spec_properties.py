"""Property-based tests of spec validation (hypothesis, derandomized).

Driven by the spec's own field metadata (ControllerSpec.numeric_fields(): unit, lo, hi, lo_open),
so a new field is covered without touching this file:
- a value outside a field's allowed range (NaN, inf, a non-number, a wrong length) is rejected
  with a message that names the field (and, for a value, the range and unit);
- values inside every range are accepted;
- an accepted spec (structural fields varied too: cone faces, so QP sizes, dt, margins, mode,
  object rotations, name) generates C that builds, loads and steps to a finite command within
  the joint limits.
RobotSpec has no range table: its fields are checked where a bad value is well defined.
The tests at the end pin the bugs these properties found (all fixed in validate()).
"""

from __future__ import annotations

import dataclasses
import json
import math
import string
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from codegen.control.spec import SpecError
from codegen.control.status import STATUS
from codegen.emit.generate import generate
from codegen.robot.spec import RobotSpecError
from models.walkerx.controller import controller_spec

ROOT = Path(__file__).resolve().parents[1]
OSQP = ROOT / "build" / "osqp"

SETTINGS = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=30,
    suppress_health_check=[HealthCheck.too_slow],
)

DEFAULT = controller_spec()
FIELDS = {name: (value, meta) for name, value, meta in DEFAULT.numeric_fields()}
VECTORS = [name for name, (value, _) in FIELDS.items() if isinstance(value, tuple)]
SCALARS = [name for name, (value, _) in FIELDS.items() if not isinstance(value, tuple)]
# Statuses of a tick that ran (possibly with a QP fallback), not one that held on bad data.
RAN = {STATUS[k] for k in ("OK", "FRICTION_QP_FAILED", "FRICTION_QP_INFEASIBLE", "LEVEL2_FAILED", "LEVEL1_FAILED")}


def _integer(name: str) -> bool:
    value = FIELDS[name][0]
    return isinstance(value, int) and not isinstance(value, bool)


def _range_text(meta) -> str:
    return f"{'(' if meta['lo_open'] else '['}{meta['lo']}, {meta['hi']}]"


def _spec(**changes):
    return dataclasses.replace(DEFAULT, **changes)


def _rejected(spec, error=SpecError) -> str:
    with pytest.raises(error) as exc:
        spec.validate()
    return str(exc.value)


# ---- strategies ---------------------------------------------------------------------------------
def inside(name: str):
    """A finite value inside the field's allowed range (an inf upper end means unbounded)."""
    meta = FIELDS[name][1]
    lo, hi, lo_open = meta["lo"], meta["hi"], meta["lo_open"]
    if _integer(name):
        return st.integers(int(lo) + lo_open, int(hi))
    return st.floats(lo, hi, exclude_min=lo_open, allow_nan=False, allow_infinity=False)


def outside(name: str):
    """A number outside the field's allowed range: below lo (or lo itself if open), above hi, NaN,
    -inf, +inf."""
    meta = FIELDS[name][1]
    lo, hi, lo_open = meta["lo"], meta["hi"], meta["lo_open"]

    def bad(v):
        return v < lo or v > hi or (lo_open and v == lo)

    options = [
        st.just(math.nan),
        st.just(-math.inf),
        st.just(math.inf),
        st.floats(max_value=lo, allow_nan=False).filter(bad),
    ]
    if math.isfinite(hi):
        options.append(st.floats(min_value=hi, allow_nan=False).filter(bad))  # includes +inf
    if _integer(name):
        options.append(st.integers(max_value=int(lo)).filter(bad))
        options.append(st.integers(min_value=int(hi) + 1))
    return st.one_of(options)


NOT_NUMBERS = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=5),
    st.binary(max_size=3),
    st.complex_numbers(allow_nan=False, min_magnitude=1e-3),
    st.lists(st.floats(0, 1), min_size=1, max_size=3),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
)


@st.composite
def rotations(draw):
    q = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    assume(np.linalg.norm(q) > 0.1)
    w, x, y, z = q / np.linalg.norm(q)
    R = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return tuple(tuple(float(v) for v in row) for row in R)


# Names CasADi's code generator takes (no leading, trailing or double underscore, ASCII), which
# is what validate() accepts (test_a_name_with_single_inner_underscores_generates below).
GOOD_NAMES = st.from_regex(r"\A[A-Za-z][A-Za-z0-9]{0,7}(_[A-Za-z0-9]{1,4}){0,2}\Z")


def _with_cross_rule(changes: dict) -> dict:
    """The cross-field rules: internal_force_min <= normal_force_max, and dt B_j / Lambda_j < 2
    (the discrete joint admittance (14) is stable)."""
    dt = changes.get("dt", DEFAULT.dt)
    lam, b = changes.get("Lambda_j", DEFAULT.Lambda_j), changes.get("B_j", DEFAULT.B_j)
    changes["B_j"] = tuple(min(bk, 0.5 * lk / dt) for lk, bk in zip(lam, b))
    if changes.get("internal_force_min", DEFAULT.internal_force_min) > changes.get(
        "normal_force_max", DEFAULT.normal_force_max
    ):
        changes["internal_force_min"] = changes.get("normal_force_max", DEFAULT.normal_force_max)
    return changes


# ---- ControllerSpec: outside a range is rejected, naming the field and the range --------------
@pytest.mark.parametrize("name", list(FIELDS))
@SETTINGS
@given(data=st.data())
def test_value_outside_its_range_is_rejected_naming_field_and_range(name, data):
    default, meta = FIELDS[name]
    v = data.draw(outside(name), label="value")
    if isinstance(default, tuple):
        k = data.draw(st.integers(0, len(default) - 1), label="index")
        value, label = default[:k] + (v,) + default[k + 1 :], f"{name}[{k}]"
    else:
        value, label = v, name
    message = _rejected(_spec(**{name: value}))
    assert message.startswith(f"{label}: "), message
    assert _range_text(meta) in message and f"[{meta['unit']}]" in message, message


@pytest.mark.parametrize("name", list(FIELDS))
@SETTINGS
@given(data=st.data())
def test_non_number_is_rejected_naming_the_field(name, data):
    default, meta = FIELDS[name]
    v = data.draw(NOT_NUMBERS, label="value")
    if isinstance(default, tuple):
        k = data.draw(st.integers(0, len(default) - 1), label="index")
        value, label = default[:k] + (v,) + default[k + 1 :], f"{name}[{k}]"
    else:
        value, label = v, name
    message = _rejected(_spec(**{name: value}))
    assert message.startswith(f"{label}: ") and "not a number" in message, message
    assert _range_text(meta) in message, message


@pytest.mark.parametrize("name", VECTORS)
@SETTINGS
@given(data=st.data())
def test_vector_of_wrong_length_is_rejected_naming_the_field(name, data):
    default = FIELDS[name][0]
    length = data.draw(st.integers(0, 3 * len(default)).filter(lambda m: m != len(default)), label="length")
    value = tuple(default[k % len(default)] for k in range(length))
    message = _rejected(_spec(**{name: value}))
    assert message.startswith(f"{name}: {length} values, expected {len(default)}"), message


# ---- ControllerSpec: inside every range is accepted -----------------------------------------
@st.composite
def accepted_changes(draw):
    changes = {}
    for name, (default, _) in FIELDS.items():
        if isinstance(default, tuple):
            changes[name] = tuple(draw(st.lists(inside(name), min_size=len(default), max_size=len(default))))
        else:
            changes[name] = draw(inside(name))
    changes["internal_force_mode"] = draw(st.sampled_from(["optimized", "constant"]))
    changes["object_rotation_in_left"] = draw(rotations())
    changes["object_rotation_in_right"] = draw(rotations())
    changes["name"] = draw(GOOD_NAMES)
    return _with_cross_rule(changes)


@settings(SETTINGS, max_examples=150)
@given(changes=accepted_changes())
def test_values_inside_every_range_are_accepted(changes):
    _spec(**changes).validate()


@SETTINGS
@given(normal=inside("normal_force_max"), excess=st.floats(1e-6, 1e4))
def test_internal_force_min_above_normal_force_max_is_rejected(normal, excess):
    low = normal + excess * max(1.0, normal)
    assume(low <= FIELDS["internal_force_min"][1]["hi"])
    message = _rejected(_spec(normal_force_max=normal, internal_force_min=low))
    assert message.startswith("internal_force_min: ") and "normal_force_max" in message, message


@SETTINGS
@given(
    side=st.sampled_from(["object_rotation_in_left", "object_rotation_in_right"]),
    R=rotations(),
    how=st.sampled_from(["scale", "reflect", "shape", "rows"]),
    scale=st.one_of(st.floats(0.0, 0.999), st.floats(1.001, 1e3)),
)
def test_not_a_rotation_is_rejected_naming_the_field(side, R, how, scale):
    M = np.array(R)
    if how == "scale":
        M = M * scale
    elif how == "reflect":
        M = M * np.array([[-1.0], [1.0], [1.0]])
    bad = {"scale": M, "reflect": M, "shape": M[:2], "rows": np.vstack([M, M[:1]])}[how]
    message = _rejected(_spec(**{side: tuple(map(tuple, bad.tolist()))}))
    assert message.startswith(f"{side}: must be a 3x3 rotation"), message


@SETTINGS
@given(name=st.text(max_size=12).filter(lambda s: not s.isidentifier()))
def test_name_that_is_not_an_identifier_is_rejected(name):
    assert _rejected(_spec(name=name)).startswith("name: ")


@SETTINGS
@given(mode=st.text(max_size=12).filter(lambda s: s not in ("optimized", "constant")))
def test_unknown_internal_force_mode_is_rejected(mode):
    assert _rejected(_spec(internal_force_mode=mode)).startswith("internal_force_mode: ")


# ---- RobotSpec ----------------------------------------------------------------------------------
ROBOT = DEFAULT.robot
_NAME_CHARS = string.ascii_letters + string.digits + "_-."


def _model_names():
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(ROBOT.urdf))
    return set(model.names) | {f.name for f in model.frames}


MODEL_NAMES = _model_names()
UNKNOWN = st.text(_NAME_CHARS, min_size=1, max_size=12).filter(lambda s: s not in MODEL_NAMES)


def _robot_rejected(robot, field: str) -> None:
    """Both RobotSpec.validate() and ControllerSpec.validate() stop, naming the field."""
    for spec in (robot, _spec(robot=robot)):
        message = _rejected(spec, RobotSpecError)
        assert message.startswith(field), message


@SETTINGS
@given(data=st.data())
def test_robot_armature_outside_its_range_is_rejected(data):
    n = len(ROBOT.joints)
    k = data.draw(st.integers(0, n - 1), label="index")
    v = data.draw(st.one_of(st.just(math.nan), st.floats(max_value=0.0, exclude_max=True)), label="value")
    assume(not v >= 0.0)  # -0.0 is 0
    _robot_rejected(
        dataclasses.replace(ROBOT, armature=ROBOT.armature[:k] + (v,) + ROBOT.armature[k + 1 :]), f"armature[{k}]: "
    )


@SETTINGS
@given(length=st.integers(1, 40).filter(lambda m: m != len(ROBOT.joints)))
def test_robot_armature_of_wrong_length_is_rejected(length):
    _robot_rejected(dataclasses.replace(ROBOT, armature=(0.01,) * length), "armature: ")


@SETTINGS
@given(side=st.sampled_from(["left", "right"]), data=st.data())
def test_robot_unknown_or_misordered_joint_is_rejected(side, data):
    chain = getattr(ROBOT, f"{side}_joints")
    if data.draw(st.booleans(), label="unknown name"):
        k = data.draw(st.integers(0, len(chain) - 1), label="index")
        bad = chain[:k] + (data.draw(UNKNOWN, label="name"),) + chain[k + 1 :]
    else:
        bad = tuple(data.draw(st.permutations(chain), label="order"))
        assume(bad != chain)
    _robot_rejected(dataclasses.replace(ROBOT, **{f"{side}_joints": bad}), f"{side}_joints: ")


@SETTINGS
@given(side=st.sampled_from(["left", "right"]), length=st.integers(1, 6))
def test_robot_chains_of_unequal_length_are_rejected(side, length):
    chain = getattr(ROBOT, f"{side}_joints")[:length]
    message = _rejected(dataclasses.replace(ROBOT, **{f"{side}_joints": chain}), RobotSpecError)
    assert message.startswith("right_joints: chain length"), message


@SETTINGS
@given(side=st.sampled_from(["left", "right"]), frame=st.one_of(UNKNOWN, st.just("other side")))
def test_robot_unknown_or_foreign_contact_frame_is_rejected(side, frame):
    other = "right" if side == "left" else "left"
    if frame == "other side":
        frame = getattr(ROBOT, f"{other}_contact")
    _robot_rejected(dataclasses.replace(ROBOT, **{f"{side}_contact": frame}), f"{side}_contact: ")


@SETTINGS
@given(k=st.integers(0, 1), frame=UNKNOWN)
def test_robot_unknown_ft_frame_is_rejected(k, frame):
    ft = list(ROBOT.ft_frames)
    ft[k] = frame
    _robot_rejected(dataclasses.replace(ROBOT, ft_frames=tuple(ft)), "ft_frames: ")


@settings(SETTINGS, max_examples=10)
@given(path=st.text(_NAME_CHARS, min_size=1, max_size=12), garbage=st.booleans())
def test_robot_missing_or_unparsable_urdf_is_rejected(path, garbage):
    with tempfile.TemporaryDirectory() as tmp:
        urdf = Path(tmp) / path
        if garbage:
            assume(path not in (".", ".."))
            urdf.write_text("<robot name='x'><link name=")
        _robot_rejected(dataclasses.replace(ROBOT, urdf=urdf), "urdf: ")


# ---- any accepted spec generates C that builds and steps ---------------------------------------
_STEP = r"""
import ctypes, json, sys
from pathlib import Path
import numpy as np
from sim.ctl_library import CtlLibrary
lib = CtlLibrary(Path(sys.argv[1]), Path(sys.argv[2]))
q = np.array(json.loads(sys.argv[3]))
n = lib.n
ctl = lib.controller()
ticks = [ctl.step(q, np.zeros(n), np.zeros(n), np.zeros((2, 6)), t=1e-3 * k) for k in range(3)]
limits = [list(lib.symbol(ctypes.c_double * n, s)) for s in ("ctl_q_min", "ctl_q_max")]
print(json.dumps({
    "n": n, "limits": limits, "manifest_n": lib.manifest["dimensions"]["n"],
    "ticks": [{"q_cmd": [float(v) for v in t["q_cmd"]], "status": t["status"],
               "y_finite": bool(np.all(np.isfinite(t["y"])))} for t in ticks],
}))
ctl.close()
"""

BUILD_FIELDS = ("mu", "k_p", "K_a", "Lambda_j", "B_j", "normal_force_max", "constant_internal_force")


@st.composite
def buildable_changes(draw):
    """Structural fields (QP sizes, sample time, margins, mode, rotations, name) and a few
    parameter defaults, all accepted."""
    changes = {
        "name": draw(GOOD_NAMES),
        "cone_faces": draw(inside("cone_faces")),
        "internal_force_mode": draw(st.sampled_from(["optimized", "constant"])),
        "dt": draw(st.floats(1e-4, FIELDS["dt"][1]["hi"])),
        "position_margin": draw(inside("position_margin")),
        "object_rotation_in_left": draw(rotations()),
        "object_rotation_in_right": draw(rotations()),
    }
    for name in BUILD_FIELDS:
        meta = FIELDS[name][1]
        lo = meta["lo"] + (1e-3 if meta["lo_open"] else 0.0)
        value = st.floats(lo, min(meta["hi"], 1e4))
        default = FIELDS[name][0]
        changes[name] = (draw(value),) * len(default) if isinstance(default, tuple) else draw(value)
    return _with_cross_rule(changes)


def _build_and_step(spec, grasp_q) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        gen, out = Path(tmp) / spec.name, Path(tmp) / "out"
        generate(spec, gen)
        proc = subprocess.run(
            ["make", "-C", str(ROOT / "runtime_c"), "-j2", f"GEN={gen}", f"OSQP={OSQP}", f"OUT={out}",
             str(out / "libctl.so")],
            capture_output=True, text=True,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        # A subprocess: each example's library stays out of the test process (drawn specs may
        # share a name, and so the names of their symbols).
        run = subprocess.run(
            [sys.executable, "-c", _STEP, str(out / "libctl.so"), str(gen), json.dumps(list(map(float, grasp_q)))],
            capture_output=True, text=True, cwd=ROOT, timeout=60,
        )  # fmt: skip
        assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
        return json.loads(run.stdout)


@settings(SETTINGS, max_examples=1)  # + the two examples: three generations and builds, ~8-12 s each
@example(changes={"name": "a", "cone_faces": 4, "internal_force_mode": "constant", "dt": 1e-4, "position_margin": 0.5})
@example(changes={"name": "Big_32_x", "cone_faces": 32, "dt": 0.01, "mu": 2.0, "normal_force_max": 1e4})
@given(changes=buildable_changes())
def test_any_accepted_spec_generates_builds_and_steps(grasp_q, changes):
    assert (OSQP / "VERSION").exists(), "OSQP sources missing: run `make lib`"
    spec = _spec(**changes)
    spec.validate()
    result = _build_and_step(spec, grasp_q)
    n = len(spec.robot.joints)
    assert result["n"] == result["manifest_n"] == n
    from codegen.robot.functions import joint_limits

    limits = joint_limits(spec.robot)
    q_min, q_max = limits.lower + spec.position_margin, limits.upper - spec.position_margin
    assert np.allclose(result["limits"][0], q_min) and np.allclose(result["limits"][1], q_max)
    for k, tick in enumerate(result["ticks"]):
        q_cmd = np.array(tick["q_cmd"])
        assert tick["y_finite"] and np.all(np.isfinite(q_cmd)), f"tick {k}: non-finite output"
        assert np.all(q_cmd >= q_min) and np.all(q_cmd <= q_max), f"tick {k}: q_cmd outside the limits"
        assert tick["status"] in RAN, f"tick {k}: status {tick['status']}"


# ---- bugs these properties found, fixed in validate() ------------------------------------------
def _generates(spec, tmp: Path) -> dict:
    """spec validates and generates; returns its manifest."""
    spec.validate()
    generate(spec, tmp / "gen")
    return json.loads((tmp / "gen" / "manifest.json").read_text())


def _all_rejected_naming(changes: dict) -> None:
    """Each change alone is rejected with a SpecError naming its field; lists every one that is not."""
    wrong = {}
    for name, value in changes.items():
        try:
            _spec(**{name: value}).validate()
            wrong[name] = "accepted"
        except SpecError as exc:
            if not str(exc).startswith(name):
                wrong[name] = f"SpecError {exc}"
        except Exception as exc:
            wrong[name] = f"{type(exc).__name__} {exc}"
    assert not wrong, wrong


def test_scalar_field_given_a_tuple_is_rejected():
    n = len(DEFAULT.robot.joints)
    _all_rejected_naming({name: (FIELDS[name][0],) * n for name in SCALARS})


def test_vector_field_given_a_scalar_is_rejected():
    _all_rejected_naming({name: FIELDS[name][0][0] for name in VECTORS})


@pytest.mark.parametrize("faces", [8.0, 8.5])
def test_non_integer_cone_faces_is_rejected(faces):
    assert _rejected(_spec(cone_faces=faces)).startswith(f"cone_faces: {faces} is not an integer")


def test_integer_cone_faces_generates(tmp_path):
    manifest = _generates(_spec(cone_faces=8), tmp_path)
    assert manifest["spec_hash"] == _spec(cone_faces=8).hash()


def test_rotation_with_nan_is_rejected():
    R = ((math.nan, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    assert _rejected(_spec(object_rotation_in_left=R)).startswith("object_rotation_in_left: ")


@pytest.mark.parametrize("field, value", [("object_rotation_in_left", "abc"), ("name", 5)])
def test_wrong_type_is_rejected_naming_the_field(field, value):
    assert _rejected(_spec(**{field: value})).startswith(f"{field}: ")


@pytest.mark.parametrize("name", ["_x", "a_", "a__b", "é"])
def test_name_with_an_outer_or_double_underscore_or_not_ascii_is_rejected(name):
    assert _rejected(_spec(name=name)).startswith(f"name: {name!r} must be a C identifier")


@pytest.mark.parametrize("name", ["a_b", "X_1_y2"])
def test_a_name_with_single_inner_underscores_generates(name, tmp_path):
    assert _generates(_spec(name=name), tmp_path)["robot"] == name
    assert (tmp_path / "gen" / f"{name}_config.h").exists()


@pytest.mark.parametrize("ft_frames", [(), ("left_ft",)])
def test_fewer_than_two_ft_frames_is_rejected(ft_frames):
    spec = _spec(robot=dataclasses.replace(ROBOT, ft_frames=ft_frames))
    assert _rejected(spec, (SpecError, RobotSpecError)).startswith("ft_frames: ")


def test_a_left_and_a_right_ft_frame_generate(tmp_path):
    spec = _spec(robot=dataclasses.replace(ROBOT, ft_frames=("left_ft", "right_ft")))
    # q, dq, tau, 2 wrenches; the operator's request, 2 pre-grasp poses and an offset
    assert _generates(spec, tmp_path)["dimensions"]["nu"] == 3 * len(ROBOT.joints) + 12 + 1 + 12 + 3


@pytest.mark.parametrize("value", [math.inf, True, "a"])
def test_robot_armature_non_finite_or_non_number_is_rejected(value):
    robot = dataclasses.replace(ROBOT, armature=(value,) + ROBOT.armature[1:])
    assert _rejected(robot, RobotSpecError).startswith("armature[0]: ")
