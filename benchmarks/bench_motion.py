"""Benchmark of tfs_kin.motion: loading + preprocessing a 15 s, 200 Hz, 28-marker TRC (goal <= 100 ms), and the
other readers, the generator and the sensors.

Peers measured in the same run: ``numpy.loadtxt`` of the same numeric table alone (the floor any TRC reader
pays) and ``numpy.genfromtxt`` (the usual hand-rolled reader). Prints medians (wall and CPU) and ratios.

    .venv/bin/python benchmarks/bench_motion.py [--repeat 15]
"""

from __future__ import annotations

import argparse
import io
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import tfs_kin as tk
from tfs_kin.motion import samples, sensors

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "motion"


def _median(fn, repeat):
    wall, cpu = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu)


def _trc_28_markers(folder: Path) -> Path:
    """A synthetic 15 s, 200 Hz TRC with 28 markers (the 12 joint markers + 16 segment markers)."""
    rec = tk.motion.synthetic("curvilinear-walk", seed=0, rate_hz=200.0, duration_s=15.0)
    markers = samples._markers_from_joints(rec)
    j = rec.joints
    for side, s in (("left", "L"), ("right", "R")):
        for k, (a, b) in enumerate((("hip", "knee"), ("knee", "ankle"))):
            for w, tag in ((0.33, "A"), (0.5, "B"), (0.66, "C"), (0.8, "D")):
                markers[f"{s}_Seg{k}{tag}"] = (1 - w) * j[f"{a}_{side}"] + w * j[f"{b}_{side}"] + [0.0, 0.0, 0.01]
    rename = {
        "LASI": "L_ASIS", "RASI": "R_ASIS", "LPSI": "L_PSIS", "RPSI": "R_PSIS", "LKNE": "L_Knee_Lat",
        "RKNE": "R_Knee_Lat", "LANK": "L_Ankle_Lat", "RANK": "R_Ankle_Lat",
    }  # fmt: skip
    markers = {rename.get(k, k): v for k, v in markers.items()}
    assert len(markers) == 28, len(markers)
    return samples.write_trc(rec, folder / "walk_15s_200hz_28m.trc", markers=markers)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        trc = _trc_28_markers(Path(tmp))
        files = [("synthetic TRC 15 s / 200 Hz / 28 markers", trc)]
        real = SHARED / "camargo2021-via-addbiomechanics" / "levelground_ccw_fast_01_01.trc"
        if real.is_file():
            files.append(("Camargo TRC 15.3 s / 200 Hz / 28 markers (real)", real))
        for label, path in files:
            text = path.read_text()
            body = "\n".join(text.splitlines()[6:]).replace("\t\t", "\tnan\t")
            w_full, c_full = _median(lambda p=path: tk.motion.preprocess(tk.motion.load(p)), args.repeat)
            w_load, c_load = _median(lambda p=path: tk.motion.load(p), args.repeat)
            w_np, c_np = _median(lambda b=body: np.loadtxt(io.StringIO(b), delimiter="\t"), args.repeat)
            w_gen, c_gen = _median(
                lambda b=body: np.genfromtxt(io.StringIO(b), delimiter="\t"), max(3, args.repeat // 3)
            )
            rows.append((f"{label}: load + preprocess", w_full, c_full, "goal <= 0.100 s"))
            rows.append((f"{label}: load only", w_load, c_load, f"x{w_load / w_np:.2f} of numpy.loadtxt"))
            rows.append(("  peer numpy.loadtxt (table only)", w_np, c_np, ""))
            rows.append(("  peer numpy.genfromtxt (table only)", w_gen, c_gen, f"load is x{w_gen / w_load:.2f} faster"))
        bvh = SHARED / "cmu-mocap-stairs" / "83_29.bvh"
        if bvh.is_file():
            w, c = _median(lambda: tk.motion.load(bvh), args.repeat)
            rows.append(("CMU BVH 947 frames / 31 joints: load (FK)", w, c, ""))
        w, c = _median(lambda: tk.motion.synthetic("curvilinear-walk", duration_s=15.0), args.repeat)
        rows.append(("synthetic curvilinear walk 15 s @ 120 Hz", w, c, ""))
        rec = tk.motion.synthetic("gait", duration_s=15.0)
        xy, yaw = sensors.torso_pose(rec)
        pose = np.column_stack([xy[:, 0] + 0.45 + 0.55 + 0.1, xy[:, 1], yaw])
        for method in ("line", "ellipse"):
            w, c = _median(lambda m=method: sensors.laser_scan(rec.time, xy, yaw, pose, method=m), args.repeat)
            rows.append((f"laser scans 15 s @ 50 Hz ({method} fit)", w, c, f"x{15.0 / w:.0f} real time"))
        knee = rec["knee_left"]
        beam = np.column_stack([knee[:, 0] - pose[:, 0], knee[:, 2]])
        w, c = _median(lambda: sensors.camera_stream(rec.time, knee, pose, beam), args.repeat)
        rows.append(("camera 15 s @ 60 Hz (batch)", w, c, f"x{15.0 / w:.0f} real time"))
    width = max(len(r[0]) for r in rows)
    print(f"{'case':<{width}}  {'median wall s':>13}  {'median CPU s':>12}  note")
    for name, w, c, note in rows:
        print(f"{name:<{width}}  {w:13.4f}  {c:12.4f}  {note}")


if __name__ == "__main__":
    main()
