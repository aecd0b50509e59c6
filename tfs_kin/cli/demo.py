"""``tfs-kin demo --out DIR``: the main job of ``make demo``.

Until the follow study lands it loads every robot model, prints their joint tables (joints, limits, masses)
and writes a MeshCat page of each into DIR (static HTML, opens without a server), plus a short animation of the
TFS moving its axes, and prints where everything is. The work is in :func:`run` so later issues can add the
follow study in front of it.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

#: robots the demo shows: (command-line name, file stem)
DEMO_ROBOTS = ("tfs", "tfs-4miwd", "pa10", "pa10-rail2")


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="the end-to-end demo of make demo: models, summary, MeshCat pages")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default: results)")
    p.set_defaults(func=run)


def axes_sweep(robot, duration_s: float = 4.0, rate_hz: float = 30.0):
    """(times, qs) of a TFS sweep: both horizontal axes and both verticals move together through their travel
    (aligned beam) while the platform turns on the spot, for the demo animation."""
    import numpy as np

    t = np.arange(0.0, duration_s + 0.5 / rate_hz, 1.0 / rate_hz)
    s = np.sin(2.0 * np.pi * t / duration_s)
    qs = np.tile(robot.neutral(), (t.size, 1))
    lo_h, hi_h, _ = robot.joint_limits("rx")
    lo_v, hi_v, _ = robot.joint_limits("rz")
    for joint in ("rx", "lx"):
        qs[:, robot.q_index(joint)] = 0.8 * hi_h * s
    for joint in ("rz", "lz"):
        qs[:, robot.q_index(joint)] = 0.5 * (lo_v + hi_v) + 0.4 * (hi_v - lo_v) * s
    yaw = 0.25 * np.pi * s
    qs[:, 2], qs[:, 3] = np.cos(yaw), np.sin(yaw)
    return t, qs


def run(args) -> int:
    import numpy as np

    from ..robots.summary import summary_text
    from ..viz import Segments, write_animation_html, write_scene_html
    from .view import CAMERAS, load_robot

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    tfs = None
    for name in DEMO_ROBOTS:
        robot = load_robot(name)
        print(summary_text(robot))
        print()
        camera, target = CAMERAS[robot.kind]
        written.append(write_scene_html(out / f"{name}.html", robot, camera=camera, camera_target=target))
        if name == "tfs":
            tfs = robot
    t, qs = axes_sweep(tfs)
    src, det = [], []
    for q in qs:
        src.append(tfs.frame_placement(q, "xray_source").translation.copy())
        det.append(tfs.frame_placement(q, "xray_detector").translation.copy())
    beam = Segments("beam", np.array(src)[:, None, :], np.array(det)[:, None, :], color=(1.0, 0.3, 0.2), radius=0.01)
    written.append(write_animation_html(out / "tfs-axes-sweep.html", tfs, t, qs, extras=[beam]))
    print("MeshCat pages (open in a browser; no server needed):")
    for path in written:
        print(f"  {path}")
    print()
    return run_follow_demo(out / "follow")


def run_follow_demo(folder: Path) -> int:
    """The main job: the follow study on the synthetic default (curvilinear walk), with all its outputs."""
    from ..report import write_json
    from ..studies.follow import FollowConfig, run_follow
    from ..studies.follow_output import write_animation, write_plan_csv, write_plots
    from .follow import summary_table

    cfg = FollowConfig(activity="curvilinear-walk")
    print(f"follow study: synthetic curvilinear walk (66 in), {cfg.variant}, controller {cfg.controller}, "
          f"{cfg.params} parameters ...")  # fmt: skip
    res = run_follow(cfg)
    print(summary_table(res.result))
    folder.mkdir(parents=True, exist_ok=True)
    files = [write_json(res.result, folder / "follow.json"), write_plan_csv(res, folder / "plan.csv")]
    files += write_plots(res, folder / "plots")
    files.append(write_animation(res, folder / "follow.html"))
    print("follow results:")
    for f in files:
        print(f"  {f}")
    return 0
