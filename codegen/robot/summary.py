"""Prints a summary of a robot spec's model and its symbolic robot layer.

    python -m codegen.robot.summary MODULE:FUNCTION     e.g. models.walkerx.robot:robot_spec

MODULE:FUNCTION returns a RobotSpec; codegen/ is handed the spec, it never looks one up.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import pinocchio as pin

from codegen.robot.exporter import build_exporter
from codegen.robot.functions import load
from codegen.robot.spec import RobotSpec
from codegen.spec_reference import spec_from_reference


def _eval_us(f, args, repeat=200) -> float:
    f(*args)
    t0 = time.perf_counter()
    for _ in range(repeat):
        f(*args)
    return (time.perf_counter() - t0) / repeat * 1e6


def summary(spec: RobotSpec) -> str:
    build = build_exporter()
    t0 = time.perf_counter()
    robot = load(spec)
    load_s = time.perf_counter() - t0
    model = pin.buildModelFromUrdf(str(spec.urdf))
    lim = robot.limits
    lines = [f"robot {model.name}: {robot.n} joints, URDF {spec.urdf}", ""]
    lines.append(f"{'joint':<12}{'lower':>8}{'upper':>8}{'vel':>6}{'effort':>8}{'armature':>10}{'link mass':>11}")
    for k, name in enumerate(spec.joints):
        jid = model.getJointId(name)
        arm = spec.armature[k] if spec.armature else 0.0
        lines.append(
            f"{name:<12}{lim.lower[k]:>8.3f}{lim.upper[k]:>8.3f}{lim.velocity[k]:>6.1f}{lim.effort[k]:>8.1f}"
            f"{arm:>10.3f}{model.inertias[jid].mass:>11.3f}"
        )
    lines.append(
        f"total moving mass {sum(model.inertias[j].mass for j in range(1, model.njoints)):.3f} kg"
        " (fixed links, such as F/T sensors and plates, merged into the link of their joint)"
    )
    lines += ["", "frames (placement at q = 0, base frame):"]
    q0 = np.zeros(robot.n)
    for name in spec.frames:
        p, R = robot.frame[name](q0)
        x = np.array(R)[:, 0]
        lines.append(f"  {name:<14} p = {np.round(np.array(p).ravel(), 4)}  x-axis = {np.round(x, 3)}")
    st = robot.stats
    built = f"built in {build['seconds']:.1f} s" if build["built"] else "cached"
    lines += [
        "",
        f"exporter: {built}; export {st['export_seconds'] * 1e3:.0f} ms "
        f"(load {st['timing_ms']['load']:.0f} ms, kinematics {st['timing_ms']['kinematics']:.0f} ms, "
        f"dynamics {st['timing_ms']['dynamics']:.0f} ms); load in Python {load_s * 1e3:.0f} ms",
        "",
        f"{'Function':<26}{'SX instr.':>10}{'eval [us]':>11}  (casadi VM from Python, call overhead included)",
    ]
    rng = np.random.default_rng(0)
    q, v = rng.uniform(lim.lower, lim.upper), rng.uniform(-1, 1, robot.n)
    for f in robot.functions():
        args = (q, v) if f.n_in() == 2 else (q,)
        lines.append(f"{f.name():<26}{f.n_instructions():>10}{_eval_us(f, args):>11.1f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", help="MODULE:FUNCTION returning a RobotSpec")
    args = parser.parse_args(argv)
    print(summary(spec_from_reference(args.spec)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
