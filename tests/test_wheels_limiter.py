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
    """Every limit on EVERY tick (no tolerated conflict ticks) and one rigid-body twist, over >= 10^5 random
    command sequences on random 2-4-wheel layouts and the TFS layouts."""
    rng = np.random.default_rng(20261216)
    total_sequences = 0
    ticks = 0
    plan_ticks = 0
    moving = 0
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

        def commands(sol=sol, count=count, hold=runs % 2 == 0):
            # the short commands alone mostly keep the platform re-steering at rest (0.04 % moving ticks): in
            # every other run a 0.7 s constant command first lets it drive off, so that the following ones hit a
            # moving platform
            if hold:
                yield from [tuple(float(v) for v in rng.uniform(-1.0, 1.0, 3))] * 700
            yield from _sequences(rng, sol, count)

        ang, spd, _, ach = run(lim, commands())
        total_sequences += count
        ticks += len(ang) - 1
        moving += int(np.any(ach != 0.0, axis=1).sum())
        ex = excesses(lim, ang, spd)
        for key, v in ex.items():
            worst[key] = max(worst[key], float(v.max()))
        worst["residual"] = max(worst["residual"], float(consistency(sol, ang, spd).max()))
        assert lim.fallback_ticks == 0
        plan_ticks += lim.plan_ticks
    assert total_sequences >= 100_000
    for key in ("steer_rate", "steer_accel", "drive_speed", "drive_accel"):
        assert worst[key] <= 1 + REL, (key, worst[key])
    assert worst["residual"] <= 1e-9
    assert plan_ticks > 0  # the committed-continuation path was exercised (and kept every limit)
    assert moving > 0.1 * ticks, (moving, ticks)


def test_limits_over_random_sequences_from_motion():
    """Short random commands (jumps, reversals, stops, ICRs on and sweeping through a wheel) hitting a MOVING
    platform: every 40 sequences a 0.7 s constant command lets it drive off first (the short sequences alone
    mostly keep it re-steering at rest). Every limit on every tick, one rigid-body twist."""
    rng = np.random.default_rng(99)
    moving = ticks = 0
    for pos in (TWO, FOUR, rng.uniform(-1.2, 1.2, (3, 2))):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.001)

        def commands(sol=sol):
            for _ in range(20):
                hold = tuple(float(v) for v in rng.uniform(-1.0, 1.0, 3))
                yield from [hold] * 700
                yield from _sequences(rng, sol, 40)

        ang, spd, _, ach = run(lim, commands())
        ex = excesses(lim, ang, spd)
        for key, v in ex.items():
            assert v.max() <= 1 + REL, (key, float(v.max()))
        assert consistency(sol, ang, spd).max() <= 1e-9
        assert lim.fallback_ticks == 0
        moving += int(np.any(ach != 0.0, axis=1).sum())
        ticks += len(ach)
    assert moving > 0.5 * ticks  # the commands really act on a moving platform


def test_braking_continuation_kernel_keeps_every_limit():
    """The viability kernel directly: from states met while tracking, the continuation it writes keeps every
    limit tick by tick (the tests' measures), stays one rigid-body twist and ends at rest or with the steering
    stopped (from where uniform speed scaling brakes); a candidate that breaks a limit is refused (-1)."""
    from tfs_kin.wheels import viability

    rng = np.random.default_rng(4)
    sol = IcrSolver(FOUR)
    lim = SteeringLimiter(sol, dt=0.001)
    n = sol.n
    checked = 0
    for k, tw in enumerate(_sequences(rng, sol, 120, ticks=(100, 400))):
        prev = lim.states
        prev_xi = lim.twist
        st, _ = lim.step(tw)
        if k % 53 or not lim.twist.any():
            continue
        buf = np.empty((2000, 3 * n + 3))
        length = viability.check_and_plan(
            sol.positions[:, 0].copy(), sol.positions[:, 1].copy(), prev.angles, prev.steer_rates, prev.speeds,
            lim.twist, st.angles, st.speeds, prev_xi, lim._vconsts,
            buf[:, :n], buf[:, n:2 * n], buf[:, 2 * n:3 * n], buf[:, 3 * n:])
        if length <= 0:
            continue
        checked += 1
        ang = np.vstack([prev.angles, st.angles, buf[:length, :n]])
        spd = np.vstack([prev.speeds, st.speeds, buf[:length, 2 * n:3 * n]])
        # rates before the first row are the previous state's (the tests prepend rate 0 at the start)
        d = (np.diff(ang, axis=0) + np.pi) % (2 * np.pi) - np.pi
        rate = np.vstack([prev.steer_rates * lim.dt, d]) / lim.dt
        acc = np.diff(rate, axis=0) / lim.dt
        assert np.abs(rate).max() <= lim.max_steer_rate * (1 + REL)
        assert np.abs(acc).max() <= lim.max_steer_accel * (1 + REL)
        assert np.abs(spd).max() <= lim.max_drive_speed * (1 + REL)
        assert np.abs(np.diff(spd, axis=0)).max() <= lim.max_drive_accel * lim.dt * (1 + REL)
        assert consistency(sol, ang, spd).max() <= 1e-9
        last = buf[length - 1]
        assert np.all(last[2 * n:3 * n] == 0.0) or np.all(last[n:2 * n] == 0.0)
        # the same candidate with one wheel turned too far in one tick is refused
        bad = st.angles.copy()
        bad[0] += 1e-3  # 50 x the steer-acceleration band a dt^2
        assert viability.check_and_plan(
            sol.positions[:, 0].copy(), sol.positions[:, 1].copy(), prev.angles, prev.steer_rates, prev.speeds,
            lim.twist, bad, st.speeds, prev_xi, lim._vconsts,
            buf[:, :n], buf[:, n:2 * n], buf[:, 2 * n:3 * n], buf[:, 3 * n:]) == -1
    assert checked >= 5


def test_long_sequences_at_full_speed():
    """Fewer, longer commands (0.1-1.5 s each at 1 kHz) so the platform reaches full drive speed."""
    rng = np.random.default_rng(11)
    ticks = plan_ticks = 0
    top_speed = 0.0
    for pos in (TWO, FOUR):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.001)
        ang, spd, _, _ = run(lim, _sequences(rng, sol, 60, ticks=(100, 1500)))
        ex = excesses(lim, ang, spd)
        for key, v in ex.items():  # every limit on every tick (this test tolerated 2.3 % conflict ticks before)
            assert v.max() <= 1 + REL, (key, float(v.max()))
        assert consistency(sol, ang, spd).max() <= 1e-9
        assert lim.fallback_ticks == 0
        ticks += len(ang) - 1
        plan_ticks += lim.plan_ticks
        top_speed = max(top_speed, float(np.abs(spd).max()))
    assert top_speed > 0.9 * LIMITS.drive_speed_mps
    # near an ICR on a wheel or when the speed ratios must change faster than the drive acceleration allows, the
    # new candidate fails the viability check and the committed braking continuation is followed instead: it
    # is exercised here (measured 5.1 % of the ticks), and it costs progress only, never a limit
    assert 0 < plan_ticks <= 0.15 * ticks, (plan_ticks, ticks)


def test_coarse_ticks_keep_hard_limits():
    """At 20 ms ticks the same guarantees hold: every limit on every tick, one rigid-body twist."""
    rng = np.random.default_rng(7)
    for pos in (TWO, FOUR):
        sol = IcrSolver(pos)
        lim = SteeringLimiter(sol, dt=0.02)
        ang, spd, _, _ = run(lim, _sequences(rng, sol, 600))
        ex = excesses(lim, ang, spd)
        for key, v in ex.items():
            assert v.max() <= 1 + REL, (key, float(v.max()))
        assert consistency(sol, ang, spd).max() <= 1e-9
        assert lim.fallback_ticks == 0


_SCRIPT = """
import json, math, sys
import numpy as np
from tfs_kin.wheels import IcrSolver, SteeringLimiter, kernels
from tfs_kin.params import GEOMETRY
sol = IcrSolver(GEOMETRY.miwd_4_xy_m)
lim = SteeringLimiter(sol, dt=0.001, angles=sol.inverse((0.4, 0.1, 0.2)).angles)
out = []
for k in range(400):
    st, _ = lim.step((0.4, 0.1 + 0.2 * math.sin(3e-3 * k), 0.2 + 0.3 * math.sin(2e-3 * k)))
    out.append(st.angles.tolist() + st.speeds.tolist())
print(json.dumps({"jit": hasattr(kernels.moving_core, "signatures"), "cmds": out}))
"""


def test_plain_python_fallback_gives_the_same_commands():
    """TFS_KIN_NO_JIT=1 (or no numba) runs the kernels as plain Python: same commands as the compiled ones."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    runs = {}
    for flag in ("1", ""):
        env = dict(os.environ, TFS_KIN_NO_JIT=flag) if flag else {
            k: v for k, v in os.environ.items() if k != "TFS_KIN_NO_JIT"}
        res = subprocess.run([sys.executable, "-c", _SCRIPT], cwd=root, env=env, capture_output=True, text=True,
                             timeout=300, check=True)
        runs[flag] = json.loads(res.stdout)
    assert runs["1"]["jit"] is False and runs[""]["jit"] is True
    a, b = np.array(runs["1"]["cmds"]), np.array(runs[""]["cmds"])
    assert np.abs(b[:, 4:]).max() > 0.1  # it moved
    assert np.allclose(a, b, rtol=0.0, atol=1e-9)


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
