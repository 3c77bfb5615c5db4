"""The libFuzzer harnesses (runtime_c/fuzz/): a short fixed-seed run of each over the committed
corpus must find nothing, the recorded findings must stay fixed, and a build with a planted
violation (-DFUZZ_SELFTEST) must be caught, so that the smoke run cannot pass vacuously."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FUZZ = ROOT / "runtime_c" / "fuzz"
OUT = ROOT / "build" / "fuzz"
OSQP = ROOT / "build" / "osqp"
RUNS = {"ctl_step": 3000, "packet": 20000}  # fixed-seed mutations after the corpus (about 20 s in all)


@pytest.fixture(scope="module")
def harnesses() -> Path:
    # fail, not skip: the harnesses are part of the suite (make setup installs clang)
    assert shutil.which("clang"), "clang (libFuzzer) not installed: run make setup or install clang"
    assert (OSQP / "VERSION").exists(), "build/osqp missing: run make lib first"
    subprocess.run(["make", "-s", "-C", str(FUZZ), "-j2", "all", "selftest"], check=True, capture_output=True)
    return OUT


def _run(binary: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([str(binary), *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.mark.parametrize("name", sorted(RUNS))
def test_fixed_seed_run_finds_nothing(harnesses, name, tmp_path):
    corpus = FUZZ / "corpus" / name
    assert 0 < len(list(corpus.iterdir())) <= 500
    new = tmp_path / "new"  # new finds go to the first folder: never into the committed corpus
    new.mkdir()
    r = _run(
        harnesses / f"fuzz_{name}",
        "-seed=1",
        f"-runs={RUNS[name]}",
        "-timeout=20",
        f"-artifact_prefix={tmp_path}/",
        str(new),
        str(corpus),
    )
    assert r.returncode == 0, r.stderr[-4000:]
    assert "INVARIANT VIOLATED" not in r.stderr and "ERROR:" not in r.stderr
    assert f"Done {RUNS[name]} runs" in r.stderr  # the mutations ran, not only the corpus


def test_findings_stay_fixed(harnesses):
    """Every recorded reproducer (runtime_c/fuzz/findings/<harness>-*) runs clean on today's code."""
    files = sorted((FUZZ / "findings").glob("*-*"))
    files = [f for f in files if f.suffix != ".md"]
    assert files
    for name in RUNS:
        mine = [str(f) for f in files if f.name.startswith(f"{name}-")]
        if mine:
            r = _run(harnesses / f"fuzz_{name}", *mine)
            assert r.returncode == 0, r.stderr[-4000:]


@pytest.mark.parametrize(
    "name, message",
    [("ctl_step", "outside the joint limits"), ("packet", "accepted a datagram with a bad CRC")],
)
def test_planted_violation_is_caught(harnesses, name, message, tmp_path):
    new = tmp_path / "new"
    new.mkdir()
    r = _run(
        harnesses / f"fuzz_{name}_selftest",
        "-seed=1",
        "-runs=3000",
        f"-artifact_prefix={tmp_path}/",
        str(new),
        str(FUZZ / "corpus" / name),
    )
    assert r.returncode != 0
    assert "FUZZ INVARIANT VIOLATED" in r.stderr and message in r.stderr, r.stderr[-4000:]
    assert list(tmp_path.glob("crash-*")), "libFuzzer saved no reproducer"
