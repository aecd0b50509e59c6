"""Metrics with one definition everywhere (SPEC section 9).

Inputs are SI (m, rad, V); outputs carry their unit in the key name (mm, deg, pct) as in the JSON schema.
"""

from __future__ import annotations

import numpy as np

from .params import SATURATION_V
from .validation import finite_array, finite_scalar


def error_stats_mm(err_m, prefix: str) -> dict:
    """Max, RMS and 95th percentile of an error series (m, shape (N,) or (N, k) -> norm per sample), in mm.

    Returns ``{prefix_max_mm, prefix_rms_mm, prefix_p95_mm}`` (each ``None`` for an empty series: JSON null).
    NaN or inf errors raise :class:`~tfs_kin.errors.InputError` (a metric is never a silent NaN).
    """
    e = finite_array(err_m, f"{prefix} error (m)")
    if e.ndim == 2:
        e = np.linalg.norm(e, axis=1)
    e = np.abs(e) * 1e3
    if e.size == 0:
        return {f"{prefix}_max_mm": None, f"{prefix}_rms_mm": None, f"{prefix}_p95_mm": None}
    return {
        f"{prefix}_max_mm": float(np.max(e)),
        f"{prefix}_rms_mm": float(np.sqrt(np.mean(e**2))),
        f"{prefix}_p95_mm": float(np.percentile(e, 95.0)),
    }


def effort_pct(u_v, limit_v: float = SATURATION_V) -> float:
    """Maximum |u| as a percentage of the saturation limit (eq: 100 max|u| / u_sat)."""
    u = finite_array(u_v, "u_v")
    limit_v = finite_scalar(limit_v, "limit_v", positive=True)
    return float(100.0 * np.max(np.abs(u)) / limit_v) if u.size else 0.0


def time_saturated_s(u_v, dt_s: float, limit_v: float = SATURATION_V, tol: float = 1e-9) -> float:
    """Total time (s) the command sits at its saturation limit."""
    u = finite_array(u_v, "u_v")
    dt_s = finite_scalar(dt_s, "dt_s", positive=True)
    return float(np.count_nonzero(np.abs(u) >= limit_v - tol) * dt_s)


def travel_used_mm(x_m) -> float:
    """Range of positions used (max - min), mm."""
    x = finite_array(x_m, "x_m")
    return float((np.max(x) - np.min(x)) * 1e3) if x.size else 0.0
