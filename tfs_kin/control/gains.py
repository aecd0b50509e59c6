"""Controller gains and settings of the seed's loops, in SI (V/m, V s/m, V/(m s)).

PD gains tuned on the robot (eqs 19, 27, 38) come from :mod:`tfs_kin.params`; the legacy velocity-mode PI
(Section 4.2) scaled its proportional gain down for errors below 10 mm. The seed prints neither that PI's
gains nor the scale, so :data:`LEGACY_PI` holds documented assumptions.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ModelError
from ..params import HORIZONTAL_PD, LEGACY_PI_SCHEDULE_THRESHOLD_M, PLATFORM_PD, VERTICAL_PD

#: Assumption: time constant of the first-order filter on the sampled derivative, s. ``D(s) = s/(1 + tf s)``.
DERIVATIVE_FILTER_S = 0.005


@dataclass(frozen=True)
class PD:
    """``u = kp e + kd de/dt`` with the derivative filtered, ``kd s / (1 + tf s)`` (SI gains)."""

    kp_v_per_m: float
    kd_v_s_per_m: float
    tf_s: float = DERIVATIVE_FILTER_S


@dataclass(frozen=True)
class LegacyPI:
    """Legacy error-scheduled PI: ``u = kp(e) e + ki int(e) dt``, ``kp(e) = kp * low_error_scale`` when
    ``|e| < threshold_m`` (Section 4.2), else ``kp``. Gains: assumptions (the seed prints none)."""

    kp_v_per_m: float
    ki_v_per_m_s: float
    threshold_m: float = LEGACY_PI_SCHEDULE_THRESHOLD_M
    low_error_scale: float = 0.5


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
