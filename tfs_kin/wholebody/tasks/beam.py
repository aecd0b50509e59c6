"""Beam task: the x-ray beam passes through the moving joint target (source and detector both centred on it).

The detector image plane is spanned by the platform's x axis ``e1 = (cos yaw, sin yaw, 0)`` and the vertical
``e3``; the beam runs along the base y axis, so the along-beam offset is free. For each frame
f in {xray_source, xray_detector} with origin ``p_f`` and linear Jacobian ``J_f`` (LOCAL_WORLD_ALIGNED, columns of
the decision variables), and the joint target ``p_t`` moving at ``v_t``:

    r_f = E (p_f - p_t),   E = [e1^T; e3^T]            (image-plane offset, m)
    dr_f/dt = E (J_f u - v_t) + [wz e2^T (p_f - p_t); 0]   (e2 = (-sin yaw, cos yaw, 0): the plane turns)
    (E J_f + [e2^T (p_f - p_t) in the wz column; 0]) u  =  E v_t  -  k r_f      (k = gain, 1/s)

i.e. the frame aims at the predicted target ``p_t + v_t dt`` and removes the fraction alpha = k dt of the
present offset each tick: r(t + dt) = (1 - alpha) r(t) for a target moving at constant velocity (no lag). The
turning term matters: source and detector sit +-0.45 m along the beam from the target, so without it a
turning platform would see the two frames' rows conflict (the alignment equalities forbid satisfying both).

The correction ``k r_f`` is clipped to +-``max_correction_mps`` per component (the feed-forward is not): a far
or glitched target then asks for a bounded velocity, so it cannot drag the platform away from the torso at
full speed (the platform task's weight wins), and transients stay within what the axes can do.
"""

from __future__ import annotations

import math

import numpy as np

from ...validation import finite_scalar


class BeamTask:
    """Keep the beam on the joint target. ``weight`` (dimensionless, per frame), ``gain`` (1/s) and
    ``max_correction_mps`` (m/s) are fixed at construction (make a new task to change them)."""

    #: True when the rows A do not depend on the state (the tracker writes them once)
    constant_rows = False
    n_rows = 4

    def __init__(self, weight: float = 1.0, gain: float = 50.0, max_correction_mps: float = 1.0):
        self.weight = finite_scalar(weight, "BeamTask weight", positive=True)
        self.gain = finite_scalar(gain, "BeamTask gain", positive=True)
        self.max_correction_mps = finite_scalar(max_correction_mps, "BeamTask max_correction_mps", positive=True)
        self._sw = math.sqrt(self.weight)
        self._e = np.zeros((2, 3))
        self._e[1, 2] = self._sw
        self._views = None

    def fill(self, ctx, a_out: np.ndarray, b_out: np.ndarray) -> None:
        """Write the 4 weighted rows (source x, z; detector x, z) into ``a_out`` (4, 7) and ``b_out`` (4,)."""
        c, s, sw = ctx.cos, ctx.sin, self._sw
        e = self._e
        e[0, 0], e[0, 1] = sw * c, sw * s
        if self._views is None or self._views[0].base is not a_out.base:
            self._views = (a_out[0:2], a_out[2:4])
        np.dot(e, ctx.J_source, out=self._views[0])
        np.dot(e, ctx.J_detector, out=self._views[1])
        tx, ty, tz = ctx.target
        ps, pd = ctx.p_source.tolist(), ctx.p_detector.tolist()
        # the image plane turns with the platform: d e1/dt = wz e2, so d r_x/dt gains wz e2^T (p_f - p_t)
        a_out[0, 2] += sw * (-s * (ps[0] - tx) + c * (ps[1] - ty))
        a_out[2, 2] += sw * (-s * (pd[0] - tx) + c * (pd[1] - ty))
        k = min(self.gain * ctx.dt, 1.0) / ctx.dt
        m = self.max_correction_mps
        vtx, vty, vtz = ctx.target_velocity
        ff_x = c * vtx + s * vty
        b_out[0] = sw * (ff_x - min(max(k * (c * (ps[0] - tx) + s * (ps[1] - ty)), -m), m))
        b_out[1] = sw * (vtz - min(max(k * (ps[2] - tz), -m), m))
        b_out[2] = sw * (ff_x - min(max(k * (c * (pd[0] - tx) + s * (pd[1] - ty)), -m), m))
        b_out[3] = sw * (vtz - min(max(k * (pd[2] - tz), -m), m))

    @staticmethod
    def image_error(ctx) -> tuple[float, float]:
        """Offset (m) of the joint target from the detector centre in the image plane: (along e1, along e3)."""
        p, t = ctx.p_detector, ctx.target
        return (float(ctx.cos * (t[0] - p[0]) + ctx.sin * (t[1] - p[1])), float(t[2] - p[2]))
