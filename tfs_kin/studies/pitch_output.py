"""Pictures of the pitch study: MeshCat static HTML animation and a matplotlib error/joint plot.

Both use :mod:`tfs_kin.viz` (the project's scene and plot helpers); this module only prepares the tracks.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..params import PITCH_BRACKET
from .pitch_eval import PitchEval, StudyArm, base_placement

__all__ = ["write_html", "write_plot"]


def _beam_tracks(arm: StudyArm, ev: PitchEval, T_lab_model: pin.SE3):
    """Per-sample target beam (source -> detector), achieved beam and bracket spine (flange -> beam centre)."""
    trk = arm.tracker
    half = 0.5 * PITCH_BRACKET.face_distance_m
    axis = 0 if ev.pitch.free_axis is None else ev.pitch.free_axis
    tgt_a, tgt_b, got_a, got_b, fl, tc = [], [], [], [], [], []
    fid = trk.model.getFrameId("pa10_flange")
    for T, q in zip(ev.pitch.targets, ev.track.q, strict=True):
        d = T.rotation[:, axis]
        tgt_a.append(T.translation - half * d)
        tgt_b.append(T.translation + half * d)
        M = T_lab_model * trk.placement(q)
        F = T_lab_model * pin.SE3(trk.data.oMf[fid])
        g = M.rotation[:, axis]
        got_a.append(M.translation - half * g)
        got_b.append(M.translation + half * g)
        fl.append(F.translation)
        tc.append(M.translation)
    return [np.array(v)[:, None, :] for v in (tgt_a, tgt_b, got_a, got_b, fl, tc)]


def write_html(path, arm: StudyArm, ev: PitchEval, base):
    """Standalone HTML animation: subject skeleton, target beam (green), achieved beam (red), bracket, arm."""
    from ..viz import Points, Segments, write_animation_html

    T = base_placement(base, ev.pitch.mount)
    ta, tb, ga, gb, fl, tc = _beam_tracks(arm, ev, T)
    sk = ev.pitch.skeleton
    extras = [
        Segments("subject", sk[:, :, 0, :], sk[:, :, 1, :], color=(0.85, 0.75, 0.65), radius=0.025),
        Points("shoulder", ev.pitch.shoulder[:, None, :], color=(1.0, 0.85, 0.0), radius=0.03),
        Segments("target_beam", ta, tb, color=(0.1, 0.8, 0.2), radius=0.006),
        Segments("beam", ga, gb, color=(0.9, 0.1, 0.1), radius=0.012),
        Segments("bracket", fl, tc, color=(0.3, 0.3, 0.35), radius=0.02),
    ]
    c = ev.pitch.shoulder.mean(axis=0)
    cam = (c[0] - 2.5, c[1] + 2.5, c[2] + 1.2)
    return write_animation_html(
        path,
        arm.robot,
        ev.pitch.time,
        ev.track.q,
        extras=extras,
        robot_placement=T,
        camera=cam,
        camera_target=tuple(c),
        title=f"tfs-kin pitch: {ev.pitch.name}",
    )


def write_plot(path, arm: StudyArm, ev: PitchEval):
    """PNG: position / orientation error against time with the tolerances, and joints as % of their range."""
    from ..viz import plot_timeseries_grid

    trk = arm.tracker
    r = ev.track
    names = list(arm.robot.model.names)[1:]
    pct = 100.0 * (r.q - trk.lower) / (trk.upper - trk.lower)
    series = {
        "position error": {"error": r.position_error_m * 1e3},
        "orientation error": {"error": r.rotation_error_rad * 180.0 / math.pi},
        "joints (% of range)": {n: pct[:, i] for i, n in enumerate(names)},
        "tracked": {"tracked (1) / not (0)": r.tracked.astype(float), "phase": ev.pitch.phase.astype(float) / 5.0},
    }
    return plot_timeseries_grid(
        path,
        ev.pitch.time,
        series,
        ncols=2,
        title=f"PA-10 pitch tracking: {ev.pitch.name}",
        ylabels={"position error": "mm", "orientation error": "deg", "joints (% of range)": "%"},
        limits={
            "position error": [PITCH_BRACKET.tol_position_m * 1e3],
            "orientation error": [PITCH_BRACKET.tol_orientation_rad * 180.0 / math.pi],
            "joints (% of range)": [0.0, 100.0],
        },
    )
