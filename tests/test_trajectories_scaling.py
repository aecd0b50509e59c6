"""time_scaling(): smallest slow-down factor k >= 1 (v / k, a / k^2, j / k^3) and limits of limits_for()."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.trajectories import limits_for, time_scaling


def test_sine_path_factor_matches_closed_form():
    # q = A sin(w t): peaks A w, A w^2, A w^3
    A, w = 0.8, 6.0
    t = np.linspace(0.0, 2.0, 2001)
    q = A * np.sin(w * t)
    for vmax, amax, jmax in ((1.0, 100.0, 1e4), (10.0, 5.0, 1e4), (10.0, 100.0, 20.0), (10.0, 100.0, 1e4)):
        res = time_scaling(t, q, vmax, amax, jmax)
        expected = max(1.0, A * w / vmax, math.sqrt(A * w**2 / amax), (A * w**3 / jmax) ** (1 / 3))
        assert res.factor == pytest.approx(expected, rel=1e-6)
        assert res.factor >= 1.0
    assert time_scaling(t, q, 1e3, 1e3, 1e4).limiting is None


def test_random_paths_scaled_within_limits_and_tight():
    rng = np.random.default_rng(4)
    for _ in range(60):
        dofs = int(rng.integers(1, 8))
        n = int(rng.integers(20, 400))
        t = np.cumsum(rng.uniform(0.005, 0.02, n))
        t -= t[0]
        freqs = rng.uniform(0.2, 3.0, (3, dofs))
        q = sum(rng.uniform(-1, 1, dofs) * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6)) for f in freqs)
        vmax, amax, jmax = rng.uniform(0.3, 5, dofs), rng.uniform(1, 50, dofs), rng.uniform(10, 1000, dofs)
        res = time_scaling(t, q, vmax, amax, jmax)
        assert res.factor >= 1.0
        ts, p, v, a, j = res.sample(1e-3)  # 1 kHz samples of the scaled path
        assert np.all(np.abs(v) <= vmax * (1 + 1e-9))
        assert np.all(np.abs(a) <= amax * (1 + 1e-9))
        assert np.all(np.abs(j) <= jmax * (1 + 1e-9))
        peaks = res.scaled_peaks()  # exact extrema of the scaled path's derivatives
        assert np.all(peaks["velocity"] <= vmax * (1 + 1e-9))
        assert np.all(peaks["acceleration"] <= amax * (1 + 1e-9))
        assert np.all(peaks["jerk"] <= jmax * (1 + 1e-9))
        if res.limiting is not None:  # the factor is the smallest one: the limiting derivative is at its limit
            name, k = res.limiting
            lim = {"velocity": vmax, "acceleration": amax, "jerk": jmax}[name][k]
            assert peaks[name][k] == pytest.approx(lim, rel=1e-9)
        # same path, stretched timeline: samples are unchanged and hit at t0 + k (t - t0)
        np.testing.assert_allclose(res.at_time(res.time)[0], q, atol=1e-9)
        assert res.duration == pytest.approx(res.factor * (t[-1] - t[0]))


def test_exact_peaks_bound_dense_sampling():
    t = np.linspace(0, 1, 9)
    q = np.array([0, 0.3, -0.2, 0.5, 0.1, 0.4, -0.3, 0.0, 0.2])
    res = time_scaling(t, q, 1.0, 1.0, 1.0)
    dense = np.linspace(0, 1, 200001)
    spline = res.spline  # scaled; compare the unscaled peaks with a dense evaluation of the same curve
    for m, name in enumerate(("velocity", "acceleration", "jerk"), start=1):
        sampled = np.abs(spline(res.time[0] + res.factor * dense, m)).max() * res.factor**m
        assert sampled <= res.peaks[name][0] * (1 + 1e-9)
        assert sampled >= res.peaks[name][0] * (1 - 1e-4)


def test_pa10_limits_and_position_check():
    pa10 = tk.load_pa10(rails=1)
    joints = ["rail_x"] + [f"j{i}" for i in range(1, 8)]
    lim = limits_for(pa10, joints)
    t = np.linspace(0.0, 0.5, 31)
    q = 0.5 * np.sin(2 * np.pi * 2 * t)[:, None] * np.ones(8)
    res = time_scaling(t, q, **lim.motion_kwargs(), min_position=lim.min_position, max_position=lim.max_position)
    assert res.factor > 1.0 and res.limiting[1] in range(8)
    with pytest.raises(tk.TrajectoryError, match="outside"):
        time_scaling(t, 4.0 * q, **lim.motion_kwargs(), min_position=lim.min_position, max_position=lim.max_position)


def test_bad_inputs():
    t = np.linspace(0, 1, 10)
    with pytest.raises(tk.InputError):
        time_scaling(t[::-1], np.zeros(10), 1, 1, 1)
    with pytest.raises(tk.InputError):
        time_scaling(t, np.full(10, np.nan), 1, 1, 1)
    with pytest.raises(tk.InputError):
        time_scaling(t, np.zeros((9, 2)), 1, 1, 1)
    with pytest.raises(tk.InputError):
        time_scaling(t[:4], np.zeros(4), 1, 1, 1)
    with pytest.raises(tk.InputError):
        time_scaling(t, np.zeros(10), 0.0, 1, 1)
    with pytest.raises(tk.InputError):
        time_scaling(t, np.zeros(10), 1, 1, 1, degree=7)
    res = time_scaling(t, np.zeros(10), 1, None, None)
    assert res.factor == 1.0


def test_limits_for_tfs_model():
    tfs = tk.load_tfs("2miwd")
    lim = limits_for(tfs, ["rx", "lz", "miwd_0_steer", "miwd_0_drive", "platform_x", "platform_yaw"])
    margin = tk.params.LIMITS.soft_limit_margin_m
    m = tfs.model
    rx = m.joints[m.getJointId("rx")]
    assert lim.max_position[0] == pytest.approx(m.upperPositionLimit[rx.idx_q] - margin)
    assert lim.min_position[1] == pytest.approx(tk.params.GEOMETRY.vertical_min_m + margin)
    assert np.all(np.isinf(lim.max_position[2:]))  # continuous joints and the platform are unbounded
    assert lim.max_velocity[0] == pytest.approx(m.velocityLimit[rx.idx_v])
    assert lim.max_acceleration[0] == tk.params.LIMITS.horizontal_accel_mps2
    assert lim.max_jerk[4] == tk.params.LIMITS.platform_jerk_mps3
    assert np.all(lim.max_velocity > 0) and np.all(lim.max_jerk > 0)
    hard = limits_for(tfs, ["rx"], soft_margin=0.0)
    assert hard.max_position[0] == pytest.approx(m.upperPositionLimit[rx.idx_q])
    with pytest.raises(tk.ModelError):
        limits_for(tfs, ["no_such_joint"])
    with pytest.raises(tk.InputError):
        limits_for(tfs, ["rx"], soft_margin=-1.0)
