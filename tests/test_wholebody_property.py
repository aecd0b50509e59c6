"""Property tests of the whole-body QP's hard constraints (issue 6 acceptance).

1. The constraint layer (the exact functions the tracker uses) over 10^5 random moving-target sequences at once,
   vectorised: any command inside the boxes keeps the alignment equalities to 1e-9 m and every axis inside its
   travel, speed and acceleration limits (braking-distance awareness makes the boxes recursively feasible).
2. The per-tick scalar versions equal the vectorised ones.
3. Closed-loop kinematic rollouts of the real tracker on random moving targets (some out of reach): 10^5
   random moving-target sequences of 10 ticks from random reachable states (near-limit states, fast targets
   included) on the compiled tick, every tick checked, plus 40 long rollouts of 250 ticks (with and without the
   wheels' SteeringLimiter).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tfs_kin as tk
from tfs_kin.wholebody import WholeBodyTracker
from tfs_kin.wholebody import kernels as K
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


def _random_starts(rng, trk, n):
    """n random reachable tracker states, vectorised: axis velocities (40 % within 2 % of the speed limit) and
    positions from which those velocities can still stop inside the travel (30 % exactly on that braking
    boundary, less 1e-9 m), aligned pairs (10 % with a 1e-8 m sensor-size misalignment), platform twists
    inside every speed row of the QP (20 % on the boundary), base poses anywhere. Returns (u0 (n, 7), axes
    (n, 4), base (n, 3) x, y, yaw, misaligned (n,))."""
    lim, plim = trk.axis_limits, trk.platform_limits
    vmax, amax, lo, hi = lim.speed_mps, lim.accel_mps2, lim.lower_m, lim.upper_m
    pair_v = np.minimum(vmax[[0, 2]], vmax[[1, 3]])
    pair_a = np.minimum(amax[[0, 2]], amax[[1, 3]])
    pair_lo, pair_hi = np.maximum(lo[[0, 2]], lo[[1, 3]]), np.minimum(hi[[0, 2]], hi[[1, 3]])
    frac_v = rng.uniform(-1.0, 1.0, (n, 2))
    near = rng.random((n, 2)) < 0.4
    frac_v[near] = np.sign(frac_v[near]) * rng.uniform(0.98, 1.0, int(near.sum()))
    v = frac_v * pair_v
    stop = v**2 / (2.0 * pair_a) + np.abs(v) * DT + 1e-9  # distance needed to stop after this tick
    q_lo = pair_lo + np.where(v < 0.0, stop, 1e-9)
    q_hi = pair_hi - np.where(v > 0.0, stop, 1e-9)
    frac_q = rng.random((n, 2))
    edge = rng.random((n, 2)) < 0.3
    frac_q[edge] = (v[edge] > 0.0).astype(float)  # on the boundary the motion approaches
    qp = q_lo + frac_q * (q_hi - q_lo)
    axes = qp[:, [0, 0, 1, 1]].copy()
    misaligned = rng.random(n) < 0.1
    axes[misaligned, 1] += rng.choice([-1e-8, 1e-8], int(misaligned.sum()))
    u0 = np.zeros((n, 7))
    u0[:, 3:] = v[:, [0, 0, 1, 1]]
    # platform twist: a random direction scaled inside every speed row (G t <= h) of the QP
    g_speed = trk._G[: 8 + 8 * len(plim.wheel_xy), :3]
    h_speed = trk._h[: 8 + 8 * len(plim.wheel_xy)]
    d = rng.normal(size=(n, 3)) * [1.0, 1.0, 0.5]
    d[rng.random(n) < 0.2] = 0.0  # some start at rest
    gd = d @ g_speed.T
    room = np.where(gd > 0.0, h_speed / np.where(gd > 0.0, gd, 1.0), np.inf).min(axis=1)
    room = np.minimum(room, plim.yaw_rate_rps / np.maximum(np.abs(d[:, 2]), 1e-300))
    scale = rng.random(n)
    scale[rng.random(n) < 0.2] = 1.0 - 1e-9
    u0[:, :3] = d * np.where(np.isfinite(room), room, 0.0)[:, None] * scale[:, None]
    base = np.column_stack((rng.normal(scale=3.0, size=(n, 2)), rng.uniform(-np.pi, np.pi, n)))
    return u0, axes, base, misaligned


def test_real_tracker_over_1e5_random_moving_target_sequences(tfs):
    """The REAL tracker (compiled tick, steering off: the wheels' own tests cover the limiter) over 10^5 random
    moving-target sequences of 10 ticks each; on every tick: alignment <= 1e-9 m, every axis within its travel,
    speed and acceleration limits, the platform within its speed, yaw-rate and acceleration limits, every MIWD
    within its drive speed and acceleration, finite output, and never a fallback to braking from these
    reachable states. One tracker, reset between sequences; the draws and the checks are vectorised."""
    trk = WholeBodyTracker(tfs, dt=DT, steering=False)
    n_seq = 100_000 if trk.fast_path else 2_000  # the generic path is several times slower per tick
    if not K.HAVE_NUMBA:
        assert not trk.fast_path
    rng = np.random.default_rng(20261217)
    model = tfs.model
    lim, plim = trk.axis_limits, trk.platform_limits
    iq = np.array([tfs.q_index(a) for a in ("rx", "lx", "rz", "lz")])
    cols = trk.layout.u_cols
    maps = plim.wheel_maps()
    vmax, amax = lim.speed_mps, lim.accel_mps2
    q_home = tfs.neutral()
    # beam centre (on the detector carriage: moves with lx, lz) and on-station torso offsets in base_link
    c0 = tfs.frame_placement(q_home, "beam_center").translation - q_home[iq[[1, 1, 3]]] * [1.0, 0.0, 1.0]
    d_torso = np.array(trk.nominal_torso(q_home)[:2])
    worst = dict.fromkeys(("align", "travel", "speed", "acc", "plat", "yaw", "pacc", "yacc", "wheel", "wacc"), 0.0)
    ticks_total = 0
    chunk = 10_000
    for s0 in range(0, n_seq, chunk):
        m = min(chunk, n_seq - s0)
        u0, axes, base, misaligned = _random_starts(rng, trk, m)
        n_ticks = np.full(m, 10)
        starts = np.concatenate(([0], np.cumsum(n_ticks)))
        rows = int(starts[-1])
        seq = np.repeat(np.arange(m), n_ticks)
        k_dt = (np.arange(rows) - starts[seq]) * DT
        Q0 = np.tile(q_home, (m, 1))
        cy, sy = np.cos(base[:, 2]), np.sin(base[:, 2])
        Q0[:, 0], Q0[:, 1], Q0[:, 2], Q0[:, 3] = base[:, 0], base[:, 1], cy, sy
        Q0[:, iq] = axes
        # targets: the joint near the beam centre (15 % out of reach), moving at up to 3 m/s; the torso near
        # its on-station pose, walking at up to 2 m/s and turning
        local = c0 + axes[:, [1, 1, 3]] * [1.0, 0.0, 1.0]
        beam = np.column_stack((base[:, 0] + cy * local[:, 0] - sy * local[:, 1],
                                base[:, 1] + sy * local[:, 0] + cy * local[:, 1], local[:, 2]))
        torso = np.column_stack((base[:, 0] + cy * d_torso[0] - sy * d_torso[1],
                                 base[:, 1] + sy * d_torso[0] + cy * d_torso[1], base[:, 2]))
        if s0 == 0:  # the closed forms above are the model's frame and the tracker's nominal torso
            for s in range(5):
                assert np.allclose(beam[s], tfs.frame_placement(Q0[s], "beam_center").translation, atol=1e-12)
                assert np.allclose(torso[s], trk.nominal_torso(Q0[s]), atol=1e-12)
        joint_off = rng.normal(scale=[0.1, 0.05, 0.1], size=(m, 3))
        far = rng.random(m) < 0.15
        joint_off[far] += rng.choice([-1.0, 1.0], (int(far.sum()), 1)) * [0.0, 0.0, 1.5]
        jvel = rng.normal(scale=1.0, size=(m, 3))
        fast = rng.random(m) < 0.2
        jvel[fast] *= 3.0 / np.linalg.norm(jvel[fast], axis=1, keepdims=True)
        tvel = np.column_stack((rng.normal(scale=0.7, size=(m, 2)), rng.normal(scale=0.3, size=m)))
        tvel[fast, :2] *= 2.0 / np.maximum(np.linalg.norm(tvel[fast, :2], axis=1, keepdims=True), 1e-12)
        JOINT = (beam + joint_off)[seq] + k_dt[:, None] * jvel[seq]
        TORSO = (torso + rng.normal(scale=[0.1, 0.1, 0.2], size=(m, 3)))[seq] + k_dt[:, None] * tvel[seq]
        V = np.empty((rows, model.nv))
        Q = np.empty((rows, model.nq))
        step, integrate = trk.step, pin.integrate
        for s in range(m):
            q = Q0[s]
            trk.reset(velocity=u0[s])
            jv, tv = jvel[s], tvel[s]
            for r in range(starts[s], starts[s + 1]):
                v = step(q, JOINT[r], TORSO[r], jv, tv)
                q = integrate(model, q, v * DT)
                V[r] = v
                Q[r] = q
        ticks_total += rows
        assert np.all(np.isfinite(V)) and np.all(np.isfinite(Q))
        U, qa = V[:, cols], Q[:, iq]
        PREV = np.empty_like(U)
        PREV[1:] = U[:-1]
        PREV[starts[:-1]] = u0
        dU = U - PREV
        check_align = ~misaligned[seq] | (k_dt > 0.0)  # a 1e-8 m start gap is closed by the first tick
        align = np.maximum(np.abs(qa[:, 0] - qa[:, 1]), np.abs(qa[:, 2] - qa[:, 3]))
        worst["align"] = max(worst["align"], float(align[check_align].max()))
        worst["travel"] = max(worst["travel"], float(np.max(np.maximum(qa - lim.upper_m, lim.lower_m - qa))))
        worst["speed"] = max(worst["speed"], float(np.max(np.abs(U[:, 3:]) / vmax)))
        worst["acc"] = max(worst["acc"], float(np.max(np.abs(dU[:, 3:]) / (amax * DT))))
        worst["plat"] = max(worst["plat"], float(np.max(np.hypot(U[:, 0], U[:, 1]))) / plim.speed_mps)
        worst["yaw"] = max(worst["yaw"], float(np.max(np.abs(U[:, 2]))) / plim.yaw_rate_rps)
        worst["pacc"] = max(worst["pacc"], float(np.max(np.abs(dU[:, :2]))) / (plim.accel_mps2 * DT))
        worst["yacc"] = max(worst["yacc"], float(np.max(np.abs(dU[:, 2]))) / (plim.yaw_accel_rps2 * DT))
        wheel_v = np.linalg.norm(np.einsum("wij,nj->nwi", maps, U[:, :3]), axis=2)
        wheel_a = np.linalg.norm(np.einsum("wij,nj->nwi", maps, dU[:, :3]), axis=2)
        worst["wheel"] = max(worst["wheel"], float(wheel_v.max()) / plim.drive_speed_mps)
        worst["wacc"] = max(worst["wacc"], float(wheel_a.max()) / (plim.drive_accel_mps2 * DT))
    rep = trk.report()
    assert ticks_total >= 10 * n_seq
    assert rep["braking"] == 0, rep
    assert rep["unreachable"] > 0 and rep["ok"] > 0  # the draws do cover out-of-reach targets
    assert worst["align"] <= 1e-9, worst
    assert worst["travel"] <= 1e-12, worst
    for key in ("speed", "plat", "yaw", "wheel"):
        assert worst[key] <= 1.0 + 1e-9, (key, worst)
    for key in ("acc", "pacc", "yacc", "wacc"):
        assert worst[key] <= 1.0 + 1e-6, (key, worst)
    # the near-limit draws do reach the limits (so the test exercises the braking-distance bound)
    assert worst["speed"] > 0.98 and worst["plat"] > 0.9, worst
