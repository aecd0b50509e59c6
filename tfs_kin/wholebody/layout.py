"""Decision-variable layout of the whole-body QP and its map to the model's velocity vector.

The QP decides ``u = [vx, vy, wz, v_rx, v_lx, v_rz, v_lz]`` (7,): the platform twist in ``base_link``
(m/s, m/s, rad/s; the planar root joint's own velocity convention) and the four axis velocities (m/s). Steer and
drive joints are *not* decision variables: the wheels follow the platform twist through the wheels module.

Because the alignment equalities ``v_rx - v_lx = -(q_rx - q_lx)/dt`` and ``v_rz - v_lz = -(q_rz - q_lz)/dt`` are
linear with a constant matrix, the QP is solved in the reduced variable ``z = [vx, vy, wz, v_h, v_v]`` (5,)
with ``u = N z + u0(q)`` (null-space elimination, see :mod:`tfs_kin.wholebody.constraints.alignment`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError

#: names of the decision variables, in order
U_NAMES = ("vx", "vy", "wz", "rx", "lx", "rz", "lz")
#: names of the reduced variables, in order
Z_NAMES = ("vx", "vy", "wz", "horizontal", "vertical")
AXES = ("rx", "lx", "rz", "lz")
NU = 7
NZ = 5


@dataclass(frozen=True)
class Layout:
    """Indices of the TFS model used by the tracker.

    ``root_q`` is the first configuration index of the planar root (x, y, cos yaw, sin yaw), ``u_cols``
    (7,) are the velocity indices (``idx_v``) of the decision variables, ``axis_q`` (4,) the
    configuration indices of rx, lx, rz, lz, ``steer_q``/``steer_v``/``drive_v`` those of the MIWD joints
    (continuous joints: q holds (cos, sin)).
    """

    nq: int
    nv: int
    root_q: int
    u_cols: np.ndarray
    axis_q: np.ndarray
    axis_v: np.ndarray
    steer_q: np.ndarray
    steer_v: np.ndarray
    drive_v: np.ndarray

    @classmethod
    def from_robot(cls, robot) -> Layout:
        """Read the indices from a :class:`tfs_kin.robots.Robot` of kind ``"tfs"`` (ModelError otherwise)."""
        model = robot.model
        if getattr(robot, "kind", "tfs") != "tfs" or not model.existJointName("root_joint"):
            raise ModelError(f"{getattr(robot, 'name', robot)!r} is not a TFS model with a planar root joint")
        root = model.getJointId("root_joint")
        if model.nqs[root] != 4 or model.nvs[root] != 3:
            raise ModelError("the TFS root joint must be planar (nq=4, nv=3)")
        iv0 = int(model.idx_vs[root])
        axis_q = np.array([robot.q_index(a) for a in AXES], dtype=int)
        axis_v = np.array([robot.v_index(a) for a in AXES], dtype=int)
        steer_q, steer_v, drive_v = [], [], []
        k = 0
        while model.existJointName(f"miwd_{k}_steer"):
            steer_q.append(robot.q_index(f"miwd_{k}_steer"))
            steer_v.append(robot.v_index(f"miwd_{k}_steer"))
            drive_v.append(robot.v_index(f"miwd_{k}_drive"))
            k += 1
        return cls(
            nq=int(model.nq),
            nv=int(model.nv),
            root_q=int(model.idx_qs[root]),
            u_cols=np.array([iv0, iv0 + 1, iv0 + 2, *axis_v], dtype=int),
            axis_q=axis_q,
            axis_v=axis_v,
            steer_q=np.array(steer_q, dtype=int),
            steer_v=np.array(steer_v, dtype=int),
            drive_v=np.array(drive_v, dtype=int),
        )
