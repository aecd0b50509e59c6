"""Pseudoinverses for differential IK: the seed's SVD-truncated rule and a damped variant.

Both start from the thin singular value decomposition J = U diag(sigma) V^T (eq 131) with
sigma_1 >= sigma_2 >= ... >= 0 and return J^+ = V diag(g(sigma)) U^T for a gain function g:

* :func:`svd_pinv` (eqs 131-134): g(sigma_i) = 1/sigma_i, except g = 0 where sigma_1/sigma_i > cond_max.
  The seed checks the two smallest values of its 6 x 7 Jacobian (sigma_6, then sigma_5); the SPEC section 11
  contract states the rule for every i, which is what the default does (``max_drop=2`` restricts it to the
  seed's literal two checks). Since the sigmas are sorted, the dropped ones are always the trailing ones.
* :func:`damped_pinv`: g(sigma) = sigma / (sigma^2 + lambda^2) (damped least squares), optionally combined
  with the same truncation.

The decomposition calls LAPACK ``dgesdd`` through :mod:`scipy.linalg.lapack` directly: for the 5 x 9 and
6 x 9 matrices of the PA-10 tracker it has about half the call overhead of :func:`numpy.linalg.svd`, and the
IK iteration budget is 25 us.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from ..errors import InputError
from ..params import PA10_PARAMS

__all__ = ["damped_pinv", "svd_pinv", "thin_svd", "truncation_gains"]


def _matrix(J) -> np.ndarray:
    try:
        arr = np.asarray(J, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"J: not a numeric matrix ({exc})") from None
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise InputError(f"J: expected a non-empty 2-D matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError("J: contains NaN or infinite values")
    return arr


def _cond(cond_max) -> float:
    try:
        c = float(cond_max)
    except (TypeError, ValueError):
        raise InputError(f"cond_max: expected a number, got {cond_max!r}") from None
    if not c >= 1.0:  # also rejects NaN; +inf means "never truncate"
        raise InputError(f"cond_max: must be >= 1, got {cond_max!r}")
    return c


def thin_svd(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin SVD ``J = U diag(s) Vt`` (eq 131) of a finite float matrix, singular values descending.

    No input checks (the caller has validated ``J``); falls back to :func:`numpy.linalg.svd` if the
    divide-and-conquer LAPACK driver reports a failure.
    """
    u, s, vt, info = lapack.dgesdd(J, compute_uv=1, full_matrices=0)
    if info != 0:  # pragma: no cover - dgesdd failing on a finite matrix is exceptional
        u, s, vt = np.linalg.svd(J, full_matrices=False)
    return u, s, vt


def truncation_gains(s: np.ndarray, cond_max: float, max_drop: int | None = None) -> tuple[np.ndarray, int]:
    """Inverse gains 1/sigma_i with the seed's truncation (eqs 133-134) and the number of values dropped.

    sigma_i is dropped (gain 0) when sigma_1 / sigma_i > cond_max, i.e. sigma_i * cond_max < sigma_1 (this form
    also drops exact zeros without dividing by them). ``max_drop`` limits how many trailing values may be
    dropped (the seed checked two); an all-zero matrix returns all-zero gains.
    """
    gains = np.zeros_like(s)
    if s.size == 0 or not s[0] > 0.0:
        return gains, int(s.size)
    keep = s * cond_max >= s[0]
    if max_drop is not None:
        keep[: max(s.size - int(max_drop), 0)] = True
        keep &= s > 0.0  # an exact zero can never be inverted
    gains[keep] = 1.0 / s[keep]
    return gains, int(s.size - np.count_nonzero(keep))


def svd_pinv(J, cond_max: float = PA10_PARAMS.svd_cond_max, *, max_drop: int | None = None) -> np.ndarray:
    """SVD-truncated Moore-Penrose pseudoinverse of ``J`` (m x n), the seed's robustness rule (eqs 131-134).

    J^+ = V diag(g_i) U^T with g_i = 1/sigma_i if sigma_1/sigma_i <= cond_max, else 0. With the seed's
    cond_max = 300 a 6 x 7 PA-10 Jacobian loses 1/sigma_6 when sigma_1/sigma_6 > 300 and also 1/sigma_5 when
    sigma_1/sigma_5 > 300. ``cond_max=inf`` gives the plain pseudoinverse (exact zeros still dropped);
    ``max_drop=2`` restricts the check to the two smallest values exactly as the seed printed it.

    Returns the (n x m) matrix. Raises :class:`~tfs_kin.errors.InputError` on a non-finite or non-2-D ``J`` or a
    ``cond_max`` below 1.
    """
    A = _matrix(J)
    c = _cond(cond_max)
    if max_drop is not None and (int(max_drop) != max_drop or max_drop < 0):
        raise InputError(f"max_drop: expected a non-negative integer or None, got {max_drop!r}")
    u, s, vt = thin_svd(A)
    g, _ = truncation_gains(s, c, max_drop)
    return (vt.T * g) @ u.T


def damped_pinv(J, damping: float, cond_max: float = np.inf) -> np.ndarray:
    """Damped least-squares inverse J^# = V diag(sigma_i / (sigma_i^2 + lambda^2)) U^T = J^T (J J^T + lambda^2 I)^-1.

    ``damping`` is lambda (units of J's entries, e.g. m/rad for a position Jacobian); lambda = 0 is the plain
    pseudoinverse. Values with sigma_1/sigma_i > ``cond_max`` are additionally dropped as in :func:`svd_pinv`
    (default: none). It minimises |J dq - x|^2 + lambda^2 |dq|^2, trading accuracy for bounded joint steps
    near singularities (the alternative the seed mentions in 9.4 and did not use).
    """
    A = _matrix(J)
    c = _cond(cond_max)
    try:
        lam = float(damping)
    except (TypeError, ValueError):
        raise InputError(f"damping: expected a number, got {damping!r}") from None
    if not (np.isfinite(lam) and lam >= 0.0):
        raise InputError(f"damping: must be finite and >= 0, got {damping!r}")
    u, s, vt = thin_svd(A)
    g, _ = truncation_gains(s, c)
    g = np.where(g > 0.0, s / (s * s + lam * lam), 0.0)
    return (vt.T * g) @ u.T
