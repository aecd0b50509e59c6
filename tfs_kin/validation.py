"""Input checks shared by every public entry point.

Each function returns the validated value as a float ndarray (or float) and raises :class:`~tfs_kin.errors.InputError`
with the argument's name and the reason, so no NaN or wrong shape reaches the numerics.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError


def finite_array(value, name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """``value`` as a float64 array, checked finite and (optionally) of ``shape`` (``None`` = any length)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: not a numeric array ({exc})") from None
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape, strict=True)):
            want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
            raise InputError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains NaN or infinite values")
    return arr


def finite_scalar(value, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """``value`` as a finite float; optionally strictly positive or non-negative."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name}: must be finite, got {x}")
    if positive and not x > 0.0:
        raise InputError(f"{name}: must be > 0, got {x}")
    if nonnegative and x < 0.0:
        raise InputError(f"{name}: must be >= 0, got {x}")
    return x


def increasing_time(t, name: str = "time") -> np.ndarray:
    """A 1-D finite, strictly increasing time vector (s)."""
    arr = finite_array(t, name, (None,))
    if arr.size >= 2 and not np.all(np.diff(arr) > 0.0):
        k = int(np.argmax(np.diff(arr) <= 0.0))
        raise InputError(f"{name}: not strictly increasing at sample {k + 1} ({arr[k]} -> {arr[k + 1]})")
    return arr


def choice(value: str, name: str, options) -> str:
    """``value`` if it is one of ``options``; otherwise an InputError listing them."""
    if value not in options:
        raise InputError(f"{name}: {value!r} is not one of {', '.join(map(str, options))}")
    return value
