"""The compiled follow loop (follow_kernel, plant kernels, compiled estimator) reproduces the Python loop.

The reference figures below were recorded from the tick-by-tick Python implementation of ``run_follow`` (commit
9c0bec0, before the loop was compiled) on an analytic curving walk written out here (so that changes of the
motion generators do not move them), defaults otherwise (walk-calibrated, 2 MIWDs, knee left, seed 0, no
bound). The compiled loop must give them to round-off.
"""

import math

import numpy as np
import pytest

from tfs_kin.motion import Recording
from tfs_kin.studies.follow import FollowConfig, run_follow

REFERENCE = {
    "station": {
        "joint_error_max_mm": 56.086551614384014, "joint_error_rms_mm": 32.523328753243064,
        "joint_error_z_max_mm": 22.36488764618172, "subject_error_max_mm": 80.92088115649315,
        "heading_error_max_deg": 2.018130222356559, "alignment_dev_max_mm": 0.17019428460592068,
        "constraint_violations": 0, "camera_coasting_s": 0.049, "fov_lost_s": 0.681,
        "steering_impulse_limited_ticks": 722, "steering_impulse_held_ticks": 0,
        "slip_residual_max_mps": 0.007939970250496736, "platform_speed_max_mps": 1.2601441706390504,
        "predicting_camera": 0.019662921348314606, "predicting_laser": 0.021669341894060994,
    },
    "pd": {
        "joint_error_max_mm": 584.1369803331071, "joint_error_rms_mm": 390.95775441922797,
        "joint_error_z_max_mm": 39.89340218808152, "subject_error_max_mm": 568.7353428498363,
        "heading_error_max_deg": 14.57518067893948, "alignment_dev_max_mm": 0.17095609046810512,
        "constraint_violations": 0, "camera_coasting_s": 0.049, "fov_lost_s": 2.427,
        "steering_impulse_limited_ticks": 907, "steering_impulse_held_ticks": 0,
        "slip_residual_max_mps": 0.010018016804694092, "platform_speed_max_mps": 1.6164420009393707,
        "predicting_camera": 0.019662921348314606, "predicting_laser": 0.021669341894060994,
    },
    "preview": {
        "joint_error_max_mm": 6.3819101924409765, "joint_error_rms_mm": 3.577016294735106,
        "joint_error_z_max_mm": 2.5282036176145217, "subject_error_max_mm": 27.105012157925046,
        "heading_error_max_deg": 1.4579498342945225, "alignment_dev_max_mm": 0.12749567784714477,
        "constraint_violations": 0, "camera_coasting_s": 0.049, "fov_lost_s": 0.0,
        "steering_impulse_limited_ticks": 81, "steering_impulse_held_ticks": 0,
        "slip_residual_max_mps": 0.006227238920691073, "platform_speed_max_mps": 1.1194730404200848,
        "predicting_camera": 0.019662921348314606, "predicting_laser": 0.021669341894060994,
    },
    "station-4miwd": {
        "joint_error_max_mm": 836.7470662403857, "joint_error_rms_mm": 296.0351954543406,
        "joint_error_z_max_mm": 22.36488764618172, "subject_error_max_mm": 855.747222078423,
        "heading_error_max_deg": 3.219550219302329, "alignment_dev_max_mm": 0.16018787759505826,
        "constraint_violations": 0, "camera_coasting_s": 0.049, "fov_lost_s": 1.695,
        "steering_impulse_limited_ticks": 76, "steering_impulse_held_ticks": 0,
        "slip_residual_max_mps": 0.0528131911321242, "platform_speed_max_mps": 0.8409341754386908,
        "predicting_camera": 0.019662921348314606, "predicting_laser": 0.021669341894060994,
    },
}
CONFIGS = {"station": {"controller": "station"}, "pd": {"controller": "pd"},
           "preview": {"controller": "preview", "preview_reaction": False},
           "station-4miwd": {"controller": "station", "variant": "4miwd", "params": "identified"}}


def analytic_walk(duration_s=2.5, fps=120.0):
    """A curving walk at 1 m/s, written out analytically (independent of the motion module's generators)."""
    t = np.arange(0.0, duration_s, 1.0 / fps)
    s = 1.0 * t - 0.25 * (1 - np.exp(-t / 0.5)) * 0.5  # smooth start
    yaw = 0.3 * np.sin(0.8 * t)  # gentle S-curve heading
    # integrate the path from the heading
    ds = np.gradient(s, t)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] * np.cos(yaw[1:]) + ds[:-1] * np.cos(yaw[:-1])) * np.diff(t))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] * np.sin(yaw[1:]) + ds[:-1] * np.sin(yaw[:-1])) * np.diff(t))])
    fwd = np.stack([np.cos(yaw), np.sin(yaw), 0 * t], axis=1)
    left = np.stack([-np.sin(yaw), np.cos(yaw), 0 * t], axis=1)
    pel = np.stack([x, y, 0.95 + 0.02 * np.sin(2 * np.pi * 1.8 * t)], axis=1)
    ph = 2 * np.pi * 0.9 * t
    joints = {"pelvis": pel, "chest": pel + [0, 0, 0.45], "hip_left": pel + 0.09 * left, "hip_right": pel - 0.09 * left,
              "shoulder_left": pel + 0.18 * left + [0, 0, 0.5], "shoulder_right": pel - 0.18 * left + [0, 0, 0.5]}
    for side, sg, off in (("left", 1.0, 0.0), ("right", -1.0, np.pi)):
        swing = 0.25 * np.sin(ph + off)
        lift = 0.04 * np.maximum(0.0, np.sin(ph + off + 0.5))
        hip = pel + sg * 0.09 * left
        joints[f"knee_{side}"] = hip + swing[:, None] * fwd + np.stack([0 * t, 0 * t, -0.47 + lift], 1)
        joints[f"ankle_{side}"] = hip + 1.6 * swing[:, None] * fwd + np.stack([0 * t, 0 * t, -0.87 + 2 * lift], 1)
    return Recording(t, joints, name="analytic-walk")


@pytest.fixture(scope="module")
def walk():
    return analytic_walk()


@pytest.mark.parametrize("case", list(REFERENCE))
def test_compiled_loop_reproduces_the_python_loop(case, walk):
    cfg = {k: v for k, v in CONFIGS[case].items() if k in FollowConfig.__dataclass_fields__}
    # the figures were recorded with the first version's steering: the ICR inverse once per controller period
    # ("icr-period") on the rate-only steering servo (inf), and the preview plan facing along the course
    cfg = {"steering": "icr-period", "preview_heading": "course", **cfg}
    m = run_follow(FollowConfig(bound=False, plant_steer_accel_rps2=math.inf, **cfg), recording=walk).result.metrics
    pf = m["predicting_fraction"]
    got = dict(m, predicting_camera=pf["camera"], predicting_laser=pf["laser"])
    for key, want in REFERENCE[case].items():
        assert got[key] == pytest.approx(want, rel=1e-7, abs=1e-9), key
    assert m["loop_realtime_factor"] > 0.0


def test_a_supervisor_trip_between_controller_ticks_acts_on_its_own_tick(walk):
    """The supervisor's verdict is checked after each compiled period and the period re-run up to a change:
    a trip at 0.5037 s (inside a 10 ms period) cuts the drives from tick 504 on, and every tick before it is
    bit-identical to the run without the fault."""
    cfg = FollowConfig(controller="station", duration_s=0.8, bound=False)
    free = run_follow(cfg, recording=walk)
    hit = run_follow(cfg, recording=walk, inject=["estop@0.5037"])
    k = 504
    assert hit.series["drives_enabled"][:k].all() and not hit.series["drives_enabled"][k:].any()
    assert np.all(hit.series["u_drive"][k:] == 0.0) and np.all(hit.series["u_axes"][k:] == 0.0)
    assert not hit.series["xray_on"][k:].any() and hit.series["xray_on"][:k].all()
    for key in ("pose", "axes", "nu", "u_drive", "u_axes", "steer"):
        assert np.array_equal(hit.series[key][:k], free.series[key][:k]), key
    assert not np.array_equal(hit.series["u_drive"][k], free.series["u_drive"][k])
    assert hit.result.events[0]["drives_disabled_at"] == pytest.approx(k * 1e-3)


def test_follow_sensors_measure_the_motion_modules_equations():
    """The loop's camera and laser (noise off) return exactly the quantities of tfs_kin.motion.sensors' eqs 2-6:
    the world points they rebuild, seen through those equations, give the same image offsets, standoff and
    torso angle as the true joint and chest do."""
    from tfs_kin.motion.sensors import camera_offsets_eq, heading_eq, standoff_eq
    from tfs_kin.studies.follow_sensors import SensorConfig, SensorStreams

    cfg = SensorConfig(camera_noise_m=1e-12, camera_dropout=0.0, occlusions_per_s=0.0, laser_noise_m=1e-12,
                       laser_heading_noise_rad=1e-12, laser_spike_prob=0.0)
    st = SensorStreams(cfg, 1.0, seed=3)
    st.cam_noise[:] = 0.0
    st.las_noise[:] = 0.0
    rng = np.random.default_rng(5)
    laser_base = np.array([-0.4, 0.05])
    for k in range(20):
        pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3))
        c, s = np.cos(pose[2]), np.sin(pose[2])
        joint = rng.uniform(-3, 3, 3)
        beam = np.array([*rng.uniform(-3, 3, 2), rng.uniform(0.1, 1.2)])
        _, z = st.camera(k, joint, pose, beam)
        assert np.allclose(camera_offsets_eq(z, pose, beam), camera_offsets_eq(joint, pose, beam), atol=1e-12)
        chest, yaw = rng.uniform(-3, 3, 2), rng.uniform(-3, 3)
        lw = (pose[0] + c * laser_base[0] - s * laser_base[1], pose[1] + s * laser_base[0] + c * laser_base[1])
        _, m = st.laser(k, chest, yaw, pose, lw)
        kw = dict(laser_xy=laser_base, d_laser_p_m=0.0)
        assert np.allclose(standoff_eq(m[:2], pose, **kw), standoff_eq(chest, pose, **kw), atol=1e-12)
        assert np.allclose(np.cos(heading_eq(m[2], pose) - heading_eq(yaw, pose)), 1.0, atol=1e-12)
        assert np.allclose(m[:2], chest, atol=1e-12)
