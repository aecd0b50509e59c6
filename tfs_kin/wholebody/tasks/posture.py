"""Posture task (secondary): keep the horizontal axes near mid-travel (and, optionally, the verticals).

For each axis i with position q_i and mid-travel m_i:  v_i = -k (q_i - m_i)  (k = gain, 1/s), weight w_i. It
only acts in the redundancy left by the beam task (the platform can shift instead of the horizontal axes); the
verticals have no such redundancy, so their weight is 0 by default.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError


class PostureTask:
    """Axes toward mid-travel: ``mid_m`` (4,) for rx, lx, rz, lz (m), weights per pair, ``gain`` (1/s)."""

    #: True when the rows A do not depend on the state (the tracker writes them once)
    constant_rows = True
    n_rows = 4

    def __init__(self, mid_m, weight_horizontal: float = 1e-3, weight_vertical: float = 0.0, gain: float = 1.0):
        mid = np.asarray(mid_m, dtype=float)
        if mid.shape != (4,) or not np.all(np.isfinite(mid)):
            raise InputError(f"PostureTask: mid_m must be 4 finite numbers, got {mid_m!r}")
        vals = (weight_horizontal, weight_vertical, gain)
        if not all(math.isfinite(v) and v >= 0.0 for v in vals) or gain <= 0.0:
            raise InputError(f"PostureTask: weights must be >= 0 and gain > 0, got {vals}")
        self.mid_m = mid
        self.gain = float(gain)
        self.sqrt_w = np.sqrt(np.array([weight_horizontal] * 2 + [weight_vertical] * 2))
        self._w_list = [float(x) for x in self.sqrt_w]
        self._mid_list = [float(x) for x in mid]
        self._a = np.zeros((4, 7))
        self._a[np.arange(4), 3 + np.arange(4)] = self.sqrt_w

    def fill(self, ctx, a_out: np.ndarray, b_out: np.ndarray) -> None:
        """Write the rows sqrt(w_i) (v_i + k (q_i - m_i)) into ``a_out`` (4, 7), ``b_out`` (4,)."""
        if a_out is not None:
            a_out[:] = self._a
        k, w, m, qa = self.gain, self._w_list, self._mid_list, ctx.q_axes
        for i in range(4):
            b_out[i] = -k * w[i] * (qa[i] - m[i])
