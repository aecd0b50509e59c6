"""Differential inverse kinematics for the PA-10 shoulder module (SPEC section 8, seed Section 9.5).

* :func:`svd_pinv` -- the seed's SVD-truncated pseudoinverse (eqs 131-134), :func:`damped_pinv`;
* :class:`PoseTracker` -- pose tracking by sub-stepped truncated-SVD steps with a null-space term (eq 115),
  joint position/speed limits and "as close as it can" behaviour; :class:`IkSettings`, :class:`IkResult`;
* :func:`track_sequence` / :class:`TrackResult` -- a whole target sequence, with the reason for every sample that
  cannot be tracked (:data:`REASONS`); :class:`Pa10Reach` -- the exact reach test behind ``"out_of_reach"``.
"""

from __future__ import annotations

from .pinv import damped_pinv, svd_pinv
from .reach import Pa10Reach
from .sequence import REASONS, TrackResult, track_sequence
from .tracker import Capsule, IkResult, IkSettings, PoseTracker, pose_error

__all__ = [
    "REASONS",
    "Capsule",
    "IkResult",
    "IkSettings",
    "Pa10Reach",
    "PoseTracker",
    "TrackResult",
    "damped_pinv",
    "pose_error",
    "svd_pinv",
    "track_sequence",
]
