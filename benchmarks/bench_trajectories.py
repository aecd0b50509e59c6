"""Benchmark: OnlineSmoother per-update cost against bare Ruckig (same inputs, same run).

A 4-DOF TFS-axes smoother at 1 kHz follows a 60 Hz target stream: a knee-like sine plus 1 cm noise, in two
scenarios -- "nominal" (horizontal amplitude 0.30 m, inside the +-0.38 m soft limits) and "at the limits"
(amplitude 0.40 m: the targets are clamped and the axes keep running into the soft limits, the worst case for
the position-limit checks). The peer does exactly what a hand-written Ruckig loop does each tick: assign the
target, ``update()``, ``pass_to_input()``, read p/v/a. Prints median CPU microseconds per update
(``time.process_time``: the machine is shared, wall time would count other processes) over repeated runs
and the ratio (goal: <= 1.5). Also times ``plan()`` against a bare ``Ruckig.calculate()``.

Run: .venv/bin/python benchmarks/bench_trajectories.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import ruckig

from tfs_kin import params
from tfs_kin.trajectories import OnlineSmoother, plan

DOFS = 4
DT = 1.0 / params.RATES.control_hz
TICKS = 20_000
REPEATS = 15
L = params.LIMITS
VMAX = [L.horizontal_speed_mps, L.horizontal_speed_mps, L.vertical_speed_mps, L.vertical_speed_mps]
AMAX = [L.horizontal_accel_mps2, L.horizontal_accel_mps2, L.vertical_accel_mps2, L.vertical_accel_mps2]
JMAX = [L.jerk_mps3] * DOFS
LO = [-0.38, -0.38, 0.07, 0.07]
HI = [0.38, 0.38, 1.33, 1.33]


def target_stream(amplitude_m: float, seed: int = 0) -> list[list[float]]:
    """One target list per 1 kHz tick, changing at 60 Hz."""
    rng = np.random.default_rng(seed)
    n60 = int(TICKS * DT * 60.0) + 1
    t = np.arange(n60) / 60.0
    base = np.c_[
        amplitude_m * np.sin(2.1 * t),
        amplitude_m * np.sin(2.1 * t),
        0.5 + 0.3 * np.sin(3 * t),
        0.5 + 0.3 * np.sin(3 * t),
    ]
    held = (base + rng.normal(0.0, 0.01, base.shape)).tolist()
    return [held[int(k * DT * 60.0)] for k in range(TICKS)]


def bare(targets) -> float:
    otg, inp, out = ruckig.Ruckig(DOFS, DT), ruckig.InputParameter(DOFS), ruckig.OutputParameter(DOFS)
    inp.current_position = [0.0, 0.0, 0.5, 0.5]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = VMAX, AMAX, JMAX
    t0 = time.process_time()
    for target in targets:
        inp.target_position = target
        otg.update(inp, out)
        out.pass_to_input(inp)
        p, v, a = out.new_position, out.new_velocity, out.new_acceleration  # noqa: F841
    return (time.process_time() - t0) / len(targets)


def wrapped(targets, bounded: bool) -> float:
    limits = dict(min_position=LO, max_position=HI) if bounded else {}
    sm = OnlineSmoother(DOFS, DT, VMAX, AMAX, JMAX, **limits, initial_position=[0.0, 0.0, 0.5, 0.5])
    update = sm.update
    t0 = time.process_time()
    for target in targets:
        p, v, a = update(target)  # noqa: F841
    return (time.process_time() - t0) / len(targets)


def plan_costs(n: int = 2000) -> tuple[float, float]:
    rng = np.random.default_rng(1)
    starts, goals = rng.uniform(-0.3, 0.3, (n, DOFS)), rng.uniform(-0.3, 0.3, (n, DOFS))
    otg, traj = ruckig.Ruckig(DOFS), ruckig.Trajectory(DOFS)
    inp = ruckig.InputParameter(DOFS)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = VMAX, AMAX, JMAX
    t0 = time.process_time()
    for s, g in zip(starts, goals, strict=True):
        inp.current_position, inp.target_position = s.tolist(), g.tolist()
        otg.calculate(inp, traj)
    t_bare = (time.process_time() - t0) / n
    lo, hi = np.array(LO) - 1.0, np.array(HI) + 1.0
    t0 = time.process_time()
    for s, g in zip(starts, goals, strict=True):
        plan(s, g, VMAX, AMAX, JMAX, lo, hi)
    return t_bare, (time.process_time() - t0) / n


def main() -> None:
    print(f"{DOFS} DOFs, {TICKS} ticks at {1 / DT:.0f} Hz, 60 Hz targets, {REPEATS} repeats (median CPU time)")
    for scenario, amplitude in (("nominal", 0.30), ("at the limits", 0.40)):
        targets = target_stream(amplitude)
        rows = {"bare Ruckig update": [], "OnlineSmoother (no position limits)": [], "OnlineSmoother (limits)": []}
        for _ in range(REPEATS):
            rows["bare Ruckig update"].append(bare(targets))
            rows["OnlineSmoother (no position limits)"].append(wrapped(targets, bounded=False))
            rows["OnlineSmoother (limits)"].append(wrapped(targets, bounded=True))
        ref = statistics.median(rows["bare Ruckig update"])
        print(f"{scenario} (horizontal amplitude {amplitude:.2f} m, soft limits +-0.38 m)")
        for name, values in rows.items():
            med = statistics.median(values)
            print(f"  {name:38s} {med * 1e6:7.3f} us/update   ratio {med / ref:5.2f}")
    t_bare, t_plan = plan_costs()
    print("offline moves")
    print(f"  {'bare Ruckig calculate':38s} {t_bare * 1e6:7.2f} us/move")
    print(f"  {'plan() (position limits checked)':38s} {t_plan * 1e6:7.2f} us/move   ratio {t_plan / t_bare:5.2f}")


if __name__ == "__main__":
    main()
