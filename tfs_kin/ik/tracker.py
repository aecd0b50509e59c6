"""Pose tracker: the seed's SVD-truncated differential IK (Section 9.5), made robust.

One call of :meth:`PoseTracker.solve` moves a configuration ``q`` towards a target pose of the tool frame:

1. error twist (eqs 118-125): position error e_p = o_target - o_current (world); rotation error the
   axis-angle of R_current^T R_target, e_r = R_current log3(R_current^T R_target) (world). With a *free axis*
   (the beam of a fluoroscope bracket, whose rotation about itself does not matter) only the axis direction is
   controlled: e_r = theta k from the current axis a to the target axis a_t, and the task keeps the two rotation
   components perpendicular to a -- a 5-DOF task;
2. sub-step (eqs 126-130): the twist is scaled so that no step translates more than ``r_max_m`` or rotates
   more than ``r_max_rad``; the Jacobian is re-evaluated after every sub-step (so the sum of eq 130 becomes a
   Newton iteration with a trust region, which also removes the seed's rounding of theta/r_max);
3. joint step (eq 115): dq = J^+ d_zeta + (I - J^+ J) b with J^+ the SVD-truncated inverse of eqs 131-134
   (optionally damped near singularities: lambda^2 = lambda_max^2 (1 - (sigma_min/eps)^2) when
   sigma_min < eps) and b = -grad H the descent direction of the null-space objectives H (joint-limit
   avoidance, manipulability, clearance from the subject);
4. limits: joint position limits and per-call joint speed budgets |dq_i| <= v_max_i dt are a box; joints
   that would leave it are saturated at the bound and the task is re-solved with the others ("saturation in
   the null space", Flacco et al. 2012), so limits hold exactly and the task keeps as much as it can;
5. as close as it can: a step is accepted only if it lowers the merit |e_p|^2 + (rho theta)^2; otherwise it is
   halved (and the null-space part dropped). The error therefore never increases, no NaN is produced, and when
   no step helps the call stops and says why (see :mod:`tfs_kin.ik.diagnose`).

Hand-written rather than a QP (Pink, :mod:`qpsolvers`) because this loop has to run at <= 25 us per iteration
on a 7-9 joint arm; the bounded-step structure above is what a QP would compute for a box, at a fraction
of the cost (see ``benchmarks/bench_pitch.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..params import PA10_PARAMS
from .kernels import pose_error6, pose_error_into, project_rows, saturate, step_into

__all__ = ["Capsule", "IkResult", "IkSettings", "PoseTracker", "pose_error"]

_AXES = {"x": 0, "y": 1, "z": 2, 0: 0, 1: 1, 2: 2}
#: control points of the clearance objective when ``clearance_joints`` is not given (PA-10 elbow and wrist)
DEFAULT_CLEARANCE_JOINTS = ("j4", "j6")


@dataclass(frozen=True)
class IkSettings:
    """Tuning of :class:`PoseTracker`. Lengths in m, angles in rad."""

    #: largest translation / rotation per sub-step (eqs 126-127)
    r_max_m: float = 0.05
    r_max_rad: float = 0.15
    #: seed truncation threshold sigma_1/sigma_i (eqs 133-134)
    cond_max: float = PA10_PARAMS.svd_cond_max
    #: damped variant: lambda_max (0 = the seed's undamped inverse) and the sigma threshold eps below which the
    #: damping ramps in
    damping_max: float = 0.0
    damping_sigma: float = 0.04
    #: convergence tolerances of one solve
    tol_m: float = 1e-6
    tol_rad: float = 1e-6
    max_iterations: int = 60
    #: merit weight rho (m/rad): merit = |e_p|^2 + (rho theta)^2
    rot_weight_m: float = 0.1
    #: null-space objective weights (0 disables) and the largest null-space step (rad or m per iteration)
    w_joint_limits: float = 0.0
    w_manipulability: float = 0.0
    w_clearance: float = 0.0
    clearance_m: float = 0.12
    nullspace_step_max: float = 0.05
    #: stop when the merit falls by less than this fraction over an iteration (converged as far as it can)
    stall_ratio: float = 1e-9

    def __post_init__(self) -> None:
        for name in ("r_max_m", "r_max_rad", "tol_m", "tol_rad", "rot_weight_m", "damping_sigma"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise InputError(f"IkSettings.{name}: must be a finite number > 0, got {v!r}")
        for name in (
            "damping_max",
            "w_joint_limits",
            "w_manipulability",
            "w_clearance",
            "clearance_m",
            "nullspace_step_max",
            "stall_ratio",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise InputError(f"IkSettings.{name}: must be a finite number >= 0, got {v!r}")
        if not self.cond_max >= 1.0:
            raise InputError(f"IkSettings.cond_max: must be >= 1, got {self.cond_max!r}")
        if int(self.max_iterations) != self.max_iterations or self.max_iterations < 1:
            raise InputError(f"IkSettings.max_iterations: must be a positive integer, got {self.max_iterations!r}")


@dataclass(frozen=True)
class Capsule:
    """A body segment to keep clear of: the points within ``radius_m`` of the segment a-b (m, model frame)."""

    a: np.ndarray
    b: np.ndarray
    radius_m: float


@dataclass
class IkResult:
    """Outcome of one :meth:`PoseTracker.solve`.

    ``position_error_m`` and ``rotation_error_rad`` are those of ``q`` (the best configuration found);
    ``merit_history`` the merit after each accepted step (non-increasing); ``status`` is ``"converged"``,
    ``"stalled"`` (no step lowers the error any more) or ``"max_iterations"``; for unconverged results
    ``at_position_limit`` / ``at_speed_limit`` flag the joints that end on a position limit / on the call's
    speed budget (None when converged or without a budget); ``dropped`` the number of truncated singular
    values in the last step; ``sigma_ratio`` sigma_1/sigma_min of the last task Jacobian.
    """

    q: np.ndarray
    position_error_m: float
    rotation_error_rad: float
    iterations: int
    status: str
    merit_history: list = field(default_factory=list)
    at_position_limit: np.ndarray | None = None
    at_speed_limit: np.ndarray | None = None
    dropped: int = 0
    sigma_ratio: float = 1.0

    @property
    def converged(self) -> bool:
        return self.status == "converged"


def pose_error(current: pin.SE3, target: pin.SE3, free_axis: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World-frame error (e_p, e_r) from ``current`` to ``target`` (eqs 118-125).

    e_p = o_t - o_c (m). Without ``free_axis``: e_r = R_c log3(R_c^T R_t) (rad, eq 125 with k, theta of
    R_c^T R_t). With ``free_axis`` = k: e_r = theta n, the smallest rotation taking the current axis column
    R_c[:, k] onto the target's R_t[:, k] (n = a x a_t / |a x a_t|, theta = atan2(|a x a_t|, a . a_t)); for
    opposite axes theta = pi about the current frame's next axis.
    """
    axis = -1 if free_axis is None else int(free_axis)
    e, _, _, _ = pose_error6(current.rotation, current.translation, target.rotation, target.translation, axis, 1.0)
    return e[:3], e[3:]


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """Distance from ``p`` to segment a-b and the unit vector from the segment's nearest point to ``p``."""
    ab = b - a
    L2 = float(ab @ ab)
    t = 0.0 if L2 <= 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / L2))
    d = p - (a + t * ab)
    n = math.sqrt(d @ d)
    return n, (d / n if n > 1e-12 else np.zeros(3))


class PoseTracker:
    """Differential IK of one tool frame of a Pinocchio model (revolute/prismatic joints, nq == nv).

    ``frame``: name or id of the frame to drive (e.g. ``"pa10_flange"``); ``tool``: optional fixed placement of
    the tool in that frame (a new frame ``"ik_tool"`` is added to a private copy of the model); ``free_axis``:
    ``None`` for a full 6-DOF pose task, or ``"x"``/``"y"``/``"z"`` -- the tool axis whose direction is
    controlled while rotation about it is free (5-DOF). ``velocity_limits`` (rad/s or m/s per joint) default to
    the model's; joint limits are the model's position limits. ``clearance_joints``: joints whose origins keep
    the clearance from obstacles (each must exist, else ModelError; default :data:`DEFAULT_CLEARANCE_JOINTS`
    where the model has them). A tracker keeps scratch buffers and a Pinocchio
    ``Data``: use one per thread / process.
    """

    def __init__(
        self,
        model: pin.Model,
        frame: str | int = "pa10_flange",
        *,
        tool: pin.SE3 | None = None,
        free_axis: str | int | None = None,
        settings: IkSettings | None = None,
        velocity_limits=None,
        clearance_joints: tuple[str, ...] | None = None,
    ) -> None:
        if model.nq != model.nv:
            raise ModelError(
                f"PoseTracker needs nq == nv (revolute/prismatic joints), got nq={model.nq}, nv={model.nv}"
            )
        self.model = pin.Model(model)
        if isinstance(frame, str):
            if not self.model.existFrame(frame):
                raise ModelError(f"frame {frame!r} is not in model {self.model.name!r}")
            fid = self.model.getFrameId(frame)
        else:
            fid = int(frame)
            if not 0 <= fid < self.model.nframes:
                raise ModelError(f"frame id {frame} out of range (model has {self.model.nframes} frames)")
        if tool is not None:
            parent = self.model.frames[fid]
            fid = self.model.addFrame(
                pin.Frame("ik_tool", parent.parentJoint, fid, parent.placement * tool, pin.FrameType.OP_FRAME)
            )
        self.frame_id = fid
        if free_axis is not None and free_axis not in _AXES:
            raise InputError(f"free_axis: expected None, 'x', 'y' or 'z', got {free_axis!r}")
        self.free_axis = None if free_axis is None else _AXES[free_axis]
        # slice of the two columns perpendicular to the free axis (a slice, not a fancy index: hot path)
        self._others = None if self.free_axis is None else (slice(1, 3), slice(0, 3, 2), slice(0, 2))[self.free_axis]
        self.settings = settings or IkSettings()
        self.data = self.model.createData()
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))):
            raise ModelError("PoseTracker needs finite joint position limits on every joint")
        vmax = self.model.velocityLimit if velocity_limits is None else velocity_limits
        self.velocity_limits = np.asarray(vmax, dtype=float).reshape(-1)
        if self.velocity_limits.shape != (self.model.nv,) or not np.all(self.velocity_limits > 0.0):
            raise InputError(f"velocity_limits: expected {self.model.nv} positive values")
        self._mid = 0.5 * (self.lower + self.upper)
        self._inv_range2 = 1.0 / np.maximum(self.upper - self.lower, 1e-9) ** 2
        if clearance_joints is None:  # the PA-10's elbow and wrist, where the model has them
            names = [n for n in DEFAULT_CLEARANCE_JOINTS if self.model.existJointName(n)]
        else:
            names = [clearance_joints] if isinstance(clearance_joints, str) else list(clearance_joints)
            missing = [n for n in names if not (isinstance(n, str) and self.model.existJointName(n))]
            if missing:
                raise ModelError(
                    f"clearance_joints: no joint {', '.join(map(repr, missing))} in model {self.model.name!r}"
                )
        self._clear_ids = [self.model.getJointId(n) for n in names]
        self.nv = self.model.nv
        self._axis = -1 if self.free_axis is None else self.free_axis
        self._zero = np.zeros(self.nv)
        n = self.nv
        self._buffers = (
            np.empty(6),
            np.empty(6),
            np.empty((6, n)),
            np.empty(6),
            np.empty(n),
            np.empty(n),
            np.empty((6, n)),
        )
        self._row_rank = 0
        self._prismatic = np.zeros(self.nv, dtype=bool)
        for j in range(1, self.model.njoints):
            jm = self.model.joints[j]
            if jm.shortname() in ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"):
                self._prismatic[jm.idx_v : jm.idx_v + jm.nv] = True

    @property
    def _has_nullspace(self) -> bool:
        s = self.settings
        return s.w_joint_limits > 0.0 or s.w_clearance > 0.0 or s.w_manipulability > 0.0

    # ------------------------------------------------------------------------------------------------------
    def with_settings(self, **changes) -> PoseTracker:
        """A shallow copy with some settings replaced (model and data are shared: not for concurrent use)."""
        other = object.__new__(PoseTracker)
        other.__dict__.update(self.__dict__)
        other.settings = replace(self.settings, **changes)
        return other

    def placement(self, q) -> pin.SE3:
        """World placement of the tool frame at ``q`` (forward kinematics)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, self.frame_id))

    def task_part(self, dq) -> np.ndarray:
        """The part of a joint increment ``dq`` that moves the task at the last solve's final iterate:
        V_r V_r^T dq, V_r the kept right singular vectors of its task Jacobian (self-motion removed). Zero
        before any iteration has run."""
        r = self._row_rank
        if r == 0:
            return np.zeros(self.nv)
        return project_rows(self._buffers[6], r, np.asarray(dq, dtype=float))

    def errors(self, q, target: pin.SE3) -> tuple[float, float]:
        """(position error m, rotation error rad) of the tool at ``q`` with respect to ``target``."""
        ep, er = pose_error(self.placement(q), target, self.free_axis)
        return float(np.linalg.norm(ep)), float(np.linalg.norm(er))

    # ------------------------------------------------------------------------------------------------------
    # hot path: every line below runs once or twice per iteration, so it avoids numpy calls on 3-vectors
    def _fk_error(self, q: np.ndarray, Rt: np.ndarray, pt: np.ndarray, e: np.ndarray):
        """(pos, ang, merit, Rc) at q, error written into ``e``: FK by Pinocchio, error by the compiled kernel."""
        pin.forwardKinematics(self.model, self.data, q)
        M = pin.updateFramePlacement(self.model, self.data, self.frame_id)
        Rc = M.rotation
        pos, ang, merit = pose_error_into(Rc, M.translation, Rt, pt, self._axis, self.settings.rot_weight_m, e)
        return pos, ang, merit, Rc

    def _nullspace_gradient(self, q: np.ndarray, obstacles) -> np.ndarray | None:
        """b = -(sum of weighted objective gradients), capped at ``nullspace_step_max`` (eq 115's b)."""
        s = self.settings
        grad = None
        if s.w_joint_limits > 0.0:
            # H = sum ((q - q_mid) / range)^2 (Liegeois 1977)
            grad = s.w_joint_limits * 2.0 * (q - self._mid) * self._inv_range2
        if s.w_clearance > 0.0 and obstacles:
            # H = sum over control points and capsules of max(0, clearance + r - distance)^2
            g = np.zeros(self.nv)
            jac_ready = False
            for jid in self._clear_ids:
                p = self.data.oMi[jid].translation
                Jp = None
                for cap in obstacles:
                    dist, n = _point_segment(p, cap.a, cap.b)
                    gap = s.clearance_m + cap.radius_m - dist
                    if gap > 0.0:
                        if Jp is None:
                            if not jac_ready:
                                pin.computeJointJacobians(self.model, self.data, q)
                                jac_ready = True
                            Jp = pin.getJointJacobian(self.model, self.data, jid, pin.LOCAL_WORLD_ALIGNED)[:3]
                        g -= 2.0 * gap * (n @ Jp)
            grad = s.w_clearance * g if grad is None else grad + s.w_clearance * g
        if s.w_manipulability > 0.0:
            # H = -sqrt(det(J J^T)) (Yoshikawa manipulability, maximised); central differences
            h = 1e-6
            g = np.zeros(self.nv)
            qq = q.copy()
            for i in range(self.nv):
                vals = []
                for sign in (1.0, -1.0):
                    qq[i] = q[i] + sign * h
                    Ji = pin.computeFrameJacobian(self.model, self.data, qq, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
                    if self.free_axis is not None:
                        P = self.data.oMf[self.frame_id].rotation[:, self._others].T
                        Ji = np.vstack((Ji[:3], P @ Ji[3:]))
                    vals.append(math.sqrt(max(np.linalg.det(Ji @ Ji.T), 0.0)))
                qq[i] = q[i]
                g[i] = -(vals[0] - vals[1]) / (2.0 * h)
            grad = s.w_manipulability * g if grad is None else grad + s.w_manipulability * g
            pin.forwardKinematics(self.model, self.data, q)
            pin.updateFramePlacement(self.model, self.data, self.frame_id)
        if grad is None:
            return None
        b = -grad
        m = float(np.abs(b).max())
        if m > s.nullspace_step_max:
            b *= s.nullspace_step_max / m
        return b

    # ------------------------------------------------------------------------------------------------------
    def solve(
        self, q0, target: pin.SE3, *, dq_max=None, obstacles=None, enforce_limits: bool = True, record: bool = False
    ) -> IkResult:
        """Move from ``q0`` towards ``target`` (tool pose, world frame) as close as the limits allow.

        ``dq_max``: optional per-joint bound on |q - q0| for this call (a speed budget v_max dt, rad or m);
        ``obstacles``: :class:`Capsule` list for the clearance objective; ``enforce_limits=False`` ignores the
        position limits of the revolute joints (prismatic rails keep theirs; used to diagnose why a target
        failed). ``q0`` outside the limits is first clipped into them. ``record=True`` keeps the merit of every
        accepted step. Never raises on an unreachable target: it returns the closest configuration found.
        """
        q = np.array(q0, dtype=float).reshape(-1)
        if q.shape != (self.nv,):
            raise InputError(f"q0: expected {self.nv} joint values, got shape {np.shape(q0)}")
        if not isinstance(target, pin.SE3):
            raise InputError(f"target: expected a pinocchio.SE3, got {type(target).__name__}")
        Rt = target.rotation
        pt = target.translation
        if enforce_limits:
            lower, upper = self.lower, self.upper
        else:
            lower = np.where(self._prismatic, self.lower, -1e3)
            upper = np.where(self._prismatic, self.upper, 1e3)
        q = np.minimum(np.maximum(q, lower), upper)
        start = q
        budget = None
        if dq_max is not None:
            budget = np.broadcast_to(np.asarray(dq_max, dtype=float), (self.nv,))
            if not (np.all(np.isfinite(budget)) and np.all(budget >= 0.0)):
                raise InputError("dq_max: must be finite and >= 0 for every joint")
            lo_all = np.maximum(lower, start - budget)
            hi_all = np.minimum(upper, start + budget)
        else:
            lo_all, hi_all = lower, upper
        q, pos, ang, it, status, history, dropped, ratio = self._core(q, Rt, pt, lo_all, hi_all, obstacles, record)
        at_pos = at_speed = None
        if status != "converged":
            tol = 1e-9
            at_pos = (q <= lower + tol) | (q >= upper - tol)
            at_speed = None if budget is None else np.abs(q - start) >= budget - tol
        return IkResult(
            q=q,
            position_error_m=pos,
            rotation_error_rad=ang,
            iterations=it,
            status=status,
            merit_history=history or [],
            at_position_limit=at_pos,
            at_speed_limit=at_speed,
            dropped=dropped,
            sigma_ratio=ratio,
        )

    def _core(self, q, Rt, pt, lo_all, hi_all, obstacles, record: bool):
        """The iteration of :meth:`solve` on a checked start ``q`` inside [lo_all, hi_all] (no input checks).

        Returns (q, position error, rotation error, iterations, status, merit history or None, dropped,
        sigma ratio).
        """
        s = self.settings
        e, e_new, Jt, dz, dq, dq_ns, Vr = self._buffers  # scratch (a tracker is not for concurrent use)
        pos, ang, merit, Rc = self._fk_error(q, Rt, pt, e)
        if not math.isfinite(merit):  # NaN / inf anywhere in q0 or the target propagates here
            what = "q0" if not np.all(np.isfinite(q)) else "target"
            raise InputError(f"{what}: contains NaN or infinite values")
        history = [merit] if record else None
        status = "max_iterations"
        dropped, ratio = 0, 1.0
        it = 0
        tol_m, tol_rad = s.tol_m, s.tol_rad
        r_max_m, r_max_rad = s.r_max_m, s.r_max_rad
        model, data, fid, axis = self.model, self.data, self.frame_id, self._axis
        use_b = self._has_nullspace
        while True:
            if pos <= tol_m and ang <= tol_rad:
                status = "converged"
                break
            if it >= s.max_iterations:
                break
            it += 1
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            scale = 1.0
            if pos > r_max_m:
                scale = r_max_m / pos
            if ang * scale > r_max_rad:
                scale = r_max_rad / ang
            b = self._nullspace_gradient(q, obstacles) if use_b else None
            if b is None:
                b = self._zero
            lo = lo_all - q
            hi = hi_all - q
            m, dropped, ratio, outside = step_into(
                J,
                e,
                Rc,
                axis,
                scale,
                b,
                use_b,
                lo,
                hi,
                s.cond_max,
                s.damping_max,
                s.damping_sigma,
                Jt,
                dz,
                dq,
                dq_ns,
                Vr,
            )
            self._row_rank = m - dropped
            step, null = dq, dq_ns
            if outside:
                step, null, dropped, ratio = saturate(
                    Jt[:m], dz[:m], dq, dq_ns, b, use_b, lo, hi, s.cond_max, s.damping_max, s.damping_sigma
                )
            accepted = False
            for cand in (step + null, step) if use_b else (step,):
                h = 1.0
                for _ in range(12):
                    qn = q + cand if h == 1.0 else q + h * cand
                    r = self._fk_error(qn, Rt, pt, e_new)
                    if r[2] < merit:
                        accepted = True
                        break
                    h *= 0.5
                if accepted:
                    break
            if not accepted:
                status = "stalled"
                self._fk_error(q, Rt, pt, e_new)  # leave data at the returned configuration
                break
            gain = merit - r[2]
            q = qn
            pos, ang, merit, Rc = r
            e, e_new = e_new, e
            if history is not None:
                history.append(merit)
            if gain <= s.stall_ratio * merit and not (pos <= tol_m and ang <= tol_rad):
                status = "stalled"
                break
        return q, pos, ang, it, status, history, dropped, ratio
