"""Feasibility bound: the smallest tracking error any controller could reach on the same plant with perfect
preview of the whole motion (issue 9, item 4), as linear programs solved by PIQP's sparse interior-point method
(HiGHS, ``scipy.optimize.linprog``, as the fallback and on request: :meth:`_LP.minimize`).

The plant is discretised exactly (zero-order hold, step ``h``) channel by channel, ``m x'' + b x' = F``, with
the forces boxed by the amplifier saturation ``|F| <= C u_max``. Each program minimises the largest error
``t`` over the horizon (min-max written as an LP: ``-t <= e_k <= t``):

* **joint, image x** -- the platform (world x and y, total mass, the channel's damping, one force box per
  world axis) and the detector-side horizontal axis along the course ``h_k`` (coupled both ways: the axis'
  reaction to the platform's acceleration and the platform's to the axis pair's, ``m_c a''`` with ``m_c`` the
  mass the pair moves; travel limited to the soft limits); error ``e_k = (j_k - p_k) . h_k - x_bc - a_k``,
  with the subject kept between the wings (lateral chest offset within ``LATERAL_M``);
* **joint, image z** -- the vertical axis (gravity compensated, eq 32 saturation) under the joint height;
* **subject** -- the chest standoff error along the laser line (the platform with the horizontal axes, whose
  reaction is thrust too), lateral offset constrained;
* **both at once** -- the least subject error with the joint error capped at the goal, and the reverse
  (:data:`JOINT_GOAL_MM`, :data:`SUBJECT_GOAL_MM`): whether the two goals are reachable together;
* **heading** -- the platform yaw against the torso heading within the platform's yaw-rate and
  yaw-acceleration limits (:func:`heading_plan`, stage 1): shows when the torso turns faster than any
  controller that keeps those limits can follow. (The first version boxed the drives' yaw torque instead;
  that is no bound for a moving platform, whose lateral tyre forces turn it without drive torque: a run beat
  it by 2 degrees.)

Simplifications: one force box per world axis instead of the per-wheel budget (a relaxation), the platform's
yaw equal to the subject's *course* (the torso heading low-passed at ``COURSE_CUTOFF_HZ``; the heading error
is reported separately), centripetal terms of the axes neglected, no sensor noise or latency, the run's
initial state. The figures are therefore the best achievable *for a platform that faces along the course*; a
controller that lets the heading deviate more can, in principle, do better on the standoff metric. The heading
bound holds for a controller that keeps the platform's yaw limits: a run whose platform turned faster
(``platform_yaw_rate_max_rps`` in the metrics) is outside its premise.
When the achieved error is close to the bound the hardware is the limit; far above it, the controller is.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from ..errors import InfeasibleError
from ..params import LIMITS
from .follow_control import START_MARGIN_M

#: half-width the chest may move sideways between the wings (m): assumption, wing gap 1.0 m minus a 0.5 m
#: wide torso
LATERAL_M = 0.25


#: the goals of issue 9's straight-gait acceptance (mm): joint error max <= 5, subject error max <= 100
JOINT_GOAL_MM = 5.0
SUBJECT_GOAL_MM = 100.0
#: a goal's Pareto LP is solved only when the single-error bound is this far below the goal (else it is empty)
GOAL_CAP_MARGIN_MM = 1e-3


#: a lateral excess below this (mm) is the interior point's residual (~1e-6 mm), reported as 0
LATERAL_EXCESS_TOL_MM = 1e-3


#: the platform follows the subject's course, not the gait-frequency sway of the torso: the bound's platform
#: heading is the torso heading low-passed (zero phase) below this frequency
COURSE_CUTOFF_HZ = 0.5


def course_heading(t, heading):
    """Zero-phase low-pass (2nd-order Butterworth, ``scipy.signal.filtfilt``) of an unwrapped heading (rad)."""
    from scipy.signal import butter, filtfilt

    fs = 1.0 / float(t[1] - t[0])
    b, a = butter(2, COURSE_CUTOFF_HZ / (0.5 * fs))
    if heading.size <= 3 * max(len(a), len(b)):
        return heading.copy()
    return filtfilt(b, a, heading)


#: the heading plan follows the course wherever the course stays this close to the torso heading (rad): the
#: gait's yaw sway (3-4 degrees on the recorded straight walks) is not followed
HEADING_TOL_RAD = math.radians(5.0)


def heading_plan(t, torso_yaw, step_s: float = 0.02, solver=None, plan: bool = True):
    """The platform's planned heading (K,) at the times ``t`` (s) for the torso heading ``torso_yaw`` (K,, rad,
    unwrapped), and the smallest worst heading error (rad) within the platform's yaw limits.

    Two LPs on a grid of ``step_s``, yaw ``th`` with piecewise-constant yaw acceleration ``a`` (exact:
    ``th+ = th + h w + h^2 a / 2``, ``w+ = w + h a``), ``|w| <= LIMITS.platform_yaw_rate_rps``,
    ``|a| <= LIMITS.platform_yaw_accel_rps2``, starting at the torso's heading and its 0.2 s slope (the loop's
    start; a faster start may slow at the acceleration limit): (1) ``t* = min max_k |th_k - torso_k|`` -- the
    heading bound of any controller that keeps the platform's yaw limits; (2) the plan: the least mean
    ``|th_k - course_k|`` (the course: :func:`course_heading`) with ``|th_k - torso_k| <= max(t*, HEADING_TOL_RAD)``.
    Where the course turns within the limits and within the tolerance (straight walks), the plan is the
    course; in a turn faster than the yaw limits it leaves the course only as far as the torso needs.
    ``plan=False``: stage (1) alone, returns ``(None, t*)``."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(torso_yaw, dtype=float)
    dt = float(t[1] - t[0])
    stride = max(1, int(round(step_s / dt)))
    idx = np.arange(0, t.size, stride)
    if idx[-1] != t.size - 1:
        idx = np.append(idx, t.size - 1)
    hs = np.diff(t[idx])
    N = idx.size - 1
    target = y[idx]
    course = course_heading(t, y)[idx]
    rate, acc = LIMITS.platform_yaw_rate_rps, LIMITS.platform_yaw_accel_rps2
    h0 = min(int(round(0.2 / dt)), t.size - 1)
    w0 = float(y[h0] - y[0]) / (h0 * dt) if h0 > 0 else 0.0
    w_hi = np.maximum(rate, abs(w0) - acc * (t[idx] - t[0]))  # a start above the limit slows at the limit

    def program():
        lp = _LP(solver)
        th, w, a = lp.var(N + 1), lp.var(N + 1, -w_hi, w_hi), lp.var(N, -acc, acc)
        k = np.arange(N)
        lp.add_eq(np.stack([th[k + 1], th[k], w[k], a[k]], axis=1),
                  np.stack([np.ones(N), -np.ones(N), -hs, -0.5 * hs**2], axis=1), np.zeros(N))
        lp.add_eq(np.stack([w[k + 1], w[k], a[k]], axis=1), np.stack([np.ones(N), -np.ones(N), -hs], axis=1),
                  np.zeros(N))
        lp.add_eq(np.array([th[0]]), [1.0], [target[0]])
        lp.add_eq(np.array([w[0]]), [1.0], [w0])
        return lp, th, w, a

    one = np.ones(N + 1)
    lp, th, w, a = program()
    tt = lp.var(1, 0.0)
    cols = np.stack([th, np.full(N + 1, tt[0])], axis=1)
    lp.add_ub(cols, np.stack([one, -one], axis=1), target)
    lp.add_ub(cols, np.stack([-one, -one], axis=1), -target)
    c = np.zeros(lp.n)
    c[tt[0]] = 1.0
    best = float(lp.minimize(c, "heading bound")[tt[0]])
    if not plan:
        return None, best
    lp, th, w, a = program()
    tol = max(best * (1.0 + 1e-6) + 1e-6, HEADING_TOL_RAD)
    lp.add_ub(th[:, None], one[:, None], target + tol)
    lp.add_ub(th[:, None], -one[:, None], -(target - tol))
    e = lp.var(N + 1, 0.0)
    cols = np.stack([th, e], axis=1)
    lp.add_ub(cols, np.stack([one, -one], axis=1), course)
    lp.add_ub(cols, np.stack([-one, -one], axis=1), -course)
    c = np.zeros(lp.n)
    c[e] = 1.0 / (N + 1)
    x = lp.minimize(c, "heading plan")
    # the plan at every time: exact within each grid step (constant acceleration)
    seg = np.clip(np.searchsorted(t[idx], t, side="right") - 1, 0, N - 1)
    tau = t - t[idx][seg]
    plan = x[th][seg] + x[w][seg] * tau + 0.5 * x[a][seg] * tau**2
    return plan, best


def platform_heading(mot):
    """:func:`heading_plan` of a :class:`~.follow_motion.SubjectMotion`, computed once per motion."""
    cached = getattr(mot, "_heading_plan", None)
    if cached is None:
        cached = heading_plan(mot.t, mot.torso[:, 2])
        try:
            object.__setattr__(mot, "_heading_plan", cached)
        except (AttributeError, TypeError):
            pass
    return cached


def _zoh(m: float, b: float, h: float):
    """Exact ZOH of m x'' + b x' = F over h: x+ = A x + B F with x = (p, v)."""
    beta = b / m
    e = math.exp(-beta * h)
    g = (1.0 - e) / beta
    A = np.array([[1.0, g], [0.0, e]])
    B = np.array([(h - g) / b, (1.0 - e) / b])
    return A, B


class _LP:
    """Tiny sparse LP builder: named variable blocks, equality and inequality rows."""

    def __init__(self, solver: str | None = None):
        self.solver = solver  # None: LP_SOLVER
        self.n = 0
        self.lo: list = []
        self.hi: list = []
        self.eq: list = []  # (cols, vals, rhs)
        self.ub: list = []

    def var(self, size, lo=-np.inf, hi=np.inf):
        idx = np.arange(self.n, self.n + size)
        self.n += size
        self.lo.append(np.broadcast_to(np.asarray(lo, dtype=float), (size,)).copy())
        self.hi.append(np.broadcast_to(np.asarray(hi, dtype=float), (size,)).copy())
        return idx

    def add_eq(self, cols, vals, rhs):
        self.eq.append((np.asarray(cols), np.asarray(vals, dtype=float), np.asarray(rhs, dtype=float)))

    def add_ub(self, cols, vals, rhs):
        self.ub.append((np.asarray(cols), np.asarray(vals, dtype=float), np.asarray(rhs, dtype=float)))

    @staticmethod
    def _mat(rows, n):
        if not rows:
            return None, None
        r, c, v, b = [], [], [], []
        off = 0
        for cols, vals, rhs in rows:
            k = rhs.size
            rr = np.repeat(np.arange(k), cols.shape[1]) if cols.ndim == 2 else np.arange(k)
            r.append(rr + off)
            c.append(cols.reshape(-1))
            v.append(vals.reshape(-1))
            b.append(rhs.reshape(-1))
            off += k
        A = sparse.csr_matrix((np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(off, n))
        return A, np.concatenate(b)

    def solve(self, objective_index, slack=None):
        """Minimise the variable(s) ``objective_index`` (+ 10 x ``slack``); returns the solution vector."""
        c = np.zeros(self.n)
        c[objective_index] = 1.0
        if slack is not None:
            c[slack] = 10.0  # the subject leaving the gap weighs 10x the tracking error
        return self.minimize(c, "feasibility bound")

    def minimize(self, c, what: str = "LP"):
        """Minimise ``c . x`` over the rows and bounds; :class:`InfeasibleError` naming ``what``.

        Solver (``self.solver``, else :data:`LP_SOLVER`): ``"piqp"`` -- the sparse proximal interior-point
        method of PIQP (direct sparse LDL of the KKT system, which is banded in time for these chains of
        dynamics) on the equilibrated LP (:func:`_equilibrate`), with HiGHS as the fallback when PIQP is not
        installed or does not report "solved"; ``"highs"`` -- HiGHS dual simplex (``scipy.optimize.linprog``),
        the solver of the first versions (a vertex of the optimal face)."""
        A_eq, b_eq = self._mat(self.eq, self.n)
        A_ub, b_ub = self._mat(self.ub, self.n)
        bounds = np.column_stack([np.concatenate(self.lo), np.concatenate(self.hi)])
        solver = self.solver or LP_SOLVER
        self.solved_by = "highs"
        if solver == "piqp":
            x = _piqp_lp(c, A_ub, b_ub, A_eq, b_eq, bounds)
            if x is not None:
                self.solved_by = "piqp"
                return x
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs",
                      options={"time_limit": HIGHS_TIME_LIMIT_S})  # fmt: skip
        if res.status in (1, 4):  # limit hit (a stalled simplex) or numerical trouble: the interior point finishes
            self.solved_by = "highs-ipm"
            res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs-ipm",
                          options={"time_limit": HIGHS_TIME_LIMIT_S})  # fmt: skip
        if res.status != 0:
            raise InfeasibleError(f"{what}: LP not solved ({res.message})")
        return res.x


#: LP solver of the plan and the bound: "piqp" (interior point, sparse direct KKT; HiGHS fallback) or "highs".
#: Measured on the synthetic gait's eight LPs (docs/follow.md, "Speed: the LPs"): the plan's platform LP
#: (4812 variables, 8020 rows) takes HiGHS ~9800 dual-simplex iterations (1.5-4.7 s on the shared machine),
#: PIQP 34 interior-point iterations (~0.1 s), same optimum to 1e-7 relative
LP_SOLVER = "piqp"
#: time limit of one HiGHS solve (s): the dual simplex was seen to stall for minutes on one of these LPs (envelope
#: grid, 0.6 m/s, R = 4 m, 8 s) that the interior-point variant solves in ~1 s, so a hit limit retries with it
HIGHS_TIME_LIMIT_S = 15.0
#: PIQP's stopping tolerances on the equilibrated LP (absolute / relative residuals and duality gap)
PIQP_EPS_ABS = 1e-9
PIQP_EPS_REL = 1e-10


def _equilibrate(A_ub, A_eq, n):
    """Column then row scaling (each column's, then each row's, largest magnitude 1) of the stacked constraint
    matrix: the dynamics rows mix metres with forces (ZOH coefficients ~1e-7 m/N beside 1), which an interior
    point method's KKT solve does not like. Returns (column scale D, row scales of A_ub and A_eq): the
    LP in ``x' = x / D`` has rows ``diag(r) A diag(D)``; its optimum is the same point."""
    blocks = [M for M in (A_ub, A_eq) if M is not None]
    A = sparse.vstack(blocks).tocsc() if blocks else sparse.csc_matrix((0, n))
    cmax = abs(A).max(axis=0).toarray().ravel()
    D = 1.0 / np.where(cmax > 0.0, cmax, 1.0)

    def rows(M):
        if M is None:
            return None
        rmax = abs(M @ sparse.diags(D)).max(axis=1).toarray().ravel()
        return 1.0 / np.where(rmax > 0.0, rmax, 1.0)

    return D, rows(A_ub), rows(A_eq)


def _piqp_lp(c, A_ub, b_ub, A_eq, b_eq, bounds):
    """The LP solved by PIQP (:meth:`_LP.minimize`); None when PIQP is missing or does not converge."""
    try:
        import piqp
    except ImportError:
        return None
    n = c.size
    D, ru, re = _equilibrate(A_ub, A_eq, n)
    Ds = sparse.diags(D)
    solver = piqp.SparseSolver()
    solver.settings.verbose = False
    solver.settings.eps_abs, solver.settings.eps_rel = PIQP_EPS_ABS, PIQP_EPS_REL
    G = h_l = h_u = A = b = None
    if A_ub is not None:
        G = sparse.csc_matrix(sparse.diags(ru) @ A_ub @ Ds)
        h_u = b_ub * ru
        h_l = np.full(h_u.size, -np.inf)
    if A_eq is not None:
        A = sparse.csc_matrix(sparse.diags(re) @ A_eq @ Ds)
        b = b_eq * re
    solver.setup(sparse.csc_matrix((n, n)), c * D, A, b, G, h_l, h_u, bounds[:, 0] / D, bounds[:, 1] / D)
    status = solver.solve()
    if status != piqp.PIQP_SOLVED:
        return None
    x = np.asarray(solver.result.x) * D
    return np.clip(x, bounds[:, 0], bounds[:, 1])  # the interior point's residual 1e-9 outside a box


def _dyn(lp, p, v, F, A, B, extra=None):
    """Rows p[k+1] = A00 p + A01 v + B0 F (+ extra), v[k+1] = A11 v + B1 F (+ extra) for k = 0..N-1."""
    N = F.size
    k = np.arange(N)
    cols = np.stack([p[k + 1], p[k], v[k], F[k]], axis=1)
    vals = np.tile([1.0, -A[0, 0], -A[0, 1], -B[0]], (N, 1))
    rhs_p = np.zeros(N)
    cols_v = np.stack([v[k + 1], v[k], F[k]], axis=1)
    vals_v = np.tile([1.0, -A[1, 1], -B[1]], (N, 1))
    rhs_v = np.zeros(N)
    if extra is not None:  # extra = (cols (N, m), vals_p (N, m), vals_v (N, m))
        ec, ep, ev = extra
        cols = np.hstack([cols, ec])
        vals = np.hstack([vals, -ep])
        cols_v = np.hstack([cols_v, ec])
        vals_v = np.hstack([vals_v, -ev])
    lp.add_eq(cols, vals, rhs_p)
    lp.add_eq(cols_v, vals_v, rhs_v)


def _axis_reaction(va, hx, hy, h, m_c):
    """``extra`` terms of :func:`_dyn` for the platform's world x and y: the reaction ``-m_c a'' h_k`` of the
    horizontal axes accelerating along the course direction ``h_k`` (``a'' = (va[k+1] - va[k]) / dt``; m_c the
    platform-axes coupling mass of the mass matrix, both axes of the pair moving together). Returns
    ``(extra_x, extra_y)`` as ``(cols, w)`` pairs (w: force per unit of the columns)."""
    N = va.size - 1
    k = np.arange(N)
    cols = np.stack([va[k + 1], va[k]], axis=1)
    base = np.array([-m_c / h, m_c / h])
    return (cols, hx[:-1, None] * base), (cols, hy[:-1, None] * base)


def _platform_dyn(lp, px, vx, py, vy, Fx, Fy, A, B, reaction=None):
    """The platform's world x and y channels, with the axes' reaction (:func:`_axis_reaction`) when given."""
    if reaction is None:
        _dyn(lp, px, vx, Fx, A, B)
        _dyn(lp, py, vy, Fy, A, B)
        return
    for p, v, F, (cols, w) in ((px, vx, Fx, reaction[0]), (py, vy, Fy, reaction[1])):
        _dyn(lp, p, v, F, A, B, extra=(cols, w * B[0], w * B[1]))


def _speed_octagon(lp, vx, vy, vmax):
    """Rows |vx|, |vy| <= vmax and |vx +- vy| <= sqrt(2) vmax: the octagon around the speed circle (within 8 %)."""
    n = vx.size
    for v in (vx, vy):
        lp.add_ub(v[:, None], np.ones((n, 1)), np.full(n, vmax))
        lp.add_ub(v[:, None], -np.ones((n, 1)), np.full(n, vmax))
    for sgn in (1.0, -1.0):
        for sv in (1.0, -1.0):
            lp.add_ub(np.stack([vx, vy], axis=1), np.tile([sgn, sgn * sv], (n, 1)), np.full(n, math.sqrt(2.0) * vmax))


def _inside_octagon(vx, vy, vmax, tol=1e-9) -> bool:
    """True when every (vx, vy) satisfies the rows of :func:`_speed_octagon` (within ``tol``)."""
    lim = vmax + tol
    return bool(np.all(np.abs(vx) <= lim) and np.all(np.abs(vy) <= lim)
                and np.all(np.abs(vx + vy) <= math.sqrt(2.0) * vmax + tol)
                and np.all(np.abs(vx - vy) <= math.sqrt(2.0) * vmax + tol))


def _horizontal_axis(lp, vx, vy, hx, hy, h, lo, hi, force_n, m_a, A, B, a0, va0, a=None, va=None):
    """Variables (a, va) of a horizontal axis carried by the platform: box [lo, hi] m, force within +-force_n,
    driven also by its reaction to the platform's acceleration along the course direction h (eq 41:
    input -m_a (v[k+1] - v[k]) . h / dt), starting at (a0, va0). ``a``/``va``: variables created beforehand
    (to couple the platform's dynamics to them, :func:`_axis_reaction`)."""
    N = vx.size - 1
    a = lp.var(N + 1, lo, hi) if a is None else a
    va = lp.var(N + 1) if va is None else va
    F = lp.var(N, -force_n, force_n)
    k = np.arange(N)
    ec = np.stack([vx[k + 1], vx[k], vy[k + 1], vy[k]], axis=1)
    w = np.stack([hx[:-1], -hx[:-1], hy[:-1], -hy[:-1]], axis=1) * (-m_a / h)
    _dyn(lp, a, va, F, A, B, extra=(ec, w * B[0], w * B[1]))
    lp.add_eq(np.array([a[0]]), [1.0], [a0])
    lp.add_eq(np.array([va[0]]), [1.0], [va0])
    return a, va


def feasibility_bound(mot, plant, geo, step_s: float | None = None, solver: str | None = None,
                      trade_off_joint_caps_mm=()) -> dict:
    """Lower bounds (mm) of the joint (image x, z, norm) and subject errors for the run's motion and plant.

    ``mot``: :class:`~tfs_kin.studies.follow_motion.SubjectMotion` (perfect preview), ``plant``:
    :class:`tfs_kin.plant.PlanarPlant` (channels, masses, travel), ``geo``:
    :class:`~tfs_kin.studies.follow_control.StationGeometry`. Returns ``joint_error_max_mm``,
    ``joint_error_x_max_mm``, ``joint_error_z_max_mm``, ``subject_error_max_mm``, ``heading_error_max_deg`` (all
    lower bounds),
    ``lateral_excess_mm`` (how far the chest must leave the +-LATERAL_M corridor at best; 0 when it can stay),
    ``joint_error_x_speed_limited_max_mm`` / ``subject_error_speed_limited_max_mm`` (the same bounds for a
    platform within its planning speed limit ``LIMITS.platform_speed_mps``) and ``step_s``. ``solver``: the LP
    solver (:meth:`_LP.minimize`; default :data:`LP_SOLVER`).

    Both errors at once (issue 9 asks for the joint AND the subject goal): ``subject_error_at_joint_goal_max_mm``
    = min max |standoff error| subject to max |joint x error| <= :data:`JOINT_GOAL_MM`, and
    ``joint_error_x_at_subject_goal_max_mm`` = min max |joint x error| subject to max |standoff error| <=
    :data:`SUBJECT_GOAL_MM` (None where the cap alone is out of reach), ``joint_goal_mm`` / ``subject_goal_mm``
    and ``goals_jointly_feasible`` (the first within the subject goal and the vertical bound within the joint
    goal). ``trade_off_joint_caps_mm``: further joint caps (mm); ``trade_off_subject_max_mm`` maps each (as a
    string) to the least subject error with that cap -- the Pareto front of the two errors.
    Raises :class:`~tfs_kin.errors.InfeasibleError` if HiGHS fails.
    """
    dt = float(mot.t[1] - mot.t[0])
    if step_s is None:  # 20 ms, coarser for long motions so that an LP has at most ~500 steps
        step_s = max(0.02, mot.duration_s / 500.0)
    stride = max(1, int(round(step_s / dt)))
    idx = np.arange(0, mot.t.size, stride)
    h = stride * dt
    j = mot.joint[idx]
    ch = mot.chest[idx]
    course = course_heading(mot.t, mot.torso[:, 2])
    yaw = course[idx]
    hx, hy = np.cos(yaw), np.sin(yaw)
    nx, ny = -hy, hx
    N = idx.size - 1
    M = plant._mass() + np.diag(plant.armature)
    m_tot, m_a = float(M[0, 0]), float(M[4, 4])
    m_c = float(M[0, 3] + M[0, 4])  # the horizontal axes' reaction on the platform (both axes of the pair)
    p_ch = plant.channels["platform"]
    Fp = p_ch.force_per_volt_n * max(abs(v) for v in p_ch.saturation_v)
    Ap, Bp = _zoh(m_tot, p_ch.damping_n_s_per_m, h)
    lx = plant.channels["lx"]
    Aa, Ba = _zoh(m_a, lx.damping_n_s_per_m, h)
    Fa = lx.force_per_volt_n * max(abs(v) for v in lx.saturation_v)
    # initial state: on station, moving with the subject, as the simulation starts (same 0.2 s window)
    tor = mot.torso.copy()
    tor[:, 2] = course
    st0 = geo.station(tor[0], mot.joint[0], START_MARGIN_M)
    h0 = min(int(round(0.2 / dt)), mot.t.size - 1)
    v0 = (geo.station(tor[h0], mot.joint[h0], START_MARGIN_M) - st0) / (h0 * dt)
    cx0, cy0 = geo.chest_xy

    def platform(lp, va=None, vmax=None):
        px, py = lp.var(N + 1), lp.var(N + 1)
        vx, vy = lp.var(N + 1), lp.var(N + 1)
        if vmax is not None:
            _speed_octagon(lp, vx, vy, vmax)
        Fx, Fy = lp.var(N, -Fp, Fp), lp.var(N, -Fp, Fp)
        _platform_dyn(lp, px, vx, py, vy, Fx, Fy, Ap, Bp, None if va is None else _axis_reaction(va, hx, hy, h, m_c))
        for var, val in ((px, st0[0]), (py, st0[1]), (vx, v0[0]), (vy, v0[1])):
            lp.add_eq(np.array([var[0]]), [1.0], [val])
        # lateral chest offset between the wings: |(c - p) . n - cy0| <= LATERAL_M + s (s >= 0 penalised: where
        # the drives cannot keep the subject in the gap at all, the bound still exists and says so)
        sl = lp.var(1, 0.0)
        cols = np.stack([px, py, np.full(N + 1, sl[0])], axis=1)
        lat0 = ch[:, 0] * nx + ch[:, 1] * ny - cy0
        one = np.ones(N + 1)
        lp.add_ub(cols, np.stack([-nx, -ny, -one], axis=1), LATERAL_M - lat0)
        lp.add_ub(cols, np.stack([nx, ny, -one], axis=1), LATERAL_M + lat0)
        lp.slack = sl
        return px, py, vx, vy

    out = {"step_s": h}

    # --- subject: standoff error along the laser line ----------------------------------------------------
    def subject(vmax):
        """min max |standoff error|: the platform with the horizontal axes (their reaction ``m_c a''`` is
        thrust too -- carriages swung back push the platform forward -- so a platform-only LP would not be a
        lower bound of the plant); returns (mm, lateral slack mm, whether the optimum keeps to the
        speed limit)."""
        lp = _LP(solver)
        a, va = lp.var(N + 1, geo.axis_lo[1], geo.axis_hi[1]), lp.var(N + 1)
        px, py, vx, vy = platform(lp, va, vmax)
        _horizontal_axis(lp, vx, vy, hx, hy, h, geo.axis_lo[1], geo.axis_hi[1], Fa, m_a, Aa, Ba, st0[4], v0[4], a, va)
        t = lp.var(1, 0.0)
        # chest base-x = (c - p) . h ; standoff error = cx0 - chest base-x  (cx0 = laser x - standoff)
        base = cx0 - (ch[:, 0] * hx + ch[:, 1] * hy)
        cols = np.stack([px, py, np.full(N + 1, t[0])], axis=1)
        lp.add_ub(cols, np.stack([hx, hy, -np.ones(N + 1)], axis=1), -base)
        lp.add_ub(cols, np.stack([-hx, -hy, -np.ones(N + 1)], axis=1), base)
        x = lp.solve(t, lp.slack)
        slow = _inside_octagon(x[vx], x[vy], LIMITS.platform_speed_mps)
        return float(x[t[0]] * 1e3), float(x[lp.slack[0]] * 1e3), slow

    # --- joint, image x: platform + horizontal axis -------------------------------------------------------
    def joint_x(vmax):
        lp = _LP(solver)
        a, va = lp.var(N + 1, geo.axis_lo[1], geo.axis_hi[1]), lp.var(N + 1)
        px, py, vx, vy = platform(lp, va, vmax)
        a, va = _horizontal_axis(lp, vx, vy, hx, hy, h, geo.axis_lo[1], geo.axis_hi[1], Fa, m_a, Aa, Ba, st0[4],
                                 v0[4], a, va)
        t = lp.var(1, 0.0)
        e0 = j[:, 0] * hx + j[:, 1] * hy - geo.bc_x0  # e = e0 - p . h - a
        cols = np.stack([px, py, a, np.full(N + 1, t[0])], axis=1)
        lp.add_ub(cols, np.stack([-hx, -hy, -np.ones(N + 1), -np.ones(N + 1)], axis=1), -e0)
        lp.add_ub(cols, np.stack([hx, hy, np.ones(N + 1), -np.ones(N + 1)], axis=1), e0)
        x = lp.solve(t, lp.slack)
        return float(x[t[0]]), _inside_octagon(x[vx], x[vy], LIMITS.platform_speed_mps)

    # --- both at once: the joint along the image x AND the standoff (the Pareto trade-off) ------------------
    def joint_and_subject(joint_cap_m=None, subject_cap_m=None):
        """min max |standoff error| with max |joint x error| <= joint_cap_m, or min max |joint x error| with
        max |standoff error| <= subject_cap_m (the other error free): one platform, one axis, both errors."""
        lp = _LP(solver)
        a, va = lp.var(N + 1, geo.axis_lo[1], geo.axis_hi[1]), lp.var(N + 1)
        px, py, vx, vy = platform(lp, va)
        a, va = _horizontal_axis(lp, vx, vy, hx, hy, h, geo.axis_lo[1], geo.axis_hi[1], Fa, m_a, Aa, Ba, st0[4],
                                 v0[4], a, va)
        t = lp.var(1, 0.0)
        one = np.ones(N + 1)
        e0 = j[:, 0] * hx + j[:, 1] * hy - geo.bc_x0
        base = cx0 - (ch[:, 0] * hx + ch[:, 1] * hy)
        if joint_cap_m is not None:  # |e0 - p.h - a| <= cap ; |base + p.h| <= t
            cols = np.stack([px, py, a], axis=1)
            lp.add_ub(cols, np.stack([-hx, -hy, -one], axis=1), joint_cap_m - e0)
            lp.add_ub(cols, np.stack([hx, hy, one], axis=1), joint_cap_m + e0)
            cols = np.stack([px, py, np.full(N + 1, t[0])], axis=1)
            lp.add_ub(cols, np.stack([hx, hy, -one], axis=1), -base)
            lp.add_ub(cols, np.stack([-hx, -hy, -one], axis=1), base)
        else:  # |base + p.h| <= cap ; |e0 - p.h - a| <= t
            cols = np.stack([px, py], axis=1)
            lp.add_ub(cols, np.stack([hx, hy], axis=1), subject_cap_m - base)
            lp.add_ub(cols, np.stack([-hx, -hy], axis=1), subject_cap_m + base)
            cols = np.stack([px, py, a, np.full(N + 1, t[0])], axis=1)
            lp.add_ub(cols, np.stack([-hx, -hy, -one, -one], axis=1), -e0)
            lp.add_ub(cols, np.stack([hx, hy, one, -one], axis=1), e0)
        return float(lp.solve(t, lp.slack)[t[0]] * 1e3)

    out["subject_error_max_mm"], lat_mm, sub_slow = subject(None)
    out["lateral_excess_mm"] = lat_mm if lat_mm > LATERAL_EXCESS_TOL_MM else 0.0
    bx, bx_slow = joint_x(None)
    # the Pareto points at the goals of issue 9 (only where the cap alone is reachable, else the LP is empty)
    jg, sg = JOINT_GOAL_MM, SUBJECT_GOAL_MM
    out["joint_goal_mm"], out["subject_goal_mm"] = jg, sg
    out["subject_error_at_joint_goal_max_mm"] = (
        joint_and_subject(joint_cap_m=jg * 1e-3) if bx * 1e3 < jg - GOAL_CAP_MARGIN_MM else None)
    out["joint_error_x_at_subject_goal_max_mm"] = (
        joint_and_subject(subject_cap_m=sg * 1e-3) if out["subject_error_max_mm"] < sg - GOAL_CAP_MARGIN_MM else None)
    if trade_off_joint_caps_mm:
        out["trade_off_subject_max_mm"] = {f"{cap:g}": (joint_and_subject(joint_cap_m=cap * 1e-3)
                                                        if bx * 1e3 < cap - GOAL_CAP_MARGIN_MM else None)
                                           for cap in trade_off_joint_caps_mm}
    # the same with the platform's planning speed limit (the loop never commands a wheel beyond
    # LIMITS.drive_speed_mps): the octagon |vx|, |vy| <= v, |vx +- vy| <= sqrt(2) v contains the speed circle,
    # so these are lower bounds for a platform that keeps to its speed limit
    v_lim = LIMITS.platform_speed_mps
    # (exact shortcut: where the free optimum already keeps to the limit it is also the limited LP's optimum)
    out["subject_error_speed_limited_max_mm"] = out["subject_error_max_mm"] if sub_slow else subject(v_lim)[0]
    out["joint_error_x_speed_limited_max_mm"] = (bx if bx_slow else joint_x(v_lim)[0]) * 1e3

    # --- joint, image z: vertical axis ------------------------------------------------------------------
    lz = plant.channels["lz"]
    m_z = float(M[6, 6])
    Az, Bz = _zoh(m_z, lz.damping_n_s_per_m, h)
    lp = _LP(solver)
    z = lp.var(N + 1, geo.axis_lo[3], geo.axis_hi[3])
    vz = lp.var(N + 1)
    Fz = lp.var(N, lz.force_per_volt_n * lz.saturation_v[0], lz.force_per_volt_n * lz.saturation_v[1])
    _dyn(lp, z, vz, Fz, Az, Bz)
    lp.add_eq(np.array([z[0]]), [1.0], [st0[6]])
    lp.add_eq(np.array([vz[0]]), [1.0], [v0[6]])
    t = lp.var(1, 0.0)
    cols = np.stack([z, np.full(N + 1, t[0])], axis=1)
    lp.add_ub(cols, np.stack([-np.ones(N + 1), -np.ones(N + 1)], axis=1), -j[:, 2])
    lp.add_ub(cols, np.stack([np.ones(N + 1), -np.ones(N + 1)], axis=1), j[:, 2])
    bz = float(lp.solve(t)[t[0]])
    out["joint_error_x_max_mm"] = bx * 1e3
    out["joint_error_z_max_mm"] = bz * 1e3
    out["joint_error_max_mm"] = max(bx, bz) * 1e3
    # both goals at once: the vertical channel is separate, so the joint goal needs it too (the image error
    # is the norm of x and z, so this is still a necessary condition)
    s_at_j = out["subject_error_at_joint_goal_max_mm"]
    out["goals_jointly_feasible"] = bool(s_at_j is not None and s_at_j <= sg and bz * 1e3 <= jg)
    # the heading: within the platform's yaw-rate and yaw-acceleration limits (heading_plan, stage 1)
    out["heading_error_max_deg"] = math.degrees(heading_plan(mot.t, mot.torso[:, 2], solver=solver, plan=False)[1])
    return out
