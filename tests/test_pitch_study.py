"""The pitch study on the real Driveline pitches and on the seed's man model; CLI and JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.cli.main import main
from tfs_kin.studies.pitch_eval import StudyArm, evaluate_pitch
from tfs_kin.studies.pitch_placement import optimize_base
from tfs_kin.studies.pitch_targets import PHASES, from_man_model, load_pitches

CSV = "driveline-openbiomechanics-pitching/pitching_landmarks.csv"


@pytest.fixture(scope="module")
def pitch(shared_motion):
    return load_pitches(shared_motion / CSV, "0")[0]


def test_driveline_targets(pitch):
    R = np.array([T.rotation for T in pitch.targets])
    assert np.allclose(np.einsum("nij,nik->njk", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    assert np.allclose(np.array([T.translation for T in pitch.targets]), pitch.shoulder)
    assert pitch.free_axis == 0  # the beam: rotation about it is free
    assert np.all(np.diff(pitch.phase) >= 0) and set(pitch.phase) == set(range(len(PHASES)))
    assert np.allclose(np.diff(pitch.time), 1.0 / 360.0)


def test_two_rails_track_the_driveline_pitch(pitch):
    """Acceptance: with rails, >= 95 % of the samples within 5 mm / 2 deg (at the reported slow-down)."""
    arm = StudyArm(tk.load_pa10(2), pitch.tool, pitch.free_axis)
    ev = evaluate_pitch(arm, pitch, pitch.default_base, realtime=True)
    r = ev.track
    assert r.fraction_tracked >= 0.95
    assert all((reason is None) == ok for reason, ok in zip(r.reasons, r.tracked, strict=True))
    assert np.all(r.q >= arm.tracker.lower) and np.all(r.q <= arm.tracker.upper)
    assert ev.slowdown_factor > 1.0  # the arm's joint speeds cannot follow a real pitch
    rt = ev.realtime
    assert rt.fraction_tracked < r.fraction_tracked
    assert "speed" in rt.reasons
    # in real time every step respects the speed budget
    dq = np.abs(np.diff(rt.q, axis=0))
    assert np.all(dq <= arm.max_velocity * np.diff(pitch.time)[:, None] + 1e-9)


def test_placement_search_is_deterministic_and_not_worse(pitch):
    small = pitch.decimated(12)
    arm = StudyArm(tk.load_pa10(0), small.tool, small.free_axis)
    kw = dict(decimate=2, n_global=4, n_local=1, local_evals=4, n_starts=2)
    a = optimize_base(arm, [small], seed=3, **kw)
    b = optimize_base(arm, [small], seed=3, **kw)
    assert a.base == b.base and a.fraction_tracked == b.fraction_tracked
    default = evaluate_pitch(arm, small, small.default_base, explain=False, n_starts=2, full_scaling=False)
    assert a.fraction_tracked >= default.track.fraction_tracked


def test_cli_man_model_writes_json_html_plot(tmp_path, capsys):
    out = tmp_path / "pitch.json"
    code = main(["pitch", "--json", str(out), "--html", str(tmp_path / "p.html"), "--plot", str(tmp_path / "p.png")])
    assert code == 0
    d = json.loads(out.read_text())
    assert d["schema"] == "tfs-kin/1" and d["study"] == "pitch"
    m = d["metrics"]
    for key in (
        "fraction_tracked",
        "position_error_max_mm",
        "orientation_error_max_deg",
        "slowdown_factor",
        "joint_limit_margin_min_deg",
        "fraction_tracked_realtime",
        "phases",
        "untracked_reasons",
    ):
        assert key in m
    # the seed's finding: part of the pitch tracks accurately, much of it is out of the arm's reach
    assert 0.2 < m["fraction_tracked"] < 0.9
    assert m["phases"]["windup"]["fraction_tracked"] == 1.0
    assert m["untracked_reasons"]["out_of_reach"] > 0
    n_untracked = sum(1 for ok in d["pitches"][0]["tracked"] if not ok)
    assert n_untracked == sum(m["untracked_reasons"].values()) == len(d["pitches"][0]["untracked"])
    assert m["constraint_violations"] == 0
    assert d["events"] == [] and m["untracked_reasons"].get("safety_stop", 0) == 0  # supervised, nothing tripped
    assert (tmp_path / "p.html").stat().st_size > 10_000 and (tmp_path / "p.png").stat().st_size > 10_000
    assert "fraction_tracked" in capsys.readouterr().out


def test_cli_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("session_pitch,time,a_x\n1,0,zz\n")
    assert main(["pitch", "--data", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


def test_man_model_targets():
    mm = from_man_model(rate_hz=60.0)
    assert mm.free_axis is None and len(mm) == mm.time.size
