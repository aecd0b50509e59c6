"""Outputs of a follow run besides the JSON: the plan CSV, matplotlib plots and the MeshCat animation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_write
from .follow_metrics import image_errors, subject_errors


def write_plan_csv(run, path) -> Path:
    """The plan a robot would execute, one row per control tick, units in the header (issue 9, item 6):
    platform pose (world) and twist (base frame), each MIWD's steer angle and drive speed command, axis
    positions and velocities, drives enabled and x-ray enable."""
    s = run.series
    n = s["steer"].shape[1]
    cols = [("t_s", s["t"]), ("x_m", s["pose"][:, 0]), ("y_m", s["pose"][:, 1]), ("yaw_rad", s["pose"][:, 2]),
            ("vx_mps", s["nu"][:, 0]), ("vy_mps", s["nu"][:, 1]), ("wz_radps", s["nu"][:, 2])]
    for k in range(n):
        cols.append((f"miwd_{k}_steer_rad", s["steer"][:, k]))
        cols.append((f"miwd_{k}_drive_mps", s["speed_cmd"][:, k]))
    for i, a in enumerate(("rx", "lx", "rz", "lz")):
        cols.append((f"{a}_m", s["axes"][:, i]))
    for i, a in enumerate(("rx", "lx", "rz", "lz")):
        cols.append((f"{a}_v_mps", s["nu"][:, 3 + i]))
    cols.append(("drives_enabled", s["drives_enabled"].astype(float)))
    cols.append(("xray_on", s["xray_on"].astype(float)))
    data = np.column_stack([c for _, c in cols])
    fmt = ["%.4f"] + ["%.6f"] * (data.shape[1] - 3) + ["%d", "%d"]
    header = ",".join(h for h, _ in cols)
    return atomic_write(path, lambda tmp: np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt=fmt))


def write_plots(run, folder) -> list[Path]:
    """PNG plots into ``folder``: errors, efforts, axes and the path (top view). Returns the files."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from ..viz import plot_timeseries_grid
    from .follow_control import StationGeometry

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    s, mot = run.series, run.motion
    geo = StationGeometry(run.robot)
    e = image_errors(s, mot, geo) * 1e3
    d_err, lat, h_err = subject_errors(s, mot, geo)
    t = s["t"]
    out = [
        plot_timeseries_grid(
            folder / "errors.png", t,
            {"joint image error": {"x": e[:, 0], "z": e[:, 1]}, "subject standoff error": d_err * 1e3,
             "subject lateral offset": lat * 1e3, "heading error": np.degrees(h_err)},
            title=f"follow: {run.result.inputs.get('recording')}",
            ylabels={"joint image error": "mm", "subject standoff error": "mm", "subject lateral offset": "mm",
                     "heading error": "deg"},
            limits={"joint image error": (-40.0, 40.0)},
        ),
        plot_timeseries_grid(
            folder / "efforts.png", t,
            {"platform drives": {f"miwd {k}": s["u_drive"][:, k] for k in range(s["u_drive"].shape[1])},
             "horizontal axes": {"rx": s["u_axes"][:, 0], "lx": s["u_axes"][:, 1]},
             "vertical axes": {"rz": s["u_axes"][:, 2], "lz": s["u_axes"][:, 3]},
             "steer angles": {f"miwd {k}": np.degrees(s["steer"][:, k]) for k in range(s["steer"].shape[1])}},
            ylabels={"platform drives": "V", "horizontal axes": "V", "vertical axes": "V", "steer angles": "deg"},
            limits={"platform drives": (-10.0, 10.0), "horizontal axes": (-10.0, 10.0)},
        ),
        plot_timeseries_grid(
            folder / "axes.png", t,
            {"horizontal": {"rx": s["axes"][:, 0], "lx": s["axes"][:, 1]},
             "vertical": {"rz": s["axes"][:, 2], "lz": s["axes"][:, 3], "joint z": mot.joint[:, 2]}},
            ylabels={"horizontal": "m", "vertical": "m"},
            limits={"horizontal": (float(geo.axis_lo[0]), float(geo.axis_hi[0]))},
        ),
    ]
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(mot.torso[:, 0], mot.torso[:, 1], label="subject chest")
    ax.plot(mot.joint[:, 0], mot.joint[:, 1], lw=0.8, label=mot.joint_name)
    ax.plot(s["pose"][:, 0], s["pose"][:, 1], label="platform origin")
    step = max(1, t.size // 25)
    ax.quiver(s["pose"][::step, 0], s["pose"][::step, 1], np.cos(s["pose"][::step, 2]),
              np.sin(s["pose"][::step, 2]), width=0.003, alpha=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend()
    ax.set_title("paths (top view); arrows: platform heading")
    fig.tight_layout()
    p = atomic_write(folder / "paths.png", lambda tmp: fig.savefig(tmp, dpi=110), suffix=".tmp.png")
    plt.close(fig)
    out.append(p)
    return out


def write_animation(run, path, fps: float = 25.0) -> Path:
    """MeshCat static HTML: the TFS (platform, axes, wheels), the beam and the subject skeleton."""
    from ..viz import Points, Segments, write_animation_html

    s, mot, robot = run.series, run.motion, run.robot
    t = s["t"]
    step = max(1, int(round(1.0 / (fps * (t[1] - t[0])))))
    k = np.arange(0, t.size, step)
    qs = np.tile(robot.neutral(), (k.size, 1))
    qs[:, 0], qs[:, 1] = s["pose"][k, 0], s["pose"][k, 1]
    qs[:, 2], qs[:, 3] = np.cos(s["pose"][k, 2]), np.sin(s["pose"][k, 2])
    for i, a in enumerate(("rx", "lx", "rz", "lz")):
        qs[:, robot.q_index(a)] = s["axes"][k, i]
    for w in range(s["steer"].shape[1]):
        iq = robot.q_index(f"miwd_{w}_steer")
        qs[:, iq], qs[:, iq + 1] = np.cos(s["steer"][k, w]), np.sin(s["steer"][k, w])
    names = sorted(mot.skeleton)
    pts = np.stack([np.stack([np.interp(t[k], mot.t_rec, mot.skeleton[nm][:, c]) for c in range(3)], axis=1)
                    for nm in names], axis=1)
    # beam: source -> detector along base y through the beam centre
    yaw = s["pose"][k, 2]
    c, sn = np.cos(yaw), np.sin(yaw)
    from .follow_control import StationGeometry

    geo = StationGeometry(robot)
    bx = s["pose"][k, 0] + c * (geo.bc_x0 + s["axes"][k, 1])
    by = s["pose"][k, 1] + sn * (geo.bc_x0 + s["axes"][k, 1])
    bz = s["axes"][k, 3]
    half = 0.45
    start = np.stack([bx + sn * half, by - c * half, bz], axis=1)[:, None, :]
    end = np.stack([bx - sn * half, by + c * half, bz], axis=1)[:, None, :]
    joint = np.stack([np.interp(t[k], mot.t, mot.joint[:, i]) for i in range(3)], axis=1)[:, None, :]
    extras = [
        Points("subject", pts, color=(0.2, 0.6, 1.0), radius=0.03),
        Points("target", joint, color=(1.0, 0.2, 0.2), radius=0.035),
        Segments("beam", start, end, color=(1.0, 0.9, 0.1), radius=0.01),
    ]
    return write_animation_html(path, robot, t[k], qs, extras=extras, fps=fps, title="tfs-kin follow")
