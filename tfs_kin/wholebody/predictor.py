"""Constant-velocity predictor: sampled sensor readings -> position and feed-forward velocity at any tick.

The camera (60 Hz) and the laser (50 Hz) update far slower than the 1 kHz loop and arrive late. The predictor
keeps the last ``window`` samples (t_i, p_i) -- t_i the capture time -- and fits the straight line

    v = sum (t_i - t_mean)(p_i - p_mean) / sum (t_i - t_mean)^2,    p(t) = p_mean + v (t - t_mean)

(least squares, one closed form per component), so a target moving at constant velocity is predicted exactly
at any time, latency included. ``predict(t)`` evaluates the line; the tracker takes p(t) as the target and v
as its feed-forward. Dropouts: beyond ``max_extrapolation_s`` after the newest sample the prediction stops
extrapolating (position held at the value reached then, velocity 0) -- the documented safe fallback.
Components flagged ``angular`` are unwrapped sample to sample (e.g. the torso yaw).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..validation import finite_array, finite_scalar


class TargetPredictor:
    """Least-squares constant-velocity predictor over the last ``window`` samples of a ``dim``-vector."""

    def __init__(self, dim: int = 3, window: int = 4, max_extrapolation_s: float = 0.1, angular=None):
        if not isinstance(dim, int) or dim < 1:
            raise InputError(f"TargetPredictor: dim must be a positive int, got {dim!r}")
        if not isinstance(window, int) or window < 2:
            raise InputError(f"TargetPredictor: window must be an int >= 2, got {window!r}")
        self.dim = dim
        self.window = window
        self.max_extrapolation_s = finite_scalar(max_extrapolation_s, "max_extrapolation_s", nonnegative=True)
        mask = np.zeros(dim, dtype=bool) if angular is None else np.asarray(angular, dtype=bool)
        if mask.shape != (dim,):
            raise InputError(f"TargetPredictor: angular must have {dim} flags, got {mask.shape}")
        self.angular = mask
        self._t = np.zeros(window)
        self._p = np.zeros((window, dim))
        self._n = 0
        self._mean_t = 0.0
        self._mean_p = np.zeros(dim)
        self._vel = np.zeros(dim)

    @property
    def n_samples(self) -> int:
        """Samples held (at most ``window``)."""
        return min(self._n, self.window)

    @property
    def last_time(self) -> float:
        """Capture time of the newest sample (s); InputError before the first."""
        if self._n == 0:
            raise InputError("TargetPredictor: no sample yet")
        return float(self._t[(self._n - 1) % self.window])

    def update(self, t: float, value) -> None:
        """Add the sample ``value`` (dim,) captured at time ``t`` (s, strictly after the previous sample)."""
        t = finite_scalar(t, "t")
        p = finite_array(value, "value", (self.dim,)).copy()
        if self._n:
            last = (self._n - 1) % self.window
            if t <= self._t[last]:
                raise InputError(f"TargetPredictor: sample time {t} not after the previous {self._t[last]}")
            if self.angular.any():
                prev = self._p[last]
                p[self.angular] = prev[self.angular] + np.remainder(
                    p[self.angular] - prev[self.angular] + math.pi, 2.0 * math.pi
                ) - math.pi
        # fit on copies first: a sample whose fit overflows float64 is rejected and leaves the state unchanged
        k = self._n % self.window
        t_buf, p_buf = self._t.copy(), self._p.copy()
        t_buf[k] = t
        p_buf[k] = p
        m = min(self._n + 1, self.window)
        ts, ps = t_buf[:m], p_buf[:m]
        with np.errstate(over="ignore", invalid="ignore"):
            mean_t = float(ts.mean())
            mean_p = ps.mean(axis=0)
            dt = ts - mean_t
            den = float(dt @ dt)
            vel = (dt @ (ps - mean_p)) / den if den > 0.0 else np.zeros(self.dim)
        finite = math.isfinite(mean_t) and math.isfinite(den)
        if not (finite and np.all(np.isfinite(mean_p)) and np.all(np.isfinite(vel))):
            raise InputError(
                f"TargetPredictor.update: the sample {p.tolist()} at t = {t} s makes the constant-velocity fit "
                "overflow (values or rates beyond float64); sample rejected"
            )
        self._t, self._p, self._n = t_buf, p_buf, self._n + 1
        self._mean_t, self._mean_p, self._vel = mean_t, mean_p, vel

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (dim,), velocity (dim,)) at time ``t`` (s) from the fitted line (see module doc).

        InputError before the first sample, for a non-finite ``t``, or when the line evaluated at ``t``
        overflows float64 (never a non-finite prediction)."""
        if self._n == 0:
            raise InputError("TargetPredictor: predict() before the first sample")
        t = finite_scalar(t, "TargetPredictor.predict: time")
        horizon = t - self.last_time
        vel = self._vel.copy()
        if horizon > self.max_extrapolation_s:
            t = self.last_time + self.max_extrapolation_s
            vel = np.zeros(self.dim)
        with np.errstate(over="ignore", invalid="ignore"):
            pos = self._mean_p + self._vel * (t - self._mean_t)
        if not np.all(np.isfinite(pos)):
            raise InputError(f"TargetPredictor.predict: the prediction at t = {t} s overflows float64")
        return pos, vel
