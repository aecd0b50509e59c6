"""Kinect v1 skeleton text (the seed's format, Table 4): one row per frame, 61 numbers -- time (ms), then
x, y, z (mm) of the 20 skeleton points in the SDK order (HipCenter, Spine, ShoulderCenter, Head, ShoulderLeft,
ElbowLeft, WristLeft, HandLeft, ShoulderRight, ..., FootRight). Fields may be separated by tabs, commas or
spaces; an optional first line of column names is skipped.

The Kinect reports positions in its camera frame (Y up, Z away from the sensor). They are converted to the lab
frame z up by (x, y, z) -> (x, -z, y). The floor is not in the data: with ``floor="estimate"`` (default) heights
are shifted so that the lowest ankle sits at ``ANKLE_HEIGHT_M`` (5th percentile over the trial), an assumption
noted in the metadata; ``floor="keep"`` keeps camera heights.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ...errors import MotionFormatError
from ...params import RATES
from ..recording import Recording
from ._common import UNIT_M, check_time, numeric_table, read_text, split_lines, to_lab

POINTS = (
    "pelvis", "spine", "chest", "head",
    "shoulder_left", "elbow_left", "wrist_left", "hand_left",
    "shoulder_right", "elbow_right", "wrist_right", "hand_right",
    "hip_left", "knee_left", "ankle_left", "foot_left",
    "hip_right", "knee_right", "ankle_right", "foot_right",
)  # fmt: skip
#: assumption: ankle-joint height above the floor of a standing adult (m), used to place the floor
ANKLE_HEIGHT_M = 0.08

_SEP = re.compile(r"[,\t; ]+")


def _split(line: str) -> list[str]:
    return [p for p in _SEP.split(line.strip()) if p]


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def sniff(text: str) -> bool:
    lines = [ln for ln in text.lstrip().split("\n", 3)[:3] if ln.strip()]
    for ln in lines[:2]:
        parts = _split(ln)
        if len(parts) == 61 and all(_is_number(p) for p in parts):
            return True
    return False


def read(path: Path, *, floor: str = "estimate", text: str | None = None) -> Recording:
    """Read a 61-column Kinect v1 text file (ms, mm) into a :class:`Recording` (s, m, lab frame)."""
    path = Path(path)
    text = read_text(path) if text is None else text
    lines = split_lines(text)
    k = 0
    while k < len(lines) and not lines[k].strip():
        k += 1
    if k < len(lines) and not all(_is_number(p) for p in _split(lines[k])):
        k += 1  # header line of column names
    data = [ln for ln in lines[k:]]
    while data and not data[-1].strip():
        data.pop()
    normalised = [",".join(_split(ln)) for ln in data]
    tab = numeric_table(normalised, path, k + 1, 61, ",", allow_nan=True)
    time = tab[:, 0] / 1000.0
    check_time(time, path, k + 1)
    pts = to_lab(tab[:, 1:].reshape(len(tab), 20, 3), "y", "mm")
    depth = tab[:, 3] / 1000.0  # HipCenter camera z (m)
    joints = {name: pts[:, j] for j, name in enumerate(POINTS)}
    meta = {
        "format": "kinect-v1",
        "path": str(path),
        "units": "mm",
        "unit_m": UNIT_M["mm"],
        "up_axis": "y",
        "time_units": "ms",
        "depth_out_of_range_fraction": float(
            np.mean((depth < RATES.kinect_depth_min_m) | (depth > RATES.kinect_depth_max_m))
        ),
        "derived": {"chest": "ShoulderCenter point (the seed's centre shoulder, eq 3)"},
    }
    if floor == "estimate":
        ankles = np.minimum(joints["ankle_left"][:, 2], joints["ankle_right"][:, 2])
        ankles = ankles[np.isfinite(ankles)]
        if ankles.size:
            shift = ANKLE_HEIGHT_M - float(np.percentile(ankles, 5))
            joints = {n: v + np.array([0.0, 0.0, shift]) for n, v in joints.items()}
            meta["floor"] = f"estimated: lowest ankle at {ANKLE_HEIGHT_M} m (shift {shift:+.3f} m)"
    elif floor != "keep":
        raise MotionFormatError(f"floor must be 'estimate' or 'keep', got {floor!r}", path)
    return Recording(time=time, joints=joints, name=path.stem, source=meta)
