"""Baxter's nominal grasp: both contact frames on the side faces of the box in front of it, and
the open postures around it (the plates moved out along their normals: pick-place's start).

    python -m models.baxter.grasp      solve the posture again and print it (NOMINAL_Q)

NOMINAL_Q is committed (the spec hashes it); tests/test_baxter.py checks that it still puts the
contact frames on the faces and is the solver's. Solved on the composed URDF with Pinocchio
(RobotSpec.numeric_model: head and fingers locked) by bounded least squares, first near START,
then exactly on the faces, rounded to 1e-6 rad.

The box (base frame: Baxter's `base`, x forward, z up): centre BOX_CENTRE, 0.20 m below the
shoulders' s1 axes and 0.60 m in front of the torso, the plates' faces BOX_SIZE[1] apart along
y, each gripper pointing at the box horizontally (its z axis along -+y) with its x axis up.
The arms reach it with the elbows out and down, every joint at least MIN_MARGIN from its
limits (tests/test_baxter.py).
"""

from __future__ import annotations

import functools

import numpy as np

from models import clamp_grasp

BOX_CENTRE = np.array([0.60, 0.0, 0.20])  # in the base frame [m]
BOX_SIZE = (0.15, 0.28, 0.15)  # x, y (between the plates), z [m]
BOX_MASS = 0.4  # [kg]
MIN_MARGIN = 0.3  # [rad] every joint at least this far from its limits at the grasp

# Contact frame axes at the grasp (columns x, y, z): x out of the box (towards its arm), z up.
CONTACT_ROTATION = {
    "left": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    "right": np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
}
# The solver's start, left arm (s0, s1, e0, e1, w0, w1, w2) [rad]; the right one mirrors it
# (the joints about axes in the arm's mirror plane keep their sign, the others flip).
START = {"left": (0.0, -0.6, -1.2, 1.6, 0.6, 1.0, 0.0), "right": (0.0, -0.6, 1.2, 1.6, -0.6, 1.0, 0.0)}

NOMINAL_Q = (
    0.370758, -0.102434, -0.984097, 1.452814, -0.310631, 1.395363, -0.996569,
    -0.370758, -0.102434, 0.984097, 1.452814, 0.310631, 1.395363, 0.996569,
)  # fmt: skip


def contact_targets(opening: float = 0.0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """side -> (position [m], rotation) of its contact frame on the box face, moved `opening` [m]
    out of the box along the frame's x axis (the plate normal out of the object)."""
    return clamp_grasp.contact_targets(BOX_CENTRE, BOX_SIZE, CONTACT_ROTATION, opening)


def solve(opening: float = 0.0, start=None) -> np.ndarray:
    """Joint angles [rad] (the spec's order) that put both contact frames on the box faces, or
    `opening` [m] out from them along their normals."""
    from models.baxter.robot import robot_spec

    start = start if start is not None else START["left"] + START["right"]
    return clamp_grasp.solve_posture(robot_spec(nominal=False), contact_targets(opening), start)


@functools.lru_cache(maxsize=8)
def open_posture(opening: float) -> np.ndarray:
    """(14,) joint angles [rad] with both plates `opening` [m] out from the box faces, solved
    from the nominal grasp (the same arm configuration)."""
    if opening == 0.0:
        return np.array(NOMINAL_Q)
    return solve(opening, start=NOMINAL_Q)


if __name__ == "__main__":
    q = solve()
    print("NOMINAL_Q = (")
    for side in range(2):
        print("    " + " ".join(f"{float(v)!r}," for v in q[7 * side : 7 * side + 7]))
    print(")  # fmt: skip")
