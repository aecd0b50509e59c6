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

import numpy as np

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

    def pair_reference(self, ref, ref_v, ref_a):
        """One reference per pair (the detector side's: the image is taken there), clipped to the pair's
        travel; where clipped, velocity and acceleration moving further out are zeroed. Returns (r, r', r'')
        (2,) each: [horizontal, vertical]."""
        r = np.array([ref[1], ref[3]], dtype=float)
        rv = np.array([ref_v[1], ref_v[3]], dtype=float)
        ra = np.array([ref_a[1], ref_a[3]], dtype=float)
        out_lo, out_hi = r <= self.lo, r >= self.hi
        r = np.minimum(np.maximum(r, self.lo), self.hi)
        stop = (out_lo & (rv < 0.0)) | (out_hi & (rv > 0.0))
        rv[stop] = 0.0
        ra[out_lo | out_hi] = 0.0
        return r, rv, ra

    def voltages(self, ref, ref_v, ref_a, a_platform, x, v, feedforward: bool = True, bias=None) -> np.ndarray:
        """Axis voltages (4,) V by eq 1 for the axis references ``ref``/``ref_v``/``ref_a`` (4, m, m/s, m/s^2;
        the detector side's are used for both), the platform acceleration ``a_platform`` (3, base frame) and
        the encoders ``x``/``v`` (4); ``bias`` (4, N): the axes' Coriolis/centrifugal forces to compensate (e.g.
        the plant's last ``bias[3:]``; the carriages are flung outwards when the platform yaws).
        ``feedforward=False`` (the seed's PD baseline) drops the reference acceleration and damping
        feed-forward but keeps the decoupling, the bias compensation and the alignment law."""
        r, rv, ra = self.pair_reference(ref, ref_v, ref_a)
        xs, xd_ = x[[0, 2]], x[[1, 3]]
        vs, vd_ = v[[0, 2]], v[[1, 3]]
        xm, vm = 0.5 * (xs + xd_), 0.5 * (vs + vd_)
        a_m = self.kp_a * (r - xm) + self.kd_a * (rv - vm)
        if feedforward:
            a_m = a_m + ra
        # travel barrier: never move towards an end of the pair's travel faster than the pair can stop there
        # with WALL_DECEL_MPS2 (v_max = sqrt(2 a d)); the error is driven to that speed at WALL_GAIN_PER_S
        v_hi = np.sqrt(2.0 * WALL_DECEL_MPS2 * np.maximum(self.hi - xm, 0.0))
        v_lo = -np.sqrt(2.0 * WALL_DECEL_MPS2 * np.maximum(xm - self.lo, 0.0))
        a_m = np.minimum(a_m, WALL_GAIN_PER_S * (v_hi - vm))
        a_m = np.maximum(a_m, WALL_GAIN_PER_S * (v_lo - vm))
        a_d = -(self.wd * self.wd) * (xs - xd_) - 2.0 * self.wd * (vs - vd_)
        sign = np.array([0.5, -0.5, 0.5, -0.5])
        a_m4 = np.repeat(a_m, 2)
        a_d4 = np.repeat(a_d, 2) * sign
        d = self.m * a_d4 / self.c  # alignment: never scaled
        p = self.couple @ np.asarray(a_platform, dtype=float) / self.c
        if feedforward:
            p = p + self.b * v / self.c
        if bias is not None:
            p = p + np.asarray(bias, dtype=float) / self.c
        q = self.m * a_m4 / self.c
        # saturation in priority order, each level scaled alike on both sides of a pair: alignment d first,
        # then the decoupling / damping / bias part p (mu), then the common-mode tracking q (lambda)
        mu, lam = np.ones(2), np.ones(2)
        for j in range(2):
            for i in (2 * j, 2 * j + 1):
                mu[j] = min(mu[j], _max_scale(d[i], p[i], self.sat_lo[i], self.sat_hi[i]))
        base = d + np.repeat(mu, 2) * p
        for j in range(2):
            for i in (2 * j, 2 * j + 1):
                lam[j] = min(lam[j], _max_scale(base[i], q[i], self.sat_lo[i], self.sat_hi[i]))
        return base + np.repeat(lam, 2) * q


def _max_scale(p: float, q: float, lo: float, hi: float) -> float:
    """Largest ``lam`` in [0, 1] with ``lo <= p + lam q <= hi`` (0 when even ``p`` alone is outside)."""
    if not lo <= p <= hi:
        return 0.0
    if q > 1e-12:
        return min(1.0, (hi - p) / q)
    if q < -1e-12:
        return min(1.0, (lo - p) / q)
    return 1.0
