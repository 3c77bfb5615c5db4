"""RobotSpec: which URDF, which two arm chains and which frames the robot layer exports.

Frame convention the controller needs (checked at `nominal_q` when the spec gives it): each
contact frame's origin is the plate's contact point and its x axis the plate normal pointing
OUT of the object (into the plate); at the grasp the two x axes are opposed. A URDF whose
gripper frames follow another convention needs no modified copy: `offset_frames` adds frames
fixed to named URDF frames (rotation + translation), and the contact (or F/T) frames may be
those. They are added to the Pinocchio model itself, so the symbolic kinematics (the exporter,
Pinocchio on CasADi) and the numeric checks (`numeric_model`) see the same frames.

Names: every exported frame (left_contact, right_contact, ft_frames) becomes the name of
casadi Functions (frame_<name>, jacobian_<name>), so it must be an identifier casadi's code
generator accepts: ASCII letters and digits with single underscores between them, starting with
a letter (IDENTIFIER). Other names are rejected in validate, not mapped: a URDF frame named
like `wrist_3_link-tool0_fixed_joint` is used through an offset frame of a valid name on it
(OffsetFrame("left_flange", parent="left_wrist_3_link-tool0_fixed_joint")), so that the names
in the spec are the names in the generated code.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

# What casadi's code generator accepts as a name (and a C identifier): ASCII letters and digits,
# single underscores between them, starting with a letter. Stricter than casadi's own check
# (Function.check_name also takes a trailing underscore), so that a name is also a C identifier.
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*")
IDENTIFIER_RULE = "ASCII letters and digits with single underscores between them, starting with a letter"

# The nominal-grasp check: the contact x axes anti-parallel within convention_tolerance, and
# each within OUTWARD_MAX_ANGLE of the direction from the other contact point to its own (the
# plates face each other across the object; a grasp need not put the points exactly opposite).
OUTWARD_MAX_ANGLE = math.radians(60.0)


class RobotSpecError(ValueError):
    """A robot spec field is invalid; the message names the field."""


@dataclass(frozen=True)
class OffsetFrame:
    """A frame fixed to a frame of the URDF.

    name: the new frame's (an IDENTIFIER, not a URDF frame's). parent: a frame of the URDF (a
    link, a joint, any Pinocchio frame; any name). translation: the new origin in the parent's
    frame [m]. rotation: 3x3 rows; its columns are the new frame's x, y, z axes expressed in
    the parent's axes (orthonormal, det +1).
    """

    name: str
    parent: str
    translation: tuple = (0.0, 0.0, 0.0)
    rotation: tuple = IDENTITY

    def exporter_arg(self) -> str:
        numbers = [*self.translation, *(v for row in self.rotation for v in row)]
        return ",".join([self.name, self.parent, *(repr(float(v)) for v in numbers)])


@dataclass(frozen=True)
class RobotSpec:
    """A dual-arm robot for the controller.

    urdf: path to the URDF. left_joints, right_joints: each arm's 1-DoF joints from the base
    outwards (the controller's joint order is left then right). left_contact, right_contact:
    the contact frames on the end effectors. ft_frames: further frames to export (F/T sensors).
    armature: reflected rotor inertia per joint [kg m^2], in the controller's joint order
    (URDF cannot carry it); empty means zero.
    offset_frames: frames added on URDF frames (OffsetFrame); the exported frames may name them.
    locked_joints: (joint, value) pairs [rad or m] for joints outside the arms, which the robot
    layer holds fixed (a gripper opening, a head pose); the others are held at 0 (Pinocchio's
    neutral). Each value within the joint's URDF limits.
    nominal_q: a nominal grasp posture [rad] in the controller's joint order; when given,
    validate checks the contact frames' convention there (x axes opposed within
    convention_tolerance [rad] and pointing out of the object); empty skips that check.

    The fields after armature enter to_json (the spec hash) only when set, so a spec that does
    not use them hashes as before.
    """

    urdf: Path
    left_joints: tuple[str, ...]
    right_joints: tuple[str, ...]
    left_contact: str
    right_contact: str
    ft_frames: tuple[str, ...] = ()
    armature: tuple[float, ...] = field(default_factory=tuple)
    offset_frames: tuple[OffsetFrame, ...] = ()
    locked_joints: tuple[tuple[str, float], ...] = ()
    nominal_q: tuple[float, ...] = ()
    convention_tolerance: float = math.radians(10.0)

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(self.left_joints) + tuple(self.right_joints)

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.left_contact, self.right_contact, *self.ft_frames)

    def exporter_args(self) -> list[str]:
        """The exporter's options for the locked values and the offset frames."""
        args = []
        for joint, value in self.locked_joints:
            args += ["--lock", f"{joint},{float(value)!r}"]
        for frame in self.offset_frames:
            args += ["--frame", frame.exporter_arg()]
        return args

    def to_json(self) -> str:
        """Canonical JSON (sorted keys); the URDF enters by its content hash, not its path."""
        d = asdict(self)
        d["urdf"] = hashlib.sha256(Path(self.urdf).read_bytes()).hexdigest()
        defaults = RobotSpec.__dataclass_fields__
        for name in ("offset_frames", "locked_joints", "nominal_q", "convention_tolerance"):
            if getattr(self, name) == defaults[name].default:
                del d[name]
        return json.dumps(d, sort_keys=True)

    def numeric_model(self):
        """(model, idx): the numeric Pinocchio model the exporter builds symbolically (the
        joints outside the arms locked at their values, the offset frames added) and each
        spec joint's index in its q. Assumes a valid spec."""
        import numpy as np
        import pinocchio as pin

        full = pin.buildModelFromUrdf(str(self.urdf))
        q_ref = pin.neutral(full)
        for joint, value in self.locked_joints:
            q_ref[full.joints[full.getJointId(joint)].idx_q] = value
        locked = [j for j in range(1, full.njoints) if full.names[j] not in self.joints]
        model = pin.buildReducedModel(full, locked, q_ref)
        for frame in self.offset_frames:
            pid = model.getFrameId(frame.parent)
            parent = model.frames[pid]
            offset = pin.SE3(np.array(frame.rotation, float), np.array(frame.translation, float))
            model.addFrame(pin.Frame(frame.name, parent.parentJoint, pid, parent.placement * offset, pin.OP_FRAME))
        idx = [model.joints[model.getJointId(n)].idx_q for n in self.joints]
        return model, idx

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
        added = self._validate_offset_frames(model, path)
        parent_joint = {f.name: model.frames[model.getFrameId(f.parent)].parentJoint for f in self.offset_frames}
        for side, chain, contact in (
            ("left", self.left_joints, self.left_contact),
            ("right", self.right_joints, self.right_contact),
        ):
            ids = []
            for name in chain:
                if not isinstance(name, str) or not model.existJointName(name):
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
            if not isinstance(contact, str) or not (contact in added or model.existFrame(contact)):
                raise RobotSpecError(f"{side}_contact: unknown frame {contact!r} in {path.name} or offset_frames")
            self._check_identifier(f"{side}_contact", contact)
            if contact in added:
                frame_joint = parent_joint[contact]
            else:
                frame_joint = model.frames[model.getFrameId(contact)].parentJoint
            if ids[-1] not in model.supports[frame_joint]:
                raise RobotSpecError(f"{side}_contact: frame {contact!r} is not carried by {side}_joints")
        if len(self.ft_frames) not in (0, 2):
            raise RobotSpecError(
                f"ft_frames: {len(self.ft_frames)} frames, expected 2 (left, right F/T sensor) or none"
            )
        for name in self.ft_frames:
            if not isinstance(name, str) or not (name in added or model.existFrame(name)):
                raise RobotSpecError(f"ft_frames: unknown frame {name!r} in {path.name} or offset_frames")
            self._check_identifier("ft_frames", name)
        if self.armature:
            if len(self.armature) != len(self.joints):
                raise RobotSpecError(
                    f"armature: {len(self.armature)} values, expected {len(self.joints)} (one per joint)"
                )
            for k, a in enumerate(self.armature):
                if isinstance(a, bool) or not isinstance(a, (int, float)) or not (0.0 <= a < math.inf):
                    raise RobotSpecError(f"armature[{k}]: {a!r} must be a finite number >= 0 [kg m^2]")
        self._validate_locked_joints(model, path)
        self._validate_nominal_q(model)

    # ------------------------------------------------------------------
    @staticmethod
    def _check_identifier(label: str, name: str) -> None:
        if not IDENTIFIER.fullmatch(name):
            raise RobotSpecError(
                f"{label}: frame name {name!r} cannot name the generated functions (frame_<name>, jacobian_<name>):"
                f" allowed are {IDENTIFIER_RULE}; add an offset_frames entry of a valid name on it"
                f" (OffsetFrame(name='...', parent={name!r}))"
            )

    def _validate_offset_frames(self, model, path: Path) -> set[str]:
        import numpy as np

        names: set[str] = set()
        for k, frame in enumerate(self.offset_frames):
            label = f"offset_frames[{k}]"
            if not isinstance(frame, OffsetFrame):
                raise RobotSpecError(f"{label}: {frame!r} is not an OffsetFrame(name, parent, translation, rotation)")
            if not isinstance(frame.name, str) or not IDENTIFIER.fullmatch(frame.name):
                raise RobotSpecError(
                    f"{label}.name: {frame.name!r} must be {IDENTIFIER_RULE} (it names generated functions)"
                )
            if model.existFrame(frame.name):
                raise RobotSpecError(f"{label}.name: {frame.name!r} is a frame of {path.name} already")
            if frame.name in names:
                raise RobotSpecError(f"{label}.name: {frame.name!r} is named twice in offset_frames")
            names.add(frame.name)
            if not isinstance(frame.parent, str) or not model.existFrame(frame.parent):
                raise RobotSpecError(f"{label}.parent: unknown frame {frame.parent!r} in {path.name}")
            if "," in frame.parent:
                raise RobotSpecError(f"{label}.parent: {frame.parent!r}: a name with a comma cannot reach the exporter")
            try:
                t = np.array(frame.translation, dtype=float)
            except (TypeError, ValueError):
                t = np.full(1, np.nan)
            if t.shape != (3,) or not np.all(np.isfinite(t)):
                raise RobotSpecError(
                    f"{label}.translation: {frame.translation!r} must be 3 finite numbers [m] (in the parent's axes)"
                )
            try:
                R = np.array(frame.rotation, dtype=float)
            except (TypeError, ValueError):
                R = np.full(1, np.nan)
            if not (
                R.shape == (3, 3)
                and np.all(np.isfinite(R))
                and np.abs(R @ R.T - np.eye(3)).max() <= 1e-9
                and np.linalg.det(R) > 0
            ):
                raise RobotSpecError(
                    f"{label}.rotation: must be a 3x3 rotation matrix (rows; orthonormal within 1e-9, det +1)"
                    " whose columns are the frame's x, y, z axes in the parent's axes"
                )
        return names

    def _validate_locked_joints(self, model, path: Path) -> None:
        seen: set[str] = set()
        for k, entry in enumerate(self.locked_joints):
            label = f"locked_joints[{k}]"
            if not (isinstance(entry, (tuple, list)) and len(entry) == 2 and isinstance(entry[0], str)):
                raise RobotSpecError(f"{label}: {entry!r} must be a (joint name, value) pair")
            name, value = entry
            if not model.existJointName(name):
                raise RobotSpecError(f"{label}: unknown joint {name!r} in {path.name}")
            if name in self.joints:
                side = "left_joints" if name in self.left_joints else "right_joints"
                raise RobotSpecError(f"{label}: joint {name!r} is in {side}; only joints outside the arms are locked")
            if name in seen:
                raise RobotSpecError(f"{label}: joint {name!r} is set twice")
            seen.add(name)
            jid = model.getJointId(name)
            if model.nqs[jid] != 1:
                raise RobotSpecError(
                    f"{label}: joint {name!r} has {model.nqs[jid]} coordinates; only 1-coordinate joints"
                    " (revolute, prismatic) can be set"
                )
            iq = model.joints[jid].idx_q
            lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            unit = "m" if model.joints[jid].shortname().startswith("JointModelP") else "rad"  # PX..PZ, Prismatic*
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise RobotSpecError(
                    f"{label}: {name} = {value!r} is not a finite number; allowed [{lo}, {hi}] [{unit}]"
                )
            if not lo <= value <= hi:
                raise RobotSpecError(
                    f"{label}: {name} = {value} is outside its URDF limits [{lo}, {hi}] [{unit}] ({path.name})"
                )

    def _validate_nominal_q(self, urdf_model) -> None:
        """The frame convention at the nominal grasp (skipped when nominal_q is empty)."""
        import numpy as np
        import pinocchio as pin

        if not self.nominal_q:
            return
        tol = self.convention_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (0.0 < tol < math.pi / 2):
            raise RobotSpecError(f"convention_tolerance: {tol!r} must be in (0, pi/2) [rad]")
        n = len(self.joints)
        if len(self.nominal_q) != n:
            raise RobotSpecError(f"nominal_q: {len(self.nominal_q)} values, expected {n} (left joints, then right)")
        for k, (name, v) in enumerate(zip(self.joints, self.nominal_q)):
            iq = urdf_model.joints[urdf_model.getJointId(name)].idx_q
            lo, hi = float(urdf_model.lowerPositionLimit[iq]), float(urdf_model.upperPositionLimit[iq])
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise RobotSpecError(f"nominal_q[{k}]: {v!r} ({name}) is not a finite number; allowed [{lo}, {hi}]")
            if not lo <= v <= hi:
                raise RobotSpecError(f"nominal_q[{k}]: {v} is outside {name}'s URDF limits [{lo}, {hi}]")
        model, idx = self.numeric_model()
        data = model.createData()
        q = pin.neutral(model)
        q[idx] = np.array(self.nominal_q, dtype=float)
        pin.framesForwardKinematics(model, data, q)
        place = {
            side: data.oMf[model.getFrameId(name)]
            for side, name in (("left", self.left_contact), ("right", self.right_contact))
        }
        gap = place["left"].translation - place["right"].translation
        dist = float(np.linalg.norm(gap))
        if dist < 1e-3:
            raise RobotSpecError(
                f"nominal_q: the contact points are {dist * 1e3:.3f} mm apart; at a grasp the object lies between them"
            )

        def fmt(v):
            return "[" + ", ".join(f"{x:+.3f}" for x in v) + "]"

        x = {side: place[side].rotation[:, 0] for side in place}
        for side, other, out in (("left", "right", gap / dist), ("right", "left", -gap / dist)):
            angle = math.acos(float(np.clip(x[side] @ out, -1.0, 1.0)))
            if angle > OUTWARD_MAX_ANGLE:
                # what the wrong axis is closest to, in the frame's own axes and the base's
                R = place[side].rotation
                own = ["x", "y", "z"][int(np.argmax(np.abs(R.T @ out)))]
                sign = "+" if (R.T @ out)[["x", "y", "z"].index(own)] > 0 else "-"
                raise RobotSpecError(
                    f"{side}_contact: at nominal_q its x axis points along {fmt(x[side])} (base axes),"
                    f" {math.degrees(angle):.0f} deg from out of the object {fmt(out)} (from the {other} contact"
                    f" point to the {side} one; at most {math.degrees(OUTWARD_MAX_ANGLE):.0f} deg): x must be the plate"
                    f" normal pointing out of the object; here that is the frame's {sign}{own} axis"
                    " (offset_frames can rotate it)"
                )
        opposed = math.acos(float(np.clip(-x["left"] @ x["right"], -1.0, 1.0)))
        if opposed > tol:
            raise RobotSpecError(
                f"left_contact, right_contact: at nominal_q the x axes {fmt(x['left'])} (left) and {fmt(x['right'])}"
                f" (right) are {math.degrees(opposed):.1f} deg from opposed (convention_tolerance"
                f" {math.degrees(tol):.1f} deg)"
            )
