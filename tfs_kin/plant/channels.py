"""Motor and friction parameters of the plant's channels, per SI unit (N/V, N s/m, V).

The source of truth is :func:`tfs_kin.dynamics.channel_parameters` (dynamics module). This adapter reads it
when it is installed and otherwise builds the same fields from :mod:`tfs_kin.params` (identified set only), so
the plant never types a figure itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ModelError
from ..params import (
    GRAVITY_COMPENSATION,
    HORIZONTAL_SIMPLE,
    PLATFORM_IDENTIFIED,
    SATURATION_V,
    VERTICAL,
)
from ..validation import choice

CHANNELS = ("platform", "rx", "lx", "rz", "lz")
PARAM_SETS = ("identified", "walk-calibrated")


@dataclass(frozen=True)
class Channel:
    """One actuated channel ``m x'' + b x' = C u``: C in N/V, b in N s/m, voltage range (V)."""

    name: str
    mass_kg: float
    force_per_volt_n: float
    damping_n_s_per_m: float
    saturation_v: tuple[float, float]
    gravity_comp_v: float = 0.0


def _from_dynamics(params: str):
    try:
        from ..dynamics import channel_parameters
    except ImportError:
        return None
    try:
        raw = channel_parameters(params=params)
    except (ImportError, AttributeError):  # the dynamics module is still incomplete in this build
        return None
    out = {}
    for name in CHANNELS:
        ch = raw[name]
        out[name] = Channel(
            name,
            float(ch.mass_kg),
            float(ch.force_per_volt_n),
            float(ch.damping_n_s_per_m),
            tuple(float(x) for x in ch.saturation_v),
            float(getattr(ch, "gravity_comp_v", 0.0) or 0.0),
        )
    return out


def _from_params() -> dict:
    sat = (-SATURATION_V, SATURATION_V)
    p, h, v = PLATFORM_IDENTIFIED, HORIZONTAL_SIMPLE, VERTICAL
    gc = GRAVITY_COMPENSATION
    mk = lambda n, m, s=sat, g=0.0: Channel(n, m.mass_kg, m.force_per_volt_n, m.damping_n_s_per_m, s, g)  # noqa: E731
    return {
        "platform": mk("platform", p),
        "rx": mk("rx", h),
        "lx": mk("lx", h),
        "rz": mk("rz", v, gc.saturation_v("right"), gc.u_g_right_v),
        "lz": mk("lz", v, gc.saturation_v("left"), gc.u_g_left_v),
    }


def plant_channels(params: str = "walk-calibrated") -> dict[str, Channel]:
    """Channel parameters by name ("platform", "rx", "lx", "rz", "lz") for the parameter set ``params``.

    Uses :func:`tfs_kin.dynamics.channel_parameters`; without the dynamics module only "identified" is
    available (from :mod:`tfs_kin.params`) and "walk-calibrated" raises :class:`~tfs_kin.errors.ModelError`.
    """
    choice(params, "params", PARAM_SETS)
    out = _from_dynamics(params)
    if out is not None:
        return out
    if params == "identified":
        return _from_params()
    raise ModelError("the walk-calibrated parameter set needs tfs_kin.dynamics (not installed in this build)")
