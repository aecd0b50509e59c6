"""Hard constraints on the platform twist: speed, acceleration implied by drive saturation, MIWD drive limits.

Over the platform part ``t = [vx, vy, wz]`` of the decision (base frame), with the previous twist ``p``:

* twist speed: ``|wz| <= w_max`` and ``(vx, vy)`` inside the octagon inscribed in the circle of radius
  ``v_max`` (vertices on the base axes), i.e. ``n_k . (vx, vy) <= v_max cos(pi/8)`` for the face normals
  ``n_k = (cos(pi/8 + k pi/4), sin(pi/8 + k pi/4))``, k = 0..7 -- an inner polygon, so the norm limit holds.
* acceleration implied by drive saturation: when a platform channel model is given, the channel
  ``x'' + b x' = C u`` with ``|u| <= u_sat``
  (params.PLATFORM_IDENTIFIED, Section 5.1) can accelerate a component moving at ``p_j`` by
  ``C u_sat - b p_j`` at most and decelerate it by ``C u_sat + b p_j``; with the planning limit ``a_plan``:

      p_j + dt max(-a_plan, -C u_sat - b p_j) <= t_j <= p_j + dt min(a_plan, C u_sat - b p_j)   (j = x, y)
      |wz - p_wz| <= alpha_max dt

* MIWD drives: wheel i at steer axis (x_i, y_i) moves at ``w_i = M_i t`` with ``M_i = [[1, 0, -y_i], [0, 1, x_i]]``
  (SPEC section 5). Its speed and acceleration stay inside inner octagons of radius ``s_max`` and ``a_drive dt``:

      n_k . M_i t <= s_max cos(pi/8),    n_k . M_i (t - p) <= a_drive dt cos(pi/8).

The general rows are ``G t <= h`` with a constant ``G`` (so a persistent solver keeps its matrix) and ``h``
updated from ``p`` each tick. Braking (scaling ``p`` toward 0) always satisfies them, so they are recursively
feasible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError

_ANGLES = math.pi / 8.0 + np.arange(8) * (math.pi / 4.0)
#: (8, 2) outward face normals of the inner octagon
OCTAGON = np.stack((np.cos(_ANGLES), np.sin(_ANGLES)), axis=1)
COS8 = math.cos(math.pi / 8.0)


@dataclass(frozen=True)
class PlatformLimits:
    """Platform and MIWD drive limits (SI). ``wheel_xy`` (n, 2): MIWD steer-axis positions in base_link (m)."""

    wheel_xy: np.ndarray
    speed_mps: float
    yaw_rate_rps: float
    accel_mps2: float
    yaw_accel_rps2: float
    drive_speed_mps: float
    drive_accel_mps2: float
    #: drive saturation: C u_sat (m/s^2) and damping b (1/s) of a platform channel model; inf / 0 = not used
    saturation_accel_mps2: float = math.inf
    damping_per_s: float = 0.0

    def __post_init__(self):
        xy = np.asarray(self.wheel_xy, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(xy)):
            raise InputError("platform limits: wheel positions must be finite")
        object.__setattr__(self, "wheel_xy", xy)
        for name in (
            "speed_mps",
            "yaw_rate_rps",
            "accel_mps2",
            "yaw_accel_rps2",
            "drive_speed_mps",
            "drive_accel_mps2",
        ):
            val = float(getattr(self, name))
            if not (math.isfinite(val) and val > 0.0):
                raise InputError(f"platform limits: {name} must be finite and > 0, got {val}")
        if not self.saturation_accel_mps2 > 0.0:
            raise InputError("platform limits: saturation_accel_mps2 must be > 0 (inf: unused)")
        if not (math.isfinite(self.damping_per_s) and self.damping_per_s >= 0.0):
            raise InputError("platform limits: damping_per_s must be finite and >= 0")
        if self.saturation_accel_mps2 <= self.damping_per_s * self.speed_mps:
            raise InputError(
                "platform limits conflict: drive saturation cannot hold the top speed "
                f"(C u_sat = {self.saturation_accel_mps2} <= b v_max = {self.damping_per_s * self.speed_mps})"
            )

    # -- geometry --------------------------------------------------------------------------------------
    def wheel_maps(self) -> np.ndarray:
        """(n, 2, 3): M_i, the velocity of wheel i's steer axis (base frame) per unit twist."""
        n = len(self.wheel_xy)
        m = np.zeros((n, 2, 3))
        m[:, 0, 0] = 1.0
        m[:, 1, 1] = 1.0
        m[:, 0, 2] = -self.wheel_xy[:, 1]
        m[:, 1, 2] = self.wheel_xy[:, 0]
        return m

    def rows(self) -> np.ndarray:
        """Constant G (8 + 16 n, 3): platform speed octagon, wheel speed octagons, wheel acceleration octagons."""
        wheels = np.einsum("kj,ijc->ikc", OCTAGON, self.wheel_maps()).reshape(-1, 3)
        speed = np.zeros((8, 3))
        speed[:, :2] = OCTAGON
        return np.vstack((speed, wheels, wheels))

    def rhs(self, prev_twist, g_rows: np.ndarray, dt: float, out: np.ndarray | None = None) -> np.ndarray:
        """h for ``G t <= h`` given the previous twist p (3,): speeds constant, accelerations shifted by G p."""
        n = len(self.wheel_xy)
        h = np.empty(8 + 16 * n) if out is None else out
        h[:8] = self.speed_mps * COS8
        h[8 : 8 + 8 * n] = self.drive_speed_mps * COS8
        h[8 + 8 * n :] = g_rows[8 + 8 * n :] @ prev_twist + self.drive_accel_mps2 * dt * COS8
        return h

    def box(self, prev_twist, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) bounds (..., 3) on [vx, vy, wz]: speed and drive-saturation acceleration (see module doc)."""
        p = np.asarray(prev_twist)
        sat, b = self.saturation_accel_mps2, self.damping_per_s
        lin = p[..., :2]
        up = lin + dt * np.minimum(self.accel_mps2, sat - b * lin)
        dn = lin + dt * np.maximum(-self.accel_mps2, -sat - b * lin)
        lo = np.empty(p.shape)
        hi = np.empty(p.shape)
        lo[..., :2] = np.maximum(dn, -self.speed_mps)
        hi[..., :2] = np.minimum(up, self.speed_mps)
        lo[..., 2] = np.maximum(p[..., 2] - self.yaw_accel_rps2 * dt, -self.yaw_rate_rps)
        hi[..., 2] = np.minimum(p[..., 2] + self.yaw_accel_rps2 * dt, self.yaw_rate_rps)
        return lo, hi

    def box_tick(self, prev_twist, dt: float) -> tuple[list, list]:
        """:meth:`box` for one state, on plain floats (the 1 kHz hot path; tested equal to :meth:`box`)."""
        sat, b, a, vmax = self.saturation_accel_mps2, self.damping_per_s, self.accel_mps2, self.speed_mps
        lo, hi = [], []
        for j in (0, 1):
            p = prev_twist[j]
            hi.append(min(p + dt * min(a, sat - b * p), vmax))
            lo.append(max(p + dt * max(-a, -sat - b * p), -vmax))
        p = prev_twist[2]
        step = self.yaw_accel_rps2 * dt
        hi.append(min(p + step, self.yaw_rate_rps))
        lo.append(max(p - step, -self.yaw_rate_rps))
        return lo, hi

    def clip_speed(self, twist) -> list:
        """The first three entries of ``twist`` clipped to the speed and yaw-rate limits (plain floats)."""
        v, w = self.speed_mps, self.yaw_rate_rps
        return [min(max(float(twist[0]), -v), v), min(max(float(twist[1]), -v), v), min(max(float(twist[2]), -w), w)]

    def scale_into_speed_limits(self, twist) -> np.ndarray:
        """``twist`` (3,) brought inside the speed limits it may exceed (a twist the wheels realised, never a QP
        command): ``(vx, vy)`` scaled to norm ``<= speed_mps``, ``wz`` clipped to ``+-yaw_rate_rps``, then the
        whole twist scaled so that every MIWD moves at ``|M_i t| <= drive_speed_mps``. Unchanged when inside."""
        t = np.array(twist, dtype=float)[:3]
        lin = math.hypot(t[0], t[1])
        if lin > self.speed_mps:
            t[:2] *= self.speed_mps / lin
        t[2] = min(max(t[2], -self.yaw_rate_rps), self.yaw_rate_rps)
        wheel = float(np.max(np.linalg.norm(self.wheel_maps() @ t, axis=1)))
        if wheel > self.drive_speed_mps:
            t *= self.drive_speed_mps / wheel
        return t

    def brake(self, prev_twist, dt: float) -> np.ndarray:
        """One tick of braking: ``(1 - s) p`` with the largest s <= 1 that keeps every acceleration limit.

        Scaling toward 0 only lowers speeds, so from a ``p`` inside the speed limits (see
        :meth:`scale_into_speed_limits`) the result is inside them too."""
        p = np.asarray(prev_twist, dtype=float)
        lin_rate = min(self.accel_mps2, self.saturation_accel_mps2)
        limits = [1.0]
        for val, rate in ((abs(p[0]), lin_rate), (abs(p[1]), lin_rate), (abs(p[2]), self.yaw_accel_rps2)):
            if val > 0.0:
                limits.append(rate * dt / val)
        wheel_speed = np.linalg.norm(self.wheel_maps() @ p, axis=1)
        for val in wheel_speed:
            if val > 0.0:
                limits.append(self.drive_accel_mps2 * dt * COS8 / val)
        return (1.0 - min(limits)) * p
