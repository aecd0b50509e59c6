"""The seed pipeline against analytic signals: knots, clamped ends, Butterworth attenuation, frames, gaps."""

from __future__ import annotations

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.motion import Recording, lowpass, preprocess, relative_to_reference, resample, to_activity_frame


def _rec(t, **signals):
    joints = {}
    for name, s in signals.items():
        s = np.asarray(s, dtype=float)
        joints[name] = s if s.ndim == 2 else np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    return Recording(time=t, joints=joints, name="analytic")


def _amplitude(t, y, f):
    """Least-squares amplitude of the f-Hz component of y."""
    A = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(np.hypot(c[0], c[1]))


def test_resample_passes_through_the_knots_and_has_zero_end_slopes():
    t = np.arange(0, 3.0 + 1e-9, 1 / 30)  # 30 Hz samples of a signal with non-zero end slopes
    x = np.sin(1.3 * t) + 0.2 * t
    out = resample(_rec(t + 5.0, j=x), 60.0)
    assert out.rate_hz == pytest.approx(60.0)
    assert out.time[0] == 0.0 and out.source["time_offset_s"] == pytest.approx(5.0)
    y = out["j"][:, 0]
    assert np.allclose(y[::2], x, atol=1e-12)  # every other 60 Hz sample is an original knot
    # clamped: the spline's first derivative is zero at both ends, so the end differences are O(dt^2)
    from scipy.interpolate import CubicSpline

    ref = CubicSpline(t, x, bc_type="clamped")
    assert ref(0.0, 1) == pytest.approx(0.0, abs=1e-12) and ref(t[-1], 1) == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(y, ref(out.time), atol=1e-12)
    # interior accuracy: a smooth signal is reproduced between the knots
    mid = (out.time > 0.5) & (out.time < 2.5)
    assert np.max(np.abs(y[mid] - (np.sin(1.3 * out.time[mid]) + 0.2 * out.time[mid]))) < 1e-4


@pytest.mark.parametrize("order", [1, 2])
def test_lowpass_attenuation_matches_the_butterworth_response(order):
    fs, fc = 60.0, 3.0
    t = np.arange(0, 40.0, 1 / fs)
    mid = (t > 10) & (t < 30)
    for f in (0.5, 3.0, 10.0):
        y = lowpass(_rec(t, j=np.sin(2 * np.pi * f * t)), fc, order)["j"][:, 0]
        # zero phase, forward-backward: gain |H|^2 of the bilinear (pre-warped) Butterworth
        ratio = np.tan(np.pi * f / fs) / np.tan(np.pi * fc / fs)
        expect = 1.0 / (1.0 + ratio ** (2 * order))
        assert _amplitude(t[mid], y[mid], f) == pytest.approx(expect, abs=2e-3), f
        # no phase lag: the filtered signal peaks where the input does
        assert np.corrcoef(y[mid], np.sin(2 * np.pi * f * t[mid]))[0, 1] > 0.999
    assert _amplitude(t[mid], lowpass(_rec(t, j=np.sin(2 * np.pi * 3 * t)), fc, order)["j"][mid, 0], 3) == (
        pytest.approx(0.5, abs=2e-3)
    )  # -6 dB at the cut-off, as designed
    dc = lowpass(_rec(t, j=np.full(t.size, 0.7)), fc, order)["j"][:, 0]
    assert np.allclose(dc, 0.7, atol=1e-9)


def test_preprocess_keeps_zero_end_slopes_and_uniform_60hz():
    rec = tk.motion.synthetic("gait", height_in=66, seed=3, rate_hz=100.0)
    out = preprocess(rec)
    assert out.rate_hz == pytest.approx(60.0)
    assert np.allclose(np.diff(out.time), 1 / 60)
    assert out.source["lowpass"] == {"cutoff_hz": 3.0, "order": 1, "zero_phase": True}
    for arr in out.joints.values():
        d0 = np.abs(arr[1] - arr[0]).max()
        d1 = np.abs(arr[-1] - arr[-2]).max()
        assert d0 < 2e-4 and d1 < 2e-4  # the subject stands at both ends; slopes stay ~0 after filtering


def test_activity_frame_undoes_an_arbitrary_placement():
    rec = tk.motion.synthetic("gait", seed=1)
    yaw, shift = 2.2, np.array([3.0, -7.0, 0.0])
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    moved = rec.replace(joints={k: v @ R.T + shift for k, v in rec.joints.items()})
    back = to_activity_frame(moved, "progression")
    p = back["pelvis"]
    assert np.allclose(p[0, :2], 0.0, atol=1e-12)
    assert np.allclose(p[:, 2], rec["pelvis"][:, 2])  # heights above the floor are kept
    assert p[-1, 0] > 5.0 and abs(p[-1, 1]) < 1e-9  # progression along +x
    assert back.source["activity_frame"]["yaw_rad"] == pytest.approx(yaw + np.arctan2(*rec["pelvis"][-1, 1::-1]))
    # 90 deg anterior-posterior variant: progression along +y
    ap = to_activity_frame(moved, "progression", rotate_deg=90.0)
    assert ap["pelvis"][-1, 1] > 5.0 and abs(ap["pelvis"][-1, 0]) < 1e-9
    ap2 = preprocess(moved, frame="progression", rotate_90=True)["pelvis"][-1, :2]
    assert np.allclose(ap2, [0.0, ap["pelvis"][-1, 1]], atol=0.05)
    # origin_z="hip" subtracts the initial pelvis height as well (the seed's literal origin)
    assert to_activity_frame(moved, origin_z="hip")["pelvis"][0, 2] == pytest.approx(0.0)


def test_turning_walk_uses_the_initial_heading():
    rec = tk.motion.synthetic("curvilinear-walk", path="turn", turn_deg=90.0, seed=2)
    yaw = 0.7
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    moved = rec.replace(joints={k: v @ R.T for k, v in rec.joints.items()})
    out = to_activity_frame(moved)  # auto -> heading (the walk travels far)
    assert out.source["activity_frame"]["mode"] == "heading"
    p = out["pelvis"]
    first = p[(np.linalg.norm(p[:, :2], axis=1) > 0.2) & (np.linalg.norm(p[:, :2], axis=1) < 1.0)]
    assert np.all(np.abs(first[:, 1]) < 0.05)  # the first metre runs along +x
    assert p[-1, 1] > 3.0  # then it turns left


def test_in_place_activities_use_the_facing_direction():
    rec = tk.motion.synthetic("chair-rise", seed=0)
    yaw = -1.1
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    out = to_activity_frame(rec.replace(joints={k: v @ R.T for k, v in rec.joints.items()}))
    assert out.source["activity_frame"]["mode"] == "facing"
    assert out.source["activity_frame"]["yaw_rad"] == pytest.approx(yaw, abs=1e-9)
    assert np.allclose(out["pelvis"], rec["pelvis"] - [rec["pelvis"][0, 0], 0, 0], atol=1e-9)


def test_stationary_mode_is_relative_to_the_centre_shoulder():
    rec = tk.motion.synthetic("gait", seed=0)
    st = relative_to_reference(rec, "chest")
    assert np.allclose(st["chest"][:, :2], 0.0)
    assert np.allclose(st["knee_left"][:, 2], rec["knee_left"][:, 2])
    out = preprocess(rec, stationary=True)
    assert np.ptp(out["knee_left"][:, 0]) < 0.8  # fits the ~800 mm horizontal travel
    assert np.ptp(preprocess(rec)["knee_left"][:, 0]) > 5.0


def test_gaps_are_bridged_up_to_the_limit_and_refused_beyond():
    t = np.arange(0, 2.0, 0.01)
    x = np.column_stack([np.sin(t), np.cos(t), t])
    holed = x.copy()
    holed[50:60] = np.nan  # 0.1 s gap
    rec = _rec(t, a=holed, b=x)
    assert rec.has_gaps and rec.gaps["a"].sum() == 10 and "b" not in rec.gaps
    filled = rec.fill_gaps(0.2)
    assert not filled.has_gaps and filled.source["gaps_filled"] == {"a": 10}
    assert np.max(np.abs(filled["a"] - x)) < 1e-3
    with pytest.raises(tk.InputError, match="gap of"):
        rec.fill_gaps(0.05)
    long = x.copy()
    long[20:150] = np.nan
    with pytest.raises(tk.InputError, match="longer than max_gap_s"):
        preprocess(_rec(t, a=long, b=x))
    with pytest.raises(tk.InputError, match="fill_gaps"):
        resample(rec)
    empty = _rec(t, a=np.full_like(x, np.nan), b=x).fill_gaps()
    assert empty.names == ["b"] and empty.source["dropped_joints"] == ["a"]


def test_bad_arguments_raise_typed_errors():
    rec = tk.motion.synthetic("gait", duration_s=3.0)
    with pytest.raises(tk.InputError):
        preprocess(rec, rate_hz=0.0)
    with pytest.raises(tk.InputError, match="Nyquist"):
        preprocess(rec, rate_hz=60.0, cutoff_hz=40.0)
    with pytest.raises(tk.InputError):
        preprocess(rec, frame="sideways")
    with pytest.raises(tk.InputError):
        lowpass(rec, 3.0, order=0)
    with pytest.raises(tk.InputError, match="uniform"):
        lowpass(rec.replace(time=rec.time + 0.001 * rec.time**2), 3.0)
    with pytest.raises(tk.InputError, match="strictly increasing"):
        Recording(time=[0.0, 1.0, 1.0], joints={"a": np.zeros((3, 3))})
    with pytest.raises(tk.InputError, match="shape"):
        Recording(time=[0.0, 1.0], joints={"a": np.zeros((3, 3))})
    with pytest.raises(tk.InputError, match="available"):
        rec.joint("nose")
