"""Writes tests/golden/fmu_reference_in.csv and fmu_reference_out.csv: the FMU's reference run.

    python tests/golden/make_fmu_reference.py      (after make lib)

Input: the first TICKS ticks (0.2 s: the squeeze build-up, every QP active) of the recorded
closed-loop inputs (closed_loop_inputs.npz), one row per tick at t = k * 1 ms, one column per
FMU input (names from codegen/emit/fmu_description.py). Output: what the generated C
(build/runtime/libctl.so, the spec's default parameters but START_VALUES: the recorded run starts
clamped on the box) answers to them, in the layout of
`fmpy simulate --output-interval 0.001`: the row at t = 0 is the FMU's output before its first
step (ctl_step of a state that has not run: hold the measured q), the row at t = (k + 1) ms is
ctl_step's output of tick k. Both files ship in the FMUs (documentation/reference/); the tests
check that `fmpy simulate` of either FMU with this input reproduces the generated C bit for bit,
and this file to 1e-6 (run this script again when the generated C changes beyond that).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from codegen.emit.fmu_description import variables
from models.walkerx.controller import controller_spec
from sim.ctl_library import CtlLibrary

HERE = Path(__file__).resolve().parent
INPUT, OUTPUT = HERE / "fmu_reference_in.csv", HERE / "fmu_reference_out.csv"
TICKS = 200
DT = 0.001
# Parameters the reference sets (`fmpy simulate --start-values start_clamped 1`): the recorded
# inputs are a clamp's from its first tick, where the spec's default starts with open hands.
START_VALUES = {"start_clamped": 1}
# The outputs the reference records (the FMU's main outputs and its statuses).
RECORDED = ("q_cmd", "dq_cmd", "internal_force_target", "internal_force", "tau_l_hat", "status", "qp_status")


def _base(name: str) -> str:
    return name.split("[")[0]


def recorded_outputs(spec) -> list:
    return [v for v in variables(spec) if v.causality == "output" and _base(v.name) in RECORDED]


def _row(t: float, values) -> str:
    return ",".join([repr(float(t))] + [repr(float(v)) if isinstance(v, float) else str(v) for v in values])


def reference_inputs(spec) -> tuple[list, np.ndarray]:
    """(the FMU's input variables, (TICKS, nu) inputs in their order) from the recorded run: the
    sensors; no operator request (its inputs zero)."""
    g = dict(np.load(HERE / "closed_loop_inputs.npz"))
    inputs = [v for v in variables(spec) if v.causality == "input"]
    u = np.concatenate(
        [g["q"][:TICKS], g["dq"][:TICKS], g["tau"][:TICKS], g["wrench"][:TICKS].reshape(TICKS, 12)], axis=1
    )
    u = np.concatenate([u, np.zeros((TICKS, len(inputs) - u.shape[1]))], axis=1)
    assert [v.offset for v in inputs] == list(range(u.shape[1]))
    return inputs, u


def reference_outputs(spec, lib: CtlLibrary, u: np.ndarray) -> list[list]:
    """Rows (t, recorded outputs) of the generated C in `lib` answering the inputs u (TICKS, 54):
    t = 0 before the first tick, t = (k + 1) ms after tick k."""
    n, ticks = lib.n, len(u)
    outs = recorded_outputs(spec)

    def pick(res: dict) -> list:
        vals = []
        for v in outs:
            if v.kind == "output":
                vals.append(float(res["y"][v.offset]))
            else:
                vals.append(int(res["status"] if v.offset == 0 else res["qp_status"][v.offset - 1]))
        return vals

    # Row 0: ctl_step of a state ctl_init never saw (the FMU's outputs before its first step).
    blank = ctypes.create_string_buffer(lib.state_size)
    params, inp, out = lib.Params(), lib.Input(), lib.Output()
    lib.function("ctl_default_params")(ctypes.byref(params))
    for name, value in START_VALUES.items():
        params.values[lib.layouts["p"][name][0]] = value
    inp.q[:], inp.dq[:], inp.tau[:] = u[0, :n], u[0, n : 2 * n], u[0, 2 * n : 3 * n]
    inp.wrench[0][:], inp.wrench[1][:] = u[0, 42:48], u[0, 48:54]
    lib.function("ctl_step")(blank, ctypes.byref(params), ctypes.byref(inp), ctypes.byref(out))
    rows = [[0.0] + pick({"y": np.array(out.y), "status": out.status, "qp_status": list(out.qp_status)})]
    ctl = lib.controller(np.array(params.values))
    try:
        for k in range(ticks):
            res = ctl.step(u[k, :n], u[k, n : 2 * n], u[k, 2 * n : 3 * n], u[k, 42:54].reshape(2, 6), k * DT)
            rows.append([(k + 1) * DT] + pick(res))
    finally:
        ctl.close()
    return rows


def main() -> None:
    spec = controller_spec()
    inputs, u = reference_inputs(spec)
    rows = reference_outputs(spec, CtlLibrary(), u)
    rows_in = ['"time",' + ",".join(f'"{v.name}"' for v in inputs)]
    rows_in += [_row(k * DT, u[k]) for k in range(TICKS)]
    rows_out = ['"time",' + ",".join(f'"{v.name}"' for v in recorded_outputs(spec))]
    rows_out += [_row(r[0], r[1:]) for r in rows]
    INPUT.write_text("\n".join(rows_in) + "\n")
    OUTPUT.write_text("\n".join(rows_out) + "\n")
    print(f"wrote {INPUT.name} ({TICKS} rows) and {OUTPUT.name} ({TICKS + 1} rows)")


if __name__ == "__main__":
    main()
