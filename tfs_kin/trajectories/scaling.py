"""Time-scaling of a given joint path: the smallest uniform slow-down that respects velocity, acceleration and
jerk limits.

A path q(t) played ``k`` times slower, q_k(t) = q(t0 + (t - t0) / k), has derivatives

    q_k'(t) = q'(tau) / k,    q_k''(t) = q''(tau) / k^2,    q_k'''(t) = q'''(tau) / k^3,

so the smallest admissible factor is

    k = max(1, max_i |q_i'|/v_i, sqrt(max_i |q_i''|/a_i), cbrt(max_i |q_i'''|/j_i)).

The samples are interpolated by a quintic spline (``scipy.interpolate.make_interp_spline``, continuous jerk);
the peaks of each derivative are found exactly -- at the interval ends and at the real roots of the next
derivative (``scipy.interpolate.PPoly.roots``) -- not on a sampling grid.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline, PPoly, make_interp_spline

from ..errors import InputError, TrajectoryError
from ..validation import finite_array, finite_scalar, increasing_time
from . import _common as C

_NAMES = ("velocity", "acceleration", "jerk")


class TimeScaledPath:
    """A joint path slowed down uniformly by :attr:`factor`.

    Attributes
    ----------
    factor : float
        Slow-down factor k >= 1 (how many times slower than the input).
    time : ndarray (N,)
        The input sample times mapped to the scaled timeline, t0 + k (t - t0) (s).
    positions : ndarray (N, dofs)
        The input samples (unchanged by the scaling).
    duration : float
        Scaled duration k (t_N - t_0) (s).
    peaks : dict
        ``"velocity"``, ``"acceleration"``, ``"jerk"`` -> (dofs,) peak |derivative| of the *input* path.
    limiting : tuple (str, int) or None
        Which derivative and DOF set the factor (None when the input already respects every limit).
    spline : scipy.interpolate.BSpline
        The scaled path q_k(t) (vector-valued).
    """

    def __init__(self, t, positions, spline, factor, peaks, limiting):
        self.factor = float(factor)
        t0 = float(t[0])
        self.time = t0 + self.factor * (t - t0)
        self.positions = positions
        self.duration = float(self.time[-1] - self.time[0])
        self.peaks = peaks
        self.limiting = limiting
        self.spline = BSpline(t0 + self.factor * (spline.t - t0), spline.c, spline.k)

    @property
    def dofs(self) -> int:
        return int(self.positions.shape[1])

    def scaled_peaks(self) -> dict:
        """Peak |velocity|, |acceleration|, |jerk| of the scaled path: ``peaks[m] / factor^m``."""
        return {name: self.peaks[name] / self.factor ** (m + 1) for m, name in enumerate(_NAMES)}

    def at_time(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of the scaled path at time(s) ``t`` (s, clipped to the path's span).

        A scalar ``t`` gives (dofs,) arrays; a vector gives (len(t), dofs).
        """
        t = np.clip(finite_array(t, "t"), self.time[0], self.time[-1])
        return self.spline(t), self.spline(t, 1), self.spline(t, 2)

    def sample(self, dt: float = 1.0e-3):
        """``(t, p, v, a, j)`` of the scaled path on a uniform grid from its start, step ``dt`` (s), plus its end.

        ``t`` is (M,), the others (M, dofs).
        """
        dt = finite_scalar(dt, "dt", positive=True)
        n = int(math.floor(self.duration / dt)) + 1
        times = self.time[0] + np.arange(n) * dt
        if times[-1] < self.time[-1]:
            times = np.append(times, self.time[-1])
        times = np.minimum(times, self.time[-1])
        return (times,) + tuple(self.spline(times, m) for m in range(4))


def time_scaling(
    t,
    positions,
    max_velocity,
    max_acceleration=None,
    max_jerk=None,
    *,
    degree: int = 5,
    min_position=None,
    max_position=None,
) -> TimeScaledPath:
    """Smallest uniform slow-down factor (>= 1) of the sampled path ``positions(t)`` that keeps every DOF's
    velocity, acceleration and jerk within the limits, and the scaled path (equation in the module docstring).

    Parameters
    ----------
    t : array_like (N,)
        Strictly increasing sample times (s).
    positions : array_like (N,) or (N, dofs)
        Joint positions (m or rad).
    max_velocity, max_acceleration, max_jerk : float or array_like (dofs,)
        Limits (> 0); ``None`` (acceleration, jerk) leaves that derivative unconstrained.
    degree : int
        Spline degree, 3..5 (5 default: continuous jerk).
    min_position, max_position : optional
        If given, the interpolated path must stay within them, else :class:`TrajectoryError` (scaling in time
        cannot fix a position violation).
    """
    t = increasing_time(t, "t")
    q = finite_array(positions, "positions")
    if q.ndim == 1:
        q = q[:, None]
    if q.ndim != 2 or q.shape[0] != t.size:
        raise InputError(f"positions: expected shape ({t.size},) or ({t.size}, dofs), got {q.shape}")
    if degree not in (3, 4, 5):
        raise InputError(f"degree: expected 3, 4 or 5, got {degree!r}")
    if t.size < degree + 1:
        raise InputError(f"t: a degree-{degree} spline needs at least {degree + 1} samples, got {t.size}")
    dofs = q.shape[1]
    limits = [C.dof_vector(max_velocity, "max_velocity", dofs, positive=True)]
    for value, name in ((max_acceleration, "max_acceleration"), (max_jerk, "max_jerk")):
        limits.append(np.full(dofs, math.inf) if value is None else C.dof_vector(value, name, dofs, positive=True))

    spline = make_interp_spline(t, q, k=degree)
    peaks = {name: np.zeros(dofs) for name in _NAMES}
    for i in range(dofs):
        pp = PPoly.from_spline(BSpline(spline.t, spline.c[:, i], degree))
        if min_position is not None or max_position is not None:
            lo, hi = C.position_bounds(min_position, max_position, dofs)
            low, high = _extrema(pp, 0, signed=True)
            if low < lo[i] - C.POSITION_TOLERANCE or high > hi[i] + C.POSITION_TOLERANCE:
                raise TrajectoryError(
                    f"time_scaling: DOF {i} spans [{low:.6g}, {high:.6g}], outside its limits "
                    f"[{lo[i]:.6g}, {hi[i]:.6g}]; slowing down cannot fix that"
                )
        for m, name in enumerate(_NAMES):
            peaks[name][i] = _extrema(pp, m + 1)

    factor, limiting = 1.0, None
    for m, name in enumerate(_NAMES):
        with np.errstate(divide="ignore", invalid="ignore"):
            need = (peaks[name] / limits[m]) ** (1.0 / (m + 1))
        need = np.where(np.isfinite(need), need, 0.0)
        k = int(np.argmax(need))
        if need[k] > factor:
            factor, limiting = float(need[k]), (name, k)
    if limiting is not None:
        factor *= 1.0 + 8.0 * np.finfo(float).eps  # rounding must not leave a peak a hair above its limit
    return TimeScaledPath(t, q, spline, factor, peaks, limiting)


def _extrema(pp: PPoly, order: int, signed: bool = False):
    """Exact peak |d^order q / dt^order| of a 1-D piecewise polynomial over its breakpoints' span, or the
    (min, max) of the derivative when ``signed``: values at both ends of every interval and at the real roots
    of the next derivative inside them."""
    d = pp.derivative(order) if order else pp
    h = np.diff(d.x)
    keep = h > 0.0
    c, h = d.c[:, keep], h[keep]
    right = np.zeros_like(h)
    for row in c:  # Horner's rule at the right end of each interval (local variable s = h)
        right = right * h + row
    values = [c[-1], right]
    if c.shape[0] >= 3:  # degree >= 2: interior extrema where the next derivative vanishes
        roots = d.derivative().roots(discontinuity=False, extrapolate=False)
        roots = roots[np.isfinite(roots)]
        if roots.size:
            values.append(d(roots))
    allv = np.concatenate(values)
    if signed:
        return float(allv.min()), float(allv.max())
    return float(np.max(np.abs(allv)))
