"""ICR solver, flip/desaturation helpers, SE(2) discretisation and odometry (tfs_kin.wheels)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tfs_kin as tk
from tfs_kin.params import GEOMETRY, WHEEL
from tfs_kin.wheels import (
    IcrSolver,
    Odometry,
    WheelStates,
    desaturate,
    discretize,
    exp_se2,
    log_se2,
    optimize_state,
    wrap_angle,
)

TWO = np.array(GEOMETRY.miwd_2_xy_m)
FOUR = np.array(GEOMETRY.miwd_4_xy_m)


def exact(positions):
    """Solver without heading hold (exact inverse for the property tests)."""
    return IcrSolver(positions, hold_speed=0.0, release_speed=0.0)


# ------------------------------------------------------------------------------------------------ strategies
@st.composite
def layouts(draw):
    n = draw(st.integers(2, 6))
    pts = draw(
        st.lists(
            st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)), min_size=n, max_size=n
        )
    )
    p = np.array(pts)
    d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    if d.min() < 0.05:
        p = p + np.arange(n)[:, None] * np.array([0.1, 0.07])  # spread coincident draws deterministically
    return p


twists = st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
points = st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))


# ------------------------------------------------------------------------------------------------ properties
@settings(max_examples=200, deadline=None)
@given(layouts(), twists, points)
def test_inverse_forward_round_trip(pos, twist, about):
    sol = exact(pos)
    stt = sol.inverse(twist, about=about)
    xi, res = sol.forward(stt.angles, stt.speeds)
    origin = sol.to_origin(twist, about)
    scale = max(1.0, float(np.abs(origin).max()))
    assert np.allclose(xi, origin, rtol=0, atol=1e-9 * scale)
    assert res <= 1e-9 * scale
    assert np.all(stt.speeds >= 0.0)
    assert np.all((stt.angles > -math.pi) & (stt.angles <= math.pi))


@settings(max_examples=200, deadline=None)
@given(layouts(), twists, points, st.floats(-math.pi, math.pi))
def test_frame_rotation_invariance(pos, twist, about, phi):
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, -s], [s, c]])
    a = exact(pos).inverse(twist, about=about)
    vr = rot @ np.array(twist[:2])
    b = exact(pos @ rot.T).inverse((vr[0], vr[1], twist[2]), about=tuple(rot @ np.array(about)))
    assert np.allclose(a.speeds, b.speeds, atol=1e-9)
    moving = a.speeds > 1e-6
    diff = wrap_angle(b.angles - a.angles - phi)
    assert np.all(np.abs(diff[moving]) < 1e-7)


@settings(max_examples=100, deadline=None)
@given(layouts(), twists, st.lists(st.booleans(), min_size=6, max_size=6))
def test_forward_is_flip_invariant_and_detects_slip(pos, twist, flips):
    sol = exact(pos)
    stt = sol.inverse(twist)
    f = np.array(flips[: sol.n])
    ang = wrap_angle(np.where(f, stt.angles + math.pi, stt.angles))
    spd = np.where(f, -stt.speeds, stt.speeds)
    xi, res = sol.forward(ang, spd)
    assert np.allclose(xi, twist, atol=1e-9 * max(1.0, np.abs(twist).max()))
    assert res <= 1e-9 * max(1.0, np.abs(twist).max())
    # one wheel pushed by 0.1 m/s towards another (no rigid motion changes their distance): slip is seen
    u = sol.velocities(twist)
    e = (pos[0] - pos[1]) / np.linalg.norm(pos[0] - pos[1])
    u[0] += 0.1 * e
    _, res2 = sol.forward(np.arctan2(u[:, 1], u[:, 0]), np.hypot(u[:, 0], u[:, 1]))
    assert res2 > 1e-3


def test_batch_matches_single():
    rng = np.random.default_rng(3)
    sol = exact(FOUR)
    tw = rng.uniform(-2, 2, (500, 3))
    b = sol.inverse(tw, about=(0.3, -0.2))
    assert b.angles.shape == (500, 4) and b.speeds.shape == (500, 4)
    for k in (0, 17, 499):
        one = sol.inverse(tuple(tw[k]), about=(0.3, -0.2))
        assert np.allclose(one.angles, b.angles[k]) and np.allclose(one.speeds, b.speeds[k])
    xi, res = sol.forward(b.angles, b.speeds)
    assert np.allclose(xi, sol.to_origin(tw, (0.3, -0.2)), atol=1e-12) and res.max() < 1e-12


# ------------------------------------------------------------------------------------------------ hand cases
def test_two_wheel_hand_cases():
    sol = IcrSolver(TWO)
    # pure translation forward and sideways
    s = sol.inverse((1.0, 0.0, 0.0))
    assert np.allclose(s.angles, 0.0) and np.allclose(s.speeds, 1.0)
    assert sol.icr((1.0, 0.0, 0.0)) is None
    s = sol.inverse((0.0, 0.5, 0.0))
    assert np.allclose(s.angles, math.pi / 2) and np.allclose(s.speeds, 0.5)
    # spin in place: front wheel (0.35, 0) moves +y, rear wheel -y, both at 0.35 m/s per rad/s
    s = sol.inverse((0.0, 0.0, 1.0))
    assert np.allclose(s.angles, [math.pi / 2, -math.pi / 2]) and np.allclose(s.speeds, 0.35)
    assert np.allclose(sol.icr((0.0, 0.0, 1.0)), [0.0, 0.0])
    # ICR on the front wheel: it stands still and keeps its previous heading; the rear one moves at 0.7 m/s
    s = sol.inverse((0.0, 0.0, 1.0), about=(0.35, 0.0), previous=np.array([0.3, 0.0]))
    assert s.held.tolist() == [True, False]
    assert s.angles[0] == pytest.approx(0.3) and abs(s.speeds[0]) < 1e-12
    assert s.angles[1] == pytest.approx(-math.pi / 2) and s.speeds[1] == pytest.approx(0.7)
    assert np.allclose(sol.icr((0.0, 0.0, 1.0), about=(0.35, 0.0)), [0.35, 0.0])
    # off-centre centre of rotation: turning at 1 rad/s about (0, 1) (the point itself at rest)
    s = sol.inverse((0.0, 0.0, 1.0), about=(0.0, 1.0))
    assert s.angles[0] == pytest.approx(math.atan2(0.35, 1.0)) and s.speeds[0] == pytest.approx(math.hypot(1, 0.35))
    assert s.angles[1] == pytest.approx(math.atan2(-0.35, 1.0))
    assert np.allclose(sol.icr((0.0, 0.0, 1.0), about=(0.0, 1.0)), [0.0, 1.0])


def test_four_wheel_hand_cases():
    sol = IcrSolver(FOUR)
    s = sol.inverse((0.0, 1.0, 0.0))
    assert np.allclose(s.angles, math.pi / 2) and np.allclose(s.speeds, 1.0)
    s = sol.inverse((0.0, 0.0, 2.0))
    x, y = FOUR[:, 0], FOUR[:, 1]
    assert np.allclose(s.speeds, 2.0 * np.hypot(x, y))
    assert np.allclose(s.angles, np.arctan2(x, -y))  # perpendicular to the radius, CCW
    # translation + rotation about the rear axle centre (-1.65, 0): the rear wheels move along +-x only
    s = sol.inverse((0.0, 0.0, 1.0), about=(-1.65, 0.0))
    assert np.allclose(s.angles[2:], [math.pi, 0.0]) and np.allclose(s.speeds[2:], 0.625)


def test_heading_hold_hysteresis():
    sol = IcrSolver(TWO, hold_speed=1e-3, release_speed=2e-3)
    prev = sol.inverse((0.0, 1.0, 0.0))  # both at pi/2
    # 1.5 mm/s along x: below the release speed, the wheels were not held -> they follow atan2
    s1 = sol.inverse((1.5e-3, 0.0, 0.0), previous=prev)
    assert not s1.held.any() and np.allclose(s1.angles, 0.0)
    # 0.5 mm/s: held at the previous heading, reported speed = projection (0 here, perpendicular)
    s2 = sol.inverse((0.0, 0.0, 0.0), previous=prev)
    assert s2.held.all() and np.allclose(s2.angles, math.pi / 2) and np.allclose(s2.speeds, 0.0)
    s3 = sol.inverse((1.5e-3, 0.0, 0.0), previous=s2)  # still inside the hysteresis band: stays held
    assert s3.held.all() and np.allclose(s3.angles, math.pi / 2)
    s4 = sol.inverse((2.5e-3, 0.0, 0.0), previous=s3)  # above the release speed: released
    assert not s4.held.any() and np.allclose(s4.angles, 0.0)


def test_optimize_state_and_desaturate():
    a, v = optimize_state(3.0, 1.0, 0.0)
    assert a == pytest.approx(3.0 - math.pi) and v == -1.0
    a, v = optimize_state(0.5, 1.0, 0.0)
    assert (a, v) == (0.5, 1.0)
    # hysteresis: 95 degrees away -> flip only without a 10-degree margin
    ang = math.radians(95)
    assert optimize_state(ang, 1.0, 0.0)[1] == -1.0
    assert optimize_state(ang, 1.0, 0.0, hysteresis=math.radians(15))[1] == 1.0
    aa, vv = optimize_state(np.array([3.0, 0.2]), np.array([1.0, 2.0]), np.array([0.0, 0.0]))
    assert np.allclose(vv, [-1.0, 2.0])
    assert np.allclose(desaturate([3.0, -1.5, 0.75], 1.5), [1.5, -0.75, 0.375])
    assert np.allclose(desaturate([0.3, -0.2], 1.5), [0.3, -0.2])
    assert np.allclose(desaturate([[3.0, 1.0], [0.0, 0.0]], 1.5), [[1.5, 0.5], [0.0, 0.0]])


def test_drive_rates_and_coupling():
    sol = IcrSolver(TWO, steer_drive_coupling=0.5)
    assert sol.wheel_radius_m == pytest.approx(WHEEL.radius_m)
    rate = sol.drive_rates([0.75, -0.75], [0.0, 2.0])
    assert np.allclose(rate, [0.75 / 0.075, -0.75 / 0.075 - 1.0])
    # rolled distance inverts the rate relation (encoder increments over dt)
    dt = 0.01
    dist = sol.rolled_distances(rate * dt, np.array([0.0, 2.0]) * dt)
    assert np.allclose(dist, [0.75 * dt, -0.75 * dt])
    assert IcrSolver(TWO).steer_drive_coupling == WHEEL.steer_drive_coupling


# ------------------------------------------------------------------------------------------------ SE(2)
@settings(max_examples=100, deadline=None)
@given(twists, st.floats(1e-4, 0.5))
def test_discretize_matches_pinocchio_exp(twist, dt):
    if abs(twist[2] * dt) >= 3.0:
        return
    d = discretize(twist, dt)
    m = pin.exp6(pin.Motion(np.array([d[0], d[1], 0.0]) * dt, np.array([0.0, 0.0, d[2]]) * dt))
    assert np.allclose(m.translation[:2], np.array(twist[:2]) * dt, atol=1e-12)
    assert d[2] == pytest.approx(twist[2])
    # exp/log are inverse and agree with pinocchio's log6
    pose = exp_se2(twist[0] * dt, twist[1] * dt, twist[2] * dt)
    assert np.allclose(log_se2(*pose), np.array(twist) * dt, atol=1e-12)
    lg = pin.log6(pin.SE3(pin.rpy.rpyToMatrix(0, 0, pose[2]), np.array([pose[0], pose[1], 0.0])))
    assert np.allclose([lg.linear[0], lg.linear[1], lg.angular[2]], np.array(twist) * dt, atol=1e-9)


def test_odometry_quarter_circle_is_exact():
    """Drive a quarter circle of radius 2 m to the left in only 4 ticks: exact arc integration ends on it."""
    sol = IcrSolver(TWO)
    radius, v = 2.0, 0.5
    twist = (v, 0.0, v / radius)
    duration = 0.5 * math.pi * radius / v
    ticks = 4
    dt = duration / ticks
    stt = sol.inverse(twist)
    odo = Odometry(sol)
    for _ in range(ticks):
        pose = odo.update(stt.speeds * dt, stt.angles)
    assert np.allclose(pose, (radius, radius, math.pi / 2), atol=1e-12)
    assert odo.last_residual < 1e-12
    # external heading: the same arc with a heading sensor reading the true yaw
    odo = Odometry(sol, pose=(1.0, -1.0, 0.0))
    for k in range(ticks):
        pose = odo.update(stt.speeds * dt, stt.angles, heading=(k + 1) * (math.pi / 2) / ticks)
    assert np.allclose(pose, (1.0 + radius, -1.0 + radius, math.pi / 2), atol=1e-12)


def test_from_robot_matches_params():
    for variant, ref in (("2miwd", TWO), ("4miwd", FOUR)):
        sol = IcrSolver.from_robot(tk.load_tfs(variant))
        assert np.allclose(sol.positions, ref)
    with pytest.raises(tk.InputError):
        IcrSolver.from_robot(object())


# ------------------------------------------------------------------------------------------------ bad input
def test_bad_input_raises_typed_errors():
    with pytest.raises(tk.InputError, match="at least 2"):
        IcrSolver(np.zeros((0, 2)))
    with pytest.raises(tk.InputError, match="at least 2"):
        IcrSolver([[0.0, 0.0]])
    with pytest.raises(tk.InputError, match="coincide"):
        IcrSolver([[0.1, 0.2], [0.5, 0.5], [0.1, 0.2]])
    with pytest.raises(tk.InputError, match="shape"):
        IcrSolver([0.1, 0.2, 0.3])
    with pytest.raises(tk.InputError, match="NaN"):
        IcrSolver([[0.0, float("nan")], [1.0, 0.0]])
    sol = IcrSolver(TWO)
    with pytest.raises(tk.InputError):
        sol.inverse((float("nan"), 0.0, 0.0))
    with pytest.raises(tk.InputError):
        sol.inverse(np.zeros((4, 2)))
    with pytest.raises(tk.InputError):
        sol.inverse((1.0, 0.0, 0.0), about=(0.0, float("inf")))
    with pytest.raises(tk.InputError):
        sol.inverse((1.0, 0.0))
    with pytest.raises(tk.InputError):
        sol.forward([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(tk.InputError):
        sol.forward([0.0, 0.0], [1.0])
    with pytest.raises(tk.InputError):
        sol.icr(np.zeros((2, 3)))
    with pytest.raises(tk.InputError):
        desaturate([1.0, 2.0], 0.0)
    with pytest.raises(tk.InputError):
        desaturate([], 1.0)
    with pytest.raises(tk.InputError):
        discretize((1.0, 0.0, 0.0), -0.1)
    with pytest.raises(tk.InputError):
        discretize((1.0, 0.0, 400.0), 0.01)
    with pytest.raises(tk.InputError):
        Odometry(sol).update([0.1], [0.0, 0.0])
    with pytest.raises(tk.InputError):
        Odometry("solver")
    with pytest.raises(tk.InputError):
        optimize_state(float("nan"), 1.0, 0.0)
    assert isinstance(sol.inverse((1.0, 0.0, 0.0)), WheelStates)
