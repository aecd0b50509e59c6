"""tfs-kin: planning and checking how the Tracking Fluoroscope System (TFS) follows a person.

Public entry points (SPEC section 11)::

    import tfs_kin as tk
    tfs = tk.load_tfs(variant="2miwd")
    pa10 = tk.load_pa10(rails=0)
    rec = tk.motion.load(path)

Subpackages are imported lazily, so ``import tfs_kin`` stays fast and a command only pays for what it uses.
"""

from __future__ import annotations

import importlib

from .errors import (
    InfeasibleError,
    InputError,
    ModelError,
    MotionFormatError,
    SafetyError,
    TfsKinError,
    TrajectoryError,
)

__version__ = "0.1.0"

_SUBMODULES = {
    "control",
    "dynamics",
    "ik",
    "metrics",
    "motion",
    "params",
    "report",
    "robots",
    "safety",
    "studies",
    "trajectories",
    "viz",
    "wheels",
    "wholebody",
}


def load_tfs(variant: str = "2miwd"):
    """Load the TFS model (``"2miwd"`` or ``"4miwd"``): see :func:`tfs_kin.robots.load_tfs`."""
    from .robots import load_tfs as _load

    return _load(variant)


def load_pa10(rails: int = 0):
    """Load the PA-10 shoulder module with 0, 1 or 2 prismatic rails: see :func:`tfs_kin.robots.load_pa10`."""
    from .robots import load_pa10 as _load

    return _load(rails)


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'tfs_kin' has no attribute {name!r}")


__all__ = [
    "InfeasibleError",
    "InputError",
    "ModelError",
    "MotionFormatError",
    "SafetyError",
    "TfsKinError",
    "TrajectoryError",
    "load_pa10",
    "load_tfs",
    *sorted(_SUBMODULES),
]
