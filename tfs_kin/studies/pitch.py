"""PA-10 pitch-tracking study (``tfs-kin pitch``, issue 8, seed Chapter 9).

Which part of a baseball pitch can a PA-10 -- alone or on one or two rails -- follow with a source/detector
bracket around the throwing shoulder, how well, and what it takes (placement, rails, slowing down)?

Inputs: a Driveline joint-centre CSV (``data``; the 5-DOF beam task of :mod:`tfs_kin.studies.pitch_targets`)
or, without data, the seed's man model and keyframes (its 6-DOF task, robot base at A_Offset). For the
requested rail count (and, with rails, for none as the comparison) the study places the base (default or
``optimize_base``, :mod:`tfs_kin.studies.pitch_placement`), tracks every pitch as a path, time-scales the joint
path for the joint speed limits (``slowdown_factor``), tracks it once more at real speed (``speed`` failures),
and reports per-sample errors, the tracked fraction (within 5 mm and 2 deg), the reason for every untracked
sample and a breakdown by pitch phase. JSON schema ``tfs-kin/1`` (:mod:`tfs_kin.report`).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..ik.sequence import REASONS
from ..metrics import error_stats_mm
from ..params import PITCH_BRACKET
from ..report import StudyResult, write_json
from .pitch_eval import PitchEval, StudyArm, evaluate_pitch
from .pitch_placement import optimize_base as _optimize
from .pitch_targets import PHASES, load_pitches

__all__ = ["run_pitch", "summarize"]

DEG = 180.0 / math.pi


def _counts(reasons) -> dict:
    out = {r: 0 for r in REASONS}
    for r in reasons:
        if r is not None:
            out[r] += 1
    return out


def summarize(arm: StudyArm, evals: list[PitchEval], base, optimized: bool) -> dict:
    """Section-9/11 pitch metrics over every sample of ``evals`` (one placement, one arm)."""
    pe = np.concatenate([e.track.position_error_m for e in evals])
    re = np.concatenate([e.track.rotation_error_rad for e in evals])
    tracked = np.concatenate([e.track.tracked for e in evals])
    reasons = [r for e in evals for r in e.track.reasons]
    phase = np.concatenate([e.pitch.phase for e in evals])
    Q = np.vstack([e.track.q for e in evals])
    trk = arm.tracker
    violations = int(np.count_nonzero(np.any((Q < trk.lower - 1e-9) | (Q > trk.upper + 1e-9), axis=1)))
    worst = max(evals, key=lambda e: e.slowdown_factor)
    names = list(arm.robot.model.names)[1:]
    limiting = None
    if worst.limiting is not None:
        limiting = {"derivative": worst.limiting[0], "joint": names[int(worst.limiting[1])]}
    m = {
        "fraction_tracked": float(np.mean(tracked)),
        **error_stats_mm(pe, "position_error"),
        "orientation_error_max_deg": float(np.max(re) * DEG),
        "orientation_error_rms_deg": float(np.sqrt(np.mean(re**2)) * DEG),
        "slowdown_factor": float(worst.slowdown_factor),
        "slowdown_limiting": limiting,
        "slowdown_factor_accel_jerk": float(max(e.slowdown_factor_all for e in evals)),
        "joint_limit_margin_min_deg": float(min(e.joint_limit_margin_min_rad for e in evals) * DEG),
        "subject_clearance_min_mm": float(min(e.clearance_min_m for e in evals) * 1e3),
        "constraint_violations": violations,
        "samples": int(tracked.size),
        "untracked_reasons": _counts(reasons),
    }
    if all(e.realtime is not None for e in evals):
        rt_tracked = np.concatenate([e.realtime.tracked for e in evals])
        m["fraction_tracked_realtime"] = float(np.mean(rt_tracked))
        m["untracked_reasons_realtime"] = _counts([r for e in evals for r in e.realtime.reasons])
    phases = {}
    for k, name in enumerate(PHASES):
        sel = phase == k
        if not sel.any():
            continue
        phases[name] = {
            "samples": int(sel.sum()),
            "fraction_tracked": float(np.mean(tracked[sel])),
            "position_error_max_mm": float(np.max(pe[sel]) * 1e3),
            "orientation_error_max_deg": float(np.max(re[sel]) * DEG),
            "untracked_reasons": _counts([r for r, s in zip(reasons, sel, strict=True) if s]),
        }
        if "fraction_tracked_realtime" in m:
            phases[name]["fraction_tracked_realtime"] = float(np.mean(rt_tracked[sel]))
    m["phases"] = phases
    m["placement"] = {"x_m": base[0], "y_m": base[1], "z_m": base[2], "yaw_deg": base[3] * DEG, "optimized": optimized}
    its = np.concatenate([e.track.iterations for e in evals])
    m["ik_iterations_mean"] = float(np.mean(its))
    m["ik_wall_per_sample_us"] = float(sum(e.track.wall_s for e in evals) / tracked.size * 1e6)
    return m


def _per_sample(evals: list[PitchEval]) -> list[dict]:
    out = []
    for e in evals:
        r = e.track
        untracked = [
            {
                "index": int(i),
                "t_s": float(e.pitch.time[i]),
                "phase": PHASES[int(e.pitch.phase[i])],
                "reason": r.reasons[i],
                "position_error_mm": float(r.position_error_m[i] * 1e3),
                "orientation_error_deg": float(r.rotation_error_rad[i] * DEG),
            }
            for i in np.flatnonzero(~r.tracked)
        ]
        entry = {
            "name": e.pitch.name,
            "source": e.pitch.source,
            "time_s": e.pitch.time,
            "position_error_mm": r.position_error_m * 1e3,
            "orientation_error_deg": r.rotation_error_rad * DEG,
            "tracked": r.tracked,
            "untracked": untracked,
            "q_start": e.q_start,
        }
        if e.realtime is not None:
            entry["realtime_untracked"] = [
                {
                    "index": int(i),
                    "t_s": float(e.pitch.time[i]),
                    "phase": PHASES[int(e.pitch.phase[i])],
                    "reason": e.realtime.reasons[i],
                }
                for i in np.flatnonzero(~e.realtime.tracked)
            ]
        out.append(entry)
    return out


def _apply_safety(arm: StudyArm, evals: list[PitchEval], base, injections) -> list[dict]:
    """Run each pitch under the safety supervisor with ``injections`` (times from the pitch's first sample).

    The supervisor is replayed over the pitch (:func:`tfs_kin.safety.replay.supervise`): the arm's bracket is
    one rigid body, so its source and detector encoders agree and only the injected faults can trip it. From the
    first sample with the drives disabled the arm holds its configuration (brakes); those samples are untracked
    with reason ``safety_stop`` and their errors are those of the held pose. Returns the events, each with the
    pitch's name.
    """
    from ..safety.replay import supervise
    from .pitch_eval import _to_model, base_placement

    events = []
    for e in evals:
        t = e.pitch.time - e.pitch.time[0]
        run = supervise(t, injections)
        for ev in run.events:
            events.append(dict(ev, pitch=e.pitch.name))
        if run.trip_index is None:
            continue
        k = run.trip_index
        targets, _ = _to_model(e.pitch, base_placement(base, e.pitch.mount))
        for tr in (e.track, e.realtime):
            if tr is None:
                continue
            hold = tr.q[k - 1].copy() if k > 0 else tr.q[0].copy()
            for i in range(k, len(targets)):
                tr.q[i] = hold
                pe, re = arm.tracker.errors(hold, targets[i])
                tr.position_error_m[i], tr.rotation_error_rad[i] = pe, re
                tr.tracked[i] = False
                tr.reasons[i] = "safety_stop"
    return events


def _run_arm(rails: int, pitches, *, optimize: bool, realtime: bool, seed: int, search: dict, log) -> tuple:
    import tfs_kin as tk

    arm = StudyArm(tk.load_pa10(rails), pitches[0].tool, pitches[0].free_axis)
    base = tuple(pitches[0].default_base)
    if optimize:
        log(f"rails={rails}: optimising the base placement ...")

        def tick(i: int, n: int) -> None:
            if i % 8 == 0:
                log(f"rails={rails}: placement candidate {i} (budget ~{n})")

        base = _optimize(arm, pitches, seed=seed, progress=tick, **search).base
    evals = []
    for p in pitches:
        log(f"rails={rails}: tracking {p.name} ({len(p)} samples)")
        evals.append(evaluate_pitch(arm, p, base, realtime=realtime, seed=seed))
    return arm, base, evals


def run_pitch(
    data=None,
    *,
    rails: int = 0,
    optimize_base: bool = False,
    trial="0",
    html=None,
    json_path=None,
    plot=None,
    seed: int = 0,
    compare: bool = True,
    realtime: bool = True,
    search: dict | None = None,
    progress=None,
    inject=(),
) -> StudyResult:
    """Run the pitch study and return its :class:`~tfs_kin.report.StudyResult` (see the module docstring).

    ``data``: Driveline CSV path or None (the seed's man model); ``trial``: pitch index, name or "all";
    ``rails``: 0, 1 or 2; ``compare``: with rails, also run rails=0 and report both; ``html`` / ``plot`` /
    ``json_path``: output files; ``search``: keyword options of :func:`optimize_base`; ``progress``: callable
    taking a message.
    """
    t0 = time.perf_counter()
    log = progress or (lambda msg: None)
    from ..errors import InputError

    if isinstance(rails, bool) or rails not in (0, 1, 2):
        raise InputError(f"rails: expected 0, 1 or 2, got {rails!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed: expected a non-negative integer, got {seed!r}")
    pitches = load_pitches(data, trial)
    search = dict(search or {})
    runs = {}
    for r in [rails] + ([0] if rails > 0 and compare else []):
        runs[r] = _run_arm(r, pitches, optimize=optimize_base, realtime=realtime, seed=seed, search=search, log=log)
    arm, base, evals = runs[rails]
    # every run is supervised (issue 10): without injections the events list is empty unless an interlock trips
    events = _apply_safety(arm, evals, base, inject)
    metrics = summarize(arm, evals, base, optimize_base)
    if len(runs) > 1:
        metrics["rails_comparison"] = {}
        for r, (a, b, ev) in runs.items():
            s = summarize(a, ev, b, optimize_base)
            metrics["rails_comparison"][f"rails_{r}"] = {
                k: s[k]
                for k in (
                    "fraction_tracked",
                    "position_error_max_mm",
                    "orientation_error_max_deg",
                    "slowdown_factor",
                    "untracked_reasons",
                    "placement",
                )
                if k in s
            } | (
                {"fraction_tracked_realtime": s["fraction_tracked_realtime"]}
                if "fraction_tracked_realtime" in s
                else {}
            )
    inputs = {
        "data": None if data is None else Path(data).name,
        "task": "man-model 6-DOF (seed)" if data is None else "Driveline 5-DOF beam (rotation about the beam free)",
        "trial": str(trial),
        "pitches": [p.name for p in pitches],
        "rails": rails,
        "optimize_base": bool(optimize_base),
        "seed": seed,
        "tolerance": {
            "position_mm": PITCH_BRACKET.tol_position_m * 1e3,
            "orientation_deg": PITCH_BRACKET.tol_orientation_rad * DEG,
        },
        "bracket": {"arc_depth_m": PITCH_BRACKET.arc_depth_m, "face_distance_m": PITCH_BRACKET.face_distance_m},
    }
    if inject:
        inputs["inject"] = [str(i) if isinstance(i, str) else f"{i.fault}@{i.t_s:g}" for i in inject]
    simulated = float(sum(p.time[-1] - p.time[0] for p in pitches))
    result = StudyResult(
        "pitch", inputs, metrics, wall_s=0.0, simulated_s=simulated, events=events,
        extra={"pitches": _per_sample(evals)},
    )
    if html is not None:
        from .pitch_output import write_html

        log(f"writing {html}")
        write_html(html, arm, evals[0], base)
    if plot is not None:
        from .pitch_output import write_plot

        log(f"writing {plot}")
        write_plot(plot, arm, evals[0])
    result.wall_s = time.perf_counter() - t0
    if json_path is not None:
        write_json(result, json_path)
    return result
