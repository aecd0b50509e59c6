"""Exact reach test of the PA-10 (S-R-S arm) for a tool pose, ignoring joint angle limits.

The wrist centre W (origin of DH frame 6) sits d_wt behind the flange along the flange z axis, and every wrist
centre within d_se + d_ew of the shoulder S (origin of DH frame 1, on the j1 axis at d_bs) can be reached by
joints 1-4, after which joints 5-7 orient the flange. So a tool pose is *out of reach* when no admissible W is
within that distance of any admissible S:

* 6-DOF task: W is fixed by the tool pose;
* 5-DOF task (rotation about the tool's free axis is free): W sweeps a circle about that axis;
* rails: S moves in the segment / rectangle spanned by the rail travel.

The test samples the circle finely (``n_circle`` points) and measures the exact distance of each sample to the
rail box, so "out of reach" is decided to within ~r (1 - cos(pi / n_circle)) (< 0.05 mm at the defaults).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..params import PA10_PARAMS

__all__ = ["Pa10Reach"]


class Pa10Reach:
    """Reach test for a PA-10 model (``tk.load_pa10`` layout: joints j1..j7, optional prismatic rails).

    ``tool`` is the placement of the tool frame in ``pa10_flange`` (identity = the flange itself) and
    ``free_axis`` (0, 1, 2 or None) its axis about which rotation is free.
    """

    def __init__(
        self, model: pin.Model, tool: pin.SE3 | None = None, free_axis: int | None = None, n_circle: int = 360
    ) -> None:
        p = PA10_PARAMS
        self.reach_max_m = p.d_m[2] + p.d_m[4]
        self.reach_min_m = abs(p.d_m[2] - p.d_m[4])
        data = model.createData()
        q = pin.neutral(model)
        pin.forwardKinematics(model, data, q)
        j2 = model.getJointId("j2")
        self.shoulder0 = np.array(data.oMi[j2].translation)
        # rail directions and travel (prismatic joints before j1)
        dirs, lo, hi = [], [], []
        for name in ("rail_x", "rail_y"):
            if model.existJointName(name):
                jid = model.getJointId(name)
                idx = model.joints[jid].idx_q
                qq = q.copy()
                qq[idx] += 1.0
                pin.forwardKinematics(model, data, qq)
                dirs.append(np.array(data.oMi[j2].translation) - self.shoulder0)
                lo.append(float(model.lowerPositionLimit[idx]))
                hi.append(float(model.upperPositionLimit[idx]))
        self.rail_dirs = np.array(dirs).reshape(-1, 3)
        self.rail_lo = np.array(lo)
        self.rail_hi = np.array(hi)
        tool = pin.SE3.Identity() if tool is None else tool
        # wrist centre in tool coordinates: W = flange origin - d_wt z_flange
        inv = tool.inverse()
        flange_in_tool = inv.translation
        z_in_tool = inv.rotation[:, 2]
        self.wrist_in_tool = flange_in_tool - p.d_m[6] * z_in_tool
        self.free_axis = free_axis
        ang = np.linspace(0.0, 2.0 * math.pi, n_circle, endpoint=False)
        self._cos, self._sin = np.cos(ang), np.sin(ang)

    def wrist_candidates(self, target: pin.SE3) -> np.ndarray:
        """(k, 3) wrist-centre positions the tool pose admits (1 for 6-DOF, the sampled circle for 5-DOF)."""
        R, t = target.rotation, target.translation
        if self.free_axis is None:
            return (t + R @ self.wrist_in_tool)[None, :]
        k = self.free_axis
        w = self.wrist_in_tool
        i, j = [a for a in range(3) if a != k]
        rho = math.hypot(w[i], w[j])
        centre = t + R[:, k] * w[k]
        return centre + rho * (np.outer(self._cos, R[:, i]) + np.outer(self._sin, R[:, j]))

    def distance_to_shoulder_m(self, target: pin.SE3) -> tuple[float, float]:
        """(min, max) distance between an admissible wrist centre and an admissible shoulder position (m)."""
        W = self.wrist_candidates(target) - self.shoulder0
        if self.rail_dirs.shape[0] == 0:
            d = np.linalg.norm(W, axis=1)
            return float(d.min()), float(d.max())
        # rails along orthogonal unit directions: project on them, clamp to the travel, keep the rest
        D = self.rail_dirs / np.linalg.norm(self.rail_dirs, axis=1, keepdims=True)
        s = W @ D.T
        sc = np.clip(s, self.rail_lo, self.rail_hi)
        resid = W - s @ D
        near = np.linalg.norm(resid + (s - sc) @ D, axis=1)
        far_s = np.where(np.abs(s - self.rail_lo) > np.abs(s - self.rail_hi), self.rail_lo, self.rail_hi)
        far = np.linalg.norm(resid + (s - far_s) @ D, axis=1)
        return float(near.min()), float(far.max())

    def reachable(self, target: pin.SE3, margin_m: float = 1e-6) -> bool:
        """True when some admissible wrist centre is within [reach_min, reach_max] of an admissible shoulder."""
        dmin, dmax = self.distance_to_shoulder_m(target)
        return dmin <= self.reach_max_m + margin_m and dmax >= self.reach_min_m - margin_m
