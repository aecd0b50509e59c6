"""Driveline OpenBiomechanics joint-centre CSV (baseball pitching, several pitches stacked in one file).

Columns: ``session_pitch``, ``time``, then ``<landmark>_x/_y/_z`` (m, lab frame z up) and optional event times
(``*_time``). ``time`` restarts for each pitch; each pitch becomes its own :class:`Recording`.

Canonical names: the unprefixed shoulder/elbow/wrist/hand and the ``rear_*`` leg are the throwing side, the
``glove_*`` arm and ``lead_*`` leg the other side. Which side is "right" is decided per pitch from the chirality
of the thorax landmarks (left = up x anterior, with up = thorax_prox - thorax_dist and anterior = thorax_ap minus
their mid-point); when those landmarks are absent the pitcher is taken as right-handed and the metadata says so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import MotionFormatError
from ..recording import Recording
from ._common import check_time, numeric_table, read_text, split_lines

_ARM = {"shoulder": "shoulder_jc", "elbow": "elbow_jc", "wrist": "wrist_jc", "hand": "hand_jc"}
_LEG = {"hip": "hip", "knee": "knee_jc", "ankle": "ankle_jc"}


def sniff(text: str) -> bool:
    first = text.lstrip().split("\n", 1)[0]
    return first.startswith("session_pitch,") and ",time," in first + ","


def read_all(path: Path, *, text: str | None = None) -> list[Recording]:
    """Every pitch in the file, in file order."""
    path = Path(path)
    text = read_text(path) if text is None else text
    lines = split_lines(text)
    header = [h.strip() for h in lines[0].split(",")]
    if len(header) < 5 or header[0] != "session_pitch" or header[1] != "time":
        raise MotionFormatError("header must start with session_pitch,time", path, 1)
    rows = []
    ids = []
    for ln in lines[1:]:
        if not ln.strip():
            continue
        head, _, rest = ln.partition(",")
        ids.append(head.strip())
        rows.append(rest)
    ncols = len(header) - 1
    # blank lines are skipped above; line numbers below count only the non-blank data lines (+1 for the header)
    table = numeric_table(rows, path, 2, ncols, ",")
    cols = {h: j for j, h in enumerate(header[1:])}
    landmarks = []
    for h in header[2:]:
        if h.endswith("_x") and h[:-2] + "_y" in cols and h[:-2] + "_z" in cols:
            landmarks.append(h[:-2])
    if not landmarks:
        raise MotionFormatError("no <landmark>_x/_y/_z columns", path, 1)
    events = [h for h in header[2:] if h.endswith("_time")]
    ids_arr = np.array(ids)
    order = []
    for pid in ids:
        if not order or order[-1] != pid:
            if pid in order:
                raise MotionFormatError(f"rows of pitch {pid!r} are not contiguous", path)
            order.append(pid)
    out = []
    for pid in order:
        idx = np.flatnonzero(ids_arr == pid)
        first_line = int(idx[0]) + 2
        if idx.size < 2:
            raise MotionFormatError(f"pitch {pid!r} has fewer than 2 rows", path, first_line)
        sub = table[idx]
        time = sub[:, cols["time"]]
        check_time(time, path, first_line)
        time, regular = _regularise(time)
        pts = {lm: sub[:, [cols[lm + "_x"], cols[lm + "_y"], cols[lm + "_z"]]] for lm in landmarks}
        throw_side, how = _throwing_side(pts)
        glove_side = "left" if throw_side == "right" else "right"
        joints: dict[str, np.ndarray] = {}
        for canon, col in _ARM.items():
            if col in pts:
                joints[f"{canon}_{throw_side}"] = pts[col]
            if "glove_" + col in pts:
                joints[f"{canon}_{glove_side}"] = pts["glove_" + col]
        for canon, col in _LEG.items():
            if "rear_" + col in pts:
                joints[f"{canon}_{throw_side}"] = pts["rear_" + col]
            if "lead_" + col in pts:
                joints[f"{canon}_{glove_side}"] = pts["lead_" + col]
        if "hip_left" in joints and "hip_right" in joints:
            joints["pelvis"] = 0.5 * (joints["hip_left"] + joints["hip_right"])
        if "shoulder_left" in joints and "shoulder_right" in joints:
            joints["chest"] = 0.5 * (joints["shoulder_left"] + joints["shoulder_right"])
        for lm in landmarks:
            if lm.startswith("thorax") or lm == "centerofmass":
                joints[lm] = pts[lm]
        ev = {}
        for e in events:
            v = sub[:, cols[e]]
            finite = v[np.isfinite(v)]
            if finite.size:
                ev[e] = float(finite[0])
        out.append(
            Recording(
                time=time,
                joints=joints,
                name=pid,
                source={
                    "format": "driveline",
                    "path": str(path),
                    "units": "m",
                    "up_axis": "z",
                    "trial": pid,
                    "trials": list(order),
                    "throwing_side": throw_side,
                    "handedness_from": how,
                    "events_s": ev,
                    "time_regularised": regular,
                    "derived": {
                        "pelvis": "mid-point of the hip landmarks",
                        "chest": "centre-shoulder point (mid-point of the shoulder centres; seed eq 3)",
                        "sides": "throwing arm and rear leg = throwing_side",
                    },
                },
            )
        )
    return out


def _regularise(time: np.ndarray) -> tuple[np.ndarray, bool]:
    """The file rounds time to 4 decimals (1/360 s -> 0.0027 / 0.0028). When the mean step is within 0.1 % of
    a whole rate (Hz) and every stamp is within that rounding (<= 6e-5 s) of the uniform grid at that rate,
    return the grid, so the rate is exact; otherwise the stamps unchanged."""
    n = time.size
    rate = (n - 1) / (time[-1] - time[0])
    nice = float(np.round(rate))
    if nice > 0 and abs(nice - rate) <= 1e-3 * rate:
        grid = time[0] + np.arange(n) / nice
        if np.max(np.abs(grid - time)) <= 6e-5:
            return grid, True
    return time, False


def _throwing_side(pts: dict[str, np.ndarray]) -> tuple[str, str]:
    need = ("thorax_ap", "thorax_prox", "thorax_dist", "shoulder_jc", "glove_shoulder_jc")
    if not all(n in pts for n in need):
        return "right", "assumed (thorax landmarks absent)"
    up = pts["thorax_prox"] - pts["thorax_dist"]
    ant = pts["thorax_ap"] - 0.5 * (pts["thorax_prox"] + pts["thorax_dist"])
    left = np.cross(up, ant)
    s = np.sum((pts["shoulder_jc"] - pts["glove_shoulder_jc"]) * left, axis=1)
    s = s[np.isfinite(s)]
    if s.size == 0:
        return "right", "assumed (thorax landmarks missing)"
    return ("left" if np.mean(s > 0) > 0.5 else "right"), "thorax chirality"
