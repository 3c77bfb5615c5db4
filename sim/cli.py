"""`python -m sim`: list the scenarios, run one closed loop, write its metrics and plot.

python -m sim list [--robot NAME]
python -m sim run SCENARIO [--robot NAME] [--controller NAME] [--json PATH] [--plot PATH]
                           [--duration S] [--seed N] [--noise [none|typical|NAME]] [--quiet]
                           [--mu MU] [--box-mass KG] [--push-scale S] [--push-direction X,Y,Z]
                           [--arm-push-scale S] [--latency-ms N] [--set NAME=VALUE ...]
python -m sim sweep CAMPAIGN [--robot NAME] [--workers N] [--ray [ADDRESS]] [--out DIR] [--resume] [--quiet]

--robot: the robot (models/<NAME>/sim_robot.py; default walkerx): its scene, its generated
controller (generated/<NAME>, build/<NAME>/libctl.so: `make lib ROBOT=<NAME>`), its scenarios.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sim import controllers, robot, scenarios
from sim.sensors import NOISE_SETS

PROGRESS_FROM = 2.0  # [s] simulated: runs at least this long show a progress bar


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m sim", description="MuJoCo closed-loop scenarios of the clamping controller"
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="{list,run,sweep}")
    lst = sub.add_parser("list", help="list the scenarios and controllers")
    r = sub.add_parser("run", help="run one scenario closed loop")
    r.add_argument(
        "scenario",
        metavar="SCENARIO",
        choices=scenarios.NAMES,
        help=f"one of: {', '.join(scenarios.NAMES)}",
    )
    for q in (lst, r):
        _robot_option(q)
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
    r.add_argument(
        "--noise",
        nargs="?",
        const="typical",
        default="none",
        choices=list(NOISE_SETS),
        help="sensor noise and bias set, seeded by --seed (alone: typical; default: none)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    v = r.add_argument_group("variant (the true world and the controller's tunables; recorded in the JSON)")
    v.add_argument("--mu", type=float, metavar="MU", help="true pad friction in MuJoCo (the controller keeps its mu)")
    v.add_argument("--box-mass", type=float, metavar="KG", help="the box's own mass [kg] (inertia scaled with it)")
    v.add_argument("--push-scale", type=float, default=1.0, metavar="S", help="scale every box push (default 1)")
    v.add_argument("--push-direction", metavar="X,Y,Z", help="every box push along this direction (base axes)")
    v.add_argument("--arm-push-scale", type=float, default=1.0, metavar="S", help="scale every arm push (default 1)")
    v.add_argument("--latency-ms", type=int, default=0, metavar="N", help="sensor-to-command latency [ticks = ms]")
    v.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="a controller parameter by its spec name"
    )
    w = sub.add_parser("sweep", help="run a campaign of variants and write its table and plots")
    w.add_argument("campaign", metavar="CAMPAIGN", help="a campaign name (campaigns/NAME.toml) or a TOML file")
    w.add_argument("--workers", type=int, metavar="N", help="worker processes (default: the CPU count)")
    w.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="on Ray (local, or the cluster at ADDRESS)",
    )
    w.add_argument("--out", type=Path, metavar="DIR", help="results folder (default: results/CAMPAIGN)")
    w.add_argument("--resume", action="store_true", help="keep the rows in DIR and run only the missing runs")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    _robot_option(w)
    return p


def _robot_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        default=robot.DEFAULT,
        metavar="NAME",
        help=f"the robot, one of: {', '.join(robot.known())} (default: %(default)s)",
    )


def _list() -> int:
    width = max(len(n) for n in scenarios.SCENARIOS)
    print(f"scenarios of {robot.active().name}:")
    for name, s in scenarios.SCENARIOS.items():
        print(f"  {name:<{width}}  {s.duration:5.1f} s  {s.description}")
    print(f"controllers: {', '.join(controllers.names())} (default {controllers.default()})")
    return 0


def _variant(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The Variant the options describe; a bad value is a usage error naming it and its range."""
    from sim.paper_controller import spec_for
    from sim.variant import Variant, VariantError, parse_params

    try:
        direction = None
        if args.push_direction is not None:
            try:
                direction = tuple(float(x) for x in args.push_direction.split(","))
            except ValueError:
                raise VariantError(f"push_direction: {args.push_direction!r} is not X,Y,Z") from None
        params = parse_params(args.set, spec_for(scenarios.get(args.scenario))) if args.set else ()
        return Variant(
            mu=args.mu,
            box_mass=args.box_mass,
            push_scale=args.push_scale,
            push_direction=direction,
            arm_push_scale=args.arm_push_scale,
            noise=args.noise,
            latency_ms=args.latency_ms,
            params=params,
            seed=args.seed,
        )
    except VariantError as exc:
        parser.error(f"variant: {exc}")


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from sim import experiment, metrics, plots
    from sim.ctl_library import CtlError
    from sim.progress import ProgressBar

    scenario = scenarios.get(args.scenario)
    if args.duration is not None and not args.duration > 0:
        parser.error(f"argument --duration: must be > 0 s, got {args.duration}")
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        parser.error(f"argument --plot: the figure is a PNG, give a path ending in .png (got {args.plot})")
    variant = _variant(args, parser)
    duration = scenario.duration if args.duration is None else args.duration
    bar = None
    if not args.quiet and duration >= PROGRESS_FROM:
        bar = ProgressBar(f"{scenario.name} ({args.controller}, {duration:g} s)")
    try:
        run = experiment.run(args.scenario, args.controller, variant, duration, progress=bar)
    except CtlError as exc:  # no library, or one of another spec: what to build, not a traceback
        parser.exit(2, f"sim run: error: {exc}\n")
    result, log, scenario = run.metrics, run.log, run.scenario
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
    try:
        robot.select(args.robot)
    except robot.UnknownRobotError as exc:
        parser.error(f"argument --robot: {exc}")
    if args.command == "run" and args.scenario not in scenarios.SCENARIOS:
        parser.error(f"argument SCENARIO: robot {args.robot} has no {args.scenario!r}; choose from: "
                     f"{', '.join(scenarios.SCENARIOS)}")  # fmt: skip
    if args.command == "list":
        return _list()
    if args.command == "sweep":
        from sim import sweep

        return sweep.main(args, parser)
    return _run(args, parser)
