"""sim/cli.py: python -m sim list / run, errors that name the allowed values, JSON output."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sim import cli, experiment, metrics, scenarios

ROOT = Path(__file__).resolve().parent.parent


def test_list(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    for name in scenarios.SCENARIOS:
        assert name in out
    assert "hold" in out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "nope"], ["nope", "constant-12n", "optimized", "push-box", "push-arm", "push-both", "joint-limit"]),
        (["run", "optimized", "--controller", "matlab"], ["matlab", "hold"]),
        (["run", "optimized", "--speed", "3"], ["unrecognized arguments", "--speed"]),
        (["run", "optimized", "--duration", "-1"], ["--duration", "> 0"]),
        (["run", "optimized", "--plot", "x.pdf"], ["--plot", ".png"]),
        (["fly"], ["fly", "list", "run"]),
    ],
)
def test_errors_name_the_allowed_values(capsys, argv, words):
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err, (w, err)


def test_run_writes_json_and_plot(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim",
            "run",
            "push-arm",
            "--controller",
            "hold",
            "--duration",
            "2.2",
            "--json",
            str(tmp_path / "m.json"),
            "--plot",
            str(tmp_path / "p.png"),
            "--seed",
            "4",
            "--noise",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "box slip" in out.stdout and "100%" in out.stderr  # summary on stdout, progress bar on stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert set(m) == set(metrics.KEYS) | set(experiment.RECORD_KEYS)
    assert m["variant"]["noise"] == "typical" and m["variant"]["seed"] == 4
    assert m["scenario"] == "push-arm" and m["controller"] == "hold" and m["seed"] == 4 and m["noise"] is True
    assert m["duration_s"] == pytest.approx(2.2)
    assert m["box_disp_arm_push_mm"] is not None and m["tau_l_applied_peak_nm"] > 1.0
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_the_c_backend_without_a_library_says_make_lib_before_any_export(monkeypatch, capsys, tmp_path):
    """`--controller c` before `make lib`: an error naming `make lib`, not the robot layer's
    export (1 min 44 s on a fresh machine) and then a traceback."""
    from sim import ctl_library, paper_controller

    defaults = (tmp_path / "libctl.so", ctl_library.DEFAULT_GENERATED)
    monkeypatch.setattr(ctl_library.CtlLibrary.__init__, "__defaults__", defaults)
    monkeypatch.setattr(paper_controller, "load", lambda *a: pytest.fail("the robot layer was exported first"))
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "optimized", "--controller", "c", "--duration", "0.01"])
    assert e.value.code == 2
    assert f"{tmp_path / 'libctl.so'} not found: run `make lib` first" in capsys.readouterr().err


def test_the_system_python_is_told_to_use_the_venv():
    python = Path("/usr/bin/python3")
    if not python.exists() or subprocess.run([str(python), "-c", "import numpy"], capture_output=True).returncode == 0:
        pytest.skip("no system Python without numpy here")
    r = subprocess.run([str(python), "-m", "sim", "list"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and ".venv/bin/python -m sim" in r.stderr and "make" in r.stderr, r.stderr
