"""The protocol's one definition (codegen/emit/protocol_table.py) and what is generated from it:
runtime_c/rt/protocol_layout.h, the packet tables of runtime_c/rt/README.md, sim/rt_protocol.py's
formats and the ctypes mirrors of the decoded packets. A client built from the table talks to the
C; the README's tables are the table's; a stale generated file fails the check."""

from __future__ import annotations

import ctypes
import dataclasses
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from runtime_fixtures import MIRRORS, ROOT, RtCommand, RtRx, check_mirrors, rt_lib
from test_runtime_client import TABLES

from codegen.emit import protocol_code
from codegen.emit import protocol_table as table
from sim import rt_protocol
from sim.controller import NJ


def test_the_readme_packet_tables_are_the_protocol_table():
    """Every documented field (name, offset, type, count, meaning) is the table's, for the
    documented joint count, and every field of the table is documented."""
    n = table.DOC_JOINTS
    docs = {"header": (table.HEADER, table.offsets(table.PACKETS[0], n))}
    for p in table.PACKETS:
        crc = table.Field("crc32", "u32", (), f"CRC-32 of bytes 0-{table.size(p, n) - 5}")
        docs[p.name] = (p.fields + (crc,), table.offsets(p, n))
    assert set(docs) <= set(TABLES), "a packet of the table has no README table"
    for name, (fields, offs) in docs.items():
        want = [
            {
                "field": f.name,
                "offset": str(offs[f.name]),
                "type": f.type,
                "count": str(f.count(n)),
                "meaning": f.meaning,
            }
            for f in fields
        ]
        assert TABLES[name] == want, name


def test_a_client_built_from_the_table_talks_to_the_c():
    """sim/rt_protocol.py's formats come from the table: a state it encodes is what the C receiver
    decodes, a command the C encodes decodes field by field, and every C encoder writes the size
    the table gives."""
    lib, rng = rt_lib(), np.random.default_rng(15)
    state = rt_protocol.LAYOUTS["STATE"]
    values = {
        f.name: rng.normal(size=state.shapes[f.name]) if f.type == "f64" and f.shape else int(rng.integers(1, 2**31))
        for f in table.packet("STATE").fields
    }
    packet = state.encode(12345, **values)
    assert len(packet) == table.size(table.packet("STATE"), NJ)
    rx = RtRx()
    lib.rt_rx_init(ctypes.byref(rx))
    assert lib.rt_rx_feed(ctypes.byref(rx), packet, len(packet)) == 0
    s = rx.last
    assert (s.seq, s.t_sample_ns, s.t_send_ns, s.robot_flags) == (
        12345,
        values["t_sample_ns"],
        values["t_send_ns"],
        values["robot_flags"],
    )
    for name in ("q", "dq", "tau", "wrench"):
        np.testing.assert_array_equal(np.ctypeslib.as_array(getattr(s.input, name)).reshape(-1), values[name].ravel())
    # the C encoder of the struct generated from the table, decoded with the table's format
    c = RtCommand(seq=4)
    want = {}
    for f in table.packet("COMMAND").fields:
        if f.shape:
            v = rng.normal(size=NJ)
            getattr(c, f.name)[:] = v
        else:
            lo = -(2**30) if f.type == "i32" else 0
            v = float(rng.normal()) if f.type == "f64" else int(rng.integers(lo, 2**30))
            setattr(c, f.name, v)
        want[f.name] = v
    buf = ctypes.create_string_buffer(rt_protocol.COMMAND_SIZE)
    assert lib.rt_encode_command(ctypes.byref(c), buf) == rt_protocol.COMMAND_SIZE
    got = rt_protocol.decode_command(buf.raw)
    for name, v in want.items():
        np.testing.assert_array_equal(getattr(got, name), v, err_msg=name)
    assert got.seq == 4 and [f.name for f in dataclasses.fields(got)][1:] == list(want)
    hello = ctypes.create_string_buffer(64)
    assert lib.rt_encode_hello(1, 2, hello) == rt_protocol.HELLO_SIZE == table.size(table.packet("HELLO"), NJ)
    lib.rt_rx_result_name.restype = ctypes.c_char_p
    assert lib.rt_rx_result_name(len(rt_protocol.RX_RESULTS)) == b"unknown"
    assert [lib.rt_rx_result_name(k).decode() for k in range(len(rt_protocol.RX_RESULTS))] == list(
        rt_protocol.RX_RESULTS
    )


def test_the_ctypes_mirrors_are_checked_against_the_c_sizes():
    lib = rt_lib()
    check_mirrors(lib)  # the mirrors built from the table match
    for name, mirror in MIRRORS.items():
        assert lib.rt_struct_size(name.encode()) == ctypes.sizeof(mirror) > 0
    assert lib.rt_struct_size(b"RtNoSuchStruct") == 0

    class Short(ctypes.Structure):  # the mirror of a table that lost a field
        _fields_ = [f for f in RtCommand._fields_ if f[0] != "tau_l_hat"]

    saved = MIRRORS["RtCommand"]
    MIRRORS["RtCommand"] = Short
    try:
        with pytest.raises(RuntimeError, match="RtCommand"):
            check_mirrors(lib)
    finally:
        MIRRORS["RtCommand"] = saved


def _copy_generated(tmp: Path) -> Path:
    for p in (protocol_code.HEADER_PATH, protocol_code.README_PATH):
        dest = tmp / p.relative_to(ROOT)
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(p, dest)
    return tmp


def test_check_generated_fails_on_a_stale_file(tmp_path, monkeypatch, capsys):
    root = _copy_generated(tmp_path)
    assert protocol_code.main(["--check"], root) == 0
    # a README offset edited by hand
    readme = root / protocol_code.README_PATH.relative_to(ROOT)
    text = readme.read_text()
    readme.write_text(text.replace("| q | 32 | f64 | 14 |", "| q | 40 | f64 | 14 |"))
    assert protocol_code.main(["--check"], root) == 1
    assert "README.md" in capsys.readouterr().err
    readme.write_text(text)
    # the table changed (a field added) and not regenerated: the layout and the README are stale
    state = table.packet("STATE")
    grown = dataclasses.replace(state, fields=state.fields + (table.Field("extra", "u32", (), "new"),))
    monkeypatch.setattr(table, "PACKETS", tuple(grown if p is state else p for p in table.PACKETS))
    assert protocol_code.main(["--check"], root) == 1
    err = capsys.readouterr().err
    assert "protocol_layout.h" in err and "README.md" in err
    assert protocol_code.main([], root) == 0  # make generate brings both back in line
    assert "| extra | 468 | u32 | 1 | new |" in readme.read_text()
    assert "#define RT_STATE_EXTRA (132 + 24 * CTL_N)" in (root / "runtime_c/rt/protocol_layout.h").read_text()
    assert protocol_code.main(["--check"], root) == 0


def test_the_committed_layout_is_fresh():
    r = subprocess.run([sys.executable, "-m", "codegen.emit.protocol_code", "--check"], cwd=ROOT, capture_output=True)
    assert r.returncode == 0, r.stderr.decode()


def test_a_misaligned_table_is_refused(monkeypatch):
    hello = table.packet("HELLO")
    bad = dataclasses.replace(hello, fields=(table.Field("flag", "u32"), table.Field("t", "u64")))
    monkeypatch.setattr(table, "PACKETS", tuple(bad if p is hello else p for p in table.PACKETS))
    with pytest.raises(AssertionError, match="HELLO.t is not 8-byte aligned"):
        table.check_table()


def test_the_formats_follow_the_joint_count():
    """The table is sized by the joint count (CTL_N in C, NJ here): the offsets of another n."""
    p = table.packet("STATE")
    for n in (7, 14):
        offs = table.offsets(p, n)
        assert offs["dq"] - offs["q"] == 8 * n and offs["robot_flags"] == 32 + 24 * n + 96
        assert struct.calcsize(table.struct_format(p, n)) == table.size(p, n) == 136 + 24 * n
    assert rt_protocol.STATE_SIZE == table.size(p, NJ)
