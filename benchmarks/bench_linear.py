"""Benchmark: the closed-loop simulator of tfs_kin.control vs python-control's ``input_output_response``.

Same saturated five-channel loop (platform, rx, lx, rz, lz; coupled plant of ``coupled_state_space``
discretised with a zero-order hold at 1 kHz; the seed's PD gains with a filtered derivative; +-10 V (shifted
for the verticals) saturation; every sensor sampled each tick) driven by the synthetic gait reference.
Prints the median wall time of each, the ratio, and the largest position difference at the 1 kHz samples.

    .venv/bin/python benchmarks/bench_linear.py [--repeat-peer 3] [--repeat 20]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from tfs_kin.control import ClosedLoop
from tfs_kin.control.peer import python_control_loop, python_control_response
from tfs_kin.dynamics import CHANNELS
from tfs_kin.studies.linear import motion_inputs

DT = 1e-3


def reference() -> np.ndarray:
    mo = motion_inputs("gait", dt=DT)
    xt, xk, zk = mo["torso_x"], mo["knee_x"], mo["knee_z"]
    x0 = xt[0]
    r = np.stack([xt - x0, xk - x0, xk - x0, zk, zk], axis=1)
    return r - r[0]  # start at rest on target (zero initial state in both simulators)


def ours(loop: ClosedLoop, r: np.ndarray) -> np.ndarray:
    return loop.simulate(r, x0=np.zeros(5)).y


def peer_system(loop: ClosedLoop):
    """The same loop as a python-control discrete-time interconnection (plant, PD, saturation)."""
    return python_control_loop(loop)


def peer(sys, r: np.ndarray) -> np.ndarray:
    return python_control_response(sys, r, DT)


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--repeat-peer", type=int, default=3)
    args = ap.parse_args()
    r = reference()
    loop = ClosedLoop(CHANNELS, "identified", "coupled")
    y_ours = ours(loop, r)  # warm-up (numba compile or cache load)
    sys = peer_system(loop)
    y_peer = peer(sys, r)
    diff = float(np.max(np.abs(y_ours - y_peer)))
    sat_share = float(np.mean(np.any(np.abs(loop.simulate(r, x0=np.zeros(5)).u) >= 9.999, axis=1)))
    # interleaved, so that a changing machine load affects both alike
    ours_times, peer_times = [], []
    for _ in range(args.repeat_peer):
        peer_times.append(median_time(lambda: peer(sys, r), 1))
        ours_times.append(median_time(lambda: ours(loop, r), max(1, args.repeat // args.repeat_peer)))
    t_ours, t_peer = statistics.median(ours_times), statistics.median(peer_times)
    n = r.shape[0]
    print(f"saturated five-channel loop, {n} ticks at 1 kHz ({n * DT:.1f} s simulated), "
          f"{100 * sat_share:.0f}% of ticks with a saturated channel")  # fmt: skip
    print(f"tfs_kin ClosedLoop.simulate (jit={loop.simulate(r).info['jit']}): median {t_ours * 1e3:9.2f} ms "
          f"({t_ours / n * 1e6:.2f} us/tick, {n * DT / t_ours:.0f}x real time)")  # fmt: skip
    print(f"python-control input_output_response:      median {t_peer * 1e3:9.2f} ms ({t_peer / n * 1e6:.1f} us/tick)")
    print(f"ratio (peer / ours): {t_peer / t_ours:.0f}x   (goal >= 100x)")
    print(f"max |y_ours - y_peer| at the 1 kHz samples: {diff:.3e} m   (goal <= 1e-6 m)")


if __name__ == "__main__":
    main()
