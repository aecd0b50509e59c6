"""Controllers, sensors, decoupling, alignment and the closed-loop simulator."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import tfs_kin as tk
from tfs_kin.control import PD, Alignment, ClosedLoop, LegacyPI, check_well_posed, sample_ticks, solve_inverted, zoh
from tfs_kin.control import loop as loop_mod
from tfs_kin.control.loop import closed_loop_matrices
from tfs_kin.dynamics import coupled_state_space

DT = 1e-3


def step(n, at, value, cols=1):
    t = np.arange(n) * DT
    return np.repeat(np.where(t >= at, value, 0.0)[:, None], cols, axis=1)


def test_sample_ticks_and_zoh():
    m = sample_ticks(3000, DT, 60.0)
    assert m[0] and m.sum() == 180  # 60 samples per second
    gaps = np.diff(np.nonzero(m)[0])
    assert set(gaps) <= {16, 17}
    assert sample_ticks(10, DT, None).all() and sample_ticks(10, DT, 5000.0).all()
    t = np.arange(100) * DT
    held = zoh(t, t, 50.0, DT)
    assert np.all(held[:20] == 0.0) and held[20] == pytest.approx(0.02) and np.all(np.diff(held) >= 0)
    with pytest.raises(tk.InputError):
        sample_ticks(10, DT, -1.0)


def test_linear_loop_is_the_exact_discretisation():
    """Unsaturated, every sensor each tick: the simulator equals the ZOH-discretised closed loop."""
    loop = ClosedLoop(["platform", "lx"], "identified", "coupled")
    r = np.zeros((2000, 2))
    r[100:, 1] = 0.0005  # small: no saturation
    res = loop.simulate(r)
    assert np.max(np.abs(res.u)) < 10.0
    phi, br = closed_loop_matrices(loop)
    z = np.zeros(phi.shape[0])
    ys = []
    for k in range(r.shape[0]):
        ys.append(z[[0, 2]])
        z = phi @ z + br @ r[k]
    assert np.max(np.abs(np.array(ys) - res.y)) < 1e-12
    # and the plant part is scipy's exact ZOH discretisation of coupled_state_space
    ss = coupled_state_space(["platform", "lx"])
    ad, *_ = signal.cont2discrete((ss.A, ss.B, ss.C, ss.D), DT, method="zoh")
    assert np.allclose(loop._pieces["ad"], ad)


def test_pd_filtered_derivative_on_a_ramp():
    """Open the loop (zero plant gain): the derivative of a ramp error converges to its slope."""
    from tfs_kin.dynamics import channel_parameters, with_values

    p = channel_parameters()
    weak = {"lx": with_values(p["lx"], force_per_volt_n=1e-12)}
    pd = PD(0.0, 1.0, tf_s=0.01)
    loop = ClosedLoop(["lx"], weak, gains={"lx": pd}, ground_reference=False)
    t = np.arange(500) * DT
    res = loop.simulate((0.002 * t)[:, None])  # 2 mm/s ramp: u = kd * de/dt -> 0.002 V
    assert res.m[-1, 0] == pytest.approx(0.002, rel=1e-3)
    assert res.m[5, 0] < 0.002  # filtered: it rises, no derivative kick above the slope


def test_saturation_limits_hold_and_verticals_are_shifted():
    loop = ClosedLoop(["platform", "lx", "lz"], "identified", "coupled")
    r = np.zeros((1500, 3))
    r[:, 2] = 0.5
    r[200:, 0] = 0.5
    r[200:, 1] = 0.5
    r[700:, 2] = 0.1
    res = loop.simulate(r)
    lo, hi = res.saturation_v[:, 0], res.saturation_v[:, 1]
    assert np.all(res.u >= lo - 1e-12) and np.all(res.u <= hi + 1e-12)
    assert res.u[:, 0].max() == pytest.approx(10.0) and res.u[:, 2].min() == pytest.approx(-10.72)


def test_compiled_kernel_matches_the_interpreted_one(monkeypatch):
    """numba compiles the kernel faithfully (decoupler loop, Stribeck friction, alignment, quantisation, noise)."""
    r = np.zeros((1200, 5))
    r[:, 3:] = 0.5
    r[100:, 0] = 0.3
    r[100:, 1:3] = 0.35
    kw = dict(sensor_rate_hz={"platform": 50, "rx": 60, "lx": 60, "rz": 60, "lz": 60}, horizontal="stribeck",
              alignment=[Alignment("lx", "rx"), Alignment("lz", "rz")], quantization_m=1e-6,
              noise_std_m={"rx": 1e-4}, seed=3)  # fmt: skip
    for scheme in ("inverted", "simplified"):
        loop = ClosedLoop(["platform", "rx", "lx", "rz", "lz"], "walk-calibrated", scheme, **kw)
        fast = loop.simulate(r)
        assert fast.info["jit"]
        monkeypatch.setattr(loop_mod, "_JIT", loop_mod._kernel_loops)
        slow = loop.simulate(r)
        monkeypatch.setattr(loop_mod, "_JIT", None)
        assert not slow.info["jit"]
        assert np.allclose(fast.y, slow.y, atol=1e-12) and np.allclose(fast.u, slow.u, atol=1e-9)


def test_simulator_agrees_with_python_control_on_the_saturated_walk():
    """Independent reference: the five-channel coupled loop with the seed's PD, saturated most of the walk, built
    as a python-control interconnection and simulated by ``input_output_response``."""
    pytest.importorskip("control")
    from tfs_kin.control.peer import python_control_loop, python_control_response
    from tfs_kin.dynamics import CHANNELS
    from tfs_kin.studies.linear import motion_inputs

    mo = motion_inputs("gait", dt=1e-3)
    xt, xk, zk = mo["torso_x"][:2000], mo["knee_x"][:2000], mo["knee_z"][:2000]
    r = np.stack([xt - xt[0], xk - xt[0], xk - xt[0], zk, zk], axis=1)
    r -= r[0]
    loop = ClosedLoop(CHANNELS, "identified", "coupled")
    ours = loop.simulate(r, x0=np.zeros(5))
    assert np.mean(np.any(np.abs(ours.u) >= 9.999, axis=1)) > 0.2  # the saturation is exercised
    peer = python_control_response(python_control_loop(loop), r, 1e-3)
    assert np.max(np.abs(ours.y - peer)) < 1e-9


def test_deterministic_noise_and_quantisation():
    r = step(800, 0.1, 0.01)
    a = ClosedLoop(["lx"], noise_std_m={"lx": 1e-4}, seed=1, ground_reference=False).simulate(r)
    b = ClosedLoop(["lx"], noise_std_m={"lx": 1e-4}, seed=1, ground_reference=False).simulate(r)
    c = ClosedLoop(["lx"], noise_std_m={"lx": 1e-4}, seed=2, ground_reference=False).simulate(r)
    assert np.array_equal(a.y, b.y) and not np.array_equal(a.y, c.y)
    q = ClosedLoop(["rx", "lx"], quantization_m=5e-6, alignment=[Alignment("lx", "rx")]).simulate(
        np.repeat(r, 2, axis=1)
    )
    assert np.all(np.isfinite(q.y))
    with pytest.raises(tk.InputError):
        ClosedLoop(["lx"], noise_std_m={"rx": 1e-4})


def _tito(scheme, r, params="identified"):
    return ClosedLoop(["platform", "lx"], params, scheme, ground_reference=False).simulate(r)


@pytest.mark.parametrize("scheme", ["simplified", "inverted", "ideal"])
def test_decoupling_removes_the_interaction(scheme):
    r = np.zeros((3000, 2))
    r[200:, 1] = 0.002  # a small axis step (no saturation): the coupled platform is pushed back
    coupled = _tito("coupled", r)
    dec = _tito(scheme, r)
    disturb_c = np.max(np.abs(coupled.y[:, 0]))
    disturb_d = np.max(np.abs(dec.y[:, 0]))
    assert disturb_c > 1e-5
    assert disturb_d < 0.05 * disturb_c
    # the axis still reaches its target
    assert dec.y[-1, 1] == pytest.approx(0.002, abs=5e-5)


def test_ideal_decoupling_gives_the_uncoupled_axis_response():
    """K = G^-1 Q with Q the uncoupled channel models: the axis moves as if the platform were locked."""
    r = np.zeros((1500, 2))
    r[100:, 1] = 0.002
    ideal = _tito("ideal", r)
    alone = ClosedLoop(["lx"], ground_reference=False).simulate(r[:, 1:])
    assert np.max(np.abs(ideal.y[:, 1] - alone.y[:, 0])) < 2e-6  # 1 kHz discretisation of G K only


def test_inverted_decoupling_stays_decoupled_under_saturation():
    r = np.zeros((3000, 2))
    r[200:, 0] = 0.3  # a large platform step saturates the platform drive
    coupled = _tito("coupled", r)
    inv = _tito("inverted", r)
    assert np.max(np.abs(inv.u[:, 0])) == pytest.approx(10.0)
    # the axis (target 0 relative to the platform) is disturbed by the platform's acceleration when coupled
    assert np.max(np.abs(inv.y[:, 1])) < 0.2 * np.max(np.abs(coupled.y[:, 1]))
    assert inv.info["inverted_loop_gain"] < 1.0


def test_inverted_algebraic_loop_well_posed():
    d = np.array([[0.0, 1.6], [0.037, 0.0]])
    rho = check_well_posed(d)
    assert rho == pytest.approx(np.sqrt(1.6 * 0.037))
    rng = np.random.default_rng(0)
    a = rng.normal(0, 15, size=(200, 2))
    lo, hi = np.full(2, -10.0), np.full(2, 10.0)
    for ai in a:
        u = solve_inverted(ai, d, lo, hi)
        assert np.allclose(u, np.clip(ai + d @ u, lo, hi), atol=1e-11)
    with pytest.raises(tk.ModelError):
        check_well_posed(np.array([[0.0, 2.0], [0.6, 0.0]]))


@pytest.mark.parametrize("kind,bound_mm", [("sensor", 3.0), ("master-slave", 3.0)])
def test_alignment_on_a_virtual_step(kind, bound_mm):
    from tfs_kin.dynamics.multibody import physical_params

    r = step(2000, 0.5, 0.1, cols=2)  # 100 mm step seen by the right axis' camera (8.3)
    loop = ClosedLoop(["rx", "lx"], physical_params(), sensor_rate_hz={"rx": 60.0, "lx": 60.0},
                      alignment=[Alignment("lx", "rx", kind)], design_params="identified")  # fmt: skip
    res = loop.simulate(r)
    dev = np.max(np.abs(res.y[:, 0] - res.y[:, 1])) * 1e3
    assert 0.0 < dev < bound_mm  # the axes differ (50 vs 47 kg) yet stay within the seed's 3 mm
    assert res.y[-1, 1] == pytest.approx(0.1, abs=1e-3)


def test_legacy_pi_schedule():
    pi = LegacyPI(100.0, 50.0)
    r = step(4000, 0.1, 0.05)
    res = ClosedLoop(["lx"], controller="legacy-pi", ground_reference=False).simulate(r)
    assert abs(res.error[-1, 0]) < 1e-3
    # the scheduled gain halves kp below 10 mm: the command for a 5 mm error is half the PD's proportional part
    small = ClosedLoop(["lx"], gains={"lx": pi}, ground_reference=False).simulate(step(3, 0.0005, 0.005))
    assert small.m[1, 0] == pytest.approx(0.5 * 100.0 * 0.005, rel=1e-9)


def test_bidirectional_friction_is_asymmetric():
    up = ClosedLoop(["lx"], horizontal="bidirectional", ground_reference=False).simulate(step(1500, 0.1, 0.02))
    down = ClosedLoop(["lx"], horizontal="bidirectional", ground_reference=False).simulate(step(1500, 0.1, -0.02))
    assert not np.allclose(up.y[:, 0], -down.y[:, 0], atol=1e-5)


def test_closed_loop_bad_input():
    with pytest.raises(tk.InputError):
        ClosedLoop(["lx"], scheme="magic")
    with pytest.raises(tk.InputError):
        ClosedLoop(["lx"]).simulate(np.zeros((10, 2)))
    with pytest.raises(tk.InputError):
        ClosedLoop(["lx"]).simulate(np.full((10, 1), np.nan))
    with pytest.raises(tk.InputError):
        ClosedLoop(["rx", "lz"], alignment=[Alignment("lz", "rx")])
