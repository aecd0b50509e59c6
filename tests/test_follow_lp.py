"""The plan's and the bound's LPs: the interior-point solver (PIQP, the default) reaches HiGHS' optimum, the
HiGHS fallback works, and the two-error (Pareto) bound is consistent with the single-error bounds."""

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.plant import PlanarPlant
from tfs_kin.studies import follow_bound as fb
from tfs_kin.studies.follow import FollowConfig, load_motion
from tfs_kin.studies.follow_control import StationGeometry
from tfs_kin.studies.follow_motion import subject_motion
from tfs_kin.studies.follow_preview import preview_plan

CMU_TURN = "cmu-mocap-retargeted-snu-gengine/16_17_walk, 90-degree left turn.bvh"
FIGURES = ("joint_error_x_max_mm", "joint_error_z_max_mm", "subject_error_max_mm", "heading_error_max_deg",
           "joint_error_x_speed_limited_max_mm", "subject_error_speed_limited_max_mm",
           "subject_error_at_joint_goal_max_mm", "joint_error_x_at_subject_goal_max_mm")


def _setup(cfg):
    mot = subject_motion(load_motion(cfg), cfg.joint, cfg.side, cfg.dt, cfg.duration_s)
    robot = tk.load_tfs("2miwd")
    return mot, PlanarPlant(robot, dt=cfg.dt, params=cfg.params), StationGeometry(robot)


@pytest.fixture(scope="module")
def gait():
    return _setup(FollowConfig(activity="gait", duration_s=3.0))


@pytest.fixture(scope="module")
def turn(shared_motion):
    return _setup(FollowConfig(data=str(shared_motion / CMU_TURN), duration_s=3.0))


@pytest.mark.parametrize("case", ["gait", "turn"])
def test_interior_point_reaches_the_simplex_optimum(case, request):
    """Same LPs, two solvers: every bound figure within 0.01 mm (0.01 degree), the plan's planned worst errors
    within 0.01 mm and its trajectories within 1 mm / 5 mm/s (an interior point may sit elsewhere on a flat
    optimal face than the simplex vertex; the mean terms of the objective make that face small)."""
    mot, plant, geo = request.getfixturevalue(case)
    bp = fb.feasibility_bound(mot, plant, geo, solver="piqp")
    bh = fb.feasibility_bound(mot, plant, geo, solver="highs")
    for key in FIGURES:
        if bh[key] is None:
            assert bp[key] is None, key
        else:
            assert bp[key] == pytest.approx(bh[key], abs=1e-2), key
    assert bp["goals_jointly_feasible"] == bh["goals_jointly_feasible"]
    pp = preview_plan(mot, plant, geo, margin_m=0.011, solver="piqp")
    ph = preview_plan(mot, plant, geo, margin_m=0.011, solver="highs")
    for key in ("joint_x_mm", "joint_z_mm", "standoff_mm"):
        assert pp[key] == pytest.approx(ph[key], abs=1e-2), key
    for key in ("x", "y", "a", "z"):
        assert np.abs(pp[key] - ph[key]).max() < 1e-3, key
    for key in ("vx", "vy", "va", "vz"):
        assert np.abs(pp[key] - ph[key]).max() < 5e-3, key


def test_highs_fallback_when_the_interior_point_solver_gives_up(gait, monkeypatch):
    mot, plant, geo = gait
    want = fb.feasibility_bound(mot, plant, geo, solver="highs")
    monkeypatch.setattr(fb, "_piqp_lp", lambda *a: None)  # PIQP missing or not converged
    got = fb.feasibility_bound(mot, plant, geo)
    for key in FIGURES:
        assert got[key] == want[key], key


def test_infeasible_lp_is_a_typed_error():
    lp = fb._LP()
    x = lp.var(1, 0.0, 1.0)
    lp.add_ub(x[:, None], -np.ones((1, 1)), np.array([-2.0]))  # x >= 2 with x <= 1
    with pytest.raises(tk.errors.InfeasibleError, match="toy"):
        lp.minimize(np.ones(1), "toy")


def test_pareto_bound_is_consistent_with_the_single_error_bounds(gait):
    """Capping one error can only raise the least value of the other; a looser cap never raises it."""
    mot, plant, geo = gait
    caps = (1.0, 2.0, 5.0, 20.0, 100.0)
    b = fb.feasibility_bound(mot, plant, geo, trade_off_joint_caps_mm=caps)
    assert b["joint_goal_mm"] == fb.JOINT_GOAL_MM and b["subject_goal_mm"] == fb.SUBJECT_GOAL_MM
    s_at_j, j_at_s = b["subject_error_at_joint_goal_max_mm"], b["joint_error_x_at_subject_goal_max_mm"]
    assert s_at_j >= b["subject_error_max_mm"] - 1e-3
    assert j_at_s >= b["joint_error_x_max_mm"] - 1e-3
    front = [b["trade_off_subject_max_mm"][f"{c:g}"] for c in caps]
    assert all(v is not None for v in front)
    assert all(lo >= hi - 1e-3 for lo, hi in zip(front, front[1:], strict=False))
    assert front[2] == pytest.approx(s_at_j, abs=1e-6)
    assert front[-1] >= b["subject_error_max_mm"] - 1e-3
    assert b["goals_jointly_feasible"] == (s_at_j <= fb.SUBJECT_GOAL_MM and b["joint_error_z_max_mm"] <= 5.0)


def test_pareto_point_is_none_where_the_cap_alone_is_out_of_reach(turn):
    """The CMU 90 degree turn's joint bound (~23 mm) is above the 5 mm goal: no subject error can go with it."""
    mot, plant, geo = turn
    b = fb.feasibility_bound(mot, plant, geo, trade_off_joint_caps_mm=(5.0, 50.0))
    assert b["joint_error_x_max_mm"] > fb.JOINT_GOAL_MM
    assert b["subject_error_at_joint_goal_max_mm"] is None and not b["goals_jointly_feasible"]
    assert b["trade_off_subject_max_mm"]["5"] is None
    assert b["trade_off_subject_max_mm"]["50"] >= b["subject_error_max_mm"] - 1e-3


def test_capped_plan_keeps_its_cap_and_is_not_better_than_the_pareto_bound(gait):
    """The plan with the joint cap keeps it, and, with less force than the bound, cannot beat the bound's least
    subject error at the same cap."""
    mot, plant, geo = gait
    cap = 5e-3
    pl = preview_plan(mot, plant, geo, margin_m=0.011, joint_cap_m=cap)
    assert pl["joint_x_mm"] <= cap * 1e3 + 1e-4
    b = fb.feasibility_bound(mot, plant, geo)
    assert pl["standoff_mm"] >= b["subject_error_at_joint_goal_max_mm"] - 1e-2


def test_run_reports_the_lp_walls_and_the_two_error_bound():
    from tfs_kin.cli.follow import summary_table
    from tfs_kin.studies.follow import run_follow

    run = run_follow(FollowConfig(activity="gait", duration_s=1.5))
    inp, m = run.result.inputs, run.result.metrics
    assert inp["plan_wall_s"] > 0.0 and inp["bound_wall_s"] > 0.0
    assert inp["plan_wall_s"] + inp["bound_wall_s"] + inp["loop_wall_s"] <= run.result.wall_s
    assert m["bound_joint_goal_mm"] == fb.JOINT_GOAL_MM and isinstance(m["bound_goals_jointly_feasible"], bool)
    assert m["bound_subject_error_at_joint_goal_max_mm"] >= m["bound_subject_error_max_mm"] - 1e-3
    assert "both at once" in summary_table(run.result)
    off = run_follow(FollowConfig(activity="gait", duration_s=1.0, bound=False, controller="station"))
    assert off.result.inputs["plan_wall_s"] == 0.0 and off.result.inputs["bound_wall_s"] == 0.0


def test_speed_limit_shortcut_equals_the_limited_lp(gait, monkeypatch):
    """Where the free optimum keeps to the speed limit, the bound reuses it for the speed-limited figures: the
    same as solving the limited LPs."""
    mot, plant, geo = gait
    short = fb.feasibility_bound(mot, plant, geo)
    inside = fb._inside_octagon
    monkeypatch.setattr(fb, "_inside_octagon", lambda *a, **k: False)
    full = fb.feasibility_bound(mot, plant, geo)
    for key in ("joint_error_x_speed_limited_max_mm", "subject_error_speed_limited_max_mm"):
        assert short[key] == pytest.approx(full[key], abs=1e-2), key
    rng = np.random.default_rng(0)
    v = rng.uniform(-1.0, 1.0, (2, 1000))
    assert inside(v[0], v[1], 1.5) and not inside(v[0] + 1.1, v[1] + 1.1, 1.5)


def test_a_stalled_simplex_is_retried_with_the_interior_point_method(monkeypatch):
    """HiGHS' dual simplex gets a time limit; a solve that hits it (status 1) is repeated with highs-ipm."""
    import scipy.optimize

    from tfs_kin.studies import follow_bound

    calls = []
    real = scipy.optimize.linprog

    def stalling(*args, method="highs", options=None, **kw):
        calls.append((method, dict(options or {})))
        if method == "highs":

            class Stalled:
                status, message = 1, "time limit reached"

            return Stalled()
        return real(*args, method=method, options=options, **kw)

    monkeypatch.setattr(follow_bound, "linprog", stalling)
    lp = follow_bound._LP(solver="highs")
    x_idx = lp.var(2, lo=0.0, hi=5.0)
    lp.add_ub(x_idx[None, :], [[-1.0, -1.0]], [-1.0])  # x0 + x1 >= 1
    x = lp.minimize(np.array([1.0, 2.0]))
    assert [m for m, _ in calls] == ["highs", "highs-ipm"]
    assert calls[0][1]["time_limit"] == follow_bound.HIGHS_TIME_LIMIT_S
    assert lp.solved_by == "highs-ipm" and x == pytest.approx([1.0, 0.0], abs=1e-7)


def test_heading_plan_keeps_the_yaw_limits_and_its_bound_is_its_own_worst_error():
    """The heading plan (and bound) within LIMITS.platform_yaw_rate_rps / _accel_rps2: a torso turning at
    1.5x the yaw-rate limit for 1.5 s (plus a 1 Hz sway) cannot be followed exactly; a slow one can."""
    from tfs_kin.params import LIMITS
    from tfs_kin.studies.follow_bound import HEADING_TOL_RAD, course_heading, heading_plan

    t = np.arange(0.0, 6.0, 1e-3)
    rate = 1.5 * LIMITS.platform_yaw_rate_rps
    turn = rate * np.clip(t - 2.0, 0.0, 1.5)
    yaw = turn + np.radians(3.0) * np.sin(2 * np.pi * t)
    plan, best = heading_plan(t, yaw)
    w = np.gradient(plan, t)
    acc = np.diff(w) / 1e-3
    assert np.abs(w).max() <= LIMITS.platform_yaw_rate_rps * (1 + 1e-3) + 1e-3
    assert np.abs(acc[5:-5]).max() <= LIMITS.platform_yaw_accel_rps2 * (1 + 1e-2) + 0.05  # finite differences
    worst = np.abs(plan - yaw).max()
    assert best > np.radians(5.0)  # 0.5 rad/s too fast for 1.5 s: the limits must show
    assert best <= worst + 1e-6 and worst <= max(best, HEADING_TOL_RAD) + 1e-3
    # a slow turn: the plan is the course, the bound that of the sway alone
    slow = 0.2 * np.clip(t - 2.0, 0.0, 1.5) + np.radians(3.0) * np.sin(2 * np.pi * t)
    plan2, best2 = heading_plan(t, slow)
    assert best2 < np.radians(3.0)
    course = course_heading(t, slow)
    assert np.abs(plan2 - course)[200:-200].max() < np.radians(0.5)
