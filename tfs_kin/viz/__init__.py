"""Visualisation: MeshCat scenes (live or standalone HTML, with animation) and matplotlib plot helpers.

Public names::

    write_scene_html(path, robot, q=None, extras=())            # one configuration
    write_animation_html(path, robot, times, qs, extras=())     # a motion; extras: Points / Segments / polyline
    LiveViewer()                                                 # MeshCat server on 127.0.0.1, always shut down
    static_visualizer(), add_robot(vis, robot), add_points(...), add_segments(...), add_polyline(...)
    plot_timeseries_grid(path, t, series)                        # matplotlib PNG (tfs_kin.viz.plots)
"""

from __future__ import annotations

import warnings

with warnings.catch_warnings():  # meshcat's server module imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat  # noqa: F401
    import meshcat.servers.zmqserver  # noqa: F401

from .html import Points, Segments, polyline, write_animation_html, write_scene_html
from .live import LiveViewer
from .scene import (
    RecordingWindow,
    RobotScene,
    add_frame_axes,
    add_points,
    add_polyline,
    add_robot,
    add_segments,
    set_camera,
    static_visualizer,
)

__all__ = [
    "LiveViewer",
    "Points",
    "RecordingWindow",
    "RobotScene",
    "Segments",
    "add_frame_axes",
    "add_points",
    "add_polyline",
    "add_robot",
    "add_segments",
    "plot_timeseries_grid",
    "polyline",
    "set_camera",
    "static_visualizer",
    "write_animation_html",
    "write_scene_html",
]


def __getattr__(name: str):
    if name == "plot_timeseries_grid":  # matplotlib is imported only when plotting
        from .plots import plot_timeseries_grid

        return plot_timeseries_grid
    raise AttributeError(f"module 'tfs_kin.viz' has no attribute {name!r}")
