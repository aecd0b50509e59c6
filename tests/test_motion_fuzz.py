"""Readers fuzzed with corrupted files: truncated, NaN / garbage fields, wrong column counts, non-monotonic time.

Every outcome must be a valid Recording or a typed error (TfsKinError) -- never another exception, never a
recording that breaks its invariants. >= 10^4 cases: a seeded, vectorised-per-format loop plus hypothesis.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tfs_kin as tk
from tfs_kin.motion import samples

FORMATS = samples.SAMPLE_FORMATS
BAD_TOKENS = ("nan", "NaN", "inf", "-inf", "abc", "", "1e309", "--1", "0x1F", "1.2.3", "\x00", "é")
NUM = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    """format -> (path of the file to corrupt, its text) for small valid samples (6-15 frames)."""
    root = tmp_path_factory.mktemp("fuzz_samples")
    out = {}
    seconds = {"kinect-v1": 0.4, "trc": 0.1, "bvh": 0.2, "driveline": 0.4, "uiprmd-kinect": 0.2, "uiprmd-vicon": 0.1}
    for fmt in FORMATS:
        p = samples.write_sample(fmt, root / fmt, duration_s=seconds[fmt])
        assert tk.motion.load_all(p)  # the uncorrupted sample is valid
        out[fmt] = (p, p.read_text())
    return out


def _check(path: Path) -> str:
    try:
        recs = tk.motion.load_all(path)
    except tk.TfsKinError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg.strip()
        if isinstance(exc, tk.MotionFormatError):
            assert exc.path is not None
        return "error"
    for rec in recs:
        assert isinstance(rec, tk.motion.Recording)
        assert np.all(np.isfinite(rec.time)) and np.all(np.diff(rec.time) > 0)
        assert np.isfinite(rec.rate_hz) and rec.rate_hz > 0
        for arr in rec.joints.values():
            assert arr.shape == (rec.n_frames, 3) and not np.isinf(arr).any()
    return "ok"


def _mutate(text: str, rng: np.random.Generator) -> str:
    lines = text.split("\n")
    op = int(rng.integers(8))
    if op == 0:  # truncate anywhere
        return text[: int(rng.integers(0, max(len(text), 1)))]
    k = int(rng.integers(len(lines)))
    if op == 1:  # replace one numeric token by garbage / NaN / inf
        m = list(NUM.finditer(lines[k]))
        if m:
            g = m[int(rng.integers(len(m)))]
            bad = BAD_TOKENS[int(rng.integers(len(BAD_TOKENS)))]
            lines[k] = lines[k][: g.start()] + bad + lines[k][g.end() :]
    elif op == 2:  # drop one field (wrong column count)
        sep = "\t" if "\t" in lines[k] else ("," if "," in lines[k] else " ")
        f = lines[k].split(sep)
        if len(f) > 1:
            del f[int(rng.integers(len(f)))]
            lines[k] = sep.join(f)
    elif op == 3:  # add a field
        sep = "\t" if "\t" in lines[k] else ("," if "," in lines[k] else " ")
        lines[k] = lines[k] + sep + "1.0"
    elif op == 4:  # duplicate a line (repeated / non-monotonic time)
        lines.insert(k, lines[k])
    elif op == 5:  # swap two lines
        j = int(rng.integers(len(lines)))
        lines[k], lines[j] = lines[j], lines[k]
    elif op == 6:  # delete a line
        del lines[k]
    else:  # overwrite the leading number of a line (often the time or frame index)
        lines[k] = NUM.sub(lambda m: str(-float(m.group()) - 1.0), lines[k], count=1)
    return "\n".join(lines)


@pytest.mark.parametrize("fmt", FORMATS)
def test_seeded_corruptions_give_typed_errors_only(fmt, bases, tmp_path):
    path, text = bases[fmt]
    rng = np.random.default_rng(FORMATS.index(fmt))
    work = tmp_path / fmt
    if fmt == "uiprmd-kinect":  # keep the Positions/ + Angles/ layout next to the corrupted file
        (work / "Positions").mkdir(parents=True)
        (work / "Angles").mkdir()
        angles = path.parent.parent / "Angles" / path.name.replace("_positions", "_angles")
        ang_text = angles.read_text()
        target = work / "Positions" / path.name
        ang_target = work / "Angles" / angles.name
    else:
        work.mkdir()
        target = work / path.name
    outcomes = {"ok": 0, "error": 0}
    n_cases = 1600
    for i in range(n_cases):
        mutated = _mutate(text, rng)
        if rng.random() < 0.3:  # a second corruption on top
            mutated = _mutate(mutated, rng)
        if fmt == "uiprmd-kinect":
            if i % 2:
                target.write_text(text)
                ang_target.write_text(mutated)
            else:
                target.write_text(mutated)
                ang_target.write_text(ang_text)
        else:
            target.write_text(mutated)
        outcomes[_check(target)] += 1
    assert outcomes["error"] > n_cases // 5  # most corruptions are caught ...
    assert sum(outcomes.values()) == n_cases


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    fmt=st.sampled_from([f for f in FORMATS if f != "uiprmd-kinect"]),
    cut=st.floats(0.0, 1.0),
    junk=st.text(min_size=0, max_size=6),
    where=st.floats(0.0, 1.0),
)
def test_hypothesis_truncation_and_junk(fmt, cut, junk, where, bases, tmp_path):
    path, text = bases[fmt]
    k = int(where * len(text))
    mutated = text[:k] + junk + text[k:]
    mutated = mutated[: max(1, int(cut * len(mutated)))] if cut < 0.98 else mutated
    target = tmp_path / f"h_{fmt}{path.suffix}"
    target.write_bytes(mutated.encode("utf-8", "replace"))
    _check(target)


def test_error_messages_name_file_line_and_reason(bases, tmp_path):
    # truncated TRC row
    p, text = bases["trc"]
    lines = text.split("\n")
    lines[8] = "\t".join(lines[8].split("\t")[:-4])
    bad = tmp_path / "t.trc"
    bad.write_text("\n".join(lines))
    with pytest.raises(tk.MotionFormatError, match=r"t\.trc:9: expected \d+ fields, found \d+"):
        tk.motion.load(bad)
    # non-monotonic Kinect time
    p, text = bases["kinect-v1"]
    lines = text.split("\n")
    lines[3], lines[4] = lines[4], lines[3]
    bad = tmp_path / "k.txt"
    bad.write_text("\n".join(lines))
    with pytest.raises(tk.MotionFormatError, match=r"k\.txt:5: time not strictly increasing"):
        tk.motion.load(bad)
    # NaN in a BVH channel
    p, text = bases["bvh"]
    lines = text.rstrip("\n").split("\n")
    lines[-2] = "nan " + lines[-2].split(" ", 1)[1]
    bad = tmp_path / "b.bvh"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(tk.MotionFormatError, match=rf"b\.bvh:{len(lines) - 1}: NaN value"):
        tk.motion.load(bad)
    # BVH with fewer motion lines than Frames:
    bad.write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(tk.MotionFormatError, match="truncated"):
        tk.motion.load(bad)
    # garbage and empty files, directories, unknown formats
    (tmp_path / "g.txt").write_text("hello world\n1 2 3\n")
    with pytest.raises(tk.MotionFormatError, match="unrecognised"):
        tk.motion.load(tmp_path / "g.txt")
    (tmp_path / "e.trc").write_text("")
    with pytest.raises(tk.MotionFormatError, match="empty"):
        tk.motion.load(tmp_path / "e.trc")
    with pytest.raises(tk.MotionFormatError, match="no such file"):
        tk.motion.load(tmp_path / "missing.bvh")
    # Driveline: a pitch whose rows are not contiguous
    p, text = bases["driveline"]
    lines = text.rstrip("\n").split("\n")
    lines.append(lines[1])
    bad = tmp_path / "d.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(tk.MotionFormatError, match="not contiguous"):
        tk.motion.load(bad)
