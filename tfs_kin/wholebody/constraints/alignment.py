"""Hard equality constraints: source/detector alignment ``RX = LX`` and ``RZ = LZ``.

The x-ray source (right carriage, joints rx, rz) and the detector (left carriage, lx, lz) must stay on one beam
axis (SPEC section 2, safety 3.2). Written on the configuration *after* the tick, the equalities are

    (q_rx + v_rx dt) - (q_lx + v_lx dt) = 0,    (q_rz + v_rz dt) - (q_lz + v_lz dt) = 0,

i.e. ``A_eq u = b_eq`` with ``A_eq = [[0,0,0, 1,-1, 0, 0], [0,0,0, 0, 0, 1,-1]]`` and
``b_eq = -[q_rx - q_lx, q_rz - q_lz] / dt`` (a drift that exists is closed in one tick).

They are imposed exactly by null-space elimination: every ``u`` with ``A_eq u = b_eq`` is ``u = N z + u0`` with

    z = [vx, vy, wz, v_h, v_v],   v_rx = v_h + d_x/2,  v_lx = v_h - d_x/2,  v_rz = v_v + d_z/2,  v_lz = v_v - d_z/2,

where ``d = b_eq`` is the drift-correction velocity. The QP is then solved over ``z`` with no equality left, so
whatever solver runs, the equalities hold to rounding (not to a solver tolerance).
"""

from __future__ import annotations

import numpy as np

from ..layout import NU, NZ

#: constant equality matrix over u = [vx, vy, wz, v_rx, v_lx, v_rz, v_lz]
A_EQ = np.array([[0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0]])


def null_space_basis() -> np.ndarray:
    """N (7, 5): u = N z + u0 satisfies A_eq u = b_eq for every z (A_eq N = 0)."""
    n = np.zeros((NU, NZ))
    n[0, 0] = n[1, 1] = n[2, 2] = 1.0
    n[3, 3] = n[4, 3] = 1.0
    n[5, 4] = n[6, 4] = 1.0
    return n


class Alignment:
    """The alignment equalities and their exact elimination (see the module docstring).

    Works on single states (``(4,)`` axis positions) and on batches (``(..., 4)``) alike.
    """

    A_eq = A_EQ
    N = null_space_basis()

    def __init__(self, dt: float):
        self.dt = float(dt)

    def drift_velocity(self, q_axes: np.ndarray) -> np.ndarray:
        """b_eq = -[q_rx - q_lx, q_rz - q_lz] / dt (m/s), shape (..., 2); q_axes ordered rx, lx, rz, lz."""
        q_axes = np.asarray(q_axes)
        return np.stack((q_axes[..., 1] - q_axes[..., 0], q_axes[..., 3] - q_axes[..., 2]), axis=-1) / self.dt

    @staticmethod
    def expand_axes(z_axes: np.ndarray, drift: np.ndarray) -> np.ndarray:
        """Axis velocities (..., 4) [v_rx, v_lx, v_rz, v_lz] from z_axes (..., 2) = [v_h, v_v] and the drift d."""
        half = 0.5 * np.asarray(drift)
        z_axes = np.asarray(z_axes)
        return np.stack(
            (
                z_axes[..., 0] + half[..., 0],
                z_axes[..., 0] - half[..., 0],
                z_axes[..., 1] + half[..., 1],
                z_axes[..., 1] - half[..., 1],
            ),
            axis=-1,
        )

    @staticmethod
    def reduce_bounds(lo: np.ndarray, hi: np.ndarray, drift: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on [v_h, v_v] (..., 2) implied by per-axis bounds lo, hi (..., 4) on [v_rx, v_lx, v_rz, v_lz].

        v_rx = v_h + d_x/2 in [lo_rx, hi_rx] and v_lx = v_h - d_x/2 in [lo_lx, hi_lx] give
        v_h in [max(lo_rx - d_x/2, lo_lx + d_x/2), min(hi_rx - d_x/2, hi_lx + d_x/2)]; likewise for v_v.
        """
        half = 0.5 * np.asarray(drift)
        zlo = np.stack(
            (
                np.maximum(lo[..., 0] - half[..., 0], lo[..., 1] + half[..., 0]),
                np.maximum(lo[..., 2] - half[..., 1], lo[..., 3] + half[..., 1]),
            ),
            axis=-1,
        )
        zhi = np.stack(
            (
                np.minimum(hi[..., 0] - half[..., 0], hi[..., 1] + half[..., 0]),
                np.minimum(hi[..., 2] - half[..., 1], hi[..., 3] + half[..., 1]),
            ),
            axis=-1,
        )
        return zlo, zhi

    @staticmethod
    def residual_m(q_axes: np.ndarray) -> np.ndarray:
        """Alignment deviation (..., 2): [|q_rx - q_lx|, |q_rz - q_lz|] (m)."""
        q_axes = np.asarray(q_axes)
        return np.abs(np.stack((q_axes[..., 0] - q_axes[..., 1], q_axes[..., 2] - q_axes[..., 3]), axis=-1))
