"""`python -m sim.demo`: the paper's two headline experiments and the whole task against the generated C.

Runs `optimized` (Fig. 3b: the friction-QP squeeze holds the box through 1.4 kg),
`push-both` (Fig. 5, last column: box pushes and arm pulls at once) and `pick-place` (from open
hands: grasp, lift, hold, place, release) closed loop with the `c` backend
(build/<robot>/libctl.so), prints one metrics table (and the pick-place line) and writes, per
scenario, results/SCENARIO.json (the metrics) and results/SCENARIO.png (its figure); with
--robot NAME other than walkerx, into results/NAME/.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sim import controllers, metrics, plots, robot, runner, scenarios

DEMO_SCENARIOS = ("optimized", "push-both", "pick-place")
OUT = Path(__file__).resolve().parent.parent / "results"


def _fmt(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def table(results: list[dict]) -> str:
    """The metrics table: one row per run."""
    head = (
        f"{'scenario':<13}{'slip mm':>9}{'dropped':>9}{'F 0.4/1.2/1.4 kg [N]':>23}{'box arm mm':>12}"
        f"{'box box mm':>12}{'tau_l^ pk':>11}{'applied':>9}{'q6 max':>8}{'QP fail':>9}{'step us':>9}"
    )
    lines = [head, "-" * len(head)]
    for m in results:
        f = m["internal_force_n"]
        loads = [f.get(k, {}).get("measured") for k in ("box_0.4kg", "box_1.2kg", "box_1.4kg")]
        force = "/".join(_fmt(x, ".1f") for x in loads) if any(x is not None for x in loads) else "-"
        lines.append(
            f"{m['scenario']:<13}{_fmt(m['box_slip_mm'], '.2f'):>9}{str(m['box_dropped']):>9}{force:>23}"
            f"{_fmt(m['box_disp_arm_push_mm'], '.2f'):>12}{_fmt(m['box_disp_box_push_mm'], '.2f'):>12}"
            f"{_fmt(m['tau_l_hat_peak_nm'], '.2f'):>11}{_fmt(m['tau_l_applied_peak_nm'], '.2f'):>9}"
            f"{m['q6_max_rad']:>8.3f}{m['qp_failures']:>9d}{m['step_time_us']['median']:>9.1f}"
        )
    for m in results:
        if "grasp_time_s" in m:  # the grasp lifecycle's own metrics
            lines.append(
                f"{m['scenario']}: grasp {_fmt(m['grasp_time_s'], '.2f')} s, contact peak"
                f" {_fmt(m['contact_peak_ratio'], '.2f')}x target, lift slip {_fmt(m['lift_slip_mm'], '.2f')} mm,"
                f" placed {_fmt(m['place_error_mm'], '.2f')} mm off, release clearance"
                f" {_fmt(m['release_clearance_mm'], '.1f')} mm, dropped {m['box_dropped']},"
                f" mode failures {m['mode_failures']}"
            )
    return "\n".join(lines)


def run(names=DEMO_SCENARIOS, controller: str = "c", out: Path = OUT) -> list[dict]:
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for name in names:
        scenario = scenarios.get(name)
        ctl = controllers.make(controller, scenario)
        try:
            log = runner.run(scenario, ctl)
        finally:
            if hasattr(ctl, "close"):
                ctl.close()
        m = metrics.compute(log, scenario)
        (out / f"{name}.json").write_text(json.dumps(m, indent=2, sort_keys=True) + "\n")
        plots.plot(log, scenario, out / f"{name}.png")
        print(f"{name}: {scenario.duration:g} s simulated, wrote {out / name}.json and .png", flush=True)
        results.append(m)
    return results


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.demo", description=__doc__.splitlines()[0])
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO", help=f"default: {' '.join(DEMO_SCENARIOS)}")
    p.add_argument("--controller", default="c", choices=controllers.names())
    p.add_argument("--out", type=Path, help="directory of the JSON and PNG files (default: results/)")
    p.add_argument("--robot", default=robot.DEFAULT, help=f"one of: {', '.join(robot.known())} (default: %(default)s)")
    args = p.parse_args(argv)
    try:
        robot.select(args.robot)
    except robot.UnknownRobotError as exc:
        p.error(f"argument --robot: {exc}")
    if args.out is None:
        args.out = robot.results_dir()
    unknown = [n for n in args.scenarios if n not in scenarios.SCENARIOS]
    if unknown:
        p.error(f"unknown scenario {unknown[0]!r}; choose from: {', '.join(scenarios.SCENARIOS)}")
    args.scenarios = args.scenarios or list(DEMO_SCENARIOS)
    results = run(args.scenarios, args.controller, args.out)
    print()
    print(table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
