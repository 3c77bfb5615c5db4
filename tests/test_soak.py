"""sim/soak.py: the random schedule, a short soak through the runtime and the robot
server (20 s simulated, lock-step, fixed seed) that must pass, a fault injected without being
declared, whose hold the soak must flag as unexplained (so the pass is not vacuous), and a short
soak on the wall clock (the C robot server, 25 s) that must hold 1 kHz."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from runtime_fixtures import build

from sim import soak
from sim.robot import active
from sim.scenarios import ARM_PUSH_N, ARM_RAMP, BOX_PUSH_N, BOX_RAMP, FIRST_EVENT

SEED = 3
DURATION = 20.0  # [s] simulated
WALL = 25.0  # [s] of the wall-clock soak
# its bound on the periods without a fresh state (the goal is 1 %): shared and CI machines have busy
# spells (up to 17 % in 10 s here, sim/README.md), an unpaced or slow server 50 % and more
WALL_MAX_STALE = 0.2


def quiet(*_):
    pass


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    d = tmp_path_factory.mktemp("soak")
    report = soak.run_soak(d / "out", DURATION, SEED, work=d / "work", runtime=build(), echo=quiet)
    return report, d


def test_the_schedule_is_seeded_continuous_and_within_push_both_magnitudes():
    (a,) = soak.plan(120.0, SEED)
    (b,) = soak.plan(120.0, SEED)
    (c,) = soak.plan(120.0, SEED + 1)
    assert a.schedule == b.schedule and a.schedule != c.schedule
    pushes = a.schedule.pushes
    for kind, peak, ramp, holds in (
        ("box", BOX_PUSH_N, BOX_RAMP, soak.BOX_HOLDS),
        ("arm", ARM_PUSH_N, ARM_RAMP, soak.ARM_HOLDS),
    ):
        ps = [p for p in pushes if p.kind == kind]
        assert len(ps) > 20, kind
        for p in ps:
            assert 0 < np.abs(p.wrench).max() <= peak and p.pulse.ramp >= ramp and p.pulse.hold <= holds[1], p
            assert FIRST_EVENT <= p.pulse.start and p.pulse.end <= 120.0 - soak.QUIET_END, p
        # one push of a kind at a time, with gaps, and on till the end
        for p, q in zip(ps, ps[1:]):
            assert q.pulse.start >= p.pulse.end + soak.GAPS[0] - 1e-9
        assert ps[-1].pulse.end > 120.0 - soak.QUIET_END - soak.GAPS[1] - 2 * max(soak.ARM_RAMPS) - soak.ARM_HOLDS[1]
    assert {p.label.split()[1][1] for p in pushes if p.kind == "box"} == {"x", "y", "z"}
    assert {p.body for p in pushes if p.kind == "arm"} == {active().links[r] for r in soak.ARM_ROLES}
    assert a.fault == soak.Fault("nan", 120.0)  # the one fault, at the end
    (short,) = soak.plan(30.0, SEED)  # a shorter soak runs the start of the same schedule
    for kind in ("box", "arm"):
        head = [p for p in short.schedule.pushes if p.kind == kind]
        assert head and head == [p for p in pushes if p.kind == kind][: len(head)]


def test_fault_every_splits_the_soak_into_runs_each_ending_with_its_fault():
    runs = soak.plan(50.0, SEED, fault_every=20.0)
    assert [(r.offset, r.duration) for r in runs] == [(0.0, 20.0), (20.0, 20.0), (40.0, 10.0)]
    assert [r.fault for r in runs] == [soak.Fault("nan", 20.0), soak.Fault("nan", 20.0), soak.Fault("nan", 10.0)]
    runs = soak.plan(43.0, SEED, fault_every=20.0)  # a remainder shorter than MIN_RUN joins the run before
    assert [(r.offset, r.duration) for r in runs] == [(0.0, 20.0), (20.0, 23.0)]
    assert runs[0].schedule != runs[1].schedule
    (r,) = soak.plan(30.0, SEED, hidden_fault_at=12.0)
    assert r.fault == soak.Fault("nan", 12.0, declared=False)
    with pytest.raises(ValueError):
        soak.plan(30.0, SEED, fault_every=1.0)


def test_a_short_soak_passes(short):
    report, d = short
    assert report["pass"], report["reasons"]
    assert json.loads((d / "out" / "soak.json").read_text())["pass"]
    # it did what a soak does: pushes of both kinds, every state answered, the fault answered at its tick
    pushes = report["schedule"]["runs"][0]["pushes"]
    assert {p["kind"] for p in pushes} == {"box", "arm"} and len(pushes) >= 6
    assert report["ticks"]["control"] == report["ticks"]["expected"] == int(DURATION * 1000)
    assert report["duration_s"] == DURATION
    assert (report["holds"]["count"], report["holds"]["unexplained"]) == (1, 0)
    (hold,) = report["holds"]["events"]
    assert hold["reason"] == "sensor_not_finite" and hold["t_s"] == DURATION
    assert hold["explained_by"] == f"injected nan at {DURATION:.3f} s"
    assert [(f["at_s"], f["declared"], f["answered"]) for f in report["faults"]] == [(DURATION, True, True)]
    box = report["box"]
    assert not box["dropped"] and box["slip_max_mm"] < soak.SLIP_WARN_MM and not report["warnings"]
    assert box["disp_box_push_max_mm"] > 1.0  # the box followed its pushes
    lim = report["limits"]
    assert lim["q_cmd_margin_rad"]["min"] > 0 and lim["q_cmd_outside"] == 0
    assert report["timing"]["ctl_step"]["count"] == int(DURATION * 1000)
    assert report["qp"]["fail_ticks"] is not None


def test_an_undeclared_fault_is_an_unexplained_hold_and_fails_the_soak(tmp_path, capsys):
    rc = soak.main(
        ["--seconds", "8", "--seed", str(SEED), "--out", str(tmp_path / "out"), "--work", str(tmp_path / "work"),
         "--runtime", str(build()), "--hidden-fault-at", "5"]
    )  # fmt: skip
    assert rc == 1
    report = json.loads((tmp_path / "out" / "soak.json").read_text())
    assert not report["pass"]
    assert (report["holds"]["count"], report["holds"]["unexplained"]) == (1, 1)
    (hold,) = report["holds"]["events"]
    assert hold["reason"] == "sensor_not_finite" and hold["t_s"] == 5.0 and hold["explained_by"] is None
    assert any(r.startswith("unexplained safe hold at 5.000 s") for r in report["reasons"])
    assert any("ended at 5.000 s of its 8.000 s" in r for r in report["reasons"])
    assert "FAIL" in capsys.readouterr().out


def test_the_progress_line_reads_the_robot_time_of_the_last_complete_log_row(tmp_path):
    log = tmp_path / "runtime_log.csv"
    assert soak.last_logged_time(log) is None  # not written yet
    log.write_text("cycle,t,seq\n")
    assert soak.last_logged_time(log) is None
    log.write_text("cycle,t,seq\n" + "".join(f"{k},{k / 10:.3f},{k}\n" for k in range(2000)) + "2000,2")
    assert soak.last_logged_time(log) == 199.9  # not the half-written row after it


def test_a_run_reports_its_progress_while_it_goes(tmp_path):
    import time

    log = tmp_path / "runtime_log.csv"
    log.write_text("cycle,t\n5,42.0\n")
    lines = []
    with soak.heartbeat(lines.append, "run 1", log, 600.0, every=0.02):
        time.sleep(0.1)
    assert lines and lines[0].startswith("soak: run 1: 42 of 600 s simulated, ")


@pytest.fixture(scope="module")
def wall(tmp_path_factory):
    subprocess.run(["make", "-s", "plant-loop", "robot-server-c"], cwd=soak.ROOT, check=True, capture_output=True)
    d = tmp_path_factory.mktemp("soak_wall")
    # stale_cycles 250 (20 by default): this test is about the pacing, and a shared VM can freeze
    # the server's CPU for 100 ms (sim/README.md), which would hold the runtime at 20 ms
    report = soak.run_soak(
        d / "out", WALL, SEED, mode="free", work=d / "work", runtime=build(), echo=quiet,
        max_stale_fraction=WALL_MAX_STALE, settings={"stale_cycles": 250},
    )  # fmt: skip
    return report, d


def test_a_short_soak_on_the_wall_clock_holds_1khz(wall):
    report, d = wall
    assert report["pass"], report["reasons"]
    assert (report["soak"]["clock"], report["soak"]["server"]) == ("wall", "c")
    (run,) = report["runs"]
    # paced: one controller tick per period of the runtime's own clock, one period per ms of
    # simulated time (an unpaced server would run the 25 s in a few, a slow one fall behind)
    assert report["ticks"]["expected"] == int(WALL * 1000)
    assert report["ticks"]["control"] >= (1 - WALL_MAX_STALE) * WALL * 1000
    assert sum(run["stale_per_10s"]) == run["stale_cycles"]  # the server's view agrees with the runtime's
    stats = json.loads((d / "work" / "run_00" / "runtime_stats.json").read_text())
    assert 0.95 * WALL < stats["wall_s"] < WALL + 5.0
    assert 990 <= report["timing"]["period"]["p50_us"] <= 1010
    assert report["stale_fraction"] <= WALL_MAX_STALE
    # every state was fresh and few waited for the next cycle: the server kept its 1 ms
    assert report["rx"]["stale"] == report["rx"]["lost"] == 0
    assert report["rx"]["superseded"] <= WALL_MAX_STALE * WALL * 1000
    srv, st = report["server"], report["server_timing"]
    assert srv["ticks_paced"] >= WALL * 1000 and srv["commands_late"] <= WALL_MAX_STALE * WALL * 1000
    assert st["send_late_us"]["p50"] < 100 and st["answer_us"]["p50"] < 1000
    # the one hold is the injected fault's, at its tick; the box held
    assert (report["holds"]["count"], report["holds"]["unexplained"]) == (1, 0)
    assert report["holds"]["events"][0]["reason"] == "sensor_not_finite"
    assert report["holds"]["events"][0]["t_s"] == WALL
    box = report["box"]
    assert not box["dropped"] and box["slip_max_mm"] < soak.SLIP_WARN_MM and box["disp_box_push_max_mm"] > 1.0


def test_the_runs_histograms_merge_through_timing_c_to_the_pooled_samples_order_statistics():
    """Two runs' timing histograms as the runtime writes them (rt_hist_json's 1 us bins), merged
    by timing.c's rt_hist_merge and read by its quantile: equal to the pooled samples' own order
    statistics (the floor in us of the sample of rank floor(q n)), one run's tail in overflow."""
    build()
    rng = np.random.default_rng(SEED)
    runs = [rng.gamma(4.0, 6.0, 4000) * 1e3, np.r_[rng.gamma(2.0, 20.0, 3000), [7000.0, 9000.0]] * 1e3]  # [ns]

    def as_json(ns):  # what rt_hist_json writes of these samples
        us = np.floor(ns / 1e3).astype(int)
        keys, counts = np.unique(us[us < soak.RT_HIST_BINS], return_counts=True)
        over = int((us >= soak.RT_HIST_BINS).sum())
        bins = list(zip(keys.tolist(), counts.tolist()))
        return {"count": ns.size, "min_us": ns.min() / 1e3, "mean_us": ns.mean() / 1e3, "max_us": ns.max() / 1e3,
                "overflow": over, "histogram_us": bins}  # fmt: skip

    merged = soak._hist_merge([as_json(r) for r in runs] + [{"count": 0}])
    pooled = np.sort(np.concatenate(runs))
    assert merged["count"] == pooled.size and merged["overflow"] == 2
    for name, q in (("p50_us", 0.5), ("p90_us", 0.9), ("p99_us", 0.99)):
        assert merged[name] == np.floor(pooled[int(q * pooled.size)] / 1e3), name
    assert merged["p999_us"] == np.floor(pooled[int(0.999 * pooled.size)] / 1e3) or merged["p999_us"] == 9000.0
    assert merged["min_us"] == pytest.approx(pooled[0] / 1e3, abs=1e-3) and merged["max_us"] == pytest.approx(9000.0)
    assert merged["mean_us"] == pytest.approx(pooled.mean() / 1e3)
