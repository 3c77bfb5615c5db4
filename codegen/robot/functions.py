"""The robot layer as casadi Functions, loaded from the exporter's output.

Joint order: the spec's left chain, then its right chain (n joints in all). Base frame: the
URDF root (the paper's Sigma_s); every quantity below is expressed in it.

    frame[name](q[n]) -> (p[3] [m], R[3x3])       placement of a frame in the base frame
    jacobian[name](q[n]) -> J[6xn]                [linear; angular] velocity of the frame origin,
                                                  base axes (Pinocchio's LOCAL_WORLD_ALIGNED)
    J_c(q[n]) -> [12xn]                           both contact Jacobians stacked, left then right
    M(q) [nxn] [kg m^2], nle(q, v) [n] [N m], g(q) [n] [N m], C(q, v) [nxn]
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from codegen.robot.exporter import export
from codegen.robot.spec import RobotSpec


@dataclass(frozen=True)
class JointLimits:
    """Per joint, in the controller's order: position [rad], velocity [rad/s], effort [N m]."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class RobotFunctions:
    spec: RobotSpec
    n: int
    frame: dict[str, ca.Function]
    jacobian: dict[str, ca.Function]
    J_c: ca.Function
    M: ca.Function
    nle: ca.Function
    g: ca.Function
    C: ca.Function
    limits: JointLimits
    stats: dict

    def functions(self) -> list[ca.Function]:
        """Every Function of the layer (for code generation and statistics)."""
        return [*self.frame.values(), *self.jacobian.values(), self.J_c, self.M, self.nle, self.g, self.C]


def joint_limits(spec: RobotSpec) -> JointLimits:
    """The URDF's limits in the controller's joint order (numeric Pinocchio)."""
    model, _ = spec.numeric_model()
    iq = [model.joints[model.getJointId(n)].idx_q for n in spec.joints]
    iv = [model.joints[model.getJointId(n)].idx_v for n in spec.joints]
    return JointLimits(
        lower=model.lowerPositionLimit[iq].copy(),
        upper=model.upperPositionLimit[iq].copy(),
        velocity=model.velocityLimit[iv].copy(),
        effort=model.effortLimit[iv].copy(),
    )


def load(spec: RobotSpec) -> RobotFunctions:
    """Exports (cached) and loads the robot layer of `spec`."""
    folder = export(spec)
    fn = {p.stem: ca.Function.load(str(p)) for p in sorted(Path(folder).glob("*.casadi"))}
    frame = {name: fn[f"frame_{name}"] for name in spec.frames}
    jacobian = {name: fn[f"jacobian_{name}"] for name in spec.frames}
    q = ca.SX.sym("q", len(spec.joints))
    J_c = ca.Function(
        "J_c", [q], [ca.vertcat(jacobian[spec.left_contact](q), jacobian[spec.right_contact](q))], ["q"], ["J_c"]
    )
    return RobotFunctions(
        spec=spec,
        n=len(spec.joints),
        frame=frame,
        jacobian=jacobian,
        J_c=J_c,
        M=fn["M"],
        nle=fn["nle"],
        g=fn["g"],
        C=fn["C"],
        limits=joint_limits(spec),
        stats=json.loads((Path(folder) / "stats.json").read_text()),
    )
