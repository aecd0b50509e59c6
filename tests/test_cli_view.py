"""``tfs-kin view``: static pages render in headless Chromium; the live viewer cleans up on Ctrl-C."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tfs_kin.cli.main import main
from tfs_kin.viz import write_scene_html

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser") if shutil.which(n)), None)


def _screenshot(html, png, tmp_path) -> np.ndarray:
    return _screenshot_at(html, png, tmp_path, 4000)


@pytest.fixture(scope="module")
def empty_scene_shot(tmp_path_factory):
    """Screenshot of the same viewer with no objects (background, grid, axes)."""
    tmp = tmp_path_factory.mktemp("empty-scene")
    write_scene_html(tmp / "empty.html", None)
    return _screenshot(tmp / "empty.html", tmp / "empty.png", tmp)


@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (make test installs it)")
@pytest.mark.parametrize("robot", ["tfs", "pa10"])
def test_static_page_renders_in_headless_chromium(tmp_path, robot, empty_scene_shot):
    page = tmp_path / f"{robot}.html"
    assert main(["view", robot, "--static", str(page)]) == 0
    shot = _screenshot(page, tmp_path / f"{robot}.png", tmp_path)
    background = empty_scene_shot
    assert shot.shape == background.shape == (600, 800, 3)
    # the canvas is not blank: the robot changes a visible share of the pixels of the bare scene ...
    changed = np.any(np.abs(shot - background) > 30.0, axis=2)
    assert changed.mean() > 0.005, f"only {changed.mean():.4%} of the pixels differ from the empty scene"
    # ... in the colours of its materials: the red x-ray source (TFS) or the light-grey arm links (PA-10)
    r, g, b = shot[..., 0], shot[..., 1], shot[..., 2]
    if robot == "tfs":
        marker = (r > 150) & (g < 90) & (b < 90)
    else:
        marker = (r > 150) & (g > 150) & (b > 150) & (np.abs(r - b) < 40)
    assert (marker & changed).sum() > 50


def test_static_tfs_4miwd_page(tmp_path, capsys):
    page = tmp_path / "t4.html"
    assert main(["view", "tfs-4miwd", "--static", str(page)]) == 0
    assert str(page) in capsys.readouterr().out
    assert page.stat().st_size > 100_000


def test_unknown_robot_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["view", "tfs-3miwd", "--static", "x.html"])
    assert exc.value.code == 2


def test_live_view_stops_server_on_ctrl_c(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "tfs_kin.cli.main", "view", "tfs"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line and "server pid" in line, line + proc.stderr.read()
        pid = int(line.split("server pid")[1].split(")")[0])
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    end = time.monotonic() + 10.0
    while time.monotonic() < end and _alive(pid):
        time.sleep(0.05)
    assert not _alive(pid), f"MeshCat server {pid} survived tfs-kin view"


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


def test_demo_writes_pages_and_prints_summary(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "total mass 792.00 kg" in text and "rail_y" in text and "miwd_3_drive" in text
    for name in ("tfs", "tfs-4miwd", "pa10", "pa10-rail2", "tfs-axes-sweep"):
        page = out / f"{name}.html"
        assert page.is_file() and str(page) in text


@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (make test installs it)")
def test_animation_plays_in_headless_chromium(tmp_path):
    import tfs_kin as tk
    from tfs_kin.viz import write_animation_html

    tfs = tk.load_tfs()
    t = np.linspace(0.0, 2.0, 21)
    qs = np.tile(tfs.neutral(), (t.size, 1))
    qs[:, 1] = -1.2 * t  # the platform slides 2.4 m sideways (to its right) over 2 s
    page = write_animation_html(tmp_path / "anim.html", tfs, t, qs, loop=False)
    early = _screenshot_at(page, tmp_path / "early.png", tmp_path, 200)
    late = _screenshot_at(page, tmp_path / "late.png", tmp_path, 1900)
    moved = np.any(np.abs(early - late) > 30.0, axis=2)
    assert moved.mean() > 0.01, f"only {moved.mean():.4%} of the pixels changed while the animation played"


def _screenshot_at(html, png, tmp_path, budget_ms: int) -> np.ndarray:
    from PIL import Image

    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
        f"--screenshot={png}",
        "--window-size=800,600",
        f"--virtual-time-budget={budget_ms}",
        html.resolve().as_uri(),
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and png.is_file(), res.stderr[-2000:]
    with Image.open(png) as img:
        return np.asarray(img.convert("RGB"), dtype=float)
