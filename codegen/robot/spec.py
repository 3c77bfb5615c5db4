"""RobotSpec: which URDF, which two arm chains and which frames the robot layer exports."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path


class RobotSpecError(ValueError):
    """A robot spec field is invalid; the message names the field."""


@dataclass(frozen=True)
class RobotSpec:
    """A dual-arm robot for the controller.

    urdf: path to the URDF. left_joints, right_joints: each arm's 1-DoF joints from the base
    outwards (the controller's joint order is left then right). left_contact, right_contact:
    the contact frames on the end effectors. ft_frames: further frames to export (F/T sensors).
    armature: reflected rotor inertia per joint [kg m^2], in the controller's joint order
    (URDF cannot carry it); empty means zero.
    """

    urdf: Path
    left_joints: tuple[str, ...]
    right_joints: tuple[str, ...]
    left_contact: str
    right_contact: str
    ft_frames: tuple[str, ...] = ()
    armature: tuple[float, ...] = field(default_factory=tuple)

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(self.left_joints) + tuple(self.right_joints)

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.left_contact, self.right_contact, *self.ft_frames)

    def to_json(self) -> str:
        """Canonical JSON (sorted keys); the URDF enters by its content hash, not its path."""
        d = asdict(self)
        d["urdf"] = hashlib.sha256(Path(self.urdf).read_bytes()).hexdigest()
        return json.dumps(d, sort_keys=True)

    def validate(self) -> None:
        """Raises RobotSpecError naming the first bad field (checks the URDF with numeric Pinocchio)."""
        import pinocchio as pin

        path = Path(self.urdf)
        if not path.is_file():
            raise RobotSpecError(f"urdf: file not found: {path}")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
            raise RobotSpecError(f"urdf: cannot parse {path}: {exc}") from exc
        if not self.left_joints or not self.right_joints:
            raise RobotSpecError("left_joints, right_joints: each arm needs at least one joint")
        if len(self.left_joints) != len(self.right_joints):
            raise RobotSpecError(
                f"right_joints: chain length {len(self.right_joints)} must equal left_joints' {len(self.left_joints)}"
            )
        if len(set(self.joints)) != len(self.joints):
            raise RobotSpecError("left_joints, right_joints: a joint is named twice")
        for side, chain, contact in (
            ("left", self.left_joints, self.left_contact),
            ("right", self.right_joints, self.right_contact),
        ):
            ids = []
            for name in chain:
                if not model.existJointName(name):
                    raise RobotSpecError(f"{side}_joints: unknown joint {name!r} in {path.name}")
                jid = model.getJointId(name)
                if model.nqs[jid] != 1:
                    raise RobotSpecError(
                        f"{side}_joints: joint {name!r} has {model.nqs[jid]} coordinates, only 1-DoF joints"
                    )
                ids.append(jid)
            for parent, child in zip(ids, ids[1:]):
                if parent not in model.supports[child]:
                    raise RobotSpecError(
                        f"{side}_joints: {model.names[parent]!r} is not on the path"
                        f" from the base to {model.names[child]!r}"
                    )
            if not model.existFrame(contact):
                raise RobotSpecError(f"{side}_contact: unknown frame {contact!r} in {path.name}")
            frame_joint = model.frames[model.getFrameId(contact)].parentJoint
            if ids[-1] not in model.supports[frame_joint]:
                raise RobotSpecError(f"{side}_contact: frame {contact!r} is not carried by {side}_joints")
        if len(self.ft_frames) not in (0, 2):
            raise RobotSpecError(
                f"ft_frames: {len(self.ft_frames)} frames, expected 2 (left, right F/T sensor) or none"
            )
        for name in self.ft_frames:
            if not isinstance(name, str) or not model.existFrame(name):
                raise RobotSpecError(f"ft_frames: unknown frame {name!r} in {path.name}")
        if self.armature:
            if len(self.armature) != len(self.joints):
                raise RobotSpecError(
                    f"armature: {len(self.armature)} values, expected {len(self.joints)} (one per joint)"
                )
            for k, a in enumerate(self.armature):
                if isinstance(a, bool) or not isinstance(a, (int, float)) or not (0.0 <= a < math.inf):
                    raise RobotSpecError(f"armature[{k}]: {a!r} must be a finite number >= 0 [kg m^2]")
