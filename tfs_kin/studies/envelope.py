"""The follow envelope (issue 9, item 7): which walking speeds and turn radii the TFS can follow.

The seed tracked straight lines only and left open which "significant smooth changes in direction" the TFS
can follow. This study answers it in simulation: a grid of synthetic curvilinear walks
(:func:`tfs_kin.motion.synthetic`, activity ``curvilinear-walk``) --

* walking speed (m/s) x constant-curvature **arcs** of radius R (m), the straight walk being R = infinity
  (curvature 0), and
* **S-curves** ``(period P, smallest radius R)``: curvature ``cos(2 pi s / P) / R`` along the path s,

-- for each platform variant (2 / 4 MIWDs). Every case is one :func:`~tfs_kin.studies.follow.run_follow`
(default controller, walk-calibrated parameters, knee, with the feasibility bound) run through the sweep
machinery (:func:`tfs_kin.studies.sweep.run_sweep`: joblib with loky / dask / ray, one atomic JSON per case,
a rerun skips finished cases, progress bar).

A case **passes** when ``joint_error_max_mm <= joint_max_mm`` (20 mm) and ``subject_error_max_mm <=
subject_max_mm`` (150 mm) and the supervisor did not stop the run. The feasibility bound is judged with the
same thresholds, which gives the verdict:

* ``pass``;
* ``controller``: failed, but the bound (the best any controller could do on the same plant) passes;
* ``hardware``: the bound itself fails (or the drives cannot keep the subject between the wings at all).

``binding_limit`` names what limited a failed case: for ``hardware`` the failing part of the bound
(``bound:joint-x`` platform drives + horizontal axis, ``bound:joint-z`` vertical axis, ``bound:standoff``
platform drives, ``bound:lateral`` corridor); otherwise the hardware limit the run sat on most in the
``PEAK_WINDOW_S`` before the peak of the worse criterion (``drive-force``, ``drive-speed``, ``steer-rate``,
``axis-force``, ``axis-travel``; on at least ``BINDING_MIN_FRACTION`` of those ticks), or ``none`` when no
limit was active there (the loop itself: control or sensing). The fractions of ticks at each limit are in
every case file, so thresholds can be changed on a rerun without running a case again (verdicts are
computed when the summary is assembled).

Each synthetic walk starts from a standstill and stops at the end (the clinical trial as a whole), so gait
initiation -- a straight-line limit -- is part of every case. ``curve_pass`` judges the same thresholds on the
**curve window** only: from ``CURVE_SETTLE_S`` after the walker is up to speed until it starts to slow down,
which separates "cannot follow this turn" from "cannot follow the start of the walk".
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..atomic import atomic_write
from ..errors import InputError
from ..motion.synthetic import HEIGHT_RANGE_IN
from ..params import LIMITS, SATURATION_V
from ..report import SCHEMA, StudyResult, write_json
from ..validation import choice, finite_scalar
from .follow import AXIS_REF_MARGIN_M, CONTROLLERS, PARAM_SETS, VARIANTS, FollowConfig
from .follow_motion import JOINTS, SIDES

#: default grid (small enough to run in minutes on 2 cores with the default duration)
DEFAULT_SPEEDS_MPS = (0.6, 1.0, 1.4)
DEFAULT_RADII_M = (math.inf, 4.0, 2.0, 1.0)
#: S-curves as (period along the path m, smallest radius m)
DEFAULT_S_CURVES = ((6.0, 2.0), (4.0, 1.5))
#: stand 0.5 s, start 2.5 s, ~3.5 s in the curve at speed, stop 2.5 s, stand 0.5 s (synthetic walk defaults)
DEFAULT_DURATION_S = 10.0
JOINT_MAX_MM = 20.0
SUBJECT_MAX_MM = 150.0
#: straight walking before the curve starts (m). Assumption: short, so that a 6-8 s walk spends most of its
#: time in the curve (the synthetic walk is up to speed 3 s after the start)
LEAD_IN_M = 0.5
#: the "curve" window of the errors starts this long after the walker is up to speed (s; assumption: the
#: platform servo's time constant, 1 / 4 rad/s, twice) and ends where the walker starts to slow down
CURVE_SETTLE_S = 0.5
#: the limits active during this time before the peak error are the ones that "bound" it (s; assumption:
#: twice the platform servo's time constant, 1 / 4 rad/s)
PEAK_WINDOW_S = 0.5
#: ranges accepted for the grid (the synthetic walk's plausible range, with margin)
SPEED_RANGE_MPS = (0.2, 2.5)
RADIUS_MIN_M = 0.5
S_PERIOD_MIN_M = 1.0
DURATION_RANGE_S = (3.0, 60.0)
#: a limit names the binding one only if the run sat on it on at least this fraction of the window's ticks
#: (assumption: below it the limit is a brief touch, not what held the error up)
BINDING_MIN_FRACTION = 0.05
RUN_LIMITS = ("drive-force", "drive-speed", "steer-rate", "axis-force", "axis-travel")
VERDICTS = ("pass", "controller", "hardware")


@dataclass(frozen=True)
class WalkCase:
    """One envelope case: a synthetic walk and the follow run's settings (SI).

    ``path``: "straight" | "arc" | "s-curve"; ``radius_m``: the arc radius, or the S-curve's smallest radius
    (1 / peak curvature); ``s_period_m``: S-curve period along the path; ``direction``: "left" (+ curvature,
    counter-clockwise) or "right".
    """

    variant: str
    speed_mps: float
    path: str
    radius_m: float | None = None
    s_period_m: float | None = None
    direction: str = "left"
    duration_s: float = DEFAULT_DURATION_S
    params: str = "walk-calibrated"
    controller: str = "preview"
    joint: str = "knee"
    side: str = "left"
    height_in: float = 66.0
    seed: int = 0
    lead_in_m: float = LEAD_IN_M
    #: the synthetic walker slows down in tight turns to keep v^2/R below this (m/s^2; its default)
    lateral_accel_mps2: float = 2.0

    @property
    def curvature_per_m(self) -> float:
        """Unsigned (peak) curvature 1/R, 1/m (0 for the straight walk)."""
        return 0.0 if self.path == "straight" else 1.0 / float(self.radius_m)

    def walk_options(self) -> dict:
        """Keyword arguments of :func:`tfs_kin.motion.synthetic` for this walk."""
        sign = 1.0 if self.direction == "left" else -1.0
        opts = {"duration_s": self.duration_s, "speed_mps": self.speed_mps, "path": self.path,
                "lead_in_m": self.lead_in_m, "lateral_accel_mps2": self.lateral_accel_mps2, "side": self.side}
        if self.path == "arc":
            opts["curvature_per_m"] = sign * self.curvature_per_m
        elif self.path == "s-curve":
            opts["curvature_per_m"] = sign * self.curvature_per_m
            opts["s_period_m"] = self.s_period_m
        return opts

    def follow_config(self) -> FollowConfig:
        """The :class:`FollowConfig` of the run (the walk itself is passed as ``recording``)."""
        return FollowConfig(activity="curvilinear-walk", joint=self.joint, side=self.side, variant=self.variant,
                            controller=self.controller, params=self.params, height_in=self.height_in,
                            seed=self.seed, duration_s=self.duration_s, bound=True).checked()

    def label(self) -> str:
        """Short human-readable name of the curve ("straight", "arc R=2 m", "S P=6 m R=2 m")."""
        if self.path == "straight":
            return "straight"
        if self.path == "arc":
            return f"arc R={self.radius_m:g} m"
        return f"S P={self.s_period_m:g} m R={self.radius_m:g} m"

    def case_id(self) -> str:
        """Stable, readable file name of the case's result (a digest of every input)."""
        digest = hashlib.sha1(json.dumps(self.inputs(), sort_keys=True).encode()).hexdigest()[:8]
        if self.path == "straight":
            shape = "straight"
        elif self.path == "arc":
            shape = f"arc{self.radius_m:g}"
        else:
            shape = f"s{self.s_period_m:g}x{self.radius_m:g}"
        return f"{self.variant}-{self.speed_mps:g}mps-{shape}-{digest}"

    def inputs(self) -> dict:
        """Every field as a plain dict (the ``envelope.case`` object of the case file)."""
        return asdict(self)


def _positive_list(values, name, lo=None, hi=None, allow_inf=False) -> list[float]:
    if values is None or isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise InputError(f"{name}: expected a list of numbers, got {values!r}")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise InputError(f"{name}: expected numbers, got {v!r}")
        x = float(v)
        if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
            raise InputError(f"{name}: {v!r} is not a finite number" + (" (inf = straight)" if allow_inf else ""))
        if (lo is not None and x < lo) or (hi is not None and x > hi):
            rng = f">= {lo:g}" if hi is None else f"within {lo:g}..{hi:g}"
            raise InputError(f"{name}: {x:g} must be {rng}")
        out.append(x)
    if not out:
        raise InputError(f"{name}: give at least one value")
    if len(set(out)) != len(out):
        raise InputError(f"{name}: repeated values {out}")
    return out


def grid(speeds_mps=DEFAULT_SPEEDS_MPS, radii_m=DEFAULT_RADII_M, s_curves=DEFAULT_S_CURVES,
         variants=VARIANTS, duration_s: float = DEFAULT_DURATION_S, **settings) -> list[WalkCase]:
    """Every case: variants x speeds x (radii, ``inf`` = straight, then S-curves ``(period m, radius m)``).

    ``settings``: further :class:`WalkCase` fields (params, controller, joint, side, direction, height_in,
    seed, lead_in_m, lateral_accel_mps2). InputError on a bad value.
    """
    speeds = _positive_list(speeds_mps, "speeds", *SPEED_RANGE_MPS)
    radii = _positive_list(radii_m, "radii", RADIUS_MIN_M, None, allow_inf=True) if radii_m else []
    scurves = []
    for sc in s_curves or ():
        if not hasattr(sc, "__len__") or len(sc) != 2:
            raise InputError(f"s-curves: expected (period m, radius m) pairs, got {sc!r}")
        (p,) = _positive_list([sc[0]], "s-curve period (m)", S_PERIOD_MIN_M)
        (r,) = _positive_list([sc[1]], "s-curve radius (m)", RADIUS_MIN_M)
        scurves.append((p, r))
    if len(set(scurves)) != len(scurves):
        raise InputError(f"s-curves: repeated values {scurves}")
    if not radii and not scurves:
        raise InputError("envelope: give at least one radius or S-curve")
    if not isinstance(variants, (list, tuple)) or not variants:
        raise InputError(f"variants: expected a non-empty list, got {variants!r}")
    for v in variants:
        choice(v, "variant", VARIANTS)
    dur = finite_scalar(duration_s, "duration_s", positive=True)
    if not DURATION_RANGE_S[0] <= dur <= DURATION_RANGE_S[1]:
        raise InputError(f"duration_s must be within {DURATION_RANGE_S[0]:g}..{DURATION_RANGE_S[1]:g} s "
                         f"(the walk starts and stops within it), got {dur:g}")
    unknown = set(settings) - {"params", "controller", "joint", "side", "direction", "height_in", "seed",
                               "lead_in_m", "lateral_accel_mps2"}
    if unknown:
        raise InputError(f"envelope: unknown settings {sorted(unknown)}")
    choice(settings.get("params", "walk-calibrated"), "params", PARAM_SETS)
    choice(settings.get("controller", "preview"), "controller", CONTROLLERS)
    choice(settings.get("joint", "knee"), "joint", JOINTS)
    choice(settings.get("side", "left"), "side", SIDES)
    choice(settings.get("direction", "left"), "direction", ("left", "right"))
    h = finite_scalar(settings.get("height_in", 66.0), "height_in", positive=True)
    if not HEIGHT_RANGE_IN[0] <= h <= HEIGHT_RANGE_IN[1]:
        raise InputError(f"height_in must be within {HEIGHT_RANGE_IN[0]:g}..{HEIGHT_RANGE_IN[1]:g} inches, got {h:g}")
    seed = settings.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    finite_scalar(settings.get("lead_in_m", LEAD_IN_M), "lead_in_m", nonnegative=True)
    finite_scalar(settings.get("lateral_accel_mps2", 2.0), "lateral_accel_mps2", positive=True)
    out = []
    for var in variants:
        for v in speeds:
            for r in radii:
                path = "straight" if math.isinf(r) else "arc"
                out.append(WalkCase(var, v, path, None if math.isinf(r) else r, duration_s=dur, **settings))
            for p, r in scurves:
                out.append(WalkCase(var, v, "s-curve", r, s_period_m=p, duration_s=dur, **settings))
    for c in out[:1]:  # FollowConfig's own checks once, before any worker starts
        c.follow_config()
    return out


# ------------------------------------------------------------------------------------------------ one case
def _limit_fractions(run, window: slice) -> dict:
    """Fraction of the ticks in ``window`` at each hardware limit of the run (series of a FollowRun)."""
    from ..dynamics import channel_parameters

    s = run.series
    ud, ua, speed, steer, axes = s["u_drive"], s["u_axes"], s["speed_cmd"], s["steer"], s["axes"]
    dt = float(run.config.dt)
    ch = channel_parameters(run.config.params)
    lo = np.array([ch[a].saturation_v[0] for a in ("rx", "lx", "rz", "lz")])
    hi = np.array([ch[a].saturation_v[1] for a in ("rx", "lx", "rz", "lz")])
    model, robot = run.robot.model, run.robot
    iq = [robot.q_index(a) for a in ("rx", "lx", "rz", "lz")]
    # the axes' reference stays AXIS_REF_MARGIN_M inside the soft limits: within 2 mm of that is "at travel"
    inset = LIMITS.soft_limit_margin_m + AXIS_REF_MARGIN_M + 0.002
    a_lo, a_hi = model.lowerPositionLimit[iq] + inset, model.upperPositionLimit[iq] - inset
    rate = np.zeros_like(steer)
    rate[1:] = np.abs((np.diff(steer, axis=0) + np.pi) % (2.0 * np.pi) - np.pi) / dt
    at = {
        "drive-force": np.any(np.abs(ud) >= SATURATION_V * (1 - 1e-6), axis=1),
        "drive-speed": np.any(np.abs(speed) >= LIMITS.drive_speed_mps * (1 - 1e-3), axis=1),
        "steer-rate": np.any(rate >= LIMITS.steer_rate_rps * (1 - 1e-3), axis=1),
        "axis-force": np.any((ua <= lo * (1 - 1e-6)) | (ua >= hi * (1 - 1e-6)), axis=1),
        "axis-travel": np.any((axes <= a_lo) | (axes >= a_hi), axis=1),
    }
    return {k: float(np.mean(v[window])) if v[window].size else 0.0 for k, v in at.items()}


def _peak_window(err_norm, dt) -> tuple[int, slice]:
    k = int(np.argmax(err_norm))
    return k, slice(max(0, k - int(round(PEAK_WINDOW_S / dt))), k + 1)


def run_case(case: WalkCase, path: str) -> dict:
    """Run one envelope case and write its result atomically to ``path``; returns its summary row.

    The file is the follow run's JSON (schema ``tfs-kin/1``) plus an ``envelope`` object: the case, the
    subject's top speed (1 s average of the chest speed, m/s) and the limit fractions before the joint and
    the subject error peaks. A failing case is written with its ``error`` (a long grid is not stopped).
    """
    from .. import motion as tkm
    from .follow import run_follow
    from .follow_control import StationGeometry
    from .follow_metrics import image_errors, subject_errors

    try:
        rec = tkm.synthetic("curvilinear-walk", height_in=case.height_in, seed=case.seed, **case.walk_options())
        run = run_follow(case.follow_config(), recording=rec)
        geo = StationGeometry(run.robot)
        dt = float(run.config.dt)
        ej = np.linalg.norm(image_errors(run.series, run.motion, geo), axis=1)
        es, _, eh = subject_errors(run.series, run.motion, geo)
        kj, wj = _peak_window(ej, dt)
        ks, ws = _peak_window(np.abs(es), dt)
        # the curve window: the walker at speed (after its start ramp and CURVE_SETTLE_S, before it slows)
        o = rec.source.get("options", {})
        t = run.motion.t
        t0 = float(o.get("stand_s", 0.0)) + float(o.get("ramp_s", 0.0)) + CURVE_SETTLE_S
        t1 = float(t[-1]) - float(o.get("stand_s", 0.0)) - float(o.get("ramp_s", 0.0))
        win = (t >= t0) & (t <= t1)
        curve = {"t_start_s": t0, "t_end_s": t1}
        if win.any():
            curve.update(joint_error_max_mm=float(ej[win].max() * 1e3),
                         subject_error_max_mm=float(np.abs(es[win]).max() * 1e3),
                         heading_error_max_deg=float(np.degrees(np.abs(eh[win]).max())))
        chest = run.motion.chest[:, :2]
        n_avg = max(1, int(round(1.0 / dt)))
        sp = np.linalg.norm(np.diff(chest, axis=0), axis=1) / dt
        sp_avg = np.convolve(sp, np.ones(n_avg) / n_avg, mode="valid") if sp.size >= n_avg else sp
        env = {"case": case.inputs(), "label": case.label(), "curvature_per_m": case.curvature_per_m,
               "subject_speed_max_mps": float(sp_avg.max()) if sp_avg.size else 0.0,
               "t_joint_peak_s": float(run.motion.t[kj]), "t_subject_peak_s": float(run.motion.t[ks]),
               "limits_at_joint_peak": _limit_fractions(run, wj),
               "limits_at_subject_peak": _limit_fractions(run, ws), "curve": curve}
        data = run.result.to_dict()
        data["envelope"] = env
    except Exception as exc:  # recorded as failed; the rest of the grid goes on
        data = {"schema": SCHEMA, "study": "follow", "envelope": {"case": case.inputs(), "label": case.label(),
                                                                   "curvature_per_m": case.curvature_per_m},
                "error": f"{type(exc).__name__}: {exc}"}
    write_json(data, path)
    return read_case(path)  # the row of what was written (JSON-plain, identical to a rerun's)


_ROW_METRICS = ("joint_error_max_mm", "subject_error_max_mm", "heading_error_max_deg", "alignment_dev_max_mm",
                "constraint_violations", "bound_joint_error_max_mm", "bound_joint_error_x_max_mm",
                "bound_joint_error_z_max_mm", "bound_subject_error_max_mm", "bound_heading_error_max_deg",
                "bound_lateral_excess_mm")


def _row(data: dict, path: Path) -> dict:
    """The summary row of a case file's content."""
    env = data.get("envelope", {})
    c = env.get("case", {})
    row = {"case": path.stem, "variant": c.get("variant"), "path": c.get("path"), "label": env.get("label"),
           "speed_mps": c.get("speed_mps"), "radius_m": c.get("radius_m"), "s_period_m": c.get("s_period_m"),
           "curvature_per_m": env.get("curvature_per_m")}
    if "error" in data:
        row["error"] = data["error"]
        return row
    m = data.get("metrics", {})
    row.update({k: m.get(k) for k in _ROW_METRICS})
    row["safety_trips"] = len(data.get("events") or [])
    row["subject_speed_max_mps"] = env.get("subject_speed_max_mps")
    row["limits_at_joint_peak"] = env.get("limits_at_joint_peak")
    row["limits_at_subject_peak"] = env.get("limits_at_subject_peak")
    row["realtime_factor"] = data.get("timing", {}).get("realtime_factor")
    cw = env.get("curve") or {}
    for k in ("joint_error_max_mm", "subject_error_max_mm", "heading_error_max_deg"):
        row[f"curve_{k}"] = cw.get(k)
    return row


def read_case(path) -> dict:
    """Summary row of a finished case file (the sweep's ``reader``)."""
    path = Path(path)
    return _row(json.loads(path.read_text(encoding="utf-8")), path)


# ------------------------------------------------------------------------------------------------ verdicts
def classify(row: dict, joint_max_mm: float = JOINT_MAX_MM, subject_max_mm: float = SUBJECT_MAX_MM) -> dict:
    """``row`` with ``pass``, ``curve_pass``, ``bound_pass``, ``verdict`` and ``binding_limit`` for the
    thresholds (mm).

    pass = joint_error_max <= joint_max and subject_error_max <= subject_max and no safety trip (whole walk);
    curve_pass = the same on the curve window only (None when the walk is too short to have one);
    bound_pass = the same for the feasibility bound and no lateral excess (module doc).
    """
    out = dict(row)
    if "error" in row:
        out.update({"pass": False, "curve_pass": None, "bound_pass": None, "verdict": "error", "binding_limit": None})
        return out
    j, s = row["joint_error_max_mm"], row["subject_error_max_mm"]
    out["pass"] = bool(j <= joint_max_mm and s <= subject_max_mm and not row.get("safety_trips"))
    cj, cs = row.get("curve_joint_error_max_mm"), row.get("curve_subject_error_max_mm")
    out["curve_pass"] = None if cj is None or cs is None else bool(
        cj <= joint_max_mm and cs <= subject_max_mm and not row.get("safety_trips"))
    failing = []
    if (row.get("bound_lateral_excess_mm") or 0.0) > 0.0:
        failing.append("bound:lateral")
    if (row.get("bound_joint_error_x_max_mm") or 0.0) > joint_max_mm:
        failing.append("bound:joint-x")
    if (row.get("bound_joint_error_z_max_mm") or 0.0) > joint_max_mm:
        failing.append("bound:joint-z")
    if (row.get("bound_subject_error_max_mm") or 0.0) > subject_max_mm:
        failing.append("bound:standoff")
    out["bound_pass"] = not failing
    if out["pass"]:
        out["verdict"], out["binding_limit"] = "pass", None
    elif failing:
        out["verdict"], out["binding_limit"] = "hardware", ",".join(failing)
    else:
        out["verdict"] = "controller"
        # the limits before the peak of the criterion that failed worse (relative to its threshold)
        key = "limits_at_joint_peak" if j / joint_max_mm >= s / subject_max_mm else "limits_at_subject_peak"
        fr = row.get(key) or {}
        top = max(RUN_LIMITS, key=lambda n: fr.get(n, 0.0))
        out["binding_limit"] = top if fr.get(top, 0.0) >= BINDING_MIN_FRACTION else (
            "safety-trip" if row.get("safety_trips") else "none")
    return out


def envelope_metrics(rows: list[dict]) -> dict:
    """Per variant: counts of each verdict and, per curve (label), the fastest passing speed (m/s, None if
    none passes), the fastest speed passing in the curve window and the fastest speed the bound admits."""
    out = {}
    for var in sorted({r["variant"] for r in rows}):
        rs = [r for r in rows if r["variant"] == var]
        per = {}
        for r in rs:
            d = per.setdefault(r["label"], {"speed_max_pass_mps": None, "speed_max_curve_pass_mps": None,
                                            "speed_max_bound_mps": None})
            if r.get("pass"):
                d["speed_max_pass_mps"] = max(d["speed_max_pass_mps"] or 0.0, r["speed_mps"])
            if r.get("curve_pass"):
                d["speed_max_curve_pass_mps"] = max(d["speed_max_curve_pass_mps"] or 0.0, r["speed_mps"])
            if r.get("bound_pass"):
                d["speed_max_bound_mps"] = max(d["speed_max_bound_mps"] or 0.0, r["speed_mps"])
        out[var] = {"n_cases": len(rs), **{f"n_{v}": sum(r.get("verdict") == v for r in rs) for v in VERDICTS},
                    "n_error": sum(r.get("verdict") == "error" for r in rs),
                    "n_curve_pass": sum(bool(r.get("curve_pass")) for r in rs), "per_curve": per}
    return out


# ------------------------------------------------------------------------------------------------ study
def run_envelope(cases: list[WalkCase], out_dir, joint_max_mm: float = JOINT_MAX_MM,
                 subject_max_mm: float = SUBJECT_MAX_MM, backend: str = "loky", address: str | None = None,
                 n_jobs: int = -1, progress: bool = True, plots: bool = True) -> dict:
    """Run the unfinished ``cases`` (see :func:`grid`; a case whose file records an error is run again) into
    ``out_dir`` and write ``summary.json`` (and one plot per variant, ``envelope_<variant>.png``); returns the
    summary dict (schema in docs/envelope.md)."""
    import time

    from .sweep import run_sweep

    jm = finite_scalar(joint_max_mm, "joint_max_mm", positive=True)
    sm = finite_scalar(subject_max_mm, "subject_max_mm", positive=True)
    if not cases:
        raise InputError("envelope: no cases")
    ids = [c.case_id() for c in cases]
    if len(set(ids)) != len(ids):
        raise InputError("envelope: repeated cases in the grid")
    for cid in ids:  # a case that raised is run again (a finished one is skipped)
        p = Path(out_dir) / "cases" / f"{cid}.json"
        if p.is_file() and "error" in read_case(p):
            p.unlink()
    t0 = time.perf_counter()
    sw = run_sweep({}, out_dir, backend=backend, address=address, n_jobs=n_jobs, progress=progress,
                   grid=list(zip(cases, ids, strict=True)), runner=run_case, reader=read_case)
    wall = time.perf_counter() - t0
    order = {cid: i for i, cid in enumerate(ids)}
    rows = sorted((classify(r, jm, sm) for r in sw["cases"]), key=lambda r: order.get(r["case"], len(order)))
    inputs = {"joint_max_mm": jm, "subject_max_mm": sm, "backend": backend, "n_jobs": n_jobs,
              "variants": sorted({c.variant for c in cases}), "speeds_mps": sorted({c.speed_mps for c in cases}),
              "radii_m": sorted({c.radius_m for c in cases if c.path == "arc"}),
              "straight": any(c.path == "straight" for c in cases),
              "s_curves": sorted({(c.s_period_m, c.radius_m) for c in cases if c.path == "s-curve"}),
              "settings": {k: v for k, v in cases[0].inputs().items()
                           if k not in ("variant", "speed_mps", "path", "radius_m", "s_period_m")}}
    res = StudyResult("envelope", inputs, envelope_metrics(rows), wall, simulated_s=None,
                      extra={"sweep": {"n_cases": sw["n_cases"], "ran": sw["ran"], "skipped": sw["skipped"]},
                             "cases": rows})
    out_dir = Path(out_dir)
    summary = res.to_dict()
    if plots:
        summary["plots"] = [str(p.relative_to(out_dir)) for p in plot_envelope(rows, out_dir, jm, sm)]
    write_json(summary, out_dir / "summary.json")
    return summary


# ------------------------------------------------------------------------------------------------ output
_STYLE = {"pass": ("tab:green", "o"), "controller": ("tab:orange", "s"), "hardware": ("tab:red", "X"),
          "error": ("0.4", "x")}


def plot_envelope(rows: list[dict], out_dir, joint_max_mm: float = JOINT_MAX_MM,
                  subject_max_mm: float = SUBJECT_MAX_MM, dpi: int = 110) -> list[Path]:
    """One PNG per variant, ``out_dir/envelope_<variant>.png``: speed (m/s) on x; left panel curvature 1/R
    (1/m, straight = 0; right axis labelled with R), right panel the S-curves; colour and shape = verdict;
    each point annotated with the joint error max (mm) and the bound's in brackets."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    out = []
    for var in sorted({r["variant"] for r in rows}):
        rs = [r for r in rows if r["variant"] == var]
        arcs = [r for r in rs if r["path"] in ("straight", "arc")]
        scs = [r for r in rs if r["path"] == "s-curve"]
        ncol = 1 + bool(scs) if arcs else 1
        fig, axes = plt.subplots(1, ncol, figsize=(5.6 * ncol, 4.2), squeeze=False)
        try:
            panels = ([(axes[0, 0], arcs, "arcs")] if arcs else []) + ([(axes[0, -1], scs, "s")] if scs else [])
            for ax, group, kind in panels:
                if kind == "arcs":  # one row per radius, ordered by curvature 1/R (straight = 0 at the bottom)
                    ks = sorted({r["curvature_per_m"] for r in group})
                    ys = [ks.index(r["curvature_per_m"]) for r in group]
                    ax.set_ylabel("turn radius R (curvature 1/R)", fontsize=8)
                    ax.set_title("arcs (rows ordered by curvature)", fontsize=9)
                    ax.set_yticks(range(len(ks)), [("straight" if k == 0 else f"R {1 / k:g} m ({k:.2g}/m)")
                                                   for k in ks], fontsize=7)
                else:
                    labels = sorted({r["label"] for r in group})
                    ys = [labels.index(r["label"]) for r in group]
                    ax.set_yticks(range(len(labels)), labels, fontsize=7)
                    ax.set_title("S-curves (period P, smallest radius R)", fontsize=9)
                for r, y in zip(group, ys, strict=True):
                    col, mk = _STYLE[r["verdict"]]
                    ax.scatter([r["speed_mps"]], [y], c=col, marker=mk, s=70, zorder=3)
                    if "error" not in r:
                        txt = f"{r['joint_error_max_mm']:.0f} ({max(r['bound_joint_error_max_mm'], 0.0) + 0.0:.0f})"
                        if r.get("curve_joint_error_max_mm") is not None:
                            txt += f"\nc {r['curve_joint_error_max_mm']:.0f}"
                        ax.annotate(txt, (r["speed_mps"], y), textcoords="offset points", xytext=(0, 7),
                                    ha="center", fontsize=6.5, linespacing=0.9)
                ax.set_xlabel("walking speed (m/s)", fontsize=8)
                sp = sorted({r["speed_mps"] for r in group})
                pad = 0.1 * max(sp[-1] - sp[0], 0.5)
                ax.set_xlim(sp[0] - pad, sp[-1] + pad)
                lo, hi = min(ys), max(ys)
                ypad = 0.15 * max(hi - lo, 1.0)
                ax.set_ylim(lo - ypad, hi + 2 * ypad)
                ax.grid(True, alpha=0.3)
            handles = [Line2D([], [], color=_STYLE[v][0], marker=_STYLE[v][1], linestyle="", label=v)
                       for v in ("pass", "controller", "hardware")]
            fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
            fig.suptitle(f"follow envelope, {var}: pass = joint <= {joint_max_mm:g} mm and subject <= "
                         f"{subject_max_mm:g} mm (whole walk)\nlabels: joint error max, mm (feasibility bound); "
                         "c: in the curve window", fontsize=9)
            fig.tight_layout(rect=(0, 0.06, 1, 1))
            path = atomic_write(Path(out_dir) / f"envelope_{var}.png", lambda tmp, f=fig: f.savefig(tmp, dpi=dpi),
                                suffix=".tmp.png")  # fmt: skip
            out.append(path)
        finally:
            plt.close(fig)
    return out


def format_envelope(summary: dict) -> str:
    """The terminal table of a summary: one line per case, then the per-variant counts."""
    head = (f"{'variant':7} {'curve':22} {'v m/s':>5} {'joint mm':>9} {'(bound)':>8} {'subj mm':>8} "
            f"{'(bound)':>8} {'head deg':>8} {'(bound)':>8} {'curve j/s mm':>13}  {'verdict':10} binding limit")
    lines = [head, "-" * len(head)]

    def f(x, w):
        return f"{'-':>{w}}" if x is None else f"{x if abs(x) >= 0.05 else 0.0:{w}.1f}"  # LP round-off: no -0.0

    for r in summary["cases"]:
        if "error" in r:
            lines.append(f"{r['variant']:7} {r['label']:22} {r['speed_mps']:5.2f}  ERROR {r['error']}")
            continue
        lines.append(f"{r['variant']:7} {r['label']:22} {r['speed_mps']:5.2f} {f(r['joint_error_max_mm'], 9)} "
                     f"{f(r['bound_joint_error_max_mm'], 8)} {f(r['subject_error_max_mm'], 8)} "
                     f"{f(r['bound_subject_error_max_mm'], 8)} {f(r['heading_error_max_deg'], 8)} "
                     f"{f(r['bound_heading_error_max_deg'], 8)} {f(r.get('curve_joint_error_max_mm'), 6)}/"
                     f"{f(r.get('curve_subject_error_max_mm'), 6)}  {r['verdict']:10} {r['binding_limit'] or ''}")
    for var, m in summary["metrics"].items():
        lines.append(f"{var}: {m['n_pass']} pass, {m['n_controller']} controller-limited, "
                     f"{m['n_hardware']} hardware-limited, {m['n_error']} failed of {m['n_cases']}; "
                     f"{m['n_curve_pass']} pass in the curve window")
    return "\n".join(lines)
