"""The dual active-set solver (runtime_c/qp_dual.c) against qpOASES on random and degenerate QPs,
through the built library (make lib)."""

from __future__ import annotations

import ctypes
import json
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "build" / "runtime" / "libctl.so"
PREFIX = json.loads((ROOT / "generated" / "walkerx" / "manifest.json").read_text())["symbol_prefix"]
SOLVED, INFEASIBLE, NOT_CONVEX, DEPENDENT, ITER_LIMIT, BAD_SIZE = range(6)
N_MAX, M_MAX = 14, 37  # the compiled maxima (the WalkerX QPs' largest n and m)

D = ctypes.POINTER(ctypes.c_double)


class Qpd:
    """qpd_solve and qpd_kkt_error of the built library (P column-major, A row-major)."""

    def __init__(self):
        dll = ctypes.CDLL(str(LIB))
        names = ("qpd_work_size", "qpd_solve", "qpd_kkt_error", "qpd_row_box_bound", "qpd_infeasibility_proven")
        # the library's functions by their short names (each symbol carries the spec's name)
        self.lib = lib = SimpleNamespace(**{n: getattr(dll, PREFIX + n) for n in names})
        lib.qpd_work_size.restype = ctypes.c_ulong
        lib.qpd_solve.restype = ctypes.c_int
        lib.qpd_kkt_error.restype = ctypes.c_double
        lib.qpd_row_box_bound.restype = ctypes.c_double
        self.work = ctypes.create_string_buffer(lib.qpd_work_size())

    @staticmethod
    def _ptrs(*arrays):
        keep = [np.ascontiguousarray(a, dtype=float) for a in arrays]
        return keep, [a.ctypes.data_as(D) for a in keep]

    def kkt_error(self, P, q, A, l, u, x, y) -> float:
        _, ptrs = self._ptrs(P.T, q, A, l, u, x, y)
        return self.lib.qpd_kkt_error(len(q), len(l), *ptrs)

    def proven(self, A, x_bound) -> bool:
        """qpd_infeasibility_proven for the last solve (A as it was given)."""
        keep, (a,) = self._ptrs(A)
        return bool(self.lib.qpd_infeasibility_proven(self.work, A.shape[1], a, ctypes.c_double(x_bound)))

    def row_box_bound(self, A, l, u) -> float:
        """qpd_row_box_bound for the last solve's A."""
        keep, ptrs = self._ptrs(A, l, u)
        return self.lib.qpd_row_box_bound(self.work, A.shape[1], A.shape[0], *ptrs)

    def __call__(self, P, q, A, l, u):
        n, m = len(q), len(l)
        x, y = np.zeros(n), np.zeros(max(m, 1))
        it = ctypes.c_int()
        _, ptrs = self._ptrs(P.T, q, A, l, u)
        st = self.lib.qpd_solve(self.work, n, m, *ptrs, x.ctypes.data_as(D), y.ctypes.data_as(D), ctypes.byref(it))
        return st, x, y[:m], it.value, self.kkt_error(P, q, A, l, u, x, y[:m])


@pytest.fixture(scope="module")
def qpd():
    return Qpd()


def qpoases(P, q, A, l, u):
    n, m = len(q), len(l)
    solver = ca.conic("ref", "qpoases", {"h": ca.DM(P).sparsity(), "a": ca.DM(A).sparsity()},
                      {"printLevel": "none", "error_on_fail": False})  # fmt: skip
    r = solver(h=P, g=q, a=A, lba=l, uba=u)
    assert solver.stats()["success"], "qpOASES failed on a feasible test QP"
    return np.array(r["x"]).ravel(), n, m


def random_qp(rng, n, m, n_eq):
    """A strictly convex QP feasible at a random x0: n_eq equalities, then two-sided, one-sided
    and free rows, several of them tight at x0 (the optimum is then usually on a vertex)."""
    B = rng.standard_normal((n, n))
    P = B @ B.T + 1e-3 * np.eye(n)
    q = rng.standard_normal(n) * 10
    A = rng.standard_normal((m, n)) * (rng.random((m, n)) < 0.6)
    A[np.abs(A).sum(axis=1) == 0, 0] = 1.0
    x0 = rng.standard_normal(n)
    ax = A @ x0
    gap = rng.random(m) * (rng.random(m) < 0.7)  # 30 % tight at x0
    l, u = ax - gap, ax + rng.random(m)
    kind = rng.integers(0, 4, m)
    l[kind == 1] = -np.inf  # upper only
    u[kind == 2] = np.inf  # lower only
    l[:n_eq] = u[:n_eq] = ax[:n_eq]
    return P, q, A, l, u


@pytest.mark.parametrize("seed", range(40))
def test_random_qps_match_qpoases(qpd, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, N_MAX + 1))
    m = int(rng.integers(1, M_MAX + 1))
    P, q, A, l, u = random_qp(rng, n, m, n_eq=int(rng.integers(0, min(n, m) // 2 + 1)))
    st, x, y, steps, kkt = qpd(P, q, A, l, u)
    assert st == SOLVED
    ref, _, _ = qpoases(P, q, A, l, u)
    f = lambda v: 0.5 * v @ P @ v + q @ v  # noqa: E731
    assert f(x) <= f(ref) + 1e-8 * (1 + abs(f(ref)))
    np.testing.assert_allclose(x, ref, atol=1e-6 * (1 + np.abs(ref).max()))
    assert kkt < 1e-8 * (1 + np.abs(q).max() + np.abs(y).max())
    # the duals say which bound holds: negative at an active lower, positive at an active upper
    ax = A @ x
    assert np.all((y >= -1e-12) | (np.abs(ax - l) < 1e-7)) and np.all((y <= 1e-12) | (np.abs(ax - u) < 1e-7))
    assert 0 <= steps <= 2 * m + n


def test_degenerate_vertex(qpd):
    """A pyramid's apex with more active faces than variables (the friction cone's octagon at
    zero tangential force is like this): still the exact optimum."""
    n, k = 3, 8
    th = (2 * np.arange(k) + 1) * np.pi / k
    A = np.column_stack([0.5 * np.ones(k), np.cos(th), np.sin(th)])  # 0.5 f_x + n_k.(f_y, f_z) <= 0
    A = np.vstack([A, A[:3]])  # and some of them twice
    l, u = np.full(len(A), -np.inf), np.zeros(len(A))
    P, q = np.eye(n), np.array([1.0, 0.0, 0.0])  # pulls f_x negative: the optimum is inside
    st, x, *_ = qpd(P, q, A, l, u)
    assert st == SOLVED and np.allclose(x, [-1, 0, 0])
    q = np.array([-1.0, 0.3, -0.2])  # pulls outwards: the apex, every face active
    st, x, *_, kkt = qpd(P, q, A, l, u)
    assert st == SOLVED and np.abs(x).max() < 1e-12 and kkt < 1e-12


def test_infeasible_and_bad_problems(qpd):
    P, q = np.eye(2), np.zeros(2)
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    assert qpd(P, q, A, np.array([1.0, -np.inf]), np.array([np.inf, 0.0]))[0] == INFEASIBLE  # x >= 1, x <= 0
    assert qpd.proven(A, 10.0)
    assert qpd(np.diag([1.0, -1.0]), q, A, np.zeros(2), np.ones(2))[0] == NOT_CONVEX
    assert qpd(P, q, A, np.array([1.0, 2.0]), np.array([1.0, 2.0]))[0] == INFEASIBLE  # x = 1 and x = 2
    assert qpd.proven(A, 10.0)
    st, x, *_ = qpd(P, q, A, np.array([1.0, 1.0]), np.array([1.0, 1.0]))  # x = 1 twice: redundant
    assert st == SOLVED and np.allclose(x, [1.0, 0.0])
    big = np.eye(N_MAX + 1)
    assert qpd(big, np.zeros(N_MAX + 1), big, np.zeros(N_MAX + 1), np.ones(N_MAX + 1))[0] == BAD_SIZE


def test_kkt_error_sees_a_wrong_answer(qpd):
    """The check ctl.c trusts before taking an exact solve must fail a perturbed solution."""
    rng = np.random.default_rng(7)
    P, q, A, l, u = random_qp(rng, 12, 37, 6)
    st, x, y, _, kkt = qpd(P, q, A, l, u)
    assert st == SOLVED and kkt < 1e-8

    def err(xv, yv):
        return qpd.kkt_error(P, q, A, l, u, xv, yv)

    assert err(x + 1e-5, y) > 1e-7
    y_bad = y.copy()
    y_bad[np.argmax(np.abs(y))] *= -1  # a dual of the wrong sign
    assert err(x, y_bad) > 1e-7
    assert err(x, y) == pytest.approx(kkt)


def test_an_infeasibility_proof_is_checked_against_the_data(qpd):
    """x1 >= 1 and x1 + 1e-10 x2 <= 0.5 hold together only where x2 <= -5e9: the solver calls the
    second normal dependent on the first (within its 1e-9 tolerance) and reports infeasible. The
    proof holds for every x with |x|_inf <= 1e9 (it is infeasible there) and not for 1e12 (x =
    (1, -6e9) is feasible): rounding-level dependence does not pass as infeasibility."""
    P, q = np.eye(2), np.zeros(2)
    A = np.array([[1.0, 0.0], [1.0, 1e-10]])
    st, *_ = qpd(P, q, A, np.array([1.0, -np.inf]), np.array([np.inf, 0.5]))
    assert st == INFEASIBLE
    assert qpd.proven(A, 1e9)
    assert not qpd.proven(A, 1e12)
    assert not qpd.proven(A, np.inf)


def test_a_proof_made_by_rounding_is_refused(qpd):
    """A box -3 <= x <= 3 is feasible, but a gradient of 1e20 (a commanded velocity from gains at
    the top of their range) makes the solver's unconstrained start cancel against the bounds and
    it reports infeasible: the check must refuse that proof (ctl.c then tries its other exact
    method and OSQP)."""
    n = 14
    rng = np.random.default_rng(0)
    B = rng.standard_normal((n, n))
    P, q, A = B @ B.T + 1e-4 * np.eye(n), rng.standard_normal(n) * 1e20, np.eye(n)
    st, *_ = qpd(P, q, A, np.full(n, -3.0), np.full(n, 3.0))
    assert st == INFEASIBLE
    assert not qpd.proven(A, 3.0)


def test_friction_like_overload_is_proven_infeasible(qpd):
    """One contact's pyramid (f_x in [-f_max, 0], |f_t| <= mu |f_x|) asked to carry more tangential
    force than mu f_max: infeasible, and the proof holds for |w| <= f_max."""
    mu, f_max, K = 0.15, 80.0, 8
    th = (2 * np.arange(K) + 1) * np.pi / K
    A = np.vstack([[1.0, 0.0, 0.0], np.column_stack([mu * np.cos(np.pi / K) * np.ones(K), np.cos(th), np.sin(th)]),
                   [0.0, 0.0, 1.0]])  # fmt: skip
    l = np.r_[-f_max, np.full(K, -np.inf), 2 * mu * f_max]  # f_z = 2 mu f_max: twice what the cone holds
    u = np.r_[0.0, np.zeros(K), 2 * mu * f_max]
    st, *_ = qpd(np.eye(3), np.zeros(3), A, l, u)
    assert st == INFEASIBLE and qpd.proven(A, f_max)
    u[-1] = l[-1] = 0.9 * mu * f_max  # within the cone: solved
    assert qpd(np.eye(3), np.zeros(3), A, l, u)[0] == SOLVED


def test_row_box_bound_reads_the_single_variable_rows(qpd):
    A = np.array([[2.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    l, u = np.array([-4.0, -1.0, -np.inf]), np.array([1.0, 5.0, np.inf])
    qpd(np.eye(2), np.zeros(2), A, l, u)
    assert qpd.row_box_bound(A, l, u) == pytest.approx(5.0)  # |x0| <= 4 / 2, |x1| <= 5
    l[1] = -np.inf
    qpd(np.eye(2), np.zeros(2), A, l, u)
    assert qpd.row_box_bound(A, l, u) == np.inf  # x1 bounded on one side only
