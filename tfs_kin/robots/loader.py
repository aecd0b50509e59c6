"""Load the TFS and PA-10 models into Pinocchio (SPEC section 11).

``load_tfs(variant)`` parses ``urdf/tfs.urdf`` (or ``tfs_4miwd.urdf``) with a planar root joint
(``pin.JointModelPlanar``: q = [x, y, cos yaw, sin yaw], v = [vx, vy, wz] in the base frame) named
``root_joint``; ``load_pa10(rails)`` parses ``urdf/pa10*.urdf`` as a fixed-base model. The URDFs are found in
the repository's ``urdf/`` folder; when the package runs without its repository (an installed wheel), the
generator writes them into a cache folder (``$TFS_KIN_CACHE`` or ``$XDG_CACHE_HOME/tfs-kin`` or
``~/.cache/tfs-kin``) instead.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..params import GEOMETRY
from .urdf_gen import urdf_text, write_urdf

#: variant name -> URDF stem
TFS_VARIANTS = {"2miwd": "tfs", "4miwd": "tfs_4miwd"}
#: number of rails -> URDF stem
PA10_VARIANTS = {0: "pa10", 1: "pa10_rail1", 2: "pa10_rail2"}

_REPO_URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"


def cache_dir() -> Path:
    """Folder for URDFs generated when the repository's ``urdf/`` is not available."""
    from .. import __version__

    base = os.environ.get("TFS_KIN_CACHE")
    if base:
        root = Path(base)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        root = (Path(xdg) if xdg else Path.home() / ".cache") / "tfs-kin"
    return root / __version__ / "urdf"


def urdf_path(name: str) -> Path:
    """Path of the URDF ``name`` (a stem of :data:`~tfs_kin.robots.urdf_gen.URDF_NAMES`).

    The checked-in ``urdf/<name>.urdf`` of the repository when present, otherwise a freshly generated copy in
    :func:`cache_dir`.
    """
    checked_in = _REPO_URDF_DIR / f"{name}.urdf"
    if checked_in.is_file() and (_REPO_URDF_DIR.parent / "tfs_kin").is_dir():
        return checked_in
    urdf_text(name)  # raises ModelError for an unknown name before touching the disk
    return write_urdf(name, cache_dir())


class Robot:
    """A Pinocchio model with its data, geometry models and name look-ups.

    Attributes: ``model``, ``data`` (``pin.Model`` / ``pin.Data``), ``visual_model``, ``collision_model``
    (``pin.GeometryModel``), ``urdf_path`` (``Path``), ``name`` (URDF stem, e.g. ``"tfs"``), ``kind``
    (``"tfs"`` or ``"pa10"``).
    """

    def __init__(self, path: Path, name: str, kind: str, root_joint: pin.JointModel | None = None):
        self.urdf_path = Path(path)
        self.name = name
        self.kind = kind
        try:
            if root_joint is None:
                self.model = pin.buildModelFromUrdf(str(self.urdf_path))
            else:
                self.model = pin.buildModelFromUrdf(str(self.urdf_path), root_joint, "root_joint")
            self.visual_model = pin.buildGeomFromUrdf(
                self.model, str(self.urdf_path), pin.GeometryType.VISUAL
            )
            self.collision_model = pin.buildGeomFromUrdf(
                self.model, str(self.urdf_path), pin.GeometryType.COLLISION
            )
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"cannot load {self.urdf_path}: {exc}") from exc
        self.model.name = name
        self.data = self.model.createData()

    def __reduce__(self):
        # pickled (e.g. for joblib workers) as "reload this URDF": cheap, and independent of Pinocchio's own
        # serialisation of Model/GeometryModel
        return (_rebuild, (str(self.urdf_path), self.name, self.kind))

    # -- look-ups --------------------------------------------------------------------------------------
    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model (bodies, joints and the fixed frames of the URDF)."""
        return [f.name for f in self.model.frames]

    def _joint_id(self, joint: str) -> int:
        if not isinstance(joint, str) or not self.model.existJointName(joint):
            raise ModelError(f"{self.name} has no joint {joint!r}; joints: {', '.join(self.joint_names)}")
        return self.model.getJointId(joint)

    @property
    def joint_names(self) -> list[str]:
        """Names of the moving joints (without Pinocchio's ``universe``)."""
        return list(self.model.names)[1:]

    def frame_id(self, name: str) -> int:
        """Index of the frame ``name`` in ``model.frames``; ModelError when the model has none."""
        if not isinstance(name, str) or not self.model.existFrame(name):
            raise ModelError(f"{self.name} has no frame {name!r}")
        return self.model.getFrameId(name)

    def q_index(self, joint: str) -> int:
        """First index of ``joint`` in the configuration vector q (``idx_q``)."""
        return int(self.model.idx_qs[self._joint_id(joint)])

    def v_index(self, joint: str) -> int:
        """First index of ``joint`` in the velocity vector v (``idx_v``)."""
        return int(self.model.idx_vs[self._joint_id(joint)])

    def joint_limits(self, joint: str) -> tuple[float, float, float]:
        """(lower, upper, max velocity) of a one-DOF joint: m and m/s (prismatic) or rad and rad/s."""
        jid = self._joint_id(joint)
        iq, iv = self.model.idx_qs[jid], self.model.idx_vs[jid]
        return (
            float(self.model.lowerPositionLimit[iq]),
            float(self.model.upperPositionLimit[iq]),
            float(self.model.velocityLimit[iv]),
        )

    # -- configurations --------------------------------------------------------------------------------
    def neutral(self) -> np.ndarray:
        """A valid home configuration (nq,): ``pin.neutral`` with the TFS verticals at knee height
        (``GEOMETRY.vertical_home_m``), horizontal axes at mid-travel, wheels at angle 0; PA-10 at its DH
        zeros and rails at mid-travel."""
        q = pin.neutral(self.model)
        if self.kind == "tfs":
            for joint in ("rz", "lz"):
                q[self.q_index(joint)] = GEOMETRY.vertical_home_m
        return q

    def check_q(self, q) -> np.ndarray:
        """``q`` as a float array of shape (nq,); InputError for a wrong shape or a non-finite entry."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.model.nq,):
            raise InputError(
                f"{self.name}: configuration must have shape ({self.model.nq},), got {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{self.name}: configuration contains NaN or inf")
        return arr

    def frame_placement(self, q, frame: str) -> pin.SE3:
        """Placement (``pin.SE3``) of ``frame`` in the world (TFS: the floor frame of the planar joint; PA-10:
        the model root) at configuration ``q``."""
        fid = self.frame_id(frame)
        qa = self.check_q(q)
        pin.framesForwardKinematics(self.model, self.data, qa)
        return pin.SE3(self.data.oMf[fid])

    def miwd_positions(self) -> np.ndarray:
        """(n, 2) steer-axis positions (x, y) of the MIWDs in base_link, m (TFS only)."""
        if self.kind != "tfs":
            raise ModelError(f"{self.name} has no MIWDs")
        out = []
        k = 0
        while self.model.existFrame(f"miwd_{k}_steer_axis"):
            f = self.model.frames[self.model.getFrameId(f"miwd_{k}_steer_axis")]
            out.append(np.asarray(f.placement.translation[:2], dtype=float))
            k += 1
        return np.array(out).reshape(-1, 2)

    @property
    def n_miwd(self) -> int:
        """Number of MIWDs (0 for the PA-10)."""
        return 0 if self.kind != "tfs" else len(self.miwd_positions())

    @property
    def total_mass_kg(self) -> float:
        """Sum of the link masses, kg."""
        return float(sum(inert.mass for inert in self.model.inertias))

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.model.nq}, nv={self.model.nv}, urdf={self.urdf_path.name!r})"


def _rebuild(path: str, name: str, kind: str) -> Robot:
    return Robot(Path(path), name, kind, pin.JointModelPlanar() if kind == "tfs" else None)


def load_tfs(variant: str = "2miwd") -> Robot:
    """Load the TFS, ``variant`` "2miwd" (two MIWDs on the centreline) or "4miwd", with a planar root joint.

    Returns a :class:`Robot`; ModelError for an unknown variant.
    """
    if variant not in TFS_VARIANTS:
        raise ModelError(f"unknown TFS variant {variant!r}; choose one of {', '.join(TFS_VARIANTS)}")
    stem = TFS_VARIANTS[variant]
    return Robot(urdf_path(stem), stem, "tfs", pin.JointModelPlanar())


def load_pa10(rails: int = 0) -> Robot:
    """Load the PA10-7C with ``rails`` = 0, 1 (``rail_x``) or 2 (``rail_x``, ``rail_y``) prismatic rails.

    Returns a fixed-base :class:`Robot` (joints ``[rail_x, rail_y,] j1..j7``); ModelError for other values.
    """
    if isinstance(rails, bool) or rails not in PA10_VARIANTS:
        raise ModelError(f"the PA-10 module has 0, 1 or 2 rails, not {rails!r}")
    stem = PA10_VARIANTS[int(rails)]
    return Robot(urdf_path(stem), stem, "pa10")
