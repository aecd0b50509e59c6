"""Kinematic Kalman filter: latency compensation, dropouts, spikes, angle wrap, bad input."""

import math

import numpy as np
import pytest

from tfs_kin.errors import InputError
from tfs_kin.estimation import KinematicFilter, filter_series, process_noise, transition


def test_transition_and_noise_are_consistent():
    # F(h1 + h2) = F(h1) F(h2) and Q is symmetric positive definite, for both orders
    for order in (1, 2):
        F = transition(0.03, order) @ transition(0.02, order)
        assert np.allclose(F, transition(0.05, order))
        Q = process_noise(0.05, order, 3.0)
        assert np.allclose(Q, Q.T)
        assert np.all(np.linalg.eigvalsh(Q) > 0.0)


def test_constant_velocity_target_is_tracked_through_latency():
    # a joint moving at 1.2 m/s seen by a 60 Hz camera with 30 ms latency and 1 mm noise
    rng = np.random.default_rng(0)
    tc = np.arange(0.0, 3.0, 1.0 / 60.0)
    truth = lambda t: np.stack([1.2 * t, 0.1 + 0.0 * t, 0.5 + 0.0 * t], axis=1)  # noqa: E731
    z = truth(tc) + rng.normal(0.0, 1e-3, (tc.size, 3))
    tq = np.arange(1.0, 3.0, 1e-3)
    p, v, flag = filter_series(tc, z, tq, latency_s=0.03, measurement_noise=1e-3, process_noise=0.5)
    err = np.linalg.norm(p - truth(tq), axis=1)
    # without latency compensation the lag alone would be 1.2 m/s * 30 ms = 36 mm at every tick
    assert np.sqrt(np.mean(err**2)) < 6e-3 and err.max() < 15e-3
    assert np.abs(v[:, 0] - 1.2).mean() < 0.08
    assert not flag.any()


def test_dropouts_flag_prediction_and_spikes_are_rejected():
    rng = np.random.default_rng(1)
    tc = np.arange(0.0, 2.0, 1.0 / 60.0)
    z = np.stack([0.8 * tc, 0.0 * tc], axis=1) + rng.normal(0.0, 5e-4, (tc.size, 2))
    z[40:55] = np.nan  # 0.25 s occlusion
    z[70] += [0.3, -0.2]  # one spike of 300 mm
    tq = np.arange(0.5, 2.0, 1e-3)
    p, _, flag = filter_series(tc, z, tq, measurement_noise=5e-4, stale_s=0.03)
    occl = (tq > tc[40] + 0.03) & (tq < tc[55])
    assert flag[occl].all() and not flag[(tq > tc[60]) & (tq < tc[70])].any()
    truth = np.stack([0.8 * tq, 0.0 * tq], axis=1)
    assert np.abs(p - truth).max() < 0.02  # the spike does not get through, prediction bridges the gap


def test_persistent_jump_reinitialises():
    kf = KinematicFilter(1, measurement_noise=1e-3, reinit_after=3)
    for k in range(30):
        kf.update(k / 60.0, [0.0])
    acc = [kf.update((30 + k) / 60.0, [1.0]) for k in range(3)]
    assert acc == [False, False, True]
    assert kf.predict(33 / 60.0)[0][0] == pytest.approx(1.0)


def test_angle_innovation_is_wrapped():
    kf = KinematicFilter(1, measurement_noise=1e-3, angle_dims=[0])
    kf.update(0.0, [math.pi - 0.01])
    assert kf.update(0.02, [-math.pi + 0.01])  # 0.02 rad apart, not 2 pi


def test_bad_input_is_typed():
    with pytest.raises(InputError):
        KinematicFilter(2, order=3)
    kf = KinematicFilter(2)
    with pytest.raises(InputError):
        kf.predict(0.0)
    with pytest.raises(InputError):
        kf.update(0.0, [1.0, 2.0, 3.0])
    assert not kf.update(0.0, [np.nan, 1.0])
    assert kf.update(0.0, [1.0, 2.0]) and not kf.update(-1.0, [1.0, 2.0])  # out of order: skipped
