"""make generate's output and the C build: stamped, reproducible, allocation-free, portable."""

from __future__ import annotations

import ctypes
import hashlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from codegen.emit import casadi_code
from codegen.emit.generate import generate
from codegen.emit.stamp import stamp_line
from models.walkerx.controller import controller_spec

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated" / "walkerx"
OSQP = ROOT / "build" / "osqp"
LIB = ROOT / "build" / "runtime"


def _macro(name: str) -> int:
    text = (GEN / "walkerx_config.h").read_text()
    return int(re.search(rf"#define {name} (\d+)", text).group(1))


def test_every_file_is_stamped_and_has_no_timestamp():
    spec = controller_spec()
    files = [p for p in GEN.iterdir() if p.suffix in (".c", ".h")]
    assert len(files) >= 12
    for p in files:
        text = p.read_text()
        assert text.splitlines()[0] == stamp_line(spec.hash()), p.name
        assert not re.search(r"(Mon|Tue|Wed|Thu|Fri|Sat|Sun) \w{3} +\d+ \d\d:\d\d:\d\d", text), p.name
        assert "malloc(" not in text, p.name  # caller-provided work arrays only


def test_generation_is_byte_identical(tmp_path):
    generate(controller_spec(), tmp_path / "walkerx")
    fresh = {p.name: p.read_bytes() for p in (tmp_path / "walkerx").iterdir()}
    committed = {p.name: p.read_bytes() for p in GEN.iterdir()}
    assert fresh.keys() == committed.keys()
    for name in fresh:
        assert fresh[name] == committed[name], f"{name} differs from a fresh generation (run make generate)"


def test_manifest_names_versions_and_hashes():
    import casadi
    import osqp

    m = json.loads((GEN / "manifest.json").read_text())
    assert m["spec_hash"] == controller_spec().hash()
    assert m["casadi"] == casadi.__version__ and m["osqp"] == osqp.__version__
    for name, digest in m["files"].items():
        assert hashlib.sha256((GEN / name).read_bytes()).hexdigest() == digest, name


def test_work_arrays_fit_every_function(controller_functions):
    """CTL_SZ_* (the runtime's arrays, the largest of casadi's sz_* over the stages) hold what
    each generated C function asks for through its own *_work."""
    lib = ctypes.CDLL(str(LIB / "libctl.so"))
    macros = [_macro(f"CTL_SZ_{key}") for key in ("ARG", "RES", "IW", "W")]
    python = np.zeros(4, dtype=int)
    for f in casadi_code.stage_functions(controller_functions):
        sizes = [ctypes.c_longlong() for _ in range(4)]
        assert getattr(lib, f"{f.name()}_work")(*[ctypes.byref(s) for s in sizes]) == 0
        c_need = [s.value for s in sizes]
        assert c_need[:2] == [f.sz_arg(), f.sz_res()], f.name()
        assert all(need <= have for need, have in zip(c_need, macros)), (f.name(), c_need, macros)
        python = np.maximum(python, [f.sz_arg(), f.sz_res(), f.sz_iw(), f.sz_w()])
    assert list(python) == macros


def _golden_binary(path: Path) -> Path:
    g = dict(np.load(ROOT / "tests" / "golden" / "closed_loop_inputs.npz"))
    rows = np.hstack([g["q"], g["dq"], g["tau"], g["wrench"].reshape(len(g["t"]), 12)])
    rows.astype("<f8").tofile(path)
    return path


def test_ctl_step_allocates_nothing(tmp_path):
    exe = tmp_path / "no_alloc"
    wrap = ",".join(f"--wrap={f}" for f in ("malloc", "calloc", "realloc", "free"))
    subprocess.run(
        ["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{ROOT / 'runtime_c'}", f"-I{GEN}",
         str(ROOT / "tests" / "c" / "no_alloc.c"), str(LIB / "libctl.a"), f"-Wl,{wrap}", "-lm", "-o", str(exe)],
        check=True,
    )  # fmt: skip
    proc = subprocess.run([str(exe), "5300", str(_golden_binary(tmp_path / "in.bin"))], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "allocations: 0 over 5300 ticks" in proc.stdout


@pytest.mark.parametrize("compiler", ["gcc", "clang"])
def test_cmake_build_with_gcc_and_clang(tmp_path, compiler):
    """runtime_c/CMakeLists.txt from generated/ + runtime_c/ + the copied OSQP sources alone,
    with -Wall -Wextra -Werror."""
    cc = shutil.which(compiler)
    assert cc, f"{compiler} not found: make setup installs it (apt-get install {compiler})"
    build = tmp_path / "build"
    subprocess.run(
        ["cmake", "-S", str(ROOT / "runtime_c"), "-B", str(build), f"-DCMAKE_C_COMPILER={cc}",
         f"-DCTL_GENERATED={GEN}", f"-DCTL_OSQP={OSQP}"],
        check=True, capture_output=True,
    )  # fmt: skip
    proc = subprocess.run(["cmake", "--build", str(build), "-j2"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (build / "libctl.a").exists() and (build / "libctl.so").exists()


# ---- several controllers in one program ---------------------------------------------------------
def _osqp_library_objects() -> set[str]:
    """Object names of OSQP's own library sources (build/osqp/src): spec-independent code, one
    copy of which every controller of a program shares (it keeps no state: the workspaces do)."""
    return {p.stem + ".o" for p in (OSQP / "src").glob("*.c")}


def test_every_symbol_the_generated_controller_defines_carries_the_spec_name():
    """nm of libctl.a: each external symbol of runtime_c's objects and the generated ones starts
    with walkerx_, so another spec's controller links beside it; only OSQP's library is shared."""
    proc = subprocess.run(["nm", "-A", "-g", "--defined-only", str(LIB / "libctl.a")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    osqp_objects, ours, unprefixed = _osqp_library_objects(), 0, []
    for line in proc.stdout.splitlines():
        where, _, symbol = line.rpartition(" ")
        member = where.split(":")[1]
        if member in osqp_objects:
            continue
        ours += 1
        if not symbol.startswith("walkerx_"):
            unprefixed.append(f"{member}: {symbol}")
    assert ours > 100 and not unprefixed, unprefixed
    pools = subprocess.run(["nm", str(LIB / "libctl.a")], capture_output=True, text=True).stdout
    for qp in ("friction", "level1", "level2"):
        solvers = set(re.findall(rf" D (walkerx_{qp}_\d+_solver)$", pools, re.M))
        assert len(solvers) == controller_spec().instances, (qp, solvers)


def _variant_spec():
    """Another spec of the same robot: another name, parameters, friction QP size (cone_faces)
    and qp_solver, and a smaller pool."""
    import dataclasses

    return dataclasses.replace(
        controller_spec(), name="walkerx_b", mu=0.25, k_p=0.3, cone_faces=6, qp_solver="osqp", instances=2
    )


@pytest.fixture(scope="module")
def variant(tmp_path_factory):
    """The variant generated and built with codegen/emit/lib_build.py into a temporary folder:
    (libctl.so, its generated folder)."""
    from codegen.emit.lib_build import build_library

    out = tmp_path_factory.mktemp("walkerx_b")
    return build_library(_variant_spec(), out), out / "gen"


def _input_rows(path: Path) -> int:
    g = dict(np.load(ROOT / "tests" / "golden" / "closed_loop_inputs.npz"))
    rows = np.hstack([g["t"][:, None], g["q"], g["dq"], g["tau"], g["wrench"].reshape(len(g["t"]), 12)])
    rows.astype("<f8").tofile(path)
    return len(rows)


def _solo_by_ctypes(library: Path, generated: Path, rows: np.ndarray) -> np.ndarray:
    from sim.ctl_library import CtlLibrary

    lib = CtlLibrary(library, generated)
    ctl, n, out = lib.controller(), lib.n, []
    for r in rows:
        res = ctl.step(r[1 : 1 + n], r[1 + n : 1 + 2 * n], r[1 + 2 * n : 1 + 3 * n], r[1 + 3 * n :].reshape(2, 6), r[0])
        out.append(np.append(res["y"], res["status"]))
    ctl.close()
    return np.array(out)


def test_two_specs_link_into_one_program_and_step_side_by_side_each_as_alone(variant, tmp_path):
    """tests/c/two_specs.c with spec_runner.c compiled once per spec and both libctl.a: WalkerX
    on golden ticks 0.., the variant on ticks 3000.., interleaved; each spec's outputs equal its
    run alone (the same program, one spec) bit for bit, and those equal its library's through
    ctypes (so neither run reads the other spec's tables or workspaces)."""
    var_lib, var_gen = variant
    ny_a = json.loads((GEN / "manifest.json").read_text())["dimensions"]["ny"] + 1  # y and the status
    for qp in ("friction", "level1", "level2"):  # its pool: instances = 2
        assert len(list(var_gen.glob(f"walkerx_b_{qp}_*_workspace.c"))) == 2
    c_dir, ticks, offset = ROOT / "tests" / "c", 600, 3000
    warn = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{c_dir}", f"-I{ROOT / 'runtime_c'}"]
    objects = []
    for name, gen in (("runner_a", GEN), ("runner_b", var_gen)):
        obj = tmp_path / f"{name}.o"
        subprocess.run(
            ["cc", *warn, f"-I{gen}", f"-DSPEC_RUNNER={name}", "-c", str(c_dir / "spec_runner.c"), "-o", str(obj)],
            check=True,
        )  # fmt: skip
        objects.append(str(obj))
    exe = tmp_path / "two_specs"
    link = ["cc", *warn, str(c_dir / "two_specs.c"), *objects, str(LIB / "libctl.a"), str(var_lib.parent / "libctl.a")]
    proc = subprocess.run([*link, "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    inputs = tmp_path / "inputs.bin"
    n_rows = _input_rows(inputs)

    def run(which: str) -> np.ndarray:
        out = tmp_path / f"{which}.bin"
        r = subprocess.run([str(exe), str(inputs), str(n_rows), str(ticks), str(offset), which, str(out)],
                           capture_output=True, text=True)  # fmt: skip
        assert r.returncode == 0, r.stdout + r.stderr
        assert f"walkerx ({ny_a} outputs) and walkerx_b" in r.stdout, r.stdout
        return np.fromfile(out)

    both = run("both")
    alone_a, alone_b = run("a").reshape(ticks, ny_a), run("b")
    ny_b = alone_b.size // ticks
    both = both.reshape(ticks, ny_a + ny_b)
    np.testing.assert_array_equal(both[:, :ny_a], alone_a)
    np.testing.assert_array_equal(both[:, ny_a:], alone_b.reshape(ticks, ny_b))
    rows = np.fromfile(inputs).reshape(n_rows, -1)
    np.testing.assert_array_equal(alone_a, _solo_by_ctypes(LIB / "libctl.so", GEN, rows[:ticks]))
    np.testing.assert_array_equal(
        alone_b.reshape(ticks, ny_b), _solo_by_ctypes(var_lib, var_gen, rows[offset : offset + ticks])
    )
    assert not np.array_equal(alone_a, alone_b.reshape(ticks, ny_b))  # two controllers, not one twice
