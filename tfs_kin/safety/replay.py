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

from ..errors import InputError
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
    a channel the study does not simulate reads its home value. The perimeter detectors are evaluated on the
    beam geometry of those readings (:meth:`SafetyInputs.from_encoders`); the other switches read "nothing
    pressed" unless a fault is injected. ``injections``: ``"fault@t"`` strings or
    :class:`~tfs_kin.safety.faults.Injection` objects, times from ``t_s[0]``; one after the end of the run is
    an :class:`InputError` (it could never act).
    """
    t = increasing_time(t_s, "t_s")
    n = t.size

    def enc(x, home):
        return np.full(n, home) if x is None else finite_array(x, "encoder", (n,))

    rx_, lx_ = enc(rx, 0.0), enc(lx, 0.0)
    rz_, lz_ = enc(rz, GEOMETRY.vertical_home_m), enc(lz, GEOMETRY.vertical_home_m)
    injector = FaultInjector(injections)
    late = [i for i in injector.injections if i.t_s > t[-1] - t[0]]
    if late:
        raise InputError(f"fault {late[0].fault}@{late[0].t_s:g} is injected after the end of the run "
                         f"({t[-1] - t[0]:g} s)")  # fmt: skip
    sup = Supervisor(config=config or SupervisorConfig(), injector=injector)
    sup.arm(mode, xray=True)
    drives = np.zeros(n, dtype=bool)
    xray = np.zeros(n, dtype=bool)
    trip = None
    for k in range(n):
        out = sup.step(float(t[k]), SafetyInputs.from_encoders(rx_[k], lx_[k], rz_[k], lz_[k]))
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
    if y.ndim != 2 or y.shape != v.shape or y.shape[0] != t.size:
        raise InputError(f"brake_trajectory: y_m {y.shape} and v_mps {v.shape} must both be (N, n) with N = "
                         f"{t.size} samples")  # fmt: skip
    try:
        a = np.broadcast_to(finite_array(decel_mps2, "decel_mps2"), (y.shape[1],))
    except ValueError:
        raise InputError(f"decel_mps2: one value or one per column ({y.shape[1]}) expected") from None
    if np.any(a <= 0.0):
        raise InputError(f"decel_mps2: every deceleration must be > 0 m/s^2, got {a.tolist()}")
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or not (0 <= k < t.size):
        raise InputError(f"brake_trajectory: k must be a sample index in 0..{t.size - 1}, got {k!r}")
    tau = t[k:] - t[k]
    v0, y0 = v[k], y[k]
    t_stop = np.abs(v0) / a
    s = np.sign(v0)
    moving = tau[:, None] < t_stop[None, :]
    tt = np.minimum(tau[:, None], t_stop[None, :])
    v[k:] = np.where(moving, s * (np.abs(v0) - a * tau[:, None]), 0.0)
    y[k:] = y0 + s * (np.abs(v0) * tt - 0.5 * a * tt**2)
    return y, v
