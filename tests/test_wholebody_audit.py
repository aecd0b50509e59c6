"""Audit defects of the whole-body tracker (issue 6), each on the compiled and on the generic path.

Every test failed before its fix: travel beyond the model's joint range, ``None`` targets, malformed
``travel_m``/``limits``, out-of-range ``dt``, braking from a state beyond the speed limits, finite but absurd
inputs reported as "NaN", complex inputs, predictor overflow, (cos, sin) = (0, 0), and solver failures.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import tfs_kin as tk
from tfs_kin.errors import InputError
from tfs_kin.wholebody import TargetPredictor, WholeBodyTracker
from tfs_kin.wholebody import kernels as K

DT = 0.001
PATHS = ["compiled", "generic"] if K.HAVE_NUMBA else ["generic"]


@pytest.fixture(scope="module")
def tfs():
    return tk.load_tfs()


def make(tfs, path, **kw):
    trk = WholeBodyTracker(tfs, dt=DT, **kw)
    if path == "generic":
        trk.fast_path = False
    assert trk.fast_path == (path == "compiled"), trk.fast_path_reason
    return trk


def station(trk, tfs):
    q = tfs.neutral()
    beam = tfs.frame_placement(q, "beam_center").translation.copy()
    return q, beam, np.array(trk.nominal_torso(q))


def within_limits(trk, v, v_prev):
    """Every velocity and acceleration limit of the decision in v (nv,) after v_prev (nv,)."""
    cols = trk.layout.u_cols
    u, p = v[cols], v_prev[cols]
    al, pl = trk.axis_limits, trk.platform_limits
    ok = np.all(np.abs(u[3:]) <= al.speed_mps * (1 + 1e-12))
    ok &= np.all(np.abs(u[3:] - p[3:]) <= al.accel_mps2 * DT * (1 + 1e-9))
    ok &= math.hypot(u[0], u[1]) <= pl.speed_mps * (1 + 1e-12) and abs(u[2]) <= pl.yaw_rate_rps * (1 + 1e-12)
    ok &= bool(np.all(np.linalg.norm(pl.wheel_maps() @ u[:3], axis=1) <= pl.drive_speed_mps * (1 + 1e-12)))
    return bool(ok)


# ---- 1: travel beyond the model's joint range ---------------------------------------------------------------
@pytest.mark.parametrize("path", PATHS)
def test_travel_beyond_the_hard_limits_is_rejected_and_the_hard_range_is_never_exceeded(tfs, path):
    with pytest.raises(InputError, match="joint range"):
        make(tfs, path, travel_m={"rx": (-5.0, 5.0), "lx": (-5.0, 5.0)}, steering=False)
    with pytest.raises(InputError, match="joint range"):
        make(tfs, path, travel_m={"lz": (0.0, 1.0)}, steering=False)  # lz's hard range starts at 0.05 m
    # the full hard range (no soft margin) is allowed, and a target 3 m ahead parks rx at its hard limit
    trk = make(tfs, path, travel_m={"rx": (-0.4, 0.4), "lx": (-0.4, 0.4)}, steering=False)
    q, beam, torso = station(trk, tfs)
    ix, jx = tfs.q_index("rx"), tfs.q_index("lx")
    worst = -np.inf
    for _ in range(1200):
        v = trk.step(q, beam + [3.0, 0.0, 0.0], torso)
        q = pin.integrate(tfs.model, q, v * DT)
        worst = max(worst, q[ix], q[jx])
    assert worst <= 0.4 + 1e-12
    assert q[ix] == pytest.approx(0.4, abs=1e-3)


# ---- 2: None is not a target ----------------------------------------------------------------------------------
@pytest.mark.parametrize("path", PATHS)
def test_none_target_or_torso_raises(tfs, path):
    trk = make(tfs, path, steering=False)
    q, beam, torso = station(trk, tfs)
    for args in ((q, None, torso), (q, beam, None), (q, None, None)):
        with pytest.raises(InputError, match="3 numbers"):
            trk.step(*args)
    v = trk.step(q, beam, torso, None, None)  # the optional feed-forward velocities may be None
    assert np.all(np.isfinite(v))


# ---- 3, 4: constructor arguments -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"travel_m": {"rx": 0.1}}, "pair"),
        ({"travel_m": {"rx": (0.0,)}}, "pair"),
        ({"travel_m": {"rx": "ab"}}, "pair"),
        ({"travel_m": {"rx": (0.0, "x")}}, "upper"),
        ({"travel_m": [("rx", (0.0, 0.1))]}, "dict"),
        ({"travel_m": 0.3}, "dict"),
        ({"limits": None}, "AxisLimits"),
        ({"limits": {"horizontal_speed_mps": 1.0}}, "AxisLimits"),
        ({"dt": 1e-200}, "dt"),
        ({"dt": 0.0}, "dt"),
        ({"dt": 1e9}, "dt"),
        ({"dt": math.nan}, "dt"),
        ({"dt": True}, "dt"),
        ({"dt": "0.001"}, "dt"),
        ({"dt": 0.001 + 0j}, "dt"),
        ({"dt": None}, "dt"),
    ],
)
def test_bad_constructor_arguments_raise_input_error(tfs, kwargs, match):
    with pytest.raises(InputError, match=match):
        WholeBodyTracker(tfs, **kwargs)


def test_sane_periods_and_numpy_scalars_are_accepted(tfs):
    for dt in (np.float64(0.002), 1e-5, 1.0, np.float32(0.004)):
        trk = WholeBodyTracker(tfs, dt=dt, steering=False)
        assert isinstance(trk.dt, float) and trk.dt == pytest.approx(float(dt))


# ---- 5: every command within every velocity limit, braking included ---------------------------------------
@pytest.mark.parametrize("path", PATHS)
def test_reset_beyond_the_velocity_limits_raises(tfs, path):
    trk = make(tfs, path, steering=False)
    for vel, match in (
        (np.full(7, 1e9), "speed limit"),
        ([2.0, 0, 0, 0, 0, 0, 0], "platform speed"),
        ([1.2, 1.2, 0, 0, 0, 0, 0], "platform speed"),  # each component within 1.5, the norm is not
        ([0, 0, 1.5, 0, 0, 0, 0], "yaw rate"),
        ([0, 0, 0, 0, 0, 1.2, 1.2], "rz velocity"),
        ([0, 0, 0, 0, 0, 0, np.nan], "NaN"),
        ([1j, 0, 0, 0, 0, 0, 0], "real"),
    ):
        with pytest.raises(InputError, match=match):
            trk.reset(velocity=vel)
    # at a limit is fine (1e-9 relative tolerance), as is a model velocity (nv,)
    trk.reset(velocity=[1.5, 0, 0, 0, 0, 0, 0])
    v = np.zeros(tfs.model.nv)
    v[trk.layout.u_cols] = (0.0, 1.0, 0.2, 0.5, 0.5, -0.3, -0.3)
    trk.reset(velocity=v)
    assert np.array_equal(trk.last_twist, [0.0, 1.0, 0.2])


@pytest.mark.parametrize("path", PATHS)
def test_braking_from_a_twist_beyond_the_speed_limits_stays_within_them(tfs, path):
    """A twist the wheels realised beyond the speed limits (set directly: reset() refuses it) is brought inside
    them before braking; the old code braked from it and commanded 1.9988 m/s (and 1e9 m/s from 1e9)."""
    for u_prev in ([2.0, 0.0, 0.0], [1e9, 1e9, 1e9], [1.2, 1.2, 0.9]):
        trk = make(tfs, path, steering=False)
        q, beam, torso = station(trk, tfs)
        trk._u[:3] = u_prev  # what a limiter's achieved twist could leave behind
        v_prev = np.zeros(tfs.model.nv)
        v_prev[trk.layout.u_cols[:3]] = trk.platform_limits.scale_into_speed_limits(u_prev)
        v = trk.step(q, (0.0, 0.0, 0.5), trk.nominal_torso(q))
        assert within_limits(trk, v, v_prev), (u_prev, trk.status, v[:3])


@pytest.mark.parametrize("path", PATHS)
def test_braking_state_keeps_every_limit_on_every_tick(tfs, path):
    """An axis too fast to stop before its soft limit (a reachable reset() state): braking until the QP is
    feasible again, every tick within the speed and acceleration limits and aligned."""
    trk = make(tfs, path, steering=False)
    q, beam, torso = station(trk, tfs)
    ix, jx = tfs.q_index("rx"), tfs.q_index("lx")
    q[ix] = q[jx] = 0.37
    trk.reset(velocity=[0.5, 0.3, 0.2, 1.4, 1.4, 0.9, 0.9])
    v_prev = np.zeros(tfs.model.nv)
    v_prev[trk.layout.u_cols] = (0.5, 0.3, 0.2, 1.4, 1.4, 0.9, 0.9)
    for _ in range(300):
        v = trk.step(q, beam, torso)
        assert within_limits(trk, v, v_prev)
        q = pin.integrate(tfs.model, q, v * DT)
        assert abs(q[ix] - q[jx]) <= 1e-9
        v_prev = v
    assert trk.report()["braking"] > 0


# ---- 6: absurd but finite inputs, complex inputs, degenerate rotations, predictor overflow -------------------
@pytest.mark.parametrize("path", PATHS)
def test_out_of_range_and_complex_inputs_are_named(tfs, path):
    trk = make(tfs, path, steering=False)
    q, beam, torso = station(trk, tfs)
    big_q = q.copy()
    big_q[:2] = 1e300
    q_c = q.astype(complex)
    q_c[0] += 1e-3j
    cases = [
        ((q, (1e308, 1e308, 0.0), torso), "joint_target out of range"),
        ((big_q, beam, torso), "q out of range"),
        ((q, beam, (2e6, 0.0, 0.0)), "torso out of range"),
        ((q, beam, torso, (0.0, 0.0, -1e7)), "joint_velocity out of range"),
        ((q, beam, torso, None, (1e300, 0.0, 0.0)), "torso_velocity out of range"),
        ((q, (np.nan, 0.0, 0.0), torso), "NaN or infinite values in joint_target"),
        ((q_c, beam, torso), "real numbers"),
        ((list(q_c), beam, torso), "real numbers"),
        ((q, np.array([1j, 0.0, 0.5]), torso), "3 numbers"),
        ((q, (complex(1, 1), 0.0, 0.5), torso), "3 numbers"),
    ]
    for args, match in cases:
        with pytest.raises(InputError, match=match):
            trk.step(*args)
    # the edge of the sane range is accepted
    far = np.array([1e6, -1e6, 0.5])
    assert np.all(np.isfinite(trk.step(q, far, torso)))


@pytest.mark.parametrize("path", PATHS)
def test_messages_are_identical_on_both_paths(tfs, path):
    if not K.HAVE_NUMBA:
        pytest.skip("one path only")
    fast, ref = make(tfs, "compiled", steering=False), make(tfs, "generic", steering=False)
    q, beam, torso = station(fast, tfs)
    big_q = q.copy()
    big_q[0] = -3e6
    for args in ((q, None, torso), (big_q, beam, torso), (q, beam, torso, (0.0, 1e9, 0.0)), (q, beam, (np.inf, 0, 0))):
        msgs = []
        for trk in (fast, ref):
            with pytest.raises(InputError) as exc:
                trk.step(*args)
            msgs.append(str(exc.value))
        assert msgs[0] == msgs[1]


def test_nominal_torso_rejects_a_degenerate_rotation(tfs):
    trk = WholeBodyTracker(tfs, dt=DT, steering=False)
    q = tfs.neutral()
    q[2:4] = (0.0, 0.0)
    with pytest.raises(InputError, match="unit length"):
        trk.nominal_torso(q)


def test_predictor_never_returns_non_finite_values():
    pred = TargetPredictor(3)
    pred.update(0.0, [1e308] * 3)
    with pytest.raises(InputError, match="overflow"):
        pred.update(1e-9, [-1e308] * 3)
    # the rejected sample left the predictor as it was: a held position, no NaN
    p, v = pred.predict(1.0)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))
    assert pred.n_samples == 1
    # a finite line whose value at a far time overflows
    pred = TargetPredictor(1, max_extrapolation_s=1e300)
    pred.update(0.0, [1e300])
    pred.update(1.0, [1e301])
    with pytest.raises(InputError, match="overflows"):
        pred.predict(1e300)
    with pytest.raises(InputError):
        pred.predict(math.nan)


# ---- 7: solver failures -------------------------------------------------------------------------------------
def _failing(*_args, **_kw):
    return np.full(5, np.nan), False


def _raising(*_args, **_kw):
    raise ValueError("solver blew up")


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("failure", [_failing, _raising])
def test_no_solver_succeeds_brakes_within_limits_and_reports_it(tfs, path, failure, monkeypatch):
    trk = make(tfs, path, steering=False)
    if trk.fast_path:
        trk.unconstrained_shortcut = False  # else the closed-form minimiser answers without a solver
    q, beam, torso = station(trk, tfs)
    u0 = np.array([0.8, -0.4, 0.3, 1.0, 1.0, -0.6, -0.6])
    trk.reset(velocity=u0)
    monkeypatch.setattr(trk.backend, "solve_packed", failure)
    v_prev = np.zeros(tfs.model.nv)
    v_prev[trk.layout.u_cols] = u0
    for k in range(20):
        v = trk.step(q, beam + [0.05, 0.0, 0.02], torso, (0.5, 0.0, 0.0))
        st = trk.status
        assert st.mode == "braking" and st.message == "no QP solver succeeded", st
        assert within_limits(trk, v, v_prev), k
        u, p = v[trk.layout.u_cols], v_prev[trk.layout.u_cols]
        assert np.all(np.abs(u) <= np.abs(p) + 1e-15)  # decelerating toward rest
        assert u[3] == u[4] and u[5] == u[6]  # the pairs move together: alignment kept
        q = pin.integrate(tfs.model, q, v * DT)
        v_prev = v
    assert trk.report()["braking"] == 20


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("failure", [_failing, _raising])
def test_failed_back_end_is_rescued_by_daqp(tfs, path, failure, monkeypatch):
    trk = make(tfs, path, solver="osqp", steering=False)
    ref = make(tfs, path, steering=False)
    for t in (trk, ref):
        if t.fast_path:
            t.unconstrained_shortcut = False
    q, beam, torso = station(trk, tfs)
    monkeypatch.setattr(trk.backend, "solve_packed", failure)
    target = beam + [0.05, 0.0, 0.02]
    v = trk.step(q, target, torso, (0.5, 0.0, 0.0))
    assert trk.status.mode == "relaxed" and trk.status.message.startswith("osqp failed")
    assert trk.status.message.endswith("solved by daqp")
    assert np.allclose(v, ref.step(q, target, torso, (0.5, 0.0, 0.0)), rtol=0.0, atol=1e-12)


def test_braking_from_a_drift_correction_keeps_every_axis_within_its_acceleration():
    """A pair whose axes move at different velocities (an alignment correction under way) brakes to one common
    velocity within a dt of both (the braking step is shared by both paths)."""
    trk = WholeBodyTracker(tk.load_tfs(), steering=False)
    prev = [0.0, 0.0, 0.0, 0.50, 0.505, -0.30, -0.296]  # [vx, vy, wz, rx, lx, rz, lz], pairs 4-5 mm/s apart
    u = trk._brake(prev)
    adt = np.asarray(trk.axis_limits.accel_mps2, dtype=float) * trk.dt
    assert np.all(np.abs(np.array(u[3:]) - np.array(prev[3:])) <= adt * (1 + 1e-12))
    assert u[3] == u[4] and u[5] == u[6]
    assert abs(u[3]) < 0.505 and abs(u[5]) < 0.30  # and it still brakes
