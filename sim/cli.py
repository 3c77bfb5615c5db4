"""`python -m sim`: list the scenarios, run one closed loop, write its metrics and plot.

python -m sim list
python -m sim run SCENARIO [--controller NAME] [--json PATH] [--plot PATH]
                           [--duration S] [--seed N] [--noise] [--quiet]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sim import controllers, scenarios

PROGRESS_FROM = 2.0  # [s] simulated: runs at least this long show a progress bar


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m sim", description="MuJoCo closed-loop scenarios of the clamping controller"
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="{list,run}")
    sub.add_parser("list", help="list the scenarios and controllers")
    r = sub.add_parser("run", help="run one scenario closed loop")
    r.add_argument(
        "scenario",
        metavar="SCENARIO",
        choices=list(scenarios.SCENARIOS),
        help=f"one of: {', '.join(scenarios.SCENARIOS)}",
    )
    r.add_argument(
        "--controller",
        choices=controllers.names(),
        default=controllers.default(),
        help=f"controller backend, one of: {', '.join(controllers.names())} (default: %(default)s)",
    )
    r.add_argument("--json", type=Path, metavar="PATH", help="write the metrics as JSON here")
    r.add_argument("--plot", type=Path, metavar="PATH", help="write the scenario's figure (PNG) here")
    r.add_argument("--duration", type=float, metavar="S", help="simulated time [s] (default: the scenario's)")
    r.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the sensor noise and bias (default: 0)")
    r.add_argument("--noise", action="store_true", help="add typical sensor noise and bias (seeded by --seed)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _list() -> int:
    width = max(len(n) for n in scenarios.SCENARIOS)
    print("scenarios:")
    for name, s in scenarios.SCENARIOS.items():
        print(f"  {name:<{width}}  {s.duration:5.1f} s  {s.description}")
    print(f"controllers: {', '.join(controllers.names())} (default {controllers.default()})")
    return 0


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from sim import metrics, plots, runner
    from sim.progress import ProgressBar
    from sim.sensors import NO_NOISE, TYPICAL_NOISE

    scenario = scenarios.get(args.scenario)
    if args.duration is not None and not args.duration > 0:
        parser.error(f"argument --duration: must be > 0 s, got {args.duration}")
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        parser.error(f"argument --plot: the figure is a PNG, give a path ending in .png (got {args.plot})")
    duration = scenario.duration if args.duration is None else args.duration
    controller = controllers.make(args.controller, scenario)
    bar = None
    if not args.quiet and duration >= PROGRESS_FROM:
        bar = ProgressBar(f"{scenario.name} ({args.controller}, {duration:g} s)")
    noise = TYPICAL_NOISE if args.noise else NO_NOISE
    log = runner.run(scenario, controller, duration, seed=args.seed, noise=noise, progress=bar)
    result = metrics.compute(log, scenario)
    print(metrics.summary(result))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
        print(f"wrote {args.json}")
    if args.plot is not None:
        print(f"wrote {plots.plot(log, scenario, args.plot)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "list":
        return _list()
    return _run(args, parser)
