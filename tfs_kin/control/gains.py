"""Controller gains and settings of the seed's loops, in SI (V/m, V s/m, V/(m s)).

PD gains tuned on the robot (eqs 19, 27, 38) come from :mod:`tfs_kin.params`; the legacy velocity-mode PI
(Section 4.2) scaled its proportional gain down for errors below 10 mm. The seed prints neither that PI's
gains nor the scale, so :data:`LEGACY_PI` holds documented assumptions.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError, ModelError
from ..params import HORIZONTAL_PD, LEGACY_PI_SCHEDULE_THRESHOLD_M, PLATFORM_PD, VERTICAL_PD
from ..validation import finite_scalar

#: Assumption: time constant of the first-order filter on the sampled derivative, s. ``D(s) = s/(1 + tf s)``.
DERIVATIVE_FILTER_S = 0.005


@dataclass(frozen=True)
class PD:
    """``u = kp e + kd de/dt`` with the derivative filtered, ``kd s / (1 + tf s)`` (SI gains)."""

    kp_v_per_m: float
    kd_v_s_per_m: float
    tf_s: float = DERIVATIVE_FILTER_S

    def __post_init__(self):
        for name in ("kp_v_per_m", "kd_v_s_per_m", "tf_s"):
            object.__setattr__(self, name, finite_scalar(getattr(self, name), f"PD.{name}", nonnegative=True))


@dataclass(frozen=True)
class LegacyPI:
    """Legacy error-scheduled PI: ``u = kp(e) e + ki int(e) dt``, ``kp(e) = kp * low_error_scale`` when
    ``|e| < threshold_m`` (Section 4.2), else ``kp``. Gains: assumptions (the seed prints none)."""

    kp_v_per_m: float
    ki_v_per_m_s: float
    threshold_m: float = LEGACY_PI_SCHEDULE_THRESHOLD_M
    low_error_scale: float = 0.5

    def __post_init__(self):
        for name in ("kp_v_per_m", "ki_v_per_m_s", "threshold_m", "low_error_scale"):
            val = finite_scalar(getattr(self, name), f"LegacyPI.{name}", nonnegative=True)
            object.__setattr__(self, name, val)
        if self.low_error_scale > 1.0:
            raise InputError(f"LegacyPI.low_error_scale: must be within [0, 1], got {self.low_error_scale}")


def seed_pd(channel: str, tf_s: float = DERIVATIVE_FILTER_S) -> PD:
    """The seed's tuned PD for ``channel``: platform eq 19, horizontal eq 27, vertical eq 38."""
    g = {"platform": PLATFORM_PD, "rx": HORIZONTAL_PD, "lx": HORIZONTAL_PD, "rz": VERTICAL_PD, "lz": VERTICAL_PD}
    if channel not in g:
        raise ModelError(f"no seed gains for channel {channel!r}")
    return PD(g[channel].kp_v_per_m, g[channel].kd_v_s_per_m, tf_s)


def legacy_pi(channel: str) -> LegacyPI:
    """Assumed legacy PI for ``channel``: the seed PD's kp, an integral gain of kp / (2 s), halved kp below
    10 mm (assumptions; the seed gives the schedule's threshold only)."""
    pd = seed_pd(channel)
    return LegacyPI(pd.kp_v_per_m, 0.5 * pd.kp_v_per_m)
