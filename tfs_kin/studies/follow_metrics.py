"""SPEC section 9 metrics of a follow run, from the recorded time series (vectorised).

* joint error: offset of the joint (truth) from the beam centre in the detector image plane, base-x and z
  components and norm (``tfs_kin.metrics.error_stats_mm``);
* subject error: chest standoff error along the laser line; heading error of the platform to the torso;
* alignment: max |rx - lx| and |rz - lz|;
* effort: max |u| per channel in % of the amplifier limit, and the time spent saturated;
* travel: horizontal range used and the smallest margin to the hard travel;
* steering: peak steer rate and acceleration; rigid-body consistency (slip) residual;
* ``joint_error_tracked_max_mm``: the joint error on the ticks where the camera tracks the joint (not coasting
  across a dropout or an occlusion), and ``camera_coasting_s``;
* ``constraint_violations``: ticks on which a hard limit was broken: an axis at its end stop, alignment beyond
  the encoder watchdog's 5 mm, a steer rate or drive speed command beyond its limit.
"""

from __future__ import annotations

import numpy as np

from .. import metrics as M
from ..params import FIELD_OF_VIEW_ERROR_M, LIMITS, SATURATION_V


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def image_errors(series, mot, geo) -> np.ndarray:
    """(K, 2) joint offset from the beam centre in the image plane (base x, z), m; state after tick k vs the
    joint at the same instant."""
    pose, axes = series["pose"], series["axes"]
    j = np.vstack([mot.joint[1:], mot.joint[-1:]])
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    rx, ry = j[:, 0] - pose[:, 0], j[:, 1] - pose[:, 1]
    ex = c * rx + s * ry - (geo.bc_x0 + axes[:, 1])
    ez = j[:, 2] - axes[:, 3]
    return np.column_stack([ex, ez])


def subject_errors(series, mot, geo):
    """Standoff error along the laser line (m), lateral chest offset (m) and heading error (rad), (K,) each."""
    pose = series["pose"]
    ch = np.vstack([mot.chest[1:], mot.chest[-1:]])
    yaw_t = np.concatenate([mot.torso[1:, 2], mot.torso[-1:, 2]])
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    rx, ry = ch[:, 0] - pose[:, 0], ch[:, 1] - pose[:, 1]
    bx, by = c * rx + s * ry, -s * rx + c * ry
    standoff = geo.laser_xy[0] - bx
    lateral = by - geo.chest_xy[1]
    return standoff - geo.standoff_m, lateral, _wrap(yaw_t - pose[:, 2])


def follow_metrics(series, mot, plant, geo, limiter=None) -> dict:
    """The metric dict of the JSON schema (SPEC 9/11 keys plus follow-specific extras)."""
    dt = float(mot.t[1] - mot.t[0]) if mot.t.size > 1 else plant.dt
    e = image_errors(series, mot, geo)
    out = M.error_stats_mm(e, "joint_error")
    out["joint_error_x_max_mm"] = float(np.max(np.abs(e[:, 0])) * 1e3)
    out["joint_error_z_max_mm"] = float(np.max(np.abs(e[:, 1])) * 1e3)
    d_err, lat, h_err = subject_errors(series, mot, geo)
    out["subject_error_max_mm"] = float(np.max(np.abs(d_err)) * 1e3)
    out["subject_error_rms_mm"] = float(np.sqrt(np.mean(d_err**2)) * 1e3)
    out["subject_lateral_max_mm"] = float(np.max(np.abs(lat)) * 1e3)
    out["heading_error_max_deg"] = float(np.degrees(np.max(np.abs(h_err))))
    axes = series["axes"]
    dev_x = np.abs(axes[:, 0] - axes[:, 1])
    dev_z = np.abs(axes[:, 2] - axes[:, 3])
    out["alignment_dev_max_mm"] = float(max(dev_x.max(), dev_z.max()) * 1e3)
    ud, ua = series["u_drive"], series["u_axes"]
    lo_hi = [(plant.sat_lo[i], plant.sat_hi[i]) for i in range(4)]
    out["effort_max_pct"] = {
        "platform": M.effort_pct(ud, SATURATION_V),
        **{
            a: M.effort_pct(ua[:, i], max(abs(lo_hi[i][0]), abs(lo_hi[i][1])))
            for i, a in enumerate(("rx", "lx", "rz", "lz"))
        },
    }
    sat_d = np.any(np.abs(ud) >= SATURATION_V - 1e-9, axis=1)
    sat_a = np.any((ua <= plant.sat_lo + 1e-9) | (ua >= plant.sat_hi - 1e-9), axis=1)
    out["time_saturated_s"] = {"platform": float(sat_d.sum() * dt), "axes": float(sat_a.sum() * dt)}
    out["travel_used_mm"] = float(max(M.travel_used_mm(axes[:, 0]), M.travel_used_mm(axes[:, 1])))
    margin = np.minimum(axes - plant.lower, plant.upper - axes)
    out["soft_limit_margin_min_mm"] = float(margin[:, :2].min() * 1e3 - LIMITS.soft_limit_margin_m * 1e3)
    steer = series["steer"]
    rate = _wrap(np.diff(steer, axis=0)) / dt if steer.shape[0] > 1 else np.zeros((1, steer.shape[1]))
    acc = np.diff(rate, axis=0) / dt if rate.shape[0] > 1 else np.zeros_like(rate)
    out["steer_rate_max_dps"] = float(np.degrees(np.abs(rate).max()))
    out["steer_accel_max_dps2"] = float(np.degrees(np.abs(acc).max())) if acc.size else 0.0
    #: the platform's largest yaw rate (rad/s): the heading bound assumes LIMITS.platform_yaw_rate_rps
    out["platform_yaw_rate_max_rps"] = float(np.abs(series["nu"][:, 2]).max())
    out["slip_residual_max_mps"] = float(series["slip"].max())
    out["steering_limited_s"] = float(np.count_nonzero(series["twist_excess"] > 1e-6) * dt)
    max_rate = getattr(limiter, "max_steer_rate", LIMITS.steer_rate_rps)
    max_speed = getattr(limiter, "max_drive_speed", LIMITS.drive_speed_mps)
    viol = dev_x > 0.005
    viol |= dev_z > 0.005
    viol |= np.any(np.abs(series["speed_cmd"]) > max_speed * (1 + 1e-6), axis=1)
    viol[1:] |= np.any(np.abs(rate) > max_rate * (1 + 1e-6), axis=1)
    viol |= np.any((axes <= plant.lower + 1e-12) | (axes >= plant.upper - 1e-12), axis=1)
    out["constraint_violations"] = int(np.count_nonzero(viol))
    # the same joint error on the ticks where the camera is tracking (not coasting across a dropout or an
    # occlusion): separates what the sensors cannot see from what the controller and the drives do
    tracked = ~series["predicting"][:, 0]
    out["joint_error_tracked_max_mm"] = (
        float(np.max(np.linalg.norm(e[tracked], axis=1)) * 1e3) if tracked.any() else None
    )
    out["camera_coasting_s"] = float(np.count_nonzero(~tracked) * dt)
    norm = np.linalg.norm(e, axis=1)
    out["fov_lost_s"] = float(np.count_nonzero(norm > FIELD_OF_VIEW_ERROR_M) * dt)
    pred = series["predicting"]
    out["predicting_fraction"] = {"camera": float(pred[:, 0].mean()), "laser": float(pred[:, 1].mean())}
    out["platform_speed_max_mps"] = float(np.hypot(series["nu"][:, 0], series["nu"][:, 1]).max())
    return out
