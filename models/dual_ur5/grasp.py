"""The dual UR5's nominal grasp: both contact frames on the side faces of the box between them.

    python -m models.dual_ur5.grasp      solve the posture again and print it (NOMINAL_Q)

NOMINAL_Q is committed (the spec hashes it); tests/test_dual_ur5.py checks that it still puts
the contact frames on the faces. Solved on the composed URDF with Pinocchio (bounded least
squares from an elbow-up start, then exactly on the faces, rounded to 1e-6 rad).
"""

from __future__ import annotations

import numpy as np

from models import clamp_grasp

BOX_CENTRE = np.array([0.0, 0.0, 0.30])  # in the world frame [m]
BOX_SIZE = (0.15, 0.28, 0.15)  # x, y (between the plates), z [m]
BOX_MASS = 0.4  # [kg]

# Contact frame axes at the grasp (columns x, y, z): x out of the box (towards its arm), z up.
CONTACT_ROTATION = {
    "left": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    "right": np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
}
# An elbow-up start for each arm (its base faces the box): pan, lift, elbow, wrist 1-3 [rad].
START = (0.0, -1.2, 1.6, -0.4, 1.57, 0.0)

NOMINAL_Q = (
    -0.499924, -2.020461, 2.218726, -0.198265, 1.070872, 1.570796,
    -0.499924, -2.020461, 2.218726, -0.198265, 1.070872, 1.570796,
)  # fmt: skip


def contact_targets(opening: float = 0.0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """side -> (position [m], rotation) of its contact frame on the box face, moved `opening` [m]
    out of the box along the frame's x axis."""
    return clamp_grasp.contact_targets(BOX_CENTRE, BOX_SIZE, CONTACT_ROTATION, opening)


def solve(opening: float = 0.0) -> np.ndarray:
    """Joint angles [rad] (the spec's order) that put both contact frames on the box faces."""
    from models.dual_ur5.robot import robot_spec

    return clamp_grasp.solve_posture(robot_spec(nominal=False), contact_targets(opening), START * 2)


if __name__ == "__main__":
    q = solve()
    print("NOMINAL_Q = (")
    for side in range(2):
        print("    " + " ".join(f"{float(v)!r}," for v in q[6 * side : 6 * side + 6]))
    print(")  # fmt: skip")
