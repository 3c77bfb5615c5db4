"""The robot side of the runtime's UDP protocol, built at import from the protocol's one
definition, codegen/emit/protocol_table.py (runtime_c/rt/protocol_layout.h and the README's
tables are generated from the same table).

Little-endian, float64 reals, a 16-byte header (magic "WXRT", version, type, length, seq) and a
CRC-32 (zlib.crc32) of everything before it as the last 4 bytes. STATE goes robot -> runtime,
COMMAND and HELLO runtime -> robot. Sizes are for NJ (14) joints, the C's CTL_N. The operator's
side: OPERATOR_REQUEST goes operator -> the runtime's operator_port, OPERATOR_REPLY back
(runtime_c/rt/operator.h).
"""

from __future__ import annotations

import ctypes
import struct
import zlib
from dataclasses import make_dataclass

import numpy as np

from codegen.emit import protocol_table as table
from sim.controller import NJ

MAGIC = table.MAGIC
VERSION = table.VERSION
STATE, COMMAND, HELLO, OP_REQUEST, OP_REPLY = (table.packet(k).code for k in (
    "STATE", "COMMAND", "HELLO", "OPERATOR_REQUEST", "OPERATOR_REPLY"))  # fmt: skip
MODE_RUN, MODE_HOLD, MODE_STOP, MODE_BRAKE = (k for k, _, _ in table.MODES)  # BRAKE: q_cmd, dq_cmd NaN
MODES = {k: name for k, name, _ in table.MODES}
RX_RESULTS = tuple(name for _, name, _, _ in table.RX_RESULTS)  # RtRxResult's names, by code


class Layout:
    """One packet of the table for NJ joints: its struct, field offsets and value slices."""

    def __init__(self, name: str, n: int = NJ):
        self.packet = table.packet(name)
        self.name, self.type = name, self.packet.code
        self.fields = table.all_fields(self.packet)
        self.struct = struct.Struct(table.struct_format(self.packet, n))
        self.size = self.struct.size
        self.offsets = table.offsets(self.packet, n)
        self.shapes = {f.name: tuple(n if d == "n" else d for d in f.shape) for f in self.fields}
        self._slices, at = {}, 0
        for f in self.fields:
            c = f.count(n)
            self._slices[f.name] = slice(at, at + c)
            at += c
        self._counts = [(f.name, f.count(n) if f.shape else None) for f in self.fields]

    def encode(self, seq: int, **values) -> bytes:
        """The packet of `values` (field name -> value or array; header and CRC filled in, the
        other fields missing are 0)."""
        unknown = values.keys() - self._slices.keys()
        if unknown:
            raise ValueError(f"{self.name} has no field {', '.join(sorted(unknown))}")
        values.update(magic=MAGIC, version=VERSION, type=self.type, length=self.size, seq=seq & 0xFFFFFFFF, crc32=0)
        flat: list = []
        for name, count in self._counts:
            v = values.get(name, 0)
            if count is None:
                flat.append(v)
                continue
            a = np.asarray(v, float).ravel()
            if a.size != count:
                if a.size != 1 or np.ndim(v) != 0:
                    raise ValueError(f"{self.name}.{name} has {count} values, got {a.size}")
                a = np.full(count, a[0])
            flat += a.tolist()
        buf = self.struct.pack(*flat)
        return buf[:-4] + struct.pack("<I", zlib.crc32(buf[:-4]))

    def decode(self, buf: bytes) -> dict:
        """Field name -> value (arrays as numpy arrays of the field's shape), header and CRC included;
        ProtocolError if it is not a well-formed packet of this type."""
        _check(buf, self.type, self.size)
        v = self.struct.unpack_from(buf)
        out = {}
        for f in self.fields:
            s = self._slices[f.name]
            out[f.name] = np.array(v[s]).reshape(self.shapes[f.name]) if f.shape else v[s.start]
        return out

    def ctypes_struct(self, n_joints: int = NJ, embedded: dict | None = None) -> type[ctypes.Structure]:
        """The C struct of the decoded packet (protocol_layout.h's RtCommand, ...) as ctypes.
        embedded: the ctypes type of each struct the packet embeds, by C name (STATE's CtlInput:
        sim/ctl_library.py builds it from the manifest); a member named like a Python keyword
        takes its PY_NAMES name (STATE's `in` is `input`)."""
        ctype = {"u16": ctypes.c_uint16, "u32": ctypes.c_uint32, "i32": ctypes.c_int32, "u64": ctypes.c_uint64,
                 "f64": ctypes.c_double}  # fmt: skip
        fields = [("seq", ctypes.c_uint32)]
        for f in self.packet.fields:
            if "." in f.c_member():
                continue  # in an embedded struct
            t = ctype[f.type]
            for d in reversed(f.shape):
                t = t * (n_joints if d == "n" else d)
            fields.append((f.name, t))
        for c_type, member in self.packet.embeds:
            if not embedded or c_type not in embedded:
                raise ValueError(f"{self.name}'s struct embeds {c_type}: pass its ctypes type as embedded[{c_type!r}]")
            fields.append((PY_NAMES.get(member, member), embedded[c_type]))
        return type(self.packet.struct, (ctypes.Structure,), {"_fields_": fields})


PY_NAMES = {"in": "input"}  # C member -> ctypes field, where the C name is a Python keyword


LAYOUTS = {p.name: Layout(p.name) for p in table.PACKETS}
# magic, version, type, length, seq
_HEADER = struct.Struct("<" + "".join(table.TYPES[f.type][0] for f in table.HEADER))
STATE_SIZE = LAYOUTS["STATE"].size  # 472
COMMAND_SIZE = LAYOUTS["COMMAND"].size  # 412
HELLO_SIZE = LAYOUTS["HELLO"].size  # 28
OP_REQUEST_SIZE = LAYOUTS["OPERATOR_REQUEST"].size  # 148
OP_REPLY_SIZE = LAYOUTS["OPERATOR_REPLY"].size  # 76
# OPERATOR_REPLY results (RT_OP_*) and the runtime's safety states, from the same table
RESULTS = {k: name for k, name, _ in table.OP_RESULTS}
QUEUED, ANSWERED, EVENT, NOT_RUNNING, BUSY, INVALID = (k for k, _, _ in table.OP_RESULTS)
SAFETY_STATES = tuple(name for _, name, _ in table.SAFETY_STATES)


class ProtocolError(ValueError):
    """A datagram that is not a well-formed packet of the expected type."""


def _decoded(cls: str, packet: str, doc: str, **namespace) -> type:
    """The dataclass `cls` of a decoded packet: seq, then the packet's fields in the table's order."""
    kinds = [
        (f.name, np.ndarray if f.shape else float if f.type == "f64" else int) for f in table.packet(packet).fields
    ]
    return make_dataclass(cls, [("seq", int)] + kinds, namespace={"__doc__": doc, **namespace})


def encode_state(
    seq: int, t_sample_ns: int, q, dq, tau, wrench, t_send_ns: int | None = None, robot_flags: int = 1
) -> bytes:
    """A STATE packet. q, dq, tau: (14,) [rad], [rad/s], [N m]; wrench: (2, 6) [N, N m]."""
    t_send = t_sample_ns if t_send_ns is None else t_send_ns
    return LAYOUTS["STATE"].encode(
        seq, t_sample_ns=t_sample_ns, t_send_ns=t_send, q=q, dq=dq, tau=tau, wrench=wrench, robot_flags=robot_flags
    )


# A decoded COMMAND packet: seq and the fields of the table (q_cmd, dq_cmd, tau_l_hat (NJ,); grasp_mode, grasp_status:
# the controller's grasp mode and its mode_status, grasp_modes.MODES and MODE_STATUS).
Command = _decoded("Command", "COMMAND", "A decoded COMMAND packet (the fields of codegen/emit/protocol_table.py).")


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


def _body(name: str, buf: bytes) -> dict:
    """The decoded packet's seq and body fields (the header's constants and the CRC left out)."""
    d = LAYOUTS[name].decode(buf)
    return {k: v for k, v in d.items() if k not in _CONSTANTS}


_CONSTANTS = ("magic", "version", "type", "length", "crc32")


def decode_command(buf: bytes) -> Command:
    return Command(**_body("COMMAND", buf))


def decode_hello(buf: bytes) -> int:
    """The sequence number of a HELLO packet."""
    return _check(buf, HELLO, HELLO_SIZE)


def decode_state(buf: bytes) -> dict:
    """A STATE packet as a dict (for tests and tools): seq, t_sample_ns, t_send_ns, q, dq, tau, wrench, robot_flags."""
    return _body("STATE", buf)


def encode_op_request(seq: int, request: int, pregrasp=None, move_offset=None, flags: int = 0) -> bytes:
    """An OPERATOR_REQUEST: request a code of grasp_modes.REQUESTS (1..5); pregrasp (2, 6) GRASP's
    left and right contact poses [p; rotation vector] [m], [rad]; move_offset (3,) LIFT's / PLACE's
    displacement [m] (zeros when None: the runtime reads only what the request uses)."""
    values = dict(request=request, flags=flags)
    if pregrasp is not None:
        values["pregrasp"] = pregrasp
    if move_offset is not None:
        values["move_offset"] = move_offset
    return LAYOUTS["OPERATOR_REQUEST"].encode(seq, **values)


def decode_op_request(buf: bytes) -> dict:
    """An OPERATOR_REQUEST as a dict (tests): seq, request, flags, pregrasp (2, 6), move_offset (3,)."""
    return _body("OPERATOR_REQUEST", buf)


# A decoded OPERATOR_REPLY (runtime_c/rt/README.md, The operator): seq (the runtime's count of
# replies) and the table's fields; result is QUEUED ... INVALID, safety_state an index of SAFETY_STATES.
OpReply = _decoded(
    "OpReply",
    "OPERATOR_REPLY",
    "A decoded OPERATOR_REPLY (the fields of codegen/emit/protocol_table.py).",
    result_name=property(lambda self: RESULTS.get(self.result, "?")),
)


def decode_op_reply(buf: bytes) -> OpReply:
    return OpReply(**_body("OPERATOR_REPLY", buf))
