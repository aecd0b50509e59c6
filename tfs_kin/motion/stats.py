"""Kinematic statistics a tracker cares about, computed the same way for real and synthetic recordings.

They back the acceptance tests (plausible segment lengths, walking speed, turns, rises, drops) and the
synthetic-versus-real table in docs/motion.md. All inputs are :class:`~tfs_kin.motion.Recording`; gaps are
bridged first (:meth:`Recording.fill_gaps`).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt

from ..errors import InputError
from .recording import Recording

SEGMENTS = {
    "thigh": ("hip", "knee"),
    "shank": ("knee", "ankle"),
    "upper_arm": ("shoulder", "elbow"),
    "forearm": ("elbow", "wrist"),
}


def _smooth(x: np.ndarray, rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass along axis 0 (for derivative-based statistics)."""
    if cutoff_hz >= 0.45 * rate_hz or x.shape[0] < 16:
        return x
    sos = butter(2, cutoff_hz, fs=rate_hz, output="sos")
    return sosfiltfilt(sos, x, axis=0, padlen=min(3 * 7, x.shape[0] - 1))


def _ready(rec: Recording) -> Recording:
    return rec.fill_gaps(max_gap_s=1.0) if rec.has_gaps else rec


def segment_lengths(rec: Recording) -> dict[str, dict[str, float]]:
    """Per segment and side present: median length (m) and relative spread (std / median) over the trial.

    Segments: thigh (hip-knee), shank (knee-ankle), upper_arm (shoulder-elbow), forearm (elbow-wrist).
    """
    rec = _ready(rec)
    out = {}
    for seg, (a, b) in SEGMENTS.items():
        for side in ("left", "right"):
            ja, jb = f"{a}_{side}", f"{b}_{side}"
            if ja in rec.joints and jb in rec.joints:
                d = np.linalg.norm(rec.joints[ja] - rec.joints[jb], axis=1)
                med = float(np.median(d))
                out[f"{seg}_{side}"] = {"median_m": med, "rel_spread": float(np.std(d) / med) if med > 0 else np.inf}
    return out


def knee_flexion_deg(rec: Recording, side: str) -> np.ndarray:
    """(N,) knee flexion (deg): 180 - the hip-knee-ankle angle, so a straight leg is 0."""
    rec = _ready(rec)
    h, k, a = (rec.joint(f"{j}_{side}") for j in ("hip", "knee", "ankle"))
    u, v = h - k, a - k
    c = np.sum(u * v, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return 180.0 - np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def facing_yaw(rec: Recording) -> np.ndarray:
    """(N,) unwrapped yaw (rad) the body faces, from the hip left-right axis: forward = left x up."""
    rec = _ready(rec)
    d = rec.joint("hip_left") - rec.joint("hip_right")
    return np.unwrap(np.arctan2(-d[:, 0], d[:, 1]))


def handedness_score(rec: Recording) -> float:
    """Mean cosine between the facing direction from the hips (left x up) and the ankle-to-toe direction.

    Close to +1 for a correctly handed (not mirrored) skeleton in a z-up frame; -1 for a mirrored one.
    Needs hip_* and toe_* (or foot_*) joints.
    """
    rec = _ready(rec)
    yaw = facing_yaw(rec)
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    cos = []
    for side in ("left", "right"):
        toe = rec.joints.get(f"toe_{side}", rec.joints.get(f"foot_{side}"))
        if toe is None:
            continue
        v = (toe - rec.joint(f"ankle_{side}"))[:, :2]
        n = np.linalg.norm(v, axis=1)
        ok = n > 1e-3
        cos.append(np.sum(v[ok] * fwd[ok], axis=1) / n[ok])
    if not cos:
        raise InputError(f"{rec.name}: no toe/foot joints for a handedness check")
    return float(np.mean(np.concatenate(cos)))


def walk_stats(rec: Recording, moving_fraction: float = 0.5) -> dict[str, float]:
    """Walking statistics from the pelvis and the legs.

    * ``speed_mps``: median horizontal pelvis speed (pelvis low-passed at 1.5 Hz) over the samples faster
      than ``moving_fraction`` x its 95th percentile (the steady part).
    * ``cadence_spm``: steps per minute: sign changes of the fore-aft ankle separation (along the walking
      direction) per minute of steady walking.
    * ``knee_excursion_deg``: mean over sides of max - min knee flexion during steady walking.
    * ``pelvis_bob_m``: 95th - 5th percentile of the vertical pelvis motion minus its 0.5 Hz trend.
    * ``knee_speed_ratio``: 95th percentile of the horizontal knee speed (knee low-passed at 6 Hz) during steady
      walking over ``speed_mps`` (mean of both sides): how fast the knee swings for the walking speed.
    * ``knee_relative_accel_mps2``: 95th percentile of the fore-aft acceleration of the knee relative to the
      pelvis, both low-passed at 3 Hz as in the seed's preprocessing (mean of both sides): what the TFS's
      horizontal axes must follow while the platform follows the torso.
    * ``turn_deg``: facing-yaw change from the first to the last 10 % of the steady (moving) samples;
      ``turn_rate_max_dps``: peak |yaw rate| with yaw low-passed at 1 Hz.
    """
    rec = _ready(rec)
    fs = rec.rate_hz
    t = rec.time
    p = rec.joint("pelvis")
    ps = _smooth(p, fs, 1.5)
    vel = np.gradient(ps[:, :2], t, axis=0)
    speed = np.linalg.norm(vel, axis=1)
    moving = speed > moving_fraction * np.percentile(speed, 95)
    out = {"speed_mps": float(np.median(speed[moving])), "moving_s": float(np.sum(np.gradient(t)[moving]))}
    if all(f"ankle_{s}" in rec.joints for s in ("left", "right")):
        heading = vel / np.maximum(speed, 1e-9)[:, None]
        sep = np.sum((rec.joint("ankle_left") - rec.joint("ankle_right"))[:, :2] * heading, axis=1)
        sep = _smooth(sep, fs, 4.0)
        s = np.sign(sep[moving])
        crossings = np.count_nonzero(s[1:] != s[:-1])
        out["cadence_spm"] = float(crossings / max(out["moving_s"], 1e-9) * 60.0)
    if all(f"{j}_{s}" in rec.joints for j in ("hip", "knee", "ankle") for s in ("left", "right")):
        exc = [np.ptp(_smooth(knee_flexion_deg(rec, s), fs, 6.0)[moving]) for s in ("left", "right")]
        out["knee_excursion_deg"] = float(np.mean(exc))
        ratio, rel_acc = [], []
        pelvis3 = _smooth(p, fs, 3.0)
        for s in ("left", "right"):
            vk = np.gradient(_smooth(rec.joint(f"knee_{s}"), fs, 6.0)[:, :2], t, axis=0)
            ratio.append(np.percentile(np.linalg.norm(vk, axis=1)[moving], 95) / out["speed_mps"])
            rel = np.sum((_smooth(rec.joint(f"knee_{s}"), fs, 3.0) - pelvis3)[:, :2] * heading, axis=1)
            rel_acc.append(np.percentile(np.abs(np.gradient(np.gradient(rel, t), t))[moving], 95))
        out["knee_speed_ratio"] = float(np.mean(ratio))
        out["knee_relative_accel_mps2"] = float(np.mean(rel_acc))
    z = p[:, 2] - _smooth(p[:, 2], fs, 0.5)
    out["pelvis_bob_m"] = float(np.percentile(z[moving], 95) - np.percentile(z[moving], 5))
    if "hip_left" in rec.joints and "hip_right" in rec.joints:
        yaw = _smooth(facing_yaw(rec), fs, 1.0)
        mv = np.flatnonzero(moving)
        n = max(1, mv.size // 10)
        out["turn_deg"] = float(np.degrees(np.mean(yaw[mv[-n:]]) - np.mean(yaw[mv[:n]])))
        out["turn_rate_max_dps"] = float(np.degrees(np.max(np.abs(np.gradient(yaw, t)))))
    return out


def speed_changes(rec: Recording, cutoff_hz: float = 1.0, rest_fraction: float = 0.1) -> list[dict[str, float]]:
    """Starts from and stops to a standstill of a walk: each 10-90 % change of the horizontal pelvis speed.

    The speed (pelvis low-passed at ``cutoff_hz``, 1 Hz: the stride-frequency surge filtered out) is split at
    its 50 % crossings of the peak; a start is counted when the speed before it falls below ``rest_fraction``
    of the peak that follows it (a standstill), a stop when it falls to that fraction after its peak. Each
    entry: ``kind`` ("start" / "stop"), ``peak_mps``, ``t_10_90_s`` (time from 10 % to 90 % of the peak, or
    from 90 % to 10 % for a stop) and ``mean_accel_mps2`` (0.8 peak / that time). A walk that starts or ends
    in motion (most CMU trials) has none.
    """
    rec = _ready(rec)
    t = rec.time
    ps = _smooth(rec.joint("pelvis")[:, :2], rec.rate_hz, cutoff_hz)
    speed = np.linalg.norm(np.gradient(ps, t, axis=0), axis=1)
    top = float(np.max(speed))
    if top <= 0.0:
        return []
    above = speed > 0.5 * top
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    bounds = np.concatenate([[0], edges + 1, [speed.size]])
    out = []
    for e in edges:
        rising = bool(above[e + 1])
        # the plateau this change belongs to: the segment after a rise, before a fall
        pairs = zip(bounds[:-1], bounds[1:], strict=True)
        seg = next((a, b) for a, b in pairs if (a == e + 1 if rising else b == e + 1))
        peak = float(np.max(speed[seg[0] : seg[1]]))
        lo, hi = rest_fraction * peak, 0.9 * peak
        if rising:
            i10 = e
            while i10 > 0 and speed[i10] > lo:
                i10 -= 1
            if speed[i10] > lo:
                continue  # the walk starts in motion
            i90 = e
            while i90 < speed.size - 1 and speed[i90] < hi:
                i90 += 1
            dt = t[i90] - t[i10]
        else:
            i10 = e
            while i10 < speed.size - 1 and speed[i10] > lo:
                i10 += 1
            if speed[i10] > lo:
                continue  # the walk ends in motion
            i90 = e
            while i90 > 0 and speed[i90] < hi:
                i90 -= 1
            dt = t[i10] - t[i90]
        out.append({"kind": "start" if rising else "stop", "peak_mps": peak, "t_10_90_s": float(dt),
                    "mean_accel_mps2": float(0.8 * peak / max(dt, 1e-9))})
    return out


def rise_stats(rec: Recording, joint: str = "pelvis") -> dict[str, float]:
    """Vertical excursion of ``joint`` (m): ``rise_m`` = late max - early min (sit-to-stand, step up),
    ``drop_m`` = start height - min (squat), ``peak_vertical_speed_mps``, and the time of the 50 % crossing."""
    rec = _ready(rec)
    z = rec.joint(joint)[:, 2]
    zs = _smooth(z, rec.rate_hz, 4.0)
    n = max(1, len(z) // 10)
    start = float(np.median(zs[:n]))
    end = float(np.median(zs[-n:]))
    vz = np.gradient(zs, rec.time)
    half = 0.5 * (start + end)
    crossing = np.flatnonzero(np.diff(np.sign(zs - half)) != 0)
    return {
        "start_m": start,
        "end_m": end,
        "rise_m": float(end - start),
        "drop_m": float(start - np.min(zs)),
        "range_m": float(np.ptp(zs)),
        "peak_vertical_speed_mps": float(np.max(np.abs(vz))),
        "t_half_s": float(rec.time[crossing[0]] - rec.time[0]) if crossing.size else float("nan"),
    }


def peak_speed_mps(rec: Recording, joint: str, cutoff_hz: float = 20.0) -> float:
    """Peak 3-D speed of ``joint`` (m/s), position low-passed at ``cutoff_hz`` before differentiating."""
    rec = _ready(rec)
    p = _smooth(rec.joint(joint), rec.rate_hz, cutoff_hz)
    return float(np.max(np.linalg.norm(np.gradient(p, rec.time, axis=0), axis=1)))
