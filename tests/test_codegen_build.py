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
