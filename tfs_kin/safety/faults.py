"""Fault injection: ``--inject FAULT@SECONDS`` for every study.

An injected fault is *latched in the simulated world* from its time on (a pressed E-stop stays pressed, a dead
control computer stays dead): the supervisor must stop everything within one control tick and stay stopped
until an operator reset. Each fault acts on the raw inputs the supervisor reads, never on the supervisor itself:

========= ==================================================================================
fault     what the supervisor sees from ``t`` on
========= ==================================================================================
estop         the on-board E-stop switch is open
remote-estop  the remote control's E-stop relay is open
bumper        the sensing bumper is pressed
sonar         a sonar range finder reports an obstacle in the path
watchdog      the control computer stops sending heartbeats (unresponsive)
misalign      the source-side horizontal encoder reads ``MISALIGN_OFFSET_M`` away from the detector side
beam-leak     a perimeter radiation detector sees the beam
========= ==================================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError

FAULTS = ("estop", "remote-estop", "bumper", "sonar", "watchdog", "misalign", "beam-leak")

#: encoder drift injected by the ``misalign`` fault (m); larger than the supervisor's tolerance
MISALIGN_OFFSET_M = 0.010
#: latest accepted injection time (s): a day; a study also refuses times after the end of its motion
MAX_FAULT_TIME_S = 86400.0


@dataclass(frozen=True, order=True)
class Injection:
    """One injected fault: ``fault`` (one of :data:`FAULTS`) from ``t_s`` seconds on."""

    t_s: float
    fault: str

    def __post_init__(self):
        if self.fault not in FAULTS:
            raise InputError(f"unknown fault {self.fault!r}; expected one of {', '.join(FAULTS)}")
        if isinstance(self.t_s, bool) or not (
            isinstance(self.t_s, int | float) and math.isfinite(self.t_s) and 0.0 <= self.t_s <= MAX_FAULT_TIME_S
        ):
            raise InputError(f"fault time must be a number of seconds in 0..{MAX_FAULT_TIME_S:g}, got {self.t_s!r}")


def parse_inject(text: str) -> Injection:
    """Parse ``"FAULT@SECONDS"`` (e.g. ``"estop@2.5"``) into an :class:`Injection`; InputError when malformed."""
    if not isinstance(text, str) or text.count("@") != 1:
        raise InputError(f"--inject expects FAULT@SECONDS (e.g. estop@2.0), got {text!r}")
    fault, _, t = text.partition("@")
    try:
        t_s = float(t)
    except ValueError:
        raise InputError(f"--inject {text!r}: {t!r} is not a number of seconds") from None
    return Injection(t_s, fault.strip())


class FaultInjector:
    """The set of injected faults, queried by simulated time.

    ``active(t)`` is the tuple of fault names whose time has come (t >= t_s), in injection order.
    """

    def __init__(self, injections=()):
        items = [parse_inject(i) if isinstance(i, str) else i for i in injections]
        for i in items:
            if not isinstance(i, Injection):
                raise InputError(f"injections must be Injection objects or FAULT@SECONDS strings, got {i!r}")
        self.injections: tuple[Injection, ...] = tuple(sorted(items))

    def __bool__(self) -> bool:
        return bool(self.injections)

    def active(self, t_s: float) -> tuple[str, ...]:
        """Names of the faults injected at or before ``t_s``."""
        if not math.isfinite(t_s):
            raise InputError(f"FaultInjector.active: time must be finite, got {t_s!r}")
        return tuple(i.fault for i in self.injections if t_s >= i.t_s)

    def injected_at(self, fault: str) -> float | None:
        """Earliest injection time of ``fault`` (s), or None."""
        times = [i.t_s for i in self.injections if i.fault == fault]
        return min(times) if times else None
