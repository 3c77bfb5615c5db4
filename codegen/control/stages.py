"""One controller tick as four casadi Functions, with the three QP solves between them.

    check(u)                -> code, index                    sensor plausibility (hold if bad)
    sense(u, x, p)          -> c1, friction QP data (9)       kinematics, F/T -> W_c, G, E-bar, Q,
                                                              observer (13), errors, bounds
    [solve QP (9)]          -> w*, ok
    task(u, p, c1, w, ok)   -> c2, level-1 data (15)          W*_r,dx (ok: 1 solved, 2 infeasible,
                                                              0 failed), PID (10), admittances (8),
                                                              (11), (14)
    [solve QP (15)]         -> dq1
    nullspace(c2, dq1)      -> level-2 data (16), on the null space of J_c
    [solve QP (16)]         -> z (2; an arm of 6 joints has no null space: its z is 0, hqp.py)
    command(u, p, c2, dq1, z) -> y, x_next                    dq = dq1 + N z, q_cmd, priority violation

All math is here; whoever runs the tick (the Python reference, the generated C) only calls the
Functions and the solvers in this order. c1 and c2 are flat context vectors (signals.py style
layouts) so the C side needs no knowledge of their contents.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from codegen.control import friction_estimate, friction_qp, grasp_modes, hqp
from codegen.control.contact_wrench import contact_wrench
from codegen.control.grasp_loss import grasp_loss
from codegen.control.grasp_map import grasp_matrices, object_pose
from codegen.control.grip_need import grip_need
from codegen.control.input_check import input_bounds, input_check
from codegen.control.internal_admittance import internal_admittance, internal_wrench_pid
from codegen.control.joint_admittance import joint_admittance
from codegen.control.layout import Block, Layout
from codegen.control.low_pass import low_pass
from codegen.control.object_admittance import object_admittance, pose_error
from codegen.control.observer import friction_torque, momentum_observer
from codegen.control.qps import QP_NAMES  # noqa: F401 (re-exported: the QPs, in id order)
from codegen.control.signals import input_layout, output_layout, param_layout, state_layout
from codegen.control.spec import ControllerSpec
from codegen.control.squeeze_shaping import squeeze_shaping
from codegen.control.weight_feedforward import weight_feedforward
from codegen.robot.functions import RobotFunctions

# OSQP form: min 1/2 x^T P x + q^T x, l <= A x <= u. After the HQP levels' QP data comes their
# optimum without bounds, which the runtime takes when it satisfies every bound (it is then
# the exact optimum); else the QP is solved.
QP_OUT = ("qp_P", "qp_q", "qp_A", "qp_l", "qp_u")


@dataclass(frozen=True)
class ControllerFunctions:
    spec: ControllerSpec
    robot: RobotFunctions
    u: Layout
    x: Layout
    p: Layout
    y: Layout
    c1: Layout
    c2: Layout
    check: ca.Function
    sense: ca.Function
    level1_active: ca.Function
    task: ca.Function
    nullspace: ca.Function
    command: ca.Function
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray

    def stages(self) -> list[ca.Function]:
        return [self.check, self.sense, self.task, self.level1_active, self.nullspace, self.command]

    def qp_functions(self) -> dict[str, tuple[ca.Function, int]]:
        """name -> (stage, k): outputs k..k+4 of the stage are that QP's (P, q, A, l, u)."""
        return {"friction": (self.sense, 1), "level1": (self.task, 1), "level2": (self.nullspace, 0)}


# The mode machine's state blocks (grasp_modes.transition returns them).
MODE_STATE = ("mode", "mode_status", "mode_answer", "last_request", "mode_t", "goal", "move_from", "move_offset",
              "move_time", "touched", "ramp_t", "release_from", "place_weight", "unloaded_t", "p_a_d")  # fmt: skip
# The clamp's states that a new grasp starts afresh (the first tick's, and CLOSE's once both
# plates touch) and that the modes without a clamp keep at these values.
CLAMP_FRESH_ZERO = ("pid_int", "rate_f", "peak_age", "armed", "gap0", "level", "collapsed", "weight_f0", "weight",
                    "need_f", "W_r_d_rest")  # fmt: skip


def _clamp_fresh(ip) -> dict:
    """The clamp's states at the start of a grasp: the squeeze at its least, the weight not yet known."""
    out = {name: 0.0 for name in CLAMP_FRESH_ZERO}
    least = ip["internal_force_min"]
    out.update({"target": least, "target_f": least, "target_peak": least, "weight_at_grasp": 1.0})
    out.update(friction_estimate.fresh(ip))  # a new object: its friction not yet known
    return out


def _grasp_seat(ip, pa, Ra, p_r, R_r, q) -> dict:
    """A grasp's set-points from this reading, and the clamp's states afresh."""
    return {**_clamp_fresh(ip), "p_a_d": pa, "R_a_d": Ra, "p_r_d": p_r, "R_r_d": R_r, "q_d": q}


def _shaped(value, X: Layout, name: str):
    """value (a scalar is broadcast) in the shape of state block `name`."""
    return ca.SX.zeros(*X.block(name).shape) + value


def _blockdiag_rot(R1, R2):
    """diag(R1, R1, R2, R2): contact-frame twists/wrenches of both contacts -> base axes."""
    return ca.diagcat(R1, R1, R2, R2)


def _c1_layout(n: int, X: Layout) -> Layout:
    """Context c1, sense -> task: the state after sense, and what sense measured and derived."""
    return Layout(
        "c1",
        [
            Block("x", (X.size, 1)),
            Block("J_c", (12, n)),
            Block("R1", (3, 3)),
            Block("R2", (3, 3)),
            Block("W_c", (12, 1)),
            Block("W_a", (6, 1)),
            Block("W_r", (6, 1)),
            Block("xt_a", (6, 1)),
            Block("xt_r", (6, 1)),
            Block("xdot_r", (6, 1)),
            Block("Q", (12, 12)),
            Block("E", (6, 12)),
            Block("tau_ext", (n, 1)),
            Block("tau_l", (n, 1)),
            Block("b_m", (n, 1)),
            Block("b_M", (n, 1)),
            Block("gap", (1, 1)),
            Block("clamp", (1, 1)),
            Block("ramp", (1, 1)),
            Block("release", (1, 1)),
            Block("xdot_free", (12, 1)),
            Block("xdot_a_d", (6, 1)),
        ],
    )


def _c2_layout(n: int, X: Layout) -> Layout:
    """Context c2, task -> nullspace and command: the state after task, the HQP data and the outputs to report."""
    return Layout(
        "c2",
        [
            Block("x", (X.size, 1)),
            Block("J_c", (12, n)),
            Block("b_m", (n, 1)),
            Block("b_M", (n, 1)),
            Block("dq_c", (n, 1)),
            Block("N", (n, 2)),
            Block("target", (1, 1)),
            Block("W_r", (6, 1)),
            Block("W_r_d_star", (6, 1)),
            Block("W_c", (12, 1)),
            Block("tau_ext", (n, 1)),
            Block("tau_l", (n, 1)),
            Block("lost_now", (1, 1)),
            Block("gap", (1, 1)),
        ],
    )


def build(spec: ControllerSpec, robot: RobotFunctions) -> ControllerFunctions:
    """The four stage Functions of `spec` on `robot` (validates the spec first)."""
    spec.validate()
    n = robot.n
    U, X, P, Y = input_layout(n), state_layout(n), param_layout(spec), output_layout(n)
    q_min = robot.limits.lower + spec.position_margin
    q_max = robot.limits.upper - spec.position_margin
    v_max = robot.limits.velocity
    C1, C2 = _c1_layout(n, X), _c2_layout(n, X)
    # The stages are built in the tick's order (level1_active after task: it takes task's P).
    sense, J_sp = _sense(spec, robot, U, X, P, C1, q_min, q_max, v_max)
    task = _task(spec, U, X, P, C1, C2, J_sp)
    nullspace = _nullspace(spec, n, C2)
    level1_active = _level1_active(task, n)
    command = _command(spec, n, U, X, P, Y, C2, J_sp, q_min, q_max)
    check = input_check(U, *input_bounds(U, q_min, q_max, v_max, robot.limits.effort))
    return ControllerFunctions(
        spec, robot, U, X, P, Y, C1, C2, check, sense, level1_active, task, nullspace, command, q_min, q_max, v_max
    )


def _sense(spec, robot, U, X, P, C1, q_min, q_max, v_max) -> tuple[ca.Function, ca.Sparsity]:
    """sense(u, x, p) -> c1, friction QP (9) data: kinematics, F/T -> W_c, G, E-bar, Q, the first tick's
    state, the mode machine, observer (13), pose errors, velocity bounds and the friction estimate.
    Also returns the pattern of J_c, which task and command keep."""
    n = robot.n
    dt = spec.dt
    u, x, p = U.sym(), X.sym(), P.sym()
    iu, ix, ip = U.unpack(u), X.unpack(x), P.unpack(p)
    q, dq, tau, wr = iu["q"], iu["dq"], iu["tau"], iu["wrench"]
    p1, R1, p2, R2, J, M, Cm, g, W_c, W_cb, pa, Ra, G, E, Q, Q_inv, W_a, W_r, p_r, R_r = _kinematics(
        spec, robot, q, dq, wr
    )
    x1, mode, s0, r0 = _state_and_mode(spec, X, iu, ix, ip, q, dq, M, W_c, p1, R1, p2, R2, pa, Ra, p_r, R_r,
                                       q_min, q_max)  # fmt: skip
    tau_f = friction_torque(dq, ip["viscous_friction"], ip["coulomb_friction"], ip["coulomb_velocity"])
    r, s_new = momentum_observer(M, Cm, g, tau, tau_f, dq, s0, r0, ip["K_obs"], dt)
    x1["obs_s"], x1["obs_r"] = s_new, r
    tau_l = r + J.T @ W_cb
    xt_a = pose_error(pa, Ra, x1["p_a_d"], x1["R_a_d"])
    xt_r = pose_error(p_r, R_r, x1["p_r_d"], x1["R_r_d"])
    Rb = _blockdiag_rot(R1, R2)
    xdot = Q_inv.T @ (Rb.T @ (J @ dq))  # (6): [xdot_a; xdot_r] from the contact twists
    b_m, b_M = _velocity_bounds(spec, n, ip, x1, mode, q, q_min, q_max, v_max)
    fqp = _friction(spec, W_c, W_a, G, E, x1, ip)
    c1 = C1.pack(
        {
            "x": X.pack(x1),
            "J_c": J,
            "R1": R1,
            "R2": R2,
            "W_c": W_c,
            "W_a": W_a,
            "W_r": W_r,
            "xt_a": xt_a,
            "xt_r": xt_r,
            "xdot_r": xdot[6:12],
            "Q": Q,
            "E": E,
            "tau_ext": r,
            "tau_l": tau_l,
            "b_m": b_m,
            "b_M": b_M,
            "gap": ca.norm_2(p2 - p1),
            "clamp": mode["clamp"],
            "ramp": mode["ramp"],
            "release": mode["release"],
            "xdot_free": mode["xdot_free"],
            "xdot_a_d": mode["xdot_a_d"],
        }  # fmt: skip
    )
    sense = ca.Function(
        "sense", [u, x, p], _dense_vectors([c1, *fqp, mode["friction"]]), ["u", "x", "p"], ["c1", *QP_OUT, "friction"],
        {"cse": True},
    )  # fmt: skip
    return sense, J.sparsity()


def _kinematics(spec, robot, q, dq, wr):
    """Contact and F/T frames, J_c, the dynamics, the F/T wrenches at the contacts, the object's
    pose, the grasp matrices and the plates' relative pose."""
    rs = spec.robot
    R1a = ca.DM(np.array(spec.object_rotation_in_left))
    R2a = ca.DM(np.array(spec.object_rotation_in_right))
    p1, R1 = robot.frame[rs.left_contact](q)
    p2, R2 = robot.frame[rs.right_contact](q)
    ps1, Rs1 = robot.frame[rs.ft_frames[0]](q)
    ps2, Rs2 = robot.frame[rs.ft_frames[1]](q)
    J = ca.sparsify(robot.J_c(q))
    M, Cm, g = robot.M(q), robot.C(q, dq), robot.g(q)
    W1, W1b = contact_wrench(wr[:, 0], ps1, Rs1, p1, R1)
    W2, W2b = contact_wrench(wr[:, 1], ps2, Rs2, p2, R2)
    W_c, W_cb = ca.vertcat(W1, W2), ca.vertcat(W1b, W2b)
    pa, Ra = object_pose(p1, R1, p2, R2, R1a, R2a)
    G, E, Q, Q_inv = grasp_matrices(p1, R1, p2, R2, pa)
    W_a, W_r = G @ W_c, E @ W_c
    p_r, R_r = R1.T @ (p2 - p1), R1.T @ R2

    return p1, R1, p2, R2, J, M, Cm, g, W_c, W_cb, pa, Ra, G, E, Q, Q_inv, W_a, W_r, p_r, R_r


def _state_and_mode(spec, X, iu, ix, ip, q, dq, M, W_c, p1, R1, p2, R2, pa, Ra, p_r, R_r, q_min, q_max):
    """The state on the first tick (set-points from this reading), then the mode machine's
    transition and a new grasp's reseat: (x1, the mode's outputs, the observer's s and r before
    this tick)."""
    n, dt = len(spec.robot.joints), spec.dt
    first = ix["initialized"] < 0.5

    def keep(new, old):
        return ca.if_else(first, new, old)

    s0 = keep(M @ dq, ix["obs_s"])
    r0 = keep(ca.SX.zeros(n), ix["obs_r"])
    # The first tick's state: the set-points from this reading, the squeeze at its least, the
    # weight not yet known, the start mode; every other block starts at zero.
    seat = _grasp_seat(ip, pa, Ra, p_r, R_r, q)
    reset = {
        **seat,
        "q_ref": ca.fmin(ca.fmax(q, q_min), q_max),  # commands stay inside the limits
        "mode": ca.if_else(ip["start_clamped"] > 0.5, grasp_modes.MODE["CLAMP"], grasp_modes.MODE["OPEN"]),
    }
    x1 = {b.name: keep(_shaped(reset.get(b.name, 0.0), X, b.name), ix[b.name]) for b in X.blocks}
    x1["initialized"] = 1.0
    meas = {"press": ca.vertcat(-W_c[0], -W_c[6]), "p1": p1, "R1": R1, "p2": p2, "R2": R2, "pa": pa,
            "weight_f": x1["weight_f"]}  # fmt: skip
    mode = grasp_modes.transition(iu, x1, ip, dt, spec.mode_transitions, meas)
    x1.update({b: mode[b] for b in MODE_STATE})
    # Both plates touching in CLOSE: the clamp's set-points from this grasp, its states afresh.
    for name, value in seat.items():
        x1[name] = ca.if_else(mode["reseat"], _shaped(value, X, name), x1[name])
    x1["lost"] = ca.if_else(mode["clear_loss"], 0.0, x1["lost"])
    x1["armed"] = ca.if_else(mode["clear_loss"], 0.0, x1["armed"])
    return x1, mode, s0, r0


def _velocity_bounds(spec, n, ip, x1, mode, q, q_min, q_max, v_max):
    """The HQP's joint-velocity bounds (x1's q_ref moved by a first contact's step back)."""
    rs, dt = spec.robot, spec.dt
    # A plate's first contact in CLOSE: its arm's command steps back towards the measured pose
    # (the servos' lead while closing would go on pressing the plate in), by at most one tick at
    # the velocity limit, and this tick's bounds keep the whole step within it.
    n_left = len(rs.left_joints)
    touched_now = mode["touched_now"]
    arm_touched = ca.vertcat(ca.repmat(touched_now[0], n_left, 1), ca.repmat(touched_now[1], n - n_left, 1))
    back = arm_touched * ca.fmin(ca.fmax(q - x1["q_ref"], -v_max * dt), v_max * dt)
    x1["q_ref"] = x1["q_ref"] + back
    b_m, b_M = hqp.velocity_bounds(q, x1["q_ref"], q_min, q_max, v_max, ip["max_command_lead"], dt)
    b_m, b_M = ca.fmax(b_m, -v_max - back / dt), ca.fmin(b_M, v_max - back / dt)
    return b_m, b_M


def _friction(spec, W_c, W_a, G, E, x1, ip):
    """The friction estimate from this reading (into x1) and QP (9)'s data, posed with its mu."""
    dt = spec.dt
    # The friction estimate from this reading; QP (9) is posed with its mu (the spec's mu when off).
    can_probe, can_slip = grasp_modes.is_mode(x1["mode"], "CLAMP"), grasp_modes.is_mode(x1["mode"], "CLAMP", "LIFT")
    est = friction_estimate.estimate(W_c, W_a[2], x1, ip, dt, can_probe, can_slip)
    x1.update({k: est[k] for k in friction_estimate.STATE})
    fqp = friction_qp.friction_qp_data(
        G, E, W_a, friction_estimate.qp_mu(x1, ip), ip["lam"], ip["delta_y"], ip["delta_z"], ip["normal_force_max"],
        friction_estimate.qp_force_min(x1, ip), ip["regularisation"], spec.cone_faces,
        friction_estimate.cone_turns(W_c, ip),
    )  # fmt: skip
    return fqp


def _task(spec, U, X, P, C1, C2, J_sp) -> ca.Function:
    """task(u, p, c1, w, ok) -> c2, level-1 QP (15) data: from QP (9)'s w* (ok: 1 solved, 2 infeasible,
    0 failed) the squeeze target and its shaping, grasp loss, PID (10) -> W*_r,d, the internal (11) and
    object (8) admittances (with the weight feedforward) -> the contacts' twist, the joint admittance (14)."""
    rs = spec.robot
    dt = spec.dt
    u, p, c1s = U.sym(), P.sym(), C1.sym()
    w, ok = ca.SX.sym("w", 12), ca.SX.sym("ok")
    iu, ip, k1 = U.unpack(u), P.unpack(p), C1.unpack(c1s)
    xs = X.unpack(k1["x"])
    mode = xs["mode"]
    clamp = k1["clamp"] > 0.5
    in_close, in_release = grasp_modes.is_mode(mode, "CLOSE"), grasp_modes.is_mode(mode, "RELEASE")
    Ew, target, shaped, need = _squeeze_target(ip, xs, k1, w, ok, in_close, dt)
    grasp, held, scale, commanded = _grip(ip, xs, k1, target, in_close, in_release, clamp, dt)
    W_rd_star, pid_int, rest, xdot_r_c = _internal_loop(ip, xs, k1, Ew, ok, commanded, held, scale, dt)
    weight, xdot_a_c = _object_loop(ip, xs, k1, mode, grasp, held, dt)
    xdot_clamp = _blockdiag_rot(k1["R1"], k1["R2"]) @ (k1["Q"].T @ ca.vertcat(xdot_a_c, xdot_r_c))
    xdot_cmd = ca.if_else(clamp, xdot_clamp, k1["xdot_free"])
    # Keep J_c's structural zeros (left contact rows do not depend on right joints, and so on).
    Js = _with_sparsity(k1["J_c"], J_sp)
    l1 = hqp.level1_data(Js, xdot_cmd, k1["b_m"], k1["b_M"], ip["rho"])
    l1_free = hqp.level1_free(Js, xdot_cmd, ip["rho"], len(rs.left_joints))
    v_j = joint_admittance(
        k1["tau_l"], xs["v_j"], iu["q"], xs["q_d"], ip["Lambda_j"], ip["B_j"], ip["K_j"], dt,
        iu["dq"], ip["joint_damping_measured"],
    )  # fmt: skip
    x2 = dict(xs)
    x2.update({"pid_int": pid_int, "v_j": v_j, "target": commanded, "W_r_d_rest": rest, "need_f": need["need_f"]})
    x2.update({k: grasp[k] for k in ("armed", "gap0", "level", "collapsed", "lost")})
    x2.update({k: shaped[k] for k in ("target_f", "rate_f", "target_peak", "peak_age")})
    x2.update({k: v for k, v in weight.items() if k != "feed"})
    # The modes without a clamp keep its states as a new grasp starts them (the loss stays latched).
    for name, value in _clamp_fresh(ip).items():
        x2[name] = ca.if_else(clamp, x2[name], _shaped(value, X, name))
    c2 = C2.pack(
        {
            "x": X.pack(x2),
            "J_c": Js,
            "b_m": k1["b_m"],
            "b_M": k1["b_M"],
            "dq_c": v_j,
            "N": hqp.null_basis(Js, len(rs.left_joints)),
            "target": commanded,
            "W_r": k1["W_r"],
            "W_r_d_star": W_rd_star,
            "W_c": k1["W_c"],
            "tau_ext": k1["tau_ext"],
            "tau_l": k1["tau_l"],
            "lost_now": grasp["lost"] * (1 - xs["lost"]),
            "gap": k1["gap"],
        }  # fmt: skip
    )
    task = ca.Function(
        "task",
        [u, p, c1s, w, ok],
        _dense_vectors([c2, *l1, l1_free]),
        ["u", "p", "c1", "w", "ok"],
        ["c2", *QP_OUT, "free"],
        {"cse": True},
    )
    return task


def _squeeze_target(ip, xs, k1, w, ok, in_close, dt):
    """The squeeze target from QP (9)'s w* (ok: its outcome) and its shaping: (E w*, the target,
    the shaping's states, the grip need)."""
    Ew = k1["E"] @ w  # the internal wrench of QP (9)'s contact wrenches
    optimized = ca.fmax(Ew[0], friction_estimate.qp_force_min(xs, ip))
    # ok: 1 QP (9) solved; 2 infeasible (more load than the safe cones hold below normal_force_max):
    # the best the plates can do is their most, normal_force_max; 0 failed otherwise, or 3 not run
    # in this mode: keep the last
    solved, infeasible = ca.logic_and(ok > 0.5, ok < 1.5), ca.logic_and(ok > 1.5, ok < 2.5)
    from_qp = ca.if_else(infeasible, ip["normal_force_max"], ca.if_else(solved, optimized, xs["target_f"]))
    need = grip_need(k1["W_c"], k1["W_r"][0], xs, ip, dt)
    # armed: once the squeeze is established (before that its own rise reads as a lack)
    from_qp = ca.if_else(ip["squeeze_for_measured"] * xs["armed"] > 0.5, ca.fmax(from_qp, need["need"]), from_qp)
    # the tick a friction probe ends: the safe squeeze at once, not through the low-pass (the
    # object may be sliding; the force loop's own lag remains)
    probe_ended = (ip["friction_estimation"] > 0.5) * ca.logic_and(xs["probe"] < 0.5, xs["probe_age"] <= 0.5 * dt)
    shaped = squeeze_shaping(ca.fmin(from_qp, ip["normal_force_max"]), xs, ip, dt, probe_ended)
    # CLOSE ramps towards the QP's target low-passed, without the lead and the held peak: the
    # plates' impact on the object reads as a load for a few ms, which they would hold for
    # squeeze_hold_s.
    shaped["target_peak"] = ca.if_else(in_close, shaped["target_f"], shaped["target_peak"])
    # A friction probe lowers the squeeze on purpose and then raises it to the safe one: neither
    # is a load to hold the peak of (the return keeps its lead, the object may be sliding).
    probing = ca.logic_or(xs["probe"] > 0.5, xs["probe_age"] < ip["squeeze_hold_s"])
    shaped["target_peak"] = ca.if_else(probing, shaped["want"], shaped["target_peak"])
    shaped["peak_age"] = ca.if_else(ca.logic_or(in_close, probing), 0.0, shaped["peak_age"])
    target = ca.if_else(ip["constant_mode"] > 0.5, ip["constant_internal_force"], shaped["target_peak"])
    target = ca.fmin(target, ip["normal_force_max"])
    return Ew, target, shaped, need


def _grip(ip, xs, k1, target, in_close, in_release, clamp, dt):
    """Grasp-loss detection and the squeeze commanded (CLOSE's ramp, RELEASE's let-down, zero once
    lost): (the loss detector's states, held, the ramp's scale, the commanded squeeze)."""
    # each plate's own normal force (contact x is the normal out of the object: pressing is f_x < 0)
    pressing = ca.fmin(-k1["W_c"][0], -k1["W_c"][6])
    # Loss detection arms once CLOSE's ramp is over (the impact of the plates bounces for a few ms):
    # until then no squeeze reaches the target it is asked to reach.
    ramping = ca.logic_and(in_close, k1["ramp"] < 1.0)
    grasp = grasp_loss(pressing, ca.if_else(ramping, ca.inf, target), k1["gap"], xs, ip, dt)
    grasp["lost"] = ca.if_else(in_release, xs["lost"], grasp["lost"])  # RELEASE lets the squeeze go on purpose
    held = 1 - grasp["lost"]  # on a loss: no squeeze, no relative or object motion (the arms hold)
    # CLOSE ramps the squeeze up from contact to the target; RELEASE ramps it down to zero.
    scale = ca.if_else(in_close, k1["ramp"], ca.if_else(in_release, k1["release"], 1.0))
    commanded = ca.if_else(
        in_close,
        ca.fmax(ip["contact_force"], scale * target),
        ca.if_else(in_release, scale * xs["release_from"], target),
    )
    commanded = held * clamp * commanded
    return grasp, held, scale, commanded


def _internal_loop(ip, xs, k1, Ew, ok, commanded, held, scale, dt):
    """The internal wrench: QP (9)'s load sharing, the PID (10) -> W*_r,d and the internal
    admittance (11) -> the relative twist: (W*_r,d, the PID's integral, the sharing, the twist)."""
    # The rest of W_r,d = E w* (internal shear and moments): the tangential load sharing QP (9)
    # counted on, low-passed like the target and held while the QP has no answer. Its torsion is
    # zero at the optimum (the plates share the object's moment about the squeeze axis equally;
    # p_12 x f has no component along p_12): taken as zero, so no solver rounding reaches the
    # soft torsion loop (B_r = 0.25 N m s/rad turns 1e-3 N m into 4e-3 rad/s).
    Ew_rest = ca.vertcat(Ew[1], Ew[2], 0.0, Ew[4], Ew[5])
    rest_f = low_pass(xs["W_r_d_rest"], Ew_rest, ip["squeeze_filter_s"], dt)
    rest = ca.if_else(ca.logic_and(ok > 0.5, ok < 1.5), rest_f, xs["W_r_d_rest"])
    use_rest = (ip["internal_wrench_full"] > 0.5) * (ip["constant_mode"] < 0.5)
    W_rd_star, pid_int = internal_wrench_pid(
        commanded, k1["W_r"], k1["xdot_r"], xs["pid_int"], dt, ip["k_p"], ip["k_i"], ip["k_d"],
        ip["pid_integral_limit"], use_rest * scale * rest,
    )  # fmt: skip
    W_rd_star, pid_int = held * W_rd_star, held * pid_int
    xdot_r_c = held * internal_admittance(k1["W_r"], W_rd_star, k1["xt_r"], ip["K_r"], ip["B_r"])
    return W_rd_star, pid_int, rest, xdot_r_c


def _object_loop(ip, xs, k1, mode, grasp, held, dt):
    """The object admittance (8) with the weight fed forward (not while set down, not complying
    with a probe's slide): (the weight estimate's states, the object's twist)."""
    weight = weight_feedforward(k1["W_a"][2], grasp["armed"], xs, ip, dt)
    # LIFT and PLACE track their profile: the load the plates carry is followed, not complied
    # with (the table takes it over in PLACE); after PLACE the weight is to be found again.
    moving, placing = grasp_modes.is_mode(mode, "LIFT", "PLACE"), grasp_modes.is_mode(mode, "PLACE")
    weight["weight"] = ca.if_else(ca.logic_and(moving, grasp["armed"] > 0.5), weight["weight_f"], weight["weight"])
    weight["weight_at_grasp"] = ca.if_else(placing, 1.0, weight["weight_at_grasp"])
    weight["weight_f0"] = ca.if_else(placing, weight["weight_f"], weight["weight_f0"])
    # Set down by PLACE (until the next LIFT) the table carries the object: no weight fed forward,
    # so what the plates still carry is complied with and settled onto the table (a box that had
    # slid 1.3 mm in the grip met the table early, the plates kept 1.3-1.7 N, RELEASE was refused).
    feed = (ip["weight_feedforward"] > 0.5) * weight["weight"] * (xs["set_down"] < 0.5)
    W_a_less_weight = k1["W_a"] - ca.vertcat(0.0, 0.0, feed, 0.0, 0.0, 0.0)
    # In a friction probe a support short of the weight is the object starting to slide, not a
    # push from below: complying with it would lift the plates off the falling object.
    lift = ca.if_else(xs["probe"] > 0.5, ca.fmax(W_a_less_weight[2], 0.0), W_a_less_weight[2])
    W_a_less_weight = ca.vertcat(W_a_less_weight[0:2], lift, W_a_less_weight[3:6])
    xdot_a_c = held * (object_admittance(W_a_less_weight, k1["xt_a"], ip["K_a"], ip["B_a"]) + k1["xdot_a_d"])
    return weight, xdot_a_c


def _nullspace(spec, n: int, C2) -> ca.Function:
    """nullspace(c2, dq1) -> level-2 QP (16) data: the joint admittance's velocity on the null space of J_c."""
    rs = spec.robot
    c2s, dq1 = C2.sym(), ca.SX.sym("dq1", n)
    k2 = C2.unpack(c2s)
    N = _with_sparsity(k2["N"], _null_sparsity(n, len(rs.left_joints)))
    l2 = hqp.level2_data(N, dq1, k2["dq_c"], k2["b_m"], k2["b_M"])
    # an arm of 6 joints has no null space: its column of N is zero, its z is 0 (hqp.py)
    void = tuple(k for k, arm in enumerate((rs.left_joints, rs.right_joints)) if len(arm) == 6)
    l2_free = hqp.level2_exact(N, dq1, k2["dq_c"], l2[3], l2[4], void)
    nullspace = ca.Function(
        "nullspace", [c2s, dq1], _dense_vectors([*l2, l2_free]), ["c2", "dq1"], [*QP_OUT, "free"], {"cse": True}
    )
    return nullspace


def _level1_active(task: ca.Function, n: int) -> ca.Function:
    """level1_active(P, q, fixed, x_fixed) -> x, grad: level 1 with some bounds held (the active-set check
    of the runtime), on the pattern of task's P."""
    P1 = ca.SX.sym("P", task.sparsity_out(1))
    q1, fixed, x_fixed = ca.SX.sym("q", n), ca.SX.sym("fixed", n), ca.SX.sym("x_fixed", n)
    x_act, grad = hqp.box_qp_with_fixed(P1, q1, fixed, x_fixed)
    level1_active = ca.Function(
        "level1_active", [P1, q1, fixed, x_fixed], _dense_vectors([x_act, grad]),
        ["P", "q", "fixed", "x_fixed"], ["x", "grad"], {"cse": True},
    )  # fmt: skip
    return level1_active


def _command(spec, n: int, U, X, P, Y, C2, J_sp, q_min, q_max) -> ca.Function:
    """command(u, p, c2, dq1, z) -> y, x_next: dq = dq1 + N z, q_cmd within the limits, the priority
    violation and the outputs."""
    rs = spec.robot
    dt = spec.dt
    u, p, c2s = U.sym(), P.sym(), C2.sym()
    dq1, z = ca.SX.sym("dq1", n), ca.SX.sym("z", 2)
    k2 = C2.unpack(c2s)
    xs = X.unpack(k2["x"])
    dqs = dq1 + _with_sparsity(k2["N"], _null_sparsity(n, len(rs.left_joints))) @ z
    # The tick the object is lost the command restarts from the measured pose: the servos' lead
    # under the squeeze (their deflection) would otherwise close the plates on each other.
    q_meas = ca.fmin(ca.fmax(U.unpack(u)["q"], q_min), q_max)
    q_base = ca.if_else(k2["lost_now"] > 0.5, q_meas, xs["q_ref"])
    q_cmd = ca.fmin(ca.fmax(q_base + dt * dqs, q_min), q_max)
    x3 = dict(xs)
    x3["q_ref"] = q_cmd
    J3 = _with_sparsity(k2["J_c"], J_sp)
    viol = ca.mmax(ca.fabs(J3 @ (dqs - dq1)))
    W_r = k2["W_r"]
    y = Y.pack(
        {
            "q_cmd": q_cmd,
            "dq_cmd": dqs,
            "dq_1": dq1,
            "internal_force_target": k2["target"],
            "internal_force": W_r[0],
            "W_r": W_r,
            "W_r_d_star": k2["W_r_d_star"],
            "W_c": k2["W_c"],
            "tau_ext_hat": k2["tau_ext"],
            "tau_l_hat": k2["tau_l"],
            "priority_violation": viol,
            "object_lost": xs["lost"],
            "plate_gap": k2["gap"],
            "object_weight": xs["weight"],
            "grasp_armed": xs["armed"],
            "mode": xs["mode"],
            "mode_status": xs["mode_status"],
            "mode_answer": xs["mode_answer"],
            "mu_estimate": xs["mu_hat"],
            "mu_confidence": xs["mu_conf"],
            "friction_probe": xs["probe"],
        }  # fmt: skip
    )
    command = ca.Function(
        "command",
        [u, p, c2s, dq1, z],
        _dense_vectors([y, X.pack(x3)]),
        ["u", "p", "c2", "dq1", "z"],
        ["y", "x_next"],
        {"cse": True},
    )
    return command


def _dense_vectors(outputs):
    """Column vectors dense (the generated C passes them as plain arrays); matrices keep their
    sparsity (their nonzeros are what OSQP takes)."""
    return [ca.densify(o) if o.size2() == 1 else o for o in outputs]


def _null_sparsity(n: int, n_left: int) -> ca.Sparsity:
    """Pattern of N: column 0 on the left joints, column 1 on the right ones."""
    ones = ca.DM(n, 2)
    ones[0:n_left, 0] = 1
    ones[n_left:n, 1] = 1
    return ca.sparsify(ones).sparsity()


def _with_sparsity(M, sp):
    """M restricted to the pattern sp (entries outside it are structural zeros of J_c)."""
    out = ca.SX(sp)
    rows, cols = sp.get_triplet()
    for r, c in zip(rows, cols):
        out[r, c] = M[r, c]
    return out
