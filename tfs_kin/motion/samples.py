"""Small, valid example files of every supported format, written from a :class:`Recording`.

They let tests (fuzzing, the Kinect v1 reader, for which no real file is public) and users try the readers
without the real data, and double as writers (e.g. :func:`write_kinect_v1` exports the seed's 61-column text).
Each writer inverts its reader's conversion (lab frame z up, m -> the file's axes and units).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .readers import kinect_v1, uiprmd
from .readers._common import _Y_UP_TO_Z_UP
from .recording import Recording
from .synthetic import synthetic

SAMPLE_FORMATS = ("kinect-v1", "trc", "bvh", "driveline", "uiprmd-kinect", "uiprmd-vicon")


def _need(rec: Recording, names):
    missing = [n for n in names if n not in rec.joints]
    if missing:
        raise InputError(f"{rec.name}: the writer needs joints {', '.join(missing)}")


def _lab_to_y_up(p: np.ndarray) -> np.ndarray:
    return p @ _Y_UP_TO_Z_UP  # inverse of the (orthonormal) y-up -> z-up rotation


def write_kinect_v1(rec: Recording, path) -> Path:
    """The seed's Kinect v1 text: per frame time (ms) and x, y, z (mm) of the 20 points, tab-separated,
    Kinect camera axes (Y up). Points the recording lacks are taken from the nearest canonical joint
    (hand <- wrist, foot <- ankle, spine <- mid pelvis-chest, head <- chest + 0.25 m)."""
    j = dict(rec.joints)
    _need(rec, ["pelvis", "chest", "hip_left", "hip_right", "knee_left", "knee_right", "ankle_left", "ankle_right"])
    up = np.array([0.0, 0.0, 1.0])
    j.setdefault("spine", 0.5 * (j["pelvis"] + j["chest"]))
    j.setdefault("head", j["chest"] + 0.25 * up)
    for s in ("left", "right"):
        j.setdefault(f"shoulder_{s}", j["chest"])
        j.setdefault(f"elbow_{s}", j[f"shoulder_{s}"] - 0.28 * up)
        j.setdefault(f"wrist_{s}", j[f"elbow_{s}"] - 0.25 * up)
        j.setdefault(f"hand_{s}", j[f"wrist_{s}"])
        j.setdefault(f"foot_{s}", j.get(f"toe_{s}", j[f"ankle_{s}"]))
    cols = [np.round((rec.time - rec.time[0]) * 1000.0, 3)[:, None]]
    for name in kinect_v1.POINTS:
        cols.append(np.round(_lab_to_y_up(j[name]) * 1000.0, 2))
    table = np.concatenate(cols, axis=1)
    path = Path(path)
    header = "Time\t" + "\t".join(f"{n}_{a}" for n in kinect_v1.POINTS for a in "XYZ")
    np.savetxt(path, table, delimiter="\t", fmt="%.6g", header=header, comments="")
    return path


def _markers_from_joints(rec: Recording) -> dict[str, np.ndarray]:
    """Skin markers consistent with the joint-centre derivations of readers.markers (inverse regression)."""
    from .readers import markers as mk

    j = rec.joints
    hl, hr = j["hip_left"], j["hip_right"]
    z = hr - hl  # pelvis right axis
    half = 0.5 * np.linalg.norm(z, axis=1, keepdims=True)
    z = z / (2.0 * half)
    x = np.cross(np.array([0.0, 0.0, 1.0]), z) * -1.0  # anterior, horizontal
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    # invert the Harrington regression: hz = 0.33 PW + 7.3 mm; pick PD = 150 mm
    pw = (half * 1000.0 - 7.3) / 0.33 / 1000.0
    pd = 0.150
    hx = (-0.24 * pd * 1000.0 - 9.9) / 1000.0
    hy = (-0.30 * pw * 1000.0 - 10.9) / 1000.0
    origin = 0.5 * (hl + hr) - hx * x - hy * y
    right, fwd = z, x
    m = {
        "LASI": origin - 0.5 * pw * right,
        "RASI": origin + 0.5 * pw * right,
        "LPSI": origin - pd * fwd - 0.045 * right,
        "RPSI": origin - pd * fwd + 0.045 * right,
        "LKNE": j["knee_left"] - mk.KNEE_HALF_WIDTH_M * right,
        "RKNE": j["knee_right"] + mk.KNEE_HALF_WIDTH_M * right,
        "LANK": j["ankle_left"] - mk.ANKLE_HALF_WIDTH_M * right,
        "RANK": j["ankle_right"] + mk.ANKLE_HALF_WIDTH_M * right,
        "LTOE": j.get("toe_left", j["ankle_left"] + 0.12 * fwd),
        "RTOE": j.get("toe_right", j["ankle_right"] + 0.12 * fwd),
        "LHEE": j["ankle_left"] - 0.06 * fwd - [0, 0, 0.04],
        "RHEE": j["ankle_right"] - 0.06 * fwd - [0, 0, 0.04],
    }
    return m


def write_trc(rec: Recording, path, markers: dict[str, np.ndarray] | None = None) -> Path:
    """An OpenSim TRC (v4, tab-separated, metres, Y up) of ``markers`` (default: markers placed around the
    recording's lower-body joints with Camargo-style names)."""
    if markers is None:
        _need(rec, ["hip_left", "hip_right", "knee_left", "knee_right", "ankle_left", "ankle_right"])
        pig = _markers_from_joints(rec)
        rename = {
            "LASI": "L_ASIS", "RASI": "R_ASIS", "LPSI": "L_PSIS", "RPSI": "R_PSIS",
            "LKNE": "L_Knee_Lat", "RKNE": "R_Knee_Lat", "LANK": "L_Ankle_Lat", "RANK": "R_Ankle_Lat",
            "LTOE": "L_Toe_Tip", "RTOE": "R_Toe_Tip", "LHEE": "L_Heel", "RHEE": "R_Heel",
        }  # fmt: skip
        markers = {rename[k]: v for k, v in pig.items()}
    names = list(markers)
    n = rec.n_frames
    rate = rec.rate_hz
    path = Path(path)
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{rate:g}\t{rate:g}\t{n}\t{len(names)}\tm\t{rate:g}\t1\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names),
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(names))),
        "",
    ]
    data = np.concatenate([_lab_to_y_up(markers[m]) for m in names], axis=1)
    for i in range(n):
        vals = "\t".join("" if not np.isfinite(v) else f"{v:.6f}" for v in data[i])
        lines.append(f"{i + 1}\t{rec.time[i]:.6f}\t{vals}")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_bvh(path, n_frames: int = 20, frame_time_s: float = 1.0 / 30.0, tpose: bool = False, seed: int = 0) -> Path:
    """A small CMU-style BVH (centimetres, Y up): a walking-in-place skeleton with hip/knee/shoulder swings.
    With ``tpose`` a cgspeed-style integer T-pose is written as frame 0."""
    joints = [
        ("Hips", None, (0.0, 0.0, 0.0), 6),
        ("LeftUpLeg", "Hips", (9.0, -4.0, 0.0), 3),
        ("LeftLeg", "LeftUpLeg", (0.0, -42.0, 0.0), 3),
        ("LeftFoot", "LeftLeg", (0.0, -41.0, 0.0), 3),
        ("LeftToeBase", "LeftFoot", (0.0, -5.0, 12.0), 3),
        ("RightUpLeg", "Hips", (-9.0, -4.0, 0.0), 3),
        ("RightLeg", "RightUpLeg", (0.0, -42.0, 0.0), 3),
        ("RightFoot", "RightLeg", (0.0, -41.0, 0.0), 3),
        ("RightToeBase", "RightFoot", (0.0, -5.0, 12.0), 3),
        ("Spine", "Hips", (0.0, 20.0, 0.0), 3),
        ("LeftArm", "Spine", (17.0, 27.0, 0.0), 3),
        ("LeftForeArm", "LeftArm", (0.0, -29.0, 0.0), 3),
        ("LeftHand", "LeftForeArm", (0.0, -25.0, 0.0), 3),
        ("RightArm", "Spine", (-17.0, 27.0, 0.0), 3),
        ("RightForeArm", "RightArm", (0.0, -29.0, 0.0), 3),
        ("RightHand", "RightForeArm", (0.0, -25.0, 0.0), 3),
    ]
    children: dict[str | None, list[int]] = {}
    for i, (_, parent, _, _) in enumerate(joints):
        children.setdefault(parent, []).append(i)
    out = ["HIERARCHY"]

    def emit(i, depth):
        name, parent, off, nch = joints[i]
        pad = "\t" * depth
        out.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        out.append(pad + "{")
        out.append(f"{pad}\tOFFSET {off[0]:.4f} {off[1]:.4f} {off[2]:.4f}")
        rot = "Zrotation Xrotation Yrotation"
        out.append(f"{pad}\tCHANNELS {nch} " + ("Xposition Yposition Zposition " + rot if nch == 6 else rot))
        kids = children.get(name, [])
        for k in kids:
            emit(k, depth + 1)
        if not kids:
            out.append(f"{pad}\tEnd Site")
            out.append(pad + "\t{")
            out.append(f"{pad}\t\tOFFSET 0.0000 -5.0000 0.0000")
            out.append(pad + "\t}")
        out.append(pad + "}")

    emit(0, 0)
    rng = np.random.default_rng(seed)
    n_ch = sum(j[3] for j in joints)
    rows = []
    if tpose:
        t0 = np.zeros(n_ch)
        t0[1] = 92.0
        rows.append(" ".join(f"{v:.0f}" for v in t0))
    for k in range(n_frames):
        ph = 2 * np.pi * k / max(n_frames, 1)
        v = np.zeros(n_ch)
        v[:3] = (0.0, 92.0 + 2.0 * np.cos(2 * ph), 40.0 * k * frame_time_s)
        v += rng.normal(0.0, 0.5, n_ch) * (np.arange(n_ch) >= 6)
        v[6 + 1] += 25.0 * np.sin(ph)  # LeftUpLeg X rotation
        v[9 + 1] += 30.0 * (1 + np.sin(ph + 1.0))  # LeftLeg
        v[18 + 1] += -25.0 * np.sin(ph)  # RightUpLeg
        v[21 + 1] += 30.0 * (1 - np.sin(ph + 1.0))  # RightLeg
        rows.append(" ".join(f"{x:.4f}" for x in v))
    out += ["MOTION", f"Frames: {len(rows)}", f"Frame Time: {frame_time_s:.7f}", *rows]
    path = Path(path)
    path.write_text("\n".join(out) + "\n")
    return path


def write_driveline(recs: list[Recording], path) -> Path:
    """A Driveline OBP joint-centre CSV of several pitches (each recording one ``session_pitch``; right-handed:
    throwing arm / rear leg = right)."""
    lms = [
        ("rear_ankle_jc", "ankle_right"), ("rear_hip", "hip_right"), ("elbow_jc", "elbow_right"),
        ("hand_jc", "wrist_right"), ("rear_knee_jc", "knee_right"), ("shoulder_jc", "shoulder_right"),
        ("wrist_jc", "wrist_right"), ("lead_ankle_jc", "ankle_left"), ("lead_hip", "hip_left"),
        ("glove_elbow_jc", "elbow_left"), ("glove_hand_jc", "wrist_left"), ("lead_knee_jc", "knee_left"),
        ("glove_shoulder_jc", "shoulder_left"), ("glove_wrist_jc", "wrist_left"),
    ]  # fmt: skip
    header = ["session_pitch", "time"] + [f"{lm}_{a}" for lm, _ in lms for a in "xyz"] + ["BR_time"]
    lines = [",".join(header)]
    for k, rec in enumerate(recs):
        _need(rec, [j for _, j in lms])
        pid = f"{1000 + k}_{k + 1}"
        t = rec.time - rec.time[0]
        cols = np.concatenate([rec.joints[j] for _, j in lms], axis=1)
        for i in range(rec.n_frames):
            vals = ",".join(f"{v:.4f}" for v in cols[i])
            lines.append(f"{pid},{t[i]:.4f},{vals},{t[-1] * 0.8:.4f}")
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def write_uiprmd_kinect(folder, name: str = "m01_s01_e01", n_frames: int = 30, seed: int = 0) -> Path:
    """A UI-PRMD-style Kinect pair ``<folder>/Positions/<name>_positions.txt`` + ``Angles/<name>_angles.txt``
    (cm, Y up; a fixed skeleton with small random joint rotations). Returns the positions path."""
    folder = Path(folder)
    (folder / "Positions").mkdir(parents=True, exist_ok=True)
    (folder / "Angles").mkdir(parents=True, exist_ok=True)
    bones = {
        "spine": (0, 12, 0), "torso": (0, 20, 0), "neck": (0, 20, 0), "head": (0, 8, 0), "head_tip": (0, 12, 0),
        "collar_left": (7, 0, 0), "shoulder_left": (10, 0, 0), "elbow_left": (0, -28, 0),
        "wrist_left": (0, -25, 0), "collar_right": (-7, 0, 0), "shoulder_right": (-10, 0, 0),
        "elbow_right": (0, -28, 0), "wrist_right": (0, -25, 0), "hip_left": (8, -4, 0),
        "knee_left": (0, -42, 0), "ankle_left": (0, -41, 0), "toe_left": (0, -5, 12), "hip_right": (-8, -4, 0),
        "knee_right": (0, -42, 0), "ankle_right": (0, -41, 0), "toe_right": (0, -5, 12),
    }  # fmt: skip
    rng = np.random.default_rng(seed)
    pos = np.zeros((n_frames, 22, 3))
    pos[:, 0] = np.array([0.0, 90.0, 250.0]) + rng.normal(0, 0.2, (n_frames, 3))
    for j, bone in enumerate(uiprmd.KINECT_JOINTS[1:], start=1):
        pos[:, j] = bones[bone]
    ang = rng.normal(0.0, 4.0, (n_frames, 22, 3))
    p = folder / "Positions" / f"{name}_positions.txt"
    np.savetxt(p, pos.reshape(n_frames, -1), delimiter=",", fmt="%.6f")
    np.savetxt(folder / "Angles" / f"{name}_angles.txt", ang.reshape(n_frames, -1), delimiter=",", fmt="%.6f")
    return p


def write_uiprmd_vicon(rec: Recording, path) -> Path:
    """A UI-PRMD-style Vicon positions file: the 39 Plug-in Gait markers (mm, Z up) around the joints."""
    _need(rec, ["hip_left", "hip_right", "knee_left", "knee_right", "ankle_left", "ankle_right", "chest"])
    m = _markers_from_joints(rec)
    j = rec.joints
    up = np.array([0.0, 0.0, 1.0])
    right = m["RASI"] - m["LASI"]
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    fwd = -np.cross(up, right)
    sl = j.get("shoulder_left", j["chest"] - 0.18 * right)
    sr = j.get("shoulder_right", j["chest"] + 0.18 * right)
    el, er = j.get("elbow_left", sl - 0.28 * up), j.get("elbow_right", sr - 0.28 * up)
    wl, wr = j.get("wrist_left", el - 0.25 * up), j.get("wrist_right", er - 0.25 * up)
    head = j["chest"] + 0.25 * up
    m.update(
        LFHD=head + 0.08 * fwd - 0.06 * right, RFHD=head + 0.08 * fwd + 0.06 * right,
        LBHD=head - 0.08 * fwd - 0.06 * right, RBHD=head - 0.08 * fwd + 0.06 * right,
        C7=j["chest"] - 0.10 * fwd + 0.05 * up, T10=j["chest"] - 0.12 * fwd - 0.20 * up,
        CLAV=j["chest"] + 0.08 * fwd + 0.0 * up, STRN=j["chest"] + 0.10 * fwd - 0.15 * up,
        RBAK=j["chest"] - 0.12 * fwd + 0.08 * right - 0.10 * up,
        LSHO=sl + 0.045 * up, RSHO=sr + 0.045 * up, LUPA=0.5 * (sl + el) - 0.04 * right,
        RUPA=0.5 * (sr + er) + 0.04 * right, LELB=el, RELB=er, LFRM=0.5 * (el + wl), RFRM=0.5 * (er + wr),
        LWRA=wl + 0.03 * fwd, LWRB=wl - 0.03 * fwd, RWRA=wr + 0.03 * fwd, RWRB=wr - 0.03 * fwd,
        LFIN=wl - 0.08 * up, RFIN=wr - 0.08 * up, LTHI=0.5 * (j["hip_left"] + j["knee_left"]) - 0.06 * right,
        RTHI=0.5 * (j["hip_right"] + j["knee_right"]) + 0.06 * right,
        LTIB=0.5 * (j["knee_left"] + j["ankle_left"]) - 0.05 * right,
        RTIB=0.5 * (j["knee_right"] + j["ankle_right"]) + 0.05 * right,
    )  # fmt: skip
    table = np.concatenate([m[k] * 1000.0 for k in uiprmd.PIG_MARKERS], axis=1)
    path = Path(path)
    np.savetxt(path, table, delimiter=",", fmt="%.6f")
    return path


def write_sample(fmt: str, folder, *, seed: int = 0, duration_s: float = 1.0) -> Path:
    """Write a small valid file of ``fmt`` (one of :data:`SAMPLE_FORMATS`) into ``folder``; returns its path
    (for UI-PRMD Kinect, the positions file; its angles file is in the sibling ``Angles/``)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if fmt == "kinect-v1":
        rec = synthetic("gait", seed=seed, rate_hz=30.0, duration_s=duration_s)
        return write_kinect_v1(rec, folder / "kinect_v1.txt")
    if fmt == "trc":
        rec = synthetic("gait", seed=seed, rate_hz=100.0, duration_s=duration_s)
        return write_trc(rec, folder / "sample.trc")
    if fmt == "bvh":
        return write_bvh(folder / "sample.bvh", n_frames=max(3, int(30 * duration_s)), seed=seed)
    if fmt == "driveline":
        recs = [synthetic("gait", seed=seed + k, rate_hz=360.0, duration_s=0.1 * duration_s) for k in range(2)]
        return write_driveline(recs, folder / "landmarks.csv")
    if fmt == "uiprmd-kinect":
        return write_uiprmd_kinect(folder / "Kinect", n_frames=max(3, int(30 * duration_s)), seed=seed)
    if fmt == "uiprmd-vicon":
        rec = synthetic("deep-knee-bend", seed=seed, rate_hz=100.0, duration_s=duration_s)
        (folder / "Vicon" / "Positions").mkdir(parents=True, exist_ok=True)
        return write_uiprmd_vicon(rec, folder / "Vicon" / "Positions" / "m01_s01_e01_positions.txt")
    raise InputError(f"fmt {fmt!r} is not one of {', '.join(SAMPLE_FORMATS)}")
