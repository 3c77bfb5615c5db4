"""Robots from example-robot-data (the pinned dev dependency), read where pip installed it and
never copied into the repository."""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

PACKAGE = "example-robot-data"


def package_file(relative: str) -> Path:
    """The installed package's file whose path ends with `relative` (e.g.
    "baxter_description/urdf/baxter.urdf"); FileNotFoundError says what to install."""
    try:
        dist = metadata.distribution(PACKAGE)
    except metadata.PackageNotFoundError:
        raise FileNotFoundError(f"{PACKAGE} is not installed: make setup (it is a dev dependency)") from None
    for f in dist.files or ():
        if str(f).endswith(relative):
            return Path(dist.locate_file(f)).resolve()
    raise FileNotFoundError(f"{PACKAGE} {dist.version} has no {relative}")


def origin(relative: str) -> str:
    """ "<package> <version>'s <relative>", for the header of a file composed from it."""
    return f"{PACKAGE} {metadata.version(PACKAGE)}'s {relative}"
