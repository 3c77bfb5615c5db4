"""codegen/emit/fmu_build.py (make fmu): both FMUs validate, carry their sources and reference run,
rebuild with `fmpy compile`, and `fmpy simulate` with the reference input reproduces the
generated C (libctl.so) bit for bit and the committed reference output
(tests/golden/fmu_reference_*.csv, made by tests/golden/make_fmu_reference.py)."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from models.walkerx.controller import controller_spec
from sim.ctl_library import DEFAULT_LIBRARY, CtlLibrary

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden"
FMPY = ROOT / ".venv" / "bin" / "fmpy"
BINARY = {2: "binaries/linux64/WalkerXController.so", 3: "binaries/x86_64-linux/WalkerXController.so"}


def _fmpy() -> str:
    return str(FMPY) if FMPY.exists() else shutil.which("fmpy") or "fmpy"


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_validate_finds_no_problems(fmus, fmi):
    assert validate_fmu(str(fmus[fmi])) == []
    r = subprocess.run([_fmpy(), "validate", str(fmus[fmi])], capture_output=True, text=True)
    assert r.returncode == 0 and "No problems found." in r.stdout, r.stdout + r.stderr


@pytest.mark.parametrize("fmi", [2, 3])
def test_archive_holds_binary_sources_build_description_and_reference(fmus, fmi):
    names = set(zipfile.ZipFile(fmus[fmi]).namelist())
    md = read_model_description(str(fmus[fmi]))
    assert md.fmiVersion.startswith(str(fmi))
    assert (md.guid if fmi == 2 else md.instantiationToken) == controller_spec().hash()
    assert {"modelDescription.xml", BINARY[fmi], "sources/buildDescription.xml"} <= names
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    ours = {"ctl.c", "qp_dual.c", "fmu_instance.c", f"fmu_fmi{fmi}.c", "fmu_variables.c", "walkerx_functions.c"}
    ours.add("osqp_api.c")
    assert ours <= set(sources)
    assert all(f"sources/{s}" in names for s in sources)
    assert {"sources/ctl.h", "sources/fmu_instance.h", "sources/osqp.h", "sources/osqp_configure.h"} <= names
    assert not any(n.startswith("sources/fmi") for n in names)  # FMI headers come from the importing tool
    assert {"documentation/reference/fmu_reference_in.csv", "documentation/reference/fmu_reference_out.csv"} <= names
    assert any(n.startswith("documentation/licenses/OSQP_") for n in names)


@pytest.mark.parametrize("fmi", [2, 3])
def test_binary_exports_only_the_fmi_api(fmus, fmi, tmp_path):
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm not installed")
    with zipfile.ZipFile(fmus[fmi]) as z:
        so = Path(z.extract(BINARY[fmi], tmp_path))
    out = subprocess.run([nm, "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    symbols = [line.split()[-1] for line in out.splitlines() if line.strip()]
    assert symbols and all(s.startswith(f"fmi{fmi}") for s in symbols), [s for s in symbols if "fmi" not in s][:5]
    assert f"fmi{fmi}DoStep" in symbols


def _simulate(fmu: Path, out: Path) -> np.ndarray:
    cmd = [_fmpy(), "simulate", str(fmu), "--input-file", str(GOLDEN / "fmu_reference_in.csv")]
    cmd += ["--output-file", str(out), "--output-interval", "0.001", "--stop-time", "0.2"]
    cmd += ["--start-values"] + [str(v) for kv in _reference_script().START_VALUES.items() for v in kv]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return read_csv(str(out))


def _reference_script():
    spec = importlib.util.spec_from_file_location("make_fmu_reference", GOLDEN / "make_fmu_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def fresh_c_reference(tmp_path_factory) -> np.ndarray:
    """What the generated C answers to the reference input now (make_fmu_reference.py's
    computation, on a fresh copy of libctl.so: its pool of OSQP workspaces as generated)."""
    if not DEFAULT_LIBRARY.exists():
        pytest.fail(f"{DEFAULT_LIBRARY} is missing: build it with `make lib` (make test does)")
    ref = _reference_script()
    copy = tmp_path_factory.mktemp("lib") / "libctl_fresh.so"
    shutil.copyfile(DEFAULT_LIBRARY, copy)
    spec = controller_spec()
    inputs, _ = ref.reference_inputs(spec)
    golden_in = read_csv(str(GOLDEN / "fmu_reference_in.csv"))
    u = np.stack([golden_in[v.name] for v in inputs], axis=1)
    rows = ref.reference_outputs(spec, CtlLibrary(copy), u)
    names = ["time"] + [v.name for v in ref.recorded_outputs(spec)]
    return np.array([tuple(r) for r in rows], dtype=[(n, float) for n in names])


def _max_difference(result: np.ndarray, ref: np.ndarray, rtol: float = 0.0) -> tuple[float, str]:
    """Largest |result - ref| / (1 + rtol |ref|) over the reference's columns, and where."""
    assert len(result) == len(ref) and np.array_equal(result["time"], ref["time"])
    worst, where = 0.0, ""
    for name in ref.dtype.names[1:]:
        r = ref[name].astype(float)
        d = float(np.max(np.abs(result[name].astype(float) - r) / (1.0 + rtol * np.abs(r))))
        if d >= worst:
            worst, where = d, name
    return worst, where


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_simulate_reproduces_the_reference_run(fmus, fmi, tmp_path, fresh_c_reference):
    """Same C, same inputs: the FMU's outputs are the C library's, to the last bit; and the
    committed reference (shipped in the FMU) to 1e-6 (it was recorded from the same C)."""
    result = _simulate(fmus[fmi], tmp_path / "out.csv")
    worst, where = _max_difference(result, fresh_c_reference)
    assert worst == 0.0, f"FMU vs libctl.so: largest difference {worst:g} in {where}"
    with zipfile.ZipFile(fmus[fmi]) as z:
        shipped = z.read("documentation/reference/fmu_reference_out.csv")
    assert shipped == (GOLDEN / "fmu_reference_out.csv").read_bytes()
    worst, where = _max_difference(result, read_csv(str(GOLDEN / "fmu_reference_out.csv")), rtol=1.0)
    assert worst < 1e-6, (
        f"FMU vs tests/golden/fmu_reference_out.csv: {worst:g} in {where}; if the generated C changed, "
        "run python tests/golden/make_fmu_reference.py"
    )


def test_fmpy_compile_rebuilds_both_fmus_from_their_sources(fmus, tmp_path, fresh_c_reference):
    """`fmpy compile` (CMake, the FMI headers of fmpy) rebuilds the binary from sources/ and
    buildDescription alone; the rebuilt FMUs still reproduce the reference run."""
    copies, procs = {}, {}
    for fmi, path in fmus.items():
        copies[fmi] = tmp_path / path.name
        shutil.copyfile(path, copies[fmi])
        with zipfile.ZipFile(copies[fmi]) as z:
            before = z.read(BINARY[fmi])
        procs[fmi] = (subprocess.Popen([_fmpy(), "compile", str(copies[fmi])], stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, text=True), before)  # fmt: skip
    for fmi, (p, before) in procs.items():
        log, _ = p.communicate(timeout=300)
        assert p.returncode == 0, log[-3000:]
        with zipfile.ZipFile(copies[fmi]) as z:
            assert z.read(BINARY[fmi]) != before  # a new binary went in
        assert validate_fmu(str(copies[fmi])) == []
        result = _simulate(copies[fmi], tmp_path / f"out{fmi}.csv")
        worst, where = _max_difference(result, fresh_c_reference)
        assert worst < 1e-9, f"FMI {fmi}: rebuilt FMU differs by {worst:g} in {where}"
