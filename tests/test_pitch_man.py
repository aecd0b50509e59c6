"""The seed's man model (Table 8), A_Offset, keyframes and eq 116 interpolation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tfs_kin.errors import InputError
from tfs_kin.params import INCH
from tfs_kin.studies.man_model import (
    KEYFRAME_NAMES,
    KEYFRAMES,
    LAB_FROM_MAN0,
    a_offset,
    dh,
    interpolate_keyframes,
    man_frames,
    man_pitch,
    t_man,
)


def test_dh_is_rz_tz_tx_rx():
    rng = np.random.default_rng(0)
    for _ in range(20):
        th, d, a, al = rng.normal(size=4)
        M = (
            pin.SE3(pin.utils.rotate("z", th), np.zeros(3))
            * pin.SE3(np.eye(3), np.array([0.0, 0.0, d]))
            * pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))
            * pin.SE3(pin.utils.rotate("x", al), np.zeros(3))
        )
        assert np.allclose(dh(th, d, a, al), M.homogeneous)


def test_man_model_standing_at_zero():
    F = man_frames(np.zeros(6))
    # shank 16 in and thigh 18.7 in up x0, hip 3.5 in and shoulder 8 in towards -z0, trunk 26.7 in up
    assert np.allclose(F[0][:3, 3], [16 * INCH, 0, 0])
    assert np.allclose(F[1][:3, 3], [(16 + 18.7) * INCH, 0, -3.5 * INCH])
    assert np.allclose(F[6][:3, 3], [(16 + 18.7 + 26.7) * INCH, 0, -11.5 * INCH])
    assert np.allclose(t_man(np.zeros(6))[:3, 3], [(16 + 18.7 + 26.7 + 15.5) * INCH, 0, -11.5 * INCH])
    # lab frame: upright means +z
    assert np.allclose(LAB_FROM_MAN0 @ [1, 0, 0], [0, 0, 1]) and np.isclose(np.linalg.det(LAB_FROM_MAN0), 1.0)
    T = t_man(np.radians([10, -20, 5, 15, 30, 200]))
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3)) and np.isclose(np.linalg.det(T[:3, :3]), 1.0)
    with pytest.raises(InputError):
        man_frames(np.zeros(5))


def test_a_offset():
    A = a_offset(1.0, 2.0, 3.0)
    assert np.array_equal(A[:3, :3], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    assert np.array_equal(A[:3, 3], [1.0, 2.0, 3.0])


def test_eq116_interpolation():
    step = 10
    t, Q, seg = interpolate_keyframes(KEYFRAMES, step=step)
    n = KEYFRAMES.shape[0]
    assert Q.shape == ((n - 1) * step + 1, 6)  # eq 117
    assert np.allclose(np.degrees(Q[::step]), KEYFRAMES[:, :6])
    mid = np.degrees(Q[step // 2])
    assert np.allclose(mid, 0.5 * (KEYFRAMES[0, :6] + KEYFRAMES[1, :6]))
    assert np.all(np.diff(t) > 0) and seg[0] == 0 and seg[-1] == n - 1
    t, Q, seg = interpolate_keyframes(KEYFRAMES, rate_hz=360.0)
    assert np.allclose(np.diff(t), np.diff(t)[0], atol=2e-4)
    assert t[-1] == pytest.approx(KEYFRAMES[-1, 6])
    with pytest.raises(InputError):
        interpolate_keyframes(KEYFRAMES[:, :6])
    with pytest.raises(InputError):
        interpolate_keyframes(KEYFRAMES[::-1])


def test_keyframes_and_pitch():
    assert len(KEYFRAME_NAMES) == KEYFRAMES.shape[0] == 7
    mp = man_pitch(rate_hz=120.0)
    assert len(mp.targets) == mp.time.size == mp.shoulder.shape[0]
    # the bracket stays 15.5 in from the right shoulder (RShoX segment)
    d = np.linalg.norm(np.array([T.translation for T in mp.targets]) - mp.shoulder, axis=1)
    assert np.allclose(d, 15.5 * INCH)
    # the robot base (A_Offset in frame 0) lies horizontally: its z axis is horizontal in the lab
    assert abs(mp.base_lab.rotation[2, 2]) < 1e-12
