"""Subject motion for the follow study: joint target and torso pose sampled at the control rate.

Input is a :class:`tfs_kin.motion.Recording` (``tk.motion.synthetic`` or ``tk.motion.load`` +
``tk.motion.preprocess``). The torso is what the laser sees: the ``chest`` point (centre of the shoulders
when there is no chest, the pelvis for lower-body recordings) and the torso heading, the direction normal to
the hip line (shoulder line when there are no hips), pointing forward:

    heading = atan2(-(L_x), L_y)   with L = left - right (horizontal),  i.e. L rotated by -90 deg about z.

Both are interpolated to the control rate with a C2 cubic spline (``scipy.interpolate.CubicSpline``), once,
vectorised; the heading is unwrapped before interpolation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InputError

JOINTS = ("knee", "hip", "ankle")
SIDES = ("left", "right")


@dataclass
class SubjectMotion:
    """Subject motion on the control time grid ``t`` (s, from 0): ``joint`` (N, 3) m, ``torso`` (N, 3) as
    (x m, y m, heading rad, unwrapped), ``chest`` (N, 3) m, world frame; ``skeleton`` maps joint names to
    their (M, 3) tracks at the recording's own times ``t_rec`` (for pictures)."""

    t: np.ndarray
    joint: np.ndarray
    torso: np.ndarray
    chest: np.ndarray
    joint_name: str
    torso_source: str
    t_rec: np.ndarray
    skeleton: dict

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])


def _point(rec, names):
    for n in names:
        if n in rec.joints:
            return np.asarray(rec.joints[n], dtype=float), n
    return None, None


def subject_motion(rec, joint: str = "knee", side: str = "left", dt: float = 1e-3, duration_s=None) -> SubjectMotion:
    """Sample ``rec`` at period ``dt`` (s) into a :class:`SubjectMotion` (see module doc).

    Raises :class:`~tfs_kin.errors.InputError` when the joint or the torso cannot be found, when the recording
    has gaps (NaN) or is shorter than 0.5 s.
    """
    if joint not in JOINTS or side not in SIDES:
        raise InputError(f"joint/side must be one of {JOINTS} / {SIDES}, got {joint!r}/{side!r}")
    name = f"{joint}_{side}"
    if name not in rec.joints:
        raise InputError(f"the recording has no {name!r} (has: {', '.join(sorted(rec.joints))})")
    t_rec = np.asarray(rec.time, dtype=float)
    t_rec = t_rec - t_rec[0]
    if t_rec[-1] < 0.5:
        raise InputError(f"the recording is too short to follow ({t_rec[-1]:.2f} s < 0.5 s)")
    chest, chest_name = _point(rec, ("chest",))
    if chest is None:
        sl, sr = _point(rec, ("shoulder_left",))[0], _point(rec, ("shoulder_right",))[0]
        if sl is not None and sr is not None:
            chest, chest_name = 0.5 * (sl + sr), "shoulder centre"
        else:
            chest, chest_name = _point(rec, ("pelvis",))
    if chest is None:
        raise InputError("the recording has no chest, shoulders or pelvis: nothing for the laser to see")
    left, right = _point(rec, ("hip_left",))[0], _point(rec, ("hip_right",))[0]
    if left is None or right is None:
        left, right = _point(rec, ("shoulder_left",))[0], _point(rec, ("shoulder_right",))[0]
    if left is None or right is None:
        raise InputError("the recording has neither hips nor shoulders: the torso heading is unknown")
    j = np.asarray(rec.joints[name], dtype=float)
    lr = left - right
    heading = np.unwrap(np.arctan2(-lr[:, 0], lr[:, 1]))
    for arr, what in ((j, name), (chest, chest_name), (lr, "hip line")):
        if not np.all(np.isfinite(arr)):
            raise InputError(f"the recording has gaps in {what}: fill or preprocess it first")
    end = t_rec[-1] if duration_s is None else min(t_rec[-1], float(duration_s))
    t = np.arange(0.0, end + 0.5 * dt, dt)
    t = t[t <= end]
    js = CubicSpline(t_rec, j, axis=0)(t)
    cs = CubicSpline(t_rec, chest, axis=0)(t)
    hs = CubicSpline(t_rec, heading)(t)
    torso = np.column_stack([cs[:, 0], cs[:, 1], hs])
    keep = t_rec <= end + 1e-9
    skel = {k: np.asarray(v, dtype=float)[keep] for k, v in rec.joints.items() if not k.startswith(("bvh:", "marker:"))}
    return SubjectMotion(t, js, torso, cs, name, chest_name, t_rec[keep], skel)
