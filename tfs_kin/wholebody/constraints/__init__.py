"""Hard constraints of the whole-body QP, one file each.

* :mod:`.alignment` -- source/detector alignment equalities RX = LX, RZ = LZ (exact, by null-space elimination)
* :mod:`.axis_limits` -- axis travel with braking distance, speed and acceleration boxes
* :mod:`.platform_limits` -- platform speed, drive-saturation acceleration, MIWD drive speed/acceleration
* :mod:`.steering` -- steering feasibility through ``tfs_kin.wheels.SteeringLimiter``
"""

from .alignment import Alignment
from .axis_limits import AxisBoxLimits
from .platform_limits import PlatformLimits
from .steering import Steering

__all__ = ["Alignment", "AxisBoxLimits", "PlatformLimits", "Steering"]
