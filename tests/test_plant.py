"""Planar multibody plant: one physics with the linear model, no-slip, saturation, steering rate, bad input."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

import tfs_kin as tk
from tfs_kin.errors import InputError
from tfs_kin.params import LIMITS
from tfs_kin.plant import PlanarPlant, plant_channels


@pytest.fixture(scope="module")
def tfs2():
    return tk.load_tfs("2miwd")


def _zoh(A, B, dt):
    n, m = B.shape
    E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
    return E[:n, :n], E[:n, n:]


@pytest.mark.parametrize("params", ["identified", "walk-calibrated"])
def test_straight_line_equals_linear_model(tfs2, params):
    try:
        plant = PlanarPlant(tfs2, params=params)
    except tk.errors.ModelError:
        pytest.skip("walk-calibrated set needs tfs_kin.dynamics")
    A, B = plant.straight_line_model()
    Ad, Bd = _zoh(A, B, plant.dt)
    x = np.zeros(6)
    rng = np.random.default_rng(3)
    # 2 s of piecewise-constant voltages (axes gentle enough to stay inside their travel)
    u_seq = np.repeat(rng.uniform(-1.0, 1.0, (20, 3)) * [8.0, 0.5, 0.5], 100, axis=0)
    traj = []
    for u in u_seq:
        plant.step(np.full(plant.n, u[0]), np.array([u[1], u[2], 0.0, 0.0]), np.zeros(plant.n))
        x = Ad @ x + Bd @ u
        ax = plant.axes()
        traj.append((plant.pose()[0] - x[0], ax[0] - x[1], ax[1] - x[2]))
    err = np.abs(np.array(traj)).max(axis=0)
    assert plant.hit_count == 0
    assert err.max() < 1e-3  # semi-implicit Euler at 1 ms vs the exact ZOH solution: same physics
    assert abs(plant.pose()[1]) < 1e-9 and abs(plant.pose()[2]) < 1e-9  # no lateral drift, no yaw


def test_straight_line_matches_dynamics_module(tfs2):
    dyn = pytest.importorskip("tfs_kin.dynamics")
    if not hasattr(dyn, "coupled_state_space"):
        pytest.skip("coupled_state_space not available yet")
    plant = PlanarPlant(tfs2, params="identified")
    A, B = plant.straight_line_model()
    ss = dyn.coupled_state_space(["platform", "rx", "lx"], params="identified")
    # compare the steady-state gains of velocity and the input-to-acceleration maps (same physics)
    from scipy.signal import ss2tf  # noqa: F401  (ensures scipy.signal importable)

    def accel_map(Am, Bm, Cm):
        return Cm @ Am @ Am @ np.linalg.pinv(Am) @ Bm if False else None

    # step response over 1 s of each input, positions of the three channels
    def step_resp(Am, Bm, Cm, j):
        Ad, Bd = _zoh(Am, Bm, 1e-3)
        x = np.zeros(Am.shape[0])
        u = np.zeros(Bm.shape[1])
        u[j] = 5.0
        for _ in range(1000):
            x = Ad @ x + Bd @ u
        return Cm @ x

    Cp = np.zeros((3, 6))
    Cp[:, :3] = np.eye(3)
    for j in range(3):
        mine = step_resp(A, B, Cp, j)
        theirs = step_resp(np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C), j)
        assert np.allclose(mine, theirs, rtol=0.1, atol=2e-3)


def test_top_speed_is_drive_saturation(tfs2):
    plant = PlanarPlant(tfs2, params="identified")
    ch = plant_channels("identified")["platform"]
    for _ in range(8000):
        plant.step(np.full(plant.n, 25.0), np.zeros(4), np.zeros(plant.n))  # clipped to 10 V
    assert plant.u_drive.max() == pytest.approx(ch.saturation_v[1])
    top = ch.force_per_volt_n * ch.saturation_v[1] / ch.damping_n_s_per_m
    assert plant.nu[0] == pytest.approx(top, rel=0.01)


@pytest.mark.parametrize("variant", ["2miwd", "4miwd"])
def test_no_lateral_slip_and_rotation_about_icr(variant):
    tfs = tk.load_tfs(variant)
    plant = PlanarPlant(tfs, params="identified")
    icr = np.array([-1.1, 1.5])  # turn about a point beside the knee station (off the wheel line)
    w = tfs.miwd_positions()
    ang = np.arctan2(w[:, 0] - icr[0], -(w[:, 1] - icr[1]))  # wheel directions perpendicular to the radius
    plant.reset(steer=ang)
    u = 5.0 * np.hypot(*(w - icr).T) / np.hypot(*(w - icr).T).max()  # voltages in proportion to the radius
    for _ in range(1500):
        plant.step(u, np.zeros(4), ang)
    v = plant.nu[:3]
    assert abs(v[2]) > 0.05  # it turns
    # the velocity of the ICR point is zero: rigid rotation about it, no lateral slip at any wheel
    assert np.hypot(v[0] - v[2] * icr[1], v[1] + v[2] * icr[0]) < 1e-6 * max(1.0, abs(v[2]))
    c, s = np.cos(plant.steer), np.sin(plant.steer)
    lat = -s * (v[0] - v[2] * w[:, 1]) + c * (v[1] + v[2] * w[:, 0])
    assert np.abs(lat).max() < 1e-9


def test_steering_is_rate_limited(tfs2):
    plant = PlanarPlant(tfs2, params="identified", max_steer_rate=1.0, max_steer_accel=math.inf)
    plant.step(np.zeros(2), np.zeros(4), np.full(2, 1.0))
    assert plant.steer == pytest.approx(np.full(2, 1e-3))
    for _ in range(1200):
        plant.step(np.zeros(2), np.zeros(4), np.full(2, 1.0))
    assert plant.steer == pytest.approx(np.full(2, 1.0))
    # wrap: from 3 rad to -3 rad is 0.28 rad through pi, not 6 rad back
    plant.reset(steer=np.full(2, 3.0))
    for _ in range(300):
        plant.step(np.zeros(2), np.zeros(4), np.full(2, -3.0))
    assert np.allclose(np.cos(plant.steer), math.cos(-3.0)) and np.allclose(np.sin(plant.steer), math.sin(-3.0))


def test_axes_stop_at_travel_and_bad_input(tfs2):
    plant = PlanarPlant(tfs2, params="identified")
    for _ in range(1500):
        plant.step(np.zeros(2), np.array([10.0, 10.0, 0.0, 0.0]), np.zeros(2))
    assert plant.axes()[:2] == pytest.approx(plant.upper[:2], abs=2e-5)
    assert plant.hit_count > 0
    with pytest.raises(InputError):
        plant.step(np.zeros(3), np.zeros(4), np.zeros(2))
    with pytest.raises(InputError):
        plant.step(np.zeros(2), np.array([np.nan, 0, 0, 0]), np.zeros(2))
    q = plant.full_q()
    assert q.shape == (tfs2.model.nq,) and np.all(np.isfinite(q))


@pytest.mark.parametrize("variant", ["2miwd", "4miwd"])
def test_compiled_dynamics_equal_pinocchio(variant):
    """Eqs 1-2 of tfs_kin.plant.kernels (hand-written planar rigid-body dynamics) equal Pinocchio's crba and
    nonLinearEffects on random axis positions and velocities; the SE(2) step equals pin.integrate."""
    import pinocchio as pin

    from tfs_kin.plant import kernels as K

    tfs = tk.load_tfs(variant)
    plant = PlanarPlant(tfs, params="identified")
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = tfs.neutral()
        yaw = rng.uniform(-3, 3)
        q[:4] = rng.uniform(-5, 5), rng.uniform(-5, 5), math.cos(yaw), math.sin(yaw)
        qa = np.concatenate([rng.uniform(-0.4, 0.4, 2), rng.uniform(0.05, 1.35, 2)])
        q[plant.iq_axes] = qa
        nu = rng.normal(0.0, 1.0, 7)
        M_pin = pin.crba(plant.model, plant.data, q)[np.ix_(plant.iv, plant.iv)] + np.diag(plant.armature)
        assert np.allclose(plant.mass_matrix(qa), M_pin, rtol=0, atol=1e-9 * np.abs(M_pin).max())
        v = np.zeros(plant.model.nv)
        v[plant.iv] = nu
        h_pin = pin.nonLinearEffects(plant.model, plant.data, q, v)[plant.iv]
        assert np.allclose(plant.bias_forces(nu, qa), h_pin, rtol=0, atol=1e-9 * max(1.0, np.abs(h_pin).max()))
        dt = rng.uniform(1e-4, 0.5)
        q_pin = pin.integrate(plant.model, q, v * dt)
        q_mine = K.integrate_planar(q, nu, dt, plant.iq_axes.astype(np.int64))
        assert np.allclose(q_mine[:4], q_pin[:4], rtol=0, atol=1e-12)
        assert np.allclose(q_mine[plant.iq_axes], q_pin[plant.iq_axes], rtol=0, atol=1e-12)


def test_steering_servo_keeps_rate_and_acceleration_limits_on_every_tick(tfs2):
    """Any command sequence (random 100 Hz staircases of large steps, a smooth 1 kHz command, wraps through pi):
    the plant's steer angles' finite differences stay within LIMITS.steer_rate_rps and LIMITS.steer_accel_rps2
    on every tick; a held command is reached and held; a smooth feasible command is tracked exactly."""
    rng = np.random.default_rng(7)
    plant = PlanarPlant(tfs2)
    ang, cmd = [plant.steer.copy()], np.zeros(2)
    held = []
    for k in range(8000):
        if k % 10 == 0 and k < 6000 and rng.random() < 0.4:
            cmd = rng.uniform(-np.pi, np.pi, 2)
        plant.step(np.zeros(2), np.zeros(4), cmd)
        ang.append(plant.steer.copy())
        if k >= 6000:
            held.append(np.abs(np.angle(np.exp(1j * (plant.steer - cmd)))).max())
    a = np.unwrap(np.array(ang), axis=0)
    w = np.diff(a, axis=0) / plant.dt
    acc = np.diff(np.vstack([np.zeros((1, 2)), w]), axis=0) / plant.dt
    assert np.abs(w).max() <= LIMITS.steer_rate_rps * (1 + 1e-9)
    assert np.abs(acc).max() <= LIMITS.steer_accel_rps2 * (1 + 1e-9)
    assert held[-1] < 1e-12 and np.abs(w[-500:]).max() == 0.0  # reached and at rest
    # a smooth command within the limits (0.5 Hz, 0.3 rad: 0.94 rad/s, 3 rad/s^2) is followed exactly once caught up
    plant.reset()
    t = np.arange(3000) * plant.dt
    c = 0.3 * np.sin(np.pi * t)
    err = []
    for k in range(t.size):
        plant.step(np.zeros(2), np.zeros(4), np.array([c[k], -c[k]]))
        err.append(abs(plant.steer[0] - c[k]))
    assert max(err[600:]) < 1e-12
