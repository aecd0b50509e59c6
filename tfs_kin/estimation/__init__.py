"""Estimation and prediction from sampled sensors (camera joints, laser standoff/heading).

See :mod:`tfs_kin.estimation.kalman` and ``docs/follow.md``.
"""

from .kalman import KinematicFilter, filter_series, process_noise, transition

__all__ = ["KinematicFilter", "filter_series", "process_noise", "transition"]
