"""Joint centres from skin-marker sets (OpenSim TRC, Vicon Plug-in Gait), lab frame, metres.

Derivations (documented in docs/motion.md):

* pelvis: mean of the ASIS and PSIS markers present.
* hip joint centres: the Harrington et al. (2007, J. Biomech. 40:595) regression in the pelvis frame, origin at
  the mid-ASIS point, x anterior, y superior, z right: x = -0.24 PD - 9.9 mm, y = -0.30 PW - 10.9 mm,
  z = +-(0.33 PW + 7.3 mm), PW = inter-ASIS distance, PD = mid-ASIS to mid-PSIS distance.
* knee / ankle centres: the lateral marker moved medially, along the pelvis left-right axis, by half a knee /
  ankle width (``KNEE_HALF_WIDTH_M``, ``ANKLE_HALF_WIDTH_M``: assumptions, no medial markers in these sets).
* shoulder: the acromion marker moved down the trunk axis by ``SHOULDER_DROP_M`` (assumption).
* elbow: the lateral-epicondyle marker; wrist: the mid-point of the two wrist-bar markers.
* chest: the centre-shoulder point (mid-point of the shoulder centres), the seed's x_s/g of eq 3.
"""

from __future__ import annotations

import numpy as np

#: assumption: half of a typical adult knee width (~100 mm) -- no medial knee marker in these sets
KNEE_HALF_WIDTH_M = 0.050
#: assumption: half of a typical adult ankle (malleolar) width (~70 mm)
ANKLE_HALF_WIDTH_M = 0.035
#: assumption: shoulder joint centre below the acromion marker along the trunk axis
SHOULDER_DROP_M = 0.045


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n


def pelvis_frame(lasis, rasis, lpsis, rpsis):
    """Pelvis axes per sample: (origin mid-ASIS, x anterior, y superior, z right) and PW, PD (m)."""
    mid_asis = 0.5 * (lasis + rasis)
    mid_psis = 0.5 * (lpsis + rpsis)
    z = _unit(rasis - lasis)
    fwd = mid_asis - mid_psis
    x = _unit(fwd - np.sum(fwd * z, axis=-1, keepdims=True) * z)
    y = np.cross(z, x)
    pw = np.linalg.norm(rasis - lasis, axis=-1)
    pd = np.linalg.norm(fwd, axis=-1)
    return mid_asis, x, y, z, pw, pd


def harrington_hips(lasis, rasis, lpsis, rpsis):
    """Left and right hip joint centres (N, 3) from the four pelvis markers (m), Harrington 2007."""
    o, x, y, z, pw, pd = pelvis_frame(lasis, rasis, lpsis, rpsis)
    pw_mm, pd_mm = pw * 1000.0, pd * 1000.0
    hx = (-0.24 * pd_mm - 9.9) / 1000.0
    hy = (-0.30 * pw_mm - 10.9) / 1000.0
    hz = (0.33 * pw_mm + 7.3) / 1000.0
    base = o + hx[:, None] * x + hy[:, None] * y
    return base - hz[:, None] * z, base + hz[:, None] * z


def lower_body(m: dict[str, np.ndarray], names: dict[str, str]) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Canonical lower-body joints from markers.

    ``names`` maps roles (LASI, RASI, LPSI, RPSI, LKNE, RKNE, LANK, RANK, optional LTOE/RTOE/LHEE/RHEE) to
    marker names in ``m``. Returns the joints and a {joint: derivation} dict for the metadata.
    """
    la, ra, lp, rp = (m[names[k]] for k in ("LASI", "RASI", "LPSI", "RPSI"))
    hip_l, hip_r = harrington_hips(la, ra, lp, rp)
    _, _, _, right_axis, _, _ = pelvis_frame(la, ra, lp, rp)
    out = {
        "pelvis": 0.25 * (la + ra + lp + rp),
        "hip_left": hip_l,
        "hip_right": hip_r,
        # lateral markers: the left one moves towards +right, the right one towards -right
        "knee_left": m[names["LKNE"]] + KNEE_HALF_WIDTH_M * right_axis,
        "knee_right": m[names["RKNE"]] - KNEE_HALF_WIDTH_M * right_axis,
        "ankle_left": m[names["LANK"]] + ANKLE_HALF_WIDTH_M * right_axis,
        "ankle_right": m[names["RANK"]] - ANKLE_HALF_WIDTH_M * right_axis,
    }
    for role, joint in (("LTOE", "toe_left"), ("RTOE", "toe_right"), ("LHEE", "heel_left"), ("RHEE", "heel_right")):
        if role in names and names[role] in m:
            out[joint] = m[names[role]]
    derived = {
        "pelvis": "mean of the ASIS and PSIS markers",
        "hip_*": "Harrington et al. 2007 regression from ASIS/PSIS",
        "knee_*": f"lateral knee marker moved medially {KNEE_HALF_WIDTH_M} m along the pelvis axis",
        "ankle_*": f"lateral ankle marker moved medially {ANKLE_HALF_WIDTH_M} m along the pelvis axis",
    }
    return out, derived


def upper_body(m: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Canonical upper-body joints from Plug-in Gait upper-body markers (C7, T10, CLAV, STRN, *SHO, *ELB,
    *WRA, *WRB)."""
    top = 0.5 * (m["C7"] + m["CLAV"])
    low = 0.5 * (m["T10"] + m["STRN"])
    up = _unit(top - low)
    out = {}
    for s, p in (("left", "L"), ("right", "R")):
        out[f"shoulder_{s}"] = m[p + "SHO"] - SHOULDER_DROP_M * up
        out[f"elbow_{s}"] = m[p + "ELB"]
        out[f"wrist_{s}"] = 0.5 * (m[p + "WRA"] + m[p + "WRB"])
    out["chest"] = 0.5 * (out["shoulder_left"] + out["shoulder_right"])
    out["head"] = 0.25 * (m["LFHD"] + m["RFHD"] + m["LBHD"] + m["RBHD"])
    derived = {
        "shoulder_*": f"acromion marker moved {SHOULDER_DROP_M} m down the trunk axis",
        "elbow_*": "lateral epicondyle marker",
        "wrist_*": "mid-point of the two wrist-bar markers",
        "chest": "centre-shoulder point (mid-point of the shoulder centres; seed eq 3)",
    }
    return out, derived
