"""Jerk-limited trajectories on Ruckig's community API, with position limits enforced by this library.

* :func:`plan` -- offline, synchronised point-to-point moves ending at rest (homing, repositioning, PA-10 joint
  moves); returns a :class:`PlannedTrajectory` with ``.duration`` and ``.at_time(t) -> (p, v, a)``.
* :class:`OnlineSmoother` -- turns sparse targets (60 Hz camera) into jerk-limited setpoints each 1 kHz tick.
* :func:`time_scaling` -- smallest uniform slow-down of a sampled path for velocity/acceleration/jerk limits.
* :func:`limits_for` -- per-DOF limits from a robot model and ``tfs_kin.params``.

Ruckig's waypoint feature (a cloud service) is never used. See ``docs/trajectories.md``.
"""

from .limits import PLATFORM_DOFS, Limits, limits_for
from .planner import PlannedTrajectory, plan
from .scaling import TimeScaledPath, time_scaling
from .smoother import OnlineSmoother

__all__ = [
    "PLATFORM_DOFS",
    "Limits",
    "OnlineSmoother",
    "PlannedTrajectory",
    "TimeScaledPath",
    "limits_for",
    "plan",
    "time_scaling",
]
