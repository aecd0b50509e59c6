"""Track a whole sequence of tool poses and say why each untracked sample fails.

A sample is *tracked* when the tool ends within ``tol_m`` and ``tol_rad`` of its target (study default: 5 mm
and 2 deg). For every other sample the reason is decided in this order:

1. ``"out_of_reach"`` -- no configuration reaches the pose at all, joint limits aside (:class:`Pa10Reach`);
2. ``"speed"`` -- the sample was tracked with a speed budget (v_max dt) and the same solve without the budget
   succeeds;
3. ``"joint_limit"`` -- the same solve with the revolute joint limits lifted succeeds (rails keep their travel);
4. ``"singularity"`` -- the target is reachable, limits are not the cause, and the last task Jacobian had
   truncated singular values (sigma_1/sigma_i > cond_max) or was close to it; otherwise ``"local_minimum"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import InputError
from .reach import Pa10Reach
from .tracker import IkResult, PoseTracker

__all__ = ["REASONS", "TrackResult", "diagnose", "track_sequence"]

REASONS = ("out_of_reach", "speed", "joint_limit", "singularity", "local_minimum", "safety_stop")
#: ``safety_stop``: the safety supervisor disabled the drives (an injected or detected fault); the arm holds


@dataclass
class TrackResult:
    """Per-sample outcome of :func:`track_sequence` (N samples)."""

    q: np.ndarray  # (N, nv)
    position_error_m: np.ndarray  # (N,)
    rotation_error_rad: np.ndarray  # (N,)
    tracked: np.ndarray  # (N,) bool
    reasons: list  # (N,) None for tracked samples, else one of REASONS
    iterations: np.ndarray  # (N,)
    wall_s: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def fraction_tracked(self) -> float:
        return float(np.mean(self.tracked)) if self.tracked.size else 0.0

    def reason_counts(self) -> dict:
        out = {r: 0 for r in REASONS}
        for r in self.reasons:
            if r is not None:
                out[r] += 1
        return out


def diagnose(
    tracker: PoseTracker,
    q_start,
    target: pin.SE3,
    result: IkResult,
    *,
    reach: Pa10Reach | None,
    dq_max=None,
    obstacles=None,
    tol_m: float,
    tol_rad: float,
) -> str:
    """Reason (one of :data:`REASONS`) why ``result`` (a solve from ``q_start``) missed ``target``."""
    if reach is not None and not reach.reachable(target):
        return "out_of_reach"

    def ok(r: IkResult) -> bool:
        return r.position_error_m <= tol_m and r.rotation_error_rad <= tol_rad

    if dq_max is not None and ok(tracker.solve(q_start, target, obstacles=obstacles)):
        return "speed"
    free = tracker.solve(q_start, target, obstacles=obstacles, enforce_limits=False)
    if ok(free):
        return "joint_limit"
    cond = tracker.settings.cond_max
    if result.dropped > 0 or free.dropped > 0 or max(result.sigma_ratio, free.sigma_ratio) > 0.3 * cond:
        return "singularity"
    return "local_minimum"


def track_sequence(
    tracker: PoseTracker,
    targets,
    q0,
    *,
    dt=None,
    obstacles=None,
    reach: Pa10Reach | None = None,
    tol_m: float = 5e-3,
    tol_rad: float = 2.0 * math.pi / 180.0,
    explain: bool = True,
    predict: bool = True,
    progress=None,
) -> TrackResult:
    """Track ``targets`` (sequence of ``pin.SE3``, tool poses) starting from configuration ``q0``.

    Each sample starts from the previous sample's result. ``dt`` (s, scalar or (N,) with dt[0] for the first
    step) turns on the speed budget |q_k - q_{k-1}| <= v_max dt_k; ``None`` tracks the path geometrically
    (the speed question is then answered by time scaling). ``obstacles``: None or a list of N capsule lists
    (model frame) for the clearance objective. ``explain`` adds the reason of every untracked sample.
    ``predict`` (path mode only) starts each solve from q_k + P (q_k - q_(k-1)), the linear extrapolation of
    the last two tracked samples restricted to the task-moving joint directions (P = V_r V_r^T from the SVD of
    the previous solve's last iteration), which usually saves one iteration per sample without carrying
    self-motion from sample to sample.
    """
    import time

    n = len(targets)
    if n == 0:
        raise InputError("targets: empty sequence")
    if dt is not None:
        dts = np.broadcast_to(np.asarray(dt, dtype=float), (n,))
        if not (np.all(np.isfinite(dts)) and np.all(dts > 0.0)):
            raise InputError("dt: must be finite and > 0")
    if obstacles is not None and len(obstacles) != n:
        raise InputError(f"obstacles: expected {n} entries (one per target), got {len(obstacles)}")
    t0 = time.perf_counter()
    nv = tracker.nv
    Q = np.empty((n, nv))
    pe = np.empty(n)
    re = np.empty(n)
    its = np.zeros(n, dtype=int)
    tracked = np.zeros(n, dtype=bool)
    reasons: list = [None] * n
    q = np.asarray(q0, dtype=float)
    if q.shape != (nv,) or not np.all(np.isfinite(q)):
        raise InputError(f"q0: expected {nv} finite joint values, got shape {np.shape(q0)}")
    lower, upper = tracker.lower, tracker.upper
    q = np.minimum(np.maximum(q, lower), upper)
    for k, T in enumerate(targets):
        if not isinstance(T, pin.SE3):
            raise InputError(f"targets[{k}]: expected a pinocchio.SE3, got {type(T).__name__}")
    q_prev = None
    vmax = tracker.velocity_limits
    for k, target in enumerate(targets):
        dq_max = None if dt is None else vmax * dts[k]
        obs = None if obstacles is None else obstacles[k]
        if dt is None:
            start = q
            if predict and q_prev is not None and tracked[k - 1]:
                # first-order prediction of the joint path from its task-moving part only (extrapolating the
                # self-motion too would give the null space momentum)
                start = np.minimum(np.maximum(q + tracker.task_part(q - q_prev), lower), upper)
            qk, p_err, r_err, it, _, _, dropped, ratio = tracker._core(
                start, target.rotation, target.translation, lower, upper, obs, False
            )
            res = None
        else:
            res = tracker.solve(q, target, dq_max=dq_max, obstacles=obs)
            qk, p_err, r_err, it = res.q, res.position_error_m, res.rotation_error_rad, res.iterations
        Q[k] = qk
        pe[k] = p_err
        re[k] = r_err
        its[k] = it
        tracked[k] = p_err <= tol_m and r_err <= tol_rad
        if not tracked[k] and explain:
            if res is None:
                res = IkResult(qk, p_err, r_err, it, "stalled", dropped=dropped, sigma_ratio=ratio)
            reasons[k] = diagnose(
                tracker, q, target, res, reach=reach, dq_max=dq_max, obstacles=obs, tol_m=tol_m, tol_rad=tol_rad
            )
            tracker.placement(qk)
        q_prev = q
        q = qk
        if progress is not None:
            progress(k + 1, n)
    return TrackResult(Q, pe, re, tracked, reasons, its, wall_s=time.perf_counter() - t0)
