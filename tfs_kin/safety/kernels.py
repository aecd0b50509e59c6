"""Compiled check of the supervisor's quiet ticks (:meth:`tfs_kin.safety.Supervisor.step_encoders`).

Why compiled: a 1 kHz simulation asks the supervisor once per 10-tick controller period; written with NumPy calls
the check of ten readings costs ~100 us of call overhead, compiled ~1 us. The function is plain Python/NumPy and
runs as it is without numba (``TFS_KIN_NO_JIT=1``); same results either way.
"""

from __future__ import annotations

import math

from ..ik.kernels import _jit as jit  # one numba set-up for the package (cache on disk, TFS_KIN_NO_JIT)


@jit
def quiet_prefix(t, enc, misalign_tol, h_soft, v_lo, v_hi, r_perim, r_field, t_first_injection):
    """Number of leading ticks on which every interlock of :meth:`Supervisor._check` is closed: finite encoders
    (rx, lx, rz, lz in ``enc``), |rx - lx| and |rz - lz| within ``misalign_tol``, |rx|, |lx| <= ``h_soft``,
    ``v_lo <= rz, lz <= v_hi``, no perimeter detector inside the field disc (detector k at ``r_perim`` d_k,
    hit when |p_k - (dx, dz)|^2 < r_field^2) and no injection due (``t < t_first_injection``). The comparisons
    are those of the scalar checks, so the two agree exactly."""
    rf2 = r_field * r_field
    for k in range(t.shape[0]):
        rx, lx, rz, lz = enc[k, 0], enc[k, 1], enc[k, 2], enc[k, 3]
        if not (math.isfinite(rx) and math.isfinite(lx) and math.isfinite(rz) and math.isfinite(lz)):
            return k
        dx, dz = rx - lx, rz - lz
        if abs(dx) > misalign_tol or abs(dz) > misalign_tol:
            return k
        if abs(rx) > h_soft or abs(lx) > h_soft or not (v_lo <= rz <= v_hi and v_lo <= lz <= v_hi):
            return k
        if ((r_perim - dx) ** 2 + (0.0 - dz) ** 2) < rf2 or ((0.0 - dx) ** 2 + (r_perim - dz) ** 2) < rf2:
            return k
        if ((-r_perim - dx) ** 2 + (0.0 - dz) ** 2) < rf2 or ((0.0 - dx) ** 2 + (-r_perim - dz) ** 2) < rf2:
            return k
        if t[k] >= t_first_injection:
            return k
    return t.shape[0]
