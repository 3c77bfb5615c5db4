"""A worked example of adding a QP, kept working: tests/examples/fourth_qp.patch adds a fourth,
trivial QP (velocity_box: min 1/2 |v - dq_cmd|^2 with |v| <= v_max / 10, so its answer is dq_cmd
clipped, reported in the output block dq_box) to a copy of codegen/ and runtime_c/.

What the patch touches is the claim of the one-source issue: the QP's entry (qps.py), its stage
and output block (stages.py, signals.py), its OSQP settings (osqp_code.py), the reference's
sequencing (reference.py) and ctl_step's sequencing (ctl.c), nothing else hand-written. From
there generation gives the rest: the QP table and data block, four workspaces per QP in the
pool, CtlOutput's qp_* arrays of four, the manifest and so the ctypes mirror. The copy is
generated, built and stepped over the golden sequence beside the committed controller: the
three QPs' outputs stay bit for bit, the fourth is solved on every tick (its bounds active on
many) and equals the clip, in the C and in the reference. When a change to main breaks the
patch, this test says so: update the example with it (`git apply` the patch in a worktree,
mend it, `git diff > tests/examples/fourth_qp.patch`)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from codegen.control.status import QP
from sim.ctl_library import CtlLibrary

ROOT = Path(__file__).resolve().parents[1]
PATCH = ROOT / "tests" / "examples" / "fourth_qp.patch"
GOLDEN = ROOT / "tests" / "golden" / "closed_loop_inputs.npz"
STRIDE = 3  # every third tick of the 9000: the whole sequence in a third of the time
# what adding a QP may touch: the spec side and, in runtime_c, only ctl_step's sequencing
ALLOWED = {
    "codegen/control/qps.py",
    "codegen/control/stages.py",
    "codegen/control/signals.py",
    "codegen/emit/osqp_code.py",
    "codegen/control/reference.py",
    "runtime_c/ctl.c",
}

# Run inside the patched copy (its codegen and models first on the path): build the library,
# step it and the reference over the golden inputs, save what the test compares.
RUN = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    import numpy as np
    from codegen.control.reference import ReferenceController
    from codegen.control.signals import pack_input
    from codegen.control.stages import QP_NAMES, build
    from codegen.emit.lib_build import build_library
    from codegen.robot.functions import load
    from models.walkerx.controller import controller_spec
    from models.walkerx.robot import robot_spec
    from sim.ctl_library import CtlLibrary

    out, golden, stride = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    spec = controller_spec()
    lib = CtlLibrary(build_library(spec, out, cflags="-O1"), out / "gen")
    f = build(spec, load(robot_spec()))
    g = dict(np.load(golden))
    ref, c = ReferenceController(f, g["params"]), lib.controller(g["params"])
    y_c, y_ref, st_c, st_ref = [], [], [], []
    for k in range(0, len(g["t"]), stride):
        u = pack_input(f.u, {"q": g["q"][k], "dq": g["dq"][k], "tau": g["tau"][k], "wrench": g["wrench"][k].T})
        y, _, info = ref.step(u, c.state_vector())
        r = c.step(g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k], g["t"][k])
        y_c.append(r["y"]), y_ref.append(y), st_c.append(r["qp_status"])
        st_ref.append([info["qp_status"][name] for name in QP_NAMES])
    c.close()
    at = lib.manifest["layouts"]["y"]["dq_box"][0]
    np.savez(out / "run.npz", y_c=y_c, y_ref=y_ref, st_c=st_c, st_ref=st_ref, at=at, v_max=f.v_max,
             nqp=len(QP_NAMES))
    """
)


def _numstat(copy: Path) -> dict[str, tuple[int, int]]:
    out = subprocess.run(["git", "apply", "--numstat", str(PATCH)], cwd=copy, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    rows = (line.split("\t") for line in out.stdout.splitlines())
    return {path: (int(added), int(removed)) for added, removed, path in rows}


@pytest.fixture(scope="module")
def example(tmp_path_factory, walkerx) -> tuple[dict, dict]:
    """(the patch's files -> lines added, removed; the copy's run). walkerx: the robot exported
    here first, so the copy finds the exporter and its output in the caches it links to."""
    copy = tmp_path_factory.mktemp("fourth_qp")
    for folder in ("codegen", "models", "runtime_c"):
        shutil.copytree(ROOT / folder, copy / folder, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "build").mkdir()
    for cached in ("exporter", "robot", "osqp"):  # the exporter, the exported robot, OSQP's sources
        (copy / "build" / cached).symlink_to(ROOT / "build" / cached)
    stat = _numstat(copy)
    applied = subprocess.run(["git", "apply", str(PATCH)], cwd=copy, capture_output=True, text=True)
    assert applied.returncode == 0, f"the example no longer applies to main: update {PATCH.name}\n{applied.stderr}"
    env = {**os.environ, "PYTHONPATH": f"{copy}{os.pathsep}{ROOT}"}
    out = copy / "out"
    subprocess.run(
        [sys.executable, "-c", RUN, str(out), str(GOLDEN), str(STRIDE)], cwd=copy, env=env, check=True, timeout=900
    )
    return stat, dict(np.load(out / "run.npz"))


@pytest.mark.slow
def test_adding_a_qp_touches_the_spec_its_stage_and_the_sequencing_only(example):
    stat, _ = example
    assert set(stat) <= ALLOWED and "runtime_c/ctl.c" in stat, sorted(stat)
    added, removed = stat["runtime_c/ctl.c"]
    assert added <= 12 and removed <= 2, stat["runtime_c/ctl.c"]  # pose it, solve it, fold its status in


@pytest.mark.slow
def test_the_fourth_qp_is_generated_solved_and_leaves_the_other_three_alone(example):
    _, run = example
    st_c, st_ref = run["st_c"], run["st_ref"]
    assert run["nqp"] == 4 and st_c.shape[1] == 4  # the QP list and CtlOutput's qp_status (the manifest's mirror)
    np.testing.assert_array_equal(st_c, st_ref)
    assert (st_c[:, 3] == QP["SOLVED"]).all()
    # the committed controller on the same ticks: every output but the new block bit for bit
    g = dict(np.load(GOLDEN))
    lib = CtlLibrary()
    c = lib.controller(g["params"])
    y_main, st_main = [], []
    for k in range(0, len(g["t"]), STRIDE):
        r = c.step(g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k], g["t"][k])
        y_main.append(r["y"]), st_main.append(r["qp_status"])
    c.close()
    y_main, at, n = np.array(y_main), int(run["at"]), len(run["v_max"])
    y_c = run["y_c"]
    np.testing.assert_array_equal(np.delete(y_c, np.s_[at : at + n], axis=1), y_main)
    np.testing.assert_array_equal(st_c[:, :3], st_main)
    # its answer: dq_cmd clipped to a tenth of the velocity limits, in the C and in the reference
    at_dq = lib.manifest["layouts"]["y"]["dq_cmd"][0]
    dq_cmd = y_main[:, at_dq : at_dq + n]
    bound = 0.1 * run["v_max"]
    np.testing.assert_allclose(y_c[:, at : at + n], np.clip(dq_cmd, -bound, bound), rtol=0, atol=1e-12)
    np.testing.assert_allclose(run["y_ref"][:, at : at + n], y_c[:, at : at + n], rtol=0, atol=1e-9)
    active = (np.abs(dq_cmd) > bound).any(axis=1).sum()
    assert active > len(y_c) // 10, f"the bounds were active on {active} of {len(y_c)} ticks: a trivial example"
