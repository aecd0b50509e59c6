"""Property tests of the whole-body QP's hard constraints (issue 6 acceptance).

1. The constraint layer (the exact functions the tracker uses) over 10^5 random moving-target sequences at once,
   vectorised: any command inside the boxes keeps the alignment equalities to 1e-9 m and every axis inside its
   travel, speed and acceleration limits (braking-distance awareness makes the boxes recursively feasible).
2. The per-tick scalar versions equal the vectorised ones.
3. Closed-loop kinematic rollouts of the real tracker on random moving targets (some out of reach).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tfs_kin as tk
from tfs_kin.wholebody import WholeBodyTracker
from tfs_kin.wholebody.constraints import Alignment

DT = 0.001


@pytest.fixture(scope="module")
def tfs():
    return tk.load_tfs()


@pytest.fixture(scope="module")
def tracker(tfs):
    return WholeBodyTracker(tfs, dt=DT, steering=False)


def test_constraint_layer_over_1e5_random_sequences(tracker):
    rng = np.random.default_rng(20260616)
    lim = tracker.axis_limits
    align = Alignment(DT)
    n, ticks = 100_000, 100
    lo_m, hi_m = lim.lower_m, lim.upper_m
    vmax, amax = lim.speed_mps, lim.accel_mps2
    # random feasible start: velocity first, then a position from which that velocity can still stop
    v = rng.uniform(-1.0, 1.0, (n, 4)) * vmax
    v[:, 1], v[:, 3] = v[:, 0], v[:, 2]
    stop = v**2 / (2.0 * amax) + np.abs(v) * DT
    q = rng.uniform(lo_m + stop, hi_m - stop)
    q[:, 1], q[:, 3] = q[:, 0], q[:, 2]
    q[:, 1] += rng.normal(scale=1e-7, size=n)  # a sensor-size misalignment the equality closes in one tick
    mode = rng.integers(0, 3, n)  # 0: push to the upper bound, 1: lower, 2: random inside
    worst_align = worst_over = worst_speed = worst_acc = 0.0
    empty = 0
    for k in range(ticks):
        flip = rng.random(n) < 0.03
        mode[flip] = rng.integers(0, 3, int(flip.sum()))
        lo, hi = lim.bounds(q, v, DT)
        drift = align.drift_velocity(q)
        zlo, zhi = Alignment.reduce_bounds(lo, hi, drift)
        empty += int(np.count_nonzero(zlo > zhi + 1e-15))
        frac = rng.random((n, 2))
        frac[mode == 0] = 1.0
        frac[mode == 1] = 0.0
        z = zlo + frac * (zhi - zlo)
        u = Alignment.expand_axes(z, drift)
        worst_speed = max(worst_speed, float(np.max(np.abs(u) / vmax)))
        worst_acc = max(worst_acc, float(np.max(np.abs(u - v) / (amax * DT))))
        q = q + u * DT
        v = u
        worst_over = max(worst_over, float(np.max(np.maximum(q - hi_m, lo_m - q))))
        if k >= 1:
            worst_align = max(worst_align, float(np.max(Alignment.residual_m(q))))
    assert empty == 0
    assert worst_align <= 1e-9
    assert worst_over <= 1e-12  # never beyond the (soft) travel
    assert worst_speed <= 1.0 + 1e-12
    assert worst_acc <= 1.0 + 1e-9
    # the adversarial sequences do reach the travel limits (the braking bound is what held them)
    assert np.max(q) > hi_m.min() - 1e-3


def test_scalar_tick_bounds_equal_vectorised(tracker):
    rng = np.random.default_rng(5)
    lim, plim = tracker.axis_limits, tracker.platform_limits
    q = rng.uniform(lim.lower_m - 0.05, lim.upper_m + 0.05, (10_000, 4))
    v = rng.uniform(-2.0, 2.0, (10_000, 4))
    lo, hi = lim.bounds(q, v, DT)
    t = rng.uniform(-2.0, 2.0, (10_000, 3))
    plo, phi = plim.box(t, DT)
    for i in range(0, 10_000, 97):
        slo, shi = lim.bounds_tick(q[i].tolist(), v[i].tolist(), DT)
        assert np.allclose(slo, lo[i], rtol=0, atol=1e-15) and np.allclose(shi, hi[i], rtol=0, atol=1e-15)
        sp_lo, sp_hi = plim.box_tick(t[i].tolist(), DT)
        assert np.allclose(sp_lo, plo[i], rtol=0, atol=1e-15) and np.allclose(sp_hi, phi[i], rtol=0, atol=1e-15)


@pytest.mark.parametrize("steering", [False, "auto"])
def test_tracker_rollouts_random_moving_targets_respect_limits(tfs, steering):
    rng = np.random.default_rng(11 if steering else 12)
    trk = WholeBodyTracker(tfs, dt=DT, steering=steering)
    model = tfs.model
    lim, plim = trk.axis_limits, trk.platform_limits
    iq = [tfs.q_index(a) for a in ("rx", "lx", "rz", "lz")]
    iv = [tfs.v_index(a) for a in ("rx", "lx", "rz", "lz")]
    maps = plim.wheel_maps()
    worst = {"align": 0.0, "travel": 0.0, "speed": 0.0, "acc": 0.0, "plat": 0.0, "wheel": 0.0, "pacc": 0.0}
    n_seq, ticks = 40, 250
    for _ in range(n_seq):
        q = tfs.neutral()
        q[0:2] = rng.normal(scale=0.5, size=2)
        yaw = rng.uniform(-np.pi, np.pi)
        q[2:4] = np.cos(yaw), np.sin(yaw)
        x0, z0 = rng.uniform(lim.lower_m[0], lim.upper_m[0]), rng.uniform(lim.lower_m[2], lim.upper_m[2])
        q[iq] = (x0, x0, z0, z0)
        trk.reset(q=q)
        torso = np.array(trk.nominal_torso(q)) + rng.normal(scale=[0.1, 0.1, 0.2])
        pin.framesForwardKinematics(model, tfs.data, q)
        joint = tfs.data.oMf[tfs.frame_id("beam_center")].translation + rng.normal(scale=0.1, size=3)
        if rng.random() < 0.2:
            joint[2] += 2.0  # beyond the vertical travel
        jv = rng.normal(scale=1.0, size=3)
        tv = np.r_[rng.normal(scale=0.7, size=2), rng.normal(scale=0.3)]
        v_prev = np.zeros(model.nv)
        for _k in range(ticks):
            if rng.random() < 0.02:  # the target changes its motion abruptly
                jv = rng.normal(scale=1.0, size=3)
            v = trk.step(q, joint, torso, jv, tv)
            q = pin.integrate(model, q, v * DT)
            joint = joint + jv * DT
            torso = torso + tv * DT
            qa, va, dva = q[iq], v[iv], (v - v_prev)[iv]
            worst["align"] = max(worst["align"], abs(qa[0] - qa[1]), abs(qa[2] - qa[3]))
            worst["travel"] = max(worst["travel"], float(np.max(np.maximum(qa - lim.upper_m, lim.lower_m - qa))))
            worst["speed"] = max(worst["speed"], float(np.max(np.abs(va) / lim.speed_mps)))
            worst["acc"] = max(worst["acc"], float(np.max(np.abs(dva) / (lim.accel_mps2 * DT))))
            worst["plat"] = max(worst["plat"], float(np.hypot(v[0], v[1])) / plim.speed_mps,
                                abs(v[2]) / plim.yaw_rate_rps)
            worst["wheel"] = max(worst["wheel"], float(np.max(np.linalg.norm(maps @ v[:3], axis=1)))
                                 / plim.drive_speed_mps)
            if not steering:
                dv = v[:3] - v_prev[:3]
                worst["pacc"] = max(worst["pacc"], float(np.max(np.abs(dv[:2]))) / (plim.accel_mps2 * DT),
                                    abs(dv[2]) / (plim.yaw_accel_rps2 * DT))
            v_prev = v
    assert trk.report()["braking"] == 0
    assert worst["align"] <= 1e-9
    assert worst["travel"] <= 1e-12
    assert worst["speed"] <= 1.0 + 1e-9
    assert worst["acc"] <= 1.0 + 1e-6
    assert worst["plat"] <= 1.0 + 1e-6
    assert worst["wheel"] <= 1.0 + 1e-6
    assert worst["pacc"] <= 1.0 + 1e-6


def test_axis_resolve_is_the_exact_box_qp(tracker):
    """The 2-variable re-solve (platform twist fixed by the wheels) equals DAQP on random box QPs."""
    import daqp

    rng = np.random.default_rng(8)
    for _ in range(300):
        m = rng.normal(size=(5, 5))
        H = m @ m.T + 0.1 * np.eye(5)
        g = rng.normal(size=5)
        lo = rng.uniform(-1.0, 0.0, 5)
        hi = lo + rng.uniform(0.01, 1.0, 5)
        tracker._zlo[:], tracker._zhi[:] = lo, hi
        twist = rng.normal(size=3)
        got = tracker._solve_axes(H, g, np.zeros(5), tuple(twist))
        ga = g[3:] + H[3:, :3] @ twist
        ref, _, flag, _ = daqp.solve(np.ascontiguousarray(H[3:, 3:]), ga, np.zeros((0, 2)), hi[3:], lo[3:],
                                     np.zeros(2, dtype=np.int32))
        assert flag == 1
        assert np.allclose(got, ref, atol=1e-9)
