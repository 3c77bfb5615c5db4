"""The robot side of the runtime's UDP protocol (runtime_c/rt/protocol.h has the byte layout).

Little-endian, float64 reals, a 16-byte header (magic "WXRT", version, type, length, seq) and a
CRC-32 (zlib.crc32) of everything before it as the last 4 bytes. STATE goes robot -> runtime,
COMMAND and HELLO runtime -> robot. Sizes are for 14 joints.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

from sim.controller import NJ

MAGIC = 0x54525857
VERSION = 1
STATE, COMMAND, HELLO = 1, 2, 3
MODE_RUN, MODE_HOLD, MODE_STOP, MODE_BRAKE = 0, 1, 2, 3  # BRAKE: q_cmd, dq_cmd NaN, stop where you are
MODES = {MODE_RUN: "run", MODE_HOLD: "hold", MODE_STOP: "stop", MODE_BRAKE: "brake"}

_HEADER = struct.Struct("<IHHII")  # magic, version, type, length, seq
_STATE_BODY = struct.Struct(f"<QQ{3 * NJ + 12}dI")  # t_sample_ns, t_send_ns, q dq tau wrench, robot_flags
_COMMAND_BODY = struct.Struct(f"<QQIIIi{3 * NJ + 2}d")  # t_send, t_state, state_seq, mode, reason, status, ...
_HELLO_BODY = struct.Struct("<Q")
STATE_SIZE = _HEADER.size + _STATE_BODY.size + 4  # 472
COMMAND_SIZE = _HEADER.size + _COMMAND_BODY.size + 4  # 404
HELLO_SIZE = _HEADER.size + _HELLO_BODY.size + 4  # 28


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
    reals = np.array(v[6:])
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
