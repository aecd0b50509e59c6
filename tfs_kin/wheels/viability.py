"""Viability kernel of :class:`~tfs_kin.wheels.SteeringLimiter`: exact one-tick limit check of a candidate
command plus a verified braking continuation from it (compiled with numba when available).

Why hand-written and compiled: the check is a loop over ticks and wheels on scalars (one ``atan2`` / ``hypot``
per wheel and tick), which costs ~1 us per tick and wheel as Python floats but ~30 ns compiled; the limiter runs
it on every 1 kHz tick. With the environment variable ``TFS_KIN_NO_JIT=1`` (or without numba) the same code runs
as plain Python (same results, slower).

The braking continuation of a candidate state (twist ``c`` reached from the previous twist ``p``):

* direction line ``c + lambda delta`` with ``delta = c - p |c| / |p|`` (``p`` rescaled to the length of ``c``, so
  ``lambda = -1`` has the headings of ``p`` and the line continues the current steering smoothly); wheel ``i``
  sees the velocity ``u_i(lambda) = a_i + lambda b_i`` (eq 1 is linear in the twist), whose heading has the
  derivative ``d beta_i / d lambda = (u_i x b_i) / |u_i|^2``;
* the steering is braked by slowing ``lambda``: each tick the smallest ``Delta lambda >= 0`` whose (modelled,
  then exactly checked) heading steps lie in every wheel's acceleration band, moved ``1 - eta`` into the feasible
  interval as a margin for the curvature of ``beta_i(lambda)``;
* the twist of tick ``j`` is ``mu_j (c + lambda_j delta)``; ``mu_j`` is the smallest scale >= 0 inside every
  wheel's drive-speed and drive-acceleration interval and under the platform yaw-rate / speed caps (braking as
  hard as the drive allows);
* it is verified tick by tick with exactly the limiter's (and the tests') measures until either ``mu = 0`` (at
  rest every heading is free, so each wheel can brake its steering on its own, which is always feasible) or
  ``lambda`` has stopped with every heading step 0 (then scaling the speeds down uniformly with fixed headings
  is always feasible). The commands are stored, so the limiter later executes exactly what was checked.
"""

from __future__ import annotations

import math

import numpy as np

from ..ik.kernels import HAVE_NUMBA
from ..ik.kernels import _jit as _jit  # one numba set-up for the package (cache on disk, TFS_KIN_NO_JIT)

__all__ = ["HAVE_NUMBA", "C_DT", "N_CONSTS", "check_and_plan", "warm_up"]

# layout of the ``consts`` array
C_DT, C_WMAX, C_AMAX, C_VMAX, C_DACC, C_YAW, C_VPLAT, C_ZREL, C_ETA, C_LEN = range(10)
N_CONSTS = 10


@_jit
def _wrap(a):
    if a > math.pi:
        a -= 2.0 * math.pi
    elif a <= -math.pi:
        a += 2.0 * math.pi
    return a


@_jit
def check_and_plan(x, y, b0, w0, s0, c, bc, sc, p, consts, plan_b, plan_w, plan_s, plan_xi):
    """Check one candidate command and plan its braking continuation.

    Args:
        x, y: (n,) steer-axis positions, m.
        b0, w0, s0: (n,) current headings (rad), steer rates (rad/s) and signed speeds (m/s).
        c: (3,) candidate twist of the origin; bc, sc: (n,) its headings (rad, wrapped) and signed speeds (m/s).
        p: (3,) the twist whose headings the wheels have now (the previous twist; any direction when at rest).
        consts: (N_CONSTS,) dt, limits, zero-speed fraction, eta, length scale (see the C_* indices).
        plan_b, plan_w, plan_s, plan_xi: (L, n), (L, n), (L, n), (L, 3) output buffers of the continuation.

    Returns:
        ``-1`` when the candidate breaks a limit on its own tick or its continuation cannot be verified within
        ``L`` ticks; else the number of continuation ticks written (0: the candidate is at rest, or it has no
        steering to brake).
    """
    n = x.shape[0]
    dt = consts[C_DT]
    # the checks allow 1e-10 of each limit for rounding (the tests allow 1e-9); the plan itself brakes with the
    # exact limits
    tol = 1.0 + 1e-10
    rate_dt = consts[C_WMAX] * dt * tol
    acc_dt2 = consts[C_AMAX] * dt * dt * tol
    acc_dt = consts[C_AMAX] * dt
    vmax = consts[C_VMAX] * tol
    dacc = consts[C_DACC] * tol
    vmax_p = consts[C_VMAX]
    dacc_p = consts[C_DACC]
    yaw = consts[C_YAW]
    vplat = consts[C_VPLAT]
    zrel = consts[C_ZREL]
    eta = consts[C_ETA]
    ell = consts[C_LEN]
    # ---- the candidate's own tick (the tests' measures: wrapped differences at dt)
    dmax = 0.0
    bp = np.empty(n)
    wp = np.empty(n)
    sp = np.empty(n)
    for i in range(n):
        d = _wrap(bc[i] - b0[i])
        if abs(d) > rate_dt:
            return -1
        if abs(d - w0[i] * dt) > acc_dt2:
            return -1
        if abs(sc[i] - s0[i]) > dacc:
            return -1
        if abs(sc[i]) > vmax:
            return -1
        bp[i] = bc[i]
        wp[i] = d / dt
        sp[i] = sc[i]
        if abs(d) > dmax:
            dmax = abs(d)
    if c[0] == 0.0 and c[1] == 0.0 and c[2] == 0.0:
        for i in range(n):
            if sc[i] != 0.0:
                return -1
        return 0  # at rest: every heading is free
    if dmax == 0.0:
        return 0  # no steering: uniform speed scaling with fixed headings brakes within every limit
    # ---- direction line through c, continuing the step from p
    nc = math.sqrt(c[0] * c[0] + c[1] * c[1] + (ell * c[2]) ** 2)
    npp = math.sqrt(p[0] * p[0] + p[1] * p[1] + (ell * p[2]) ** 2)
    k = nc / npp if npp > 0.0 else 0.0
    e = np.empty(3)
    e[0] = c[0] - k * p[0]
    e[1] = c[1] - k * p[1]
    e[2] = c[2] - k * p[2]
    cap = plan_b.shape[0]
    lam = 0.0
    dl = 1.0
    d = np.empty(n)
    sig = np.empty(n)
    slope = np.empty(n)
    free = np.zeros(n, dtype=np.bool_)
    acc_p = consts[C_AMAX] * dt * dt  # planning uses the exact limits (the checks the rounding slack)
    rate_p = consts[C_WMAX] * dt
    for j in range(cap):
        if dl > 0.0:
            # linear model of each wheel's heading step, d_i ~ slope_i dl (the secant through the previous exact
            # step; on the first tick the analytic heading derivative), refined by secants through exact steps;
            # the smallest dl (hardest
            # braking) whose modelled steps lie in every wheel's band, moved a fraction 1 - eta into the
            # interval (curvature margin); checked exactly, refined at most twice
            trial = dl
            dl = -1.0
            if j == 0:
                _line_slopes(x, y, c, e, lam + 0.5 * trial, zrel, slope, free)
            else:
                for i in range(n):
                    slope[i] = d[i] / trial  # secant through the previous (exactly checked) step
            for _ in range(3):
                lo = 0.0
                hi = math.inf
                zero_ok = True
                for i in range(n):
                    if free[i]:
                        continue
                    b_lo = wp[i] * dt - acc_p
                    b_hi = wp[i] * dt + acc_p
                    if b_lo < -rate_p:
                        b_lo = -rate_p
                    if b_hi > rate_p:
                        b_hi = rate_p
                    if b_lo > 0.0 or b_hi < 0.0:
                        zero_ok = False
                    if slope[i] == 0.0:
                        continue
                    a1 = b_lo / slope[i]
                    a2 = b_hi / slope[i]
                    if a1 > a2:
                        a1, a2 = a2, a1
                    if a1 > lo:
                        lo = a1
                    if a2 < hi:
                        hi = a2
                if zero_ok:
                    dl = 0.0
                    break
                top_l = trial if trial > lo else lo
                if hi > top_l:
                    hi = top_l
                if lo > hi:
                    break
                cand = lo + (1.0 - eta) * (hi - lo)
                if cand <= 0.0:
                    break
                _line_steps(x, y, c, e, lam + cand, bp, wp, dt, acc_dt, zrel, d, sig, free)
                ok = True
                for i in range(n):
                    if abs(d[i]) > rate_dt or abs(d[i] - wp[i] * dt) > acc_dt2:
                        ok = False
                        break
                if ok:
                    dl = cand
                    break
                for i in range(n):
                    slope[i] = d[i] / cand
            if dl < 0.0:
                return -1
        if dl == 0.0:
            # the line has stopped: constrained headings stay exactly where they are, free ones brake
            _line_steps(x, y, c, e, lam, bp, wp, dt, acc_dt, zrel, d, sig, free)
            for i in range(n):
                if not free[i]:
                    d[i] = 0.0
                if abs(d[i] - wp[i] * dt) > acc_dt2:
                    return -1
        lam += dl
        tx = c[0] + lam * e[0]
        ty = c[1] + lam * e[1]
        tw = c[2] + lam * e[2]
        lo = 0.0
        hi = math.inf
        moving = False
        for i in range(n):
            if d[i] != 0.0:
                moving = True
            plan_b[j, i] = _wrap(bp[i] + d[i])
            plan_w[j, i] = d[i] / dt
            sg = sig[i]
            # scales keeping |mu sig - s_prev| <= dacc and |mu sig| <= vmax
            if sg != 0.0:
                inv = 1.0 / abs(sg)
                so = sp[i] if sg > 0.0 else -sp[i]
                a_lo = (so - dacc_p) * inv
                a_hi = (so + dacc_p) * inv
                v_hi = vmax_p * inv
                if v_hi < a_hi:
                    a_hi = v_hi
                if a_lo > lo:
                    lo = a_lo
                if a_hi < hi:
                    hi = a_hi
            elif abs(sp[i]) > dacc:
                return -1
        if abs(tw) > 0.0 and yaw / abs(tw) < hi:
            hi = yaw / abs(tw)
        vv = math.hypot(tx, ty)
        if vv > 0.0 and vplat / vv < hi:
            hi = vplat / vv
        mu = lo
        if mu > hi:
            return -1
        for i in range(n):
            sv = mu * sig[i]
            plan_s[j, i] = sv
            sp[i] = sv
            bp[i] = plan_b[j, i]
            wp[i] = plan_w[j, i]
        if mu == 0.0:
            plan_xi[j, 0] = 0.0
            plan_xi[j, 1] = 0.0
            plan_xi[j, 2] = 0.0
            return j + 1  # at rest
        plan_xi[j, 0] = mu * tx
        plan_xi[j, 1] = mu * ty
        plan_xi[j, 2] = mu * tw
        if not moving:
            return j + 1  # steering stopped: the speeds can be scaled down with fixed headings
    return -1


@_jit
def _zero_speed(x, y, tx, ty, tw, zrel):
    """The speed below which a wheel counts as at the ICR for the twist (tx, ty, tw): ``zrel`` times the largest
    wheel speed, measured in the 1-norm ``|tx - tw y_i| + |ty + tw x_i|`` (cheap, and only compared)."""
    top = 0.0
    for i in range(x.shape[0]):
        m = abs(tx - tw * y[i]) + abs(ty + tw * x[i])
        if m > top:
            top = m
    return zrel * top


@_jit
def _line_slopes(x, y, c, e, lam, zrel, slope, free):
    """Heading derivatives ``d beta_i / d lambda = (u_i x b_i) / |u_i|^2`` (rad per unit lambda) along the line
    ``c + lam e`` (``b_i`` = eq 1 applied to ``e``); wheels at the ICR are marked ``free``."""
    n = x.shape[0]
    tx = c[0] + lam * e[0]
    ty = c[1] + lam * e[1]
    tw = c[2] + lam * e[2]
    zero = _zero_speed(x, y, tx, ty, tw, zrel)
    for i in range(n):
        ux = tx - tw * y[i]
        uy = ty + tw * x[i]
        r2 = ux * ux + uy * uy
        if math.sqrt(r2) <= zero:
            free[i] = True
            slope[i] = 0.0
        else:
            free[i] = False
            bx = e[0] - e[2] * y[i]
            by = e[1] + e[2] * x[i]
            slope[i] = (ux * by - uy * bx) / r2


@_jit
def _line_steps(x, y, c, e, lam, bp, wp, dt, acc_dt, zrel, d, sig, free):
    """Heading steps ``d`` (rad, nearest branch) and unscaled signed speeds ``sig`` of the twist direction
    ``c + lam e`` from the headings ``bp``; a wheel at the ICR (speed <= zrel of the fastest) is ``free`` and
    brakes its steer rate ``wp`` at the acceleration limit instead."""
    n = x.shape[0]
    tx = c[0] + lam * e[0]
    ty = c[1] + lam * e[1]
    tw = c[2] + lam * e[2]
    zero = _zero_speed(x, y, tx, ty, tw, zrel)
    for i in range(n):
        ux = tx - tw * y[i]
        uy = ty + tw * x[i]
        r = math.hypot(ux, uy)
        if r <= zero:
            wn = 0.0
            if wn < wp[i] - acc_dt:
                wn = wp[i] - acc_dt
            elif wn > wp[i] + acc_dt:
                wn = wp[i] + acc_dt
            di = wn * dt
            h = bp[i] + di
            free[i] = True
            d[i] = di
            sig[i] = ux * math.cos(h) + uy * math.sin(h)
        else:
            free[i] = False
            di = _wrap(math.atan2(uy, ux) - bp[i])
            if di > 0.5 * math.pi:
                d[i] = di - math.pi
                sig[i] = -r
            elif di < -0.5 * math.pi:
                d[i] = di + math.pi
                sig[i] = -r
            else:
                d[i] = di
                sig[i] = r


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the kernel once, outside any timed loop, for the argument types
    the limiter uses (continuation buffer slices of one (L, 3n + 3) array)."""
    x = np.array([0.5, -0.5])
    z = np.zeros(2)
    c = np.array([0.1, 0.0, 0.0])
    consts = np.array([1e-3, 6.0, 20.0, 1.5, 1.5e-3, 1.0, 1.5, 1e-11, 0.8, 1.0])
    buf = np.zeros((4, 3 * 2 + 3))
    check_and_plan(x, z, z, z, z, c, z, np.full(2, 1e-3), c, consts, buf[:, :2], buf[:, 2:4], buf[:, 4:6],
                   buf[:, 6:])
