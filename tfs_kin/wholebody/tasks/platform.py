"""Platform task: standoff and heading of the platform relative to the torso (Subject Tracking, eq 2).

The laser on the main body's rear face looks along its x axis (the base's -x) at the chest. The platform is
*on station* for a torso at world pose ``(p_t, yaw_t)`` when its heading equals the torso's and the torso point
lies ``standoff`` along the laser line from the laser origin, i.e. at ``d = l + standoff * n`` in base_link
(``l``, ``n``: laser origin and direction in base_link). The desired base pose and its velocity are

    yaw* = yaw_t,   p* = p_t - R(yaw_t) d,   dp*/dt = v_t - w_t R(yaw_t) S d,   S = [[0, -1], [1, 0]]

and, with the present base pose (p_b, yaw_b) and gains k_p, k_h (1/s), the desired base twist (base frame) is

    [vx, vy] = R(yaw_b)^T (dp*/dt + k_p (p* - p_b)),   wz = w_t + k_h wrap(yaw* - yaw_b).

Row 1 (base x) is the standoff along the laser line, row 2 the lateral offset, row 3 the heading; each has its
own weight.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi] (rad), IEEE remainder."""
    return math.remainder(a, 2.0 * math.pi)


class PlatformTask:
    """Follow the torso. ``offset_xy`` (2,) = d (m, base frame); weights (standoff, lateral, heading); gains 1/s."""

    #: True when the rows A do not depend on the state (the tracker writes them once)
    constant_rows = True
    n_rows = 3

    def __init__(
        self,
        offset_xy,
        weights: tuple[float, float, float] = (10.0, 10.0, 10.0),
        gain: float = 2.0,
        heading_gain: float = 2.0,
    ):
        d = np.asarray(offset_xy, dtype=float)
        if d.shape != (2,) or not np.all(np.isfinite(d)):
            raise InputError(f"PlatformTask: offset_xy must be 2 finite numbers, got {offset_xy!r}")
        w = np.asarray(weights, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)) or np.any(w < 0.0):
            raise InputError(f"PlatformTask: weights must be 3 numbers >= 0, got {weights!r}")
        if not all(math.isfinite(g) and g > 0.0 for g in (gain, heading_gain)):
            raise InputError("PlatformTask: gains must be finite and > 0")
        self.offset_xy = d
        self.sqrt_w = np.sqrt(w)
        self._w_list = [float(x) for x in self.sqrt_w]
        self._d = (float(d[0]), float(d[1]))
        self.gain = float(gain)
        self.heading_gain = float(heading_gain)
        self._a = np.zeros((3, 7))
        self._a[[0, 1, 2], [0, 1, 2]] = self.sqrt_w

    def station(self, torso) -> tuple[float, float, float]:
        """Base pose (x, y, yaw) that is on station for the torso pose ``torso`` = (x, y, yaw)."""
        ct, st = math.cos(torso[2]), math.sin(torso[2])
        dx, dy = self._d
        return (torso[0] - (ct * dx - st * dy), torso[1] - (st * dx + ct * dy), torso[2])

    def torso_for(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """Torso pose (x, y, yaw) that a base at (x, y, yaw) is on station for (inverse of :meth:`station`)."""
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = self._d
        return (x + c * dx - s * dy, y + s * dx + c * dy, yaw)

    def fill(self, ctx, a_out: np.ndarray, b_out: np.ndarray) -> None:
        """Write the 3 weighted rows into ``a_out`` (3, 7), ``b_out`` (3,)."""
        tx, ty, tyaw = ctx.torso
        vx_t, vy_t, wt = ctx.torso_velocity
        ct, st = math.cos(tyaw), math.sin(tyaw)
        dx, dy = self._d
        rdx, rdy = ct * dx - st * dy, st * dx + ct * dy  # R(yaw_t) d
        ex = tx - rdx - ctx.base_xy[0]
        ey = ty - rdy - ctx.base_xy[1]
        # dp*/dt = v_t - w_t * (R S d) ; R S d = (-rdy, rdx)
        wx = vx_t + wt * rdy + self.gain * ex
        wy = vy_t - wt * rdx + self.gain * ey
        c, s = ctx.cos, ctx.sin
        if a_out is not None:
            a_out[:] = self._a
        w0, w1, w2 = self._w_list
        b_out[0] = w0 * (c * wx + s * wy)
        b_out[1] = w1 * (-s * wx + c * wy)
        b_out[2] = w2 * (wt + self.heading_gain * wrap_angle(tyaw - ctx.yaw))

    def errors(self, ctx) -> tuple[float, float, float]:
        """(standoff error m, lateral error m, heading error rad) of the present base w.r.t. the station."""
        sx, sy, syaw = self.station(ctx.torso)
        ex, ey = sx - ctx.base_xy[0], sy - ctx.base_xy[1]
        c, s = ctx.cos, ctx.sin
        return (float(c * ex + s * ey), float(-s * ex + c * ey), wrap_angle(syaw - ctx.yaw))
