"""UI-PRMD (University of Idaho Physical Rehabilitation Movement Data) Kinect and Vicon text files.

* Kinect (66 comma-separated columns = 22 joints x 3, no time column, 30 Hz): the first triplet is the waist
  position, the others are bone offsets in the parent's frame (cm, Y up). The sibling ``Angles/`` file holds
  one Euler triplet per joint (degrees, columns X, Y, Z, composed R = Rz Ry Rx). Joint positions follow by
  forward kinematics over the Kinect tree (waist -> spine -> chest -> neck -> head -> head tip; chest ->
  collars -> arms; waist -> legs): R_j = R_parent E(angles_j), p_j = p_parent + R_parent offset_j.
  The published MATLAB/Python visualisers rotate the collar and upper-leg offsets by the chest / waist angle
  alone instead of the accumulated parent rotation; we use the consistent tree rule (the two differ by the
  small spine bend only) -- docs/motion.md.
* Vicon (117 columns = the 39 Plug-in Gait full-body markers, mm, Z up; rate assumed 100 Hz): the marker
  order is the standard Plug-in Gait one (LFHD ... RTOE); joint centres are derived as in :mod:`.markers`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ...errors import MotionFormatError
from ..recording import Recording
from . import markers as mk
from ._common import file_recording, numeric_table, read_text, split_lines, to_lab

KINECT_RATE_HZ = 30.0
#: assumption: the UI-PRMD Vicon files carry no time; 100 Hz is the rate we take for them
VICON_RATE_HZ = 100.0

KINECT_JOINTS = (
    "waist", "spine", "torso", "neck", "head", "head_tip",
    "collar_left", "shoulder_left", "elbow_left", "wrist_left",
    "collar_right", "shoulder_right", "elbow_right", "wrist_right",
    "hip_left", "knee_left", "ankle_left", "toe_left",
    "hip_right", "knee_right", "ankle_right", "toe_right",
)  # fmt: skip
KINECT_PARENT = (-1, 0, 1, 2, 3, 4, 2, 6, 7, 8, 2, 10, 11, 12, 0, 14, 15, 16, 0, 18, 19, 20)

PIG_MARKERS = (
    "LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN", "RBAK",
    "LSHO", "LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN",
    "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN",
    "LASI", "RASI", "LPSI", "RPSI",
    "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE",
    "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE",
)  # fmt: skip


def sniff(text: str) -> int | None:
    """66 or 117 when the first line is a headerless comma row of that many numbers (else None)."""
    first = text.lstrip().split("\n", 1)[0].strip()
    parts = first.split(",")
    if len(parts) not in (66, 117):
        return None
    try:
        [float(p) for p in parts]
    except ValueError:
        return None
    return len(parts)


def angles_path_for(path: Path) -> Path:
    """The sibling ``Angles/<name>_angles.txt`` of a ``Positions/<name>_positions.txt`` file."""
    name = path.name.replace("_positions", "_angles")
    return path.parent.parent / "Angles" / name


def _table(path: Path, ncols: int, text: str | None = None) -> np.ndarray:
    text = read_text(path) if text is None else text
    lines = split_lines(text)
    while lines and not lines[-1].strip():
        lines.pop()
    return numeric_table(lines, path, 1, ncols, ",", allow_nan=True)


def read_kinect(path: Path, *, angles: Path | None = None, rate_hz: float = KINECT_RATE_HZ, text=None) -> Recording:
    """A UI-PRMD Kinect positions file (+ its angles file) -> joint positions (lab frame, m)."""
    path = Path(path)
    if "_angles" in path.name and angles is None:
        raise MotionFormatError("this is a UI-PRMD angles file; load the matching *_positions.txt", path)
    angles = angles_path_for(path) if angles is None else Path(angles)
    if not angles.is_file():
        raise MotionFormatError(f"UI-PRMD Kinect positions need the angles file {angles} (not found)", path)
    pos = _table(path, 66, text)
    ang = _table(angles, 66)
    if len(ang) != len(pos):
        raise MotionFormatError(f"angles file has {len(ang)} rows, positions {len(pos)}", angles)
    for arr, p in ((pos, path), (ang, angles)):
        if np.isnan(arr).any():
            r = int(np.argmax(np.isnan(arr).any(axis=1)))
            raise MotionFormatError("NaN value (Kinect skeleton frames must be complete)", p, r + 1)
    n = len(pos)
    off = pos.reshape(n, 22, 3)
    eul = ang.reshape(n, 22, 3)
    # one Euler conversion for every joint and frame: R = Rz(c3) Ry(c2) Rx(c1)
    local = Rotation.from_euler("ZYX", eul.transpose(1, 0, 2)[..., ::-1].reshape(-1, 3), degrees=True)
    local = local.as_matrix().reshape(22, n, 3, 3)
    glob_rot = np.empty((22, n, 3, 3))
    glob = np.zeros((22, n, 3))
    for j, parent in enumerate(KINECT_PARENT):
        if parent < 0:
            glob[j] = off[:, j]
            glob_rot[j] = local[j]
        else:
            glob[j] = glob[parent] + np.einsum("nij,nj->ni", glob_rot[parent], off[:, j])
            glob_rot[j] = glob_rot[parent] @ local[j]
    pts = to_lab(glob, "y", "cm")
    joints = {name: pts[j] for j, name in enumerate(KINECT_JOINTS)}
    joints["pelvis"] = joints.pop("waist")
    joints["chest"] = 0.5 * (joints["shoulder_left"] + joints["shoulder_right"])
    return file_recording(
        path, "uiprmd-kinect", np.arange(n) / rate_hz, joints, "cm", "y", name=path.stem.replace("_positions", ""),
        angles_path=str(angles), nominal_rate_hz=rate_hz,
        derived={
            "joints": "forward kinematics of the waist position, bone offsets and Euler angles",
            "chest": "centre-shoulder point (mid-point of the shoulder joints; seed eq 3)",
        },
    )


def read_vicon(path: Path, *, rate_hz: float = VICON_RATE_HZ, text=None) -> Recording:
    """A UI-PRMD Vicon positions file (39 Plug-in Gait markers, mm, Z up) -> joint centres (m)."""
    path = Path(path)
    if "_angles" in path.name:
        raise MotionFormatError("this is a UI-PRMD Vicon angles file; load the matching *_positions.txt", path)
    tab = _table(path, 117, text)
    n = len(tab)
    pts = to_lab(tab.reshape(n, 39, 3), "z", "mm")
    m = {name: pts[:, j] for j, name in enumerate(PIG_MARKERS)}
    roles = {r: r for r in ("LASI", "RASI", "LPSI", "RPSI", "LKNE", "RKNE", "LANK", "RANK", "LTOE", "RTOE")}
    roles.update(LHEE="LHEE", RHEE="RHEE")
    low, d1 = mk.lower_body(m, roles)
    up, d2 = mk.upper_body(m)
    joints = {**low, **up}
    for name, v in m.items():
        joints[f"marker:{name}"] = v
    return file_recording(
        path, "uiprmd-vicon", np.arange(n) / rate_hz, joints, "mm", "z", name=path.stem.replace("_positions", ""),
        nominal_rate_hz=rate_hz, rate_assumed=True, markers=list(PIG_MARKERS), derived={**d1, **d2},
    )
