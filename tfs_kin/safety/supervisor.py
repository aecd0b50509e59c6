"""The safety supervisor: the PLC safety loop and x-ray interlocks of the TFS as a state machine.

Modes: ``IDLE`` (powered, drives disabled), ``MANUAL`` (operator jogging), ``AUTO`` (tracking), ``FAULT`` (an
interlock tripped) and ``ESTOP`` (an E-stop, local or remote, was pressed). Interlocks checked on every tick
(seed Sections 3.2 and 4.2):

* bumper pressed, sonar obstacle, E-stop, remote E-stop, unresponsive control computer (heartbeat watchdog);
* encoder watchdog: source and detector axes out of alignment, |x_RX - x_LX| or |z_RZ - z_LZ| above
  ``misalign_tol_m``;
* beam containment: any of the four perimeter radiation detectors sees the beam (:mod:`.beam`);
* soft position limits of the horizontal (and vertical) axes.

On a trip the same tick's outputs have the drives disabled (zero voltage, brakes engaged) and the x-ray off;
the trip is latched until :meth:`Supervisor.operator_reset`, which succeeds only when every loop is intact
again, and returns to ``IDLE`` (the operator must re-arm ``AUTO``). X-rays are produced only when every loop is
intact, x-ray is enabled, the remote deadman is held and the mode is ``MANUAL`` or ``AUTO``.

The real perimeter detectors cut only the x-ray generator; here a beam leak also stops the motion (the
conservative choice; ``beam_leak_stops_drives=False`` restores the hardware's behaviour).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..errors import InputError, SafetyError
from ..params import GEOMETRY, LIMITS
from ..validation import finite_scalar
from .beam import BEAM, leak_offset_m, perimeter_hits
from .faults import MISALIGN_OFFSET_M, FaultInjector
from .kernels import quiet_prefix


class Mode(str, Enum):
    IDLE = "idle"
    MANUAL = "manual"
    AUTO = "auto"
    FAULT = "fault"
    ESTOP = "estop"


_SWITCHES = ("bumper", "sonar_obstacle", "estop", "remote_estop", "heartbeat", "deadman")
_ENCODERS = ("rx_m", "lx_m", "rz_m", "lz_m")


@dataclass
class SafetyInputs:
    """What the safety loop reads on one tick. Encoder positions in m (joint values of rx, lx, rz, lz).

    Every field is checked on construction, because a safety loop must not guess: the switches must be real
    booleans (a string such as ``"False"`` is truthy and would hold the deadman), the encoder readings real
    numbers (NaN is allowed: it is a reading, and the supervisor trips ``encoder-invalid`` on it) and
    ``perimeter_hits`` exactly four booleans. Anything else is an :class:`InputError`.
    """

    rx_m: float = 0.0
    lx_m: float = 0.0
    rz_m: float = GEOMETRY.vertical_home_m
    lz_m: float = GEOMETRY.vertical_home_m
    bumper: bool = False
    sonar_obstacle: bool = False
    estop: bool = False
    remote_estop: bool = False
    heartbeat: bool = True
    perimeter_hits: tuple[bool, bool, bool, bool] = (False, False, False, False)
    deadman: bool = True

    def __post_init__(self):
        for name in _SWITCHES:
            v = getattr(self, name)
            if not isinstance(v, bool | np.bool_):
                raise InputError(f"SafetyInputs.{name}: expected a bool, got {v!r}")
        for name in _ENCODERS:
            v = getattr(self, name)
            if isinstance(v, bool | np.bool_) or not isinstance(v, int | float | np.integer | np.floating):
                raise InputError(f"SafetyInputs.{name}: expected a real number of metres, got {v!r}")
        hits = self.perimeter_hits
        four_bools = isinstance(hits, tuple | list) and len(hits) == 4
        if not (four_bools and all(isinstance(h, bool | np.bool_) for h in hits)):
            raise InputError(f"SafetyInputs.perimeter_hits: expected four bools, got {hits!r}")

    @classmethod
    def from_encoders(cls, rx_m: float, lx_m: float, rz_m: float, lz_m: float, **switches) -> SafetyInputs:
        """Inputs of a simulated machine: the four perimeter detectors are evaluated on the beam geometry
        (:func:`tfs_kin.safety.beam.perimeter_hits` of the source-to-detector offset (rx - lx, rz - lz)), the
        other switches as given (default: nothing pressed, heartbeat and deadman held)."""
        vals = (float(rx_m), float(lx_m), float(rz_m), float(lz_m))
        hits = (False,) * 4
        if all(math.isfinite(v) for v in vals):
            hits = perimeter_hits(vals[0] - vals[1], vals[2] - vals[3])
        return cls(*vals, perimeter_hits=hits, **switches)


@dataclass(frozen=True)
class SafetyOutputs:
    """The supervisor's decision for one tick."""

    mode: Mode
    drives_enabled: bool
    brakes_engaged: bool
    xray_on: bool
    trips: tuple[str, ...] = ()


@dataclass
class SafetyEvent:
    """A fault and when the supervisor acted on it (s). ``injected_at`` is set for injected faults."""

    fault: str
    t: float
    drives_disabled_at: float | None
    xray_off_at: float | None
    injected_at: float | None = None

    def to_dict(self) -> dict:
        return {
            "t": self.injected_at if self.injected_at is not None else self.t,
            "fault": self.fault,
            "detected_at": self.t,
            "drives_disabled_at": self.drives_disabled_at,
            "xray_off_at": self.xray_off_at,
        }


@dataclass
class SupervisorConfig:
    """Thresholds of the interlocks (m, s). Assumptions where the seed gives no figure."""

    #: encoder watchdog tolerance on |rx - lx| and |rz - lz| (assumption: 5 mm, well below a beam leak)
    misalign_tol_m: float = 0.005
    #: ticks without a heartbeat before the watchdog trips (1 = the first missed tick)
    watchdog_missed_ticks: int = 1
    horizontal_soft_limit_m: float = 0.5 * GEOMETRY.horizontal_travel_m - LIMITS.soft_limit_margin_m
    vertical_soft_limits_m: tuple[float, float] = (
        GEOMETRY.vertical_min_m + LIMITS.soft_limit_margin_m,
        GEOMETRY.vertical_max_m - LIMITS.soft_limit_margin_m,
    )
    beam_leak_stops_drives: bool = True

    def __post_init__(self):
        # a threshold beyond what the machine can physically show would silently disable its interlock
        tol = finite_scalar(self.misalign_tol_m, "misalign_tol_m", positive=True)
        if tol >= leak_offset_m():
            raise InputError(f"misalign_tol_m: {tol} m would let the beam reach a perimeter detector first "
                             f"(leak at {leak_offset_m():.3f} m); it must be smaller")  # fmt: skip
        h = finite_scalar(self.horizontal_soft_limit_m, "horizontal_soft_limit_m", positive=True)
        if h > 0.5 * GEOMETRY.horizontal_travel_m:
            raise InputError(f"horizontal_soft_limit_m: {h} m is beyond the hard travel "
                             f"(+-{0.5 * GEOMETRY.horizontal_travel_m:g} m)")  # fmt: skip
        if isinstance(self.watchdog_missed_ticks, bool) or not (
            isinstance(self.watchdog_missed_ticks, int) and self.watchdog_missed_ticks >= 1
        ):
            raise InputError(f"watchdog_missed_ticks: must be an int >= 1, got {self.watchdog_missed_ticks!r}")
        limits = self.vertical_soft_limits_m
        if not (isinstance(limits, tuple | list) and len(limits) == 2):
            raise InputError(f"vertical_soft_limits_m: expected (min, max) in m, got {limits!r}")
        lo, hi = (finite_scalar(v, "vertical_soft_limits_m") for v in limits)
        if not lo < hi:
            raise InputError(f"vertical_soft_limits_m: need min < max, got {self.vertical_soft_limits_m}")
        if lo < GEOMETRY.vertical_min_m or hi > GEOMETRY.vertical_max_m:
            raise InputError(f"vertical_soft_limits_m: {limits} lies outside the hard travel "
                             f"({GEOMETRY.vertical_min_m:g}..{GEOMETRY.vertical_max_m:g} m)")  # fmt: skip
        if not isinstance(self.beam_leak_stops_drives, bool):
            raise InputError(f"beam_leak_stops_drives: expected a bool, got {self.beam_leak_stops_drives!r}")


_ESTOP_FAULTS = ("estop", "remote-estop")


@dataclass
class Supervisor:
    """Safety state machine; call :meth:`step` once per control tick with that tick's :class:`SafetyInputs`.

    ``injector`` (optional) applies injected faults to the inputs before they are checked, so a simulated study
    needs no fault-specific code of its own.
    """

    config: SupervisorConfig = field(default_factory=SupervisorConfig)
    injector: FaultInjector = field(default_factory=FaultInjector)
    mode: Mode = Mode.IDLE
    xray_enabled: bool = False
    events: list = field(default_factory=list)
    _latched: set = field(default_factory=set)
    _missed: int = 0
    _last_t: float = -math.inf

    def __post_init__(self):
        if not isinstance(self.config, SupervisorConfig):
            raise InputError(f"config: expected a SupervisorConfig, got {type(self.config).__name__}")
        if not isinstance(self.injector, FaultInjector):
            raise InputError(f"injector: expected a FaultInjector, got {type(self.injector).__name__}")

    # ---- operator commands --------------------------------------------------------------------------------
    def arm(self, mode: Mode | str = Mode.AUTO, xray: bool = True) -> None:
        """Operator starts ``AUTO`` or ``MANUAL`` from ``IDLE`` (and enables x-ray when ``xray``)."""
        try:
            mode = Mode(mode)
        except ValueError:
            raise InputError(f"arm: unknown mode {mode!r}; expected 'auto' or 'manual'") from None
        if not isinstance(xray, bool):
            raise InputError(f"arm: xray must be a bool, got {xray!r}")
        if mode not in (Mode.AUTO, Mode.MANUAL):
            raise SafetyError(f"can only arm AUTO or MANUAL, not {mode.value}")
        if self.mode not in (Mode.IDLE, Mode.AUTO, Mode.MANUAL):
            raise SafetyError(f"cannot arm while in {self.mode.value}: an operator reset is needed first")
        self.mode = mode
        self.xray_enabled = bool(xray)

    def operator_reset(self, inputs: SafetyInputs | None = None, t_s: float | None = None) -> bool:
        """Clear latched trips if every loop is intact in ``inputs`` (the readings at time ``t_s``, default the
        last tick's time); returns success. The readings are required: a reset never clears a trip blindly.

        After a successful reset the mode is ``IDLE``: motion needs a new :meth:`arm`.
        """
        if not isinstance(inputs, SafetyInputs):
            raise InputError(f"operator_reset: expected the current SafetyInputs, got {type(inputs).__name__}")
        t = self._last_t if t_s is None else finite_scalar(t_s, "t_s")
        if t_s is not None and t < self._last_t:
            raise InputError(f"operator_reset: t_s = {t} s is before the last tick ({self._last_t} s)")
        inp = self._apply_injections(inputs, t if math.isfinite(t) else 0.0)
        if self._check(inp) or not inp.heartbeat:
            return False
        self._latched.clear()
        self._missed = 0
        self.mode = Mode.IDLE
        self.xray_enabled = False
        return True

    # ---- the loop -----------------------------------------------------------------------------------------
    def _apply_injections(self, inp: SafetyInputs, t_s: float) -> SafetyInputs:
        active = self.injector.active(t_s) if self.injector else ()
        if not active:
            return inp
        rx = inp.rx_m + (MISALIGN_OFFSET_M if "misalign" in active else 0.0)
        hits = (True,) + tuple(inp.perimeter_hits[1:]) if "beam-leak" in active else inp.perimeter_hits
        return SafetyInputs(
            rx_m=rx,
            lx_m=inp.lx_m,
            rz_m=inp.rz_m,
            lz_m=inp.lz_m,
            bumper=inp.bumper or "bumper" in active,
            sonar_obstacle=inp.sonar_obstacle or "sonar" in active,
            estop=inp.estop or "estop" in active,
            remote_estop=inp.remote_estop or "remote-estop" in active,
            heartbeat=inp.heartbeat and "watchdog" not in active,
            perimeter_hits=hits,
            deadman=inp.deadman,
        )

    def _check(self, inp: SafetyInputs) -> list[str]:
        """Names of the interlocks open in ``inp`` (the watchdog is evaluated by :meth:`step`)."""
        c = self.config
        trips = []
        if inp.estop:
            trips.append("estop")
        if inp.remote_estop:
            trips.append("remote-estop")
        if inp.bumper:
            trips.append("bumper")
        if inp.sonar_obstacle:
            trips.append("sonar")
        values = (inp.rx_m, inp.lx_m, inp.rz_m, inp.lz_m)
        if not all(math.isfinite(v) for v in values):
            trips.append("encoder-invalid")
        else:
            if abs(inp.rx_m - inp.lx_m) > c.misalign_tol_m or abs(inp.rz_m - inp.lz_m) > c.misalign_tol_m:
                trips.append("misalign")
            h = c.horizontal_soft_limit_m
            lo, hi = c.vertical_soft_limits_m
            if abs(inp.rx_m) > h or abs(inp.lx_m) > h or not (lo <= inp.rz_m <= hi and lo <= inp.lz_m <= hi):
                trips.append("soft-limit")
        if any(inp.perimeter_hits):
            trips.append("beam-leak")
        return trips

    def step(self, t_s: float, inputs: SafetyInputs) -> SafetyOutputs:
        """Evaluate every interlock for the tick at time ``t_s`` and decide drives, brakes and x-ray."""
        t_s = finite_scalar(t_s, "t_s")
        if t_s < self._last_t:
            raise InputError(f"t_s: the safety loop's clock went backwards ({t_s} s after {self._last_t} s)")
        self._last_t = t_s
        if not isinstance(inputs, SafetyInputs):
            raise InputError(f"inputs: expected a SafetyInputs, got {type(inputs).__name__}")
        inp = self._apply_injections(inputs, t_s)
        trips = self._check(inp)
        self._missed = 0 if inp.heartbeat else self._missed + 1
        if self._missed >= self.config.watchdog_missed_ticks:
            trips.append("watchdog")
        new = [f for f in trips if f not in self._latched]
        stopping = [f for f in trips if f != "beam-leak" or self.config.beam_leak_stops_drives]
        if stopping:
            self.mode = Mode.ESTOP if any(f in _ESTOP_FAULTS for f in trips) else Mode.FAULT
        self._latched.update(trips)
        moving = self.mode in (Mode.AUTO, Mode.MANUAL)
        drives = moving and not any(
            f != "beam-leak" or self.config.beam_leak_stops_drives for f in self._latched
        )
        xray = moving and self.xray_enabled and inp.deadman and not self._latched
        for f in new:
            self.events.append(
                SafetyEvent(
                    fault=f,
                    t=t_s,
                    drives_disabled_at=None if drives else t_s,
                    xray_off_at=t_s,
                    injected_at=self.injector.injected_at(f) if self.injector else None,
                )
            )
        return SafetyOutputs(
            mode=self.mode,
            drives_enabled=drives,
            brakes_engaged=not drives,
            xray_on=xray,
            trips=tuple(sorted(self._latched)),
        )

    def step_encoders(self, times_s, encoders_m, stop=None):
        """Step the ticks at ``times_s`` ((m,) s, increasing) of a simulated machine whose readings are the
        encoders ``encoders_m`` ((m, 4) m: rx, lx, rz, lz) and nothing else pressed -- exactly as successive
        ``step(t, SafetyInputs.from_encoders(*enc))`` calls would, with the same events.

        ``stop``: optional ``stop(drives_enabled, brakes_engaged) -> bool``, asked after each tick; stepping
        ends after the first tick for which it is true (the remaining ticks are not consumed). Returns
        ``(n, drives, brakes, xray)``: the number of ticks stepped and their outputs ((n,) bool arrays).

        The quiet ticks -- armed, nothing latched, no injection due, every interlock closed on the readings
        (the same comparisons as :meth:`_check`, compiled: :func:`tfs_kin.safety.kernels.quiet_prefix`) -- have
        one known outcome and are evaluated in one go; from the first tick that could change anything on, the
        ticks are stepped one by one. This is what a
        1 kHz simulation calls once per controller period.
        """
        t = np.asarray(times_s, dtype=float)
        enc = np.asarray(encoders_m, dtype=float)
        m = t.size
        if t.ndim != 1 or enc.shape != (m, 4):
            raise InputError(f"step_encoders: times (m,) and encoders (m, 4) expected, got {t.shape}, {enc.shape}")
        drives = np.zeros(m, dtype=bool)
        brakes = np.zeros(m, dtype=bool)
        xray = np.zeros(m, dtype=bool)
        quiet = 0
        if m and self.mode in (Mode.AUTO, Mode.MANUAL) and not self._latched and self._missed == 0:
            if not np.all(np.isfinite(t)):
                raise InputError("t_s: times must be finite")
            if t[0] < self._last_t or np.any(np.diff(t) < 0.0):
                raise InputError(f"t_s: the safety loop's clock went backwards (from {self._last_t} s)")
            c = self.config
            lo, hi = c.vertical_soft_limits_m
            t_inj = min(i.t_s for i in self.injector.injections) if self.injector else math.inf
            quiet = quiet_prefix(np.ascontiguousarray(t), np.ascontiguousarray(enc), c.misalign_tol_m,
                                 c.horizontal_soft_limit_m, float(lo), float(hi), BEAM.perimeter_radius_m,
                                 BEAM.field_radius_m, t_inj)  # fmt: skip
            d, b, x = True, False, self.xray_enabled  # heartbeat and deadman held, nothing latched
            if quiet and stop is not None and stop(d, b):
                quiet = 1
            drives[:quiet], brakes[:quiet], xray[:quiet] = d, b, x
            if quiet:
                self._last_t = float(t[quiet - 1])
            if quiet and stop is not None and stop(d, b):
                return quiet, drives[:quiet], brakes[:quiet], xray[:quiet]
        n = quiet
        for k in range(quiet, m):
            out = self.step(float(t[k]), SafetyInputs.from_encoders(*enc[k]))
            drives[k], brakes[k], xray[k] = out.drives_enabled, out.brakes_engaged, out.xray_on
            n = k + 1
            if stop is not None and stop(out.drives_enabled, out.brakes_engaged):
                break
        return n, drives[:n], brakes[:n], xray[:n]

    def event_dicts(self) -> list[dict]:
        """Events as JSON-ready dicts (the ``events`` list of the results schema)."""
        return [e.to_dict() for e in self.events]
