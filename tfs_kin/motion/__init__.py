"""Human motion: readers for real recordings, the seed's preprocessing pipeline, simulated sensors and a
synthetic activity generator (SPEC sections 4 and 11; docs/motion.md).

    rec = tfs_kin.motion.load(path)                 # Kinect v1, UI-PRMD, TRC, BVH, Driveline CSV
    sim = tfs_kin.motion.preprocess(rec)            # activity frame, 60 Hz clamped spline, 3 Hz Butterworth
    gait = tfs_kin.motion.synthetic("gait", height_in=66, seed=0)
"""

from __future__ import annotations

from . import samples, sensors, stats
from .loader import FORMATS, detect_format, load, load_all
from .pipeline import activity_axes, lowpass, preprocess, relative_to_reference, resample, to_activity_frame
from .recording import CANONICAL_JOINTS, Recording
from .synthetic import ACTIVITIES, HEIGHTS_IN, synthetic

__all__ = [
    "ACTIVITIES",
    "CANONICAL_JOINTS",
    "HEIGHTS_IN",
    "FORMATS",
    "Recording",
    "activity_axes",
    "detect_format",
    "load",
    "load_all",
    "lowpass",
    "preprocess",
    "relative_to_reference",
    "resample",
    "samples",
    "sensors",
    "stats",
    "synthetic",
    "to_activity_frame",
]
