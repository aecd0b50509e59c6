"""WholeBodyTracker: one QP per control tick that moves the platform and the four axes together.

See docs/wholebody.md for the QP written out in full. In short, each tick solves

    minimise    sum_tasks || sqrt(w) (A u - b) ||^2          (beam, platform, posture, smoothness)
    subject to  A_eq u = b_eq                                 (alignment RX = LX, RZ = LZ)
                lo(q, u_prev) <= u <= hi(q, u_prev)           (axis travel with braking, speeds, accelerations)
                G t <= h(u_prev)                              (platform speed, MIWD drive speed/acceleration)

over ``u = [vx, vy, wz, v_rx, v_lx, v_rz, v_lz]``, then passes the platform twist t through the wheels'
``SteeringLimiter`` (re-solving the axes when the wheels cannot realise the twist yet).

Two implementations of one tick: the compiled one (:mod:`tfs_kin.wholebody.kernels`, used whenever
``fast_path`` is True) and the generic one (:meth:`WholeBodyTracker._step_reference`: the task and constraint
objects called one by one, Pinocchio kinematics), which is its reference in the tests and runs for custom task
objects or without numba.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..params import GEOMETRY, LIMITS, WHEEL, AxisLimits
from ..validation import finite_array, finite_scalar
from . import kernels as K
from .constraints import Alignment, AxisBoxLimits, PlatformLimits, Steering
from .context import TickContext
from .layout import NU, NZ, Layout
from .solvers import DaqpBackend, make_backend
from .tasks import BeamTask, PlatformTask, PostureTask, SmoothnessTask

#: fallback modes, in order of severity
MODES = ("ok", "relaxed", "braking")


@dataclass(frozen=True)
class TrackerStatus:
    """What the last :meth:`WholeBodyTracker.step` did.

    ``mode``: "ok" (QP solved as posed), "relaxed" (the alignment drift correction was limited to what the
    axis limits allow, or the first solver failed and DAQP solved it), "braking" (hard constraints conflicted
    or no solver succeeded: every channel decelerates at its limit, alignment kept). ``steering_limited``: the
    wheels could not realise the requested twist this tick (the axes were re-solved). ``target_reachable``:
    the joint target lies inside the axes' image-plane workspace at the present platform pose.
    ``image_error_m``: (x, z) offset of the target from the detector centre before the tick (m).
    ``platform_error``: (standoff m, lateral m, heading rad) before the tick. ``message``: reason of a fallback.
    """

    mode: str
    steering_limited: bool
    target_reachable: bool
    image_error_m: tuple[float, float]
    platform_error: tuple[float, float, float]
    message: str


_ZERO3 = (0.0, 0.0, 0.0)
_ndarray = np.ndarray
_SHAPE3 = (3,)
_f64 = np.float64
_F64_DTYPE = np.dtype(np.float64)  # the descriptor of ordinary float64 arrays (an identity test is cheapest)
_STRIDE = (8,)


def _floats3(value) -> tuple[float, float, float]:
    """Three plain floats from a sequence or array of 3 real numbers (ValueError/TypeError otherwise: ``None``,
    a scalar, a wrong length, a string or a complex number -- never silently cast to its real part)."""
    if type(value) is _ndarray:
        value = value.tolist()
    a, b, c = value
    if isinstance(a, complex) or isinstance(b, complex) or isinstance(c, complex):
        raise TypeError("complex")
    return (float(a), float(b), float(c))


def _vec3(value, buf: np.ndarray) -> np.ndarray:
    """``value`` itself when it is a contiguous float64 (3,) array (what the kernels take), else ``buf`` filled
    with its three numbers through :func:`_floats3` (TypeError/ValueError when it is not 3 real numbers,
    ``None`` included: the caller maps the optional velocities' None to zeros itself)."""
    if type(value) is _ndarray and value.dtype is _F64_DTYPE and value.shape == _SHAPE3 and value.strides == _STRIDE:
        return value
    buf[0], buf[1], buf[2] = _floats3(value)
    return buf


def _as_q(q, nq: int) -> np.ndarray:
    """``q`` as a contiguous float64 (nq,) array; InputError for a wrong shape, non-numbers or complex values."""
    if not (type(q) is _ndarray and q.dtype is _F64_DTYPE and q.flags.c_contiguous):
        if np.iscomplexobj(q):
            raise InputError(f"WholeBodyTracker.step: q must be real numbers, got {np.asarray(q).dtype} values")
        try:
            q = np.ascontiguousarray(q, dtype=_f64)
        except (TypeError, ValueError):
            raise InputError(f"WholeBodyTracker.step: q must be {nq} numbers, got {q!r}") from None
    if q.shape != (nq,):
        raise InputError(f"WholeBodyTracker.step: q must have shape ({nq},), got {q.shape}")
    return q


def _value_error(q, named) -> InputError:
    """The InputError of inputs that are not finite or beyond :data:`MAX_INPUT_ABS` (one message for both
    paths): ``named`` = [(name, 3 floats), ...]."""
    bad_nan = [n for n, val in named if not all(map(math.isfinite, val))]
    q_finite = bool(np.all(np.isfinite(q)))
    if bad_nan or not q_finite:
        return InputError(f"WholeBodyTracker.step: NaN or infinite values in {', '.join(bad_nan or ['q'])}")
    big = [n for n, val in named if not all(map(_in_range, val))]
    if not float(np.max(np.abs(q))) <= MAX_INPUT_ABS:
        big.append("q")
    return InputError(
        f"WholeBodyTracker.step: {', '.join(big)} out of range (|value| > {MAX_INPUT_ABS:g} in SI units: "
        "a units or sensor error)"
    )


#: sane range of the time step (s): below it the braking curves lose their meaning in float64 (a dt of 1e-200
#: underflows a dt^2), above it a "tick" is no longer a control period
DT_RANGE_S = (1e-5, 1.0)
#: sane magnitude of every position, angle and velocity input (SI): beyond it an input is a units or sensor
#: error, and sums and squares of such values overflow float64 (InputError "out of range")
MAX_INPUT_ABS = K.MAX_INPUT_ABS


def _in_range(x: float) -> bool:
    """-MAX_INPUT_ABS <= x <= MAX_INPUT_ABS (False for NaN)."""
    return -MAX_INPUT_ABS <= x <= MAX_INPUT_ABS


def _check_dt(dt) -> float:
    """The control period as a float: a real number (not a bool, not a string), finite, in :data:`DT_RANGE_S`."""
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
        raise InputError(f"dt: expected a real number of seconds, got {dt!r}")
    x = float(dt)
    lo, hi = DT_RANGE_S
    if not (math.isfinite(x) and lo <= x <= hi):
        raise InputError(f"dt: must be a finite period in [{lo:g}, {hi:g}] s, got {dt!r}")
    return x


def _travel_overrides(travel_m) -> list[tuple[float | None, float | None]]:
    """Per-axis (lo, hi) overrides (rx, lx, rz, lz; None = keep) from ``travel_m`` = {axis: (lo, hi)} or None."""
    names = ("rx", "lx", "rz", "lz")
    out: list[tuple[float | None, float | None]] = [(None, None)] * 4
    if travel_m is None:
        return out
    if not isinstance(travel_m, Mapping):
        raise InputError(f"travel_m: expected a dict {{axis: (lo, hi)}} in m, got {travel_m!r}")
    for key, pair in travel_m.items():
        if key not in names:
            raise InputError(f"travel_m: unknown axis {key!r}; axes: {', '.join(names)}")
        if isinstance(pair, (str, bytes)) or not isinstance(pair, (Sequence, np.ndarray)) or len(pair) != 2:
            raise InputError(f"travel_m[{key!r}]: expected a (lo, hi) pair in m, got {pair!r}")
        out[names.index(key)] = (
            finite_scalar(pair[0], f"travel_m[{key}] lower"),
            finite_scalar(pair[1], f"travel_m[{key}] upper"),
        )
    return out


def _channel_terms(channel) -> dict:
    """saturation_accel_mps2 = C u_sat / m and damping_per_s = b / m of a channel model (none: unused)."""
    if channel is None:
        return {}
    try:
        mass = float(channel.mass_kg)
        usat = min(abs(float(channel.saturation_v[0])), abs(float(channel.saturation_v[1])))
        c = float(channel.force_per_volt_n) / mass
        b = float(channel.damping_n_s_per_m) / mass
    except (AttributeError, TypeError, ValueError, IndexError, ZeroDivisionError) as exc:
        raise InputError(f"drive_channel: not a channel model ({exc})") from None
    return {"saturation_accel_mps2": c * usat, "damping_per_s": b}


class WholeBodyTracker:
    """Whole-body differential-IK QP for the TFS (SPEC sections 6 and 11).

    Parameters
    ----------
    tfs : tfs_kin.robots.Robot
        TFS model from :func:`tfs_kin.load_tfs`.
    dt : float
        Control period, s (1 kHz default): a real number (not a bool or a string) in :data:`DT_RANGE_S`
        ([1e-5, 1] s), else InputError.
    solver : str
        ``"daqp"`` (default: measured fastest, exact active set), ``"kkt"``, ``"osqp"`` (persistent instance)
        or ``"qpsolvers:<name>"``; see :mod:`tfs_kin.wholebody.solvers`.
    beam, platform, posture, smoothness : task objects or None
        Override the default tasks (see :mod:`tfs_kin.wholebody.tasks`).
    limits : tfs_kin.params.AxisLimits
        Speed/acceleration figures (defaults: ``params.LIMITS``; anything else: InputError). Axis travel is
        the model's joint range shrunk by ``limits.soft_limit_margin_m`` at each end.
    travel_m : dict or None
        Optional per-axis travel override ``{"rx": (lo, hi), ...}`` (m), inside the model's joint range (the
        hard limits; the soft margin may be used up). InputError for anything else: not a dict, an unknown
        axis, not a (lo, hi) pair, beyond the joint range, lower >= upper, pair travels that do not overlap.
    steering : bool or "auto"
        Pass the platform twist through ``tfs_kin.wheels.SteeringLimiter`` (True, default: required, ModelError
        when the wheels module is missing; "auto": only when it is importable; False: platform-only
        kinematics, the wheel joints get zero velocity and :attr:`last_wheels` stays None).
    standoff_m : float
        Chest standoff from the laser along the laser line when on station (m).
    drive_channel : object or None
        A platform channel model ``m x'' + b x' = C u`` (attributes ``mass_kg``, ``force_per_volt_n``,
        ``damping_n_s_per_m``, ``saturation_v`` = (lo, hi) V, as ``tfs_kin.dynamics.channel_parameters()``
        returns) whose saturation bounds the platform acceleration, ``|a + b v| <= C u_sat``. None (default):
        the MIWD drive speed/acceleration limits alone (see docs: the seed's identified platform fit is a
        closed-loop model whose top speed C u_sat / b = 0.57 m/s is below the planning speed).

    Attributes
    ----------
    fast_path : bool
        The compiled tick is in use; set it False to force the generic path (``fast_path_reason`` says why it
        is False after construction: numba missing, custom task objects, or a model the closed-form kinematics
        does not fit).
    unconstrained_shortcut : bool
        See the property.
    """

    def __init__(
        self,
        tfs,
        dt: float = 0.001,
        solver: str = "daqp",
        *,
        beam: BeamTask | None = None,
        platform: PlatformTask | None = None,
        posture: PostureTask | None = None,
        smoothness: SmoothnessTask | None = None,
        limits: AxisLimits = LIMITS,
        travel_m: dict | None = None,
        steering: bool | str = True,
        standoff_m: float = GEOMETRY.nominal_standoff_m,
        drive_channel=None,
    ):
        self.dt = _check_dt(dt)
        if getattr(tfs, "kind", None) != "tfs" or not hasattr(tfs, "model"):
            raise ModelError(f"WholeBodyTracker: expected a TFS Robot from tfs_kin.load_tfs(), got {tfs!r}")
        self.robot = tfs
        self.model = tfs.model
        self.data = self.model.createData()
        self.layout = lay = Layout.from_robot(tfs)
        self._fid_src = tfs.frame_id("xray_source")
        self._fid_det = tfs.frame_id("xray_detector")
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

        # --- geometry at the home configuration (base at the world origin) -------------------------------
        q0 = tfs.neutral()
        pin.framesForwardKinematics(self.model, self.data, q0)
        laser = self.data.oMf[tfs.frame_id("laser")]
        standoff_m = finite_scalar(standoff_m, "standoff_m", positive=True)
        offset = laser.translation[:2] + standoff_m * laser.rotation[:2, 0]
        det = self.data.oMf[self._fid_det].translation
        self._det_offset = np.array([det[0] - q0[lay.axis_q[1]], det[2] - q0[lay.axis_q[3]]])

        # --- limits -----------------------------------------------------------------------------------
        if not isinstance(limits, AxisLimits):
            raise InputError(f"limits must be a tfs_kin.params.AxisLimits (e.g. params.LIMITS), got {limits!r}")
        lo = self.model.lowerPositionLimit[lay.axis_q].astype(float)
        hi = self.model.upperPositionLimit[lay.axis_q].astype(float)
        self.hard_travel_m = (lo.copy(), hi.copy())
        margin = finite_scalar(limits.soft_limit_margin_m, "limits.soft_limit_margin_m", nonnegative=True)
        lo = lo + margin
        hi = hi - margin
        for i, (a, b) in enumerate(_travel_overrides(travel_m)):
            lo[i] = lo[i] if a is None else a
            hi[i] = hi[i] if b is None else b
        hard_lo, hard_hi = self.hard_travel_m
        for i, name in enumerate(("rx", "lx", "rz", "lz")):
            if not hard_lo[i] <= lo[i] < hi[i] <= hard_hi[i] and lo[i] < hi[i]:
                raise InputError(
                    f"travel_m[{name!r}] = ({lo[i]}, {hi[i]}) m exceeds the model's joint range "
                    f"[{hard_lo[i]}, {hard_hi[i]}] m: the travel must lie inside the hard limits"
                )
        vmax = self.model.velocityLimit[lay.axis_v].astype(float)
        speed = np.minimum(vmax, [limits.horizontal_speed_mps] * 2 + [limits.vertical_speed_mps] * 2)
        accel = np.array([limits.horizontal_accel_mps2] * 2 + [limits.vertical_accel_mps2] * 2)
        self.axis_limits = AxisBoxLimits(lo, hi, speed, accel)
        self.platform_limits = PlatformLimits(
            wheel_xy=tfs.miwd_positions(),
            speed_mps=limits.platform_speed_mps,
            yaw_rate_rps=limits.platform_yaw_rate_rps,
            accel_mps2=limits.platform_accel_mps2,
            yaw_accel_rps2=limits.platform_yaw_accel_rps2,
            drive_speed_mps=limits.drive_speed_mps,
            drive_accel_mps2=limits.drive_accel_mps2,
            **_channel_terms(drive_channel),
        )
        self.limits = limits
        self._wheel_xy = [(float(a), float(b)) for a, b in self.platform_limits.wheel_xy]
        self.alignment = Alignment(self.dt)

        # --- tasks --------------------------------------------------------------------------------------
        mid = 0.5 * (self.axis_limits.lower_m + self.axis_limits.upper_m)
        self.beam = beam if beam is not None else BeamTask()
        self.platform = platform if platform is not None else PlatformTask(offset)
        self.posture = posture if posture is not None else PostureTask(mid)
        self.smoothness = smoothness if smoothness is not None else SmoothnessTask()
        self._tasks = (self.beam, self.platform, self.posture, self.smoothness)
        n_rows = sum(t.n_rows for t in self._tasks)
        self._A = np.zeros((n_rows, NU))
        self._b = np.zeros(n_rows)
        self._slices = []
        r = 0
        for t in self._tasks:
            self._slices.append((t, slice(r, r + t.n_rows)))
            r += t.n_rows

        # --- constraints and solver ---------------------------------------------------------------------
        g_plat = self.platform_limits.rows()
        self._G = np.zeros((g_plat.shape[0], NZ))
        self._G[:, :3] = g_plat
        # one workspace shared by both paths and the back-end (layout: tfs_kin.wholebody.kernels):
        # H, g, packed bounds bl = [zlo; -BIG], bu = [zhi; h], then the tick state (u of the last tick, ...)
        m = g_plat.shape[0]
        self._m = m
        self._W = W = np.zeros(K.w_size(m))
        self._st = st = K.w_state(m)
        self._bl = W[K.W_BL : K.W_BL + NZ + m]
        self._bu = W[K.W_BL + NZ + m : K.W_BL + 2 * (NZ + m)]
        self._bl[NZ:] = -1e30
        self._u = W[st + K.S_U : st + K.S_U + NU]  # the decision of the last tick (u_prev of the next)
        self._zlo, self._zhi, self._h = self._bl[:NZ], self._bu[:NZ], self._bu[NZ:]
        self.solver_name = solver
        self.backend = make_backend(solver, NZ, self._G)
        self._rescue = self.backend if isinstance(self.backend, DaqpBackend) else DaqpBackend(NZ, self._G)
        self._Nneg = -Alignment.N  # A (-N): then H = (A(-N))^T (A(-N)) and g = (A(-N))^T b, one product each

        if steering not in (True, False, "auto"):
            raise InputError(f"steering must be True, False or 'auto', got {steering!r}")
        self.steering = Steering(tfs, self.dt, limits, required=steering is True) if steering else None
        if self.steering is not None and not self.steering.available:
            self.steering = None

        self._ctx = TickContext(self.dt)
        self._cols = lay.u_cols
        self._select = np.zeros((lay.nv, NU))  # v -> u column selection
        self._select[lay.u_cols, np.arange(NU)] = 1.0
        self._Js = np.zeros((3, NU))
        self._Jd = np.zeros((3, NU))
        self._axis_q = [int(i) for i in lay.axis_q]
        self._steer_q = [int(i) for i in lay.steer_q]
        self._steer_v = [int(i) for i in lay.steer_v]
        self._drive_v = [int(i) for i in lay.drive_v]
        # task rows: constant-row tasks write A once; H is rebuilt each tick when some task's rows vary
        self._fills = [(t.fill, self._A[sl], self._b[sl]) for t, sl in self._slices]
        var = [np.arange(sl.start, sl.stop) for t, sl in self._slices if not t.constant_rows]
        self._var_rows = np.concatenate(var) if var else np.zeros(0, dtype=int)
        self._AN = np.zeros((n_rows, NZ))
        self._Hbuf = np.zeros((NZ, NZ))
        self._H = None
        self._q_shape = (lay.nq,)
        # general rows G t <= h: constant h except the wheel-acceleration rows, h_acc = h0_acc + G_acc p
        n_w = len(self.platform_limits.wheel_xy)
        self._h[:] = self.platform_limits.rhs(np.zeros(3), g_plat, self.dt)
        acc = slice(8 + 8 * n_w, 8 + 16 * n_w)
        self._G_acc = np.ascontiguousarray(g_plat[acc])
        self._h_acc = self._h[acc]
        self._h0_acc = self._h_acc.copy()
        self._g = np.zeros(NZ)
        self._radius = float(WHEEL.radius_m)
        self.last_wheels = None
        self._status_raw = ("ok", False, True, (0.0, 0.0), (0.0, 0.0, 0.0), "")
        self._status_fast = False
        self.counts = dict.fromkeys(MODES, 0)
        self.counts["steering_limited"] = 0
        self.counts["unreachable"] = 0
        self._in_buf = np.zeros((4, 3))  # copies of inputs that are not float64 (3,) arrays
        self._zero3 = np.zeros(3)
        self._no_wheels = np.zeros(0)
        self.fast_path, self.fast_path_reason = self._init_kernels(tfs, g_plat)

    # ------------------------------------------------------------------------------------------------------
    def _init_kernels(self, tfs, g_plat) -> tuple[bool, str]:
        """Constants of the compiled tick (:mod:`tfs_kin.wholebody.kernels`); (False, reason) when the generic
        path must run instead: numba missing, task objects other than the stock classes, or a model whose
        source/detector kinematics is not the planar + prismatic chain the closed form assumes (checked
        against Pinocchio on random configurations, 1e-11 m)."""
        if not K.HAVE_NUMBA:
            return False, "numba unavailable (or TFS_KIN_NO_JIT set): generic path"
        stock = (
            (self.beam, BeamTask),
            (self.platform, PlatformTask),
            (self.posture, PostureTask),
            (self.smoothness, SmoothnessTask),
        )
        if any(type(t) is not cls for t, cls in stock):
            return False, "custom task objects: generic path"
        lay, model, data = self.layout, self.model, self.data
        # constant offsets c_f and axis directions a_fj in base_link: the base at the origin, axes at 0
        qz = tfs.neutral().copy()
        r = lay.root_q
        qz[r : r + 4] = (0.0, 0.0, 1.0, 0.0)
        qz[lay.axis_q] = 0.0
        pin.framesForwardKinematics(model, data, qz)
        kin = np.zeros((2, 5, 3))
        for f, fid in enumerate((self._fid_src, self._fid_det)):
            kin[f, 0] = data.oMf[fid].translation
            jac = pin.computeFrameJacobian(model, data, qz, fid, self._lwa)
            kin[f, 1:] = jac[:3, lay.axis_v].T
        ac = np.vstack((self.platform._a, self.posture._a, self.smoothness._a))
        anc = ac @ self._Nneg
        hc = anc.T @ anc
        n_w = len(self.platform_limits.wheel_xy)
        blocks = [kin.ravel(), ac.ravel(), anc.ravel(), hc.ravel(), g_plat.ravel(), self._bu[NZ:].copy()]
        offsets = np.cumsum([K.P_SIZE] + [len(x) for x in blocks[:-1]])
        P = np.zeros(K.P_SIZE + sum(len(x) for x in blocks))
        for off, blk in zip(offsets, blocks, strict=True):
            P[off : off + len(blk)] = blk
        al, pl, beam, plat, post = self.axis_limits, self.platform_limits, self.beam, self.platform, self.posture
        P[K.P_DT] = self.dt
        P[K.P_BEAM_SW] = beam._sw
        P[K.P_BEAM_K] = min(beam.gain * self.dt, 1.0) / self.dt
        P[K.P_BEAM_MAX] = beam.max_correction_mps
        P[K.P_PLAT_D : K.P_PLAT_D + 2] = plat._d
        P[K.P_PLAT_SW : K.P_PLAT_SW + 3] = plat._w_list
        P[K.P_PLAT_GAIN], P[K.P_PLAT_HGAIN] = plat.gain, plat.heading_gain
        P[K.P_POST_GAIN] = post.gain
        P[K.P_POST_SW : K.P_POST_SW + 4] = post._w_list
        P[K.P_POST_MID : K.P_POST_MID + 4] = post._mid_list
        P[K.P_SMOOTH_SW] = self.smoothness._sw
        P[K.P_AX_LO : K.P_AX_LO + 4] = al._lo
        P[K.P_AX_HI : K.P_AX_HI + 4] = al._hi
        P[K.P_AX_V : K.P_AX_V + 4] = al._v
        P[K.P_AX_A : K.P_AX_A + 4] = al._a
        P[K.P_PL_SAT], P[K.P_PL_DAMP] = pl.saturation_accel_mps2, pl.damping_per_s
        P[K.P_PL_ACC], P[K.P_PL_SPEED] = pl.accel_mps2, pl.speed_mps
        P[K.P_PL_YAW_ACC], P[K.P_PL_YAW_RATE] = pl.yaw_accel_rps2, pl.yaw_rate_rps
        P[K.P_INV_RADIUS] = 1.0 / self._radius
        P[K.P_SHORTCUT] = 1.0 if getattr(self.backend, "shortcut", False) else 0.0
        ints = np.zeros(K.I_STEER + 3 * n_w, dtype=np.int64)
        ints[K.I_ROOT_Q] = r
        ints[K.I_AXIS_Q : K.I_AXIS_Q + 4] = lay.axis_q
        ints[K.I_U_COLS : K.I_U_COLS + NU] = lay.u_cols
        ints[K.I_M], ints[K.I_ACC0], ints[K.I_NW] = self._m, 8 + 8 * n_w, n_w
        ints[K.I_OFF_KIN : K.I_OFF_H0 + 1] = offsets
        ints[K.I_N_CONST] = ac.shape[0]
        ints[K.I_STEER : K.I_STEER + 3 * n_w] = np.concatenate((lay.steer_q, lay.steer_v, lay.drive_v))
        self._P, self._I = P, ints
        self._Hk = self._W[K.W_H : K.W_H + NZ * NZ].reshape(NZ, NZ)
        self._gk = self._W[K.W_G : K.W_G + NZ]
        # the closed form must reproduce Pinocchio on this model (else: generic path)
        rng = np.random.default_rng(0)
        out = np.empty((2, 4, NU))
        lo, hi = self.hard_travel_m
        worst = 0.0
        for _ in range(8):
            q = tfs.neutral().copy()
            yaw = rng.uniform(-np.pi, np.pi)
            q[r : r + 4] = (*rng.uniform(-5.0, 5.0, 2), math.cos(yaw), math.sin(yaw))
            q[lay.axis_q] = rng.uniform(lo, hi)
            K.kinematics(q, P, ints, out)
            pin.framesForwardKinematics(model, data, q)
            for f, fid in enumerate((self._fid_src, self._fid_det)):
                jac = pin.computeFrameJacobian(model, data, q, fid, self._lwa)[:3, lay.u_cols]
                worst = max(worst, float(np.abs(out[f, 0, :3] - data.oMf[fid].translation).max()))
                worst = max(worst, float(np.abs(out[f, 1:] - jac).max()))
        if not worst <= 1e-11:
            return False, f"closed-form kinematics differs from Pinocchio by {worst:.3g} on this model: generic path"
        return True, ""

    @property
    def unconstrained_shortcut(self) -> bool:
        """True when the compiled tick takes the unconstrained minimiser without calling the solver whenever it
        satisfies every inequality (then it is the QP's unique solution). On for "daqp" and "kkt"; off for the
        other back-ends, so that "osqp"/"qpsolvers:*" really run their solver every tick. Settable."""
        return self.fast_path and bool(self._P[K.P_SHORTCUT])

    @unconstrained_shortcut.setter
    def unconstrained_shortcut(self, on: bool) -> None:
        if self.fast_path:
            self._P[K.P_SHORTCUT] = 1.0 if on else 0.0

    @property
    def last_twist(self) -> np.ndarray:
        """Platform twist (vx, vy, wz) of the last tick, base frame (m/s, m/s, rad/s); a copy."""
        return self._u[:3].copy()

    # ------------------------------------------------------------------------------------------------------
    def reset(self, velocity=None, q=None) -> None:
        """Forget the previous command. ``velocity``: the present motion, either the decision u (7,) or a model
        velocity (nv,) (platform twist in the base frame + axis rates); default at rest. ``q``: when given, the
        wheel limiter restarts at rest with the steer angles of this configuration.

        The velocity must lie within every velocity limit the tracker enforces (the axis speeds, the platform
        speed ``hypot(vx, vy)``, yaw rate and MIWD drive speeds, 1e-9 relative tolerance), else InputError:
        from a state beyond them no command could be both within the speed limits and within the acceleration
        limits of that state."""
        u = np.zeros(NU)
        if velocity is not None:
            if np.iscomplexobj(velocity):
                raise InputError("reset: velocity must be real numbers")
            vel = finite_array(velocity, "reset: velocity")
            if vel.shape == (self.layout.nv,):
                u = vel[self.layout.u_cols]
            elif vel.shape == (NU,):
                u = vel.copy()
            else:
                raise InputError(f"reset: velocity must have shape ({NU},) or ({self.layout.nv},), got {vel.shape}")
            self._check_within_speed_limits(u)
        self._u[:] = u
        self._ctx.u_prev = [float(x) for x in u]
        if q is not None and self.steering is not None:
            qa = self.robot.check_q(q)
            sq = self.layout.steer_q
            self.steering.limiter.reset(np.arctan2(qa[sq + 1], qa[sq]))

    def _check_within_speed_limits(self, u) -> None:
        """InputError naming the first velocity limit the decision ``u`` (7,) exceeds (1e-9 relative)."""
        tol = 1.0 + 1e-9
        al, pl = self.axis_limits, self.platform_limits
        for i, name in enumerate(("rx", "lx", "rz", "lz")):
            if abs(u[3 + i]) > al._v[i] * tol:
                raise InputError(f"reset: {name} velocity {u[3 + i]} m/s beyond its speed limit {al._v[i]} m/s")
        if math.hypot(u[0], u[1]) > pl.speed_mps * tol:
            raise InputError(
                f"reset: platform speed {math.hypot(u[0], u[1])} m/s beyond its limit {pl.speed_mps} m/s"
            )
        if abs(u[2]) > pl.yaw_rate_rps * tol:
            raise InputError(f"reset: platform yaw rate {u[2]} rad/s beyond its limit {pl.yaw_rate_rps} rad/s")
        vx, vy, wz = float(u[0]), float(u[1]), float(u[2])
        wheel = max(math.hypot(vx - wz * wy, vy + wz * wx) for wx, wy in self._wheel_xy)  # |M_i t|
        if wheel > pl.drive_speed_mps * tol:
            raise InputError(f"reset: the twist drives a MIWD at {wheel} m/s, beyond {pl.drive_speed_mps} m/s")

    def nominal_torso(self, q) -> tuple[float, float, float]:
        """Torso pose (x, y, yaw) in the world that configuration ``q`` is on station for (m, m, rad).

        The torso point lies ``standoff_m`` along the laser line from the laser origin; its yaw is the platform's.
        InputError when the planar joint's (cos, sin) is not of unit length (same test as :meth:`step`).
        """
        q = self.robot.check_q(q)
        r = self.layout.root_q
        c, s = float(q[r + 2]), float(q[r + 3])
        if abs(c * c + s * s - 1.0) > 1e-6:
            raise InputError(f"nominal_torso: planar joint (cos, sin) not unit length ({c}, {s})")
        return self.platform.torso_for(float(q[r]), float(q[r + 1]), math.atan2(q[r + 3], q[r + 2]))

    @property
    def status(self) -> TrackerStatus:
        """:class:`TrackerStatus` of the last step."""
        raw = self._status_raw
        img = raw[3]
        if self._status_fast:  # the compiled tick left its scalars in the workspace
            W, st, ctx = self._W, self._st, self._ctx
            img = (float(W[st + K.S_EX]), float(W[st + K.S_EZ]))
            ctx.base_xy = (float(W[st + K.S_X]), float(W[st + K.S_Y]))
            ctx.cos, ctx.sin, ctx.yaw = float(W[st + K.S_C]), float(W[st + K.S_S]), float(W[st + K.S_YAW])
            ctx.torso = tuple(W[st + K.S_TORSO : st + K.S_TORSO + 3].tolist())
        perr = raw[4] if raw[4] is not None else self.platform.errors(self._ctx)
        return TrackerStatus(raw[0], raw[1], raw[2], img, perr, raw[5])

    def report(self) -> dict:
        """Counts of ticks per mode ("ok", "relaxed", "braking") and of steering-limited / unreachable ticks."""
        return dict(self.counts)

    # ------------------------------------------------------------------------------------------------------
    def _update_hessian(self) -> None:
        """H = (A N)^T (A N) + eps I (every tick when a task's rows depend on the state, else once)."""
        if self._H is None:
            # from now on constant-row tasks only refresh b
            self._fills = [
                (t.fill, None if t.constant_rows else self._A[sl], self._b[sl]) for t, sl in self._slices
            ]
        AN = np.dot(self._A, self._Nneg, out=self._AN)
        self._H = np.dot(AN.T, AN, out=self._Hbuf)

    def step(self, q, joint_target, torso, joint_velocity=None, torso_velocity=None) -> np.ndarray:
        """One control tick: the velocity (nv,) to apply for ``dt`` (``pin.integrate(model, q, v * dt)``).

        ``joint_target`` (x, y, z) m and ``torso`` (x, y, yaw) m, rad are world-frame targets at the present
        time; ``joint_velocity`` (m/s) and ``torso_velocity`` (m/s, m/s, rad/s) are their world-frame rates, used
        as feed-forward (None: 0). The returned v holds the platform twist in the base frame (the planar joint's
        convention), the axis rates, and the steer/drive rates of the wheel commands in :attr:`last_wheels`.
        Alignment equalities and every limit hold; see :attr:`status` for fallbacks. InputError on bad input:
        ``joint_target``/``torso`` not 3 real numbers (``None`` included), ``q`` of the wrong shape or complex,
        NaN/inf, an entry beyond :data:`MAX_INPUT_ABS` (1e6 SI units: "out of range"), a non-unit (cos, sin).
        """
        if not self.fast_path:
            return self._step_reference(q, joint_target, torso, joint_velocity, torso_velocity)
        # --- inputs (validated here once; range and the unit (cos, sin) inside the kernel) -----------------
        q = _as_q(q, self.layout.nq)
        # float64 (3,) arrays go to the kernel as they are (the common case); anything else is copied
        jt, tor, jv, tv = joint_target, torso, joint_velocity, torso_velocity
        arr, f64, s3, s8 = _ndarray, _F64_DTYPE, _SHAPE3, _STRIDE
        try:
            if not (type(jt) is arr and jt.dtype is f64 and jt.shape == s3 and jt.strides == s8):
                jt = _vec3(jt, self._in_buf[0])
            if not (type(tor) is arr and tor.dtype is f64 and tor.shape == s3 and tor.strides == s8):
                tor = _vec3(tor, self._in_buf[1])
            if jv is None:
                jv = self._zero3
            elif not (type(jv) is arr and jv.dtype is f64 and jv.shape == s3 and jv.strides == s8):
                jv = _vec3(jv, self._in_buf[2])
            if tv is None:
                tv = self._zero3
            elif not (type(tv) is arr and tv.dtype is f64 and tv.shape == s3 and tv.strides == s8):
                tv = _vec3(tv, self._in_buf[3])
        except (TypeError, ValueError):
            self._bad_shape(joint_target, torso, joint_velocity, torso_velocity)
        W, P, ints = self._W, self._P, self._I
        code = K.assemble(q, jt, tor, jv, tv, P, ints, W)
        if code < 0:
            self._bad_value(code, q, (jt, tor, jv, tv))
        mode, message = "ok", ""
        if code & K.RELAXED:
            mode, message = "relaxed", "alignment drift correction limited by the axis limits"
        solved = True
        if code & K.CONFLICT:
            mode, message = "braking", "hard limits conflict (a state that cannot stop within its limits)"
            solved = False
        elif not code & K.SOLVED:
            z, ok, fail = self._solve(self._Hk, self._gk)
            if fail:
                mode, message = fail
            if not (ok and K.expand(np.ascontiguousarray(z, dtype=_f64), W, self._m)):
                mode, message, solved = "braking", "no QP solver succeeded", False
        u = self._u
        if not solved:
            u[:] = self._brake(u.tolist())
        # --- wheels and output --------------------------------------------------------------------------
        v = np.zeros(self.layout.nv)
        if self.steering is not None:
            states, achieved = self.steering.limiter.step(tuple(u[:3].tolist()))
            self.last_wheels = states
            flags = K.finish(
                q, W, P, ints, np.asarray(achieved, dtype=_f64), np.asarray(states.angles, dtype=_f64),
                np.asarray(states.speeds, dtype=_f64), True, solved, v,
            )
        else:
            flags = K.finish(q, W, P, ints, self._zero3, self._no_wheels, self._no_wheels, False, solved, v)
        steering_limited, reachable = bool(flags & K.STEERING_LIMITED), bool(flags & K.REACHABLE)
        self._status_raw = (mode, steering_limited, reachable, None, None, message)
        self._status_fast = True
        counts = self.counts
        counts[mode] += 1
        if steering_limited:
            counts["steering_limited"] += 1
        if not reachable:
            counts["unreachable"] += 1
        return v

    def _bad_shape(self, joint_target, torso, joint_velocity, torso_velocity):
        raise InputError(
            "WholeBodyTracker.step: joint_target, torso, joint_velocity and torso_velocity must be 3 numbers "
            f"each, got {joint_target!r}, {torso!r}, {joint_velocity!r}, {torso_velocity!r}"
        ) from None

    def _bad_value(self, code: int, q: np.ndarray, vals):
        """The InputError of a kernel's negative return code (same messages as the generic path)."""
        if code == K.BAD_ROTATION:
            r = self.layout.root_q
            raise InputError(f"WholeBodyTracker.step: planar joint (cos, sin) not unit length ({q[r + 2]}, {q[r + 3]})")
        names = ("joint_target", "torso", "joint_velocity", "torso_velocity")
        raise _value_error(q, [(n, [float(x) for x in val]) for n, val in zip(names, vals, strict=True)])

    def _step_reference(self, q, joint_target, torso, joint_velocity=None, torso_velocity=None) -> np.ndarray:
        """:meth:`step` on the generic path: the task and constraint objects called one by one (the reference
        of the compiled kernels, and the path for custom task objects or without numba)."""
        lay, ctx, dt = self.layout, self._ctx, self.dt
        # --- inputs -------------------------------------------------------------------------------------
        q = _as_q(q, lay.nq)
        try:
            tgt = _floats3(joint_target)
            tor = _floats3(torso)
            tv = _ZERO3 if joint_velocity is None else _floats3(joint_velocity)
            wv = _ZERO3 if torso_velocity is None else _floats3(torso_velocity)
        except (TypeError, ValueError):
            raise InputError(
                "WholeBodyTracker.step: joint_target, torso, joint_velocity and torso_velocity must be 3 numbers "
                f"each, got {joint_target!r}, {torso!r}, {joint_velocity!r}, {torso_velocity!r}"
            ) from None
        # (a comparison with NaN is False: NaN fails the range test; max() would skip it, so no max() here)
        if not all(map(_in_range, tgt + tor + tv + wv)) or not float(np.max(np.abs(q))) <= MAX_INPUT_ABS:
            names = ("joint_target", "torso", "joint_velocity", "torso_velocity")
            raise _value_error(q, list(zip(names, (tgt, tor, tv, wv), strict=True)))
        r = lay.root_q
        c, s = float(q[r + 2]), float(q[r + 3])
        if abs(c * c + s * s - 1.0) > 1e-6:
            raise InputError(f"WholeBodyTracker.step: planar joint (cos, sin) not unit length ({c}, {s})")

        # --- kinematics ---------------------------------------------------------------------------------
        model, data, cols = self.model, self.data, self._cols
        # computeFrameJacobian runs the forward kinematics of the frame's support and updates data.oMf[frame]
        J_src = pin.computeFrameJacobian(model, data, q, self._fid_src, self._lwa)
        J_det = pin.computeFrameJacobian(model, data, q, self._fid_det, self._lwa)
        ctx.q = q
        ctx.cos, ctx.sin, ctx.yaw = c, s, math.atan2(s, c)
        ctx.base_xy = (float(q[r]), float(q[r + 1]))
        qa = q[self._axis_q].tolist()
        ctx.q_axes = qa
        ctx.p_source = data.oMf[self._fid_src].translation
        ctx.p_detector = data.oMf[self._fid_det].translation
        ctx.J_source = np.dot(J_src[:3], self._select, out=self._Js)  # columns of u, as a product (cheaper)
        ctx.J_detector = np.dot(J_det[:3], self._select, out=self._Jd)
        ctx.target, ctx.torso, ctx.target_velocity, ctx.torso_velocity = tgt, tor, tv, wv
        ctx.u_prev = self._u.tolist()  # the last decision, whichever path computed it

        # --- cost: sum ||A u - b||^2 with u = N z + u0 -------------------------------------------------
        for fill, a_rows, b_rows in self._fills:
            fill(ctx, a_rows, b_rows)
        if self._H is None or self._var_rows.size:
            self._update_hessian()
        H, AN, b = self._H, self._AN, self._b
        dx, dz = (qa[1] - qa[0]) / dt, (qa[3] - qa[2]) / dt  # alignment drift velocities (b_eq)

        # --- box constraints on z -----------------------------------------------------------------------
        u_prev = ctx.u_prev
        alo, ahi = self.axis_limits.bounds_tick(qa, u_prev[3:], dt)
        # a twist the wheels realised outside the speed limits is first brought back inside them
        plo, phi = self.platform_limits.box_tick(self.platform_limits.clip_speed(u_prev), dt)
        mode, message = "ok", ""
        conflict = (
            alo[0] > ahi[0] or alo[1] > ahi[1] or alo[2] > ahi[2] or alo[3] > ahi[3]
            or plo[0] > phi[0] or plo[1] > phi[1] or plo[2] > phi[2]
        )
        zlo, zhi = self._zlo, self._zhi
        if conflict:
            mode, message = "braking", "hard limits conflict (a state that cannot stop within its limits)"
        else:
            zl_h = max(alo[0] - 0.5 * dx, alo[1] + 0.5 * dx)
            zh_h = min(ahi[0] - 0.5 * dx, ahi[1] + 0.5 * dx)
            zl_v = max(alo[2] - 0.5 * dz, alo[3] + 0.5 * dz)
            zh_v = min(ahi[2] - 0.5 * dz, ahi[3] + 0.5 * dz)
            if zl_h > zh_h or zl_v > zh_v:
                # relax the drift correction: close the gap along a braking curve, within the limits (docs)
                dx = self._relaxed_drift(dx, qa[1] - qa[0], alo[0] - ahi[1], ahi[0] - alo[1], 0)
                dz = self._relaxed_drift(dz, qa[3] - qa[2], alo[2] - ahi[3], ahi[2] - alo[3], 2)
                zl_h = max(alo[0] - 0.5 * dx, alo[1] + 0.5 * dx)
                zh_h = min(ahi[0] - 0.5 * dx, ahi[1] + 0.5 * dx)
                zl_v = max(alo[2] - 0.5 * dz, alo[3] + 0.5 * dz)
                zh_v = min(ahi[2] - 0.5 * dz, ahi[3] + 0.5 * dz)
                mode, message = "relaxed", "alignment drift correction limited by the axis limits"
            lo_l = (plo[0], plo[1], plo[2], zl_h, zl_v)
            hi_l = (phi[0], phi[1], phi[2], zh_h, zh_v)
            zlo[:] = lo_l
            zhi[:] = hi_l

        # --- solve --------------------------------------------------------------------------------------
        z = None
        if not conflict:
            # linear term g = (A (-N))^T (b - A u0); wheel-acceleration rows h_acc = h0_acc + G_acc p
            if dx != 0.0 or dz != 0.0:
                u0 = np.array([0.0, 0.0, 0.0, 0.5 * dx, -0.5 * dx, 0.5 * dz, -0.5 * dz])
                g = AN.T @ (b - self._A @ u0)
            else:
                g = np.dot(b, AN, out=self._g)
            h_acc = np.dot(self._G_acc, u_prev[:3], out=self._h_acc)
            h_acc += self._h0_acc
            z, ok, fail = self._solve(H, g)
            if fail:
                mode, message = fail
            if ok:
                z = np.asarray(z, dtype=float)
                zl = z.tolist()
                ok = z.shape == (NZ,) and all(map(math.isfinite, zl))
            if not ok:
                mode, message, z = "braking", "no QP solver succeeded", None
        if z is None:
            u = self._brake(u_prev)
        else:
            # drop solver tolerance from the box (the equalities need no such step)
            z0, z1, z2, z3, z4 = (min(max(zl[i], lo_l[i]), hi_l[i]) for i in range(NZ))
            z[:] = (z0, z1, z2, z3, z4)
            u = [z0, z1, z2, z3 + 0.5 * dx, z3 - 0.5 * dx, z4 + 0.5 * dz, z4 - 0.5 * dz]

        # --- wheels -------------------------------------------------------------------------------------
        steering_limited = False
        if self.steering is not None:
            states, achieved = self.steering.limiter.step((u[0], u[1], u[2]))
            self.last_wheels = states
            ax_, ay_, aw_ = float(achieved[0]), float(achieved[1]), float(achieved[2])
            if max(abs(ax_ - u[0]), abs(ay_ - u[1]), abs(aw_ - u[2])) > 1e-9:
                steering_limited = True
                if z is not None:
                    vh, vv = self._solve_axes(H, g, z, (ax_, ay_, aw_))
                    u[3:] = [vh + 0.5 * dx, vh - 0.5 * dx, vv + 0.5 * dz, vv - 0.5 * dz]
                u[0], u[1], u[2] = ax_, ay_, aw_
        ctx.u_prev = u
        self._u[:] = u

        # --- output -------------------------------------------------------------------------------------
        v = np.zeros(lay.nv)
        v[cols] = u
        if self.last_wheels is not None:
            angles, speeds = self.last_wheels.angles, self.last_wheels.speeds
            inv_dt, inv_r = 1.0 / dt, 1.0 / self._radius
            for k, iq in enumerate(self._steer_q):
                diff = float(angles[k]) - math.atan2(q[iq + 1], q[iq])
                v[self._steer_v[k]] = math.remainder(diff, 2.0 * math.pi) * inv_dt
                v[self._drive_v[k]] = float(speeds[k]) * inv_r

        # --- status (cheap scalars; the TrackerStatus object is built on demand) -----------------------
        pd = ctx.p_detector
        ex = c * (tgt[0] - pd[0]) + s * (tgt[1] - pd[1])
        ez = tgt[2] - pd[2]
        al = self.axis_limits
        reachable = (
            al._lo[1] <= ex + qa[1] <= al._hi[1] and al._lo[3] <= ez + qa[3] <= al._hi[3]
        )
        self._status_raw = (mode, steering_limited, reachable, (float(ex), float(ez)), None, message)
        self._status_fast = False
        self.counts[mode] += 1
        if steering_limited:
            self.counts["steering_limited"] += 1
        if not reachable:
            self.counts["unreachable"] += 1
        return v

    def _solve(self, H, g):
        """(z, ok, fallback) from the back-end, then DAQP when it fails (both paths). ``fallback`` is None, or
        the (mode, message) of a rescued solve. A back-end that raises counts as failed (the tick then falls
        back instead of leaving the machine without a command)."""
        bl, bu = self._bl, self._bu
        try:
            z, ok = self.backend.solve_packed(H, g, bl, bu)
        except (ArithmeticError, ValueError, RuntimeError, TypeError) as exc:
            z, ok, why = None, False, f" ({type(exc).__name__}: {exc})"
        else:
            why = ""
        if ok or self._rescue is self.backend:
            return z, ok, None
        try:
            z, ok = self._rescue.solve_packed(H, g, bl, bu)
        except (ArithmeticError, ValueError, RuntimeError, TypeError):
            z, ok = None, False
        return z, ok, ("relaxed", f"{self.backend.name} failed{why}; solved by daqp")

    def _brake(self, u_prev) -> list[float]:
        """The braking decision u (7 floats) from the last one (both paths): the platform twist, first brought
        inside the speed limits (:meth:`PlatformLimits.scale_into_speed_limits`; a no-op for any twist the QP
        commanded), decelerates along its direction at the largest rate every acceleration limit allows; each
        axis pair moves at the mean of its two axes' braked velocities (equal velocities: the alignment holds),
        each braked toward 0 by at most a dt within its speed limit. When the two axes of a pair start with
        different velocities (an alignment-drift correction was under way) the common velocity is kept within
        a dt of both, so neither axis exceeds its acceleration limit (possible whenever the two differ by at
        most the sum of their a dt, which the drift correction's own limits ensure)."""
        tw = self.platform_limits.brake(self.platform_limits.scale_into_speed_limits(u_prev[:3]), self.dt)
        prev = np.asarray(u_prev[3:], dtype=float)
        ax = self.axis_limits.brake(prev, self.dt)
        adt = np.asarray(self.axis_limits.accel_mps2, dtype=float) * self.dt
        common = []
        for i in (0, 2):
            v = 0.5 * float(ax[i] + ax[i + 1])
            lo = max(prev[i] - adt[i], prev[i + 1] - adt[i + 1])
            hi = min(prev[i] + adt[i], prev[i + 1] + adt[i + 1])
            common.append(min(max(v, lo), hi) if lo <= hi else v)
        vh, vv = common
        return [float(tw[0]), float(tw[1]), float(tw[2]), vh, vh, vv, vv]

    def _relaxed_drift(self, d_exact: float, gap: float, d_lo: float, d_hi: float, i: int) -> float:
        """Relative velocity v_r - v_l that closes ``gap`` = q_l - q_r without overshoot: the exact one-tick
        correction when the limits allow it, else the discrete braking curve
        ``sign(gap) (sqrt((a dt)^2 + 2 a |gap|) - a dt)`` (a: the pair's relative acceleration), clipped to
        the relative velocities [d_lo, d_hi] the axis boxes allow."""
        if d_lo <= d_exact <= d_hi:
            return d_exact
        a = self.axis_limits._a[i] + self.axis_limits._a[i + 1]
        adt = a * self.dt
        d = math.copysign(math.sqrt(adt * adt + 2.0 * a * abs(gap)) - adt, gap)
        return min(max(d, d_lo), d_hi)

    def _solve_axes(self, H, g, z, twist) -> tuple[float, float]:
        """Axis part [v_h, v_v] of the QP with the platform twist fixed to ``twist``: a 2-variable box QP,
        solved exactly (interior minimiser, else the best of the four edge minimisers; a convex QP on a
        rectangle attains its minimum in one of these)."""
        h00, h01, h11 = float(H[3, 3]), float(H[3, 4]), float(H[4, 4])
        tw0, tw1, tw2 = twist
        g0 = float(g[3] + H[3, 0] * tw0 + H[3, 1] * tw1 + H[3, 2] * tw2)
        g1 = float(g[4] + H[4, 0] * tw0 + H[4, 1] * tw1 + H[4, 2] * tw2)
        lo0, lo1, hi0, hi1 = self._zlo[3], self._zlo[4], self._zhi[3], self._zhi[4]
        det = h00 * h11 - h01 * h01
        x0 = (-h11 * g0 + h01 * g1) / det
        x1 = (h01 * g0 - h00 * g1) / det
        if lo0 <= x0 <= hi0 and lo1 <= x1 <= hi1:
            return x0, x1
        best, cost = None, math.inf
        for fixed0 in (lo0, hi0):  # x0 on an edge, x1 minimised then clipped
            y1 = min(max(-(g1 + h01 * fixed0) / h11, lo1), hi1)
            c = 0.5 * (h00 * fixed0 * fixed0 + 2.0 * h01 * fixed0 * y1 + h11 * y1 * y1) + g0 * fixed0 + g1 * y1
            if c < cost:
                best, cost = (fixed0, y1), c
        for fixed1 in (lo1, hi1):
            y0 = min(max(-(g0 + h01 * fixed1) / h00, lo0), hi0)
            c = 0.5 * (h00 * y0 * y0 + 2.0 * h01 * y0 * fixed1 + h11 * fixed1 * fixed1) + g0 * y0 + g1 * fixed1
            if c < cost:
                best, cost = (y0, fixed1), c
        return best
