"""The synthetic generator: determinism, exact geometry, the seed's activity descriptions, and agreement with the
real recordings on the statistics a tracker cares about."""

from __future__ import annotations

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.motion import compare, stats
from tfs_kin.motion.synthetic import ACTIVITIES, HEIGHTS_IN, Body
from tfs_kin.params import INCH


@pytest.mark.parametrize("activity", ACTIVITIES)
def test_every_activity_and_height_is_complete_and_deterministic(activity):
    for h in HEIGHTS_IN:
        rec = tk.motion.synthetic(activity, height_in=h, seed=0)
        assert set(tk.motion.CANONICAL_JOINTS) <= set(rec.joints)
        assert not rec.has_gaps
        assert rec.rate_hz == pytest.approx(120.0)
        body = Body(h * INCH)
        seg = stats.segment_lengths(rec)
        for side in ("left", "right"):
            assert seg[f"thigh_{side}"]["median_m"] == pytest.approx(body.thigh)
            assert seg[f"shank_{side}"]["median_m"] == pytest.approx(body.shank)
            assert seg[f"thigh_{side}"]["rel_spread"] < 1e-9 and seg[f"shank_{side}"]["rel_spread"] < 1e-9
        assert stats.handedness_score(rec) > 0.95
        assert np.all(rec["ankle_left"][:, 2] > 0.0) and np.all(rec["knee_left"][:, 2] > rec["ankle_left"][:, 2])
        assert np.all(rec["chest"][:, 2] > rec["pelvis"][:, 2] + 0.2)
    a = tk.motion.synthetic(activity, seed=7)
    b = tk.motion.synthetic(activity, seed=7)
    c = tk.motion.synthetic(activity, seed=8)
    assert all(np.array_equal(a[k], b[k]) for k in a.joints)
    assert any(not np.array_equal(a[k], c[k]) for k in a.joints)


def test_walks_start_and_end_standing_in_the_activity_frame():
    rec = tk.motion.synthetic("gait")
    p = rec["pelvis"]
    assert np.allclose(p[0, :2], 0.0, atol=0.03) and p[-1, 0] > 4.0 and abs(p[-1, 1]) < 0.05
    v = np.linalg.norm(np.gradient(p[:, :2], rec.time, axis=0), axis=1)
    assert v[:30].max() < 0.05 and v[-30:].max() < 0.05
    # the leg of interest starts slightly ahead (Table 3)
    assert rec["ankle_left"][0, 0] > rec["ankle_right"][0, 0]
    right = tk.motion.synthetic("gait", side="right")
    assert right["ankle_right"][0, 0] > right["ankle_left"][0, 0]


def test_stance_feet_do_not_slide_much():
    rec = tk.motion.synthetic("gait")
    for side in ("left", "right"):
        a = rec[f"ankle_{side}"]
        grounded = a[:, 2] < a[:, 2].min() + 0.005
        speed = np.linalg.norm(np.gradient(a[:, :2], rec.time, axis=0), axis=1)
        assert np.median(speed[grounded]) < 0.1  # planted feet stay put (IK clamps allow a little)


@pytest.mark.parametrize(
    "kw, turn",
    [
        (dict(path="turn", turn_deg=90.0), 90.0),
        (dict(path="turn", turn_deg=-90.0, turn_radius_m=0.8), -90.0),
        (dict(path="arc", curvature_per_m=0.4, turn_deg=60.0), 60.0),
        (dict(path="s-curve"), None),
    ],
)
def test_curvilinear_paths(kw, turn):
    rec = tk.motion.synthetic("curvilinear-walk", **kw)
    heading = rec.source["heading_rad"]
    if turn is not None:
        assert np.degrees(heading[-1] - heading[0]) == pytest.approx(turn, abs=1.0)
        w = stats.walk_stats(rec)
        assert w["turn_deg"] == pytest.approx(turn, abs=10.0)
    else:
        assert np.degrees(np.ptp(heading)) > 30.0  # an S-curve swings both ways
        assert np.degrees(heading.max()) > 15 and np.degrees(heading.min()) < -15


def test_tighter_turns_are_slower_and_faster_turning():
    wide = stats.walk_stats(tk.motion.synthetic("curvilinear-walk", path="arc", curvature_per_m=0.2))
    tight = stats.walk_stats(tk.motion.synthetic("curvilinear-walk", path="arc", curvature_per_m=2.0))
    assert tight["turn_rate_max_dps"] > 2 * wide["turn_rate_max_dps"]
    rec = tk.motion.synthetic("curvilinear-walk", path="arc", curvature_per_m=2.0)
    assert np.max(rec.source["heading_rad"]) > 0
    assert np.percentile(np.linalg.norm(np.gradient(rec["pelvis"][:, :2], rec.time, axis=0), axis=1), 90) < (
        1.1 * np.sqrt(2.0 / 2.0)
    )  # lateral acceleration cap 2 m/s^2 at r = 0.5 m -> ~1 m/s


def test_step_up_and_down_follow_the_seed_description():
    up = tk.motion.synthetic("step-up", side="left")
    t, knee = up.time, up["knee_left"][:, 2] - up["knee_left"][0, 2]
    at = lambda s: knee[np.searchsorted(t, s)]  # noqa: E731
    assert abs(at(0.4)) < 0.01  # standing
    assert 0.05 <= at(1.1) <= 0.25  # "after 1 second, the knee lifts ~100 mm and rests on the first step"
    assert at(5.0) == pytest.approx(0.42, abs=0.01)  # "... on the top step after 5 s at 420 mm higher"
    assert knee[-1] == pytest.approx(0.42, abs=0.005)
    other = up["ankle_right"][:, 2]
    assert other[np.searchsorted(t, 2.6)] - other[0] == pytest.approx(0.42, abs=0.01)  # top step at 2.5 s
    down = tk.motion.synthetic("step-down")
    kd = down["knee_left"][:, 2] - down["knee_left"][0, 2]
    assert kd[-1] == pytest.approx(-0.42, abs=0.005)
    first = kd[np.searchsorted(down.time, 1.2)]
    assert -0.30 <= first <= -0.15  # leads off with the leg of interest to the middle step, quickly


def test_chair_rise_and_deep_knee_bend_shapes():
    rise = tk.motion.synthetic("chair-rise")
    knee = stats.knee_flexion_deg(rise, "left")
    assert 75 <= knee[0] <= 105 and knee[-1] < 10  # seated knees ~ right angle, then standing
    squat = tk.motion.synthetic("deep-knee-bend")
    assert stats.knee_flexion_deg(squat, "left")[-1] > 110  # ends in full flexion (Table 3)
    back = tk.motion.synthetic("deep-knee-bend", return_up=True, duration_s=8.0)
    r = stats.rise_stats(back)
    assert r["drop_m"] > 0.4 and abs(r["rise_m"]) < 0.01


def test_noise_option_and_bad_arguments():
    clean = tk.motion.synthetic("gait", duration_s=2.0)
    noisy = tk.motion.synthetic("gait", duration_s=2.0, noise_m=0.01)
    assert np.std(noisy["knee_left"] - clean["knee_left"]) == pytest.approx(0.01, rel=0.15)
    with pytest.raises(tk.InputError):
        tk.motion.synthetic("moonwalk")
    with pytest.raises(tk.InputError):
        tk.motion.synthetic("gait", height_in=20)
    with pytest.raises(tk.InputError, match="unknown option"):
        tk.motion.synthetic("gait", wobble=3)
    with pytest.raises(tk.InputError):
        tk.motion.synthetic("gait", seed=-1)
    with pytest.raises(tk.InputError):
        tk.motion.synthetic("curvilinear-walk", path="zigzag")


def test_synthetic_statistics_agree_with_the_real_recordings(shared_motion):
    """Each statistic of the 66-inch subject lies within the real recordings' range widened by 20 %
    (35 % where only one real trial exists); segment lengths scale with stature."""
    rows = compare.comparison(shared_motion, heights=(66.0,))
    assert len(rows) >= 12
    for r in rows:
        syn = r["synthetic"][66.0]
        lo, hi = min(r["real"]), max(r["real"])
        widen = 0.20 if len(r["real"]) > 1 else 0.35
        assert lo * (1 - widen) <= syn <= hi * (1 + widen), r
