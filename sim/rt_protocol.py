"""The robot side of the runtime's UDP protocol (runtime_c/rt/protocol.h has the byte layout).

Little-endian, float64 reals, a 16-byte header (magic "WXRT", version, type, length, seq) and a
CRC-32 (zlib.crc32) of everything before it as the last 4 bytes. STATE goes robot -> runtime,
COMMAND and HELLO runtime -> robot. Sizes are for 14 joints. The operator's side: OPERATOR_REQUEST
goes operator -> the runtime's operator_port, OPERATOR_REPLY back (runtime_c/rt/operator.h).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

from sim.controller import NJ

MAGIC = 0x54525857
VERSION = 1
STATE, COMMAND, HELLO, OP_REQUEST, OP_REPLY = 1, 2, 3, 4, 5
MODE_RUN, MODE_HOLD, MODE_STOP, MODE_BRAKE = 0, 1, 2, 3  # BRAKE: q_cmd, dq_cmd NaN, stop where you are
MODES = {MODE_RUN: "run", MODE_HOLD: "hold", MODE_STOP: "stop", MODE_BRAKE: "brake"}

_HEADER = struct.Struct("<IHHII")  # magic, version, type, length, seq
_STATE_BODY = struct.Struct(f"<QQ{3 * NJ + 12}dI")  # t_sample_ns, t_send_ns, q dq tau wrench, robot_flags
_COMMAND_BODY = struct.Struct(f"<QQIIIi{3 * NJ + 2}dII")  # t_send, t_state, state_seq, mode, reason, status,
# q_cmd dq_cmd tau_l_hat, internal_force_target, internal_force, grasp_mode, grasp_status
_HELLO_BODY = struct.Struct("<Q")
STATE_SIZE = _HEADER.size + _STATE_BODY.size + 4  # 472
COMMAND_SIZE = _HEADER.size + _COMMAND_BODY.size + 4  # 404
HELLO_SIZE = _HEADER.size + _HELLO_BODY.size + 4  # 28
_OP_REQUEST_BODY = struct.Struct("<II12d3d")  # request, flags, pregrasp (2, 6), move_offset (3,)
_OP_REPLY_BODY = struct.Struct("<IIIIIIIIiIQQ")  # see OpReply
OP_REQUEST_SIZE = _HEADER.size + _OP_REQUEST_BODY.size + 4  # 148
OP_REPLY_SIZE = _HEADER.size + _OP_REPLY_BODY.size + 4  # 76
# OPERATOR_REPLY results (operator.h RT_OP_*)
QUEUED, ANSWERED, EVENT, NOT_RUNNING, BUSY, INVALID = 1, 2, 3, 4, 5, 6
RESULTS = {QUEUED: "queued", ANSWERED: "answered", EVENT: "event", NOT_RUNNING: "not_running", BUSY: "busy",
           INVALID: "invalid"}  # fmt: skip
SAFETY_STATES = ("startup", "run", "hold", "stopped")


class ProtocolError(ValueError):
    """A datagram that is not a well-formed packet of the expected type."""


def _seal(body: bytes) -> bytes:
    return body + struct.pack("<I", zlib.crc32(body))


def encode_state(
    seq: int, t_sample_ns: int, q, dq, tau, wrench, t_send_ns: int | None = None, robot_flags: int = 1
) -> bytes:
    """A STATE packet. q, dq, tau: (14,) [rad], [rad/s], [N m]; wrench: (2, 6) [N, N m]."""
    values = np.concatenate([np.ravel(q), np.ravel(dq), np.ravel(tau), np.ravel(wrench)]).astype(float)
    if values.size != 3 * NJ + 12:
        raise ValueError(f"a state has {3 * NJ + 12} values, got {values.size}")
    body = _HEADER.pack(MAGIC, VERSION, STATE, STATE_SIZE, seq & 0xFFFFFFFF) + _STATE_BODY.pack(
        t_sample_ns, t_sample_ns if t_send_ns is None else t_send_ns, *values, robot_flags
    )
    return _seal(body)


@dataclass
class Command:
    """A decoded COMMAND packet (the fields of protocol.h)."""

    seq: int
    t_send_ns: int
    t_state_ns: int
    state_seq: int
    mode: int
    safety_reason: int
    ctl_status: int
    q_cmd: np.ndarray  # (14,) [rad]
    dq_cmd: np.ndarray  # (14,) [rad/s]
    tau_l_hat: np.ndarray  # (14,) [N m]
    internal_force_target: float  # [N]
    internal_force: float  # [N]
    grasp_mode: int = 0  # the controller's grasp mode (grasp_modes.MODES)
    grasp_status: int = 0  # its mode_status (grasp_modes.MODE_STATUS)


def _check(buf: bytes, kind: int, size: int) -> int:
    if len(buf) < _HEADER.size:
        raise ProtocolError(f"{len(buf)} bytes: shorter than a header")
    magic, version, typ, length, seq = _HEADER.unpack_from(buf)
    if magic != MAGIC:
        raise ProtocolError(f"bad magic 0x{magic:08x}")
    if version != VERSION:
        raise ProtocolError(f"version {version}, expected {VERSION}")
    if typ != kind:
        raise ProtocolError(f"type {typ}, expected {kind}")
    if len(buf) != size or length != size:
        raise ProtocolError(f"{len(buf)} bytes (length field {length}), expected {size}")
    (crc,) = struct.unpack_from("<I", buf, size - 4)
    if crc != zlib.crc32(buf[: size - 4]):
        raise ProtocolError("bad CRC")
    return seq


def packet_type(buf: bytes) -> int | None:
    """The type field of a datagram that starts with the magic and version, else None."""
    if len(buf) < _HEADER.size:
        return None
    magic, version, typ, _, _ = _HEADER.unpack_from(buf)
    return typ if magic == MAGIC and version == VERSION else None


def decode_command(buf: bytes) -> Command:
    seq = _check(buf, COMMAND, COMMAND_SIZE)
    v = _COMMAND_BODY.unpack_from(buf, _HEADER.size)
    reals = np.array(v[6:-2])
    return Command(
        seq,
        v[0],
        v[1],
        v[2],
        v[3],
        v[4],
        v[5],
        reals[:NJ],
        reals[NJ : 2 * NJ],
        reals[2 * NJ : 3 * NJ],
        reals[-2],
        reals[-1],
        v[-2],
        v[-1],
    )


def decode_hello(buf: bytes) -> int:
    """The sequence number of a HELLO packet."""
    return _check(buf, HELLO, HELLO_SIZE)


def decode_state(buf: bytes) -> dict:
    """A STATE packet as a dict (for tests and tools): seq, t_sample_ns, t_send_ns, q, dq, tau, wrench, robot_flags."""
    seq = _check(buf, STATE, STATE_SIZE)
    v = _STATE_BODY.unpack_from(buf, _HEADER.size)
    reals = np.array(v[2:-1])
    return {
        "seq": seq,
        "t_sample_ns": v[0],
        "t_send_ns": v[1],
        "q": reals[:NJ],
        "dq": reals[NJ : 2 * NJ],
        "tau": reals[2 * NJ : 3 * NJ],
        "wrench": reals[3 * NJ :].reshape(2, 6),
        "robot_flags": v[-1],
    }


def encode_op_request(seq: int, request: int, pregrasp=None, move_offset=None, flags: int = 0) -> bytes:
    """An OPERATOR_REQUEST: request a code of grasp_modes.REQUESTS (1..5); pregrasp (2, 6) GRASP's
    left and right contact poses [p; rotation vector] [m], [rad]; move_offset (3,) LIFT's / PLACE's
    displacement [m] (zeros when None: the runtime reads only what the request uses)."""
    pre = np.zeros(12) if pregrasp is None else np.ravel(np.asarray(pregrasp, float))
    off = np.zeros(3) if move_offset is None else np.ravel(np.asarray(move_offset, float))
    if pre.size != 12 or off.size != 3:
        raise ValueError(f"pregrasp has 12 values and move_offset 3, got {pre.size} and {off.size}")
    body = _HEADER.pack(MAGIC, VERSION, OP_REQUEST, OP_REQUEST_SIZE, seq & 0xFFFFFFFF) + _OP_REQUEST_BODY.pack(
        request, flags, *pre, *off
    )
    return _seal(body)


def decode_op_request(buf: bytes) -> dict:
    """An OPERATOR_REQUEST as a dict (tests): seq, request, flags, pregrasp (2, 6), move_offset (3,)."""
    seq = _check(buf, OP_REQUEST, OP_REQUEST_SIZE)
    v = _OP_REQUEST_BODY.unpack_from(buf, _HEADER.size)
    return {"seq": seq, "request": v[0], "flags": v[1], "pregrasp": np.array(v[2:14]).reshape(2, 6),
            "move_offset": np.array(v[14:17])}  # fmt: skip


@dataclass
class OpReply:
    """A decoded OPERATOR_REPLY (runtime_c/rt/README.md, The operator)."""

    seq: int  # the runtime's count of replies
    request_seq: int  # the seq of the request answered (0: an event)
    request: int  # its code (0: an event)
    result: int  # QUEUED, ANSWERED, EVENT, NOT_RUNNING, BUSY or INVALID
    grasp_mode: int  # the controller's mode after `tick`
    grasp_status: int  # its mode_status
    mode_answer: int  # the request code grasp_status answers
    safety_state: int  # index of SAFETY_STATES
    safety_reason: int  # the COMMAND's safety_reason codes
    ctl_status: int
    state_seq: int  # the robot state `tick` ran on (0: none yet)
    tick: int  # control tick: ctl_step calls before it
    t_state_ns: int

    @property
    def result_name(self) -> str:
        return RESULTS.get(self.result, "?")


def decode_op_reply(buf: bytes) -> OpReply:
    seq = _check(buf, OP_REPLY, OP_REPLY_SIZE)
    return OpReply(seq, *_OP_REPLY_BODY.unpack_from(buf, _HEADER.size))
