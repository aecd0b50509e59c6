"""OnlineSmoother: 60 Hz targets -> 1 kHz jerk-limited setpoints; limits (position included) never exceeded."""

from __future__ import annotations

import math

import numpy as np
import pytest
import ruckig

import tfs_kin as tk
from tfs_kin.trajectories import OnlineSmoother
from tfs_kin.trajectories._common import POSITION_TOLERANCE as TOL
from tfs_kin.trajectories._common import trajectory_extrema

DT = 1e-3


def run(sm, targets_60hz, seconds, check_lo, check_hi, vmax, amax, jmax):
    """Drive the smoother at 1 kHz with targets held for 1/60 s; assert every limit each tick."""
    n = int(seconds / DT)
    prev_a = np.asarray(sm.acceleration)
    history = []
    for k in range(n):
        target = targets_60hz[min(int(k * DT * 60.0), len(targets_60hz) - 1)]
        p, v, a = (np.asarray(x) for x in sm.update(target))
        assert np.all(p >= check_lo - TOL) and np.all(p <= check_hi + TOL), (k, p)
        assert np.all(np.abs(v) <= vmax * (1 + 1e-9) + 1e-12), (k, v)
        assert np.all(np.abs(a) <= amax * (1 + 1e-9) + 1e-12), (k, a)
        assert np.all(np.abs(a - prev_a) <= jmax * DT * (1 + 1e-6) + 1e-9), k
        if sm.new_calculation:  # the trajectory it now follows, at its exact extrema
            lo, hi = trajectory_extrema(sm.trajectory)
            assert np.all(np.asarray(lo) >= check_lo - TOL) and np.all(np.asarray(hi) <= check_hi + TOL)
        prev_a = a
        history.append(p)
    return np.array(history)


def test_random_targets_respect_every_limit():
    rng = np.random.default_rng(21)
    for _ in range(12):
        dofs = int(rng.integers(1, 5))
        vmax, amax, jmax = rng.uniform(0.2, 2, dofs), rng.uniform(1, 20, dofs), rng.uniform(20, 500, dofs)
        half = rng.uniform(0.1, 0.5, dofs)
        # random-walk and jumping targets at 60 Hz, often far outside the limits
        steps = rng.normal(0.0, 0.15, (120, dofs)) * half
        targets = np.cumsum(steps, axis=0) + rng.choice([0.0, 2.0], (120, dofs)) * half * rng.choice([-1, 1])
        sm = OnlineSmoother(dofs, DT, vmax, amax, jmax, -half, half)
        n = int(2.0 / DT)
        prev_a = np.zeros(dofs)
        for k in range(n):
            target = targets[int(k * DT * 60.0)]
            p, v, a = (np.asarray(x) for x in sm.update(target))
            assert np.all(np.abs(p) <= half + TOL)
            assert np.all(np.abs(v) <= vmax * (1 + 1e-9) + 1e-12)
            assert np.all(np.abs(a) <= amax * (1 + 1e-9) + 1e-12)
            assert np.all(np.abs(a - prev_a) <= jmax * DT * (1 + 1e-6) + 1e-9)
            if sm.new_calculation:
                lo, hi = trajectory_extrema(sm.trajectory)
                assert np.all(np.abs(lo) <= half + TOL) and np.all(np.abs(hi) <= half + TOL)
            prev_a = a
        assert not sm.limit_breach
        np.testing.assert_array_less(np.abs(sm.target), half + 1e-12)  # targets clamped


def test_fast_approach_to_limit_brakes_and_settles():
    # start moving at 1.2 m/s towards +0.38 from 0.2 (stop needs ~0.1 m): a target at the limit is reached
    # without crossing; a new target behind then gets tracked back
    lim = dict(max_velocity=1.5, max_acceleration=8.0, max_jerk=200.0, min_position=-0.38, max_position=0.38)
    sm = OnlineSmoother(1, DT, **lim, initial_position=[0.2], initial_velocity=[1.2])
    hist = run(sm, [[0.5]] * 30 + [[0.0]] * 60, 1.5, -0.38, 0.38, 1.5, 8.0, 200.0)
    assert hist.max() <= 0.38 + TOL and hist.max() > 0.37
    assert sm.clamped is False
    np.testing.assert_allclose(sm.position, [0.0], atol=1e-9)
    np.testing.assert_allclose(sm.velocity, [0.0], atol=1e-9)


def test_unbounded_smoother_equals_bare_ruckig():
    rng = np.random.default_rng(2)
    targets = rng.uniform(-0.3, 0.3, (60, 3))
    sm = OnlineSmoother(3, DT, 1.5, 8.0, 200.0, initial_position=[0.0, 0.0, 0.0])
    otg, inp, out = ruckig.Ruckig(3, DT), ruckig.InputParameter(3), ruckig.OutputParameter(3)
    inp.current_position = [0.0, 0.0, 0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1.5] * 3, [8.0] * 3, [200.0] * 3
    for k in range(1000):
        target = targets[int(k * DT * 60.0)]
        p, v, a = sm.update(target)
        inp.target_position = target.tolist()
        otg.update(inp, out)
        out.pass_to_input(inp)
        assert p == out.new_position and v == out.new_velocity and a == out.new_acceleration


def test_first_target_and_clamping():
    sm = OnlineSmoother(2, DT, 1.0, 5.0, 100.0, [-0.4, 0.05], [0.4, 1.35])
    p, v, a = sm.update(np.array([1.0, 0.5]))  # starts at rest on the first (clamped) target
    assert p == [0.4, 0.5] and v == [0.0, 0.0] and a == [0.0, 0.0]
    assert sm.clamped
    for _ in range(2000):
        p, v, a = sm.update((0.0, 0.0))
    np.testing.assert_allclose(p, [0.0, 0.05], atol=1e-9)
    one = OnlineSmoother(1, DT, 1.0, 5.0, 100.0)
    assert one.update(0.3)[0] == [0.3]


def test_bad_inputs():
    with pytest.raises(tk.InputError):
        OnlineSmoother(0, DT, 1, 1, 1)
    with pytest.raises(tk.InputError):
        OnlineSmoother(2, DT, [1, 2, 3], 1, 1)
    with pytest.raises(tk.InputError):
        OnlineSmoother(2, -1.0, 1, 1, 1)
    with pytest.raises(tk.InputError):
        OnlineSmoother(1, DT, 1, 0, 1)
    sm = OnlineSmoother(2, DT, 1, 1, 1, initial_position=[0, 0])
    with pytest.raises(tk.InputError):
        sm.update([math.nan, 0.0])
    with pytest.raises(tk.InputError):
        sm.update([0.0, 0.0, 0.0])
    with pytest.raises(tk.InputError):
        sm.update(["a", 0.0])
    sm.update([0.1, 0.1])  # still usable after a rejected target
    with pytest.raises(tk.TrajectoryError, match="outside"):
        OnlineSmoother(1, DT, 1, 1, 1, -0.4, 0.4, initial_position=[0.5])
    with pytest.raises(tk.TrajectoryError, match="no trajectory from this state"):
        OnlineSmoother(
            1, DT, 1.0, 10.0, 10.0, initial_position=[0.0], initial_velocity=[0.9], initial_acceleration=[5.0]
        )
    with pytest.raises(tk.TrajectoryError, match="cannot stop"):
        OnlineSmoother(1, DT, 1.5, 2.0, 20.0, -0.4, 0.4, initial_position=[0.3], initial_velocity=[1.0])


def test_tfs_axes_with_model_limits():
    from tfs_kin.trajectories import limits_for

    tfs = tk.load_tfs("2miwd")
    lim = limits_for(tfs, ["rx", "lx", "rz", "lz"])
    sm = OnlineSmoother(4, DT, **lim.as_kwargs(), initial_position=[0.0, 0.0, 0.5, 0.5])
    t = np.arange(0, 2.0, 1 / 60.0)
    knee = np.c_[0.5 * np.sin(2 * t), 0.5 * np.sin(2 * t), 0.5 + 0.3 * np.sin(3 * t), 0.5 + 0.3 * np.sin(3 * t)]
    run(sm, knee, 2.0, lim.min_position, lim.max_position, lim.max_velocity, lim.max_acceleration, lim.max_jerk)


def test_ruckig_extrema_plus_missed_roots_equal_exact_extrema():
    """The smoother's fast check (Ruckig's position_extrema widened by missed_extrema) is exact."""
    from tfs_kin.trajectories._common import dof_extrema, missed_extrema

    rng = np.random.default_rng(9)
    widened = 0
    for _ in range(400):
        n = int(rng.integers(1, 5))
        inp = ruckig.InputParameter(n)
        vmax, amax, jmax = rng.uniform(0.2, 2, n), rng.uniform(1, 20, n), rng.uniform(20, 500, n)
        a0 = rng.uniform(-1, 1, n) * np.minimum(amax, np.sqrt(vmax * jmax)) * 0.7
        v0 = rng.uniform(-1, 1, n) * (vmax - np.abs(a0 * a0 / (2 * jmax)))
        inp.current_position, inp.target_position = rng.uniform(-1, 1, n).tolist(), rng.uniform(-1, 1, n).tolist()
        inp.current_velocity, inp.current_acceleration = v0.tolist(), a0.tolist()
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax.tolist(), amax.tolist(), jmax.tolist()
        traj = ruckig.Trajectory(n)
        ruckig.Ruckig(n).calculate(inp, traj)
        for k, (profile, e) in enumerate(zip(traj.profiles[0], traj.position_extrema, strict=True)):
            assert profile.brake.duration == 0.0
            lo, hi = missed_extrema(profile, e.min, e.max)
            widened += (lo, hi) != (e.min, e.max)
            exact = dof_extrema(profile)
            assert lo == pytest.approx(exact[0], abs=1e-10) and hi == pytest.approx(exact[1], abs=1e-10), k
    assert widened > 0  # Ruckig's own extrema were really wrong in some cases


def test_safe_fallback_brakes_then_resumes():
    """Force the position check to reject one new trajectory: the smoother brakes at maximum deceleration
    (velocity interface to v = a = 0, limits kept every tick), then resumes tracking and settles."""
    lim = dict(max_velocity=1.5, max_acceleration=8.0, max_jerk=200.0, min_position=-0.38, max_position=0.38)
    sm = OnlineSmoother(1, DT, **lim, initial_position=[0.0])
    for _ in range(100):
        sm.update([0.3])
    assert sm.velocity[0] > 0.5 and not sm.braking
    real_safe, verdicts = sm._safe, iter([False])  # the next new trajectory "crosses a limit"
    sm._safe = lambda: next(verdicts, True) and real_safe()
    p, v, a = sm.update([-0.3])
    assert sm.braking and not sm.limit_breach  # the stop itself passed the real check
    sm._safe = real_safe
    prev_a, speeds = a[0], [abs(v[0])]
    for _ in range(300):
        p, v, a = sm.update([-0.3])
        assert abs(v[0]) <= 1.5 and abs(a[0]) <= 8.0 + 1e-9 and abs(a[0] - prev_a) <= 200.0 * DT * (1 + 1e-6)
        prev_a = a[0]
        speeds.append(abs(v[0]))
        if not sm.braking:
            break
    assert not sm.braking  # resumed once at rest
    assert min(speeds) < 1e-9  # it did stop first
    for _ in range(2000):
        p, v, a = sm.update([-0.3])
    np.testing.assert_allclose(p, [-0.3], atol=1e-9)
