"""The deploy bundle: everything the robot PC needs to build and run the controller process.

    python -m deploy.bundle [--out build/walkerx-runtime.tar.gz] [--runtime build/runtime/ctl_runtime]

The tarball holds one folder, walkerx-runtime/, with src/generated/walkerx, src/runtime_c (less
the FMU adapter), OSQP's embedded sources copied from the installed osqp package (with its
licence), a README for the robot PC, a Makefile and build.sh, a default config (written by the
built ctl_runtime --print-config) and BUNDLE.json (versions, file hashes). It builds with a C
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
GENERATED = ROOT / "generated" / "walkerx"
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


def contents(runtime: Path) -> dict[str, bytes]:
    """Archive path (under walkerx-runtime/) -> bytes."""
    manifest = json.loads((GENERATED / "manifest.json").read_text())
    robot = manifest["robot"]
    files: dict[str, bytes] = {}
    for p in _files(GENERATED):
        files[f"src/generated/walkerx/{p.relative_to(GENERATED)}"] = p.read_bytes()
    for p in _files(RUNTIME_C, EXCLUDE):
        files[f"src/runtime_c/{p.relative_to(RUNTIME_C)}"] = p.read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        osqp = copy_sources(Path(tmp) / "osqp")
        for p in _files(osqp):
            files[f"src/osqp/{p.relative_to(osqp)}"] = p.read_bytes()
        osqp_version = (osqp / "VERSION").read_text().strip()
    if not any(name.startswith("src/osqp/LICENSE") for name in files):
        raise RuntimeError("the osqp package carries no LICENSE file to bundle")
    files["Makefile"] = (HERE / "Makefile.bundle").read_bytes()
    files["build.sh"] = (HERE / "build.sh").read_bytes()
    readme = (HERE / "README.robot.md").read_text()
    files["README.md"] = (
        readme.replace("{robot}", robot).replace("{spec_hash}", manifest["spec_hash"]).replace("{osqp}", osqp_version)
    ).encode()
    files["walkerx.cfg"] = subprocess.run([str(runtime), "--print-config"], check=True, capture_output=True).stdout
    info = {
        "spec_hash": manifest["spec_hash"],
        "osqp": osqp_version,
        "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())},
    }
    files["BUNDLE.json"] = (json.dumps(info, indent=1, sort_keys=True) + "\n").encode()
    return files


def write(out: Path, runtime: Path, top: str = "walkerx-runtime") -> Path:
    files = contents(runtime)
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
    p.add_argument("--out", type=Path, default=ROOT / "build" / "walkerx-runtime.tar.gz")
    p.add_argument("--runtime", type=Path, default=ROOT / "build" / "runtime" / "ctl_runtime")
    args = p.parse_args(argv)
    if not args.runtime.exists():
        sys.exit(f"{args.runtime} not found: run `make runtime` first")
    out = write(args.out, args.runtime)
    print(f"wrote {out} ({out.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
