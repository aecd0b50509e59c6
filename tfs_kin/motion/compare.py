"""Synthetic versus real: the statistics of :mod:`.stats` for the generator and for the real recordings.

``comparison(folder)`` computes both sides from scratch (nothing is hard-coded) so the test and the docs table
stay honest; ``folder`` is the real-recordings directory (``../shared/data/motion``). Run as a module to print
the table: ``python -m tfs_kin.motion.compare ../shared/data/motion``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import stats
from .loader import load
from .synthetic import HEIGHTS_IN, synthetic

WALKS = (
    "cmu-mocap-retargeted-snu-gengine/16_15_walk.bvh",
    "cmu-mocap-retargeted-snu-gengine/16_11_walk, veer left.bvh",
    "cmu-mocap-retargeted-snu-gengine/16_13_walk, veer right.bvh",
    "cmu-mocap-retargeted-snu-gengine/16_17_walk, 90-degree left turn.bvh",
    "camargo2021-via-addbiomechanics/levelground_ccw_fast_01_01.trc",
)
TURN = "cmu-mocap-retargeted-snu-gengine/16_17_walk, 90-degree left turn.bvh"
RISES = ("cmu-mocap-original/114_04.bvh",)
SIT_STAND_EPISODES = tuple(f"ui-prmd/{d}/Positions/m05_{e}_positions.txt" for d, e in (
    ("Kinect", "s01_e01"), ("Kinect", "s01_e02"), ("Kinect", "s02_e01"), ("Kinect", "s02_e02"), ("Vicon", "s01_e01"),
))  # fmt: skip
SQUATS = tuple(f"ui-prmd/{d}/Positions/m01_{e}_positions.txt" for d, e in (
    ("Kinect", "s01_e01"), ("Kinect", "s01_e02"), ("Kinect", "s02_e01"), ("Kinect", "s02_e02"), ("Vicon", "s01_e01"),
))  # fmt: skip
STAIRS = "cmu-mocap-stairs/83_29.bvh"
#: walks that start from or stop at a standstill on level ground, with the changes that count (83_29 stops on
#: the stairs, not on the level)
STARTS_STOPS = (
    (STAIRS, ("start",)),
    ("camargo2021-via-addbiomechanics/levelground_ccw_fast_01_01.trc", ("start", "stop")),
)


def comparison(folder, heights=HEIGHTS_IN, seed: int = 0) -> list[dict]:
    """Rows ``{"stat", "unit", "synthetic": {height: value}, "real": [values], "real_from": str}``."""
    folder = Path(folder)
    rows = []

    def row(stat, unit, syn, real, real_from):
        rows.append({"stat": stat, "unit": unit, "synthetic": syn, "real": list(real), "real_from": real_from})

    walks = [stats.walk_stats(load(folder / p)) for p in WALKS]
    gait = {h: stats.walk_stats(synthetic("gait", height_in=h, seed=seed)) for h in heights}
    for key, unit in (
        ("speed_mps", "m/s"),
        ("cadence_spm", "steps/min"),
        ("knee_excursion_deg", "deg"),
        ("pelvis_bob_m", "m"),
        ("knee_speed_ratio", "1"),
        ("knee_relative_accel_mps2", "m/s^2"),
    ):
        row(f"gait {key}", unit, {h: gait[h][key] for h in heights}, [w[key] for w in walks], "5 walks (CMU, Camargo)")
    changes = [c["t_10_90_s"] for p, kinds in STARTS_STOPS for c in stats.speed_changes(load(folder / p))
               if c["kind"] in kinds]
    row(
        "walk start / stop: 10-90 % speed change",
        "s",
        {h: float(np.mean([c["t_10_90_s"] for c in stats.speed_changes(synthetic("gait", height_in=h, seed=seed))]))
         for h in heights},
        changes,
        "CMU 83_29 start, Camargo start and stop",
    )  # fmt: skip
    thigh = [stats.segment_lengths(load(folder / p))["thigh_left"]["median_m"] for p in WALKS]
    row(
        "thigh length",
        "m",
        {
            h: stats.segment_lengths(synthetic("gait", height_in=h, seed=seed))["thigh_left"]["median_m"]
            for h in heights
        },
        thigh,
        "5 walks",
    )
    real_turn = stats.walk_stats(load(folder / TURN))
    turns = {h: stats.walk_stats(synthetic("curvilinear-walk", height_in=h, seed=seed, path="turn")) for h in heights}
    row("90-deg turn angle", "deg", {h: turns[h]["turn_deg"] for h in heights}, [real_turn["turn_deg"]], "CMU 16_17")
    row(
        "90-deg turn peak rate",
        "deg/s",
        {h: turns[h]["turn_rate_max_dps"] for h in heights},
        [real_turn["turn_rate_max_dps"]],
        "CMU 16_17",
    )
    rise_real = [stats.rise_stats(load(folder / p))["rise_m"] for p in RISES]
    rise_real += [stats.rise_stats(load(folder / p))["drop_m"] for p in SIT_STAND_EPISODES]
    chair = {h: stats.rise_stats(synthetic("chair-rise", height_in=h, seed=seed)) for h in heights}
    row("chair rise: pelvis rise", "m", {h: chair[h]["rise_m"] for h in heights}, rise_real, "CMU 114_04, UI-PRMD m05")
    v_real = [stats.rise_stats(load(folder / p))["peak_vertical_speed_mps"] for p in RISES + SIT_STAND_EPISODES]
    row(
        "chair rise: peak pelvis vertical speed",
        "m/s",
        {h: chair[h]["peak_vertical_speed_mps"] for h in heights},
        v_real,
        "CMU 114_04, UI-PRMD m05",
    )
    squat = {h: synthetic("deep-knee-bend", height_in=h, seed=seed) for h in heights}
    sq_real = [load(folder / p) for p in SQUATS]
    row(
        "deep knee bend: pelvis drop",
        "m",
        {h: stats.rise_stats(squat[h])["drop_m"] for h in heights},
        [stats.rise_stats(r)["drop_m"] for r in sq_real],
        "UI-PRMD m01 (Kinect, Vicon)",
    )
    row(
        "deep knee bend: max knee flexion",
        "deg",
        {h: float(stats.knee_flexion_deg(squat[h], "left").max()) for h in heights},
        [float(stats.knee_flexion_deg(sq_real[-1], "left").max())],
        "UI-PRMD m01 Vicon",
    )
    stairs = load(folder / STAIRS)
    up = {h: synthetic("step-up", height_in=h, seed=seed) for h in heights}
    row(
        "step up: pelvis rise",
        "m",
        {h: stats.rise_stats(up[h])["rise_m"] for h in heights},
        [stats.rise_stats(stairs)["rise_m"]],
        "CMU 83_29 (3 x 0.12 m rises; seed: 2 x 0.21 m)",
    )
    row(
        "step up: peak knee speed",
        "m/s",
        {h: stats.peak_speed_mps(up[h], "knee_left", 6.0) for h in heights},
        [stats.peak_speed_mps(stairs.slice_time(4.0, 7.0), "knee_left", 6.0)],
        "CMU 83_29 (climb)",
    )
    return rows


def markdown(rows, heights=HEIGHTS_IN) -> str:
    """The rows as a Markdown table."""
    head = (
        "| statistic | unit | "
        + " | ".join(f"synthetic {h:g} in" for h in heights)
        + " | real (min - max) | n | real from |"
    )
    lines = [head, "|" + "---|" * (len(heights) + 5)]
    for r in rows:
        syn = " | ".join(f"{r['synthetic'][h]:.3g}" for h in heights)
        lo, hi = min(r["real"]), max(r["real"])
        real = f"{lo:.3g}" if np.isclose(lo, hi) else f"{lo:.3g} - {hi:.3g}"
        lines.append(f"| {r['stat']} | {r['unit']} | {syn} | {real} | {len(r['real'])} | {r['real_from']} |")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(markdown(comparison(sys.argv[1] if len(sys.argv) > 1 else "../shared/data/motion")))
