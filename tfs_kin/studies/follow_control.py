"""High-level controllers of the follow loop: estimate -> plan (reference position + velocity, 7 DOFs).

Every controller is called at ``controller_hz`` with the estimator's joint and torso predictions and returns
a plan ``(p, v)`` for the 7 reference DOFs ``[x, y, yaw, rx, lx, rz, lz]`` (world platform pose, axis joint
values) valid from now: the loop extrapolates ``p + v (t - t_k)`` until the next call and blends the jumps with
Ruckig (see :mod:`tfs_kin.studies.follow`).

* ``wholebody`` -- :class:`tfs_kin.wholebody.WholeBodyTracker` (QP) stepped from the present reference;
* ``station``  -- kinematic station keeping: the platform pose that puts the chest at the nominal standoff in
  front of the laser, the axes under the joint, both evaluated at the predicted time (feed-forward);
* ``preview``  -- the planned motion known in advance: the feasibility-bound LP's optimal trajectories
  (:mod:`tfs_kin.studies.follow_preview`) as the reference;
* ``pd``       -- the seed's per-channel PD baseline: station targets from the latest estimate, no prediction
  and no feed-forward velocity (the inner servos then act as the seed's PD loops with decoupling).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..params import GEOMETRY, LIMITS

CONTROLLERS = ("preview", "wholebody", "station", "pd")
#: the axes' reference stays this far inside the soft limits (LIMITS.soft_limit_margin_m from the end stops),
#: so that the servo's overshoot cannot trip the supervisor's soft-limit interlock (assumption: 10 mm)
AXIS_REF_MARGIN_M = 0.01
#: the preview plan keeps its axes this far inside the travel (1 mm inside the servo's reference margin), and a
#: run starts there (:meth:`StationGeometry.station` with a margin): the plan's LP must be able to hold its start
START_MARGIN_M = AXIS_REF_MARGIN_M + 1e-3


class StationGeometry:
    """Fixed geometry of the station: laser origin and beam centre (at lx = 0) in base_link, from the model."""

    def __init__(self, robot, standoff_m: float = GEOMETRY.nominal_standoff_m):
        q0 = robot.neutral()
        model, data = robot.model, robot.model.createData()
        pin.framesForwardKinematics(model, data, q0)
        laser = data.oMf[robot.frame_id("laser")]
        bc = data.oMf[robot.frame_id("beam_center")].translation
        self.laser_xy = np.array(laser.translation[:2])
        # chest point on station, base frame: standoff along the laser line (the laser's x axis)
        self.chest_xy = self.laser_xy + standoff_m * np.array(laser.rotation[:2, 0])
        self.bc_x0 = float(bc[0] - q0[robot.q_index("lx")])
        self.bc_y = float(bc[1])
        self.standoff_m = standoff_m
        lo = robot.model.lowerPositionLimit[[robot.q_index(a) for a in ("rx", "lx", "rz", "lz")]]
        hi = robot.model.upperPositionLimit[[robot.q_index(a) for a in ("rx", "lx", "rz", "lz")]]
        m = LIMITS.soft_limit_margin_m
        self.axis_lo = np.asarray(lo, dtype=float) + m
        self.axis_hi = np.asarray(hi, dtype=float) - m

    def station(self, torso, joint, margin_m: float | None = None) -> np.ndarray:
        """Reference (7,) [x, y, yaw, rx, lx, rz, lz] on station for torso (x, y, yaw) and joint (x, y, z): the
        platform at the nominal standoff from the chest, the horizontal axes under the joint along the heading
        (``a = (j - b) . h - x_bc``), the vertical axes at the joint's height, each clipped to its travel.

        ``margin_m`` (m; None: the clip alone): where the joint is beyond the horizontal travel shrunk by
        ``margin_m`` at each end, the axes stop there and the platform moves the rest along its heading, so the
        joint stays in the beam at the cost of the standoff (a sitting subject's knee lies beyond the travel
        at the nominal standoff). Used for a run's starting state, which the plan's LP must be able to hold."""
        x, y, yaw = float(torso[0]), float(torso[1]), float(torso[2])
        c, s = math.cos(yaw), math.sin(yaw)
        cx, cy = self.chest_xy
        bx = x - (c * cx - s * cy)
        by = y - (s * cx + c * cy)
        jx = c * (joint[0] - bx) + s * (joint[1] - by)
        lo, hi = self.axis_lo[1], self.axis_hi[1]
        if margin_m is not None:
            lo, hi = lo + margin_m, hi - margin_m
        ax = min(max(jx - self.bc_x0, lo), hi)
        if margin_m is not None:
            rest = jx - self.bc_x0 - ax
            bx, by = bx + c * rest, by + s * rest
        az = min(max(float(joint[2]), self.axis_lo[3]), self.axis_hi[3])
        return np.array([bx, by, yaw, ax, ax, az, az])


class StationController:
    """Kinematic station keeping with prediction (``lookahead_s``) and feed-forward velocity (``feedforward``)."""

    def __init__(self, geometry: StationGeometry, lookahead_s: float = 0.0, feedforward: bool = True):
        self.geo = geometry
        self.lookahead_s = float(lookahead_s)
        self.feedforward = bool(feedforward)

    def plan(self, t, joint_est, torso_est, ref_p, ref_v):
        """``joint_est(t)`` / ``torso_est(t)`` return predicted (p, v) at time t. Returns (p (7,), v (7,))."""
        tl = t + self.lookahead_s
        pj, vj = joint_est(tl)
        pt, vt = torso_est(tl)
        p = self.geo.station(pt, pj)
        p[2] = ref_p[2] + ((p[2] - ref_p[2] + math.pi) % (2.0 * math.pi) - math.pi)  # keep yaw continuous
        if not self.feedforward:
            return p, np.zeros(7)
        h = 0.01
        p2 = self.geo.station(pt + h * vt, pj + h * vj)
        v = (p2 - p) / h
        v[2] = vt[2]
        return p, v


class WholeBodyController:
    """:class:`tfs_kin.wholebody.WholeBodyTracker` run at the controller period from the present reference."""

    def __init__(self, robot, period_s: float, lookahead_s: float = 0.0):
        try:
            from ..wholebody import WholeBodyTracker
        except ImportError as exc:  # pragma: no cover - depends on the build
            raise ModelError(f"the wholebody controller needs tfs_kin.wholebody ({exc})") from exc
        self.robot = robot
        self.trk = WholeBodyTracker(robot, dt=period_s, steering=False)
        self.period_s = period_s
        self.lookahead_s = float(lookahead_s)
        self.iq = np.array([robot.q_index(a) for a in ("rx", "lx", "rz", "lz")])
        self.iv = np.array([robot.v_index(a) for a in ("rx", "lx", "rz", "lz")])
        self.q = robot.neutral()

    def plan(self, t, joint_est, torso_est, ref_p, ref_v):
        tl = t + self.lookahead_s
        pj, vj = joint_est(tl)
        pt, vt = torso_est(tl)
        q = self.q
        q[0], q[1] = ref_p[0], ref_p[1]
        q[2], q[3] = math.cos(ref_p[2]), math.sin(ref_p[2])
        q[self.iq] = ref_p[3:]
        v = self.trk.step(q, pj, pt, vj, vt)
        c, s = q[2], q[3]
        out = np.empty(7)
        out[0] = c * v[0] - s * v[1]
        out[1] = s * v[0] + c * v[1]
        out[2] = v[2]
        out[3:] = v[self.iv]
        return ref_p.copy(), out
