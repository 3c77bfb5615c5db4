"""The deploy bundle: everything the robot PC needs to build and run the controller process.

    python -m deploy.bundle [--robot walkerx] [--out build/ROBOT-runtime.tar.gz] [--runtime build/ROBOT/ctl_runtime]

The tarball holds one folder, ROBOT-runtime/, with src/generated/ROBOT, src/runtime_c (less
the FMU adapter), OSQP's embedded sources copied from the installed osqp package (with its
licence), a README for the robot PC, a Makefile and build.sh, a default config ROBOT.cfg (written
by the built ctl_runtime --print-config) and BUNDLE.json (versions, file hashes). It builds with a C
compiler and make alone. The archive is reproducible: sorted entries, fixed times and owners.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import io
import json
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from codegen.emit.osqp_sources import copy_sources

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
GENERATED = ROOT / "generated"
DEFAULT_ROBOT = "walkerx"
RUNTIME_C = ROOT / "runtime_c"
EXCLUDE = ("fmu", "fuzz")  # runtime_c/ folders the robot PC does not build
MTIME = 1704067200  # 2024-01-01, for every entry


def _files(src: Path, exclude: tuple[str, ...] = ()) -> list[Path]:
    out = []
    for p in sorted(src.rglob("*")):
        rel = p.relative_to(src)
        if p.is_file() and rel.parts[0] not in exclude and "__pycache__" not in rel.parts:
            out.append(p)
    return out


def contents(runtime: Path, name: str = DEFAULT_ROBOT) -> dict[str, bytes]:
    """Archive path (under <name>-runtime/) -> bytes, for the controller generated in generated/<name>."""
    generated = GENERATED / name
    manifest = json.loads((generated / "manifest.json").read_text())
    files: dict[str, bytes] = {}
    for p in _files(generated):
        files[f"src/generated/{name}/{p.relative_to(generated)}"] = p.read_bytes()
    for p in _files(RUNTIME_C, EXCLUDE):
        files[f"src/runtime_c/{p.relative_to(RUNTIME_C)}"] = p.read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        osqp = copy_sources(Path(tmp) / "osqp")
        for p in _files(osqp):
            files[f"src/osqp/{p.relative_to(osqp)}"] = p.read_bytes()
        osqp_version = (osqp / "VERSION").read_text().strip()
    if not any(name.startswith("src/osqp/LICENSE") for name in files):
        raise RuntimeError("the osqp package carries no LICENSE file to bundle")
    files["Makefile"] = (HERE / "Makefile.bundle").read_text().replace("{robot}", name).encode()
    files["build.sh"] = (HERE / "build.sh").read_bytes()
    readme = (HERE / "README.robot.md").read_text()
    files["README.md"] = (
        readme.replace("{robot}", name).replace("{spec_hash}", manifest["spec_hash"]).replace("{osqp}", osqp_version)
    ).encode()
    files[f"{name}.cfg"] = subprocess.run([str(runtime), "--print-config"], check=True, capture_output=True).stdout
    info = {
        "spec_hash": manifest["spec_hash"],
        "osqp": osqp_version,
        "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())},
    }
    files["BUNDLE.json"] = (json.dumps(info, indent=1, sort_keys=True) + "\n").encode()
    return files


def write(out: Path, runtime: Path, name: str = DEFAULT_ROBOT) -> Path:
    files, top = contents(runtime, name), f"{name}-runtime"
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.PAX_FORMAT) as tar:
        dirs = {str(Path(top, *Path(n).parts[:k])) for n in files for k in range(len(Path(n).parts))}
        for d in sorted(dirs):
            info = tarfile.TarInfo(d)
            info.type, info.mode, info.mtime = tarfile.DIRTYPE, 0o755, MTIME
            tar.addfile(info)
        for name in sorted(files):
            data = files[name]
            info = tarfile.TarInfo(f"{top}/{name}")
            info.size, info.mtime = len(data), MTIME
            info.mode = 0o755 if name.endswith(".sh") else 0o644
            tar.addfile(info, io.BytesIO(data))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "wb") as f, gzip.GzipFile(fileobj=f, mode="wb", mtime=0, filename="") as gz:
        gz.write(buf.getvalue())
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m deploy.bundle", description=__doc__.split("\n\n")[0])
    p.add_argument("--robot", default=DEFAULT_ROBOT, help="the controller of generated/ROBOT (default: %(default)s)")
    p.add_argument("--out", type=Path, help="the tarball (default: build/ROBOT-runtime.tar.gz)")
    p.add_argument("--runtime", type=Path, help="the built ctl_runtime (default: build/ROBOT/ctl_runtime)")
    args = p.parse_args(argv)
    if not (GENERATED / args.robot / "manifest.json").exists():
        sys.exit(f"generated/{args.robot} holds no generated controller: run `make generate ROBOT={args.robot}`")
    out = args.out or ROOT / "build" / f"{args.robot}-runtime.tar.gz"
    runtime = args.runtime or ROOT / "build" / args.robot / "ctl_runtime"
    if not runtime.exists():
        sys.exit(f"{runtime} not found: run `make runtime ROBOT={args.robot}` first")
    out = write(out, runtime, args.robot)
    print(f"wrote {out} ({out.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
