"""Synthetic human motion: the embedded default input (SPEC section 4 activities, heights 60 / 66 / 76 in).

The model is kinematic and small on purpose (docs/motion.md, "Synthetic model"):

* Body: segment lengths are fixed fractions of the stature H (Drillis-Contini proportions as tabulated by
  Winter, *Biomechanics and Motor Control of Human Movement*): hip height 0.530 H, knee 0.285 H, ankle 0.039 H,
  shoulder 0.818 H, upper arm 0.186 H, forearm 0.146 H; hip-centre spacing 0.105 H and shoulder-centre spacing
  0.200 H (assumptions for joint centres rather than bony breadths).
* Every pose is built from a pelvis trajectory, a heading, two ankle trajectories and a trunk lean; in stance
  each knee follows by two-link inverse kinematics (thigh and shank of fixed length, knee bending forward), so
  segment lengths are exact and knee flexion emerges from the geometry.
* Gait: a gait phase advances at the stride frequency; each foot is planted at heel strike a fixed fraction of
  the stride ahead of its hip, stays planted through stance (60 % of the stride) and rolls onto the toes. In
  swing the leg moves by its joint angles (thigh and knee splines through the normal-gait swing peaks, see
  :func:`_swing_legs`) to the next footfall. The pelvis bobs twice per stride (lowest at double support)
  and sways toward the stance leg; arms swing against the legs. Walks start from and end at a standstill.
* Curvilinear walks follow a path of given curvature (arc, S-curve, turn of any angle); walking speed drops in
  tight turns so the lateral acceleration stays below ``lateral_accel_mps2`` (assumption: 2 m/s^2).
* Chair rise, deep knee bend, step up / down: pelvis and ankle key frames blended with minimum-jerk profiles,
  timed as the seed describes (step up: the leg of interest goes onto the first step after 1 s, the other leg
  is on the top step at 2.5 s, the leg of interest rests on the top step 420 mm higher after 5 s -- 7.3).

``seed`` draws small subject-to-subject variations (speed, cadence, depth, timing) and optional marker noise;
the same arguments give bit-identical output. The tests compare its statistics with the real recordings.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.interpolate import CubicSpline

from ..errors import InputError
from ..params import INCH
from ..validation import choice, finite_scalar
from .recording import Recording

ACTIVITIES = ("gait", "curvilinear-walk", "chair-rise", "deep-knee-bend", "step-up", "step-down")
HEIGHTS_IN = (60.0, 66.0, 76.0)
#: statures (inches) the generator accepts: its anthropometric scaling is meant for adults of 48..84 in
HEIGHT_RANGE_IN = (48.0, 84.0)
PATHS = ("straight", "arc", "s-curve", "turn")

# stature fractions (Winter / Drillis-Contini) and joint-centre spacings (assumptions, see module doc)
_F = {
    "hip": 0.530,
    "knee": 0.285,
    "ankle": 0.039,
    "shoulder": 0.818,
    "upper_arm": 0.186,
    "forearm": 0.146,
    "hip_spacing": 0.105,
    "shoulder_spacing": 0.200,
    "foot": 0.110,
    "head": 0.110,
}


class Body:
    """Segment lengths (m) of a subject of stature ``height_m``."""

    def __init__(self, height_m: float):
        h = height_m
        self.height_m = h
        self.thigh = (_F["hip"] - _F["knee"]) * h
        self.shank = (_F["knee"] - _F["ankle"]) * h
        self.ankle_z = _F["ankle"] * h
        self.hip_half = 0.5 * _F["hip_spacing"] * h
        self.shoulder_half = 0.5 * _F["shoulder_spacing"] * h
        self.trunk = (_F["shoulder"] - _F["hip"]) * h
        self.upper_arm = _F["upper_arm"] * h
        self.forearm = _F["forearm"] * h
        self.foot = _F["foot"] * h
        self.head = _F["head"] * h

    def hip_to_ankle(self, knee_flexion_rad: float) -> float:
        """Hip-ankle distance (m) at a knee flexion: law of cosines."""
        a, b = self.thigh, self.shank
        return float(np.sqrt(a * a + b * b + 2 * a * b * np.cos(knee_flexion_rad)))


# ----------------------------------------------------------------------------------------- small helpers
def _minjerk(u):
    """Minimum-jerk blend 10u^3 - 15u^4 + 6u^5 of u clipped to [0, 1] (zero velocity and acceleration at ends)."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u)


def _ramp(t, t0, t1):
    return _minjerk((t - t0) / max(t1 - t0, 1e-9))


def _keyframes(t, times, values):
    """Piecewise minimum-jerk interpolation through key frames (holds outside); values (K,) or (K, d)."""
    values = np.asarray(values, dtype=float)
    out = np.repeat(values[:1], t.size, axis=0) if values.ndim > 1 else np.full(t.size, values[0])
    for k in range(1, len(times)):
        w = _ramp(t, times[k - 1], times[k])
        step = values[k] - values[k - 1]
        out = out + (w[:, None] * step if values.ndim > 1 else w * step)
    return out


def _heading_frame(psi):
    """Forward (N, 3) and left (N, 3) unit vectors for headings psi (N,)."""
    c, s = np.cos(psi), np.sin(psi)
    z = np.zeros_like(psi)
    return np.stack([c, s, z], axis=1), np.stack([-s, c, z], axis=1)


#: smallest knee flexion of the IK (deg) and width of its smooth saturation (m of hip-ankle distance).
#: Assumption: a standing or terminal-stance knee keeps ~5 deg of flexion (Winter's gait data show 3-8 deg)
_KNEE_MIN_FLEX_DEG = 5.0
_KNEE_SOFT_M = 0.002
#: stride phase at which the swing foot starts moving forward (heel-off, rolling over the toes): assumption
_PUSH_OFF_U = 0.45


def _knee_ik(hip, ankle, forward, thigh, shank):
    """Knee positions (N, 3) for hips and ankles: two-link IK in the plane of hip, ankle and ``forward``.

    Unreachable ankles (farther than thigh + shank) are pulled in along the hip-ankle line: the returned
    ankle is the reachable one. Returns (knee, ankle)."""
    d_vec = ankle - hip
    d = np.linalg.norm(d_vec, axis=1)
    # the leg never locks straight: the hip-ankle distance is saturated smoothly (softplus of width
    # _KNEE_SOFT_M) below its length at _KNEE_MIN_FLEX_DEG of flexion. A hard clip at full reach made the knee
    # leave the hip-ankle line with an unbounded rate (dh/dd ~ cot(flexion / 2)), i.e. jump in one frame
    reach = math.sqrt(thigh * thigh + shank * shank + 2.0 * thigh * shank * math.cos(math.radians(_KNEE_MIN_FLEX_DEG)))
    short = abs(thigh - shank) + 1e-9
    dc = np.clip(reach - _KNEE_SOFT_M * np.logaddexp(0.0, (reach - d) / _KNEE_SOFT_M), short, reach)
    e = d_vec / np.maximum(d, 1e-12)[:, None]
    ankle = hip + e * dc[:, None]
    x = (thigh * thigh - shank * shank + dc * dc) / (2.0 * dc)
    h = np.sqrt(np.maximum(thigh * thigh - x * x, 0.0))
    fp = forward - np.sum(forward * e, axis=1, keepdims=True) * e
    fp /= np.maximum(np.linalg.norm(fp, axis=1, keepdims=True), 1e-12)
    return hip + x[:, None] * e + h[:, None] * fp, ankle


#: stride phases of toe-off and of the peak swing knee flexion (normal gait: ~60 % and ~72 %, Winter)
_TOE_OFF_U = 0.6
_PEAK_KNEE_U = 0.72
#: swing peak of the thigh flexion (~85 % of the stride) and its retraction before heel strike (~3 deg), and the
#: foot's clearance when the shank passes under the knee (assumptions from normal-gait curves, Winter)
_PEAK_HIP_U = 0.85
_HIP_RETRACT_RAD = math.radians(3.0)
_SWING_CLEARANCE_M = 0.01
#: the cadence reaches its steady value in this fraction of the speed ramp (and starts falling this long
#: before the walk ends); assumption: the step rate settles within the first two steps of gait initiation
_CADENCE_LEAD = 0.5
#: how far an angle-driven swing may dip below the ankle's floor height before it is rejected (m): the
#: clamped splines may land a few hundredths of a millimetre low
_FLOOR_TOL_M = 5e-4


def _leg_angles(hip, knee, ankle, fwd):
    """Sagittal thigh angle theta (rad, from the downward vertical, forward +), knee flexion phi (rad) and the
    lateral offsets (m, along the heading's left) of knee and ankle from the hip, per sample."""
    up = np.array([0.0, 0.0, 1.0])
    left = np.cross(up, fwd)
    th, sh = knee - hip, ankle - knee
    theta = np.arctan2(np.sum(th * fwd, axis=1), -th[:, 2])
    sigma = np.arctan2(np.sum(sh * fwd, axis=1), -sh[:, 2])
    return theta, theta - sigma, np.sum(th * left, axis=1), np.sum((ankle - hip) * left, axis=1)


def _swing_legs(t, phase, hip, knee, ankle, fwd, body, peak_knee_rad):
    """Replace each swing phase (stride phase u in [_TOE_OFF_U, 1)) of one leg by joint-angle motion.

    The planted-foot construction (ankle path + two-link IK) is realistic in stance but not in swing, where an
    ankle path of its own makes the knee flick forward late in swing (measured knee speed 2.5 x walking speed
    vs 2.0-2.3 in the real walks, knee-to-pelvis acceleration 1.5 x). In swing the leg moves by its angles
    instead, as a person's does: the thigh angle theta(t) is the cubic Hermite between its toe-off and
    heel-strike values and rates (from the IK solution either side), and the knee flexion phi(t) the clamped
    cubic spline through toe-off, the swing peak ``peak_knee_rad`` (per sample) at u = _PEAK_KNEE_U, and heel strike
    (scipy.interpolate). Knee and ankle follow by forward kinematics in the vertical plane of the heading; their
    small lateral offsets (pelvis sway) are blended between the two ends. Segment lengths stay exact, and the
    foot lands where the IK put it, so stance is unchanged. A swing whose angle motion would put the ankle more
    than _FLOOR_TOL_M below the floor keeps the ankle-path construction (none in the shipped walks; tests).
    """
    theta, phi, lat_k, lat_a = _leg_angles(hip, knee, ankle, fwd)
    u = phase - np.floor(phase)
    in_swing = u >= _TOE_OFF_U
    knee, ankle = knee.copy(), ankle.copy()
    up = np.array([0.0, 0.0, 1.0])
    left = np.cross(up, fwd)
    idx = np.flatnonzero(in_swing)
    if idx.size == 0:
        return knee, ankle
    breaks = np.flatnonzero(np.diff(idx) > 1)
    for seg in np.split(idx, breaks + 1):
        a, b = seg[0] - 1, seg[-1] + 1  # last stance sample before, first stance sample after
        if a < 1 or b >= t.size - 1:
            continue  # a swing cut by the recording's ends keeps the ankle-path construction
        ta, tb = t[a], t[b]
        rate = lambda x, i: (x[i + 1] - x[i - 1]) / (t[i + 1] - t[i - 1])  # noqa: E731
        ts = t[a : b + 1]
        # the thigh: flexes to its swing peak at u = _PEAK_HIP_U and retracts a little onto the footfall; the peak
        # is at least what lets the shank pass under the knee with the foot _SWING_CLEARANCE_M above the floor
        tq = ta + (tb - ta) * (_PEAK_HIP_U - _TOE_OFF_U) / (1.0 - _TOE_OFF_U)
        hz = float(np.interp(tq, t, hip[:, 2]))
        c = (hz - body.ankle_z - _SWING_CLEARANCE_M - body.shank) / body.thigh
        clear = math.acos(min(max(c, -1.0), 1.0))
        tpk = max(theta[b] + _HIP_RETRACT_RAD, clear + math.radians(2.0))
        ends = ((1, rate(theta, a)), (1, rate(theta, b)))
        th = CubicSpline([ta, tq, tb], [theta[a], tpk, theta[b]], bc_type=ends)(ts)
        # the swing peak: at u = _PEAK_KNEE_U of this stride, never below either end's flexion
        tp = ta + (tb - ta) * (_PEAK_KNEE_U - _TOE_OFF_U) / (1.0 - _TOE_OFF_U)
        pk = max(float(np.interp(tp, t, peak_knee_rad)), phi[a], phi[b])
        ph = CubicSpline([ta, tp, tb], [phi[a], pk, phi[b]], bc_type=((1, rate(phi, a)), (1, rate(phi, b))))(ts)
        w = _minjerk((ts - ta) / (tb - ta))
        lk = lat_k[a] + w * (lat_k[b] - lat_k[a])
        la = lat_a[a] + w * (lat_a[b] - lat_a[a])
        f, lf = fwd[a : b + 1], left[a : b + 1]
        # each segment leans sideways by the angle its lateral offset gives, so its length stays exact
        sk = np.clip(lk / body.thigh, -1.0, 1.0)
        ss = np.clip((la - lk) / body.shank, -1.0, 1.0)
        ck, cs = np.sqrt(1.0 - sk * sk), np.sqrt(1.0 - ss * ss)
        sg = th - ph
        d1 = ck[:, None] * (np.sin(th)[:, None] * f - np.cos(th)[:, None] * up) + sk[:, None] * lf
        d2 = cs[:, None] * (np.sin(sg)[:, None] * f - np.cos(sg)[:, None] * up) + ss[:, None] * lf
        k_new = hip[a : b + 1] + body.thigh * d1
        a_new = k_new + body.shank * d2
        if np.min(a_new[:, 2]) < body.ankle_z - _FLOOR_TOL_M:
            # a swing this short and flat (the last strides of a walk slowing to a stop) cannot pass the shank
            # under the knee without the foot going through the floor: keep the ankle-path construction
            continue
        knee[a + 1 : b] = k_new[1:-1]
        ankle[a + 1 : b] = a_new[1:-1]
    return knee, ankle


def _assemble(body, pelvis, psi, ankle_l, ankle_r, lean, arm_l, arm_r, elbow_flex, sway_yaw=None, swing=None):
    """All joints from pelvis (N, 3), heading psi (N,), ankles, trunk lean (rad, forward +) and arm angles.

    ``swing``: optional ``(t, phase_left, phase_right, peak_knee_rad (N,))`` of a walk: the swing phases of the legs
    are then driven by joint angles (:func:`_swing_legs`) instead of the ankle path."""
    fwd, left = _heading_frame(psi)
    up = np.array([0.0, 0.0, 1.0])
    # pelvis / trunk axial rotation about the heading (counter-rotating)
    left_p = _heading_frame(psi + sway_yaw)[1] if sway_yaw is not None else left
    hip_l = pelvis + body.hip_half * left_p
    hip_r = pelvis - body.hip_half * left_p
    knee_l, ankle_l = _knee_ik(hip_l, ankle_l, fwd, body.thigh, body.shank)
    knee_r, ankle_r = _knee_ik(hip_r, ankle_r, fwd, body.thigh, body.shank)
    if swing is not None:
        t_s, ph_l, ph_r, peak = swing
        knee_l, ankle_l = _swing_legs(t_s, ph_l, hip_l, knee_l, ankle_l, fwd, body, peak)
        knee_r, ankle_r = _swing_legs(t_s, ph_r, hip_r, knee_r, ankle_r, fwd, body, peak)
    trunk_dir = np.sin(lean)[:, None] * fwd + np.cos(lean)[:, None] * up
    chest = pelvis + body.trunk * trunk_dir
    fwd_t, left_t = _heading_frame(psi - sway_yaw) if sway_yaw is not None else (fwd, left)
    sh_l = chest + body.shoulder_half * left_t
    sh_r = chest - body.shoulder_half * left_t
    joints = {
        "pelvis": pelvis,
        "hip_left": hip_l,
        "hip_right": hip_r,
        "knee_left": knee_l,
        "knee_right": knee_r,
        "ankle_left": ankle_l,
        "ankle_right": ankle_r,
        "toe_left": ankle_l + body.foot * fwd - 0.6 * body.ankle_z * up,
        "toe_right": ankle_r + body.foot * fwd - 0.6 * body.ankle_z * up,
        "chest": chest,
        "shoulder_left": sh_l,
        "shoulder_right": sh_r,
        "head": chest + body.head * trunk_dir,
    }
    for side, sh, a in (("left", sh_l, arm_l), ("right", sh_r, arm_r)):
        ua = np.sin(a)[:, None] * fwd - np.cos(a)[:, None] * up
        b = a + elbow_flex
        fa = np.sin(b)[:, None] * fwd - np.cos(b)[:, None] * up
        el = sh + body.upper_arm * ua
        joints[f"elbow_{side}"] = el
        joints[f"wrist_{side}"] = el + body.forearm * fa
    return joints


# ----------------------------------------------------------------------------------------- paths
def _curvature(s, path, curvature_per_m, turn_deg, lead_in_m, turn_radius_m, s_period_m):
    k = np.zeros_like(s)
    if path == "arc":
        k[s >= lead_in_m] = curvature_per_m
        if turn_deg is not None:
            arc = np.radians(abs(turn_deg)) / max(abs(curvature_per_m), 1e-9)
            k[s >= lead_in_m + arc] = 0.0
    elif path == "s-curve":
        on = s >= lead_in_m
        # heading = A sin(2 pi (s - s0) / P): swings both ways about the initial direction, A = kappa0 P / 2 pi
        k[on] = curvature_per_m * np.cos(2.0 * np.pi * (s[on] - lead_in_m) / s_period_m)
    elif path == "turn":
        angle = np.radians(90.0 if turn_deg is None else turn_deg)
        arc = abs(angle) * turn_radius_m
        on = (s >= lead_in_m) & (s < lead_in_m + arc)
        k[on] = np.sign(angle) / turn_radius_m
    return k


def _smooth_over(x, n):
    if n <= 1:
        return x
    kern = np.hanning(2 * n + 1)
    kern /= kern.sum()
    pad = np.concatenate([np.full(n, x[0]), x, np.full(n, x[-1])])
    return np.convolve(pad, kern, mode="valid")


# ----------------------------------------------------------------------------------------- walking
def _walk(t, body, rng, opts):
    h = body.height_m
    v0 = opts["speed_mps"] * (1.0 + 0.04 * rng.standard_normal())
    cadence = opts["cadence_spm"] * (1.0 + 0.03 * rng.standard_normal())
    f0 = cadence / 120.0  # strides per second
    stand, ramp = opts["stand_s"], opts["ramp_s"]
    T = t[-1]
    r = _ramp(t, stand, stand + ramp) * (1.0 - _ramp(t, T - stand - ramp, T - stand))
    # cadence leads the speed: a person starting to walk reaches a near-normal step rate within the first
    # steps while the step length grows (and keeps stepping while slowing to a stop). With the cadence tied to
    # the speed the start leg stayed planted through the whole speed ramp and the hip ran past it until the leg
    # locked straight (knee-to-pelvis acceleration 80-90 m/s^2 at ramps of 1.4-1.8 s, measured)
    lead = _CADENCE_LEAD * ramp
    rc = _ramp(t, stand, stand + lead) * (1.0 - _ramp(t, T - stand - lead, T - stand))
    # path on a fine arc-length grid
    length = v0 * T + 2.0
    ds = 0.005
    s_grid = np.arange(0.0, length + ds, ds)
    kappa = _curvature(
        s_grid,
        opts["path"],
        opts["curvature_per_m"],
        opts["turn_deg"],
        opts["lead_in_m"],
        opts["turn_radius_m"],
        opts["s_period_m"],
    )
    kappa = _smooth_over(kappa, int(0.25 / ds))  # curvature rises over ~0.5 m (no heading kinks)
    psi_s = cumulative_trapezoid(kappa, s_grid, initial=0.0)
    x_s = cumulative_trapezoid(np.cos(psi_s), s_grid, initial=0.0)
    y_s = cumulative_trapezoid(np.sin(psi_s), s_grid, initial=0.0)
    a_lat = opts["lateral_accel_mps2"]
    v_path = np.minimum(v0, np.sqrt(a_lat / np.maximum(np.abs(kappa), 1e-9)))
    v_path = _smooth_over(v_path, int(0.5 / ds))
    # time integration of s(t) on the output grid (fine enough: <= 1/60 s steps, speeds vary slowly)
    s = np.zeros_like(t)
    for i in range(1, t.size):
        vi = np.interp(s[i - 1], s_grid, v_path) * 0.5 * (r[i] + r[i - 1])
        s[i] = s[i - 1] + vi * (t[i] - t[i - 1])
    v_eff = np.interp(s, s_grid, v_path) * r
    psi = np.interp(s, s_grid, psi_s)
    pxy = np.stack([np.interp(s, s_grid, x_s), np.interp(s, s_grid, y_s)], axis=1)
    amp = np.sqrt(np.clip(v_eff / v0, 0.0, 1.0))  # step length ~ sqrt(speed)
    # step rate ~ sqrt(speed) along the path, but ramped by the cadence profile (comment above)
    v_course = np.interp(s, s_grid, v_path)
    freq = f0 * np.sqrt(np.clip(np.maximum(rc, r) * v_course / v0, 0.0, 1.0))
    phase_l = cumulative_trapezoid(freq, t, initial=0.0)
    fwd, left = _heading_frame(psi)
    # pelvis: bob (lowest at double support) and sway toward the stance leg
    z0 = body.ankle_z + body.hip_to_ankle(np.radians(opts["stance_knee_deg"]))
    bob = opts["bob_m"] * (h / 1.676) * amp * (0.5 + 0.5 * np.cos(4.0 * np.pi * phase_l))
    sway = opts["sway_m"] * amp * np.cos(2.0 * np.pi * (phase_l - 0.3))
    pelvis = np.column_stack([pxy, z0 - bob]) + sway[:, None] * left
    lead = opts["heel_strike_lead"]
    ankles = {}
    side_l = opts["side"] == "left"
    for side, offset, lat in (("left", 0.0, +1.0), ("right", 0.5, -1.0)):
        ph = phase_l + offset
        hip = np.column_stack([pxy, np.zeros(t.size)]) + lat * body.hip_half * left
        k_now = np.floor(ph).astype(int)
        # footfalls: initial stance position, then one per heel strike (phase crossing an integer)
        k_first = int(np.floor(ph[0]))
        k_last = int(np.floor(ph[-1]))
        ahead0 = opts["start_lead_m"] if (side == "left") == side_l else 0.0
        falls = {k_first: hip[0] + ahead0 * fwd[0]}
        for k in range(k_first + 1, k_last + 2):
            if k <= k_last:
                # the foot lands where the hip will pass over it at u = lead of the new stride: lead x stride
                # ahead at a steady speed; while the walker speeds up, as far ahead as the hip really travels
                # (a footfall set from the stride at heel strike let the hip outrun the planted foot until the
                # leg locked straight: knee accelerations of 40-60 m/s^2 at ramps of 1.1-1.5 s, measured)
                i = min(int(np.searchsorted(ph, k + lead)), t.size - 1)
                falls[k] = hip[i]
            else:  # pending footfall after the end: under the final hip
                falls[k] = hip[-1]
        u = ph - k_now  # phase within the stride, 0 = heel strike
        start = np.array([falls[k] for k in k_now])
        nxt = np.array([falls[k + 1] for k in k_now])
        swing_u = np.clip((u - 0.6) / 0.4, 0.0, 1.0)
        # the foot's forward travel starts at heel-off in pre-swing (u = _PUSH_OFF_U, rolling over the toes)
        # and ends at heel strike, so its peak speed stays near the 2.5-3.5 x walking speed of real swing
        w = _minjerk((u - _PUSH_OFF_U) / (1.0 - _PUSH_OFF_U))
        pos = start + w[:, None] * (nxt - start)
        # ankle height: heel rise late in stance, swing clearance (scaled by amplitude)
        lift = opts["heel_rise_m"] * _minjerk((u - 0.35) / 0.25) * (u < 0.6)
        lift = lift + (u >= 0.6) * (
            opts["heel_rise_m"] * (1.0 - _minjerk(swing_u / 0.5)) + opts["clearance_m"] * np.sin(np.pi * swing_u) ** 2
        )
        pos[:, 2] = body.ankle_z + lift * amp
        ankles[side] = pos
    arm = np.radians(opts["arm_swing_deg"]) * amp
    arm_l = -arm * np.cos(2.0 * np.pi * phase_l)
    elbow = np.radians(opts["elbow_deg"]) + 0.5 * arm * (1.0 - np.cos(2.0 * np.pi * phase_l))
    yaw_sway = np.radians(opts["pelvis_rotation_deg"]) * amp * np.cos(2.0 * np.pi * phase_l)
    lean = np.full(t.size, np.radians(opts["lean_deg"])) * amp
    peak = np.radians(opts["swing_knee_deg"]) * amp  # shorter, slower strides flex the knee less
    swing = (t, phase_l, phase_l + 0.5, peak)
    joints = _assemble(body, pelvis, psi, ankles["left"], ankles["right"], lean, arm_l, -arm_l, elbow, yaw_sway,
                       swing=swing)  # fmt: skip
    extra = {"heading_rad": psi, "path_s_m": s, "speed_mps": v_eff, "phase_left": phase_l}
    return joints, extra


# ----------------------------------------------------------------------------------------- in-place activities
def _standing_pelvis_z(body, knee_deg=3.0):
    return body.ankle_z + body.hip_to_ankle(np.radians(knee_deg))


def _static_arms(t, deg=8.0, elbow=15.0):
    a = np.full(t.size, np.radians(deg))
    return a, a, np.full(t.size, np.radians(elbow))


def _chair_rise(t, body, rng, opts):
    h = body.height_m
    seat_hip = opts["seat_height_frac"] * h * (1.0 + 0.02 * rng.standard_normal())
    z_stand = _standing_pelvis_z(body)
    t0 = opts["sit_s"]
    T = opts["rise_s"] * (1.0 + 0.05 * rng.standard_normal())
    # seated: ankles under the knees (shank vertical), hips a thigh length behind the knees
    knee_x = 0.0
    hip_x_seated = knee_x - np.sqrt(max(body.thigh**2 - (seat_hip - (body.ankle_z + body.shank)) ** 2, 0.0))
    ankle_x = knee_x + 0.015 * h  # feet a little in front of the knees
    times = [t0, t0 + 0.35 * T, t0 + T]
    px = _keyframes(t, times, [hip_x_seated, hip_x_seated + 0.25 * (ankle_x - hip_x_seated), ankle_x - 0.02])
    pz = _keyframes(t, [t0 + 0.25 * T, t0 + T], [seat_hip, z_stand])
    lean = _keyframes(t, [t0, t0 + 0.4 * T, t0 + T], np.radians([10.0, opts["lean_max_deg"], 2.0]))
    zeros = np.zeros(t.size)
    pelvis = np.column_stack([px, zeros, pz])
    ank = np.column_stack([np.full(t.size, ankle_x), zeros, np.full(t.size, body.ankle_z)])
    arms = _static_arms(t, deg=20.0, elbow=40.0)
    j = _assemble(
        body, pelvis, zeros, ank + [0, body.hip_half, 0], ank - [0, body.hip_half, 0], lean, *arms, sway_yaw=None
    )
    return j, {"heading_rad": zeros}


def _deep_knee_bend(t, body, rng, opts):
    h = body.height_m
    z_stand = _standing_pelvis_z(body)
    z_low = opts["squat_hip_frac"] * h * (1.0 + 0.03 * rng.standard_normal())
    back = -opts["squat_back_frac"] * h
    t0 = opts["stand_s"]
    T = opts["down_s"]
    times = [t0, t0 + T]
    vals_z, vals_x, vals_l = [z_stand, z_low], [0.0, back], [np.radians(3.0), np.radians(opts["lean_max_deg"])]
    if opts["return_up"]:
        times += [t0 + T + opts["hold_s"], t0 + 2 * T + opts["hold_s"]]
        vals_z += [z_low, z_stand]
        vals_x += [back, 0.0]
        vals_l += [vals_l[1], vals_l[0]]
    zeros = np.zeros(t.size)
    pelvis = np.column_stack([_keyframes(t, times, vals_x), zeros, _keyframes(t, times, vals_z)])
    lean = _keyframes(t, times, vals_l)
    ank = np.column_stack([zeros + 0.0, zeros, np.full(t.size, body.ankle_z)])
    arm = _keyframes(t, times, np.radians([10.0, 80.0] + ([80.0, 10.0] if opts["return_up"] else [])))
    j = _assemble(
        body,
        pelvis,
        zeros,
        ank + [0, body.hip_half, 0],
        ank - [0, body.hip_half, 0],
        lean,
        arm,
        arm,
        np.full(t.size, np.radians(10.0)),
    )
    return j, {"heading_rad": zeros}


def _stairs(t, body, rng, opts, up: bool):
    rise, tread = opts["rise_m"], opts["tread_m"]
    n = 2  # two steps: first step and top step (seed 7.3: 420 mm over two rises)
    total = n * rise
    z_stand = _standing_pelvis_z(body, 5.0)
    clear = opts["clearance_m"]
    lead_side = opts["side"]
    other = "right" if lead_side == "left" else "left"
    jit = 1.0 + 0.03 * float(np.clip(rng.standard_normal(), -1.5, 1.5))  # keeps the seed's 5 s end
    # foot events: (side, t_start, t_end, x_end, z_end); the leg of interest leads (seed 7.3 timing)
    if up:
        start = {lead_side: (0.05, 0.0), other: (0.0, 0.0)}
        events = [
            (lead_side, 0.4, 1.0, tread + 0.05, rise),
            (other, 1.3, 2.5, 2 * tread, 2 * rise),
            (lead_side, 2.7, 4.6, 2 * tread + 0.02, 2 * rise),
        ]
        pel = ([0.0, 1.0, 2.5, 4.8], [0.02, tread * 0.6, 1.5 * tread, 2 * tread], [0.0, 0.0, rise, total])
    else:
        start = {lead_side: (0.05, total), other: (0.0, total)}
        events = [
            (lead_side, 0.4, 1.0, tread + 0.05, rise),
            (other, 1.3, 2.8, 2 * tread, 0.0),
            (lead_side, 3.0, 4.6, 2 * tread + 0.02, 0.0),
        ]
        pel = ([0.0, 1.0, 2.8, 4.8], [0.02, tread * 0.8, 1.6 * tread, 2 * tread], [total, rise, rise * 0.5, 0.0])
    ankles = {}
    for side in (lead_side, other):
        x0, z0 = start[side]
        x = np.full(t.size, x0)
        z = np.full(t.size, z0)
        lift = np.zeros(t.size)
        for s_, ta, tb, xe, ze in events:
            if s_ != side:
                continue
            ta, tb = ta * jit, tb * jit
            w = _ramp(t, ta, tb)
            x = x + w * (xe - x0)
            z = z + w * (ze - z0)
            u = np.clip((t - ta) / (tb - ta), 0.0, 1.0)
            top = max(ze, z0) - min(ze, z0)
            # swing clearance above the straight blend (the foot clears the step edge)
            lift = lift + (clear + 0.5 * top) * np.sin(np.pi * u) ** 2
            x0, z0 = xe, ze
        lat = body.hip_half if side == "left" else -body.hip_half
        ankles[side] = np.column_stack([x, np.full(t.size, lat), body.ankle_z + z + lift])
    ptimes = [tt * jit for tt in pel[0]]
    px = _keyframes(t, ptimes, pel[1])
    pz = z_stand + _keyframes(t, ptimes, pel[2]) - opts["dip_m"] * np.sin(np.pi * np.clip(t / (ptimes[-1]), 0, 1)) ** 2
    zeros = np.zeros(t.size)
    pelvis = np.column_stack([px, zeros, pz])
    lean = np.full(t.size, np.radians(8.0 if up else 3.0))
    arms = _static_arms(t)
    j = _assemble(body, pelvis, zeros, ankles["left"], ankles["right"], lean, *arms)
    return j, {"heading_rad": zeros}


# ----------------------------------------------------------------------------------------- public entry
_DEFAULTS = {
    "common": {"rate_hz": 120.0, "noise_m": 0.0, "side": "left"},
    "walk": {
        "speed_mps": None,  # default from stature (Froude scaling of 1.30 m/s at 66 in)
        "cadence_spm": None,  # default from stature (110 steps/min at 66 in, ~ 1/sqrt(leg length))
        "stand_s": 0.5,
        #: minimum-jerk speed ramp of the start and of the stop (s). 2.5 s: the speed's 10-90 % change then
        #: takes 1.30 s (measured as tfs_kin.motion.stats.speed_changes measures it), the mean of the level-walk
        #: starts and stops recorded in ../shared (CMU 83_29 start 0.97 s, Camargo start 1.94 s and stop
        #: 1.05 s; docs/motion.md), and the peak acceleration is 0.98 m/s^2 at 1.31 m/s, like the seed's
        #: measured walk (~1 m/s^2 for ~1 s, section 5.3). The first version's 1.2 s (0.73 s, 1.7-2.3 x the
        #: recorded accelerations) was an assumption
        "ramp_s": 2.5,
        "path": "straight",
        "curvature_per_m": 0.5,
        "turn_deg": None,
        "lead_in_m": 1.5,
        "turn_radius_m": 0.5,
        "s_period_m": 6.0,
        "lateral_accel_mps2": 2.0,
        "stance_knee_deg": 10.0,
        "swing_knee_deg": 67.0,
        "bob_m": 0.040,
        "sway_m": 0.020,
        "heel_strike_lead": 0.27,
        "heel_rise_m": 0.06,
        "clearance_m": 0.13,
        "start_lead_m": 0.08,
        "arm_swing_deg": 18.0,
        "elbow_deg": 20.0,
        "pelvis_rotation_deg": 4.0,
        "lean_deg": 3.0,
    },
    "chair-rise": {"seat_height_frac": 0.28, "sit_s": 1.0, "rise_s": 1.9, "lean_max_deg": 40.0},
    "deep-knee-bend": {
        "squat_hip_frac": 0.23,
        "squat_back_frac": 0.14,
        "stand_s": 0.8,
        "down_s": 2.5,
        "hold_s": 1.0,
        "return_up": False,
        "lean_max_deg": 35.0,
    },
    "stairs": {"rise_m": 0.21, "tread_m": 0.28, "clearance_m": 0.05, "dip_m": 0.02},
}
_DURATION = {
    "gait": 10.0,  # stand 0.5 s, start 2.5 s, ~4 s (3.7 strides) of steady walking, stop 2.5 s, stand 0.5 s
    "curvilinear-walk": 12.0,
    "chair-rise": 4.5,
    "deep-knee-bend": 4.5,
    "step-up": 5.5,
    "step-down": 5.5,
}


def synthetic(activity: str, height_in: float = 66, seed: int = 0, **options) -> Recording:
    """A synthetic recording of ``activity`` for a subject ``height_in`` inches tall (SPEC section 11).

    Args:
        activity: one of :data:`ACTIVITIES`.
        height_in: stature in inches (the seed's subjects: 60, 66, 76; any value in 48..84 is accepted).
        seed: seeds the subject variation and the optional noise; same arguments -> bit-identical output.
        **options: ``duration_s``, ``rate_hz`` (120), ``noise_m`` (white noise per coordinate, 0), ``side``
            (leg of interest, ``"left"``). Walks: ``speed_mps``, ``cadence_spm``, ``path`` (``"straight"``,
            ``"arc"``, ``"s-curve"``, ``"turn"``), ``curvature_per_m`` (arcs / S-curve peak, 1/m),
            ``turn_deg`` (arc or turn angle, + = left), ``turn_radius_m``, ``lead_in_m``, ``s_period_m``,
            ``lateral_accel_mps2``. Chair rise: ``seat_height_frac``, ``rise_s``. Deep knee bend:
            ``squat_hip_frac``, ``down_s``, ``return_up``. Stairs: ``rise_m`` (0.21), ``tread_m``.

    Returns a :class:`Recording` in the activity frame (start pelvis above the origin, walking along +x,
    floor z = 0; the bottom of the stairs for step up / down), with ``source["format"] == "synthetic"`` and
    the planned heading in ``source["heading_rad"]``.
    """
    choice(activity, "activity", ACTIVITIES)
    hin = finite_scalar(height_in, "height_in", positive=True)
    if not HEIGHT_RANGE_IN[0] <= hin <= HEIGHT_RANGE_IN[1]:
        raise InputError(f"height_in must be within {HEIGHT_RANGE_IN[0]:g}..{HEIGHT_RANGE_IN[1]:g} inches, got {hin}")
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    group = {"gait": "walk", "curvilinear-walk": "walk", "step-up": "stairs", "step-down": "stairs"}.get(
        activity, activity
    )
    opts = {**_DEFAULTS["common"], **_DEFAULTS[group], "duration_s": _DURATION[activity]}
    if activity == "curvilinear-walk":
        opts["path"] = "s-curve"
    unknown = set(options) - set(opts)
    if unknown:
        raise InputError(f"synthetic({activity!r}): unknown option(s) {', '.join(sorted(unknown))}")
    opts.update(options)
    body = Body(hin * INCH)
    if group == "walk":
        choice(opts["path"], "path", PATHS)
        leg = body.thigh + body.shank
        leg66 = 0.491 * 66 * INCH
        if opts["speed_mps"] is None:
            opts["speed_mps"] = 1.30 * np.sqrt(leg / leg66)
        if opts["cadence_spm"] is None:
            opts["cadence_spm"] = 110.0 * np.sqrt(leg66 / leg)
        finite_scalar(opts["speed_mps"], "speed_mps", positive=True)
        finite_scalar(opts["cadence_spm"], "cadence_spm", positive=True)
    choice(opts["side"], "side", ("left", "right"))
    rate = finite_scalar(opts["rate_hz"], "rate_hz", positive=True)
    dur = finite_scalar(opts["duration_s"], "duration_s", positive=True)
    if dur * rate < 10:
        raise InputError("duration_s * rate_hz must give at least 10 samples")
    t = np.arange(int(np.floor(dur * rate)) + 1) / rate
    rng = np.random.default_rng(int(seed))
    if group == "walk":
        joints, extra = _walk(t, body, rng, opts)
    elif activity == "chair-rise":
        joints, extra = _chair_rise(t, body, rng, opts)
    elif activity == "deep-knee-bend":
        joints, extra = _deep_knee_bend(t, body, rng, opts)
    else:
        joints, extra = _stairs(t, body, rng, opts, up=activity == "step-up")
    noise = finite_scalar(opts["noise_m"], "noise_m", nonnegative=True)
    if noise > 0:
        joints = {k: v + noise * rng.standard_normal(v.shape) for k, v in joints.items()}
    meta_opts = {k: (float(v) if isinstance(v, np.floating) else v) for k, v in opts.items()}
    return Recording(
        time=t,
        joints=joints,
        name=f"synthetic-{activity}-{hin:g}in-seed{seed}",
        source={
            "format": "synthetic",
            "activity": activity,
            "height_in": hin,
            "height_m": body.height_m,
            "seed": int(seed),
            "options": meta_opts,
            "units": "m",
            "up_axis": "z",
            "heading_rad": extra["heading_rad"],
            "side_of_interest": opts["side"],
        },
    )
