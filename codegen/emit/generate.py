"""make generate: spec -> generated/<robot>/, byte-identical on every run.

    python -m codegen.emit.generate MODULE:FUNCTION [--out DIR] [--check]

MODULE:FUNCTION returns a ControllerSpec. --check writes into a temporary folder and compares
with DIR file by file (exit 1 and a list of differences if anything differs).
"""

from __future__ import annotations

import argparse
import filecmp
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import casadi
import osqp

from codegen.control import io_structs
from codegen.control.spec import ControllerSpec, SpecError
from codegen.control.stages import QP_NAMES, build
from codegen.emit import casadi_code, config_code, io_code, osqp_code
from codegen.emit.stamp import GENERATOR, VERSION, stamp
from codegen.robot.functions import load
from codegen.spec_reference import spec_from_reference


def generate(spec: ControllerSpec, out: Path) -> list[Path]:
    """Writes every generated file into `out` (created; stale files removed); returns them."""
    cf = build(spec, load(spec.robot))
    out.mkdir(parents=True, exist_ok=True)
    for old in out.iterdir():
        if old.is_file():
            old.unlink()
    files = casadi_code.generate(cf, out)
    qp_settings = osqp_code.settings(spec.qp_solver)
    shapes = config_code.qp_shapes(cf)
    for name, shape in shapes.items():
        qp_shape = osqp_code.QPShape(name, shape["n"], shape["m"], shape["P"], shape["A"])
        files += osqp_code.generate_workspaces(qp_shape, out, qp_settings, spec.name, spec.instances)
    files += osqp_code.generate_pool(spec.name, QP_NAMES, spec.instances, out, shapes, qp_settings)
    files += config_code.generate(cf, out)
    files += io_code.generate(spec.name, cf.u, cf.y, cf.robot.n, len(QP_NAMES), out)
    files = sorted(set(files))
    h = spec.hash()
    for path in files:
        path.write_text(stamp(path.read_text(), h))
    manifest = {
        "generator": f"{GENERATOR} {VERSION}",
        "robot": spec.name,
        "symbol_prefix": f"{spec.name}_",
        "instances": spec.instances,
        "spec_hash": h,
        "casadi": casadi.__version__,
        "osqp": osqp.__version__,
        "qp_solver": spec.qp_solver,
        "osqp_settings": osqp_code.settings(spec.qp_solver),
        "dimensions": {"n": cf.robot.n, "nu": cf.u.size, "nx": cf.x.size, "np": cf.p.size, "ny": cf.y.size},
        "layouts": {
            lay.name: {b.name: [lay.offset(b.name), b.shape[0], b.shape[1]] for b in lay.blocks}
            for lay in (cf.u, cf.x, cf.p, cf.y)
        },
        # CtlInput, CtlOutput (<name>_io.h): the members in order, for bindings (sim/ctl_library.py)
        "structs": io_structs.manifest(cf.u, cf.y, cf.robot.n, len(QP_NAMES)),
        "files": {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in files},
    }
    manifest_path = out / "manifest.json"
    manifest_path.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return files + [manifest_path]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", help="MODULE:FUNCTION returning a ControllerSpec")
    parser.add_argument("--out", type=Path, help="output folder (default generated/<robot>)")
    parser.add_argument("--check", action="store_true", help="compare a fresh generation with --out")
    args = parser.parse_args(argv)
    try:
        spec = spec_from_reference(args.spec)
    except SpecError as exc:
        print(f"generate: invalid spec: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path("generated") / spec.name
    if not args.check:
        files = generate(spec, out)
        print(f"generated {len(files)} files into {out} (spec {spec.hash()[:16]})")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Path(tmp) / spec.name
        generate(spec, fresh)
        names = sorted({p.name for p in fresh.iterdir()} | ({p.name for p in out.iterdir()} if out.exists() else set()))
        bad = [
            n
            for n in names
            if not (out / n).exists() or not (fresh / n).exists() or not filecmp.cmp(out / n, fresh / n, shallow=False)
        ]
        if bad:
            print(
                f"check-generated: {len(bad)} files differ from a fresh generation: {', '.join(bad)}", file=sys.stderr
            )
            return 1
        print(f"check-generated: {len(names)} files in {out} match a fresh generation")
    return 0


if __name__ == "__main__":
    sys.exit(main())
