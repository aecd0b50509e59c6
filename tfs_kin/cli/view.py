"""``tfs-kin view {tfs,tfs-4miwd,pa10,pa10-rail1,pa10-rail2} [--static PATH.html]``.

With ``--static`` writes a standalone MeshCat page (opens in a browser, no server); without it starts a live
MeshCat server on 127.0.0.1, prints its URL and blocks until Ctrl-C, then stops the server.
"""

from __future__ import annotations

import signal
import sys

#: command-line robot name -> loader call
ROBOTS = {
    "tfs": ("tfs", "2miwd"),
    "tfs-4miwd": ("tfs", "4miwd"),
    "pa10": ("pa10", 0),
    "pa10-rail1": ("pa10", 1),
    "pa10-rail2": ("pa10", 2),
}

#: camera (position, target) per robot kind, world frame, m
CAMERAS = {"tfs": ((-3.8, 2.8, 2.2), (-0.6, 0.0, 0.5)), "pa10": ((2.6, 2.2, 1.8), (0.0, 0.0, 0.6))}


def load_robot(name: str):
    """Load the robot called ``name`` on the command line (see :data:`ROBOTS`)."""
    from .. import load_pa10, load_tfs

    kind, arg = ROBOTS[name]
    return load_tfs(arg) if kind == "tfs" else load_pa10(arg)


def register(subparsers) -> None:
    p = subparsers.add_parser("view", help="show a robot model in MeshCat (static HTML or live viewer)")
    p.add_argument("robot", choices=sorted(ROBOTS), help="robot model")
    p.add_argument("--static", metavar="PATH.html", help="write a standalone HTML page instead of serving")
    p.add_argument("--open", action="store_true", help="live mode: open the page in the default browser")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import InputError
    from ..viz import LiveViewer, add_robot, set_camera, write_scene_html

    robot = load_robot(args.robot)
    camera, target = CAMERAS[robot.kind]
    if args.static is not None:
        if not args.static.strip():
            raise InputError("--static needs a file name (PATH.html)")
        path = write_scene_html(args.static, robot, camera=camera, camera_target=target)
        print(f"wrote {path}")
        return 0

    def _terminate(signum, frame):  # SIGTERM/SIGHUP -> normal exit path, so the server is stopped
        raise KeyboardInterrupt

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _terminate)
    try:
        with LiveViewer(open_browser=args.open) as viewer:
            add_robot(viewer.vis, robot)
            set_camera(viewer.vis, camera, target)
            print(
                f"MeshCat viewer of {robot.name} at {viewer.url} (server pid {viewer.pid}); Ctrl-C to stop",
                flush=True,
            )
            viewer.wait_forever()
    except KeyboardInterrupt:  # the normal way to end a live view; the with block has stopped the server
        print("stopped the MeshCat server", file=sys.stderr)
    return 0
