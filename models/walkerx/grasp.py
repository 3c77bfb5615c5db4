"""The nominal clamping posture: both contact frames on the side faces of the box, and the open
postures around it (the plates moved out along their normals: pick-place's start).

Solved on the URDF with Pinocchio by bounded least squares, first near a relaxed arm posture,
then exactly on the faces, then rounded to 1e-6 rad so that the written files are stable.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from models import clamp_grasp

BOX_CENTRE = np.array([0.225, 0.0, -0.10])  # in the torso frame [m]
BOX_SIZE = (0.15, 0.28, 0.15)  # x, y (between the plates), z [m]
BOX_MASS = 0.4  # [kg]

# Contact frame axes at the grasp (columns x, y, z): x out of the box, z against the hand axis.
CONTACT_ROTATION = {
    "left": np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
    "right": np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
}
RELAXED = {  # j1..j7 [rad], left arm; the right one is its mirror
    "left": [-0.6, 0.15, -0.3, -1.4, 0.0, 0.0, 0.0],
    "right": [-0.6, -0.15, 0.3, -1.4, 0.0, 0.0, 0.0],
}


def contact_targets(opening: float = 0.0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """side -> (position [m], rotation) of its contact frame on the box face, moved `opening` [m]
    out of the box along the frame's x axis (the plate normal out of the object)."""
    return clamp_grasp.contact_targets(BOX_CENTRE, BOX_SIZE, CONTACT_ROTATION, opening)


def grasp_posture(urdf_text: str, joint_names: list[str], opening: float = 0.0) -> np.ndarray:
    """Joint angles [rad] (in `joint_names` order) that put both contact frames on the box faces,
    or `opening` [m] out from them along their normals."""
    model = pin.buildModelFromXML(urdf_text)
    data = model.createData()
    idx = [model.joints[model.getJointId(n)].idx_q for n in joint_names]
    relaxed = np.zeros(model.nq)
    for side in ("left", "right"):
        for k in range(7):
            relaxed[idx[joint_names.index(f"{side}_j{k + 1}")]] = RELAXED[side][k]
    targets = {model.getFrameId(f"{side}_contact"): pin.SE3(R, p) for side, (p, R) in contact_targets(opening).items()}
    lo, hi = model.lowerPositionLimit + 0.05, model.upperPositionLimit - 0.05

    def pose_error(q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(model, data, q)
        return np.concatenate([pin.log6(data.oMf[fid].actInv(t)).vector for fid, t in targets.items()])

    # First near the relaxed posture, then exactly on the faces from there.
    rough = least_squares(lambda q: np.concatenate([pose_error(q), 1e-2 * (q - relaxed)]), relaxed, bounds=(lo, hi))
    fine = least_squares(pose_error, rough.x, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if np.abs(fine.fun).max() > 1e-7:
        raise RuntimeError(f"no grasp posture within the joint limits: pose error {np.abs(fine.fun).max():.3e}")
    q = fine.x
    return np.round(np.array([q[i] for i in idx]), 6)


def box_pose(urdf_text: str, joint_names: list[str], q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Box centre [m] and orientation (w, x, y, z) midway between the two contact frames at q."""
    model = pin.buildModelFromXML(urdf_text)
    data = model.createData()
    qp = np.zeros(model.nq)
    for n, v in zip(joint_names, q):
        qp[model.joints[model.getJointId(n)].idx_q] = v
    pin.framesForwardKinematics(model, data, qp)
    pl = data.oMf[model.getFrameId("left_contact")].translation
    pr = data.oMf[model.getFrameId("right_contact")].translation
    return np.round((pl + pr) / 2, 6), np.array([1.0, 0.0, 0.0, 0.0])
