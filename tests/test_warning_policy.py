"""The compiler warning policy is written once (runtime_c/warnings.mk) and every build reads it:
runtime_c/Makefile, runtime_c/fuzz/Makefile, runtime_c/CMakeLists.txt, the top-level Makefile and
codegen/emit/fmu_build.py."""

from __future__ import annotations

import subprocess
from pathlib import Path

from codegen.emit import fmu_build

ROOT = Path(__file__).resolve().parents[1]
READERS = ["runtime_c/Makefile", "runtime_c/fuzz/Makefile", "runtime_c/CMakeLists.txt", "Makefile",
           "codegen/emit/fmu_build.py"]  # fmt: skip


def test_no_build_writes_a_warning_flag_of_its_own():
    for name in READERS:
        text = (ROOT / name).read_text()
        assert "-Wno-" not in text and "-Wextra" not in text, f"{name} writes warning flags: read warnings.mk"
        assert "warnings.mk" in text, f"{name} does not read runtime_c/warnings.mk"


def test_make_and_python_read_the_same_policy():
    probe = 'print-policy: ; @echo "$(WARN)|$(OSQP_FLAGS)|$(CASADI_FLAGS)"'
    r = subprocess.run(["make", "-s", "-C", str(ROOT / "runtime_c"), "--eval", probe, "print-policy"],
                       capture_output=True, text=True, check=True)  # fmt: skip
    make_view = [v.split() for v in r.stdout.strip().split("|")]
    python_view = [fmu_build.warning_policy()[k] for k in ("WARN", "OSQP_FLAGS", "CASADI_FLAGS")]
    assert make_view == python_view and "-Werror" in python_view[0]
    assert (fmu_build.WARN, fmu_build.OSQP_FLAGS, fmu_build.CASADI_FLAGS) == tuple(python_view)
