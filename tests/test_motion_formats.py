"""Readers on small synthetic files: exact writer/reader round trips, Kinect v1 (seed Table 4 layout), BVH unit
detection and T-pose handling, units and axis conventions, detection by content."""

from __future__ import annotations

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.motion import samples
from tfs_kin.motion.readers import kinect_v1

LOWER = ("hip_left", "hip_right", "knee_left", "knee_right", "ankle_left", "ankle_right")


def test_kinect_v1_round_trip_ms_mm_and_axes(tmp_path):
    rec = tk.motion.synthetic("gait", rate_hz=30.0, duration_s=2.0)
    path = samples.write_kinect_v1(rec, tmp_path / "walk.txt")
    back = tk.motion.load(path, floor="keep")
    assert back.source["format"] == "kinect-v1" and back.n_frames == rec.n_frames
    assert np.allclose(back.time, rec.time, atol=1e-6)  # ms -> s
    for j in (*LOWER, "pelvis", "chest", "wrist_right"):
        assert np.allclose(back[j], rec[j], atol=1e-5), j  # mm -> m, camera Y up -> lab z up
    # the floor estimate puts the lowest ankle at the assumed ankle height
    est = tk.motion.load(path)
    low = np.percentile(np.minimum(est["ankle_left"][:, 2], est["ankle_right"][:, 2]), 5)
    assert low == pytest.approx(kinect_v1.ANKLE_HEIGHT_M)


def test_kinect_v1_table4_rows_comma_and_space_separated(tmp_path):
    # the first rows of the seed's Table 4 (Hip, Torso, Neck ...), padded to 20 points; no header line
    rows = [
        (0, -1079, 602, 3700, -1087, 672, 3769, -1115, 1092, 3783),
        (64, -1079, 603, 3699, -1087, 673, 3768, -1114, 1093, 3780),
        (132, -1077, 602, 3698, -1086, 672, 3767, -1112, 1091, 3777),
    ]
    lines = []
    for r in rows:
        vals = list(r) + [0.0] * (61 - len(r))
        lines.append(", ".join(f"{v:g}" for v in vals))
    p = tmp_path / "table4.csv"
    p.write_text("\n".join(lines) + "\n")
    rec = tk.motion.load(p, floor="keep")
    assert np.allclose(rec.time, [0.0, 0.064, 0.132])
    assert np.allclose(rec["pelvis"][0], [-1.079, -3.700, 0.602])  # (x, -z, y) in m
    assert np.allclose(rec["chest"][1], [-1.114, -3.780, 1.093])  # ShoulderCenter = chest
    assert rec.source["depth_out_of_range_fraction"] == 0.0  # 3.7 m is inside 0.8-4 m
    p2 = tmp_path / "table4.txt"
    p2.write_text("\n".join(ln.replace(", ", " ") for ln in lines) + "\n")
    assert np.array_equal(tk.motion.load(p2, floor="keep")["pelvis"], rec["pelvis"])
    with pytest.raises(tk.MotionFormatError):
        tk.motion.load(p, floor="guess")


@pytest.mark.parametrize("fmt", ["trc", "uiprmd-vicon", "driveline"])
def test_marker_and_joint_centre_round_trips(fmt, tmp_path):
    path = samples.write_sample(fmt, tmp_path, duration_s=1.0)
    recs = tk.motion.load_all(path)
    if fmt == "trc":
        src = [tk.motion.synthetic("gait", rate_hz=100.0, duration_s=1.0)]
    elif fmt == "uiprmd-vicon":
        src = [tk.motion.synthetic("deep-knee-bend", rate_hz=100.0, duration_s=1.0)]
    else:
        src = [tk.motion.synthetic("gait", seed=k, rate_hz=360.0, duration_s=0.1) for k in range(2)]
    assert len(recs) == len(src)
    for back, ref in zip(recs, src, strict=True):
        # Harrington hips, medial knee/ankle offsets, shoulders, wrists: the writer inverts the derivation
        for j in LOWER:
            assert np.allclose(back[j], ref[j], atol=2e-4), (fmt, j)
        if fmt != "trc":
            for j in ("shoulder_left", "wrist_right", "chest"):
                assert np.allclose(back[j], ref[j], atol=2e-4), (fmt, j)
    if fmt == "driveline":
        assert recs[0].source["time_regularised"] and recs[0].rate_hz == pytest.approx(360.0)
        assert recs[0].source["throwing_side"] == "right"
        assert recs[0].source["trials"] == ["1000_1", "1001_2"]


def test_trc_units_header_is_honoured(tmp_path):
    path = samples.write_sample("trc", tmp_path, duration_s=0.5)
    m = tk.motion.load(path)
    lines = path.read_text().split("\n")
    lines[2] = lines[2].replace("\tm\t", "\tmm\t")
    data = []
    for ln in lines[6:]:
        if ln.strip():
            f = ln.split("\t")
            data.append("\t".join(f[:2] + [f"{float(v) * 1000:.6f}" if v else "" for v in f[2:]]))
    mm = tmp_path / "mm.trc"
    mm.write_text("\n".join(lines[:6] + data) + "\n")
    assert np.allclose(tk.motion.load(mm)["knee_left"], m["knee_left"], atol=1e-6)


@pytest.mark.parametrize(
    "unit, scale", [("cm", 1.0), ("m", 0.01), ("mm", 10.0), ("in", 1 / 2.54), ("cmu", 0.45 / 2.54)]
)
def test_bvh_unit_detection(unit, scale, tmp_path):
    src = samples.write_bvh(tmp_path / "cm.bvh", n_frames=10)
    ref = tk.motion.load(src)
    text = src.read_text().split("\n")
    out = []
    motion = False
    for ln in text:
        tok = ln.split()
        if tok and tok[0] == "OFFSET":
            ln = ln.split("OFFSET")[0] + "OFFSET " + " ".join(f"{float(v) * scale:.6f}" for v in tok[1:])
        elif motion and tok and not ln.startswith(("Frames", "Frame Time")):
            v = [float(x) for x in tok]
            v[:3] = [x * scale for x in v[:3]]
            ln = " ".join(f"{x:.6f}" for x in v)
        if ln.startswith("MOTION"):
            motion = True
        out.append(ln)
    p = tmp_path / f"{unit}.bvh"
    p.write_text("\n".join(out))
    rec = tk.motion.load(p)
    assert rec.source["units"] == unit
    assert np.allclose(rec["knee_left"], ref["knee_left"], atol=1e-4)
    forced = tk.motion.load(p, units="m")
    assert forced.source["units_from"] == "given"


def test_bvh_tpose_detection(tmp_path):
    with_t = tk.motion.load(samples.write_bvh(tmp_path / "t.bvh", n_frames=12, tpose=True))
    without = tk.motion.load(samples.write_bvh(tmp_path / "n.bvh", n_frames=12))
    assert with_t.n_frames == 12 and with_t.source["dropped_frames"][0]["frame"] == 0
    assert without.n_frames == 12 and without.source["dropped_frames"] == []
    assert np.allclose(with_t["knee_left"], without["knee_left"])
    kept = tk.motion.load(tmp_path / "t.bvh", drop_tpose=False)
    assert kept.n_frames == 13
    # forward kinematics keeps every bone length exactly
    d = np.linalg.norm(without["knee_left"] - without["hip_left"], axis=1)
    assert np.allclose(d, 0.42)


def test_uiprmd_kinect_forward_kinematics_with_zero_angles(tmp_path):
    path = samples.write_uiprmd_kinect(tmp_path / "Kinect", n_frames=5)
    pos = np.loadtxt(path, delimiter=",").reshape(5, 22, 3)
    ang_path = path.parent.parent / "Angles" / path.name.replace("_positions", "_angles")
    np.savetxt(ang_path, np.zeros((5, 66)), delimiter=",")
    rec = tk.motion.load(path)
    # zero angles: positions are the running sums of the offsets along the tree (cm, Y up -> m, z up)
    hip = pos[:, 0] + pos[:, 14]
    knee = hip + pos[:, 15]
    to_lab = lambda p: np.column_stack([p[:, 0], -p[:, 2], p[:, 1]]) / 100.0  # noqa: E731
    assert np.allclose(rec["hip_left"], to_lab(hip)) and np.allclose(rec["knee_left"], to_lab(knee))
    assert rec.rate_hz == pytest.approx(30.0)


def test_detection_by_content_not_extension(tmp_path):
    for fmt in samples.SAMPLE_FORMATS:
        path = samples.write_sample(fmt, tmp_path / fmt, duration_s=0.5)
        assert tk.motion.detect_format(path) == fmt
        if fmt not in ("uiprmd-kinect",):
            odd = path.with_name("renamed.dat")
            odd.write_bytes(path.read_bytes())
            assert tk.motion.detect_format(odd) == fmt
    with pytest.raises(tk.InputError, match="unknown keyword|unexpected keyword"):
        tk.motion.load(tmp_path / "bvh" / "sample.bvh", floor="keep")


def test_trc_rows_with_trailing_tabs(tmp_path):
    path = samples.write_sample("trc", tmp_path, duration_s=0.3)
    lines = path.read_text().rstrip("\n").split("\n")
    tabbed = tmp_path / "tabbed.trc"
    tabbed.write_text("\n".join(lines[:6] + [ln + "\t" for ln in lines[6:]]) + "\n")
    assert np.array_equal(tk.motion.load(tabbed)["knee_left"], tk.motion.load(path)["knee_left"])
    extra = tmp_path / "extra.trc"
    extra.write_text("\n".join(lines[:6] + [ln + "\t1.0" for ln in lines[6:]]) + "\n")
    with pytest.raises(tk.MotionFormatError, match="expected"):
        tk.motion.load(extra)
