"""Sensor sampling on the control clock: zero-order hold at a sensor rate, noise and quantisation.

The loop runs at ``1/dt`` (1 kHz default); a sensor at ``rate_hz`` delivers a new sample on the first tick at
or after each of its sample instants ``j / rate_hz`` and the controller holds it (ZOH) until the next one.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def sample_ticks(n_ticks: int, dt: float, rate_hz: float | None) -> np.ndarray:
    """Boolean (n_ticks,) mask of the ticks on which a sensor at ``rate_hz`` delivers a sample.

    ``None`` (or a rate >= the loop rate) samples every tick. Tick k samples when
    ``floor(k dt rate) > floor((k - 1) dt rate)``; tick 0 always samples.
    """
    if rate_hz is None or rate_hz * dt >= 1.0 - 1e-12:
        return np.ones(n_ticks, dtype=bool)
    if not rate_hz > 0.0:
        raise InputError(f"sensor rate must be > 0 Hz, got {rate_hz}")
    idx = np.floor(np.arange(n_ticks) * dt * rate_hz + 1e-9).astype(np.int64)
    mask = np.ones(n_ticks, dtype=bool)
    mask[1:] = idx[1:] > idx[:-1]
    return mask


def zoh(values, t, rate_hz: float | None, dt: float) -> np.ndarray:
    """Values on the control ticks ``t`` as a ``rate_hz`` sensor (or reference feed) would hold them."""
    v = np.asarray(values, dtype=float)
    mask = sample_ticks(len(t), dt, rate_hz)
    idx = np.maximum.accumulate(np.where(mask, np.arange(len(t)), 0))
    return v[idx]


def quantize(x, step_m: float):
    """Encoder reading of ``x`` with resolution ``step_m`` (round to nearest); ``step_m = 0`` is exact."""
    if step_m <= 0.0:
        return np.asarray(x, dtype=float)
    return np.floor(np.asarray(x, dtype=float) / step_m + 0.5) * step_m
