"""Axis servo of the follow loop: source and detector of each pair commanded by ONE law (alignment invariant).

The source side (rx, rz) and the detector side (lx, lz) of each axis pair must stay aligned on every tick (the
beam must hit the detector; the safety supervisor's encoder watchdog trips at 5 mm). Independent loops per side
diverge: the carriages sit at opposite sides of the platform (y < 0 / y > 0), so the platform's yaw
acceleration, the lateral tyre impulses of a steering change and end-stop impacts push them in opposite
directions, and one side saturating or reaching its stop before the other opens the gap. This servo therefore
writes each pair in common and differential modes (seed 8.3: master-slave alignment, here symmetric)::

    x_m = (x_src + x_det) / 2,   x_d = x_src - x_det
    a_m = a_ref + k_p (r - x_m) + k_d (r' - x_m')                (common mode: the seed's PD gains, eqs 27/38)
    a_d = -w_d^2 x_d - 2 w_d x_d'                                (differential mode: critically damped, w_d)
    a_src = a_m + a_d / 2,   a_det = a_m - a_d / 2
    F_i = m_i a_i + M_i,p a_p + b_i v_i + h_i     ->    u_i = F_i / C_i                               (1)

``M_i,p`` is axis i's row of the mass matrix against the platform twist (base frame): the decoupling of the
platform's acceleration (eq 41) including its yaw, which acts with opposite signs on the two sides; ``h_i``
the axis' Coriolis/centrifugal force (the plant's bias of the last tick). Saturation
is *decoupled* and prioritised: the voltages are ``u_i = d_i + mu p_i + lambda q_i`` with ``d_i`` the
alignment part (never scaled), ``p_i`` the decoupling, damping and bias part and ``q_i`` the common-mode
acceleration part; ``mu`` then ``lambda`` in [0, 1] are the largest scales that keep both sides of the pair
inside their amplifier ranges, the SAME for both, so saturation slows the pair down together and never cuts
the alignment. End stops: the pair has one reference, clipped to the intersection of both sides'
travel inside the supervisor's soft limits, so both sides stop at the same place, and a barrier limits the
pair's speed towards an end to what it can stop from (``sqrt(2 a d)``), so the servo does not overshoot into
the soft limits (an interlock: the supervisor stops the run there).
"""

from __future__ import annotations

import math

import numpy as np

from ..plant.kernels import jit

#: natural frequency of the differential (alignment) mode, rad/s (w_d dt = 0.2 at 1 kHz: stable). Assumption,
#: measured: a 0.6 mm gap already asks for the full 10 V of a horizontal axis, which keeps the gap of the
#: synthetic gait, step-up and curvilinear walk below 0.5 mm (80 rad/s: 1.3 mm on the gait)
ALIGN_WN_RPS = 200.0
#: deceleration the travel barrier plans with (m/s^2): below the axes' 23 m/s^2 at full voltage, leaving room
#: for the platform coupling and the alignment law (assumption, measured: 5 m/s^2 also kept the soft limits
#: but made the axes lag the preview plan by 80 mm in the gait's swing; 15 keeps both)
WALL_DECEL_MPS2 = 15.0
#: gain of the barrier's speed loop (1/s)
WALL_GAIN_PER_S = 60.0


class AxisPairServo:
    """Voltages of the four axes ``[rx, lx, rz, lz]`` from one law per pair (module doc, eq 1).

    ``mass_kg`` (4,): each axis' diagonal mass (with armature); ``couple`` (4, 3): the axes' rows of the mass
    matrix against the platform twist [vx, vy, wz] (base frame); ``c_n_per_v``/``b_n_s_per_m`` (4,): motor
    constant and viscous damping; ``sat_lo``/``sat_hi`` (4,): amplifier ranges (V); ``lo``/``hi`` (4,): travel
    allowed to the reference (m); ``kp``/``kd`` (4,): the seed's PD voltage gains (V/m, V s/m), converted to
    common-mode acceleration gains with each pair's detector channel.
    """

    def __init__(self, mass_kg, couple, c_n_per_v, b_n_s_per_m, sat_lo, sat_hi, lo, hi, kp, kd,
                 align_wn_rps: float = ALIGN_WN_RPS):
        self.m = np.asarray(mass_kg, dtype=float)
        self.couple = np.asarray(couple, dtype=float)
        self.c = np.asarray(c_n_per_v, dtype=float)
        self.b = np.asarray(b_n_s_per_m, dtype=float)
        self.sat_lo = np.asarray(sat_lo, dtype=float)
        self.sat_hi = np.asarray(sat_hi, dtype=float)
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        # one travel per pair: the intersection of both sides'
        self.lo = np.array([max(lo[0], lo[1]), max(lo[2], lo[3])])
        self.hi = np.array([min(hi[0], hi[1]), min(hi[2], hi[3])])
        kp, kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
        det = np.array([1, 3])
        self.kp_a = kp[det] * self.c[det] / self.m[det]  # V/m -> (m/s^2)/m
        self.kd_a = kd[det] * self.c[det] / self.m[det]
        self.wd = float(align_wn_rps)

    def params(self) -> np.ndarray:
        """The servo as one parameter table (9, 4) for the compiled law :func:`axis_voltages`: rows m, c, b,
        sat_lo, sat_hi, then [lo_h, lo_v, hi_h, hi_v], [kp_h, kp_v, kd_h, kd_v], [w_d, wall decel, wall gain, 0]."""
        t = np.zeros((9, 4))
        t[0], t[1], t[2], t[3], t[4] = self.m, self.c, self.b, self.sat_lo, self.sat_hi
        t[5] = (*self.lo, *self.hi)
        t[6] = (*self.kp_a, *self.kd_a)
        t[7, :3] = self.wd, WALL_DECEL_MPS2, WALL_GAIN_PER_S
        return t

    def pair_reference(self, ref, ref_v, ref_a):
        """One reference per pair (the detector side's: the image is taken there), clipped to the pair's
        travel; where clipped, velocity and acceleration moving further out are zeroed. Returns (r, r', r'')
        (2,) each: [horizontal, vertical]."""
        r = np.array([ref[1], ref[3]], dtype=float)
        rv = np.array([ref_v[1], ref_v[3]], dtype=float)
        ra = np.array([ref_a[1], ref_a[3]], dtype=float)
        _pair_reference(r, rv, ra, self.params())
        return r, rv, ra

    def voltages(self, ref, ref_v, ref_a, a_platform, x, v, feedforward: bool = True, bias=None) -> np.ndarray:
        """Axis voltages (4,) V by eq 1 for the axis references ``ref``/``ref_v``/``ref_a`` (4, m, m/s, m/s^2;
        the detector side's are used for both), the platform acceleration ``a_platform`` (3, base frame) and
        the encoders ``x``/``v`` (4); ``bias`` (4, N): the axes' Coriolis/centrifugal forces to compensate (e.g.
        the plant's last ``bias[3:]``; the carriages are flung outwards when the platform yaws).
        ``feedforward=False`` (the seed's PD baseline) drops the reference acceleration and damping
        feed-forward but keeps the decoupling, the bias compensation and the alignment law."""
        f = lambda a, n: np.ascontiguousarray(a, dtype=float).reshape(n)  # noqa: E731
        b = np.zeros(4) if bias is None else f(bias, 4)
        return axis_voltages(f(ref, 4), f(ref_v, 4), f(ref_a, 4), f(a_platform, 3), f(x, 4), f(v, 4),
                             bool(feedforward), bias is not None, b, self.couple, self.params())


@jit
def _max_scale(p, q, lo, hi):
    """Largest ``lam`` in [0, 1] with ``lo <= p + lam q <= hi`` (0 when even ``p`` alone is outside)."""
    if not lo <= p <= hi:
        return 0.0
    if q > 1e-12:
        return min(1.0, (hi - p) / q)
    if q < -1e-12:
        return min(1.0, (lo - p) / q)
    return 1.0


@jit
def _pair_reference(r, rv, ra, par):
    """In place: the pair references (2,) clipped to the pair's travel (see :meth:`AxisPairServo.pair_reference`)."""
    for j in range(2):
        lo, hi = par[5, j], par[5, 2 + j]
        out_lo, out_hi = r[j] <= lo, r[j] >= hi
        r[j] = min(max(r[j], lo), hi)
        if (out_lo and rv[j] < 0.0) or (out_hi and rv[j] > 0.0):
            rv[j] = 0.0
        if out_lo or out_hi:
            ra[j] = 0.0


@jit
def axis_voltages(ref, ref_v, ref_a, a_platform, x, v, feedforward, use_bias, bias, couple, par):
    """Eq 1 of the module doc, compiled (the follow loop calls it every tick): voltages (4,) of [rx, lx, rz, lz]
    for the references (4,; the detector side's used for both), the platform acceleration (3, base frame), the
    encoders ``x``/``v`` (4,), the axes' bias forces (4, N, used when ``use_bias``), ``couple`` (4, 3) and the
    parameter table ``par`` of :meth:`AxisPairServo.params`."""
    r = np.array([ref[1], ref[3]])
    rv = np.array([ref_v[1], ref_v[3]])
    ra = np.array([ref_a[1], ref_a[3]])
    _pair_reference(r, rv, ra, par)
    wd, wall_a, wall_k = par[7, 0], par[7, 1], par[7, 2]
    out = np.empty(4)
    for j in range(2):
        s, d = 2 * j, 2 * j + 1  # source and detector side of the pair
        xm, vm = 0.5 * (x[s] + x[d]), 0.5 * (v[s] + v[d])
        a_m = par[6, j] * (r[j] - xm) + par[6, 2 + j] * (rv[j] - vm)
        if feedforward:
            a_m = a_m + ra[j]
        # travel barrier: never move towards an end faster than the pair can stop there (v_max = sqrt(2 a d))
        v_hi = math.sqrt(2.0 * wall_a * max(par[5, 2 + j] - xm, 0.0))
        v_lo = -math.sqrt(2.0 * wall_a * max(xm - par[5, j], 0.0))
        a_m = min(a_m, wall_k * (v_hi - vm))
        a_m = max(a_m, wall_k * (v_lo - vm))
        a_d = -(wd * wd) * (x[s] - x[d]) - 2.0 * wd * (v[s] - v[d])
        dd = np.empty(2)
        pp = np.empty(2)
        qq = np.empty(2)
        for side in range(2):
            i = s + side
            sign = 0.5 if side == 0 else -0.5
            dd[side] = par[0, i] * (a_d * sign) / par[1, i]  # alignment: never scaled
            acc = couple[i, 0] * a_platform[0] + couple[i, 1] * a_platform[1] + couple[i, 2] * a_platform[2]
            pp[side] = acc / par[1, i]
            if feedforward:
                pp[side] = pp[side] + par[2, i] * v[i] / par[1, i]
            if use_bias:
                pp[side] = pp[side] + bias[i] / par[1, i]
            qq[side] = par[0, i] * a_m / par[1, i]
        # saturation in priority order, each level scaled alike on both sides: alignment d first, then the
        # decoupling / damping / bias part p (mu), then the common-mode tracking q (lambda)
        mu = 1.0
        for side in range(2):
            mu = min(mu, _max_scale(dd[side], pp[side], par[3, s + side], par[4, s + side]))
        lam = 1.0
        for side in range(2):
            lam = min(lam, _max_scale(dd[side] + mu * pp[side], qq[side], par[3, s + side], par[4, s + side]))
        for side in range(2):
            out[s + side] = dd[side] + mu * pp[side] + lam * qq[side]
    return out
