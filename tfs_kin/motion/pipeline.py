"""The seed's preprocessing pipeline (SPEC section 4; seed section 4.3), one function per step.

1. :func:`to_activity_frame` -- origin at the initial hip (pelvis) position, x along the activity direction
   (direction of progression, or the initial heading for turning walks, or the body's facing for activities
   in place), optional final rotation about z (90 deg for the anterior-posterior hip set-up).
2. :func:`relative_to_reference` -- optional: joints relative to the centre shoulder (chest) horizontally, for axis-only
   tests with the platform locked.
3. :func:`resample` -- every coordinate independently to 60 Hz by a cubic spline with zero end derivatives
   (``scipy.interpolate.CubicSpline(bc_type="clamped")``).
4. :func:`lowpass` -- Butterworth low-pass at 3 Hz, applied forwards and backwards
   (``scipy.signal.sosfiltfilt``: zero phase, so the joint is not delayed; the magnitude response is the
   filter's squared, i.e. 0.5 at the cut-off) with even extension at the ends (keeps the zero end slopes).

All steps are linear in the positions and the frame change is a constant rigid motion, so they commute; the
order above is the seed's.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

from ..errors import InputError
from ..params import RATES
from ..validation import choice, finite_scalar
from .recording import DEFAULT_MAX_GAP_S, Recording

FRAME_MODES = ("auto", "progression", "heading", "facing", "none")
#: default seed filter order: "a first order, low pass filter ... a simple Butterworth filter" (4.3)
DEFAULT_FILTER_ORDER = 1


def _rotz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _facing_yaw(rec: Recording, window_s: float) -> float:
    """Circular mean over the first ``window_s`` of the yaw the body faces (forward = left x up)."""
    for a, b in (("hip_left", "hip_right"), ("shoulder_left", "shoulder_right")):
        if a in rec.joints and b in rec.joints:
            n = max(1, int(np.searchsorted(rec.time, rec.time[0] + window_s)))
            d = (rec.joints[a] - rec.joints[b])[:n, :2]
            d = d[np.all(np.isfinite(d), axis=1)]
            if d.size == 0:
                continue
            yaw = np.arctan2(-d[:, 0], d[:, 1])
            return float(np.arctan2(np.mean(np.sin(yaw)), np.mean(np.cos(yaw))))
    raise InputError(f"{rec.name}: no hip or shoulder pair to find the facing direction")


def activity_axes(
    rec: Recording,
    frame: str = "auto",
    *,
    origin_joint: str = "pelvis",
    heading_distance_m: float = 1.0,
    facing_window_s: float = 0.5,
) -> tuple[np.ndarray, float, str]:
    """Origin (3,) (horizontal position of ``origin_joint`` at the first sample, z = 0) and the yaw (rad) of
    the activity x axis, plus the mode used.

    * ``progression``: the chord from the first to the last pelvis position.
    * ``heading``: the chord from the start to where the pelvis is first ``heading_distance_m`` away (the
      initial heading; right for turning walks).
    * ``facing``: the body's facing direction over the first ``facing_window_s`` (activities in place).
    * ``auto``: ``heading`` if the pelvis travels ``heading_distance_m`` or more, else ``facing``.
    * ``none``: yaw 0 (origin shift only).
    """
    choice(frame, "frame", FRAME_MODES)
    p = rec.joint(origin_joint)
    ok = np.all(np.isfinite(p), axis=1)
    if not ok.any():
        raise InputError(f"{rec.name}: {origin_joint} has no valid sample")
    p = p[ok]
    origin = np.array([p[0, 0], p[0, 1], 0.0])
    dist = np.linalg.norm(p[:, :2] - p[0, :2], axis=1)
    mode = frame
    if mode == "auto":
        mode = "heading" if dist.max() >= heading_distance_m else "facing"
    if mode == "none":
        return origin, 0.0, mode
    if mode == "progression":
        d = p[-1, :2] - p[0, :2]
        if np.hypot(*d) < 1e-6:
            raise InputError(f"{rec.name}: no net progression; use frame='facing'")
        return origin, float(np.arctan2(d[1], d[0])), mode
    if mode == "heading":
        far = np.flatnonzero(dist >= heading_distance_m)
        if far.size == 0:
            raise InputError(f"{rec.name}: pelvis never {heading_distance_m} m from the start; use frame='facing'")
        d = p[far[0], :2] - p[0, :2]
        return origin, float(np.arctan2(d[1], d[0])), mode
    return origin, _facing_yaw(rec, facing_window_s), mode


def to_activity_frame(
    rec: Recording,
    frame: str = "auto",
    *,
    rotate_deg: float = 0.0,
    origin_joint: str = "pelvis",
    origin_z: str = "floor",
    heading_distance_m: float = 1.0,
) -> Recording:
    """Express every joint in the activity frame: p' = Rz(rotate) Rz(-yaw) (p - origin).

    ``origin_z="floor"`` keeps heights above the floor (the vertical axes need them); ``"hip"`` subtracts the
    initial pelvis height too, as the seed did with Kinect data whose floor was unknown.
    """
    rot = finite_scalar(rotate_deg, "rotate_deg")
    choice(origin_z, "origin_z", ("floor", "hip"))
    origin, yaw, mode = activity_axes(rec, frame, origin_joint=origin_joint, heading_distance_m=heading_distance_m)
    if origin_z == "hip":
        z = rec.joint(origin_joint)[:, 2]
        origin[2] = z[np.isfinite(z)][0]
    R = _rotz(np.radians(rot)) @ _rotz(-yaw)
    joints = {k: (v - origin) @ R.T for k, v in rec.joints.items()}
    return rec.replace(
        joints=joints,
        source={
            "activity_frame": {
                "mode": mode,
                "origin_m": origin.tolist(),
                "yaw_rad": yaw,
                "rotate_deg": rot,
                "origin_z": origin_z,
            }
        },
    )


def relative_to_reference(rec: Recording, reference: str = "chest") -> Recording:
    """Joints relative to ``reference`` (default the centre shoulder) in the horizontal plane; heights kept.

    The seed's "stationary" mode: the horizontal axes only have ~800 mm of travel, so for axis-only tests the
    joint is taken relative to the shoulder the lasers track (section 4.3, Figures 21-22).
    """
    ref = rec.joint(reference)
    shift = np.zeros_like(ref)
    shift[:, :2] = ref[:, :2]
    return rec.replace(joints={k: v - shift for k, v in rec.joints.items()}, source={"stationary_reference": reference})


def resample(rec: Recording, rate_hz: float = RATES.motion_resample_hz) -> Recording:
    """Every coordinate on a uniform grid t = k / rate_hz (k = 0, 1, ... while t <= duration), time rebased
    to 0, by a clamped cubic spline (first derivative zero at both ends; ``CubicSpline(bc_type="clamped")``).

    The recording must have no gaps (call :meth:`Recording.fill_gaps` first; :func:`preprocess` does).
    """
    fs = finite_scalar(rate_hz, "rate_hz", positive=True)
    if rec.has_gaps:
        raise InputError(f"{rec.name}: resample needs a gap-free recording; call fill_gaps() first")
    names = list(rec.joints)
    t = rec.time - rec.time[0]
    Y = np.concatenate([rec.joints[n] for n in names], axis=1)
    spline = CubicSpline(t, Y, axis=0, bc_type="clamped")
    n_out = int(np.floor(t[-1] * fs + 1e-9)) + 1
    if n_out < 2:
        raise InputError(f"{rec.name}: {rec.duration_s:.3g} s is too short to resample at {fs} Hz")
    tn = np.arange(n_out) / fs
    Yn = spline(tn)
    joints = {n: Yn[:, 3 * i : 3 * i + 3] for i, n in enumerate(names)}
    return rec.replace(
        time=tn,
        joints=joints,
        source={"resampled_hz": fs, "time_offset_s": float(rec.time[0] + rec.source.get("time_offset_s", 0.0))},
    )


def lowpass(rec: Recording, cutoff_hz: float = RATES.motion_cutoff_hz, order: int = DEFAULT_FILTER_ORDER) -> Recording:
    """Zero-phase Butterworth low-pass of every coordinate: ``sosfiltfilt(butter(order, cutoff_hz))``.

    The forward-backward pass squares the magnitude: |H(f)|^2 = 1 / (1 + (f / f_c)^(2 order)) for the
    analogue prototype (bilinear transform with pre-warping, so the -6 dB point is exactly ``cutoff_hz``).
    Ends are extended evenly (mirror), which keeps zero end slopes zero. Needs a uniform time grid.
    """
    fc = finite_scalar(cutoff_hz, "cutoff_hz", positive=True)
    if not isinstance(order, int | np.integer) or order < 1 or order > 8:
        raise InputError(f"order must be an integer 1..8, got {order!r}")
    dt = np.diff(rec.time)
    if np.ptp(dt) > 1e-6 * np.mean(dt):
        raise InputError(f"{rec.name}: lowpass needs uniform sampling; resample() first")
    fs = 1.0 / float(np.mean(dt))
    if fc >= 0.5 * fs:
        raise InputError(f"cutoff_hz {fc} must be below the Nyquist frequency {0.5 * fs:.4g} Hz")
    if rec.has_gaps:
        raise InputError(f"{rec.name}: lowpass needs a gap-free recording; call fill_gaps() first")
    sos = butter(int(order), fc, btype="low", fs=fs, output="sos")
    names = list(rec.joints)
    Y = np.concatenate([rec.joints[n] for n in names], axis=1)
    padlen = min(3 * (2 * len(sos) + 1) * 4, Y.shape[0] - 1)
    Yf = sosfiltfilt(sos, Y, axis=0, padtype="even", padlen=padlen)
    joints = {n: Yf[:, 3 * i : 3 * i + 3] for i, n in enumerate(names)}
    return rec.replace(joints=joints, source={"lowpass": {"cutoff_hz": fc, "order": int(order), "zero_phase": True}})


def preprocess(
    rec: Recording,
    rate_hz: float = RATES.motion_resample_hz,
    cutoff_hz: float | None = RATES.motion_cutoff_hz,
    *,
    frame: str = "auto",
    rotate_90: bool = False,
    rotate_deg: float | None = None,
    stationary: bool = False,
    reference: str = "chest",
    order: int = DEFAULT_FILTER_ORDER,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    origin_z: str = "floor",
    keep_raw: bool = False,
) -> Recording:
    """The seed pipeline (SPEC section 4): a new recording, ``rate_hz`` uniform samples from t = 0.

    Steps: bridge gaps up to ``max_gap_s`` (:meth:`Recording.fill_gaps`, longer gaps raise) ->
    :func:`to_activity_frame` (``frame``, ``rotate_90`` = the 90 deg rotation about z for the
    anterior-posterior hip set-up, or any ``rotate_deg``) -> :func:`relative_to_reference` if ``stationary``
    (joints relative to ``reference`` horizontally) -> :func:`resample` (clamped cubic spline) ->
    :func:`lowpass` (``cutoff_hz``; ``None`` skips it). Raw marker channels (``marker:*``) are dropped unless
    ``keep_raw``.
    """
    if not isinstance(rec, Recording):
        raise InputError(f"rec: expected a Recording, got {type(rec).__name__}")
    max_gap_s = finite_scalar(max_gap_s, "max_gap_s", nonnegative=True)  # checked even when nothing is missing
    if not keep_raw:
        kept = {k: v for k, v in rec.joints.items() if not k.startswith("marker:")}
        if kept and len(kept) != len(rec.joints):
            rec = rec.replace(joints=kept)
    if rec.has_gaps:
        rec = rec.fill_gaps(max_gap_s)
    rot = 90.0 if rotate_90 else 0.0
    if rotate_deg is not None:
        rot = finite_scalar(rotate_deg, "rotate_deg")
    out = to_activity_frame(rec, frame, rotate_deg=rot, origin_z=origin_z)
    if stationary:
        out = relative_to_reference(out, reference)
    out = resample(out, rate_hz)
    if cutoff_hz is not None:
        out = lowpass(out, cutoff_hz, order)
    return out.replace(source={"pipeline": "seed-4.3"})
