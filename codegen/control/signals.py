"""The controller's signal layouts: input u, state x, parameters p, output y, and the contexts
passed between the stages of one tick. Every layout is a contract shared by the Python
reference, the generated C (offset macros) and the FMU (variable names)."""

from __future__ import annotations

from codegen.control.layout import Block, Layout
from codegen.control.spec import ControllerSpec


def input_layout(n: int) -> Layout:
    return Layout(
        "u",
        [
            Block("q", (n, 1), "rad", "measured joint positions"),
            Block("dq", (n, 1), "rad/s", "measured joint velocities"),
            Block("tau", (n, 1), "N m", "measured joint torques"),
            Block("wrench", (6, 2), "N | N m", "F/T wrenches [f; m], sensor frames, left then right"),
            Block("mode_request", (1, 1), "1", "operator request: 0 none, 1 GRASP, 2 LIFT, 3 PLACE, 4 RELEASE, 5 STOP"),
            Block(
                "pregrasp",
                (6, 2),
                "m | rad",
                "GRASP's pre-grasp contact poses [p; rotation vector], base axes, left then right",
            ),
            Block("move_offset", (3, 1), "m", "LIFT's / PLACE's displacement of the object, base axes"),
        ],
    )


# The operator's blocks of the input (the grasp lifecycle's requests); zero: no request.
OPERATOR_INPUTS = ("mode_request", "pregrasp", "move_offset")


def pack_input(U: Layout, values: dict):
    """The input vector u of `values` (the sensor blocks at least); operator blocks not given are
    zero (no request)."""
    import numpy as np

    return U.pack_numeric({b.name: np.zeros(b.shape) for b in U.blocks if b.name in OPERATOR_INPUTS} | values)


def state_layout(n: int) -> Layout:
    return Layout(
        "x",
        [
            Block("initialized", (1, 1), "1", "0 until the first tick has set the set-points"),
            Block("obs_s", (n, 1), "N m s", "observer integral (13)"),
            Block("obs_r", (n, 1), "N m", "last tau_ext_hat (13)"),
            Block("q_ref", (n, 1), "rad", "last position command"),
            Block("v_j", (n, 1), "rad/s", "joint admittance velocity (14)"),
            Block("pid_int", (1, 1), "N s", "internal force error integral (10)"),
            Block("p_a_d", (3, 1), "m", "desired object position (8)"),
            Block("R_a_d", (3, 3), "1", "desired object orientation (8)"),
            Block("p_r_d", (3, 1), "m", "desired relative position of Sigma_2 in Sigma_1 (11)"),
            Block("R_r_d", (3, 3), "1", "desired relative orientation (11)"),
            Block("q_d", (n, 1), "rad", "joint admittance equilibrium (14)"),
            Block("target", (1, 1), "N", "last W*_r,dx"),
            Block("target_f", (1, 1), "N", "the QP's squeeze target, low-passed"),
            Block("rate_f", (1, 1), "N/s", "its rate, low-passed"),
            Block("target_peak", (1, 1), "N", "the shaped squeeze target held at its peak"),
            Block("peak_age", (1, 1), "s", "time since the shaped target last rose to its peak"),
            Block("armed", (1, 1), "1", "1 once the squeeze reached grasp_arm_fraction of its target"),
            Block("gap0", (1, 1), "m", "distance of the contact points when loss detection armed"),
            Block("level", (1, 1), "N", "the lesser plate normal force, low-passed (grasp loss)"),
            Block("collapsed", (1, 1), "s", "how long the squeeze has been below loss_force_fraction of its target"),
            Block("lost", (1, 1), "1", "1 once the object is lost (latched)"),
            Block("weight_f", (1, 1), "N", "the vertical force on the plates, low-passed"),
            Block("weight_anchor", (1, 1), "N", "its value when it last left weight_band"),
            Block("weight_settled", (1, 1), "s", "time it has stayed within weight_band of the anchor"),
            Block("weight_f0", (1, 1), "N", "the vertical force on the plates when the grasp armed"),
            Block("weight_at_grasp", (1, 1), "1", "1 until the grasp's weight is known"),
            Block("weight", (1, 1), "N", "the object's estimated weight"),
            Block("need_f", (2, 1), "N", "what each plate's squeeze lacks for its measured load, low-passed"),
            Block("W_r_d_rest", (5, 1), "N | N m", "W_r,d's shear and moments from QP (9), low-passed"),
            Block("mode", (1, 1), "1", "the active mode (grasp_modes.MODES)"),
            Block("mode_status", (1, 1), "1", "the last request's or mode event's outcome (grasp_modes.MODE_STATUS)"),
            Block("mode_answer", (1, 1), "1", "the request mode_status answers"),
            Block("last_request", (1, 1), "1", "last tick's mode_request (a request acts when it changes)"),
            Block("mode_t", (1, 1), "s", "time in the active mode"),
            Block("goal", (6, 2), "m | rad", "the accepted GRASP's pre-grasp poses"),
            Block("move_from", (3, 1), "m", "the object reference where LIFT / PLACE started"),
            Block("move_offset", (3, 1), "m", "the accepted LIFT / PLACE offset"),
            Block("move_time", (1, 1), "s", "duration of the LIFT / PLACE profile"),
            Block("touched", (2, 1), "1", "CLOSE: each plate has read contact"),
            Block("ramp_t", (1, 1), "s", "CLOSE: time since both plates touched"),
            Block("release_from", (1, 1), "N", "the squeeze target when RELEASE started"),
            Block("place_weight", (1, 1), "N", "the weight carried when PLACE started"),
            Block("unloaded_t", (1, 1), "s", "PLACE: how long the plates have carried at most place_load"),
            Block("mu_hat", (1, 1), "1", "the estimated true sliding friction coefficient"),
            Block("mu_conf", (1, 1), "1", "its confidence: 0 the start value, 0.5 a lower bound, 1 from a slip"),
            Block("probe", (1, 1), "1", "1 while a friction probe runs"),
            Block("mu_probe", (1, 1), "1", "the probe's mu for QP (9)"),
            Block("probe_ref", (1, 1), "N", "the support when the probe began"),
            Block("probe_peak", (1, 1), "1", "the largest friction ratio held in the probe"),
            Block("probe_weight", (1, 1), "N", "the support the last probe began with (0: none yet)"),
            Block("ratio_f", (1, 1), "1", "tangential over normal force of both plates, low-passed"),
            Block("support_f", (1, 1), "N", "the vertical force on the plates, low-passed over support_filter_s"),
            Block("ratio_ref", (1, 1), "1", "the ratio while the support was not short of the weight"),
            Block("slip_t", (1, 1), "s", "how long the slip condition has held"),
            Block("probe_age", (1, 1), "s", "time since the last friction probe ended (squeeze_hold_s at the start)"),
            Block("shear_f", (1, 1), "N", "both plates' tangential force, low-passed over support_filter_s"),
            Block("probe_shear", (1, 1), "N", "shear_f when the probe began"),
            Block("side_f", (1, 1), "N", "the plates' normal-force difference (a push along the squeeze), low-passed"),
            Block("probe_side", (1, 1), "N", "side_f when the probe began"),
            Block("probe_slid", (1, 1), "1", "1 once the probe's support fell short by twice slip_fraction"),
            Block("set_down", (1, 1), "1", "1 from a PLACE until the next LIFT (no probe)"),
        ],
    )


def output_layout(n: int) -> Layout:
    return Layout(
        "y",
        [
            Block("q_cmd", (n, 1), "rad", "position command"),
            Block("dq_cmd", (n, 1), "rad/s", "velocity command (level 2)"),
            Block("dq_1", (n, 1), "rad/s", "level-1 solution"),
            Block("internal_force_target", (1, 1), "N", "W*_r,dx"),
            Block("internal_force", (1, 1), "N", "measured W_r,x"),
            Block("W_r", (6, 1), "N | N m", "measured internal wrench, Sigma_1"),
            Block("W_r_d_star", (6, 1), "N | N m", "internal wrench reference after the PID (10)"),
            Block("W_c", (12, 1), "N | N m", "measured contact wrenches, contact frames"),
            Block("tau_ext_hat", (n, 1), "N m", "observer estimate (13)"),
            Block("tau_l_hat", (n, 1), "N m", "arm disturbance estimate (13)"),
            Block("priority_violation", (1, 1), "m/s | rad/s", "|J_c (dq_cmd - dq_1)|_inf"),
            Block("object_lost", (1, 1), "1", "1: the object is lost (status OBJECT_LOST)"),
            Block("plate_gap", (1, 1), "m", "distance between the two contact points"),
            Block("object_weight", (1, 1), "N", "the object's estimated weight (fed forward in (8))"),
            Block("grasp_armed", (1, 1), "1", "1 once the squeeze has reached its target (loss detection armed)"),
            Block(
                "mode", (1, 1), "1", "the active mode: 0 OPEN, 1 APPROACH, 2 CLOSE, 3 CLAMP, 4 LIFT, 5 PLACE, 6 RELEASE"
            ),
            Block("mode_status", (1, 1), "1", "outcome of the last request or mode event (grasp_modes.MODE_STATUS)"),
            Block("mode_answer", (1, 1), "1", "the request code mode_status answers (0: none yet)"),
            Block("mu_estimate", (1, 1), "1", "the estimated true sliding friction (QP (9) uses it / friction_safety)"),
            Block(
                "mu_confidence", (1, 1), "1", "0 the start value, 0.5 a lower bound (no slip in the probe), 1 measured"
            ),
            Block("friction_probe", (1, 1), "1", "1 while a friction probe lowers the squeeze"),
        ],
    )


# Tunable parameters, in this order: spec field name -> layout block.
TUNABLE_VECTORS6 = ("K_a", "B_a", "K_r", "B_r")
TUNABLE_JOINT = ("K_obs", "Lambda_j", "B_j", "K_j", "viscous_friction", "coulomb_friction")
TUNABLE_SCALARS = (
    "k_p", "k_i", "k_d", "pid_integral_limit", "rho", "mu", "lam", "delta_y", "delta_z",
    "normal_force_max", "internal_force_min", "regularisation", "constant_internal_force",
    "max_command_lead", "coulomb_velocity", "squeeze_filter_s", "squeeze_lead_s", "squeeze_hold_s",
    "squeeze_hold_band", "squeeze_fall_rate", "grasp_arm_fraction", "loss_force_fraction", "loss_dwell",
    "loss_gap_margin", "weight_feedforward", "weight_filter_s", "weight_band", "weight_min", "weight_grasp_s",
    "weight_dwell_s", "weight_adopt_s", "internal_wrench_full",
    "squeeze_for_measured", "joint_damping_measured",
    "start_clamped", "approach_speed", "approach_rate", "approach_gain", "approach_tol", "approach_tol_rad",
    "approach_time_max", "close_speed", "close_travel", "contact_force", "squeeze_ramp_s", "move_speed",
    "move_offset_max", "place_speed", "place_extra", "place_load", "place_dwell_s", "release_ramp_s", "release_gap",
    "release_load_max", "friction_estimation", "friction_safety", "mu_estimate_min", "probe_rate",
    "probe_force_min", "probe_mu_max", "probe_settle_s", "probe_reprobe", "ratio_filter_s", "support_filter_s",
    "slip_fraction", "slip_dwell_s", "slip_ratio_margin", "probe_disturb_min",
)  # fmt: skip


def param_layout(spec: ControllerSpec) -> Layout:
    meta = {name: m for name, _, m in spec.numeric_fields()}
    n = len(spec.robot.joints)
    blocks = [Block(k, (6, 1), meta[k]["unit"], meta[k]["doc"]) for k in TUNABLE_VECTORS6]
    blocks += [Block(k, (n, 1), meta[k]["unit"], meta[k]["doc"]) for k in TUNABLE_JOINT]
    blocks += [Block(k, (1, 1), meta[k]["unit"], meta[k]["doc"]) for k in TUNABLE_SCALARS]
    blocks.append(Block("constant_mode", (1, 1), "1", "1: W*_r,dx = constant_internal_force, 0: from QP (9)"))
    return Layout("p", blocks)


def param_ranges(spec: ControllerSpec) -> tuple[list, list, list]:
    """Per element of the parameter vector: its spec field's (lo, hi, lo_open)."""
    meta = {name: m for name, _, m in spec.numeric_fields()}
    lo, hi, lo_open = [], [], []
    for b in param_layout(spec).blocks:
        m = meta.get(b.name, {"lo": 0.0, "hi": 1.0, "lo_open": False})  # constant_mode: a 0/1 switch
        lo += [m["lo"]] * b.size
        hi += [m["hi"]] * b.size
        lo_open += [1 if m["lo_open"] else 0] * b.size
    return lo, hi, lo_open


def param_values(spec: ControllerSpec) -> dict:
    values = {b.name: getattr(spec, b.name) for b in param_layout(spec).blocks if b.name != "constant_mode"}
    values["constant_mode"] = 1.0 if spec.internal_force_mode == "constant" else 0.0
    return values
