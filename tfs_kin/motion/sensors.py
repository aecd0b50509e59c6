"""Simulated TFS sensors (SPEC section 4; seed eqs 2-6): the chest laser scanner and the joint camera.

Everything takes plain arrays in the world frame (x, y horizontal, z up; m, rad, s):

* ``platform_pose``: (N, 3) or (3,) ``(x, y, yaw)`` of ``base_link``;
* ``chest_xy``: (N, 2) or (2,) centre of the scanned chest cross-section (the recording's ``chest`` joint,
  i.e. the seed's centre-shoulder point x_s/g), ``torso_yaw``: (N,) or scalar, the direction the chest faces;
* ``joint_xyz``: (N, 3) or (3,) joint of interest; ``beam_xz``: (N, 2) or (2,) beam centre in ``base_link``:
  x (= horizontal carriage position) and height above the floor (= vertical axis value) -- or (N, 3) / (3,)
  the beam-centre point in the world (e.g. the ``beam_center`` frame of the robot model; equations only, the
  simulated :class:`Camera` takes the (N, 2) form).

Laser (eqs 2-4). The scanner sits at ``laser_xy`` in ``base_link`` and looks along -x. It sees the chest as an
ellipse (half depth along the facing direction, half width across) and returns points with range noise inside
its range and angle limits. From the points it recovers, as the TFS does, the torso heading relative to the
platform (the fitted line across the chest, ``method="line"``) and the standoff along the laser line; with
``method="ellipse"`` a Gauss-Newton fit of the known ellipse refines both. The standoff is reported for the
chest centre: x_s/p = x_s/laser - d_laser/p (eq 2), which for a perfect sensor equals eq 3,
x_s/p = x_s/g - x_p/g, written in the platform frame: (laser_x - c_x) - d_laser/p, c = R(yaw)^T (chest - p).

Camera (eqs 5-6). Joint offsets from the beam centre in the image plane (base x-z plane):
x_j/a = x_j/g - x_p/g - x_a/p  (horizontal, platform frame), y_j/a = z_j/g - d_p/g - z_a/p  (vertical), at
60 Hz, delivered ``latency_s`` after capture, with white noise, random dropped frames and occlusion episodes
(a Poisson process of starts, uniform durations) -- all seeded. During an occlusion or a drop there is no
measurement; :class:`OffsetPredictor` predicts through it and says when it is predicting.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..params import GEOMETRY, MOTION_SENSORS, RATES
from ..validation import finite_array, finite_scalar, increasing_time
from .recording import Recording

# defaults: tfs_kin.params.MOTION_SENSORS (assumptions, documented there)
CHEST_HALF_DEPTH_M = MOTION_SENSORS.chest_half_depth_m
CHEST_HALF_WIDTH_M = MOTION_SENSORS.chest_half_width_m
LASER_STEP_DEG = MOTION_SENSORS.laser_step_deg
LASER_HALF_FOV_DEG = MOTION_SENSORS.laser_half_fov_deg
LASER_RANGE_M = MOTION_SENSORS.laser_range_m
LASER_NOISE_M = MOTION_SENSORS.laser_noise_m
CAMERA_LATENCY_S = MOTION_SENSORS.camera_latency_s
CAMERA_NOISE_M = MOTION_SENSORS.camera_noise_m
CAMERA_DROP_PROB = MOTION_SENSORS.camera_drop_prob
CAMERA_OCCLUSION_RATE_HZ = MOTION_SENSORS.camera_occlusion_rate_hz
CAMERA_OCCLUSION_S = MOTION_SENSORS.camera_occlusion_s
CAMERA_VIEW_HALF_M = MOTION_SENSORS.camera_view_half_m

STATUS = ("ok", "dropped", "occluded", "out_of_view")


# ------------------------------------------------------------------------------------------------ helpers
def _as_rows(x, name, width):
    arr = finite_array(x, name)
    if arr.ndim == 1 and arr.shape == (width,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(f"{name}: expected shape ({width},) or (N, {width}), got {arr.shape}")
    return arr


def _as_vec(x, name, n):
    arr = np.atleast_1d(finite_array(x, name))
    if arr.ndim != 1 or arr.size not in (1, n):
        raise InputError(f"{name}: expected a scalar or shape ({n},), got {arr.shape}")
    return np.broadcast_to(arr, (n,)).astype(float)


def _to_base(points_xy, pose):
    """World (N, 2) points -> base_link (N, 2) for platform poses (N, 3)."""
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    d = points_xy - pose[:, :2]
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def _broadcast(*arrays):
    n = max(a.shape[0] for a in arrays)
    out = []
    for a in arrays:
        if a.shape[0] not in (1, n):
            raise InputError(f"inputs have inconsistent lengths ({a.shape[0]} vs {n})")
        out.append(np.broadcast_to(a, (n,) + a.shape[1:]))
    return out


def wrap_angle(a):
    """Angle(s) wrapped to (-pi, pi]."""
    return -np.remainder(-np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) + np.pi


def torso_pose(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """(chest_xy (N, 2), torso_yaw (N,)) of a recording: chest joint and the facing yaw from the shoulders
    (forward = left x up, left = shoulder_left - shoulder_right; hips when there are no shoulders)."""
    for a, b in (("shoulder_left", "shoulder_right"), ("hip_left", "hip_right")):
        if a in rec.joints and b in rec.joints:
            d = rec.joints[a] - rec.joints[b]
            yaw = np.unwrap(np.arctan2(-d[:, 0], d[:, 1]))
            centre = rec.joints["chest"] if "chest" in rec.joints else 0.5 * (rec.joints[a] + rec.joints[b])
            return np.ascontiguousarray(centre[:, :2]), yaw
    raise InputError(f"{rec.name}: needs shoulder or hip pairs for the torso pose")


# ------------------------------------------------------------------------------------------------ equations
def standoff_eq(chest_xy, platform_pose, *, laser_xy=None, d_laser_p_m=None) -> np.ndarray:
    """Eqs 2-4 (exact, no sensor): x_s/p = (laser_x - c_x) - d_laser/p with c = chest in base_link (m), (N,).

    The seed's 1-D form x_s/p = x_s/g - x_p/g is the case yaw = 0 with the laser offset folded into d.
    """
    pose = _as_rows(platform_pose, "platform_pose", 3)
    chest = _as_rows(chest_xy, "chest_xy", 2)
    chest, pose = _broadcast(chest, pose)
    lx, ly = GEOMETRY.laser_xyz_m[:2] if laser_xy is None else laser_xy
    d = GEOMETRY.nominal_standoff_m if d_laser_p_m is None else finite_scalar(d_laser_p_m, "d_laser_p_m")
    c = _to_base(chest, pose)
    return (lx - c[:, 0]) - d


def heading_eq(torso_yaw, platform_pose) -> np.ndarray:
    """Torso heading relative to the platform (rad, wrapped): torso_yaw - platform yaw, (N,)."""
    pose = _as_rows(platform_pose, "platform_pose", 3)
    yaw = np.atleast_1d(finite_array(torso_yaw, "torso_yaw"))
    if yaw.ndim != 1:
        raise InputError(f"torso_yaw: expected a scalar or (N,), got {yaw.shape}")
    yaw, yaw_pose = np.broadcast_arrays(yaw, pose[:, 2])
    return wrap_angle(yaw - yaw_pose)


def camera_offsets_eq(joint_xyz, platform_pose, beam_xz, *, d_pg_m: float = 0.0) -> np.ndarray:
    """Eqs 5-6: (N, 2) joint offsets from the beam centre in the image plane (m).

    x_j/a = x_j/g - x_p/g - x_a/p: the joint's base_link x minus the beam-centre x (horizontal axis);
    y_j/a = y_j/g - d_p/g - y_a/p: the joint height minus the platform's floor offset d_p/g minus the beam
    height (vertical axis).
    """
    pose = _as_rows(platform_pose, "platform_pose", 3)
    j = _as_rows(joint_xyz, "joint_xyz", 3)
    beam = _beam_rows(beam_xz)
    j, pose, beam = _broadcast(j, pose, beam)
    if beam.shape[1] == 3:  # a world-frame beam-centre point: its base_link x and its height
        beam = np.column_stack([_to_base(beam[:, :2], pose)[:, 0], beam[:, 2]])
    jb = _to_base(j[:, :2], pose)
    return np.stack([jb[:, 0] - beam[:, 0], j[:, 2] - finite_scalar(d_pg_m, "d_pg_m") - beam[:, 1]], axis=1)


def _beam_rows(beam, widths=(2, 3)):
    """(N, 2) base_link (x, height) or (N, 3) world beam-centre points, as given (``widths``: allowed forms)."""
    arr = finite_array(beam, "beam_xz")
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] not in widths:
        want = " or ".join(f"({w},), (N, {w})" for w in widths)
        raise InputError(f"beam_xz: expected shape {want}, got {arr.shape}")
    return arr


# ------------------------------------------------------------------------------------------------ laser
def _ray_ellipse(origin, dirs, centre, yaw, a, b):
    """Distance along unit rays (S, R, 2) from origins (S, 2) to ellipses (centre (S, 2), yaw (S,), half axes
    a along yaw, b across); inf where a ray misses."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    o = origin - centre  # (S, 2)
    ox = (c * o[:, :1] + s * o[:, 1:2]) / a
    oy = (-s * o[:, :1] + c * o[:, 1:2]) / b
    dx = (c * dirs[..., 0] + s * dirs[..., 1]) / a
    dy = (-s * dirs[..., 0] + c * dirs[..., 1]) / b
    qa = dx * dx + dy * dy
    qb = 2.0 * (ox * dx + oy * dy)
    qc = ox * ox + oy * oy - 1.0
    disc = qb * qb - 4.0 * qa * qc
    with np.errstate(invalid="ignore"):
        root = np.sqrt(disc)
        t1 = (-qb - root) / (2.0 * qa)
        t2 = (-qb + root) / (2.0 * qa)
    t = np.where(t1 > 0, t1, t2)
    return np.where((disc >= 0) & (t > 0), t, np.inf)


@dataclass(frozen=True)
class LaserReadings:
    """Laser results per scan: ``time`` (s), ``standoff_m`` (x_s/p, eq 2, chest centre), ``range_m``
    (laser to chest surface along the laser line, x_s/laser), ``heading_rad`` (torso relative to platform),
    ``n_points`` and ``valid`` (False: too few points; the values then hold the last valid scan)."""

    time: np.ndarray
    standoff_m: np.ndarray
    range_m: np.ndarray
    heading_rad: np.ndarray
    n_points: np.ndarray
    valid: np.ndarray


class LaserScanner:
    """Chest laser scanner; :meth:`scan` works on arrays of scans, :meth:`measure` streams at ``rate_hz``.

    Args: ``rate_hz`` (50, assumption), ``noise_m`` (range sigma), ``half_fov_deg``, ``step_deg``,
    ``range_m`` (min, max), ``chest_half_depth_m``, ``chest_half_width_m``, ``laser_xy`` (base_link),
    ``d_laser_p_m`` (eq 2's fixed distance; default the nominal standoff), ``method`` ("line" or "ellipse"),
    ``min_points`` (10), ``seed``.
    """

    def __init__(
        self,
        *,
        rate_hz: float = RATES.laser_hz,
        noise_m: float = LASER_NOISE_M,
        half_fov_deg: float = LASER_HALF_FOV_DEG,
        step_deg: float = LASER_STEP_DEG,
        range_m: tuple[float, float] = LASER_RANGE_M,
        chest_half_depth_m: float = CHEST_HALF_DEPTH_M,
        chest_half_width_m: float = CHEST_HALF_WIDTH_M,
        laser_xy=None,
        d_laser_p_m: float | None = None,
        method: str = "line",
        min_points: int = 10,
        seed: int = 0,
    ):
        self.rate_hz = finite_scalar(rate_hz, "rate_hz", positive=True)
        self.noise_m = finite_scalar(noise_m, "noise_m", nonnegative=True)
        half = finite_scalar(half_fov_deg, "half_fov_deg", positive=True)
        step = finite_scalar(step_deg, "step_deg", positive=True)
        k = int(np.floor(half / step + 1e-9))
        self.angles = np.radians(step * np.arange(-k, k + 1))  # symmetric about the laser line
        self.range_m = (finite_scalar(range_m[0], "range_min"), finite_scalar(range_m[1], "range_max"))
        if not 0 <= self.range_m[0] < self.range_m[1]:
            raise InputError(f"range_m must be 0 <= min < max, got {range_m}")
        self.a = finite_scalar(chest_half_depth_m, "chest_half_depth_m", positive=True)
        self.b = finite_scalar(chest_half_width_m, "chest_half_width_m", positive=True)
        self.laser_xy = np.asarray(GEOMETRY.laser_xyz_m[:2] if laser_xy is None else laser_xy, dtype=float)
        self.d = GEOMETRY.nominal_standoff_m if d_laser_p_m is None else finite_scalar(d_laser_p_m, "d_laser_p_m")
        if method not in ("line", "ellipse"):
            raise InputError(f"method must be 'line' or 'ellipse', got {method!r}")
        self.method = method
        # a line through the points needs 2 of them, the 3-parameter ellipse fit 3
        need = 2 if method == "line" else 3
        if isinstance(min_points, bool) or not isinstance(min_points, int | np.integer) or min_points < need:
            raise InputError(f"min_points: expected an integer >= {need} for method {method!r}, got {min_points!r}")
        self.min_points = int(min_points)
        self._rng = np.random.default_rng(seed)
        self._next_t: float | None = None
        self._last: np.ndarray | None = None
        self._latest: LaserReadings | None = None

    # rays in base_link: the laser looks along -x; angle a turns the ray counter-clockwise
    def _rays(self):
        return np.stack([-np.cos(self.angles), -np.sin(self.angles)], axis=1)

    def points(self, chest_xy, torso_yaw, platform_pose):
        """Noisy scan points (S, R, 2) in base_link and their validity mask (S, R)."""
        pose = _as_rows(platform_pose, "platform_pose", 3)
        chest = _as_rows(chest_xy, "chest_xy", 2)
        chest, pose = _broadcast(chest, pose)
        yaw = _as_vec(torso_yaw, "torso_yaw", chest.shape[0])
        c = _to_base(chest, pose)
        rel = yaw - pose[:, 2] + np.pi  # the chest faces the laser: its outward normal points along +x of base
        n = c.shape[0]
        rays = np.broadcast_to(self._rays(), (n,) + self._rays().shape)
        origin = np.broadcast_to(self.laser_xy, (n, 2))
        r = _ray_ellipse(origin, rays, c, rel, self.a, self.b)
        noise = self._rng.standard_normal(r.shape) * self.noise_m
        rn = r + noise
        ok = np.isfinite(r) & (rn >= self.range_m[0]) & (rn <= self.range_m[1])
        pts = origin[:, None, :] + rays * np.where(ok, rn, 0.0)[..., None]
        return pts, ok

    def _fit(self, pts, ok):
        """Line fit (total least squares) -> heading, surface range, centre standoff; optional ellipse fit."""
        w = ok.astype(float)
        n = w.sum(axis=1)
        good = n >= self.min_points
        nn = np.maximum(n, 1.0)[:, None]
        m = np.sum(pts * w[..., None], axis=1) / nn
        d = (pts - m[:, None, :]) * w[..., None]
        sxx = np.sum(d[..., 0] ** 2, axis=1)
        syy = np.sum(d[..., 1] ** 2, axis=1)
        sxy = np.sum(d[..., 0] * d[..., 1], axis=1)
        line_ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)  # direction of largest spread (across the chest)
        heading = wrap_angle(line_ang - np.pi / 2.0)
        heading = np.where(heading > np.pi / 2, heading - np.pi, heading)
        heading = np.where(heading < -np.pi / 2, heading + np.pi, heading)
        dx, dy = np.cos(line_ang), np.sin(line_ang)
        lx, ly = self.laser_xy
        with np.errstate(divide="ignore", invalid="ignore"):
            tpar = (ly - m[:, 1]) / dy
        x_hit = m[:, 0] + tpar * dx
        rng_surface = lx - x_hit
        good &= np.isfinite(rng_surface) & (np.abs(dy) > 0.2)
        centre_x = x_hit - self.a / np.maximum(np.cos(heading), 0.2)
        if self.method == "ellipse":
            centre, heading, good = self._ellipse_refine(pts, ok, m, heading, rng_surface, good)
            rays0 = np.broadcast_to(np.array([[-1.0, 0.0]]), (pts.shape[0], 1, 2))
            origin = np.broadcast_to(self.laser_xy, (pts.shape[0], 2))
            rng_surface = _ray_ellipse(origin, rays0, centre, heading + np.pi, self.a, self.b)[:, 0]
            good &= np.isfinite(rng_surface)
            centre_x = centre[:, 0]
        standoff = (lx - centre_x) - self.d
        return standoff, rng_surface, heading, n.astype(int), good

    def _ellipse_refine(self, pts, ok, m, heading, rng_surface, good, iters: int = 10):
        """Vectorised Gauss-Newton over all scans at once for (cx, cy, heading) of the known ellipse.

        Written by hand because scipy.optimize.least_squares solves one problem per call and a scan batch is
        thousands of 3-parameter problems; residual = a (sqrt((u/a)^2 + (v/b)^2) - 1), numerical Jacobian."""
        a, b = self.a, self.b
        lx, ly = self.laser_xy
        hx = lx - np.where(np.isfinite(rng_surface), rng_surface, 0.0)
        p = np.stack([hx - a, np.full(m.shape[0], ly), heading], axis=1)
        p[:, 1] = m[:, 1]
        w = ok.astype(float)

        def resid(par):
            c, s = np.cos(par[:, 2] + np.pi)[:, None], np.sin(par[:, 2] + np.pi)[:, None]
            dx = pts[..., 0] - par[:, :1]
            dy = pts[..., 1] - par[:, 1:2]
            u = (c * dx + s * dy) / a
            v = (-s * dx + c * dy) / b
            return (np.sqrt(u * u + v * v) - 1.0) * a * w

        eps = np.array([1e-5, 1e-5, 1e-5])
        for _ in range(iters):
            r0 = resid(p)
            J = np.empty(r0.shape + (3,))
            for k in range(3):
                dp = np.zeros(3)
                dp[k] = eps[k]
                J[..., k] = (resid(p + dp) - r0) / eps[k]
            JtJ = np.einsum("srk,srl->skl", J, J) + 1e-12 * np.eye(3)
            Jtr = np.einsum("srk,sr->sk", J, r0)
            step = np.linalg.solve(JtJ, -Jtr[..., None])[..., 0]
            p = p + np.where(good[:, None], step, 0.0)
        good = good & np.all(np.isfinite(p), axis=1)
        return p[:, :2], wrap_angle(p[:, 2]), good

    def scan(self, chest_xy, torso_yaw, platform_pose, time=None) -> LaserReadings:
        """One scan per row of the inputs (no resampling); invalid scans hold the previous valid values (the
        first valid one before any); raises InputError if no scan is valid."""
        pts, ok = self.points(chest_xy, torso_yaw, platform_pose)
        standoff, rng_s, heading, npts, good = self._fit(pts, ok)
        vals = np.stack([standoff, rng_s, heading], axis=1)
        if not good.any() and self._last is None:
            raise InputError("laser: the chest is never within range (no valid scan)")
        idx = np.maximum.accumulate(np.where(good, np.arange(good.size), -1))
        has_prev = idx >= 0
        filled = vals.copy()
        filled[has_prev] = vals[idx[has_prev]]
        if (~has_prev).any():  # before the first valid scan: the last valid one of an earlier call, else the first
            filled[~has_prev] = self._last if self._last is not None else vals[int(np.argmax(good))]
        if good.any():
            self._last = vals[int(np.flatnonzero(good)[-1])].copy()
        standoff, rng_s, heading = filled.T
        t = np.arange(standoff.size, dtype=float) / self.rate_hz if time is None else np.asarray(time, float)
        return LaserReadings(t, standoff, rng_s, heading, npts, good)

    def measure(self, t: float, chest_xy, torso_yaw: float, platform_pose) -> LaserReadings | None:
        """Streaming use (call every control tick): scans when one is due at ``rate_hz`` and returns the
        latest scan (a 1-element :class:`LaserReadings`), or None before the first."""
        t = finite_scalar(t, "t")
        if self._next_t is None:
            self._next_t = t
        if t + 1e-12 >= self._next_t:
            self._latest = self.scan(chest_xy, torso_yaw, platform_pose, time=[self._next_t])
            self._next_t += 1.0 / self.rate_hz
        return self._latest


def laser_scan(time, chest_xy, torso_yaw, platform_pose, **scanner) -> LaserReadings:
    """Batch laser simulation: inputs sampled at ``time`` (N,) are linearly interpolated at the scan times
    t_k = time[0] + k / rate_hz; ``scanner`` are :class:`LaserScanner` arguments."""
    sc = LaserScanner(**scanner)
    t = increasing_time(time, "time")
    tk = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * sc.rate_hz + 1e-9)) + 1) / sc.rate_hz
    chest = _interp_rows(t, _as_rows(chest_xy, "chest_xy", 2), tk)
    pose = _interp_rows(t, _as_rows(platform_pose, "platform_pose", 3), tk, angle_cols=(2,))
    yaw = np.interp(tk, t, np.unwrap(_as_vec(torso_yaw, "torso_yaw", t.size)))
    return sc.scan(chest, yaw, pose, time=tk)


def _interp_rows(t, arr, tk, angle_cols=()):
    if arr.shape[0] == 1:
        return np.repeat(arr, tk.size, axis=0)
    if arr.shape[0] != t.size:
        raise InputError(f"array of length {arr.shape[0]} does not match time of length {t.size}")
    out = np.empty((tk.size, arr.shape[1]))
    for j in range(arr.shape[1]):
        col = np.unwrap(arr[:, j]) if j in angle_cols else arr[:, j]
        out[:, j] = np.interp(tk, t, col)
    return out


# ------------------------------------------------------------------------------------------------ camera
@dataclass(frozen=True)
class CameraStream:
    """Camera frames: ``t_capture`` and ``t_available`` (= capture + latency) in s, ``offset_m`` (M, 2)
    (x_j/a, y_j/a; NaN where there is no measurement), ``status`` (M,) codes into :data:`STATUS`, ``valid``."""

    t_capture: np.ndarray
    t_available: np.ndarray
    offset_m: np.ndarray
    status: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.status == 0


class Camera:
    """Joint camera at ``rate_hz`` (60) with ``latency_s``, white ``noise_m``, ``drop_prob`` per frame,
    occlusion episodes (``occlusion_rate_hz`` starts per second, durations uniform in ``occlusion_s``),
    ``view_half_m`` (a joint farther from the image centre is out of view), ``d_pg_m`` (eq 6) and ``seed``.
    Frame k is captured at t0 + k / rate_hz (t0 = the first time seen). The camera reads the beam centre as
    the axes report it: ``beam_xz`` must be (N, 2) / (2,) base_link (x, height); the world-point form (N, 3) is
    only taken by :func:`camera_offsets_eq` (a 3-column array here is rejected rather than guessed at)."""

    def __init__(
        self,
        *,
        rate_hz: float = RATES.camera_hz,
        latency_s: float = CAMERA_LATENCY_S,
        noise_m: float = CAMERA_NOISE_M,
        drop_prob: float = CAMERA_DROP_PROB,
        occlusion_rate_hz: float = CAMERA_OCCLUSION_RATE_HZ,
        occlusion_s: tuple[float, float] = CAMERA_OCCLUSION_S,
        view_half_m: float = CAMERA_VIEW_HALF_M,
        d_pg_m: float = 0.0,
        seed: int = 0,
    ):
        self.rate_hz = finite_scalar(rate_hz, "rate_hz", positive=True)
        self.latency_s = finite_scalar(latency_s, "latency_s", nonnegative=True)
        self.noise_m = finite_scalar(noise_m, "noise_m", nonnegative=True)
        self.drop_prob = finite_scalar(drop_prob, "drop_prob", nonnegative=True)
        if self.drop_prob > 1:
            raise InputError(f"drop_prob must be <= 1, got {drop_prob}")
        self.occ_rate = finite_scalar(occlusion_rate_hz, "occlusion_rate_hz", nonnegative=True)
        lo, hi = (finite_scalar(v, "occlusion_s", nonnegative=True) for v in occlusion_s)
        if lo > hi:
            raise InputError(f"occlusion_s must be (min, max), got {occlusion_s}")
        self.occ_s = (lo, hi)
        self.view_half_m = finite_scalar(view_half_m, "view_half_m", positive=True)
        self.d_pg_m = finite_scalar(d_pg_m, "d_pg_m")
        self._rng_noise = np.random.default_rng([seed, 1])
        self._rng_drop = np.random.default_rng([seed, 2])
        self._rng_occ = np.random.default_rng([seed, 3])
        self._t0: float | None = None
        self._k = 0
        self._episodes: list[tuple[float, float]] = []
        self._occ_horizon = 0.0
        self._queue: deque = deque()
        self._latest = None

    def _occluded(self, tk: np.ndarray) -> np.ndarray:
        """Extend the episode list (Poisson starts) past max(tk); True where a frame time is in an episode."""
        t_end = (float(np.max(tk)) - (self._t0 or 0.0)) if tk.size else 0.0
        while self._occ_horizon <= t_end and self.occ_rate > 0:
            gap = self._rng_occ.exponential(1.0 / self.occ_rate)
            start = self._occ_horizon + gap
            dur = self._rng_occ.uniform(*self.occ_s)
            self._episodes.append((start, start + dur))
            self._occ_horizon = start + dur
        rel = tk - (self._t0 or 0.0)
        occ = np.zeros(tk.shape, dtype=bool)
        for a, b in self._episodes:
            occ |= (rel >= a) & (rel < b)
        return occ

    def _frames(self, tk, joint, pose, beam):
        """Measurements for frames at times tk (inputs already at those times); advances the RNG streams."""
        off = camera_offsets_eq(joint, pose, beam, d_pg_m=self.d_pg_m)
        noise = self._rng_noise.standard_normal(off.shape) * self.noise_m
        drop = self._rng_drop.random(tk.size) < self.drop_prob
        occ = self._occluded(tk)
        status = np.zeros(tk.size, dtype=np.int8)
        status[np.any(np.abs(off) > self.view_half_m, axis=1)] = 3
        status[drop] = 1
        status[occ] = 2
        meas = np.where((status == 0)[:, None], off + noise, np.nan)
        return meas, status

    def stream(self, time, joint_xyz, platform_pose, beam_xz) -> CameraStream:
        """Batch: frames at t0 + k / rate_hz over ``time`` (N,), inputs linearly interpolated there."""
        t = increasing_time(time, "time")
        if self._t0 is None:
            self._t0 = float(t[0])
        n = int(np.floor((t[-1] - self._t0) * self.rate_hz + 1e-9)) + 1
        tk = self._t0 + np.arange(self._k, n) / self.rate_hz
        self._k = n
        j = _interp_rows(t, _as_rows(joint_xyz, "joint_xyz", 3), tk)
        pose = _interp_rows(t, _as_rows(platform_pose, "platform_pose", 3), tk, angle_cols=(2,))
        beam = _interp_rows(t, _beam_rows(beam_xz, (2,)), tk)
        meas, status = self._frames(tk, j, pose, beam)
        return CameraStream(tk, tk + self.latency_s, meas, status)

    def measure(self, t: float, joint_xyz, platform_pose, beam_xz):
        """Streaming use (call every control tick with the current state): captures a frame when one is due,
        delivers frames ``latency_s`` later. Returns the latest delivered frame as
        ``(t_capture, offset_m (2,), status_name)`` or None before the first delivery."""
        t = finite_scalar(t, "t")
        if self._t0 is None:
            self._t0 = t
        while self._t0 + self._k / self.rate_hz <= t + 1e-12:
            tk = np.array([self._t0 + self._k / self.rate_hz])
            meas, status = self._frames(tk, joint_xyz, platform_pose, _beam_rows(beam_xz, (2,)))
            self._queue.append((float(tk[0]), meas[0], STATUS[int(status[0])]))
            self._k += 1
        while self._queue and self._queue[0][0] + self.latency_s <= t + 1e-12:
            self._latest = self._queue.popleft()
        return self._latest


def camera_stream(time, joint_xyz, platform_pose, beam_xz, **camera) -> CameraStream:
    """Batch camera simulation (``camera`` are :class:`Camera` arguments)."""
    return Camera(**camera).stream(time, joint_xyz, platform_pose, beam_xz)


# ------------------------------------------------------------------------------------------------ prediction
class OffsetPredictor:
    """Constant-velocity Kalman filter on the 2-D image offset, predicting through drops and occlusions.

    ``update(t_capture, offset_or_None)`` folds in a frame (None / NaN = no measurement);
    ``estimate(t)`` -> (offset (2,), velocity (2,), predicting) extrapolates to time t (e.g. compensating the
    latency); ``predicting`` is True when the last frame had no measurement or t is beyond ``max_gap_s``
    after the last measurement. Process noise ``accel_sigma`` (m/s^2), measurement noise ``meas_sigma`` (m).
    """

    def __init__(self, accel_sigma: float = 3.0, meas_sigma: float = CAMERA_NOISE_M, max_gap_s: float = 0.1):
        self.q = finite_scalar(accel_sigma, "accel_sigma", positive=True) ** 2
        self.r = max(finite_scalar(meas_sigma, "meas_sigma", nonnegative=True), 1e-6) ** 2
        self.max_gap_s = finite_scalar(max_gap_s, "max_gap_s", nonnegative=True)
        self.x = None  # (2 axes, [pos, vel])
        self.P = None
        self.t = None
        self.t_meas = None
        self.predicting = True

    def _predict(self, dt):
        F = np.array([[1.0, dt], [0.0, 1.0]])
        G = np.array([0.5 * dt * dt, dt])
        x = self.x @ F.T
        P = F @ self.P @ F.T + self.q * np.outer(G, G)
        return x, P

    def update(self, t_capture: float, offset) -> None:
        t = finite_scalar(t_capture, "t_capture")
        z = None if offset is None else np.asarray(offset, dtype=float)
        has = z is not None and z.shape == (2,) and np.all(np.isfinite(z))
        if self.x is None:
            if not has:
                return
            self.x = np.stack([z, np.zeros(2)], axis=1)
            self.P = np.diag([self.r, 1.0])
            self.t = self.t_meas = t
            self.predicting = False
            return
        if t < self.t:
            raise InputError(f"OffsetPredictor: frame time {t} is before the last one {self.t}")
        self.x, self.P = self._predict(t - self.t)
        self.t = t
        if has:
            H = np.array([1.0, 0.0])
            S = H @ self.P @ H + self.r
            K = self.P @ H / S
            self.x = self.x + np.outer(z - self.x[:, 0], K)
            self.P = self.P - np.outer(K, H @ self.P)
            self.t_meas = t
            self.predicting = False
        else:
            self.predicting = True

    def estimate(self, t: float):
        if self.x is None:
            raise InputError("OffsetPredictor: no measurement yet")
        t = finite_scalar(t, "t")
        x, _ = self._predict(max(t - self.t, 0.0))
        predicting = self.predicting or (t - self.t_meas) > self.max_gap_s
        return x[:, 0].copy(), x[:, 1].copy(), bool(predicting)
