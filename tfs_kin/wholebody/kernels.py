"""Compiled per-tick kernels of :class:`~tfs_kin.wholebody.WholeBodyTracker` (the 1 kHz hot path).

Why hand-written and compiled: the whole QP has 5 variables and ~40 rows, so every NumPy or Pinocchio call on
it is dominated by its ~1 us of Python call overhead; written as a few dozen such calls, one tick cost ~80 us
(see docs/wholebody.md, "Performance"). Here the same arithmetic runs in three :func:`numba.njit` kernels
(cached on disk) over preallocated arrays:

* :func:`assemble` -- input finiteness and range, closed-form kinematics of the planar + prismatic chain
  (checked against Pinocchio at construction and in the tests to 1e-12), the task rows (same equations as
  :mod:`tfs_kin.wholebody.tasks`), the reduced Hessian and gradient, the axis and platform boxes (same
  equations as :mod:`tfs_kin.wholebody.constraints`), the drift relaxation, the right-hand side of the
  wheel-acceleration rows, and the *unconstrained shortcut*: the minimiser ``z = -H^{-1} g`` (5x5 Cholesky,
  written out because calling LAPACK from numba costs more than the 5x5 arithmetic) is the QP's unique
  solution whenever it satisfies every inequality -- DAQP is only called when it does not;
* :func:`expand` -- clip a solver's z to its box and expand it to the 7 decision variables;
* :func:`finish` -- the axis re-solve when the wheels could not realise the twist, the output velocity
  (platform twist, axis rates, steer/drive rates), the status scalars.

The Python reference of every line is the generic path of the tracker (``WholeBodyTracker._step_reference``,
which calls the task and constraint objects); ``tests/test_wholebody_kernels.py`` checks both give the same
commands to rounding over random rollouts. Without numba (or with ``TFS_KIN_NO_JIT=1``) the tracker uses
that reference path.

Array layouts (indices below are module constants):

* ``W`` (float workspace): H (25, row-major 5x5), g (5), bl (5 + m), bu (5 + m), then the tick state at
  ``s = 40 + 2 m``: u (7, the decision of the last tick = next tick's u_prev), z (5), dx, dz (drift velocities),
  ex, ez (image error before the tick), x, y, cos, sin, yaw (base before the tick), torso (3, the input);
* ``P`` (float constants, :data:`P_*`), then the constant matrices at offsets stored in ``I``;
* ``I`` (int64 constants, :data:`I_*`): model indices and matrix offsets.
"""

from __future__ import annotations

import math

import numpy as np

from ..ik.kernels import HAVE_NUMBA  # noqa: F401 - re-exported: the tracker asks it
from ..ik.kernels import _jit as _jit  # one numba set-up for the package (cache on disk, TFS_KIN_NO_JIT)

# ---- P: float constants ------------------------------------------------------------------------------------
P_DT = 0
P_BEAM_SW, P_BEAM_K, P_BEAM_MAX = 1, 2, 3  # sqrt(weight), min(gain dt, 1) / dt (1/s), max correction (m/s)
P_PLAT_D = 4  # (2,) offset d (m, base frame)
P_PLAT_SW = 6  # (3,) sqrt weights
P_PLAT_GAIN, P_PLAT_HGAIN = 9, 10
P_POST_GAIN = 11
P_POST_SW = 12  # (4,)
P_POST_MID = 16  # (4,)
P_SMOOTH_SW = 20
P_AX_LO, P_AX_HI, P_AX_V, P_AX_A = 21, 25, 29, 33  # (4,) each, order rx, lx, rz, lz
P_PL_SAT, P_PL_DAMP, P_PL_ACC, P_PL_SPEED, P_PL_YAW_ACC, P_PL_YAW_RATE = 37, 38, 39, 40, 41, 42
P_INV_RADIUS = 43
P_SHORTCUT = 44  # 1.0: try the unconstrained minimiser before the solver
P_SIZE = 48

# ---- I: int constants ------------------------------------------------------------------------------------
I_ROOT_Q = 0
I_AXIS_Q = 1  # (4,)
I_U_COLS = 5  # (7,) velocity indices of u
I_M = 12  # number of general rows G t <= h
I_ACC0 = 13  # first wheel-acceleration row
I_NW = 14  # number of wheels
I_OFF_KIN, I_OFF_AC, I_OFF_ANC, I_OFF_HC, I_OFF_G, I_OFF_H0 = 15, 16, 17, 18, 19, 20  # offsets into P
I_N_CONST = 21  # constant task rows (platform, posture, smoothness)
I_STEER = 22  # then steer_q (nw), steer_v (nw), drive_v (nw)

# ---- W: workspace ----------------------------------------------------------------------------------------
W_H, W_G, W_BL = 0, 25, 30
S_U, S_Z, S_DX, S_DZ, S_EX, S_EZ, S_X, S_Y, S_C, S_S, S_YAW = 0, 7, 12, 13, 14, 15, 16, 17, 18, 19, 20
S_TORSO = 21  # (3,) the torso input of the tick
S_SIZE = 24

#: sane magnitude of every input entry (SI: m, rad, m/s, rad/s); NaN, inf and beyond it -> BAD_VALUE
MAX_INPUT_ABS = 1e6

# ---- return codes of assemble ----------------------------------------------------------------------------
BAD_VALUE = -1  # NaN/inf in q or the inputs, or an entry beyond MAX_INPUT_ABS
BAD_ROTATION = -2  # planar (cos, sin) not unit length
RELAXED = 1  # the drift correction was limited by the axis limits
CONFLICT = 2  # hard limits conflict: brake
SOLVED = 4  # the unconstrained minimiser is feasible: z and u are in W

# ---- finish flags ----------------------------------------------------------------------------------------
STEERING_LIMITED = 1
REACHABLE = 2


@_jit
def w_state(m):
    """Offset of the tick state in ``W`` for ``m`` general rows."""
    return W_BL + 2 * (5 + m)


def w_size(m: int) -> int:
    """Length of ``W`` for ``m`` general rows."""
    return W_BL + 2 * (5 + m) + S_SIZE


@_jit
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@_jit
def kinematics(q, P, I, out):
    """Closed-form origins and LOCAL_WORLD_ALIGNED linear Jacobians of the source and detector frames.

    With the base at (x, y, yaw), R = R_z(yaw), the frame's constant offset c_f and axis directions a_fj in
    base_link (read from Pinocchio at construction), and the axis positions q_j (rx, lx, rz, lz):

        p_f = (x, y, 0) + R (c_f + sum_j a_fj q_j),
        J_f = [R e_x, R e_y, e_z x (p_f - (x, y, 0)), R a_f0, R a_f1, R a_f2, R a_f3]   (columns of u).

    ``out`` (2, 4, 7): per frame, row 0 = p_f (first 3 entries), rows 1..3 = J_f.
    """
    r = I[I_ROOT_Q]
    x, y, c, s = q[r], q[r + 1], q[r + 2], q[r + 3]
    o = I[I_OFF_KIN]
    for f in range(2):
        base = o + f * 15
        lx, ly, lz = P[base], P[base + 1], P[base + 2]
        for j in range(4):
            qj = q[I[I_AXIS_Q + j]]
            k = base + 3 + 3 * j
            lx += P[k] * qj
            ly += P[k + 1] * qj
            lz += P[k + 2] * qj
        rx, ry = c * lx - s * ly, s * lx + c * ly
        out[f, 0, 0], out[f, 0, 1], out[f, 0, 2] = x + rx, y + ry, lz
        out[f, 1, 0], out[f, 2, 0], out[f, 3, 0] = c, s, 0.0
        out[f, 1, 1], out[f, 2, 1], out[f, 3, 1] = -s, c, 0.0
        out[f, 1, 2], out[f, 2, 2], out[f, 3, 2] = -ry, rx, 0.0
        for j in range(4):
            k = base + 3 + 3 * j
            out[f, 1, 3 + j] = c * P[k] - s * P[k + 1]
            out[f, 2, 3 + j] = s * P[k] + c * P[k + 1]
            out[f, 3, 3 + j] = P[k + 2]


@_jit
def remainder(x, y):
    """IEEE remainder x - n y (n the integer nearest x / y, ties to even), exact: the algorithm of CPython's
    ``math.remainder``, which numba does not provide (same results bit for bit; tested)."""
    absx, absy = abs(x), abs(y)
    m = np.fmod(absx, absy)
    c = absy - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:
        r = m - 2.0 * np.fmod(0.5 * (absx - m), absy)
    return math.copysign(1.0, x) * r


@_jit
def _relaxed_drift(d_exact, gap, d_lo, d_hi, a, dt):
    """Same as ``WholeBodyTracker._relaxed_drift`` (discrete braking curve, clipped)."""
    if d_lo <= d_exact <= d_hi:
        return d_exact
    adt = a * dt
    d = math.copysign(math.sqrt(adt * adt + 2.0 * a * abs(gap)) - adt, gap)
    return min(max(d, d_lo), d_hi)


@_jit
def _cholesky_solve(H, g, z):
    """z = -H^{-1} g for the 5x5 H (flat, row-major) by Cholesky; False when H is not positive definite."""
    n = 5
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            acc = H[5 * i + j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                if not acc > 1e-300:
                    return False
                L[i, i] = math.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    y = np.empty(n)
    for i in range(n):
        acc = -g[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * z[k]
        z[i] = acc / L[i, i]
    return True


@_jit
def assemble(q, jt, tor, jv, tv, P, I, W):
    """Fill H, g, bl, bu (and, when feasible, the unconstrained solution) for one tick; returns a code.

    ``q`` (nq,) configuration; ``jt`` joint target (x, y, z), ``tor`` torso (x, y, yaw), ``jv`` joint velocity,
    ``tv`` torso velocity (3,) each: world frame, SI. Equations: module docstring and docs/wholebody.md
    ("The QP written out").
    Codes: :data:`BAD_VALUE`, :data:`BAD_ROTATION` (nothing written), else a bit set of :data:`RELAXED`,
    :data:`CONFLICT`, :data:`SOLVED`.
    """
    m = I[I_M]
    st = w_state(m)
    # --- input checks (same test as the reference: every entry finite and within MAX_INPUT_ABS) -----------
    for i in range(3):
        if not (abs(jt[i]) <= MAX_INPUT_ABS and abs(tor[i]) <= MAX_INPUT_ABS):
            return BAD_VALUE
        if not (abs(jv[i]) <= MAX_INPUT_ABS and abs(tv[i]) <= MAX_INPUT_ABS):
            return BAD_VALUE
    for i in range(q.shape[0]):
        if not abs(q[i]) <= MAX_INPUT_ABS:
            return BAD_VALUE
    r = I[I_ROOT_Q]
    c, s = q[r + 2], q[r + 3]
    if abs(c * c + s * s - 1.0) > 1e-6:
        return BAD_ROTATION
    dt = P[P_DT]
    yaw = math.atan2(s, c)
    bx, by = q[r], q[r + 1]
    W[st + S_X], W[st + S_Y], W[st + S_C], W[st + S_S], W[st + S_YAW] = bx, by, c, s, yaw
    W[st + S_TORSO], W[st + S_TORSO + 1], W[st + S_TORSO + 2] = tor[0], tor[1], tor[2]
    qa = np.empty(4)
    for j in range(4):
        qa[j] = q[I[I_AXIS_Q + j]]
    up = W[st + S_U : st + S_U + 7]

    # --- kinematics ---------------------------------------------------------------------------------------
    kin = np.empty((2, 4, 7))
    kinematics(q, P, I, kin)
    tx, ty, tz = jt[0], jt[1], jt[2]

    # --- beam rows (tasks/beam.py) ------------------------------------------------------------------------
    nb = 4
    A = np.zeros((nb, 7))
    b = np.empty(nb + I[I_N_CONST])
    sw = P[P_BEAM_SW]
    k = P[P_BEAM_K]
    mc = P[P_BEAM_MAX]
    ff_x = c * jv[0] + s * jv[1]
    vtz = jv[2]
    for f in range(2):
        px, py, pz = kin[f, 0, 0], kin[f, 0, 1], kin[f, 0, 2]
        for j in range(7):
            A[2 * f, j] = sw * c * kin[f, 1, j] + sw * s * kin[f, 2, j]
            A[2 * f + 1, j] = sw * kin[f, 3, j]
        A[2 * f, 2] += sw * (-s * (px - tx) + c * (py - ty))
        b[2 * f] = sw * (ff_x - _clip(k * (c * (px - tx) + s * (py - ty)), -mc, mc))
        b[2 * f + 1] = sw * (vtz - _clip(k * (pz - tz), -mc, mc))
    # image error of the target w.r.t. the detector before the tick (status)
    W[st + S_EX] = c * (tx - kin[1, 0, 0]) + s * (ty - kin[1, 0, 1])
    W[st + S_EZ] = tz - kin[1, 0, 2]

    # --- platform rows (tasks/platform.py) ----------------------------------------------------------------
    ttx, tty, tyaw = tor[0], tor[1], tor[2]
    vxt, vyt, wt = tv[0], tv[1], tv[2]
    ct, stt = math.cos(tyaw), math.sin(tyaw)
    dxo, dyo = P[P_PLAT_D], P[P_PLAT_D + 1]
    rdx, rdy = ct * dxo - stt * dyo, stt * dxo + ct * dyo
    ex = ttx - rdx - bx
    ey = tty - rdy - by
    gain = P[P_PLAT_GAIN]
    wx = vxt + wt * rdy + gain * ex
    wy = vyt - wt * rdx + gain * ey
    b[nb + 0] = P[P_PLAT_SW] * (c * wx + s * wy)
    b[nb + 1] = P[P_PLAT_SW + 1] * (-s * wx + c * wy)
    b[nb + 2] = P[P_PLAT_SW + 2] * (wt + P[P_PLAT_HGAIN] * remainder(tyaw - yaw, 2.0 * math.pi))
    # --- posture rows (tasks/posture.py) and smoothness rows (tasks/smoothness.py) ------------------------
    kp = P[P_POST_GAIN]
    for i in range(4):
        b[nb + 3 + i] = -kp * P[P_POST_SW + i] * (qa[i] - P[P_POST_MID + i])
    ssw = P[P_SMOOTH_SW]
    for i in range(7):
        b[nb + 7 + i] = ssw * up[i]

    # --- boxes (constraints/axis_limits.py, constraints/platform_limits.py) --------------------------------
    alo = np.empty(4)
    ahi = np.empty(4)
    for j in range(4):
        a = P[P_AX_A + j]
        adt = a * dt
        adt2 = adt * adt
        room_hi = P[P_AX_HI + j] - qa[j]
        room_lo = qa[j] - P[P_AX_LO + j]
        b_hi = math.sqrt(adt2 + 2.0 * a * room_hi) - adt if room_hi > 0.0 else 0.0
        b_lo = adt - math.sqrt(adt2 + 2.0 * a * room_lo) if room_lo > 0.0 else 0.0
        p = up[3 + j]
        vmax = P[P_AX_V + j]
        ahi[j] = min(min(vmax, p + adt), b_hi)
        alo[j] = max(max(-vmax, p - adt), b_lo)
    plo = np.empty(3)
    phi = np.empty(3)
    sat, damp, pacc, vmax_p = P[P_PL_SAT], P[P_PL_DAMP], P[P_PL_ACC], P[P_PL_SPEED]
    for j in range(2):
        p = _clip(up[j], -vmax_p, vmax_p)
        phi[j] = min(p + dt * min(pacc, sat - damp * p), vmax_p)
        plo[j] = max(p + dt * max(-pacc, -sat - damp * p), -vmax_p)
    wmax = P[P_PL_YAW_RATE]
    p = _clip(up[2], -wmax, wmax)
    step = P[P_PL_YAW_ACC] * dt
    phi[2] = min(p + step, wmax)
    plo[2] = max(p - step, -wmax)

    dx = (qa[1] - qa[0]) / dt
    dz = (qa[3] - qa[2]) / dt
    code = 0
    for j in range(4):
        if alo[j] > ahi[j]:
            code = CONFLICT
    for j in range(3):
        if plo[j] > phi[j]:
            code = CONFLICT
    W[st + S_DX], W[st + S_DZ] = dx, dz
    if code == CONFLICT:
        return code
    zl_h = max(alo[0] - 0.5 * dx, alo[1] + 0.5 * dx)
    zh_h = min(ahi[0] - 0.5 * dx, ahi[1] + 0.5 * dx)
    zl_v = max(alo[2] - 0.5 * dz, alo[3] + 0.5 * dz)
    zh_v = min(ahi[2] - 0.5 * dz, ahi[3] + 0.5 * dz)
    if zl_h > zh_h or zl_v > zh_v:
        dx = _relaxed_drift(dx, qa[1] - qa[0], alo[0] - ahi[1], ahi[0] - alo[1], P[P_AX_A] + P[P_AX_A + 1], dt)
        dz = _relaxed_drift(dz, qa[3] - qa[2], alo[2] - ahi[3], ahi[2] - alo[3], P[P_AX_A + 2] + P[P_AX_A + 3], dt)
        zl_h = max(alo[0] - 0.5 * dx, alo[1] + 0.5 * dx)
        zh_h = min(ahi[0] - 0.5 * dx, ahi[1] + 0.5 * dx)
        zl_v = max(alo[2] - 0.5 * dz, alo[3] + 0.5 * dz)
        zh_v = min(ahi[2] - 0.5 * dz, ahi[3] + 0.5 * dz)
        code = RELAXED
        W[st + S_DX], W[st + S_DZ] = dx, dz
    bl = W[W_BL : W_BL + 5 + m]
    bu = W[W_BL + 5 + m : W_BL + 10 + 2 * m]
    bl[0], bl[1], bl[2], bl[3], bl[4] = plo[0], plo[1], plo[2], zl_h, zl_v
    bu[0], bu[1], bu[2], bu[3], bu[4] = phi[0], phi[1], phi[2], zh_h, zh_v
    # wheel-acceleration rows: h_acc = h0_acc + G_acc p (p: the unclipped previous twist)
    og, oh = I[I_OFF_G], I[I_OFF_H0]
    for i in range(I[I_ACC0], m):
        bu[5 + i] = P[oh + i] + (P[og + 3 * i] * up[0] + P[og + 3 * i + 1] * up[1]) + P[og + 3 * i + 2] * up[2]

    # --- cost: H = Hc + sum_beam (A_r(-N))^T (A_r(-N)),  g = sum_r (A_r(-N))^T (b_r - A_r u0) ---------------
    H = W[W_H : W_H + 25]
    g = W[W_G : W_G + 5]
    ohc = I[I_OFF_HC]
    for i in range(25):
        H[i] = P[ohc + i]
    for i in range(5):
        g[i] = 0.0
    u0 = np.zeros(7)
    u0[3], u0[4], u0[5], u0[6] = 0.5 * dx, -0.5 * dx, 0.5 * dz, -0.5 * dz
    an = np.empty(5)
    for rrow in range(nb):
        an[0], an[1], an[2] = -A[rrow, 0], -A[rrow, 1], -A[rrow, 2]
        an[3], an[4] = -(A[rrow, 3] + A[rrow, 4]), -(A[rrow, 5] + A[rrow, 6])
        res = b[rrow]
        for j in range(3, 7):
            res -= A[rrow, j] * u0[j]
        for i in range(5):
            g[i] += an[i] * res
            for j in range(5):
                H[5 * i + j] += an[i] * an[j]
    oac, oan = I[I_OFF_AC], I[I_OFF_ANC]
    for rrow in range(I[I_N_CONST]):
        res = b[nb + rrow]
        for j in range(3, 7):
            res -= P[oac + 7 * rrow + j] * u0[j]
        for i in range(5):
            g[i] += P[oan + 5 * rrow + i] * res

    # --- unconstrained shortcut --------------------------------------------------------------------------
    if P[P_SHORTCUT] != 0.0:
        z = W[st + S_Z : st + S_Z + 5]
        if _cholesky_solve(H, g, z):
            feasible = True
            for i in range(5):
                if not (bl[i] <= z[i] <= bu[i]):
                    feasible = False
            if feasible:
                for i in range(m):
                    if not (P[og + 3 * i] * z[0] + P[og + 3 * i + 1] * z[1] + P[og + 3 * i + 2] * z[2] <= bu[5 + i]):
                        feasible = False
                        break
            if feasible:
                _expand(z, W, st, bl, bu)
                code |= SOLVED
    return code


@_jit
def _expand(z, W, st, bl, bu):
    """Clip z (5,) to its box (drops solver tolerance) and write u = N z + u0 (7,) into W."""
    for i in range(5):
        z[i] = min(max(z[i], bl[i]), bu[i])
    dx, dz = W[st + S_DX], W[st + S_DZ]
    u = W[st + S_U : st + S_U + 7]
    u[0], u[1], u[2] = z[0], z[1], z[2]
    u[3], u[4] = z[3] + 0.5 * dx, z[3] - 0.5 * dx
    u[5], u[6] = z[4] + 0.5 * dz, z[4] - 0.5 * dz
    for i in range(5):
        W[st + S_Z + i] = z[i]


@_jit
def expand(z, W, m):
    """:func:`_expand` for a solver's z; False (nothing written) when z is not finite."""
    for i in range(5):
        if not math.isfinite(z[i]):
            return False
    st = w_state(m)
    _expand(z.copy(), W, st, W[W_BL : W_BL + 5 + m], W[W_BL + 5 + m : W_BL + 10 + 2 * m])
    return True


@_jit
def axes_box_qp(h00, h01, h11, g0, g1, lo0, lo1, hi0, hi1):
    """Minimiser of 1/2 x^T [[h00, h01], [h01, h11]] x + (g0, g1) x on the box [lo, hi] (exact: the interior
    minimiser, else the best of the four edge minimisers -- a convex QP on a rectangle attains its minimum in
    one of these)."""
    det = h00 * h11 - h01 * h01
    x0 = (-h11 * g0 + h01 * g1) / det
    x1 = (h01 * g0 - h00 * g1) / det
    if lo0 <= x0 <= hi0 and lo1 <= x1 <= hi1:
        return x0, x1
    b0, b1, cost = 0.0, 0.0, math.inf
    for e in range(2):
        f0 = lo0 if e == 0 else hi0
        y1 = min(max(-(g1 + h01 * f0) / h11, lo1), hi1)
        cval = 0.5 * (h00 * f0 * f0 + 2.0 * h01 * f0 * y1 + h11 * y1 * y1) + g0 * f0 + g1 * y1
        if cval < cost:
            b0, b1, cost = f0, y1, cval
    for e in range(2):
        f1 = lo1 if e == 0 else hi1
        y0 = min(max(-(g0 + h01 * f1) / h00, lo0), hi0)
        cval = 0.5 * (h00 * y0 * y0 + 2.0 * h01 * y0 * f1 + h11 * f1 * f1) + g0 * y0 + g1 * f1
        if cval < cost:
            b0, b1, cost = y0, f1, cval
    return b0, b1


@_jit
def finish(q, W, P, I, achieved, angles, speeds, has_wheels, resolve, v):
    """After the wheels: the axis re-solve, the output velocity ``v`` (nv,) and the status flags.

    ``achieved`` (3,): the twist the wheels realise (ignored without wheels); ``angles``/``speeds`` (n,): their
    commands; ``resolve``: the QP was solved this tick (False when braking), so the axes can be re-solved with
    the platform twist fixed to the achieved one. Returns a bit set of :data:`STEERING_LIMITED`,
    :data:`REACHABLE`.
    """
    m = I[I_M]
    st = w_state(m)
    u = W[st + S_U : st + S_U + 7]
    flags = 0
    if has_wheels:
        ax, ay, aw = achieved[0], achieved[1], achieved[2]
        if max(abs(ax - u[0]), max(abs(ay - u[1]), abs(aw - u[2]))) > 1e-9:
            flags |= STEERING_LIMITED
            if resolve:
                H = W[W_H : W_H + 25]
                g = W[W_G : W_G + 5]
                g0 = g[3] + H[15] * ax + H[16] * ay + H[17] * aw
                g1 = g[4] + H[20] * ax + H[21] * ay + H[22] * aw
                lo = W[W_BL : W_BL + 5]
                hi = W[W_BL + 5 + m : W_BL + 10 + m]
                vh, vv = axes_box_qp(H[18], H[19], H[24], g0, g1, lo[3], lo[4], hi[3], hi[4])
                dx, dz = W[st + S_DX], W[st + S_DZ]
                u[3], u[4], u[5], u[6] = vh + 0.5 * dx, vh - 0.5 * dx, vv + 0.5 * dz, vv - 0.5 * dz
            u[0], u[1], u[2] = ax, ay, aw
    for j in range(7):
        v[I[I_U_COLS + j]] = u[j]
    if has_wheels:
        nw = I[I_NW]
        inv_dt, inv_r = 1.0 / P[P_DT], P[P_INV_RADIUS]
        for kk in range(nw):
            iq = I[I_STEER + kk]
            diff = angles[kk] - math.atan2(q[iq + 1], q[iq])
            v[I[I_STEER + nw + kk]] = remainder(diff, 2.0 * math.pi) * inv_dt
            v[I[I_STEER + 2 * nw + kk]] = speeds[kk] * inv_r
    ex, ez = W[st + S_EX], W[st + S_EZ]
    q1, q3 = q[I[I_AXIS_Q + 1]], q[I[I_AXIS_Q + 3]]
    if P[P_AX_LO + 1] <= ex + q1 <= P[P_AX_HI + 1] and P[P_AX_LO + 3] <= ez + q3 <= P[P_AX_HI + 3]:
        flags |= REACHABLE
    return flags
