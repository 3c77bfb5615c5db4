"""Copies OSQP's embedded solver sources from the installed, pinned osqp package.

    python -m codegen.emit.osqp_sources DEST

They are not committed: every build takes them from the package (with OSQP's licence).
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import shutil
import sys
from pathlib import Path


def copy_sources(dest: Path) -> Path:
    src = Path(str(importlib.resources.files("osqp.codegen").joinpath("codegen_src")))
    dest = Path(dest)
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    shutil.copytree(src / "src", dest / "src")
    shutil.copytree(src / "inc", dest / "inc")
    dist = importlib.metadata.distribution("osqp")
    licences = [f for f in dist.files or [] if "LICENSE" in f.name.upper()]
    for f in licences:
        shutil.copy(dist.locate_file(f), dest / f.name)
    (dest / "VERSION").write_text(dist.version + "\n")
    return dest


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m codegen.emit.osqp_sources DEST")
    print(f"copied OSQP {importlib.metadata.version('osqp')} embedded sources to {copy_sources(Path(sys.argv[1]))}")
