"""The ``tfs-kin linear`` study: the seed's straight-line experiments in simulation (chapters 5-8).

Experiments (``experiment``):

* ``platform``   -- the platform alone follows the torso (5.3); ``activity="platform-walk"`` is the seed's
  described 76-inch trial fed at 40 Hz, other activities use the chest of the synthetic recording;
* ``horizontal`` -- the left horizontal axis alone (platform locked) follows the knee relative to the chest,
  fed at 60 Hz (6.3);
* ``vertical``   -- the left vertical axis alone follows the knee height, fed at 60 Hz (7.3);
* ``tito``       -- platform + left horizontal axis, coupled, laser (50 Hz) and camera (60 Hz) errors (8.4);
* ``mimo``       -- all five channels, camera on the right (source) axes, the left axes aligned by the
  sensor-driven scheme of eqs 87-89 (8.3, 8.4);
* ``alignment``  -- a 100 mm virtual step seen by the right axis' camera, both horizontal axes, comparing
  sensor-driven and master-slave alignment (8.3, Figure 73).

``scheme`` picks the decoupler of the coupled experiments; ``params`` the platform model ("identified" or
"walk-calibrated"); every result records both, the motion source and the loop settings.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.interpolate import CubicSpline

from ..control import Alignment, ClosedLoop
from ..dynamics.calibration import WALK_DURATION_S, WALK_INPUT_HZ, described_walk
from ..dynamics.channels import PARAM_SETS, channel_parameters
from ..dynamics.multibody import physical_params
from ..errors import InputError, ModelError
from ..metrics import error_stats_mm, travel_used_mm
from ..params import GEOMETRY, RATES, SEED
from ..report import StudyResult
from ..validation import choice, finite_scalar

ACTIVITIES = ("gait", "step-up", "step-down", "chair-rise", "deep-knee-bend", "platform-walk", "virtual-step")
EXPERIMENTS = ("platform", "horizontal", "vertical", "tito", "mimo", "alignment")
SCHEMES = ("coupled", "simplified", "inverted", "ideal")
DEFAULT_EXPERIMENT = {
    "gait": "mimo",
    "step-up": "vertical",
    "step-down": "vertical",
    "chair-rise": "vertical",
    "deep-knee-bend": "vertical",
    "platform-walk": "platform",
    "virtual-step": "alignment",
}
CHANNELS_OF = {
    "platform": ("platform",),
    "horizontal": ("lx",),
    "vertical": ("lz",),
    "tito": ("platform", "lx"),
    "mimo": ("platform", "rx", "lx", "rz", "lz"),
    "alignment": ("rx", "lx"),
}
VIRTUAL_STEP_M = 0.100
VIRTUAL_STEP_AT_S = 0.5
VIRTUAL_STEP_DURATION_S = 2.0
#: walking speeds accepted for ``speed_mps`` (m/s). Assumption: people switch from walking to running near
#: 2 m/s and the fastest race walkers reach about 4 m/s; 3 m/s bounds any walk the TFS is meant to follow,
#: and rejects a speed given in the wrong unit (e.g. mm/s or km/h passed as m/s).
WALK_SPEED_RANGE_MPS = (0.0, 3.0)


def _synthetic(activity: str, height_in: float, seed: int, speed_mps: float | None = None):
    try:
        from ..motion.synthetic import synthetic
    except ImportError as exc:  # pragma: no cover - the motion module ships with the package
        raise InputError(f"activity {activity!r} needs tfs_kin.motion.synthetic ({exc})") from None
    extra = {} if speed_mps is None else {"speed_mps": float(speed_mps)}
    return synthetic(activity, height_in=height_in, seed=seed, **extra)


def _preprocessed(activity: str, height_in: float, seed: int, speed_mps: float | None = None):
    """The synthetic recording through the seed pipeline (4.3: 60 Hz clamped spline, 3 Hz Butterworth)."""
    from ..motion.pipeline import preprocess

    return preprocess(_synthetic(activity, height_in, seed, speed_mps))


def motion_inputs(activity: str, height_in: float = 66.0, seed: int = 0, dt: float = 1e-3,
                  speed_mps: float | None = None) -> dict:  # fmt: skip
    """Torso and knee trajectories on the control ticks (m, activity frame: walking along +x, z up).

    Returns ``t``, ``torso_x`` (chest), ``knee_x``, ``knee_z`` and ``source``. The synthetic recording goes
    through the seed pipeline (60 Hz, 3 Hz low-pass) and a cubic spline to the control rate; the sensors
    then sample it.
    """
    choice(activity, "activity", ACTIVITIES)
    if speed_mps is not None:
        if activity != "gait":
            raise InputError(f"speed_mps applies to the gait activity only, not {activity!r}")
        speed_mps = finite_scalar(speed_mps, "speed_mps", positive=True)
        lo, hi = WALK_SPEED_RANGE_MPS
        if not lo < speed_mps <= hi:
            raise InputError(f"speed_mps: {speed_mps:g} m/s is not a human walking speed ({lo:g} < v <= {hi:g} m/s)")
    if activity == "platform-walk":
        t = np.arange(int(round(WALK_DURATION_S / dt)) + 1) * dt
        x, _, _ = described_walk(t)
        return {"t": t, "torso_x": x, "knee_x": x, "knee_z": np.full_like(t, GEOMETRY.vertical_home_m),
                "source": "described walk of 5.3 (76-inch subject)"}  # fmt: skip
    if activity == "virtual-step":
        t = np.arange(int(round(VIRTUAL_STEP_DURATION_S / dt)) + 1) * dt
        step = np.where(t >= VIRTUAL_STEP_AT_S, VIRTUAL_STEP_M, 0.0)
        return {"t": t, "torso_x": np.zeros_like(t), "knee_x": step,
                "knee_z": np.full_like(t, GEOMETRY.vertical_home_m), "source": "100 mm virtual step (8.3)"}  # fmt: skip
    rec = _preprocessed(activity, height_in, seed, speed_mps)
    t = np.arange(int(np.floor(rec.time[-1] / dt)) + 1) * dt
    chest = CubicSpline(rec.time, rec.joints["chest"], axis=0)(t)
    knee = CubicSpline(rec.time, rec.joints["knee_left"], axis=0)(t)
    return {"t": t, "torso_x": chest[:, 0], "knee_x": knee[:, 0], "knee_z": knee[:, 2],
            "source": f"tfs_kin.motion.synthetic({activity!r}, height_in={height_in:g}, seed={seed}"
                      + ("" if speed_mps is None else f", speed_mps={speed_mps:g}") + ") + preprocess"}  # fmt: skip


def build_experiment(experiment: str, scheme: str, params: str, motion: dict, *, dt: float = 1e-3,
                     horizontal: str = "simple", alignment_kind: str = "sensor", seed: int = 0,
                     noise_std_m: float = 0.0, quantization_m: float = 0.0, feed_hz: float | None = None,
                     controller: str = "pd"):  # fmt: skip
    """(ClosedLoop, reference (N, n)) of one experiment on ``motion`` (see module docstring)."""
    choice(experiment, "experiment", EXPERIMENTS)
    xt, xk, zk = motion["torso_x"], motion["knee_x"], motion["knee_z"]
    chans = CHANNELS_OF[experiment]
    cam, laser = RATES.camera_hz, RATES.laser_hz
    kw = dict(dt=dt, horizontal=horizontal, seed=seed, quantization_m=quantization_m, controller=controller)
    noise = {c: noise_std_m for c in chans} if noise_std_m > 0 else None
    if experiment in ("platform", "horizontal", "vertical"):
        if experiment == "platform":
            feed = WALK_INPUT_HZ if motion["source"].startswith("described") else cam
            sig = xt - xt[0]
        elif experiment == "horizontal":
            feed, sig = cam, xk - xt
        else:
            feed, sig = cam, zk
        feed = feed if feed_hz is None else feed_hz
        # the fed data are sampled (ZOH) at ``feed``: the controller sees a new error each feed sample
        loop = ClosedLoop(chans, params, "coupled", ground_reference=False, noise_std_m=noise,
                          sensor_rate_hz={chans[0]: feed}, **kw)  # fmt: skip
        return loop, sig[:, None]
    x0 = xt[0]
    if experiment == "tito":
        ref = np.stack([xt - x0, xk - x0], axis=1)
        rates = {"platform": laser, "lx": cam}
        align = None
    elif experiment == "mimo":
        ref = np.stack([xt - x0, xk - x0, xk - x0, zk, zk], axis=1)
        rates = {"platform": laser, "rx": cam, "lx": cam, "rz": cam, "lz": cam}
        align = [Alignment("lx", "rx", alignment_kind), Alignment("lz", "rz", alignment_kind)]
    else:  # alignment: platform locked, both horizontal axes, camera on the right axis
        ref = np.stack([xk, xk], axis=1)
        rates = {"rx": cam, "lx": cam}
        align = [Alignment("lx", "rx", alignment_kind)]
        scheme = "coupled"
    plant = params
    if experiment in ("mimo", "alignment"):
        # the two sides differ physically (rx carries 50 kg, lx 47 kg, Table 1) while the decoupler keeps the
        # identified identical-axes model: the alignment deviation comes from that difference
        plant = physical_params(channel_parameters(params, horizontal))
    loop = ClosedLoop(chans, plant, scheme, sensor_rate_hz=rates, alignment=align, noise_std_m=noise,
                      design_params=channel_parameters(params), label=params, **kw)  # fmt: skip
    return loop, ref


def experiment_metrics(experiment: str, res) -> dict:
    """SPEC section 9 metrics (mm, %, s) of a simulation result ``res`` (:class:`SimResult`)."""
    ch = res.channels
    err, y, u, dt = res.error, res.y, res.u, res.t[1] - res.t[0]
    metrics: dict = {}
    joint_x = joint_z = None
    if experiment == "horizontal":
        joint_x = err[:, ch.index("lx")]
    elif experiment == "vertical":
        joint_z = err[:, ch.index("lz")]
    elif experiment == "tito":
        joint_x = err[:, ch.index("lx")]
    elif experiment == "mimo":
        joint_x, joint_z = err[:, ch.index("rx")], err[:, ch.index("rz")]
    elif experiment == "alignment":
        joint_x = err[:, ch.index("rx")]
    if joint_x is not None or joint_z is not None:
        jx = np.zeros(len(res.t)) if joint_x is None else joint_x
        jz = np.zeros(len(res.t)) if joint_z is None else joint_z
        metrics.update(error_stats_mm(np.stack([jx, jz], axis=1), "joint_error"))
        metrics["joint_error_x_max_mm"] = float(np.max(np.abs(jx)) * 1e3) if joint_x is not None else None
        metrics["joint_error_z_max_mm"] = float(np.max(np.abs(jz)) * 1e3) if joint_z is not None else None
    else:
        metrics.update({k: None for k in ("joint_error_max_mm", "joint_error_rms_mm", "joint_error_p95_mm",
                                          "joint_error_x_max_mm", "joint_error_z_max_mm")})  # fmt: skip
    metrics["subject_error_max_mm"] = (
        float(np.max(np.abs(err[:, ch.index("platform")])) * 1e3) if "platform" in ch else None
    )
    metrics["heading_error_max_deg"] = None  # straight-line study: no yaw channel
    devs = []
    for a, b in (("rx", "lx"), ("rz", "lz")):
        if a in ch and b in ch:
            devs.append(np.max(np.abs(y[:, ch.index(a)] - y[:, ch.index(b)])))
    metrics["alignment_dev_max_mm"] = float(max(devs) * 1e3) if devs else None
    # effort: max |u| as % of the saturation limit on the side it acts (a vertical's range is shifted by u_g)
    up = np.max(u, axis=0) / res.saturation_v[:, 1]
    down = np.max(-u, axis=0) / -res.saturation_v[:, 0]
    metrics["effort_max_pct"] = {c: float(100.0 * max(up[i], down[i], 0.0)) for i, c in enumerate(ch)}
    lo, hi = res.saturation_v[:, 0], res.saturation_v[:, 1]
    at_limit = (u <= lo + 1e-9) | (u >= hi - 1e-9)
    metrics["time_saturated_s"] = {c: float(np.count_nonzero(at_limit[:, i]) * dt) for i, c in enumerate(ch)}
    horiz = [i for i, c in enumerate(ch) if c in ("rx", "lx")]
    metrics["travel_used_mm"] = max((travel_used_mm(y[:, i]) for i in horiz), default=None)
    half = 0.5 * GEOMETRY.horizontal_travel_m
    viol = 0
    for i, c in enumerate(ch):
        if c in ("rx", "lx") and experiment not in ("horizontal",):
            viol += int(np.count_nonzero(np.abs(y[:, i]) > half))
        if c in ("rz", "lz"):
            viol += int(np.count_nonzero((y[:, i] < GEOMETRY.vertical_min_m) | (y[:, i] > GEOMETRY.vertical_max_m)))
    metrics["constraint_violations"] = viol
    metrics["steer_rate_max_dps"] = None
    metrics["channel_error_max_mm"] = {c: float(np.max(np.abs(err[:, i])) * 1e3) for i, c in enumerate(ch)}
    metrics["channel_error_mean_mm"] = {c: float(np.mean(np.abs(err[:, i])) * 1e3) for i, c in enumerate(ch)}
    return metrics


SEED_FIGURES = {
    "platform": {"subject_error_max_mm": SEED.platform_walk_error_max_m * 1e3},
    "horizontal": {"joint_error_x_max_mm": SEED.horizontal_walk_error_max_m * 1e3},
    "vertical": {"joint_error_z_max_mm": SEED.vertical_walk_error_max_m * 1e3,
                 "effort_max_pct.lz": SEED.vertical_walk_effort_max * 100},  # fmt: skip
    "tito": {"subject_error_max_mm": {"coupled": SEED.coupled_platform_error_m * 1e3,
                                      "simplified": SEED.simplified_platform_error_m * 1e3,
                                      "inverted": SEED.inverted_platform_error_m * 1e3},
             "joint_error_x_max_mm": SEED.horizontal_walk_error_max_m * 1e3},  # fmt: skip
    "mimo": {"alignment_dev_max_mm": SEED.axis_deviation_max_m * 1e3, "travel_used_mm": 250.0},
    "alignment": {"alignment_dev_max_mm": SEED.alignment_step_dev_max_m * 1e3},
}


def simulate(activity: str = "gait", scheme: str = "coupled", params: str = "identified", *,
             experiment: str | None = None, horizontal: str = "simple", height_in: float = 66.0, seed: int = 0,
             dt: float = 1e-3, alignment_kind: str = "sensor", noise_std_m: float = 0.0,
             quantization_m: float = 0.0, speed_mps: float | None = None, controller: str = "pd"):  # fmt: skip
    """Run one experiment; returns ``(SimResult, motion, experiment)`` (see :func:`run`)."""
    choice(activity, "activity", ACTIVITIES)
    choice(scheme, "scheme", SCHEMES)
    choice(params, "params", PARAM_SETS)
    experiment = DEFAULT_EXPERIMENT[activity] if experiment is None else choice(experiment, "experiment", EXPERIMENTS)
    dt = finite_scalar(dt, "dt", positive=True)
    if activity == "virtual-step" and experiment != "alignment":
        raise InputError("activity 'virtual-step' runs the 'alignment' experiment only")
    motion = motion_inputs(activity, height_in, seed, dt, speed_mps)
    loop, ref = build_experiment(experiment, scheme, params, motion, dt=dt, horizontal=horizontal,
                                 alignment_kind=alignment_kind, seed=seed, noise_std_m=noise_std_m,
                                 quantization_m=quantization_m, controller=controller)  # fmt: skip
    return loop.simulate(ref), motion, experiment


def run(activity: str = "gait", scheme: str = "coupled", params: str = "identified", **options) -> StudyResult:
    """The ``tfs-kin linear`` study: one experiment, its section-9 metrics and the seed's figures beside them.

    ``options``: ``experiment``, ``horizontal`` (plant friction model), ``height_in``, ``seed``, ``dt``,
    ``alignment_kind`` (``"sensor"`` / ``"master-slave"``), ``noise_std_m``, ``quantization_m``, ``speed_mps`` (gait
    walking speed; default the synthetic subject's), ``controller`` (``"pd"``, the seed's tuned PD, or
    ``"legacy-pi"``, the pre-seed error-scheduled PI).
    """
    t0 = time.perf_counter()
    inject = tuple(options.pop("inject", ()) or ())
    raw, motion, experiment = simulate(activity, scheme, params, **options)
    # every run is supervised (issue 10), as the real machine is: the metrics are those of the supervised run
    res, events = supervised(raw, inject)
    wall = time.perf_counter() - t0
    metrics = experiment_metrics(experiment, res)
    trip = res.info.get("safety_trip_s")
    metrics["safety_trip_s"] = trip
    extra = {"seed_figures": SEED_FIGURES.get(experiment, {})}
    if trip is not None:
        # the controller's own performance over the whole motion, had nothing stopped it (what the seed's
        # figures describe); reported beside the supervised metrics, never instead of them
        extra["unsupervised_metrics"] = experiment_metrics(experiment, raw)
    inputs = {
        "activity": activity,
        "experiment": experiment,
        "scheme": res.info["scheme"],
        "params": params,
        "horizontal_model": options.get("horizontal", "simple"),
        "controller": res.info["controller"],
        "channels": list(res.channels),
        "motion": motion["source"],
        "dt_s": float(res.t[1] - res.t[0]),
        "camera_hz": RATES.camera_hz,
        "laser_hz": RATES.laser_hz,
        "alignment": options.get("alignment_kind", "sensor"),
    }
    if inject:
        inputs["inject"] = [str(i) if isinstance(i, str) else f"{i.fault}@{i.t_s:g}" for i in inject]
    return StudyResult("linear", inputs, metrics, wall, simulated_s=float(res.t[-1]), events=events, extra=extra)


def supervised(res, injections):
    """``res`` as it runs under the safety supervisor with ``injections`` (``"fault@t"``), and the events.

    The supervisor is replayed over the channels' encoder readings (:mod:`tfs_kin.safety.replay`); from the
    first tick with the drives disabled every channel gets zero voltage and brakes to rest
    (:data:`~tfs_kin.safety.replay.BRAKE_DECEL_MPS2`), and the errors are re-evaluated on the braked motion.
    """
    from ..safety.replay import BRAKE_DECEL_MPS2, brake_trajectory, supervise

    ch = list(res.channels)

    def encoders(y):
        enc = {c: y[:, ch.index(c)] for c in ("rx", "lx", "rz", "lz") if c in ch}
        for a, b in (("rx", "lx"), ("lx", "rx"), ("rz", "lz"), ("lz", "rz")):
            if a in enc and b not in enc:
                enc[b] = enc[a]  # one side of a pair simulated: the other side follows it exactly
        return enc

    run = supervise(res.t, injections, **encoders(res.y))
    if run.trip_index is None:
        return res, run.events
    k = run.trip_index
    decel = [BRAKE_DECEL_MPS2["platform" if c == "platform" else "axis"] for c in ch]
    y, v = brake_trajectory(res.t, res.y, res.v, k, decel)
    # the events after the trip are those the supervisor sees on the BRAKED motion (up to the trip tick the two
    # motions are the same, so the first trip is unchanged)
    run = supervise(res.t, injections, **encoders(y))
    if run.trip_index != k:  # pragma: no cover - the motions agree up to k by construction
        raise ModelError(f"supervised replay: braked run tripped at sample {run.trip_index}, not {k}")
    u = res.u.copy()
    u[k:] = 0.0
    m = res.m.copy()
    m[k:] = 0.0
    err = res.reference - y @ np.ascontiguousarray(np.asarray(res.info["output_map"]).T)
    info = dict(res.info, safety_trip_s=float(res.t[k]))
    out = type(res)(res.channels, res.t, y, v, u, m, err, res.reference, res.saturation_v, info)
    return out, run.events


def plot_result(res, path, title: str | None = None):
    """Error and effort of every channel against time, like the seed's Figures 75-82 (PNG via
    :func:`tfs_kin.viz.plots.plot_timeseries_grid`)."""
    from ..viz.plots import plot_timeseries_grid

    series, ylabels, limits = {}, {}, {}
    for i, c in enumerate(res.channels):
        series[f"{c} error"] = res.error[:, i] * 1e3
        ylabels[f"{c} error"] = "mm"
        series[f"{c} effort"] = res.u[:, i]
        ylabels[f"{c} effort"] = "V"
        limits[f"{c} effort"] = [float(res.saturation_v[i, 0]), float(res.saturation_v[i, 1])]
    return plot_timeseries_grid(path, res.t, series, ncols=2, title=title, ylabels=ylabels, limits=limits)
