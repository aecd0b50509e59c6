"""Sensor sampling on the control clock: zero-order hold at a sensor rate, noise and quantisation.

The loop runs at ``1/dt`` (1 kHz default); a sensor at ``rate_hz`` delivers a new sample on the first tick at
or after each of its sample instants ``j / rate_hz`` and the controller holds it (ZOH) until the next one.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..validation import finite_array, finite_scalar, increasing_time


def sample_ticks(n_ticks: int, dt: float, rate_hz: float | None) -> np.ndarray:
    """Boolean (n_ticks,) mask of the ticks on which a sensor at ``rate_hz`` delivers a sample.

    ``None`` (or a rate >= the loop rate) samples every tick. Tick k samples when
    ``floor(k dt rate) > floor((k - 1) dt rate)``; tick 0 always samples.
    """
    if isinstance(n_ticks, bool) or not isinstance(n_ticks, (int, np.integer)) or n_ticks < 0:
        raise InputError(f"n_ticks: expected a non-negative integer, got {n_ticks!r}")
    dt = finite_scalar(dt, "dt", positive=True)
    if rate_hz is not None:
        rate_hz = finite_scalar(rate_hz, "rate_hz", positive=True)
    if rate_hz is None or rate_hz * dt >= 1.0 - 1e-12:
        return np.ones(n_ticks, dtype=bool)
    idx = np.floor(np.arange(n_ticks) * dt * rate_hz + 1e-9).astype(np.int64)
    mask = np.ones(n_ticks, dtype=bool)
    mask[1:] = idx[1:] > idx[:-1]
    return mask


def zoh(values, t, rate_hz: float | None, dt: float) -> np.ndarray:
    """Values on the control ticks ``t`` as a ``rate_hz`` sensor (or reference feed) would hold them."""
    t = increasing_time(t, "t")
    v = finite_array(values, "values")
    if v.ndim == 0 or v.shape[0] != t.size:
        raise InputError(f"values: need one row per tick ({t.size}), got shape {v.shape}")
    mask = sample_ticks(t.size, dt, rate_hz)
    idx = np.maximum.accumulate(np.where(mask, np.arange(len(t)), 0))
    return v[idx]


def quantize(x, step_m: float):
    """Encoder reading of ``x`` with resolution ``step_m`` (round to nearest); ``step_m = 0`` is exact."""
    step_m = finite_scalar(step_m, "step_m", nonnegative=True)
    x = finite_array(x, "x")
    if step_m == 0.0:
        return x
    return np.floor(x / step_m + 0.5) * step_m
