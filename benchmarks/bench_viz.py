"""Benchmark of the MeshCat writers and the model loader against their peers, same machine, same run.

* static page: ``tfs_kin.viz.write_scene_html`` (no server) vs the usual route, Pinocchio's
  ``MeshcatVisualizer`` drawing into a MeshCat server and asking it for ``static_html()``;
* animation tracks: our array-built tracks vs meshcat's frame-by-frame ``Animation.at_frame`` API, for the
  same TFS motion (robot joints only, 300 frames);
* loading: ``tk.load_tfs()`` vs bare ``pin.buildModelFromUrdf`` + two ``buildGeomFromUrdf`` calls.

    .venv/bin/python benchmarks/bench_viz.py
"""

from __future__ import annotations

import contextlib
import io
import statistics
import tempfile
import time
from pathlib import Path

import meshcat.animation as manim
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

import tfs_kin as tk
from tfs_kin.viz import LiveViewer, add_robot, static_visualizer, write_animation_html, write_scene_html


def medians_s(ours, peer, repeat: int = 7) -> tuple[float, float]:
    """Median wall times of ``ours`` and ``peer``, run alternately so that load changes hit both alike."""
    ours()
    peer()  # warm-up
    t_ours, t_peer = [], []
    for _ in range(repeat):
        for fn, out in ((ours, t_ours), (peer, t_peer)):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
    return statistics.median(t_ours), statistics.median(t_peer)


def report(name: str, ours: float, peer: float, peer_name: str) -> None:
    print(f"{name:28s} ours {ours * 1e3:9.2f} ms   {peer_name:34s} {peer * 1e3:9.2f} ms   ratio {peer / ours:6.2f}x")


def main() -> None:
    tfs = tk.load_tfs()
    tmp = Path(tempfile.mkdtemp(prefix="bench-viz-"))

    # 1. static page
    with LiveViewer() as live, contextlib.redirect_stdout(io.StringIO()):
        viz = MeshcatVisualizer(tfs.model, tfs.collision_model, tfs.visual_model)
        viz.initViewer(viewer=live.vis)

        def peer_static():
            viz.loadViewerModel()
            viz.display(tfs.neutral())
            (tmp / "peer.html").write_text(live.vis.static_html(), encoding="utf-8")

        ours, peer = medians_s(lambda: write_scene_html(tmp / "ours.html", tfs), peer_static)
    report("static page (TFS)", ours, peer, "pinocchio MeshcatVisualizer+server")

    # 2. animation of 300 frames (10 s at 30 fps), robot only
    t = np.linspace(0.0, 10.0, 301)
    qs = np.tile(tfs.neutral(), (t.size, 1))
    qs[:, 0] = 0.3 * t
    qs[:, tfs.q_index("rx")] = qs[:, tfs.q_index("lx")] = 0.3 * np.sin(t)

    def peer_anim():
        vis = static_visualizer()
        scene = add_robot(vis, tfs)
        anim = manim.Animation(default_framerate=30.0)
        for k, q in enumerate(qs):
            with anim.at_frame(vis, k) as frame:
                for node, T in scene.joint_transforms(q).items():
                    frame[node].set_transform(T)
        vis.set_animation(anim)
        (tmp / "anim-peer.html").write_text(vis.static_html(), encoding="utf-8")

    ours, peer = medians_s(lambda: write_animation_html(tmp / "anim.html", tfs, t, qs, fps=30.0), peer_anim, 5)
    report("animation 300 frames", ours, peer, "meshcat Animation.at_frame")

    # 3. loading
    path = str(tfs.urdf_path)

    def peer_load():
        model = pin.buildModelFromUrdf(path, pin.JointModelPlanar())
        pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL)
        pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION)
        model.createData()

    ours, peer = medians_s(lambda: tk.load_tfs(), peer_load, repeat=21)
    report("load_tfs()", ours, peer, "bare pinocchio URDF parsing")


if __name__ == "__main__":
    main()
