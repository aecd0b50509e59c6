"""Decoupling networks for the n x n coupled plant (seed 8.2): ideal, simplified and inverted.

With ``y = G(s) u`` and a diagonal controller producing ``m``:

* **simplified** (eq 81): ``u = K m``, ``K_ii = 1``, ``K_ij = -G_ij / G_ii``;
* **inverted** (eq 85, Garrido/Vazquez/Morilla): ``u = K_d (m + K_off u)`` with ``K_d = I`` and the same
  ``K_off,ij = -G_ij/G_ii``, so ``G u`` has row i ``= G_ii m_i``. The feedback uses the *applied* (saturated)
  voltages, so saturating one channel leaves the others decoupled;
* **ideal** (eq 74): ``K = G^-1 Q`` with ``Q_ii`` the channel's uncoupled model ``C_i / (m^u_i s^2 + b_i s)``
  (the platform's ``m^u`` is the total mass, eq 76). For the mechanical plant ``G = (M s^2 + D s)^-1 T`` this
  is ``K = T^-1 (M s + D) diag(C_i / (m^u_i s + b_i))``: biproper, realised exactly.

Here the ``-G_ij/G_ii`` elements are biproper (direct feedthrough), so the inverted structure contains an
algebraic loop ``u = sat(a + D_off u)``. It is well posed when the spectral radius of ``|D_off|`` is < 1
(then the map is a contraction and the loop has one solution, also under saturation); the simulator solves
it exactly each tick (:func:`solve_inverted`) instead of inserting a delay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..dynamics.coupling import MechanicalModel, TransferMatrix, cancel_common_roots
from ..errors import InputError, ModelError
from ..validation import finite_array

SCHEMES = ("coupled", "simplified", "inverted", "ideal")


@dataclass(frozen=True)
class Realisation:
    """Continuous state space ``xi' = A xi + B w``, ``out = C xi + D w`` (``n`` in, ``n`` out)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray

    def discretize(self, dt: float) -> Realisation:
        """Exact zero-order-hold discretisation (``scipy.signal.cont2discrete``)."""
        if self.a.shape[0] == 0:
            return self
        ad, bd, cd, dd, _ = signal.cont2discrete((self.a, self.b, self.c, self.d), dt, method="zoh")
        return Realisation(ad, bd, cd, dd)


def off_diagonal_elements(g: TransferMatrix) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
    """``K_off,ij = -G_ij / G_ii`` for every non-zero off-diagonal entry, in lowest terms (num, den)."""
    n = len(g.channels)
    out = {}
    for i in range(n):
        nii, dii = g.num[i][i], g.den[i][i]
        for j in range(n):
            if i == j:
                continue
            nij, dij = g.num[i][j], g.den[i][j]
            if not np.any(np.abs(nij) > 0.0):
                continue
            num = -np.polymul(nij, dii)
            den = np.polymul(dij, nii)
            num, den = cancel_common_roots(num, den)
            if len(num) > len(den):
                raise ModelError(f"-G_{i}{j}/G_{i}{i} is improper: reassign the channel pairing")
            if np.any(np.real(np.roots(den)) >= 0.0) and len(den) > 1:
                raise ModelError(f"-G_{i}{j}/G_{i}{i} is unstable (G_{i}{i} has a non-minimum-phase zero)")
            out[(i, j)] = (num, den)
    return out


def _stack(n: int, elements: dict, identity: bool) -> Realisation:
    """Block realisation of ``out_i = [identity] w_i + sum_j K_ij(s) w_j`` from SISO elements."""
    blocks = []
    d = np.eye(n) if identity else np.zeros((n, n))
    for (i, j), (num, den) in sorted(elements.items()):
        a, b, c, dd = signal.tf2ss(num, den)
        d[i, j] += float(dd.ravel()[0]) if dd.size else 0.0
        blocks.append((i, j, a, b, c))
    nx = sum(blk[2].shape[0] for blk in blocks)
    A = np.zeros((nx, nx))
    B = np.zeros((nx, n))
    C = np.zeros((n, nx))
    k = 0
    for i, j, a, b, c in blocks:
        s = a.shape[0]
        A[k : k + s, k : k + s] = a
        B[k : k + s, j] = b[:, 0]
        C[i, k : k + s] = c[0, :]
        k += s
    return Realisation(A, B, C, d)


def simplified(g: TransferMatrix) -> Realisation:
    """``u = K m`` with unit diagonal and ``K_ij = -G_ij/G_ii`` (eq 81)."""
    return _stack(len(g.channels), off_diagonal_elements(g), identity=True)


def inverted_offdiagonal(g: TransferMatrix) -> Realisation:
    """``K_off`` of the inverted decoupler (eq 85, ``K_d = I``): maps the applied ``u`` to the correction."""
    return _stack(len(g.channels), off_diagonal_elements(g), identity=False)


def uncoupled_masses(mm: MechanicalModel) -> np.ndarray:
    """Mass each channel moves when it acts alone: its diagonal mass-matrix entry (platform: total)."""
    return np.diag(mm.mass_matrix).copy()


def ideal(mm: MechanicalModel) -> Realisation:
    """``K = G^-1 Q = T^-1 (M s + D) diag(C_i / (m^u_i s + b_i))`` for the mechanical plant (eqs 74-77).

    State ``xi_i`` obeys ``m^u_i xi_i' + b_i xi_i = C_i m_i``; ``u = T^-1 (M xi' + D xi)``.
    """
    mu = uncoupled_masses(mm)
    b = np.diag(mm.damping)
    c = np.diag(mm.input_matrix)
    a_f = np.diag(-b / mu)
    b_f = np.diag(c / mu)
    tinv = np.linalg.inv(mm.input_matrix)
    return Realisation(a_f, b_f, tinv @ (mm.damping + mm.mass_matrix @ a_f), tinv @ mm.mass_matrix @ b_f)


def _square(d_off, name: str = "d_off") -> np.ndarray:
    """``d_off`` as a finite square (n, n) float array (InputError otherwise)."""
    arr = finite_array(d_off, name)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise InputError(f"{name}: expected a square (n, n) matrix, got shape {arr.shape}")
    return arr


def loop_gain_radius(d_off: np.ndarray) -> float:
    """Spectral radius of ``|D_off|``: < 1 means ``u = sat(a + D_off u)`` has exactly one solution."""
    d_off = _square(d_off)
    if d_off.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(np.abs(d_off)))))


def check_well_posed(d_off: np.ndarray) -> float:
    """Raise :class:`ModelError` when the inverted decoupler's algebraic loop is ill posed; return rho."""
    rho = loop_gain_radius(d_off)
    if not rho < 1.0:
        raise ModelError(
            f"inverted decoupling: algebraic loop gain rho(|D_off|) = {rho:.3g} >= 1 is ill posed; "
            "reassign the channel pairing or use the simplified scheme"
        )
    return rho


def solve_inverted(a, d_off, lo, hi, tol: float = 1e-13, max_iter: int = 200) -> np.ndarray:
    """The unique ``u`` with ``u = clip(a + D_off u, lo, hi)`` (contraction iteration from the unsaturated
    solution). Requires ``rho(|D_off|) < 1`` (:func:`check_well_posed`)."""
    a = finite_array(a, "a", (None,))
    n = a.size
    d_off = _square(d_off)
    if d_off.shape != (n, n):
        raise InputError(f"d_off: expected shape ({n}, {n}) to match a, got {d_off.shape}")
    lo = np.broadcast_to(_bound(lo, "lo", n), (n,))
    hi = np.broadcast_to(_bound(hi, "hi", n), (n,))
    if np.any(lo > hi):
        k = int(np.argmax(lo > hi))
        raise InputError(f"saturation bounds reversed: lo[{k}] = {lo[k]} > hi[{k}] = {hi[k]}")
    check_well_posed(d_off)
    u = np.linalg.solve(np.eye(n) - d_off, a)
    for _ in range(max_iter):
        new = np.clip(a + d_off @ u, lo, hi)
        if np.max(np.abs(new - u)) <= tol:
            return new
        u = new
    raise InputError("inverted decoupling: algebraic loop did not converge")  # pragma: no cover


def _bound(value, name: str, n: int) -> np.ndarray:
    """A saturation bound: scalar or (n,), not NaN (+-inf allowed: unbounded)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number or ({n},) numbers, got {value!r}") from None
    if arr.shape not in ((), (n,)):
        raise InputError(f"{name}: expected a scalar or shape ({n},), got {arr.shape}")
    if np.any(np.isnan(arr)):
        raise InputError(f"{name}: contains NaN")
    return arr
