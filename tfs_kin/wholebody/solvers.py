"""QP back-ends for the reduced whole-body problem

    minimise 1/2 z^T H z + g^T z   subject to   lo <= z <= hi,   G z <= h

(z (5,), H positive definite, G (m, 5) constant across ticks). Every back-end has ``solve(H, g, lo, hi, h)`` and
``solve_packed(H, g, bl, bu)`` with ``bl = [lo; -1e30]``, ``bu = [hi; h]`` (the tracker fills those buffers in
place), returning ``(z, ok)``; ``ok`` is False when the solver reports anything but an optimal solution (the
tracker then falls back, see its docs).

* ``"daqp"`` -- dense active-set (DAQP), called directly (no per-call conversion layer); exact on the
  active set, a few microseconds for this size. **Default**: fastest measured and exact (benchmarks/).
* ``"kkt"`` -- closed form ``z = -H^{-1} g`` when it satisfies every inequality (no constraint active),
  otherwise DAQP.
* ``"osqp"`` -- one persistent OSQP instance, set up once and ``update()``-d every tick (q, l, u and the values
  of P, whose sparsity pattern is fixed), warm-started, eps 1e-9, convergence checked every 10 iterations.
* ``"qpsolvers:<name>"`` -- any solver through ``qpsolvers.solve_qp`` (sets the solver up on every call: slow,
  for cross-checks).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import InputError

BIG = 1e30


class _Packed:
    """Common helpers: bounds packed as ``bl = [lo; -BIG]``, ``bu = [hi; h]`` (one row block per constraint)."""

    #: the tracker's compiled tick may skip this back-end when the unconstrained minimiser is feasible
    shortcut = False

    def __init__(self, n: int, g_rows: np.ndarray):
        self.G = np.ascontiguousarray(g_rows, dtype=float)
        self._n = n
        m = self.G.shape[0]
        self._bu = np.empty(n + m)
        self._bl = np.empty(n + m)
        self._bl[n:] = -BIG

    def solve(self, H, g, lo, hi, h):
        """Solve with separate bounds (see the module docstring); returns (z, ok)."""
        n = self._n
        self._bu[:n] = hi
        self._bu[n:] = h
        self._bl[:n] = lo
        return self.solve_packed(H, g, self._bl, self._bu)


class DaqpBackend(_Packed):
    """Dense active-set solve with DAQP (``daqp.solve``), primal tolerance ``primal_tol``. The constraint
    states DAQP leaves in ``sense`` warm-start the next tick."""

    name = "daqp"
    shortcut = True

    def __init__(self, n: int, g_rows: np.ndarray, primal_tol: float = 1e-10):
        import daqp

        super().__init__(n, g_rows)
        self._solve = daqp.solve
        self._sense = np.zeros(n + self.G.shape[0], dtype=np.int32)
        self.primal_tol = primal_tol

    def solve_packed(self, H, g, bl, bu):
        x, _fval, flag, _info = self._solve(H, g, self.G, bu, bl, self._sense, primal_tol=self.primal_tol)
        return x, flag == 1


class KktBackend(DaqpBackend):
    """Closed-form unconstrained minimiser when it is feasible (no inequality active), else DAQP."""

    name = "kkt"

    def solve_packed(self, H, g, bl, bu):
        z = np.linalg.solve(H, -g)
        n = self._n
        if (z >= bl[:n]).all() and (z <= bu[:n]).all() and (self.G @ z <= bu[n:]).all():
            return z, True
        return super().solve_packed(H, g, bl, bu)


class OsqpBackend(_Packed):
    """One OSQP instance kept across ticks and updated in place (OSQP >= 1.0 API)."""

    name = "osqp"

    def __init__(self, n: int, g_rows: np.ndarray, eps: float = 1e-9):
        import osqp

        super().__init__(n, g_rows)
        # full upper-triangular pattern of P, column-major (so Px updates never change the structure)
        rows, cols = [], []
        for j in range(n):
            for i in range(j + 1):
                rows.append(i)
                cols.append(j)
        self._tri_flat = np.array(rows) * n + np.array(cols)  # row-major flat indices of the upper triangle
        indptr = np.concatenate(([0], np.cumsum(np.arange(1, n + 1))))
        self._p_shape = (n, n)
        self._p_struct = (np.array(rows), indptr)
        self._A = sp.csc_matrix(np.vstack((np.eye(n), self.G)))
        self._osqp = osqp.OSQP
        self._prob = None
        self.eps = eps
        self.last_iterations = 0

    def _setup(self, px, g, bl, bu):
        p = sp.csc_matrix((px, self._p_struct[0], self._p_struct[1]), shape=self._p_shape)
        self._prob = self._osqp()
        self._prob.setup(
            p,
            g,
            self._A,
            bl,
            bu,
            verbose=False,
            eps_abs=self.eps,
            eps_rel=self.eps,
            polishing=False,
            warm_starting=True,
            check_termination=10,
            scaling=0,
            adaptive_rho=False,
            max_iter=20000,
        )

    def solve_packed(self, H, g, bl, bu):
        px = H.take(self._tri_flat)
        if self._prob is None:
            self._setup(px, g, bl, bu)
        else:
            self._prob.update(q=g, l=bl, u=bu, Px=px)
        res = self._prob.solve(raise_error=False)
        self.last_iterations = res.info.iter
        return res.x, res.info.status_val == 1


class QpsolversBackend(_Packed):
    """``qpsolvers.solve_qp(..., solver=name)``; a fresh solver set-up on every call."""

    def __init__(self, n: int, g_rows: np.ndarray, solver: str):
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise InputError(
                f"QP solver {solver!r} is not installed; available: {', '.join(qpsolvers.available_solvers)}"
            )
        super().__init__(n, g_rows)
        self._qp = qpsolvers.solve_qp
        self.solver = solver
        self.name = f"qpsolvers:{solver}"
        tight = {"eps_abs": 1e-10, "eps_rel": 0.0}
        self._opts = {
            "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": False, "max_iter": 20000},
            "proxqp": tight,
        }.get(solver, {})

    def solve_packed(self, H, g, bl, bu):
        n = self._n
        x = self._qp(H, g, G=self.G, h=bu[n:], lb=bl[:n], ub=bu[:n], solver=self.solver, **self._opts)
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
