"""The top-level Makefile's newcomer-facing behaviour, each on a copy of it in a temporary folder
(fake bench/run.py, .venv, build/): setup refuses a wrong Python and says what to do, bench keeps
the committed bench/results.json unless OUT names it, soak takes MINUTES (and CLOCK), clean keeps the
exporter caches."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FAKE_BENCH = 'import pathlib, sys\npathlib.Path("bench/results.json").write_text("{\\"new\\": 1}\\n")\nsys.exit(RC)\n'


@pytest.fixture
def copy(tmp_path):
    (tmp_path / "runtime_c").mkdir()
    shutil.copyfile(ROOT / "Makefile", tmp_path / "Makefile")
    shutil.copyfile(ROOT / "runtime_c" / "warnings.mk", tmp_path / "runtime_c" / "warnings.mk")
    (tmp_path / "pyproject.toml").write_text("")
    return tmp_path


def _make(folder: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "-s", *args], cwd=folder, capture_output=True, text=True, timeout=60)


def _bench(folder: Path, rc: int, *args: str) -> subprocess.CompletedProcess:
    (folder / "bench").mkdir(exist_ok=True)
    (folder / "bench" / "results.json").write_text('{"committed": 1}\n')
    (folder / "bench" / "run.py").write_text(FAKE_BENCH.replace("RC", str(rc)))
    return _make(folder, "bench", "-o", "setup", "-o", "lib", "PY=python3", *args)


def test_bench_writes_results_and_keeps_the_committed_file(copy):
    r = _bench(copy, 0)
    assert r.returncode == 0 and "bench: wrote results/bench.json" in r.stdout, r.stdout + r.stderr
    assert (copy / "results" / "bench.json").read_text() == '{"new": 1}\n'
    assert (copy / "bench" / "results.json").read_text() == '{"committed": 1}\n'


def test_bench_rewrites_the_committed_file_when_asked(copy):
    assert _bench(copy, 0, "OUT=bench/results.json").returncode == 0
    assert (copy / "bench" / "results.json").read_text() == '{"new": 1}\n'


def test_a_failed_bench_leaves_the_committed_file(copy):
    assert _bench(copy, 3).returncode != 0
    assert (copy / "bench" / "results.json").read_text() == '{"committed": 1}\n'
    assert not (copy / "results" / "bench.json").exists()


def test_soak_takes_minutes_and_runs_on_the_wall_clock_unless_told_lockstep(copy):
    built = ("-o", "setup", "-o", "lib", "-o", "runtime")
    built += ("-o", "build/sim/libplant_loop.so", "-o", "build/sim/librobot_server.so")
    r = _make(copy, "-n", "soak", "MINUTES=0.5", *built)
    assert "-m sim.soak --minutes 0.5 " in r.stdout and "--mode free" in r.stdout, r.stdout + r.stderr
    r = _make(copy, "-n", "soak", "CLOCK=lockstep", *built)
    assert "-m sim.soak --minutes 10 " in r.stdout and "--mode lockstep" in r.stdout, r.stdout + r.stderr


def test_clean_keeps_the_exporter_caches(copy):
    for d in ("exporter", "robot", "walkerx", "fmu"):
        (copy / "build" / d).mkdir(parents=True)
    (copy / "results").mkdir()
    assert _make(copy, "clean").returncode == 0
    assert sorted(p.name for p in (copy / "build").iterdir()) == ["exporter", "robot"]
    assert not (copy / "results").exists()


def test_setup_refuses_a_python_that_is_not_3_11(copy):
    r = _make(copy, "setup", "PYTHON=false")
    assert r.returncode != 0 and "is not Python 3.11" in r.stdout and "PYTHON=python3.11" in r.stdout


def test_setup_says_to_remove_a_venv_of_another_python(copy):
    fake = copy / ".venv" / "bin" / "python"
    fake.parent.mkdir(parents=True)
    fake.write_text("#!/bin/sh\nexit 1\n")  # fails the version check, as a .venv of Python 3.12 does
    fake.chmod(0o755)
    r = _make(copy, "setup", f"PYTHON={shutil.which('python3.11') or ROOT / '.venv/bin/python'}")
    assert r.returncode != 0 and "rm -rf .venv" in r.stdout, r.stdout + r.stderr


def test_the_licence_is_an_spdx_string():
    """The `license = {text = ...}` table made setuptools print ~30 lines of deprecation banners
    on every `make setup`."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert project["project"]["license"] == "BSD-3-Clause"


def test_ci_checks_the_generated_code_before_the_tests():
    lines = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert lines.index("make check-generated") < lines.index("make test")


def test_every_slow_entry_names_a_test():
    """conftest.SLOW (what make test-fast leaves out): a renamed test would silently join the fast set."""
    from conftest import SLOW

    for entry in SLOW:
        module, _, test = entry.partition("::")
        path = ROOT / "tests" / module
        assert path.exists(), entry
        assert not test or f"def {test}(" in path.read_text(), entry
