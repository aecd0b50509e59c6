"""Wheel kinematics of the TFS platform (SPEC sections 5 and 11).

* :class:`IcrSolver` -- inverse / forward ICR kinematics for any number of steered wheels.
* :func:`optimize_state`, :func:`desaturate` -- flip and speed-desaturation helpers.
* :func:`discretize`, :class:`Odometry` -- SE(2) twist discretisation and exact-arc odometry.
* :class:`SteeringLimiter` -- steer/drive rate- and acceleration-limited, rigid-body-consistent wheel commands.
"""

from .icr import IcrSolver, WheelStates, wrap_angle
from .limiter import SteeringLimiter
from .odometry import Odometry
from .se2 import compose, discretize, exp_se2, log_se2
from .states import desaturate, optimize_state

__all__ = [
    "IcrSolver",
    "Odometry",
    "SteeringLimiter",
    "WheelStates",
    "compose",
    "desaturate",
    "discretize",
    "exp_se2",
    "log_se2",
    "optimize_state",
    "wrap_angle",
]
