"""OpenSim TRC marker files (tab-separated; header keys DataRate ... Units; markers X/Y/Z).

OpenSim's convention is Y up; the file's ``Units`` (m, mm, cm) are honoured. Joint centres are derived from the
marker set (see :mod:`.markers`); the raw markers are kept too, under ``marker:<name>``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import MotionFormatError
from ..recording import Recording
from . import markers as mk
from ._common import check_time, file_recording, numeric_table, read_text, split_lines, to_lab

# marker-name aliases per role (the Camargo/AddBiomechanics set and Plug-in Gait style names)
_ROLES = {
    "LASI": ("L_ASIS", "LASI", "LASIS"),
    "RASI": ("R_ASIS", "RASI", "RASIS"),
    "LPSI": ("L_PSIS", "LPSI", "LPSIS"),
    "RPSI": ("R_PSIS", "RPSI", "RPSIS"),
    "LKNE": ("L_Knee_Lat", "LKNE", "L_Knee", "LKnee"),
    "RKNE": ("R_Knee_Lat", "RKNE", "R_Knee", "RKnee"),
    "LANK": ("L_Ankle_Lat", "LANK", "L_Ankle", "LAnkle"),
    "RANK": ("R_Ankle_Lat", "RANK", "R_Ankle", "RAnkle"),
    "LTOE": ("L_Toe_Tip", "LTOE", "L_Toe"),
    "RTOE": ("R_Toe_Tip", "RTOE", "R_Toe"),
    "LHEE": ("L_Heel", "LHEE"),
    "RHEE": ("R_Heel", "RHEE"),
}
_REQUIRED = ("LASI", "RASI", "LPSI", "RPSI", "LKNE", "RKNE", "LANK", "RANK")


def _drop_trailing_empty(line: str, ncols: int) -> str:
    parts = line.split("\t")
    if any(p.strip() for p in parts[ncols:]):
        return line  # real extra data: numeric_table reports the wrong field count
    return "\t".join(parts[:ncols])


def sniff(text: str) -> bool:
    return text.lstrip().startswith("PathFileType")


def read(path: Path, *, up_axis: str = "y", text: str | None = None) -> Recording:
    """Read a TRC file into a :class:`Recording` (joint centres derived from the markers, raw markers kept)."""
    path = Path(path)
    text = read_text(path) if text is None else text
    lines = split_lines(text)
    if len(lines) < 6 or not lines[0].startswith("PathFileType"):
        raise MotionFormatError("not a TRC file (no PathFileType header)", path, 1)
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    if len(vals) < len(keys):
        raise MotionFormatError(f"header has {len(keys)} keys but {len(vals)} values", path, 3)
    header = {k.strip(): v.strip() for k, v in zip(keys, vals, strict=False)}
    try:
        n_markers = int(header["NumMarkers"])
        rate = float(header["DataRate"])
    except (KeyError, ValueError):
        raise MotionFormatError("header lacks a valid NumMarkers / DataRate", path, 3) from None
    units = header.get("Units", "m").lower()
    if units not in ("m", "mm", "cm"):
        raise MotionFormatError(f"unknown Units {units!r} (m, mm or cm)", path, 3)
    if n_markers < 1 or not np.isfinite(rate) or rate <= 0:
        raise MotionFormatError("NumMarkers and DataRate must be positive", path, 3)
    names_line = lines[3].split("\t")
    if len(names_line) < 2 or names_line[0].strip() != "Frame#":
        raise MotionFormatError("marker-name line must start with Frame#", path, 4)
    names = [n.strip() for n in names_line[2::3] if n.strip()]
    if len(names) != n_markers:
        raise MotionFormatError(f"header says {n_markers} markers, name line has {len(names)}", path, 4)
    # data start after the X1/Y1/Z1 line and any blank lines
    k = 5
    while k < len(lines) and not lines[k].strip():
        k += 1
    data_lines = [ln for ln in lines[k:]]
    while data_lines and not data_lines[-1].strip():
        data_lines.pop()
    ncols = 2 + 3 * n_markers
    # some exporters end every row with a tab: drop empty fields beyond the declared columns
    data_lines = [_drop_trailing_empty(ln, ncols) if ln.count("\t") >= ncols else ln for ln in data_lines]
    table = numeric_table(data_lines, path, k + 1, ncols, "\t")
    time = table[:, 1]
    check_time(time, path, k + 1)
    pts = to_lab(table[:, 2:].reshape(len(table), n_markers, 3), up_axis, units)
    m = {n: pts[:, j] for j, n in enumerate(names)}
    roles = {}
    for role, aliases in _ROLES.items():
        for a in aliases:
            if a in m:
                roles[role] = a
                break
    joints: dict[str, np.ndarray] = {}
    derived: dict[str, str] = {}
    if all(r in roles for r in _REQUIRED):
        joints, derived = mk.lower_body(m, roles)
    else:
        missing = [r for r in _REQUIRED if r not in roles]
        derived["note"] = f"no joint centres: markers for {', '.join(missing)} not found"
    for n, v in m.items():
        joints[f"marker:{n}"] = v
    return file_recording(path, "trc", time, joints, units, up_axis, nominal_rate_hz=rate, markers=names,
                          derived=derived)  # fmt: skip
