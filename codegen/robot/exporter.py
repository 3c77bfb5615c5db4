"""Builds the C++ exporter (once, cached under build/) and runs it on a RobotSpec (cached too).

    python -m codegen.robot.exporter --build    build the exporter only

The exporter binary is rebuilt only when its sources change (their hash is stamped next to
it); an export is redone only when the spec, the URDF or the exporter change.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

from codegen.robot.spec import RobotSpec

SOURCE_DIR = Path(__file__).resolve().parent / "exporter"
ROOT = SOURCE_DIR.parents[2]
BUILD_DIR = ROOT / "build" / "exporter"
EXPORT_DIR = ROOT / "build" / "robot"
BINARY = BUILD_DIR / "robot_exporter"


class ExporterError(RuntimeError):
    """The exporter failed to build or rejected its input."""


def source_hash() -> str:
    h = hashlib.sha256()
    for path in sorted(SOURCE_DIR.iterdir()):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def build_exporter(verbose: bool = False) -> dict:
    """Builds the exporter if its sources changed; returns {'built': bool, 'seconds': float}."""
    stamp = BUILD_DIR / "source.sha256"
    want = source_hash()
    if BINARY.exists() and stamp.exists() and stamp.read_text() == want:
        return {"built": False, "seconds": 0.0}
    import casadi

    site = Path(sysconfig.get_paths()["purelib"])
    prefix = f"{site / 'cmeel.prefix'};{Path(casadi.__file__).parent}"
    t0 = time.perf_counter()
    out = None if verbose else subprocess.PIPE
    for cmd in (
        [
            "cmake",
            "-S",
            str(SOURCE_DIR),
            "-B",
            str(BUILD_DIR),
            f"-DCMAKE_PREFIX_PATH={prefix}",
            "-DCMAKE_BUILD_TYPE=Release",
        ],
        ["cmake", "--build", str(BUILD_DIR), "-j2"],
    ):
        print(f"exporter: {' '.join(cmd[:3])} ... (about 2 min the first time)", file=sys.stderr)
        proc = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, text=True)
        if proc.returncode != 0:
            raise ExporterError(f"exporter build failed ({' '.join(cmd)}):\n{(proc.stdout or '')[-4000:]}")
    stamp.write_text(want)
    return {"built": True, "seconds": time.perf_counter() - t0}


def export(spec: RobotSpec) -> Path:
    """Runs the exporter on `spec`; returns the folder of saved Functions and stats.json."""
    spec.validate()
    build = build_exporter()
    key = hashlib.sha256((spec.to_json() + source_hash()).encode()).hexdigest()[:16]
    folder = EXPORT_DIR / key
    stats_path = folder / "stats.json"
    if stats_path.exists():
        return folder
    tmp = folder.with_name(folder.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    cmd = [str(BINARY), str(spec.urdf), str(tmp), ",".join(spec.joints), ",".join(spec.frames)]
    if spec.armature:
        cmd.append(",".join(repr(float(a)) for a in spec.armature))
    cmd += spec.exporter_args()  # locked joints' values, offset frames
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise ExporterError(proc.stderr.strip() or f"exporter exited with {proc.returncode}")
    lines = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    stats = {
        "instructions": {d["function"]: d["instructions"] for d in lines if "function" in d},
        "timing_ms": next(d["timing_ms"] for d in lines if "timing_ms" in d),
        "export_seconds": seconds,
        "exporter_build_seconds": build["seconds"],
    }
    (tmp / "stats.json").write_text(json.dumps(stats, indent=2, sort_keys=True))
    shutil.rmtree(folder, ignore_errors=True)
    tmp.rename(folder)
    return folder


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="build the robot-layer exporter")
    parser.add_argument("--build", action="store_true", help="build (if its sources changed) and exit")
    args = parser.parse_args(argv)
    if args.build:
        info = build_exporter(verbose=True)
        state = f"built in {info['seconds']:.1f} s" if info["built"] else "up to date"
        print(f"exporter {state}: {BINARY}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
