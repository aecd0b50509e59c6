"""Online setpoint smoothing: sparse (e.g. 60 Hz camera) targets -> jerk-limited setpoints every control tick.

:class:`OnlineSmoother` wraps Ruckig's online ``update()`` (community API, position interface, no waypoints) and
enforces position limits, which community Ruckig ignores:

* every target is clamped into ``[min_position, max_position]``;
* each time Ruckig computes a new trajectory (a new target), its exact position extrema are checked; if it
  would cross a limit (the current velocity carries a DOF past it), the smoother does not follow it and brakes
  instead -- **safe fallback: brake at maximum deceleration**, i.e. Ruckig's velocity interface to v = a = 0,
  the shortest jerk-limited stop, each DOF on its own. It tries the target again on the next new target and
  when it has stopped. Starting from a state whose stop is inside the limits (checked at construction and in
  :meth:`OnlineSmoother.reset`), every trajectory it follows stays within the limits;
* a Ruckig calculation failure also falls back to braking; if braking fails too, :class:`TrajectoryError`.

The per-tick path is plain Python lists (numpy array creation would cost more than Ruckig's own update).
"""

from __future__ import annotations

import math

import numpy as np
import ruckig

from .. import params
from ..errors import InputError, TrajectoryError
from ..validation import finite_scalar
from . import _common as C

_OK = (ruckig.Result.Working, ruckig.Result.Finished)


class OnlineSmoother:
    """Jerk-limited setpoint generator running at ``1/dt`` Hz towards the latest target.

    Parameters
    ----------
    dofs : int
        Number of degrees of freedom.
    dt : float
        Control period (s); default ``1 / params.RATES.control_hz`` (1 kHz).
    max_velocity, max_acceleration, max_jerk : float or array_like (dofs,)
        Symmetric limits per DOF (units/s, /s^2, /s^3), > 0.
    min_position, max_position : float or array_like (dofs,), optional
        Position limits (``None`` or +-inf entries: unbounded), enforced as in the module docstring.
    initial_position, initial_velocity, initial_acceleration : array_like (dofs,), optional
        Start state. Without ``initial_position`` the smoother starts at rest on the first (clamped) target.
    synchronization : str
        ``"time"`` (all DOFs arrive together), ``"phase"`` or ``"none"``.

    Attributes
    ----------
    braking : bool
        True while the safe fallback (braking to rest) is active.
    clamped : bool
        True when the latest target had to be clamped into the position limits.
    limit_breach : bool
        True if a stop could not avoid crossing a limit (only possible after an external state change).
    """

    def __init__(
        self,
        dofs: int,
        dt: float | None = None,
        max_velocity=None,
        max_acceleration=None,
        max_jerk=None,
        min_position=None,
        max_position=None,
        *,
        initial_position=None,
        initial_velocity=None,
        initial_acceleration=None,
        synchronization: str = "time",
    ):
        if isinstance(dofs, bool) or not isinstance(dofs, (int, np.integer)) or dofs < 1:
            raise InputError(f"dofs: expected a positive integer, got {dofs!r}")
        self.dofs = n = int(dofs)
        self.dt = finite_scalar(1.0 / params.RATES.control_hz if dt is None else dt, "dt", positive=True)
        self._vmax = C.dof_vector(max_velocity, "max_velocity", n, positive=True)
        self._amax = C.dof_vector(max_acceleration, "max_acceleration", n, positive=True)
        self._jmax = C.dof_vector(max_jerk, "max_jerk", n, positive=True)
        self._lo, self._hi = C.position_bounds(min_position, max_position, n)
        self._lo_list, self._hi_list = self._lo.tolist(), self._hi.tolist()
        self._vmax_list = self._vmax.tolist()
        self._bounded = bool(np.any(np.isfinite(self._lo)) or np.any(np.isfinite(self._hi)))
        self._sync = C.synchronization(synchronization)

        self._otg = ruckig.Ruckig(n, self.dt)
        self._inp = inp = ruckig.InputParameter(n)
        self._out = ruckig.OutputParameter(n)
        inp.max_velocity = self._vmax.tolist()
        inp.max_acceleration = self._amax.tolist()
        inp.max_jerk = self._jmax.tolist()
        inp.target_velocity = [0.0] * n
        inp.target_acceleration = [0.0] * n
        inp.synchronization = self._sync
        self._raw = None
        self._target = None
        self._started = False
        self._last_result = ruckig.Result.Finished
        self._tracking = True
        self.braking = False
        self._tick = self.update = self._build_update()
        self.clamped = False
        self.limit_breach = False
        if initial_position is not None:
            self.reset(initial_position, initial_velocity, initial_acceleration)
        elif initial_velocity is not None or initial_acceleration is not None:
            raise InputError("initial_velocity/initial_acceleration need initial_position")

    # ------------------------------------------------------------------------------------------------ state
    def reset(self, position, velocity=None, acceleration=None) -> None:
        """Restart from the given state (the target stays). Raises :class:`TrajectoryError` when the position
        is outside the limits, when the velocity/acceleration limits cannot hold from this state (see
        ``plan``), or when the shortest stop from this state would cross a position limit."""
        n = self.dofs
        p = C.dof_vector(position, "position", n)
        v = C.dof_vector(velocity, "velocity", n, default=np.zeros(n))
        a = C.dof_vector(acceleration, "acceleration", n, default=np.zeros(n))
        tol = C.POSITION_TOLERANCE
        bad = (p < self._lo - tol) | (p > self._hi + tol)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise TrajectoryError(f"OnlineSmoother: position of DOF {k} ({p[k]:.6g}) is outside its limits")
        C.reachable_state(v, a, self._vmax, self._amax, self._jmax, "OnlineSmoother")
        if self._bounded and (np.any(v != 0.0) or np.any(a != 0.0)):
            brake = C.calculate(self._brake_input(p, v, a), n, "OnlineSmoother (initial stop)")
            crossed = C.limit_violation(brake, self._lo, self._hi)
            if crossed is not None:
                k, value, limit = crossed
                raise TrajectoryError(
                    f"OnlineSmoother: DOF {k} cannot stop before its limit {limit:.6g} (stop reaches {value:.6g})"
                )
        self._otg.reset()
        inp = self._inp
        inp.current_position, inp.current_velocity, inp.current_acceleration = p.tolist(), v.tolist(), a.tolist()
        if self._target is None:
            self._target = np.clip(p, self._lo, self._hi).tolist()
            inp.target_position = self._target
        self._track_interface()
        self._raw = None  # the next target counts as new: its trajectory gets checked
        self._started = True
        self.braking = False  # also refreshes the hot-path flag
        self.limit_breach = False

    @property
    def position(self) -> np.ndarray:
        """Latest setpoint position, (dofs,)."""
        return np.asarray(self._inp.current_position, dtype=float)

    @property
    def velocity(self) -> np.ndarray:
        """Latest setpoint velocity, (dofs,)."""
        return np.asarray(self._inp.current_velocity, dtype=float)

    @property
    def acceleration(self) -> np.ndarray:
        """Latest setpoint acceleration, (dofs,)."""
        return np.asarray(self._inp.current_acceleration, dtype=float)

    @property
    def target(self) -> np.ndarray | None:
        """The latest target after clamping into the position limits (None before the first one)."""
        return None if self._target is None else np.asarray(self._target, dtype=float)

    @property
    def new_calculation(self) -> bool:
        """True when the last :meth:`update` computed a new trajectory."""
        return bool(self._out.new_calculation)

    @property
    def trajectory(self) -> ruckig.Trajectory:
        """The Ruckig trajectory being followed (starting at the state of its calculation)."""
        return self._out.trajectory

    # ------------------------------------------------------------------------------------------------ tick
    def update(self, target_position) -> tuple[list[float], list[float], list[float]]:
        """One control tick towards ``target_position`` (the latest target; repeat it between new ones).

        Returns the next setpoint ``(p, v, a)`` as lists of ``dofs`` floats, reached ``dt`` after the previous
        one, with ``|v| <= max_velocity``, ``|a| <= max_acceleration``, ``|a_k - a_(k-1)| <= max_jerk dt`` and,
        with position limits, ``min_position <= p <= max_position``. Raises :class:`InputError` for a NaN or
        wrongly sized target, :class:`TrajectoryError` if Ruckig fails even to brake.

        (Each instance replaces this method by an equivalent closure over its Ruckig objects, built by
        :meth:`_build_update`, which saves the attribute look-ups of a 1 kHz loop.)
        """
        return self._tick(target_position)

    def _build_update(self):
        otg, inp, out = self._otg, self._inp, self._out
        bounded, ok, ndarray = self._bounded, _OK, np.ndarray
        errors = (ruckig.RuckigError, RuntimeError, ValueError)

        def update(target_position):
            if type(target_position) is ndarray:
                raw = target_position.tolist()
                if type(raw) is not list:
                    raw = [raw]
            elif type(target_position) is list:
                raw = target_position
            elif isinstance(target_position, tuple):
                raw = list(target_position)
            else:
                raw = [target_position]
            changed = raw != self._raw
            if changed:
                self._set_target(raw)
            if self._slow:  # not started yet, or braking
                if not self._started:
                    self.reset(self._target)
                if self.braking:
                    self._step_braking(changed)
                    out.pass_to_input(inp)
                    return out.new_position, out.new_velocity, out.new_acceleration
            # hot path (inlined _run): follow the current trajectory, check a new one at its extrema
            try:
                result = otg.update(inp, out)
            except errors as exc:
                self._fallback_brake(C.ruckig_message(exc))
            else:
                if result not in ok:
                    self._fallback_brake(C.ruckig_message(result))
                elif changed and bounded and not self._safe():
                    # (Ruckig recalculates exactly when its input changed, i.e. on a new target here:
                    # reset() clears _raw so that the first tick after it counts as one)
                    self._fallback_brake(None)
            out.pass_to_input(inp)
            return out.new_position, out.new_velocity, out.new_acceleration

        update.__doc__ = OnlineSmoother.update.__doc__
        return update

    @property
    def braking(self) -> bool:
        """True while the safe fallback (braking to rest) is active."""
        return self._braking

    @braking.setter
    def braking(self, value: bool) -> None:
        self._braking = bool(value)
        self._slow = self._braking or not self._started

    def _set_target(self, raw: list) -> None:
        if len(raw) != self.dofs:
            raise InputError(f"target_position: expected {self.dofs} values, got {len(raw)}")
        target = []
        clamped = False
        for k, x in enumerate(raw):
            try:
                x = float(x)
            except (TypeError, ValueError):
                raise InputError(f"target_position: DOF {k} is not a number ({x!r})") from None
            if not math.isfinite(x):
                raise InputError(f"target_position: DOF {k} is {x}")
            lo, hi = self._lo_list[k], self._hi_list[k]
            if x < lo or x > hi:
                x = min(max(x, lo), hi)
                clamped = True
            target.append(x)
        self._raw = list(raw)
        self._target = target
        self.clamped = clamped
        self._inp.target_position = target
        if self._inp.synchronization != self._sync and not self.braking:
            self._inp.synchronization = self._sync

    def _run(self) -> str | None:
        """Ruckig online update; None on success, else the reason."""
        try:
            result = self._otg.update(self._inp, self._out)
        except (ruckig.RuckigError, RuntimeError, ValueError) as exc:
            return C.ruckig_message(exc)
        self._last_result = result
        if result in _OK:
            return None
        return C.ruckig_message(result)

    def _safe(self) -> bool:
        """True when the trajectory Ruckig just computed stays within the position limits.

        Per DOF, cheapest proof first:

        1. from a state inside the limits Ruckig needs no brake pre-phase, so |v| <= max_velocity throughout,
           and a DOF that starts at p and ends at pf after T seconds satisfies
           p(t) <= min(p + vmax t, pf + vmax (T - t)) <= (p + pf + vmax T) / 2 (and the mirror bound below);
        2. Ruckig's own ``position_extrema`` (C++): every value it reports is a point of the trajectory, so a
           reported crossing is real; it misses only velocity roots inside constant-acceleration phases
           (``j == 0``, pantor/ruckig#215), which :func:`_common.missed_extrema` adds: such a phase has a
           linear velocity, so it has a root only where its boundary velocities change sign;
        There is no brake pre-phase to check: Ruckig adds one only for a state beyond the velocity or
        acceleration limits (or inevitably carried beyond them), which ``reset`` rejects and Ruckig's own
        setpoints never are (beyond rounding, whose effect is far below ``POSITION_TOLERANCE``).
        """
        if not self._bounded:
            return True
        traj = self._out.trajectory
        reach = traj.duration * 1.000001
        p = self._inp.current_position
        lo, hi, vmax = self._lo_list, self._hi_list, self._vmax_list
        end = self._target if self._tracking else None
        extrema = profiles = None
        tol = C.POSITION_TOLERANCE
        for k in range(self.dofs):
            if end is None:
                mid, half = p[k], vmax[k] * reach
            else:
                mid, half = 0.5 * (p[k] + end[k]), 0.5 * vmax[k] * reach
            low_ok, high_ok = lo[k] <= mid - half, mid + half <= hi[k]
            if low_ok and high_ok:
                continue
            if extrema is None:
                extrema, profiles = traj.position_extrema, traj.profiles[0]
            e = extrema[k]
            # only the side the bound could not clear (each nanobind property read costs ~0.25 us)
            pmin = lo[k] if low_ok else e.min
            pmax = hi[k] if high_ok else e.max
            if pmin < lo[k] - tol or pmax > hi[k] + tol:
                return False
            pmin, pmax = C.missed_extrema(profiles[k], pmin, pmax)
            if pmin < lo[k] - tol or pmax > hi[k] + tol:
                return False
        return True

    def _step_braking(self, changed: bool) -> None:
        out = self._out
        at_rest = self._last_result == ruckig.Result.Finished
        if changed or at_rest:
            # try to resume tracking from the current state
            self._track_interface()
            if self._run() is None and self._safe():
                self.braking = False
                return
            if at_rest and self.dofs > 1:
                self._inp.synchronization = ruckig.Synchronization.Phase
                if self._run() is None and self._safe():
                    self.braking = False
                    return
            self._brake_interface()
        reason = self._run()
        if reason is not None:
            raise TrajectoryError(f"OnlineSmoother: Ruckig cannot brake ({reason})")
        if out.new_calculation and not self._safe():
            self.limit_breach = True

    def _fallback_brake(self, reason: str | None) -> None:
        """Safe fallback: brake every DOF to rest at maximum deceleration (shortest jerk-limited stop)."""
        self.braking = True
        self._brake_interface()
        second = self._run()
        if second is not None:
            why = second if reason is None else f"{reason}; then {second}"
            raise TrajectoryError(f"OnlineSmoother: Ruckig cannot brake ({why})")
        if self._bounded and not self._safe():
            self.limit_breach = True

    def _brake_interface(self) -> None:
        self._inp.control_interface = ruckig.ControlInterface.Velocity
        self._inp.synchronization = ruckig.Synchronization.No
        self._tracking = False

    def _track_interface(self) -> None:
        self._inp.control_interface = ruckig.ControlInterface.Position
        self._inp.synchronization = self._sync
        self._tracking = True

    def _brake_input(self, p: np.ndarray, v: np.ndarray, a: np.ndarray) -> ruckig.InputParameter:
        n = self.dofs
        inp = ruckig.InputParameter(n)
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.synchronization = ruckig.Synchronization.No
        inp.current_position, inp.current_velocity, inp.current_acceleration = p.tolist(), v.tolist(), a.tolist()
        inp.target_velocity = [0.0] * n
        inp.target_acceleration = [0.0] * n
        inp.max_velocity = self._vmax.tolist()
        inp.max_acceleration = self._amax.tolist()
        inp.max_jerk = self._jmax.tolist()
        return inp

    def __repr__(self) -> str:
        mode = "braking" if self.braking else "tracking"
        return f"OnlineSmoother(dofs={self.dofs}, dt={self.dt:g} s, {mode})"
