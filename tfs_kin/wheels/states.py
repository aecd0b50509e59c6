"""Per-wheel state helpers: flip optimisation and drive-speed desaturation."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..validation import finite_array, finite_scalar
from .icr import wrap_angle


def optimize_state(angle, speed, current_angle, hysteresis: float = 0.0):
    """Flip a wheel command to the nearer of ``(angle, speed)`` and ``(angle + pi, -speed)``.

    Both realise the same wheel velocity ``speed * (cos angle, sin angle)``. The flipped one is chosen when it
    is nearer to ``current_angle`` by more than ``hysteresis`` (rad), i.e. when
    ``|wrap(angle + pi - current)| < |wrap(angle - current)| - hysteresis``; with the default 0 this is
    "flip when the steering needed exceeds 90 degrees". Scalars or equal-shape arrays (rad, m/s).

    Returns:
        ``(angle, speed)`` with the angle wrapped to (-pi, pi].
    """
    h = finite_scalar(hysteresis, "hysteresis", nonnegative=True)
    if h >= math.pi / 2:
        raise InputError("hysteresis must be < pi/2")
    scalar = np.ndim(angle) == 0 and np.ndim(speed) == 0 and np.ndim(current_angle) == 0
    a = finite_array(angle, "angle")
    s = finite_array(speed, "speed")
    c = finite_array(current_angle, "current_angle")
    try:
        a, s, c = np.broadcast_arrays(a, s, c)
    except ValueError:
        raise InputError(f"angle/speed/current_angle: shapes {a.shape}, {s.shape}, {c.shape} differ") from None
    keep = np.abs(wrap_angle(a - c))
    flip = np.abs(wrap_angle(a + np.pi - c))
    do_flip = flip < keep - h
    out_a = wrap_angle(np.where(do_flip, a + np.pi, a))
    out_s = np.where(do_flip, -s, s)
    if scalar:
        return float(out_a), float(out_s)
    return out_a, out_s


def desaturate(speeds, max_speed: float):
    """Scale all wheel speeds by one factor so that ``max |speed| <= max_speed`` (m/s).

    ``k = min(1, max_speed / max_i |speed_i|)``; a uniform scale keeps the ratios, hence the ICR and the rigid-
    body consistency, and only slows the platform down. Works on (n,) or (N, n) (one factor per row).
    """
    s = finite_array(speeds, "speeds")
    if s.ndim not in (1, 2) or s.shape[-1] == 0:
        raise InputError(f"speeds: expected shape (n,) or (N, n) with n >= 1, got {s.shape}")
    vmax = finite_scalar(max_speed, "max_speed", positive=True)
    peak = np.max(np.abs(s), axis=-1, keepdims=True)
    k = np.where(peak > vmax, vmax / np.where(peak > 0.0, peak, 1.0), 1.0)
    return s * k
