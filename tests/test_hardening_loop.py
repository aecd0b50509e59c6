"""Closed-loop hardening (issue 10 part 4): the estimator + whole-body QP driven by corrupted sensor streams.

A subject (synthetic gait) is measured by a 60 Hz joint stream and a 50 Hz torso stream with latency; the
streams are corrupted (NaN frames, 0.3-0.5 m spikes, dropout runs, backward clock jumps). The 1 kHz loop fuses
them with :class:`tfs_kin.estimation.KinematicFilter` and commands :class:`tfs_kin.wholebody.WholeBodyTracker`;
the configuration is integrated kinematically (pinocchio ``integrate``). Asserted at every tick:

* the command is finite and within every velocity limit (platform speed, yaw rate, axis speeds);
* the axis acceleration between ticks stays within the tracker's limits;
* the source and detector stay aligned (x and z of ``xray_source`` and ``xray_detector`` in the base frame);
* the axes stay within their travel;
and the RMS distance of the joint from the beam line stays comparable to the clean run (the loop did not give up).
Streams are drawn from a seeded generator; hypothesis picks the corruption rates (bounded examples).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tfs_kin as tk
import tfs_kin.estimation
from tfs_kin.errors import TfsKinError

DT = 0.001
DURATION_S = 1.5
CAMERA_HZ, CAMERA_LATENCY_S = 60.0, 0.025
LASER_HZ, LASER_LATENCY_S = 50.0, 0.010


@functools.cache
def _setup():
    tfs = tk.load_tfs("2miwd")
    trk = tk.wholebody.WholeBodyTracker(tfs, dt=DT)
    q0 = tfs.neutral()
    torso0 = np.asarray(trk.nominal_torso(q0), dtype=float)
    rec = tk.motion.synthetic("gait", height_in=66, seed=0)
    xy, yaw = tk.motion.sensors.torso_pose(rec)
    shift = np.array([torso0[0] - xy[0, 0], torso0[1] - xy[0, 1]])  # subject starts on station
    knee = rec.joints["knee_left"] + np.r_[shift, 0.0]
    return tfs, q0, rec.time, knee, xy + shift, yaw + torso0[2]


def _truth(t):
    _, _, time, knee, xy, yaw = _setup()
    joint = np.array([np.interp(t, time, knee[:, i]) for i in range(3)])
    torso = np.array([np.interp(t, time, xy[:, 0]), np.interp(t, time, xy[:, 1]), np.interp(t, time, yaw)])
    return joint, torso


def _stream(rate_hz, latency_s, which, rng, nan_p, spike_p, drop_p, jump_p):
    """(t_available, t_capture, z) of one corrupted sensor stream, sorted by availability."""
    t_cap = np.arange(0.0, DURATION_S, 1.0 / rate_hz)
    z = np.array([_truth(t)[which] for t in t_cap])
    n = len(t_cap)
    z = z + rng.normal(0.0, 1e-3, z.shape)
    stamp = t_cap.copy()
    nan = rng.random(n) < nan_p
    z[nan] = np.nan
    spike = rng.random(n) < spike_p
    z[spike] += rng.choice([-1.0, 1.0], (spike.sum(), z.shape[1])) * rng.uniform(0.3, 0.5, (spike.sum(), 1))
    drop = np.zeros(n, dtype=bool)
    for s in np.flatnonzero(rng.random(n) < drop_p):  # dropout runs of 3-15 frames
        drop[s : s + rng.integers(3, 16)] = True
    jump = rng.random(n) < jump_p  # the sensor clock jumps back by 0.05-0.5 s for one frame
    stamp[jump] -= rng.uniform(0.05, 0.5, jump.sum())
    keep = ~drop
    return t_cap[keep] + latency_s, stamp[keep], z[keep]


def _filters():
    joint = tfs_kin.estimation.KinematicFilter(3, process_noise=20.0, measurement_noise=1e-3, gate_floor=0.05)
    torso = tfs_kin.estimation.KinematicFilter(
        3, process_noise=0.05, measurement_noise=2e-3, angle_dims=(2,), gate_floor=0.05
    )
    return joint, torso


def run_loop(seed, nan_p=0.0, spike_p=0.0, drop_p=0.0, jump_p=0.0):
    """Run the corrupted loop; assert the per-tick invariants; return the RMS joint-to-beam-line distance (m)."""
    tfs, q, *_ = _setup()
    trk = tk.wholebody.WholeBodyTracker(tfs, dt=DT)
    lim = trk.limits
    rng = np.random.default_rng(seed)
    cam = _stream(CAMERA_HZ, CAMERA_LATENCY_S, 0, rng, nan_p, spike_p, drop_p, jump_p)
    las = _stream(LASER_HZ, LASER_LATENCY_S, 1, rng, nan_p, spike_p, drop_p, jump_p)
    jf, tf = _filters()
    joint0, torso0 = _truth(0.0)
    jf.update(-0.02, joint0)  # the operator starts the loop with the subject on station
    tf.update(-0.02, torso0)
    ic = il = 0
    iv = {j: tfs.v_index(j) for j in ("rx", "lx", "rz", "lz")}
    iq = {j: tfs.q_index(j) for j in ("rx", "lx", "rz", "lz")}
    v_prev = np.zeros(tfs.model.nv)
    src, det = tfs.frame_id("xray_source"), tfs.frame_id("xray_detector")
    data = tfs.model.createData()
    err = []
    for k in range(int(round(DURATION_S / DT))):
        t = k * DT
        for (t_av, stamp, z), f, idx in ((cam, jf, "c"), (las, tf, "l")):
            i = ic if idx == "c" else il
            while i < len(t_av) and t_av[i] <= t:
                try:
                    f.update(stamp[i], z[i])
                except TfsKinError:
                    pass  # a rejected sample must never stop the loop
                i += 1
            if idx == "c":
                ic = i
            else:
                il = i
        p_j, v_j = jf.predict(t)
        p_t, v_t = tf.predict(t)
        v = trk.step(q, p_j, p_t, joint_velocity=v_j, torso_velocity=v_t)
        v = np.asarray(v, dtype=float)
        assert v.shape == (tfs.model.nv,) and np.all(np.isfinite(v)), (t, v)
        assert math.hypot(v[0], v[1]) <= lim.platform_speed_mps + 1e-6, (t, v[:2])
        assert abs(v[2]) <= lim.platform_yaw_rate_rps + 1e-6, (t, v[2])
        for j, vmax, amax in (
            ("rx", lim.horizontal_speed_mps, lim.horizontal_accel_mps2),
            ("lx", lim.horizontal_speed_mps, lim.horizontal_accel_mps2),
            ("rz", lim.vertical_speed_mps, lim.vertical_accel_mps2),
            ("lz", lim.vertical_speed_mps, lim.vertical_accel_mps2),
        ):
            assert abs(v[iv[j]]) <= vmax + 1e-6, (t, j, v[iv[j]])
            assert abs(v[iv[j]] - v_prev[iv[j]]) <= amax * DT * (1 + 1e-6) + 1e-9, (t, j, v[iv[j]], v_prev[iv[j]])
        v_prev = v
        q = pin.integrate(tfs.model, q, v * DT)
        for j in ("rx", "lx", "rz", "lz"):
            lo, hi = tfs.model.lowerPositionLimit[iq[j]], tfs.model.upperPositionLimit[iq[j]]
            assert lo - 1e-6 <= q[iq[j]] <= hi + 1e-6, (t, j, q[iq[j]])
        pin.framesForwardKinematics(tfs.model, data, q)
        base = data.oMf[tfs.frame_id("base_link")]
        d = base.actInv(data.oMf[src]).translation - base.actInv(data.oMf[det]).translation
        assert abs(d[0]) <= 1e-4 and abs(d[2]) <= 1e-4, (t, d)  # source and detector aligned (0.1 mm)
        # distance of the true joint from the beam line (the beam runs along base y): x and z in the base frame
        rel = base.actInv(_truth(t + DT)[0]) - base.actInv(data.oMf[tfs.frame_id("beam_center")].translation)
        err.append(math.hypot(rel[0], rel[2]))
    return float(np.sqrt(np.mean(np.square(err))))


@functools.cache
def clean_error_m():
    return run_loop(seed=0)


def test_clean_loop_tracks():
    """Sanity of the harness: with clean streams the beam follows the knee (the invariants are not vacuous)."""
    assert clean_error_m() < 0.08


@pytest.mark.parametrize(
    "corruption",
    [
        {"nan_p": 0.3},
        {"spike_p": 0.1},
        {"drop_p": 0.05},
        {"jump_p": 0.1},
        {"nan_p": 0.1, "spike_p": 0.05, "drop_p": 0.03, "jump_p": 0.05},
    ],
    ids=["nan-frames", "spikes", "dropouts", "clock-jumps-back", "everything"],
)
def test_corrupted_streams_keep_commands_safe(corruption):
    err = run_loop(seed=1, **corruption)
    assert err < clean_error_m() + 0.03, f"RMS {err * 1e3:.0f} mm from the beam (clean {clean_error_m() * 1e3:.0f} mm)"


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    nan_p=st.floats(0.0, 0.5),
    spike_p=st.floats(0.0, 0.2),
    drop_p=st.floats(0.0, 0.1),
    jump_p=st.floats(0.0, 0.2),
)
def test_random_corruption_property(seed, nan_p, spike_p, drop_p, jump_p):
    run_loop(seed, nan_p, spike_p, drop_p, jump_p)
