"""CLI hardening: one-line argparse errors, NaN numbers, unusable output folders, bad --jobs, --inject."""

from __future__ import annotations

import json

import pytest
from typed_errors import assert_one_line_error, run_cli


# tfs_kin/cli/linear.py / studies/linear.py: `--noise-mm nan` and `--closed-loop-kp nan` run and exit 0
# (the check `noise < 0` is False for NaN). Should: exit 2, "noise_mm: must be finite" (finite_scalar).
@pytest.mark.parametrize("args", [["--noise-mm", "nan"], ["--closed-loop-kp", "nan"]])
def test_linear_nan_numbers(capsys, args):
    assert_one_line_error(["linear", *args], capsys)


# tfs_kin/cli/demo.py run(): `demo --out EXISTING_FILE` -> raw FileExistsError from Path.mkdir (traceback).
# Should: InputError "--out: ... is a file, not a folder" (exit 2, one line).
def test_demo_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "a-file"
    f.write_text("x")
    assert_one_line_error(["demo", "--out", f], capsys)


# tfs_kin/cli/sweep.py / studies/sweep.py run_sweep: `--jobs 0` -> raw ValueError from joblib.Parallel
# ("n_jobs == 0 in Parallel has no meaning"). Should: InputError "--jobs: must be >= 1 or negative".
def test_sweep_jobs_zero(tmp_path, capsys):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"activities": ["gait"], "subjects": [66], "controllers": ["pd"],
                               "fixed": {"duration_s": 0.2, "bound": False}}))  # fmt: skip
    assert_one_line_error(["sweep", cfg, "--jobs", "0", "--out", tmp_path / "out"], capsys)


# SPEC section 11: "studies also take --inject FAULT@SECONDS" (issue 10 item 2): linear and pitch accept the
# option, and a malformed one exits 2 with one line.
@pytest.mark.parametrize("cmd", ["linear", "pitch"])
def test_inject_exists_and_bad_inject_is_one_line(capsys, cmd):
    code, lines = run_cli([cmd, "--inject", "fire@1"], capsys)
    assert code == 2
    assert lines and "unrecognized arguments" not in lines[-1], lines
    assert len(lines) == 1, lines
