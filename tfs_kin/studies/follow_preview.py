"""Preview (planned-motion) controller of the follow loop: the feasibility-bound LP as the planner.

The follow study plans a trial, so the subject's motion is known in advance. :func:`preview_plan` solves, with
the machinery of :mod:`.follow_bound` (exact ZOH channels, saturated force boxes, travel limits, the subject
kept between the wings), ONE linear program for the platform (world x, y) and the detector-side horizontal
axis, and one for the vertical axis, over the whole motion::

    min  t_j + W_S t_s + W_MEAN mean_k |e_j,k| + W_MEAN_S mean_k |e_s,k| + W_LAT mean_k |lat_k|
         + W_SPEED_RESERVE mean_k r_k
    s.t. |e_j,k| <= t_j   (joint along the image x: e = (j - p) . h - x_bc - a)
         |e_s,k| <= t_s   (chest standoff along the laser line)
         channel dynamics, |F| <= share C u_max, travel, lateral corridor,
         speed in the octagon of PLAN_SPEED_SHARE x limit + r_k, 0 <= r_k <= the wheels' room

The min-max term keeps the worst error at the bound; the mean terms pick, among the many min-max optima, the
one that stays close to the subject everywhere (a pure min-max optimum may wander anywhere inside the bound).
The platform's yaw is the planned heading of :func:`.follow_bound.heading_plan` (``heading="limits"``, default:
the subject's course within the platform's yaw-rate and yaw-acceleration limits), or with ``heading="course"``
the course itself (:func:`.follow_bound.course_heading`). The plan is sampled with
C2 splines (:class:`scipy.interpolate.CubicSpline`) and returned by :meth:`PreviewController.plan` as the
reference (position + velocity) of the 7 DOFs; the loop's servos then track it (feed-forward of the
reference acceleration, feedback on the encoders of the platform pose and the axes). Feeding the sensed
joint back onto the axes' planned reference (tried: half of the estimated axis error) made every measured
case worse (step-up 39 -> 45 mm, CMU 16_15 36 -> 41 mm: the estimate's latency and noise cost more than it
corrects on a subject who moves as planned), so the preview reference is the plan alone; the sensors and
estimator still run (their metrics are reported) and the supervisor still watches.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from ..params import LIMITS
from .follow_bound import (
    _LP,
    LATERAL_M,
    _axis_reaction,
    _dyn,
    _horizontal_axis,
    _platform_dyn,
    _zoh,
    course_heading,
    platform_heading,
)
from .follow_control import START_MARGIN_M

#: weight of the standoff's worst error against the joint's (the image matters most)
W_S = 0.1
#: the standoff's weight when the joint error is capped (``joint_cap_m``): the standoff is then the objective
W_S_CAPPED = 10.0
#: weights of the mean absolute errors (joint, standoff): choose the min-max optimum that stays close
W_MEAN = 0.2
W_MEAN_S = 0.02
#: weight of the mean lateral chest offset (keep the subject on the centreline between the wings)
W_LAT = 0.05
#: share of each channel's saturated force the plan may use: the rest is the servos' headroom for feedback.
#: Measured on the six motions of docs/follow.md ("Results of the fourth pass"): with the axes' reaction in
#: the plan, 0.9 gave the smallest joint error on five of them (1.0 let the Camargo U-turn run into the
#: soft-limit interlock; 0.8 was chosen before, when the missing reaction saturated the drives)
PLAN_FORCE_SHARE = 0.9
#: the first version's share (``reaction=False``: reproduces its plans)
FIRST_VERSION_FORCE_SHARE = 0.8
#: share of the platform speed limit (LIMITS.platform_speed_mps) the plan keeps to where it can, same reason.
#: It is a preference, not a hard cap: the reserve above it (up to the full limit) costs W_SPEED_RESERVE
PLAN_SPEED_SHARE = 0.9
#: weight (s) of the mean speed above PLAN_SPEED_SHARE x the limit (m/s; the excess of the octagon rows): 1 m/s
#: of excess over the whole walk weighs as 1 m of worst joint error, so the plan uses the last 10 % of the
#: speed only where the subject is faster than the share, and only where the course turns slowly enough that
#: no wheel would pass LIMITS.drive_speed_mps. Measured (envelope, straight walk at 1.4 m/s, 8 s):
#: with the share as a hard cap (0.9 x 1.5 = 1.35 m/s) the plan could not keep up with a 1.4 m/s walker and
#: the joint error was 40.6 mm against a bound of 0.1 mm (plan 37.6 mm). Weight 0.1 s (tried) used the reserve
#: for the mean error terms too, and the S-curves at 1.4 m/s got worse (S P = 6 m, R = 2 m: 61 -> 117 mm)
W_SPEED_RESERVE = 1.0


def preview_plan(mot, plant, geo, step_s: float | None = None, margin_m: float = 0.0, reaction: bool = True,
                 solver: str | None = None, joint_cap_m: float | None = None, heading: str = "limits") -> dict:
    """Optimal reference trajectories for the whole motion ``mot`` (module doc). Returns a dict of arrays on
    the LP grid: ``t`` (s), ``x``, ``y`` (m, world), ``a`` (horizontal axis, m), ``z`` (vertical axis, m) and
    their velocities ``vx``, ``vy``, ``va``, ``vz`` (m/s), plus the planned worst errors ``joint_x_mm``,
    ``joint_z_mm``, ``standoff_mm``.
    ``margin_m``: the axes' planned travel stays this far inside ``geo.axis_lo``/``axis_hi`` (the loop's
    axis servo keeps its reference there). ``reaction``: the platform's dynamics include the horizontal axes'
    reaction ``m_c a''`` (the plant has it; False: the one-way coupling of the first version, which planned
    accelerations of the platform that the axes' swing then cancelled, docs/follow.md). ``solver``: the LP
    solver (:meth:`.follow_bound._LP.minimize`; default :data:`.follow_bound.LP_SOLVER`, but HiGHS for
    ``reaction=False``, which reproduces the first version's plans exactly). ``joint_cap_m``: plan with the
    joint error capped (``t_j <= joint_cap_m``, a hard bound) and the standoff's worst error weighted
    :data:`W_S_CAPPED` instead of :data:`W_S` (least subject error within the joint cap: the Pareto point of
    :func:`.follow_bound.feasibility_bound`); None: the default objective. ``heading``: "limits" or "course"
    (module doc).
    Raises :class:`~tfs_kin.errors.InfeasibleError` if HiGHS fails."""
    dt = float(mot.t[1] - mot.t[0])
    if step_s is None:
        step_s = max(0.02, mot.duration_s / 500.0)
    stride = max(1, int(round(step_s / dt)))
    idx = np.arange(0, mot.t.size, stride)
    h = stride * dt
    N = idx.size - 1
    j, ch = mot.joint[idx], mot.chest[idx]
    tor = mot.torso.copy()
    tor[:, 2] = platform_heading(mot)[0] if heading == "limits" else course_heading(mot.t, mot.torso[:, 2])
    yaw = tor[idx, 2]
    hx, hy = np.cos(yaw), np.sin(yaw)
    nx, ny = -hy, hx
    M = plant._mass() + np.diag(plant.armature)
    m_tot, m_a, m_z = float(M[0, 0]), float(M[4, 4]), float(M[6, 6])
    pc = plant.channels["platform"]
    share = PLAN_FORCE_SHARE if reaction else FIRST_VERSION_FORCE_SHARE
    Fp = share * pc.force_per_volt_n * max(abs(v) for v in pc.saturation_v)
    vfull = LIMITS.platform_speed_mps
    vmax = PLAN_SPEED_SHARE * vfull
    Ap, Bp = _zoh(m_tot, pc.damping_n_s_per_m, h)
    lxc = plant.channels["lx"]
    Aa, Ba = _zoh(m_a, lxc.damping_n_s_per_m, h)
    Fa = share * lxc.force_per_volt_n * max(abs(v) for v in lxc.saturation_v)
    st0 = geo.station(tor[0], mot.joint[0], START_MARGIN_M)
    h0 = min(int(round(0.2 / dt)), mot.t.size - 1)
    v0 = (geo.station(tor[h0], mot.joint[h0], START_MARGIN_M) - st0) / (h0 * dt)
    cx0, cy0 = geo.chest_xy
    one = np.ones(N + 1)

    if solver is None and not reaction:
        solver = "highs"
    lp = _LP(solver)
    px, py = lp.var(N + 1), lp.var(N + 1)
    # speed inside the octagon |vx|, |vy| <= vmax + r, |vx +- vy| <= sqrt(2) (vmax + r) (within 8 % of the
    # circle), the reserve r_k in [0, room_k] penalised (W_SPEED_RESERVE): the full limit is a hard bound
    vx, vy = lp.var(N + 1, -vfull, vfull), lp.var(N + 1, -vfull, vfull)
    # the reserve only where every wheel has room for it: wheel i at (x_i, y_i) in base_link moves at
    # (v - w y_i, w x_i) when the platform moves at v along the course turning at w (the course's yaw rate), so
    # its speed stays within LIMITS.drive_speed_mps D for v <= sqrt(D^2 - (w x_i)^2) - |w y_i|: in a turn the
    # outer wheel reaches D before the platform reaches its own limit. The first version (reaction=False) had
    # the share as a hard cap
    w_course = np.abs(np.gradient(yaw, h))[:, None]
    wx, wy = plant.wheels[None, :, 0] * w_course, plant.wheels[None, :, 1] * w_course
    v_wheels = (np.sqrt(np.maximum(LIMITS.drive_speed_mps**2 - wx**2, 0.0)) - np.abs(wy)).min(axis=1)
    room = np.clip(v_wheels - vmax, 0.0, vfull - vmax)
    vr = lp.var(N + 1, 0.0, room if reaction else 0.0)
    for v in (vx, vy):
        for sgn in (1.0, -1.0):
            lp.add_ub(np.stack([v, vr], axis=1), np.tile([sgn, -1.0], (N + 1, 1)), np.full(N + 1, vmax))
    r2 = math.sqrt(2.0)
    for sgn in (1.0, -1.0):
        for sv in (1.0, -1.0):
            lp.add_ub(np.stack([vx, vy, vr], axis=1), np.tile([sgn, sgn * sv, -r2], (N + 1, 1)),
                      np.full(N + 1, r2 * vmax))
    Fx, Fy = lp.var(N, -Fp, Fp), lp.var(N, -Fp, Fp)
    a_lo, a_hi = geo.axis_lo[1] + margin_m, geo.axis_hi[1] - margin_m
    a = va = rx = None
    if reaction:  # the axis' variables first: the platform's dynamics carry its reaction
        a, va = lp.var(N + 1, a_lo, a_hi), lp.var(N + 1)
        rx = _axis_reaction(va, hx, hy, h, float(M[0, 3] + M[0, 4]))  # mass the axis pair moves
    _platform_dyn(lp, px, vx, py, vy, Fx, Fy, Ap, Bp, rx)
    for var, val in ((px, st0[0]), (py, st0[1]), (vx, v0[0]), (vy, v0[1])):
        lp.add_eq(np.array([var[0]]), [1.0], [val])
    sl = lp.var(1, 0.0)
    lat0 = ch[:, 0] * nx + ch[:, 1] * ny - cy0
    cols = np.stack([px, py, np.full(N + 1, sl[0])], axis=1)
    lp.add_ub(cols, np.stack([-nx, -ny, -one], axis=1), LATERAL_M - lat0)
    lp.add_ub(cols, np.stack([nx, ny, -one], axis=1), LATERAL_M + lat0)
    # horizontal axis with its reaction to the platform's acceleration along the course
    a, va = _horizontal_axis(lp, vx, vy, hx, hy, h, a_lo, a_hi, Fa, m_a, Aa, Ba, st0[4], v0[4], a, va)
    # joint error |e0 - p.h - a| <= ej_k <= tj ; standoff error |base + p.h| <= es_k <= ts
    tj, ts = lp.var(1, 0.0, np.inf if joint_cap_m is None else joint_cap_m), lp.var(1, 0.0)
    ej, es = lp.var(N + 1, 0.0), lp.var(N + 1, 0.0)
    e0 = j[:, 0] * hx + j[:, 1] * hy - geo.bc_x0
    cols = np.stack([px, py, a, ej], axis=1)
    lp.add_ub(cols, np.stack([-hx, -hy, -one, -one], axis=1), -e0)
    lp.add_ub(cols, np.stack([hx, hy, one, -one], axis=1), e0)
    base = cx0 - (ch[:, 0] * hx + ch[:, 1] * hy)
    cols = np.stack([px, py, es], axis=1)
    lp.add_ub(cols, np.stack([hx, hy, -one], axis=1), -base)
    lp.add_ub(cols, np.stack([-hx, -hy, -one], axis=1), base)
    lp.add_ub(np.stack([ej, np.full(N + 1, tj[0])], axis=1), np.tile([1.0, -1.0], (N + 1, 1)), np.zeros(N + 1))
    lp.add_ub(np.stack([es, np.full(N + 1, ts[0])], axis=1), np.tile([1.0, -1.0], (N + 1, 1)), np.zeros(N + 1))
    # lateral chest offset |(c - p) . n - cy0| <= el_k: the platform should not side-step for free (the
    # 2-MIWD steering must turn the wheels for every change of direction, at 0.6 rad/s)
    el = lp.var(N + 1, 0.0)
    cols = np.stack([px, py, el], axis=1)
    lp.add_ub(cols, np.stack([-nx, -ny, -one], axis=1), -lat0)
    lp.add_ub(cols, np.stack([nx, ny, -one], axis=1), lat0)
    x = _solve(lp, {tj[0]: 1.0, ts[0]: W_S if joint_cap_m is None else W_S_CAPPED, sl[0]: 10.0},
               [(ej, W_MEAN / (N + 1)), (es, W_MEAN_S / (N + 1)), (el, W_LAT / (N + 1)),
                (vr, W_SPEED_RESERVE / (N + 1))])

    # vertical axis under the joint height
    lzc = plant.channels["lz"]
    Az, Bz = _zoh(m_z, lzc.damping_n_s_per_m, h)
    lpz = _LP(solver)
    z = lpz.var(N + 1, geo.axis_lo[3] + margin_m, geo.axis_hi[3] - margin_m)
    vz = lpz.var(N + 1)
    fz = share * lzc.force_per_volt_n
    Fz = lpz.var(N, fz * lzc.saturation_v[0], fz * lzc.saturation_v[1])
    _dyn(lpz, z, vz, Fz, Az, Bz)
    lpz.add_eq(np.array([z[0]]), [1.0], [st0[6]])
    lpz.add_eq(np.array([vz[0]]), [1.0], [v0[6]])
    tz, ez = lpz.var(1, 0.0), lpz.var(N + 1, 0.0)
    cols = np.stack([z, ez], axis=1)
    lpz.add_ub(cols, np.stack([-one, -one], axis=1), -j[:, 2])
    lpz.add_ub(cols, np.stack([one, -one], axis=1), j[:, 2])
    lpz.add_ub(np.stack([ez, np.full(N + 1, tz[0])], axis=1), np.tile([1.0, -1.0], (N + 1, 1)), np.zeros(N + 1))
    xz = _solve(lpz, {tz[0]: 1.0}, [(ez, W_MEAN / (N + 1))])
    return {"t": mot.t[idx], "x": x[px], "y": x[py], "vx": x[vx], "vy": x[vy], "a": x[a], "va": x[va],
            "z": xz[z], "vz": xz[vz], "joint_x_mm": float(x[tj[0]] * 1e3), "joint_z_mm": float(xz[tz[0]] * 1e3),
            "standoff_mm": float(x[ts[0]] * 1e3), "course_t": mot.t, "course": tor[:, 2]}


def _solve(lp, scalar_w: dict, block_w: list):
    """Minimise the weighted scalars ``{index: weight}`` plus the weighted blocks ``[(indices, weight)]``."""
    c = np.zeros(lp.n)
    for i, wgt in scalar_w.items():
        c[i] = wgt
    for blk, wgt in block_w:
        c[blk] = wgt
    return lp.minimize(c, "preview plan")


class PreviewController:
    """The plan of :func:`preview_plan` as reference tables of the 7 DOFs ``[x, y, yaw, rx, lx, rz, lz]``:
    position, velocity and acceleration on every tick of ``mot.t`` (the loop feeds the acceleration forward)."""

    def __init__(self, mot, plant, geo, margin_m: float = 0.0, reaction: bool = True,
                 joint_cap_m: float | None = None, heading: str = "limits"):
        self.geo = geo
        self.lp = pl = preview_plan(mot, plant, geo, margin_m=margin_m, reaction=reaction, joint_cap_m=joint_cap_m,
                                    heading=heading)
        t = mot.t
        P, V, A = np.empty((t.size, 7)), np.empty((t.size, 7)), np.empty((t.size, 7))
        for i, key in ((0, "x"), (1, "y"), (3, "a"), (5, "z")):
            sp = CubicSpline(pl["t"], pl[key])
            P[:, i], V[:, i], A[:, i] = sp(t), sp(t, 1), sp(t, 2)
        dec = max(1, int(round(0.01 / float(t[1] - t[0]))))  # the course on a 10 ms grid (smooth derivatives)
        sy = CubicSpline(pl["course_t"][::dec], pl["course"][::dec])
        P[:, 2], V[:, 2], A[:, 2] = sy(t), sy(t, 1), sy(t, 2)
        for src, dst in ((3, 4), (5, 6)):  # one reference per axis pair
            P[:, dst], V[:, dst], A[:, dst] = P[:, src], V[:, src], A[:, src]
        self.P, self.V, self.A = P, V, A

    def plan(self, t, joint_est, torso_est, ref_p, ref_v):
        """Planned (p, v) at the tick nearest ``t`` (the loop reads :attr:`P`, :attr:`V`, :attr:`A` directly)."""
        k = min(max(int(round(t / self.dt_s)), 0), self.P.shape[0] - 1) if hasattr(self, "dt_s") else 0
        return self.P[k].copy(), self.V[k].copy()
