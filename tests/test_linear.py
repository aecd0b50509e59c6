"""The ``tfs-kin linear`` study and command: the seed's experiments reproduced in simulation."""

from __future__ import annotations

import json

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.cli.main import main
from tfs_kin.studies import linear


def test_run_reports_the_schema_and_what_it_used():
    r = linear.run("platform-walk", "coupled", "walk-calibrated")
    d = r.to_dict()
    assert d["schema"] == "tfs-kin/1" and d["study"] == "linear"
    assert d["inputs"]["params"] == "walk-calibrated" and d["inputs"]["scheme"] == "coupled"
    assert d["inputs"]["experiment"] == "platform" and "described walk" in d["inputs"]["motion"]
    for key in ("joint_error_max_mm", "subject_error_max_mm", "alignment_dev_max_mm", "effort_max_pct",
                "travel_used_mm", "constraint_violations"):  # fmt: skip
        assert key in d["metrics"]
    assert d["timing"]["realtime_factor"] > 0
    assert d["seed_figures"]["subject_error_max_mm"] == pytest.approx(200.0)


def test_platform_walk_identified_vs_walk_calibrated():
    ident = linear.run("platform-walk", params="identified").metrics["subject_error_max_mm"]
    walk = linear.run("platform-walk", params="walk-calibrated").metrics["subject_error_max_mm"]
    assert ident > 1000.0  # SPEC: G_pCL cannot follow a 1 m/s walk (~1.17 m)
    assert 150.0 < walk < 300.0  # the grey-box set reproduces the seed's ~200 mm bound


def test_vertical_axis_tracks_walk_and_stairs_far_better_than_the_horizontal():
    vert = linear.run("gait", experiment="vertical").metrics
    horiz = linear.run("gait", experiment="horizontal").metrics
    assert vert["joint_error_z_max_mm"] < 0.2 * horiz["joint_error_x_max_mm"]
    assert vert["joint_error_z_max_mm"] < 40.0  # within the field of view (FIELD_OF_VIEW_ERROR_M)
    for act in ("step-up", "step-down"):
        m = linear.run(act).metrics
        assert m["joint_error_z_max_mm"] < 40.0 and m["effort_max_pct"]["lz"] < 100.0
        assert m["constraint_violations"] == 0


def _control_metrics(result):
    """The control law's metrics over the whole motion: the unsupervised run when the supervisor tripped (the
    linear model has no end stops, so the axes may run past the soft limits; the seed's figures are of that run)."""
    return result.extra.get("unsupervised_metrics", result.metrics)


def test_tito_inverted_improves_axis_average_and_schemes_are_recorded():
    res = {s: _control_metrics(linear.run("gait", s, "walk-calibrated", experiment="tito", speed_mps=0.8))
           for s in ("coupled", "simplified", "inverted", "ideal")}  # fmt: skip
    # seed 8.4: the inverted scheme tracks the axis slightly better on average
    assert res["inverted"]["channel_error_mean_mm"]["lx"] < res["coupled"]["channel_error_mean_mm"]["lx"]
    # for this mechanical plant the ideal decoupler with Q = the uncoupled models IS the simplified one
    assert res["ideal"]["subject_error_max_mm"] == pytest.approx(res["simplified"]["subject_error_max_mm"], rel=1e-6)


def test_mimo_alignment_and_vertical_decoupled():
    m = _control_metrics(linear.run("gait", "inverted", "walk-calibrated", speed_mps=0.8))
    assert m["alignment_dev_max_mm"] is not None and m["alignment_dev_max_mm"] > 0.0
    assert m["joint_error_z_max_mm"] < 40.0
    assert set(m["effort_max_pct"]) == {"platform", "rx", "lx", "rz", "lz"}


def test_every_run_is_supervised_and_a_trip_stops_the_drives():
    """Issue 10: no injection needed. On the identified platform (top speed 0.57 m/s) the seed's MIMO walk at the
    synthetic subject's speed (1.31 m/s) falls behind and the axes run past the soft travel limit (the linear
    model has no end stops), so the supervisor trips: drives at 0 V from that tick, the event in the JSON, the
    trip time in the metrics, and the unsupervised run kept beside for comparison."""
    quiet = linear.run("platform-walk", "coupled", "walk-calibrated")
    assert quiet.events == [] and quiet.metrics["safety_trip_s"] is None
    assert "unsupervised_metrics" not in quiet.extra
    r = linear.run("gait", "coupled", "identified")
    d = r.to_dict()
    trip = d["metrics"]["safety_trip_s"]
    assert trip is not None and 0.0 < trip < r.simulated_s
    first = min(d["events"], key=lambda e: e["drives_disabled_at"])
    assert first["drives_disabled_at"] == pytest.approx(trip) and first["xray_off_at"] == pytest.approx(trip)
    assert first["fault"] in ("soft-limit", "misalign")
    sim, _, _ = linear.simulate("gait", "coupled", "identified")
    braked, _ = linear.supervised(sim, ())
    k = int(np.searchsorted(braked.t, trip))
    assert np.all(braked.u[k:] == 0.0) and np.array_equal(braked.y[:k], sim.y[:k])
    assert "joint_error_max_mm" in d["unsupervised_metrics"]


def test_virtual_step_alignment_within_seed_bound():
    for kind in ("sensor", "master-slave"):
        m = linear.run("virtual-step", alignment_kind=kind).metrics
        assert 0.0 < m["alignment_dev_max_mm"] < 3.0


def test_bad_input_is_typed():
    with pytest.raises(tk.InputError):
        linear.run("moonwalk")
    with pytest.raises(tk.InputError):
        linear.run("gait", "magic")
    with pytest.raises(tk.InputError):
        linear.run("virtual-step", experiment="mimo")
    with pytest.raises(tk.InputError):
        linear.run("step-up", speed_mps=1.0)


def test_cli_linear_json_and_errors(tmp_path, capsys):
    out = tmp_path / "lin.json"
    code = main(["linear", "--activity", "virtual-step", "--json", str(out)])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["schema"] == "tfs-kin/1" and data["inputs"]["experiment"] == "alignment"
    assert "alignment_dev_max_mm" in capsys.readouterr().out
    assert main(["linear", "--activity", "gait", "--height-in", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_plot_writes_png(tmp_path):
    res, _, _ = linear.simulate("step-up")
    p = linear.plot_result(res, tmp_path / "f.png", title="step up")
    assert p.exists() and p.stat().st_size > 1000
    assert np.all(np.isfinite(res.error))
