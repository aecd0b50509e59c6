"""MeshCat scenes, standalone HTML (static and animated), plot helper and the live viewer's clean-up."""

from __future__ import annotations

import base64
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import tfs_kin as tk
from tfs_kin.errors import InputError, ModelError
from tfs_kin.viz import (
    LiveViewer,
    Points,
    Segments,
    add_polyline,
    add_robot,
    polyline,
    static_visualizer,
    write_animation_html,
    write_scene_html,
)
from tfs_kin.viz.html import _sample_indices
from tfs_kin.viz.scene import _CYLINDER_Y_TO_Z, _segment_transform, rgb_hex


@pytest.fixture(scope="module")
def tfs():
    return tk.load_tfs()


def _commands(html: str) -> list[dict]:
    """Decode the MeshCat commands embedded in a standalone page."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _alive(pid: int) -> bool:
    """True when ``pid`` is a running (not zombie) process."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
        return state not in ("Z", "X")
    except FileNotFoundError:
        return False
    except OSError:  # pragma: no cover - no /proc
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True


def _wait_dead(pid: int, timeout_s: float = 10.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if not _alive(pid):
            return True
        time.sleep(0.05)
    return not _alive(pid)


# ------------------------------------------------------------------------------------------------ scenes
def test_scene_has_one_object_per_geometry_and_matches_pinocchio_placements(tfs):
    vis = static_visualizer()
    scene = add_robot(vis, tfs)
    objects = _commands(vis.static_html())
    drawn = {c["path"] for c in objects if c["type"] == "set_object"}
    assert len(drawn) == len(tfs.visual_model.geometryObjects)
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(tfs.model)
    q[:2] = rng.uniform(-2, 2, 2)
    transforms = scene.joint_transforms(q)
    gdata = tfs.visual_model.createData()
    pin.updateGeometryPlacements(tfs.model, tfs.data, tfs.visual_model, gdata, q)
    for k, obj in enumerate(tfs.visual_model.geometryObjects):
        node = f"{tfs.name}/{tfs.model.names[obj.parentJoint]}"
        world = transforms[node] @ obj.placement.homogeneous
        np.testing.assert_allclose(world, gdata.oMg[k].homogeneous, atol=1e-12)


def test_colours_and_cylinder_axis():
    assert rgb_hex((1.0, 0.0, 0.0)) == 0xFF0000
    assert rgb_hex((0.0, 0.5, 1.0, 0.3)) == 0x0080FF
    # a MeshCat cylinder lies along y; after the fix it lies along z like a URDF cylinder
    np.testing.assert_allclose(_CYLINDER_Y_TO_Z @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-15)


def test_segment_transform_maps_unit_cylinder_onto_segments():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(400, 3))
    d = rng.normal(size=(400, 3))
    d[:5] = [[0, -1, 0], [0, 1, 0], [0, -1e-3, 0], [1e-9, -2, 0], [0, 0, 3]]  # incl. antiparallel to +y
    for ai, di in zip(a, d, strict=True):
        T, scale = _segment_transform(ai, ai + di)
        for end, sign in ((ai, -0.5), (ai + di, 0.5)):
            local = np.array([0.0, sign * scale[1], 0.0, 1.0])
            np.testing.assert_allclose((T @ local)[:3], end, atol=1e-9)
        np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)


def test_static_page_is_self_contained(tmp_path, tfs):
    path = write_scene_html(tmp_path / "sub" / "tfs.html", tfs, extras=[Points("target", [[0.0, 0.0, 0.5]])])
    html = path.read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in html and len(html) > 100_000  # the viewer bundle is inline
    assert re.search(r"<script[^>]+src=", html) is None  # no external scripts
    assert "ws://" not in html.split("<script>", 2)[2][:2000]
    paths = {c["path"] for c in _commands(html) if c["type"] == "set_object"}
    assert "/meshcat/target/0" in paths


def test_polyline_and_segment_validation():
    vis = static_visualizer()
    assert len(add_polyline(vis, "loop", [[0, 0, 0], [1, 0, 0], [1, 1, 0]], closed=True)) == 3
    with pytest.raises(InputError):
        add_polyline(vis, "short", [[0, 0, 0]])
    with pytest.raises(InputError):
        add_polyline(vis, "nan", [[0, 0, 0], [np.nan, 0, 0]])
    seg = polyline("p", np.zeros((5, 4, 3)))
    assert np.shape(seg.starts) == (5, 3, 3) and np.shape(seg.ends) == (5, 3, 3)


def test_unsupported_geometry_is_a_model_error(tfs):
    import coal

    gm = pin.GeometryModel()
    gm.addGeometryObject(pin.GeometryObject("capsule", 0, pin.SE3.Identity(), coal.Capsule(0.1, 0.2)))

    class Fake:
        name, model, visual_model = "fake", tfs.model, gm

        def neutral(self):
            return tfs.neutral()

    with pytest.raises(ModelError):
        add_robot(static_visualizer(), Fake())


# ------------------------------------------------------------------------------------------------ animation
def test_sample_indices_and_fractions():
    t = np.array([0.0, 1.0, 3.0])
    i, a = _sample_indices(t, np.array([0.0, 0.5, 1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(i, [0, 0, 1, 1, 1])
    np.testing.assert_allclose(a, [0.0, 0.5, 0.0, 0.5, 1.0])


def test_animation_tracks_follow_the_configurations(tmp_path, tfs):
    t = np.linspace(0.0, 2.0, 41)
    qs = np.tile(tfs.neutral(), (t.size, 1))
    qs[:, 0] = 0.5 * t  # platform drives forward 1 m
    qs[:, tfs.q_index("rx")] = qs[:, tfs.q_index("lx")] = 0.2 * t
    knee = np.stack([0.5 * t - 1.1, 0 * t, 0.5 + 0 * t], axis=1)[:, None, :]
    path = write_animation_html(
        tmp_path / "anim.html",
        tfs,
        t,
        qs,
        extras=[Points("knee", knee), Segments("beam", knee, knee + [0, 0.3, 0]), Points("fixed", [[0, 0, 1]])],
        fps=10.0,
    )
    cmds = _commands(path.read_text(encoding="utf-8"))
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    root = clips["/meshcat/tfs/root_joint"]
    pos = {tr["name"]: tr["keys"] for tr in root["tracks"]}[".position"]
    assert len(pos) == 21 and root["fps"] == pytest.approx(10.0)  # 2 s at 10 fps, both ends
    np.testing.assert_allclose(pos[-1]["value"], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(pos[10]["value"], [0.5, 0.0, 0.0], atol=1e-12)
    rx = {tr["name"]: tr["keys"] for tr in clips["/meshcat/tfs/rx"]["tracks"]}[".position"]
    # rx carriage: platform x + mid-travel + 0.4 m at the end
    assert rx[-1]["value"][0] == pytest.approx(1.0 + tk.params.GEOMETRY.horizontal_mid_x_m + 0.4, abs=1e-12)
    knee_keys = {tr["name"]: tr["keys"] for tr in clips["/meshcat/knee/0"]["tracks"]}[".position"]
    np.testing.assert_allclose(knee_keys[-1]["value"], [-0.1, 0.0, 0.5], atol=1e-12)
    beam_tracks = {tr["name"]: tr["keys"] for tr in clips["/meshcat/beam/0"]["tracks"]}
    np.testing.assert_allclose(beam_tracks[".scale"][0]["value"], [1.0, 0.3, 1.0], atol=1e-12)
    assert "/meshcat/fixed/0" not in clips


def test_animation_frame_cap_and_interpolation(tmp_path, tfs):
    t = np.array([0.0, 100.0])
    q0 = tfs.neutral()
    q1 = q0.copy()
    q1[2:4] = [0.0, 1.0]  # yaw 90 deg
    path = write_animation_html(tmp_path / "a.html", tfs, t, np.stack([q0, q1]), fps=30.0, max_frames=51)
    (anim,) = [c for c in _commands(path.read_text(encoding="utf-8")) if c["type"] == "set_animation"]
    root = {a["path"]: a["clip"] for a in anim["animations"]}["/meshcat/tfs/root_joint"]
    quat = {tr["name"]: tr["keys"] for tr in root["tracks"]}[".quaternion"]
    assert len(quat) == 51 and root["fps"] == pytest.approx(0.5)
    # half way: yaw 45 deg from pin.interpolate on the planar joint (quaternion x, y, z, w)
    np.testing.assert_allclose(np.abs(quat[25]["value"]), [0, 0, np.sin(np.pi / 8), np.cos(np.pi / 8)], atol=1e-9)


@pytest.mark.parametrize(
    "bad",
    [
        {"times": [0.0, 0.0]},
        {"times": [0.0, np.nan]},
        {"qs": "nan"},
        {"qs": "shape"},
        {"extras": [Points("p", np.zeros((3, 2)))]},
        {"extras": [Points("p", np.zeros((5, 1, 3)))]},
        {"extras": ["not an extra"]},
        {"fps": 0.0},
    ],
)
def test_animation_rejects_bad_input(tmp_path, tfs, bad):
    times = np.array(bad.get("times", [0.0, 1.0]))
    qs = np.tile(tfs.neutral(), (2, 1))
    if bad.get("qs") == "nan":
        qs[1, 5] = np.nan
    elif bad.get("qs") == "shape":
        qs = qs[:, :-1]
    with pytest.raises(InputError):
        write_animation_html(
            tmp_path / "x.html", tfs, times, qs, extras=bad.get("extras", ()), fps=bad.get("fps", 30.0)
        )
    assert not (tmp_path / "x.html").exists()


# ------------------------------------------------------------------------------------------------ plots
def test_plot_timeseries_grid(tmp_path):
    from PIL import Image

    from tfs_kin.viz import plot_timeseries_grid

    t = np.linspace(0, 1, 50)
    out = plot_timeseries_grid(
        tmp_path / "p" / "grid.png",
        t,
        {"rx": np.sin(t), "errors": {"x": t, "z": -t}, "gap": np.where(t > 0.5, np.nan, t)},
        ylabels={"rx": "m"},
        limits={"rx": (-0.4, 0.4)},
        dpi=50,
    )
    with Image.open(out) as img:
        assert img.size == (500, 240)
        assert np.asarray(img.convert("L")).std() > 1.0
    with pytest.raises(InputError):
        plot_timeseries_grid(tmp_path / "bad.png", t, {"rx": t[:-1]})
    with pytest.raises(InputError):
        plot_timeseries_grid(tmp_path / "bad.png", t[::-1], {"rx": t})


# ------------------------------------------------------------------------------------------------ live viewer
def test_live_viewer_starts_on_loopback_and_stops(tfs):
    with LiveViewer() as viewer:
        pid = viewer.pid
        assert viewer.running and _alive(pid)
        assert viewer.url.startswith("http://127.0.0.1:")
        assert "127.0.0.1" in viewer.zmq_url
        add_robot(viewer.vis, tfs)  # the server accepts the scene
    assert not viewer.running
    assert _wait_dead(pid)
    viewer.close()  # idempotent


def test_live_viewer_stops_on_exception():
    with pytest.raises(RuntimeError), LiveViewer() as viewer:
        pid = viewer.pid
        raise RuntimeError("boom")
    assert _wait_dead(pid)


_CHILD = """
import sys, time
from tfs_kin.viz import LiveViewer
v = LiveViewer()
print(v.pid, flush=True)
if sys.argv[1] == "hang":
    time.sleep(60)
"""


@pytest.mark.parametrize("how", ["exit", "sigterm", "sigkill"])
def test_no_server_survives_its_parent(how):
    """Forgetting close() (atexit), SIGTERM and even SIGKILL of the parent leave no server process behind."""
    mode = "exit" if how == "exit" else "hang"
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, mode], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
    )
    try:
        pid = int(child.stdout.readline())
        if how == "sigterm":
            child.send_signal(signal.SIGTERM)
        elif how == "sigkill":
            child.kill()
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert _wait_dead(pid), f"MeshCat server {pid} survived its parent ({how})"


def test_vectorised_segment_tracks_match_the_scalar_transform():
    from tfs_kin.viz.html import _segment_transforms

    rng = np.random.default_rng(5)
    a = rng.normal(size=(300, 3))
    b = a + rng.normal(size=(300, 3))
    b[:4] = a[:4] + [[0, -1, 0], [0, 2, 0], [1e-13, 0, 0], [0, -1e-6, 1e-9]]  # antiparallel, tiny, near -y
    mid, quat, scale = _segment_transforms(a, b)
    for k in range(a.shape[0]):
        T, s = _segment_transform(a[k], b[k])
        x, y, z, w = quat[k]
        R = pin.Quaternion(w, x, y, z).matrix()
        np.testing.assert_allclose(mid[k], T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(scale[k], s, atol=1e-12)
        # same segment: both rotations send +y to the segment direction
        np.testing.assert_allclose(R @ [0, 1, 0], T[:3, :3] @ [0, 1, 0], atol=1e-6)
