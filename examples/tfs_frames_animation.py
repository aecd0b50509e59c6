"""Load the TFS, print where its frames are, and write a MeshCat animation of the platform driving an arc
while both axes keep the beam on a (made-up) knee point.

    .venv/bin/python examples/tfs_frames_animation.py [OUT.html]
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin

import tfs_kin as tk
from tfs_kin.viz import Points, Segments, write_animation_html

tfs = tk.load_tfs("2miwd")
q = tfs.neutral()
for frame in ("base_link", "xray_source", "xray_detector", "beam_center", "laser", "camera"):
    print(f"{frame:14s} {np.round(tfs.frame_placement(q, frame).translation, 3)}")

# platform: an arc of radius 3 m at 0.5 m/s, the base turning with the path (v in base_link)
dt, n = 1.0 / 30.0, 180
times = np.arange(n) * dt
qs = np.empty((n, tfs.model.nq))
v = np.zeros(tfs.model.nv)
v[tfs.v_index("root_joint") : tfs.v_index("root_joint") + 3] = [0.5, 0.0, 0.5 / 3.0]
knee = np.empty((n, 1, 3))
for k, t in enumerate(times):
    qs[k] = q
    # the knee bobs along x relative to the platform; the horizontal axes follow it, the verticals hold height
    offset = 0.2 * np.sin(2.0 * np.pi * t / 1.2)
    qs[k, tfs.q_index("rx")] = qs[k, tfs.q_index("lx")] = offset
    knee[k, 0] = tfs.frame_placement(qs[k], "beam_center").translation
    q = pin.integrate(tfs.model, q, v * dt)

src = np.array([tfs.frame_placement(qk, "xray_source").translation for qk in qs])[:, None]
det = np.array([tfs.frame_placement(qk, "xray_detector").translation for qk in qs])[:, None]
out = sys.argv[1] if len(sys.argv) > 1 else "tfs_arc.html"
path = write_animation_html(
    out, tfs, times, qs, extras=[Points("knee", knee, color=(1, 0.8, 0)), Segments("beam", src, det, (1, 0.3, 0.2))]
)
print(f"wrote {path} (open it in a browser)")
