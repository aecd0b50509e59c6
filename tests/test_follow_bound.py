"""Feasibility bound (LP): zero for a motion the plant can follow exactly, grows when the drives get weaker."""

import dataclasses

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.plant import PlanarPlant, plant_channels
from tfs_kin.studies.follow_bound import feasibility_bound
from tfs_kin.studies.follow_control import StationGeometry
from tfs_kin.studies.follow_motion import SubjectMotion


def _walk(speed, t_end=3.0, dt=1e-3, surge_at=None):
    t = np.arange(0.0, t_end, dt)
    v = np.full_like(t, speed)
    if surge_at is not None:
        v[t >= surge_at] += 0.6  # a sudden 0.6 m/s surge
    x = np.concatenate([[0.0], np.cumsum(v[:-1]) * dt])
    chest = np.stack([x, np.zeros_like(t), np.full_like(t, 1.3)], axis=1)
    joint = np.stack([x - 0.05, np.full_like(t, 0.1), np.full_like(t, 0.5)], axis=1)
    torso = np.stack([x, np.zeros_like(t), np.zeros_like(t)], axis=1)
    return SubjectMotion(t, joint, torso, chest, "knee_left", "chest", t[::10], {"chest": chest[::10]})


@pytest.fixture(scope="module")
def setup():
    robot = tk.load_tfs("2miwd")
    return robot, StationGeometry(robot)


def test_bound_is_zero_for_a_followable_walk(setup):
    robot, geo = setup
    plant = PlanarPlant(robot, params="identified")
    b = feasibility_bound(_walk(0.4), plant, geo)  # 0.4 m/s: below the identified top speed (0.57 m/s)
    assert b["subject_error_max_mm"] < 1.0 and b["joint_error_max_mm"] < 1.0 and b["lateral_excess_mm"] < 1e-6


def test_bound_grows_when_the_drives_are_weaker(setup):
    robot, geo = setup
    mot = _walk(0.2, surge_at=1.0)
    strong = PlanarPlant(robot, params="identified")
    ch = plant_channels("identified")
    ch["platform"] = dataclasses.replace(ch["platform"], force_per_volt_n=0.5 * ch["platform"].force_per_volt_n)
    weak = PlanarPlant(robot, params=ch)
    bs, bw = feasibility_bound(mot, strong, geo), feasibility_bound(mot, weak, geo)
    assert bs["subject_error_max_mm"] > 1.0  # the surge is beyond what the platform can do instantly
    assert bw["subject_error_max_mm"] > bs["subject_error_max_mm"]
    # the axes absorb part of the platform's lag: the joint bound is below the subject bound
    assert bs["joint_error_x_max_mm"] <= bs["subject_error_max_mm"] + 1e-6


def _turn(rate_rps, t_end=3.0, dt=1e-3):
    """A subject standing still and turning on the spot at ``rate_rps`` from t = 1 s (heading only)."""
    mot = _walk(0.0, t_end, dt)
    yaw = np.clip(mot.t - 1.0, 0.0, None) * rate_rps
    mot.torso[:, 2] = yaw
    return mot


def test_heading_bound_is_zero_without_a_turn_and_grows_with_the_turn_rate(setup):
    robot, geo = setup
    plant = PlanarPlant(robot, params="walk-calibrated")
    still = feasibility_bound(_walk(0.4), plant, geo)["heading_error_max_deg"]
    slow = feasibility_bound(_turn(0.2), plant, geo)["heading_error_max_deg"]
    fast = feasibility_bound(_turn(3.0), plant, geo)["heading_error_max_deg"]
    assert still < 0.01
    assert 0.0 <= slow < fast
    # a 3 rad/s spin needs far more yaw torque than two centreline drives give: tens of degrees behind
    assert fast > 10.0


def _envelope_walk(speed, duration_s):
    """The envelope's straight synthetic walk (8 s, 66 in, seed 0) cut to its first ``duration_s``."""
    from tfs_kin.studies.envelope import WalkCase
    from tfs_kin.studies.follow_motion import subject_motion

    case = WalkCase(variant="2miwd", speed_mps=speed, path="straight", duration_s=8.0)
    rec = tk.motion.synthetic("curvilinear-walk", height_in=66.0, seed=0, **case.walk_options())
    cfg = case.follow_config()
    return subject_motion(rec, cfg.joint, cfg.side, cfg.dt, duration_s), cfg


def test_straight_walk_joint_bound_follows_the_walking_speed(setup):
    """The envelope's straight-walk joint bound during gait initiation (first 3 s) is ~0 at 1.2 and 1.3 m/s,
    and both solvers agree. The first version of the synthetic start (1.2 s ramp) gave 13.0 mm at 1.2 m/s and
    0 at 1.3: its first swing of the tracked knee was faster in the slower walk (3.70 vs 3.14 m/s) because
    the start leg stayed planted through the speed ramp. With the start calibrated to the recorded walks and
    the cadence leading the speed (tfs_kin.motion.synthetic) the peak knee speed grows with the walking
    speed, as it should."""
    robot, geo = setup
    out = {}
    for speed in (1.2, 1.3):
        mot, cfg = _envelope_walk(speed, 3.0)
        plant = PlanarPlant(robot, dt=cfg.dt, params=cfg.params)
        b_piqp = feasibility_bound(mot, plant, geo, solver="piqp")["joint_error_x_max_mm"]
        b_highs = feasibility_bound(mot, plant, geo, solver="highs")["joint_error_x_max_mm"]
        assert b_piqp == pytest.approx(b_highs, abs=1e-3)  # no solver-tolerance artefact
        out[speed] = (b_piqp, float(np.gradient(mot.joint[:, 0], mot.t).max()))
    (b12, v12), (b13, v13) = out[1.2], out[1.3]
    assert b12 < 0.5 and b13 < 0.5
    assert v13 > v12 + 0.1  # the faster walk swings the knee faster (2.58 vs 2.29 m/s measured)
