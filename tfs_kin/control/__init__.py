"""Controllers and the closed-loop simulator of the linear-motion channels (seed chapters 5-8).

PD with a filtered, sampled derivative (seed gains), the legacy error-scheduled PI, decoupling (ideal,
simplified, inverted) for n x n plants, alignment (master-slave, sensor-driven), and :class:`ClosedLoop`.
"""

from __future__ import annotations

from .decoupling import SCHEMES, check_well_posed, solve_inverted
from .gains import DERIVATIVE_FILTER_S, PD, LegacyPI, legacy_pi, seed_pd
from .loop import Alignment, ClosedLoop, SimResult
from .sensors import quantize, sample_ticks, zoh

__all__ = [
    "DERIVATIVE_FILTER_S",
    "PD",
    "SCHEMES",
    "Alignment",
    "ClosedLoop",
    "LegacyPI",
    "SimResult",
    "check_well_posed",
    "legacy_pi",
    "quantize",
    "sample_ticks",
    "seed_pd",
    "solve_inverted",
    "zoh",
]
