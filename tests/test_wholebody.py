"""Whole-body QP tracker (issue 6): tracking, feed-forward, fallbacks, solvers, bad input."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import tfs_kin as tk
from tfs_kin.errors import InputError
from tfs_kin.params import LIMITS
from tfs_kin.wholebody import BeamTask, TargetPredictor, WholeBodyTracker

DT = 0.001


@pytest.fixture(scope="module")
def tfs():
    return tk.load_tfs()


def station_state(trk, tfs):
    q = tfs.neutral()
    torso = np.array(trk.nominal_torso(q))
    knee = pin.updateFramePlacement(tfs.model, tfs.data, tfs.frame_id("beam_center")) if False else None
    del knee
    pin.framesForwardKinematics(tfs.model, tfs.data, q)
    beam = tfs.data.oMf[tfs.frame_id("beam_center")].translation.copy()
    return q, torso, beam


def rollout(trk, tfs, q, targets, torsos, tvel=None, wvel=None):
    """Integrate the tracker's velocities; returns configurations, velocities and image errors (m)."""
    n = len(targets)
    qs, vs, errs = np.empty((n, len(q))), np.empty((n, tfs.model.nv)), np.empty((n, 2))
    for k in range(n):
        v = trk.step(
            q,
            targets[k],
            torsos[k],
            None if tvel is None else tvel[k],
            None if wvel is None else wvel[k],
        )
        errs[k] = trk.status.image_error_m
        q = pin.integrate(tfs.model, q, v * DT)
        qs[k], vs[k] = q, v
    return qs, vs, errs


def walk(speed_mps, accel_mps2, duration_s, offset, torso0):
    """Straight walk along world x: speed ramps up at accel then cruises. Returns t, torso, joint and rates."""
    t = np.arange(int(round(duration_s / DT))) * DT
    t_ramp = speed_mps / accel_mps2
    vel = np.minimum(accel_mps2 * t, speed_mps)
    pos = np.where(t < t_ramp, 0.5 * accel_mps2 * t**2, 0.5 * accel_mps2 * t_ramp**2 + speed_mps * (t - t_ramp))
    torso = np.tile(torso0, (len(t), 1))
    torso[:, 0] += pos
    joint = torso[:, :3].copy()
    joint[:, 2] = 0.0
    joint += offset
    wv = np.zeros((len(t), 3))
    wv[:, 0] = vel
    return t, torso, joint, wv.copy(), wv


def test_on_station_target_on_beam_gives_rest(tfs):
    trk = WholeBodyTracker(tfs, dt=DT)
    q, torso, beam = station_state(trk, tfs)
    v = trk.step(q, beam, torso)
    assert v.shape == (tfs.model.nv,)
    assert np.max(np.abs(v)) < 1e-9
    assert trk.status.mode == "ok" and trk.status.target_reachable


def test_tracks_joint_at_1p5_mps_with_submm_lag(tfs):
    """Subject ramps to 1.5 m/s; the knee (offset from the torso) moves at 1.5 m/s; steady lag <= 0.5 mm."""
    trk = WholeBodyTracker(tfs, dt=DT)
    q, torso0, beam = station_state(trk, tfs)
    offset = beam - np.r_[torso0[:2], 0.0] + np.array([0.03, 0.0, 0.02])
    _t, torsos, joints, jv, wv = walk(1.5, 0.75, 4.0, offset, torso0)
    qs, vs, errs = rollout(trk, tfs, q, joints, torsos, jv, wv)
    steady = np.linalg.norm(errs[-500:], axis=1)
    assert steady.max() <= 0.5e-3
    assert np.max(np.abs(vs[-500:, 0] - 1.5)) < 1e-3  # the platform carries the motion
    ax = tfs.q_index
    assert np.max(np.abs(qs[:, ax("rx")] - qs[:, ax("lx")])) <= 1e-9
    assert np.max(np.abs(qs[:, ax("rz")] - qs[:, ax("lz")])) <= 1e-9
    assert trk.report()["braking"] == 0


def test_feedforward_removes_proportional_lag(tfs):
    """Without the feed-forward the beam lags by about v / gain; with it the lag vanishes."""
    lags = {}
    for ff in (False, True):
        trk = WholeBodyTracker(tfs, dt=DT, steering=False)
        q, torso0, beam = station_state(trk, tfs)
        n = 400
        t = np.arange(n) * DT
        joints = np.tile(beam, (n, 1))
        joints[:, 2] += 0.3 * t  # vertical motion relative to a standing subject, 0.3 m/s
        jv = np.tile([0.0, 0.0, 0.3], (n, 1))
        trk.reset(velocity=np.array([0, 0, 0, 0, 0, 0.3, 0.3]))
        _, _, errs = rollout(trk, tfs, q, joints, np.tile(torso0, (n, 1)), jv if ff else None)
        lags[ff] = abs(errs[-1, 1])
    assert lags[False] == pytest.approx(0.3 / trk.beam.gain, rel=0.05)
    assert lags[True] < 1e-6


def test_predictor_fed_by_60hz_camera_and_50hz_laser_keeps_lag_small(tfs):
    trk = WholeBodyTracker(tfs, dt=DT)
    q, torso0, beam = station_state(trk, tfs)
    offset = beam - np.r_[torso0[:2], 0.0]
    t, torsos, joints, _, _ = walk(1.5, 0.75, 4.0, offset, torso0)
    cam = TargetPredictor(3, window=4)
    laser = TargetPredictor(3, window=4, angular=[False, False, True])
    latency = 0.010
    errs = []
    for k, tk_ in enumerate(t):
        # samples captured at 60 / 50 Hz arrive `latency` later, time-stamped with their capture time
        for pred, rate, series in ((cam, 60.0, joints), (laser, 50.0, torsos)):
            cap = math.floor((tk_ - latency) * rate) / rate
            if cap >= 0 and (pred.n_samples == 0 or cap > pred.last_time + 1e-12):
                pred.update(cap, series[int(round(cap / DT))])
        if cam.n_samples == 0 or laser.n_samples == 0:
            v = trk.step(q, joints[0], torsos[0])
        else:
            p, pv = cam.predict(tk_)
            w, wv = laser.predict(tk_)
            v = trk.step(q, p, w, pv, wv)
        q = pin.integrate(tfs.model, q, v * DT)
        if k + 1 < len(t):
            # true error after the tick, against the real joint position at that time
            pin.framesForwardKinematics(tfs.model, tfs.data, q)
            det = tfs.data.oMf[tfs.frame_id("xray_detector")]
            rel = det.rotation.T @ (joints[k + 1] - det.translation)
            errs.append((rel[0], rel[2]))
    steady = np.linalg.norm(np.array(errs[-500:]), axis=1)
    assert steady.max() <= 0.5e-3


def test_turning_platform_uses_steering_limiter(tfs):
    trk = WholeBodyTracker(tfs, dt=DT)
    if trk.steering is None:
        pytest.skip("tfs_kin.wheels not available")
    q, torso0, beam = station_state(trk, tfs)
    n = 3000
    torsos = np.tile(torso0, (n, 1))
    yaw_rate = 0.3
    torsos[:, 2] = yaw_rate * np.arange(n) * DT
    wv = np.tile([0.0, 0.0, yaw_rate], (n, 1))
    # torso turns on the spot: its point stays put, so the platform swings around it
    joints = np.tile(beam, (n, 1))
    qs, vs, errs = rollout(trk, tfs, q, joints, torsos, None, wv)
    assert trk.report()["steering_limited"] > 0  # wheels had to re-steer first
    assert trk.last_wheels is not None and len(trk.last_wheels.angles) == 2
    ax = tfs.q_index
    assert np.max(np.abs(qs[:, ax("rx")] - qs[:, ax("lx")])) <= 1e-9
    # the integrated steer joints follow the limiter's commanded angles
    k0 = tfs.q_index("miwd_0_steer")
    assert math.atan2(qs[-1, k0 + 1], qs[-1, k0]) == pytest.approx(float(trk.last_wheels.angles[0]), abs=1e-9)
    # the beam stays on the (static) joint while the platform swings round the torso
    assert np.max(np.linalg.norm(errs, axis=1)) < 1e-3
    assert abs(trk.status.platform_error[2]) < 0.3
    assert np.mean(vs[-1000:, 2]) == pytest.approx(yaw_rate, abs=0.1)


@pytest.mark.parametrize("solver", ["kkt", "osqp", "qpsolvers:proxqp"])
def test_solvers_agree_with_daqp(tfs, solver):
    rng = np.random.default_rng(3)
    trackers = {s: WholeBodyTracker(tfs, dt=DT, solver=s, steering=False) for s in ("daqp", solver)}
    q, torso0, beam = station_state(trackers["daqp"], tfs)
    for k in range(60):
        target = beam + rng.normal(scale=[0.05, 0.02, 0.05])
        torso = torso0 + rng.normal(scale=[0.05, 0.05, 0.05])
        tv = rng.normal(scale=0.5, size=3)
        vs = {s: t.step(q, target, torso, tv, (0.3, 0.0, 0.1)) for s, t in trackers.items()}
        assert np.allclose(vs["daqp"], vs[solver], atol=2e-6), k
        q = pin.integrate(tfs.model, q, vs["daqp"] * DT)
        for t in trackers.values():
            t.reset(velocity=vs["daqp"])


def test_nan_and_malformed_inputs_raise(tfs):
    trk = WholeBodyTracker(tfs, dt=DT)
    q, torso, beam = station_state(trk, tfs)
    with pytest.raises(InputError, match="joint_target"):
        trk.step(q, (np.nan, 0.0, 0.5), torso)
    with pytest.raises(InputError, match="torso_velocity"):
        trk.step(q, beam, torso, None, (0.0, np.inf, 0.0))
    with pytest.raises(InputError, match="3 numbers"):
        trk.step(q, (1.0, 2.0), torso)
    with pytest.raises(InputError, match="shape"):
        trk.step(q[:-1], beam, torso)
    bad_q = q.copy()
    bad_q[2] = 2.0
    with pytest.raises(InputError, match="unit length"):
        trk.step(bad_q, beam, torso)
    with pytest.raises(InputError):
        trk.step(np.full_like(q, np.nan), beam, torso)
    with pytest.raises(InputError, match="unknown solver"):
        WholeBodyTracker(tfs, solver="simplex")
    with pytest.raises(InputError, match="dt"):
        WholeBodyTracker(tfs, dt=-1.0)
    with pytest.raises(InputError, match="gain"):
        BeamTask(gain=-1.0)
    with pytest.raises(InputError, match="steering"):
        WholeBodyTracker(tfs, steering="maybe")


def test_conflicting_limits_raise(tfs):
    with pytest.raises(InputError, match="conflict"):
        WholeBodyTracker(tfs, travel_m={"rx": (0.2, 0.1)})
    with pytest.raises(InputError, match="do not overlap"):
        WholeBodyTracker(tfs, travel_m={"rx": (-0.3, -0.1), "lx": (0.0, 0.3)})
    with pytest.raises(InputError, match="unknown axis"):
        WholeBodyTracker(tfs, travel_m={"ry": (0.0, 0.1)})


def test_unreachable_target_is_flagged_and_limits_hold(tfs):
    trk = WholeBodyTracker(tfs, dt=DT)
    q, torso, beam = station_state(trk, tfs)
    target = beam + np.array([0.0, 0.0, 3.0])  # far above the vertical travel
    n = 1500
    qs, vs, _ = rollout(trk, tfs, q, np.tile(target, (n, 1)), np.tile(torso, (n, 1)))
    assert not trk.status.target_reachable
    assert trk.report()["unreachable"] == n
    iz = tfs.q_index("rz")
    hi = tfs.model.upperPositionLimit[iz] - LIMITS.soft_limit_margin_m
    assert qs[:, iz].max() <= hi + 1e-12
    assert qs[-1, iz] == pytest.approx(hi, abs=1e-3)  # parked at the soft limit, as close as it can get
    assert np.max(np.abs(qs[:, iz] - qs[:, tfs.q_index("lz")])) <= 1e-9


def test_state_that_cannot_stop_in_time_brakes(tfs):
    trk = WholeBodyTracker(tfs, dt=DT, steering=False)
    q, torso, beam = station_state(trk, tfs)
    ix, jx = tfs.q_index("rx"), tfs.q_index("lx")
    hi = tfs.model.upperPositionLimit[ix] - LIMITS.soft_limit_margin_m
    q[ix] = q[jx] = hi - 0.01  # 10 mm from the soft limit at 1.2 m/s: needs 90 mm to stop
    trk.reset(velocity=np.array([0, 0, 0, 1.2, 1.2, 0, 0]))
    v = trk.step(q, beam, torso)
    assert trk.status.mode == "braking"
    iv = tfs.v_index("rx")
    assert v[iv] == pytest.approx(1.2 - LIMITS.horizontal_accel_mps2 * DT)
    assert v[iv] == v[tfs.v_index("lx")]
    assert trk.report()["braking"] == 1


def test_misaligned_start_is_closed_within_limits(tfs):
    trk = WholeBodyTracker(tfs, dt=DT, steering=False)
    q, torso, beam = station_state(trk, tfs)
    q[tfs.q_index("lx")] += 0.004  # 4 mm misalignment: closing it in one tick would break the accel limit
    n = 200
    qs, vs, _ = rollout(trk, tfs, q, np.tile(beam, (n, 1)), np.tile(torso, (n, 1)))
    dev = np.abs(qs[:, tfs.q_index("rx")] - qs[:, tfs.q_index("lx")])
    assert trk.report()["relaxed"] > 0
    assert dev[-1] <= 1e-12
    acc = np.abs(np.diff(vs[:, tfs.v_index("lx")])) / DT
    assert acc.max() <= LIMITS.horizontal_accel_mps2 * (1 + 1e-9)


def test_predictor_constant_velocity_and_dropout():
    pred = TargetPredictor(2, window=3, max_extrapolation_s=0.05)
    with pytest.raises(InputError):
        pred.predict(0.0)
    for k in range(5):
        pred.update(k / 60.0, [1.0 + 2.0 * k / 60.0, -0.5 * k / 60.0])
    p, v = pred.predict(5 / 60.0)
    assert np.allclose(v, [2.0, -0.5]) and np.allclose(p, [1.0 + 2.0 * 5 / 60, -0.5 * 5 / 60])
    p_late, v_late = pred.predict(4 / 60.0 + 1.0)  # long dropout: hold, no extrapolation
    assert np.allclose(v_late, 0.0)
    assert np.allclose(p_late, [1.0 + 2.0 * (4 / 60 + 0.05), -0.5 * (4 / 60 + 0.05)])
    with pytest.raises(InputError):
        pred.update(0.01, [0.0, 0.0])  # time going backwards
    with pytest.raises(InputError):
        pred.update(1.0, [np.nan, 0.0])
    yaw = TargetPredictor(1, angular=[True])
    yaw.update(0.0, [math.pi - 0.01])
    yaw.update(0.1, [-math.pi + 0.01])  # crossed the +-pi seam
    assert yaw.predict(0.1)[1][0] == pytest.approx(0.2)


def test_four_miwd_variant_and_drive_channel_limit():
    """The 4-MIWD platform works; a drive channel model bounds the platform acceleration by C u_sat - b v."""
    from types import SimpleNamespace

    tfs4 = tk.load_tfs("4miwd")
    channel = SimpleNamespace(mass_kg=792.0, force_per_volt_n=792.0 * 0.05, damping_n_s_per_m=792.0 * 0.2,
                              saturation_v=(-10.0, 10.0))  # C u_sat = 0.5 m/s^2, b = 0.2 1/s
    trk = WholeBodyTracker(tfs4, dt=DT, drive_channel=channel)
    assert len(trk.platform_limits.wheel_xy) == 4
    q, torso, beam = station_state(trk, tfs4)
    n = 600
    torsos = np.tile(torso, (n, 1))
    torsos[:, 0] += 0.5  # the subject stands 0.5 m further ahead: the platform must catch up
    qs, vs, _ = rollout(trk, tfs4, q, np.tile(beam + [0.5, 0, 0], (n, 1)), torsos)
    acc = np.diff(vs[:, 0]) / DT
    speed = vs[:-1, 0]
    assert np.all(acc <= 0.5 - 0.2 * speed + 1e-6)  # accelerating: a <= C u_sat - b v
    assert acc.max() > 0.3  # and the bound is what limits it
    assert np.max(np.abs(qs[:, tfs4.q_index("rx")] - qs[:, tfs4.q_index("lx")])) <= 1e-9
    with pytest.raises(InputError, match="drive_channel"):
        WholeBodyTracker(tfs4, drive_channel=object())


def test_far_target_does_not_drag_the_platform_off_the_torso(tfs):
    """A glitched target 10 m ahead: the beam's correction is bounded, so the platform stays near station."""
    trk = WholeBodyTracker(tfs, dt=DT)
    q, torso, beam = station_state(trk, tfs)
    n = 2000
    qs, _, _ = rollout(trk, tfs, q, np.tile(beam + [10.0, 0.0, 0.0], (n, 1)), np.tile(torso, (n, 1)))
    assert abs(trk.status.platform_error[0]) < 0.2
    assert trk.report()["unreachable"] == n
    ix = tfs.q_index("rx")
    assert qs[:, ix].max() <= tfs.model.upperPositionLimit[ix] - LIMITS.soft_limit_margin_m + 1e-12
