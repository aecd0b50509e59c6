"""``steering="limiter"``: the SteeringLimiter runs at the 1 kHz tick and its commands reach the plant as they
are, so the plant's steer angles keep the steer rate AND acceleration limits (LIMITS) on every tick."""

from __future__ import annotations

import numpy as np
import pytest

from tfs_kin.params import LIMITS
from tfs_kin.studies.follow import FollowConfig, run_follow

CMU_TURN = "cmu-mocap-retargeted-snu-gengine/16_17_walk, 90-degree left turn.bvh"


def _assert_steering_within_limits(run):
    s = run.series
    dt = float(s["t"][1] - s["t"][0])
    step = (np.diff(s["steer"], axis=0) + np.pi) % (2 * np.pi) - np.pi  # rad per tick
    rate = step / dt
    accel = np.diff(step, axis=0) / dt**2
    assert np.all(np.isfinite(s["steer"]))
    assert np.abs(rate).max() <= LIMITS.steer_rate_rps * (1 + 1e-6)
    assert np.abs(accel).max() <= LIMITS.steer_accel_rps2 * (1 + 1e-6)
    # the steering does turn (the limits are not met by standing still)
    assert np.abs(rate).max() > 0.05
    assert np.all(np.abs(s["speed_cmd"]) <= LIMITS.drive_speed_mps * (1 + 1e-9))
    m = run.result.metrics
    assert m["steering_fallback_ticks"] == 0
    assert m["steering_impulse_limited_ticks"] == 0 and m["steering_impulse_held_ticks"] == 0
    assert m["constraint_violations"] == 0
    assert m["steer_accel_max_dps2"] <= np.degrees(LIMITS.steer_accel_rps2) * (1 + 1e-6)


def test_limiter_steering_within_rate_and_accel_on_a_short_gait():
    run = run_follow(FollowConfig(activity="gait", duration_s=3.0, steering="limiter", bound=False))
    _assert_steering_within_limits(run)


def test_limiter_steering_within_rate_and_accel_on_a_turn(shared_motion):
    run = run_follow(FollowConfig(data=str(shared_motion / CMU_TURN), duration_s=4.0, steering="limiter",
                                  bound=False))
    _assert_steering_within_limits(run)


def test_icr_steering_is_unchanged_by_the_limiter_options():
    """The options of the limiter path do not touch the ICR path (same run to the bit)."""
    a = run_follow(FollowConfig(activity="gait", duration_s=1.0, bound=False))
    b = run_follow(FollowConfig(activity="gait", duration_s=1.0, bound=False, steer_lead_s=0.2,
                                steer_impulse_limit=True))
    assert np.array_equal(a.series["steer"], b.series["steer"])
    assert np.array_equal(a.series["pose"], b.series["pose"])


def test_steer_lead_must_be_nonnegative():
    from tfs_kin.errors import InputError

    with pytest.raises(InputError):
        FollowConfig(steer_lead_s=-0.1).checked()
