"""Per-DOF kinematic limits read from a robot model (positions, velocities) and ``tfs_kin.params`` (the rest).

Position limits come from ``model.lowerPositionLimit`` / ``upperPositionLimit`` (the URDF ``<limit>``), velocity
limits from ``model.velocityLimit``; acceleration and jerk limits are not in a URDF and come from
``params.LIMITS`` (TFS axes, platform, wheels) and ``params.PA10_PARAMS`` (arm joints, rails). Where the model
has no velocity limit (Pinocchio's default is the largest double) the params figure is used.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .. import params
from ..errors import InputError, ModelError

#: Pseudo-joint names of the planar root joint (pin.JointModelPlanar: x, y, yaw in the world frame)
PLATFORM_DOFS = ("platform_x", "platform_y", "platform_yaw")
#: The TFS Cartesian axes: the soft-limit margin of params.LIMITS applies to these
TFS_AXES = ("rx", "lx", "rz", "lz")

_HUGE = 1.0e300


@dataclass(frozen=True)
class Limits:
    """Symmetric kinematic limits of a list of DOFs, arrays of shape (n,) in each joint's SI unit.

    ``min_position``/``max_position`` are -inf/+inf for unbounded DOFs (continuous joints, the platform).
    """

    joints: tuple[str, ...]
    min_position: np.ndarray
    max_position: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_jerk: np.ndarray

    def as_kwargs(self) -> dict:
        """Keyword arguments for :func:`~tfs_kin.trajectories.plan` and ``OnlineSmoother``."""
        return {
            "max_velocity": self.max_velocity,
            "max_acceleration": self.max_acceleration,
            "max_jerk": self.max_jerk,
            "min_position": self.min_position,
            "max_position": self.max_position,
        }

    def motion_kwargs(self) -> dict:
        """Keyword arguments for :func:`~tfs_kin.trajectories.time_scaling` (velocity, acceleration, jerk)."""
        return {
            "max_velocity": self.max_velocity,
            "max_acceleration": self.max_acceleration,
            "max_jerk": self.max_jerk,
        }


def _params_limits(name: str) -> tuple[float, float, float] | None:
    """(velocity, acceleration, jerk) of a joint from params, or None when params has none."""
    L, A = params.LIMITS, params.PA10_PARAMS
    if name in ("rx", "lx"):
        return L.horizontal_speed_mps, L.horizontal_accel_mps2, L.jerk_mps3
    if name in ("rz", "lz"):
        return L.vertical_speed_mps, L.vertical_accel_mps2, L.jerk_mps3
    if name in ("platform_x", "platform_y"):
        return L.platform_speed_mps, L.platform_accel_mps2, L.platform_jerk_mps3
    if name == "platform_yaw":
        return L.platform_yaw_rate_rps, L.platform_yaw_accel_rps2, L.platform_yaw_jerk_rps3
    if re.fullmatch(r"miwd_\d+_steer", name):
        return L.steer_rate_rps, L.steer_accel_rps2, L.steer_jerk_rps3
    if re.fullmatch(r"miwd_\d+_drive", name):
        r = params.WHEEL.radius_m  # wheel angle: rad = m / radius
        return L.drive_speed_mps / r, L.drive_accel_mps2 / r, L.drive_jerk_mps3 / r
    m = re.fullmatch(r"j([1-7])", name)
    if m:
        k = int(m.group(1)) - 1
        return A.max_speed_rps[k], A.max_accel_rps2[k], A.max_jerk_rps3[k]
    if name in ("rail_x", "rail_y"):
        return A.rail_speed_mps, A.rail_accel_mps2, A.rail_jerk_mps3
    return None


def limits_for(robot, joints, *, soft_margin: float | None = None) -> Limits:
    """Kinematic limits of ``joints`` of ``robot`` (a ``tfs_kin.robots.Robot`` or a ``pinocchio.Model``).

    ``joints`` are joint names of the model (1-DOF joints: prismatic, revolute, continuous) or the platform
    pseudo-joints ``platform_x``, ``platform_y``, ``platform_yaw`` (the planar root). ``soft_margin`` (m) moves
    the position limits of the TFS axes rx, lx, rz, lz inwards (default ``params.LIMITS.soft_limit_margin_m``,
    the soft limits of Section 10.4); other joints use their URDF limits as they are.

    Raises :class:`ModelError` for an unknown joint, a multi-DOF joint, or a joint with no known
    acceleration/jerk limits.
    """
    model = getattr(robot, "model", robot)
    if not hasattr(model, "getJointId"):
        raise InputError("robot: expected a tfs_kin Robot or a pinocchio.Model")
    if isinstance(joints, str):
        joints = (joints,)
    joints = tuple(joints)
    if not joints:
        raise InputError("joints: at least one joint name is needed")
    margin = params.LIMITS.soft_limit_margin_m if soft_margin is None else float(soft_margin)
    if not math.isfinite(margin) or margin < 0.0:
        raise InputError(f"soft_margin: must be a finite value >= 0, got {soft_margin}")
    cols = {k: [] for k in ("lo", "hi", "v", "a", "j")}
    for name in joints:
        lo, hi, v_model = _model_limits(model, name)
        known = _params_limits(name)
        if known is None:
            raise ModelError(f"limits_for: no acceleration/jerk limits known for joint {name!r}")
        v = v_model if (v_model is not None and 0.0 < v_model < _HUGE) else known[0]
        if name in TFS_AXES and math.isfinite(lo) and math.isfinite(hi):
            lo, hi = lo + margin, hi - margin
            if lo > hi:
                raise InputError(f"soft_margin {margin} leaves no travel on joint {name!r}")
        for key, val in zip(cols, (lo, hi, v, known[1], known[2]), strict=True):
            cols[key].append(float(val))
    return Limits(joints, *(np.array(cols[k]) for k in cols))


def _model_limits(model, name: str) -> tuple[float, float, float | None]:
    """(lower, upper, velocity) of one DOF from the model; +-inf for unbounded, velocity None if absent."""
    if name in PLATFORM_DOFS:
        return -math.inf, math.inf, None
    if not model.existJointName(name):
        raise ModelError(f"limits_for: the model has no joint {name!r}")
    joint = model.joints[model.getJointId(name)]
    if joint.nv != 1:
        raise ModelError(f"limits_for: joint {name!r} has {joint.nv} DOFs; only 1-DOF joints are supported")
    v = float(model.velocityLimit[joint.idx_v])
    if joint.nq == 2:  # continuous joint (cos, sin): no position limit
        return -math.inf, math.inf, v
    lo = float(model.lowerPositionLimit[joint.idx_q])
    hi = float(model.upperPositionLimit[joint.idx_q])
    lo = -math.inf if lo <= -_HUGE else lo
    hi = math.inf if hi >= _HUGE else hi
    return lo, hi, v
