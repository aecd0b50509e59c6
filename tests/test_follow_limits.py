"""The follow study never commands a wheel beyond its drive-speed limit or a steer rate beyond its limit."""

from __future__ import annotations

import numpy as np
import pytest

from tfs_kin.params import LIMITS
from tfs_kin.studies.follow import FollowConfig, run_follow


@pytest.mark.parametrize("controller", ["preview", "wholebody", "station"])
def test_wheel_commands_within_limits_on_every_tick(controller):
    run = run_follow(FollowConfig(activity="curvilinear-walk", duration_s=6.0, controller=controller, bound=False))
    s = run.series
    assert np.all(np.abs(s["speed_cmd"]) <= LIMITS.drive_speed_mps * (1 + 1e-9))
    dt = float(s["t"][1] - s["t"][0])
    rate = ((np.diff(s["steer"], axis=0) + np.pi) % (2 * np.pi) - np.pi) / dt
    assert np.all(np.abs(rate) <= LIMITS.steer_rate_rps * (1 + 1e-6))
    assert run.result.metrics["constraint_violations"] == 0
