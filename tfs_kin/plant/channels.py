"""Motor and friction parameters of the plant's channels (SI: N/V, N s/m, V).

The plant uses the dynamics module's identified / walk-calibrated sets as they are
(:func:`tfs_kin.dynamics.channel_parameters`), so the follow study and the linear study share one physics and the
plant never types a figure itself.
"""

from __future__ import annotations

from ..dynamics.channels import CHANNELS, PARAM_SETS, channel_parameters
from ..dynamics.channels import ChannelParams as Channel
from ..validation import choice

__all__ = ["CHANNELS", "PARAM_SETS", "Channel", "plant_channels"]


def plant_channels(params: str = "walk-calibrated") -> dict[str, Channel]:
    """Channel parameters by name ("platform", "rx", "lx", "rz", "lz") for the parameter set ``params``
    ("identified" or "walk-calibrated"): each has ``mass_kg``, ``force_per_volt_n`` (C_i), ``damping_n_s_per_m``
    (b_i), ``saturation_v`` and ``gravity_comp_v``, for F = C_i u - b_i v."""
    choice(params, "params", PARAM_SETS)
    return channel_parameters(params)
