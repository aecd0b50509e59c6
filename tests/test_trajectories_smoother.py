"""OnlineSmoother: 60 Hz targets -> 1 kHz jerk-limited setpoints; limits (position included) never exceeded."""

from __future__ import annotations

import math

import numpy as np
import pytest
import ruckig

import tfs_kin as tk
from tfs_kin.trajectories import OnlineSmoother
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
        assert np.all(p >= check_lo - 1e-9) and np.all(p <= check_hi + 1e-9), (k, p)
        assert np.all(np.abs(v) <= vmax * (1 + 1e-9) + 1e-12), (k, v)
        assert np.all(np.abs(a) <= amax * (1 + 1e-9) + 1e-12), (k, a)
        assert np.all(np.abs(a - prev_a) <= jmax * DT * (1 + 1e-6) + 1e-9), k
        if sm.new_calculation:  # the trajectory it now follows, at its exact extrema
            lo, hi = trajectory_extrema(sm.trajectory)
            assert np.all(np.asarray(lo) >= check_lo - 1e-9) and np.all(np.asarray(hi) <= check_hi + 1e-9)
        prev_a = a
        history.append(p)
    return np.array(history)


def test_random_targets_respect_every_limit():
    rng = np.random.default_rng(21)
    braked = 0
    for _ in range(12):
        dofs = int(rng.integers(1, 5))
        vmax, amax, jmax = rng.uniform(0.2, 2, dofs), rng.uniform(1, 20, dofs), rng.uniform(20, 500, dofs)
        half = rng.uniform(0.1, 0.5, dofs)
        # random-walk and jumping targets at 60 Hz, often far outside the limits
        steps = rng.normal(0.0, 0.15, (120, dofs)) * half
        targets = np.cumsum(steps, axis=0) + rng.choice([0.0, 2.0], (120, dofs)) * half * rng.choice([-1, 1])
        sm = OnlineSmoother(dofs, DT, vmax, amax, jmax, -half, half)
        was_braking = False
        n = int(2.0 / DT)
        prev_a = np.zeros(dofs)
        for k in range(n):
            target = targets[int(k * DT * 60.0)]
            p, v, a = (np.asarray(x) for x in sm.update(target))
            assert np.all(np.abs(p) <= half + 1e-9)
            assert np.all(np.abs(v) <= vmax * (1 + 1e-9) + 1e-12)
            assert np.all(np.abs(a) <= amax * (1 + 1e-9) + 1e-12)
            assert np.all(np.abs(a - prev_a) <= jmax * DT * (1 + 1e-6) + 1e-9)
            if sm.new_calculation:
                lo, hi = trajectory_extrema(sm.trajectory)
                assert np.all(np.abs(lo) <= half + 1e-9) and np.all(np.abs(hi) <= half + 1e-9)
            was_braking |= sm.braking
            prev_a = a
        braked += was_braking
        assert not sm.limit_breach
        np.testing.assert_array_less(np.abs(sm.target), half + 1e-12)  # targets clamped
    assert braked >= 1  # the safe fallback was exercised


def test_fast_approach_to_limit_brakes_and_settles():
    # start moving at 1.2 m/s towards +0.38 from 0.2 (stop needs ~0.1 m): a target at the limit is reached
    # without crossing; a new target behind then gets tracked back
    lim = dict(max_velocity=1.5, max_acceleration=8.0, max_jerk=200.0, min_position=-0.38, max_position=0.38)
    sm = OnlineSmoother(1, DT, **lim, initial_position=[0.2], initial_velocity=[1.2])
    hist = run(sm, [[0.5]] * 30 + [[0.0]] * 60, 1.5, -0.38, 0.38, 1.5, 8.0, 200.0)
    assert hist.max() <= 0.38 + 1e-9 and hist.max() > 0.37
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
