"""CasADi's C code generation of the controller's stage Functions.

The generated functions take caller-provided work arrays (sizes from <name>_work), allocate
nothing, use double precision and C99. Each is renamed <robot>_<stage> (and casadi's helpers are
static or <robot>_functions_ prefixed), like every other symbol of a generated controller
(config_code.py): two generated controllers link into one program.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

from codegen.control.stages import ControllerFunctions


def renamed(f: ca.Function, name: str) -> ca.Function:
    args = f.sx_in()
    return ca.Function(name, args, f.call(args), f.name_in(), f.name_out(), {"cse": True})


def stage_functions(cf: ControllerFunctions) -> list[ca.Function]:
    prefix = cf.spec.name
    return [renamed(f, f"{prefix}_{f.name()}") for f in cf.stages()]


def generate(cf: ControllerFunctions, folder: Path) -> list[Path]:
    name = f"{cf.spec.name}_functions"
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"})
    for f in stage_functions(cf):
        gen.add(f)
    folder.mkdir(parents=True, exist_ok=True)
    gen.generate(str(folder) + "/")
    return [folder / f"{name}.c", folder / f"{name}.h"]


def work_sizes(cf: ControllerFunctions) -> dict[str, int]:
    """The largest sz_arg, sz_res, sz_iw, sz_w over the stage Functions: one work area fits all."""
    sizes = {"arg": 0, "res": 0, "iw": 0, "w": 0}
    for f in stage_functions(cf):
        sizes["arg"] = max(sizes["arg"], f.sz_arg())
        sizes["res"] = max(sizes["res"], f.sz_res())
        sizes["iw"] = max(sizes["iw"], f.sz_iw())
        sizes["w"] = max(sizes["w"], f.sz_w())
    return sizes
