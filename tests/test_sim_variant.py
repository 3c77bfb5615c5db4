"""sim/variant.py and the CLI's variant options: what each changes in the world and the controller,
and the errors that name the field and its range."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim import cli, scenarios
from sim.paper_controller import spec_for
from sim.robot import active
from sim.sensors import NOISE_SETS, TYPICAL_NOISE
from sim.variant import Variant, VariantError, pad_pairs, parse_params

ROOT = Path(__file__).resolve().parent.parent


def test_true_friction_and_box_mass_are_set_in_the_scene():
    m = mujoco.MjModel.from_xml_path(str(active().scene()))
    pairs = pad_pairs(m)
    assert len(pairs) == 8 and np.allclose(m.pair_friction[pairs, :2], 0.2)
    box = m.body("object").id
    inertia = m.body_inertia[box].copy()
    Variant(mu=0.33, box_mass=1.0).apply_to_model(m)
    assert np.allclose(m.pair_friction[pairs, :2], 0.33) and np.allclose(m.pair_friction[pairs, 2:], 0.0)
    assert m.body_mass[box] == 1.0 and np.allclose(m.body_inertia[box], inertia * 2.5)
    assert m.body_subtreemass[box] == pytest.approx(1.0)  # what the hand-over fades out


def test_pushes_are_scaled_and_redirected_by_kind():
    s = scenarios.get("push-both")
    v = Variant(push_scale=1.5, push_direction=(0.0, 3.0, 4.0), arm_push_scale=2.0)
    out = scenarios.with_variant(s, v).schedule.pushes
    for before, after in zip(s.schedule.pushes, out):
        if before.kind == "arm":
            assert np.allclose(after.wrench, 2.0 * np.asarray(before.wrench))
        else:
            f = np.asarray(after.wrench[:3])
            assert np.linalg.norm(f) == pytest.approx(1.5 * np.linalg.norm(before.wrench[:3]))
            assert np.allclose(f / np.linalg.norm(f), [0.0, 0.6, 0.8])
        assert after.pulse == before.pulse and after.body == before.body


def test_params_reach_the_controller_spec_checked_against_its_ranges():
    s = scenarios.get("joint-limit")
    params = parse_params(["mu=0.18", "K_a=500", "K_j=3"], spec_for(s))
    spec = spec_for(scenarios.with_variant(s, Variant(params=params)))
    assert spec.mu == 0.18 and spec.K_a == (500.0,) * 6 and spec.K_j == (3.0,) * 14
    with pytest.raises(VariantError, match=r"mu: 5.0 is outside the allowed range \(0, 2\]"):
        parse_params(["mu=5"], spec_for(s))
    with pytest.raises(VariantError, match="cone_faces: is fixed at generation"):
        parse_params(["cone_faces=6"], spec_for(s))
    with pytest.raises(VariantError, match="gain_of_doom: is not a parameter; tunable: K_a"):
        parse_params(["gain_of_doom=1"], spec_for(s))
    with pytest.raises(VariantError, match="K_r: 3 values, expected 1 or 6"):
        parse_params(["K_r=1,2,3"], spec_for(s))
    assert parse_params(["weight_feedforward=0"], spec_for(s)) == (("weight_feedforward", 0),)  # a switch
    with pytest.raises(VariantError, match="weight_feedforward='0.5': an integer is expected"):
        parse_params(["weight_feedforward=0.5"], spec_for(s))
    with pytest.raises(VariantError, match=r"weight_feedforward: 2 is outside the allowed range \[0, 1\]"):
        parse_params(["weight_feedforward=2"], spec_for(s))


@pytest.mark.parametrize(
    "fields, words",
    [
        ({"mu": 0.0}, ["mu", "(0.0, 2.0]"]),
        ({"box_mass": -1}, ["box_mass", "[0.01, 20.0] kg"]),
        ({"push_scale": float("nan")}, ["push_scale", "[0.0, 100.0]"]),
        ({"push_direction": (0, 0, 0)}, ["push_direction", "not all zero"]),
        ({"noise": "loud"}, ["noise", "loud", "typical-3x"]),
        ({"latency_ms": 2.5}, ["latency_ms", "whole number", "[0, 100]"]),
    ],
)
def test_bad_variants_name_the_field_and_range(fields, words):
    with pytest.raises(VariantError) as e:
        Variant(**fields)
    for w in words:
        assert w in str(e.value)


def test_round_trip_and_unknown_fields():
    v = Variant(mu=0.3, push_direction=(1.0, 0.0, 0.0), params=(("K_j", (2.0,) * 14), ("mu", 0.2)), seed=4)
    assert Variant.from_dict(json.loads(json.dumps(v.to_dict()))) == v
    with pytest.raises(VariantError, match="unknown variant field.*friction"):
        Variant.from_dict({"friction": 0.3})


def test_noise_sets():
    assert NOISE_SETS["typical"] is TYPICAL_NOISE
    x3 = NOISE_SETS["typical-3x"]
    assert x3.force_std == pytest.approx(3 * TYPICAL_NOISE.force_std) and x3.q_resolution == TYPICAL_NOISE.q_resolution


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--mu", "-0.1"], ["mu", "(0.0, 2.0]"]),
        (["--push-direction", "1,0"], ["push_direction"]),
        (["--set", "mu=9"], ["mu", "(0, 2]"]),
        (["--set", "mu"], ["NAME=VALUE"]),
        (["--noise", "loud"], ["--noise", "typical-3x"]),
        (["--latency-ms", "1.5"], ["--latency-ms", "invalid int"]),
    ],
)
def test_cli_variant_errors(capsys, argv, words):
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "optimized", "--controller", "hold", *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err


def test_latency_delays_the_commands_by_whole_ticks():
    from sim import controllers, runner

    s = scenarios.get("optimized")
    logs = {}
    for lat in (0, 3):
        ctl = controllers.make("hold", s)
        logs[lat] = runner.run(s, ctl, 0.05, variant=Variant(latency_ms=lat))
    a, b = logs[0], logs[3]
    assert np.array_equal(a.q_servo, a.q_cmd)  # no latency: this tick's command
    assert np.array_equal(b.q_servo[3:], b.q_cmd[:-3])  # the servos get each command 3 ticks late
    assert np.allclose(b.q_servo[:3], b.q[0], atol=1e-4)  # before that they hold the start pose
    assert b.latency_ms == 3


def test_cli_records_the_variant_and_spec_hash(tmp_path):
    out = tmp_path / "v.json"
    cmd = [sys.executable, "-m", "sim", "run", "push-box", "--controller", "hold", "--duration", "0.3",
           "--mu", "0.3", "--box-mass", "0.6", "--push-scale", "2", "--push-direction", "0,0,-1",
           "--noise", "--seed", "5", "--latency-ms", "2", "--json", str(out)]  # fmt: skip
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=300)
    m = json.loads(out.read_text())
    v = m["variant"]
    assert v["mu"] == 0.3 and v["box_mass"] == 0.6 and v["push_scale"] == 2.0 and v["latency_ms"] == 2
    assert v["push_direction"] == [0.0, 0.0, -1.0] and v["noise"] == "typical" and v["seed"] == 5
    assert m["seed"] == 5 and m["noise"] is True
    assert "spec_hash" in m  # the hold baseline has no generated build: null
