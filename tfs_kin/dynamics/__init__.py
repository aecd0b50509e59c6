"""Linear-motion dynamics of the TFS (seed chapters 5-8): channel models, coupling, identification.

Public names::

    from tfs_kin.dynamics import coupled_state_space, channel_parameters, transfer_matrix
    ss = coupled_state_space(["platform", "rx"], params="identified")   # SI, scipy.signal.StateSpace
    chans = channel_parameters("walk-calibrated")                        # name -> ChannelParams (N/V, N s/m)
"""

from __future__ import annotations

from .channels import (
    CHANNELS,
    HORIZONTAL_MODELS,
    PARAM_SETS,
    ChannelParams,
    carried_mass_kg,
    channel_parameters,
    platform_model,
    with_values,
)
from .coupling import (
    MechanicalModel,
    TransferMatrix,
    cancel_common_roots,
    coupled_state_space,
    mechanical_model,
    transfer_matrix,
)

__all__ = [
    "CHANNELS",
    "HORIZONTAL_MODELS",
    "PARAM_SETS",
    "ChannelParams",
    "MechanicalModel",
    "TransferMatrix",
    "cancel_common_roots",
    "carried_mass_kg",
    "channel_parameters",
    "coupled_state_space",
    "mechanical_model",
    "platform_model",
    "transfer_matrix",
    "with_values",
]
