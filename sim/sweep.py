"""`python -m sim sweep CAMPAIGN`: run a campaign's runs on worker processes (or Ray) and keep
every finished row.

    DIR/campaign.json      the campaign as run (its file, rules and every run it expanded to)
    DIR/runs/RUN_ID.json   one row per finished run, written as the run ends
    DIR/results.parquet    all rows (rewritten after each run), one column per field
    DIR/envelope-*.png     success rate over the campaign's heatmap axes, slip and squeeze
    DIR/summary.txt        the report: pass rate per group and along each axis, the worst runs

A row: campaign, run_id, run_key, group, scenario, controller, every variant field (params as
`param.NAME`), box_push_peak_n and arm_push_peak_n (the largest push force of the run), every
metric (nested ones flattened with dots; the metrics' `noise` flag as `noisy`), `pass.METRIC`
per rule and `pass`, `error` (null, or why the run has no metrics), `wall_s`, `spec_hash`, and
the versions of Python, MuJoCo, CasADi and NumPy. A run that raised, exceeded the campaign's
`timeout_s` or whose worker died is a row with its error (and pass false). An interrupted sweep
(Ctrl-C) keeps every finished row; `--resume` runs only the runs without one.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from sim import robot
from sim.campaign import Campaign, CampaignError, Run

ROOT = Path(__file__).resolve().parent.parent
TIMING_COLUMNS = ("wall_s", "step_time_us.median", "step_time_us.p99", "step_time_us.max")


class SweepError(RuntimeError):
    """The sweep cannot start (bad folder, missing engine); the message says what to do."""


# -- one run -> one row (runs in the worker) -----------------------------------------------------
def _versions() -> dict:
    import casadi
    import mujoco

    return {
        "version.python": platform.python_version(),
        "version.mujoco": mujoco.__version__,
        "version.casadi": casadi.__version__,
        "version.numpy": np.__version__,
    }


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested dicts -> one level with dotted keys; lists and scalars kept."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def base_row(run: Run, campaign: str) -> dict:
    v = run.variant.to_dict()
    params = v.pop("params")
    return {
        "campaign": campaign,
        "run_id": run.run_id,
        "run_key": run.key,
        "group": run.group,
        "scenario": run.scenario,
        "controller": run.controller,
        "duration": run.duration,
        **v,
        **{f"param.{k}": val for k, val in params.items()},
    }


def judge(row: dict, rules) -> dict:
    """Add pass.METRIC per rule and pass (every rule, and no error)."""
    ran = row.get("error") is None
    for r in rules:
        row[f"pass.{r.metric}"] = ran and r.passes(row)
    row["pass"] = ran and all(row[f"pass.{r.metric}"] for r in rules)
    return row


def error_row(run: Run, campaign: str, error: str, wall_s: float) -> dict:
    row = {**base_row(run, campaign), "error": error, "wall_s": wall_s}
    return judge(row, run.rules)


def execute(run: Run, campaign: str) -> dict:
    """Run one campaign run in this process -> its row (an exception becomes the row's error)."""
    from sim import experiment

    t0 = time.perf_counter()
    row = base_row(run, campaign)
    row["robot"] = robot.active().name
    try:
        res = experiment.run(run.scenario, run.controller, run.variant, run.duration)
        m = dict(res.metrics)
        m.pop("variant")
        m["noisy"] = m.pop("noise")
        m.pop("seed")  # the variant's
        pushes = res.scenario.schedule.pushes
        for kind in ("box", "arm"):
            forces = [float(np.linalg.norm(p.wrench[:3])) for p in pushes if p.kind == kind]
            row[f"{kind}_push_peak_n"] = max(forces, default=0.0)
        row.update(flatten(m))
        row["error"] = None
    except Exception as exc:  # the row records it; the campaign goes on
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - t0
    row.update(_versions())
    return judge(row, run.rules)


# -- storage ---------------------------------------------------------------------------------------
def _write_atomic(path: Path, text: str | bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(text if isinstance(text, bytes) else text.encode())
    os.replace(tmp, path)


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(type(x).__name__)


class Store:
    """The results folder: rows as JSON files, the parquet table made from them."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self.runs = self.out / "runs"

    def rows(self) -> list[dict]:
        if not self.runs.exists():
            return []
        return [json.loads(p.read_text()) for p in sorted(self.runs.glob("*.json"))]

    def rows_of(self, campaign: Campaign) -> dict[str, dict]:
        """The rows of the campaign's runs (by run key); rows of other runs are ignored."""
        keys = {r.key for r in campaign.runs}
        return {row["run_key"]: row for row in self.rows() if row.get("run_key") in keys}

    def start(self, campaign: Campaign, resume: bool) -> dict[str, dict]:
        """Prepare the folder; -> the finished rows (by run key) a resume keeps."""
        old = self.rows()
        if old and not resume:
            raise SweepError(
                f"{self.out} already holds {len(old)} rows: add --resume to run only the missing runs,"
                " or give another --out"
            )
        self.runs.mkdir(parents=True, exist_ok=True)
        _write_atomic(self.out / "campaign.json", json.dumps(campaign.as_run(), indent=1, default=_json_default))
        return self.rows_of(campaign)

    def add(self, row: dict) -> None:
        _write_atomic(self.runs / f"{row['run_id']}.json", json.dumps(row, default=_json_default, allow_nan=True))

    def write_table(self, rows: list[dict]) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq

        columns: dict[str, None] = {}
        for row in rows:
            columns.update(dict.fromkeys(row))
        data = {c: [_cell(row.get(c)) for row in rows] for c in columns}
        table = pa.table({c: _array(pa, c, v) for c, v in data.items()})
        path = self.out / "results.parquet"
        tmp = path.with_name("results.parquet.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        return path


def _cell(v):
    if isinstance(v, float) and math.isnan(v):
        return None
    return v


def _array(pa, name: str, values: list):
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds in one column: keep them as JSON text
        return pa.array([None if v is None else json.dumps(v) for v in values], type=pa.string())


# -- the driver ----------------------------------------------------------------------------------
def sweep(
    campaign: Campaign,
    out: Path,
    workers: int | None = None,
    ray_address: str | None = None,
    resume: bool = False,
    progress: bool = True,
) -> tuple[list[dict], bool]:
    """Run the campaign's missing runs, then plot them all; -> (all rows in campaign order,
    completed: not interrupted)."""
    from sim import workers as engines
    from sim.progress import runs_bar

    store = Store(out)
    done = store.start(campaign, resume)
    todo = [r for r in campaign.runs if r.key not in done]
    rows = dict(done)
    n = workers or os.cpu_count() or 1
    bar = runs_bar(len(campaign.runs), campaign.name, disable=not progress)
    bar.update(len(done))

    def on_row(row: dict) -> None:
        store.add(row)
        rows[row["run_key"]] = row
        store.write_table(_ordered(campaign, rows))
        bar.update(1)
        bar.set_postfix_str(f"{sum(1 for r in rows.values() if r['pass'])} passed")

    completed = True
    try:
        if ray_address is not None:
            engines.run_ray(todo, campaign, n, ray_address, on_row)
        else:
            engines.run_local(todo, campaign, n, on_row)
    except KeyboardInterrupt:
        completed = False
    finally:
        bar.close()
    # the folder is the truth: a Ctrl-C between writing a row and noting it must not lose it
    rows = store.rows_of(campaign)
    ordered = _ordered(campaign, rows)
    if ordered:
        store.write_table(ordered)
    if completed:
        from sim import envelope_plots

        envelope_plots.plot(campaign, ordered, out)
    return ordered, completed


def _ordered(campaign: Campaign, rows: dict) -> list[dict]:
    return [rows[r.key] for r in campaign.runs if r.key in rows]


def report(campaign: Campaign, rows: list[dict]) -> str:
    """Pass rate overall, per group and along every variant field that varies; the worst runs."""
    lines = []
    passed = sum(1 for r in rows if r["pass"])
    errors = sum(1 for r in rows if r.get("error"))
    lines.append(f"{campaign.name}: {passed} of {len(rows)} runs passed ({errors} errors)")
    groups = sorted({r["group"] for r in rows}, key=[x.group for x in campaign.runs].index)
    for g in groups:
        sel = [r for r in rows if r["group"] == g]
        lines.append(f"  group {g}: {sum(r['pass'] for r in sel)}/{len(sel)}")
    from sim.envelope_plots import AXES, levels

    for axis in AXES:
        idx, labels = levels([r.get(axis) for r in rows])
        if len(labels) < 2:
            continue
        parts = []
        for k, label in enumerate(labels):
            sel = [r for r, i in zip(rows, idx) if i == k]
            if sel:
                parts.append(f"{label}: {sum(r['pass'] for r in sel)}/{len(sel)}")
        lines.append(f"  by {axis}: " + ", ".join(parts))
    failed = [r for r in rows if not r["pass"]]
    failed.sort(key=lambda r: (r.get("error") is None, -(r.get("box_slip_mm") or 0.0)))  # errors, then most slip
    if failed:
        lines.append("  worst runs:")
    for r in failed[:10]:
        why = r.get("error") or ", ".join(k[5:] for k, v in r.items() if k.startswith("pass.") and not v)
        lines.append(
            f"    {r['run_id']} {r['scenario']} mu={r.get('mu')} box_mass={r.get('box_mass')}"
            f" box_push={_fmt(r.get('box_push_peak_n'))} N arm_push={_fmt(r.get('arm_push_peak_n'))} N"
            f" noise={r.get('noise')} latency={r.get('latency_ms')}: slip {_fmt(r.get('box_slip_mm'))} mm,"
            f" dropped {r.get('box_dropped')}; fails {why}"
        )
    return "\n".join(lines)


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3g}"


def main(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from sim import campaign as campaigns

    try:
        c = campaigns.load(args.campaign)
    except CampaignError as exc:
        parser.error(f"campaign: {exc}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"argument --workers: must be at least 1, got {args.workers}")
    out = args.out or robot.results_dir() / c.name
    try:
        rows, completed = sweep(c, out, args.workers, args.ray, args.resume, progress=not args.quiet)
    except SweepError as exc:
        print(f"sim sweep: {exc}")
        return 2
    text = report(c, rows)
    print(text)
    (Path(out) / "summary.txt").write_text(text + "\n")
    print(f"wrote {out / 'results.parquet'} ({len(rows)} rows), {out / 'summary.txt'}")
    if not completed:
        print(f"interrupted: {len(rows)} of {len(c.runs)} runs have rows; `--resume` runs the rest")
        return 130
    for p in sorted(Path(out).glob("envelope-*.png")):
        print(f"wrote {p}")
    return 0
