"""The PA-10 flange pose from Pinocchio equals the standard DH product of SPEC section 8.

.venv/bin/python examples/pa10_dh_check.py
"""

from __future__ import annotations

import numpy as np

import tfs_kin as tk
from tfs_kin.params import PA10_PARAMS


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


arm = tk.load_pa10(rails=0)
rng = np.random.default_rng(0)
lim = np.array(PA10_PARAMS.joint_limits_rad)
worst = 0.0
for _ in range(1000):
    q = rng.uniform(-lim, lim)
    T = np.eye(4)
    for i in range(7):
        T = T @ dh(q[i], PA10_PARAMS.d_m[i], PA10_PARAMS.a_m[i], PA10_PARAMS.alpha_rad[i])
    worst = max(worst, float(np.abs(arm.frame_placement(q, "pa10_flange").homogeneous - T).max()))
print(f"largest difference over 1000 random configurations: {worst:.2e}")
