"""Compiled arithmetic of :class:`tfs_kin.plant.PlanarPlant`: planar rigid-body dynamics and one integration step.

Why hand-written and compiled: the follow loop steps the plant 1000 times per simulated second and the whole
tick has a budget of ~50 us (realtime factor 20, issue 9). Through Python, one step with Pinocchio's
``crba``/``nonLinearEffects`` and a dozen small NumPy calls costs ~60 us of call overhead alone; the same
arithmetic compiled takes ~1-2 us. When :mod:`numba` is installed the functions below are compiled (cached on
disk); otherwise (or with ``TFS_KIN_NO_JIT=1``) they run as plain Python (same results, much slower).

**Dynamics without Pinocchio in the loop.** The platform moves in the plane (planar root joint, base-frame twist
``[vx, vy, wz]``) and every other joint of the dynamic model is prismatic along a fixed base direction (the
MIWD joints are kinematic, see :mod:`.multibody`), so each body ``i`` keeps the base orientation and its centre
of mass is affine in the axis values ``q_a``: ``c_i = c_i,ref + S_i (q_a - q_a,ref)`` (base frame; ``S_i`` 3x4).
With ``r_i`` its (x, y) part, its velocity (base frame) is ``J_i nu`` with::

    J_i = [[1, 0, -r_iy, S_i,x], [0, 1, r_ix, S_i,y], [0, 0, 0, S_i,z]],    nu = [vx, vy, wz, v_rx, v_lx, v_rz, v_lz]

and the equations of motion (virtual power, base frame rotating at wz; gravity is compensated, eq 30) are::

    M(q_a) = sum_i m_i J_i^T J_i + I_zz,i e_3 e_3^T                                                  (1)
    h(q_a, nu) = sum_i m_i J_i,xy^T b_i,   b_i = wz [-(rdot_iy + u_iy), rdot_ix + u_ix]                (2)

with ``u_i = J_i,xy nu`` the body's planar velocity and ``rdot_i = S_i,xy v_a`` its motion relative to the base
(``b_i`` is the Coriolis + centripetal acceleration of the centre of mass). (1) and (2) equal Pinocchio's
``crba`` and ``nonLinearEffects`` restricted to ``nu`` to round-off (``tests/test_plant.py`` checks both on
random states); the body data (``m_i``, ``c_i,ref``, ``S_i``, ``I_zz,i``) are read from the Pinocchio model once.

Small dense linear algebra is written out (Cholesky solves of the SPD reduced mass matrices, a Jacobi
eigen-solver of the 3x3 ``A^T A`` for the no-slip null space of 3+ wheels) for the same reason as in
:mod:`tfs_kin.ik.kernels`: LAPACK through NumPy costs microseconds of wrapper per call on 3..7-sized systems.
"""

from __future__ import annotations

import math

import numpy as np

from ..ik.kernels import HAVE_NUMBA  # noqa: F401  (re-exported: whether the kernels below are compiled)
from ..ik.kernels import _jit as jit  # one numba set-up for the package (cache on disk, TFS_KIN_NO_JIT)

# indices of the scalar state vector ``st`` of a plant
ST_T, ST_SLIP, ST_MASS_AGE, ST_RED_DIRTY, ST_CMD_REACHED, ST_BRAKE, ST_HITS, ST_K, ST_CMD_VALID, ST_M_VALID = range(10)
N_ST = 10
# indices of the float parameter vector ``pf``
PF_DT, PF_CW, PF_BW, PF_SD_LO, PF_SD_HI, PF_STEER_STEP, PF_MASS_EVERY, PF_BRAKE, PF_PAR_TOL, PF_STEER_ACC = range(10)
N_PF = 10
# rows of the axis parameter table ``pa`` (6, 4)
PA_C, PA_B, PA_SAT_LO, PA_SAT_HI, PA_LOWER, PA_UPPER = range(6)


@jit
def wrap(a):
    """Angle wrapped to [-pi, pi) (rad), the same expression as the Python loop: ``(a + pi) % 2 pi - pi``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@jit
def mv(A, x):
    """``A @ x`` for small dense arrays (a loop: numba's ``@`` calls BLAS, microseconds on 3..7 sizes)."""
    m, n = A.shape
    y = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * x[j]
        y[i] = acc
    return y


@jit
def mtv(A, x):
    """``A.T @ x`` for small dense arrays."""
    m, n = A.shape
    y = np.zeros(n)
    for i in range(m):
        xi = x[i]
        for j in range(n):
            y[j] += A[i, j] * xi
    return y


@jit
def mm(A, B):
    """``A @ B`` for small dense arrays."""
    m, n = A.shape
    r = B.shape[1]
    C = np.zeros((m, r))
    for i in range(m):
        for k in range(n):
            a = A[i, k]
            if a != 0.0:
                for j in range(r):
                    C[i, j] += a * B[k, j]
    return C


@jit
def mtm(A, B):
    """``A.T @ B`` for small dense arrays."""
    m, n = A.shape
    r = B.shape[1]
    C = np.zeros((n, r))
    for k in range(m):
        for i in range(n):
            a = A[k, i]
            if a != 0.0:
                for j in range(r):
                    C[i, j] += a * B[k, j]
    return C


@jit
def spd_solve(A, B):
    """``X = A^-1 B`` for a symmetric positive definite ``A`` (m, m) and ``B`` (m, r), by Cholesky."""
    m = A.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    r = B.shape[1]
    X = np.empty((m, r))
    for c in range(r):
        for i in range(m):  # L y = b
            s = B[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(m - 1, -1, -1):  # L^T x = y
            s = X[i, c]
            for k in range(i + 1, m):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]
    return X


@jit
def sym_eig3(S):
    """Eigenvalues (descending) and eigenvectors (columns) of a symmetric 3x3 matrix (cyclic Jacobi)."""
    a = S.copy()
    V = np.eye(3)
    for _sweep in range(60):
        off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
        scale = a[0, 0] * a[0, 0] + a[1, 1] * a[1, 1] + a[2, 2] * a[2, 2]
        if off <= 1e-32 * scale:
            break
        for p in range(2):
            for q in range(p + 1, 3):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):
                    akp, akq = a[k, p], a[k, q]
                    a[k, p] = c * akp - s * akq
                    a[k, q] = s * akp + c * akq
                for k in range(3):
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k] = c * apk - s * aqk
                    a[q, k] = s * apk + c * aqk
                for k in range(3):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    w = np.array([a[0, 0], a[1, 1], a[2, 2]])
    order = np.argsort(-w)
    return w[order], V[:, order]


@jit
def null_basis_into(steer, wheels, tol, N, A):
    """Admissible platform twists for steer angles ``steer`` (n,): writes the basis into ``N[:, :k]`` (3, 3
    buffer) and the lateral no-slip rows into ``A`` (n, 3); returns ``k``. Two wheels: the cross product of the
    two rows unless they are within ``tol`` of parallel; else the eigenvectors of ``A^T A`` whose singular values
    are not above ``tol`` of the largest (at most 2 constraints enforced; module doc of :mod:`.multibody`)."""
    n = steer.shape[0]
    for i in range(n):
        c, s = math.cos(steer[i]), math.sin(steer[i])
        A[i, 0] = -s
        A[i, 1] = c
        A[i, 2] = s * wheels[i, 1] + c * wheels[i, 0]
    if n == 2:
        a00, a01, a02 = A[0, 0], A[0, 1], A[0, 2]
        a10, a11, a12 = A[1, 0], A[1, 1], A[1, 2]
        nx = a01 * a12 - a02 * a11
        ny = a02 * a10 - a00 * a12
        nz = a00 * a11 - a01 * a10
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        na = math.sqrt((a00 * a00 + a01 * a01 + a02 * a02) * (a10 * a10 + a11 * a11 + a12 * a12))
        if nn > tol * na:
            N[0, 0], N[1, 0], N[2, 0] = nx / nn, ny / nn, nz / nn
            return 1
    w, V = sym_eig3(mtm(A, A))
    s0 = math.sqrt(max(w[0], 0.0))
    rank = 0
    for i in range(3):
        if math.sqrt(max(w[i], 0.0)) > tol * s0:
            rank += 1
    k = 3 - min(rank, 2)
    for j in range(k):
        for r in range(3):
            N[r, j] = V[r, 3 - k + j]
    return k


@jit
def mass_matrix(qa, bm, bc, bS, bizz, qa_ref, armature):
    """Eq 1 of the module doc: the 7x7 mass matrix at axis values ``qa`` (4,), armature on the diagonal."""
    M = np.zeros((7, 7))
    J = np.zeros((3, 7))
    for i in range(bm.shape[0]):
        rx = bc[i, 0]
        ry = bc[i, 1]
        for j in range(4):
            d = qa[j] - qa_ref[j]
            rx += bS[i, 0, j] * d
            ry += bS[i, 1, j] * d
        J[0, 0], J[0, 1], J[0, 2] = 1.0, 0.0, -ry
        J[1, 0], J[1, 1], J[1, 2] = 0.0, 1.0, rx
        J[2, 0], J[2, 1], J[2, 2] = 0.0, 0.0, 0.0
        for r in range(3):
            for j in range(4):
                J[r, 3 + j] = bS[i, r, j]
        m = bm[i]
        for a in range(7):
            for b in range(7):
                M[a, b] += m * (J[0, a] * J[0, b] + J[1, a] * J[1, b] + J[2, a] * J[2, b])
        M[2, 2] += bizz[i]
    for a in range(7):
        M[a, a] += armature[a]
    return M


@jit
def bias_forces(qa, nu, bm, bc, bS, qa_ref):
    """Eq 2 of the module doc: Coriolis and centrifugal generalized forces (7,) at ``qa`` (4,), ``nu`` (7,)."""
    h = np.zeros(7)
    wz = nu[2]
    for i in range(bm.shape[0]):
        rx = bc[i, 0]
        ry = bc[i, 1]
        rdx = 0.0
        rdy = 0.0
        for j in range(4):
            d = qa[j] - qa_ref[j]
            rx += bS[i, 0, j] * d
            ry += bS[i, 1, j] * d
            rdx += bS[i, 0, j] * nu[3 + j]
            rdy += bS[i, 1, j] * nu[3 + j]
        ux = nu[0] - wz * ry + rdx
        uy = nu[1] + wz * rx + rdy
        m = bm[i]
        bx = -wz * (rdy + uy) * m
        by = wz * (rdx + ux) * m
        h[0] += bx
        h[1] += by
        h[2] += -ry * bx + rx * by
        for j in range(4):
            h[3 + j] += bS[i, 0, j] * bx + bS[i, 1, j] * by
    return h


@jit
def _basis_T(N, k, free):
    """T = blockdiag(N[:, :k], selected unit columns of the axes): admissible velocities = T s."""
    nf = 0
    for j in range(4):
        if free[j]:
            nf += 1
    T = np.zeros((7, k + nf))
    for j in range(k):
        for r in range(3):
            T[r, j] = N[r, j]
    c = k
    for j in range(4):
        if free[j]:
            T[3 + j, c] = 1.0
            c += 1
    return T


@jit
def mass_projection(M, T, nu):
    """``T (T^T M T)^-1 T^T M nu``: ``nu`` projected on the columns of T in the mass metric (the lateral tyre
    impulse of Gauss's least-constraint principle; an end-stop impact when axes are locked)."""
    TtM = mtm(T, M)
    rhs = np.empty((T.shape[1], 1))
    rhs[:, 0] = mv(TtM, nu)
    s = spd_solve(mm(TtM, T), rhs)
    return mv(T, s[:, 0])


@jit
def refresh(st, pf, pa, q, iq_axes, M, P, G, N, bm, bc, bS, bizz, qa_ref, armature):
    """The reduced pieces (``_reduced`` of :mod:`.multibody`): the mass matrix every ``mass_every`` ticks, the
    projector P and the force-to-velocity map G (7x7, times dt) when the steering or the mass changed."""
    every = pf[PF_MASS_EVERY]
    renew_mass = st[ST_MASS_AGE] >= every or st[ST_M_VALID] == 0.0
    if st[ST_RED_DIRTY] != 0.0 or renew_mass:
        if renew_mass:
            qa = np.empty(4)
            for j in range(4):
                qa[j] = q[iq_axes[j]]
            M[:, :] = mass_matrix(qa, bm, bc, bS, bizz, qa_ref, armature)
            st[ST_M_VALID] = 1.0
            st[ST_MASS_AGE] = 0.0
        k = int(st[ST_K])
        T = _basis_T(N, k, np.ones(4, dtype=np.bool_))
        TtM = mtm(T, M)
        TMri = mm(T, spd_solve(mm(TtM, T), np.eye(T.shape[1])))
        P[:, :] = mm(TMri, TtM)
        G[:, :] = mm(TMri, T.T.copy()) * pf[PF_DT]
        st[ST_RED_DIRTY] = 0.0
    st[ST_MASS_AGE] += 1.0


@jit
def steer_changed(st, pf, steer, wheels, N, A, W):
    """Rolling Jacobian W (n, 3) and the no-slip basis for new steer angles; marks the reduced pieces stale."""
    for i in range(steer.shape[0]):
        c, s = math.cos(steer[i]), math.sin(steer[i])
        W[i, 0] = c
        W[i, 1] = s
        W[i, 2] = wheels[i, 0] * s - wheels[i, 1] * c
    st[ST_K] = float(null_basis_into(steer, wheels, pf[PF_PAR_TOL], N, A))
    st[ST_RED_DIRTY] = 1.0


@jit
def reprojection_jump(steer_new, st, pf, nu, M, wheels):
    """Velocity change (7,) that steering to ``steer_new`` at once would cause: ``P' nu - nu`` (pure)."""
    N2 = np.zeros((3, 3))
    A2 = np.zeros((steer_new.shape[0], 3))
    k = null_basis_into(steer_new, wheels, pf[PF_PAR_TOL], N2, A2)
    T = _basis_T(N2, k, np.ones(4, dtype=np.bool_))
    return mass_projection(M, T, nu) - nu


@jit
def integrate_planar(q, v, dt, iq_axes):
    """``pin.integrate`` of the planar root + prismatic axes: the SE(2) exponential of the base twist ``v[:3] dt``
    (exact for a constant body twist) composed with the pose, and ``q_a += v_a dt``. Returns a new q."""
    out = q.copy()
    vx, vy, th = v[0] * dt, v[1] * dt, v[2] * dt
    if abs(th) < 1e-8:
        alpha = 1.0 - th * th / 6.0
        beta = 0.5 * th
    else:
        alpha = math.sin(th) / th
        beta = (1.0 - math.cos(th)) / th
    tx = alpha * vx - beta * vy
    ty = beta * vx + alpha * vy
    c0, s0 = q[2], q[3]
    out[0] = q[0] + c0 * tx - s0 * ty
    out[1] = q[1] + s0 * tx + c0 * ty
    ct, sth = math.cos(th), math.sin(th)
    c1 = c0 * ct - s0 * sth
    s1 = s0 * ct + c0 * sth
    nrm = math.sqrt(c1 * c1 + s1 * s1)
    out[2] = c1 / nrm
    out[3] = s1 / nrm
    for j in range(4):
        out[iq_axes[j]] = q[iq_axes[j]] + v[3 + j] * dt
    return out


@jit
def steer_servo(cmd, steer, servo, dt, w_max, a_max):
    """One tick of the MIWD steering servos, in place: each angle ``steer[i]`` moves toward its command
    ``cmd[i]`` with a rate ``w`` (``servo[1, i]``, rad/s) that never exceeds ``w_max`` and changes by at most
    ``a_max dt`` per tick, so the steer angles' finite differences keep both limits on every tick by
    construction. ``servo[0]`` holds the previous commands: their difference is the command's own rate,
    fed forward when it is within ``w_max`` (a smooth 1 kHz command is then tracked exactly). The rest of the
    error is closed along the discrete braking curve ``w_b(e) = a (sqrt(dt^2/4 + 2 e / a) - dt / 2)`` (the
    speed from which braking at ``a`` stops within ``e``), never faster than ``e / dt`` (no overshoot).
    ``a_max = inf``: the rate limit alone (the first version's servo). Returns the largest remaining error
    (rad) and the largest remaining rate (rad/s)."""
    n = steer.shape[0]
    dw = a_max * dt
    e_max = 0.0
    w_left = 0.0
    for i in range(n):
        e = wrap(cmd[i] - steer[i])
        w = servo[1, i]
        w_ff = wrap(cmd[i] - servo[0, i]) / dt
        if abs(w_ff) > w_max:
            w_ff = 0.0  # a step of the command (a 100 Hz staircase): no feed-forward, the braking law closes it
        er = e - w_ff * dt
        if math.isinf(a_max):
            wb = abs(er) / dt
        else:
            wb = min(abs(er) / dt, a_max * (math.sqrt(0.25 * dt * dt + 2.0 * abs(er) / a_max) - 0.5 * dt))
        w_des = w_ff + (wb if er >= 0.0 else -wb)
        lo, hi = max(-w_max, w - dw), min(w_max, w + dw)
        w_new = min(max(w_des, lo), hi)
        steer[i] = steer[i] + w_new * dt
        if not math.isinf(a_max):  # a rate-only servo stops at once: no rate to carry (nor an extra tick)
            servo[1, i] = w_new
            w_left = max(w_left, abs(w_new))
        e_max = max(e_max, abs(wrap(cmd[i] - steer[i])))
    return e_max, w_left


@jit
def plant_step(ud_in, ua_in, cmd, st, pf, pa, wheels, iq_axes, q, nu, steer, rolled, cmd_prev, M, P, G, N, A, W,
               h, ud_out, ua_out, hit, bm, bc, bS, bizz, qa_ref, armature):
    """One period of :meth:`tfs_kin.plant.PlanarPlant.step_unchecked` (see :mod:`.multibody` for the model),
    updating the state arrays in place: drive voltages ``ud_in`` (n,), axis voltages ``ua_in`` (4,), steer
    commands ``cmd`` (n, rad)."""
    n = steer.shape[0]
    dt = pf[PF_DT]
    ud = np.minimum(np.maximum(ud_in, pf[PF_SD_LO]), pf[PF_SD_HI])
    ua = np.minimum(np.maximum(ua_in, pa[PA_SAT_LO]), pa[PA_SAT_HI])
    v = nu.copy()
    turned = False
    same = st[ST_CMD_VALID] != 0.0 and st[ST_CMD_REACHED] != 0.0
    if same:
        for i in range(n):
            if cmd[i] != cmd_prev[0, i]:
                same = False
    if not same:
        dmax = 0.0
        for i in range(n):
            dmax = max(dmax, abs(wrap(cmd[i] - steer[i])), abs(cmd_prev[1, i]))
        e_left = 0.0
        w_left = 0.0
        if dmax > 1e-12:
            e_left, w_left = steer_servo(cmd, steer, cmd_prev, dt, pf[PF_STEER_STEP] / dt, pf[PF_STEER_ACC])
            steer_changed(st, pf, steer, wheels, N, A, W)
            slip = 0.0
            for i in range(n):
                slip = max(slip, abs(A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]))
            st[ST_SLIP] = slip
            turned = True
        cmd_prev[0, :] = cmd
        st[ST_CMD_VALID] = 1.0
        st[ST_CMD_REACHED] = 1.0 if e_left <= 1e-12 and w_left == 0.0 else 0.0
    refresh(st, pf, pa, q, iq_axes, M, P, G, N, bm, bc, bS, bizz, qa_ref, armature)
    if turned:
        v = mv(P, v)
    roll = mv(W, v[:3])
    if st[ST_BRAKE] != 0.0:
        # brakes engaged, drives disabled: strong viscous hold, no motor force (multibody.BRAKE_FACTOR)
        ud = ud * 0.0
        ua = ua * 0.0
        f = -pf[PF_BRAKE] * pf[PF_BW] * roll
        tau_ax = -pf[PF_BRAKE] * pa[PA_B] * v[3:]
        st[ST_BRAKE] = 0.0
    else:
        f = pf[PF_CW] * ud - pf[PF_BW] * roll
        tau_ax = pa[PA_C] * ua - pa[PA_B] * v[3:]
    qa = np.empty(4)
    for j in range(4):
        qa[j] = q[iq_axes[j]]
    hh = bias_forces(qa, v, bm, bc, bS, qa_ref)
    h[:] = hh
    gen = np.empty(7)
    gen[:3] = mtv(W, f) - hh[:3]
    gen[3:] = tau_ax - hh[3:]
    v = v + mv(G, gen)
    # end stops: inelastic impulse between carriage and platform (mass-metric projection, that axis locked)
    any_hit = False
    for j in range(4):
        qn = qa[j] + v[3 + j] * dt
        hj = (qn < pa[PA_LOWER, j] and v[3 + j] < 0.0) or (qn > pa[PA_UPPER, j] and v[3 + j] > 0.0)
        hit[j] = hj
        any_hit = any_hit or hj
    if any_hit:
        free = np.empty(4, dtype=np.bool_)
        cnt = 0
        for j in range(4):
            free[j] = not hit[j]
            cnt += 0 if free[j] else 1
        v = mass_projection(M, _basis_T(N, int(st[ST_K]), free), v)
        st[ST_HITS] += cnt
    qq = integrate_planar(q, v, dt, iq_axes)
    for j in range(4):
        i = iq_axes[j]
        qq[i] = min(max(qq[i], pa[PA_LOWER, j]), pa[PA_UPPER, j])
    q[:] = qq
    rolled += dt * mv(W, v[:3])
    nu[:] = v
    ud_out[:] = ud
    ua_out[:] = ua
    st[ST_T] += dt
