"""Benchmark of the PA-10 tracker (issue 8): one IK iteration, and a whole pitch against Pink.

Run:  .venv/bin/python benchmarks/bench_pitch.py [--repeats 5]

1. One iteration (error, Jacobian, truncated SVD step with limits, evaluation of the accepted step): median
   over 1000 seeded start/target pairs of (t(solve, 5 iterations) - t(solve, 1 iteration)) / 4, 5-DOF beam
   task on the 2-rail PA-10 (9 joints); also the median of a whole 1-iteration call. Goal <= 25 us.
2. Whole pitch: the Driveline pitch 1031_2 (550 samples), same model, placement, tool frame and task (5-DOF:
   Pink's FrameTask with zero orientation cost about the beam axis), joint position limits, no speed limits.
   Ours: :func:`tfs_kin.ik.sequence.track_sequence`; Pink (``pin-pink``, solver ``daqp``, its
   ConfigurationLimit): per sample, ``solve_ik`` steps of dt = 1 until the pose error is within 1e-6 m and
   1e-6 rad (or 200 steps); ours converges to 2.5e-7 m / 2.5e-7 rad (a harder job). Goal: ours >= 10x faster
   with equal or smaller error.
Medians over ``--repeats`` runs; ratios are Pink / ours measured in this run, on process CPU time (wall time
is printed too: on a shared machine it includes time slices given to other processes).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import tfs_kin as tk
from tfs_kin.ik import IkSettings, PoseTracker, pose_error
from tfs_kin.ik.sequence import track_sequence
from tfs_kin.studies.pitch_eval import StudyArm, base_placement, initial_configuration
from tfs_kin.studies.pitch_targets import load_pitches

CSV = (
    Path(__file__).resolve().parents[2]
    / "shared/data/motion/driveline-openbiomechanics-pitching/pitching_landmarks.csv"
)


def bench_iteration(trk: PoseTracker, n: int = 1000) -> tuple[float, float, float]:
    """(median of one-iteration solves, per-iteration slope, per-call overhead) in us.

    The slope is the median over start/target pairs of (t(5 iterations) - t(1 iteration)) / 4, on pairs whose
    solve takes at least 5 iterations (starts 0.4 rad away, sub-steps of at most 5 cm / 0.15 rad)."""
    rng = np.random.default_rng(0)
    one = trk.with_settings(max_iterations=1, stall_ratio=0.0)
    five = trk.with_settings(max_iterations=5, stall_ratio=0.0)
    lo, hi = trk.lower, trk.upper
    mid = 0.5 * (lo + hi)
    pairs = []
    while len(pairs) < n:
        qt = mid + 0.7 * (rng.random(trk.nv) - 0.5) * (hi - lo)
        q0 = np.clip(qt + rng.normal(0.0, 0.4, trk.nv), lo, hi)
        T = trk.placement(qt)
        if five.solve(q0, T).iterations == 5:
            pairs.append((q0, T))
    t1, t5 = [], []
    for q0, T in pairs:
        a = time.perf_counter_ns()
        one.solve(q0, T)
        b = time.perf_counter_ns()
        five.solve(q0, T)
        c = time.perf_counter_ns()
        t1.append(b - a)
        t5.append(c - b)
    slope = statistics.median([(y - x) / 4.0 for x, y in zip(t1, t5, strict=True)]) * 1e-3
    m1 = statistics.median(t1) * 1e-3
    return m1, slope, m1 - slope


def errors(trk, q, target):
    ep, er = pose_error(trk.placement(q), target, trk.free_axis)
    return float(np.linalg.norm(ep)), float(np.linalg.norm(er))


def run_pink(trk: PoseTracker, targets, q0, goal_pos, goal_rot, max_steps: int = 200):
    import pink
    from pink.limits import ConfigurationLimit
    from pink.tasks import FrameTask

    model = trk.model
    data = model.createData()
    conf = pink.Configuration(model, data, np.array(q0))
    task = FrameTask("ik_tool", position_cost=1.0, orientation_cost=[0.0, 1.0, 1.0])  # free about local x
    limits = [ConfigurationLimit(model)]
    pe = np.empty(len(targets))
    re = np.empty(len(targets))
    steps = 0
    for k, T in enumerate(targets):
        task.set_target(T)
        for _ in range(max_steps):
            p, r = errors(trk, conf.q, T)
            if p <= goal_pos[k] and r <= goal_rot[k]:
                break
            v = pink.solve_ik(conf, [task], 1.0, solver="daqp", limits=limits)
            conf.integrate_inplace(v, 1.0)
            steps += 1
        pe[k], re[k] = errors(trk, conf.q, T)
    return pe, re, steps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    pt = load_pitches(CSV, "0")[0]
    robot = tk.load_pa10(2)
    # the seed's scheme (truncated SVD, r_max sub-steps, limits; no null-space terms), converged 4x tighter than
    # the tolerance Pink is asked for, so that our errors are the smaller ones
    settings = IkSettings(tol_m=2.5e-7, tol_rad=2.5e-7)
    arm = StudyArm(robot, pt.tool, pt.free_axis, settings)
    trk = arm.tracker
    m1, slope, overhead = bench_iteration(trk)
    print(f"one IK iteration (5-DOF, 9 joints): median {slope:.1f} us per iteration   (goal <= 25 us)")
    print(f"  a whole solve(max_iterations=1) call: median {m1:.1f} us (input checks and result: {overhead:.1f} us)")

    T_lab = base_placement(pt.default_base, pt.mount)
    inv = T_lab.inverse()
    targets = [inv * T for T in pt.targets]
    q0 = initial_configuration(arm, targets[0], None)
    ours_t, pink_t, ours_w, pink_w = [], [], [], []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        res = track_sequence(trk, targets, q0, explain=False)
        ours_t.append(time.process_time() - c0)
        ours_w.append(time.perf_counter() - t0)
    goal_p = np.full(len(targets), 1e-6)
    goal_r = np.full(len(targets), 1e-6)
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        pe, re, steps = run_pink(trk, targets, q0, goal_p, goal_r)
        pink_t.append(time.process_time() - c0)
        pink_w.append(time.perf_counter() - t0)
    o, p = statistics.median(ours_t), statistics.median(pink_t)
    ow, pw = statistics.median(ours_w), statistics.median(pink_w)
    print(f"whole pitch {pt.name} ({len(targets)} samples, 9 joints, 5-DOF):")
    print(
        f"  ours: median CPU {o * 1e3:8.1f} ms (wall {ow * 1e3:.1f})  {res.iterations.sum():6d} iterations  "
        f"max error {res.position_error_m.max() * 1e3:.2e} mm / {np.degrees(res.rotation_error_rad.max()):.2e} deg  "
        f"tracked {res.fraction_tracked:.3f}"
    )
    print(
        f"  pink: median CPU {p * 1e3:8.1f} ms (wall {pw * 1e3:.1f})  {steps:6d} steps       "
        f"max error {pe.max() * 1e3:.2e} mm / {np.degrees(re.max()):.2e} deg"
    )
    miss_p = int(np.count_nonzero((pe > goal_p) | (re > goal_r)))
    miss_o = int(np.count_nonzero((res.position_error_m > goal_p) | (res.rotation_error_rad > goal_r)))
    smaller = bool(res.position_error_m.max() <= pe.max() and res.rotation_error_rad.max() <= re.max())
    print(
        f"  samples outside 1e-6 m / 1e-6 rad: ours {miss_o}, pink {miss_p} (of {len(targets)});  "
        f"max errors ours <= pink: {smaller}"
    )
    print(f"  ratio pink / ours: {p / o:.1f}x CPU time, {pw / ow:.1f}x wall   (goal >= 10x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
