"""Safety: the supervisor state machine with the TFS's interlocks, the beam-containment model, fault injection.

See ``docs/safety.md``.
"""

from .beam import BEAM, BeamParams, field_contained, leak_offset_m, perimeter_hits
from .faults import FAULTS, MISALIGN_OFFSET_M, FaultInjector, Injection, parse_inject
from .supervisor import Mode, SafetyEvent, SafetyInputs, SafetyOutputs, Supervisor, SupervisorConfig

__all__ = [
    "BEAM",
    "FAULTS",
    "MISALIGN_OFFSET_M",
    "BeamParams",
    "FaultInjector",
    "Injection",
    "Mode",
    "SafetyEvent",
    "SafetyInputs",
    "SafetyOutputs",
    "Supervisor",
    "SupervisorConfig",
    "field_contained",
    "leak_offset_m",
    "parse_inject",
    "perimeter_hits",
]
