"""The seed's man model (Table 8), its seven pitch keyframes and the eq 116 interpolation.

Forward kinematics T_man(q_man) = A_LAnkle A_LKnee A_HipZ A_HipX A_(theta=90) A_HipY A_(theta=-90) A_RShoX
A_(theta=90) with standard DH links A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) (eq 91); rows and lengths
from :data:`tfs_kin.params.MAN_MODEL` (inches -> m). q_man = (LAnkle, LKnee, HipZ, HipX, HipY, RShoX), rad.

Frame 0 is at the left (stance) ankle. Reading the table at q_man = 0 the model stands upright with x0 up,
z0 to the man's left (the 3.5 in and 8 in offsets go to -z0, towards his right) and y0 = z0 x x0 forward. The
study works in a z-up *lab* frame with x forward and y left: :data:`LAB_FROM_MAN0` maps frame 0 into it.
Joint meaning at this reading: LAnkle and LKnee turn about the lateral axis (shank and thigh inclination),
HipZ about the forward axis (side lean), HipX about the lateral axis (trunk flexion, + forward), HipY about
the trunk's long axis (trunk rotation, + to the left, i.e. towards home plate for a right-hander in the set
position), RShoX about the shoulder line (the 15.5 in segment points up at 0, + swings it forward).

The robot base sits at A_Offset = [[0, 1, 0, x], [-1, 0, 0, y], [0, 0, 1, z], [0, 0, 0, 1]] in frame 0
(Section 9.5): its z axis (the j1 axis) along z0, i.e. the arm lies horizontally beside the man. The seed
derived x, y, z from a figure without printing them; :data:`SEED_OFFSET_M` is our estimate (assumption).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..params import DEG, MAN_MODEL

__all__ = [
    "KEYFRAMES",
    "KEYFRAME_NAMES",
    "LAB_FROM_MAN0",
    "SEED_OFFSET_M",
    "ManPitch",
    "a_offset",
    "dh",
    "interpolate_keyframes",
    "man_frames",
    "man_pitch",
    "t_man",
]

#: lab (x forward, y left, z up) <- man frame 0 (x0 up, y0 forward, z0 left)
LAB_FROM_MAN0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])

#: the seven pitch positions of Section 9.3 (Dillman et al. 1993 event breakdown)
KEYFRAME_NAMES = (
    "rest",
    "max_knee_height",
    "stride_foot_contact",
    "max_external_rotation",
    "release",
    "max_internal_rotation",
    "follow_through",
)

#: Our keyframe joint values q_man (deg) and event times (s). The seed does not print its values. Sources for
#: the angles (adult/college pitchers, means rounded): lead-knee flexion ~50 deg at foot contact and ~40 deg at
#: release, trunk forward tilt ~35 deg at release and ~50 deg late in follow-through, trunk rotation of
#: ~100-110 deg from the closed set position to release (Fleisig et al. 1999, J Biomech 32:1371; Escamilla et
#: al. 1998, J Appl Biomech 14:1; Dillman, Fleisig & Andrews 1993, JOSPT 18:402). The single-axis arm (RShoX)
#: follows the humerus elevation in the trunk's sagittal plane: hanging (180) at rest, behind and level with
#: the shoulder at foot contact (270), laid back at maximum external rotation (290), overhead-forward at
#: release (420 = 60 past vertical, forward), and down across the body at follow-through (520). Times follow
#: the phase durations of Dillman 1993 (stride ~0.5 s, foot contact to release ~0.145 s, release to MIR
#: ~0.035 s) and agree with the Driveline event times shipped with the real recordings.
#:          LAnkle  LKnee  HipZ  HipX  HipY  RShoX   t (s)
KEYFRAMES = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 180.0, 0.00],  # rest: upright, closed (facing +x), arm hanging
        [-5.0, 20.0, 5.0, -5.0, -15.0, 170.0, 0.60],  # max knee height: slight coil away from the target
        [25.0, -50.0, -10.0, 10.0, 10.0, 270.0, 1.10],  # stride foot contact: lead knee 50 flexed
        [30.0, -45.0, -15.0, 20.0, 55.0, 290.0, 1.21],  # max external rotation: trunk rotating, arm laid back
        [30.0, -40.0, -20.0, 35.0, 100.0, 420.0, 1.245],  # release: trunk 35 fwd, ~100 rotated
        [28.0, -35.0, -20.0, 45.0, 110.0, 470.0, 1.28],  # max internal rotation
        [20.0, -30.0, -15.0, 50.0, 115.0, 520.0, 1.60],  # follow-through: trunk over the lead leg
    ]
)

#: Assumption: A_Offset translation (m) in frame 0. The arm lies beside the man (base on his right, 0.9 m
#: lateral), its j1 axis pointing at him, at 1.3 m up the x0 (height) axis, 0.15 m forward.
SEED_OFFSET_M = (1.30, 0.15, -1.20)


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH link transform A = Rz(theta) Tz(d) Tx(a) Rx(alpha) (eq 91), 4 x 4."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
    )


def man_frames(q_man) -> list[np.ndarray]:
    """The nine cumulative transforms (frame 0 -> after each Table 8 row), 4 x 4 each, m."""
    q = np.asarray(q_man, dtype=float).reshape(-1)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise InputError(f"q_man: expected 6 finite joint angles (rad), got shape {np.shape(q_man)}")
    u = MAN_MODEL.length_unit_m
    T = np.eye(4)
    out = []
    k = 0
    for theta, d, a, alpha in MAN_MODEL.rows:
        if isinstance(theta, str):
            th = q[k]
            k += 1
        else:
            th = float(theta) * DEG
        T = T @ dh(th, d * u, a * u, alpha * DEG)
        out.append(T)
    return out


def t_man(q_man) -> np.ndarray:
    """T_man(q_man): bracket attachment pose in frame 0 (4 x 4, m), Section 9.5."""
    return man_frames(q_man)[-1]


def a_offset(x: float, y: float, z: float) -> np.ndarray:
    """A_Offset (Section 9.5): robot DH base frame in the man's frame 0, rotation [[0,1,0],[-1,0,0],[0,0,1]]."""
    return np.array([[0.0, 1.0, 0.0, x], [-1.0, 0.0, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]])


def interpolate_keyframes(keyframes=KEYFRAMES, step: int | None = None, rate_hz: float | None = 360.0):
    """Eq 116: M_(n,i) = M_n + (M_(n+1) - M_n) i / step between consecutive keyframes (linear in joint space).

    ``step`` gives the seed's form (``step`` samples per segment, ``(n_key - 1) step + 1`` rows, eq 117); with
    ``rate_hz`` instead the segments are sampled at that rate between the keyframe times (last column).
    Returns (t (N,) s, q_man (N, 6) rad, segment index (N,) of the keyframe each sample starts from).
    """
    K = np.asarray(keyframes, dtype=float)
    if K.ndim != 2 or K.shape[1] != 7 or K.shape[0] < 2 or not np.all(np.isfinite(K)):
        raise InputError(f"keyframes: expected (n >= 2, 7) finite rows (6 angles in deg + time), got {K.shape}")
    if not np.all(np.diff(K[:, 6]) > 0.0):
        raise InputError("keyframes: times must be strictly increasing")
    qs, ts, seg = [], [], []
    for n in range(K.shape[0] - 1):
        if step is not None:
            if int(step) != step or step < 1:
                raise InputError(f"step: expected a positive integer, got {step!r}")
            frac = np.arange(int(step)) / float(step)
        else:
            if rate_hz is None or not rate_hz > 0.0:
                raise InputError("interpolate_keyframes: give step or a positive rate_hz")
            dur = K[n + 1, 6] - K[n, 6]
            m = max(1, int(round(dur * rate_hz)))
            frac = np.arange(m) / float(m)
        qs.append(K[n, :6] + np.outer(frac, K[n + 1, :6] - K[n, :6]))
        ts.append(K[n, 6] + frac * (K[n + 1, 6] - K[n, 6]))
        seg.append(np.full(frac.size, n))
    qs.append(K[-1:, :6])
    ts.append(K[-1:, 6])
    seg.append(np.array([K.shape[0] - 1]))
    t = np.concatenate(ts)
    if step is not None:  # the seed's form has no clock: one unit per segment
        t = np.concatenate(
            [n + np.arange(int(step)) / float(step) for n in range(K.shape[0] - 1)] + [[K.shape[0] - 1.0]]
        )
    return t, np.vstack(qs) * DEG, np.concatenate(seg)


@dataclass
class ManPitch:
    """The man-model pitch in the lab frame: target poses, times, phases and the seed's base placement."""

    time: np.ndarray  # (N,) s
    q_man: np.ndarray  # (N, 6) rad
    targets: list  # N pin.SE3: bracket attachment pose (T_man) in the lab frame
    shoulder: np.ndarray  # (N, 3) right shoulder centre, lab frame
    phase: np.ndarray  # (N,) int index into KEYFRAME_NAMES (segment start)
    base_lab: pin.SE3  # the seed's robot base (A_Offset) in the lab frame
    skeleton: list  # N lists of (3,) points: ankle, knee, hip, shoulder-base, shoulder, bracket


def man_pitch(rate_hz: float = 360.0, offset_m=SEED_OFFSET_M, keyframes=KEYFRAMES) -> ManPitch:
    """Interpolate the keyframes (eq 116) and evaluate T_man in the lab frame for every sample."""
    t, Q, seg = interpolate_keyframes(keyframes, rate_hz=rate_hz)
    L = np.eye(4)
    L[:3, :3] = LAB_FROM_MAN0
    targets, shoulder, skel = [], [], []
    for q in Q:
        F = man_frames(q)
        T = L @ F[-1]
        targets.append(pin.SE3(T[:3, :3].copy(), T[:3, 3].copy()))
        pts = [L[:3, 3]] + [(L @ F[i])[:3, 3] for i in (0, 1, 5, 6, 8)]
        shoulder.append(pts[4])
        skel.append(pts)
    B = L @ a_offset(*offset_m)
    return ManPitch(t, Q, targets, np.array(shoulder), seg, pin.SE3(B[:3, :3].copy(), B[:3, 3].copy()), skel)
