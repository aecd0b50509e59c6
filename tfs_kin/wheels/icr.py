"""Instantaneous-centre-of-rotation (ICR) kinematics of a platform on steered + driven wheels (SPEC section 5).

A rigid planar twist ``(vx, vy, wz)`` of the point ``c`` (``about``) gives the steer axis at ``r_i`` the velocity

    u_i = (vx - wz (y_i - c_y),  vy + wz (x_i - c_x))                                   (1)

so the wheel must point along ``beta_i = atan2(u_iy, u_ix)`` and roll at ``|u_i|``. The ICR is
``c + (-vy, vx) / wz`` (at infinity for a pure translation, which the twist form needs no special case for).
Inverse kinematics (1) is exact; forward kinematics inverts the stacked linear map ``u = A xi`` (A is 2n x 3) in
the least-squares sense and reports the residual ``|A xi - u|`` (zero for consistent wheels, a slip indicator
otherwise).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..params import WHEEL
from ..validation import finite_array, finite_scalar

_TWO_PI = 2.0 * math.pi


#: sanity bound on twist components (m/s, rad/s): far beyond any platform, so larger values are unit errors
#: (and would overflow the wheel-velocity sums)
MAX_TWIST = 1.0e6


def wrap_angle(a):
    """Angle(s) wrapped to (-pi, pi] (rad); floats or arrays. NaN/inf raise InputError."""
    if isinstance(a, float):
        if not math.isfinite(a):
            raise InputError(f"angle must be finite, got {a}")
        w = math.fmod(a + math.pi, _TWO_PI)
        if w <= 0.0:
            w += _TWO_PI
        return w - math.pi
    arr = np.asarray(a, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError("angles must be finite")
    w = np.mod(arr + np.pi, _TWO_PI)
    w = np.where(w <= 0.0, w + _TWO_PI, w)
    return w - np.pi


class WheelStates:
    """Commands (or solutions) for every wheel: ``angles`` (rad, CCW from +x) and ``speeds`` (m/s, signed).

    ``held`` marks wheels whose heading was held because their speed is ~0 (see :meth:`IcrSolver.inverse`);
    ``steer_rates`` (rad/s) is filled in by :class:`~tfs_kin.wheels.SteeringLimiter`.
    """

    __slots__ = ("angles", "speeds", "held", "steer_rates")

    def __init__(self, angles, speeds, held=None, steer_rates=None):
        self.angles = angles
        self.speeds = speeds
        self.held = held
        self.steer_rates = steer_rates

    def __repr__(self) -> str:
        return f"WheelStates(angles={self.angles!r}, speeds={self.speeds!r})"


class IcrSolver:
    """Inverse / forward ICR kinematics for ``n >= 2`` steered wheels at fixed steer-axis positions.

    Args:
        positions: (n, 2) steer-axis positions (x, y) in the platform frame, m. At least two distinct wheels (one
            wheel cannot determine a planar twist; coincident wheels make the forward problem singular).
        wheel_radius_m: rolling radius for the drive angular rates (default ``params.WHEEL.radius_m``, 75 mm).
        steer_drive_coupling: MIWD gear coupling, drive-wheel rotation per steer rotation (rad/rad; default
            ``params.WHEEL.steer_drive_coupling``).
        hold_speed: heading-hold threshold, m/s: a wheel slower than this keeps its previous heading.
        release_speed: hysteresis, m/s: a held wheel is released only above this speed (>= hold_speed).
    """

    def __init__(
        self,
        positions,
        *,
        wheel_radius_m: float | None = None,
        steer_drive_coupling: float | None = None,
        hold_speed: float = 1.0e-4,
        release_speed: float = 2.0e-4,
    ):
        pos = finite_array(positions, "positions", (None, 2))
        n = pos.shape[0]
        if n < 2:
            raise InputError(f"positions: need at least 2 wheels to determine a planar twist, got {n}")
        diff = pos[:, None, :] - pos[None, :, :]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        np.fill_diagonal(dist, np.inf)
        if float(dist.min()) < 1e-6:
            i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
            raise InputError(f"positions: wheels {i} and {j} coincide ({pos[i].tolist()})")
        self.positions = pos.copy()
        self.positions.setflags(write=False)
        self.n = n
        self.wheel_radius_m = finite_scalar(
            WHEEL.radius_m if wheel_radius_m is None else wheel_radius_m, "wheel_radius_m", positive=True
        )
        self.steer_drive_coupling = finite_scalar(
            WHEEL.steer_drive_coupling if steer_drive_coupling is None else steer_drive_coupling,
            "steer_drive_coupling",
        )
        self.hold_speed = finite_scalar(hold_speed, "hold_speed", nonnegative=True)
        self.release_speed = finite_scalar(release_speed, "release_speed", nonnegative=True)
        if self.release_speed < self.hold_speed:
            raise InputError("release_speed must be >= hold_speed (hysteresis)")
        self._x = pos[:, 0].copy()
        self._y = pos[:, 1].copy()
        self._xy = [(float(a), float(b)) for a, b in pos]
        # stacked map u = A xi (rows 2i, 2i+1 for wheel i) and its pseudo-inverse for least squares
        a = np.zeros((2 * n, 3))
        a[0::2, 0] = 1.0
        a[0::2, 2] = -self._y
        a[1::2, 1] = 1.0
        a[1::2, 2] = self._x
        self._a = a
        self._a_pinv = np.linalg.pinv(a)
        self._a_pinv_t = self._a_pinv.T.copy()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_robot(cls, robot, **kwargs) -> IcrSolver:
        """Solver for a loaded TFS model: wheel positions from ``robot.miwd_positions()`` ((n, 2), m)."""
        try:
            pos = robot.miwd_positions()
        except AttributeError:
            raise InputError("from_robot: robot has no miwd_positions() (not a TFS model?)") from None
        return cls(pos, **kwargs)

    # ------------------------------------------------------------------ twist helpers
    @staticmethod
    def to_origin(twist, about=None):
        """Twist of the origin from the twist ``(vx, vy, wz)`` of the point ``about``:
        ``v_o = v_c + wz * (c_y, -c_x)``. Accepts (3,) or (N, 3)."""
        tw = finite_array(twist, "twist")
        if tw.shape[-1:] != (3,) or tw.ndim not in (1, 2):
            raise InputError(f"twist: expected shape (3,) or (N, 3), got {tw.shape}")
        if about is None:
            return tw
        c = finite_array(about, "about", (2,))
        out = tw.copy()
        out[..., 0] += tw[..., 2] * c[1]
        out[..., 1] -= tw[..., 2] * c[0]
        return out

    def velocities(self, twist, about=None) -> np.ndarray:
        """Steer-axis velocities ``u_i`` of eq (1), m/s: (n, 2) for a (3,) twist, (N, n, 2) for (N, 3)."""
        tw = self.to_origin(twist, about)
        vx, vy, wz = tw[..., 0:1], tw[..., 1:2], tw[..., 2:3]
        return np.stack((vx - wz * self._y, vy + wz * self._x), axis=-1)

    def icr(self, twist, about=None):
        """ICR (x, y) in the platform frame, m: ``c + (-vy, vx) / wz``; ``None`` for a pure translation
        (|wz| <= 1e-12 |v|) or a platform at rest. Only (3,) twists."""
        tw = self.to_origin(finite_array(twist, "twist", (3,)), about)
        vx, vy, wz = float(tw[0]), float(tw[1]), float(tw[2])
        if abs(wz) <= 1e-12 * math.hypot(vx, vy) or (vx == 0.0 and vy == 0.0 and wz == 0.0):
            return None
        return np.array([-vy / wz, vx / wz])

    # ------------------------------------------------------------------ inverse
    def inverse(self, twist, about=None, previous=None) -> WheelStates:
        """Wheel angles and speeds realising a twist (eq 1).

        Args:
            twist: ``(vx, vy, wz)`` (m/s, m/s, rad/s) of the point ``about``, or an (N, 3) array of twists.
            about: (2,) point of the platform frame whose velocity is ``(vx, vy)`` (default the origin), m.
            previous: previous :class:`WheelStates` (or (n,) angles) for heading hold: a wheel slower than
                ``hold_speed`` keeps its previous angle (0 when there is none), and stays held until it is faster
                than ``release_speed`` (hysteresis, needs a ``WheelStates`` with ``held``).

        Returns:
            :class:`WheelStates`: ``angles`` = atan2(u_y, u_x) in (-pi, pi], ``speeds`` = |u| >= 0, shape (n,) or
            (N, n). A held wheel reports the signed projection of ``u_i`` on its held heading (|speed| <
            ``release_speed``), so its velocity error is the tiny perpendicular component only.
        """
        prev_a, prev_h = self._previous(previous)
        if about is None and isinstance(twist, (tuple, list)) and len(twist) == 3:
            return self._inverse_one(twist, prev_a, prev_h)
        tw = self.to_origin(twist, about)
        if tw.ndim == 1:
            return self._inverse_one(tuple(float(v) for v in tw), prev_a, prev_h)
        if tw.size and np.max(np.abs(tw)) > MAX_TWIST:
            raise InputError(f"twists: a component is beyond {MAX_TWIST:g} m/s or rad/s (wrong units?)")
        vx, vy, wz = tw[:, 0:1], tw[:, 1:2], tw[:, 2:3]
        ux = vx - wz * self._y
        uy = vy + wz * self._x
        speeds = np.hypot(ux, uy)
        angles = np.arctan2(uy, ux)
        angles[angles == -np.pi] = np.pi
        if prev_h is None:
            held = speeds < self.hold_speed
        else:
            held = speeds < np.where(prev_h, self.release_speed, self.hold_speed)
        if np.any(held):
            pa = np.zeros(self.n) if prev_a is None else prev_a
            pa = np.broadcast_to(pa, angles.shape)
            proj = ux * np.cos(pa) + uy * np.sin(pa)
            angles = np.where(held, pa, angles)
            speeds = np.where(held, proj, speeds)
        return WheelStates(angles, speeds, held)

    def _previous(self, previous):
        if previous is None:
            return None, None
        if isinstance(previous, WheelStates):
            a = finite_array(previous.angles, "previous.angles", (self.n,))
            h = None if previous.held is None else np.asarray(previous.held, dtype=bool).reshape(self.n)
            return a, h
        return finite_array(previous, "previous", (self.n,)), None

    def _inverse_one(self, twist, prev_a, prev_h) -> WheelStates:
        try:
            vx, vy, wz = (float(v) for v in twist)
        except (TypeError, ValueError):
            raise InputError(f"twist: expected three numbers, got {twist!r}") from None
        if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(wz)):
            raise InputError("twist: contains NaN or infinite values")
        if abs(vx) > MAX_TWIST or abs(vy) > MAX_TWIST or abs(wz) > MAX_TWIST:
            raise InputError(f"twist {twist!r}: beyond {MAX_TWIST:g} m/s or rad/s (wrong units?)")
        n = self.n
        angles = np.empty(n)
        speeds = np.empty(n)
        held = np.zeros(n, dtype=bool)
        hold, release = self.hold_speed, self.release_speed
        for i, (x, y) in enumerate(self._xy):
            ux = vx - wz * y
            uy = vy + wz * x
            sp = math.hypot(ux, uy)
            thr = release if (prev_h is not None and prev_h[i]) else hold
            if sp < thr:
                a = 0.0 if prev_a is None else float(prev_a[i])
                angles[i] = a
                speeds[i] = ux * math.cos(a) + uy * math.sin(a)
                held[i] = True
            else:
                a = math.atan2(uy, ux)
                angles[i] = math.pi if a == -math.pi else a
                speeds[i] = sp
        return WheelStates(angles, speeds, held)

    # ------------------------------------------------------------------ forward
    def forward(self, angles, speeds):
        """Least-squares twist of the origin from wheel angles (rad) and signed speeds (m/s).

        Solves ``min |A xi - u|`` with ``u_i = speed_i (cos angle_i, sin angle_i)``: ``xi = A^+ u``.

        Returns:
            ``(twist, residual)``: twist (3,) ``(vx, vy, wz)`` of the origin and the residual norm
            ``|A xi - u|`` (m/s; 0 for wheels consistent with one rigid-body twist, > 0 means slip/scrub).
            For (N, n) inputs: (N, 3) and (N,).
        """
        a = finite_array(angles, "angles")
        s = finite_array(speeds, "speeds")
        if a.shape != s.shape or a.shape[-1:] != (self.n,) or a.ndim not in (1, 2):
            raise InputError(f"angles/speeds: expected matching shape (n,) or (N, n) with n={self.n}, "
                             f"got {a.shape} and {s.shape}")
        u = np.empty(a.shape + (2,))
        u[..., 0] = s * np.cos(a)
        u[..., 1] = s * np.sin(a)
        u = u.reshape(a.shape[:-1] + (2 * self.n,))
        xi = u @ self._a_pinv_t
        res = np.linalg.norm(xi @ self._a.T - u, axis=-1)
        if a.ndim == 1:
            return xi, float(res)
        return xi, res

    # ------------------------------------------------------------------ drive
    def drive_rates(self, speeds, steer_rates=0.0):
        """Drive-motor angular rates (rad/s) that roll the wheels at ``speeds`` (m/s) while steering at
        ``steer_rates`` (rad/s): ``phi_dot = speed / r - k * steer_rate`` (k = steer-drive coupling: steering by
        d beta with the motor at rest turns the wheel by k d beta)."""
        s = finite_array(speeds, "speeds")
        w = finite_array(steer_rates, "steer_rates")
        return s / self.wheel_radius_m - self.steer_drive_coupling * w

    def rolled_distances(self, drive_angle_deltas, steer_angle_deltas=0.0):
        """Distance rolled by each wheel (m) from drive-motor encoder increments (rad) and steer increments
        (rad): ``d = r (d phi + k d beta)`` (inverse of :meth:`drive_rates`)."""
        p = finite_array(drive_angle_deltas, "drive_angle_deltas")
        b = finite_array(steer_angle_deltas, "steer_angle_deltas")
        return self.wheel_radius_m * (p + self.steer_drive_coupling * b)
