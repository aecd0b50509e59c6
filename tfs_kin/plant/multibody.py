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

Steering: each steer angle follows its command with a bounded rate (``max_steer_rate``) and a bounded
acceleration (``max_steer_accel``), the servo of a MIWD (:func:`.kernels.steer_servo`): the plant's steer
angles keep both limits on every tick whatever they are commanded. The first version limited the rate only,
so a 100 Hz staircase of commands (the ICR inverse once per controller period) started and stopped the
steering within one 1 ms tick (7.2e5 deg/s^2 against the assumed 20 rad/s^2 = 1146 deg/s^2);
``max_steer_accel=math.inf`` restores it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..params import LIMITS, WHEEL
from ..validation import finite_scalar
from . import kernels as K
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
    max_steer_rate : steering servo rate limit, rad/s (default ``LIMITS.steer_rate_rps``).
    max_steer_accel : steering servo acceleration limit, rad/s^2 (default ``LIMITS.steer_accel_rps2``;
        ``math.inf``: rate limit only, the first version's servo).
    q0 : initial configuration (default ``robot.neutral()``).

    State: ``q`` (nq), ``nu`` (7, see module doc), ``steer`` (n,) rad, ``rolled`` (n,) m; the last step's
    ``u_drive``/``u_axes`` after saturation and ``slip`` (lateral speed residual, m/s) are kept for metrics.
    """

    def __init__(self, robot, dt: float = 1e-3, params="walk-calibrated", max_steer_rate=None, q0=None,
                 max_steer_accel=None):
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
        #: ticks between mass-matrix refreshes (it depends on the axis positions only, slowly)
        self.mass_every = 10
        self.max_steer_rate = float(LIMITS.steer_rate_rps if max_steer_rate is None else max_steer_rate)
        self.max_steer_accel = float(LIMITS.steer_accel_rps2 if max_steer_accel is None else max_steer_accel)
        if not (self.max_steer_rate > 0.0 and self.max_steer_accel > 0.0) or math.isnan(self.max_steer_accel):
            raise InputError("PlanarPlant: max_steer_rate and max_steer_accel must be > 0 (inf: unlimited accel)")
        p = self.channels["platform"]
        self.c_wheel = p.force_per_volt_n / self.n
        self.b_wheel = p.damping_n_s_per_m / self.n
        self.sat_drive = p.saturation_v
        ax = [self.channels[a] for a in AXES]
        self.c_axes = np.array([c.force_per_volt_n for c in ax])
        self.b_axes = np.array([c.damping_n_s_per_m for c in ax])
        self.sat_lo = np.array([c.saturation_v[0] for c in ax])
        self.sat_hi = np.array([c.saturation_v[1] for c in ax])
        self.lower = self.model.lowerPositionLimit[self.iq_axes].copy()
        self.upper = self.model.upperPositionLimit[self.iq_axes].copy()
        self.bodies = _rigid_bodies(self.model, robot.neutral(), self.iq_axes)
        # reflected motor/gear inertia: the identified moving mass beyond the rigid links (never negative)
        self.armature = np.zeros(7)
        self.q = robot.neutral() if q0 is None else robot.check_q(q0).copy()
        M = self._mass()
        for k, c in enumerate(ax):
            self.armature[3 + k] = max(0.0, c.mass_kg - M[3 + k, 3 + k])
        self.reset(q0)

    def _params(self) -> None:
        """Parameter arrays of the compiled step (:mod:`.kernels`)."""
        pf = np.zeros(K.N_PF)
        pf[K.PF_DT], pf[K.PF_CW], pf[K.PF_BW] = self.dt, self.c_wheel, self.b_wheel
        pf[K.PF_SD_LO], pf[K.PF_SD_HI] = self.sat_drive
        pf[K.PF_STEER_STEP] = self.max_steer_rate * self.dt
        pf[K.PF_STEER_ACC] = self.max_steer_accel
        pf[K.PF_MASS_EVERY], pf[K.PF_BRAKE], pf[K.PF_PAR_TOL] = self.mass_every, BRAKE_FACTOR, PARALLEL_TOL
        self._pf = pf
        self._pa = np.array([self.c_axes, self.b_axes, self.sat_lo, self.sat_hi, self.lower, self.upper])
        self._iq = self.iq_axes.astype(np.int64)

    # -------------------------------------------------------------------------------------------------
    def reset(self, q0=None, steer=None, nu=None) -> None:
        """Put the plant at ``q0`` (default neutral) with steer angles ``steer`` (default 0), at rest or moving
        with ``nu`` (7,: base twist + axis rates), projected on the twists the steering admits."""
        q = self.robot.neutral() if q0 is None else self.robot.check_q(q0).copy()
        n = self.n
        self._params()  # mass_every / max_steer_rate may have been changed since construction
        # every float state array is a view into one buffer, so that a snapshot is a single copy
        shapes = {"_st": (K.N_ST,), "q": (q.size,), "nu": (7,), "steer": (n,), "rolled": (n,), "_cmd": (2, n),
                  "_Mbuf": (7, 7), "_P": (7, 7), "_G": (7, 7), "_Nbuf": (3, 3), "_A": (n, 3), "_W": (n, 3),
                  "bias": (7,), "u_drive": (n,), "u_axes": (4,)}
        self._buf = np.zeros(sum(int(np.prod(sh)) for sh in shapes.values()))
        off = 0
        for name, sh in shapes.items():
            size = int(np.prod(sh))
            setattr(self, name, self._buf[off : off + size].reshape(sh))
            off += size
        self.q[:] = q
        if steer is not None:
            self.steer[:] = np.asarray(steer, dtype=float).reshape(n)
        self._cmd[0] = self.steer  # the servos at rest on their angles (no command rate to feed forward)
        self._P[:] = np.eye(7)
        self.hit_limit = np.zeros(4, dtype=bool)
        K.steer_changed(self._st, self._pf, self.steer, self.wheels, self._Nbuf, self._A, self._W)
        if nu is not None:
            self._reduced()
            self.nu[:] = self._P @ np.asarray(nu, dtype=float)

    # state views (the compiled step updates the arrays in place)
    @property
    def t(self) -> float:
        return float(self._st[K.ST_T])

    @property
    def slip(self) -> float:
        """Lateral speed residual of the last steering change (m/s)."""
        return float(self._st[K.ST_SLIP])

    @property
    def hit_count(self) -> int:
        return int(self._st[K.ST_HITS])

    @property
    def _N(self) -> np.ndarray:
        return self._Nbuf[:, : int(self._st[K.ST_K])]

    @property
    def _M(self):
        return self._Mbuf if self._st[K.ST_M_VALID] else None

    def state_arrays(self) -> tuple:
        """The arrays of the compiled step, in the order of :func:`tfs_kin.plant.kernels.plant_step` after the
        three commands (a loop compiled with it passes them on). They are updated in place."""
        return (self._st, self._pf, self._pa, self.wheels, self._iq, self.q, self.nu, self.steer, self.rolled,
                self._cmd, self._Mbuf, self._P, self._G, self._Nbuf, self._A, self._W, self.bias, self.u_drive,
                self.u_axes, self.hit_limit, *self.bodies, self.armature)

    def snapshot(self) -> tuple:
        """A copy of the whole state (for :meth:`restore`)."""
        return self._buf.copy(), self.hit_limit.copy()

    def restore(self, snap) -> None:
        """Put the state saved by :meth:`snapshot` back (in place)."""
        self._buf[:] = snap[0]
        self.hit_limit[:] = snap[1]

    def _mass(self) -> np.ndarray:
        """Mass matrix (7, 7) of ``nu`` from Pinocchio's ``crba`` (no armature)."""
        M = pin.crba(self.model, self.data, self.q)
        return M[np.ix_(self.iv, self.iv)]

    def mass_matrix(self, q_axes=None) -> np.ndarray:
        """Mass matrix (7, 7) of ``nu`` with the armature, by the compiled eq 1 of :mod:`.kernels`, at the axis
        values ``q_axes`` (4, m; default the present ones)."""
        qa = self.q[self.iq_axes] if q_axes is None else np.asarray(q_axes, dtype=float)
        return K.mass_matrix(qa, *self.bodies, self.armature)

    def bias_forces(self, nu, q_axes=None) -> np.ndarray:
        """Coriolis/centrifugal generalized forces (7,) of ``nu`` by the compiled eq 2 of :mod:`.kernels`."""
        qa = self.q[self.iq_axes] if q_axes is None else np.asarray(q_axes, dtype=float)
        bm, bc, bS, _, qref = self.bodies
        return K.bias_forces(qa, np.asarray(nu, dtype=float), bm, bc, bS, qref)

    def null_basis(self, steer) -> tuple[np.ndarray, np.ndarray]:
        """``(N, A)`` for steer angles ``steer`` (n, rad): the admissible platform twists N (3, k) and the
        lateral no-slip rows A (n, 3), ``A N = 0`` (module doc). Pure: the plant's state is not changed."""
        N = np.zeros((3, 3))
        A = np.zeros((self.n, 3))
        k = K.null_basis_into(np.asarray(steer, dtype=float), self.wheels, PARALLEL_TOL, N, A)
        return N[:, :k].copy(), A

    def reprojection_jump(self, steer) -> np.ndarray:
        """Velocity change (7,) that steering to ``steer`` (n, rad) at once would cause: ``P' nu - nu`` with P'
        the mass-metric projector on the twists the new angles admit (the lateral tyre impulse, module doc).
        Lets a controller keep the steering from producing impulses its servos cannot absorb."""
        M = self._Mbuf if self._st[K.ST_M_VALID] else self.mass_matrix()
        return K.reprojection_jump(np.asarray(steer, dtype=float), self._st, self._pf, self.nu, M, self.wheels)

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
        K.refresh(self._st, self._pf, self._pa, self.q, self._iq, self._Mbuf, self._P, self._G, self._Nbuf,
                  *self.bodies, self.armature)

    def step_unchecked(self, ud: np.ndarray, ua: np.ndarray, cmd: np.ndarray) -> None:
        """:meth:`step` without the input checks (float arrays of the right shapes): the compiled
        :func:`tfs_kin.plant.kernels.plant_step`."""
        K.plant_step(ud, ua, cmd, *self.state_arrays())

    def brake(self, engaged: bool = True) -> None:
        """Disable the drives for the next step: zero motor force and, when ``engaged``, the brakes hold."""
        self._st[K.ST_BRAKE] = 1.0 if engaged else 0.0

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


def _rigid_bodies(model, q_ref, iq_axes) -> tuple:
    """Body data of eqs 1-2 of :mod:`.kernels` from the Pinocchio model, base at the origin: masses (nb,),
    centres of mass at ``q_ref`` (nb, 3, base frame), their sensitivities to the four axis values (nb, 3, 4),
    the rotational inertias about the vertical through each centre of mass (nb,) and the axis values of
    ``q_ref`` (4,). Raises :class:`~tfs_kin.errors.ModelError` if a body turns with an axis (not prismatic)."""
    q_ref = np.asarray(q_ref, dtype=float).copy()
    q_ref[:4] = (0.0, 0.0, 1.0, 0.0)
    data = model.createData()

    def coms(q):
        pin.forwardKinematics(model, data, q)
        out, rots = [], []
        for j in range(1, model.njoints):
            out.append(data.oMi[j].act(model.inertias[j].lever))
            rots.append(data.oMi[j].rotation.copy())
        return np.array(out), rots

    c_ref, R_ref = coms(q_ref)
    S = np.zeros((len(c_ref), 3, 4))
    for k, iq in enumerate(iq_axes):
        q1 = q_ref.copy()
        q1[iq] += 1.0
        c1, R1 = coms(q1)
        if any(not np.allclose(a, b, atol=1e-12) for a, b in zip(R_ref, R1, strict=True)):
            raise ModelError("PlanarPlant: an axis joint rotates a body; the planar model needs prismatic axes")
        S[:, :, k] = c1 - c_ref
    idx = range(1, model.njoints)
    mass = np.array([model.inertias[j].mass for j in idx])
    izz = np.array([(R @ model.inertias[j].inertia @ R.T)[2, 2] for j, R in zip(idx, R_ref, strict=True)])
    keep = mass > 0.0
    return mass[keep], c_ref[keep], S[keep], izz[keep], q_ref[iq_axes].copy()
