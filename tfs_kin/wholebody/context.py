"""Per-tick state shared by the tasks and constraints (one preallocated object, refilled every tick)."""

from __future__ import annotations

import numpy as np

from .layout import NU


class TickContext:
    """Everything a task needs at one tick, SI, world frame unless named otherwise.

    ``q`` configuration (nq,) array; ``cos``, ``sin``, ``yaw`` of the platform; ``base_xy`` (x, y) platform
    origin; ``q_axes`` [rx, lx, rz, lz]; ``u_prev`` (7 floats) last decision; ``p_source``/``p_detector`` (3,)
    frame origins; ``J_source``/``J_detector`` (3, 7) arrays, their LOCAL_WORLD_ALIGNED linear Jacobians
    restricted to the decision variables; ``target``/``target_velocity`` (x, y, z) the joint target and its
    feed-forward velocity; ``torso``/``torso_velocity`` (x, y, yaw) and its rate. Scalars are plain floats
    (the per-tick code avoids numpy on single numbers).
    """

    __slots__ = (
        "dt",
        "q",
        "cos",
        "sin",
        "yaw",
        "base_xy",
        "q_axes",
        "u_prev",
        "p_source",
        "p_detector",
        "J_source",
        "J_detector",
        "target",
        "target_velocity",
        "torso",
        "torso_velocity",
    )

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.q = None
        self.cos = 1.0
        self.sin = 0.0
        self.yaw = 0.0
        self.base_xy = (0.0, 0.0)
        self.q_axes = [0.0] * 4
        self.u_prev = [0.0] * NU
        self.p_source = np.zeros(3)
        self.p_detector = np.zeros(3)
        self.J_source = np.zeros((3, NU))
        self.J_detector = np.zeros((3, NU))
        self.target = (0.0, 0.0, 0.0)
        self.target_velocity = (0.0, 0.0, 0.0)
        self.torso = (0.0, 0.0, 0.0)
        self.torso_velocity = (0.0, 0.0, 0.0)
