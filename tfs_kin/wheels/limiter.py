"""Steering-limited execution of platform twists on steered wheels ("pseudo-omnidirectional" motion).

See docs/wheels.md for the method and its guarantees. In short, every tick the limiter picks the next
*realised* twist itself and derives all wheel commands from that one twist, so the commands are consistent with a
rigid body by construction. The twist is searched on short line segments in twist space (continue the previous
twist step, then head for the desired twist) for the largest step whose per-wheel steer-angle and drive-speed
changes are inside the rate and acceleration limits. A candidate is accepted only when a braking continuation
from it (to standstill, or to steering at rest) is verified tick by tick (:mod:`.viability`); otherwise the
limiter takes the next tick of the continuation committed on an earlier tick, which is feasible by construction.
So every tick keeps every limit (viability by induction). Wheels are only re-steered freely at standstill.

The hot path (candidate evaluation, step search, viability check) is compiled with numba (:mod:`.kernels`,
:mod:`.viability`) because the whole-body tracker and the follow study call it every 1 kHz tick.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..params import DEG, LIMITS
from ..validation import finite_scalar
from . import kernels as _kern
from . import viability as _via
from .icr import IcrSolver, WheelStates

_PI = math.pi
_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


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
        plan_ticks: number of ticks on which the committed braking continuation was followed because no new
            candidate passed the viability check (these ticks keep every limit too).
        fallback_ticks: ticks on which some limit was exceeded: always 0 (kept for callers of the earlier
            limiter, which could not always keep the acceleration limits); ``last_excess`` is likewise 0.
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
        # the tuning constants below are copied into the compiled kernels' constant array here, at construction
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
        #: one. Off by default: it removes the start delay of a ramping request, but steering at very low speed
        #: right after the start is where the viability check most often rejects candidates; see docs/wheels.md
        self.drive_off_angle = finite_scalar(drive_off_angle, "drive_off_angle", nonnegative=True)
        if self.drive_off_angle >= _HALF_PI:
            raise InputError("drive_off_angle must be < pi/2")
        self._inv_dt = 1.0 / self.dt
        self._half_acc_dt = 0.5 * self.max_steer_accel * self.dt
        self._inv_acc_dt = 1.0 / (self.max_steer_accel * self.dt)
        self._k_rate = 1.0 / (self.max_steer_rate * self.dt)  # |d beta| * k_rate - 1 = rate excess
        self._k_acc = 1.0 / (self.max_steer_accel * self.dt * self.dt)
        scale = max(1.0, max(math.hypot(x, y) for x, y in self._xy))
        #: wheel speed (m/s) below which a wheel is treated as stopped (its heading is free)
        self.zero_speed = 1e-12 * self.max_drive_speed * scale
        #: ... or below this fraction of the fastest wheel of the same twist (the wheel is at the ICR)
        self.zero_rel = 1e-11
        #: fraction of each wheel's steer-acceleration budget the braking continuation uses to slow the steering
        #: (the rest absorbs the curvature of the headings along its direction line)
        self.brake_fraction = 0.8
        vc = np.zeros(_via.N_CONSTS)
        vc[_via.C_DT] = self.dt
        vc[_via.C_WMAX] = self.max_steer_rate
        vc[_via.C_AMAX] = self.max_steer_accel
        vc[_via.C_VMAX] = self.max_drive_speed
        vc[_via.C_DACC] = self.max_drive_accel * self.dt
        vc[_via.C_YAW] = self.max_yaw_rate
        vc[_via.C_VPLAT] = self.max_platform_speed
        vc[_via.C_ZREL] = self.zero_rel
        vc[_via.C_ETA] = self.brake_fraction
        vc[_via.C_LEN] = scale
        self._vconsts = vc
        ec = np.zeros(_kern.N_ECONSTS)
        ec[_kern.E_DT] = self.dt
        ec[_kern.E_KRATE] = self._k_rate
        ec[_kern.E_KACC] = self._k_acc
        ec[_kern.E_HALF] = self._half_acc_dt
        ec[_kern.E_TWOA] = 2.0 * self.max_steer_accel
        ec[_kern.E_INVACCDT] = self._inv_acc_dt
        ec[_kern.E_WMAX] = self.max_steer_rate
        ec[_kern.E_AMAX] = self.max_steer_accel
        ec[_kern.E_VMAX] = self.max_drive_speed
        ec[_kern.E_ZREL] = self.zero_rel
        ec[_kern.E_DACC] = self.max_drive_accel * self.dt
        ec[_kern.E_YAW] = self.max_yaw_rate
        ec[_kern.E_VPLAT] = self.max_platform_speed
        ec[_kern.E_ZSPEED] = self.zero_speed
        self._econsts = ec
        self._prm = np.array([self.envelope_slack, self.search_margin, self.search_tolerance,
                              float(self.search_iterations), self._sin_h])
        # every constant of the compiled tick in one array (fewer arguments: each costs ~0.1-0.2 us per call)
        self._cst = np.concatenate([ec, vc, self._prm])
        self._out = np.empty(6 * self.n + 14)
        # state matrix: rows x, y (steer axes, m), headings (rad), signed speeds (m/s), steer rates (rad/s), goal
        # headings (rad, NaN: none); the kernels read and the Python code indexes the same rows
        self._st = np.zeros((6, self.n))
        self._st[0] = solver.positions[:, 0]
        self._st[1] = solver.positions[:, 1]
        self._xs = self._st[0]
        self._ys = self._st[1]
        # braking at ~brake_fraction of the steer acceleration stops the fastest steering in ~w_max / (eta a dt)
        # ticks; a continuation longer than twice that is not accepted (conservative)
        cap = 2 * int(math.ceil(self.max_steer_rate / (self.brake_fraction * self.max_steer_accel * self.dt))) + 16
        # two continuation buffers (committed, candidate): per tick headings, steer rates, speeds (n each), twist
        self._plans = [np.empty((cap, 3 * self.n + 3)) for _ in range(2)]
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
        self._last_target = (0.0, 0.0, 0.0)
        self._plan = 0  # index of the committed braking continuation in self._plans
        self._plan_len = 0
        self._plan_j = 0
        self.fallback_ticks = 0
        self.plan_ticks = 0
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
        tp = self._target_peak
        g_rate, g_soft, g_env, g_drive, k, nb, ns = _kern.eval_direction(
            self._xs, self._ys, self._b_arr, self._s_arr, self._w_arr, self._goal_arr, vx, vy, wz, margin,
            math.nan if tp is None else tp, self._econsts)
        return g_rate, g_soft, g_env, g_drive, k, nb, ns

    def _row(k):  # noqa: N805 - property factory for the rows of the state matrix
        def get(self):
            return self._st[k]

        def put(self, value) -> None:
            self._st[k, :] = value

        return property(get, put)

    _b = _b_arr = _row(2)
    _s = _s_arr = _row(3)
    _w = _w_arr = _row(4)
    _goal_arr = _row(5)
    del _row

    @property
    def _goal(self):
        """Goal headings of the wheels (rad; None: no goal), stored as an array (NaN: None) for the kernels."""
        return [None if math.isnan(g) else float(g) for g in self._goal_arr]

    @_goal.setter
    def _goal(self, goals) -> None:
        self._goal_arr = [math.nan if g is None else g for g in goals]

    def _search(self, p, t, budget, p_eval=None):
        """Largest s in [0, 1] such that the direction p + s (t - p) keeps the steer rate and the drive limits and
        steer-acceleration / envelope excesses within ``budget`` (given that p does): false position on the
        excess, then the best feasible iterate (:func:`kernels.search`). Returns the realised twist (scaled),
        heading steps and speeds."""
        b_acc, b_env, b_drive = budget
        margin = self.search_margin if budget == (0.0, 0.0, 0.0) else 0.0
        if p_eval is None:
            p_eval = self._eval(p[0], p[1], p[2], margin)
        tp = self._target_peak
        best, nb, ns, self._last_s = _kern.search(
            self._xs, self._ys, self._b_arr, self._s_arr, self._w_arr, self._goal_arr,
            np.array(p, dtype=float), np.array(t, dtype=float), b_acc, b_env, b_drive, margin,
            math.nan if tp is None else tp, self._econsts, np.array(p_eval[:5], dtype=float),
            np.asarray(p_eval[5], dtype=float), np.asarray(p_eval[6], dtype=float),
            self._last_s, self.search_tolerance, self.search_iterations)
        return (float(best[0]), float(best[1]), float(best[2])), nb, ns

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
        peak = 0.0
        for x, y in self._xy:
            r = math.hypot(vx - wz * y, vy + wz * x)
            if r > peak:
                peak = r
        if peak > self.max_drive_speed:
            k = self.max_drive_speed / peak
            vx, vy, wz = vx * k, vy * k, wz * k
        target = (vx, vy, wz)
        xi = self._xi
        if xi[0] == 0.0 and xi[1] == 0.0 and xi[2] == 0.0:
            ud = [(vx - wz * y, vy + wz * x) for x, y in self._xy]
            new = self._rest_step(target, ud)
        else:
            new = self._moving_step(target, None)
        self._last_target = target
        nx, ny, nw = new
        blk = self._st[2:5].copy()  # the caller's copy of headings, speeds, steer rates
        return WheelStates(blk[0], blk[1], None, blk[2]), np.array((nx - nw * cy, ny + nw * cx, nw))

    def _commit(self, xi, nb, ns, p=None) -> bool:
        """Accept the candidate (twist ``xi``, heading steps ``nb``, speeds ``ns``) only if it keeps every limit on
        this tick and its braking continuation is verified (:func:`viability.check_and_plan`); that continuation
        becomes the committed fallback. ``p``: the twist whose headings the wheels have now (default the current
        twist; at rest the previous target). Returns False (state untouched) when the candidate is rejected."""
        b = self._b
        bc = np.array([_wrap(b[i] + nb[i]) for i in range(self.n)])
        if p is None:
            p = self._xi
        other = 1 - self._plan
        n = self.n
        buf = self._plans[other]
        length = _via.check_and_plan(self._xs, self._ys, self._b_arr, self._w_arr, self._s_arr, np.array(xi), bc,
                                     np.array(ns, dtype=float), np.array(p, dtype=float), self._vconsts,
                                     buf[:, :n], buf[:, n:2 * n], buf[:, 2 * n:3 * n], buf[:, 3 * n:])
        if length < 0:
            return False
        self._accept(xi, nb, bc, ns, length, other)
        return True

    def _accept(self, xi, nb, bc, ns, length, plan) -> None:
        """Make the checked candidate the current state and its continuation (in ``self._plans[plan]``, ``length``
        ticks) the committed fallback."""
        self._plan, self._plan_len, self._plan_j = plan, length, 0
        st = self._st
        st[4, :] = nb
        st[4, :] *= self._inv_dt
        st[2, :] = bc
        st[3, :] = ns
        old = self._xi
        self._dxi = (xi[0] - old[0], xi[1] - old[1], xi[2] - old[2])
        self._xi = xi

    def _plan_next(self):
        """Twist of the committed continuation's next tick (the current twist once it has run out), or None."""
        j = self._plan_j
        if j < self._plan_len:
            row = self._plans[self._plan][j]
            n3 = 3 * self.n
            return (float(row[n3]), float(row[n3 + 1]), float(row[n3 + 2]))
        return self._xi

    def _follow_plan(self):
        """The next tick of the committed braking continuation (verified when it was committed); past its end the
        steering has stopped and the speeds scale down uniformly with fixed headings."""
        self.plan_ticks += 1
        j = self._plan_j
        if j < self._plan_len:
            n = self.n
            row = self._plans[self._plan][j]
            self._b = row[:n]
            self._w = row[n:2 * n]
            self._s = row[2 * n:3 * n]
            xi = (float(row[3 * n]), float(row[3 * n + 1]), float(row[3 * n + 2]))
            self._plan_j = j + 1
        else:
            top = float(np.max(np.abs(self._s)))
            f = max(0.0, 1.0 - self.max_drive_accel * self.dt / top) if top > 0.0 else 0.0
            self._w = 0.0
            if f == 0.0:
                self._s = 0.0
                xi = (0.0, 0.0, 0.0)
            else:
                self._s = f * self._s
                xi = (f * self._xi[0], f * self._xi[1], f * self._xi[2])
        old = self._xi
        self._dxi = (xi[0] - old[0], xi[1] - old[1], xi[2] - old[2])
        self._xi = xi
        return xi

    def _moving_step(self, target, ud):
        """One tick in motion (or the first tick of a drive-off): :func:`kernels.moving_core` (stop-to-re-steer
        decision, base direction, step search, viability check, second candidate from the committed
        continuation); when no candidate passes, the next tick of the committed braking continuation is taken (at
        rest: nothing moves, the caller steers at rest)."""
        other = 1 - self._plan
        xi0 = self._xi
        rest = xi0 == (0.0, 0.0, 0.0)
        tv = np.array((*xi0, *self._dxi, *target, *self._last_target, *self._plan_next()))
        out = self._out
        code, stopping, tp, last_s, length = _kern.moving_core(
            self._st, tv, self._stopping, self._env_budget, self._last_s, self._cst, self._plans[other], out)
        self._stopping = bool(stopping)
        self._target_peak = tp
        self._last_s = last_s
        if code == 1:  # the kernel has written the new headings, speeds and steer rates into self._st
            n6 = 6 * self.n
            new = (float(out[n6 + 3]), float(out[n6 + 4]), float(out[n6 + 5]))
            self._plan, self._plan_len, self._plan_j = other, length, 0
            self._dxi = (new[0] - xi0[0], new[1] - xi0[1], new[2] - xi0[2])
            self._xi = new
        else:
            if rest:
                return self._xi  # at rest: the caller keeps steering at rest
            new = self._follow_plan()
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
        if not self._commit(new, nb, ns, p):
            return None
        self._rest_goals = None
        return new

    def _rest_step(self, target, ud):
        """At standstill every heading is free (all speeds 0 = zero twist): steer each wheel independently to its
        target heading with a rate/acceleration-limited profile (:func:`kernels.rest_profile`), then drive off
        along the target twist (a moving step, checked like every other)."""
        n = self.n
        dt = self.dt
        goals_arr = np.empty(n)
        band = (1.0 - self.search_margin) * self.max_steer_accel * dt * dt  # the step search keeps this margin
        flip, aligned = _kern.rest_goals(self._st, np.array(target), self._flip, self.flip_hysteresis,
                                         self.zero_speed, dt, self.max_steer_rate, self.max_steer_accel, band,
                                         goals_arr)
        self._flip = bool(flip)
        moving_target = target != (0.0, 0.0, 0.0)
        prev = self._rest_goals
        if aligned:
            # drive off when one tick can put every wheel on its goal within the steer limits: the first twist
            # is the target scaled to the largest drive-limited step (the headings do not change along it)
            saved = self._st[2:5].copy()
            self._goal_arr = goals_arr
            self._dxi = (0.0, 0.0, 0.0)
            # the wheels track goals that may turn: the braking envelope (stop on a fixed goal) is relaxed for
            # this first step by the excess of a wheel turning at its goal's rate (0 for fixed goals)
            ffmax = 0.0
            if prev is not None:
                for g, q in zip(goals_arr, prev, strict=True):
                    if not (math.isnan(g) or math.isnan(q)):
                        ffmax = max(ffmax, abs(_wrap(float(g - q))) / dt)
            self._env_budget = max(ffmax / (self.max_steer_accel * dt) - 1.0, 0.0)
            try:
                new = self._moving_step(target, ud)
            finally:
                self._env_budget = 0.0
            if new != (0.0, 0.0, 0.0):
                self._rest_goals = None
                return new
            # no drive-limited step was found after all: undo and keep steering at rest (the profiles keep their
            # goal-rate feed-forward, so they do not hunt)
            self._st[2:5] = saved
            self._stopping = False
            self._s = 0.0
        if moving_target and self.drive_off_angle > 0.0 and float(np.max(np.abs(self._w))) <= (
                self.max_steer_accel * dt):
            # the wheels are not steering: if their current headings already agree on a rigid twist that heads
            # the right way, roll off along it at once and steer on the move (no standstill wait)
            goals = [None if math.isnan(g) else float(g) for g in goals_arr]
            new = self._drive_off(target, ud, goals)
            if new is not None:
                return new
        # per-wheel steering profile (speeds stay 0, so the platform twist stays exactly 0)
        _kern.rest_profile(self._st, goals_arr, goals_arr if prev is None else prev, prev is not None, dt,
                           self.max_steer_rate, self.max_steer_accel)
        self._rest_goals = goals_arr
        self._s = 0.0
        self._dxi = (0.0, 0.0, 0.0)
        return self._xi
