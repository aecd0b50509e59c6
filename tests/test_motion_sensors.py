"""Simulated sensors against eqs 2-6 worked by hand, plus noise, drops, occlusions, latency and prediction."""

from __future__ import annotations

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.motion import sensors as S
from tfs_kin.params import GEOMETRY

LX = GEOMETRY.laser_xyz_m[0]  # -0.45: laser on the rear face of the main body
D = GEOMETRY.nominal_standoff_m  # 0.55


def test_standoff_equation_by_hand():
    # platform at (3, 1), yaw 0: the chest at world (2, 1) is at base x = -1; laser-to-chest 0.55 m -> x_s/p = 0
    assert S.standoff_eq([2.0, 1.0], [3.0, 1.0, 0.0])[0] == pytest.approx((LX - (-1.0)) - D)
    assert S.standoff_eq([2.0, 1.0], [3.0, 1.0, 0.0])[0] == pytest.approx(0.0)
    # platform turned 90 deg (facing +y): a chest 1.2 m behind it (-y) is 1.2 m along -x of base -> 0.2 m far
    assert S.standoff_eq([0.0, -1.2], [0.0, 0.0, np.pi / 2])[0] == pytest.approx(LX + 1.2 - D)
    # seed's 1-D form x_s/p = x_s/g - x_p/g (eq 3): laser at the platform origin, d_laser/p = 0; our laser
    # looks along -x, so the seed's axis is ours reversed (a chest behind the platform is a positive range)
    xs, xp = np.array([0.3, 1.0, 2.5]), np.array([1.0, 1.6, 3.0])
    got = S.standoff_eq(
        np.column_stack([xs, 0 * xs]), np.column_stack([xp, 0 * xp, 0 * xp]), laser_xy=(0.0, 0.0), d_laser_p_m=0.0
    )
    assert np.allclose(got, -(xs - xp))


def test_camera_equations_by_hand():
    # joint (1.0, 0.3, 0.5); platform at (2, 0) yaw 0 -> joint base x = -1.0; beam at x = -1.1, height 0.45
    off = S.camera_offsets_eq([1.0, 0.3, 0.5], [2.0, 0.0, 0.0], [-1.1, 0.45])
    assert np.allclose(off, [[0.1, 0.05]])
    # yaw 90 deg: base x = world y - platform y; d_p/g = 0.02 shifts the vertical offset (eq 6)
    off = S.camera_offsets_eq([5.0, 1.0, 0.5], [5.0, 2.2, np.pi / 2], [-1.1, 0.45], d_pg_m=0.02)
    assert np.allclose(off, [[(1.0 - 2.2) + 1.1, 0.5 - 0.02 - 0.45]])
    # the same beam centre given as a world point (base x -1.1 at yaw 90 deg is world y 2.2 - 1.1)
    off_w = S.camera_offsets_eq([5.0, 1.0, 0.5], [5.0, 2.2, np.pi / 2], [5.0, 1.1, 0.45], d_pg_m=0.02)
    assert np.allclose(off_w, off)


def test_camera_equations_vectorised_against_a_rotation_matrix():
    rng = np.random.default_rng(0)
    n = 20000
    j = rng.uniform(-5, 5, (n, 3))
    pose = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    beam = rng.uniform(-1.5, 1.5, (n, 2))
    off = S.camera_offsets_eq(j, pose, beam)
    for k in range(0, n, 997):
        c, s = np.cos(pose[k, 2]), np.sin(pose[k, 2])
        jb = np.array([[c, s], [-s, c]]) @ (j[k, :2] - pose[k, :2])
        assert off[k] == pytest.approx([jb[0] - beam[k, 0], j[k, 2] - beam[k, 1]])


def test_laser_ellipse_fit_recovers_eqs_2_to_4_exactly_without_noise():
    rng = np.random.default_rng(1)
    n = 300
    pose = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    dist = rng.uniform(0.35, 1.2, n)  # chest centre distance behind the laser
    lat = rng.uniform(-0.08, 0.08, n)
    bx, by = LX - dist, lat
    chest = pose[:, :2] + np.column_stack([c * bx - s * by, s * bx + c * by])
    rel = rng.uniform(-0.6, 0.6, n)
    yaw = pose[:, 2] + rel
    scanner = S.LaserScanner(noise_m=0.0, method="ellipse")
    r = scanner.scan(chest, yaw, pose)
    assert r.valid.all()
    assert np.allclose(r.standoff_m, S.standoff_eq(chest, pose), atol=1e-6)
    assert np.allclose(r.heading_rad, S.heading_eq(yaw, pose), atol=1e-6)
    assert np.allclose(r.standoff_m, dist - D, atol=1e-6)


def test_laser_line_fit_is_the_tfs_estimate_with_a_bounded_bias():
    pose = np.zeros((7, 3))
    rel = np.radians([-30, -15, -5, 0, 5, 15, 30])
    chest = np.tile([[LX - 0.7, 0.0]], (7, 1))
    r = S.LaserScanner(noise_m=0.0).scan(chest, rel, pose)
    # squarely facing: the fitted line is the chest front, 0.1 m in front of the centre line
    assert r.range_m[3] == pytest.approx(0.7 - S.CHEST_HALF_DEPTH_M, abs=0.02)
    assert np.all(np.abs(r.standoff_m - (0.7 - D)) < 0.025)
    # the heading has the right sign, is monotonic, and underestimates the rotation of a curved chest
    assert abs(r.heading_rad[3]) < 1e-9
    assert np.all(np.sign(r.heading_rad[rel != 0]) == np.sign(rel[rel != 0]))
    assert np.all(np.diff(r.heading_rad) > 0)
    assert np.all(np.abs(r.heading_rad) <= np.abs(rel) + 1e-9)


def test_laser_noise_is_seeded_and_averaged_by_the_fit():
    pose = np.zeros((400, 3))
    chest = np.tile([[LX - 0.6, 0.02]], (400, 1))
    a = S.LaserScanner(seed=5, method="ellipse").scan(chest, 0.1, pose)
    b = S.LaserScanner(seed=5, method="ellipse").scan(chest, 0.1, pose)
    c = S.LaserScanner(seed=6, method="ellipse").scan(chest, 0.1, pose)
    assert np.array_equal(a.standoff_m, b.standoff_m) and not np.array_equal(a.standoff_m, c.standoff_m)
    assert abs(np.mean(a.standoff_m) - (0.6 - D)) < 0.005
    assert np.std(a.standoff_m) < S.LASER_NOISE_M / 2  # tens of points per scan


def test_laser_range_limits_and_hold():
    pose = np.zeros((5, 3))
    chest = np.array([[LX - 0.7, 0], [LX - 0.7, 0], [LX - 6.0, 0], [LX - 6.0, 0], [LX - 0.8, 0]])
    r = S.LaserScanner(noise_m=0.0, method="ellipse").scan(chest, 0.0, pose)
    assert list(r.valid) == [True, True, False, False, True]
    assert r.standoff_m[2] == r.standoff_m[1] == r.standoff_m[3]  # held, flagged invalid
    with pytest.raises(tk.InputError, match="never within range"):
        S.LaserScanner().scan([[LX - 6.0, 0.0]], 0.0, [0.0, 0.0, 0.0])
    with pytest.raises(tk.InputError):
        S.LaserScanner().scan([[np.nan, 0.0]], 0.0, [0.0, 0.0, 0.0])


def test_laser_batch_and_streaming_agree():
    t = np.arange(0, 1.0, 0.001)
    chest = np.column_stack([LX - 0.6 + 0.1 * np.sin(3 * t), 0.02 * np.cos(5 * t)])
    yaw = 0.2 * np.sin(2 * t)
    pose = np.zeros((t.size, 3))
    batch = S.laser_scan(t, chest, yaw, pose, seed=3, method="ellipse")
    assert batch.time.size == 50 and np.allclose(np.diff(batch.time), 0.02)
    sc = S.LaserScanner(seed=3, method="ellipse")
    got = []
    for k in range(t.size):
        r = sc.measure(t[k], chest[k], yaw[k], pose[k])
        if not got or r.time[0] != got[-1][0]:
            got.append((r.time[0], r.standoff_m[0]))
    assert len(got) == 50
    assert np.allclose([g[1] for g in got], batch.standoff_m, atol=1e-9)


def _still_camera(**kw):
    t = np.linspace(0.0, 20.0, 20001)
    j = np.column_stack([0.9 + 0.05 * np.sin(t), 0.2 * t, 0.5 + 0.03 * np.sin(7 * t)])
    pose = np.column_stack([2.0 + 0 * t, 0.2 * t, 0 * t])
    return t, j, pose, S.camera_stream(t, j, pose, [-1.1, 0.5], **kw)


def test_camera_rate_latency_and_exact_offsets():
    t, j, pose, cam = _still_camera(noise_m=0.0, drop_prob=0.0, occlusion_rate_hz=0.0, latency_s=0.05)
    assert cam.t_capture.size == 1201 and np.allclose(np.diff(cam.t_capture), 1 / 60)
    assert np.allclose(cam.t_available - cam.t_capture, 0.05)
    assert cam.valid.all()
    ref = S.camera_offsets_eq(
        np.column_stack([np.interp(cam.t_capture, t, j[:, i]) for i in range(3)]),
        np.column_stack([np.interp(cam.t_capture, t, pose[:, i]) for i in range(3)]),
        [-1.1, 0.5],
    )
    assert np.allclose(cam.offset_m, ref, atol=1e-12)


def test_camera_noise_drops_and_occlusions_statistics():
    _, _, _, cam = _still_camera(seed=4, drop_prob=0.05, occlusion_rate_hz=0.3, occlusion_s=(0.3, 0.6))
    st = cam.status
    assert np.isnan(cam.offset_m[~cam.valid]).all() and np.isfinite(cam.offset_m[cam.valid]).all()
    assert 0.02 < np.mean(st == 1) < 0.08  # drops ~5 % of the frames
    occ = (st == 2).astype(int)
    edges = np.diff(np.concatenate([[0], occ, [0]]))
    runs = (np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)) / 60.0
    assert runs.size >= 2  # episodes of contiguous frames; drops inside an episode count as occluded
    assert np.all(runs <= 0.6 + 1 / 60) and np.all(runs >= 0.3 - 1 / 60)
    _, _, _, same = _still_camera(seed=4, drop_prob=0.05, occlusion_rate_hz=0.3, occlusion_s=(0.3, 0.6))
    assert np.array_equal(same.status, st) and np.array_equal(same.offset_m, cam.offset_m, equal_nan=True)
    _, _, _, quiet = _still_camera(seed=4, drop_prob=0.0, occlusion_rate_hz=0.0)
    noise = quiet.offset_m - _still_camera(seed=4, noise_m=0.0, drop_prob=0.0, occlusion_rate_hz=0.0)[3].offset_m
    assert np.std(noise) == pytest.approx(S.CAMERA_NOISE_M, rel=0.1)


def test_camera_out_of_view():
    off = S.camera_stream([0.0, 0.1], [[0.0, 0.0, 0.5]] * 2, [[0.0, 0.0, 0.0]] * 2, [-1.1, 0.5], noise_m=0.0)
    assert np.all(off.status == 3)  # joint 1.1 m from the beam centre


def test_camera_streaming_matches_batch_and_respects_latency():
    kw = dict(seed=9, drop_prob=0.1, occlusion_rate_hz=0.5, latency_s=0.04)
    t = np.arange(0, 3.0, 0.001)
    j = np.column_stack([0.9 + 0 * t, 0 * t, 0.5 + 0 * t])  # constant inputs: batch interpolation is exact
    pose = np.array([2.0, 0.0, 0.0])
    batch = S.camera_stream(t, j, np.tile(pose, (t.size, 1)), [-1.1, 0.5], **kw)
    cam = S.Camera(**kw)
    seen = {}
    for k in range(t.size):
        r = cam.measure(t[k], j[k], pose, [-1.1, 0.5])
        if r is not None:
            assert r[0] + 0.04 <= t[k] + 1e-9  # never delivered before its latency
            seen[round(r[0], 6)] = r
    assert len(seen) >= batch.t_capture.size - 3
    for i, tc in enumerate(batch.t_capture[: len(seen)]):
        r = seen[round(tc, 6)]
        assert r[2] == S.STATUS[batch.status[i]]
        assert np.array_equal(r[1], batch.offset_m[i], equal_nan=True)


def test_offset_predictor_predicts_through_an_occlusion():
    pred = S.OffsetPredictor(meas_sigma=0.0005)
    v = np.array([0.3, -0.1])  # m/s in the image plane
    for k in range(60):  # one second of 60 Hz frames
        pred.update(k / 60, v * k / 60)
    assert not pred.estimate(59 / 60)[2]
    for k in range(60, 75):  # a 0.25 s occlusion
        pred.update(k / 60, None)
    pos, vel, predicting = pred.estimate(75 / 60)
    assert predicting
    assert np.allclose(vel, v, atol=0.02) and np.allclose(pos, v * 75 / 60, atol=0.005)
    pred.update(75 / 60, v * 75 / 60)
    assert not pred.estimate(75 / 60)[2]
    with pytest.raises(tk.InputError):
        S.OffsetPredictor().estimate(0.0)


def test_torso_pose_of_a_recording():
    rec = tk.motion.synthetic("curvilinear-walk", path="turn", turn_deg=90.0)
    xy, yaw = S.torso_pose(rec)
    assert np.allclose(xy, rec["chest"][:, :2])
    assert abs(yaw[0]) < 0.15 and abs(yaw[-1] - np.pi / 2) < 0.15
