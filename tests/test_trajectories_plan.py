"""plan(): limits never exceeded (1 kHz samples and exact extrema), position limits enforced by the library,
durations equal bare Ruckig's when the position limits are inactive, Ruckig failures typed."""

from __future__ import annotations

import math

import numpy as np
import pytest
import ruckig
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tfs_kin as tk
from tfs_kin.trajectories import plan
from tfs_kin.trajectories._common import POSITION_TOLERANCE

REL = 1e-9  # relative tolerance on velocity/acceleration/jerk limits (Ruckig's closed-form rounding)
POS_TOL = POSITION_TOLERANCE  # m / rad: 1e-8, Ruckig's own position precision


def bare_ruckig(p0, pf, vmax, amax, jmax, v0=None, a0=None, sync=ruckig.Synchronization.Time):
    n = len(p0)
    inp = ruckig.InputParameter(n)
    inp.current_position = list(map(float, p0))
    inp.current_velocity = [0.0] * n if v0 is None else list(map(float, v0))
    inp.current_acceleration = [0.0] * n if a0 is None else list(map(float, a0))
    inp.target_position = list(map(float, pf))
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = list(vmax), list(amax), list(jmax)
    inp.synchronization = sync
    traj = ruckig.Trajectory(n)
    assert ruckig.Ruckig(n).calculate(inp, traj) == ruckig.Result.Working
    return traj


def bang_bang_peak(p0, v0, a0, amax, jmax):
    """Lower bound on the highest position of ANY trajectory from (p0, v0, a0) with |a| <= amax, |j| <= jmax.

    Every admissible trajectory has a(t) >= max(a0 - j t, -amax) =: a_bb(t), hence v >= v_bb and p >= p_bb for
    all t, so its maximum is at least max_t p_bb(t) -- computed here in closed form (independent of Ruckig).
    """
    t1 = (a0 + amax) / jmax  # jerk -j until a = -amax

    def p1(t):
        return p0 + v0 * t + a0 * t**2 / 2 - jmax * t**3 / 6

    candidates = [p0]
    disc = a0**2 + 2 * jmax * v0  # roots of v0 + a0 t - j t^2 / 2 = 0
    if disc >= 0:
        for t in ((a0 - math.sqrt(disc)) / jmax, (a0 + math.sqrt(disc)) / jmax):
            if 0 <= t <= t1:
                candidates.append(p1(t))
    v1 = v0 + a0 * t1 - jmax * t1**2 / 2
    candidates.append(p1(t1))
    if v1 > 0:
        candidates.append(p1(t1) + v1**2 / (2 * amax))
    return max(candidates)


def surely_infeasible(p0, v0, a0, amax, jmax, lo, hi):
    """True if for some DOF every admissible trajectory leaves [lo, hi] (bang-bang bound, both sides)."""
    for k in range(len(p0)):
        up = bang_bang_peak(p0[k], v0[k], a0[k], amax[k], jmax[k])
        down = -bang_bang_peak(-p0[k], -v0[k], -a0[k], amax[k], jmax[k])
        if up > hi[k] or down < lo[k]:
            return True
    return False


def profile_extrema(seg, k):
    """Exact max |v|, |a|, |j| of DOF k of a Ruckig trajectory from its profiles (incl. brake pre-phases)."""
    v_peak = a_peak = j_peak = 0.0
    for profile in seg.profiles[0][k : k + 1]:
        parts = [(profile.t, profile.j, profile.a, profile.v)]
        b = profile.brake
        if b.duration > 0:
            parts.append((b.t, b.j, b.a, b.v))
        for t, j, a, v in parts:
            for i in range(len(t)):
                if t[i] <= 0.0:
                    continue
                j_peak = max(j_peak, abs(j[i]))
                a_end = a[i] + j[i] * t[i]
                v_end = v[i] + a[i] * t[i] + 0.5 * j[i] * t[i] ** 2
                a_peak = max(a_peak, abs(a[i]), abs(a_end))
                v_peak = max(v_peak, abs(v[i]), abs(v_end))
                if a[i] * a_end < 0.0 and j[i] != 0.0:  # velocity extremum inside the phase
                    v_peak = max(v_peak, abs(v[i] - a[i] ** 2 / (2.0 * j[i])))
    return v_peak, a_peak, j_peak


def check_trajectory(tr, p0, pf, vmax, amax, jmax, lo, hi, v0, a0):
    """Every limit on 1 kHz samples and at the exact extrema; start and end states."""
    p0, pf, vmax, amax, jmax, lo, hi, v0, a0 = map(np.asarray, (p0, pf, vmax, amax, jmax, lo, hi, v0, a0))
    t, p, v, a = tr.sample(1e-3)
    assert np.all(p >= lo - POS_TOL) and np.all(p <= hi + POS_TOL)
    assert np.all(np.abs(v) <= vmax * (1 + REL) + 1e-12)
    assert np.all(np.abs(a) <= amax * (1 + REL) + 1e-12)
    da = np.abs(np.diff(a, axis=0)) / np.diff(t)[:, None]
    assert np.all(da <= jmax * (1 + 1e-6) + 1e-9)
    pmin, pmax = tr.position_extrema()
    assert np.all(pmin >= lo - POS_TOL) and np.all(pmax <= hi + POS_TOL)
    for _, seg in tr.segments:
        for k in range(len(p0)):
            vp, ap, jp = profile_extrema(seg, k)
            assert vp <= vmax[k] * (1 + REL) + 1e-12
            assert ap <= amax[k] * (1 + REL) + 1e-12
            assert jp <= jmax[k] * (1 + REL)
    ps, vs, as_ = tr.at_time(0.0)
    np.testing.assert_allclose(ps, p0, atol=1e-12)
    np.testing.assert_allclose(vs, v0, atol=1e-12)
    pe, ve, ae = tr.at_time(tr.duration)
    np.testing.assert_allclose(pe, pf, atol=1e-8)
    np.testing.assert_allclose(ve, 0.0, atol=1e-8)
    np.testing.assert_allclose(ae, 0.0, atol=1e-7)
    pe2, _, _ = tr.at_time(tr.duration + 5.0)
    np.testing.assert_allclose(pe2, pe)


def random_case(rng, dofs, infeasible_share=0.0):
    vmax = rng.uniform(0.1, 3.0, dofs)
    amax = rng.uniform(0.5, 20.0, dofs)
    jmax = rng.uniform(5.0, 500.0, dofs)
    half = rng.uniform(0.05, 1.0, dofs)
    lo, hi = -half, half
    p0 = rng.uniform(lo, hi)
    pf = rng.uniform(lo, hi)
    if rng.random() < 0.2:  # targets on a limit
        pf = np.where(rng.random(dofs) < 0.5, lo, hi)
    a0 = rng.uniform(-1.0, 1.0, dofs) * amax * rng.choice([0.0, 0.5, 1.0])
    a0 = np.clip(a0, -np.sqrt(vmax * jmax), np.sqrt(vmax * jmax))
    d = a0 * np.abs(a0) / (2 * jmax)  # velocity change until the acceleration is back to 0
    v_lo, v_hi = np.maximum(-vmax, -vmax - d), np.minimum(vmax, vmax - d)
    v0 = (v_lo + (v_hi - v_lo) * rng.random(dofs)) * rng.choice([0.0, 0.3, 1.0])
    if infeasible_share and rng.random() < infeasible_share:  # a state that inevitably breaks a limit
        v0 = np.sign(d + 1e-300) * vmax * 1.01 - d
    return p0, pf, vmax, amax, jmax, lo, hi, v0, a0


def test_community_ruckig_ignores_position_limits():
    """The reason this library enforces them: Ruckig accepts min/max_position and overshoots anyway."""
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [1.0], [0.0]
    inp.target_position = [0.05]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1.5], [2.0], [20.0]
    inp.min_position, inp.max_position = [-0.1], [0.1]
    traj = ruckig.Trajectory(1)
    assert ruckig.Ruckig(1).calculate(inp, traj) == ruckig.Result.Working
    peak = max(traj.at_time(t)[0][0] for t in np.linspace(0.0, traj.duration, 2001))
    assert peak > 0.29  # far past max_position = 0.1
    # the shortest stop from 1 m/s needs ~0.3 m: no trajectory can respect max_position = 0.1
    with pytest.raises(tk.TrajectoryError, match="cannot stop"):
        plan([0.0], [0.05], 1.5, 2.0, 20.0, -0.1, 0.1, current_velocity=[1.0])
    tr = plan([0.0], [0.05], 1.5, 2.0, 20.0, -0.1, 0.3, current_velocity=[1.0])
    check_trajectory(tr, [0.0], [0.05], [1.5], [2.0], [20.0], [-0.1], [0.3], [1.0], [0.0])


def test_exact_extrema_match_dense_sampling():
    """Our closed-form extrema (Ruckig's own position_extrema misses some: pantor/ruckig#215)."""
    rng = np.random.default_rng(5)
    for _ in range(40):
        dofs = int(rng.integers(1, 4))
        p0, pf, vmax, amax, jmax, lo, hi, v0, a0 = random_case(rng, dofs)
        tr = plan(p0, pf, vmax, amax, jmax, current_velocity=v0, current_acceleration=a0)
        pmin, pmax = tr.position_extrema()
        times = np.linspace(0.0, tr.duration, 20001)
        p = np.array([tr.at_time(t)[0] for t in times])
        slack = vmax * (times[1] - times[0]) + 1e-12  # max change between two dense samples
        assert np.all(p.min(axis=0) >= pmin - 1e-12) and np.all(p.max(axis=0) <= pmax + 1e-12)
        assert np.all(p.min(axis=0) - pmin <= slack) and np.all(pmax - p.max(axis=0) <= slack)


def test_random_moves_respect_every_limit():
    rng = np.random.default_rng(7)
    outcomes = {"direct": 0, "unsynchronised": 0, "error": 0}
    for _ in range(300):
        dofs = int(rng.integers(1, 5))
        p0, pf, vmax, amax, jmax, lo, hi, v0, a0 = case = random_case(rng, dofs, 0.1)
        try:
            tr = plan(p0, pf, vmax, amax, jmax, lo, hi, v0, a0)
        except tk.TrajectoryError as exc:
            if "no trajectory from this state" in str(exc):  # velocity limit unavoidable: check independently
                assert np.any(np.abs(v0 + a0 * np.abs(a0) / (2 * jmax)) > vmax)
                outcomes["error"] += 1
                continue
            # justified only if no trajectory at all can stay inside (independent closed-form bound)
            assert "cannot stop" in str(exc)
            assert surely_infeasible(p0, v0, a0, amax, jmax, lo, hi)
            outcomes["error"] += 1
            continue
        outcomes[tr.strategy] += 1
        check_trajectory(tr, *case)
        if tr.strategy == "direct":
            bare = bare_ruckig(p0, pf, vmax, amax, jmax, v0, a0)
            assert abs(tr.duration - bare.duration) <= 1e-9
    assert outcomes["direct"] > 100 and outcomes["error"] > 10, outcomes  # the fallbacks are tested below


def test_inactive_position_limits_give_bare_ruckig_durations():
    rng = np.random.default_rng(11)
    for _ in range(300):
        dofs = int(rng.integers(1, 8))
        p0, pf, vmax, amax, jmax, _, _, v0, a0 = random_case(rng, dofs)
        bare = bare_ruckig(p0, pf, vmax, amax, jmax, v0, a0)
        free = plan(p0, pf, vmax, amax, jmax, current_velocity=v0, current_acceleration=a0)
        boxed = plan(p0, pf, vmax, amax, jmax, -100.0, 100.0, v0, a0)  # limits far away: inactive
        assert free.strategy == boxed.strategy == "direct"
        assert abs(free.duration - bare.duration) <= 1e-9
        assert abs(boxed.duration - bare.duration) <= 1e-9
        t = rng.uniform(0, bare.duration)
        np.testing.assert_allclose(boxed.at_time(t)[0], bare.at_time(t)[0], atol=1e-12)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    p0=st.floats(-0.38, 0.38),
    pf=st.floats(-0.38, 0.38),
    v0=st.floats(-1.5, 1.5),
    a0=st.floats(-8.0, 8.0),
)
def test_tfs_axis_moves_hypothesis(p0, pf, v0, a0):
    """A horizontal TFS axis with its soft limits (+-0.38 m) and planning limits from params."""
    L = tk.params.LIMITS
    vmax, amax, jmax = L.horizontal_speed_mps, L.horizontal_accel_mps2, L.jerk_mps3
    try:
        tr = plan([p0], [pf], vmax, amax, jmax, -0.38, 0.38, [v0], [a0])
    except tk.TrajectoryError as exc:
        if "no trajectory from this state" in str(exc):
            assert abs(v0 + a0 * abs(a0) / (2 * jmax)) > vmax
            return
        assert surely_infeasible([p0], [v0], [a0], [amax], [jmax], [-0.38], [0.38])
        return
    check_trajectory(tr, [p0], [pf], [vmax], [amax], [jmax], [-0.38], [0.38], [v0], [a0])


def test_multi_dof_synchronised_and_phase():
    tr = plan([0, 0, 0], [0.3, -0.1, 0.05], [1.5, 1.0, 1.0], [8, 8, 8], [200, 200, 200])
    # synchronised: every DOF reaches its target only at the end
    p_mid = tr.at_time(0.5 * tr.duration)[0]
    assert np.all(np.abs(p_mid - [0.3, -0.1, 0.05]) > 1e-6)
    ph = plan([0, 0, 0], [0.3, -0.1, 0.05], [1.5, 1.0, 1.0], [8, 8, 8], [200, 200, 200], synchronization="phase")
    for t in np.linspace(0, ph.duration, 17):
        p = ph.at_time(t)[0]
        np.testing.assert_allclose(np.cross(p, [0.3, -0.1, 0.05]), 0.0, atol=1e-9)  # straight line
    slow = plan([0, 0, 0], [0.3, -0.1, 0.05], 1.5, 8, 200, minimum_duration=2.0)
    assert slow.duration == pytest.approx(2.0, abs=1e-9)


def test_pa10_joint_move_with_model_limits():
    from tfs_kin.trajectories import limits_for

    pa10 = tk.load_pa10(rails=0)
    lim = limits_for(pa10, [f"j{i}" for i in range(1, 8)])
    q0 = np.zeros(7)
    qf = 0.9 * lim.max_position
    tr = plan(q0, qf, **lim.as_kwargs())
    check_trajectory(
        tr,
        q0,
        qf,
        lim.max_velocity,
        lim.max_acceleration,
        lim.max_jerk,
        lim.min_position,
        lim.max_position,
        np.zeros(7),
        np.zeros(7),
    )
    with pytest.raises(tk.TrajectoryError, match="outside"):
        plan(q0, 1.1 * lim.max_position, **lim.as_kwargs())


def test_bad_inputs_are_typed():
    with pytest.raises(tk.InputError):
        plan([0.0, math.nan], [1.0, 1.0], 1, 1, 1)
    with pytest.raises(tk.InputError):
        plan([0.0, 0.0], [1.0, 1.0, 2.0], 1, 1, 1)
    with pytest.raises(tk.InputError):
        plan([0.0], [1.0], 0.0, 1, 1)
    with pytest.raises(tk.InputError):
        plan([0.0], [1.0], 1, -1, 1)
    with pytest.raises(tk.InputError):
        plan([0.0], [1.0], 1, 1, math.inf)
    with pytest.raises(tk.InputError):
        plan([0.0], [1.0], 1, 1, 1, min_position=[1.0], max_position=[0.0])
    with pytest.raises(tk.InputError):
        plan([0.0], [1.0], 1, 1, 1, synchronization="fastest")
    with pytest.raises(tk.TrajectoryError, match="current position"):
        plan([0.5], [0.0], 1, 1, 1, -0.4, 0.4)
    tr = plan([0.0], [0.2], 1, 1, 1)
    with pytest.raises(tk.InputError):
        tr.at_time(-1.0)
    with pytest.raises(tk.InputError):
        tr.at_time(math.nan)


def test_ruckig_failures_surface_as_typed_errors():
    """Extreme limit ratios make Ruckig fail (ErrorExecutionTimeCalculation); denormal states must not."""
    rng = np.random.default_rng(3)
    failures = 0
    for _ in range(1500):
        vmax, amax, jmax = 10.0 ** rng.uniform(-12, 8, 3)
        v0 = float(rng.choice([0.0, 1e-300, 5e-324, -1e-17, rng.uniform(-1, 1) * vmax]))
        a0 = float(rng.choice([0.0, 1e-310, rng.uniform(-1, 1) * amax]))
        try:
            tr = plan([rng.uniform(-1, 1)], [rng.uniform(-1, 1)], vmax, amax, jmax, None, None, [v0], [a0])
        except tk.TrajectoryError as exc:
            assert "Ruckig" in str(exc) or "no trajectory from this state" in str(exc)
            failures += "Ruckig" in str(exc)
            continue
        assert math.isfinite(tr.duration) and tr.duration >= 0.0
        p, v, a = tr.at_time(tr.duration)
        assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))
    assert failures > 0  # the extreme cases really do fail, and they fail typed


@pytest.mark.parametrize("tiny", [1e-300, 5e-324, -1e-200, 1e-17])
def test_near_zero_velocity_current_state(tiny):
    tr = plan([0.1, 0.1], [0.1, 0.3], 1.0, 5.0, 50.0, -0.4, 0.4, [tiny, -tiny], [tiny, 0.0])
    check_trajectory(
        tr, [0.1, 0.1], [0.1, 0.3], [1, 1], [5, 5], [50, 50], [-0.4] * 2, [0.4] * 2, [tiny, -tiny], [tiny, 0.0]
    )
    same = plan([0.2], [0.2], 1.0, 5.0, 50.0, current_velocity=[tiny])
    assert same.duration < 1e-3


def test_fallbacks_when_the_direct_move_crosses_a_limit():
    """A move stretched by minimum_duration turns round later than the time-optimal one: its overshoot
    (0.32530 m) crosses a limit at 0.3252 m that the time-optimal profile (0.32509 m) respects, so each DOF
    takes its own time-optimal profile and rests on the target until minimum_duration. At 0.325 m the
    closed-form bound proves that no trajectory exists, and plan raises."""
    kw = dict(max_velocity=1.5, max_acceleration=8.0, max_jerk=200.0, current_velocity=[0.5])
    stretched = plan([0.3], [0.0], **kw, minimum_duration=10.0)
    assert stretched.position_extrema()[1][0] > 0.3252
    tr = plan([0.3], [0.0], **kw, min_position=-0.4, max_position=0.3252, minimum_duration=10.0)
    assert tr.strategy == "unsynchronised" and tr.duration == pytest.approx(10.0)
    check_trajectory(tr, [0.3], [0.0], [1.5], [8.0], [200.0], [-0.4], [0.3252], [0.5], [0.0])
    # two DOFs: the second one keeps its own time-optimal profile too, and both rest until 10 s
    tr = plan(
        [0.3, 0.0],
        [0.0, 0.1],
        **{**kw, "current_velocity": [0.5, 0.0]},
        min_position=[-0.4, -1],
        max_position=[0.3252, 1],
        minimum_duration=10.0,
    )
    assert tr.strategy == "unsynchronised" and tr.duration == pytest.approx(10.0)
    check_trajectory(
        tr, [0.3, 0.0], [0.0, 0.1], [1.5] * 2, [8.0] * 2, [200.0] * 2, [-0.4, -1], [0.3252, 1], [0.5, 0.0], [0.0, 0.0]
    )
    with pytest.raises(tk.TrajectoryError, match="cannot stop"):
        plan([0.3], [0.0], **kw, min_position=-0.4, max_position=0.325)
    assert surely_infeasible([0.3], [0.5], [0.0], [8.0], [200.0], [-0.4], [0.325])
