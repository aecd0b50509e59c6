"""The curvilinear follow study (issue 9): recorded or synthetic motion -> sensors -> estimator -> controller
-> Ruckig smoothing -> SteeringLimiter -> plant -> metrics -> report.

One way for data to flow, one tick at a time (1 kHz by default):

1. **motion**: :func:`tfs_kin.motion.synthetic` or :func:`tfs_kin.motion.load` + :func:`~tfs_kin.motion.preprocess`,
   sampled at the control rate (:mod:`.follow_motion`);
2. **sensors** (:mod:`.follow_sensors`): camera (60 Hz, latency, noise, dropouts, occlusions) and laser (50 Hz),
   measured against the *simulated* platform and axes;
3. **estimator** (:class:`tfs_kin.estimation.KinematicFilter`): joint and torso in the world frame, predicted
   to the present tick, with a "predicting" flag;
4. **controller** at ``controller_hz`` (:mod:`.follow_control`): a plan ``(p, v)`` of the 7 reference DOFs
   ``[x, y, yaw, rx, lx, rz, lz]``;
5. **Ruckig smoothing** (:class:`tfs_kin.trajectories.OnlineSmoother`, causal controllers; the preview plan is
   tracked as it is): the reference is the plan's linear
   extrapolation plus a Ruckig-smoothed blend ``delta``: at each new plan, the jump between the old and the new
   extrapolation is put into ``delta``'s state and Ruckig brings ``delta`` back to rest at 0, jerk-limited. The
   reference is thus continuous in position and velocity with bounded acceleration and jerk, and it does not
   lag (a position-only Ruckig target arrives at rest, which lags a moving target by its braking distance);
6. **steering**: ``steering="icr"`` (default), on every tick in the compiled loop: the exact ICR inverse
   (eq 1) of the tick's twist command, each wheel on the branch nearer its last goal, shaped along the
   servos' own braking law into a command within their rate and acceleration limits (no feed-forward of the
   goal's rate, so a goal that turns back is never overrun: measured, feeding the raw goal forward overran a
   U-turn's steering by ~17 degrees and tripped the soft limits); below ``STEER_HOLD_SPEED_MPS`` the twist is a
   standing subject's sway, and the wheels keep their headings or turn to those of the preview plan's next
   motion. ``"limiter"``: :class:`tfs_kin.wheels.SteeringLimiter` (rate- and acceleration-limited,
   rigid-body-consistent) on every tick; ``"icr-period"``: the ICR inverse once per controller period;
7. **servos + plant** (:class:`tfs_kin.plant.PlanarPlant`): the platform servo computes the generalized force
   of a critically damped error response (feed-forward of the reference acceleration and of the damping) and
   pushes it along the twists the present steer angles admit with the least wheel force; the axes get a PD with
   the seed's gains (eqs 27, 38) plus feed-forward, decoupling of the platform acceleration (eq 41), the
   platform's own tracking error; each source/detector pair is commanded by one law (:mod:`.follow_axes`:
   common and differential mode, equal saturation scaling, one travel) so that the pair stays aligned;
   every voltage is saturated. ``controller="pd"`` drops all feed-forward (the seed's PD, eq 19, per platform
   DOF);
8. **supervisor** (always; default :class:`tfs_kin.safety.Supervisor`, armed auto): called every tick with the encoder
   readings; when it disables the drives the same tick's voltages are zero and the brakes hold;
9. **metrics** (SPEC section 9) and the **feasibility bound** (:mod:`.follow_bound`) -> :class:`StudyResult`.

Where it runs: Python once per controller period (sensors against the recorded states of the ticks just run,
estimator, controller, blend, steering, and the supervisor's verdict for each tick of the period, checked
after the period and re-run from the period's start where it changed); the ticks themselves in one compiled
call (:func:`.follow_kernel.run_ticks`, numba). Same results as the tick-by-tick loop to round-off
(``tests/test_follow_fast.py``; docs/follow.md, "Speed").
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..control.gains import seed_pd
from ..errors import InputError, ModelError
from ..estimation import KinematicFilter
from ..params import LIMITS
from ..report import StudyResult
from ..validation import choice, finite_scalar
from . import follow_kernel as FK
from .follow_axes import AxisPairServo
from .follow_control import (
    AXIS_REF_MARGIN_M,
    CONTROLLERS,
    START_MARGIN_M,
    StationController,
    StationGeometry,
    WholeBodyController,
)
from .follow_motion import JOINTS, SIDES, SubjectMotion, subject_motion
from .follow_sensors import SensorConfig, SensorFeed, SensorStreams

ACTIVITIES = ("gait", "curvilinear-walk", "chair-rise", "deep-knee-bend", "step-up", "step-down")
VARIANTS = ("2miwd", "4miwd")
STEERING_MODES = ("icr", "icr-period", "limiter")
#: below this wheel speed (m/s, the fastest wheel of the steering twist) the twist's direction is a standing
#: subject's sway or a small step, not a course: the wheels keep their headings, or turn to those of the
#: plan's next motion faster than twice this. Measured: 0.02 let a plan's 0.06 m/s step back before a 1.4 m/s
#: walk (envelope, R = 4 m) sweep the wheels round (joint 299 mm); 0.05: 3.8 mm, the six motions unchanged
STEER_HOLD_SPEED_MPS = 0.05
#: how far ahead the preview plan is searched for the next motion whose headings the wheels pre-set (s)
PRESTEER_HORIZON_S = 3.0
PARAM_SETS = ("identified", "walk-calibrated")
#: natural frequency of the platform servo (rad/s): the seed's platform PD (eq 19) on the identified model
#: gives ~4 rad/s; critically damped here because the walk-calibrated platform has almost no damping
PLATFORM_WN_RPS = 4.0
#: saturation of the platform pose errors used by the steering and the platform servo (m, rad)
POSE_ERR_SAT_M = 0.3
POSE_ERR_SAT_RAD = 0.3
#: alignment deviation beyond which a tick counts as a constraint violation (the encoder watchdog's tolerance)
ALIGNMENT_TOL_M = 0.005
#: largest change of an axis pair's differential velocity that one tick's steer step may cause through the
#: lateral tyre impulse, per second (m/s^2): well inside what the alignment law can absorb (two horizontal
#: axes: ~46 m/s^2 differential at 10 V). Near the 2-MIWD singular steering (both wheels across the
#: centreline) a free steer step kicks the carriages apart by up to 1.4 m/s in one tick (docs/follow.md)
STEER_IMPULSE_ACCEL_MPS2 = 5.0
#: longest the steering is held where even a shortened step would carry the whole impulse (s; assumption)
STEER_HOLD_MAX_S = 0.2
#: a shortened steer step that would still change a pair's differential velocity by more than this (m/s) is
#: held back: the alignment law absorbs 0.05 m/s with a ~0.1 mm gap (w_d = 200 rad/s), a 1 m/s kick is not
STEER_HOLD_JUMP_MPS = 0.05
#: compensate the axes' Coriolis/centrifugal forces (the plant's last bias) in the axis servo. Off: measured
#: on the Camargo U-turn it removed the station controller's soft-limit trip at ~8 s but made the whole-body
#: and station runs trip the misalignment interlock at 1.6 s / 2.2 s (cause not found yet)
BIAS_COMPENSATION = False


@dataclass(frozen=True)
class FollowConfig:
    """Inputs of one follow run (all SI). ``data`` is a motion file (else the synthetic ``activity``)."""

    activity: str = "curvilinear-walk"
    data: str | None = None
    joint: str = "knee"
    side: str = "left"
    variant: str = "2miwd"
    #: "preview" (default: the planned motion known in advance, best on every measured motion, docs/follow.md),
    #: or the causal "wholebody", "station", "pd"
    controller: str = "preview"
    params: str = "walk-calibrated"
    height_in: float = 66.0
    seed: int = 0
    duration_s: float | None = None
    dt: float = 1e-3
    controller_hz: float = 100.0
    #: prediction horizon of the controllers beyond "now" (s): covers the servo lag
    lookahead_s: float = 0.0
    #: jerk limit of the axes' reference blend (m/s^3). Assumption: the axes reach their 8 m/s^2 planning
    #: acceleration within ~10 ms (their electrical time constant is far shorter; LIMITS.jerk_mps3 = 200 would
    #: take 40 ms and the blend of successive plans would wander)
    blend_jerk_mps3: float = 1000.0
    #: pose-error gain of the twist that sets the steering (1/s); the seed's platform PD zero is 10 1/s
    steer_gain_per_s: float = 3.0
    #: process noise of the torso-heading filter (rad^2/s^3): small = follow the course, not the gait sway
    heading_process_noise: float = 0.05
    #: process noise of the joint filter (m^2/s^3)
    joint_process_noise: float = 20.0
    #: 1: the blend also carries the velocity jump between plans (C1 reference); 0: position only (C0)
    blend_velocity: float = 0.0
    sensors: SensorConfig = field(default_factory=SensorConfig)
    bound: bool = True
    #: preview controller: plan with the horizontal axes' reaction on the platform, feed the planned axis
    #: accelerations' reaction forward in the platform servo, and track the plan without the causal controllers'
    #: Ruckig blend (docs/follow.md, "Closing the gap"). False: the first version (one-way coupling, blend)
    preview_reaction: bool = True
    #: "icr" (default): the exact ICR inverse of the tick's twist command on every 1 kHz tick, shaped into a
    #: command the steering servos can follow (rate and acceleration limits, no run past the present goal),
    #: with the wheels held -- or pre-set to the plan's next motion -- while the twist is a standing subject's
    #: sway (STEER_HOLD_SPEED_MPS; :func:`.follow_kernel.tick_steering`) -- with the preview plan; the causal
    #: controllers re-plan once per period and so steer once per period. "icr-period": the first version, the
    #: ICR inverse once per controller period (a 100 Hz staircase). "limiter": tfs_kin.wheels.SteeringLimiter on
    #: every tick. Measured on the six motions of docs/follow.md ("Results of the ninth pass")
    steering: str = "icr"
    #: ``steering="limiter"`` with the preview controller: the twist the limiter is given carries the plan's
    #: velocity this far ahead (s) while the pose feedback stays at the present tick. 0.15 s: the best of the
    #: measured 0 / 0.03 / 0.08 / 0.12 / 0.15 / 0.2 / 0.25 / 0.3 / 0.35 s (docs/follow.md)
    steer_lead_s: float = 0.15
    #: ``steering="limiter"``: keep the kernel's steering-impulse slowing (STEER_IMPULSE_ACCEL_MPS2). False
    #: (default): the limiter's commands reach the plant as they are, so the plant's steer angles keep the
    #: limiter's rate and acceleration limits on every tick (a slowed or held step would break them)
    steer_impulse_limit: bool = False
    #: preview controller: cap the plan's joint error (image x, mm) and minimise the subject error within it
    #: (the Pareto point of the bound, docs/follow.md "Both goals at once"); None: the default objective
    preview_joint_cap_mm: float | None = None
    #: the plant's steering servo acceleration limit (rad/s^2); None (default): LIMITS.steer_accel_rps2 (20, an
    #: assumption), so the plant's steer angles keep both the rate and the acceleration limit on every tick.
    #: ``math.inf`` (or "inf"): the rate-only servo of the first version, which starts and stops within a tick
    plant_steer_accel_rps2: float | str | None = None
    #: the preview plan's heading: "limits" (default: :func:`.follow_bound.heading_plan`, the course within the
    #: platform's yaw-rate and yaw-acceleration limits) or "course" (the torso heading low-passed at 0.5 Hz,
    #: which in fast turns exceeds LIMITS.platform_yaw_rate_rps; the default before 2026-12-17). Measured
    #: (docs/follow.md, ninth pass): "limits" halves the CMU turn's subject error (63.9 -> 29.0 mm) and keeps
    #: its platform within 1.01 rad/s (was 1.31), the envelope keeps 31 / 30 passes with no supervisor stop
    preview_heading: str = "limits"

    def checked(self) -> FollowConfig:
        choice(self.activity, "activity", ACTIVITIES)
        choice(self.joint, "joint", JOINTS)
        choice(self.side, "side", SIDES)
        choice(self.variant, "variant", VARIANTS)
        choice(self.controller, "controller", CONTROLLERS)
        choice(self.params, "params", PARAM_SETS)
        choice(self.steering, "steering", STEERING_MODES)
        choice(self.preview_heading, "preview_heading", ("course", "limits"))
        finite_scalar(self.dt, "dt", positive=True)
        finite_scalar(self.controller_hz, "controller_hz", positive=True)
        finite_scalar(self.steer_lead_s, "steer_lead_s", nonnegative=True)
        if self.duration_s is not None:
            finite_scalar(self.duration_s, "duration_s", positive=True)
        if self.preview_joint_cap_mm is not None:
            finite_scalar(self.preview_joint_cap_mm, "preview_joint_cap_mm", positive=True)
        a = self.plant_steer_accel_rps2
        if a == "inf":
            a = math.inf
        if a is not None and not (isinstance(a, (int, float)) and not isinstance(a, bool) and a > 0.0):
            raise InputError(f"plant_steer_accel_rps2 must be a number > 0 (inf allowed) or None, got {a!r}")
        if 1.0 / self.controller_hz < self.dt * (1 - 1e-9):
            raise InputError("controller_hz: the controller cannot run faster than the control tick")
        return self

    def inputs(self) -> dict:
        d = asdict(self)
        d["sensors"] = asdict(self.sensors)
        if d["plant_steer_accel_rps2"] == math.inf:  # JSON has no infinity (the report writes null = LIMITS)
            d["plant_steer_accel_rps2"] = "inf"
        return d

    @property
    def steer_accel_rps2(self) -> float | None:
        """:attr:`plant_steer_accel_rps2` as a number (None: LIMITS)."""
        a = self.plant_steer_accel_rps2
        return math.inf if a == "inf" else a


@dataclass
class FollowRun:
    """A finished run: the :class:`StudyResult`, the per-tick time series and the subject motion."""

    result: StudyResult
    series: dict
    motion: SubjectMotion
    config: FollowConfig
    robot: object = None


# --------------------------------------------------------------------------------------------------------
def load_motion(cfg: FollowConfig):
    """The recording the run follows: ``cfg.data`` loaded and preprocessed, or the synthetic activity."""
    from .. import motion as tkm

    if cfg.data is not None:
        path = Path(cfg.data)
        if not path.is_file():
            raise InputError(f"--data: no such file {path}")
        rec = tkm.load(path)
        prep = getattr(tkm, "preprocess", None)
        return prep(rec) if prep is not None else rec
    synth = getattr(tkm, "synthetic", None)
    if synth is None:
        raise ModelError("tfs_kin.motion.synthetic is not available in this build: pass --data FILE")
    return synth(cfg.activity, height_in=cfg.height_in, seed=cfg.seed)


def _icr_flip(icr, twist, current):
    """Exact ICR inverse (tfs_kin.wheels) with each wheel flipped to the heading nearer ``current``.
    (The flip on Python floats: 2-4 wheels, NumPy's per-call overhead was 25 us at 100 Hz.)"""
    st = icr.inverse(twist, previous=current)
    ang, spd, cur = st.angles.tolist(), st.speeds.tolist(), np.asarray(current, dtype=float).tolist()
    two_pi = 2.0 * math.pi
    for i, (a, c) in enumerate(zip(ang, cur, strict=True)):
        if abs((a - c + math.pi) % two_pi - math.pi) > 0.5 * math.pi:
            ang[i] = (a + two_pi) % two_pi - math.pi
            spd[i] = -spd[i]
    return np.array(ang), np.array(spd)


class _Estimators:
    """Joint (3-D) and torso (x, y, yaw) filters fed by the sensor queues."""

    def __init__(self, sc: SensorConfig, heading_q: float = 0.2, joint_q: float = 5.0):
        self.joint = KinematicFilter(
            3, order=1, process_noise=joint_q, measurement_noise=max(sc.camera_noise_m, 1e-4), gate_floor=0.05,
            coast_s=0.1,
            stale_s=sc.camera_latency_s + 1.5 / sc.camera_hz,
        )
        stale = sc.laser_latency_s + 1.5 / sc.laser_hz
        self.torso_xy = KinematicFilter(
            2, order=1, process_noise=5.0, measurement_noise=max(sc.laser_noise_m, 1e-4), stale_s=stale,
            gate_sigma=5.0,
        )
        #: the heading filter is slower (small process noise): the platform should not copy the torso's
        #: gait-frequency yaw oscillation, only its course
        self.heading = KinematicFilter(
            1, order=1, process_noise=heading_q, measurement_noise=max(sc.laser_heading_noise_rad, 1e-4),
            stale_s=stale, angle_dims=[0], gate_sigma=5.0,
        )
        self.torso = self

    @property
    def initialised(self) -> bool:
        return self.torso_xy.initialised and self.heading.initialised

    def update(self, t, z) -> None:
        self.torso_xy.update(t, z[:2])
        if self.heading.initialised:  # keep the yaw continuous with the filter state
            h = self.heading.x[0, 0]
            z = (z[0], z[1], h + ((z[2] - h + math.pi) % (2 * math.pi) - math.pi))
        self.heading.update(t, z[2:3])

    def predict(self, t):
        p, v = self.torso_xy.predict(t)
        ph, vh = self.heading.predict(t)
        return np.concatenate([p, ph]), np.concatenate([v, vh])

    def predicting(self, t) -> bool:
        return self.torso_xy.predicting(t) or self.heading.predicting(t)


# --------------------------------------------------------------------------------------------------------
def run_follow(cfg: FollowConfig | None = None, *, recording=None, supervisor=None, inject=(), progress=None,
               **overrides) -> FollowRun:
    """Run the closed loop of the module doc for ``cfg`` (fields may be overridden by keyword).

    ``recording``: a :class:`tfs_kin.motion.Recording` to follow instead of loading ``cfg.data`` / the synthetic
    activity. ``supervisor``: an object with ``step(t_s, inputs) -> outputs`` (``outputs.drives_enabled``,
    ``.brakes_engaged``, ``.xray_on``) and ``event_dicts()``, e.g. :class:`tfs_kin.safety.Supervisor`; default: a
    :class:`tfs_kin.safety.Supervisor` armed auto with the x-ray enabled (every run is supervised).
    ``inject``: faults ``[(fault, t_s), ...]`` or ``"fault@t"`` strings, given to that default
    :class:`tfs_kin.safety.Supervisor` when no supervisor is passed. ``progress``: callable(fraction) or None.
    Returns a :class:`FollowRun`; typed errors (:mod:`tfs_kin.errors`) on bad input.
    """
    import tfs_kin as tk

    from ..plant import PlanarPlant
    from ..trajectories import OnlineSmoother

    cfg = replace(cfg or FollowConfig(), **overrides).checked()
    wall0 = time.perf_counter()
    rec = recording if recording is not None else load_motion(cfg)
    mot = subject_motion(rec, cfg.joint, cfg.side, cfg.dt, cfg.duration_s)
    robot = tk.load_tfs(cfg.variant)
    plant = PlanarPlant(robot, dt=cfg.dt, params=cfg.params, max_steer_accel=cfg.steer_accel_rps2)
    geo = StationGeometry(robot)
    dt = cfg.dt
    K = mot.t.size
    sc = cfg.sensors
    streams = SensorStreams(sc, mot.duration_s, seed=cfg.seed)

    # --- start on station, moving with the subject (a recording may start mid-stride) ------------------
    # (the preview plan's start: its planned heading, which begins at the torso's with the torso's rate)
    tor0 = mot.torso
    if cfg.controller == "preview" and cfg.preview_heading == "limits":
        from .follow_bound import platform_heading

        tor0 = mot.torso.copy()
        tor0[:, 2] = platform_heading(mot)[0]
    ref_p = geo.station(tor0[0], mot.joint[0], START_MARGIN_M)
    h0 = min(int(round(0.2 / dt)), K - 1)  # 0.2 s: the heading of a recording is noisy at the frame rate
    ref_v = (geo.station(tor0[h0], mot.joint[h0], START_MARGIN_M) - ref_p) / (h0 * dt)
    q0 = robot.neutral()
    q0[0], q0[1], q0[2], q0[3] = ref_p[0], ref_p[1], math.cos(ref_p[2]), math.sin(ref_p[2])
    for k, a in enumerate(("rx", "lx", "rz", "lz")):
        q0[robot.q_index(a)] = ref_p[3 + k]
    c0, s0 = math.cos(ref_p[2]), math.sin(ref_p[2])
    tw0 = (c0 * ref_v[0] + s0 * ref_v[1], -s0 * ref_v[0] + c0 * ref_v[1], ref_v[2])
    from ..wheels import IcrSolver, SteeringLimiter

    icr = IcrSolver.from_robot(robot)
    steer0, _ = _icr_flip(icr, tw0, np.zeros(plant.n))
    plant.reset(q0, steer0, np.concatenate([tw0, ref_v[3:]]))

    supervisor = _make_supervisor(supervisor, inject)

    # --- controller, smoother, steering ----------------------------------------------------------------
    period = max(1, int(round(1.0 / (cfg.controller_hz * dt))))
    controller_used = cfg.controller
    if cfg.controller == "wholebody":
        try:
            ctrl = WholeBodyController(robot, period * dt, cfg.lookahead_s)
        except (ModelError, ImportError):
            ctrl, controller_used = StationController(geo, cfg.lookahead_s, True), "station"
    elif cfg.controller == "preview":
        from .follow_preview import PreviewController

        cap_mm = cfg.preview_joint_cap_mm
        plan0 = time.perf_counter()
        ctrl = PreviewController(mot, plant, geo, START_MARGIN_M, reaction=cfg.preview_reaction,
                                 heading=cfg.preview_heading,
                                 joint_cap_m=None if cap_mm is None else 1e-3 * cap_mm)
        ctrl.dt_s = dt
        plan_wall = time.perf_counter() - plan0
    elif cfg.controller == "station":
        ctrl = StationController(geo, cfg.lookahead_s, True)
    else:
        ctrl = StationController(geo, 0.0, False)
    if controller_used != "preview":
        plan_wall = 0.0
    feedforward = cfg.controller != "pd"
    pre_P = pre_V = pre_A = None
    presteer = np.full((K, plant.n), np.nan)
    if controller_used == "preview":
        pre_P, pre_V, pre_A = ctrl.P, ctrl.V, ctrl.A
        presteer = _presteer_table(pre_P, pre_V, icr, STEER_HOLD_SPEED_MPS, int(round(PRESTEER_HORIZON_S / dt)))
        u0 = [math.hypot(tw0[0] - tw0[2] * y, tw0[1] + tw0[2] * x) for x, y in plant.wheels]
        if max(u0) < STEER_HOLD_SPEED_MPS and np.isfinite(presteer[0]).all():
            # a standing start: the wheels start on the headings of the plan's first motion, not on the ICR
            # direction of the standing subject's sway
            plant.reset(q0, presteer[0].copy(), np.concatenate([tw0, ref_v[3:]]))
    L = LIMITS
    vmax = [L.platform_speed_mps] * 2 + [L.platform_yaw_rate_rps]
    vmax += [L.horizontal_speed_mps] * 2 + [L.vertical_speed_mps] * 2
    amax = [L.platform_accel_mps2] * 2 + [L.platform_yaw_accel_rps2]
    amax += [L.horizontal_accel_mps2] * 2 + [L.vertical_accel_mps2] * 2
    jmax = [L.jerk_mps3] * 3 + [cfg.blend_jerk_mps3] * 4
    vlin, wmax = L.platform_speed_mps, L.platform_yaw_rate_rps
    carry_v = float(cfg.blend_velocity)
    bvmax, bamax, bjmax = 0.99 * np.array(vmax), 0.99 * np.array(amax), np.array(jmax)
    blend = OnlineSmoother(7, dt, max_velocity=vmax, max_acceleration=amax, max_jerk=jmax,
                           initial_position=[0.0] * 7, synchronization="none")
    use_limiter = cfg.steering == "limiter"
    # the limiter runs at the plant's tick (1 kHz): its acceleration-limited angles are what the steering servos
    # follow; the ICR inverse runs once per controller period
    lim_dt = dt if use_limiter else period * dt
    limiter = SteeringLimiter(icr, dt=lim_dt)
    limiter.reset(plant.steer)
    angles = plant.steer.copy()
    for _ in range(int(2.0 / lim_dt)):  # bring the limiter up to the initial motion (it starts at rest)
        _, ach = limiter.step(tw0)
        if abs(ach[0] - tw0[0]) + abs(ach[1] - tw0[1]) + abs(ach[2] - tw0[2]) < 1e-9:
            break
    lim_step = limiter.step if use_limiter else None
    lead = int(round(cfg.steer_lead_s / dt))
    fallback_ticks = 0

    # --- servo gains (seed eqs 19, 27, 38) and feed-forward masses -----------------------------------
    kp_pose = float(cfg.steer_gain_per_s)
    # the seed's tuned PD gains (tfs_kin.control.seed_pd); the follow servos act on the encoder velocities of
    # the simulated plant, so the derivative filter of tfs_kin.control's sampled loops is not used here
    pds = {c: seed_pd(c) for c in ("platform", "rx", "lx", "rz", "lz")}
    kp_ax = np.array([pds[c].kp_v_per_m for c in ("rx", "lx", "rz", "lz")])
    kd_ax = np.array([pds[c].kd_v_s_per_m for c in ("rx", "lx", "rz", "lz")])
    M = plant._mass() + np.diag(plant.armature)
    m_ax = np.diag(M)[3:].copy()
    # platform servo gains (feed-forward controllers): critically damped, natural frequency PLATFORM_WN_RPS
    kp_pl, kv_pl = PLATFORM_WN_RPS**2, 2.0 * PLATFORM_WN_RPS
    c_pl = plant.c_wheel * plant.n
    pd_kp, pd_kd = pds["platform"].kp_v_per_m, pds["platform"].kd_v_s_per_m
    pd_scale = np.array([1.0, 1.0, M[2, 2] / M[0, 0]])
    n = plant.n
    axis_servo = AxisPairServo(m_ax, M[3:, :3], plant.c_axes, plant.b_axes, plant.sat_lo, plant.sat_hi,
                               geo.axis_lo + AXIS_REF_MARGIN_M, geo.axis_hi - AXIS_REF_MARGIN_M, kp_ax, kd_ax)

    steer_step = plant.max_steer_rate * dt
    hold_max = int(round(STEER_HOLD_MAX_S / dt))
    lp = np.zeros(FK.N_LP)
    lp[FK.LP_DT], lp[FK.LP_KP_POSE], lp[FK.LP_VLIN], lp[FK.LP_WMAX] = dt, kp_pose, vlin, wmax
    lp[FK.LP_DRIVE], lp[FK.LP_KP_PL], lp[FK.LP_KV_PL], lp[FK.LP_C_PL] = L.drive_speed_mps, kp_pl, kv_pl, c_pl
    lp[FK.LP_PD_KP], lp[FK.LP_PD_KD], lp[FK.LP_FF] = pd_kp, pd_kd, float(feedforward)
    lp[FK.LP_BIAS_COMP], lp[FK.LP_POSE_SAT_M], lp[FK.LP_POSE_SAT_RAD] = float(BIAS_COMPENSATION), POSE_ERR_SAT_M, \
        POSE_ERR_SAT_RAD
    jump_max = STEER_IMPULSE_ACCEL_MPS2 * dt if (not use_limiter or cfg.steer_impulse_limit) else math.inf
    # "icr" on the preview plan: per tick, shaped (the plan is known on every tick); the causal controllers'
    # plan changes once per controller period, and so does their ICR steering (measured: per tick, the station
    # controller's start on the CMU 90-degree turn tripped the soft limits at 0.4 s; per period it does not)
    tick_steer = cfg.steering == "icr" and pre_P is not None
    if math.isfinite(plant.max_steer_accel) and not tick_steer:
        # the steering-impulse slowing of the 100 Hz commands shortens a tick's step by shortening its command:
        # that assumes a servo that stops within the tick. A servo with inertia cannot (a shortened command only
        # makes it brake late); the shaped per-tick steering slows within the servo's acceleration instead
        jump_max = math.inf
    lp[FK.LP_STEER_STEP], lp[FK.LP_JUMP_MAX] = steer_step, jump_max
    lp[FK.LP_HOLD_JUMP], lp[FK.LP_HOLD_MAX], lp[FK.LP_PREVIEW] = STEER_HOLD_JUMP_MPS, hold_max, float(pre_P is not None)
    lp[FK.LP_PD_SX : FK.LP_PD_SZ + 1] = pd_scale
    lp[FK.LP_TICK_STEER], lp[FK.LP_HOLD_SPEED] = float(tick_steer), STEER_HOLD_SPEED_MPS
    axp = axis_servo.params()
    couple = np.ascontiguousarray(axis_servo.couple)
    M_p = np.ascontiguousarray(M[:3, :])
    cnt = np.zeros(FK.n_counters(plant.n))

    preview = pre_P is not None
    #: the preview plan tracked as it is (no blend of re-plan jumps: its tables are continuous)
    preview_direct = preview and cfg.preview_reaction
    lp[FK.LP_AXIS_FF] = float(preview_direct)
    if not preview:
        pre_P = pre_V = pre_A = np.zeros((1, 7))
    est = _Estimators(sc, cfg.heading_process_noise, cfg.joint_process_noise)
    feed = SensorFeed(streams, mot, geo, dt, K, est, plant.q, plant.iq_axes)

    # --- recording buffers -------------------------------------------------------------------------------
    S_pose = np.empty((K, 3))
    S_axes = np.empty((K, 4))
    S_nu = np.empty((K, 7))
    S_ud = np.empty((K, n))
    S_ua = np.empty((K, 4))
    S_steer = np.empty((K, n))
    S_speed = np.empty((K, n))
    S_ref = np.empty((K, 7))
    S_blend = np.empty((K, 7))
    S_xray = np.ones(K, dtype=bool)
    S_drives = np.ones(K, dtype=bool)
    S_slip = np.empty(K)
    S_est = np.full((K, 6), np.nan)  # joint (3) and torso (3) estimates at "now", held between controller ticks
    est_j = est_t = np.full(3, np.nan)
    S_twist_err = np.empty(K)
    records = (S_pose, S_axes, S_nu, S_ud, S_ua, S_steer, S_speed, S_ref, S_blend, S_slip, S_twist_err)

    plan_p, plan_v, t_plan = ref_p.copy(), ref_v.copy(), 0.0
    joint_fn = lambda t: est.joint.predict(t)  # noqa: E731
    torso_fn = lambda t: est.torso.predict(t)  # noqa: E731
    from ..safety.supervisor import SafetyInputs, Supervisor

    ctrl_ticks = 0
    report_every = max(1, K // 50)
    guess = (True, False)  # the supervisor's last verdict: (drives enabled, brakes engaged)
    batch_supervisor = isinstance(supervisor, Supervisor)
    zero7 = [0.0] * 7
    zero_blend = np.zeros((period, 7))
    wheels = plant.wheels
    pstate = plant.state_arrays()
    iq = plant.iq_axes
    loop0 = time.perf_counter()
    # Python runs once per controller period (sensors, estimator, controller, blend, steering, supervisor); the
    # ticks in between run compiled (follow_kernel.run_ticks)
    for k0 in range(0, K, period):
        k1 = min(k0 + period, K)
        t = k0 * dt
        # 2.-3. sensors captured up to this tick (against the recorded platform states), estimator updates
        feed.advance(k0, S_pose, S_axes)
        ready = est.joint.initialised and est.torso.initialised
        # 4. controller -> plan; 5. blend the jump with Ruckig
        tau = t - t_plan
        if ready and preview_direct:
            plan_p, plan_v = ctrl.plan(t, joint_fn, torso_fn, ref_p, ref_v)
            est_j, _ = est.joint.predict(t)
            est_t, _ = est.torso.predict(t)
            t_plan, tau = t, 0.0
            ctrl_ticks += 1
        elif ready:
            old_p = plan_p + plan_v * tau
            old_v = plan_v
            plan_p, plan_v = ctrl.plan(t, joint_fn, torso_fn, ref_p, ref_v)
            est_j, _ = est.joint.predict(t)
            est_t, _ = est.torso.predict(t)
            plan_p[2] = old_p[2] + ((plan_p[2] - old_p[2] + math.pi) % (2 * math.pi) - math.pi)
            bv = np.clip(blend.velocity + (old_v - plan_v) * carry_v, -bvmax, bvmax)
            ba = blend.acceleration
            ba = np.where(np.abs(bv) + ba * ba / (2.0 * bjmax) < bvmax, np.clip(ba, -bamax, bamax), 0.0)
            blend.reset(blend.position + old_p - plan_p, bv, ba)
            t_plan, tau = t, 0.0
            ctrl_ticks += 1
        S_est[k0:k1, :3] = est_j
        S_est[k0:k1, 3:] = est_t
        # the blend does not depend on the plant: its samples of this period at once, (3, m, 7)
        if preview_direct:
            BP = BV = BA = zero_blend[: k1 - k0]
        else:
            BP, BV, BA = np.array([blend.update(zero7) for _ in range(k1 - k0)]).transpose(1, 0, 2).copy()
        # 6. steering: the limiter on every tick of the period (1 kHz), else the ICR inverse once per period
        if lp[FK.LP_TICK_STEER] != 0.0:
            pass  # computed on every tick by the compiled loop (follow_kernel.tick_steering)
        elif lim_step is not None:
            angles, nfb = _limited_steering(lim_step, limiter, icr, plant, k0, k1, K, lead, preview, pre_P, pre_V,
                                            plan_p, plan_v, tau, BP, BV, lp, wheels, dt)
            fallback_ticks += nfb
        else:
            if preview:
                kk = min(k0 + 1, K - 1)
                r_p, r_v = pre_P[kk] + BP[0], pre_V[kk] + BV[0]
            else:
                r_p, r_v = plan_p + plan_v * (tau + dt) + BP[0], plan_v + BV[0]
            tw = tuple(FK.twist_command(plant.q, r_p, r_v, lp, wheels)[0])
            angles = np.tile(_icr_flip(icr, tw, plant.steer)[0], (k1 - k0, 1))
        # 7.-9. the ticks of this period, compiled; 8. the supervisor is asked on every tick with that tick's
        # encoder readings. Its verdict is assumed unchanged over the period and checked tick by tick
        # afterwards; where it changed, the period is re-run from its start up to that tick with the new
        # verdict (the plant is deterministic), so every tick uses the verdict of the same tick, as before
        kk = k0
        while kk < k1:
            snap, cnt0 = plant.snapshot(), cnt.copy()
            ax_prev = plant.q[iq].tolist()
            m = k1 - kk
            drives = np.full(m, guess[0])
            brakes = np.full(m, guess[1])
            off = kk - k0
            FK.run_ticks(kk, k1, plan_p, plan_v, t_plan, pre_P, pre_V, pre_A, BP[off:], BV[off:], BA[off:],
                         angles[off:], drives, brakes, lp, M_p, couple, axp, cnt, *records, *pstate, presteer)
            changed = None
            if batch_supervisor:  # the default supervisor: one call per period (quiet ticks vectorised)
                enc = np.vstack([ax_prev, S_axes[kk : k1 - 1]])
                n, d_out, b_out, x_out = supervisor.step_encoders(
                    np.arange(kk, k1) * dt, enc, stop=lambda dd, bb, g=guess: dd != g[0] or (not dd and bb != g[1])
                )
                S_xray[kk : kk + n] = x_out
                S_drives[kk : kk + n] = d_out
                verdict = (bool(d_out[-1]), bool(b_out[-1]))
                if verdict[0] != guess[0] or (not verdict[0] and verdict[1] != guess[1]):
                    changed, guess = n - 1, verdict
            else:
                enc = [ax_prev, *S_axes[kk : k1 - 1].tolist()]
                for j in range(m):
                    e = enc[j]
                    out = supervisor.step((kk + j) * dt, SafetyInputs.from_encoders(e[0], e[1], e[2], e[3]))
                    verdict = (bool(out.drives_enabled), bool(out.brakes_engaged))
                    S_xray[kk + j] = bool(out.xray_on)
                    S_drives[kk + j] = verdict[0]
                    if verdict[0] != guess[0] or (not verdict[0] and verdict[1] != guess[1]):
                        changed, guess = j, verdict
                        break
            if changed is None:
                break
            plant.restore(snap)
            cnt[:] = cnt0
            drives[changed], brakes[changed] = guess
            FK.run_ticks(kk, kk + changed + 1, plan_p, plan_v, t_plan, pre_P, pre_V, pre_A, BP[off:], BV[off:],
                         BA[off:], angles[off:], drives, brakes, lp, M_p, couple, axp, cnt, *records, *pstate, presteer)
            kk += changed + 1
        # the reference of the last tick (the causal controllers plan from it)
        jl = k1 - 1 - k0
        ref_p = S_ref[k1 - 1].copy()
        ref_v = pre_V[min(k1, K - 1)] + BV[jl] if preview else plan_v + BV[jl]
        if progress is not None and (k0 // report_every) != (k1 // report_every):
            progress(k0 / K)
    loop_wall = time.perf_counter() - loop0
    feed.advance(K - 1, S_pose, S_axes)  # samples arriving after the last controller tick (flags only)
    S_pred = feed.predicting_series()
    steer_slowed, steer_held = int(cnt[FK.CNT_SLOWED]), int(cnt[FK.CNT_HELD])
    series = {
        "t": mot.t, "pose": S_pose, "axes": S_axes, "nu": S_nu, "u_drive": S_ud, "u_axes": S_ua,
        "steer": S_steer, "speed_cmd": S_speed, "ref": S_ref, "blend": S_blend, "predicting": S_pred, "xray_on": S_xray,
        "drives_enabled": S_drives, "slip": S_slip, "estimate": S_est, "twist_excess": S_twist_err,
    }
    from .follow_metrics import follow_metrics

    metrics = follow_metrics(series, mot, plant, geo, limiter)
    metrics["controller_ticks"] = ctrl_ticks
    metrics["steering_fallback_ticks"] = fallback_ticks
    #: ticks on which the steering was slowed to keep the tyre impulse within STEER_IMPULSE_ACCEL_MPS2
    metrics["steering_impulse_limited_ticks"] = steer_slowed
    metrics["steering_impulse_held_ticks"] = steer_held
    #: simulated time / wall time of the closed loop alone (the JSON timing counts the whole run: motion
    #: generation, loop, metrics and the bound's LPs)
    metrics["loop_realtime_factor"] = mot.duration_s / loop_wall if loop_wall > 0 else None
    if controller_used == "preview":  # what the plan itself expects (perfect tracking): separates plan and servos
        metrics["preview_planned_joint_x_max_mm"] = ctrl.lp["joint_x_mm"]
        metrics["preview_planned_joint_z_max_mm"] = ctrl.lp["joint_z_mm"]
        metrics["preview_planned_standoff_max_mm"] = ctrl.lp["standoff_mm"]
    extra = {}
    if cfg.bound:
        from .follow_bound import feasibility_bound

        bound0 = time.perf_counter()
        bound = feasibility_bound(mot, plant, geo)
        bound_wall = time.perf_counter() - bound0
        metrics.update({f"bound_{k}": v for k, v in bound.items()})
    else:
        bound_wall = 0.0
    wall = time.perf_counter() - wall0
    inputs = cfg.inputs()
    inputs.update(controller_used=controller_used, recording=getattr(rec, "name", None),
                  torso_source=mot.torso_source, joint_name=mot.joint_name, duration_s=mot.duration_s,
                  loop_wall_s=loop_wall, plan_wall_s=plan_wall, bound_wall_s=bound_wall)
    if inject:  # as the linear and pitch studies report them
        inputs["inject"] = [i if isinstance(i, str) else (f"{i.fault}@{i.t_s:g}" if hasattr(i, "fault")
                                                          else f"{i[0]}@{float(i[1]):g}") for i in inject]  # fmt: skip
    events = supervisor.event_dicts() if supervisor is not None else None
    result = StudyResult("follow", inputs, metrics, wall, simulated_s=mot.duration_s, events=events, extra=extra)
    return FollowRun(result, series, mot, cfg, robot)


def _limited_steering(lim_step, limiter, icr, plant, k0, k1, K, lead, preview, pre_P, pre_V, plan_p, plan_v, tau,
                      BP, BV, lp, wheels, dt):
    """Steer angles (k1-k0, n) of the ticks ``k0 .. k1-1`` from :class:`tfs_kin.wheels.SteeringLimiter` run at
    the tick rate, and the number of ticks on which it fell back to the ICR inverse.

    Tick ``k`` gets the twist of :func:`.follow_kernel.twist_command` for that tick's reference (the preview
    plan at ``k+1``, its velocity ``lead`` ticks ahead; or the causal plan extrapolated), with the pose feedback
    evaluated on the platform pose predicted from the period's start at the present body twist,
    ``x(k) = x(k0) + R(yaw) nu_xy (k - k0) dt``, ``yaw(k) = yaw(k0) + wz (k - k0) dt``: the plant's ticks of the
    period run compiled after the steering is fixed, so the measured pose of tick k is not yet known.
    """
    m = k1 - k0
    out = np.empty((m, plant.n))
    q, nu = plant.q, plant.nu
    yaw0 = math.atan2(q[3], q[2])
    c0, s0 = math.cos(yaw0), math.sin(yaw0)
    vwx, vwy = c0 * nu[0] - s0 * nu[1], s0 * nu[0] + c0 * nu[1]
    qk = np.empty(4)
    fallbacks = 0
    for j in range(m):
        h = j * dt
        yaw = yaw0 + nu[2] * h
        qk[0], qk[1], qk[2], qk[3] = q[0] + vwx * h, q[1] + vwy * h, math.cos(yaw), math.sin(yaw)
        if preview:
            kk = min(k0 + j + 1, K - 1)
            r_p, r_v = pre_P[kk] + BP[j], pre_V[min(kk + lead, K - 1)] + BV[j]
        else:
            r_p, r_v = plan_p + plan_v * (tau + (j + 1) * dt) + BP[j], plan_v + BV[j]
        tw = tuple(FK.twist_command(qk, r_p, r_v, lp, wheels)[0])
        ang = lim_step(tw)[0].angles
        if not np.isfinite(ang).all():  # safe fallback: the exact ICR inverse (nearer heading); counted
            ang = _icr_flip(icr, tw, out[j - 1] if j else plant.steer)[0]
            limiter.reset(ang)
            fallbacks += 1
        out[j] = ang
    return out, fallbacks


def _presteer_table(pre_P, pre_V, icr, hold_speed, horizon):
    """Headings (K, n) the wheels are pre-set to while the steering twist is below ``hold_speed``: those of the
    ICR inverse (eq 1, :meth:`tfs_kin.wheels.IcrSolver.inverse`) of the preview plan's body twist at its next
    tick whose fastest wheel reaches ``2 hold_speed`` (the plan's next motion), NaN where none comes within
    ``horizon`` ticks (hold)."""
    K = pre_P.shape[0]
    c, s = np.cos(pre_P[:, 2]), np.sin(pre_P[:, 2])
    body = np.column_stack([c * pre_V[:, 0] + s * pre_V[:, 1], -s * pre_V[:, 0] + c * pre_V[:, 1], pre_V[:, 2]])
    ws = icr.inverse(body)
    moving = np.abs(ws.speeds).max(axis=1) >= 2.0 * hold_speed
    idx = np.where(moving, np.arange(K), K)
    nxt = np.minimum.accumulate(idx[::-1])[::-1]  # the first moving tick at or after k (K: none)
    ok = (nxt < K) & (nxt - np.arange(K) <= horizon)
    out = ws.angles[np.minimum(nxt, K - 1)].copy()
    out[~ok] = np.nan
    return np.ascontiguousarray(out)


def _make_supervisor(supervisor, inject):
    """The supervisor every run goes through (issue 10): the one passed, else the default
    :class:`tfs_kin.safety.Supervisor` (armed auto, x-ray enabled) with the ``inject`` faults, if any."""
    if supervisor is not None:
        return supervisor
    from ..safety import supervisor as sup_mod
    from ..safety.faults import FaultInjector, Injection, parse_inject

    items = []
    for it in inject:
        if isinstance(it, str):
            items.append(parse_inject(it))
        else:
            fault, t_s = it
            items.append(Injection(float(t_s), str(fault)))
    sup = sup_mod.Supervisor(injector=FaultInjector(items))
    sup.arm("auto", xray=True)
    return sup
