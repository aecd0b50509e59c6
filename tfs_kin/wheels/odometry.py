"""Wheel odometry on SE(2) with exact arc integration."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..validation import finite_array, finite_scalar
from .icr import IcrSolver
from .se2 import compose, exp_se2


class Odometry:
    """Dead reckoning of the platform pose ``(x, y, theta)`` (m, m, rad; world frame) from wheel increments.

    Each :meth:`update` takes the distance every wheel rolled during the tick and its steer angle. The
    integrated body twist ``d = (dx, dy, dtheta)`` is the least-squares solution of ``A d = (delta_i cos b_i,
    delta_i sin b_i)`` (same map as :meth:`IcrSolver.forward`), and the pose moves along the exact arc
    ``pose <- pose * exp_SE2(d)`` (no Euler error for a constant twist over the tick).

    With an external ``heading`` (e.g. a gyro or a laser-scan match, rad) the rotation is taken from it,
    ``dtheta = wrap(heading - theta)``, and only the translation is fitted: ``(dx, dy) = mean_i(u_i - dtheta
    (-y_i, x_i))``.

    Args:
        solver: the :class:`IcrSolver` of the wheel layout.
        pose: initial pose ``(x, y, theta)``.
    """

    def __init__(self, solver: IcrSolver, pose=(0.0, 0.0, 0.0)):
        if not isinstance(solver, IcrSolver):
            raise InputError("Odometry: solver must be an IcrSolver")
        p = finite_array(pose, "pose", (3,))
        self.solver = solver
        self.pose = (float(p[0]), float(p[1]), math.atan2(math.sin(p[2]), math.cos(p[2])))
        #: least-squares residual of the last update (m rolled; > 0 means the wheels slipped against each other)
        self.last_residual = 0.0

    def update(self, distance_deltas, angles, heading=None) -> tuple[float, float, float]:
        """Advance by one tick: ``distance_deltas`` (n,) m rolled (signed), ``angles`` (n,) steer angles (rad),
        optional ``heading`` (rad, world). Returns the new pose ``(x, y, theta)``."""
        n = self.solver.n
        d = finite_array(distance_deltas, "distance_deltas", (n,))
        b = finite_array(angles, "angles", (n,))
        u = np.empty(2 * n)
        u[0::2] = d * np.cos(b)
        u[1::2] = d * np.sin(b)
        sol = self.solver
        if heading is None:
            inc = sol._a_pinv @ u
        else:
            h = finite_scalar(heading, "heading")
            dth = math.atan2(math.sin(h - self.pose[2]), math.cos(h - self.pose[2]))
            rest = u - sol._a[:, 2] * dth
            inc = np.array([rest[0::2].mean(), rest[1::2].mean(), dth])
        self.last_residual = float(np.linalg.norm(sol._a @ inc - u))
        step = exp_se2(float(inc[0]), float(inc[1]), float(inc[2]))
        self.pose = compose(self.pose, step)
        if heading is not None:
            self.pose = (self.pose[0], self.pose[1], math.atan2(math.sin(h), math.cos(h)))
        return self.pose
