"""make bench: times the generated controller and the same three QPs solved by qpOASES.

    python bench/run.py [--ticks N]

Both qp_solver modes of the spec: 'exact-then-osqp' (generated/, the default) and 'osqp' (OSQP
alone, generated and built into build/bench/osqp-mode); instruction counts under callgrind
(skipped without valgrind); ticks timed back to back and one per millisecond as the runtime runs
them.

Writes bench/results.json (keys documented in bench/README.md) and prints a table. Timing is
measured, never asserted: machines here are shared and noisy, compare ratios of one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # bench this checkout, not the one the venv's editable install points to
from codegen.control.signals import pack_input  # noqa: E402
from codegen.control.stages import QP_NAMES  # noqa: E402
from sim import sequences  # noqa: E402

BUILD = ROOT / "build" / "bench"
GEN = ROOT / "generated" / "walkerx"
OSQP = ROOT / "build" / "osqp"
BLOCKS = ("check", "sense", "friction_qp", "task", "level1_qp", "nullspace", "level2_qp", "command")
QPS = QP_NAMES
OSQP_MODE = BUILD / "osqp-mode"  # the qp_solver='osqp' controller: gen/, the plain library, profile/
CORPUS = ROOT / "runtime_c" / "fuzz" / "corpus" / "ctl_step"
TIMES = np.dtype([("ns", "<i8", 9), ("iter", "<i4", len(QPS)), ("exact", "<i4", len(QPS)), ("pv", "<f8")])
# OSQP alone under callgrind: thousands of iterations on an infeasible friction QP (9) and on the
# corpus' extremes, so each sequence is cut to its first ticks (or files) there
OSQP_MODE_LIMITS = {"golden": 3000, "infeasible": 100, "fuzz_corpus": 150}
PARAMS = "params.bin"  # the golden run's parameter vector, for bench_ctl


def stats(x_ns: np.ndarray) -> dict:
    x = np.asarray(x_ns, float) / 1e3
    return {
        "median": float(np.median(x)),
        "p99": float(np.percentile(x, 99)),
        "p99.9": float(np.percentile(x, 99.9)),
        "max": float(x.max()),
    }


BENCH_OPT = "-O3 -DCTL_PROFILE -D_POSIX_C_SOURCE=200809L"  # the library's -O3, with the block timers


def build_bench(gen: Path = GEN, out: Path = BUILD) -> Path:
    """bench_ctl on a profiling copy of the controller generated into gen, built in out."""
    out.mkdir(parents=True, exist_ok=True)
    stamp = out / "opt.txt"  # make does not see a change of flags: start over when they change
    if not stamp.exists() or stamp.read_text() != BENCH_OPT:
        for sub in ("ctl", "gen", "osqp"):
            shutil.rmtree(out / sub, ignore_errors=True)
        (out / "libctl.a").unlink(missing_ok=True)
        stamp.write_text(BENCH_OPT)
    subprocess.run(
        ["make", "-s", "-C", str(ROOT / "runtime_c"), "-j2", f"GEN={gen}", f"OSQP={OSQP}", f"OUT={out}",
         f"OPT={BENCH_OPT}", f"{out}/libctl.a"],
        check=True,
    )  # fmt: skip
    exe = out / "bench_ctl"
    subprocess.run(
        ["cc", "-std=c99", "-O2", "-DCTL_PROFILE", "-D_POSIX_C_SOURCE=200809L", "-Wall", "-Wextra", "-Werror",
         f"-I{ROOT / 'runtime_c'}", f"-I{gen}", str(ROOT / "bench" / "bench_ctl.c"), str(out / "libctl.a"), "-lm",
         "-o", str(exe)],
        check=True,
    )  # fmt: skip
    return exe


def build_osqp_mode() -> tuple[Path, Path]:
    """The controller with qp_solver='osqp' (generated into OSQP_MODE/gen, never generated/):
    (its plain library's folder, its bench_ctl)."""
    from codegen.emit.lib_build import build_library
    from models.walkerx.controller import controller_spec

    spec = dataclasses.replace(controller_spec(), qp_solver="osqp")
    build_library(spec, OSQP_MODE)
    return OSQP_MODE, build_bench(OSQP_MODE / "gen", OSQP_MODE / "profile")


def run_bench_ctl(exe: Path, inputs: Path, n_in: int, ticks: int, *paced: int) -> np.ndarray:
    """bench_ctl's per-tick records (TIMES), with the golden run's parameters (PARAMS, written
    beside the inputs); paced: PERIOD_US [EVICT_MB] (bench_ctl.c)."""
    times, qp = exe.parent / "times.bin", exe.parent / "qpdata.bin"
    args = [str(exe), str(inputs), str(n_in), str(ticks), str(times), str(qp), str(inputs.parent / PARAMS)]
    args += [str(v) for v in paced]
    subprocess.run(args, check=True, capture_output=True)
    return np.fromfile(times, dtype=TIMES)


def paced_timing(exe: Path, inputs: Path, n_in: int) -> dict:
    """ctl_step timed as ctl_runtime runs it: one tick per millisecond on absolute deadlines,
    sleeping in between (what the caches and the clock see then), one pass of the golden
    sequence; and the same with 4 MB of other memory written before each tick."""
    sleep = run_bench_ctl(exe, inputs, n_in, n_in, 1000)["ns"][:, 0]
    evicted = run_bench_ctl(exe, inputs, n_in, n_in, 1000, 4)["ns"][:, 0]
    return {"period_us": 1000, **stats(sleep), "ticks": int(len(sleep)), "evict_4mb": stats(evicted)}


# --------------------------------------------------------------------------- instruction counts


def callgrind_counts(command: list[str], step: str) -> list[int]:
    """Instructions of each ctl_step the command makes (step: its symbol, <spec>_ctl_step):
    callgrind counting inside it only, one dump after each call (the dump at program exit is
    left out)."""
    out = BUILD / "callgrind.out"
    subprocess.run(
        ["valgrind", "--tool=callgrind", f"--toggle-collect={step}", f"--dump-after={step}", "--combine-dumps=yes",
         f"--callgrind-out-file={out}", *command],
        check=True, capture_output=True,
    )  # fmt: skip
    counts, per_call = [], False
    with open(out) as f:
        for line in f:
            if line.startswith("desc: Trigger:"):
                per_call = f"--dump-after={step}" in line
            elif line.startswith("totals:") and per_call:
                counts.append(int(line.split()[1]))
    out.unlink()
    return counts


def _count_stats(counts: list[int]) -> dict:
    x = np.asarray(counts, float)
    return {"median": float(np.median(x)), "max": int(x.max()), "ticks": int(len(x))}


def ctl_step_instructions(lib_dir: Path, gen: Path, seqs: dict, params: np.ndarray, limits: dict | None = None) -> dict:
    """Median and max instructions of ctl_step over each of seqs (name -> input rows) from
    ctl_init, and over the fuzz corpus replayed by its harness, for the plain library in lib_dir
    (generated into gen); limits: the first ticks (or corpus files) of each. Skipped without
    valgrind."""
    if not shutil.which("valgrind"):
        return {"skipped": "valgrind not installed (make setup installs it where apt-get is available)"}
    limits = limits or {}
    counter = lib_dir / "count_ctl"
    subprocess.run(
        ["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{ROOT / 'runtime_c'}", f"-I{gen}",
         str(ROOT / "bench" / "count_ctl.c"), str(lib_dir / "libctl.a"), "-lm", "-o", str(counter)],
        check=True,
    )  # fmt: skip
    replay = lib_dir / "fuzz" / "fuzz_ctl_step_replay"
    subprocess.run(
        ["make", "-s", "-C", str(ROOT / "runtime_c" / "fuzz"), "replay", f"LIB={lib_dir / 'libctl.a'}", f"GEN={gen}",
         f"OUT={lib_dir / 'fuzz'}"],
        check=True,
    )  # fmt: skip
    params_file = lib_dir / "params.bin"
    params.astype("<f8").tofile(params_file)
    step = json.loads((gen / "manifest.json").read_text())["symbol_prefix"] + "ctl_step"
    result = {}
    for name, rows in seqs.items():
        rows = rows[: limits.get(name, len(rows))]
        path = lib_dir / f"{name}_inputs.bin"
        rows.astype("<f8").tofile(path)
        result[name] = _count_stats(callgrind_counts([str(counter), str(path), str(len(rows)), str(params_file)], step))
    files = sorted(str(p) for p in CORPUS.iterdir())[: limits.get("fuzz_corpus")]
    result["fuzz_corpus"] = {**_count_stats(callgrind_counts([str(replay), *files], step)), "files": len(files)}
    worst = max(v["max"] for v in result.values())
    result["max_over_golden_median"] = worst / result["golden"]["median"]
    result["tool"] = subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip()
    return result


def build_qpoases() -> Path:
    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    exe = BUILD / "qpoases_bench"
    subprocess.run(
        ["c++", "-std=c++17", "-O2", f"-I{prefix / 'include'}", str(ROOT / "bench" / "qpoases_bench.cpp"),
         f"-L{prefix / 'lib'}", "-lqpOASES", f"-Wl,-rpath,{prefix / 'lib'}", "-o", str(exe)],
        check=True,
    )  # fmt: skip
    return exe


def qp_patterns():
    from codegen.control.stages import build
    from codegen.robot.functions import load
    from models.walkerx.controller import controller_spec

    spec = controller_spec()
    cf = build(spec, load(spec.robot))
    return cf, {
        name: (stage.sparsity_out(k), stage.sparsity_out(k + 2)) for name, (stage, k) in cf.qp_functions().items()
    }


def dense_qp_file(qpdata: Path, patterns: dict, n_ticks: int, out: Path) -> tuple[dict, dict]:
    """Nonzeros written by bench_ctl -> dense H (full), g, A, lbA, ubA per tick for qpOASES;
    also the largest constraint violation of the controller's solution of each QP."""
    raw = np.fromfile(qpdata, dtype="<f8")
    k = 0
    dims = {}
    violation = {name: 0.0 for name in QPS}
    with open(out, "wb") as f:
        for _ in range(n_ticks):
            for name in QPS:
                Psp, Asp = patterns[name]
                n, m = Psp.size1(), Asp.size1()
                dims[name] = (n, m)
                P = ca.DM(Psp, raw[k : k + Psp.nnz()]).full()
                k += Psp.nnz()
                q = raw[k : k + n]
                k += n
                A = ca.DM(Asp, raw[k : k + Asp.nnz()]).full()
                k += Asp.nnz()
                lo, hi = np.maximum(raw[k : k + m], -1e20), np.minimum(raw[k + m : k + 2 * m], 1e20)
                x = raw[k + 2 * m : k + 2 * m + n]
                k += 2 * m + n  # bounds, then the controller's solution
                Ax = A @ x
                violation[name] = max(violation[name], float(np.max(np.maximum(lo - Ax, Ax - hi), initial=0.0)))
                H = P + np.triu(P, 1).T
                for part in (H, q, A, lo, hi):
                    np.ascontiguousarray(part, dtype="<f8").tofile(f)
    assert k == raw.size, "QP data file does not match the patterns"
    return dims, violation


def reference_step_us(cf, g, n=1000) -> dict:
    from codegen.control.reference import ReferenceController

    ref = ReferenceController(cf)
    x = ref.initial_state()
    times = []
    for k in range(n):
        u = pack_input(cf.u, {"q": g["q"][k], "dq": g["dq"][k], "tau": g["tau"][k], "wrench": g["wrench"][k].T})
        t0 = time.perf_counter_ns()
        _, x, _ = ref.step(u, x)
        times.append(time.perf_counter_ns() - t0)
    return stats(np.array(times))


def _run_wall_s(name: str) -> tuple[float, float]:
    """(simulated, wall) seconds of one whole closed-loop run of scenario `name` with the generated
    C (MuJoCo at 0.5 ms, the controller at 1 ms, sensors, disturbances and logging included; the
    controller's setup excluded)."""
    from sim import controllers, runner, scenarios

    sc = scenarios.get(name)
    ctl = controllers.make("c", sc)
    t0 = time.perf_counter()
    runner.run(sc, ctl, duration=sc.duration)
    wall = time.perf_counter() - t0
    ctl.close()  # gives its OSQP workspaces back to the pool
    return sc.duration, wall


def simulation_speed(name: str = "optimized") -> dict:
    """Wall time per simulated second of one whole run of `name` with the generated C."""
    sim_s, wall = _run_wall_s(name)
    return {"scenario": name, "simulated_s": sim_s, "wall_s": wall, "wall_s_per_sim_s": wall / sim_s,
            "faster_than_real_time": sim_s / wall}  # fmt: skip


def sim_realtime_factor(name: str = "optimized", runs: int = 3) -> dict:
    """Simulated seconds per wall second of `runs` whole runs of `name` with the generated C."""
    factors = [sim_s / wall for sim_s, wall in (_run_wall_s(name) for _ in range(runs))]
    return {"median": float(np.median(factors)), "runs": factors, "scenario": name}


def campaign_throughput(name: str = "envelope-quick", workers: int = 2) -> dict:
    """Runs per minute of the campaign `name` on `workers` local worker processes (python -m sim
    sweep, fresh results folder, spawning the workers included)."""
    import tempfile

    from sim import campaign, sweep

    c = campaign.load(name)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        rows, _ = sweep.sweep(c, Path(out), workers=workers, progress=False)
        wall = time.perf_counter() - t0
    return {"campaign": name, "runs": len(rows), "workers": workers, "wall_s": wall,
            "runs_per_minute": 60.0 * len(rows) / wall, "errors": sum(1 for r in rows if r.get("error"))}  # fmt: skip


def mode_summary(rec, paced, lib_dir, gen, seqs, params, limits=None) -> dict:
    """One qp_solver mode: ctl_step back to back and paced [us], OSQP iterations, instructions."""
    return {
        "ctl_step_us": {**stats(rec["ns"][:, 0]), "ticks": int(len(rec))},
        "ctl_step_paced_us": {k: paced[k] for k in ("median", "p99", "p99.9", "max")},
        "osqp_iterations_max": [int(v) for v in rec["iter"].max(axis=0)],
        "exact_share": [float(v) for v in (rec["exact"] >= 0).mean(axis=0)],
        "instructions": ctl_step_instructions(lib_dir, gen, seqs, params, limits),
    }


def print_modes(results: dict) -> None:
    print(f"{'qp_solver':<17}{'median':>9}{'p99':>9}{'max':>9}{'paced med':>11}{'paced p99':>11}  [us]   "
          "instructions golden / fuzz corpus / infeasible (median, max)")  # fmt: skip
    for mode, m in results["qp_solver_modes"].items():
        c, p, ins = m["ctl_step_us"], m["ctl_step_paced_us"], m["instructions"]
        counts = (
            " / ".join(f"{ins[k]['median']:.0f}, {ins[k]['max']}" for k in ("golden", "fuzz_corpus", "infeasible"))
            if "golden" in ins
            else ins.get("skipped", "")
        )
        times = f"{c['median']:>9.1f}{c['p99']:>9.1f}{c['max']:>9.1f}{p['median']:>11.1f}{p['p99']:>11.1f}"
        print(f"{mode:<17}{times}  {counts}")
    ins = results["ctl_step_instructions"]
    if "golden" in ins:
        ratio = ins["max_over_golden_median"]
        print(f"ctl_step instructions, max over the three / golden median: {ratio:.2f} (goal <= 2)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=100_000)
    args = parser.parse_args()
    g = sequences.golden()
    n_in = len(g["t"])
    rows = sequences.input_rows(g)
    inputs = BUILD / "inputs.bin"
    BUILD.mkdir(parents=True, exist_ok=True)
    rows.astype("<f8").tofile(inputs)
    g["params"].astype("<f8").tofile(BUILD / PARAMS)

    exe = build_bench()
    qp_path = exe.parent / "qpdata.bin"
    rec = run_bench_ctl(exe, inputs, n_in, args.ticks)
    total = rec["ns"][:, 0]

    cf, patterns = qp_patterns()
    dense = BUILD / "qp_dense.bin"
    dims, violation = dense_qp_file(qp_path, patterns, n_in, dense)
    qexe = build_qpoases()
    q_out = BUILD / "qpoases.bin"
    passes = -(-args.ticks // n_in)  # as many passes over the sequence as ctl_step made
    subprocess.run(
        [str(qexe), str(dense), str(n_in), str(passes), *[str(v) for name in QPS for v in dims[name]], str(q_out)],
        check=True,
    )
    qrec = np.fromfile(q_out, dtype=np.dtype([("ns", "<i8", 3), ("wsr", "<i4", 3)]))
    q_total = qrec["ns"].sum(axis=1)
    seqs = {"golden": rows, "infeasible": sequences.input_rows(sequences.overloaded(g, cf))}
    paced = paced_timing(exe, inputs, n_in)
    modes = {"exact-then-osqp": mode_summary(rec, paced, ROOT / "build" / "runtime", GEN, seqs, g["params"])}
    lib_dir, osqp_exe = build_osqp_mode()
    osqp_rec = run_bench_ctl(osqp_exe, inputs, n_in, min(args.ticks, 2 * n_in))
    osqp_paced = paced_timing(osqp_exe, inputs, n_in)
    modes["osqp"] = mode_summary(osqp_rec, osqp_paced, lib_dir, lib_dir / "gen", seqs, g["params"], OSQP_MODE_LIMITS)

    results = {
        "ctl_step_us": {**stats(total), "ticks": int(len(total))},
        "ctl_step_paced_us": paced,
        "ctl_step_instructions": modes["exact-then-osqp"]["instructions"],
        "qp_solver_modes": modes,
        "ratio_ctl_step_to_qpoases": {
            "median": float(np.median(total) / np.median(q_total)),
            "p99": float(np.percentile(total, 99) / np.percentile(q_total, 99)),
            "p99.9": float(np.percentile(total, 99.9) / np.percentile(q_total, 99.9)),
        },
        "blocks_us": {name: stats(rec["ns"][:, 1 + k]) for k, name in enumerate(BLOCKS)},
        "osqp_iterations": {
            name: {
                "median": float(np.median(rec["iter"][:, k])),
                "p99": float(np.percentile(rec["iter"][:, k], 99)),
                "max": int(rec["iter"][:, k].max()),
            }
            for k, name in enumerate(QPS)
        },
        "exact_solves": {
            name: {
                "share_of_ticks": float(np.mean(rec["exact"][:, k] >= 0)),
                "steps_median": float(np.median(rec["exact"][:, k])),
                "steps_max": int(rec["exact"][:, k].max()),
            }
            for k, name in enumerate(QPS)
        },
        "accuracy": {
            "priority_violation_max": float(rec["pv"].max()),
            "constraint_violation_max": violation,
        },
        "qpoases_hotstart_us": {
            **{name: stats(qrec["ns"][:, k]) for k, name in enumerate(QPS)},
            "three_qps": stats(q_total),
            "ticks": int(len(q_total)),
        },
        "reference_step_us": reference_step_us(cf, g),
        "simulation": simulation_speed(),
        "sim_realtime_factor": sim_realtime_factor(),
        "campaign_throughput": campaign_throughput(),
        "qp_sizes": {
            name: {
                "n": dims[name][0],
                "m": dims[name][1],
                "P_nnz": patterns[name][0].nnz(),
                "A_nnz": patterns[name][1].nnz(),
            }
            for name in QPS
        },  # fmt: skip
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "python": platform.python_version(),
        },
    }
    out = ROOT / "bench" / "results.json"
    out.write_text(json.dumps(results, indent=2, sort_keys=False) + "\n")
    c = results["ctl_step_us"]
    print(
        f"ctl_step over {c['ticks']} ticks [us]: median {c['median']:.1f}, p99 {c['p99']:.1f}, "
        f"p99.9 {c['p99.9']:.1f}, max {c['max']:.1f}"
    )
    print(f"{'block':<14}{'median':>9}{'p99':>9}{'max':>9}  [us]")
    for name in BLOCKS:
        b = results["blocks_us"][name]
        print(f"{name:<14}{b['median']:>9.2f}{b['p99']:>9.2f}{b['max']:>9.1f}")
    for name in QPS:
        it = results["osqp_iterations"][name]
        qb = results["qpoases_hotstart_us"][name]
        print(f"OSQP {name:<9} iterations median {it['median']:.0f} p99 {it['p99']:.0f} max {it['max']}; "
              f"qpOASES hot-start median {qb['median']:.1f} us p99 {qb['p99']:.1f} us")  # fmt: skip
    acc = results["accuracy"]
    for name, e in results["exact_solves"].items():
        print(f"exact {name:<9} {100 * e['share_of_ticks']:.3f} % of ticks (steps median {e['steps_median']:.0f}, "
              f"max {e['steps_max']}; -1 = OSQP or skipped)")  # fmt: skip
    print(f"largest violation: priority {acc['priority_violation_max']:.1e}, constraints "
          + ", ".join(f"{k} {v:.1e}" for k, v in acc["constraint_violation_max"].items()))  # fmt: skip
    r = results["ratio_ctl_step_to_qpoases"]
    q3 = results["qpoases_hotstart_us"]["three_qps"]
    print(f"qpOASES, three QPs: median {q3['median']:.1f} us, p99 {q3['p99']:.1f} us, p99.9 {q3['p99.9']:.1f} us")
    print(f"ratio ctl_step / qpOASES: median {r['median']:.2f}, p99 {r['p99']:.2f}, p99.9 {r['p99.9']:.2f}")
    sm = results["simulation"]
    print(
        f"simulation ({sm['scenario']}, {sm['simulated_s']:.0f} s with the C controller): "
        f"{sm['wall_s_per_sim_s']:.3f} s wall per simulated s, {sm['faster_than_real_time']:.1f}x real time"
    )
    rf = results["sim_realtime_factor"]
    print(f"realtime factor ({rf['scenario']}, median of {len(rf['runs'])} runs): {rf['median']:.1f}x")
    ct = results["campaign_throughput"]
    print(f"campaign {ct['campaign']}: {ct['runs']} runs, {ct['workers']} workers, {ct['runs_per_minute']:.1f}/min")
    pc = results["ctl_step_paced_us"]
    print(f"ctl_step one tick per ms (as ctl_runtime): median {pc['median']:.1f} us, p99 {pc['p99']:.1f} us, "
          f"max {pc['max']:.1f} us; 4 MB written between ticks: median {pc['evict_4mb']['median']:.1f} us")  # fmt: skip
    print_modes(results)
    rs = results["reference_step_us"]
    print(f"Python reference step: median {rs['median']:.0f} us, p99 {rs['p99']:.0f} us")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
