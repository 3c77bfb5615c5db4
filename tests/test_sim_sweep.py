"""sim/sweep.py, sim/workers.py: a campaign of real closed-loop runs with the generated C on worker
processes and on a local Ray; nothing lost when a worker dies, a run raises or runs over, or the
driver is interrupted; --resume runs only the missing runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sim import campaign, sweep
from sim.campaign import Run
from sim.variant import Variant

ROOT = Path(__file__).resolve().parent.parent
LIB = ROOT / "build" / "runtime" / "libctl.so"


@pytest.fixture(autouse=True)
def _built_controller():
    # fail, not skip: `make test` builds the library first, so a missing one is a build defect
    assert LIB.exists(), f"{LIB} missing: run make lib"


# Four short runs of the generated C: one holds, one drops (true mu below the controller's).
SMOKE = """
name = "smoke"
controllers = ["c"]
timeout_s = 300
heatmaps = [["mu", "push_scale"]]
[rules]
box_dropped = "== false"
box_slip_mm = "<= 3"
[[group]]
name = "g"
scenarios = ["push-box"]
duration = 2.6
grid = { mu = [0.2, 0.08], push_scale = [1.0, 2.0] }
"""


def _campaign(tmp_path: Path, text: str = SMOKE, name: str = "smoke") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def _comparable(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in sweep.TIMING_COLUMNS}


def test_smoke_four_runs_table_plots_and_resume(tmp_path):
    c = campaign.load(str(_campaign(tmp_path)))
    out = tmp_path / "out"
    rows, completed = sweep.sweep(c, out, workers=2, progress=False)
    assert completed and len(rows) == 4 and [r["run_id"] for r in rows] == [r.run_id for r in c.runs]
    t = pq.read_table(out / "results.parquet")
    assert t.num_rows == 4
    cols = set(t.column_names)
    for col in ("campaign", "run_id", "mu", "push_scale", "noise", "seed", "box_slip_mm", "box_dropped",
                "pass.box_slip_mm", "pass", "error", "wall_s", "spec_hash", "version.mujoco", "squeeze_mean_n",
                "internal_force_n.settle.measured", "box_push_peak_n"):  # fmt: skip
        assert col in cols, col
    by = {(r["mu"], r["push_scale"]): r for r in t.to_pylist()}
    assert by[(0.2, 1.0)]["pass"] and by[(0.2, 1.0)]["box_push_peak_n"] == 5.0
    assert by[(0.08, 1.0)]["box_dropped"] and not by[(0.08, 1.0)]["pass"]  # mu 0.08 < 0.15: lost
    assert not by[(0.08, 1.0)]["pass.box_dropped"] and by[(0.08, 1.0)]["error"] is None
    assert all(r["spec_hash"] == json.loads((ROOT / "generated/walkerx/manifest.json").read_text())["spec_hash"]
               for r in t.to_pylist())  # fmt: skip
    assert json.loads((out / "campaign.json").read_text())["runs"][0]["run_id"] == "g-0000"
    assert sorted(p.name for p in out.glob("envelope-*.png")) == [
        "envelope-axes.png", "envelope-distributions.png", "envelope-mu-push_scale.png"]  # fmt: skip
    # the same folder again: refused without --resume, nothing to do with it
    with pytest.raises(sweep.SweepError, match="--resume"):
        sweep.sweep(c, out, workers=2, progress=False)
    stamp = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    again, completed = sweep.sweep(c, out, workers=2, resume=True, progress=False)
    assert completed and [_comparable(r) for r in again] == [_comparable(r) for r in rows]
    assert stamp == {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}


def test_a_run_that_raises_is_a_row_with_its_error():
    run = Run("g-0000", "g", "push-box", "c", Variant(), -1.0, ())
    row = sweep.execute(run, "x")
    assert row["error"] == "ValueError: duration must be > 0 s, got -1.0" and row["pass"] is False
    assert row["run_id"] == "g-0000" and row["wall_s"] >= 0


def _start(cmd_args: list[str]) -> subprocess.Popen:
    # Ctrl-C as at a terminal: a shell's background job (a CI runner's) starts with SIGINT
    # ignored, the driver would inherit that and Python then never raises KeyboardInterrupt.
    return subprocess.Popen(
        [sys.executable, "-m", "sim", "sweep", *cmd_args, "--quiet"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip


def _wait_rows(out: Path, n: int, proc: subprocess.Popen, limit: float = 240) -> None:
    t0 = time.monotonic()
    while len(list((out / "runs").glob("*.json"))) < n:
        assert proc.poll() is None, proc.stdout.read()
        assert time.monotonic() - t0 < limit, "no rows in time"
        time.sleep(0.1)


def _workers_of(pid: int) -> list[int]:
    """The spawned worker processes of the driver `pid`."""
    out = []
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        if b"spawn_main" in cmdline:
            out.append(int(child))
    return out


# Five whole push-box runs (about 1-2 s of wall time each): long enough that a worker is always
# in the middle of one when the tests act.
LONG = """
name = "long"
controllers = ["c"]
timeout_s = 120
[[group]]
name = "g"
scenarios = ["push-box"]
grid = { mu = [0.2, 0.3, 0.4, 0.5, 0.6] }
"""
SLOW = """
name = "slow"
controllers = ["c"]
timeout_s = 5
[[group]]
name = "slow"
scenarios = ["push-box"]
duration = 600.0
"""


# Two long runs first (each worker takes one and is busy with it for seconds), then three more.
KILL = """
name = "kill"
controllers = ["c"]
timeout_s = 120
[[group]]
name = "long"
scenarios = ["push-box"]
duration = 60.0
grid = { mu = [0.2, 0.3] }
[[group]]
name = "g"
scenarios = ["push-box"]
grid = { mu = [0.4, 0.5, 0.6] }
"""


def test_a_killed_worker_becomes_an_error_row_and_the_rest_run_on(tmp_path):
    out = tmp_path / "out"
    proc = _start([str(_campaign(tmp_path, KILL, "kill")), "--workers", "2", "--out", str(out)])
    t0 = time.monotonic()
    while len(_workers_of(proc.pid)) < 2:
        assert proc.poll() is None and time.monotonic() - t0 < 120
        time.sleep(0.1)
    time.sleep(2.0)  # both are in their long run now
    victims = _workers_of(proc.pid)
    assert len(victims) == 2 and not list((out / "runs").glob("*.json"))
    os.kill(victims[0], signal.SIGKILL)
    text, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, text
    rows = {r["run_id"]: r for r in pq.read_table(out / "results.parquet").to_pylist()}
    assert len(rows) == 5  # every run has its row
    died = [r for r in rows.values() if r["error"] and "worker died" in r["error"]]
    assert len(died) == 1 and died[0]["pass"] is False
    ok = [r for r in rows.values() if r["error"] is None]
    assert len(ok) == 4 and all(r["box_slip_mm"] is not None for r in ok)


def test_a_run_over_its_time_limit_becomes_an_error_row(tmp_path):
    out = tmp_path / "out"
    proc = _start([str(_campaign(tmp_path, SLOW, "slow")), "--workers", "1", "--out", str(out)])
    text, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, text
    (row,) = pq.read_table(out / "results.parquet").to_pylist()
    assert "timed out" in row["error"] and row["wall_s"] >= 5 and row["pass"] is False


def test_interrupted_driver_keeps_finished_rows_and_resume_runs_the_rest(tmp_path):
    out = tmp_path / "out"
    path = _campaign(tmp_path, LONG, "long")
    proc = _start([str(path), "--workers", "1", "--out", str(out)])
    _wait_rows(out, 1, proc)
    workers = _workers_of(proc.pid)
    proc.send_signal(signal.SIGINT)
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "--resume" in text, text
    kept = {p.name: p.read_text() for p in (out / "runs").glob("*.json")}
    assert 1 <= len(kept) < 5
    assert pq.read_table(out / "results.parquet").num_rows == len(kept)
    assert workers and not any(_alive(w) for w in workers)  # the driver stopped its workers
    proc = _start([str(path), "--workers", "2", "--out", str(out), "--resume"])
    text, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, text
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert len(rows) == 5 and all(r["error"] is None for r in rows)
    assert {p.name: p.read_text() for p in (out / "runs").glob("*.json") if p.name in kept} == kept  # not re-run


def _alive(pid: int) -> bool:
    stat = Path(f"/proc/{pid}/stat")
    return stat.exists() and stat.read_text().split(")")[-1].split()[0] != "Z"


def test_ray_gives_the_same_rows_as_the_worker_processes(tmp_path):
    import ray  # noqa: F401  (the extra [ray]: make setup installs it, so a missing Ray fails here)

    c = campaign.load(str(_campaign(tmp_path)))
    local, _ = sweep.sweep(c, tmp_path / "local", workers=2, progress=False)
    ray_rows, completed = sweep.sweep(c, tmp_path / "ray", workers=2, ray_address="", progress=False)
    assert completed and len(ray_rows) == 4
    assert [_comparable(r) for r in ray_rows] == [_comparable(r) for r in local]


def test_without_ray_the_sweep_says_how_to_install_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the extra were not installed
    c = campaign.load(str(_campaign(tmp_path)))
    with pytest.raises(sweep.SweepError, match=r"pip install -e '\.\[ray\]'"):
        sweep.sweep(c, tmp_path / "out", workers=2, ray_address="", progress=False)
