"""What every robot's grasp shares: the contact frames on the box faces, the posture that puts
them there (solved on the robot's own controller model), and files made from the models under
build/ written only when their text changes (the spec hashes the URDF's content)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def contact_targets(box_centre, box_size, rotations: dict, opening: float = 0.0) -> dict:
    """side -> (position [m], rotation) of its contact frame on the box face (the left one at +y
    of the box centre, the right one at -y), moved `opening` [m] out of the box along the frame's
    x axis (the plate normal out of the object). rotations: side -> the frame's axes (3, 3)."""
    out = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        p = np.asarray(box_centre, float) + np.array([0.0, sign * box_size[1] / 2, 0.0])
        out[side] = (p + opening * rotations[side][:, 0], rotations[side])
    return out


def solve_posture(spec, targets: dict, start, margin: float = 0.05) -> np.ndarray:
    """Joint angles [rad] in the RobotSpec's order that put its contact frames on `targets`
    (side -> (position, rotation)), at least `margin` [rad] inside the limits: bounded least
    squares, first near `start`, then exactly on the targets, rounded to 1e-6 rad so that what is
    written from it stays stable."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    model, idx = spec.numeric_model()
    data = model.createData()
    frames = {model.getFrameId(f"{side}_contact"): pin.SE3(R, p) for side, (p, R) in targets.items()}
    lo, hi = model.lowerPositionLimit[idx] + margin, model.upperPositionLimit[idx] - margin
    start = np.asarray(start, float)

    def pose_error(q: np.ndarray) -> np.ndarray:
        qp = pin.neutral(model)
        qp[idx] = q
        pin.framesForwardKinematics(model, data, qp)
        return np.concatenate([pin.log6(data.oMf[fid].actInv(t)).vector for fid, t in frames.items()])

    rough = least_squares(lambda q: np.concatenate([pose_error(q), 1e-2 * (q - start)]), start, bounds=(lo, hi))
    fine = least_squares(pose_error, rough.x, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if np.abs(fine.fun).max() > 1e-7:
        raise RuntimeError(f"no grasp posture within the joint limits: pose error {np.abs(fine.fun).max():.3e}")
    return np.round(fine.x, 6)


def write_if_changed(path: Path, text: str) -> Path:
    """`path` holding `text`, rewritten (atomically) only when missing or different."""
    path = Path(path)
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path
