"""Robot models: URDF generation from :mod:`tfs_kin.params` and loading into Pinocchio.

Public names: :func:`load_tfs`, :func:`load_pa10`, :class:`Robot`, :func:`urdf_path`, and the generator
functions of :mod:`tfs_kin.robots.urdf_gen` (``urdf_text``, ``write_all``).
"""

from __future__ import annotations

from .loader import PA10_VARIANTS, TFS_VARIANTS, Robot, cache_dir, load_pa10, load_tfs, urdf_path
from .urdf_gen import URDF_NAMES, urdf_text, write_all, write_urdf

__all__ = [
    "PA10_VARIANTS",
    "TFS_VARIANTS",
    "URDF_NAMES",
    "Robot",
    "cache_dir",
    "load_pa10",
    "load_tfs",
    "urdf_path",
    "urdf_text",
    "write_all",
    "write_urdf",
]
