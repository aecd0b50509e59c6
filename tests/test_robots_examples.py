"""The example scripts in examples/ run and do what they say."""

from __future__ import annotations

import subprocess
import sys


def test_pa10_dh_example(repo_root):
    res = subprocess.run(
        [sys.executable, str(repo_root / "examples" / "pa10_dh_check.py")], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    worst = float(res.stdout.rsplit(":", 1)[1])
    assert worst < 1e-9


def test_tfs_animation_example(repo_root, tmp_path):
    out = tmp_path / "arc.html"
    res = subprocess.run(
        [sys.executable, str(repo_root / "examples" / "tfs_frames_animation.py"), str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert "beam_center" in res.stdout and out.is_file()
    assert "MeshCat.Viewer" in out.read_text(encoding="utf-8")
