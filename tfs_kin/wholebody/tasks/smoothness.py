"""Smoothness task: penalise the change of the decision between ticks, ``w ||u - u_prev||^2``.

It damps the command (a discrete acceleration penalty) and makes the QP Hessian positive definite. At constant
velocity it costs nothing, so it adds no steady-state lag.
"""

from __future__ import annotations

import math

import numpy as np

from ...validation import finite_scalar
from ..layout import NU


class SmoothnessTask:
    """Rows sqrt(w) (u - u_prev). ``weight`` > 0 (per unit of m/s or rad/s)."""

    #: True when the rows A do not depend on the state (the tracker writes them once)
    constant_rows = True
    n_rows = NU

    def __init__(self, weight: float = 1e-3):
        self.weight = finite_scalar(weight, "SmoothnessTask weight", positive=True)
        self._sw = math.sqrt(self.weight)
        self._a = self._sw * np.eye(NU)

    def fill(self, ctx, a_out: np.ndarray, b_out: np.ndarray) -> None:
        if a_out is not None:
            a_out[:] = self._a
        sw, u = self._sw, ctx.u_prev
        for i in range(NU):
            b_out[i] = sw * u[i]
