"""Compiled tick of the whole-body tracker (issue 6): the kernels reproduce Pinocchio and the generic path."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import tfs_kin as tk
from tfs_kin.wholebody import BeamTask, WholeBodyTracker
from tfs_kin.wholebody import kernels as K
from tfs_kin.wholebody.constraints import Alignment

DT = 0.001
pytestmark = pytest.mark.skipif(not K.HAVE_NUMBA, reason="numba unavailable: the tracker runs the generic path")


@pytest.fixture(scope="module", params=["2miwd", "4miwd"])
def tfs(request):
    return tk.load_tfs(request.param)


def test_closed_form_kinematics_matches_pinocchio(tfs):
    """Source/detector origins and LOCAL_WORLD_ALIGNED Jacobians (columns of u) agree to 1e-12."""
    trk = WholeBodyTracker(tfs, dt=DT)
    assert trk.fast_path, trk.fast_path_reason
    rng = np.random.default_rng(11)
    model, data = tfs.model, tfs.model.createData()
    lay = trk.layout
    lo, hi = trk.hard_travel_m
    out = np.empty((2, 4, 7))
    worst = 0.0
    for _ in range(500):
        q = pin.randomConfiguration(model, model.lowerPositionLimit, model.upperPositionLimit)
        yaw = rng.uniform(-math.pi, math.pi)
        q[lay.root_q : lay.root_q + 4] = (*rng.uniform(-3.0, 3.0, 2), math.cos(yaw), math.sin(yaw))
        q[lay.axis_q] = rng.uniform(lo, hi)
        K.kinematics(q, trk._P, trk._I, out)
        pin.framesForwardKinematics(model, data, q)
        for f, name in enumerate(("xray_source", "xray_detector")):
            fid = tfs.frame_id(name)
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3, lay.u_cols]
            worst = max(worst, np.abs(out[f, 0, :3] - data.oMf[fid].translation).max(), np.abs(out[f, 1:] - jac).max())
    assert worst <= 1e-12


def test_remainder_is_bit_exact():
    rng = np.random.default_rng(2)
    xs = np.concatenate([rng.normal(scale=s, size=20000) for s in (1.0, 10.0, 1e3, 1e9)])
    xs = np.concatenate((xs, [0.0, -0.0, math.pi, -math.pi, 3.0 * math.pi, -5.0 * math.pi, 1e300]))
    got = np.array([K.remainder(x, 2.0 * math.pi) for x in xs])
    ref = np.array([math.remainder(x, 2.0 * math.pi) for x in xs])
    assert np.array_equal(got, ref)


def test_axis_box_qp_kernel_equals_reference(tfs):
    """The 2-variable re-solve (platform twist fixed by the wheels): the compiled kernel equals the Python
    reference to 1e-15, and both are the exact box-QP optimum (DAQP to 1e-9) on random box QPs."""
    import daqp

    trk = WholeBodyTracker(tfs, dt=DT, steering=False)
    rng = np.random.default_rng(5)
    for _ in range(300):
        m = rng.normal(size=(5, 5))
        H = m @ m.T + 0.1 * np.eye(5)
        g = rng.normal(size=5)
        lo = rng.uniform(-1.0, 0.0, 5)
        hi = lo + rng.uniform(0.01, 1.0, 5)
        trk._zlo[:], trk._zhi[:] = lo, hi
        tw = rng.normal(size=3)
        ref = trk._solve_axes(H, g, np.zeros(5), tuple(tw))
        g0 = g[3] + H[3, 0] * tw[0] + H[3, 1] * tw[1] + H[3, 2] * tw[2]
        g1 = g[4] + H[4, 0] * tw[0] + H[4, 1] * tw[1] + H[4, 2] * tw[2]
        got = K.axes_box_qp(H[3, 3], H[3, 4], H[4, 4], g0, g1, lo[3], lo[4], hi[3], hi[4])
        assert got == pytest.approx(ref, abs=1e-15)
        exact, _, flag, _ = daqp.solve(np.ascontiguousarray(H[3:, 3:]), g[3:] + H[3:, :3] @ tw, np.zeros((0, 2)),
                                       hi[3:], lo[3:], np.zeros(2, dtype=np.int32))  # fmt: skip
        assert flag == 1
        assert np.allclose(ref, exact, atol=1e-9)


def _random_run(tfs, rng, n, steering, solver="daqp"):
    """Two trackers (compiled, generic) on one closed-loop rollout of random moving targets; per-tick max |dv|."""
    fast = WholeBodyTracker(tfs, dt=DT, steering=steering, solver=solver)
    ref = WholeBodyTracker(tfs, dt=DT, steering=steering, solver=solver)
    ref.fast_path = False
    assert fast.fast_path
    q = tfs.neutral()
    pin.framesForwardKinematics(tfs.model, tfs.data, q)
    beam = tfs.data.oMf[tfs.frame_id("beam_center")].translation.copy()
    torso = np.array(fast.nominal_torso(q))
    kind = rng.integers(4)
    if kind == 1:  # misaligned start: the drift correction is relaxed
        q[tfs.q_index("lx")] += rng.uniform(-0.05, 0.05)
        q[tfs.q_index("lz")] += rng.uniform(-0.05, 0.05)
    elif kind == 2:  # an axis moving fast near its travel end: hard limits conflict, braking
        q[tfs.q_index("rx")] = q[tfs.q_index("lx")] = 0.37
        u0 = np.array([0.0, 0.0, 0.0, 0.8, 0.8, 0.0, 0.0])
        fast.reset(velocity=u0)
        ref.reset(velocity=u0)
    tvel = np.array([*rng.uniform(-1.2, 1.2, 2), rng.uniform(-0.3, 0.3)])
    jvel = tvel + np.r_[rng.normal(scale=0.3, size=2), rng.normal(scale=0.2)]
    target = beam + rng.normal(scale=[0.05, 0.02, 0.05])
    if kind == 3:  # unreachable target (above the vertical travel)
        target[2] += 1.5
    worst, worst_h, worst_w = 0.0, 0.0, 0.0
    cols = fast.layout.u_cols
    wheel_cols = np.setdiff1d(np.arange(tfs.model.nv), cols)
    for k in range(n):
        if k % 150 == 0:  # sudden changes of the motion
            tvel = np.array([*rng.uniform(-1.2, 1.2, 2), rng.uniform(-0.3, 0.3)])
        vf = fast.step(q, target, torso, jvel, tvel)
        vr = ref.step(q, target, torso, jvel, tvel)
        worst = max(worst, float(np.abs(vf[cols] - vr[cols]).max()))
        worst_w = max(worst_w, float(np.abs(vf[wheel_cols] - vr[wheel_cols]).max()))
        if fast.status.mode != "braking":
            worst_h = max(worst_h, float(np.abs(fast._Hk - ref._H).max()))
        assert fast.status.mode == ref.status.mode, k
        assert fast.status.steering_limited == ref.status.steering_limited, k
        assert fast.status.target_reachable == ref.status.target_reachable, k
        assert fast.status.image_error_m == pytest.approx(ref.status.image_error_m, abs=1e-12)
        assert fast.status.platform_error == pytest.approx(ref.status.platform_error, abs=1e-12)
        q = pin.integrate(tfs.model, q, vf * DT)
        target = target + jvel * DT
        torso = torso + tvel * DT
    assert fast.report() == ref.report()
    assert np.array_equal(fast.last_twist, ref.last_twist) or np.abs(fast.last_twist - ref.last_twist).max() < 1e-9
    # steer/drive rates: the limiter integrates its steer angles, so rounding-level differences of the
    # requested twist (Cholesky vs DAQP) accumulate there; 1e-6 rad/s is still 1e-9 rad per tick
    assert worst_w <= 1e-6
    return worst, worst_h, fast.report()


@pytest.mark.parametrize("steering", [False, True])
def test_compiled_tick_equals_generic_path(tfs, steering):
    """Same commands, statuses and counters as the generic (task-object) path, to rounding, over random moving
    targets incl. misaligned starts, braking states and unreachable targets."""
    rng = np.random.default_rng(21 if steering else 22)
    modes = {"relaxed": 0, "braking": 0, "unreachable": 0, "steering_limited": 0}
    for _ in range(4):
        worst, worst_h, rep = _random_run(tfs, rng, 400, steering)
        assert worst <= 1e-9
        assert worst_h <= 1e-9
        for key in modes:
            modes[key] += rep[key]
    assert modes["relaxed"] > 0 or modes["braking"] > 0 or modes["unreachable"] > 0


def test_fallback_paths_are_exercised(tfs):
    """The seeded runs above hit every fallback the compiled tick has (so the equality test covers them)."""
    rng = np.random.default_rng(4)
    seen = dict.fromkeys(("relaxed", "braking", "unreachable", "steering_limited"), 0)
    for _ in range(8):
        worst, _, rep = _random_run(tfs, rng, 250, True)
        assert worst <= 1e-9
        for key in seen:
            seen[key] += rep[key]
    assert all(val > 0 for val in seen.values()), seen


def test_shortcut_equals_the_solver(tfs):
    """The unconstrained shortcut returns what DAQP returns (it is the QP's unique optimum when feasible)."""
    rng = np.random.default_rng(9)
    a = WholeBodyTracker(tfs, dt=DT, steering=False)
    b = WholeBodyTracker(tfs, dt=DT, steering=False)
    b.unconstrained_shortcut = False
    assert a.unconstrained_shortcut and not b.unconstrained_shortcut
    q = tfs.neutral()
    torso0 = np.array(a.nominal_torso(q))
    pin.framesForwardKinematics(tfs.model, tfs.data, q)
    beam = tfs.data.oMf[tfs.frame_id("beam_center")].translation.copy()
    for _ in range(300):
        target = beam + rng.normal(scale=[0.05, 0.02, 0.05])
        torso = torso0 + rng.normal(scale=0.02, size=3)
        tv = rng.normal(scale=0.5, size=3)
        va = a.step(q, target, torso, tv, (0.3, 0.0, 0.1))
        vb = b.step(q, target, torso, tv, (0.3, 0.0, 0.1))
        assert np.allclose(va, vb, rtol=0.0, atol=1e-9)
        q = pin.integrate(tfs.model, q, va * DT)
        b.reset(velocity=va)
        a.reset(velocity=va)


def test_custom_task_objects_use_the_generic_path(tfs):
    class Beam(BeamTask):
        pass

    trk = WholeBodyTracker(tfs, dt=DT, beam=Beam(gain=40.0), steering=False)
    assert not trk.fast_path and "custom" in trk.fast_path_reason
    q = tfs.neutral()
    pin.framesForwardKinematics(tfs.model, tfs.data, q)
    beam = tfs.data.oMf[tfs.frame_id("beam_center")].translation.copy()
    v = trk.step(q, beam + [0.01, 0.0, 0.0], trk.nominal_torso(q))
    assert np.all(np.isfinite(v)) and trk.status.mode == "ok"
    # a stock task with other parameters stays on the compiled path and matches the generic one
    fast = WholeBodyTracker(tfs, dt=DT, beam=BeamTask(gain=40.0), steering=False)
    ref = WholeBodyTracker(tfs, dt=DT, beam=BeamTask(gain=40.0), steering=False)
    ref.fast_path = False
    assert fast.fast_path
    t = beam + [0.01, 0.0, 0.02]
    assert np.allclose(fast.step(q, t, fast.nominal_torso(q)), ref.step(q, t, ref.nominal_torso(q)), atol=1e-12)


def test_switching_paths_mid_run_is_seamless(tfs):
    """Both paths share the tracker state (last decision, bounds), so switching between them changes nothing."""
    a = WholeBodyTracker(tfs, dt=DT, steering=False)
    b = WholeBodyTracker(tfs, dt=DT, steering=False)
    q = tfs.neutral()
    torso = np.array(a.nominal_torso(q))
    pin.framesForwardKinematics(tfs.model, tfs.data, q)
    target = tfs.data.oMf[tfs.frame_id("beam_center")].translation + np.array([0.05, 0.0, -0.03])
    tvel = np.array([0.6, 0.1, 0.05])
    for k in range(300):
        if k in (100, 200):
            b.fast_path = not b.fast_path
        va = a.step(q, target, torso, tvel, tvel)
        vb = b.step(q, target, torso, tvel, tvel)
        assert np.allclose(va, vb, rtol=0.0, atol=1e-9), k
        assert a.status.platform_error == pytest.approx(b.status.platform_error, abs=1e-12)
        q = pin.integrate(tfs.model, q, va * DT)
        target, torso = target + tvel * DT, torso + tvel * DT
    assert a.report() == b.report()


def test_bad_inputs_give_the_same_errors_on_both_paths(tfs):
    from tfs_kin.errors import InputError

    fast = WholeBodyTracker(tfs, dt=DT, steering=False)
    ref = WholeBodyTracker(tfs, dt=DT, steering=False)
    ref.fast_path = False
    q = tfs.neutral()
    torso = fast.nominal_torso(q)
    bad_q = q.copy()
    bad_q[2:4] = (2.0, 0.0)
    cases = [
        (q, (np.nan, 0.0, 0.5), torso, None, None),
        (q, (0.0, 0.0, 0.5), (0.0, np.inf, 0.0), None, None),
        (q, (0.0, 0.0, 0.5), torso, np.array([0.0, np.nan, 0.0]), None),
        (q, (0.0, 0.0, 0.5), torso, None, (0.0, 0.0)),
        (q, 1.0, torso, None, None),
        (q, np.zeros((1, 3)), torso, None, None),
        (q, "abc", torso, None, None),
        (bad_q, (0.0, 0.0, 0.5), torso, None, None),
        (np.full_like(q, np.nan), (0.0, 0.0, 0.5), torso, None, None),
        (q[:4], (0.0, 0.0, 0.5), torso, None, None),
    ]
    for args in cases:
        msgs = []
        for trk in (fast, ref):
            with pytest.raises(InputError) as exc:
                trk.step(*args)
            msgs.append(str(exc.value))
        assert msgs[0] == msgs[1], args
    # a good tick after the errors is unaffected by them
    assert np.allclose(fast.step(q, (0.0, 0.0, 0.5), torso), ref.step(q, (0.0, 0.0, 0.5), torso), atol=1e-12)


def test_kernel_boxes_equal_the_vectorised_constraint_layer(tfs):
    """The bounds the kernel hands the solver equal the vectorised constraint functions (the ones the 10^5-
    sequence property test drives) on 10^4 random states, conflicts and relaxed drifts included."""
    trk = WholeBodyTracker(tfs, dt=DT, steering=False)
    al, pl, m = trk.axis_limits, trk.platform_limits, trk._m
    st = K.w_state(m)
    rng = np.random.default_rng(13)
    n = 10000
    qa = rng.uniform(al.lower_m - 0.01, al.upper_m + 0.01, (n, 4))
    same = rng.random(n) < 0.7  # mostly aligned pairs, some misaligned (drift, relaxed)
    qa[same, 1], qa[same, 3] = qa[same, 0], qa[same, 2]
    up = np.empty((n, 7))
    up[:, :3] = rng.uniform(-1.0, 1.0, (n, 3)) * [1.6, 1.6, 1.0]
    up[:, 3:] = rng.uniform(-1.1, 1.1, (n, 4)) * al.speed_mps
    # the kernel, state by state
    q = tfs.neutral()
    iq = trk.layout.axis_q
    jt, tor, z3 = np.array([0.0, 0.0, 0.5]), np.array(trk.nominal_torso(q)), np.zeros(3)
    codes = np.empty(n, dtype=int)
    got_lo, got_hi, got_d = np.empty((n, 5)), np.empty((n, 5 + m)), np.empty((n, 2))
    W, P, ints = trk._W, trk._P, trk._I
    for k in range(n):
        q[iq] = qa[k]
        trk._u[:] = up[k]
        codes[k] = K.assemble(q, jt, tor, z3, z3, P, ints, W)
        got_lo[k], got_hi[k], got_d[k] = trk._bl[:5], trk._bu, W[st + K.S_DX : st + K.S_DZ + 1]
    # the vectorised reference
    lo, hi = al.bounds(qa, up[:, 3:], DT)
    vlim = np.array([pl.speed_mps, pl.speed_mps, pl.yaw_rate_rps])
    plo, phi = pl.box(np.clip(up[:, :3], -vlim, vlim), DT)
    conflict = np.any(lo > hi, axis=1) | np.any(plo > phi, axis=1)
    assert np.array_equal((codes & K.CONFLICT) != 0, conflict)
    drift = Alignment(DT).drift_velocity(qa)
    zlo, zhi = Alignment.reduce_bounds(lo, hi, drift)
    relaxed = ~conflict & np.any(zlo > zhi, axis=1)
    assert np.array_equal((codes & K.RELAXED) != 0, relaxed)
    for k in np.flatnonzero(relaxed):
        drift[k, 0] = trk._relaxed_drift(drift[k, 0], qa[k, 1] - qa[k, 0], lo[k, 0] - hi[k, 1], hi[k, 0] - lo[k, 1], 0)
        drift[k, 1] = trk._relaxed_drift(drift[k, 1], qa[k, 3] - qa[k, 2], lo[k, 2] - hi[k, 3], hi[k, 2] - lo[k, 3], 2)
    zlo, zhi = Alignment.reduce_bounds(lo, hi, drift)
    ok = ~conflict
    assert np.allclose(got_d[ok], drift[ok], rtol=0.0, atol=1e-12)
    assert np.allclose(got_lo[ok], np.hstack((plo, zlo))[ok], rtol=0.0, atol=1e-12)
    assert np.allclose(got_hi[ok, :5], np.hstack((phi, zhi))[ok], rtol=0.0, atol=1e-12)
    g_rows = pl.rows()
    h = np.array([pl.rhs(up[k, :3], g_rows, DT) for k in np.flatnonzero(ok)])
    assert np.allclose(got_hi[ok, 5:], h, rtol=0.0, atol=1e-12)
    assert conflict.sum() > 100 and relaxed.sum() > 100, (conflict.sum(), relaxed.sum())
