"""tfs-kin envelope: grid, verdicts, the CLI end to end (files, schema, rerun skip, thresholds), Dask, bad input."""

import contextlib
import io
import json
import math

import pytest
from typed_errors import INF, NAN, assert_one_line_error, assert_typed_error

from tfs_kin.cli.main import main
from tfs_kin.studies import envelope as E

SPEEDS, RADII = (0.8, 1.4), ("inf", 2)
GRID_ARGS = ["--speeds", *map(str, SPEEDS), "--radii", *map(str, RADII), "--s-curves", "--variants", "2miwd",
             "--duration", "7", "--jobs", "1", "--no-progress"]


@pytest.fixture(scope="module")
def envelope_run(tmp_path_factory):
    """The 2 x 2 grid (speed x radius, 2 MIWDs, 4 s walks) once through the CLI: (out dir, stdout, exit code)."""
    out = tmp_path_factory.mktemp("envelope")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["envelope", *GRID_ARGS, "--out", str(out)])
    return out, buf.getvalue(), code


def test_grid_cases_and_ids():
    cases = E.grid([0.6, 1.2], [INF, 4, 1], [(6, 2)], variants=["2miwd", "4miwd"], duration_s=6)
    assert len(cases) == 2 * 2 * (3 + 1)
    assert len({c.case_id() for c in cases}) == len(cases)
    straight = [c for c in cases if c.path == "straight"]
    assert len(straight) == 4 and all(c.radius_m is None and c.curvature_per_m == 0.0 for c in straight)
    arc = next(c for c in cases if c.path == "arc" and c.radius_m == 4)
    assert arc.walk_options()["curvature_per_m"] == pytest.approx(0.25)
    right = E.grid([1.0], [2], [], variants=["2miwd"], direction="right")[0]
    assert right.walk_options()["curvature_per_m"] == pytest.approx(-0.5)
    sc = next(c for c in cases if c.path == "s-curve")
    assert sc.walk_options()["s_period_m"] == 6 and sc.curvature_per_m == pytest.approx(0.5)
    # the id depends on every input (a changed setting is a new case, never a stale file)
    assert E.grid([1.0], [2], [], variants=["2miwd"], seed=1)[0].case_id() != \
        E.grid([1.0], [2], [], variants=["2miwd"])[0].case_id()


def test_grid_bad_input():
    for kw in (dict(speeds_mps=[-1.0]), dict(speeds_mps=[NAN]), dict(speeds_mps=[]), dict(speeds_mps="1.0"),
               dict(speeds_mps=[9.0]), dict(speeds_mps=[1.0, 1.0]), dict(radii_m=[0.1]), dict(radii_m=[-INF]),
               dict(radii_m=[NAN]), dict(radii_m=[], s_curves=[]), dict(s_curves=[(6.0,)]),
               dict(s_curves=[(0.2, 2.0)]), dict(variants=["3miwd"]), dict(variants=[]), dict(duration_s=1.0),
               dict(duration_s=NAN), dict(params="guessed"), dict(controller="magic"), dict(joint="nose"),
               dict(direction="up"), dict(height_in=300.0), dict(colour="red")):
        assert_typed_error(lambda kw=kw: E.grid(**kw))
    assert_typed_error(lambda: E.run_envelope([], "unused"))


def _row(**kw):
    base = {"case": "c", "variant": "2miwd", "path": "arc", "label": "arc R=2 m", "speed_mps": 1.0,
            "joint_error_max_mm": 10.0, "subject_error_max_mm": 100.0, "safety_trips": 0,
            "bound_joint_error_x_max_mm": 5.0, "bound_joint_error_z_max_mm": 1.0, "bound_subject_error_max_mm": 20.0,
            "bound_lateral_excess_mm": 0.0,
            "limits_at_joint_peak": dict.fromkeys(E.RUN_LIMITS, 0.0),
            "limits_at_subject_peak": dict.fromkeys(E.RUN_LIMITS, 0.0)}
    base.update(kw)
    return base


def test_classify_verdicts():
    assert E.classify(_row())["verdict"] == "pass"
    assert E.classify(_row(joint_error_max_mm=20.0))["pass"]  # the threshold itself passes
    assert not E.classify(_row(subject_error_max_mm=150.1))["pass"]
    assert E.classify(_row(safety_trips=1))["verdict"] == "controller"
    r = E.classify(_row(joint_error_max_mm=40.0, limits_at_joint_peak={**dict.fromkeys(E.RUN_LIMITS, 0.0),
                                                                        "steer-rate": 0.3, "drive-force": 0.6}))
    assert (r["verdict"], r["binding_limit"], r["bound_pass"]) == ("controller", "drive-force", True)
    r = E.classify(_row(joint_error_max_mm=40.0))
    assert r["binding_limit"] == "none"
    r = E.classify(_row(joint_error_max_mm=40.0, limits_at_joint_peak={**dict.fromkeys(E.RUN_LIMITS, 0.0),
                                                                        "steer-rate": 0.01}))
    assert r["binding_limit"] == "none"  # a brief touch of a limit is not what bound the error
    # the worse criterion (relative to its threshold) chooses the window: subject 3x, joint 2x
    r = E.classify(_row(joint_error_max_mm=40.0, subject_error_max_mm=450.0,
                        limits_at_joint_peak={**dict.fromkeys(E.RUN_LIMITS, 0.0), "axis-force": 1.0},
                        limits_at_subject_peak={**dict.fromkeys(E.RUN_LIMITS, 0.0), "drive-speed": 0.2}))
    assert r["binding_limit"] == "drive-speed"
    r = E.classify(_row(joint_error_max_mm=40.0, bound_joint_error_x_max_mm=30.0, bound_lateral_excess_mm=2.0))
    assert (r["verdict"], r["binding_limit"]) == ("hardware", "bound:lateral,bound:joint-x")
    r = E.classify(_row(joint_error_max_mm=40.0, bound_joint_error_x_max_mm=30.0), joint_max_mm=50.0)
    assert r["verdict"] == "pass"  # thresholds are the caller's
    assert E.classify({"case": "c", "error": "boom"})["verdict"] == "error"
    r = E.classify(_row(joint_error_max_mm=40.0, curve_joint_error_max_mm=15.0, curve_subject_error_max_mm=90.0))
    assert (r["pass"], r["curve_pass"]) == (False, True)  # e.g. the start of the walk failed, not the curve
    assert E.classify(_row())["curve_pass"] is None  # no curve window


def test_cli_grid_end_to_end(envelope_run):
    out, stdout, code = envelope_run
    assert code == 0
    files = sorted((out / "cases").glob("*.json"))
    assert len(files) == 4 and not list(out.rglob("*.tmp"))
    s = json.loads((out / "summary.json").read_text())
    assert s["schema"] == "tfs-kin/1" and s["study"] == "envelope"
    assert s["sweep"] == {"n_cases": 4, "ran": 4, "skipped": 0}
    assert s["inputs"]["joint_max_mm"] == 20.0 and s["inputs"]["subject_max_mm"] == 150.0
    assert s["plots"] == ["envelope_2miwd.png"]
    assert (out / "envelope_2miwd.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {(r["speed_mps"], r["radius_m"]) for r in s["cases"]} == {(v, None if r == "inf" else r)
                                                                     for v in SPEEDS for r in RADII}
    m = s["metrics"]["2miwd"]
    assert m["n_cases"] == 4 and m["n_pass"] + m["n_controller"] + m["n_hardware"] + m["n_error"] == 4
    by_case = {r["case"]: r for r in s["cases"]}
    for f in files:
        d = json.loads(f.read_text())
        assert d["schema"] == "tfs-kin/1" and "error" not in d
        met, r = d["metrics"], by_case[f.stem]
        # the summary's verdict is exactly the thresholds applied to the case's own metrics
        ok = met["joint_error_max_mm"] <= 20.0 and met["subject_error_max_mm"] <= 150.0 and not d["events"]
        assert r["pass"] is ok and r["joint_error_max_mm"] == met["joint_error_max_mm"]
        bound_ok = (met["bound_joint_error_max_mm"] <= 20.0 and met["bound_subject_error_max_mm"] <= 150.0
                    and met["bound_lateral_excess_mm"] == 0.0)
        assert r["bound_pass"] is bound_ok
        assert r["verdict"] == ("pass" if ok else "controller" if bound_ok else "hardware")
        # the bound is a lower bound of what the run achieved
        assert met["bound_joint_error_max_mm"] <= met["joint_error_max_mm"] + 1e-6
        # the curve window is a part of the walk: its errors are within the whole walk's, judged the same way
        cw = d["envelope"]["curve"]
        assert 0.0 < cw["t_start_s"] < cw["t_end_s"] <= 7.0
        assert cw["joint_error_max_mm"] <= met["joint_error_max_mm"] + 1e-9
        assert cw["subject_error_max_mm"] <= met["subject_error_max_mm"] + 1e-9
        assert r["curve_pass"] is (cw["joint_error_max_mm"] <= 20.0 and cw["subject_error_max_mm"] <= 150.0
                                   and not d["events"])
        fr = d["envelope"]["limits_at_joint_peak"]
        assert set(fr) == set(E.RUN_LIMITS) and all(0.0 <= x <= 1.0 for x in fr.values())
        assert r["binding_limit"] in (None, "none", "safety-trip", *E.RUN_LIMITS) or \
            r["binding_limit"].startswith("bound:")
        assert d["envelope"]["subject_speed_max_mps"] == pytest.approx(r["speed_mps"], rel=0.15)
    for r in s["cases"]:  # the table has one line per case
        assert f"{r['speed_mps']:5.2f}" in stdout
    assert "2miwd:" in stdout and "summary.json" in stdout


def test_cli_rerun_skips_and_rethresholds(envelope_run, capsys):
    out, _, _ = envelope_run
    files = sorted((out / "cases").glob("*.json"))
    mtimes = [f.stat().st_mtime_ns for f in files]
    before = json.loads((out / "summary.json").read_text())
    assert main(["envelope", *GRID_ARGS, "--out", str(out), "--joint-max-mm", "1e4", "--subject-max-mm", "1e4"]) == 0
    assert "0 run, 4 already done" in capsys.readouterr().out
    assert [f.stat().st_mtime_ns for f in files] == mtimes  # nothing was run again
    s = json.loads((out / "summary.json").read_text())
    assert s["sweep"]["skipped"] == 4 and s["sweep"]["ran"] == 0
    assert [r["joint_error_max_mm"] for r in s["cases"]] == [r["joint_error_max_mm"] for r in before["cases"]]
    assert all(r["pass"] == (r["safety_trips"] == 0) for r in s["cases"])  # loose thresholds: all that ran pass


def test_failed_case_is_recorded(tmp_path):
    bad = E.WalkCase("2miwd", 1.0, "arc", 2.0, height_in=300.0)  # built directly: grid() would refuse it
    row = E.run_case(bad, str(tmp_path / "bad.json"))
    assert "error" in row and "InputError" in row["error"]
    assert E.classify(row)["verdict"] == "error"
    assert E.read_case(tmp_path / "bad.json")["error"] == row["error"]


@pytest.mark.cluster
def test_dask_local_cluster_4miwd(tmp_path):
    pytest.importorskip("dask.distributed")
    cases = E.grid([1.0], [2.0], [], variants=["4miwd"], duration_s=4.0)
    stale = tmp_path / "cases" / f"{cases[0].case_id()}.json"  # a case that raised last time is run again
    stale.parent.mkdir(parents=True)
    stale.write_text(json.dumps({"schema": "tfs-kin/1", "envelope": {"case": cases[0].inputs()}, "error": "boom"}))
    s = E.run_envelope(cases, tmp_path, backend="dask", progress=False, plots=False)
    assert s["sweep"]["ran"] == 1 and s["cases"][0]["verdict"] in E.VERDICTS
    assert s["cases"][0]["variant"] == "4miwd" and "plots" not in s
    assert math.isfinite(s["cases"][0]["joint_error_max_mm"])


def test_cli_bad_input(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert_one_line_error(["envelope", "--speeds", "-1", "--out", out], capsys, contains="speeds")
    assert_one_line_error(["envelope", "--radii", "0.1", "--out", out], capsys, contains="radii")
    assert_one_line_error(["envelope", "--variants", "3miwd", "--out", out], capsys, contains="variant")
    assert_one_line_error(["envelope", "--duration", "nan", "--out", out], capsys, contains="duration")
    assert_one_line_error(["envelope", "--joint-max-mm", "-5", "--duration", "7", "--speeds", "1", "--radii",
                           "2", "--s-curves", "--variants", "2miwd", "--out", out], capsys, contains="joint_max")
    assert_one_line_error(["envelope", "--jobs", "0", "--out", out], capsys, contains="jobs")
    assert_one_line_error(["envelope", "--s-curves", "6x2", "--out", out], capsys, prefix="tfs-kin envelope: error:")
    assert_one_line_error(["envelope", "--radii", "wide", "--out", out], capsys, prefix="tfs-kin envelope: error:")
    assert not (tmp_path / "o" / "cases").exists() or not list((tmp_path / "o" / "cases").iterdir())
