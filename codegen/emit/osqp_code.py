"""OSQP's own code generation of the QPs (embedded mode 2: matrices updated each tick).

Each workspace is set up once on a problem with the exact sparsity the stage Functions output
(casadi CSC order = OSQP CSC order, so the runtime passes the Function's nonzeros straight to
osqp_update_data_mat) and placeholder values that keep every structural entry non-zero.

An OSQP workspace is static memory that one solver instance iterates in, so each QP's is
generated ControllerSpec.instances times (OSQP's codegen run once per copy, prefix
<spec>_<qp>_<k>_: every symbol carries the spec's name), and <spec>_qp_pool.c lists them:
ctl_init hands copy k of every QP to one CtlState (runtime_c/ctl.c), nothing is allocated.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import osqp
import scipy.sparse as sp

# With qp_solver 'exact-then-osqp' OSQP is the fallback of every QP: ctl.c first takes the exact
# methods (closed-form shortcuts, active-set steps, the dual active-set solver runtime_c/qp_dual.c
# with a KKT check, which also proves infeasibility) and calls OSQP only when they all fail
# numerically (FALLBACK_MAX_ITER); with 'osqp' OSQP solves every QP at SETTINGS.
# The settings were chosen when OSQP still solved the friction QP on every tick, from
# measurements on the golden sequence (tests/golden, 9000 ticks) against the exact reference:
# - friction QP (Newtons, a vertex optimum: the hard one for ADMM): eps_abs 1e-5, eps_rel 2e-6
#   kept W*_r,dx within 5.8e-4 N of the exact answer (dq_cmd within 7.9e-5 rad/s) with every
#   status equal, and converged on every tick of joint-limit (max 4600 iterations). Measured
#   alternatives: 5e-6/5e-6 reached 1.04e-3 N; 1e-5/3e-6 1.01e-4 rad/s; 2e-6/2e-6 passed the
#   golden but hit a 10000-iteration cap on 224 ticks of joint-limit.
# - level 1 at eps 1e-7, level 2 (the null space of J_c, 2 variables) at eps 1e-6.
# - friction QP rho 1.0 (was OSQP's 0.1): on the golden sequence recorded with W_r,d = E w* and the
#   force-controlled torsion, OSQP alone at rho 0.1 left 542 of 9000 friction QPs at its 6000
#   iterations (3.9-4.45 s, the box pushes); with rho 1.0 none, statuses equal to the exact ones,
#   W*_r,dx within 7.1e-5 N. Without adaptation the tick 3906 QP takes 2075 iterations at rho
#   0.1, 200 at 1.0, 450 at 10 (Python OSQP, cold).
_COMMON = {
    "warm_starting": True,
    "polishing": False,
    "check_termination": 5,
    "adaptive_rho": True,
    "adaptive_rho_interval": 25,
    "rho": 0.1,
    "verbose": False,
}
SETTINGS = {
    "friction": {**_COMMON, "rho": 1.0, "eps_abs": 1e-5, "eps_rel": 2e-6, "max_iter": 6000},
    "level1": {**_COMMON, "eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 4000},
    "level2": {**_COMMON, "eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 2000},
}
# qp_solver 'exact-then-osqp': OSQP runs only where the exact methods fail numerically (no tick of
# the golden sequence, the fuzz corpus or the infeasible sequence of make bench), warm-started from
# the last exact answer, and its cap is what fits the 1 ms cycle: an iteration took at most 1.54,
# 0.90 and 0.42 us (p99 of OSQP alone on the golden sequence, make bench), so all three falling
# back in one tick take at most 231 + 90 + 42 us, next to a cold tick of ~50 us. OSQP alone
# converged within these caps on 54 %, 96 % and 92 % of the golden ticks.
FALLBACK_MAX_ITER = {"friction": 150, "level1": 100, "level2": 100}
# qp_solver 'osqp': since the internal wrench reference is E w* itself, the friction QP's error
# reaches dq_cmd through the internal admittance undamped. At SETTINGS (eps 1e-5 / 2e-6) OSQP
# alone missed the reference's dq_cmd by more than 1e-4 rad/s on 18 of the 9000 golden ticks
# (6.0e-3 at the hand-over, 2.36 s: level 1's q off by 3.7e-4 from w*); 1e-6 / 1e-7 left 4
# (3.5e-4); 2e-7 / 2e-8 none, at most 4585 friction iterations (p99 1790), none at the cap.
OSQP_ALONE = {"friction": {"eps_abs": 2e-7, "eps_rel": 2e-8, "max_iter": 10000}}


def settings(qp_solver: str) -> dict:
    """Each QP's OSQP settings under ControllerSpec.qp_solver: OSQP alone ('osqp') at SETTINGS
    with OSQP_ALONE's changes, as the fallback of the exact solves at SETTINGS with the cycle's cap."""
    if qp_solver == "osqp":
        return {name: {**s, **OSQP_ALONE.get(name, {})} for name, s in SETTINGS.items()}
    return {name: {**s, "max_iter": FALLBACK_MAX_ITER[name]} for name, s in SETTINGS.items()}


def workspace_prefix(spec_name: str, qp: str, k: int) -> str:
    """The prefix of every symbol and file of copy k of QP qp's OSQP workspace."""
    return f"{spec_name}_{qp}_{k}_"


@dataclass(frozen=True)
class QPShape:
    name: str
    n: int
    m: int
    P: ca.Sparsity
    A: ca.Sparsity


def _csc(spy: ca.Sparsity, values: np.ndarray) -> sp.csc_matrix:
    colind, row = np.array(spy.colind()), np.array(spy.row())
    return sp.csc_matrix((values, row, colind), shape=(spy.size1(), spy.size2()))


def placeholder_problem(shape: QPShape):
    """A problem with every structural entry non-zero: P = its pattern with a dominant diagonal
    (positive definite), A = its pattern with ones."""
    P = _csc(shape.P, np.full(shape.P.nnz(), 0.01))
    P = (P + sp.diags(np.ones(shape.n) * shape.n, format="csc")).tocsc()
    P.sort_indices()
    # Keep exactly the casadi pattern (the diagonal is structurally present in every P here).
    assert P.nnz == shape.P.nnz(), f"{shape.name}: P pattern must contain its diagonal"
    A = _csc(shape.A, np.ones(shape.A.nnz()))
    return P, np.zeros(shape.n), A, -np.ones(shape.m), np.ones(shape.m)


def generate_workspaces(shape: QPShape, folder: Path, qp_settings: dict, spec_name: str, instances: int) -> list[Path]:
    """OSQP's code of one QP with qp_settings (settings(), by QP name) into folder, `instances`
    copies (workspace_prefix)."""
    P, q, A, l, u = placeholder_problem(shape)
    solver = osqp.OSQP()
    solver.setup(P, q, A, l, u, **qp_settings[shape.name])
    files = [folder / "osqp_configure.h"]
    for k in range(instances):
        prefix = workspace_prefix(spec_name, shape.name, k)
        solver.codegen(
            str(folder), parameters="matrices", prefix=prefix, include_codegen_src=False, extension_name=None,
            force_rewrite=True, printing_enable=False, profiling_enable=False, interrupt_enable=False,
        )  # fmt: skip
        (folder / "emosqp.c").unlink(missing_ok=True)  # OSQP's demo main: not part of the controller
        files += [folder / f"{prefix}workspace.c", folder / f"{prefix}workspace.h"]
    return files


def generate_pool(
    spec_name: str, qp_names: tuple[str, ...], instances: int, folder: Path, shapes: dict, qp_settings: dict
) -> list[Path]:
    """<spec>_qp_pool.h/.c: per QP the table of its workspace copies, CTL_INSTANCES long, and the QP
    table ctl_qp_table (CTL_NQP entries by QP id: name, sizes, sparsity, rho, iteration cap, its
    workspace pool and the offsets of its data in CtlState's qp_data), which ctl.c loops over (the
    short names, ctl_qp_table and ctl_qp_<qp>_pool, are mapped onto the prefixed symbols)."""
    from codegen.emit.config_code import QP_DATA, qp_data_offsets

    offsets, _ = qp_data_offsets(shapes)
    up = spec_name.upper()
    h = [
        f"#ifndef {up}_QP_POOL_H",
        f"#define {up}_QP_POOL_H",
        "",
        '#include "osqp_api_types.h"',
        f'#include "{spec_name}_config.h"',
        f'#include "{spec_name}_io.h"',
        "",
        "/* Each QP's OSQP workspaces, one per controller instance: ctl_init hands entry k of every",
        "   table to one CtlState (CTL_INSTANCES of them, the spec's `instances`). */",
    ]
    c = [f'#include "{spec_name}_qp_pool.h"', ""]
    c += [f'#include "{workspace_prefix(spec_name, qp, k)}workspace.h"' for qp in qp_names for k in range(instances)]
    c.append("")
    for qp in qp_names:
        symbol = f"{spec_name}_ctl_qp_{qp}_pool"
        h += [f"#define ctl_qp_{qp}_pool {symbol}", f"extern OSQPSolver* const {symbol}[CTL_INSTANCES];"]
        entries = ", ".join(f"&{workspace_prefix(spec_name, qp, k)}solver" for k in range(instances))
        c.append(f"OSQPSolver* const {symbol}[CTL_INSTANCES] = {{{entries}}};")
    table = f"{spec_name}_ctl_qp_table"
    h += [
        "",
        "/* One QP of the controller: its OSQP workspaces (pool[slot], one per instance), sizes, constant",
        "   sparsity (CSC; P upper triangle), initial rho, OSQP iteration cap and where its P, q, A, l, u",
        "   start in CtlState's qp_data. */",
        "typedef struct {",
        "  const char* name;",
        "  OSQPSolver* const* pool;",
        "  int n, m, p_nnz, a_nnz;",
        "  const int *P_colptr, *P_row, *A_colptr, *A_row;",
        "  double rho;",
        "  int iter_limit;",
        "  int " + ", ".join(f"off_{part}" for part in QP_DATA) + ";",
        "} CtlQpInfo;",
        "",
        "/* The QPs, by id (CTL_QP_<QP>_ID). */",
        f"#define ctl_qp_table {table}",
        f"extern const CtlQpInfo {table}[CTL_NQP];",
    ]
    c += ["", f"const CtlQpInfo {table}[CTL_NQP] = {{"]
    for qp in qp_names:
        key, pre = qp.upper(), f"{spec_name}_ctl_qp_{qp}"
        c += [
            f'  {{"{qp}", {pre}_pool, CTL_QP_{key}_N, CTL_QP_{key}_M, CTL_QP_{key}_P_NNZ, CTL_QP_{key}_A_NNZ,',
            f"   {pre}_P_colptr, {pre}_P_row, {pre}_A_colptr, {pre}_A_row, CTL_QP_{key}_RHO, CTL_QP_{key}_ITER_LIMIT,",
            "   " + ", ".join(str(offsets[qp][part]) for part in QP_DATA) + "},",
        ]
    c.append("};")
    h += ["", f"#endif /* {up}_QP_POOL_H */"]
    hp, cp = folder / f"{spec_name}_qp_pool.h", folder / f"{spec_name}_qp_pool.c"
    hp.write_text("\n".join(h) + "\n")
    cp.write_text("\n".join(c) + "\n")
    return [hp, cp]
