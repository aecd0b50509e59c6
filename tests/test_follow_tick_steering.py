"""Per-tick ICR steering of the follow loop (steering="icr" on the preview plan): branch continuity, the hold
and pre-set at a standstill, and the steering servos' rate and acceleration limits on every tick of a run."""

import math

import numpy as np
import pytest

from tfs_kin.params import LIMITS
from tfs_kin.studies import follow_kernel as FK
from tfs_kin.studies.follow import ACTIVITIES, STEER_HOLD_SPEED_MPS, FollowConfig, _presteer_table, run_follow
from tfs_kin.wheels import IcrSolver

WHEELS = np.array([[0.35, 0.0], [-0.35, 0.0]])


def _lp():
    lp = np.zeros(FK.N_LP)
    lp[FK.LP_HOLD_SPEED] = STEER_HOLD_SPEED_MPS
    return lp


def test_each_wheel_stays_on_the_branch_nearer_its_last_command():
    cmd = np.empty(2)
    presteer = np.full((1, 2), np.nan)
    # driving straight backwards: the ICR heading is pi, the branch nearer 0 is 0 (drive reversed)
    held = FK.tick_steering(np.array([-0.5, 0.0, 0.0]), 0, presteer, np.zeros(2), np.zeros(2), _lp(), WHEELS, cmd,
                            False)
    assert not held and np.allclose(cmd, 0.0)
    # a wheel wound past a full turn keeps its winding (the command is continuous, not wrapped)
    last = np.array([2 * math.pi + 0.1, 2 * math.pi + 0.1])
    FK.tick_steering(np.array([0.5, 0.1, 0.0]), 0, presteer, last, last, _lp(), WHEELS, cmd, False)
    assert np.allclose(cmd, 2 * math.pi + math.atan2(0.1, 0.5))


def test_a_goal_that_swept_round_is_reached_by_reversing_the_drive():
    """The branch of the last goal unless the other one is nearer the wheel by more than 2 FLIP_HYST_RAD."""
    cmd = np.empty(2)
    presteer = np.full((1, 2), np.nan)
    last = np.array([1.6, 1.6])  # the goal swept round while the wheels lag at 0
    wheel = np.zeros(2)
    tw = 0.5 * np.array([math.cos(2.0), math.sin(2.0), 0.0])  # heading 2.0 rad: 115 degrees from the wheels
    FK.tick_steering(tw, 0, presteer, wheel, last, _lp(), WHEELS, cmd, False)
    assert np.allclose(cmd, 2.0 - math.pi)  # 65 degrees the other way, drive reversed
    near = np.array([1.2, 1.2])  # 2.0 rad is 46 degrees from these wheels: the goal's own branch
    FK.tick_steering(tw, 0, presteer, near, last, _lp(), WHEELS, cmd, False)
    assert np.allclose(cmd, 2.0)


def test_below_the_hold_speed_the_wheels_keep_or_preset_their_headings():
    cmd = np.empty(2)
    last = np.array([0.2, -0.3])
    sway = np.array([0.0, 0.5 * STEER_HOLD_SPEED_MPS, 0.0])  # sideways, slower than the hold speed
    none = np.full((1, 2), np.nan)
    assert FK.tick_steering(sway, 0, none, last, last, _lp(), WHEELS, cmd, False)
    assert np.array_equal(cmd, last)
    preset = np.array([[0.05, 0.05]])
    assert FK.tick_steering(sway, 0, preset, last, last, _lp(), WHEELS, cmd, False)
    assert np.allclose(cmd, [0.05, 0.05])
    # hysteresis: a held steering is released only above twice the hold speed
    slow = np.array([1.5 * STEER_HOLD_SPEED_MPS, 0.0, 0.0])
    assert FK.tick_steering(slow, 0, none, last, last, _lp(), WHEELS, cmd, True)
    assert not FK.tick_steering(slow, 0, none, last, last, _lp(), WHEELS, cmd, False)


def test_preset_headings_are_those_of_the_plans_next_motion():
    K = 400
    P = np.zeros((K, 7))
    V = np.zeros((K, 7))
    V[300:, 0] = -0.4  # the plan stands still, then moves along -x (world); the platform's yaw is 0
    table = _presteer_table(P, V, IcrSolver(WHEELS), STEER_HOLD_SPEED_MPS, horizon=200)
    assert np.isnan(table[:100]).all()  # more than 200 ticks before the motion: hold
    assert np.allclose(np.abs(table[100:]), math.pi)  # the ICR heading of a -x twist


@pytest.fixture(scope="module")
def gait():
    return run_follow(FollowConfig(activity="gait", bound=False))


def test_a_standing_subject_does_not_spin_the_wheels(gait):
    s = gait.series
    speed = np.hypot(s["nu"][:, 0], s["nu"][:, 1])
    k_move = int(np.argmax(speed > 0.1))  # the walk's start
    assert k_move > 500
    excursion = np.ptp(np.unwrap(s["steer"][:k_move], axis=0), axis=0)
    # the first version turned them by up to 240 degrees while the subject stood (the sway's ICR direction)
    assert np.degrees(excursion).max() < 20.0
    assert gait.result.metrics["joint_error_max_mm"] <= 5.0


@pytest.mark.parametrize("activity", ACTIVITIES)
def test_steering_keeps_its_rate_and_acceleration_limits_on_every_tick(activity):
    run = run_follow(FollowConfig(activity=activity, duration_s=4.0, bound=False))
    dt = run.config.dt
    rate = np.diff(np.unwrap(run.series["steer"], axis=0), axis=0) / dt
    acc = np.diff(rate, axis=0) / dt
    assert np.abs(rate).max() <= LIMITS.steer_rate_rps * (1 + 1e-9)
    assert np.abs(acc).max() <= LIMITS.steer_accel_rps2 * (1 + 1e-6)  # round-off of the double difference
    m = run.result.metrics
    assert m["constraint_violations"] == 0 and run.result.events == []


def test_a_sitting_subjects_knee_beyond_the_travel_starts_in_the_beam():
    """The chair rise starts with the knee beyond the horizontal travel at the nominal standoff: the run starts
    with the axes at the plan's margin and the platform moved the rest (the plan's LP was infeasible when the
    start sat on the travel's end, inside the margin it must keep)."""
    import tfs_kin as tk
    from tfs_kin.studies.follow_control import START_MARGIN_M, StationGeometry

    geo = StationGeometry(tk.load_tfs("2miwd"))
    torso = np.array([0.0, 0.0, 0.0])
    far = np.array([geo.chest_xy[0] + 2.0, 0.0, 0.5])  # a joint 2 m ahead: far beyond the travel
    clipped, started = geo.station(torso, far), geo.station(torso, far, START_MARGIN_M)
    assert clipped[3] == geo.axis_hi[1] and started[3] == pytest.approx(geo.axis_hi[1] - START_MARGIN_M)
    # the beam still on the joint: axis + platform shift = what the axis alone would need
    assert started[0] + started[3] == pytest.approx(far[0] - geo.bc_x0)
    run = run_follow(FollowConfig(activity="chair-rise", duration_s=3.0))
    m = run.result.metrics
    assert m["joint_error_max_mm"] < 5.0 and m["constraint_violations"] == 0


def test_the_rate_only_servo_survives_a_json_round_trip():
    """JSON has no infinity (the report writes null, which reads back as LIMITS): inputs() writes "inf"."""
    import json

    cfg = FollowConfig(plant_steer_accel_rps2=math.inf)
    d = json.loads(json.dumps(cfg.inputs()))
    assert d["plant_steer_accel_rps2"] == "inf"
    back = FollowConfig(plant_steer_accel_rps2=d["plant_steer_accel_rps2"]).checked()
    assert back.steer_accel_rps2 == math.inf
    assert FollowConfig().steer_accel_rps2 is None  # default: LIMITS (the physical servo)
    with pytest.raises(Exception, match="plant_steer_accel_rps2"):
        FollowConfig(plant_steer_accel_rps2="fast").checked()
