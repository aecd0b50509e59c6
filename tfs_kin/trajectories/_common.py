"""Shared pieces of the trajectory module: per-DOF argument checks, exact position extrema of Ruckig profiles
(community Ruckig's own ``position_extrema`` misses some) and Ruckig error mapping.

Ruckig (community edition) is used for every jerk-limited profile; this module never touches its waypoint
(cloud) feature. Ruckig reports a failed calculation either by raising ``ruckig.RuckigError`` or by returning an
error :class:`ruckig.Result`; :func:`calculate` turns both into :class:`~tfs_kin.errors.TrajectoryError`.
"""

from __future__ import annotations

import math

import numpy as np
import ruckig

from ..errors import InputError, TrajectoryError
from ..validation import finite_array

#: Absolute tolerance (m or rad) of every position-limit check: Ruckig's own position precision. Its profiles
#: meet the target only to ~1e-8 (the integrated end of a profile can lie a few 1e-9 past a target that sits
#: exactly on a limit), so a tighter check would reject valid trajectories to a clamped target.
POSITION_TOLERANCE = 1.0e-8

#: Velocities and accelerations whose magnitude is below this fraction of the DOF's limit are "at rest" for
#: the near-zero retry of :func:`calculate` (Ruckig can fail on denormal-sized current states).
NEAR_ZERO_FRACTION = 1.0e-12

SYNCHRONIZATION = {
    "time": ruckig.Synchronization.Time,
    "phase": ruckig.Synchronization.Phase,
    "none": ruckig.Synchronization.No,
}


def dof_vector(value, name: str, dofs: int | None, *, positive: bool = False, default=None) -> np.ndarray:
    """``value`` as a finite float vector of length ``dofs`` (a scalar is broadcast; ``None`` -> ``default``).

    ``dofs=None`` accepts any length (the first vector of a call fixes it). ``positive`` requires every entry
    to be > 0 (limits). Raises :class:`InputError` naming ``name``.
    """
    if value is None:
        if default is None:
            raise InputError(f"{name}: required")
        value = default
    arr = np.atleast_1d(finite_array(value, name))
    if arr.ndim != 1:
        raise InputError(f"{name}: expected a scalar or a 1-D vector, got shape {arr.shape}")
    if dofs is not None:
        if arr.size == 1 and dofs > 1:
            arr = np.full(dofs, float(arr[0]))
        elif arr.size != dofs:
            raise InputError(f"{name}: expected {dofs} values (one per DOF), got {arr.size}")
    if arr.size == 0:
        raise InputError(f"{name}: needs at least one DOF")
    if positive and not arr.min() > 0.0:
        k = int(np.argmin(arr > 0.0))
        raise InputError(f"{name}: every limit must be > 0, DOF {k} is {arr[k]}")
    return arr


def position_bounds(min_position, max_position, dofs: int) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper position limits, (dofs,) each; ``None`` (or an infinite entry) means unbounded.

    Raises :class:`InputError` on NaN, wrong length, or a lower limit above the upper one.
    """
    lo = _bound(min_position, "min_position", dofs, -math.inf)
    hi = _bound(max_position, "max_position", dofs, math.inf)
    if not (lo <= hi).all():
        k = int(np.argmax(lo > hi))
        raise InputError(f"min_position > max_position for DOF {k} ({lo[k]} > {hi[k]})")
    return lo, hi


def _bound(value, name: str, dofs: int, fill: float) -> np.ndarray:
    if value is None:
        return np.full(dofs, fill)
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim != 1 or arr.size not in (1, dofs):
        raise InputError(f"{name}: expected a scalar or {dofs} values, got shape {arr.shape}")
    if np.isnan(arr).any():
        raise InputError(f"{name}: contains NaN (use None or +-inf for an unbounded DOF)")
    return np.full(dofs, arr[0]) if arr.size == 1 else arr.copy()


def synchronization(name: str) -> ruckig.Synchronization:
    """Ruckig synchronisation mode for ``"time"`` (default), ``"phase"`` or ``"none"``."""
    try:
        return SYNCHRONIZATION[name]
    except (KeyError, TypeError):
        raise InputError(f"synchronization: {name!r} is not one of {', '.join(SYNCHRONIZATION)}") from None


def limit_violation(traj: ruckig.Trajectory, lo, hi):
    """First position limit crossed by ``traj``, checked at its exact extrema.

    ``lo``/``hi`` are sequences of per-DOF limits (+-inf = unbounded, not checked). Returns ``None`` when every
    DOF stays within ``[lo - tol, hi + tol]`` (tol = ``POSITION_TOLERANCE``), else ``(dof, extreme, limit)``.
    The extrema are Ruckig's ``position_extrema`` widened by the roots it misses (:func:`missed_extrema`), or
    :func:`dof_extrema` for a profile with a brake pre-phase.
    """
    extrema = profiles = None
    for k in range(len(lo)):
        low, high = lo[k], hi[k]
        if low == -math.inf and high == math.inf:
            continue
        if extrema is None:
            extrema, profiles = traj.position_extrema, traj.profiles[0]
        profile = profiles[k]
        if profile.brake.duration > 0.0:
            pmin, pmax = dof_extrema(profile)
        else:
            e = extrema[k]
            pmin, pmax = missed_extrema(profile, e.min, e.max)
        if pmin < low - POSITION_TOLERANCE:
            return k, pmin, low
        if pmax > high + POSITION_TOLERANCE:
            return k, pmax, high
    return None


def dof_extrema(profile: ruckig.Profile) -> tuple[float, float]:
    """Exact lowest and highest position of one DOF's Ruckig profile (its brake pre-phases included).

    Written here because community Ruckig's ``Trajectory.position_extrema`` misses extrema inside phases
    (pantor/ruckig#215, fixed only in Ruckig Pro; measured: 0.233 reported for a true 0.299). In each phase
    the jerk j is constant, so v(s) = v + a s + j s^2 / 2 and p(s) = p + v s + a s^2 / 2 + j s^3 / 6: the
    extrema are the phase boundaries and the roots of v(s) inside the phase. A phase whose boundary
    velocities have the same sign and whose acceleration keeps its sign has a monotone v without a root, so
    it is skipped.
    """
    P, V, A = profile.p, profile.v, profile.a
    lo, hi = min(P), max(P)
    if min(V) < 0.0 < max(V) or min(A) < 0.0 < max(A):  # else v keeps its sign: p is monotone
        T = J = None
        for i in range(7):
            if V[i] * V[i + 1] >= 0.0 and A[i] * A[i + 1] >= 0.0:
                continue
            if T is None:
                T, J = profile.t, profile.j
            lo, hi = _phase_extrema(T[i], J[i], A[i], V[i], P[i], lo, hi)
    brake = profile.brake
    if brake.duration > 0.0:
        bt, bj, ba, bv, bp = brake.t, brake.j, brake.a, brake.v, brake.p
        for i in range(2):
            if bt[i] > 0.0:
                lo, hi = min(lo, bp[i]), max(hi, bp[i])
                lo, hi = _phase_extrema(bt[i], bj[i], ba[i], bv[i], bp[i], lo, hi)
    return lo, hi


def missed_extrema(profile: ruckig.Profile, lo: float, hi: float) -> tuple[float, float]:
    """(lo, hi) of Ruckig's ``position_extrema`` widened by what it misses (pantor/ruckig#215): community
    Ruckig only looks for velocity roots in phases with j != 0. In a phase with j == 0 the velocity
    v + a s is linear, so it has a root s = -v / a exactly when the boundary velocities change sign; the
    position there is p + v s + a s^2 / 2. (Brake pre-phases are not covered: use :func:`dof_extrema`.)"""
    V = profile.v
    if not min(V) < 0.0 < max(V):
        return lo, hi
    J = profile.j
    P = A = None
    for i in range(7):
        if V[i] * V[i + 1] < 0.0 and J[i] == 0.0:
            if P is None:
                P, A = profile.p, profile.a
            s = -V[i] / A[i]
            x = P[i] + s * (V[i] + 0.5 * A[i] * s)
            lo, hi = min(lo, x), max(hi, x)
    return lo, hi


def _phase_extrema(t: float, j: float, a: float, v: float, p: float, lo: float, hi: float):
    """Widen (lo, hi) by the positions where v(s) = 0 for s in (0, t) within one constant-jerk phase."""
    if t <= 0.0:
        return lo, hi
    if j == 0.0:
        roots = (-v / a,) if a != 0.0 else ()
    else:
        disc = a * a - 2.0 * j * v
        if disc < 0.0:
            return lo, hi
        r = math.sqrt(disc)
        roots = ((-a + r) / j, (-a - r) / j)
    for s in roots:
        if 0.0 < s < t:
            x = p + s * (v + s * (0.5 * a + s * j / 6.0))
            lo, hi = min(lo, x), max(hi, x)
    return lo, hi


def trajectory_extrema(traj: ruckig.Trajectory) -> tuple[list[float], list[float]]:
    """Exact per-DOF (min, max) positions of a Ruckig trajectory (lists of dofs floats)."""
    ext = [dof_extrema(profile) for profile in traj.profiles[0]]
    return [e[0] for e in ext], [e[1] for e in ext]


def snap_near_zero(values: list[float], limits: np.ndarray) -> list[float]:
    """Entries smaller than ``NEAR_ZERO_FRACTION`` times their limit replaced by exactly 0."""
    return [0.0 if abs(x) < NEAR_ZERO_FRACTION * lim else float(x) for x, lim in zip(values, limits, strict=True)]


def ruckig_message(exc: Exception | ruckig.Result) -> str:
    """A one-line reason from a Ruckig exception or result code."""
    if isinstance(exc, ruckig.Result):
        return f"Ruckig returned {exc.name}"
    text = " ".join(str(exc).split())
    return text[:300] if text else type(exc).__name__


def calculate(inp: ruckig.InputParameter, dofs: int, what: str) -> ruckig.Trajectory:
    """Offline Ruckig ``calculate()`` of ``inp``; on failure one retry with near-zero current states snapped to
    rest, then :class:`TrajectoryError` naming ``what`` and Ruckig's reason.

    Ruckig fails (``ErrorExecutionTimeCalculation``) with extreme limit ratios and, rarely, on denormal-sized
    velocities/accelerations; the retry covers the second case, whose effect on the result is below 1e-12 of
    the limits. The returned trajectory has a finite duration.
    """
    otg = ruckig.Ruckig(dofs)
    traj = ruckig.Trajectory(dofs)
    reason = _try(otg, inp, traj)
    if reason is not None:
        v0, a0 = list(inp.current_velocity), list(inp.current_acceleration)
        v1 = snap_near_zero(v0, np.asarray(inp.max_velocity))
        a1 = snap_near_zero(a0, np.asarray(inp.max_acceleration))
        if v1 != v0 or a1 != a0:
            inp.current_velocity, inp.current_acceleration = v1, a1
            if _try(otg, inp, traj) is None:
                reason = None
    if reason is None and not (math.isfinite(traj.duration) and traj.duration >= 0.0):
        reason = f"non-finite duration {traj.duration}"
    if reason is not None:
        raise TrajectoryError(f"{what}: Ruckig could not compute a trajectory ({reason})")
    return traj


def _try(otg: ruckig.Ruckig, inp: ruckig.InputParameter, traj: ruckig.Trajectory) -> str | None:
    try:
        result = otg.calculate(inp, traj)
    except (ruckig.RuckigError, RuntimeError, ValueError) as exc:
        return ruckig_message(exc)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        return ruckig_message(result)
    return None


def reachable_state(v0: np.ndarray, a0: np.ndarray, vmax, amax, jmax, who: str) -> None:
    """Reject a current state from which the velocity/acceleration limits cannot hold.

    With |jerk| <= j the acceleration a0 needs a0^2/(2 j) of velocity change to return to 0, so the velocity
    inevitably passes v0 + a0 |a0| / (2 j); beyond +-max_velocity (or |a0| > max_acceleration) every trajectory
    violates a limit (Ruckig would brake back into them), so :class:`TrajectoryError`.
    """
    rel = 1.0 + 1.0e-9
    abs_a = np.abs(a0)
    v_ext = v0 + a0 * abs_a / (2.0 * jmax)
    if (abs_a <= amax * rel).all() and (np.maximum(np.abs(v0), np.abs(v_ext)) <= vmax * rel).all():
        return
    for bad, what in (
        (np.abs(a0) > amax * rel, "acceleration is beyond max_acceleration"),
        (np.abs(v0) > vmax * rel, "velocity is beyond max_velocity"),
        (np.abs(v_ext) > vmax * rel, "acceleration carries the velocity past max_velocity"),
    ):
        if np.any(bad):
            k = int(np.argmax(bad))
            raise TrajectoryError(
                f"{who}: the current {what} for DOF {k} (v = {v0[k]:.6g}, a = {a0[k]:.6g}): no trajectory "
                "from this state respects the limits"
            )
