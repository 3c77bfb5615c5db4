"""The grasp lifecycle: the controller's modes, the operator's requests and the transitions
between them, in one tick of the generated controller (casadi, evaluated in `sense`).

| mode     | what the arms do                                                                  |
| -------- | --------------------------------------------------------------------------------- |
| OPEN     | hold the hands (contact frames still; the joint admittance (14) in the null space)  |
| APPROACH | each contact frame to its pre-grasp pose (given with GRASP), at most approach_speed |
|          | and approach_rate, through the HQP (joint position and velocity limits); at the     |
|          | poses (within approach_tol, approach_tol_rad) -> CLOSE                              |
| CLOSE    | each plate along its normal into the object at close_speed until its F/T sensor     |
|          | reads contact_force; with both in contact the set-points are taken from the grasp   |
|          | and the squeeze ramps to the friction-QP target over squeeze_ramp_s; once it has    |
|          | reached it (loss detection armed) -> CLAMP                                          |
| CLAMP    | the paper's controller (the friction QP (9) runs only in CLAMP, LIFT, PLACE and in  |
|          | CLOSE once both plates touch: nothing to be infeasible before there is a contact)   |
| LIFT     | CLAMP with the object reference moved by the request's offset on a quintic profile  |
|          | (peak speed move_speed), then CLAMP                                                 |
| PLACE    | the same profile, then on along the offset at place_speed for at most place_extra:  |
|          | it ends at touch-down, the plates carrying at most place_load for place_dwell_s (a  |
|          | slip's dip is shorter; the object reference then where the object is), -> CLAMP;    |
|          | with no touch-down -> CLAMP, NOT_PLACED                                             |
| RELEASE  | the squeeze ramps to zero over release_ramp_s, then the plates open along their     |
|          | normals by release_gap at close_speed -> OPEN                                       |

A request acts on the tick its code changes to a nonzero value (a held code is one request).
It is looked up in the spec's `mode_transitions`, (request, from mode, to mode); a request
with no entry for the current mode, or whose guard fails, is refused: the mode status says so
and nothing else changes. Guards: RELEASE only with the plates carrying at most
release_load_max of vertical load (the object supported); LIFT and PLACE only for an offset of
at most move_offset_max. STOP from a RELEASE past its squeeze ramp goes to OPEN (the plates are
off the object). Events that end a mode by themselves: CLOSE travelling close_travel without
both plates in contact (-> OPEN, NO_CONTACT), APPROACH not at its poses within
approach_time_max (-> OPEN, NOT_REACHED), the object lost in CLOSE, CLAMP, LIFT or PLACE (-> OPEN,
LOST; the loss stays latched, the controller status OBJECT_LOST, until a GRASP is accepted).
"""

from __future__ import annotations

import casadi as ca

from codegen.control.so3 import exp3, log3

# Codes are contracts (CtlInput.mode_request, the outputs mode / mode_status, the FMU, the
# runtime's operator packets): append, never renumber.
MODES = ("OPEN", "APPROACH", "CLOSE", "CLAMP", "LIFT", "PLACE", "RELEASE")
REQUESTS = ("NONE", "GRASP", "LIFT", "PLACE", "RELEASE", "STOP")
MODE_STATUS = [
    ("NONE", "no request yet"),
    ("ACCEPTED", "the last request was accepted"),
    ("REFUSED", "the last request is not allowed from the mode it came in: nothing changed"),
    ("REFUSED_LOADED", "RELEASE refused: the plates carry more than release_load_max (the object is not supported)"),
    ("REFUSED_TOO_FAR", "LIFT or PLACE refused: the offset is longer than move_offset_max"),
    ("NO_CONTACT", "CLOSE found no contact on both plates within close_travel: stopped, OPEN"),
    ("NOT_REACHED", "APPROACH did not reach the pre-grasp poses within approach_time_max: stopped, OPEN"),
    ("LOST", "the object was lost: squeeze zero, OPEN (latched until a GRASP is accepted)"),
    ("NOT_PLACED", "PLACE found no support within place_extra past its offset: the object still held, CLAMP"),
]
# What each mode and request does (runtime_c/rt/README.md's code tables are generated from these)
MODE_DOC = {
    "OPEN": "the hands held where they are, no squeeze",
    "APPROACH": "each contact frame moving to its pre-grasp pose (at most approach_speed)",
    "CLOSE": (
        "the plates moving along their normals at close_speed until both read contact, then the squeeze ramping to "
        "its target"
    ),
    "CLAMP": "the paper's controller: the object held",
    "LIFT": "CLAMP with the object reference moving by the offset",
    "PLACE": "the same, down to a touch-down",
    "RELEASE": "the squeeze ramping to zero, then the plates opening by release_gap",
}
REQUEST_DOC = {
    "NONE": "no request (never sent: INVALID)",
    "GRASP": (
        "from OPEN: APPROACH the pre-grasp poses, then CLOSE along the plate normals until both touch, squeeze up -> "
        "CLAMP"
    ),
    "LIFT": "from CLAMP: move the object by move_offset on a smooth profile, then CLAMP",
    "PLACE": "from CLAMP: the same, then on along the offset slowly until the object stands (touch-down), then CLAMP",
    "RELEASE": "from CLAMP with the object supported: the squeeze ramps to zero, then the plates open -> OPEN",
    "STOP": (
        "stop the motion: APPROACH and CLOSE -> OPEN (the hands held); LIFT and PLACE -> CLAMP (the object held where "
        "it is); RELEASE -> CLAMP during its squeeze ramp, OPEN once the plates open; in OPEN and CLAMP accepted, "
        "nothing moves"
    ),
}
MODE = {name: k for k, name in enumerate(MODES)}
REQUEST = {name: k for k, name in enumerate(REQUESTS)}
MODE_STATUS_CODE = {name: k for k, (name, _) in enumerate(MODE_STATUS)}

DEFAULT_TRANSITIONS = (
    ("GRASP", "OPEN", "APPROACH"),
    ("LIFT", "CLAMP", "LIFT"),
    ("PLACE", "CLAMP", "PLACE"),
    ("RELEASE", "CLAMP", "RELEASE"),
    ("STOP", "OPEN", "OPEN"),
    ("STOP", "APPROACH", "OPEN"),
    ("STOP", "CLOSE", "OPEN"),
    ("STOP", "CLAMP", "CLAMP"),
    ("STOP", "LIFT", "CLAMP"),
    ("STOP", "PLACE", "CLAMP"),
    ("STOP", "RELEASE", "CLAMP"),
)
MIN_MOVE_S = 0.2  # [s] the shortest LIFT / PLACE profile


def validate_transitions(table) -> str | None:
    """What is wrong with a mode_transitions table, or None."""
    if not isinstance(table, tuple) or not table:
        return "must be a non-empty tuple of (request, from mode, to mode)"
    seen = set()
    for k, entry in enumerate(table):
        if not (isinstance(entry, tuple) and len(entry) == 3):
            return f"entry {k} {entry!r} is not (request, from mode, to mode)"
        req, src, dst = entry
        if req not in REQUESTS[1:]:
            return f"entry {k}: request {req!r}, allowed {', '.join(REQUESTS[1:])}"
        for m in (src, dst):
            if m not in MODES:
                return f"entry {k}: mode {m!r}, allowed {', '.join(MODES)}"
        if req == "GRASP" and (src, dst) != ("OPEN", "APPROACH"):
            return f"entry {k}: GRASP leads from OPEN to APPROACH only (the pre-grasp poses are its data)"
        if (req, src) in seen:
            return f"entry {k}: a second entry for {req} from {src}"
        seen.add((req, src))
    return None


def is_mode(m, *names):
    """m (a casadi scalar holding a mode code) is one of `names`."""
    out = 0
    for name in names:
        out = ca.logic_or(out, ca.fabs(m - MODE[name]) < 0.5)
    return out


def smooth_step(tau):
    """Quintic 0 -> 1 on tau in [0, 1] with zero velocity and acceleration at both ends, and its
    derivative in tau."""
    t = ca.fmin(ca.fmax(tau, 0.0), 1.0)
    return t**3 * (10 - 15 * t + 6 * t**2), 30 * t**2 * (1 - t) ** 2


def _saturate(v, limit):
    """v scaled down to norm `limit` when longer."""
    n = ca.norm_2(v)
    return v * ca.fmin(1.0, limit / ca.fmax(n, 1e-12))


def transition(u: dict, x: dict, p: dict, dt: float, table, meas: dict) -> dict:
    """This tick's mode state and what it asks of the rest of the tick.

    u: the input blocks (mode_request, pregrasp, move_offset); x: the state after the first
    tick's reset; p: the parameters; meas: press (2) [N] each plate's measured normal force,
    p1, R1, p2, R2 the contact frames, pa the object position, weight_f the vertical load
    the plates carried last tick [N]. Returns the state blocks of the mode machine and
    clamp (1: the clamping controller runs), friction (1: QP (9) runs), reseat (1: the grasp's
    set-points are taken this tick), touched_now (2: a plate's first contact in CLOSE), xdot_free
    (12) the contact twists [v1; w1; v2; w2] of the modes without a clamp, xdot_a_d (6) the
    object reference's twist, p_a_d its position, ramp (the CLOSE ramp's fraction), release (the
    RELEASE squeeze's remaining fraction).
    """
    m0 = x["mode"]
    t_mode = x["mode_t"] + dt
    r = ca.floor(u["mode_request"] + 0.5)
    edge = ca.logic_and(r > 0.5, ca.fabs(r - x["last_request"]) > 0.5)
    code = MODE_STATUS_CODE

    # ---- events that end a mode by themselves (checked on the mode the tick starts in) ------
    goal = x["goal"]
    e1 = goal[0:3, 0] - meas["p1"]
    e2 = goal[0:3, 1] - meas["p2"]
    r1 = log3(exp3(goal[3:6, 0]) @ meas["R1"].T)
    r2 = log3(exp3(goal[3:6, 1]) @ meas["R2"].T)
    arrived = ca.logic_and(
        ca.fmax(ca.norm_2(e1), ca.norm_2(e2)) <= p["approach_tol"],
        ca.fmax(ca.norm_2(r1), ca.norm_2(r2)) <= p["approach_tol_rad"],
    )
    touched = ca.vertcat(
        ca.fmax(x["touched"][0], meas["press"][0] >= p["contact_force"]),
        ca.fmax(x["touched"][1], meas["press"][1] >= p["contact_force"]),
    )
    both = touched[0] * touched[1]
    ramp_t = ca.if_else(x["touched"][0] * x["touched"][1] > 0.5, x["ramp_t"] + dt, 0.0)
    travel = p["close_speed"] * t_mode
    move_tau = t_mode / ca.fmax(x["move_time"], dt)
    descent = p["place_speed"] * ca.fmax(0.0, t_mode - x["move_time"])  # PLACE past its profile
    opening_t = t_mode - p["release_ramp_s"]
    # the object carried at PLACE's start, and now no more than place_load: it stands on something
    unloaded = ca.logic_and(x["place_weight"] > 2 * p["place_load"], meas["weight_f"] <= p["place_load"])
    unloaded_t = ca.if_else(ca.logic_and(is_mode(m0, "PLACE"), unloaded), x["unloaded_t"] + dt, 0.0)

    m, status = m0, x["mode_status"]

    def event(cond, to, st=None):
        nonlocal m, status
        m = ca.if_else(cond, MODE[to], m)
        if st is not None:
            status = ca.if_else(cond, code[st], status)

    in_approach, in_close = is_mode(m0, "APPROACH"), is_mode(m0, "CLOSE")
    event(ca.logic_and(in_approach, arrived), "CLOSE")
    event(ca.logic_and(in_approach, ca.logic_and(ca.logic_not(arrived), t_mode > p["approach_time_max"])), "OPEN",
          "NOT_REACHED")  # fmt: skip
    event(ca.logic_and(in_close, ca.logic_and(both < 0.5, travel > p["close_travel"])), "OPEN", "NO_CONTACT")
    event(ca.logic_and(in_close, ca.logic_and(ramp_t >= p["squeeze_ramp_s"] - 0.5 * dt, x["armed"] > 0.5)), "CLAMP")
    in_place = is_mode(m0, "PLACE")
    touchdown = ca.logic_and(in_place, unloaded_t >= p["place_dwell_s"] - 0.5 * dt)
    event(ca.logic_and(is_mode(m0, "LIFT"), move_tau >= 1.0), "CLAMP")
    event(touchdown, "CLAMP")
    event(ca.logic_and(in_place, ca.logic_and(ca.logic_not(touchdown), descent > p["place_extra"])), "CLAMP",
          "NOT_PLACED")  # fmt: skip
    event(ca.logic_and(is_mode(m0, "RELEASE"), p["close_speed"] * opening_t >= p["release_gap"]), "OPEN")
    holding = ca.logic_or(is_mode(m0, "CLAMP", "LIFT", "PLACE"), ca.logic_and(in_close, both > 0.5))
    event(ca.logic_and(holding, x["lost"] > 0.5), "OPEN", "LOST")
    m_auto = m

    # ---- the operator's request, against the mode after those events ------------------------
    to = -1.0
    for req, src, dst in table:
        hit = ca.logic_and(ca.fabs(r - REQUEST[req]) < 0.5, is_mode(m_auto, src))
        if req == "STOP" and src == "RELEASE":  # past its squeeze ramp the plates are off the object
            dst_code = ca.if_else(opening_t >= 0.0, MODE["OPEN"], MODE[dst])
        else:
            dst_code = MODE[dst]
        to = ca.if_else(hit, dst_code, to)
    allowed = to > -0.5
    offset = u["move_offset"]
    moving = ca.logic_or(ca.fabs(r - REQUEST["LIFT"]) < 0.5, ca.fabs(r - REQUEST["PLACE"]) < 0.5)
    too_far = ca.logic_and(moving, ca.norm_2(offset) > p["move_offset_max"])
    loaded = ca.logic_and(ca.fabs(r - REQUEST["RELEASE"]) < 0.5, meas["weight_f"] > p["release_load_max"])
    accept = ca.logic_and(edge, ca.logic_and(allowed, ca.logic_not(ca.logic_or(too_far, loaded))))
    refuse_status = ca.if_else(
        ca.logic_not(allowed), code["REFUSED"], ca.if_else(loaded, code["REFUSED_LOADED"], code["REFUSED_TOO_FAR"])
    )
    status = ca.if_else(accept, code["ACCEPTED"], ca.if_else(edge, refuse_status, status))
    answer = ca.if_else(edge, r, x["mode_answer"])
    m = ca.if_else(accept, to, m_auto)
    changed = ca.fabs(m - m0) > 0.5
    t_mode = ca.if_else(ca.logic_or(changed, accept), 0.0, t_mode)

    def on(req):
        return ca.logic_and(accept, ca.fabs(r - REQUEST[req]) < 0.5)

    grasp, start_move = on("GRASP"), ca.logic_or(on("LIFT"), on("PLACE"))
    goal = ca.if_else(grasp, u["pregrasp"], x["goal"])
    move_from = ca.if_else(start_move, x["p_a_d"], x["move_from"])
    move_offset = ca.if_else(start_move, offset, x["move_offset"])
    move_time = ca.if_else(start_move, ca.fmax(MIN_MOVE_S, 1.875 * ca.norm_2(offset) / p["move_speed"]), x["move_time"])
    place_weight = ca.if_else(on("PLACE"), x["weight"], ca.if_else(is_mode(m, "PLACE"), x["place_weight"], 0.0))
    release_from = ca.if_else(on("RELEASE"), x["target"], x["release_from"])
    in_close_now = is_mode(m, "CLOSE")
    touched = ca.if_else(ca.logic_and(in_close_now, ca.logic_not(changed)), touched, ca.DM.zeros(2))
    both = touched[0] * touched[1]
    ramp_t = ca.if_else(both > 0.5, ramp_t, 0.0)
    reseat = ca.logic_and(both > 0.5, x["touched"][0] * x["touched"][1] < 0.5)
    touched_now = ca.vertcat(touched[0] * (1 - x["touched"][0]), touched[1] * (1 - x["touched"][1]))

    # ---- what the new mode asks of this tick ----------------------------------------------
    s, ds = smooth_step(t_mode / ca.fmax(move_time, dt))
    moves = is_mode(m, "LIFT", "PLACE")
    direction = move_offset / ca.fmax(ca.norm_2(move_offset), 1e-9)
    past = ca.logic_and(is_mode(m, "PLACE"), t_mode > move_time)  # PLACE on along the offset, slowly
    p_a_d = ca.if_else(moves, move_from + s * move_offset + ca.if_else(past, descent, 0.0) * direction, x["p_a_d"])
    p_a_d = ca.if_else(ca.logic_and(touchdown, ca.logic_not(accept)), meas["pa"], p_a_d)  # rest where it landed
    v_a_d = ca.if_else(past, p["place_speed"] * direction, ds / ca.fmax(move_time, dt) * move_offset)
    xdot_a_d = ca.if_else(moves, ca.vertcat(v_a_d, ca.DM.zeros(3)), ca.DM.zeros(6))
    release_on = is_mode(m, "RELEASE")
    squeezing_off = ca.logic_and(release_on, t_mode >= p["release_ramp_s"])
    friction = ca.logic_or(is_mode(m, "CLAMP", "LIFT", "PLACE"), ca.logic_and(in_close_now, both > 0.5))
    clamp = ca.logic_or(friction, ca.logic_and(release_on, ca.logic_not(squeezing_off)))

    # Contact twists of the modes without a clamp, base axes.
    k = p["approach_gain"]
    n1, n2 = meas["R1"][:, 0], meas["R2"][:, 0]  # contact x: the plate normal out of the object
    approach = ca.vertcat(
        _saturate(k * e1, p["approach_speed"]),
        _saturate(k * r1, p["approach_rate"]),
        _saturate(k * e2, p["approach_speed"]),
        _saturate(k * r2, p["approach_rate"]),
    )
    approach = ca.if_else(grasp, ca.DM.zeros(12), approach)  # the goal's errors above are the old goal's
    close = ca.vertcat(-p["close_speed"] * (1 - touched[0]) * n1, ca.DM.zeros(3),
                       -p["close_speed"] * (1 - touched[1]) * n2, ca.DM.zeros(3))  # fmt: skip
    open_ = ca.vertcat(p["close_speed"] * n1, ca.DM.zeros(3), p["close_speed"] * n2, ca.DM.zeros(3))
    xdot_free = ca.if_else(
        is_mode(m, "APPROACH"), approach, ca.if_else(in_close_now, close, ca.if_else(squeezing_off, open_, 0.0))
    )
    ramp = ca.fmin(1.0, ramp_t / p["squeeze_ramp_s"])
    release = ca.fmax(0.0, 1.0 - t_mode / p["release_ramp_s"])
    return {
        "mode": m,
        "mode_status": status,
        "mode_answer": answer,
        "last_request": r,
        "mode_t": t_mode,
        "goal": goal,
        "move_from": move_from,
        "move_offset": move_offset,
        "move_time": move_time,
        "touched": touched,
        "ramp_t": ramp_t,
        "release_from": release_from,
        "place_weight": place_weight,
        "unloaded_t": ca.if_else(is_mode(m, "PLACE"), unloaded_t, 0.0),
        "p_a_d": p_a_d,
        "clear_loss": grasp,
        "clamp": clamp,
        "friction": friction,
        "reseat": reseat,
        "touched_now": touched_now,
        "xdot_free": xdot_free,
        "xdot_a_d": xdot_a_d,
        "ramp": ramp,
        "release": release,
    }
