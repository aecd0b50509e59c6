"""Planar multibody plant of the TFS: platform on MIWDs plus the four Cartesian axes, from the Pinocchio model.

Coordinates are those of the model (``pin.JointModelPlanar`` root: v = [vx, vy, wz] in base_link, then the
prismatic axes). The steer and drive joints of the MIWDs are kinematic here (their inertia, 1.14 kg equivalent
for four wheels by eq 15, is negligible): their angles are set from the plant's steering servos and the rolled
distance so that pictures and odometry see them, but they do not enter the mass matrix. The dynamic velocity
is therefore the 7-vector ``nu = [vx, vy, wz, v_rx, v_lx, v_rz, v_lz]`` with the mass matrix ``M`` (7x7) and the
bias ``h`` (Coriolis, centrifugal and gravity, 7) taken from ``pin.crba`` / ``pin.nonLinearEffects``::

    M(q) nu' + h(q, nu) = tau_wheels + tau_axes                                         (1)
    tau_axes_j   = C_j u_j - b_j v_j                       (motor + viscous friction of axis j, section 3)
    tau_wheels   = sum_i W_i^T (C_p/n u_i - b_p/n s_i),    s_i = d_i . (vx - wz y_i, vy + wz x_i)      (2)

``W_i^T = [cos b_i, sin b_i, x_i sin b_i - y_i cos b_i]`` maps the drive force of wheel i (along its steer
direction d_i at angle b_i) to the platform; with all n wheels aligned and equal voltages (2) is exactly the
seed's platform channel ``m x'' + b x' = C u``. Every drive voltage is saturated to its amplifier range.

Lateral no-slip: each wheel's lateral velocity ``l_i . (vx - wz y_i, vy + wz x_i) = 0`` is a row of ``A(b)``.
The admissible platform twists are the null space ``N`` of ``A``; at most 2 constraint directions are enforced
(the two strongest singular directions of A, and only those stronger than ``PARALLEL_TOL`` of the strongest),
so a small steering inconsistency of 3+ wheels, or two nearly parallel wheel lines, show up as a slip residual
(reported) instead of locking the platform or making its motion hypersensitive to the steer angles.
With ``T = blockdiag(N, I_4)`` the constrained dynamics are the reduced equations
``(T^T M T) s' = T^T (tau - h)``. When the steering turns, N changes: the velocity is re-projected onto the
new admissible set in the mass metric, ``s = (T^T M T)^-1 T^T M nu`` (the lateral tyre
impulse of Gauss's least-constraint principle). Integration is semi-implicit Euler at the control period with
``pin.integrate`` for the configuration (exact on the planar joint). The mass matrix depends only on the
axis positions (the planar joint's velocity is in the base frame) and is refreshed every ``mass_every`` ticks
(10 ms: the axes move at most ~15 mm in that time); the bias ``h`` is evaluated every tick.

Steering: each steer angle follows its command at a bounded rate (``max_steer_rate``), the servo of a MIWD.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..params import LIMITS, WHEEL
from ..validation import finite_scalar
from .channels import Channel, plant_channels

AXES = ("rx", "lx", "rz", "lz")
#: brake hold as a multiple of the identified damping (assumption: the seed gives no brake figure; a
#: 792 kg platform at walking speed stops within a few tens of centimetres)
BRAKE_FACTOR = 50.0
#: constraint directions weaker than this fraction of the strongest are not enforced: two wheel lines within
#: ~1 degree of parallel define an ICR so far away (and so sensitive to the angles) that the platform is treated
#: as free along both; the lateral speed this lets through is reported as the slip residual
PARALLEL_TOL = 0.02


class PlanarPlant:
    """Simulated TFS: ``step(u_drive, u_axes, steer_cmd)`` advances one control period ``dt`` (s).

    Parameters
    ----------
    robot : :class:`tfs_kin.robots.Robot` of the TFS (``tk.load_tfs``).
    dt : integration step, s (1 ms default).
    params : "identified" or "walk-calibrated" (see :func:`tfs_kin.plant.channels.plant_channels`), or a dict of
        :class:`~tfs_kin.plant.channels.Channel` by name.
    max_steer_rate : steering servo rate limit, rad/s.
    q0 : initial configuration (default ``robot.neutral()``).

    State: ``q`` (nq), ``nu`` (7, see module doc), ``steer`` (n,) rad, ``rolled`` (n,) m; the last step's
    ``u_drive``/``u_axes`` after saturation and ``slip`` (lateral speed residual, m/s) are kept for metrics.
    """

    def __init__(self, robot, dt: float = 1e-3, params="walk-calibrated", max_steer_rate=None, q0=None):
        self.robot = robot
        # gravity compensation (eq 30) balances the verticals' weight exactly (the seed's eq 29 assumption): the
        # plant's vertical input is the controller output on top of u_g, so the model runs without gravity
        self.model = pin.Model(robot.model)
        self.model.gravity = pin.Motion.Zero()
        self.data = self.model.createData()
        self.dt = finite_scalar(dt, "dt", positive=True)
        self.channels: dict[str, Channel] = params if isinstance(params, dict) else plant_channels(params)
        try:
            self.iv = np.array([0, 1, 2] + [robot.v_index(a) for a in AXES])
            self.iq_axes = np.array([robot.q_index(a) for a in AXES])
        except ModelError as exc:
            raise ModelError(f"PlanarPlant needs a TFS model: {exc}") from exc
        self.wheels = np.asarray(robot.miwd_positions(), dtype=float)
        self.n = len(self.wheels)
        if self.n == 0:
            raise ModelError("PlanarPlant: the model has no MIWD")
        self.iq_steer = [robot.q_index(f"miwd_{k}_steer") for k in range(self.n)]
        self.iq_drive = [robot.q_index(f"miwd_{k}_drive") for k in range(self.n)]
        self._xy = [(float(a), float(b)) for a, b in self.wheels]
        self._wx = self.wheels[:, 0].copy()
        self._wy = self.wheels[:, 1].copy()
        self._tau = np.zeros(7)
        self._vfull = np.zeros(self.model.nv)
        #: ticks between mass-matrix refreshes (it depends on the axis positions only, slowly)
        self.mass_every = 10
        self.max_steer_rate = float(LIMITS.steer_rate_rps if max_steer_rate is None else max_steer_rate)
        self._steer_step = self.max_steer_rate * self.dt
        p = self.channels["platform"]
        self.c_wheel = p.force_per_volt_n / self.n
        self.b_wheel = p.damping_n_s_per_m / self.n
        self.sat_drive = p.saturation_v
        ax = [self.channels[a] for a in AXES]
        self.c_axes = np.array([c.force_per_volt_n for c in ax])
        self.b_axes = np.array([c.damping_n_s_per_m for c in ax])
        self.sat_lo = np.array([c.saturation_v[0] for c in ax])
        self.sat_hi = np.array([c.saturation_v[1] for c in ax])
        # reflected motor/gear inertia: the identified moving mass beyond the rigid links (never negative)
        self.armature = np.zeros(7)
        self.lower = self.model.lowerPositionLimit[self.iq_axes].copy()
        self.upper = self.model.upperPositionLimit[self.iq_axes].copy()
        self.reset(q0)
        M = self._mass()
        for k, c in enumerate(ax):
            self.armature[3 + k] = max(0.0, c.mass_kg - M[3 + k, 3 + k])
        self._M = None

    # -------------------------------------------------------------------------------------------------
    def reset(self, q0=None, steer=None, nu=None) -> None:
        """Put the plant at ``q0`` (default neutral) with steer angles ``steer`` (default 0), at rest or moving
        with ``nu`` (7,: base twist + axis rates), projected on the twists the steering admits."""
        q = self.robot.neutral() if q0 is None else self.robot.check_q(q0).copy()
        self.q = q
        self.nu = np.zeros(7)
        self.steer = np.zeros(self.n) if steer is None else np.asarray(steer, dtype=float).copy()
        self.rolled = np.zeros(self.n)
        self.u_drive = np.zeros(self.n)
        self.u_axes = np.zeros(4)
        self.slip = 0.0
        self.bias = np.zeros(7)
        self.t = 0.0
        self._basis_key = None
        self._red_key = None
        self._M = None
        self._mass_age = 0
        self.hit_limit = np.zeros(4, dtype=bool)
        self.hit_count = 0
        self._brake_on = False
        self._cmd = None
        self._cmd_reached = False
        self._steer_changed()
        if nu is not None:
            self._reduced()
            self.nu = self._P @ np.asarray(nu, dtype=float)

    def _mass(self) -> np.ndarray:
        M = pin.crba(self.model, self.data, self.q)
        return M[np.ix_(self.iv, self.iv)]

    def _basis(self) -> np.ndarray:
        """Admissible platform twists (3, k) for the current steer angles (module doc), cached on the angles."""
        key = self.steer.tobytes()
        if key == self._basis_key:
            return self._N
        self._N, self._A = self.null_basis(self.steer)
        self._basis_key = key
        return self._N

    def null_basis(self, steer) -> tuple[np.ndarray, np.ndarray]:
        """``(N, A)`` for steer angles ``steer`` (n, rad): the admissible platform twists N (3, k) and the
        lateral no-slip rows A (n, 3), ``A N = 0`` (module doc). Pure: the plant's state is not changed."""
        steer = np.asarray(steer, dtype=float)
        if self.n == 2:  # two wheels: the admissible twist is the cross product of the two constraint rows
            (x0, y0), (x1, y1) = self._xy
            c0, s0 = math.cos(steer[0]), math.sin(steer[0])
            c1, s1 = math.cos(steer[1]), math.sin(steer[1])
            a0, a1 = (-s0, c0, s0 * y0 + c0 * x0), (-s1, c1, s1 * y1 + c1 * x1)
            nx = a0[1] * a1[2] - a0[2] * a1[1]
            ny = a0[2] * a1[0] - a0[0] * a1[2]
            nz = a0[0] * a1[1] - a0[1] * a1[0]
            nn = math.sqrt(nx * nx + ny * ny + nz * nz)
            na = math.sqrt(sum(v * v for v in a0) * sum(v * v for v in a1))
            if nn > PARALLEL_TOL * na:
                return np.array([[nx / nn], [ny / nn], [nz / nn]]), np.array([a0, a1])
        c, s = np.cos(steer), np.sin(steer)
        x, y = self.wheels[:, 0], self.wheels[:, 1]
        A = np.stack([-s, c, s * y + c * x], axis=1)
        _, sv, vt = np.linalg.svd(A)
        rank = int(np.count_nonzero(sv > PARALLEL_TOL * sv[0]))
        k = 3 - min(rank, 2)
        return vt[3 - k :].T.copy(), A

    def reprojection_jump(self, steer) -> np.ndarray:
        """Velocity change (7,) that steering to ``steer`` (n, rad) at once would cause: ``P' nu - nu`` with P'
        the mass-metric projector on the twists the new angles admit (the lateral tyre impulse, module doc).
        Lets a controller keep the steering from producing impulses its servos cannot absorb."""
        N, _ = self.null_basis(steer)
        M = self._M if self._M is not None else self._mass() + np.diag(self.armature)
        k = N.shape[1]
        T = np.zeros((7, k + 4))
        T[:3, :k] = N
        T[3:, k:] = np.eye(4)
        TtM = T.T @ M
        return T @ np.linalg.solve(TtM @ T, TtM @ self.nu) - self.nu

    # -------------------------------------------------------------------------------------------------
    def wheel_speeds(self, nu=None) -> np.ndarray:
        """Rolling speed of each wheel along its steer direction, m/s (eq 2's s_i)."""
        nu = self.nu if nu is None else nu
        x, y = self.wheels[:, 0], self.wheels[:, 1]
        px = nu[0] - nu[2] * y
        py = nu[1] + nu[2] * x
        return np.cos(self.steer) * px + np.sin(self.steer) * py

    def pose(self) -> tuple[float, float, float]:
        """Platform pose in the world (x m, y m, yaw rad)."""
        q = self.q
        return float(q[0]), float(q[1]), math.atan2(q[3], q[2])

    def axes(self) -> np.ndarray:
        """Axis joint values [rx, lx, rz, lz] (m)."""
        return self.q[self.iq_axes].copy()

    def step(self, u_drive, u_axes, steer_cmd) -> None:
        """Advance one period with drive voltages ``u_drive`` (n,), axis voltages ``u_axes`` (4: rx, lx, rz,
        lz) and steer angle commands ``steer_cmd`` (n, rad). Voltages are clipped to their amplifier ranges;
        non-finite or wrongly shaped input raises :class:`~tfs_kin.errors.InputError`.
        """
        ud = np.asarray(u_drive, dtype=float)
        ua = np.asarray(u_axes, dtype=float)
        cmd = np.asarray(steer_cmd, dtype=float)
        if ud.shape != (self.n,) or ua.shape != (4,) or cmd.shape != (self.n,):
            raise InputError(f"PlanarPlant.step: shapes must be ({self.n},), (4,), ({self.n},)")
        if not (np.isfinite(ud).all() and np.isfinite(ua).all() and np.isfinite(cmd).all()):
            raise InputError("PlanarPlant.step: non-finite command")
        self.step_unchecked(ud, ua, cmd)

    def _reduced(self):
        """Reduced mass-matrix pieces for the current steering, refreshed with the mass matrix."""
        N = self._basis()
        if self._red_key is not N or self._mass_age >= self.mass_every or self._M is None:
            if self._mass_age >= self.mass_every or self._M is None:
                M = self._mass()
                M[np.diag_indices(7)] += self.armature
                self._M = M
                self._mass_age = 0
            k = N.shape[1]
            T = np.zeros((7, k + 4))
            T[:3, :k] = N
            T[3:, k:] = np.eye(4)
            Mri = np.linalg.inv(T.T @ self._M @ T)
            self._P = T @ Mri @ (T.T @ self._M)  # mass-metric projector on the admissible velocities
            self._G = dt_G = T @ Mri @ T.T * self.dt  # generalized force -> admissible velocity change per tick
            self._Gc = dt_G[:, :3]
            self._Ga = dt_G[:, 3:]
            self._red_key = N
        self._mass_age += 1

    def _steer_changed(self) -> None:
        c, sn = np.cos(self.steer), np.sin(self.steer)
        W = np.empty((self.n, 3))
        W[:, 0], W[:, 1], W[:, 2] = c, sn, self._wx * sn - self._wy * c  # wheel rolling Jacobian (n, 3)
        self._W = W
        self._basis()

    def step_unchecked(self, ud: np.ndarray, ua: np.ndarray, cmd: np.ndarray) -> None:
        """:meth:`step` without the input checks (the follow loop validates once, upstream)."""
        lo_d, hi_d = self.sat_drive
        ud = np.minimum(np.maximum(ud, lo_d), hi_d)
        ua = np.minimum(np.maximum(ua, self.sat_lo), self.sat_hi)
        nu = self.nu
        # steering servos (rate limited); a turn re-projects the velocity (lateral tyre impulse, module doc).
        # Fast path: the same command array as last tick, already reached.
        turned = False
        if cmd is not self._cmd or not self._cmd_reached:
            d = (cmd - self.steer + math.pi) % (2.0 * math.pi) - math.pi
            dmax = float(np.abs(d).max())
            if dmax > 1e-12:
                self.steer = self.steer + np.minimum(np.maximum(d, -self._steer_step), self._steer_step)
                self._steer_changed()
                self.slip = float(np.abs(self._A @ nu[:3]).max())
                turned = True
            self._cmd = cmd
            self._cmd_reached = dmax <= self._steer_step
        self._reduced()
        if turned:
            nu = self._P @ nu
        W = self._W
        if self._brake_on:
            # brakes engaged, drives disabled: strong viscous hold on every wheel and axis (assumption:
            # BRAKE_FACTOR times the identified damping), no motor force
            ud = ud * 0.0
            ua = ua * 0.0
            f = -BRAKE_FACTOR * self.b_wheel * (W @ nu[:3])
            tau_ax = -BRAKE_FACTOR * self.b_axes * nu[3:]
            self._brake_on = False
        else:
            f = self.c_wheel * ud - self.b_wheel * (W @ nu[:3])
            tau_ax = self.c_axes * ua - self.b_axes * nu[3:]
        vfull = self._vfull
        vfull[self.iv] = nu
        h = pin.nonLinearEffects(self.model, self.data, self.q, vfull)[self.iv]
        self.bias = h  # Coriolis/centrifugal forces of this step (7,), N / N m: for controllers' compensation
        nu = nu + self._Gc @ (W.T @ f - h[:3]) + self._Ga @ (tau_ax - h[3:])
        # end stops: an axis that would leave its travel is stopped by an inelastic impulse between the
        # carriage and the platform (mass-metric projection with that axis locked: momentum is conserved)
        qa = self.q[self.iq_axes]
        qn = qa + nu[3:] * self.dt
        hit = ((qn < self.lower) & (nu[3:] < 0.0)) | ((qn > self.upper) & (nu[3:] > 0.0))
        if hit.any():
            nu = self._lock(nu, hit)
            self.hit_count += int(hit.sum())
        vfull[self.iv] = nu * self.dt
        q = pin.integrate(self.model, self.q, vfull)
        qa = q[self.iq_axes]
        q[self.iq_axes] = np.minimum(np.maximum(qa, self.lower), self.upper)
        self.hit_limit = hit
        self.rolled = self.rolled + self.dt * (W @ nu[:3])
        self.q = q
        self.nu = nu
        self.u_drive = ud
        self.u_axes = ua
        self.t += self.dt

    def _lock(self, nu: np.ndarray, locked: np.ndarray) -> np.ndarray:
        """Project ``nu`` (mass metric) onto the admissible velocities with the ``locked`` axes at rest."""
        N = self._basis()
        k = N.shape[1]
        free = np.flatnonzero(~locked)
        T = np.zeros((7, k + free.size))
        T[:3, :k] = N
        T[3 + free, k + np.arange(free.size)] = 1.0
        TtM = T.T @ self._M
        return T @ np.linalg.solve(TtM @ T, TtM @ nu)

    def brake(self, engaged: bool = True) -> None:
        """Disable the drives for the next step: zero motor force and, when ``engaged``, the brakes hold."""
        self._brake_on = bool(engaged)

    def full_q(self) -> np.ndarray:
        """Configuration (nq) with the MIWD steer and drive joints set from the servos and rolled distance."""
        q = self.q.copy()
        for i in range(self.n):
            q[self.iq_steer[i]] = math.cos(self.steer[i])
            q[self.iq_steer[i] + 1] = math.sin(self.steer[i])
            ang = self.rolled[i] / WHEEL.radius_m
            q[self.iq_drive[i]] = math.cos(ang)
            q[self.iq_drive[i] + 1] = math.sin(ang)
        return q

    # -------------------------------------------------------------------------------------------------
    def straight_line_model(self):
        """Linear state-space model (A, B) of straight-line motion along base x at the current axis positions.

        State [x_p, x_rx, x_lx, v_p, v_rx, v_lx] (axes relative to the platform), inputs [u_p, u_rx, u_lx] (V,
        all wheels at u_p): ``M3 a = C u - b v`` with M3 the x/rx/lx block of the mass matrix (eq 41/43 of
        the seed written in generalized coordinates). Used to test that the multibody plant and the linear
        model are one physics.
        """
        M = self._mass()
        M[np.diag_indices(7)] += self.armature
        idx = [0, 3, 4]
        M3 = M[np.ix_(idx, idx)]
        Cm = np.diag([self.c_wheel * self.n, self.c_axes[0], self.c_axes[1]])
        Bm = np.diag([self.b_wheel * self.n, self.b_axes[0], self.b_axes[1]])
        Mi = np.linalg.inv(M3)
        A = np.zeros((6, 6))
        A[:3, 3:] = np.eye(3)
        A[3:, 3:] = -Mi @ Bm
        B = np.zeros((6, 3))
        B[3:, :] = Mi @ Cm
        return A, B
