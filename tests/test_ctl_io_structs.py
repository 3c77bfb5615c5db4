"""CtlInput and CtlOutput are generated from the signal layouts (codegen/control/io_structs.py ->
generated/<robot>/<robot>_io.h and the manifest's "structs"), and sim/ctl_library.py builds its
ctypes mirror from the manifest and checks it against the library's sizeof at load, CTL_PROFILE
builds included."""

from __future__ import annotations

import ctypes
import dataclasses
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from codegen.control import signals, stages
from codegen.control.io_structs import OUTPUT_COPIES
from codegen.control.layout import Block, Layout
from codegen.emit import generate, protocol_code
from codegen.emit import protocol_table as table
from codegen.spec_reference import spec_from_reference
from sim import rt_protocol
from sim.ctl_library import CtlError, CtlLibrary, _check_struct_sizes, _ctypes_struct

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated" / "walkerx"
LIB = ROOT / "build" / "runtime" / "libctl.so"
OSQP = ROOT / "build" / "osqp"
GOLDEN = ROOT / "tests" / "golden" / "closed_loop_inputs.npz"
CTL = "models.walkerx.controller:controller_spec"


@pytest.fixture(scope="module")
def lib() -> CtlLibrary:
    subprocess.run(["make", "-s", "lib"], cwd=ROOT, check=True, capture_output=True)
    return CtlLibrary(LIB, GEN)


def test_the_structs_are_the_layouts(lib):
    n = lib.n
    u, y = signals.input_layout(n), signals.output_layout(n)
    names = [name for name, _ in lib.Input._fields_]
    assert names == ["t"] + [b.name for b in u.blocks]
    for b in u.blocks:  # each member holds its block's values, in the vector's order
        assert ctypes.sizeof(dict(lib.Input._fields_)[b.name]) == b.size * (4 if b.name == "mode_request" else 8)
    out = [name for name, _ in lib.Output._fields_]
    assert [k for k in OUTPUT_COPIES if k != "*"] == [k for k in out if k in {b.name for b in y.blocks}]
    assert out[-1] == "y" and ctypes.sizeof(dict(lib.Output._fields_)["y"]) == 8 * y.size
    assert not lib.conditions["CTL_PROFILE"] and "profile_ns" not in out
    size = lib.function("ctl_struct_size")
    for name, mirror in (("CtlInput", lib.Input), ("CtlOutput", lib.Output), ("CtlParams", lib.Params)):
        assert size(name.encode()) == ctypes.sizeof(mirror)
    assert size(b"CtlState") == lib.state_size and size(b"Nothing") == 0


def test_the_input_packing_and_output_copies_are_the_layouts(lib):
    """The generated CTL_INPUT_TO_U / CTL_OUTPUT_FROM_Y: the state the controller keeps of its input
    is the input at the layout's offsets, and each named output member is its y block."""
    rng = np.random.default_rng(4)
    g = np.load(GOLDEN)
    ctl = lib.controller()
    pre, off = rng.normal(size=(2, 6)) * 0.1, rng.normal(size=3) * 0.01
    ctl.request(0, pre, off)
    r = ctl.step(g["q"][0], g["dq"][0], g["tau"][0], g["wrench"][0], t=float(g["t"][0]))
    y = signals.output_layout(lib.n).unpack(r["y"])
    for name in ("q_cmd", "dq_cmd", "tau_l_hat", "tau_ext_hat"):
        np.testing.assert_array_equal(r[name], np.ravel(y[name]), err_msg=name)
    for name in ("internal_force_target", "internal_force", "priority_violation", "mu_estimate", "mu_confidence"):
        assert r[name] == float(np.ravel(y[name])[0]), name
    assert (r["mode"], r["mode_status"], r["mode_answer"]) == tuple(
        int(np.ravel(y[k])[0]) for k in ("mode", "mode_status", "mode_answer")
    )
    # u as CtState holds it (after x, x_next): the packed input
    nx, nu = lib.manifest["dimensions"]["nx"], lib.manifest["dimensions"]["nu"]
    u = np.frombuffer(ctl.state, dtype=np.float64, count=nu, offset=8 * 2 * nx)
    blocks = signals.input_layout(lib.n).unpack(u)
    np.testing.assert_array_equal(np.ravel(blocks["q"]), g["q"][0])
    np.testing.assert_array_equal(blocks["wrench"], np.reshape(g["wrench"][0], (2, 6)).T)  # [f; m] per column
    np.testing.assert_array_equal(blocks["pregrasp"], pre.T)
    np.testing.assert_array_equal(np.ravel(blocks["move_offset"]), off)


def _copy_generated(tmp: Path) -> Path:
    dest = tmp / "walkerx"
    shutil.copytree(GEN, dest)
    return dest


@pytest.mark.parametrize("struct, member", [("CtlOutput", "mu_confidence"), ("CtlInput", "move_offset")])
def test_a_manifest_of_another_layout_is_refused(lib, tmp_path, struct, member):
    gen = _copy_generated(tmp_path)
    manifest = json.loads((gen / "manifest.json").read_text())
    manifest["structs"][struct] = [m for m in manifest["structs"][struct] if m["name"] != member]
    (gen / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(CtlError, match=f"sizeof\\({struct}\\)"):
        CtlLibrary(LIB, gen)


def test_check_generated_fails_on_a_stale_io_header(tmp_path, capsys):
    gen = _copy_generated(tmp_path)
    assert generate.main([CTL, "--out", str(gen), "--check"]) == 0
    io = gen / "walkerx_io.h"
    io.write_text(io.read_text().replace("double move_offset[3];", "double move_offset[4];"))
    assert generate.main([CTL, "--out", str(gen), "--check"]) == 1
    assert "walkerx_io.h" in capsys.readouterr().err


@pytest.mark.slow
def test_an_input_block_added_to_the_layout_reaches_the_c_the_binding_and_the_wire(lib, tmp_path, monkeypatch):
    """An input block added to input_layout() alone: the generated CtlInput has it, the C packs it
    into u, the manifest and so the ctypes mirror have it; built with CTL_PROFILE, CtlOutput has
    the timers and the mirror follows; the controller computes what it did without the block. The
    library of the grown layout has the same spec hash: only the size check refuses it with the
    committed manifest. A robot input, it is one STATE field more in the protocol table (member
    in.extra): the runtime built from that table alone decodes it into the controller's input."""
    original = signals.input_layout

    def grown(n: int) -> Layout:
        return Layout("u", list(original(n).blocks) + [Block("extra", (3, 1), "1", "a block added by the test")])

    monkeypatch.setattr(stages, "input_layout", grown)
    gen = tmp_path / "gen" / "walkerx"
    generate.generate(spec_from_reference(CTL), gen)
    assert "double extra[3];" in (gen / "walkerx_io.h").read_text()
    out = tmp_path / "out"
    opt = "OPT=-O1 -DCTL_PROFILE -D_POSIX_C_SOURCE=200809L"
    subprocess.run(
        ["make", "-s", "-C", "runtime_c", "-j2", f"GEN={gen}", f"OSQP={OSQP}", f"OUT={out}", opt],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )
    big = CtlLibrary(out / "libctl.so", gen)
    assert big.conditions["CTL_PROFILE"] and [n for n, _ in big.Input._fields_][-1] == "extra"
    assert [n for n, _ in big.Output._fields_][-1] == "profile_ns"
    g = np.load(GOLDEN)
    a, b = lib.controller(), big.controller()
    for k in range(5):  # the block at zero (its range, input_check's default for a new block): no change
        args = (g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k], float(g["t"][k]))
        ra, rb = a.step(*args), b.step(*args)
        np.testing.assert_allclose(rb["q_cmd"], ra["q_cmd"], rtol=0, atol=1e-9)
        assert rb["status"] == ra["status"] == 0
    assert sum(rb["profile_ns"]) > 0
    # a value in it reaches the C's input vector at the block's offset (the input check names it)
    b.inp.extra[:] = [0.0, 2.0, 0.0]
    rb = b.step(*args)
    extra_at = big.manifest["layouts"]["u"]["extra"][0]
    assert (rb["status"], rb["bad_input_index"]) == (5, extra_at + 1)  # INPUT_OUT_OF_RANGE
    nx, nu = big.manifest["dimensions"]["nx"], big.manifest["dimensions"]["nu"]
    u = np.frombuffer(b.state, dtype=np.float64, count=nu, offset=8 * 2 * nx)
    np.testing.assert_array_equal(u[extra_at : extra_at + 3], [0.0, 2.0, 0.0])
    # a loader that left the timers out, or the committed manifest, is refused
    structs = big.manifest["structs"]["CtlOutput"]
    with pytest.raises(CtlError, match="sizeof\\(CtlOutput\\)"):
        _check_struct_sizes(big.lib, big.prefix, out, {"CtlOutput": _ctypes_struct("O", structs, {"CTL_PROFILE": 0})})
    assert json.loads((gen / "manifest.json").read_text())["spec_hash"] == lib.manifest["spec_hash"]
    with pytest.raises(CtlError, match="sizeof\\(CtlInput\\)"):
        CtlLibrary(out / "libctl.so", GEN)
    for c in (a, b):
        c.close()
    _the_field_on_the_wire(big, gen, tmp_path, monkeypatch)


def _the_field_on_the_wire(big: CtlLibrary, gen: Path, tmp_path: Path, monkeypatch) -> None:
    """The STATE field `extra` -> in.extra added to the protocol table only: the generated codec of
    a copy of runtime_c decodes a packet that sim/rt_protocol (from the same table) encodes."""
    state = table.packet("STATE")
    field = table.Field("extra", "f64", (3,), "a robot input added by the test", member="in.extra")
    grown = dataclasses.replace(state, fields=state.fields[:-1] + (field,) + state.fields[-1:])
    monkeypatch.setattr(table, "PACKETS", tuple(grown if p is state else p for p in table.PACKETS))
    src = tmp_path / "runtime_c"
    shutil.copytree(ROOT / "runtime_c", src)
    (src / "rt" / "protocol_layout.h").write_text(protocol_code.render_header())
    out = tmp_path / "out_rt"
    subprocess.run(
        ["make", "-s", "-C", str(src), "-j2", f"GEN={gen}", f"OSQP={OSQP}", f"OUT={out}", "OPT=-O1", "runtime"],
        check=True,
        capture_output=True,
    )
    rt = ctypes.CDLL(str(out / "libctl_rt.so"))
    RtState = rt_protocol.Layout("STATE").ctypes_struct(embedded={"CtlInput": big.Input})
    rt.rt_struct_size.restype = ctypes.c_ulong
    assert rt.rt_struct_size(b"RtState") == ctypes.sizeof(RtState)
    q = np.linspace(-0.5, 0.5, big.n)
    buf = rt_protocol.Layout("STATE").encode(7, t_sample_ns=5_000_000, q=q, extra=[1.5, -2.0, 0.25], robot_flags=1)
    assert len(buf) == 472 + 24
    rt.rt_rx_size.restype = ctypes.c_ulong
    rx = ctypes.create_string_buffer(rt.rt_rx_size())
    rt.rt_rx_init(rx)
    assert rt.rt_rx_feed(rx, buf, ctypes.c_size_t(len(buf))) == 0  # accepted
    last = RtState.from_buffer(rx, rt.rt_rx_size() - ctypes.sizeof(RtState))  # RtRx ends with its last state
    np.testing.assert_array_equal(np.array(last.input.extra), [1.5, -2.0, 0.25])
    np.testing.assert_array_equal(np.array(last.input.q), q)
    assert (last.seq, last.robot_flags, last.input.t) == (7, 1, 0.005)
