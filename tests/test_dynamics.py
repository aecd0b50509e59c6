"""Channel models, the coupled state space and its transfer-function views (seed 5-8, SPEC section 3)."""

from __future__ import annotations

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.dynamics import (
    CHANNELS,
    cancel_common_roots,
    channel_parameters,
    coupled_state_space,
    mechanical_model,
    transfer_matrix,
)
from tfs_kin.dynamics.coupling import common_denominator_tito
from tfs_kin.params import MASSES, PLATFORM_WALK_CALIBRATED


def rel(a, b):
    return np.abs(np.asarray(a, float) - np.asarray(b, float)) / np.abs(np.asarray(b, float))


# --------------------------------------------------------------------------------------------- channels
def test_channel_parameters_identified_si():
    p = channel_parameters("identified")
    assert set(p) == set(CHANNELS)
    plat = p["platform"]
    assert plat.mass_kg == pytest.approx(792.0)
    assert plat.force_per_volt_n == pytest.approx(85.94e-3 * 792)  # C_p = C m, N/V
    assert plat.damping_n_s_per_m == pytest.approx(1.515 * 792)
    assert plat.saturation_v == (-10.0, 10.0)
    assert plat.top_speed_mps == pytest.approx(0.5673, rel=1e-3)  # the SPEC's ~0.57 m/s
    lx = p["lx"]
    assert lx.force_per_volt_n == pytest.approx(2.335 * 47) and lx.damping_n_s_per_m == pytest.approx(4.14 * 47)
    assert p["lz"].saturation_v == pytest.approx((-10.72, 9.28)) and p["lz"].gravity_comp_v == 0.72
    assert p["rz"].saturation_v == pytest.approx((-10.76, 9.24)) and p["rz"].gravity_comp_v == 0.76
    assert p["rz"].c_per_mass == pytest.approx(3.043) and p["rz"].b_per_mass == pytest.approx(28.2)
    assert p["lz"].gravity_comp_force_n == pytest.approx(27 * 9.81)
    assert p["lx"].gravity_comp_force_n == 0.0


def test_walk_calibrated_changes_only_the_platform():
    a, b = channel_parameters("identified"), channel_parameters("walk-calibrated")
    for ch in ("rx", "lx", "rz", "lz"):
        assert a[ch].force_per_volt_n == b[ch].force_per_volt_n
    assert b["platform"].c_per_mass == pytest.approx(PLATFORM_WALK_CALIBRATED.c_si)
    assert b["platform"].params == "walk-calibrated" and a["platform"].params == "identified"
    # the walk set is much less damped: its top speed is well above walking speed
    assert b["platform"].top_speed_mps > 3.0 > a["platform"].top_speed_mps


@pytest.mark.parametrize("model,c,bpos,bneg", [("bidirectional", 1856, 3.76, 1.79), ("stribeck", 1620, 1.44, 0.33)])
def test_horizontal_models(model, c, bpos, bneg):
    lx = channel_parameters(horizontal=model)["lx"]
    assert lx.c_per_mass == pytest.approx(c * 1e-3)
    assert lx.b_per_mass + lx.damping_diff_n_s_per_m / lx.mass_kg == pytest.approx(bpos)
    assert lx.b_per_mass - lx.damping_diff_n_s_per_m / lx.mass_kg == pytest.approx(bneg)
    v = np.array([0.1, -0.1])
    f = lx.friction_force_n(v, np.array([1.0, -1.0]))
    # the total damping force (viscous + eq-22 term) opposes the motion, with b_pos / b_neg
    total = -lx.damping_n_s_per_m * v + f
    if model == "bidirectional":
        assert total == pytest.approx(-np.array([bpos, bneg]) * lx.mass_kg * v)
    assert total[0] < 0 < total[1]
    if model == "stribeck":  # eq 26: above 0.01 m/s the Coulomb part is ~63.5 N
        extra = lx.friction_force_n(np.array([0.05]), np.array([0.0]))
        assert extra[0] == pytest.approx(-63.5, rel=0.02)


def test_channel_parameters_bad_input():
    with pytest.raises(tk.InputError):
        channel_parameters("measured")
    with pytest.raises(tk.InputError):
        channel_parameters(horizontal="quadratic")
    with pytest.raises(tk.ModelError):
        coupled_state_space(["platform", "bogus"])
    with pytest.raises(tk.InputError):
        coupled_state_space([])
    with pytest.raises(tk.InputError):
        coupled_state_space(["rx", "rx"])


# ---------------------------------------------------------------------------------------- state space
def test_state_space_shapes_and_units():
    ss = coupled_state_space(["platform", "rx"], params="identified")
    assert ss.A.shape == (4, 4) and ss.B.shape == (4, 2) and ss.C.shape == (2, 4) and ss.D.shape == (2, 2)
    # position rows integrate velocities; outputs are positions
    assert np.allclose(ss.C, [[1, 0, 0, 0], [0, 0, 1, 0]])
    # SI: a 1 V platform input accelerates the platform at C_p/m_p (m/s^2) with the axis holding still
    m_p = MASSES.platform_kg + 47.0  # lx locked to the platform
    assert ss.B[1, 0] == pytest.approx(85.94e-3 * 792 / m_p)
    # order given is kept
    ss2 = coupled_state_space(["rx", "platform"])
    assert ss2.B[1, 1] == pytest.approx(ss.B[3, 0])


def test_verticals_uncoupled_horizontals_coupled_through_platform():
    ss = coupled_state_space(list(CHANNELS))
    x_states = [0, 1, 2, 3, 4, 5]  # platform, rx, lx
    z_states = [6, 7, 8, 9]
    assert np.all(ss.A[np.ix_(z_states, x_states)] == 0) and np.all(ss.A[np.ix_(x_states, z_states)] == 0)
    assert np.all(ss.B[np.ix_(z_states, [0, 1, 2])] == 0) and np.all(ss.B[np.ix_(x_states, [3, 4])] == 0)
    g = transfer_matrix(list(CHANNELS))
    assert not np.any(g.entry("rz", "platform")[0]) and not np.any(g.entry("lz", "rz")[0])
    assert np.any(g.entry("rx", "lx")[0])  # the seed's G24
    # without the platform the two horizontal axes do not interact
    g2 = transfer_matrix(["rx", "lx"])
    assert not np.any(g2.entry("rx", "lx")[0])


def test_tito_first_principles_and_seed_eq64():
    g = transfer_matrix(["platform", "lx"]).scaled(1e3)  # mm/V like the seed
    fp = common_denominator_tito()
    assert fp["m_p"] == pytest.approx(745.0) and fp["m_a"] == pytest.approx(47.0)
    n11, d11 = g.entry("platform", "platform")
    n22, d22 = g.entry("lx", "lx")
    assert np.allclose(d11, np.r_[fp["den"], 0.0]) and np.allclose(d22, d11)
    assert np.allclose(n11, fp["g11_num_mm"]) and np.allclose(n22, fp["g22_num_mm"])
    # SPEC section 3 first-principles figures, 1 %
    assert np.all(rel(d11[1:3], [6.02, 6.69]) < 0.01)
    assert np.all(rel(n22, [2483.0, 3776.0]) < 0.01)
    # the seed's printed G11, G22 and denominator (eq 64), 2 %
    assert np.all(rel(n11, [91.7, 379.8]) < 0.02)
    assert np.all(rel(n22, [2491.0, 3775.0]) < 0.02)
    assert np.all(rel(d11[1:3], [6.04, 6.70]) < 0.02)
    # transposed off-diagonals: the seed's G12 (-91.7 s / (s D)) is OUR y_lx/u_p; its G21 (-157.3 s / (s D))
    # is our y_p/u_lx scaled by (1 + zeta)
    n_ap, d_ap = cancel_common_roots(*g.entry("lx", "platform"))
    n_pa, _ = cancel_common_roots(*g.entry("platform", "lx"))
    assert np.allclose(d_ap, fp["den"])
    assert rel(n_ap[-1], -91.7) < 0.02
    assert rel(n_pa[-1] * (1 + fp["zeta"]), -157.3) < 0.02
    assert rel(n_pa[-1], -157.3) > 0.05  # printed value is NOT y_p/u_a itself


def test_five_by_five_against_spec_first_principles():
    g = transfer_matrix(list(CHANNELS)).scaled(1e3)
    num, den = g.entry("platform", "platform")
    assert den[-1] == 0.0 or abs(den[-1]) < 1e-9
    assert np.all(rel(den[1:4], [10.566, 33.753, 29.591]) < 0.01)  # P(s) (s P for the diagonal)
    assert np.all(rel(num, [97.93, 810.9, 1678.6]) < 0.01)
    checks = {
        ("rx", "platform"): [-97.93, -405.4],
        ("platform", "rx"): [-157.91, -653.7],
        ("rx", "rx"): [2492.9, 15005.6, 16689.4],
    }
    for (o, i), ref in checks.items():
        n, _ = g.entry(o, i)
        assert np.all(rel(n, ref) < 0.01), (o, i, n)
    n, d = g.entry("rx", "lx")
    assert rel(n[0], 157.91) < 0.01 and np.all(rel(d[1:], [10.566, 33.753, 29.591]) < 0.01)
    # symmetry of the identical axes (the seed's eq 67 structure: G14 = G12, G44 = G22, G41 = G21)
    assert np.allclose(g.entry("platform", "lx")[0], g.entry("platform", "rx")[0])
    assert np.allclose(g.entry("lx", "lx")[0], g.entry("rx", "rx")[0])
    n33, d33 = g.entry("rz", "rz")
    assert np.allclose(n33, [3043.0]) and np.allclose(d33, [1.0, 28.2, 0.0])  # eq 71


def test_transfer_matrix_matches_state_space_frequency_response():
    chans = ["platform", "rx", "lx", "rz"]
    ss = coupled_state_space(chans, "walk-calibrated")
    g = transfer_matrix(chans, "walk-calibrated")
    for s in (0.3j, 2.0 + 1.0j, 15j):
        direct = ss.C @ np.linalg.solve(s * np.eye(ss.A.shape[0]) - ss.A, ss.B)
        assert np.allclose(g.evaluate(s), direct, rtol=1e-8, atol=1e-12)


def test_cancel_common_roots():
    num = np.polymul([1.0, 2.0], [1.0, 3.0])
    den = np.polymul(np.polymul([1.0, 2.0], [1.0, 5.0]), [1.0, 0.0])
    n, d = cancel_common_roots(2 * num, den)
    assert np.allclose(n, [2.0, 6.0]) and np.allclose(d, [1.0, 5.0, 0.0])
    n, d = cancel_common_roots([0.0], [1.0, 1.0])
    assert np.allclose(n, 0) and np.allclose(d, 1)


def test_locked_axes_add_their_mass_to_the_platform():
    mm = mechanical_model(["platform"])
    assert mm.mass_matrix[0, 0] == pytest.approx(792.0)  # every axis locked: the whole TFS moves
    mm = mechanical_model(["platform", "rx", "lx"])
    assert mm.mass_matrix[0, 0] == pytest.approx(695.0 + 47 + 47)
    assert mm.mass_matrix[0, 1] == mm.mass_matrix[1, 1] == pytest.approx(47.0)
