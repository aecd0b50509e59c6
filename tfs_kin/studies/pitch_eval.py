"""Evaluate one base placement of the PA-10 (with 0-2 rails) on one or more pitches.

For each pitch: targets are expressed in the robot's model frame (placement T_lab_model = Tz/Txy(x, y, z)
Rz(yaw) M, with M the mount rotation of the task), an initial configuration is found by a seeded multi-start
solve of the first target, the whole pitch is tracked as a path (joint limits, null-space objectives, no speed
budget), and the slow-down factor that the arm's velocity / acceleration / jerk limits impose on that joint
path comes from :func:`tfs_kin.trajectories.time_scaling`. Optionally the pitch is also tracked in real time
(speed budget v_max dt per sample), which is where "speed" failures appear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError, TrajectoryError
from ..ik import IkSettings, PoseTracker
from ..ik.reach import Pa10Reach
from ..ik.sequence import TrackResult, track_sequence
from ..params import PA10_PARAMS, PITCH_BRACKET
from .pitch_targets import PitchTargets

__all__ = ["PitchEval", "StudyArm", "base_placement", "evaluate_pitch", "study_settings"]


def study_settings() -> IkSettings:
    """Tracker settings of the study: the seed's truncation plus damping and small null-space objectives."""
    return IkSettings(
        damping_max=0.02,
        damping_sigma=0.03,
        w_joint_limits=0.2,
        w_clearance=0.5,
        clearance_m=PITCH_BRACKET.subject_clearance_m,
        nullspace_step_max=0.003,
        max_iterations=40,
    )


def base_placement(base, mount: np.ndarray) -> pin.SE3:
    """T_lab_model = [Rz(yaw) M, (x, y, z)] for ``base`` = (x, y, z, yaw) (m, rad)."""
    x, y, z, yaw = (float(v) for v in base)
    if not all(math.isfinite(v) for v in (x, y, z, yaw)):
        raise InputError(f"base placement must be finite, got {base!r}")
    c, s = math.cos(yaw), math.sin(yaw)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(Rz @ mount, np.array([x, y, z]))


class StudyArm:
    """A PA-10 robot (``tk.load_pa10(rails)``) with its tracker and reach test for a task (tool, free axis)."""

    def __init__(self, robot, tool: pin.SE3, free_axis: int | None, settings: IkSettings | None = None):
        self.robot = robot
        self.rails = sum(1 for n in ("rail_x", "rail_y") if robot.model.existJointName(n))
        self.tracker = PoseTracker(
            robot.model, "pa10_flange", tool=tool, free_axis=free_axis, settings=settings or study_settings()
        )
        self.reach = Pa10Reach(robot.model, tool, free_axis)
        nv = robot.model.nv
        acc = np.empty(nv)
        jerk = np.empty(nv)
        acc[self.rails :] = PA10_PARAMS.max_accel_rps2
        jerk[self.rails :] = PA10_PARAMS.max_jerk_rps3
        acc[: self.rails] = PA10_PARAMS.rail_accel_mps2
        jerk[: self.rails] = PA10_PARAMS.rail_jerk_mps3
        self.max_velocity = np.array(self.tracker.velocity_limits)
        self.max_acceleration = acc
        self.max_jerk = jerk
        self.revolute = ~self.tracker._prismatic


@dataclass
class PitchEval:
    """Result of one pitch at one placement."""

    pitch: PitchTargets
    track: TrackResult
    slowdown_factor: float  # for the joint speed limits (SPEC section 11)
    limiting: object  # (derivative, dof) that set it
    slowdown_factor_all: float  # for speed, acceleration and jerk limits together (assumed limits)
    realtime: TrackResult | None
    joint_limit_margin_min_rad: float
    clearance_min_m: float
    q_start: np.ndarray


def _to_model(pt: PitchTargets, T_lab_model: pin.SE3):
    inv = T_lab_model.inverse()
    targets = [inv * T for T in pt.targets]
    R, p = inv.rotation, inv.translation
    body = []
    for caps in pt.body:
        body.append([type(c)(R @ c.a + p, R @ c.b + p, c.radius_m) for c in caps])
    return targets, body


def initial_configuration(arm: StudyArm, target: pin.SE3, obstacles, seed: int = 0, n_starts: int = 6) -> np.ndarray:
    """Best of ``n_starts`` seeded solves of ``target``: lowest merit, then largest joint-limit margin."""
    trk = arm.tracker
    rng = np.random.default_rng(seed)
    lo, hi = trk.lower, trk.upper
    mid = 0.5 * (lo + hi)
    starts = [np.where(trk._prismatic, mid, np.r_[[0.0] * arm.rails, 0.0, 0.6, 0.0, 1.4, 0.0, 0.8, 0.0])]
    for _ in range(n_starts - 1):
        starts.append(mid + 0.7 * (rng.random(trk.nv) - 0.5) * (hi - lo))
    best, best_key = None, None
    solver = trk.with_settings(max_iterations=120, nullspace_step_max=0.02)
    rho = trk.settings.rot_weight_m
    for q0 in starts:
        r = solver.solve(q0, target, obstacles=obstacles)
        margin = float(np.min(np.minimum(r.q - lo, hi - r.q)[arm.revolute]))
        merit = r.position_error_m**2 + (rho * r.rotation_error_rad) ** 2
        key = (round(merit, 12), -margin)
        if best_key is None or key < best_key:
            best, best_key = r.q, key
    return best


def evaluate_pitch(
    arm: StudyArm,
    pt: PitchTargets,
    base,
    *,
    realtime: bool = False,
    explain: bool = True,
    seed: int = 0,
    n_starts: int = 6,
    full_scaling: bool = True,
    progress=None,
) -> PitchEval:
    """Track pitch ``pt`` with the arm placed at ``base`` = (x, y, z, yaw); see the module docstring."""
    T = base_placement(base, pt.mount)
    targets, body = _to_model(pt, T)
    trk = arm.tracker
    q0 = initial_configuration(arm, targets[0], body[0], seed=seed, n_starts=n_starts)
    tol_m, tol_rad = PITCH_BRACKET.tol_position_m, PITCH_BRACKET.tol_orientation_rad
    res = track_sequence(
        trk,
        targets,
        q0,
        obstacles=body,
        reach=arm.reach if explain else None,
        tol_m=tol_m,
        tol_rad=tol_rad,
        explain=explain,
        progress=progress,
    )
    try:
        factor, limiting = _slowdown(pt.time, res.q, arm, speed_only=True)
        factor_all = _slowdown(pt.time, res.q, arm, speed_only=False)[0] if full_scaling else math.nan
    except TrajectoryError:  # pragma: no cover - no position limits are passed
        factor, limiting, factor_all = math.inf, None, math.inf
    rt = None
    if realtime:
        dt = np.diff(pt.time, prepend=pt.time[0] - (pt.time[1] - pt.time[0]))
        rt = track_sequence(
            trk,
            targets,
            q0,
            dt=dt,
            obstacles=body,
            reach=arm.reach if explain else None,
            tol_m=tol_m,
            tol_rad=tol_rad,
            explain=explain,
        )
    margin = np.minimum(res.q - trk.lower, trk.upper - res.q)[:, arm.revolute]
    clear = _clearance(arm, res.q, body)
    return PitchEval(pt, res, factor, limiting, factor_all, rt, float(margin.min()), clear, q0)


def _slowdown(t, Q, arm: StudyArm, speed_only: bool):
    """(factor, limiting) of :func:`tfs_kin.trajectories.time_scaling` for the joint path Q(t)."""
    from ..trajectories import time_scaling

    if speed_only:
        ts = time_scaling(t, Q, arm.max_velocity, degree=3)
    else:
        ts = time_scaling(t, Q, arm.max_velocity, arm.max_acceleration, arm.max_jerk)
    return ts.factor, ts.limiting


def _clearance(arm: StudyArm, Q: np.ndarray, body) -> float:
    """Smallest distance (m) between the arm's elbow / wrist centre / flange and a body segment's surface."""
    from ..ik.tracker import _point_segment

    trk = arm.tracker
    model, data = trk.model, trk.data
    ids = [model.getJointId(n) for n in ("j4", "j6", "j7")]
    best = math.inf
    for q, caps in zip(Q, body, strict=True):
        pin.forwardKinematics(model, data, q)
        for jid in ids:
            p = data.oMi[jid].translation
            for c in caps:
                d, _ = _point_segment(p, c.a, c.b)
                best = min(best, d - c.radius_m)
    return best
