"""The Python reference controller: the very same stage Functions, evaluated numerically, with
every QP solved by qpOASES through casadi.conic (the paper's solver, an exact active-set
method), so it is independent of the OSQP code that is generated.

    ctl = ReferenceController(functions)
    x = ctl.initial_state()
    y, x, info = ctl.step(u, x)          # u, y, x: flat vectors (signals.py layouts)

`info` records every intermediate: each QP's data, solution and status, the contexts, W*_r,
tau_ext_hat, tau_l_hat and the priority violation. Status handling (the fallbacks) is the
one the generated C runtime implements too.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager

import casadi as ca
import numpy as np

from codegen.control.signals import param_ranges, param_values
from codegen.control.stages import QP_NAMES, ControllerFunctions
from codegen.control.status import QP, STATUS


@contextmanager
def _quiet_stdout():
    """Silences C-level stdout (file descriptor 1) for the duration."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _full(P: ca.DM) -> ca.DM:
    """Symmetric matrix from its upper triangle."""
    return P + P.T - ca.diag(ca.diag(P))


class ExactQP:
    """One QP in OSQP form (P upper triangle, l <= A x <= u) solved by qpOASES."""

    def __init__(self, name: str, P_sp: ca.Sparsity, A_sp: ca.Sparsity):
        ones = ca.DM(P_sp, 1)
        H_sp = (ones + ones.T).sparsity()
        self.n = P_sp.size1()
        opts = {"printLevel": "none", "error_on_fail": False, "sparse": False}
        m = A_sp.size1()
        with _quiet_stdout():  # qpOASES prints its banner from C on first use
            self.solver = ca.conic(name, "qpoases", {"h": H_sp, "a": A_sp}, opts)
            self.solver(h=ca.DM.eye(self.n), g=np.zeros(self.n), a=ca.DM(m, self.n), lba=-1, uba=1, lbx=-1, ubx=1)

    def solve(self, P, q, A, l, u) -> tuple[np.ndarray, int, str]:
        big = 1e20
        l = np.maximum(np.array(l, float).ravel(), -big)
        u = np.minimum(np.array(u, float).ravel(), big)
        r = self.solver(h=_full(P), g=q, a=A, lba=l, uba=u, lbx=-big, ubx=big)
        st = self.solver.stats()
        text = st.get("return_status", "")
        if st.get("success", False):
            code = QP["SOLVED"]
        elif "infeasib" in text.lower():
            code = QP["INFEASIBLE"]
        elif "iterations" in text.lower():
            code = QP["MAX_ITER"]
        else:
            code = QP["FAILED"]
        return np.array(r["x"]).ravel(), code, text


class ReferenceController:
    """Runs one tick exactly as the generated runtime does, with exact QP solutions."""

    def __init__(self, functions: ControllerFunctions, params: np.ndarray | None = None):
        self.f = functions
        self.params = functions.p.pack_numeric(param_values(functions.spec)) if params is None else params
        self.qp = {
            name: ExactQP(name, stage.sparsity_out(k), stage.sparsity_out(k + 2))
            for name, (stage, k) in functions.qp_functions().items()
        }
        self.param_lo, self.param_hi, lo_open = (np.array(v) for v in param_ranges(functions.spec))
        self.param_lo_open = lo_open.astype(bool)

    def bad_param(self, p: np.ndarray) -> int:
        """The first parameter that is NaN or outside its allowed range, or -1 (as ctl.c)."""
        ok = np.isfinite(p) & (p <= self.param_hi)
        ok &= np.where(self.param_lo_open, p > self.param_lo, p >= self.param_lo)
        if not ok.all():
            return int(np.argmin(ok))
        # the discrete joint admittance (14) diverges for dt B_j / Lambda_j >= 2
        b, lam = self.f.p.offset("B_j"), self.f.p.offset("Lambda_j")
        n = self.f.robot.n
        stable = self.f.spec.dt * p[b : b + n] < 2 * p[lam : lam + n]
        return -1 if stable.all() else b + int(np.argmin(stable))

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.f.x.size)

    def hold_output(self, u: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The output of a tick that holds (as runtime_c/ctl.c does): q_cmd = the last command, or
        before the first good tick the measured q where it is finite and the middle of the range
        where it is not, clamped into the limits; zero velocity; everything else zero."""
        xs = self.f.x.unpack(x)
        mid = (self.f.q_min + self.f.q_max) / 2
        q_meas = self.f.u.unpack(u)["q"]
        q_hold = xs["q_ref"] if xs["initialized"][0] > 0.5 else np.where(np.isfinite(q_meas), q_meas, mid)
        y = {b.name: np.zeros(b.shape) for b in self.f.y.blocks}
        y["q_cmd"] = np.clip(q_hold, self.f.q_min, self.f.q_max)
        return self.f.y.pack_numeric(y)

    def step(self, u: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        f, p = self.f, self.params
        u = np.asarray(u, float)
        info: dict = {"qp": {}, "qp_status": {name: QP["SKIPPED"] for name in QP_NAMES}}
        info["bad_param"] = self.bad_param(np.asarray(p, float))
        if info["bad_param"] >= 0:
            info["status"] = STATUS["PARAM_OUT_OF_RANGE"]
            return self.hold_output(u, x), x.copy(), info
        code, index = (float(v) for v in f.check(u))
        info["input_check"] = (int(code), int(index))
        if code != 0:
            info["status"] = STATUS["INPUT_NOT_FINITE"] if code == 1 else STATUS["INPUT_OUT_OF_RANGE"]
            return self.hold_output(u, x), x.copy(), info
        status = STATUS["OK"]

        c1, *fqp, friction_on = f.sense(u, x, p)
        c1 = np.array(c1).ravel()
        info["c1"] = c1
        constant = p[f.p.offset("constant_mode")] > 0.5
        if constant:
            w, ok = np.zeros(12), 0.0
        elif float(friction_on) < 0.5:  # no contact in this mode: QP (9) is not posed (as ctl.c)
            w, ok = np.zeros(12), 3.0
        else:
            w, qs, text = self.qp["friction"].solve(*fqp)
            info["qp"]["friction"] = {"data": fqp, "x": w, "text": text}
            info["qp_status"]["friction"] = qs
            ok = 1.0 if qs == QP["SOLVED"] else (2.0 if qs == QP["INFEASIBLE"] else 0.0)
            if qs == QP["INFEASIBLE"]:
                status = max(status, STATUS["FRICTION_QP_INFEASIBLE"])
            elif qs != QP["SOLVED"]:
                status = max(status, STATUS["FRICTION_QP_FAILED"])

        c2, *l1, _ = f.task(u, p, c1, w, ok)  # qpOASES needs no bound-free shortcut
        c2 = np.array(c2).ravel()
        info["c2"] = c2
        dq1, qs, text = self.qp["level1"].solve(*l1)
        info["qp"]["level1"] = {"data": l1, "x": dq1, "text": text}
        info["qp_status"]["level1"] = qs
        z = np.zeros(2)  # level 2 moves along the null space of J_c: dq = dq1 + N z
        if qs != QP["SOLVED"]:
            status = max(status, STATUS["LEVEL1_FAILED"])
            dq1 = np.zeros(f.robot.n)
        else:
            *l2, _ = f.nullspace(c2, dq1)
            z, qs, text = self.qp["level2"].solve(*l2)
            info["qp"]["level2"] = {"data": l2, "x": z, "text": text}
            info["qp_status"]["level2"] = qs
            if qs != QP["SOLVED"]:
                status = max(status, STATUS["LEVEL2_FAILED"])
                z = np.zeros(2)
        y, x_next = (np.array(v).ravel() for v in f.command(u, p, c2, dq1, z))
        ys = f.y.unpack(y)
        q_cmd = ys["q_cmd"].ravel()
        if not (np.all(np.isfinite(y)) and np.all((q_cmd >= f.q_min) & (q_cmd <= f.q_max))):
            info["status"] = STATUS["OUTPUT_NOT_FINITE"]
            return self.hold_output(u, x), x.copy(), info
        if ys["object_lost"][0] > 0.5 and status != STATUS["LEVEL1_FAILED"]:
            status = STATUS["OBJECT_LOST"]  # as ctl.c: level 1's failure outranks it
        info["status"] = status
        info["priority_violation"] = float(ys["priority_violation"][0])
        info["W_r_target"] = float(ys["internal_force_target"][0])
        info["tau_ext_hat"] = ys["tau_ext_hat"]
        info["tau_l_hat"] = ys["tau_l_hat"]
        return y, x_next, info
