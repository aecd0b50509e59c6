"""Compiled inner loop of :class:`tfs_kin.ik.PoseTracker` (pose error and one limited joint step).

Why hand-written and compiled: one IK iteration has a budget of 25 us, and on small (5..6 x 7..9) matrices
every NumPy call costs ~1 us of Python overhead, so the same arithmetic written with NumPy calls takes ~50 us.
The small functions below are plain NumPy/Python code; when :mod:`numba` is installed they are compiled
(cached on disk), otherwise (or with the environment variable ``TFS_KIN_NO_JIT=1``) they run as they are
(same results, slower). The small SVD is a compiled one-sided Jacobi loop (:func:`jacobi_svd`): compiling
NumPy's LAPACK SVD binding inside numba instead takes ~10 s more.
Pinocchio still does all kinematics (forward kinematics, frame Jacobians); these functions only do the linear
algebra of eqs 115-134 on its outputs.
"""

from __future__ import annotations

import math
import os

import numpy as np

try:  # pragma: no cover - depends on the environment
    if os.environ.get("TFS_KIN_NO_JIT"):
        raise ImportError("TFS_KIN_NO_JIT is set")
    import numba

    def _jit(fn):
        return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def _jit(fn):
        return fn


__all__ = [
    "HAVE_NUMBA",
    "gains_step",
    "jacobi_svd",
    "limited_step",
    "log3",
    "outside_box",
    "pose_error6",
    "pose_error_into",
    "project_rows",
    "saturate",
    "step_into",
    "svd_step",
    "task_rows",
]


@_jit
def log3(R):
    """Rotation vector theta k of rotation matrix R (inverse Rodrigues; eq 96 with care near 0 and pi)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = 0.5 * (tr - 1.0)
    c = min(1.0, max(-1.0, c))
    th = math.acos(c)
    w = np.empty(3)
    w[0] = R[2, 1] - R[1, 2]
    w[1] = R[0, 2] - R[2, 0]
    w[2] = R[1, 0] - R[0, 1]
    if th < 1e-5:
        return 0.5 * (1.0 + th * th / 6.0) * w  # w = 2 sin(th) k ~ 2 th k
    if th < math.pi - 1e-3:
        return (th / (2.0 * math.sin(th))) * w
    # near pi: R = c I + (1 - c) k k^T + s [k]x, so k_i^2 = (R_ii - c) / (1 - c); pick the largest component
    k = np.empty(3)
    i = 0
    for j in range(1, 3):
        if R[j, j] > R[i, i]:
            i = j
    ki = math.sqrt(max(0.0, (R[i, i] - c) / (1.0 - c)))
    for j in range(3):
        if j == i:
            k[j] = ki
        else:
            k[j] = 0.5 * (R[i, j] + R[j, i]) / ((1.0 - c) * ki)
    if k[0] * w[0] + k[1] * w[1] + k[2] * w[2] < 0.0:
        k = -k
    n = math.sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2])
    return (th / n) * k


@_jit
def pose_error_into(Rc, tc, Rt, pt, axis, rho, e):
    """Write the error e = [e_p; e_r] (world, eqs 118-125) into ``e`` (6,); return (|e_p|, theta, merit) with
    merit = |e_p|^2 + (rho theta)^2. (Output buffer rather than a returned array: boxing a returned array
    costs a few us per call.)

    axis < 0: e_r = R_c log3(R_c^T R_t); axis = k in 0..2: e_r = theta n taking R_c[:, k] onto R_t[:, k]
    (antiparallel: pi about R_c's next column).
    """
    for i in range(3):
        e[i] = pt[i] - tc[i]
    if axis < 0:
        r = log3(Rc.T @ Rt)
        for i in range(3):
            e[3 + i] = Rc[i, 0] * r[0] + Rc[i, 1] * r[1] + Rc[i, 2] * r[2]
    else:
        a0, a1, a2 = Rc[0, axis], Rc[1, axis], Rc[2, axis]
        b0, b1, b2 = Rt[0, axis], Rt[1, axis], Rt[2, axis]
        cx = a1 * b2 - a2 * b1
        cy = a2 * b0 - a0 * b2
        cz = a0 * b1 - a1 * b0
        sn = math.sqrt(cx * cx + cy * cy + cz * cz)
        cs = a0 * b0 + a1 * b1 + a2 * b2
        if sn > 1e-12:
            f = math.atan2(sn, cs) / sn
            e[3], e[4], e[5] = cx * f, cy * f, cz * f
        elif cs > 0.0:
            e[3], e[4], e[5] = 0.0, 0.0, 0.0
        else:
            nxt = (axis + 1) % 3
            e[3], e[4], e[5] = math.pi * Rc[0, nxt], math.pi * Rc[1, nxt], math.pi * Rc[2, nxt]
    pos = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    ang = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    return pos, ang, pos * pos + rho * rho * ang * ang


def pose_error6(Rc, tc, Rt, pt, axis, rho):
    """(e, |e_p|, theta, merit): :func:`pose_error_into` returning a new error array."""
    e = np.empty(6)
    pos, ang, merit = pose_error_into(
        np.asfortranarray(Rc, dtype=float),
        np.asarray(tc, dtype=float),
        np.asfortranarray(Rt, dtype=float),
        np.asarray(pt, dtype=float),
        axis,
        rho,
        e,
    )
    return e, pos, ang, merit


@_jit
def task_rows(J6, e6, Rc, axis, scale):
    """Task Jacobian and scaled twist: [J_v; J_w], scale [e_p; e_r] (axis < 0), or with a free axis k the two
    rotation rows projected on the columns of R_c perpendicular to it (5-DOF)."""
    nv = J6.shape[1]
    if axis < 0:
        return J6.copy(), scale * e6
    J = np.empty((5, nv))
    dz = np.empty(5)
    for i in range(3):
        dz[i] = scale * e6[i]
        for j in range(nv):
            J[i, j] = J6[i, j]
    row = 3
    for c in range(3):
        if c == axis:
            continue
        dz[row] = scale * (Rc[0, c] * e6[3] + Rc[1, c] * e6[4] + Rc[2, c] * e6[5])
        for j in range(nv):
            J[row, j] = Rc[0, c] * J6[3, j] + Rc[1, c] * J6[4, j] + Rc[2, c] * J6[5, j]
        row += 1
    return J, dz


@_jit
def gains_step(U, S, Vt, dz, b, use_b, cond_max, damping_max, damping_sigma):
    """dq = V diag(g) U^T dz and dq_ns = (I - V_r V_r^T) b from a thin SVD, with the seed's truncation
    (g_i = 0 when sigma_1/sigma_i > cond_max, eqs 133-134) and optional damping g_i = sigma_i/(sigma_i^2 +
    lambda^2), lambda^2 = lambda_max^2 (1 - (sigma_min/eps)^2) for sigma_min < eps. Returns (dq, dq_ns,
    dropped, sigma_1/sigma_min)."""
    n = Vt.shape[1]
    m = S.shape[0]
    dq = np.zeros(n)
    dq_ns = np.zeros(n)
    if m == 0 or not S[0] > 0.0:
        if use_b:
            dq_ns[:] = b
        return dq, dq_ns, m, np.inf
    r = 0
    for i in range(m):  # sorted descending: keep while sigma_1 / sigma_i <= cond_max
        if S[i] * cond_max < S[0]:
            break
        r += 1
    lam2 = 0.0
    if damping_max > 0.0 and S[r - 1] < damping_sigma:
        x = S[r - 1] / damping_sigma
        lam2 = damping_max * damping_max * (1.0 - x * x)
    for i in range(r):
        u = 0.0
        for k in range(U.shape[0]):
            u += U[k, i] * dz[k]
        g = S[i] / (S[i] * S[i] + lam2)
        for j in range(n):
            dq[j] += g * u * Vt[i, j]
    if use_b:
        dq_ns[:] = b
        for i in range(r):
            p = 0.0
            for j in range(n):
                p += Vt[i, j] * b[j]
            for j in range(n):
                dq_ns[j] -= p * Vt[i, j]
    ratio = S[0] / S[m - 1] if S[m - 1] > 0.0 else np.inf
    return dq, dq_ns, m - r, ratio


@_jit
def outside_box(dq, dq_ns, lo, hi):
    """True when dq + dq_ns leaves [lo, hi] anywhere (1e-12 slack)."""
    for j in range(dq.shape[0]):
        f = dq[j] + dq_ns[j]
        if f < lo[j] - 1e-12 or f > hi[j] + 1e-12:
            return True
    return False


@_jit
def jacobi_svd(J):
    """Thin SVD J = U diag(s) V^T (m <= n) by one-sided Jacobi (Hestenes) rotations on the columns of J^T.

    J^T W = B with orthogonal columns gives J^T = (B / s) diag(s) W^T, so U = W, V = B / s, s = column norms;
    sorted descending. Hand-written because a 5 x 9 LAPACK call through SciPy costs ~8-15 us of wrapper
    overhead while this loop takes ~2 us compiled; Jacobi rotations are also the most accurate SVD for
    small dense matrices (relative accuracy of every singular value). Columns of V for zero singular values
    are zero (they are never used: their gains are zero).
    """
    m, n = J.shape
    B = J.T.copy()  # n x m
    W = np.eye(m)
    for _sweep in range(40):
        rotated = False
        for i in range(m - 1):
            for j in range(i + 1, m):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for k in range(n):
                    alpha += B[k, i] * B[k, i]
                    beta += B[k, j] * B[k, j]
                    gamma += B[k, i] * B[k, j]
                if gamma == 0.0 or abs(gamma) <= 1e-15 * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                sn = c * t
                for k in range(n):
                    bi = B[k, i]
                    bj = B[k, j]
                    B[k, i] = c * bi - sn * bj
                    B[k, j] = sn * bi + c * bj
                for k in range(m):
                    wi = W[k, i]
                    wj = W[k, j]
                    W[k, i] = c * wi - sn * wj
                    W[k, j] = sn * wi + c * wj
        if not rotated:
            break
    s = np.empty(m)
    for i in range(m):
        acc = 0.0
        for k in range(n):
            acc += B[k, i] * B[k, i]
        s[i] = math.sqrt(acc)
    order = np.argsort(-s)
    U = np.empty((m, m))
    S = np.empty(m)
    Vt = np.zeros((m, n))
    for r in range(m):
        i = order[r]
        S[r] = s[i]
        for k in range(m):
            U[k, r] = W[k, i]
        if s[i] > 0.0:
            for k in range(n):
                Vt[r, k] = B[k, i] / s[i]
    return U, S, Vt


@_jit
def svd_step(J, dz, b, use_b, cond_max, damping_max, damping_sigma):
    """Truncated-SVD step (eq 115 with eqs 131-134) for task Jacobian J and twist dz: (dq, dq_ns, dropped, ratio)."""
    U, S, Vt = jacobi_svd(J)
    return gains_step(U, S, Vt, dz, b, use_b, cond_max, damping_max, damping_sigma)


@_jit
def step_into(J6, e6, Rc, axis, scale, b, use_b, lo, hi, cond_max, damping_max, damping_sigma, Jt, dz, dq, dq_ns, Vr):
    """Task rows + truncated-SVD step + box test in one call, into buffers Jt (6, n), dz (6,), dq, dq_ns (n,)
    and Vr (6, n) (the right singular vectors, rows, sigma descending).

    Returns (m, dropped, sigma_ratio, outside): m task rows (6, or 5 with a free axis) are valid in Jt / dz /
    Vr, the first m - dropped rows of Vr span the task-moving joint directions.
    """
    J, z = task_rows(J6, e6, Rc, axis, scale)
    m = J.shape[0]
    Jt[:m] = J
    dz[:m] = z
    U, S, Vt = jacobi_svd(J)
    Vr[:m] = Vt
    a, c, dropped, ratio = gains_step(U, S, Vt, z, b, use_b, cond_max, damping_max, damping_sigma)
    dq[:] = a
    dq_ns[:] = c
    return m, dropped, ratio, outside_box(dq, dq_ns, lo, hi)


@_jit
def project_rows(Vr, r, d):
    """sum_i (v_i . d) v_i over the first r rows of Vr (orthonormal rows): the task-moving part of d."""
    n = d.shape[0]
    out = np.zeros(n)
    for i in range(r):
        p = 0.0
        for j in range(n):
            p += Vr[i, j] * d[j]
        for j in range(n):
            out[j] += p * Vr[i, j]
    return out


def limited_step(J6, e6, Rc, axis, scale, b, use_b, lo, hi, cond_max, damping_max, damping_sigma):
    """One joint step of eq 115 inside the box lo <= dq <= hi: :func:`step_into` then, if the step leaves the
    box, :func:`saturate`. Returns (dq, dq_ns, dropped, sigma_ratio); dq and dq + dq_ns are inside the box.
    (Convenience form; the tracker calls the two kernels with its own buffers.)"""
    n = J6.shape[1]
    Jt, dz, dq, dq_ns, Vr = np.empty((6, n)), np.empty(6), np.empty(n), np.empty(n), np.empty((6, n))
    Rc = np.asfortranarray(Rc, dtype=float)
    m, dropped, ratio, outside = step_into(
        J6, e6, Rc, axis, scale, b, use_b, lo, hi, cond_max, damping_max, damping_sigma, Jt, dz, dq, dq_ns, Vr
    )
    if outside:
        return saturate(Jt[:m], dz[:m], dq, dq_ns, b, use_b, lo, hi, cond_max, damping_max, damping_sigma)
    return dq, dq_ns, dropped, ratio


@_jit
def saturate(J, dz, dq, dq_ns, b, use_b, lo, hi, cond_max, damping_max, damping_sigma):
    """Saturation in the null space (Flacco et al. 2012): fix the joints whose step dq + dq_ns leaves
    [lo, hi] at the bound and re-solve the remaining task J_free dq_free = dz - J_fixed dq_fixed with the free
    joints, until every joint is inside. Returns new (dq, dq_ns, dropped, ratio); both dq and dq + dq_ns are
    inside the box."""
    m, nv = J.shape
    dq = dq.copy()
    dq_ns = dq_ns.copy()
    dropped, ratio = 0, 1.0
    free = np.ones(nv, dtype=np.bool_)
    fixed = np.zeros(nv)
    for _ in range(nv):
        viol = False
        for j in range(nv):
            if free[j]:
                f = dq[j] + dq_ns[j]
                if f < lo[j] - 1e-12 or f > hi[j] + 1e-12:
                    viol = True
                    fixed[j] = min(hi[j], max(lo[j], f))
                    free[j] = False
        if not viol:
            break
        nf = 0
        for j in range(nv):
            if free[j]:
                nf += 1
        for j in range(nv):
            if not free[j]:
                dq[j] = fixed[j]
                dq_ns[j] = 0.0
        if nf == 0:
            break
        cols = np.empty(nf, dtype=np.int64)
        k = 0
        for j in range(nv):
            if free[j]:
                cols[k] = j
                k += 1
        Jf = np.empty((m, nf))
        dzf = dz.copy()
        for i in range(m):
            for j in range(nv):
                if not free[j]:
                    dzf[i] -= J[i, j] * fixed[j]
            for k in range(nf):
                Jf[i, k] = J[i, cols[k]]
        bf = np.empty(nf)
        for k in range(nf):
            bf[k] = b[cols[k]]
        sub, sub_ns, dropped, ratio = svd_step(Jf, dzf, bf, use_b, cond_max, damping_max, damping_sigma)
        for k in range(nf):
            dq[cols[k]] = sub[k]
            dq_ns[cols[k]] = sub_ns[k]
    for j in range(nv):  # numerical safety: the null-space part is trimmed first
        dq[j] = min(hi[j], max(lo[j], dq[j]))
        dq_ns[j] = min(hi[j], max(lo[j], dq[j] + dq_ns[j])) - dq[j]
    return dq, dq_ns, dropped, ratio
