"""System identification, the walk-calibrated platform fit and the Pinocchio multibody cross-check."""

from __future__ import annotations

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.dynamics import CHANNELS, channel_parameters, mechanical_model, transfer_matrix
from tfs_kin.dynamics.calibration import WALK_FEATURES, described_walk, fit_walk_calibrated
from tfs_kin.dynamics.sysid import (
    fit_closed_loop,
    fit_open_loop,
    fit_percent,
    fit_report,
    pulse_input,
    simulate_channel,
    validate,
)
from tfs_kin.params import PLATFORM_WALK_CALIBRATED

T = np.arange(3500) * 1e-3


def test_fit_percent_is_matlab_compare():
    y = np.sin(np.linspace(0, 6, 200))
    assert fit_percent(y, y) == pytest.approx(100.0)
    assert fit_percent(y, np.full_like(y, y.mean())) == pytest.approx(0.0)
    yhat = y + 0.1
    expected = 100 * (1 - np.linalg.norm(0.1 * np.ones(200)) / np.linalg.norm(y - y.mean()))
    assert fit_percent(y, yhat) == pytest.approx(expected)
    rep = fit_report(y * 1e-3, yhat * 1e-3)
    assert rep["loss_mm2"] == pytest.approx(0.01) and rep["max_deviation_mm"] == pytest.approx(0.1)
    with pytest.raises(tk.InputError):
        fit_percent(np.ones(5), np.ones(5))


def test_simulator_is_exact_for_a_constant_input():
    c, b = 2.335, 4.14
    x = simulate_channel(T, np.ones_like(T), {"c": c, "b": b})
    exact = c / b * T - c / b**2 * (1 - np.exp(-b * T))
    assert np.max(np.abs(x - exact)) < 1e-12


@pytest.mark.parametrize(
    "model,truth",
    [("simple", {"c": 2.335, "b": 4.14}), ("bidirectional", {"c": 1.856, "b_pos": 3.76, "b_neg": 1.79})],
)
def test_open_loop_identification_recovers_parameters(model, truth):
    rng = np.random.default_rng(7)
    u = pulse_input(T, 1.5, 0.375)  # the seed's 6.1 test input
    x = simulate_channel(T, u, truth) + rng.normal(0.0, 0.2e-3, T.size)  # 0.2 mm encoder noise
    ident = fit_open_loop(T, u, x, model)
    for key, val in truth.items():
        assert ident.params[key] == pytest.approx(val, rel=0.02), key
    assert ident.report["fit_percent"] > 95.0
    # step 5: validate on a second input (the reversed pulse train, other amplitude)
    u2 = -pulse_input(T, 1.0, 0.3)
    x2 = simulate_channel(T, u2, truth) + rng.normal(0.0, 0.2e-3, T.size)
    assert validate(ident, T, u2, x2)["fit_percent"] > 95.0


def test_bidirectional_data_is_badly_explained_by_the_simple_model():
    truth = {"c": 1.856, "b_pos": 3.76, "b_neg": 1.79}
    u = pulse_input(T, 1.5, 0.375)
    x = simulate_channel(T, u, truth)
    assert fit_open_loop(T, u, x, "simple").report["fit_percent"] < fit_open_loop(T, u, x, "bidirectional").report[
        "fit_percent"
    ] - 5.0


def test_closed_loop_identification_like_g_pcl():
    rng = np.random.default_rng(3)
    t = np.arange(6000) * 1e-3
    r = np.where(t > 0.2, 0.2, 0.0)  # 200 mm step, P gain 1 V/mm, +-10 V (5.1)
    truth = {"c": 0.08594, "b": 1.515}
    law = (1000.0, 0.0, -10.0, 10.0)
    x = simulate_channel(t, r, truth, closed_loop=law) + rng.normal(0.0, 0.5e-3, t.size)
    ident = fit_closed_loop(t, r, x, 1000.0)
    assert ident.params["c"] == pytest.approx(truth["c"], rel=0.02)
    assert ident.params["b"] == pytest.approx(truth["b"], rel=0.02)
    assert ident.params_seed_units()["c"] == pytest.approx(85.94, rel=0.02)
    assert ident.report["max_deviation_mm"] < 3.0


def test_identification_bad_input():
    with pytest.raises(tk.InputError):
        fit_open_loop(T, np.ones(10), np.ones(10))
    with pytest.raises(tk.InputError):
        fit_open_loop(T[::-1], np.ones_like(T), np.ones_like(T))
    with pytest.raises(tk.InputError):
        fit_open_loop(T, np.ones_like(T), np.ones_like(T), model="neural")
    bad = np.ones_like(T)
    bad[5] = np.nan
    with pytest.raises(tk.InputError):
        fit_open_loop(T, bad, np.ones_like(T))


def test_described_walk_profile():
    t = np.arange(0, 5.23, 1e-3)
    x, v, a = described_walk(t)
    assert v.max() == pytest.approx(1.0) and a.max() == pytest.approx(1.0) and a.min() == pytest.approx(-0.7)
    assert v[0] == 0 and v[-1] == pytest.approx(0.0) and x[-1] == pytest.approx(0.5 + 1.5 + 1 / 1.4)
    assert np.allclose(np.gradient(x, t)[100:-100], v[100:-100], atol=2e-3)


def test_walk_calibrated_fit_reruns_and_agrees_with_the_cached_set():
    fit = fit_walk_calibrated()
    assert fit.success
    assert fit.c_mm == pytest.approx(PLATFORM_WALK_CALIBRATED.c_mm, rel=0.01)
    assert fit.b == pytest.approx(PLATFORM_WALK_CALIBRATED.b, rel=0.01)
    # the identified G_pCL cannot follow the described walk (SPEC: ~1.17 m error); the fit stays near 200 mm
    assert fit.identified_features["error_max_m"] > 1.0
    assert abs(fit.features["error_max_m"] - 0.2) < 0.05
    assert fit.features["error_min_m"] < 0.0  # the platform passes the torso and overshoots
    for key, (target, scale) in WALK_FEATURES.items():
        assert abs(fit.features[key] - target) < 4 * scale, key


# ------------------------------------------------------------------------------------------ multibody
@pytest.fixture(scope="module")
def tfs():
    try:
        return tk.load_tfs("2miwd")
    except (ImportError, tk.TfsKinError, OSError) as exc:  # pragma: no cover - robots module absent
        pytest.skip(f"robot model unavailable: {exc}")


def test_multibody_model_equals_equations_of_motion(tfs):
    from tfs_kin.dynamics.multibody import bias_forces, physical_params, straight_line_model

    params = physical_params("identified")
    for chans in (list(CHANNELS), ["platform", "lx"], ["platform", "rx", "lx"], ["rz"]):
        mb = straight_line_model(tfs, chans, params)
        eom = mechanical_model(chans, params)
        assert np.allclose(mb.mass_matrix, eom.mass_matrix, rtol=1e-9, atol=1e-9), chans
        a, b = mb.state_space(), eom.state_space()
        assert np.allclose(a.A, b.A, atol=1e-12) and np.allclose(a.B, b.B, atol=1e-12)
    # pure translations: no velocity-dependent terms; only gravity on the verticals (compensated, eq 29)
    h = bias_forces(tfs, list(CHANNELS), velocity=[1.0, 0.4, -0.3, 0.2, -0.1])
    p = channel_parameters()
    assert np.allclose(h[:3], 0.0, atol=1e-9)
    assert h[3] == pytest.approx(p["rz"].gravity_comp_force_n) and h[4] == pytest.approx(p["lz"].gravity_comp_force_n)
    # the identified set models both axes with the left axis' 47 kg; the URDF's right axis carries 50 kg
    g_id = transfer_matrix(list(CHANNELS)).scaled(1e3)
    g_mb = transfer_matrix(list(CHANNELS), params).scaled(1e3)
    assert np.allclose(g_id.entry("platform", "platform")[0][0], g_mb.entry("platform", "platform")[0][0])
    assert not np.allclose(g_id.entry("rx", "rx")[0], g_mb.entry("rx", "rx")[0], rtol=1e-3)


def test_identify_from_csv_and_cli(tmp_path, capsys):
    from tfs_kin.cli.main import main

    truth = {"c": 2.335, "b": 4.14}
    u = pulse_input(T, 1.5, 0.375)
    x = simulate_channel(T, u, truth)
    path = tmp_path / "rec.csv"
    path.write_text("t,u,x\n" + "\n".join(f"{a:.6f},{b:.6f},{c:.9f}" for a, b, c in zip(T, u, x, strict=True)))
    assert main(["linear", "--identify", str(path), "--json", str(tmp_path / "id.json")]) == 0
    assert "fit_percent" in capsys.readouterr().out
    import json

    data = json.loads((tmp_path / "id.json").read_text())
    assert data["metrics"]["param.c"] == pytest.approx(2335.0, rel=0.01)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,u,x\n0,1,2\n0.001,oops,3\n")
    assert main(["linear", "--identify", str(bad)]) == 2
    assert "bad.csv:3" in capsys.readouterr().err
