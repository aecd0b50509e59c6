"""Simulated TFS plant: planar multibody dynamics of the platform on its MIWDs and the four axes.

See :mod:`tfs_kin.plant.multibody` for the equations and ``docs/follow.md``.
"""

from .channels import CHANNELS, Channel, plant_channels
from .multibody import AXES, PlanarPlant

__all__ = ["AXES", "CHANNELS", "Channel", "PlanarPlant", "plant_channels"]
