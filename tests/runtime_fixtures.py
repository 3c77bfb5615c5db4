"""Shared by tests/test_runtime_*.py: build the runtime (make runtime) once, load libctl_rt.so,
mirror its structs in ctypes (the packets' from the protocol table, codegen/emit/protocol_table.py,
through sim/rt_protocol.py; CtlInput from the manifest, sim/ctl_library.py), each checked against
the library's sizeof at load, and check that commands stay within the limits."""

from __future__ import annotations

import ctypes
import functools
import subprocess
from pathlib import Path

import numpy as np

from sim import rt_protocol
from sim.ctl_library import CtlLibrary

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "runtime"
RUNTIME = OUT / "ctl_runtime"
RT_LIB = OUT / "libctl_rt.so"
N = 14
D = ctypes.c_double


@functools.cache
def build() -> Path:
    """make runtime (quick when up to date); the path of ctl_runtime."""
    subprocess.run(["make", "-s", "runtime"], cwd=ROOT, check=True, capture_output=True, text=True)
    assert RUNTIME.exists() and RT_LIB.exists()
    return RUNTIME


@functools.cache
def ctl_types():
    """(Input, Output) ctypes structures of ctl.h (from sim/ctl_library.py)."""
    lib = CtlLibrary()
    return lib.Input, lib.Output


# the decoded packets' structs of protocol_layout.h, from the same table (RtState holds CtlInput)
RtState = rt_protocol.LAYOUTS["STATE"].ctypes_struct(embedded={"CtlInput": ctl_types()[0]})


class RtRx(ctypes.Structure):
    _fields_ = [
        ("count", ctypes.c_ulonglong * len(rt_protocol.RX_RESULTS)),
        ("lost", ctypes.c_ulonglong),
        ("have_last", ctypes.c_int),
        ("last_seq", ctypes.c_uint32),
        ("seen", ctypes.c_uint32),
        ("last_t_sample_ns", ctypes.c_uint64),
        ("last", RtState),
    ]


RtCommand = rt_protocol.LAYOUTS["COMMAND"].ctypes_struct()
RtHello = rt_protocol.LAYOUTS["HELLO"].ctypes_struct()
RtOpRequest = rt_protocol.LAYOUTS["OPERATOR_REQUEST"].ctypes_struct()
RtOpReply = rt_protocol.LAYOUTS["OPERATOR_REPLY"].ctypes_struct()
MIRRORS = {"RtState": RtState, "RtRx": RtRx, "RtCommand": RtCommand, "RtHello": RtHello, "RtOpRequest": RtOpRequest,
           "RtOpReply": RtOpReply}  # fmt: skip


def check_mirrors(lib: ctypes.CDLL) -> None:
    """Every ctypes mirror has the size of the C struct it mirrors (rt_struct_size)."""
    lib.rt_struct_size.restype = ctypes.c_ulong
    lib.rt_struct_size.argtypes = [ctypes.c_char_p]
    for name, mirror in MIRRORS.items():
        c_size = lib.rt_struct_size(name.encode())
        if ctypes.sizeof(mirror) != c_size:
            raise RuntimeError(f"{name}: the ctypes mirror has {ctypes.sizeof(mirror)} bytes, the C struct {c_size}")


class RtSafeCommand(ctypes.Structure):
    _fields_ = [("q_cmd", D * N), ("dq_cmd", D * N), ("mode", ctypes.c_int)]


@functools.cache
def rt_lib() -> ctypes.CDLL:
    build()
    lib = ctypes.CDLL(str(RT_LIB))
    check_mirrors(lib)
    lib.rt_crc32.restype = ctypes.c_uint32
    lib.rt_crc32.argtypes = [ctypes.c_char_p, ctypes.c_size_t]
    lib.rt_rx_feed.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.rt_rx_size.restype = ctypes.c_ulong
    lib.rt_rx_lost_final.restype = ctypes.c_ulonglong
    lib.rt_encode_command.restype = ctypes.c_size_t
    lib.rt_encode_state.restype = ctypes.c_size_t
    lib.rt_config_size.restype = ctypes.c_ulong
    lib.rt_config_set.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.rt_config_validate.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.rt_safety_size.restype = ctypes.c_ulong
    lib.rt_safety_begin_cycle.argtypes = [ctypes.c_void_p, ctypes.c_ulonglong]
    lib.rt_safety_link.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.rt_safety_trip.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_double]
    lib.rt_safety_describe.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_ulong]
    lib.rt_safety_reason_name.restype = ctypes.c_char_p
    lib.rt_safety_state_name.restype = ctypes.c_char_p
    return lib


def check_limits(q_cmd: np.ndarray, dq_cmd: np.ndarray, q_min, q_max, v_max, dt: float = 1e-3, what: str = "") -> None:
    """Every command row within [q_min, q_max], |dq_cmd| <= v_max, and consecutive q_cmd rows at
    most v_max * dt apart."""
    q_cmd, dq_cmd = np.atleast_2d(q_cmd), np.atleast_2d(dq_cmd)
    assert len(q_cmd) > 0, what
    assert np.all(np.isfinite(q_cmd)) and np.all(np.isfinite(dq_cmd)), what
    assert np.all(q_cmd >= q_min) and np.all(q_cmd <= q_max), f"{what}: q_cmd outside the limits"
    assert np.all(np.abs(dq_cmd) <= v_max), f"{what}: dq_cmd beyond v_max"
    step = np.abs(np.diff(q_cmd, axis=0))
    assert np.all(step <= v_max * dt * (1 + 1e-9) + 1e-15), f"{what}: q_cmd moved {step.max()} rad in a tick"
