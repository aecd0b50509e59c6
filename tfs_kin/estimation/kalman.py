"""Kinematic Kalman filter for sampled, delayed, noisy sensor data (camera joints at 60 Hz, laser at 50 Hz).

Model (per coordinate, all coordinates independent and sharing one time base):

    x = [p, v]            (order 1, constant velocity)   or   x = [p, v, a]   (order 2, constant acceleration)
    x(t + h) = F(h) x(t) + w,   F(h) = expm(A h),  A = nilpotent shift,
    Q(h) = q * integral_0^h expm(A s) e e^T expm(A s)^T ds     (white noise on the highest derivative, density q)
    z = p + n,  n ~ N(0, r^2)

Because every coordinate has the same F, Q, H and R and is measured at the same instants, the covariance P is
the same for all of them: the filter keeps ONE small covariance matrix and a (dim, order + 1) state array, so an
update costs a handful of tiny matrix products whatever ``dim`` is.

Sensor effects handled here:

* latency: measurements carry their capture time; :meth:`KinematicFilter.predict` extrapolates the estimate to
  the query time (the control tick), which removes the latency lag to first order;
* dropouts / occlusions: a sample with any NaN is skipped; the estimate keeps extrapolating and
  :meth:`KinematicFilter.predicting` says so once the last accepted sample is older than ``stale_s``;
* spikes: an innovation beyond ``gate_sigma`` standard deviations (per coordinate) is rejected; after
  ``reinit_after`` consecutive rejections the filter re-initialises on the new data (the target really moved);
* angles: coordinates listed in ``angle_dims`` have their innovation wrapped to (-pi, pi].

The closed form Q and F are written out for orders 1 and 2 (instead of calling ``scipy.linalg.expm`` at every
sample) because they are exact polynomials in h and this runs inside the 1 kHz loop; the fusion step itself is
compiled with numba (:func:`_kf_fuse`, plain Python without numba).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..plant.kernels import jit
from ..validation import finite_scalar


@jit
def transition(h: float, order: int) -> np.ndarray:
    """State transition F(h) = expm(A h) of the chain p' = v (, v' = a), shape (order+1, order+1)."""
    if order == 1:
        return np.array([[1.0, h], [0.0, 1.0]])
    return np.array([[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])


@jit
def process_noise(h: float, order: int, q: float) -> np.ndarray:
    """Discrete process noise Q(h) for white noise of spectral density ``q`` on the highest derivative."""
    if order == 1:
        return q * np.array([[h**3 / 3.0, h**2 / 2.0], [h**2 / 2.0, h]])
    return q * np.array(
        [
            [h**5 / 20.0, h**4 / 8.0, h**3 / 6.0],
            [h**4 / 8.0, h**3 / 3.0, h**2 / 2.0],
            [h**3 / 6.0, h**2 / 2.0, h],
        ]
    )


class KinematicFilter:
    """Constant-velocity (order 1) or constant-acceleration (order 2) Kalman filter over ``dim`` coordinates.

    Parameters
    ----------
    dim : number of coordinates (e.g. 3 for a joint position in m, 2 for standoff m + heading rad).
    order : 1 (constant velocity) or 2 (constant acceleration).
    process_noise : spectral density q of the driving white noise (m^2/s^3 for order 1, m^2/s^5 for order 2).
    measurement_noise : standard deviation r of one measured coordinate (same unit as the coordinate).
    gate_sigma : innovation gate, in standard deviations of the innovation (spike rejection).
    stale_s : the filter reports "predicting" when its last accepted sample is older than this (s).
    reinit_after : consecutive gated rejections after which the filter restarts on the newest sample.
    angle_dims : coordinates that are angles (innovation wrapped to (-pi, pi]).
    gate_floor : smallest innovation (same unit as z) that may be rejected: the model's own error (a knee
        accelerating in swing) must not look like a spike.
    coast_s : optional; when set, a prediction further than ``stale_s`` past the last sample lets the
        velocity decay with this time constant (s): the drift across an occlusion stays below ``v coast_s``.
    """

    def __init__(
        self,
        dim: int,
        *,
        order: int = 1,
        process_noise: float = 50.0,
        measurement_noise: float = 1e-3,
        gate_sigma: float = 6.0,
        stale_s: float = 0.05,
        reinit_after: int = 4,
        angle_dims=(),
        coast_s: float | None = None,
        gate_floor: float = 0.0,
    ):
        if order not in (1, 2):
            raise InputError(f"order: must be 1 or 2, got {order!r}")
        if int(dim) < 1:
            raise InputError(f"dim: must be >= 1, got {dim!r}")
        self.dim = int(dim)
        self.order = order
        self.q = finite_scalar(process_noise, "process_noise", positive=True)
        self.r = finite_scalar(measurement_noise, "measurement_noise", positive=True)
        self.gate_sigma = finite_scalar(gate_sigma, "gate_sigma", positive=True)
        self.stale_s = finite_scalar(stale_s, "stale_s", positive=True)
        self.reinit_after = int(reinit_after)
        self.angle_dims = np.array(sorted(set(int(i) for i in angle_dims)), dtype=int)
        self.gate_floor = finite_scalar(gate_floor, "gate_floor", nonnegative=True)
        self.coast_s = None if coast_s is None else finite_scalar(coast_s, "coast_s", positive=True)
        self._angle_mask = np.zeros(self.dim, dtype=bool)
        self._angle_mask[self.angle_dims] = True
        self.reset()

    # ------------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything: the next accepted sample initialises the state."""
        n = self.order + 1
        self.x = np.zeros((self.dim, n))
        self.P = np.zeros((n, n))
        self.t = None  # time of the state (s)
        self.t_last = None  # capture time of the last accepted sample (s)
        self.rejected_in_row = 0
        self.accepted = 0
        self.rejected = 0

    @property
    def initialised(self) -> bool:
        return self.t is not None

    def _init(self, t: float, z: np.ndarray) -> None:
        n = self.order + 1
        self.x = np.zeros((self.dim, n))
        self.x[:, 0] = z
        # position known to r; velocity (and acceleration) unknown: a walking-speed prior (2 m/s, 20 m/s^2)
        prior = [self.r**2, 2.0**2, 20.0**2][:n]
        self.P = np.diag(prior)
        self.t = t
        self.t_last = t
        self.rejected_in_row = 0

    def _reject(self, t_capture: float, z: np.ndarray) -> bool:
        """Count a rejected sample; after ``reinit_after`` in a row, restart on it (returns True if it did)."""
        self.rejected += 1
        self.rejected_in_row += 1
        if self.rejected_in_row < self.reinit_after:
            return False
        self._init(t_capture, z)
        self.accepted += 1
        return True

    def update(self, t_capture: float, z) -> bool:
        """Fuse one sample ``z`` (dim,) captured at ``t_capture`` (s). Returns True when it was accepted.

        Samples must arrive in capture-time order; an out-of-order, non-finite or gated sample is rejected
        (counted, never an exception: a sensor glitch must not stop the control loop).
        """
        z = np.ascontiguousarray(z, dtype=float).reshape(-1)
        if z.shape[0] != self.dim:
            raise InputError(f"z: expected {self.dim} values, got {z.shape[0]}")
        t_capture = float(t_capture)
        if not np.all(np.isfinite(z)) or not math.isfinite(t_capture):
            self.rejected += 1
            return False
        if self.t is None:
            self._init(t_capture, z)
            self.accepted += 1
            return True
        h = t_capture - self.t
        if h < 0.0:
            # out of order: either a late frame, or the filter's own time was poisoned by a frame stamped in the
            # future (clock jump). Consecutive ones count like gated samples, so the filter restarts on the
            # newest genuine data after ``reinit_after`` of them instead of rejecting everything forever.
            return self._reject(t_capture, z)
        if not _kf_fuse(self.x, self.P, h, self.q, self.r * self.r, z, self.gate_sigma, self.gate_floor,
                        self._angle_mask):
            return self._reject(t_capture, z)
        self.t = t_capture
        self.t_last = t_capture
        self.rejected_in_row = 0
        self.accepted += 1
        return True

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Estimated position and velocity (dim,) at time ``t`` (s), extrapolated with the motion model.

        Before the first accepted sample this raises :class:`~tfs_kin.errors.InputError`.
        """
        if self.t is None:
            raise InputError("KinematicFilter.predict: no sample accepted yet")
        if not math.isfinite(float(t)):
            raise InputError(f"KinematicFilter.predict: time must be finite, got {t}")
        h = float(t) - self.t
        x = self.x
        if self.coast_s is not None and h > self.stale_s:
            # damped prediction across a gap: beyond stale_s the velocity decays with time constant coast_s,
            # so the drift stays bounded (v * coast_s) instead of growing without limit
            h0, tau = self.stale_s, self.coast_s
            g = math.exp(-(h - h0) / tau)
            hh = h0 + tau * (1.0 - g)
            if self.order == 1:
                return x[:, 0] + hh * x[:, 1], x[:, 1] * g
            return x[:, 0] + hh * x[:, 1] + 0.5 * h0 * h0 * x[:, 2], (x[:, 1] + h0 * x[:, 2]) * g
        if self.order == 1:
            p = x[:, 0] + h * x[:, 1]
            v = x[:, 1]
        else:
            p = x[:, 0] + h * x[:, 1] + 0.5 * h * h * x[:, 2]
            v = x[:, 1] + h * x[:, 2]
        return p, v.copy()

    def position_std(self, t: float) -> float:
        """Standard deviation of one predicted position coordinate at time ``t`` (same unit as z)."""
        if self.t is None:
            return math.inf
        h = max(0.0, float(t) - self.t)
        F = transition(h, self.order)
        P = F @ self.P @ F.T + process_noise(h, self.order, self.q)
        return math.sqrt(P[0, 0])

    def predicting(self, t: float) -> bool:
        """True when the estimate at ``t`` rests on prediction only (no accepted sample within ``stale_s``)."""
        return self.t_last is None or (float(t) - self.t_last) > self.stale_s


def filter_series(t_capture, z, t_query, *, latency_s: float = 0.0, **kw):
    """Run a :class:`KinematicFilter` over a whole sample series and read it at the query times.

    ``t_capture`` (M,) capture times (s), ``z`` (M, dim) samples (NaN rows = dropouts), ``t_query`` (K,) query
    times (s, increasing). A sample becomes usable at ``t_capture + latency_s``. Returns ``(p, v, predicting)``
    with shapes (K, dim), (K, dim), (K,); rows before the first usable sample are NaN with predicting True.
    """
    tc = np.asarray(t_capture, dtype=float).reshape(-1)
    zz = np.asarray(z, dtype=float)
    if zz.ndim == 1:
        zz = zz[:, None]
    tq = np.asarray(t_query, dtype=float).reshape(-1)
    if zz.shape[0] != tc.shape[0]:
        raise InputError(f"z: {zz.shape[0]} rows for {tc.shape[0]} capture times")
    kf = KinematicFilter(zz.shape[1], **kw)
    p = np.full((tq.size, zz.shape[1]), np.nan)
    v = np.full_like(p, np.nan)
    flag = np.ones(tq.size, dtype=bool)
    arrive = tc + float(latency_s)
    j = 0
    for i, t in enumerate(tq):
        while j < tc.size and arrive[j] <= t:
            kf.update(tc[j], zz[j])
            j += 1
        if kf.initialised:
            p[i], v[i] = kf.predict(t)
            flag[i] = kf.predicting(t)
    return p, v, flag


@jit
def _kf_fuse(x, P, h, q, r2, z, gate_sigma, gate_floor, angle_mask) -> bool:
    """One predict + update of the shared-covariance filter (module doc), in place on ``x`` (dim, n) and ``P``
    (n, n) when the sample passes the gate; returns whether it did. Compiled (runs ~160 times per simulated
    second in the follow loop; through NumPy the same ~20 small array operations cost ~40 us)."""
    n = P.shape[0]
    order = n - 1
    F = transition(h, order)
    Q = process_noise(h, order, q)
    dim = x.shape[0]
    x_pred = np.zeros((dim, n))
    for d in range(dim):
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += x[d, j] * F[i, j]
            x_pred[d, i] = acc
    FP = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += F[i, k] * P[k, j]
            FP[i, j] = acc
    P_pred = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += FP[i, k] * F[j, k]
            P_pred[i, j] = acc + Q[i, j]
    s = P_pred[0, 0] + r2  # innovation variance, the same for every coordinate
    gate = max(gate_sigma * math.sqrt(s), gate_floor)
    nu = np.empty(dim)
    for d in range(dim):
        e = z[d] - x_pred[d, 0]
        if angle_mask[d]:
            e = (e + math.pi) % (2.0 * math.pi) - math.pi
        nu[d] = e
        if abs(e) > gate:
            return False
    k = np.empty(n)
    for i in range(n):
        k[i] = P_pred[i, 0] / s  # Kalman gain
    for d in range(dim):
        for i in range(n):
            x[d, i] = x_pred[d, i] + nu[d] * k[i]
    for i in range(n):
        for j in range(n):
            P[i, j] = P_pred[i, j] - k[i] * P_pred[0, j]
    for i in range(n):
        for j in range(i + 1, n):
            a = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = a
            P[j, i] = a
    return True
