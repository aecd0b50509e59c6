"""Closed-form SE(2) exponential / logarithm and twist discretisation.

The planar group is written out by hand instead of embedding it in Pinocchio's SE(3) (``pin.exp6``/``pin.log6``):
the closed form is six lines, runs on plain floats in well under a microsecond (the limiter and odometry call it
every 1 kHz tick) and has an exact series branch near zero rotation. The tests check it against ``pin.exp6`` and
``pin.log6``.

A twist ``(vx, vy, wz)`` held constant for a time ``t`` moves a body-frame pose by ``exp(t * twist)``:

    theta = wz t,   p = V(theta) (vx t, vy t),   V(theta) = [[s, -c], [c, s]],
    s = sin(theta)/theta,   c = (1 - cos(theta))/theta

(the arc of a circle of radius |v|/|wz|; for wz = 0 a straight line).
"""

from __future__ import annotations

import math

from ..errors import InputError
from ..validation import finite_array, finite_scalar

_SMALL = 1e-5  # |theta| below which the series of sin(t)/t and (1 - cos t)/t are used (error < 1e-21)


def _v_coeffs(theta: float) -> tuple[float, float]:
    """(sin(theta)/theta, (1 - cos(theta))/theta), with series near 0."""
    if abs(theta) < _SMALL:
        t2 = theta * theta
        return 1.0 - t2 / 6.0, theta / 2.0 - theta * t2 / 24.0
    h = math.sin(0.5 * theta)
    return math.sin(theta) / theta, 2.0 * h * h / theta  # 1 - cos = 2 sin^2(theta/2): no cancellation


def _finite3(a: float, b: float, c: float, name: str) -> None:
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise InputError(f"{name}: NaN or infinite value in ({a}, {b}, {c})")


def exp_se2(dx: float, dy: float, dtheta: float) -> tuple[float, float, float]:
    """SE(2) exponential of the integrated twist ``(vx t, vy t, wz t)``: the pose ``(x, y, theta)`` reached from
    the identity by moving with that constant body twist for time ``t`` (m, m, rad)."""
    _finite3(dx, dy, dtheta, "exp_se2")
    s, c = _v_coeffs(dtheta)
    return s * dx - c * dy, c * dx + s * dy, dtheta


def log_se2(x: float, y: float, theta: float) -> tuple[float, float, float]:
    """SE(2) logarithm: the integrated twist ``(vx t, vy t, wz t)`` whose exponential is the pose
    ``(x, y, theta)``; ``theta`` is taken in (-pi, pi]."""
    _finite3(x, y, theta, "log_se2")
    theta = math.atan2(math.sin(theta), math.cos(theta))
    s, c = _v_coeffs(theta)
    det = s * s + c * c  # det V(theta) > 0 for |theta| <= pi
    return (s * x + c * y) / det, (-c * x + s * y) / det, theta


def compose(pose: tuple[float, float, float], delta: tuple[float, float, float]) -> tuple[float, float, float]:
    """Pose composition ``pose * delta`` (delta expressed in the frame of ``pose``); theta wrapped to (-pi, pi]."""
    if len(pose) != 3 or len(delta) != 3:
        raise InputError(f"compose: poses are (x, y, theta), got lengths {len(pose)} and {len(delta)}")
    x, y, th = pose
    _finite3(x, y, th, "compose pose")
    _finite3(delta[0], delta[1], delta[2], "compose delta")
    ct, st = math.cos(th), math.sin(th)
    t = th + delta[2]
    return x + ct * delta[0] - st * delta[1], y + st * delta[0] + ct * delta[1], math.atan2(math.sin(t), math.cos(t))


def discretize(twist, dt: float) -> tuple[float, float, float]:
    """Skew-compensated twist for one tick of length ``dt`` (s).

    A controller that wants the platform to be displaced by ``(vx dt, vy dt)`` and turned by ``wz dt`` over the
    tick (the displacement expressed in the frame at the start of the tick) must not hold ``(vx, vy, wz)``: a
    constant twist moves along an arc and would end off to the side. The twist that ends exactly there is

        twist_d = log_SE2(T(vx dt, vy dt, wz dt)) / dt      (rad/s and m/s; wz is unchanged)

    Args:
        twist: ``(vx, vy, wz)`` in m/s, m/s, rad/s (platform frame).
        dt: tick length, s (> 0).

    Returns:
        ``(vx', vy', wz)``, whose SE(2) exponential over ``dt`` reaches ``(vx dt, vy dt, wz dt)``.
    """
    tw = finite_array(twist, "twist", (3,))
    dt = finite_scalar(dt, "dt", positive=True)
    if abs(tw[2] * dt) >= math.pi:
        raise InputError(f"discretize: rotation per tick |wz dt| = {abs(tw[2] * dt):.3g} rad must be < pi")
    lx, ly, lt = log_se2(float(tw[0]) * dt, float(tw[1]) * dt, float(tw[2]) * dt)
    return lx / dt, ly / dt, lt / dt
