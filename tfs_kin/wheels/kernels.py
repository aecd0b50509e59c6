"""Compiled per-candidate evaluation of :class:`~tfs_kin.wheels.SteeringLimiter` (numba when available).

Why hand-written and compiled: the limiter evaluates several candidate twist directions every 1 kHz tick, each
a loop over the wheels on scalars (``atan2``, ``hypot``, interval intersections); as Python floats one
evaluation of a 4-wheel layout costs ~5 us, compiled ~0.1 us plus the call. ``TFS_KIN_NO_JIT=1`` (or no numba)
runs the same code as plain Python (same results, slower). The method is documented in docs/wheels.md.
"""

from __future__ import annotations

import math

import numpy as np

from .viability import N_CONSTS, _jit, _wrap, check_and_plan

__all__ = ["E_DT", "N_ECONSTS", "continuation", "eval_direction", "moving_core", "profile_rate", "rest_goals",
           "rest_profile", "search"]

# layout of the ``consts`` array of eval_direction
(E_DT, E_KRATE, E_KACC, E_HALF, E_TWOA, E_INVACCDT, E_WMAX, E_AMAX, E_VMAX, E_ZREL, E_DACC, E_YAW, E_VPLAT,
 E_ZSPEED) = range(14)
N_ECONSTS = 14


@_jit
def profile_rate(has_e, e, w0, dt, wmax, amax, ff):
    """Next steer rate (rad/s) of a free heading: time-optimal rate/acceleration-limited approach to the heading
    error ``e`` (rad; ``has_e`` False: just brake to rest) of a goal turning at ``ff`` rad/s. The rate is ``ff``
    plus the largest relative rate from which the error can still be braked,
    ``-a dt/2 + sqrt((a dt/2)^2 + 2 a |e - ff dt|)``, clipped to the rate limit and the acceleration band; the
    step that reaches the goal lands exactly (returns ``e / dt``)."""
    acc_dt = amax * dt
    lo = max(-wmax, w0 - acc_dt)
    hi = min(wmax, w0 + acc_dt)
    if not has_e:
        return min(max(0.0, lo), hi)
    half = 0.5 * acc_dt
    rel = e - ff * dt
    want = ff + math.copysign(-half + math.sqrt(half * half + 2.0 * amax * abs(rel)), rel)
    w1 = min(max(want, lo), hi)
    snap = e / dt
    if lo <= snap <= hi and (w1 - snap) * rel >= 0.0:
        return snap
    return w1


@_jit
def _half_turn_error(g, b):
    """``g - b`` reduced to [-pi/2, pi/2] (either branch of the goal heading)."""
    e = np.fmod(g - b, math.pi)
    if e > 0.5 * math.pi:
        e -= math.pi
    elif e < -0.5 * math.pi:
        e += math.pi
    return e


@_jit
def free_steps(b, w, goal, dt, wmax, amax, nb):
    """Heading steps (rad) of stopped wheels into ``nb``: the limited profile towards the goal heading (either
    branch; NaN = no goal: brake the steer rate)."""
    for i in range(b.shape[0]):
        g = goal[i]
        if math.isnan(g):
            nb[i] = profile_rate(False, 0.0, w[i], dt, wmax, amax, 0.0) * dt
        else:
            nb[i] = profile_rate(True, _half_turn_error(g, b[i]), w[i], dt, wmax, amax, 0.0) * dt


@_jit
def eval_direction(x, y, b_old, s_old, w_old, goal, vx, vy, wz, margin, tp, consts):
    """Commands for the twist *direction* (vx, vy, wz) of the origin, scaled for the drive limits.

    Headings depend only on the direction of a twist, speeds scale with its magnitude, so the candidate is
    realised as ``k (vx, vy, wz)`` with the scale ``k >= 0`` nearest to the one giving the target's peak wheel
    speed ``tp`` (NaN: k = 1 preferred) inside the intersection of every wheel's drive-speed and drive-
    acceleration intervals (and under the platform yaw-rate / speed caps). ``goal``: goal headings (NaN: none)
    for the free wheels and the braking envelope; ``margin``: fraction of the acceleration budgets kept back.

    Returns ``(g_rate, g_acc, g_env, g_drive, k, d_angles, speeds)``: normalised excesses (<= 0: the limit
    holds) of the steer rate, of the steer acceleration and of the braking envelope (both in units of
    ``max_steer_accel dt``) and of the drive limits (> 0 when no scale satisfies every wheel), the scale, the
    heading steps (rad) and the scaled signed speeds (m/s).
    """
    n = x.shape[0]
    dt = consts[E_DT]
    k_rate = consts[E_KRATE]
    k_acc = consts[E_KACC]
    half = consts[E_HALF]
    two_a = consts[E_TWOA]
    inv_acc_dt = consts[E_INVACCDT]
    wmax = consts[E_WMAX]
    amax = consts[E_AMAX]
    vmax = consts[E_VMAX]
    acc = consts[E_DACC]
    if margin != 0.0:
        k_acc /= 1.0 - margin
    top = 0.0
    for i in range(n):
        m = abs(vx - wz * y[i]) + abs(vy + wz * x[i])
        if m > top:
            top = m
    zero = consts[E_ZREL] * top
    g_rate = -math.inf
    g_soft = -math.inf
    g_env = -math.inf
    k_lo = 0.0
    k_hi = math.inf
    k_lo_m = 0.0
    k_hi_m = math.inf
    accm = acc * (1.0 - margin)
    peak = 0.0
    nb = np.empty(n)
    ns = np.empty(n)
    for i in range(n):
        ux = vx - wz * y[i]
        uy = vy + wz * x[i]
        r = math.hypot(ux, uy)
        b0 = b_old[i]
        w0 = w_old[i]
        g = goal[i]
        has_g = not math.isnan(g)
        if r <= zero:
            # a wheel at the ICR has a free heading: steer it towards the heading it will need (either branch),
            # or brake its steer rate, with the time-optimal limited profile
            e = _half_turn_error(g, b0) if has_g else 0.0
            d = profile_rate(has_g, e, w0, dt, wmax, amax, 0.0) * dt
            sig = 0.0 if r == 0.0 else ux * math.cos(b0 + d) + uy * math.sin(b0 + d)
        else:
            d = math.atan2(uy, ux) - b0
            if d > math.pi:
                d -= 2.0 * math.pi
            elif d <= -math.pi:
                d += 2.0 * math.pi
            if d > 0.5 * math.pi:
                d -= math.pi
                sig = -r
            elif d < -0.5 * math.pi:
                d += math.pi
                sig = -r
            else:
                sig = r
        e = abs(d) * k_rate
        if e > g_rate:
            g_rate = e
        e = abs(d - w0 * dt) * k_acc
        if e > g_soft:
            g_soft = e
        if has_g and d != 0.0:
            # braking envelope: after this step the wheel must still be able to stop on its goal heading
            rem = np.fmod(g - b0 - d, math.pi)
            if rem > 0.5 * math.pi:
                rem -= math.pi
            elif rem < -0.5 * math.pi:
                rem += math.pi
            if rem * d >= 0.0:
                e = (abs(d) / dt - half - math.sqrt(half * half + two_a * abs(rem))) * inv_acc_dt
                if e > g_env:
                    g_env = e
        so = s_old[i]
        if sig != 0.0:
            inv = 1.0 / sig
            if inv < 0.0:
                inv = -inv
                so = -so
                ns[i] = sig
                sig = -sig
            else:
                ns[i] = sig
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
            ns[i] = 0.0
            a_so = abs(so)
            if a_so <= acc:
                lo, hi = 0.0, math.inf
            else:
                lo, hi = math.inf, -math.inf
            if a_so <= accm:
                lo_m, hi_m = 0.0, math.inf
            else:
                lo_m, hi_m = math.inf, -math.inf
        if lo > k_lo:
            k_lo = lo
        if hi < k_hi:
            k_hi = hi
        if lo_m > k_lo_m:
            k_lo_m = lo_m
        if hi_m < k_hi_m:
            k_hi_m = hi_m
        nb[i] = d
    g_rate -= 1.0
    g_soft -= 1.0
    if margin != 0.0 and g_rate > -1.0:
        # steering: keep part of the drive budget for the speed-ratio drift of continuing next tick
        k_lo = k_lo_m
        k_hi = k_hi_m
        acc = accm
    want = 1.0
    if not math.isnan(tp) and peak > 0.0:
        want = tp / peak
    # the realised twist never exceeds the platform yaw-rate and speed limits (an upper bound on k)
    k_cap = math.inf
    m = abs(wz)
    if m > 0.0:
        k_cap = consts[E_YAW] / m
    m = math.hypot(vx, vy)
    if m * k_cap > consts[E_VPLAT]:
        k_cap = consts[E_VPLAT] / m
    if k_cap < k_hi:
        k_hi = k_cap
    if k_lo <= k_hi:
        if k_lo <= want <= k_hi:
            k = want
        elif k_lo > want:
            k = k_lo
        else:
            k = k_hi
        g_drive = -1.0
    else:
        k = 0.5 * (k_lo + k_hi) if (k_hi > -math.inf and k_lo < math.inf) else 0.0
        if peak > 0.0 and k * peak > vmax:
            k = vmax / peak
        if k > k_cap:
            k = k_cap
        if k < 0.0:
            k = 0.0
        g_drive = (k_lo - k_hi) * peak / (2.0 * acc) if peak > 0.0 else 1.0
        g_drive = min(max(g_drive, 1e-12), 1e12)
    if k * peak <= consts[E_ZSPEED] and k_lo <= 0.0:
        k = 0.0  # a twist this small is the standstill (every heading free, all speeds exactly 0)
    if k == 0.0:
        free_steps(b_old, w_old, goal, dt, wmax, amax, nb)
        gr = 0.0
        ga = 0.0
        for i in range(n):
            if abs(nb[i]) > gr:
                gr = abs(nb[i])
            v = abs(nb[i] - w_old[i] * dt)
            if v > ga:
                ga = v
            ns[i] = 0.0
        g_rate = gr * k_rate - 1.0
        g_soft = ga * k_acc - 1.0
        g_env = -math.inf
    elif k != 1.0:
        for i in range(n):
            ns[i] *= k
    return g_rate, g_soft, g_env, g_drive, k, nb, ns


@_jit
def continuation(x, y, b, s, w, goal, xi, dxi, tp, consts, envelope_slack):
    """Base direction of a tick: the previous twist step continued, ``xi + lambda dxi``, with the scale lambda that
    keeps every wheel's steer acceleration (and, where it can, its braking envelope).

    Each wheel allows the heading step ``[w dt - a dt^2, w dt + a dt^2]``; with the step of wheel i modelled as
    ``lambda * slope_i`` this is an interval of lambda, intersected over the wheels. The slopes are refined by
    secant steps on the exact headings (a few iterations) and the result is checked exactly.

    Returns ``(base (3,), g_rate, g_acc, g_env, g_drive, k, d_angles, speeds)`` (the evaluation of the base, see
    :func:`eval_direction`)."""
    n = x.shape[0]
    if dxi[0] == 0.0 and dxi[1] == 0.0 and dxi[2] == 0.0:
        gr, ga, ge, gd, k, nb, ns = eval_direction(x, y, b, s, w, goal, xi[0], xi[1], xi[2], 0.0, tp, consts)
        return xi.copy(), gr, ga, ge, gd, k, nb, ns
    c1 = xi + dxi
    gr, ga, ge, gd, k, nb, ns = eval_direction(x, y, b, s, w, goal, c1[0], c1[1], c1[2], 0.0, tp, consts)
    if gr <= 0.0 and ga <= 0.0 and gd <= 0.0 and ge <= envelope_slack:
        return c1, gr, ga, ge, gd, k, nb, ns  # plain continuation (the common case while tracking)
    dt = consts[E_DT]
    tol = consts[E_AMAX] * dt * dt
    half = consts[E_HALF]
    two_a = consts[E_TWOA]
    rate_dt = consts[E_WMAX] * dt
    band_lo = np.empty(n)
    band_hi = np.empty(n)
    for i in range(n):
        want = w[i] * dt
        x_lo = want - tol
        x_hi = want + tol  # heading steps allowed this tick
        g = goal[i]
        if not math.isnan(g):
            rem = _half_turn_error(g, b[i])
            # braking envelope, evaluated at the remaining angle after the nominal step; it yields to the
            # acceleration band (decelerate at the limit when it is too late)
            cap = (half + math.sqrt(half * half + two_a * max(abs(rem) - abs(want), 0.0))) * dt
            if rem > 0.0:
                x_hi = max(min(x_hi, cap), x_lo)
            elif rem < 0.0:
                x_lo = min(max(x_lo, -cap), x_hi)
        band_lo[i] = max(x_lo, -rate_dt)
        band_hi[i] = min(x_hi, rate_dt)
    lam = 1.0
    best = xi.copy()
    have_best = False
    bk0 = True
    bk1 = 0.0
    bk2 = 0.0
    b_gr, b_ga, b_ge, b_gd, b_k, b_nb, b_ns = gr, ga, ge, gd, k, nb, ns
    prev_lam = 0.0
    prev_nb = np.zeros(n)  # heading steps are 0 at lambda = 0 (no motion)
    for it in range(6):
        c = xi + lam * dxi
        if it > 0:
            gr, ga, ge, gd, k, nb, ns = eval_direction(x, y, b, s, w, goal, c[0], c[1], c[2], 0.0, tp, consts)
        k0 = max(gr, gd) > 0.0
        k1 = max(ga, 0.0)
        k2 = max(ge, 0.0)
        better = (not have_best) or (k0 < bk0) or (k0 == bk0 and (k1 < bk1 or (k1 == bk1 and k2 < bk2)))
        if better:
            have_best = True
            bk0, bk1, bk2 = k0, k1, k2
            best = c
            b_gr, b_ga, b_ge, b_gd, b_k, b_nb, b_ns = gr, ga, ge, gd, k, nb, ns
        if ((not k0) and k1 == 0.0 and k2 == 0.0) or lam == 0.0:
            break
        # secant model of each wheel's heading step through the last two evaluations
        lo = -math.inf
        hi = math.inf
        for i in range(n):
            slope = (nb[i] - prev_nb[i]) / (lam - prev_lam)
            if abs(slope) < 1e-15:
                continue
            off = nb[i] - slope * lam
            a1 = (band_lo[i] - off) / slope
            a2 = (band_hi[i] - off) / slope
            if a1 > a2:
                a1, a2 = a2, a1
            if a1 > lo:
                lo = a1
            if a2 < hi:
                hi = a2
        if lo <= hi:
            m = 0.5 * (lo + hi)
            wd = 0.45 * (hi - lo)
            new = min(max(1.0, m - wd), m + wd)
        elif lo < math.inf and hi > -math.inf:
            new = 0.5 * (lo + hi)
        else:
            break
        new = min(max(new, 0.0), 2.0)
        if new == lam:
            break
        prev_lam = lam
        prev_nb = nb
        lam = new
    return best, b_gr, b_ga, b_ge, b_gd, b_k, b_nb, b_ns


@_jit
def search(x, y, b, s, w, goal, p, t, b_acc, b_env, b_drive, margin, tp, consts, ev_p, nb_p, ns_p, warm, tol,
           iterations):
    """Largest s in [0, 1] such that the direction p + s (t - p) keeps the steer rate and the drive limits and the
    steer-acceleration / envelope excesses within the budgets (given that p does): Illinois false position on the
    worst normalised excess (warm-started at ``warm``, the previous tick's s), then the best feasible iterate.
    ``ev_p = (g_rate, g_acc, g_env, g_drive, k)`` with ``nb_p``, ``ns_p`` is the evaluation of p.

    Returns ``(twist (3,) realised (scaled), d_angles, speeds, s)``."""
    g_p = max(ev_p[0], ev_p[3] - b_drive, ev_p[1] - b_acc, ev_p[2] - b_env)
    k = ev_p[4]
    best = k * p
    best_b = nb_p
    best_s = ns_p
    dvec = t - p
    lo = 0.0
    g_lo = g_p
    hi = 1.0
    g_hi = math.nan
    if 0.0 < warm < 1.0:
        c = p + warm * dvec
        gr, ga, ge, gd, k, cb, cs = eval_direction(x, y, b, s, w, goal, c[0], c[1], c[2], margin, tp, consts)
        g = max(gr, gd - b_drive, ga - b_acc, ge - b_env)
        if g <= 0.0:
            lo, g_lo, best, best_b, best_s = warm, g, k * c, cb, cs
            if g > -tol:
                return best, best_b, best_s, lo  # a limit is used to within the tolerance: done
        else:
            hi, g_hi = warm, g
    if math.isnan(g_hi):
        gr, ga, ge, gd, k, nb, ns = eval_direction(x, y, b, s, w, goal, t[0], t[1], t[2], margin, tp, consts)
        g_t = max(gr, gd - b_drive, ga - b_acc, ge - b_env)
        if g_t <= 0.0:
            return k * t, nb, ns, 1.0
        g_hi = g_t
    side = 0
    for _ in range(iterations):
        if lo > 0.0 and (hi - lo < tol * hi or g_lo > -tol):
            break  # the largest step is known to this fraction, or a limit is used to within it
        # Illinois false position, kept away from the bracket ends
        sv = lo + (hi - lo) * (g_lo / (g_lo - g_hi)) if g_hi > g_lo else 0.5 * (lo + hi)
        sv = min(max(sv, lo + 0.02 * (hi - lo)), hi - 0.02 * (hi - lo))
        c = p + sv * dvec
        gr, ga, ge, gd, k, cb, cs = eval_direction(x, y, b, s, w, goal, c[0], c[1], c[2], margin, tp, consts)
        g = max(gr, gd - b_drive, ga - b_acc, ge - b_env)
        if g <= 0.0:
            lo, g_lo, best, best_b, best_s = sv, g, k * c, cb, cs
            if side == -1:
                g_hi *= 0.5
            side = -1
        else:
            hi, g_hi = sv, g
            if side == 1:
                g_lo *= 0.5
            side = 1
    return best, best_b, best_s, lo


@_jit
def _apply_and_check(x, y, b, s, w, new, nb, ns, p, vconsts, pb, pw, ps, pxi):
    """Headings of the candidate and the viability check (:func:`viability.check_and_plan`)."""
    n = x.shape[0]
    bc = np.empty(n)
    for i in range(n):
        v = b[i] + nb[i]
        if v > math.pi:
            v -= 2.0 * math.pi
        elif v <= -math.pi:
            v += 2.0 * math.pi
        bc[i] = v
    length = check_and_plan(x, y, b, w, s, new, bc, ns, p, vconsts, pb, pw, ps, pxi)
    return bc, length


@_jit
def moving_core(st, tv, stopping, env_budget, last_s, cst, plan, out1):
    """One tick of the moving limiter up to the viability check (see docs/wheels.md, steps 2-4):
    stop-to-re-steer decision, base direction (continuation, or the target itself when continuing cannot keep
    wheels that turn with their goals), largest step towards the target, and the exact check of the candidate
    with its braking continuation written to ``pb, pw, ps, pxi``.

    ``st`` (6, n): rows x, y (m), headings (rad), speeds (m/s), steer rates (rad/s), previous goal headings (rad,
    NaN: none); ``tv`` (15,): current twist, its last step, the target twist, the twist whose headings the
    wheels have when at rest, and the committed continuation's next twist; ``cst``: the eval_direction
    constants, the viability constants, and (envelope_slack, search_margin, search_tolerance, search_iterations,
    sin(flip_hysteresis)); ``plan`` (L, 3n + 3): the candidate continuation buffer (headings, steer rates,
    speeds, twist per tick); ``out1`` (6 n + 14,) receives the arrays below (``out`` rows, then ``vec``).

    Returns ``(code, stopping, tp, last_s, length)`` and writes the arrays into ``out`` (6, n) = goal headings
    (NaN: none), heading steps ``nb``, speeds ``ns``, headings ``bc``, and the base evaluation's steps and speeds,
    and ``vec`` (14,) = the tick's target ``t``, the candidate twist ``new``, the base twist and its evaluation
    (g_rate, g_acc, g_env, g_drive, k); arrays are not returned because boxing them costs ~1 us each.
    code 1 = candidate accepted (continuation of ``length`` ticks; the candidate's headings, speeds and steer
    rates are written into ``st``, and the tick's goals into its goal row), 2 = no candidate passed the check (the
    caller follows the committed continuation, or at rest keeps steering at rest). ``tv[12:15]`` is the twist of
    the committed continuation's next tick, the base of the second candidate."""
    n = st.shape[1]
    x = st[0]
    y = st[1]
    b = st[2]
    s = st[3]
    w = st[4]
    prev_goal = st[5]
    xi = tv[0:3]
    dxi = tv[3:6]
    target = tv[6:9]
    p_rest = tv[9:12]
    consts = cst[:N_ECONSTS]
    vconsts = cst[N_ECONSTS:N_ECONSTS + N_CONSTS]
    prm = cst[N_ECONSTS + N_CONSTS:]
    out = out1[:6 * n].reshape((6, n))
    vec = out1[6 * n:]
    pb = plan[:, :n]
    pw = plan[:, n:2 * n]
    ps = plan[:, 2 * n:3 * n]
    pxi = plan[:, 3 * n:]
    zero = consts[E_ZSPEED]
    sin_h = prm[4]
    best_cos = -math.inf
    have_cos = False
    goal = np.empty(n)
    peak = 0.0
    for i in range(n):
        ux = target[0] - target[2] * y[i]
        uy = target[1] + target[2] * x[i]
        r = math.hypot(ux, uy)
        if r > peak:
            peak = r
        if r <= zero:
            goal[i] = math.nan
            continue
        goal[i] = math.atan2(uy, ux)
        sv = s[i]
        if abs(sv) <= zero:
            continue
        c = (math.cos(b[i]) * ux + math.sin(b[i]) * uy) / r
        if sv < 0.0:
            c = -c
        if not have_cos or c > best_cos:
            best_cos = c
            have_cos = True
    t_zero = target[0] == 0.0 and target[1] == 0.0 and target[2] == 0.0
    if not have_cos:
        if not t_zero:
            stopping = False
    elif stopping:
        if best_cos > sin_h:
            stopping = False
    elif best_cos < -sin_h:
        stopping = True
    if stopping:
        t = np.zeros(3)
        tp = 0.0
        goals = np.full(n, math.nan)
    else:
        t = target.copy()
        tp = peak
        goals = goal
    tz = t[0] == 0.0 and t[1] == 0.0 and t[2] == 0.0
    base, gr, ga, ge, gd, k, nb, ns = continuation(x, y, b, s, w, goals, xi, dxi, tp, consts, prm[0])
    if (gr > 0.0 or gd > 0.0 or ga > 0.0) and not tz:
        # continuing (a pure change of scale after a drive-off) cannot keep wheels that turn with their goals:
        # the target itself may (its headings moved by the goal rates); the braking envelope then allows a
        # wheel to turn at its goal's rate
        tr, ta, te, td, tk, tnb, tns = eval_direction(x, y, b, s, w, goals, t[0], t[1], t[2], 0.0, tp, consts)
        if tr <= 0.0 and ta <= 0.0 and td <= 0.0 and tk > 0.0:
            ff = 0.0
            for i in range(n):
                g = goals[i]
                q = prev_goal[i]
                if not math.isnan(g) and not math.isnan(q):
                    d = _half_turn_error(g, q)
                    ff = max(ff, abs(d) / consts[E_DT])
            if te <= max(ff * consts[E_INVACCDT] - 1.0, 0.0) + prm[0]:
                base = t.copy()
                gr, ga, ge, gd, k, nb, ns = tr, ta, te, td, tk, tnb, tns
    ev5 = np.array([gr, ga, ge, gd, k])
    for i in range(n):
        out[0, i] = goals[i]
        out[4, i] = nb[i]
        out[5, i] = ns[i]
    for q in range(3):
        vec[q] = t[q]
        vec[6 + q] = base[q]
    for q in range(5):
        vec[9 + q] = ev5[q]
    moving = xi[0] != 0.0 or xi[1] != 0.0 or xi[2] != 0.0
    length = -1
    p_head = xi if moving else p_rest
    if not (gr > 0.0 or gd > 0.0 or ga > 0.0):
        b_acc = max(ga, 0.0)
        b_env = max(ge, env_budget, 0.0)
        b_drive = max(gd, 0.0)
        margin = prm[1] if (b_acc == 0.0 and b_env == 0.0 and b_drive == 0.0) else 0.0
        new, snb, sns, last_s = search(x, y, b, s, w, goals, base, t, b_acc, b_env, b_drive, margin, tp, consts,
                                       ev5, nb, ns, last_s, prm[2], int(prm[3]))
        bc, length = _apply_and_check(x, y, b, s, w, new, snb, sns, p_head, vconsts, pb, pw, ps, pxi)
    if length < 0 and moving:
        # continuing breaks a limit, or the candidate failed the viability check: search from the committed
        # continuation's next tick instead (``tv[12:15]``: it keeps every limit, and so does its direction with
        # the drive scale the evaluation chooses); the check decides again
        nxt = tv[12:15]
        fr, fa, fe, fd, fk, fnb, fns = eval_direction(x, y, b, s, w, goals, nxt[0], nxt[1], nxt[2], 0.0, tp,
                                                      consts)
        if fr <= 0.0 and fa <= 0.0 and fd <= 0.0 and fk > 0.0:
            b_env = max(fe, 0.0)
            margin = prm[1] if b_env == 0.0 else 0.0
            new, snb, sns, last_s = search(x, y, b, s, w, goals, nxt.copy(), t, 0.0, b_env, 0.0, margin, tp,
                                           consts, np.array([fr, fa, fe, fd, fk]), fnb, fns, last_s, prm[2],
                                           int(prm[3]))
            bc, length = _apply_and_check(x, y, b, s, w, new, snb, sns, p_head, vconsts, pb, pw, ps, pxi)
    for i in range(n):
        st[5, i] = goals[i]  # the goals of this tick become the previous ones
    if length < 0:
        return 2, stopping, tp, last_s, length
    inv_dt = 1.0 / consts[E_DT]
    for i in range(n):
        out[1, i] = snb[i]
        out[2, i] = sns[i]
        out[3, i] = bc[i]
        # accepted: the candidate is the new state (headings, speeds, steer rates)
        st[2, i] = bc[i]
        st[3, i] = sns[i]
        st[4, i] = snb[i] * inv_dt
    for q in range(3):
        vec[3 + q] = new[q]
    return 1, stopping, tp, last_s, length


@_jit
def rest_profile(st, goals, prev, has_prev, dt, wmax, amax):
    """Per-wheel steering at standstill, in place on the heading and rate rows of ``st``: the time-optimal
    rate/acceleration-limited profile to each goal heading (NaN: brake), with the goal's own rate as feed-forward
    when the previous tick had goals (``prev``) and it is below the rate limit (else the goal jumped)."""
    b = st[2]
    w = st[4]
    for i in range(st.shape[1]):
        g = goals[i]
        has_e = not math.isnan(g)
        e = _wrap(g - b[i]) if has_e else 0.0
        ff = 0.0
        if has_e and has_prev and not math.isnan(prev[i]):
            ff = _wrap(g - prev[i]) / dt
            if abs(ff) > wmax:
                ff = 0.0  # the goal jumped (new target or flip): no feed-forward
        w1 = profile_rate(has_e, e, w[i], dt, wmax, amax, ff)
        w[i] = w1
        if has_e and w1 == e / dt:
            b[i] = g
        else:
            b[i] = _wrap(b[i] + w1 * dt)


@_jit
def rest_goals(st, target, flip, hysteresis, zero, dt, wmax, amax, band, goals):
    """Goal headings at standstill into ``goals`` (NaN: none) with the coordinated flip (one branch for every
    wheel, switched only when the other is better by ``hysteresis``), and whether one tick can put every wheel
    on its goal within the rate limit and ``band`` (rad) of its acceleration band (then it may drive off).
    Returns ``(flip, aligned)``."""
    n = st.shape[1]
    x = st[0]
    y = st[1]
    b = st[2]
    w = st[4]
    moving_target = target[0] != 0.0 or target[1] != 0.0 or target[2] != 0.0
    if not moving_target:
        for i in range(n):
            goals[i] = math.nan
        return flip, False
    c0 = 0.0
    c1 = 0.0
    for i in range(n):
        ux = target[0] - target[2] * y[i]
        uy = target[1] + target[2] * x[i]
        if math.hypot(ux, uy) > zero:
            a = math.atan2(uy, ux)
            goals[i] = a
            c0 = max(c0, abs(_wrap(a - b[i])))
            c1 = max(c1, abs(_wrap(a + math.pi - b[i])))
        else:
            goals[i] = math.nan
    cur = 1 if flip else 0
    if cur == 0 and c1 < c0 - hysteresis:
        cur = 1
    elif cur == 1 and c0 < c1 - hysteresis:
        cur = 0
    aligned = True
    acc_dt = amax * dt
    rate_dt = wmax * dt
    for i in range(n):
        if math.isnan(goals[i]):
            if abs(w[i]) > acc_dt:
                aligned = False
            continue
        g = _wrap(goals[i] + cur * math.pi)
        goals[i] = g
        e = _wrap(g - b[i])
        if abs(e) > rate_dt or abs(e - w[i] * dt) > band:
            aligned = False
    return cur == 1, aligned
