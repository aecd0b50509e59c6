"""Preview controller: the feasibility-bound LP as the planner, tracked in the same closed loop."""

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.params import LIMITS
from tfs_kin.plant import PlanarPlant
from tfs_kin.studies.follow import FollowConfig, load_motion, run_follow
from tfs_kin.studies.follow_bound import feasibility_bound
from tfs_kin.studies.follow_control import StationGeometry
from tfs_kin.studies.follow_motion import subject_motion
from tfs_kin.studies.follow_preview import PLAN_SPEED_SHARE, PreviewController, preview_plan

CMU_WALK = "cmu-mocap-retargeted-snu-gengine/16_15_walk.bvh"


@pytest.fixture(scope="module")
def setup():
    cfg = FollowConfig(activity="step-up", duration_s=2.0)
    mot = subject_motion(load_motion(cfg), cfg.joint, cfg.side, cfg.dt, cfg.duration_s)
    robot = tk.load_tfs("2miwd")
    return mot, PlanarPlant(robot, dt=cfg.dt), StationGeometry(robot)


def test_plan_respects_travel_speed_and_is_not_better_than_the_bound(setup):
    mot, plant, geo = setup
    margin = 0.011
    pl = preview_plan(mot, plant, geo, margin_m=margin)
    assert np.all(pl["a"] >= geo.axis_lo[1] + margin - 1e-7) and np.all(pl["a"] <= geo.axis_hi[1] - margin + 1e-7)
    assert np.all(pl["z"] >= geo.axis_lo[3] + margin - 1e-7) and np.all(pl["z"] <= geo.axis_hi[3] - margin + 1e-7)
    assert np.hypot(pl["vx"], pl["vy"]).max() <= 1.09 * PLAN_SPEED_SHARE * LIMITS.platform_speed_mps
    b = feasibility_bound(mot, plant, geo)
    # the bound is the optimum with all the force and travel; the plan keeps headroom, so it cannot beat it
    assert pl["joint_x_mm"] >= b["joint_error_x_max_mm"] - 1e-3
    assert pl["joint_z_mm"] >= b["joint_error_z_max_mm"] - 1e-3


def test_reference_tables_are_consistent(setup):
    mot, plant, geo = setup
    c = PreviewController(mot, plant, geo)
    dt = float(mot.t[1] - mot.t[0])
    assert c.P.shape == (mot.t.size, 7)
    np.testing.assert_array_equal(c.P[:, 3], c.P[:, 4])  # one reference per axis pair
    np.testing.assert_array_equal(c.P[:, 5], c.P[:, 6])
    # velocity is the derivative of the position (central differences, C2 splines)
    dp = (c.P[2:] - c.P[:-2]) / (2 * dt)
    assert np.abs(dp - c.V[1:-1]).max() < 1e-3


def test_preview_beats_the_causal_loop_on_a_recorded_walk(shared_motion):
    kw = dict(data=str(shared_motion / CMU_WALK), duration_s=2.5, bound=False)
    pre = run_follow(FollowConfig(controller="preview", **kw))
    sta = run_follow(FollowConfig(controller="station", **kw))
    mp, ms = pre.result.metrics, sta.result.metrics
    assert pre.result.inputs["controller_used"] == "preview"
    assert mp["joint_error_max_mm"] < ms["joint_error_max_mm"]
    assert mp["alignment_dev_max_mm"] <= 0.5 and pre.result.events == []
    assert np.all(np.abs(pre.series["u_drive"]) <= 10.0 + 1e-9)


def test_the_plan_with_the_axes_reaction_is_what_the_plant_does():
    """The plant's platform feels the horizontal axes' reaction (mass-matrix coupling m_c a''); a plan that
    ignores it (``preview_reaction=False``) asked the saturated drives for accelerations the axes' swing then
    cancelled (a brisk start: the synthetic gait with a 1.2 s speed ramp, peak 2 m/s^2, 71 mm at 1.8 s). With it,
    the loop tracks its plan to a few mm and the plan is not better than the bound."""
    kw = dict(activity="gait", duration_s=2.5)
    rec = tk.motion.synthetic("gait", ramp_s=1.2)
    new = run_follow(FollowConfig(**kw), recording=rec).result.metrics
    old = run_follow(FollowConfig(preview_reaction=False, bound=False, **kw), recording=rec).result.metrics
    assert new["joint_error_max_mm"] < 0.25 * old["joint_error_max_mm"]
    assert new["preview_planned_joint_x_max_mm"] >= new["bound_joint_error_x_max_mm"] - 1e-3
    assert new["time_saturated_s"]["platform"] < 0.5 * old["time_saturated_s"]["platform"]
    assert new["constraint_violations"] == 0 and new["alignment_dev_max_mm"] <= 0.5
    # on the default gait (the acceptance motion, whole 10 s) the loop tracks its plan within the 5 mm goal;
    # on the brisk start above it is 5.4 mm (measured), the axes' servo lag at the start's knee accelerations
    m = run_follow(FollowConfig(activity="gait")).result.metrics
    assert m["joint_error_x_max_mm"] <= m["preview_planned_joint_x_max_mm"] + 5.0
    assert m["preview_planned_joint_x_max_mm"] >= m["bound_joint_error_x_max_mm"] - 1e-3
    assert m["constraint_violations"] == 0 and m["alignment_dev_max_mm"] <= 0.5


def test_speed_limited_bound_is_not_below_the_free_one(setup):
    mot, plant, geo = setup
    b = feasibility_bound(mot, plant, geo)
    assert b["joint_error_x_speed_limited_max_mm"] >= b["joint_error_x_max_mm"] - 1e-6
    assert b["subject_error_speed_limited_max_mm"] >= b["subject_error_max_mm"] - 1e-6


def test_plan_keeps_up_with_a_walker_faster_than_its_speed_share():
    """The speed share is a preference, not a cap: a 1.4 m/s walker (faster than 0.9 x 1.5 m/s) is followed
    with the reserve (up to the full limit's octagon) -- with the share as a hard cap the plan's joint error
    was 37.6 mm (envelope, straight walk at 1.4 m/s, 8 s; the bound is 0.1 mm)."""
    from tfs_kin.studies.envelope import WalkCase
    from tfs_kin.studies.follow_bound import _inside_octagon

    case = WalkCase(variant="2miwd", speed_mps=1.4, path="straight", duration_s=8.0)
    rec = tk.motion.synthetic("curvilinear-walk", height_in=66.0, seed=0, **case.walk_options())
    cfg = case.follow_config()
    mot = subject_motion(rec, cfg.joint, cfg.side, cfg.dt, cfg.duration_s)
    robot = tk.load_tfs("2miwd")
    plant, geo = PlanarPlant(robot, dt=cfg.dt, params=cfg.params), StationGeometry(robot)
    pl = preview_plan(mot, plant, geo, margin_m=0.011)
    speed = np.hypot(pl["vx"], pl["vy"])
    assert speed.max() > PLAN_SPEED_SHARE * LIMITS.platform_speed_mps  # the reserve is used ...
    assert _inside_octagon(pl["vx"], pl["vy"], LIMITS.platform_speed_mps, tol=1e-6)  # ... within the limit
    assert pl["joint_x_mm"] <= 5.0
    # the reserve is used only where needed: during the stand and the start ramp the share holds
    assert speed[pl["t"] < 1.0].max() <= PLAN_SPEED_SHARE * LIMITS.platform_speed_mps + 1e-6
