"""SteeringLimiter: limits, rigid-body consistency, flips / stop-to-re-steer, singular ICRs (tfs_kin.wheels)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.params import GEOMETRY, LIMITS
from tfs_kin.wheels import IcrSolver, SteeringLimiter

TWO = np.array(GEOMETRY.miwd_2_xy_m)
FOUR = np.array(GEOMETRY.miwd_4_xy_m)
REL = 1e-9  # tolerance on every limit (float rounding of the checks themselves)


def run(lim, targets):
    """Step through ``targets`` (an iterable of twists); return angles, speeds, steer rates, achieved twists as
    arrays with the initial state prepended to the first three."""
    s0 = lim.states
    ang, spd, rate, ach = [s0.angles], [s0.speeds], [s0.steer_rates], []
    for tw in targets:
        st, a = lim.step(tw)
        ang.append(st.angles)
        spd.append(st.speeds)
        rate.append(st.steer_rates)
        ach.append(a)
    return np.array(ang), np.array(spd), np.array(rate), np.array(ach)


def excesses(lim, ang, spd):
    """Per-tick normalised limit usage (1 = at the limit) from the command history."""
    dt = lim.dt
    d = np.diff(ang, axis=0)
    d = (d + np.pi) % (2 * np.pi) - np.pi
    rate = d / dt
    rate0 = np.vstack([np.zeros((1, ang.shape[1])), rate])
    acc = np.diff(rate0, axis=0) / dt
    return {
        "steer_rate": np.abs(rate).max(axis=1) / lim.max_steer_rate,
        "steer_accel": np.abs(acc).max(axis=1) / lim.max_steer_accel,
        "drive_speed": np.abs(spd[1:]).max(axis=1) / lim.max_drive_speed,
        "drive_accel": np.abs(np.diff(spd, axis=0)).max(axis=1) / dt / lim.max_drive_accel,
    }


def consistency(sol, ang, spd):
    """Relative forward-kinematics residual of each tick's commands (0 = one rigid-body twist)."""
    _, res = sol.forward(ang[1:], spd[1:])
    scale = np.maximum(np.linalg.norm(spd[1:], axis=1), 1e-300)
    return res / scale


# ------------------------------------------------------------------------------------------------ hand cases
def test_defaults_come_from_params():
    lim = SteeringLimiter(IcrSolver(TWO))
    assert lim.dt == 0.001
    assert lim.max_steer_rate == LIMITS.steer_rate_rps and lim.max_steer_accel == LIMITS.steer_accel_rps2
    assert lim.max_drive_speed == LIMITS.drive_speed_mps and lim.max_drive_accel == LIMITS.drive_accel_mps2


def test_pure_translation_ramps_at_the_drive_acceleration():
    sol = IcrSolver(TWO)
    lim = SteeringLimiter(sol, dt=0.001)
    ang, spd, _, ach = run(lim, [(1.0, 0.0, 0.0)] * 800)
    assert np.all(ang == 0.0)  # aligned from the start: no steering at all
    # the fastest ramp the drive acceleration allows: 1.5 m/s^2 -> 1 m/s after 667 ticks
    k = np.arange(1, 801)
    expect = np.minimum(k * 1.5e-3, 1.0)
    assert np.allclose(spd[1:, 0], expect, atol=1.6e-3)
    assert np.allclose(ach[-1], (1.0, 0.0, 0.0))
    assert np.all(np.diff(spd[:, 0]) <= 1.5e-3 * (1 + REL))


def test_resteer_at_rest_then_drive_sideways():
    sol = IcrSolver(TWO)
    lim = SteeringLimiter(sol, dt=0.001)
    ang, spd, rate, ach = run(lim, [(0.0, 0.5, 0.0)] * 1500)
    moving = np.abs(spd[1:]).max(axis=1) > 0
    first = int(np.argmax(moving))
    # no wheel rolls before both point along +-y (the twist stays exactly zero while re-steering)
    assert np.all(ach[:first] == 0.0)
    assert np.allclose(np.abs(ang[first + 1]), math.pi / 2)
    # time-optimal steer profile for 90 degrees at 20 rad/s^2 (peak rate 5.6 < 2 pi): 2 sqrt(theta / a)
    assert first * lim.dt == pytest.approx(2 * math.sqrt((math.pi / 2) / 20.0), abs=0.02)
    assert np.allclose(ach[-1], (0.0, 0.5, 0.0))
    ex = excesses(lim, ang, spd)
    assert all(v.max() <= 1 + REL for v in ex.values())


def test_spin_in_place_four_wheels():
    sol = IcrSolver(FOUR)
    lim = SteeringLimiter(sol, dt=0.001)
    ang, spd, _, ach = run(lim, [(0.0, 0.0, 0.5)] * 2500)
    assert np.allclose(ach[-1], (0.0, 0.0, 0.5))
    assert consistency(sol, ang, spd).max() < 1e-12
    ex = excesses(lim, ang, spd)
    assert all(v.max() <= 1 + REL for v in ex.values())


def test_reversal_stops_and_drives_back_without_steering():
    """Every wheel would need 180 degrees: stop, flip all wheels together (no steering), drive back."""
    sol = IcrSolver(TWO)
    lim = SteeringLimiter(sol, dt=0.001)
    run(lim, [(1.0, 0.0, 0.0)] * 1000)
    ang, spd, _, ach = run(lim, [(-1.0, 0.0, 0.0)] * 1600)
    assert np.all(ang == 0.0)  # flipped, not turned
    assert np.all(np.diff(spd[:, 0]) <= 1e-15)  # monotone through zero at the drive limit
    assert np.all(spd[:, 0] == spd[:, 1])  # coordinated: both wheels always the same way
    assert np.allclose(ach[-1], (-1.0, 0.0, 0.0))
    assert (1.0 - -1.0) / 1.5 == pytest.approx(np.argmax(np.isclose(ach[:, 0], -1.0)) * lim.dt, abs=0.01)


def test_more_than_90_degrees_stops_and_flips_coordinated():
    sol = IcrSolver(FOUR)
    lim = SteeringLimiter(sol, dt=0.001)
    run(lim, [(0.8, 0.0, 0.0)] * 800)
    target = (-0.3, 1.0, 0.0)  # 106.7 degrees from +x for every wheel
    ang, spd, _, ach = run(lim, [target] * 3000)
    assert np.any(np.all(ach == 0.0, axis=1))  # it came to a standstill
    stop = int(np.argmax(np.all(ach == 0.0, axis=1)))
    after = spd[stop + 1 :]
    assert np.all(after <= 1e-15)  # all flipped together: every wheel drives "backwards"
    expect = math.atan2(1.0, -0.3) - math.pi
    assert np.allclose(ang[-1], expect)  # 73.3 degrees of steering instead of 106.7
    assert np.allclose(ach[-1], target)
    ex = excesses(lim, ang, spd)
    assert all(v.max() <= 1 + REL for v in ex.values())
    # below 90 degrees it steers on the move (never stops)
    lim2 = SteeringLimiter(sol, dt=0.001)
    run(lim2, [(0.8, 0.0, 0.0)] * 800)
    _, _, _, ach2 = run(lim2, [(0.3, 1.0, 0.0)] * 3000)
    assert not np.any(np.all(ach2 == 0.0, axis=1))
    assert np.allclose(ach2[-1], (0.3, 1.0, 0.0))


def test_icr_sweeping_through_a_wheel_stays_bounded():
    """ICR moving along the centreline through the front wheel (0.35, 0) and back: the commands stay within
    every limit and consistent; the wheel at the ICR steers (its heading is free there) and the platform
    follows."""
    sol = IcrSolver(TWO)
    lim = SteeringLimiter(sol, dt=0.001)
    xs = np.concatenate([np.linspace(-0.5, 1.2, 2000), np.linspace(1.2, -0.5, 2000), np.full(1500, -0.5)])
    targets = [(0.0, -0.6 * x, 0.6) for x in xs]  # spin at 0.6 rad/s about (x, 0)
    ang, spd, rate, ach = run(lim, targets)
    ex = excesses(lim, ang, spd)
    for v in ex.values():
        assert v.max() <= 1 + REL
    assert consistency(sol, ang, spd).max() < 1e-9
    assert np.allclose(ach[-1], targets[-1], atol=1e-9)
    assert lim.fallback_ticks == 0


def test_about_point_and_returned_twist_frame():
    sol = IcrSolver(TWO)
    lim = SteeringLimiter(sol, dt=0.01)
    for _ in range(400):
        st, ach = lim.step((0.0, 0.0, 0.4), about=(0.0, 1.0))
    assert np.allclose(ach, (0.0, 0.0, 0.4))  # the twist of the same point `about`
    assert np.allclose(lim.twist, (0.4, 0.0, 0.4))  # ... which is (0.4, 0, 0.4) at the origin
    assert np.allclose(sol.icr(lim.twist), (0.0, 1.0))
    assert st.steer_rates.shape == (2,)


# ------------------------------------------------------------------------------------------------ property
def _sequences(rng, sol, count, ticks=(2, 11)):
    """Random command sequences: (targets per tick) chained so each starts from the previous state."""
    prev = np.zeros(3)
    pos = sol.positions
    for _ in range(count):
        kind = int(rng.integers(0, 8))
        n_ticks = int(rng.integers(*ticks))
        if kind == 0:  # arbitrary jump
            tg = rng.uniform(-2.0, 2.0, 3)
        elif kind == 1:  # reversal
            tg = -prev
        elif kind == 2:  # stop (zero crossing of every wheel speed follows a later command)
            tg = np.zeros(3)
        elif kind == 3:  # ICR exactly on a wheel
            w = rng.uniform(-2.0, 2.0)
            x, y = pos[int(rng.integers(sol.n))]
            tg = np.array([w * y, -w * x, w])
        elif kind == 4:  # pure translation
            tg = np.array([*rng.uniform(-1.5, 1.5, 2), 0.0])
        elif kind == 5:  # spin in place
            tg = np.array([0.0, 0.0, rng.uniform(-2.0, 2.0)])
        elif kind == 6:  # ICR sweeping through a wheel within the sequence
            x, y = pos[int(rng.integers(sol.n))]
            w = rng.uniform(-1.5, 1.5)
            direction = rng.normal(size=2)
            direction /= np.linalg.norm(direction)
            for s in np.linspace(-0.2, 0.2, n_ticks):
                cx, cy = x + s * direction[0], y + s * direction[1]
                yield (w * cy, -w * cx, w)
            prev = np.array([w * cy, -w * cx, w])
            continue
        else:  # small perturbation of the last command
            tg = prev + rng.normal(0.0, 0.2, 3)
        prev = tg
        tup = tuple(float(v) for v in tg)
        for _ in range(n_ticks):
            yield tup


def test_limits_and_consistency_over_1e5_random_sequences():
    rng = np.random.default_rng(20261216)
    total_sequences = 0
    ticks = 0
    fallbacks = 0
    flagged = 0
    worst = {"steer_rate": 0.0, "steer_accel": 0.0, "drive_speed": 0.0, "drive_accel": 0.0, "residual": 0.0}
    runs = 0
    while total_sequences < 100_000:
        runs += 1
        n = int(rng.integers(2, 5))
        while True:
            pos = rng.uniform(-1.5, 1.5, (n, 2))
            dist = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
            np.fill_diagonal(dist, np.inf)
            if dist.min() > 0.2:
                break
        if runs % 3 == 0:
            pos = TWO if runs % 2 else FOUR
        sol = IcrSolver(pos)
        n = sol.n
        lim = SteeringLimiter(sol, dt=0.001, angles=rng.uniform(-math.pi, math.pi, n))
        count = 1000
        ang, spd, _, _ = run(lim, _sequences(rng, sol, count))
        total_sequences += count
        ticks += len(ang) - 1
        ex = excesses(lim, ang, spd)
        for key in ("steer_rate", "drive_speed"):  # hard: never exceeded
            worst[key] = max(worst[key], float(ex[key].max()))
        worst["residual"] = max(worst["residual"], float(consistency(sol, ang, spd).max()))
        over = (ex["steer_accel"] > 1 + REL) | (ex["drive_accel"] > 1 + REL)
        flagged += int(over.sum())
        fallbacks += lim.fallback_ticks
        worst["steer_accel"] = max(worst["steer_accel"], float(ex["steer_accel"][~over].max(initial=0)))
        worst["drive_accel"] = max(worst["drive_accel"], float(ex["drive_accel"][~over].max(initial=0)))
    assert total_sequences >= 100_000
    assert worst["steer_rate"] <= 1 + REL and worst["drive_speed"] <= 1 + REL
    assert worst["residual"] <= 1e-9
    # acceleration limits: exceeded only on ticks the limiter itself reports as limit conflicts, and rarely
    assert flagged <= fallbacks
    assert fallbacks <= 1e-4 * ticks, (fallbacks, ticks)


def test_long_sequences_at_full_speed():
    """Fewer, longer commands (0.1-1.5 s each at 1 kHz) so the platform reaches full drive speed."""
    rng = np.random.default_rng(11)
    ticks = fallbacks = 0
    top_speed = 0.0
    for pos in (TWO, FOUR):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.001)
        ang, spd, _, _ = run(lim, _sequences(rng, sol, 60, ticks=(100, 1500)))
        ex = excesses(lim, ang, spd)
        assert ex["steer_rate"].max() <= 1 + REL and ex["drive_speed"].max() <= 1 + REL
        assert consistency(sol, ang, spd).max() <= 1e-9
        over = (ex["steer_accel"] > 1 + REL) | (ex["drive_accel"] > 1 + REL)
        assert int(over.sum()) <= lim.fallback_ticks
        ticks += len(ang) - 1
        fallbacks += lim.fallback_ticks
        top_speed = max(top_speed, float(np.abs(spd).max()))
    assert top_speed > 0.9 * LIMITS.drive_speed_mps
    # at full speed, steering needs speed-ratio changes the drive acceleration cannot always follow, and an ICR
    # passing close to a wheel makes it whip: such conflict ticks (measured 2.2 %) are the documented
    # limitation of a limiter without look-ahead; they are counted, never hidden
    assert fallbacks <= 0.03 * ticks, (fallbacks, ticks)


def test_coarse_ticks_keep_hard_limits():
    """At 20 ms ticks the same guarantees hold for rate, speed and consistency (accel conflicts are counted)."""
    rng = np.random.default_rng(7)
    for pos in (TWO, FOUR):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.02)
        ang, spd, _, _ = run(lim, _sequences(rng, sol, 600))
        ex = excesses(lim, ang, spd)
        assert ex["steer_rate"].max() <= 1 + REL and ex["drive_speed"].max() <= 1 + REL
        assert consistency(sol, ang, spd).max() <= 1e-9
        over = (ex["steer_accel"] > 1 + REL) | (ex["drive_accel"] > 1 + REL)
        assert int(over.sum()) <= lim.fallback_ticks


# ------------------------------------------------------------------------------------------------ bad input
def test_limiter_bad_input():
    sol = IcrSolver(TWO)
    with pytest.raises(tk.InputError):
        SteeringLimiter(sol, dt=0.0)
    with pytest.raises(tk.InputError):
        SteeringLimiter(sol, max_steer_rate=-1.0)
    with pytest.raises(tk.InputError):
        SteeringLimiter(sol, max_drive_accel=float("nan"))
    with pytest.raises(tk.InputError):
        SteeringLimiter("not a solver")
    with pytest.raises(tk.InputError):
        SteeringLimiter(sol, angles=[0.0, 0.0, 0.0])
    lim = SteeringLimiter(sol)
    with pytest.raises(tk.InputError):
        lim.step((float("nan"), 0.0, 0.0))
    with pytest.raises(tk.InputError):
        lim.step((1.0, 0.0))
    with pytest.raises(tk.InputError):
        lim.step((1.0, 0.0, 0.0), about=(0.0, float("inf")))
    # state untouched by the rejected calls
    assert np.all(lim.twist == 0.0) and np.all(lim.states.speeds == 0.0)
