"""Steering feasibility through the wheels module (``tfs_kin.wheels.SteeringLimiter``).

The QP's platform twist is a *request*: pseudo-omnidirectional wheels need time to re-steer. Each tick the
requested twist goes through ``SteeringLimiter.step``, which returns the next wheel commands (steer angles,
drive speeds within steer-rate/acceleration and drive limits) and the rigid-body twist they actually realise.
When that achieved twist differs from the request, the tracker re-solves the axis part of the QP with the
platform twist fixed to the achieved one, so the axes make up for the platform (the beam stays on target and
the alignment equalities and axis limits still hold).
"""

from __future__ import annotations

import numpy as np

from ...errors import ModelError


class Steering:
    """Wraps a ``SteeringLimiter`` for the TFS's MIWDs; ``available`` is False when the wheels module is missing."""

    def __init__(self, robot, dt: float, limits, required: bool):
        self.limiter = None
        self.error = None
        try:
            from ...wheels import IcrSolver, SteeringLimiter
        except ImportError as exc:  # the wheels module is another engineer's; degrade only when allowed
            self.error = f"tfs_kin.wheels.SteeringLimiter unavailable ({exc})"
            if required:
                raise ModelError(self.error) from exc
            return
        solver = IcrSolver(np.asarray(robot.miwd_positions(), dtype=float))
        self.limiter = SteeringLimiter(
            solver,
            dt=dt,
            max_steer_rate=limits.steer_rate_rps,
            max_steer_accel=limits.steer_accel_rps2,
            max_drive_speed=limits.drive_speed_mps,
            max_drive_accel=limits.drive_accel_mps2,
        )

    @property
    def available(self) -> bool:
        return self.limiter is not None

    def step(self, twist: np.ndarray):
        """(states, achieved twist (3,)) for the requested twist; (None, twist) when no limiter is available."""
        if self.limiter is None:
            return None, twist
        states, achieved = self.limiter.step((float(twist[0]), float(twist[1]), float(twist[2])))
        return states, np.asarray(achieved, dtype=float)
