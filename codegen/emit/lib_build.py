"""The C controller of a spec generated and built outside generated/: another variant beside the
committed one (the tests and make bench build the qp_solver='osqp' one this way).

    python -m codegen.emit.lib_build MODULE:FUNCTION --out build/osqp-mode [--qp-solver osqp]

OUT/gen holds the generated sources, OUT/libctl.a and OUT/libctl.so the library (runtime_c's
Makefile, the same flags as make lib); the generation is skipped when OUT/gen already holds this
spec's (same manifest spec hash).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

from codegen.control.spec import ControllerSpec
from codegen.emit.generate import generate
from codegen.emit.osqp_sources import copy_sources
from codegen.spec_reference import spec_from_reference

ROOT = Path(__file__).resolve().parents[2]
OSQP = ROOT / "build" / "osqp"


def _generated_for(spec: ControllerSpec, gen: Path) -> bool:
    manifest = gen / "manifest.json"
    return manifest.exists() and json.loads(manifest.read_text())["spec_hash"] == spec.hash()


def build_library(spec: ControllerSpec, out: Path, cflags: str = "-O3", gen: Path | None = None) -> Path:
    """Generates spec into gen (default out/gen; unless it is there) and builds out/libctl.{a,so}
    with cflags (runtime_c/Makefile's OPT: one set of flags per out, make does not see a change);
    returns out/libctl.so."""
    out = Path(out).resolve()
    gen = Path(gen).resolve() if gen else out / "gen"
    if not _generated_for(spec, gen):
        generate(spec, gen)
    if not (OSQP / "VERSION").exists():
        copy_sources(OSQP)
    subprocess.run(
        ["make", "-s", "-C", str(ROOT / "runtime_c"), "-j2", f"GEN={gen}", f"OSQP={OSQP}", f"OUT={out}",
         f"OPT={cflags}", f"{out}/libctl.a", f"{out}/libctl.so"],
        check=True,
    )  # fmt: skip
    return out / "libctl.so"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", help="MODULE:FUNCTION returning a ControllerSpec")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--qp-solver", help="replace the spec's qp_solver")
    args = parser.parse_args(argv)
    spec = spec_from_reference(args.spec)
    if args.qp_solver:
        spec = dataclasses.replace(spec, qp_solver=args.qp_solver)
        spec.validate()
    print(f"built {build_library(spec, args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
