"""Regression tests for the wheel-module defects of issue 3: construction warning, start delay under a ramping
request, achieved twist beyond the platform limits (tfs_kin.wheels)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.params import DEG, GEOMETRY, LIMITS
from tfs_kin.wheels import IcrSolver, SteeringLimiter

TWO = np.array(GEOMETRY.miwd_2_xy_m)
FOUR = np.array(GEOMETRY.miwd_4_xy_m)
REL = 1e-9


def _ramp(n_ticks, dt=0.001):
    """vx = 1.0 min(t, 1) m/s with small vy / wz variations (a follow controller's output ramping up)."""
    t = np.arange(1, n_ticks + 1) * dt
    return np.stack([np.minimum(t, 1.0), 0.05 * np.sin(2.0 * t), 0.1 * np.sin(1.5 * t)], axis=1)


def _run(lim, reqs):
    ang, spd, ach = [lim.states.angles], [lim.states.speeds], []
    for r in reqs:
        st, a = lim.step(tuple(float(v) for v in r))
        ang.append(st.angles)
        spd.append(st.speeds)
        ach.append(a)
    return np.array(ang), np.array(spd), np.array(ach)


def _check_limits(lim, sol, ang, spd):
    dt = lim.dt
    d = (np.diff(ang, axis=0) + np.pi) % (2 * np.pi) - np.pi
    rate = d / dt
    acc = np.diff(np.vstack([np.zeros((1, ang.shape[1])), rate]), axis=0) / dt
    assert np.abs(rate).max() <= lim.max_steer_rate * (1 + REL)
    assert np.abs(spd).max() <= lim.max_drive_speed * (1 + REL)
    assert np.abs(acc).max() <= lim.max_steer_accel * (1 + REL)
    assert np.abs(np.diff(spd, axis=0)).max() <= lim.max_drive_accel * dt * (1 + REL)
    assert lim.fallback_ticks == 0
    _, res = sol.forward(ang[1:], spd[1:])
    assert np.all(res <= 1e-9 * np.maximum(np.linalg.norm(spd[1:], axis=1), 1e-300))


def test_solver_construction_emits_no_warning():
    rng = np.random.default_rng(5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        IcrSolver(TWO)
        IcrSolver(FOUR)
        IcrSolver.from_robot(tk.load_tfs("4miwd"))
        for n in (2, 3, 7):
            IcrSolver(rng.uniform(-2.0, 2.0, (n, 2)))
        SteeringLimiter(IcrSolver(FOUR))
        with pytest.raises(tk.InputError, match="coincide"):
            IcrSolver([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])


@pytest.mark.parametrize("pos", [TWO, FOUR], ids=["2miwd", "4miwd"])
def test_ramp_from_rest_starts_after_the_steer_time_and_follows_with_bounded_delay(pos):
    """From rest with headings 0 the wheels need the first request's headings (~9.5 degrees): the platform must
    start within the time-optimal rate/acceleration-limited steer time 2 sqrt(theta / a) of that angle (plus the
    goal's own drift), and then follow the ramp with a bounded delay (counted in ticks). Before the fix it
    stalled ~1 s (2 wheels) or never moved (4 wheels)."""
    sol = IcrSolver(pos)
    lim = SteeringLimiter(sol, dt=0.001)
    reqs = _ramp(2500)
    ang, spd, ach = _run(lim, reqs)
    _check_limits(lim, sol, ang, spd)
    theta = np.abs(sol.inverse(reqs[0]).angles).max()
    steer_ticks = 2.0 * math.sqrt(theta / lim.max_steer_accel) / lim.dt
    first = int(np.argmax(np.any(ach != 0.0, axis=1)))
    assert first <= 1.1 * steer_ticks + 10, (first, steer_ticks)  # measured 183 (2 wheels), 193 (4 wheels)
    # delay of the achieved vx behind the ramp: ticks between the request reaching a value and the achieved
    # twist reaching it (measured max 183 / 192 ticks, i.e. the start delay; the drive acceleration 1.5 m/s^2
    # > the ramp's 1 m/s^2 lets the platform catch up)
    ramp = slice(first, 1000)
    reached = np.searchsorted(reqs[:, 0], ach[ramp, 0])  # first tick whose request vx >= achieved vx
    delay = np.arange(first, 1000) - reached
    assert delay.max() <= 1.1 * steer_ticks + 10
    # once caught up it tracks the whole twist closely
    err = np.abs(ach[1200:] - reqs[1200:]).max()
    assert err <= 0.02, err
    assert np.all(np.diff(delay[delay.argmax():]) <= 1)  # the delay only shrinks after its peak (catching up)


def test_turning_goal_at_rest_is_reached_and_driven_off():
    """A request whose wheel headings keep turning (0.2 rad/s) while the wheels steer to them at rest: before the
    fix the at-rest steer profile ran one tick ahead of the goal and the platform never drove off."""
    for pos in (TWO, FOUR):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.001)
        reqs = [(0.5 * math.cos(60 * DEG + 0.2e-3 * k), 0.5 * math.sin(60 * DEG + 0.2e-3 * k), 0.0)
                for k in range(1200)]
        ang, spd, ach = _run(lim, reqs)
        _check_limits(lim, sol, ang, spd)
        first = int(np.argmax(np.any(ach != 0.0, axis=1)))
        optimal = 2.0 * math.sqrt((60 * DEG) / lim.max_steer_accel) / lim.dt  # 458 ticks for 60 degrees
        assert 0 < first <= 1.05 * optimal, first
        assert np.allclose(ach[-1], reqs[-1], atol=2e-3)


def test_achieved_twist_never_exceeds_the_platform_limits():
    """The issue saw |wz| = 1.0027 against a 1.0 request/limit; requests at and beyond the limits, random
    layouts of the TFS, `about` points: |wz| <= platform_yaw_rate_rps, origin speed <= platform_speed_mps."""
    rng = np.random.default_rng(3)
    wmax, vmax = LIMITS.platform_yaw_rate_rps, LIMITS.platform_speed_mps
    worst_w = worst_v = 0.0
    for pos in (TWO, FOUR):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.001)
        ang, spd = [lim.states.angles], [lim.states.speeds]
        for _ in range(60):
            req = (rng.uniform(-1.6, 1.6), rng.uniform(-0.6, 0.6), float(rng.choice([-1.0, 1.0, rng.uniform(-3, 3)])))
            about = None if rng.random() < 0.5 else tuple(rng.uniform(-1.0, 1.0, 2))
            for _ in range(int(rng.integers(20, 400))):
                st, _ = lim.step(req, about=about)
                ang.append(st.angles)
                spd.append(st.speeds)
                xi = lim.twist  # of the origin
                worst_w = max(worst_w, abs(xi[2]))
                worst_v = max(worst_v, math.hypot(xi[0], xi[1]))
        _check_limits(lim, sol, np.array(ang), np.array(spd))  # and every wheel limit on every tick
    assert worst_w <= wmax * (1 + 1e-12), worst_w
    assert worst_v <= vmax * (1 + 1e-12), worst_v
    # a request beyond the limits is scaled as one (the ICR is kept) and then reached
    lim = SteeringLimiter(IcrSolver(TWO), dt=0.001)
    for _ in range(4000):
        _, ach = lim.step((0.6, 0.0, 2.0))
    assert np.allclose(ach, (0.3, 0.0, 1.0), atol=1e-9)


def test_opt_in_drive_off_starts_rolling_at_once():
    """With ``drive_off_angle`` set (off by default), a platform at rest whose headings already agree on a rigid
    twist close to the request (here all 0: pure vx) rolls off on the first tick and steers on the move, within
    every limit."""
    for pos in (TWO, FOUR):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.001, drive_off_angle=45 * DEG)
        reqs = _ramp(1500)
        ang, spd, ach = _run(lim, reqs)
        _check_limits(lim, sol, ang, spd)
        assert np.any(ach[0] != 0.0)
        assert np.abs(ach[300:] - reqs[300:]).max() <= 0.02
        # ... but never for a request far from what the headings allow (sideways: steer first, at rest)
        lim = SteeringLimiter(sol, dt=0.001, drive_off_angle=45 * DEG)
        _, _, ach = _run(lim, [(0.0, 0.5, 0.0)] * 50)
        assert np.all(ach == 0.0)
    with pytest.raises(tk.InputError):
        SteeringLimiter(IcrSolver(TWO), drive_off_angle=math.pi / 2)
