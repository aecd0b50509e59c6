"""Supervising a study whose trajectory is computed in one batch (linear and pitch studies).

A closed-loop study that steps tick by tick calls :meth:`Supervisor.step` itself (the follow study does). The
linear study's compiled simulator and the pitch study's kinematic tracker compute a whole trajectory at once;
for them the supervisor is *replayed* over the trajectory's encoder readings. This is exact, not an
approximation: until the first trip the supervisor only reads the trajectory (it commands nothing while every
loop is intact), so the trajectory up to the trip tick is the one the supervised system would have followed. From
the trip tick on the drives are disabled: :func:`brake_trajectory` replaces the rest of the trajectory by the
braked motion (zero voltage, brakes engaged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import GEOMETRY
from ..validation import finite_array, increasing_time
from .faults import FaultInjector
from .supervisor import SafetyInputs, Supervisor, SupervisorConfig

#: Brake deceleration of a disabled channel (m/s^2). Assumptions: the platform decelerated at about 0.7 m/s^2
#: in the seed's walk (Section 5.3); the axes' brakes are taken to stop them at 5 m/s^2.
BRAKE_DECEL_MPS2 = {"platform": 0.7, "axis": 5.0}


@dataclass(frozen=True)
class SupervisedRun:
    """The supervisor's decisions over a batch trajectory (one entry per sample)."""

    trip_index: int | None  # first sample with the drives disabled, or None
    drives_enabled: np.ndarray  # (N,) bool
    xray_on: np.ndarray  # (N,) bool
    events: list  # JSON-ready event dicts (``events`` of the results schema)


def supervise(t_s, injections=(), *, rx=None, lx=None, rz=None, lz=None, config: SupervisorConfig | None = None,
              mode: str = "auto") -> SupervisedRun:  # fmt: skip
    """Replay a :class:`Supervisor` (armed in ``mode`` with x-ray enabled) over sample times ``t_s`` (s).

    ``rx``, ``lx`` (m, 0 = mid-travel) and ``rz``, ``lz`` (m, beam height) are the encoder readings per sample;
    a channel the study does not simulate reads its home value. ``injections``: ``"fault@t"`` strings or
    :class:`~tfs_kin.safety.faults.Injection` objects.
    """
    t = increasing_time(t_s, "t_s")
    n = t.size

    def enc(x, home):
        return np.full(n, home) if x is None else finite_array(x, "encoder", (n,))

    rx_, lx_ = enc(rx, 0.0), enc(lx, 0.0)
    rz_, lz_ = enc(rz, GEOMETRY.vertical_home_m), enc(lz, GEOMETRY.vertical_home_m)
    sup = Supervisor(config=config or SupervisorConfig(), injector=FaultInjector(injections))
    sup.arm(mode, xray=True)
    drives = np.zeros(n, dtype=bool)
    xray = np.zeros(n, dtype=bool)
    trip = None
    for k in range(n):
        out = sup.step(float(t[k]), SafetyInputs(rx_m=float(rx_[k]), lx_m=float(lx_[k]), rz_m=float(rz_[k]),
                                                 lz_m=float(lz_[k])))  # fmt: skip
        drives[k], xray[k] = out.drives_enabled, out.xray_on
        if trip is None and not out.drives_enabled:
            trip = k
    return SupervisedRun(trip, drives, xray, sup.event_dicts())


def brake_trajectory(t_s, y_m, v_mps, k: int, decel_mps2) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities when the drives are disabled from sample ``k`` on.

    Each column j of ``y_m``/``v_mps`` ((N, n), m and m/s) keeps its state at sample ``k`` and decelerates at
    ``decel_mps2[j]`` (m/s^2) to rest: v(t) = sign(v_k) max(|v_k| - a (t - t_k), 0), y(t) = y_k + integral of v.
    """
    t = increasing_time(t_s, "t_s")
    y = np.array(finite_array(y_m, "y_m"), dtype=float, copy=True)
    v = np.array(finite_array(v_mps, "v_mps"), dtype=float, copy=True)
    if y.ndim == 1:
        y, v = y[:, None], v[:, None]
    a = np.broadcast_to(np.asarray(decel_mps2, dtype=float), (y.shape[1],))
    if not (0 <= k < t.size):
        return y, v
    tau = t[k:] - t[k]
    v0, y0 = v[k], y[k]
    t_stop = np.abs(v0) / a
    s = np.sign(v0)
    moving = tau[:, None] < t_stop[None, :]
    tt = np.minimum(tau[:, None], t_stop[None, :])
    v[k:] = np.where(moving, s * (np.abs(v0) - a * tau[:, None]), 0.0)
    y[k:] = y0 + s * (np.abs(v0) * tt - 0.5 * a * tt**2)
    return y, v
