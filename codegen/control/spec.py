"""ControllerSpec: everything the clamping controller is generated from, validated.

Gains are diagonals. Wrench and twist blocks are ordered [force/linear (3); moment/angular (3)]
(Pinocchio's order; the paper writes [m; f]). Joint vectors follow the robot spec's order.
Every field has a unit, an allowed range and whether it is a run-time tunable parameter
(CtlParams, FMU parameter) or fixed at generation (dimensions, sample time, limits).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from codegen.control.grasp_modes import DEFAULT_TRANSITIONS, validate_transitions
from codegen.control.hqp import ARM_JOINTS
from codegen.robot.spec import IDENTIFIER, RobotSpec


class SpecError(ValueError):
    """A controller spec field is invalid; the message names the field and its allowed range."""


def _f(default, unit: str, lo: float, hi: float, doc: str, tunable: bool = True, lo_open: bool = False, integer=False):
    meta = {"unit": unit, "lo": lo, "hi": hi, "doc": doc, "tunable": tunable, "lo_open": lo_open, "integer": integer}
    return field(default=default, metadata=meta)


# What casadi's code generator accepts as a name (and a C identifier): ASCII letters and digits,
# single underscores between them (the robot spec's frame names follow the same rule).
_NAME = IDENTIFIER


INF = math.inf
QP_SOLVERS = ("exact-then-osqp", "osqp")  # ControllerSpec.qp_solver


class PerJoint(tuple):
    """A per-joint default: one value, repeated for each of the robot's joints when the spec is
    made (ControllerSpec.__post_init__), so the defaults fit any arm length (14 joints for the
    WalkerX-like robot, 12 for two UR5). A spec always holds plain tuples."""

    def __new__(cls, value: float):
        return super().__new__(cls, (value,))


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    robot: RobotSpec
    # Object frame: its orientation in each contact frame at the nominal grasp (3x3, row-major
    # nested tuples); its origin is the midpoint of the two contact points.
    object_rotation_in_left: tuple
    object_rotation_in_right: tuple
    viscous_friction: tuple = _f((), "N m s/rad", 0, INF, "joint friction model: viscous coefficient (13)")
    coulomb_friction: tuple = _f((), "N m", 0, INF, "joint friction model: Coulomb coefficient (13)")
    dt: float = _f(0.001, "s", 0, 0.01, "sample time", tunable=False, lo_open=True)
    # (8) object admittance
    K_a: tuple = _f((800.0, 800.0, 800.0, 40.0, 40.0, 40.0), "N/m | N m/rad", 0, INF, "object stiffness (8)")
    B_a: tuple = _f(
        (160.0, 160.0, 160.0, 4.0, 4.0, 4.0), "N s/m | N m s/rad", 0, INF, "object damping (8)", lo_open=True
    )
    # (10) internal-wrench PID with velocity feedback
    k_p: float = _f(0.5, "1", 0, 100, "internal force PID proportional gain (10)")
    k_i: float = _f(5.0, "1/s", 0, 1000, "internal force PID integral gain (10)")
    k_d: float = _f(5.0, "N s/m", 0, 1000, "internal force PID velocity-feedback gain (10)")
    pid_integral_limit: float = _f(30.0, "N", 0, 1000, "anti-windup: bound of k_i times the integral (10)")
    # (11) internal admittance: x (the squeeze direction) is force-controlled, no stiffness
    K_r: tuple = _f((0.0, 400.0, 400.0, 20.0, 20.0, 20.0), "N/m | N m/rad", 0, INF, "internal stiffness (11)")
    B_r: tuple = _f(
        (60.0, 200.0, 200.0, 4.0, 4.0, 4.0), "N s/m | N m s/rad", 0, INF, "internal damping (11)", lo_open=True
    )
    # (13) momentum observer
    K_obs: tuple = _f(PerJoint(50.0), "1/s", 0, 500, "momentum observer gain (13)", lo_open=True)
    # (14) joint admittance
    Lambda_j: tuple = _f(PerJoint(0.3), "kg m^2", 0, INF, "joint admittance inertia (14)", lo_open=True)
    B_j: tuple = _f(PerJoint(4.0), "N m s/rad", 0, INF, "joint admittance damping (14)")
    K_j: tuple = _f(PerJoint(10.0), "N m/rad", 0, INF, "joint admittance stiffness (14)")
    # (15) level-1 damping
    rho: float = _f(1e-4, "1", 0, 1, "damping of the level-1 QP against singular configurations (15)")
    # (9) friction-cone QP
    mu: float = _f(0.15, "1", 0, 2, "safe sliding friction coefficient (9d)", lo_open=True)
    lam: float = _f(0.01, "m", 0, 1, "safe torsional friction coefficient (9e)")
    delta_y: float = _f(0.08, "m", 0, 1, "plate side along the contact y axis (9g)", lo_open=True)
    delta_z: float = _f(0.10, "m", 0, 1, "plate side along the contact z axis (9f)", lo_open=True)
    cone_faces: int = _f(
        8, "1", 4, 32, "faces of the pyramid inscribed in the friction cone (9d)", tunable=False, integer=True
    )
    normal_force_max: float = _f(
        80.0, "N", 0, 10000, "most a plate may push (9c), from the arm's efforts", lo_open=True
    )
    internal_force_min: float = _f(10.0, "N", 0, 10000, "least squeeze ever targeted, to keep contact")
    regularisation: float = _f(1e-4, "1", 0, 1, "weight of |W_c|^2 in the friction QP objective (9a)", lo_open=True)
    # Squeeze shaping in 'optimized' mode: the QP's target, low-passed over squeeze_filter_s, is
    # led by squeeze_lead_s times its rise (the force loop lags a rising load), and once it falls
    # the highest value is held for squeeze_hold_s, then let down at squeeze_fall_rate.
    squeeze_filter_s: float = _f(0.02, "s", 0, 1, "time constant of the squeeze target's low-pass", lo_open=True)
    squeeze_lead_s: float = _f(0.05, "s", 0, 1, "lead on a rising squeeze target (its rate times this)")
    squeeze_hold_s: float = _f(0.5, "s", 0, 10, "how long a falling squeeze target keeps its peak")
    squeeze_hold_band: float = _f(
        0.5, "N", 0, 10000, "with the friction estimate: a falling squeeze target within this of its peak is not held"
    )
    squeeze_fall_rate: float = _f(
        20.0, "N/s", 0, 10000, "how fast the squeeze target may fall after the hold", lo_open=True
    )
    # Grasp loss: armed once the squeeze reached grasp_arm_fraction of its target; then lost when
    # it stays below loss_force_fraction of the target for loss_dwell, or the plates close
    # loss_gap_margin nearer than they were when it armed. On a loss the squeeze goes to zero
    # and the arms hold where they are (latched until reset).
    grasp_arm_fraction: float = _f(0.8, "1", 0, 1, "squeeze / target at which loss detection arms", lo_open=True)
    loss_force_fraction: float = _f(0.3, "1", 0, 1, "squeeze / target below which the grasp counts as collapsing")
    loss_dwell: float = _f(0.01, "s", 0, 1, "how long a collapsed squeeze means the object is lost")
    loss_gap_margin: float = _f(
        0.005, "m", 0, 0.5, "plates this much nearer than at the grasp: the object is lost", lo_open=True
    )
    internal_wrench_full: int = _f(
        1, "1", 0, 1, "1: W_r,d = E w* (QP (9)'s load sharing), 0: S_x W*_r,dx (squeeze only)", integer=True
    )
    squeeze_for_measured: int = _f(
        0, "1", 0, 1, "1: the squeeze also covers each plate's measured shear and torsion (grip_need.py)", integer=True
    )
    joint_damping_measured: int = _f(
        0, "1", 0, 1, "1: (14) damps the measured joint velocity (the paper's B_j q~dot), 0: its own v", integer=True
    )
    # Weight feed-forward for (8) (codegen/control/weight_feedforward.py): the vertical force the
    # plates carry, low-passed, taken at the grasp and adopted after load changes once it has
    # settled for weight_dwell_s; weight_feedforward = 0 is the paper's (8) (the object sags).
    weight_feedforward: int = _f(1, "1", 0, 1, "1: the object's weight is fed forward in (8), 0: not", integer=True)
    weight_filter_s: float = _f(0.05, "s", 0, 1, "time constant of the weight estimate's low-pass", lo_open=True)
    weight_band: float = _f(0.5, "N", 0, 100, "how steady the vertical force stays while settled", lo_open=True)
    weight_min: float = _f(1.5, "N", 0, 1000, "the least weight that counts as the object lifted at the grasp")
    weight_grasp_s: float = _f(0.2, "s", 0, 10, "settled this long after the grasp: the weight is known")
    weight_dwell_s: float = _f(1.0, "s", 0, 100, "settled this long after a change: a new load, not a push")
    weight_adopt_s: float = _f(0.3, "s", 0, 100, "time constant of adopting a new load's weight", lo_open=True)
    # Online friction estimate (codegen/control/friction_estimate.py): QP (9) is posed with
    # mu_hat / friction_safety, mu_hat from probes of the squeeze and from slips; it starts at
    # mu * friction_safety. friction_estimation = 0 is the paper's fixed mu.
    friction_estimation: int = _f(
        0, "1", 0, 1, "1: QP (9) uses the online friction estimate, 0: the fixed mu", integer=True
    )
    friction_safety: float = _f(
        0.2 / 0.15, "1", 1, 10, "the estimate over the mu QP (9) is posed with (the paper's 0.2 / 0.15)"
    )
    mu_estimate_min: float = _f(0.05, "1", 0, 2, "the least friction the estimate may reach", lo_open=True)
    probe_rate: float = _f(1.6, "1/s", 0, 10, "probe: relative rise per second of the QP's mu", lo_open=True)
    probe_force_min: float = _f(2.0, "N", 0, 10000, "probe: the least squeeze it may go down to", lo_open=True)
    probe_mu_max: float = _f(1.5, "1", 0, 2, "probe: the QP's mu at which it ends without a slip", lo_open=True)
    probe_settle_s: float = _f(0.3, "s", 0, 100, "probe: the weight and the mode steady this long before it")
    probe_reprobe: float = _f(0.2, "1", 0, 10, "probe again once the weight changed by this part of it")
    ratio_filter_s: float = _f(0.01, "s", 0, 1, "time constant of the friction ratio's low-pass", lo_open=True)
    support_filter_s: float = _f(
        0.02, "s", 0, 1, "time constant of the support's low-pass (slip detection)", lo_open=True
    )
    slip_fraction: float = _f(0.025, "1", 0, 1, "a slip: the support this part below the weight", lo_open=True)
    slip_dwell_s: float = _f(0.01, "s", 0, 1, "a slip: the support that far down this long")
    slip_ratio_margin: float = _f(0.05, "1", 0, 1, "a slip outside a probe: the ratio this part below the QP's mu")
    probe_disturb_min: float = _f(
        0.25, "N", 0, 1000, "probe: the least rise of the support or the shear that ends it (a push, a load)"
    )
    # The grasp lifecycle (codegen/control/grasp_modes.py): the mode the controller starts in,
    # the transitions the operator's requests may take and the modes' speeds, tolerances and guards.
    start_clamped: int = _f(
        0, "1", 0, 1, "1: start in CLAMP on an object already between the plates (a hand-over), 0: OPEN", integer=True
    )
    mode_transitions: tuple = DEFAULT_TRANSITIONS  # (request, from mode, to mode), grasp_modes.py
    approach_speed: float = _f(0.15, "m/s", 0, 1, "APPROACH: most speed of a contact frame", lo_open=True)
    approach_rate: float = _f(0.5, "rad/s", 0, 5, "APPROACH: most angular speed of a contact frame", lo_open=True)
    approach_gain: float = _f(10.0, "1/s", 0, 100, "APPROACH: contact-frame velocity per pose error", lo_open=True)
    approach_tol: float = _f(0.002, "m", 0, 0.1, "APPROACH: at the pre-grasp pose within this", lo_open=True)
    approach_tol_rad: float = _f(0.02, "rad", 0, 1, "APPROACH: and within this angle", lo_open=True)
    approach_time_max: float = _f(5.0, "s", 0, 100, "APPROACH: not at the poses after this: stop", lo_open=True)
    close_speed: float = _f(0.025, "m/s", 0, 0.5, "CLOSE and RELEASE: plate speed along its normal", lo_open=True)
    close_travel: float = _f(
        0.05, "m", 0, 0.5, "CLOSE: no contact on both plates after this travel: stop", lo_open=True
    )
    contact_force: float = _f(1.5, "N", 0, 100, "CLOSE: a plate's normal force that counts as contact", lo_open=True)
    squeeze_ramp_s: float = _f(0.3, "s", 0, 10, "CLOSE: the squeeze ramps to its target over this", lo_open=True)
    move_speed: float = _f(0.04, "m/s", 0, 1, "LIFT and PLACE: peak speed of the object reference", lo_open=True)
    move_offset_max: float = _f(0.3, "m", 0, 1, "LIFT and PLACE: the longest offset accepted", lo_open=True)
    place_speed: float = _f(0.01, "m/s", 0, 0.5, "PLACE: speed on along the offset past its profile", lo_open=True)
    place_extra: float = _f(0.02, "m", 0, 0.5, "PLACE: no touch-down this far past the offset: stop")
    place_load: float = _f(0.5, "N", 0, 100, "PLACE ends at touch-down: the plates carry at most this", lo_open=True)
    place_dwell_s: float = _f(0.05, "s", 0, 10, "PLACE: ... for this long (a slip's dip in the load is shorter)")
    release_ramp_s: float = _f(0.5, "s", 0, 10, "RELEASE: the squeeze ramps to zero over this", lo_open=True)
    release_gap: float = _f(0.03, "m", 0, 0.5, "RELEASE: each plate then opens this far", lo_open=True)
    release_load_max: float = _f(1.0, "N", 0, 1000, "RELEASE only while the plates carry at most this vertically")
    internal_force_mode: str = "optimized"  # 'optimized' (QP (9)) or 'constant'
    constant_internal_force: float = _f(12.0, "N", 0, 10000, "W*_r,dx in 'constant' mode")
    # Joint limits used by (15), (16) and the command clamp, shrunk by a margin [rad].
    position_margin: float = _f(0.0, "rad", 0, 0.5, "margin inside the URDF position limits", tunable=False)
    max_command_lead: float = _f(
        0.15, "rad", 0, 1, "how far the position command may lead the measured q", lo_open=True
    )
    coulomb_velocity: float = _f(
        0.02, "rad/s", 0, 1, "velocity scale of the smooth sign in the Coulomb model", lo_open=True
    )
    # How ctl.c solves the three QPs: 'exact-then-osqp' (each exactly, runtime_c/qp_dual.c, which
    # also proves infeasibility; OSQP with a cycle-sized iteration cap only when that fails
    # numerically) or 'osqp' (OSQP's embedded solver alone, at its accuracy settings).
    qp_solver: str = "exact-then-osqp"
    # How many controllers of this spec one process may run at once: each QP's OSQP workspace is
    # generated this many times (static memory, codegen/emit/osqp_code.py), ctl_init hands one of
    # each to a CtlState and refuses one more. Fixed at generation: the memory is in the code.
    instances: int = _f(
        4, "1", 1, 64, "controller instances one process may run (a pool of OSQP workspaces)", tunable=False,
        integer=True,
    )  # fmt: skip

    # ------------------------------------------------------------------
    def __post_init__(self):
        try:
            n = len(self.robot.joints)
        except (AttributeError, TypeError):
            return  # validate names the bad robot
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, PerJoint):
                object.__setattr__(self, f.name, (value[0],) * n)

    def numeric_fields(self):
        """(name, value, metadata) of every number-valued field."""
        return [(f.name, getattr(self, f.name), f.metadata) for f in fields(self) if f.metadata]

    @staticmethod
    def is_vector(name: str) -> bool:
        """A field of one value per joint or per wrench axis (its default is a tuple)."""
        return isinstance(next(f for f in fields(ControllerSpec) if f.name == name).default, tuple)

    def validate(self) -> None:
        """Raises SpecError naming the first bad field and its allowed range."""
        self.robot.validate()
        for side in ("left", "right"):
            k = len(getattr(self.robot, f"{side}_joints"))
            if k not in ARM_JOINTS:
                raise SpecError(
                    f"robot.{side}_joints: {k} joints; the controller takes arms of"
                    f" {' or '.join(map(str, ARM_JOINTS))} joints (codegen/control/hqp.py: level 2 needs"
                    " at most one null vector per arm, and the contact task 6 joints)"
                )
        if len(self.robot.ft_frames) != 2:
            raise SpecError("ft_frames: the controller needs the robot's left and right F/T sensor frames")
        n = len(self.robot.joints)
        sizes = {"K_a": 6, "B_a": 6, "K_r": 6, "B_r": 6}
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise SpecError(
                f"name: {self.name!r} must be a C identifier of ASCII letters and digits with single"
                " underscores between them, starting with a letter (as casadi's code generator needs)"
            )
        for name, value, meta in self.numeric_fields():
            lo, hi, unit = meta["lo"], meta["hi"], meta["unit"]
            bracket = "(" if meta["lo_open"] else "["
            allowed = f"{bracket}{lo}, {hi}] [{unit}]"
            want = sizes.get(name, n)
            if self.is_vector(name):
                if not isinstance(value, tuple):
                    raise SpecError(f"{name}: {value!r} is not a tuple of {want} values; allowed each {allowed}")
                if len(value) != want:
                    raise SpecError(f"{name}: {len(value)} values, expected {want}")
            elif isinstance(value, (tuple, list)):
                raise SpecError(f"{name}: {value!r} is not a number ({len(value)} values); allowed {allowed}")
            values = value if isinstance(value, tuple) else (value,)
            for k, v in enumerate(values):
                label = f"{name}[{k}]" if isinstance(value, tuple) else name
                # every value is finite: an "inf" upper end only means no upper bound
                if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                    raise SpecError(f"{label}: {v!r} is not a number, or not finite; allowed {allowed}")
                if v < lo or v > hi or (meta["lo_open"] and v == lo):
                    raise SpecError(f"{label}: {v} is outside the allowed range {allowed}")
                if meta.get("integer") and not isinstance(v, int):
                    raise SpecError(f"{label}: {v!r} is not an integer; allowed {allowed}")
        if self.internal_force_mode not in ("optimized", "constant"):
            raise SpecError(f"internal_force_mode: {self.internal_force_mode!r}, allowed 'optimized' or 'constant'")
        problem = validate_transitions(self.mode_transitions)
        if problem:
            raise SpecError(f"mode_transitions: {problem}")
        if self.qp_solver not in QP_SOLVERS:
            raise SpecError(f"qp_solver: {self.qp_solver!r}, allowed " + " or ".join(repr(v) for v in QP_SOLVERS))
        if self.internal_force_min > self.normal_force_max:
            raise SpecError(
                f"internal_force_min: {self.internal_force_min} exceeds normal_force_max {self.normal_force_max} [N]"
            )
        for k, (lam, b) in enumerate(zip(self.Lambda_j, self.B_j)):
            if not self.dt * b < 2 * lam:
                raise SpecError(
                    f"B_j[{k}]: dt B_j / Lambda_j = {self.dt * b / lam:.4g} must be below 2 (the discrete joint"
                    f" admittance (14) diverges otherwise): B_j[{k}] < {2 * lam / self.dt:.6g} [N m s/rad]"
                )
        for name in ("object_rotation_in_left", "object_rotation_in_right"):
            try:
                R = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                R = np.full((1,), np.nan)
            rotation = (
                R.shape == (3, 3)
                and np.all(np.isfinite(R))
                and np.abs(R @ R.T - np.eye(3)).max() <= 1e-9
                and np.linalg.det(R) > 0
            )
            if not rotation:
                raise SpecError(f"{name}: must be a 3x3 rotation matrix (orthonormal, det +1)")

    def to_json(self) -> str:
        """Canonical JSON (sorted keys); the URDF enters by its content hash."""
        d = asdict(self)
        d["robot"] = json.loads(self.robot.to_json())
        return json.dumps(d, sort_keys=True)

    def hash(self) -> str:
        return hashlib.sha256(self.to_json().encode()).hexdigest()
