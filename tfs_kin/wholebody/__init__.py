"""Whole-body QP tracking for the TFS (issue 6, SPEC section 6).

``WholeBodyTracker(tfs, dt)`` moves the platform and the four Cartesian axes together with one QP per tick: the
beam through a moving joint target, the platform on station in front of the torso, axes near mid-travel,
smooth commands; hard alignment equalities and limits. ``TargetPredictor`` turns sampled sensor readings
(60 Hz camera, 50 Hz laser) into the position + feed-forward velocity the 1 kHz loop needs.
"""

from .predictor import TargetPredictor
from .tasks import BeamTask, PlatformTask, PostureTask, SmoothnessTask
from .tracker import MODES, TrackerStatus, WholeBodyTracker

__all__ = [
    "MODES",
    "BeamTask",
    "PlatformTask",
    "PostureTask",
    "SmoothnessTask",
    "TargetPredictor",
    "TrackerStatus",
    "WholeBodyTracker",
]
