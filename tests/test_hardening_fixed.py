"""Hostile-input cases found by the hardening tester (issue 10, part 3) and fixed since.

Motion, IK, sweep, dynamics, control and linear-study cases. Each test names the function, the input, what used
to happen and what it does now: a typed :class:`~tfs_kin.errors.TfsKinError` (usually InputError), never a NaN
result or a raw numpy/builtin exception.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from typed_errors import NAN, assert_typed_error

import tfs_kin as tk
from tfs_kin.errors import InputError, ModelError


# ---- motion: tfs_kin/motion/recording.py Recording.__post_init__ --------------------------------------------
def test_recording_joint_not_numeric():
    """Recording(time, {"knee_left": "here"}) raised builtins.ValueError from np.asarray; now InputError naming
    the joint."""
    from tfs_kin.motion import Recording

    exc = assert_typed_error(lambda: Recording(np.linspace(0.0, 1.0, 11), {"knee_left": "here"}))
    assert "knee_left" in str(exc)


# ---- motion: tfs_kin/motion/pipeline.py preprocess ----------------------------------------------------------
def test_preprocess_not_a_recording():
    """preprocess({"time": [0, 1]}) raised builtins.AttributeError; now InputError ('expected a Recording')."""
    exc = assert_typed_error(lambda: tk.motion.preprocess({"time": [0, 1]}))
    assert "Recording" in str(exc)


def test_preprocess_negative_max_gap_without_gaps():
    """preprocess(gap_free_rec, max_gap_s=-1.0) was accepted (max_gap_s was only checked inside fill_gaps, which
    runs only when the recording has gaps); now InputError whatever the recording."""
    rec = tk.motion.synthetic("gait")
    assert not rec.has_gaps
    assert_typed_error(lambda: tk.motion.preprocess(rec, max_gap_s=-1.0))


# ---- motion: tfs_kin/motion/sensors.py camera_stream --------------------------------------------------------
def test_camera_stream_non_monotonic_time():
    """camera_stream(time=[0, 0.5, 0.2, 0.6 ...], ...) returned a normal CameraStream; now InputError (the time
    axis is checked with tfs_kin.validation.increasing_time, as laser_scan does)."""
    from tfs_kin.motion.sensors import camera_stream

    n = 60
    t = np.r_[0.0, 0.5, 0.2, np.linspace(0.6, 1.0, 57)]
    assert_typed_error(
        lambda: camera_stream(t, np.tile([0.3, 0.0, 0.5], (n, 1)), np.zeros((n, 3)), np.tile([0.3, 0.5], (n, 1)))
    )


def test_camera_stream_beam_wrong_shape():
    """camera_stream(..., beam_xz of shape (N, 3)) was accepted (every frame status 3, NaN offsets); now
    InputError 'beam_xz: expected shape (2,), (N, 2)'. The simulated camera, like the real one, reads the beam
    centre as the axes report it; the (N, 3) world-point form is for camera_offsets_eq only."""
    from tfs_kin.motion.sensors import Camera, camera_stream

    n = 60
    exc = assert_typed_error(
        lambda: camera_stream(
            np.linspace(0, 1, n), np.tile([0.3, 0.0, 0.5], (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))
        )
    )
    assert "beam_xz" in str(exc)
    assert_typed_error(lambda: Camera().measure(0.0, [0.3, 0.0, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]))


# ---- motion: tfs_kin/motion/sensors.py LaserScanner.__init__ ------------------------------------------------
@pytest.mark.parametrize("kw", [{"min_points": 0}, {"min_points": 1}, {"min_points": 2, "method": "ellipse"},
                                {"min_points": 2.5}, {"min_points": True}])  # fmt: skip
def test_laser_scanner_min_points_too_few(kw):
    """LaserScanner(min_points=0) was accepted (a line fit from 0 points); now InputError (>= 2 for the line
    fit, >= 3 for the 3-parameter ellipse fit, an integer)."""
    from tfs_kin.motion.sensors import LaserScanner

    assert_typed_error(lambda: LaserScanner(**kw))
    assert LaserScanner(min_points=2).min_points == 2


# ---- ik: tfs_kin/ik/tracker.py PoseTracker.__init__ ---------------------------------------------------------
def test_pose_tracker_unknown_clearance_joint():
    """PoseTracker(pa10.model, clearance_joints=("j9",)) was accepted; now ModelError 'no joint j9'."""
    model = tk.load_pa10(0).model
    exc = assert_typed_error(lambda: tk.ik.PoseTracker(model, clearance_joints=("j9",)))
    assert isinstance(exc, ModelError) and "j9" in str(exc)
    tk.ik.PoseTracker(model, clearance_joints=("j4",))  # an existing joint is still fine


# ---- sweep: tfs_kin/studies/sweep.py check_config / cases ----------------------------------------------------
@pytest.mark.parametrize(
    "cfg",
    [
        {"activities": ["gait"], "subjects": [-66]},  # negative height
        {"activities": ["gait"], "subjects": [1676]},  # 66 in given in mm
        '{"activities": ["gait"], "subjects": [NaN]}',  # json.loads accepts NaN
        {"data": ["no/such/recording.bvh"]},  # missing recording
    ],
    ids=["height-negative", "height-mm", "height-nan", "missing-data"],
)
def test_sweep_config_checks_values(tmp_path, cfg):
    """sweep.cases(sweep.load_config(path)) used to return cases with height_in = -66 / 1676 / nan or a data path
    that does not exist, each failing only when a worker ran it (possibly on a cluster). Now InputError from
    check_config (heights within synthetic()'s range; data files must exist)."""
    from tfs_kin.studies import sweep

    path = tmp_path / "cfg.json"
    path.write_text(cfg if isinstance(cfg, str) else json.dumps(cfg))
    assert_typed_error(lambda: sweep.cases(sweep.load_config(path)))


# ---- dynamics: tfs_kin/dynamics/channels.py with_values ------------------------------------------------------
def test_with_values_unknown_field():
    """with_values(channel_parameters()["rx"], bogus=1.0) raised builtins.TypeError from the dataclass; now
    InputError naming the field and listing the valid ones."""
    import tfs_kin.dynamics as D

    exc = assert_typed_error(lambda: D.with_values(D.channel_parameters()["rx"], bogus=1.0))
    assert "bogus" in str(exc) and "mass_kg" in str(exc)
    assert_typed_error(lambda: D.with_values(D.channel_parameters()["rx"], saturation_v=5.0))


# ---- control: tfs_kin/control/decoupling.py check_well_posed / solve_inverted -------------------------------
@pytest.mark.parametrize(
    "case", ["well-posed-nan", "well-posed-1d", "well-posed-rect", "inverted-lo-above-hi", "inverted-shape"]
)
def test_decoupling_validation(case):
    """check_well_posed(full((2,2), nan)) and check_well_posed(zeros(3)) raised numpy.linalg.LinAlgError;
    solve_inverted(a, d_off, lo=+1, hi=-1) returned [-1, -1] (bounds reversed, silently). Now InputError."""
    import tfs_kin.control as C

    cases = {
        "well-posed-nan": lambda: C.check_well_posed(np.full((2, 2), NAN)),
        "well-posed-1d": lambda: C.check_well_posed(np.zeros(3)),
        "well-posed-rect": lambda: C.check_well_posed(np.zeros((2, 3))),
        "inverted-lo-above-hi": lambda: C.solve_inverted(np.zeros(2), np.zeros((2, 2)), np.ones(2), -np.ones(2)),
        "inverted-shape": lambda: C.solve_inverted(np.zeros(2), np.zeros((3, 3)), -1.0, 1.0),
    }
    assert isinstance(assert_typed_error(cases[case]), InputError)


def test_solve_inverted_still_solves_the_saturated_loop():
    """The checks leave the solution alone: u = clip(a + D_off u, lo, hi) holds at the returned u."""
    import tfs_kin.control as C

    d_off = np.array([[0.0, 0.4], [-0.3, 0.0]])
    a = np.array([3.0, -0.5])
    u = C.solve_inverted(a, d_off, -1.0, np.array([1.0, 2.0]))
    np.testing.assert_allclose(u, np.clip(a + d_off @ u, -1.0, [1.0, 2.0]), atol=1e-12)
    assert u[0] == 1.0


# ---- linear study: tfs_kin/studies/linear.py simulate -------------------------------------------------------
@pytest.mark.parametrize(
    "activity, speed", [("platform-walk", 1000.0), ("gait", 1000.0), ("gait", 0.0), ("gait", NAN), ("gait", 5.0)]
)
def test_linear_absurd_walking_speed(activity, speed):
    """simulate("platform-walk", speed_mps=1000.0) ran (saturated, finite): 1000 m/s (mm/s passed as m/s) was
    accepted. Now InputError for a walking speed outside a human range (0 < v <= 3 m/s) and for a speed given
    to an activity that does not use it."""
    import tfs_kin.studies.linear as L

    assert_typed_error(lambda: L.simulate(activity, speed_mps=speed))
