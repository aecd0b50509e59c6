"""Every real recording in ../shared/data/motion loads, with physically meaningful checks (issue 4 acceptance)."""

from __future__ import annotations

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.motion import stats

CMU = "cmu-mocap-original"
GENGINE = "cmu-mocap-retargeted-snu-gengine"
UIPRMD = "ui-prmd"

# relative std of a segment length over a trial: exact for skeleton FK (BVH), loose for marker-derived
# joint centres (skin motion, regression) and for the Kinect skeleton (per-frame bone lengths vary)
SPREAD = {"bvh": 1e-9, "trc": 0.03, "driveline": 0.07, "uiprmd-vicon": 0.08, "uiprmd-kinect": 0.10}
PLAUSIBLE_M = {"thigh": (0.30, 0.56), "shank": (0.30, 0.56), "upper_arm": (0.20, 0.40), "forearm": (0.14, 0.32)}


def _all_files(root):
    files = [p for p in sorted(root.glob("*/*")) if p.is_file() and p.suffix in (".bvh", ".trc", ".csv")]
    files += sorted((root / UIPRMD).glob("*/Positions/*.txt"))
    return files


@pytest.fixture(scope="module")
def recordings(shared_motion):
    out = {}
    for p in _all_files(shared_motion):
        key = f"{p.parent.name}/{p.name}" if UIPRMD not in p.parts else "/".join(p.parts[-3:])
        out[key] = tk.motion.load_all(p)
    return out


def test_every_recording_loads_with_sane_time_and_joints(recordings):
    assert len(recordings) >= 19
    for key, recs in recordings.items():
        for rec in recs:
            assert isinstance(rec, tk.motion.Recording), key
            assert np.all(np.diff(rec.time) > 0), key
            assert rec.n_frames >= 50, key
            for j in ("pelvis", "hip_left", "hip_right", "knee_left", "knee_right", "ankle_left", "ankle_right"):
                assert j in rec.joints, (key, j)
            assert rec.source["format"] in tk.motion.FORMATS
            # no NaN except explicit marker gaps, and gaps are reported
            for name, arr in rec.joints.items():
                assert not np.isinf(arr).any()
                assert np.isnan(arr).any() == (name in rec.gaps)


def test_segment_lengths_constant_and_plausible(recordings):
    for key, recs in recordings.items():
        for rec in recs:
            seg = stats.segment_lengths(rec)
            assert {"thigh_left", "shank_right"} <= set(seg), key
            for name, s in seg.items():
                lo, hi = PLAUSIBLE_M[name.rsplit("_", 1)[0]]
                assert lo <= s["median_m"] <= hi, (key, name, s)
                assert s["rel_spread"] <= SPREAD[rec.source["format"]], (key, name, s)


def test_bodies_are_not_mirrored_and_z_is_up(recordings):
    """Toes point where the hips face (left x up): a mirrored axis conversion would flip this sign."""
    for key, recs in recordings.items():
        rec = recs[0]
        if any(f"toe_{s}" in rec.joints or f"foot_{s}" in rec.joints for s in ("left", "right")):
            assert stats.handedness_score(rec) > 0.6, key
        # head / shoulders above the pelvis above the knees above the ankles (first frame, standing or seated)
        z = {j: np.nanmedian(rec.joints[j][:5, 2]) for j in ("pelvis", "knee_left", "ankle_left")}
        assert z["pelvis"] > z["knee_left"] > z["ankle_left"] > -0.1, (key, z)


def test_rates_and_units(recordings):
    assert recordings["camargo2021-via-addbiomechanics/levelground_ccw_fast_01_01.trc"][0].rate_hz == pytest.approx(200)
    assert recordings[f"{CMU}/124_01.bvh"][0].rate_hz == pytest.approx(120, rel=1e-4)
    assert recordings[f"{CMU}/124_01.bvh"][0].source["units"] == "cmu"
    assert recordings[f"{GENGINE}/16_15_walk.bvh"][0].source["units"] == "cm"
    assert recordings[f"{GENGINE}/16_15_walk.bvh"][0].rate_hz == pytest.approx(30, rel=1e-4)
    pitches = recordings["driveline-openbiomechanics-pitching/pitching_landmarks.csv"]
    assert [p.name for p in pitches] == ["1031_2", "1031_3", "1097_1", "1097_2", "1097_3"]
    assert [p.n_frames for p in pitches] == [550, 367, 431, 446, 446]
    for p in pitches:
        assert p.rate_hz == pytest.approx(360.0, rel=1e-6)


def test_cgspeed_tpose_frame_is_dropped(recordings):
    for name, frames in (("124_01.bvh", 643), ("114_04.bvh", 895)):
        rec = recordings[f"{CMU}/{name}"][0]
        assert rec.n_frames == frames
        assert rec.source["dropped_frames"][0]["frame"] == 0
    assert recordings["cmu-mocap-stairs/83_29.bvh"][0].n_frames == 947
    assert recordings[f"{GENGINE}/16_15_walk.bvh"][0].n_frames == 117  # no T-pose in the retargeted files


@pytest.mark.parametrize(
    "name, turn",
    [
        ("16_15_walk.bvh", (-15, 15)),
        ("16_11_walk, veer left.bvh", (20, 60)),  # SOURCE.md: yaw -6 -> 33 deg
        ("16_13_walk, veer right.bvh", (-70, -30)),  # 4 -> -46 deg
        ("16_17_walk, 90-degree left turn.bvh", (70, 110)),  # -4 -> 90 deg
    ],
)
def test_cmu_walks_speed_and_turns(recordings, name, turn):
    w = stats.walk_stats(recordings[f"{GENGINE}/{name}"][0])
    assert 0.5 <= w["speed_mps"] <= 2.0
    assert turn[0] <= w["turn_deg"] <= turn[1], w
    assert 80 <= w["cadence_spm"] <= 140


def test_camargo_walk_and_u_turn(recordings):
    rec = recordings["camargo2021-via-addbiomechanics/levelground_ccw_fast_01_01.trc"][0]
    assert rec.has_gaps  # the file has empty ("nan") cells: they are kept as explicit gaps
    w = stats.walk_stats(rec)
    assert 1.0 <= w["speed_mps"] <= 2.0  # "fast"
    assert 150 <= w["turn_deg"] <= 215, w  # counter-clockwise U-turn (+ = left / ccw)
    # the pelvis goes out ~5.4 m and comes back past its start line (SOURCE.md)
    p = rec.fill_gaps()["pelvis"]
    reach = np.linalg.norm(p[:, :2] - p[0, :2], axis=1)
    assert 5.0 <= reach.max() <= 7.0
    assert 2.0 <= np.linalg.norm(p[-1, :2] - p[0, :2]) <= 3.5


def test_sit_to_stand_pelvis_rises(recordings):
    r = stats.rise_stats(recordings[f"{CMU}/114_04.bvh"][0])
    assert 0.35 <= r["rise_m"] <= 0.50, r  # SOURCE.md: 9.4 -> 17.2 units ~ 0.44 m
    assert 0.9 <= r["t_half_s"] <= 2.0
    w = stats.walk_stats(recordings[f"{CMU}/114_04.bvh"][0])
    assert 120 <= w["turn_deg"] <= 170  # then a ~145 deg turn
    for key in ("m05_s01_e01", "m05_s01_e02", "m05_s02_e01", "m05_s02_e02"):
        # UI-PRMD sit-to-stand episodes are stand -> sit -> stand: the pelvis drops and comes back
        r = stats.rise_stats(recordings[f"Kinect/Positions/{key}_positions.txt"][0])
        assert 0.30 <= r["drop_m"] <= 0.60 and abs(r["rise_m"]) < 0.05, (key, r)
    r = stats.rise_stats(recordings["Vicon/Positions/m05_s01_e01_positions.txt"][0])
    assert 0.30 <= r["drop_m"] <= 0.60


def test_squats_drop_the_pelvis(recordings):
    for key in ("m01_s01_e01", "m01_s01_e02", "m01_s02_e01", "m01_s02_e02"):
        rec = recordings[f"Kinect/Positions/{key}_positions.txt"][0]
        r = stats.rise_stats(rec)
        assert 0.40 <= r["drop_m"] <= 0.75 and abs(r["rise_m"]) < 0.06, (key, r)
        assert stats.knee_flexion_deg(rec, "left").max() > 90
    vic = recordings["Vicon/Positions/m01_s01_e01_positions.txt"][0]
    assert 0.40 <= stats.rise_stats(vic)["drop_m"] <= 0.65
    assert 100 <= stats.knee_flexion_deg(vic, "left").max() <= 150


def test_stair_ascent(recordings):
    rec = recordings["cmu-mocap-stairs/83_29.bvh"][0]
    r = stats.rise_stats(rec)
    assert 0.30 <= r["rise_m"] <= 0.42, r  # SOURCE.md: root 16.3 -> 22.6 units ~ 0.36 m
    for side in ("left", "right"):
        a = rec[f"ankle_{side}"][:, 2]
        assert 0.30 <= np.median(a[-60:]) - np.median(a[:60]) <= 0.42


def test_pitch_speeds_plausible(recordings):
    for rec in recordings["driveline-openbiomechanics-pitching/pitching_landmarks.csv"]:
        assert rec.source["throwing_side"] == "right"
        assert {"BR_time", "MER_time"} <= set(rec.source["events_s"])
        v_hand = stats.peak_speed_mps(rec, "wrist_right")
        assert 12.0 <= v_hand <= 30.0, (rec.name, v_hand)  # elite-ish release: ~77-90 mph ball
        assert 2.0 <= stats.peak_speed_mps(rec, "shoulder_right") <= 9.0
        assert v_hand > 2.0 * stats.peak_speed_mps(rec, "wrist_left")
    cmu = recordings[f"{CMU}/124_01.bvh"][0]
    v = stats.peak_speed_mps(cmu, "wrist_right")
    assert 6.0 <= v <= 16.0  # SOURCE.md: ~194 units/s ~ 11 m/s
    assert v > 1.5 * stats.peak_speed_mps(cmu, "wrist_left")
    assert cmu["ankle_left"][:, 2].max() > 0.7  # high leg lift, about hip height


def test_driveline_trial_selection(shared_motion):
    path = shared_motion / "driveline-openbiomechanics-pitching/pitching_landmarks.csv"
    assert tk.motion.load(path).name == "1031_2"
    assert tk.motion.load(path, trial="1097_3").name == "1097_3"
    assert tk.motion.load(path, trial=2).name == "1097_1"
    with pytest.raises(tk.InputError):
        tk.motion.load(path, trial="9999_1")
    with pytest.raises(tk.InputError):
        tk.motion.load(path, trial=7)


def test_uiprmd_angles_file_is_found_and_required(shared_motion, tmp_path):
    pos = shared_motion / UIPRMD / "Kinect/Positions/m01_s01_e01_positions.txt"
    rec = tk.motion.load(pos)
    assert rec.source["angles_path"].endswith("Angles/m01_s01_e01_angles.txt")
    lonely = tmp_path / "Positions" / pos.name
    lonely.parent.mkdir()
    lonely.write_bytes(pos.read_bytes())
    with pytest.raises(tk.MotionFormatError, match="angles file"):
        tk.motion.load(lonely)
    with pytest.raises(tk.MotionFormatError, match="angles file"):
        tk.motion.load(shared_motion / UIPRMD / "Kinect/Angles/m01_s01_e01_angles.txt")


def test_every_recording_goes_through_the_seed_pipeline(recordings):
    for key, recs in recordings.items():
        for rec in recs:
            out = tk.motion.preprocess(rec)
            assert not out.has_gaps and out.rate_hz == pytest.approx(60.0), key
            # origin at the initial hip; the 3 Hz filter then moves the first sample by up to ~v / (2 pi fc)
            assert np.allclose(out["pelvis"][0, :2], 0.0, atol=0.1), key
            if "chest" in rec.joints:
                st = tk.motion.preprocess(rec, stationary=True)
                assert np.allclose(st["chest"][:, :2], 0.0, atol=1e-9), key
