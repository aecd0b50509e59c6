"""Biovision hierarchy (BVH) files: skeleton forward kinematics, unit detection, cgspeed T-pose handling.

* Rotations: each joint's rotation channels, in the order listed, compose intrinsically
  (``Zrotation Yrotation Xrotation`` -> R = Rz Ry Rx), degrees; evaluated with ``scipy.spatial.transform``.
  Global rotation R_j = R_parent R_local,j; joint origin p_j = p_parent + R_parent offset_j; a joint with
  position channels adds them to its offset (the root).
* Axes: BVH is Y up; converted to the lab frame z up by (x, y, z) -> (x, -z, y).
* Units are not stated in BVH files. They are detected from the leg length (|knee offset| + |ankle offset|,
  i.e. thigh + shank): the unit among m, cm, mm, inch and the CMU ASF unit (1/0.45 inch) that brings it
  nearest to 0.8 m (log scale) wins; ``units=`` overrides.
* The cgspeed conversion of the CMU database prepends a T-pose as frame 0 (integer-valued, mostly-zero
  rotations; see the SOURCE.md of the CMU folders). It is detected and dropped (``drop_tpose="auto"``); the
  metadata records it. Time then starts at 0 on the first captured frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ...errors import MotionFormatError
from ..recording import Recording
from ._common import UNIT_M, file_recording, numeric_table, read_text, split_lines, to_lab

#: canonical joint -> BVH joint names that carry it (first present wins); origin of that BVH joint
_CANON = {
    "pelvis": ("Hips", "pelvis", "Pelvis", "hip", "Hip", "root"),
    "hip_{s}": ("{S}UpLeg", "{c}femur", "{S}Hip", "{S}Thigh", "{S}UpperLeg"),
    "knee_{s}": ("{S}Leg", "{c}tibia", "{S}Knee", "{S}Shin", "{S}LowerLeg"),
    "ankle_{s}": ("{S}Foot", "{c}foot", "{S}Ankle"),
    "toe_{s}": ("{S}ToeBase", "{c}toes", "{S}Toe", "{S}Toes"),
    "shoulder_{s}": ("{S}Arm", "{c}humerus", "{S}UpperArm"),
    "elbow_{s}": ("{S}ForeArm", "{c}radius", "{S}Elbow", "{S}LowerArm"),
    "wrist_{s}": ("{S}Hand", "{c}hand", "{S}Wrist"),
    "neck": ("Neck", "neck"),
    "head": ("Head", "head"),
}


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    first_channel: int = 0
    end_site: bool = False


def sniff(text: str) -> bool:
    return text.lstrip().upper().startswith("HIERARCHY")


def _parse_hierarchy(lines: list[str], path: Path) -> tuple[list[_Joint], int]:
    """Joints (parents before children) and the index of the MOTION line."""
    joints: list[_Joint] = []
    stack: list[int] = []
    pending: _Joint | None = None
    n_channels = 0
    for i, raw in enumerate(lines):
        tok = raw.split()
        if not tok:
            continue
        kw = tok[0].upper()
        ln = i + 1
        if kw == "HIERARCHY":
            continue
        if kw == "MOTION":
            if stack or pending is not None:
                raise MotionFormatError("MOTION before the hierarchy is closed", path, ln)
            if not joints:
                raise MotionFormatError("hierarchy has no joints", path, ln)
            return joints, i
        if kw in ("ROOT", "JOINT"):
            if pending is not None:
                raise MotionFormatError(f"{kw} before the previous joint's '{{'", path, ln)
            if kw == "JOINT" and not stack:
                raise MotionFormatError("JOINT outside a ROOT", path, ln)
            if kw == "ROOT" and stack:
                raise MotionFormatError("ROOT inside another joint", path, ln)
            if len(tok) < 2:
                raise MotionFormatError(f"{kw} without a name", path, ln)
            pending = _Joint(" ".join(tok[1:]), stack[-1] if stack else -1, np.zeros(3))
        elif kw == "END":
            if not stack or pending is not None:
                raise MotionFormatError("End Site outside a joint", path, ln)
            pending = _Joint(joints[stack[-1]].name + "_end", stack[-1], np.zeros(3), end_site=True)
        elif kw == "{":
            if pending is None:
                raise MotionFormatError("'{' without ROOT/JOINT/End Site", path, ln)
            joints.append(pending)
            stack.append(len(joints) - 1)
            pending = None
        elif kw == "}":
            if not stack:
                raise MotionFormatError("unbalanced '}'", path, ln)
            stack.pop()
        elif kw == "OFFSET":
            if not stack:
                raise MotionFormatError("OFFSET outside a joint", path, ln)
            try:
                off = np.array([float(v) for v in tok[1:4]])
            except ValueError:
                raise MotionFormatError("OFFSET values are not numbers", path, ln) from None
            if off.size != 3 or not np.all(np.isfinite(off)):
                raise MotionFormatError("OFFSET needs 3 finite numbers", path, ln)
            joints[stack[-1]].offset = off
        elif kw == "CHANNELS":
            if not stack or joints[stack[-1]].end_site:
                raise MotionFormatError("CHANNELS outside a joint", path, ln)
            try:
                n = int(tok[1])
            except (IndexError, ValueError):
                raise MotionFormatError("CHANNELS needs a count", path, ln) from None
            names = tok[2:]
            valid = {f"{a}{k}" for a in "XYZ" for k in ("position", "rotation")}
            if n != len(names) or any(c not in valid for c in names):
                raise MotionFormatError(f"CHANNELS count {n} does not match {names}", path, ln)
            if len(set(names)) != len(names):
                raise MotionFormatError(f"repeated channel in {names}", path, ln)
            j = joints[stack[-1]]
            if j.channels:
                raise MotionFormatError(f"second CHANNELS line for joint {j.name!r}", path, ln)
            j.channels = names
            j.first_channel = n_channels
            n_channels += n
        else:
            raise MotionFormatError(f"unexpected keyword {tok[0][:20]!r} in hierarchy", path, ln)
    raise MotionFormatError("no MOTION section (file truncated?)", path, len(lines))


def _detect_units(joints: list[_Joint], by_name: dict[str, int]) -> tuple[str, float]:
    lengths = []
    for s in ("Left", "Right"):
        c = s[0].lower()
        knee = _first(by_name, [p.format(S=s, c=c) for p in _CANON["knee_{s}"]])
        ankle = _first(by_name, [p.format(S=s, c=c) for p in _CANON["ankle_{s}"]])
        if knee is not None and ankle is not None:
            lengths.append(np.linalg.norm(joints[knee].offset) + np.linalg.norm(joints[ankle].offset))
    if not lengths or max(lengths) <= 0:
        return "cm", float("nan")
    leg = float(np.mean(lengths))
    best = min(UNIT_M, key=lambda u: abs(np.log(leg * UNIT_M[u] / 0.8)))
    return best, leg


def _first(by_name: dict[str, int], names) -> int | None:
    for n in names:
        if n in by_name:
            return by_name[n]
    return None


def _is_tpose(row0: np.ndarray, row1: np.ndarray | None, rot_cols: np.ndarray) -> bool:
    r0 = row0[rot_cols]
    if r0.size == 0 or not np.all(r0 == np.round(r0)):
        return False
    if np.mean(r0 == 0.0) < 0.8:
        return False
    return row1 is None or not np.all(row1[rot_cols] == np.round(row1[rot_cols]))


def _local_rotations(joints: list[_Joint], table: np.ndarray) -> np.ndarray:
    """(J, N, 3, 3) local rotation matrices; one ``Rotation.from_euler`` call per distinct channel order
    (per-call overhead dominates small files)."""
    n = table.shape[0]
    out = np.broadcast_to(np.eye(3), (len(joints), n, 3, 3)).copy()
    groups: dict[str, list[tuple[int, list[int]]]] = {}
    for i, j in enumerate(joints):
        rot_names = [c for c in j.channels if c.endswith("rotation")]
        if rot_names:
            cols = [j.first_channel + j.channels.index(c) for c in rot_names]
            groups.setdefault("".join(c[0] for c in rot_names).upper(), []).append((i, cols))
    for order, members in groups.items():
        ang = np.concatenate([table[:, cols] for _, cols in members], axis=0)
        mats = Rotation.from_euler(order, ang, degrees=True).as_matrix().reshape(len(members), n, 3, 3)
        for k, (i, _) in enumerate(members):
            out[i] = mats[k]
    return out


def read(path: Path, *, units: str | None = None, drop_tpose="auto", text: str | None = None) -> Recording:
    """Read a BVH file: joint origins by forward kinematics, lab frame (z up), metres."""
    path = Path(path)
    text = read_text(path) if text is None else text
    lines = split_lines(text)
    joints, motion_idx = _parse_hierarchy(lines, path)
    n_ch = sum(len(j.channels) for j in joints)
    if n_ch == 0:
        raise MotionFormatError("hierarchy declares no channels", path)
    # header lines of the MOTION section
    k = motion_idx + 1
    frames = None
    dt = None
    while k < len(lines) and (frames is None or dt is None):
        s = lines[k].strip()
        if s:
            low = s.lower()
            try:
                if low.startswith("frames:"):
                    frames = int(s.split(":", 1)[1])
                elif low.startswith("frame time:"):
                    dt = float(s.split(":", 1)[1])
                else:
                    break
            except ValueError:
                raise MotionFormatError(f"bad MOTION header {s[:40]!r}", path, k + 1) from None
        k += 1
    if frames is None or dt is None:
        raise MotionFormatError("MOTION section lacks 'Frames:' or 'Frame Time:'", path, k + 1)
    if not (np.isfinite(dt) and dt > 0):
        raise MotionFormatError(f"Frame Time must be positive, got {dt}", path, k)
    data_lines = [ln for ln in lines[k:] if ln.strip()]
    if len(data_lines) != frames:
        raise MotionFormatError(
            f"'Frames: {frames}' but {len(data_lines)} motion lines (truncated file?)", path, k + len(data_lines)
        )
    table = numeric_table(data_lines, path, k + 1, n_ch, None, allow_nan=False, min_rows=2)
    rot_cols = np.array(
        [j.first_channel + c for j in joints for c, name in enumerate(j.channels) if name.endswith("rotation")],
        dtype=int,
    )
    dropped = []
    if drop_tpose == "auto":
        drop = _is_tpose(table[0], table[1] if len(table) > 1 else None, rot_cols)
    else:
        drop = bool(drop_tpose)
    if drop:
        table = table[1:]
        dropped.append({"frame": 0, "reason": "cgspeed T-pose (added by the BVH conversion)"})
        if len(table) < 2:
            raise MotionFormatError("fewer than 2 frames after dropping the T-pose", path)
    by_name = {j.name: i for i, j in enumerate(joints) if not j.end_site}
    if units is None:
        units, leg = _detect_units(joints, by_name)
        unit_how = f"detected from leg length {leg:.4g} file units" if np.isfinite(leg) else "default (no legs)"
    else:
        if units not in UNIT_M:
            raise MotionFormatError(f"unknown units {units!r}; one of {', '.join(UNIT_M)}", path)
        unit_how = "given"
    n = len(table)
    local = _local_rotations(joints, table)
    glob_rot = np.empty((len(joints), n, 3, 3))
    glob_pos = np.zeros((len(joints), n, 3))
    for i, j in enumerate(joints):
        offset = np.broadcast_to(j.offset, (n, 3)).copy()
        for axis, name in enumerate(("Xposition", "Yposition", "Zposition")):
            if name in j.channels:
                offset[:, axis] += table[:, j.first_channel + j.channels.index(name)]
        if j.parent < 0:
            glob_pos[i] = offset
            glob_rot[i] = local[i]
        else:
            glob_pos[i] = glob_pos[j.parent] + np.einsum("nij,nj->ni", glob_rot[j.parent], offset)
            glob_rot[i] = glob_rot[j.parent] @ local[i]
    pts = to_lab(glob_pos, "y", units)
    out: dict[str, np.ndarray] = {}
    used = set()
    for canon, options in _CANON.items():
        sides = (("left", "Left", "l"), ("right", "Right", "r")) if "{s}" in canon else ((None, "", ""),)
        for s, S, c in sides:
            idx = _first(by_name, [o.format(S=S, c=c) for o in options])
            if idx is not None:
                out[canon.format(s=s) if s else canon] = pts[idx]
                used.add(idx)
    if "shoulder_left" in out and "shoulder_right" in out:
        out["chest"] = 0.5 * (out["shoulder_left"] + out["shoulder_right"])
    for i, j in enumerate(joints):
        if i not in used:
            out[f"bvh:{j.name}"] = pts[i]
    time = np.arange(n) * dt
    return file_recording(
        path, "bvh", time, out, units, "y", units_from=unit_how, frame_time_s=dt, dropped_frames=dropped,
        derived={
            "joints": "BVH joint origins by forward kinematics",
            "chest": "centre-shoulder point (mid-point of the shoulder joints; seed eq 3)",
        },
    )
