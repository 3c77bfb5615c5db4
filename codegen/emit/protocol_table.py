"""The runtime's UDP protocol, defined once: packet types, their fields, types, counts and meanings.

Everything else is derived from this table:
- runtime_c/rt/protocol_layout.h (written by `python -m codegen.emit.protocol_code`, checked by
  `make check-generated`): the constants, every field's offset and every packet's size as macros
  (in terms of CTL_N, the controller's joint count), the C structs of the decoded packets, and
  compile-time checks that the fields tile each packet;
- sim/rt_protocol.py: the struct formats, encoders and decoders (built from the table at import);
- the packet tables of runtime_c/rt/README.md (written and checked by the same generator);
- the ctypes mirrors of the C structs the tests use (tests/runtime_fixtures.py).

A field's count is a number of values, or a multiple of the joint count n (CTL_N in C; sim's NJ
in Python; 14 for the WalkerX, the value the README documents). Little-endian, reals IEEE-754
binary64; every packet is the header, its body, then a CRC-32 of everything before it.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

MAGIC = 0x54525857  # the bytes "WXRT"
VERSION = 1
DOC_JOINTS = 14  # the joint count the README's sizes and offsets are given for (the WalkerX)
MAX_PACKET = 1024  # the largest datagram the runtime reads
RX_WINDOW = 32  # seqs: how late a state may arrive and not count as lost (32 ms at 1 kHz)

# wire type -> (struct code, bytes, C type)
TYPES = {
    "u16": ("H", 2, "uint16_t"),
    "u32": ("I", 4, "uint32_t"),
    "i32": ("i", 4, "int32_t"),
    "u64": ("Q", 8, "uint64_t"),
    "f64": ("d", 8, "double"),
}


@dataclass(frozen=True)
class Field:
    """name: the contract name (packet field, C struct member, Python key); type: a key of TYPES;
    shape: () one value, (k,) or (a, b) values in C order; "n" in it: the joint count;
    meaning: the README's text; member: where the decoded struct holds it, if not in a member of
    its own name: a path into a struct the packet's struct embeds (STATE's q is `in.q`, the
    controller's CtlInput), so a robot input reaches the controller without a hand-written copy."""

    name: str
    type: str
    shape: tuple = ()
    meaning: str = ""
    member: str = ""

    def c_member(self) -> str:
        return self.member or self.name

    def count(self, n: int) -> int:
        c = 1
        for d in self.shape:
            c *= n if d == "n" else d
        return c

    def size(self, n: int) -> int:
        return TYPES[self.type][1] * self.count(n)

    def size_terms(self) -> tuple[int, int]:
        """(a, b): the field takes a + b * n bytes."""
        width = TYPES[self.type][1]
        fixed = 1
        per_n = 0
        for d in self.shape:
            if d == "n":
                per_n += 1
            else:
                fixed *= d
        if per_n > 1:
            raise ValueError(f"{self.name}: at most one joint-count dimension")
        return (0, width * fixed) if per_n else (width * fixed, 0)


@dataclass(frozen=True)
class Packet:
    """name: the README's and Python's name (STATE); code: the header's type; c_name: its
    RT_MSG_ and RT_<c_name>_ macros; struct: the C struct of the decoded packet (None: none);
    direction, when: for the README's heading; embeds: structs the decoded packet holds whole
    (the fields whose member starts with their name go there)."""

    name: str
    code: int
    c_name: str
    direction: str
    when: str
    fields: tuple[Field, ...]
    struct: str
    doc: str = ""
    embeds: tuple[tuple[str, str], ...] = ()  # (C type, member): structs inside the decoded one


HEADER = (
    Field("magic", "u32", (), '0x54525857, the bytes "WXRT"'),
    Field("version", "u16", (), "1"),
    Field(
        "type", "u16", (), "1 STATE, 2 COMMAND, 3 HELLO, 4 OPERATOR_REQUEST, 5 OPERATOR_REPLY (the operator's, below)"
    ),
    Field("length", "u32", (), "length of the whole packet [bytes]"),
    Field("seq", "u32", (), "the sender's sequence number, +1 per packet sent (its own count)"),
)
CRC = Field("crc32", "u32", (), "")  # its meaning (the bytes it covers) is written per packet

PACKETS = (
    Packet(
        "STATE",
        1,
        "STATE",
        "robot -> runtime",
        "one every 1 ms",
        (
            Field("t_sample_ns", "u64", (), "robot clock when the sensors were sampled [ns]; must increase"),
            Field("t_send_ns", "u64", (), "robot clock when the packet was sent [ns] (logged, not checked)"),
            Field("q", "f64", ("n",), "joint positions [rad], joint order below", member="in.q"),
            Field("dq", "f64", ("n",), "joint velocities [rad/s]", member="in.dq"),
            Field("tau", "f64", ("n",), "joint torques [N m]", member="in.tau"),
            Field("wrench", "f64", (2, 6), "left F/T fx fy fz mx my mz, then right F/T [N, N m]", member="in.wrench"),
            Field("robot_flags", "u32", (), "bit 0: servos enabled (following commands); other bits: send 0"),
        ),
        struct="RtState",
        doc="A decoded STATE packet: the sensor fields straight into the controller's input (in.t = t_sample_ns "
        "[s], set by the receiver).",
        embeds=(("CtlInput", "in"),),
    ),
    Packet(
        "COMMAND",
        2,
        "COMMAND",
        "runtime -> robot",
        "one per cycle after STARTUP",
        (
            Field("t_send_ns", "u64", (), "runtime clock (CLOCK_MONOTONIC) at sending [ns]"),
            Field("t_state_ns", "u64", (), "t_sample_ns of the newest state accepted"),
            Field("state_seq", "u32", (), "seq of the newest state accepted"),
            Field("mode", "u32", (), "0 RUN, 1 HOLD, 2 STOP, 3 BRAKE (see the modes below)"),
            Field("safety_reason", "u32", (), "why the runtime left RUN (codes below); 0 while running"),
            Field("ctl_status", "i32", (), "status of the last ctl_step (codes below)"),
            Field("q_cmd", "f64", ("n",), "position command [rad] (NaN in BRAKE)"),
            Field("dq_cmd", "f64", ("n",), "velocity command [rad/s] (0 in HOLD and STOP, NaN in BRAKE)"),
            Field("tau_l_hat", "f64", ("n",), "estimated arm disturbance torques [N m]"),
            Field("internal_force_target", "f64", (), "the squeeze target W*_r,dx [N]"),
            Field("internal_force", "f64", (), "the measured squeeze W_r,x [N]"),
            Field(
                "grasp_mode",
                "u32",
                (),
                "the controller's grasp mode after the tick (codes under The operator; telemetry, the robot "
                "ignores it)",
            ),
            Field(
                "grasp_status",
                "u32",
                (),
                "its mode status: the last request's or mode event's outcome (codes under The operator)",
            ),
        ),
        struct="RtCommand",
        doc="A COMMAND packet before encoding (grasp_mode, grasp_status: CtlOutput.mode, .mode_status).",
    ),
    Packet(
        "HELLO",
        3,
        "HELLO",
        "runtime -> robot",
        "every 10 ms in STARTUP",
        (Field("t_send_ns", "u64", (), "runtime clock at sending [ns]"),),
        struct="RtHello",
        doc="A HELLO packet.",
    ),
    Packet(
        "OPERATOR_REQUEST",
        4,
        "OP_REQUEST",
        "operator -> runtime",
        "",
        (
            Field("request", "u32", (), "the request code (table below): 1 GRASP, 2 LIFT, 3 PLACE, 4 RELEASE, 5 STOP"),
            Field("flags", "u32", (), "0 (other values: INVALID)"),
            Field(
                "pregrasp",
                "f64",
                (2, 6),
                "GRASP: the left then the right contact frame's pre-grasp pose [x, y, z, rotation vector] in the "
                "base frame [m, rad]; ignored by the other requests",
            ),
            Field(
                "move_offset",
                "f64",
                (3,),
                "LIFT, PLACE: the object's displacement [x, y, z] in the base frame [m]; ignored by the other requests",
            ),
        ),
        struct="RtOpRequest",
        doc="A decoded OPERATOR_REQUEST.",
    ),
    Packet(
        "OPERATOR_REPLY",
        5,
        "OP_REPLY",
        "runtime -> operator",
        "",
        (
            Field("request_seq", "u32", (), "the seq of the request this answers (0: an EVENT)"),
            Field("request", "u32", (), "its request code (0: an EVENT)"),
            Field("result", "u32", (), "what happened to it (result codes below)"),
            Field("grasp_mode", "u32", (), "the controller's grasp mode after `tick` (grasp_mode codes below)"),
            Field(
                "grasp_status",
                "u32",
                (),
                "its mode status after `tick` (grasp_status codes below): for ANSWERED the controller's verdict on "
                "the request",
            ),
            Field("mode_answer", "u32", (), "the request code grasp_status answers (0: none yet)"),
            Field("safety_state", "u32", (), "the runtime's state: 0 STARTUP, 1 RUN, 2 HOLD, 3 STOPPED"),
            Field("safety_reason", "u32", (), "why it left RUN (the safety_reason codes); 0 while running"),
            Field("ctl_status", "i32", (), "ctl_status of `tick`"),
            Field("state_seq", "u32", (), "the seq of the robot STATE `tick` ran on (0: no state yet)"),
            Field(
                "tick",
                "u64",
                (),
                "the control tick: the number of ctl_step calls before it (QUEUED: the tick the request goes into)",
            ),
            Field("t_state_ns", "u64", (), "t_sample_ns of that STATE"),
        ),
        struct="RtOpReply",
        doc="An OPERATOR_REPLY before encoding.",
    ),
)

# COMMAND's mode: (code, name, C enum)
MODES = (
    (0, "run", "RT_MODE_RUN"),
    (1, "hold", "RT_MODE_HOLD"),
    (2, "stop", "RT_MODE_STOP"),
    (3, "brake", "RT_MODE_BRAKE"),
)

# What the receiver makes of a datagram (RtRxResult): (code, name in the stats, C enum, meaning)
RX_RESULTS = (
    (0, "accepted", "RT_RX_ACCEPTED", ""),
    (1, "bad_size", "RT_RX_BAD_SIZE", "shorter than a header, or length field / size not the packet's"),
    (2, "bad_magic", "RT_RX_BAD_MAGIC", ""),
    (3, "bad_version", "RT_RX_BAD_VERSION", ""),
    (4, "bad_type", "RT_RX_BAD_TYPE", ""),
    (5, "bad_crc", "RT_RX_BAD_CRC", ""),
    (6, "duplicate", "RT_RX_DUPLICATE", "the seq last accepted"),
    (7, "out_of_order", "RT_RX_OUT_OF_ORDER", "older than the seq last accepted"),
    (8, "stale", "RT_RX_STALE", "newer seq, but its sample is not newer than the last accepted one"),
)


def packet(name: str) -> Packet:
    for p in PACKETS:
        if p.name == name:
            return p
    raise KeyError(name)


def all_fields(p: Packet) -> tuple[Field, ...]:
    """Every field of a packet on the wire: the header, the body, the CRC."""
    return HEADER + p.fields + (CRC,)


def offsets(p: Packet, n: int) -> dict[str, int]:
    """field name -> byte offset for n joints (header and CRC included)."""
    out, at = {}, 0
    for f in all_fields(p):
        out[f.name] = at
        at += f.size(n)
    return out


def size(p: Packet, n: int) -> int:
    return sum(f.size(n) for f in all_fields(p))


def struct_format(p: Packet, n: int) -> str:
    """The packet's struct format (little-endian, no padding): header, body, CRC."""
    return "<" + "".join(f"{f.count(n)}{TYPES[f.type][0]}" for f in all_fields(p))


def check_table() -> None:
    """Fails on a table whose fields would not be naturally aligned for some joint count (the C
    structs and every reader assume it) or whose names repeat."""
    codes = [p.code for p in PACKETS]
    assert len(set(codes)) == len(codes), "packet codes repeat"
    code_tables = (("SAFETY_STATES", SAFETY_STATES, 0), ("SAFETY_REASONS", SAFETY_REASONS, 0),
                   ("OP_RESULTS", OP_RESULTS, 1), ("MODES", MODES, 0), ("RX_RESULTS", RX_RESULTS, 0))  # fmt: skip
    for name, rows, first in code_tables:
        assert [r[0] for r in rows] == list(range(first, first + len(rows))), (
            f"{name}: codes not {first}, {first + 1}, ..."
        )
        assert len({r[1] for r in rows}) == len(rows), f"{name}: names repeat"
    for p in PACKETS:
        names = [f.name for f in all_fields(p)]
        assert len(set(names)) == len(names), f"{p.name}: field names repeat"
        homes = {m for _, m in p.embeds}
        for f in p.fields:
            assert not f.shape or f.type == "f64", f"{p.name}.{f.name}: arrays are f64 (the codecs' one array type)"
            home = f.c_member().split(".")[0] if "." in f.c_member() else None
            assert home is None or home in homes, f"{p.name}.{f.name}: member {f.member} is in no embedded struct"
        for n in (1, 2, 13, 14):
            for f in all_fields(p):
                width = TYPES[f.type][1]
                assert offsets(p, n)[f.name] % width == 0, f"{p.name}.{f.name} is not {width}-byte aligned for n={n}"
            assert struct.calcsize(struct_format(p, n)) == size(p, n)
            assert size(p, n) <= MAX_PACKET, f"{p.name}: {size(p, n)} bytes for n={n}, more than {MAX_PACKET}"


# The runtime's safety states (RtSafetyState; OPERATOR_REPLY.safety_state, stats_json): (code, name, C enum)
SAFETY_STATES = (
    (0, "startup", "RT_STARTUP"),
    (1, "run", "RT_RUN"),
    (2, "hold", "RT_HOLD"),
    (3, "stopped", "RT_STOPPED"),
)
# Why the runtime left RUN (RtReason; COMMAND and OPERATOR_REPLY's safety_reason, stats_json's reason):
# (code, name: the stats' and logs' identifier, meaning: the README's, message: what the runtime prints)
SAFETY_REASONS = (
    (0, "none", "running", "running"),
    (1, "sensor_not_finite", "a sensor value is NaN or infinite", "a sensor value is NaN or infinite"),
    (
        2,
        "sensor_out_of_range",
        "a sensor value is outside its plausible range",
        "a sensor value is outside its plausible range",
    ),
    (
        3,
        "sensor_frozen",
        "a sensor group repeats its values bit for bit",
        "a sensor repeats its values bit for bit (frozen)",
    ),
    (4, "controller_input", "ctl_step rejected its input", "the controller rejected its input"),
    (
        5,
        "level1_failed",
        "the level-1 QP (15) failed (or the controller is not initialised)",
        "the level-1 QP (15) failed (or the controller is not initialised)",
    ),
    (
        6,
        "qp_failures",
        (
            "friction or level-2 QP failures on `qp_fail_cycles` ticks in a row (an infeasible friction QP after "
            "the grasp is not one)"
        ),
        "QP failures on consecutive ticks",
    ),
    (7, "no_fresh_state", "no fresh robot state for `stale_cycles` cycles", "no fresh robot state for too many cycles"),
    (
        8,
        "link_loss",
        "more than `link_loss_max` states lost within `link_window` cycles",
        "too many robot states missing in the link window",
    ),
    (9, "output_not_finite", "the controller's output is not finite", "the controller's output is not finite"),
    (10, "signal", "SIGINT/SIGTERM: shutting down", "SIGINT/SIGTERM: shutting down"),
    (11, "duration", "end of the configured `duration_s`", "end of the configured duration"),
    (
        12,
        "startup_timeout",
        "no robot state within `startup_timeout_s` (nothing is commanded)",
        "no robot state at start-up",
    ),
    (
        13,
        "controller_param",
        "a controller parameter is outside its allowed range",
        "a controller parameter is outside its allowed range",
    ),
    (
        14,
        "object_lost",
        "the controller lost the object",
        "the controller lost the object (squeeze collapsed or plates closed past the grasp)",
    ),
    (
        15,
        "sensor_rate",
        "a joint moved faster than plausible since the last state, or its dq disagrees",
        "a measured joint moved faster than plausible since the last state, or its dq disagrees with that motion",
    ),
    (
        16,
        "servos_disabled",
        "robot_flags bit 0 clear (in RUN, or through all of STARTUP)",
        "the robot reports its servos disabled (robot_flags bit 0 clear)",
    ),
)
# OPERATOR_REPLY.result: (code, name, meaning); 0 is no result (never sent)
OP_RESULTS = (
    (
        1,
        "queued",
        (
            "received and valid: it goes into the controller's input on control tick `tick` (the next one; one "
            "later right after another request's tick). ANSWERED follows once that tick ran"
        ),
    ),
    (
        2,
        "answered",
        (
            "the controller ran it on `tick`: grasp_status is its verdict (ACCEPTED, or a REFUSED_*: nothing "
            "changed), grasp_mode the mode after it"
        ),
    ),
    (
        3,
        "event",
        (
            "no request (request_seq 0): the grasp mode or its status changed by itself on `tick` (APPROACH -> "
            "CLOSE, CLOSE -> CLAMP, LIFT -> CLAMP, CLOSE -> OPEN with NO_CONTACT, ...), or the safety state changed"
            " (`tick`: the next control tick)"
        ),
    ),
    (
        4,
        "not_running",
        (
            "the runtime is not in RUN (safety_state, safety_reason say where it is): nothing was done; also the "
            "second reply of a QUEUED request when the runtime left RUN before its tick, or on it (the safety layer"
            " did not take that tick's output: the robot holds)"
        ),
    ),
    (5, "busy", "a request is already waiting for its tick: nothing was done (wait for its ANSWERED)"),
    (
        6,
        "invalid",
        (
            "an unknown request code, flags not 0, or a value the controller's own input check rejects (not finite;"
            " a pre-grasp position beyond 5 m or rotation beyond 2 pi per axis; an offset beyond 1 m per axis): "
            "nothing was done, nothing tripped"
        ),
    ),
)


check_table()
