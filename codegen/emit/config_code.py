"""The generated config: dimensions, layout offsets, limits, default parameters, status tables.

<robot>_config.h has macros and extern declarations; <robot>_config.c holds the tables (so a
translation unit that includes the header but uses no table compiles warning-free). The
runtime reaches the robot-specific names only through the CTL_ macros defined here.

Every external symbol of a generated controller starts with its spec's name (<robot>_), so
controllers of different specs link into one program. The tables are defined and declared by
their prefixed names (walkerx_ctl_q_min); the hand-written runtime_c/ uses the short names
(ctl_q_min), which this header maps onto them, and maps its own functions (ctl_step,
qpd_solve) the same way with CTL_PREFIXED in ctl.h and qp_dual.h: one copy of ctl.c, compiled
once per spec, whose every symbol is that spec's. The CTL_ macros are not prefixed: a
translation unit sees one spec (a program with two includes each in its own files).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.control.grasp_modes import MODE_STATUS, MODES, REQUESTS
from codegen.control.layout import Layout
from codegen.control.signals import param_ranges, param_values
from codegen.control.stages import QP_NAMES, ControllerFunctions
from codegen.control.status import CONTROLLER_STATUS, QP_STATUS
from codegen.emit.c_text import c_initialiser_macro, c_string
from codegen.emit.casadi_code import work_sizes
from codegen.emit.osqp_code import settings


def _c_double(x: float) -> str:
    x = float(x)
    if np.isinf(x):
        return "(1.0/0.0)" if x > 0 else "(-1.0/0.0)"
    text = repr(x)
    return text if ("." in text or "e" in text) else text + ".0"


def _array(values) -> str:
    vals = [_c_double(v) for v in np.asarray(values, float).ravel()]
    lines = [", ".join(vals[k : k + 6]) for k in range(0, len(vals), 6)]
    return "{\n  " + ",\n  ".join(lines) + "\n}"


def _ints(values) -> str:
    return "{" + ", ".join(str(int(v)) for v in values) + "}"


def _layout_macros(tag: str, layout: Layout) -> list[str]:
    out = [f"#define CTL_N{tag} {layout.size}"]
    for b in layout.blocks:
        key = b.name.upper()
        out.append(f"#define CTL_{tag}_{key} {layout.offset(b.name)}  /* {b.shape[0]}x{b.shape[1]} [{b.unit}] */")
    return out


def qp_shapes(cf: ControllerFunctions) -> dict:
    shapes = {}
    for name, (stage, k) in cf.qp_functions().items():
        P, A = stage.sparsity_out(k), stage.sparsity_out(k + 2)
        shapes[name] = {"n": P.size1(), "m": A.size1(), "P": P, "A": A}
    return shapes


QP_DATA = ("P", "q", "A", "l", "u")  # each QP's block of CtlState's qp_data, in this order


def qp_data_offsets(shapes: dict) -> tuple[dict, int]:
    """Where each QP's P, q, A, l, u (nonzeros; vectors) start in one block of doubles (CtlState's
    qp_data), QP after QP in QP_NAMES' order; and the block's size."""
    offsets, at = {}, 0
    for qp in QP_NAMES:
        s = shapes[qp]
        sizes = {"P": s["P"].nnz(), "q": s["n"], "A": s["A"].nnz(), "l": s["m"], "u": s["m"]}
        offsets[qp] = {}
        for part in QP_DATA:
            offsets[qp][part] = at
            at += sizes[part]
    return offsets, at


def _qp_table_macros(shapes: dict, osqp_settings: dict) -> list[str]:
    """The QPs as data: their ids (the index of ctl_qp_table, CtlState's per-QP buffers and
    CtlOutput's qp_* arrays), the per-QP buffer block and tables for C initialisers."""
    offsets, total = qp_data_offsets(shapes)
    h = ["/* The QPs' ids, in the order of CTL_QP_POOL_HEADER's ctl_qp_table and CtlOutput's qp_* arrays. */"]
    h += ["enum {"] + [f"  CTL_QP_{qp.upper()}_ID = {k}," for k, qp in enumerate(QP_NAMES)] + ["};"]
    h += [
        "/* Every QP's data, one block of doubles (CtlState's qp_data): per QP its P and A nonzeros, q, l",
        "   and u at the offsets CTL_QP_<QP>_OFF_<part> (also in ctl_qp_table). */",
        f"#define CTL_QP_DATA_SIZE {total}",
    ]
    for qp in QP_NAMES:
        h += [f"#define CTL_QP_{qp.upper()}_OFF_{part.upper()} {offsets[qp][part]}" for part in QP_DATA]
    starts = ", ".join(str(offsets[qp]["P"]) for qp in QP_NAMES)
    h += [
        f"#define CTL_QP_N_MAX {max(shapes[qp]['n'] for qp in QP_NAMES)}  /* the largest QP's variables */",
        f"#define CTL_QP_M_MAX {max(shapes[qp]['m'] for qp in QP_NAMES)}  /* and constraints */",
        "/* Where each QP's part of qp_data starts (its P), by id, then the block's end: QP k's data are",
        "   the doubles from entry k to entry k + 1. */",
        f"#define CTL_QP_DATA_STARTS {{{starts}, {total}}}",
    ]
    names = ", ".join(c_string(qp) for qp in QP_NAMES)
    limits = ", ".join(str(osqp_settings[qp]["max_iter"]) for qp in QP_NAMES)
    h += [
        "/* Initialisers of CTL_NQP entries, by QP id: names and OSQP iteration caps. */",
        f"#define CTL_QP_NAMES {{{names}}}",
        f"#define CTL_QP_ITER_LIMITS {{{limits}}}",
        f"#define CTL_QP_NS {{{', '.join(str(shapes[qp]['n']) for qp in QP_NAMES)}}}  /* their variables */",
        "",
    ]
    return h


def table_names() -> list[str]:
    """The short names of the tables <robot>_config.c defines (each as <robot>_<short name>)."""
    names = ["ctl_q_min", "ctl_q_max", "ctl_v_max", "ctl_default_param_values", "ctl_param_lo", "ctl_param_hi"]
    names += ["ctl_param_lo_open", "ctl_param_info"]
    names += [f"ctl_qp_{qp}_{mat}_{part}" for qp in QP_NAMES for mat in ("P", "A") for part in ("colptr", "row")]
    return names + ["ctl_status_messages", "ctl_qp_status_messages", "ctl_spec_hash"]


def generate(cf: ControllerFunctions, folder: Path) -> list[Path]:
    spec, name = cf.spec, cf.spec.name
    up = name.upper()
    pre = f"{name}_"
    sizes = work_sizes(cf)
    shapes = qp_shapes(cf)
    osqp_settings = settings(spec.qp_solver)
    h = [
        f"#ifndef {up}_CONFIG_H",
        f"#define {up}_CONFIG_H",
        "",
        f"#define CTL_ROBOT_NAME {c_string(name)}",
        f'#define CTL_FUNCTIONS_HEADER "{name}_functions.h"',
        f"#define CTL_SPEC_HASH {c_string(spec.hash())}",
        "",
        "/* The prefix of every external symbol of this controller (its spec's name): CTL_PREFIXED(ctl_step)",
        f"   is {pre}ctl_step. */",
        f"#define CTL_SYMBOL_PREFIX {pre}",
        "#define CTL_PASTE_(a, b) a##b",
        "#define CTL_PASTE(a, b) CTL_PASTE_(a, b)",
        "#define CTL_PREFIXED(name) CTL_PASTE(CTL_SYMBOL_PREFIX, name)",
        "/* Controllers of this spec one process may run at once (the OSQP workspace pool, spec field",
        "   `instances`): ctl_init refuses one more. */",
        f"#define CTL_INSTANCES {spec.instances}",
        f'#define CTL_QP_POOL_HEADER "{name}_qp_pool.h"',
        "",
        f"#define CTL_N {cf.robot.n}  /* joints */",
        f"#define CTL_DT {_c_double(spec.dt)}  /* [s] */",
        "",
        "/* Flat vectors of the controller (codegen/control/signals.py); matrices column-major. */",
    ]
    for tag, layout in (("U", cf.u), ("X", cf.x), ("P", cf.p), ("Y", cf.y)):
        h += _layout_macros(tag, layout) + [""]
    h += [f"#define CTL_NC1 {cf.c1.size}", f"#define CTL_NC2 {cf.c2.size}", ""]
    h += ["/* Work area that fits every generated function (casadi's *_work). */"]
    h += [f"#define CTL_SZ_{k.upper()} {v}" for k, v in sizes.items()] + [""]
    h += ["/* The generated functions, by stage. */"]
    for stage in (f.name() for f in cf.stages()):
        h.append(f"#define CTL_FN_{stage.upper()} {name}_{stage}")
    h.append("")
    h += [
        f"#define CTL_QP_SOLVER {c_string(spec.qp_solver)}  /* the spec's qp_solver */",
        f"#define CTL_QP_EXACT {int(spec.qp_solver != 'osqp')}  /* 1: each QP solved exactly (runtime_c/qp_dual.c),"
        " OSQP where that fails numerically; 0: OSQP alone */",
        "",
    ]
    h.append("/* The QPs' sizes (their OSQP workspaces, embedded mode 2: CTL_QP_POOL_HEADER). */")
    for qp in QP_NAMES:
        s = shapes[qp]
        key = qp.upper()
        h += [
            f"#define CTL_QP_{key}_N {s['n']}",
            f"#define CTL_QP_{key}_M {s['m']}",
            f"#define CTL_QP_{key}_P_NNZ {s['P'].nnz()}",
            f"#define CTL_QP_{key}_A_NNZ {s['A'].nnz()}",
            f"#define CTL_QP_{key}_RHO {_c_double(osqp_settings[qp]['rho'])}  /* initial ADMM rho (adaptive) */",
        ]
    h += [f"#define CTL_QP_{qp.upper()}_ITER_LIMIT {osqp_settings[qp]['max_iter']}" for qp in QP_NAMES] + [""]
    h += _qp_table_macros(shapes, osqp_settings)
    h += ["/* Controller status: worse conditions have larger values; a tick reports the worst. */", "typedef enum {"]
    h += [f"  CTL_{n} = {k}," for k, (n, _) in enumerate(CONTROLLER_STATUS)]
    h += ["  CTL_STATUS_COUNT", "} CtlStatus;", "", "typedef enum {"]
    h += [f"  CTL_QP_STATUS_{n} = {k}," for k, (n, _) in enumerate(QP_STATUS)]
    h += ["  CTL_QP_STATUS_COUNT", "} CtlQpStatus;", ""]
    # The grasp lifecycle's codes (codegen/control/grasp_modes.py): CtlInput.mode_request, the
    # outputs mode and mode_status.
    h += ["/* Grasp lifecycle: modes, operator requests, mode statuses (grasp_modes.py). */", "typedef enum {"]
    h += [f"  CTL_MODE_{n} = {k}," for k, n in enumerate(MODES)] + ["  CTL_MODE_COUNT", "} CtlMode;", ""]
    h += ["typedef enum {"] + [f"  CTL_REQUEST_{n} = {k}," for k, n in enumerate(REQUESTS)]
    h += ["  CTL_REQUEST_COUNT", "} CtlRequest;", "", "typedef enum {"]
    h += [f"  CTL_MODE_STATUS_{n} = {k}," for k, (n, _) in enumerate(MODE_STATUS)]
    h += ["  CTL_MODE_STATUS_COUNT", "} CtlModeStatus;", ""]
    h += ["/* their names and the mode statuses' messages, as initialisers (the runtime's logs and replies) */"]
    h += [
        f"#define CTL_MODE_NAMES {{{', '.join(c_string(n) for n in MODES)}}}",
        f"#define CTL_REQUEST_NAMES {{{', '.join(c_string(n) for n in REQUESTS)}}}",
        f"#define CTL_MODE_STATUS_NAMES {{{', '.join(c_string(n) for n, _ in MODE_STATUS)}}}",
        *c_initialiser_macro("CTL_MODE_STATUS_MESSAGES", (m for _, m in MODE_STATUS)),
        "",
    ]
    h += [
        "typedef struct {",
        "  const char* name;",
        "  int offset;",
        "  int size;",
        "  const char* unit;",
        "  const char* doc;",
        "} CtlParamInfo;",
        "",
        f"#define CTL_N_PARAM_BLOCKS {len(cf.p.blocks)}",
        "/* The short names runtime_c/ uses for the tables below. */",
    ]
    h += [f"#define {short} {pre}{short}" for short in table_names()]
    h += [
        f"extern const double {pre}ctl_q_min[CTL_N], {pre}ctl_q_max[CTL_N], {pre}ctl_v_max[CTL_N];"
        "  /* [rad], [rad/s] */",
        f"extern const double {pre}ctl_default_param_values[CTL_NP];",
        "/* Each parameter's allowed range (the spec's): lo < v (lo_open) or lo <= v, and v <= hi. */",
        f"extern const double {pre}ctl_param_lo[CTL_NP], {pre}ctl_param_hi[CTL_NP];",
        f"extern const int {pre}ctl_param_lo_open[CTL_NP];",
        f"extern const CtlParamInfo {pre}ctl_param_info[CTL_N_PARAM_BLOCKS];",
        "/* The QPs' constant sparsity (CSC: column pointers, row indices; P upper triangle). */",
    ]
    for qp in QP_NAMES:
        key = qp.upper()
        for mat in ("P", "A"):
            h += [
                f"extern const int {pre}ctl_qp_{qp}_{mat}_colptr[CTL_QP_{key}_N + 1], "
                f"{pre}ctl_qp_{qp}_{mat}_row[CTL_QP_{key}_{mat}_NNZ];"
            ]
    h += [
        f"extern const char* const {pre}ctl_status_messages[CTL_STATUS_COUNT];",
        f"extern const char* const {pre}ctl_qp_status_messages[CTL_QP_STATUS_COUNT];",
        "/* CTL_SPEC_HASH as a symbol: a loader compares it with the manifest of the spec it was given. */",
        f"const char* {pre}ctl_spec_hash(void);",
        "",
        f"#endif /* {up}_CONFIG_H */",
    ]
    params = cf.p.pack_numeric(param_values(spec))
    lo, hi, lo_open = param_ranges(spec)
    c = [
        f'#include "{name}_config.h"',
        "",
        f"const double {pre}ctl_q_min[CTL_N] = {_array(cf.q_min)};",
        f"const double {pre}ctl_q_max[CTL_N] = {_array(cf.q_max)};",
        f"const double {pre}ctl_v_max[CTL_N] = {_array(cf.v_max)};",
        f"const double {pre}ctl_default_param_values[CTL_NP] = {_array(params)};",
        f"const double {pre}ctl_param_lo[CTL_NP] = {_array(lo)};",
        f"const double {pre}ctl_param_hi[CTL_NP] = {_array(hi)};",
        f"const int {pre}ctl_param_lo_open[CTL_NP] = {_ints(lo_open)};",
        f"const CtlParamInfo {pre}ctl_param_info[CTL_N_PARAM_BLOCKS] = {{",
    ]
    for b in cf.p.blocks:
        c.append(f"  {{{c_string(b.name)}, {cf.p.offset(b.name)}, {b.size}, {c_string(b.unit)}, {c_string(b.doc)}}},")
    c += ["};"]
    for qp in QP_NAMES:
        for mat in ("P", "A"):
            sp = shapes[qp][mat]
            c.append(f"const int {pre}ctl_qp_{qp}_{mat}_colptr[] = {_ints(sp.colind())};")
            c.append(f"const int {pre}ctl_qp_{qp}_{mat}_row[] = {_ints(sp.row())};")
    c += [f"const char* const {pre}ctl_status_messages[CTL_STATUS_COUNT] = {{"]
    c += [f"  {c_string(m)}," for _, m in CONTROLLER_STATUS] + ["};"]
    c += [f"const char* const {pre}ctl_qp_status_messages[CTL_QP_STATUS_COUNT] = {{"]
    c += [f"  {c_string(m)}," for _, m in QP_STATUS] + ["};"]
    c += [f"const char* {pre}ctl_spec_hash(void) {{ return CTL_SPEC_HASH; }}"]
    folder.mkdir(parents=True, exist_ok=True)
    hp, cp = folder / f"{name}_config.h", folder / f"{name}_config.c"
    hp.write_text("\n".join(h) + "\n")
    cp.write_text("\n".join(c) + "\n")
    # The runtime includes this fixed name; the include path picks the robot.
    gp = folder / "ctl_generated.h"
    gp.write_text(f'#include "{name}_config.h"\n#include "{name}_io.h"\n')
    return [hp, cp, gp]
