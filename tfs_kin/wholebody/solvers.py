"""QP back-ends for the reduced whole-body problem

    minimise 1/2 z^T H z + g^T z   subject to   lo <= z <= hi,   G z <= h

(z (5,), H positive definite, G (m, 5) constant across ticks). Every back-end returns ``(z, ok)``; ``ok`` is
False when the solver reports anything but an optimal solution (the tracker then falls back, see its docs).

* ``"daqp"`` -- dense active-set (DAQP), called directly (no per-call conversion layer); exact on the
  active set, a few microseconds for this size. **Default**: fastest measured and exact (benchmarks/).
* ``"kkt"`` -- closed form ``z = -H^{-1} g`` when it satisfies every inequality (no constraint active),
  otherwise DAQP.
* ``"osqp"`` -- one persistent OSQP instance, set up once and ``update()``-d every tick (q, l, u; P only when
  it changed), warm-started, tight tolerances and solution polishing.
* ``"qpsolvers:<name>"`` -- any solver through ``qpsolvers.solve_qp`` (sets the solver up on every call: slow,
  for cross-checks).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import InputError

BIG = 1e30


class DaqpBackend:
    """Dense active-set solve with DAQP (``daqp.solve``), primal tolerance ``primal_tol``."""

    name = "daqp"

    def __init__(self, n: int, g_rows: np.ndarray, primal_tol: float = 1e-10):
        import daqp

        self._solve = daqp.solve
        self.G = np.ascontiguousarray(g_rows, dtype=float)
        m = self.G.shape[0]
        self._bu = np.empty(n + m)
        self._bl = np.empty(n + m)
        self._bl[n:] = -BIG
        self._sense = np.zeros(n + m, dtype=np.int32)
        self._n = n
        self.primal_tol = primal_tol

    def solve(self, H, g, lo, hi, h):
        n = self._n
        self._bu[:n] = hi
        self._bu[n:] = h
        self._bl[:n] = lo
        self._sense[:] = 0
        x, _fval, flag, _info = self._solve(
            H, g, self.G, self._bu, self._bl, self._sense, primal_tol=self.primal_tol
        )
        return x, flag == 1


class KktBackend(DaqpBackend):
    """Closed-form unconstrained minimiser when it is feasible (no inequality active), else DAQP."""

    name = "kkt"

    def solve(self, H, g, lo, hi, h):
        z = np.linalg.solve(H, -g)
        if (z >= lo).all() and (z <= hi).all() and (self.G @ z <= h).all():
            return z, True
        return super().solve(H, g, lo, hi, h)


class OsqpBackend:
    """One OSQP instance kept across ticks and updated in place (OSQP >= 1.0 API)."""

    name = "osqp"

    def __init__(self, n: int, g_rows: np.ndarray, eps: float = 1e-9):
        import osqp

        self.G = np.asarray(g_rows, dtype=float)
        m = self.G.shape[0]
        self._n = n
        # full upper-triangular pattern of P, column-major (so Px updates never change the structure)
        rows, cols = [], []
        for j in range(n):
            for i in range(j + 1):
                rows.append(i)
                cols.append(j)
        self._tri = (np.array(rows), np.array(cols))
        indptr = np.concatenate(([0], np.cumsum(np.arange(1, n + 1))))
        self._p_shape = (n, n)
        self._p_struct = (np.array(rows), indptr)
        a = sp.csc_matrix(np.vstack((np.eye(n), self.G)))
        self._l = np.empty(n + m)
        self._u = np.empty(n + m)
        self._l[n:] = -np.inf
        self._A = a
        self._osqp = osqp.OSQP
        self._prob = None
        self._last_px = None
        self.eps = eps

    def _setup(self, px, g):
        p = sp.csc_matrix((px, self._p_struct[0], self._p_struct[1]), shape=self._p_shape)
        self._prob = self._osqp()
        self._prob.setup(
            p,
            g,
            self._A,
            self._l,
            self._u,
            verbose=False,
            eps_abs=self.eps,
            eps_rel=self.eps,
            polishing=False,
            warm_starting=True,
            max_iter=20000,
        )

    def solve(self, H, g, lo, hi, h):
        n = self._n
        self._l[:n] = lo
        self._u[:n] = hi
        self._u[n:] = h
        px = H[self._tri]
        if self._prob is None:
            self._setup(px, g)
            self._last_px = px
        else:
            if not np.array_equal(px, self._last_px):
                self._prob.update(q=g, l=self._l, u=self._u, Px=px)
                self._last_px = px
            else:
                self._prob.update(q=g, l=self._l, u=self._u)
        res = self._prob.solve(raise_error=False)
        return res.x, res.info.status_val == 1


class QpsolversBackend:
    """``qpsolvers.solve_qp(..., solver=name)``; a fresh solver set-up on every call."""

    def __init__(self, n: int, g_rows: np.ndarray, solver: str):
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise InputError(
                f"QP solver {solver!r} is not installed; available: {', '.join(qpsolvers.available_solvers)}"
            )
        self._qp = qpsolvers.solve_qp
        self.G = np.asarray(g_rows, dtype=float)
        self.solver = solver
        self.name = f"qpsolvers:{solver}"
        tight = {"eps_abs": 1e-10, "eps_rel": 0.0}
        self._opts = {"osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": False, "max_iter": 20000},
                      "proxqp": tight}.get(solver, {})

    def solve(self, H, g, lo, hi, h):
        x = self._qp(H, g, G=self.G, h=h, lb=lo, ub=hi, solver=self.solver, **self._opts)
        if x is None:
            return np.zeros(len(g)), False
        return x, True


def make_backend(solver: str, n: int, g_rows: np.ndarray):
    """The back-end named ``solver`` ("daqp", "kkt", "osqp" or "qpsolvers:<name>"); InputError otherwise."""
    if not isinstance(solver, str):
        raise InputError(f"solver must be a string, got {solver!r}")
    if solver == "daqp":
        return DaqpBackend(n, g_rows)
    if solver == "kkt":
        return KktBackend(n, g_rows)
    if solver == "osqp":
        return OsqpBackend(n, g_rows)
    if solver.startswith("qpsolvers:"):
        return QpsolversBackend(n, g_rows, solver.split(":", 1)[1])
    raise InputError(f"unknown solver {solver!r}; choose daqp, kkt, osqp or qpsolvers:<name>")
