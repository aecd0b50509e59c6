"""Offline point-to-point moves: synchronised, jerk-limited, ending at rest on the target (Ruckig ``calculate``).

Community Ruckig accepts ``min_position``/``max_position`` but ignores them (see ``docs/trajectories.md``), so
:func:`plan` enforces position limits itself:

1. the target (and the current position) must lie within the limits, and the current velocity/acceleration
   must allow the velocity and acceleration limits to hold (see :func:`_common.reachable_state`), else
   :class:`TrajectoryError`;
2. the time-optimal Ruckig trajectory is computed without position limits ("direct"); if its exact position
   extrema stay within the limits it is returned unchanged -- its duration is bare Ruckig's;
3. otherwise -- the current velocity carries a DOF past a limit before it can turn round, which a
   synchronised or ``minimum_duration``-stretched profile does later than a time-optimal one -- each DOF takes
   its own time-optimal profile, unsynchronised and not stretched, and then rests on its target until
   ``minimum_duration`` ("unsynchronised"). A time-optimal profile brakes as hard as the limits allow, so it
   has the smallest excursion (a stop to v = a = 0 through Ruckig's velocity interface runs farther: it must
   also bring the acceleration back to 0);
4. if even that crosses a limit, no trajectory can respect it: :class:`TrajectoryError`.
"""

from __future__ import annotations

import math

import numpy as np
import ruckig

from ..errors import InputError, TrajectoryError
from ..validation import finite_scalar
from . import _common as C


class PlannedTrajectory:
    """A jerk-limited move: one Ruckig trajectory, then at rest on the target (until :attr:`duration`).

    Attributes
    ----------
    duration : float
        Total time (s); every DOF is at rest on the target from then on (and possibly earlier).
    strategy : str
        ``"direct"`` (bare Ruckig) or ``"unsynchronised"`` (see the module docstring).
    dofs : int
        Number of degrees of freedom.
    trajectory : ruckig.Trajectory
        The Ruckig trajectory; ``segments`` is ``((0.0, trajectory),)``.
    """

    def __init__(self, trajectory, strategy: str, target: np.ndarray, minimum_duration: float | None = None):
        self.trajectory = trajectory
        self.segments = ((0.0, trajectory),)
        self.strategy = strategy
        self.dofs = int(target.size)
        self.target = target.copy()
        self.duration = max(float(trajectory.duration), minimum_duration or 0.0)

    def at_time(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration, (dofs,) each, at time ``t`` (s) from the start.

        ``t`` beyond the motion returns the final state (at rest on the target); negative ``t`` raises
        :class:`InputError`. This is Ruckig's closed-form ``at_time`` (piecewise-cubic in t).
        """
        t = finite_scalar(t, "t")
        if t < 0.0:
            raise InputError(f"t: must be >= 0, got {t}")
        p, v, a = self.trajectory.at_time(min(t, self.trajectory.duration))
        return np.asarray(p, dtype=float), np.asarray(v, dtype=float), np.asarray(a, dtype=float)

    def sample(self, dt: float = 1.0e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The trajectory on a uniform grid ``0, dt, 2 dt, ...`` plus the end time.

        Returns ``(t, p, v, a)``: ``t`` (N,) s and ``p``, ``v``, ``a`` (N, dofs) in the DOFs' units.
        """
        dt = finite_scalar(dt, "dt", positive=True)
        n = int(math.floor(self.duration / dt)) + 1
        times = np.arange(n) * dt
        if times[-1] < self.duration:
            times = np.append(times, self.duration)
        out = np.empty((3, times.size, self.dofs))
        end = self.trajectory.duration
        at_time = self.trajectory.at_time
        for i, t in enumerate(times.tolist()):
            out[:, i, :] = at_time(min(t, end))
        return times, out[0], out[1], out[2]

    def position_extrema(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact lowest and highest position of each DOF, (dofs,) each, from the closed-form phases of the
        Ruckig profiles (not Ruckig's ``position_extrema``, which misses some: pantor/ruckig#215)."""
        lo, hi = C.trajectory_extrema(self.trajectory)
        return np.asarray(lo), np.asarray(hi)

    def __repr__(self) -> str:
        return f"PlannedTrajectory(dofs={self.dofs}, duration={self.duration:.6g} s, strategy={self.strategy!r})"


def plan(
    current,
    target,
    max_velocity,
    max_acceleration,
    max_jerk,
    min_position=None,
    max_position=None,
    current_velocity=None,
    current_acceleration=None,
    *,
    minimum_duration: float | None = None,
    synchronization: str = "time",
) -> PlannedTrajectory:
    """Time-optimal jerk-limited move from the current state to ``target``, ending at rest (v = a = 0).

    All DOFs arrive together (``synchronization="time"``; ``"phase"`` keeps them on a straight line when
    possible, ``"none"`` lets each DOF finish on its own). Limits are symmetric per DOF: ``|v| <= max_velocity``,
    ``|a| <= max_acceleration``, ``|da/dt| <= max_jerk`` (scalars are broadcast). ``min_position`` /
    ``max_position`` (``None`` or +-inf entries = unbounded) are enforced by this function as described in the
    module docstring. Units are the DOFs' own (m, rad) and s.

    Parameters
    ----------
    current, target : array_like, (dofs,)
        Current and target position.
    current_velocity, current_acceleration : array_like, optional
        Current state, zero by default.
    minimum_duration : float, optional
        Stretch the move to at least this duration (s).

    Returns
    -------
    PlannedTrajectory

    Raises
    ------
    InputError
        NaN/inf, wrong lengths, non-positive limits.
    TrajectoryError
        Current or target position outside the limits, a current state from which the velocity limit is
        inevitably exceeded (|v0 + a0 |a0| / (2 j)| > max_velocity) or |a0| > max_acceleration, a stop that
        cannot avoid crossing a position limit, or a Ruckig calculation failure (e.g.
        ``ErrorExecutionTimeCalculation`` with extreme limit ratios).
    """
    p0 = C.dof_vector(current, "current", None)
    dofs = p0.size
    pf = C.dof_vector(target, "target", dofs)
    vmax = C.dof_vector(max_velocity, "max_velocity", dofs, positive=True)
    amax = C.dof_vector(max_acceleration, "max_acceleration", dofs, positive=True)
    jmax = C.dof_vector(max_jerk, "max_jerk", dofs, positive=True)
    v0 = C.dof_vector(current_velocity, "current_velocity", dofs, default=np.zeros(dofs))
    a0 = C.dof_vector(current_acceleration, "current_acceleration", dofs, default=np.zeros(dofs))
    lo, hi = C.position_bounds(min_position, max_position, dofs)
    sync = C.synchronization(synchronization)
    t_min = None
    if minimum_duration is not None:
        t_min = finite_scalar(minimum_duration, "minimum_duration", nonnegative=True)

    _inside(p0, lo, hi, "current position")
    _inside(pf, lo, hi, "target")
    C.reachable_state(v0, a0, vmax, amax, jmax, "plan")

    def move_input(sync_mode, min_dur):
        inp = ruckig.InputParameter(dofs)
        inp.current_position = p0.tolist()
        inp.current_velocity = v0.tolist()
        inp.current_acceleration = a0.tolist()
        inp.target_position = pf.tolist()
        inp.target_velocity = [0.0] * dofs
        inp.target_acceleration = [0.0] * dofs
        inp.max_velocity = vmax.tolist()
        inp.max_acceleration = amax.tolist()
        inp.max_jerk = jmax.tolist()
        inp.synchronization = sync_mode
        if min_dur is not None and min_dur > 0.0:
            inp.minimum_duration = min_dur
        return inp

    direct = C.calculate(move_input(sync, t_min), dofs, "plan")
    bounded = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    if not bounded or C.limit_violation(direct, lo, hi) is None:
        return PlannedTrajectory(direct, "direct", pf)

    # every DOF on its own time-optimal profile (no synchronisation, no stretching), then at rest on the
    # target until minimum_duration: the time-optimal profile brakes as hard as the limits allow, so it has
    # the smallest excursion
    alone = C.calculate(move_input(ruckig.Synchronization.No, None), dofs, "plan")
    crossed = C.limit_violation(alone, lo, hi)
    if crossed is None:
        return PlannedTrajectory(alone, "unsynchronised", pf, minimum_duration=t_min)
    k, value, limit = crossed
    raise TrajectoryError(
        f"plan: DOF {k} cannot stop before its position limit {limit:.6g}: braking as hard as the limits allow "
        f"from v = {v0[k]:.6g}, a = {a0[k]:.6g} still reaches {value:.6g}"
    )


def _inside(p: np.ndarray, lo: np.ndarray, hi: np.ndarray, what: str) -> None:
    bad = (p < lo - C.POSITION_TOLERANCE) | (p > hi + C.POSITION_TOLERANCE)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise TrajectoryError(f"plan: {what} of DOF {k} ({p[k]:.6g}) is outside [{lo[k]:.6g}, {hi[k]:.6g}]")
