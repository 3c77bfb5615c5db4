"""Number formatting shared by the URDF and MJCF writers: shortest round-trip repr, so the
files are byte-stable and lose no precision."""

from __future__ import annotations


def num(x: float) -> str:
    x = float(x)
    if x == 0.0:
        return "0"
    return repr(x)


def nums(values) -> str:
    return " ".join(num(v) for v in values)
