"""Hard box constraints on the four axis velocities: travel (braking-distance aware), speed and acceleration.

For each axis i with position q_i, previous commanded velocity p_i, speed limit vmax_i, acceleration limit a_i
and (soft) travel [lo_i, hi_i], the next velocity v_i must satisfy

* speed:          -vmax_i <= v_i <= vmax_i
* acceleration:    p_i - a_i dt <= v_i <= p_i + a_i dt
* travel with braking distance: after the tick the axis must still be able to stop inside the travel at a_i,

      q_i + v_i dt + v_i^2 / (2 a_i) <= hi_i   and   q_i + v_i dt - v_i^2 / (2 a_i) >= lo_i,

  which for the sign of v that approaches each end is the box

      v_i <=  -a_i dt + sqrt((a_i dt)^2 + 2 a_i max(hi_i - q_i, 0)),
      v_i >=   a_i dt - sqrt((a_i dt)^2 + 2 a_i max(q_i - lo_i, 0)).

The braking bound is recursively feasible: if it held last tick, braking at a_i satisfies it this tick (the
left-hand side drops by a_i dt^2 / 2), so in normal operation the box is never empty and the axis never
crosses its travel. An empty box only arises from a state that was already infeasible (e.g. an initial
velocity too high to stop before a limit); :class:`~tfs_kin.wholebody.WholeBodyTracker` then brakes.

Everything is vectorised over leading dimensions (..., 4), so property tests can run 10^5 rollouts at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError


@dataclass(frozen=True)
class AxisBoxLimits:
    """Per-axis limits, each (4,) in the order rx, lx, rz, lz: travel lo/hi (m), speed (m/s), accel (m/s^2)."""

    lower_m: np.ndarray
    upper_m: np.ndarray
    speed_mps: np.ndarray
    accel_mps2: np.ndarray

    def __post_init__(self):
        for name in ("lower_m", "upper_m", "speed_mps", "accel_mps2"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (4,) or not np.all(np.isfinite(arr)):
                raise InputError(f"axis limits: {name} must be 4 finite numbers (rx, lx, rz, lz), got {arr}")
            object.__setattr__(self, name, arr)
        if np.any(self.lower_m >= self.upper_m):
            raise InputError(f"axis limits conflict: lower {self.lower_m} not below upper {self.upper_m}")
        if np.any(self.speed_mps <= 0.0) or np.any(self.accel_mps2 <= 0.0):
            raise InputError("axis limits: speed and acceleration limits must be > 0")
        # the aligned pairs must share a common travel, else the equalities and the travel conflict
        for a, b, name in ((0, 1, "rx/lx"), (2, 3, "rz/lz")):
            if max(self.lower_m[a], self.lower_m[b]) >= min(self.upper_m[a], self.upper_m[b]):
                raise InputError(f"axis limits conflict: the travels of {name} do not overlap, so they cannot align")
        # plain-float copies for the per-tick path
        object.__setattr__(self, "_lo", [float(x) for x in self.lower_m])
        object.__setattr__(self, "_hi", [float(x) for x in self.upper_m])
        object.__setattr__(self, "_v", [float(x) for x in self.speed_mps])
        object.__setattr__(self, "_a", [float(x) for x in self.accel_mps2])
        object.__setattr__(self, "_tick_consts", {})

    def bounds(self, q_axes, prev_v, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) velocity bounds (..., 4) from positions q_axes and previous velocities prev_v (..., 4)."""
        a = self.accel_mps2
        adt = a * dt
        room_hi = np.maximum(self.upper_m - q_axes, 0.0)
        room_lo = np.maximum(q_axes - self.lower_m, 0.0)
        brake_hi = np.sqrt(adt * adt + 2.0 * a * room_hi) - adt
        brake_lo = adt - np.sqrt(adt * adt + 2.0 * a * room_lo)
        hi = np.minimum(np.minimum(self.speed_mps, prev_v + adt), brake_hi)
        lo = np.maximum(np.maximum(-self.speed_mps, prev_v - adt), brake_lo)
        return lo, hi

    def bounds_tick(self, q_axes, prev_v, dt: float) -> tuple[list, list]:
        """:meth:`bounds` for one state, on plain floats (the 1 kHz hot path; tested equal to :meth:`bounds`)."""
        consts = self._tick_consts.get(dt)
        if consts is None:
            consts = [
                (a * dt, (a * dt) ** 2, 2.0 * a, lo, hi, v)
                for a, lo, hi, v in zip(self._a, self._lo, self._hi, self._v, strict=True)
            ]
            self._tick_consts[dt] = consts
        sqrt = math.sqrt
        lo_out, hi_out = [], []
        for (adt, adt2, two_a, lo, hi, vmax), q, p in zip(consts, q_axes, prev_v, strict=False):
            room_hi = hi - q
            room_lo = q - lo
            b_hi = sqrt(adt2 + two_a * room_hi) - adt if room_hi > 0.0 else 0.0
            b_lo = adt - sqrt(adt2 + two_a * room_lo) if room_lo > 0.0 else 0.0
            up = p + adt
            dn = p - adt
            hi_out.append(min(vmax if vmax < up else up, b_hi))
            lo_out.append(max(-vmax if -vmax > dn else dn, b_lo))
        return lo_out, hi_out

    def brake(self, prev_v, dt: float) -> np.ndarray:
        """Velocities one tick of maximal braking from prev_v: toward 0 by at most a dt, within the speed limit."""
        adt = self.accel_mps2 * dt
        v = prev_v - np.clip(prev_v, -adt, adt)
        return np.clip(v, -self.speed_mps, self.speed_mps)
