"""The CLI turns expected errors into exit status 2 and one line on stderr, never a traceback (issue 10 part 3,
SPEC section 11: "a malformed input file exits with status 2 and one line on stderr").

Each case runs ``tfs_kin.cli.main.main(argv)`` in-process (fast); two cases also run ``python -m tfs_kin`` in a
subprocess to check the real console behaviour. Every case fails fast (bad input is found before any study
runs), so the whole file stays within a few seconds of work per subcommand.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typed_errors import assert_one_line_error

DRIVELINE = "driveline-openbiomechanics-pitching/pitching_landmarks.csv"


@pytest.fixture()
def bad_files(tmp_path, shared_motion):
    """Malformed inputs: missing, binary garbage, text garbage, truncated real recordings, empty."""
    files = {
        "missing": tmp_path / "absent.bvh",
        "binary": tmp_path / "binary.bvh",
        "text": tmp_path / "notes.trc",
        "empty": tmp_path / "empty.csv",
        "folder": tmp_path,
    }
    files["binary"].write_bytes(bytes(range(256)) * 8)
    files["text"].write_text("this is not a motion capture file\n1 2 3\n")
    files["empty"].write_bytes(b"")
    bvh = next(shared_motion.rglob("*.bvh"))
    files["truncated-bvh"] = tmp_path / "cut.bvh"
    files["truncated-bvh"].write_bytes(bvh.read_bytes()[:3000])  # ends inside the HIERARCHY
    csv = shared_motion / DRIVELINE
    files["truncated-csv"] = tmp_path / "cut.csv"
    files["truncated-csv"].write_bytes(csv.read_bytes()[:5000])  # ends mid-row
    files["a-file"] = files["text"]  # an existing file, used where a folder is expected
    return files


# ------------------------------------------------------------------------------------------------- follow
@pytest.mark.parametrize("kind", ["missing", "binary", "text", "empty", "folder", "truncated-bvh", "truncated-csv"])
def test_follow_malformed_data(bad_files, capsys, kind):
    assert_one_line_error(["follow", "--data", bad_files[kind], "--duration", "0.5", "--no-bound"], capsys)


@pytest.mark.parametrize(
    "inject",
    ["fire@1", "estop@", "estop@-1", "estop", "estop@nan", "estop@inf", "@2", "estop@soon", "estop@1@2"],
)
def test_follow_bad_inject(capsys, inject):
    assert_one_line_error(["follow", "--inject", inject, "--duration", "0.5", "--no-bound"], capsys)


@pytest.mark.parametrize(
    "args",
    [
        ["--height", "1676"],  # millimetres where inches are expected
        ["--height", "nan"],
        ["--height", "-66"],
        ["--duration", "-1"],
        ["--duration", "nan"],
        ["--duration", "0"],
    ],
    ids=["height-mm", "height-nan", "height-negative", "duration-negative", "duration-nan", "duration-zero"],
)
def test_follow_bad_numbers(capsys, args):
    assert_one_line_error(["follow", *args, "--no-bound"], capsys)


def test_follow_unwritable_json(bad_files, capsys):
    assert_one_line_error(
        ["follow", "--json", bad_files["a-file"] / "out.json", "--duration", "0.2", "--no-bound"],
        capsys,
        contains="cannot write",
    )


# ------------------------------------------------------------------------------------------------- linear
@pytest.mark.parametrize(
    "args",
    [
        ["--height-in", "-3"],
        ["--height-in", "1676"],
        ["--quantization-um", "-1"],
        ["--noise-mm", "inf"],
        ["--noise-mm", "-2"],
        ["--quantization-um", "nan"],
    ],
    ids=["height-negative", "height-mm", "quantization-negative", "noise-inf", "noise-negative", "quantization-nan"],
)
def test_linear_bad_numbers(capsys, args):
    assert_one_line_error(["linear", *args], capsys)


@pytest.mark.parametrize("kind", ["missing", "binary", "text", "empty", "truncated-csv"])
def test_linear_malformed_identify_csv(bad_files, capsys, kind):
    assert_one_line_error(["linear", "--identify", bad_files[kind]], capsys)


def test_linear_identify_csv_with_nan_and_reversed_time(tmp_path, capsys):
    path = tmp_path / "id.csv"
    path.write_text("t,u,x\n0.0,1.0,0.0\n0.002,1.0,nan\n0.001,1.0,0.1\n")
    assert_one_line_error(["linear", "--identify", path], capsys)


def test_linear_unwritable_json(bad_files, capsys):
    assert_one_line_error(["linear", "--json", bad_files["a-file"] / "x.json"], capsys, contains="cannot write")


# ------------------------------------------------------------------------------------------------- pitch
@pytest.mark.parametrize("kind", ["missing", "binary", "text", "empty", "truncated-csv"])
def test_pitch_malformed_data(bad_files, capsys, kind):
    assert_one_line_error(["pitch", "--data", bad_files[kind], "--no-compare", "--no-realtime"], capsys)


@pytest.mark.parametrize("trial", ["999", "no-such-pitch"])
def test_pitch_unknown_trial(shared_motion, capsys, trial):
    argv = ["pitch", "--data", shared_motion / DRIVELINE, "--trial", trial, "--no-compare", "--no-realtime"]
    assert_one_line_error(argv, capsys, contains="trial")


# ------------------------------------------------------------------------------------------------- view
def test_view_unwritable_static(bad_files, tmp_path, capsys):
    assert_one_line_error(["view", "tfs", "--static", tmp_path], capsys, contains="cannot write")  # a folder
    assert_one_line_error(["view", "tfs", "--static", bad_files["a-file"] / "v.html"], capsys, contains="cannot write")


# ------------------------------------------------------------------------------------------------- sweep
SWEEP_CONFIGS = {
    "not-json": "{this is not json",
    "empty": "",
    "top-level-list": "[1, 2, 3]",
    "unknown-key": json.dumps({"activities": ["gait"], "bogus": 1}),
    "unknown-activity": json.dumps({"activities": ["moonwalk"]}),
    "unknown-controller": json.dumps({"activities": ["gait"], "controllers": ["magic"]}),
    "truncated": json.dumps({"activities": ["gait"], "subjects": [60, 66]})[:25],
}


@pytest.mark.parametrize("name", sorted(SWEEP_CONFIGS))
def test_sweep_malformed_config(tmp_path, capsys, name):
    path = tmp_path / f"{name}.json"
    path.write_text(SWEEP_CONFIGS[name])
    assert_one_line_error(["sweep", path, "--out", tmp_path / "out"], capsys)


def test_sweep_missing_config(tmp_path, capsys):
    assert_one_line_error(["sweep", tmp_path / "absent.json", "--out", tmp_path / "out"], capsys)


# ------------------------------------------------------------------------------------------------- argparse
@pytest.mark.parametrize(
    "argv",
    [
        ["follow", "--activity", "moonwalk"],
        ["follow", "--variant", "3miwd"],
        ["follow", "--seed", "x"],
        ["linear", "--scheme", "psychic"],
        ["pitch", "--rails", "5"],
        ["view", "robot9"],
        ["sweep", "cfg.json", "--backend", "mpi"],
        ["nosuchcommand"],
    ],
    ids=lambda a: "-".join(a)[:40],
)
def test_unknown_choices_exit_2_with_one_line(capsys, argv):
    """Unknown choices / bad numbers: argparse exits 2 with exactly one stderr line, no usage block, no traceback."""
    prefix = "tfs-kin: error: " if argv[0] == "nosuchcommand" else None
    assert_one_line_error(argv, capsys, prefix=prefix)


# ------------------------------------------------------------------------------------------------- real console
@pytest.mark.parametrize(
    "argv",
    [
        ["follow", "--data", "{binary}", "--duration", "0.5", "--no-bound"],
        ["follow", "--inject", "fire@1", "--duration", "0.5", "--no-bound"],
    ],
    ids=["follow-garbage-data", "follow-bad-inject"],
)
def test_console_one_line_no_traceback(bad_files, argv):
    argv = [a.format(binary=bad_files["binary"]) for a in argv]
    proc = subprocess.run(
        [sys.executable, "-m", "tfs_kin", *argv], capture_output=True, text=True, timeout=120, check=False
    )
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and "Warning" not in ln]
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(lines) == 1 and lines[0].startswith("tfs-kin follow: error: "), proc.stderr
