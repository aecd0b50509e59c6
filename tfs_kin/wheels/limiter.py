"""Steering-limited execution of platform twists on steered wheels ("pseudo-omnidirectional" motion).

See docs/wheels.md for the method and its guarantees. In short, every tick the limiter picks the next
*realised* twist itself and derives all wheel commands from that one twist, so the commands are consistent with a
rigid body by construction. The twist is searched on short line segments in twist space (continue the previous
twist step, then head for the desired twist) for the largest step whose per-wheel steer-angle and drive-speed
changes are inside the rate and acceleration limits. Wheels are only re-steered freely at standstill.

The per-tick code works on plain floats (no array allocation on the hot path) because the whole-body tracker
and the follow study call it every 1 kHz tick.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..params import DEG, LIMITS
from ..validation import finite_scalar
from .icr import IcrSolver, WheelStates

_PI = math.pi
_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi
_INF = float("inf")
# continuation scales tried (nearest to 1 first) when continuing the previous twist step breaks a limit
_LAMBDAS = (0.97, 1.03, 0.9, 1.1, 0.75, 1.25, 0.5, 1.5, 0.25, 1.75, 0.0, 2.0)


def _profile(e, w0: float, dt: float, wmax: float, amax: float, ff: float = 0.0) -> float:
    """Next steer rate (rad/s) of a free heading: time-optimal rate/acceleration-limited approach to the heading
    error ``e`` (rad; ``None``: just brake to rest) of a goal that itself turns at ``ff`` rad/s. The rate is
    ``ff`` plus the largest relative rate from which the error can still be braked,
    ``-a dt/2 + sqrt((a dt/2)^2 + 2 a |e|)``, clipped to the rate limit and the acceleration band; the step
    that reaches the goal lands exactly (returns ``e / dt``)."""
    acc_dt = amax * dt
    lo, hi = max(-wmax, w0 - acc_dt), min(wmax, w0 + acc_dt)
    if e is None:
        return min(max(0.0, lo), hi)
    half = 0.5 * acc_dt
    # ``e`` is the error to the goal at the END of this tick, which already includes the goal's own motion
    # ``ff dt``: the gap to close relative to the moving goal is ``e - ff dt`` (using ``e`` here would run the
    # wheel one tick ahead of a turning goal, so it never lands on it)
    rel = e - ff * dt
    want = ff + math.copysign(-half + math.sqrt(half * half + 2.0 * amax * abs(rel)), rel)
    w1 = min(max(want, lo), hi)
    snap = e / dt
    if lo <= snap <= hi and (w1 - snap) * rel >= 0.0:
        return snap
    return w1


def _wrap(a: float) -> float:
    if a > _PI:
        a -= _TWO_PI
    elif a <= -_PI:
        a += _TWO_PI
    return a


class SteeringLimiter:
    """Turn desired platform twists into rate/acceleration-limited, rigid-body-consistent wheel commands.

    Args:
        solver: the :class:`IcrSolver` of the wheel layout.
        dt: tick length, s.
        max_steer_rate: rad/s (default ``params.LIMITS.steer_rate_rps``).
        max_steer_accel: rad/s^2 (default ``params.LIMITS.steer_accel_rps2``).
        max_drive_speed: m/s (default ``params.LIMITS.drive_speed_mps``).
        max_drive_accel: m/s^2 (default ``params.LIMITS.drive_accel_mps2``).
        flip_hysteresis: rad; the stop-to-re-steer decision and the coordinated flip choice switch only when the
            other option is better by this margin (default 10 degrees).
        angles: initial steer angles (rad), default all 0. The platform starts at rest.
        max_platform_speed: m/s, speed of the platform origin (base_link) (default
            ``params.LIMITS.platform_speed_mps``).
        max_yaw_rate: rad/s (default ``params.LIMITS.platform_yaw_rate_rps``).
        drive_off_angle: rad, opt-in (default 0 = off): see the attribute of the same name.
        search_iterations: maximum false-position iterations of the step search per tick.

    Attributes:
        fallback_ticks: number of ticks on which no candidate met every limit (see docs: can only happen when a
            desired twist reverses the steering of a wheel that turns fast at a low drive speed); the command
            of least normalised excess was used and ``last_excess`` holds that excess (fraction of the limit).
    """

    def __init__(
        self,
        solver: IcrSolver,
        dt: float = 0.001,
        max_steer_rate: float | None = None,
        max_steer_accel: float | None = None,
        max_drive_speed: float | None = None,
        max_drive_accel: float | None = None,
        *,
        flip_hysteresis: float = 10.0 * DEG,
        angles=None,
        search_iterations: int = 8,
        max_platform_speed: float | None = None,
        max_yaw_rate: float | None = None,
        drive_off_angle: float = 0.0,
    ):
        if not isinstance(solver, IcrSolver):
            raise InputError("SteeringLimiter: solver must be an IcrSolver")
        self.solver = solver
        self.n = solver.n
        self._xy = list(solver._xy)
        self.dt = finite_scalar(dt, "dt", positive=True)
        self.max_steer_rate = finite_scalar(
            LIMITS.steer_rate_rps if max_steer_rate is None else max_steer_rate, "max_steer_rate", positive=True
        )
        self.max_steer_accel = finite_scalar(
            LIMITS.steer_accel_rps2 if max_steer_accel is None else max_steer_accel, "max_steer_accel",
            positive=True,
        )
        self.max_drive_speed = finite_scalar(
            LIMITS.drive_speed_mps if max_drive_speed is None else max_drive_speed, "max_drive_speed",
            positive=True,
        )
        self.max_drive_accel = finite_scalar(
            LIMITS.drive_accel_mps2 if max_drive_accel is None else max_drive_accel, "max_drive_accel",
            positive=True,
        )
        self.max_platform_speed = finite_scalar(
            LIMITS.platform_speed_mps if max_platform_speed is None else max_platform_speed, "max_platform_speed",
            positive=True,
        )
        self.max_yaw_rate = finite_scalar(
            LIMITS.platform_yaw_rate_rps if max_yaw_rate is None else max_yaw_rate, "max_yaw_rate", positive=True
        )
        self.flip_hysteresis = finite_scalar(flip_hysteresis, "flip_hysteresis", nonnegative=True)
        if self.flip_hysteresis >= _HALF_PI:
            raise InputError("flip_hysteresis must be < pi/2")
        self._sin_h = math.sin(self.flip_hysteresis)
        if int(search_iterations) < 1:
            raise InputError("search_iterations must be >= 1")
        self.search_iterations = int(search_iterations)
        #: fraction of the steer- and drive-acceleration budgets left unused when heading for a new target, so
        #: that continuing this tick's motion next tick stays feasible (its curvature needs some slack)
        self.search_margin = 0.25
        #: relative precision of the step search (the step taken is at least 1 - this of the largest feasible)
        self.search_tolerance = 1e-2
        #: braking-envelope excess (units of max_steer_accel dt) tolerated when plainly continuing: the envelope
        #: is a look-ahead preference, not a limit
        self.envelope_slack = 0.05
        #: opt-in (0 = off): from standstill, roll off along the current headings (and steer on the move) when
        #: they meet at one ICR and every wheel's velocity along them is within this angle (rad) of the desired
        #: one. Off by default: it removes the start delay of a ramping request, but measured ~0.15 % conflict
        #: ticks on random command sequences (vs ~0.0002 % without); see docs/wheels.md
        self.drive_off_angle = finite_scalar(drive_off_angle, "drive_off_angle", nonnegative=True)
        if self.drive_off_angle >= _HALF_PI:
            raise InputError("drive_off_angle must be < pi/2")
        self._inv_dt = 1.0 / self.dt
        self._half_acc_dt = 0.5 * self.max_steer_accel * self.dt
        self._inv_acc_dt = 1.0 / (self.max_steer_accel * self.dt)
        self._k_rate = 1.0 / (self.max_steer_rate * self.dt)  # |d beta| * k_rate - 1 = rate excess
        self._k_acc = 1.0 / (self.max_steer_accel * self.dt * self.dt)
        self._k_speed = 1.0 / self.max_drive_speed
        self._k_dacc = 1.0 / (self.max_drive_accel * self.dt)
        scale = max(1.0, max(math.hypot(x, y) for x, y in self._xy))
        #: wheel speed (m/s) below which a wheel is treated as stopped (its heading is free)
        self.zero_speed = 1e-12 * self.max_drive_speed * scale
        #: ... or below this fraction of the fastest wheel of the same twist (the wheel is at the ICR)
        self.zero_rel = 1e-11
        self._consts = (
            self.dt, self._k_rate, self._k_acc, self._half_acc_dt, 2.0 * self.max_steer_accel, self._inv_acc_dt,
            self.max_steer_rate, self.max_steer_accel, self.max_drive_speed, self.zero_rel,
            self.max_drive_accel * self.dt,
        )
        self.reset(angles)

    # ------------------------------------------------------------------ state
    def reset(self, angles=None) -> None:
        """Back to rest with the given steer angles (rad, default 0) and zero steer rates."""
        if angles is None:
            b = [0.0] * self.n
        else:
            arr = np.asarray(angles, dtype=float).reshape(-1)
            if arr.shape != (self.n,) or not np.all(np.isfinite(arr)):
                raise InputError(f"angles: expected {self.n} finite values")
            b = [_wrap(float(a)) for a in arr]
        self._b = b
        self._s = [0.0] * self.n
        self._w = [0.0] * self.n
        self._xi = (0.0, 0.0, 0.0)
        self._dxi = (0.0, 0.0, 0.0)
        self._flip = False
        self._stopping = False
        self._goal = [None] * self.n
        self._target_peak = None
        self._rest_goals = None
        self._env_budget = 0.0
        self._last_s = 1.0
        self.fallback_ticks = 0
        self.last_excess = 0.0

    @property
    def states(self) -> WheelStates:
        """Current wheel commands (angles rad, signed speeds m/s, steer rates rad/s)."""
        return WheelStates(np.array(self._b), np.array(self._s), None, np.array(self._w))

    @property
    def twist(self) -> np.ndarray:
        """Twist (vx, vy, wz) of the platform origin realised by the current commands."""
        return np.array(self._xi)

    @property
    def stopping(self) -> bool:
        """True while the limiter brakes to a standstill to re-steer (every wheel needed > 90 degrees)."""
        return self._stopping

    # ------------------------------------------------------------------ evaluation of one candidate twist
    def _eval(self, vx: float, vy: float, wz: float, margin: float = 0.0):
        """Commands for the twist *direction* (vx, vy, wz) of the origin, scaled for the drive limits.

        Headings depend only on the direction of a twist, speeds scale with its magnitude, so the candidate is
        realised as ``k (vx, vy, wz)`` with the scale ``k >= 0`` nearest to the target's (the one giving the
        target's peak wheel speed) that keeps every wheel's drive speed and drive acceleration (an interval
        intersection).

        Returns ``(g_rate, g_acc, g_env, g_drive, k, d_angles, speeds)``: normalised excesses (<= 0: the limit
        holds) of the steer rate, of the steer acceleration and of the braking envelope (both in units of
        ``max_steer_accel dt``) and of the drive limits (> 0 when no scale satisfies every wheel), the scale, the
        heading steps (rad) and the
        scaled signed speeds (m/s).
        """
        b_old, s_old, w_old, goal = self._b, self._s, self._w, self._goal
        dt, k_rate, k_acc, half, two_a, inv_acc_dt, wmax, amax, vmax, zero_rel, acc = self._consts
        if margin:
            k_acc /= 1.0 - margin
        xy = self._xy
        us = []
        top = 0.0
        for x, y in xy:
            ux = vx - wz * y
            uy = vy + wz * x
            us.append((ux, uy))
            m = abs(ux) + abs(uy)
            if m > top:
                top = m
        zero = zero_rel * top
        g_rate = g_soft = g_env = -_INF
        k_lo, k_hi = 0.0, _INF
        k_lo_m, k_hi_m = 0.0, _INF
        accm = acc * (1.0 - margin)
        peak = 0.0
        nb = []
        ns = []
        i = 0
        for ux, uy in us:
            r = math.hypot(ux, uy)
            b0 = b_old[i]
            w0 = w_old[i]
            g = goal[i]
            if r <= zero:
                # a wheel at the ICR has a free heading: steer it towards the heading it will need (either
                # branch), or brake its steer rate, with the time-optimal limited profile
                if g is None:
                    e = None
                else:
                    e = math.fmod(g - b0, _PI)
                    if e > _HALF_PI:
                        e -= _PI
                    elif e < -_HALF_PI:
                        e += _PI
                d = _profile(e, w0, dt, wmax, amax) * dt
                sig = 0.0 if r == 0.0 else ux * math.cos(b0 + d) + uy * math.sin(b0 + d)
            else:
                d = math.atan2(uy, ux) - b0
                if d > _PI:
                    d -= _TWO_PI
                elif d <= -_PI:
                    d += _TWO_PI
                if d > _HALF_PI:
                    d -= _PI
                    sig = -r
                elif d < -_HALF_PI:
                    d += _PI
                    sig = -r
                else:
                    sig = r
            e = abs(d) * k_rate
            if e > g_rate:
                g_rate = e
            e = abs(d - w0 * dt) * k_acc
            if e > g_soft:
                g_soft = e
            if g is not None and d != 0.0:
                # braking envelope: after this step the wheel must still be able to stop on its goal heading
                rem = math.fmod(g - b0 - d, _PI)
                if rem > _HALF_PI:
                    rem -= _PI
                elif rem < -_HALF_PI:
                    rem += _PI
                if rem * d >= 0.0:
                    e = (abs(d) / dt - half - math.sqrt(half * half + two_a * abs(rem))) * inv_acc_dt
                    if e > g_env:
                        g_env = e
            # scales keeping |k sig - s_old| <= acc and |k sig| <= vmax (and with the reduced budget accm)
            so = s_old[i]
            if sig != 0.0:
                inv = 1.0 / sig
                if inv < 0.0:
                    inv = -inv
                    so = -so
                    sig = -sig
                    ns.append(-sig)
                else:
                    ns.append(sig)
                if sig > peak:
                    peak = sig
                c = vmax * inv
                lo = (so - acc) * inv
                hi = (so + acc) * inv
                if c < hi:
                    hi = c
                lo_m = (so - accm) * inv
                hi_m = (so + accm) * inv
                if c < hi_m:
                    hi_m = c
            else:
                ns.append(0.0)
                a_so = abs(so)
                lo, hi = (0.0, _INF) if a_so <= acc else (_INF, -_INF)
                lo_m, hi_m = (0.0, _INF) if a_so <= accm else (_INF, -_INF)
            if lo > k_lo:
                k_lo = lo
            if hi < k_hi:
                k_hi = hi
            if lo_m > k_lo_m:
                k_lo_m = lo_m
            if hi_m < k_hi_m:
                k_hi_m = hi_m
            nb.append(d)
            i += 1
        g_rate -= 1.0
        g_soft -= 1.0
        if margin and g_rate > -1.0:
            # steering: keep part of the drive budget for the speed-ratio drift of continuing next tick
            k_lo, k_hi, acc = k_lo_m, k_hi_m, accm
        tp = self._target_peak
        want = (tp / peak if peak > 0.0 else 1.0) if tp is not None else 1.0
        # the realised twist k (vx, vy, wz) never exceeds the platform yaw-rate and speed limits (an upper bound
        # on k, like the drive speed), so it cannot overshoot a request at those limits
        k_cap = _INF
        m = abs(wz)
        if m > 0.0:
            k_cap = self.max_yaw_rate / m
        m = math.hypot(vx, vy)
        if m * k_cap > self.max_platform_speed:
            k_cap = self.max_platform_speed / m
        if k_cap < k_hi:
            k_hi = k_cap
        if k_lo <= k_hi:
            k = want if k_lo <= want <= k_hi else (k_lo if k_lo > want else k_hi)
            g_drive = -1.0
        else:
            k = 0.5 * (k_lo + k_hi) if k_hi > -_INF and k_lo < _INF else 0.0
            if peak > 0.0 and k * peak > vmax:
                k = vmax / peak  # the drive speed is never exceeded, only the acceleration in a conflict
            if k > k_cap:
                k = k_cap  # ... nor a twist cap
            if k < 0.0:
                k = 0.0
            g_drive = (k_lo - k_hi) * peak / (2.0 * acc) if peak > 0.0 else 1.0
            g_drive = min(max(g_drive, 1e-12), 1e12)
        if k * peak <= self.zero_speed and k_lo <= 0.0:
            k = 0.0  # a twist this small is the standstill (every heading free, all speeds exactly 0)
        if k == 0.0:
            nb = self._free_steps(range(len(nb)))
            g_rate = max(abs(d) for d in nb) * k_rate - 1.0
            g_soft = max(abs(d - w_old[i] * dt) for i, d in enumerate(nb)) * k_acc - 1.0
            g_env = -_INF
            ns = [0.0] * len(nb)
        elif k != 1.0:
            ns = [k * v for v in ns]
        return g_rate, g_soft, g_env, g_drive, k, nb, ns

    def _resolve_conflict(self, base, ev):
        """Continuing breaks the steer rate or the steer acceleration, or no drive scale fits every wheel: a
        genuine conflict between the limits (the drive speeds cannot follow the steering, or the steering must
        stop faster than it can).
        Slowing the steering (lambda < 1 on the previous step) trades steer-acceleration excess for drive-
        acceleration excess; golden-section search on lambda in [0, 1] for the least of the larger one (lambda = 0
        is the hold, whose only excess is stopping the steer rates)."""
        xi, dxi = self._xi, self._dxi

        def cost(lam):
            if lam == 0.0:
                e = self._hold()
                return max(e[1], 0.0), xi, e
            c = (xi[0] + lam * dxi[0], xi[1] + lam * dxi[1], xi[2] + lam * dxi[2])
            e = self._eval(*c)
            if e[0] > 0.0:
                return _INF, c, e  # the steer rate is never exceeded
            return max(e[1], e[3], 0.0), c, e

        best = min((cost(0.0), cost(1.0) if ev[0] <= 0.0 else (_INF, base, ev)), key=lambda r: r[0])
        if best[0] > 0.0 and max(abs(v) for v in self._s) <= self.max_drive_accel * self.dt:
            # so slow that one tick can stop every wheel: standstill frees every heading, so the steering can
            # go on (or brake) within its acceleration while the speeds go to 0
            zero = (0.0, 0.0, 0.0)
            e = self._eval(*zero)
            if e[4] == 0.0 and e[0] <= 0.0 and max(e[1], e[3], 0.0) < best[0]:
                best = (max(e[1], e[3], 0.0), zero, e)
        lo, hi = 0.0, 1.0
        phi = 0.5 * (math.sqrt(5.0) - 1.0)
        a, b = hi - phi * (hi - lo), lo + phi * (hi - lo)
        fa, fb = cost(a), cost(b)
        for _ in range(10):
            if fa[0] < fb[0]:
                hi, b, fb = b, a, fa
                a = hi - phi * (hi - lo)
                fa = cost(a)
            else:
                lo, a, fa = a, b, fb
                b = lo + phi * (hi - lo)
                fb = cost(b)
        for cand in (fa, fb):
            if cand[0] < best[0]:
                best = cand
        return best[1], best[2]

    def _free_steps(self, wheels):
        """Heading steps (rad) of free (stopped) wheels: the limited profile towards the goal heading (either
        branch), or braking the steer rate when there is no goal; 0 for the other wheels."""
        dt, wmax, amax = self.dt, self.max_steer_rate, self.max_steer_accel
        out = [0.0] * self.n
        for i in wheels:
            g = self._goal[i]
            e = None
            if g is not None:
                e = math.fmod(g - self._b[i], _PI)
                if e > _HALF_PI:
                    e -= _PI
                elif e < -_HALF_PI:
                    e += _PI
            out[i] = _profile(e, self._w[i], dt, wmax, amax) * dt
        return out

    def _hold(self):
        """The hold candidate: the current twist with the current commands unchanged (headings and speeds), so
        steer rate, drive speed and drive acceleration hold trivially; only stopping the steer rates can exceed
        the steer acceleration. Wheels standing still keep steering (their headings are free).
        Same return layout as :meth:`_eval`."""
        s = self._s
        top = max(abs(v) for v in s)
        nb = self._free_steps([i for i, v in enumerate(s) if abs(v) <= self.zero_rel * top])
        dt = self.dt
        ga = max(abs(nb[i] - self._w[i] * dt) for i in range(self.n)) * self._k_acc - 1.0
        return -1.0, ga, -_INF, -1.0, 1.0, nb, list(s)

    def _search(self, p, t, budget, p_eval=None):
        """Largest s in [0, 1] such that the direction p + s (t - p) keeps the steer rate and the drive limits and
        steer-acceleration / envelope excesses within ``budget`` (given that p does): false position on the
        excess, then the best feasible iterate. Returns the realised twist (scaled), heading steps and speeds."""
        b_acc, b_env, b_drive = budget
        margin = self.search_margin if budget == (0.0, 0.0, 0.0) else 0.0

        def score(c):
            gr, ga, ge, gd, k, nb, ns = self._eval(c[0], c[1], c[2], margin)
            return max(gr, gd - b_drive, ga - b_acc, ge - b_env), k, nb, ns

        if p_eval is None:
            g_p, k, best_b, best_s = score(p)
        else:
            gr, ga, ge, gd, k, best_b, best_s = p_eval
            g_p = max(gr, gd - b_drive, ga - b_acc, ge - b_env)
        best = (k * p[0], k * p[1], k * p[2])
        dx, dy, dw = t[0] - p[0], t[1] - p[1], t[2] - p[2]
        tol = self.search_tolerance
        lo, g_lo, hi, g_hi = 0.0, g_p, 1.0, None
        warm = self._last_s  # a tracking tick usually allows about the same step as the previous one
        if 0.0 < warm < 1.0:
            c = (p[0] + warm * dx, p[1] + warm * dy, p[2] + warm * dw)
            g, k, cb, cs = score(c)
            if g <= 0.0:
                lo, g_lo, best, best_b, best_s = warm, g, (k * c[0], k * c[1], k * c[2]), cb, cs
                if g > -tol:
                    return best, best_b, best_s  # a limit is used to within the tolerance: done
            else:
                hi, g_hi = warm, g
        if g_hi is None:
            g_t, k, nb, ns = score(t)
            if g_t <= 0.0:
                self._last_s = 1.0
                return (k * t[0], k * t[1], k * t[2]), nb, ns
            g_hi = g_t
        side = 0
        for _ in range(self.search_iterations):
            if lo > 0.0 and (hi - lo < tol * hi or g_lo > -tol):
                break  # the largest step is known to this fraction, or a limit is used to within it
            # Illinois false position, kept away from the bracket ends
            s = lo + (hi - lo) * (g_lo / (g_lo - g_hi)) if g_hi > g_lo else 0.5 * (lo + hi)
            s = min(max(s, lo + 0.02 * (hi - lo)), hi - 0.02 * (hi - lo))
            c = (p[0] + s * dx, p[1] + s * dy, p[2] + s * dw)
            g, k, cb, cs = score(c)
            if g <= 0.0:
                lo, g_lo, best, best_b, best_s = s, g, (k * c[0], k * c[1], k * c[2]), cb, cs
                if side == -1:
                    g_hi *= 0.5
                side = -1
            else:
                hi, g_hi = s, g
                if side == 1:
                    g_lo *= 0.5
                side = 1
        self._last_s = lo
        return best, best_b, best_s

    def _continuation(self):
        """Base direction for this tick: the previous twist step continued, ``xi + lambda dxi``, with the scale
        lambda that keeps every wheel's steer acceleration (and, where it can, its braking envelope).

        Each wheel allows the heading step ``[w dt - a dt^2, w dt + a dt^2]``; with the step of wheel i modelled as
        ``lambda * slope_i`` this is an interval of lambda, intersected over the wheels. The slopes are refined
        by secant steps on the exact headings (a few iterations) and the result is checked exactly."""
        xi, dxi = self._xi, self._dxi
        if dxi == (0.0, 0.0, 0.0):
            return xi, self._eval(*xi)
        c1 = (xi[0] + dxi[0], xi[1] + dxi[1], xi[2] + dxi[2])
        ev1 = self._eval(*c1)
        if ev1[0] <= 0.0 and ev1[1] <= 0.0 and ev1[3] <= 0.0 and ev1[2] <= self.envelope_slack:
            return c1, ev1  # plain continuation (the common case while tracking)
        dt = self.dt
        tol = self.max_steer_accel * dt * dt
        half, two_a = self._half_acc_dt, 2.0 * self.max_steer_accel
        rate_dt = self.max_steer_rate * dt
        bands = []
        for i in range(self.n):
            want = self._w[i] * dt
            x_lo, x_hi = want - tol, want + tol  # heading steps allowed this tick
            g = self._goal[i]
            if g is not None:
                rem = math.fmod(g - self._b[i], _PI)
                if rem > _HALF_PI:
                    rem -= _PI
                elif rem < -_HALF_PI:
                    rem += _PI
                # braking envelope, evaluated at the remaining angle after the nominal step; it yields to the
                # acceleration band (decelerate at the limit when it is too late)
                cap = (half + math.sqrt(half * half + two_a * max(abs(rem) - abs(want), 0.0))) * dt
                if rem > 0.0:
                    x_hi = max(min(x_hi, cap), x_lo)
                elif rem < 0.0:
                    x_lo = min(max(x_lo, -cap), x_hi)
            bands.append((max(x_lo, -rate_dt), min(x_hi, rate_dt)))
        lam = 1.0
        best, best_key = xi, None
        prev_lam, prev_nb = 0.0, [0.0] * self.n  # heading steps are 0 at lambda = 0 (no motion)
        for it in range(6):
            c = (xi[0] + lam * dxi[0], xi[1] + lam * dxi[1], xi[2] + lam * dxi[2])
            ev = ev1 if it == 0 else self._eval(*c)
            gr, ga, ge, gd, _, nb, _ = ev
            key = (max(gr, gd) > 0.0, max(ga, 0.0), max(ge, 0.0))
            if best_key is None or key < best_key:
                best, best_key, best_ev = c, key, ev
            if key == (False, 0.0, 0.0) or lam == 0.0:
                break
            # secant model of each wheel's heading step through the last two evaluations
            lo, hi = -_INF, _INF
            for i, d in enumerate(nb):
                slope = (d - prev_nb[i]) / (lam - prev_lam)
                if abs(slope) < 1e-15:
                    continue
                x_lo, x_hi = bands[i]
                off = d - slope * lam
                a, b = (x_lo - off) / slope, (x_hi - off) / slope
                if a > b:
                    a, b = b, a
                if a > lo:
                    lo = a
                if b < hi:
                    hi = b
            if lo <= hi:
                m, w = 0.5 * (lo + hi), 0.45 * (hi - lo)
                new = min(max(1.0, m - w), m + w)
            elif lo < _INF and hi > -_INF:
                new = 0.5 * (lo + hi)
            else:
                break
            new = min(max(new, 0.0), 2.0)
            if new == lam:
                break
            prev_lam, prev_nb = lam, nb
            lam = new
        return best, best_ev

    # ------------------------------------------------------------------ tick
    def step(self, twist, about=None):
        """One tick towards the desired twist.

        Args:
            twist: desired ``(vx, vy, wz)`` (m/s, m/s, rad/s) of the point ``about`` (platform frame).
            about: (2,) point whose velocity is ``(vx, vy)``, m (default the origin).

        Returns:
            ``(states, achieved)``: :class:`WheelStates` for this tick (``angles`` rad in (-pi, pi], signed
            ``speeds`` m/s, ``steer_rates`` rad/s) and the twist ``(vx, vy, wz)`` of the same point ``about``
            that these commands realise exactly.
        """
        try:
            if len(twist) != 3 or (about is not None and len(about) != 2):
                raise ValueError
            vx, vy, wz = float(twist[0]), float(twist[1]), float(twist[2])
            if about is None:
                cx = cy = 0.0
            else:
                cx, cy = float(about[0]), float(about[1])
        except (TypeError, ValueError, IndexError, KeyError):
            raise InputError(f"twist/about: expected (vx, vy, wz) and (cx, cy), got {twist!r}, {about!r}") from None
        if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(wz) and math.isfinite(cx)
                and math.isfinite(cy)):
            raise InputError("twist/about: contains NaN or infinite values")
        # platform limits on the request: one scale keeps its ICR (yaw rate; speed of the origin)
        k = 1.0
        if abs(wz) > self.max_yaw_rate:
            k = self.max_yaw_rate / abs(wz)
        vo = math.hypot(vx + wz * cy, vy - wz * cx)
        if vo * k > self.max_platform_speed:
            k = self.max_platform_speed / vo
        if k < 1.0:
            vx, vy, wz = vx * k, vy * k, wz * k
        vx += wz * cy
        vy -= wz * cx
        # desaturate the target: one scale for all wheels keeps the ICR
        ud = []
        peak = 0.0
        for x, y in self._xy:
            ux, uy = vx - wz * y, vy + wz * x
            ud.append((ux, uy))
            r = math.hypot(ux, uy)
            if r > peak:
                peak = r
        if peak > self.max_drive_speed:
            k = self.max_drive_speed / peak
            vx, vy, wz = vx * k, vy * k, wz * k
            ud = [(a * k, b * k) for a, b in ud]
        target = (vx, vy, wz)
        xi = self._xi
        if xi[0] == 0.0 and xi[1] == 0.0 and xi[2] == 0.0:
            new = self._rest_step(target, ud)
        else:
            new = self._moving_step(target, ud)
        nx, ny, nw = new
        states = WheelStates(np.array(self._b), np.array(self._s), None, np.array(self._w))
        return states, np.array((nx - nw * cy, ny + nw * cx, nw))

    def _commit(self, xi, nb, ns):
        inv_dt, dt, k_acc = self._inv_dt, self.dt, self._k_acc
        b = self._b
        w = self._w
        excess = -_INF
        k_dacc = self._k_dacc
        s_old = self._s
        for i in range(self.n):
            d = nb[i]
            e = max(abs(d - w[i] * dt) * k_acc, abs(ns[i] - s_old[i]) * k_dacc) - 1.0
            if e > excess:
                excess = e
            w[i] = d * inv_dt
            b[i] = _wrap(b[i] + d)
        if excess > 1e-9:
            self.fallback_ticks += 1
            self.last_excess = excess
        self._s = list(ns)
        old = self._xi
        self._dxi = (xi[0] - old[0], xi[1] - old[1], xi[2] - old[2])
        self._xi = xi

    def _moving_step(self, target, ud):
        zero = self.zero_speed
        # stop-to-re-steer: every rolling wheel would have to turn its velocity by more than 90 degrees, i.e. the
        # cosine between its velocity direction and the desired one is below cos(90 + h) = -sin(h) for all
        sin_h = self._sin_h
        best_cos = None
        goals = []
        peak = 0.0
        b_cur, s_cur = self._b, self._s
        for i, (ux, uy) in enumerate(ud):
            r = math.hypot(ux, uy)
            if r > peak:
                peak = r
            if r <= zero:
                goals.append(None)
                continue
            goals.append(math.atan2(uy, ux))
            sv = s_cur[i]
            if abs(sv) <= zero:
                continue
            b = b_cur[i]
            c = (math.cos(b) * ux + math.sin(b) * uy) / r
            if sv < 0.0:
                c = -c
            if best_cos is None or c > best_cos:
                best_cos = c
        if best_cos is None:
            if target != (0.0, 0.0, 0.0):
                self._stopping = False
        elif self._stopping:
            if best_cos > sin_h:
                self._stopping = False
        elif best_cos < -sin_h:
            self._stopping = True
        prev_goals = self._goal
        if self._stopping:
            t = (0.0, 0.0, 0.0)
            self._target_peak = 0.0
            self._goal = [None] * self.n
        else:
            t = target
            self._target_peak = peak
            self._goal = goals
        base, ev = self._continuation()
        if (ev[0] > 0.0 or ev[3] > 0.0 or ev[1] > 0.0) and t != (0.0, 0.0, 0.0):
            # continuing (a pure change of scale after a drive-off) cannot keep wheels that turn with their
            # goals: the target itself may (its headings moved by the goal rates); the braking envelope then
            # allows a wheel to turn at its goal's rate
            et = self._eval(*t)
            if et[0] <= 0.0 and et[1] <= 0.0 and et[3] <= 0.0 and et[4] > 0.0:
                ff = 0.0
                for g, q in zip(goals, prev_goals, strict=True):
                    if g is not None and q is not None:
                        d = math.fmod(g - q, _PI)
                        if d > _HALF_PI:
                            d -= _PI
                        elif d < -_HALF_PI:
                            d += _PI
                        ff = max(ff, abs(d) * self._inv_dt)
                if et[2] <= max(ff * self._inv_acc_dt - 1.0, 0.0) + self.envelope_slack:
                    base, ev = t, et
        if ev[0] > 0.0 or ev[3] > 0.0 or ev[1] > 0.0:
            base, ev = self._resolve_conflict(base, ev)
        budget = (max(ev[1], 0.0), max(ev[2], self._env_budget, 0.0), max(ev[3], 0.0))
        # when no continuation keeps the steer acceleration (budget > 0) this is the least excess found, and the
        # search then makes as much progress as that excess allows; _commit counts it in fallback_ticks
        new, nb, ns = self._search(base, t, budget, ev)
        self._commit(new, nb, ns)
        if new == (0.0, 0.0, 0.0):
            self._stopping = False
        return new

    def _drive_off(self, target, ud, goals):
        """From standstill with the steer rates ~0: the twist direction ``d`` whose wheel velocities lie along the
        current headings (the null space of the n x 3 matrix of rows ``(-sin b_i, cos b_i, x_i cos b_i +
        y_i sin b_i)``, i.e. every wheel's velocity has no component across its heading), if there is one (rank
        < 3) and every wheel's velocity along it is within ``drive_off_angle`` of the wheel's desired velocity.
        Then a first step from ``d`` towards the target is searched as in motion; ``None`` when there is no such
        direction (the wheels steer at rest first)."""
        b = self._b
        rows = np.array([(-math.sin(a), math.cos(a), x * math.cos(a) + y * math.sin(a))
                         for a, (x, y) in zip(b, self._xy, strict=True)])
        _, sv, vt = np.linalg.svd(rows)
        if self.n >= 3 and sv[2] > 1e-9 * sv[0]:
            return None  # the headings do not meet at one ICR: no rigid twist rolls every wheel along them
        d = vt[2]
        cos_min = math.cos(self.drive_off_angle)
        dot = 0.0
        pairs = []
        for (x, y), (tx, ty) in zip(self._xy, ud, strict=True):
            ux, uy = d[0] - d[2] * y, d[1] + d[2] * x
            pairs.append((ux, uy, tx, ty))
            dot += ux * tx + uy * ty
        sign = 1.0 if dot >= 0.0 else -1.0
        # coordinated: every wheel must roll the way the chosen branch has it (all forwards, or all backwards
        # after a coordinated flip), so a later reversal or flip stays the same for all wheels
        way = -sign if self._flip else sign
        for (ux, uy, tx, ty), a in zip(pairs, b, strict=True):
            rt = math.hypot(tx, ty)
            if rt <= self.zero_speed:
                continue
            ru = math.hypot(ux, uy)
            if ru <= 1e-9 * rt or sign * (ux * tx + uy * ty) < cos_min * ru * rt:
                return None
            if way * (ux * math.cos(a) + uy * math.sin(a)) <= 0.0:
                return None
        p = (sign * float(d[0]), sign * float(d[1]), sign * float(d[2]))
        self._goal = goals
        self._target_peak = max(math.hypot(tx, ty) for _, _, tx, ty in pairs)
        self._dxi = (0.0, 0.0, 0.0)
        ev = self._eval(*p)
        if ev[0] > 0.0 or ev[1] > 0.0 or ev[3] > 0.0 or ev[4] == 0.0:
            return None
        new, nb, ns = self._search(p, target, (0.0, 0.0, 0.0), ev)
        if new == (0.0, 0.0, 0.0):
            return None
        self._rest_goals = None
        self._commit(new, nb, ns)
        return new

    def _rest_step(self, target, ud):
        """At standstill every heading is free (all speeds 0 = zero twist): steer each wheel independently to its
        target heading with a rate/acceleration-limited profile, then drive off along the target twist."""
        zero = self.zero_speed
        n = self.n
        b, w = self._b, self._w
        moving_target = target != (0.0, 0.0, 0.0)
        goals = [None] * n
        if moving_target:
            raw = [math.atan2(uy, ux) if math.hypot(ux, uy) > zero else None for ux, uy in ud]
            # coordinated flip: one branch (as computed, or all + pi) for every wheel, with hysteresis
            cost = [0.0, 0.0]
            for i, a in enumerate(raw):
                if a is None:
                    continue
                cost[0] = max(cost[0], abs(_wrap(a - b[i])))
                cost[1] = max(cost[1], abs(_wrap(a + _PI - b[i])))
            cur = 1 if self._flip else 0
            if cost[1 - cur] < cost[cur] - self.flip_hysteresis:
                cur = 1 - cur
            self._flip = bool(cur)
            goals = [None if a is None else _wrap(a + cur * _PI) for a in raw]
        acc_dt = self.max_steer_accel * self.dt
        acc_dt2 = acc_dt * self.dt
        rate_dt = self.max_steer_rate * self.dt
        if moving_target:
            # drive off when one tick can put every wheel on its goal within the steer limits: the first twist
            # is the target scaled to the largest drive-limited step (the headings do not change along it)
            aligned = True
            band = (1.0 - self.search_margin) * acc_dt2  # the step search keeps this margin while steering
            for i in range(n):
                if goals[i] is None:
                    if abs(w[i]) > acc_dt:
                        aligned = False
                    continue
                e = _wrap(goals[i] - b[i])
                if abs(e) > rate_dt or abs(e - w[i] * self.dt) > band:
                    aligned = False
            if aligned:
                saved = (list(b), list(w))
                self._goal = goals
                self._dxi = (0.0, 0.0, 0.0)
                # the wheels track goals that may turn: the braking envelope (stop on a fixed goal) is relaxed
                # for this first step by the excess of a wheel turning at its goal's rate (0 for fixed goals)
                ffmax = 0.0
                prev = self._rest_goals
                if prev is not None:
                    for g, q in zip(goals, prev, strict=True):
                        if g is not None and q is not None:
                            ffmax = max(ffmax, abs(_wrap(g - q)) / self.dt)
                self._env_budget = max(ffmax / (self.max_steer_accel * self.dt) - 1.0, 0.0)
                try:
                    new = self._moving_step(target, ud)
                finally:
                    self._env_budget = 0.0
                if new != (0.0, 0.0, 0.0):
                    self._rest_goals = None
                    return new
                # no drive-limited step was found after all: undo and keep steering at rest (the profiles keep
                # their goal-rate feed-forward, so they do not hunt)
                self._b, self._w = saved
                b, w = self._b, self._w
                self._stopping = False
                self._s = [0.0] * n
            if self.drive_off_angle > 0.0 and max(abs(v) for v in w) <= acc_dt:
                # the wheels are not steering: if their current headings already agree on a rigid twist that
                # heads the right way, roll off along it at once and steer on the move (no standstill wait)
                new = self._drive_off(target, ud, goals)
                if new is not None:
                    return new
        # per-wheel steering profile (speeds stay 0, so the platform twist stays exactly 0)
        dt = self.dt
        wmax, amax = self.max_steer_rate, self.max_steer_accel
        prev = self._rest_goals
        for i in range(n):
            e = None if goals[i] is None else _wrap(goals[i] - b[i])
            ff = 0.0
            if e is not None and prev is not None and prev[i] is not None:
                ff = _wrap(goals[i] - prev[i]) / dt
                if abs(ff) > wmax:
                    ff = 0.0  # the goal jumped (new target or flip): no feed-forward
            w1 = _profile(e, w[i], dt, wmax, amax, ff)
            w[i] = w1
            b[i] = goals[i] if (e is not None and w1 == e / dt) else _wrap(b[i] + w1 * dt)
        self._rest_goals = goals
        self._s = [0.0] * n
        self._dxi = (0.0, 0.0, 0.0)
        return self._xi
