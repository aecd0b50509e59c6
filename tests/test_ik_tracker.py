"""PoseTracker: convergence on reachable targets, "as close as it can" on unreachable ones, limits, reasons."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tfs_kin as tk
from tfs_kin.errors import InputError, ModelError
from tfs_kin.ik import Capsule, IkSettings, PoseTracker
from tfs_kin.ik.reach import Pa10Reach
from tfs_kin.ik.sequence import track_sequence

TOOL = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.4]))


@pytest.fixture(scope="module")
def arms():
    return {r: tk.load_pa10(r) for r in (0, 1, 2)}


def _random_reachable(trk, rng, n, shrink=0.85):
    lo, hi = trk.lower, trk.upper
    mid = 0.5 * (lo + hi)
    for _ in range(n):
        qt = mid + shrink * (rng.random(trk.nv) - 0.5) * (hi - lo)
        q0 = np.clip(qt + rng.normal(0.0, 0.25, trk.nv), lo, hi)
        yield qt, q0


@pytest.mark.parametrize(("rails", "free_axis"), [(0, None), (0, "x"), (1, None), (2, "x")])
def test_converges_on_reachable_targets(arms, rails, free_axis):
    trk = PoseTracker(arms[rails].model, tool=TOOL, free_axis=free_axis)
    rng = np.random.default_rng(10 + rails)
    n_ok = n = 0
    for qt, q0 in _random_reachable(trk, rng, 40):
        target = trk.placement(qt)
        r = trk.solve(q0, target, record=True)
        n += 1
        assert np.all(np.isfinite(r.q))
        assert np.all(r.q >= trk.lower) and np.all(r.q <= trk.upper)
        assert np.all(np.diff(r.merit_history) < 0.0)
        if r.converged:
            n_ok += 1
            assert r.position_error_m <= 1e-6 and r.rotation_error_rad <= 1e-6
            pe, re = trk.errors(r.q, target)
            assert pe <= 1e-6 and re <= 1e-6
    # a local method from a perturbed start: nearly all converge (the others end at a limit, still improving)
    assert n_ok >= 0.9 * n


def test_unreachable_target_approaches_monotonically_and_says_why(arms):
    trk = PoseTracker(arms[0].model)
    q0 = np.array([0.2, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0])
    far = pin.SE3(np.eye(3), np.array([2.5, 0.3, 0.8]))
    start_err = trk.errors(q0, far)[0]
    r = trk.solve(q0, far, record=True)
    assert r.status in ("stalled", "max_iterations")
    assert np.all(np.isfinite(r.q)) and np.all(r.q >= trk.lower) and np.all(r.q <= trk.upper)
    assert np.all(np.diff(r.merit_history) < 0.0)  # error never increases
    assert r.position_error_m < start_err
    # as close as it can: the arm is stretched towards the target (reach 0.93 + 0.07 m from the shoulder); the
    # merit trades a few cm of position for orientation, so the gap is within 5 cm of the geometric bound
    dist = np.linalg.norm(far.translation - np.array([0.0, 0.0, 0.317]))
    assert dist - 1.0 - 1e-9 <= r.position_error_m <= dist - 1.0 + 0.05
    res = track_sequence(trk, [far], q0, reach=Pa10Reach(arms[0].model))
    assert res.reasons == ["out_of_reach"] and not res.tracked[0]


def test_joint_limit_reason(arms):
    """A wrist centre closer to the shoulder than |q4| <= 137 deg allows: reachable only beyond the elbow limit."""
    trk = PoseTracker(arms[0].model)
    q_bad = np.array([0.3, 0.4, 0.2, 2.7, 0.3, 0.6, 0.1])  # j4 = 155 deg > 137 deg
    target = trk.placement(q_bad)
    q0 = np.array([0.3, 0.4, 0.2, 2.0, 0.3, 0.6, 0.1])
    res = track_sequence(trk, [target], q0, reach=Pa10Reach(arms[0].model))
    assert not res.tracked[0]
    assert res.reasons == ["joint_limit"]
    assert np.all(res.q <= trk.upper) and np.all(res.q >= trk.lower)


def test_speed_reason_and_budget(arms):
    trk = PoseTracker(arms[0].model)
    qa = np.array([0.0, 0.5, 0.0, 1.2, 0.0, 0.6, 0.0])
    qb = qa + np.array([0.8, -0.3, 0.4, 0.3, 0.5, 0.2, 0.4])
    targets = [trk.placement(qa), trk.placement(qb)]
    dt = 0.01
    res = track_sequence(trk, targets, qa, dt=dt, reach=Pa10Reach(arms[0].model))
    assert res.tracked[0] and not res.tracked[1]
    assert res.reasons[1] == "speed"
    assert np.all(np.abs(res.q[1] - res.q[0]) <= trk.velocity_limits * dt + 1e-12)
    geo = track_sequence(trk, targets, qa)  # no speed budget: both tracked
    assert geo.tracked.all()


def test_singular_start_and_truncation(arms):
    """q = 0 is the stretched-up singular pose (j1, j3, j5, j7 aligned): the truncated SVD keeps steps finite."""
    trk = PoseTracker(arms[0].model)
    target = trk.placement(np.array([0.1, 0.4, 0.1, 0.9, 0.2, 0.5, 0.1]))
    r = trk.solve(np.zeros(7), target)
    assert r.converged and np.all(np.isfinite(r.q))
    r1 = trk.with_settings(max_iterations=1).solve(np.zeros(7), target)
    assert r1.dropped >= 1 and np.isfinite(r1.position_error_m)
    damped = trk.with_settings(damping_max=0.05).solve(np.zeros(7), target)
    assert damped.converged


def test_null_space_objectives(arms):
    trk = PoseTracker(arms[0].model, tool=TOOL, free_axis="x")
    q0 = np.array([2.9, 0.6, 2.8, 1.2, 0.2, 0.8, 0.1])  # j1, j3 near their limits
    target = trk.placement(q0)
    jl = trk.with_settings(w_joint_limits=1.0, nullspace_step_max=0.02, max_iterations=200, stall_ratio=0.0)
    qq = q0.copy()
    for _ in range(20):  # keep tracking the same target: the redundancy moves away from the limits
        r = jl.solve(qq + 1e-3, target)
        qq = r.q
    assert r.converged
    cost = lambda q: np.sum(((q - 0.5 * (trk.lower + trk.upper)) / (trk.upper - trk.lower)) ** 2)  # noqa: E731
    assert cost(qq) < cost(q0) - 1e-3
    # clearance: a body segment next to the elbow pushes it away while the tool stays on target
    pin.forwardKinematics(trk.model, trk.data, q0)
    elbow = np.array(trk.data.oMi[trk.model.getJointId("j4")].translation)
    cap = [Capsule(elbow + [0.0, 0.0, -0.3], elbow + [0.0, 0.0, 0.3], 0.02)]
    cl = trk.with_settings(w_clearance=5.0, clearance_m=0.15, nullspace_step_max=0.02, stall_ratio=0.0)
    qq = q0.copy()
    for _ in range(20):
        r = cl.solve(qq + 1e-3, target, obstacles=cap)
        qq = r.q
    pin.forwardKinematics(trk.model, trk.data, qq)
    moved = np.linalg.norm(np.array(trk.data.oMi[trk.model.getJointId("j4")].translation)[:2] - elbow[:2])
    assert r.converged and moved > 0.03
    man = trk.with_settings(w_manipulability=1.0, nullspace_step_max=0.02)
    assert man.solve(q0 + 0.05, target).converged


def test_bad_inputs(arms):
    trk = PoseTracker(arms[0].model)
    T = trk.placement(np.full(7, 0.3))
    with pytest.raises(InputError):
        trk.solve(np.full(7, np.nan), T)
    with pytest.raises(InputError):
        trk.solve(np.zeros(6), T)
    with pytest.raises(InputError):
        trk.solve(np.zeros(7), np.eye(4))
    with pytest.raises(InputError):
        trk.solve(np.zeros(7), T, dq_max=-1.0)
    with pytest.raises(InputError):
        IkSettings(r_max_m=0.0)
    with pytest.raises(InputError):
        PoseTracker(arms[0].model, free_axis="w")
    with pytest.raises(ModelError):
        PoseTracker(arms[0].model, frame="nope")
    with pytest.raises(ModelError):
        PoseTracker(tk.load_tfs().model)  # planar root: nq != nv


def test_reach_test_is_exact_for_the_arm(arms):
    model = arms[0].model
    reach = Pa10Reach(model)
    trk = PoseTracker(model)
    rng = np.random.default_rng(11)
    for qt, _ in _random_reachable(trk, rng, 50, shrink=1.0):
        assert reach.reachable(trk.placement(qt))
    assert not reach.reachable(pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.317 + 1.01])))
    assert reach.reachable(pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.317 + 0.999])))
    # a rail extends the reach along its axis by its travel
    r1 = Pa10Reach(arms[1].model)
    far = pin.SE3(np.eye(3), np.array([1.5, 0.0, 0.317 + 0.5]))
    assert r1.reachable(far) and not reach.reachable(far)


def test_sequence_prediction_saves_iterations_without_drift(arms):
    trk = PoseTracker(arms[2].model, tool=TOOL, free_axis="x")
    t = np.linspace(0.0, 1.0, 200)
    base = np.array([0.1, -0.1, 0.2, 0.6, 0.1, 1.2, 0.2, 0.8, 0.1])
    path = base + 0.3 * np.sin(2 * np.pi * np.outer(t, np.linspace(0.5, 1.5, 9)))
    targets = [trk.placement(q) for q in path]
    plain = track_sequence(trk, targets, path[0], predict=False)
    pred = track_sequence(trk, targets, path[0], predict=True)
    for r in (plain, pred):
        assert r.tracked.all() and r.position_error_m.max() <= 1e-6 and r.rotation_error_rad.max() <= 1e-6
    assert pred.iterations.sum() < 0.8 * plain.iterations.sum()
    # only the task-moving part is extrapolated: the self-motion does not build up from sample to sample
    assert np.abs(np.diff(pred.q, axis=0)).max() <= 1.5 * np.abs(np.diff(plain.q, axis=0)).max()
    with pytest.raises(InputError):
        track_sequence(trk, targets, np.full(9, np.nan))
    with pytest.raises(InputError):
        track_sequence(trk, [np.eye(4)], path[0])
    with pytest.raises(InputError):
        track_sequence(trk, [], path[0])
