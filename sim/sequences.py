"""Recorded controller inputs to replay: the golden closed loop (tests/golden) and a deliberately
infeasible variant of it, for make bench and the tests.

    g = golden()                              # dict of arrays: t, q, dq, tau, wrench (ticks x 2 x 6), params
    h = overloaded(g, cf, mass_kg=8.0)        # the same ticks with a box far too heavy for the cones

Input rows for the C drivers (bench/): q, dq, tau (n each), then both wrenches (12) per tick.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parents[1] / "tests" / "golden" / "closed_loop_inputs.npz"
GRAVITY = 9.81  # [m/s^2]


def golden() -> dict:
    """The golden sequence (NpzFile decompresses on every access: a dict of arrays)."""
    return dict(np.load(GOLDEN))


def overloaded(g: dict, cf, mass_kg: float = 8.0) -> dict:
    """g with the weight of a mass_kg box added to the F/T readings, half on each plate, along
    gravity (base -z) in each sensor's frame. 8 kg needs 39 N of friction per plate where the safe
    cones give mu normal_force_max (12 N at the defaults): the friction QP (9) has no solution
    on any tick. Moments are left as measured."""
    out = {k: np.array(v, copy=True) for k, v in g.items()}
    share = np.array([0.0, 0.0, -0.5 * mass_kg * GRAVITY])
    frames = cf.spec.robot.ft_frames
    for k, q in enumerate(out["q"]):
        for side, frame in enumerate(frames):
            _, R = cf.robot.frame[frame](q)
            out["wrench"][k, side, :3] += np.array(R).T @ share
    return out


def input_rows(g: dict) -> np.ndarray:
    """ticks x (3 n + 12) rows of q, dq, tau and the two wrenches, the C drivers' input format."""
    n_ticks = len(g["q"])
    return np.hstack([g["q"], g["dq"], g["tau"], g["wrench"].reshape(n_ticks, 12)])
