"""Wheel-kinematics benchmarks (not part of pytest): run with ``.venv/bin/python benchmarks/bench_wheels.py``.

Prints medians and ratios against peers measured in the same run:

* batch inverse (one (N, 3) call) vs a Python loop of single inverses  -- goal >= 5e6 wheel solutions/s
* single inverse (tuple twist) vs the same call with a numpy (3,) array -- goal <= 10 us median
* one SteeringLimiter tick (1 kHz, smooth tracking and random commands) vs the exact single inverse -- goal
  <= 30 us median (also mean and p99: the viability look-ahead makes some ticks slower); steer-angle lag behind
  a 1 Hz sinusoidal request
* exp_se2 / discretize vs pinocchio's exp6 on the equivalent SE(3) motion
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
import pinocchio as pin

from tfs_kin.params import GEOMETRY
from tfs_kin.wheels import IcrSolver, SteeringLimiter, discretize, exp_se2, viability


def median_us(fn, args_list, repeat=1):
    out = []
    for a in args_list:
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn(a)
        out.append((time.perf_counter() - t0) / repeat * 1e6)
    return statistics.median(out)


REPEATS = 3


def steer_lag(sol, amp_vy, amp_wz, seconds=8.0, dt=0.001):
    """Max / median over t >= 3 s of the largest steer-angle error (deg, modulo 180: a flipped wheel is on its
    heading) of the limited commands behind the exact headings of the request (0.5, a sin 2 pi t, b sin 2 pi t)."""
    lim = SteeringLimiter(sol, dt=dt)
    w = 2.0 * math.pi
    errs = []
    for k in range(int(seconds / dt)):
        req = (0.5, amp_vy * math.sin(w * k * dt), amp_wz * math.sin(w * k * dt))
        st, _ = lim.step(req)
        if k * dt >= 3.0:
            e = (st.angles - sol.inverse(req).angles + 0.5 * math.pi) % math.pi - 0.5 * math.pi
            errs.append(float(np.abs(e).max()))
    return math.degrees(max(errs)), math.degrees(statistics.median(errs))


def main() -> None:
    rng = np.random.default_rng(0)
    print("tfs-kin wheels benchmark (medians; lower is better unless stated)")
    t0 = time.perf_counter()
    viability.warm_up()
    lim = SteeringLimiter(IcrSolver(GEOMETRY.miwd_2_xy_m))
    for k in range(1500):  # compiles (or loads from the numba cache) every kernel of the limiter
        lim.step((0.5, 0.2 * math.sin(k * 1e-3), 0.3))
    print(f"limiter JIT warm-up (compile or cache load, outside all timings): {time.perf_counter() - t0:.2f} s")
    for name, pos in (("2miwd", GEOMETRY.miwd_2_xy_m), ("4miwd", GEOMETRY.miwd_4_xy_m)):
        sol = IcrSolver(pos)
        n = sol.n
        tw = rng.uniform(-1.5, 1.5, (1_000_000, 3))
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            sol.inverse(tw)
            times.append(time.perf_counter() - t0)
        batch_rate = tw.shape[0] * n / statistics.median(times)
        loop = [tuple(r) for r in tw[:20000]]
        t0 = time.perf_counter()
        for r in loop:
            sol.inverse(r)
        loop_rate = len(loop) * n / (time.perf_counter() - t0)
        print(f"[{name}] batch inverse: {batch_rate / 1e6:8.1f} M wheel solutions/s (goal >= 5); "
              f"python loop of single calls {loop_rate / 1e6:.2f} M/s; ratio {batch_rate / loop_rate:.0f}x")
        singles = [tuple(float(v) for v in r) for r in tw[:5000]]
        t_tuple = median_us(sol.inverse, singles, repeat=20)
        arrays = [np.array(r) for r in singles]
        t_array = median_us(sol.inverse, arrays, repeat=20)
        print(f"[{name}] single inverse: {t_tuple:6.2f} us median (goal <= 10); with an ndarray twist "
              f"{t_array:.2f} us; ratio {t_array / t_tuple:.2f}")

        # limiter tick at 1 kHz: smooth tracking (the follow-study use) and random command jumps; the peer is the
        # exact (unlimited) single inverse of the same twists, measured in the same run
        t = np.arange(0.0, 20.0, 0.001)
        smooth = np.stack([0.8 * np.sin(0.5 * t) + 0.2, 0.3 * np.sin(0.9 * t), 0.4 * np.sin(0.3 * t + 1.0)], 1)
        jumps = np.repeat(rng.uniform(-1.5, 1.5, (100, 3)), 200, axis=0)
        for label, cmds in (("smooth tracking", smooth), ("random commands", jumps)):
            ticks = [tuple(float(v) for v in r) for r in cmds]
            med_wall, med_cpu, means, p99s, plan = [], [], [], [], 0
            for _ in range(REPEATS):
                lim = SteeringLimiter(sol, dt=0.001)
                wall, cpu = [], []
                for r in ticks:
                    c0 = time.thread_time()
                    t0 = time.perf_counter()
                    lim.step(r)
                    wall.append(time.perf_counter() - t0)
                    cpu.append(time.thread_time() - c0)
                us, cus = np.array(wall) * 1e6, np.array(cpu) * 1e6
                med_wall.append(np.median(us))
                med_cpu.append(np.median(cus))
                means.append(cus.mean())
                p99s.append(np.percentile(cus, 99))
                plan = lim.plan_ticks
                assert lim.fallback_ticks == 0
            t_peer = median_us(sol.inverse, ticks[:5000], repeat=5)
            mw = statistics.median(med_wall)
            print(f"[{name}] limiter tick, {label}: {mw:6.2f} us median wall (goal <= 30), "
                  f"{statistics.median(med_cpu):.2f} us median CPU, mean {statistics.median(means):.1f} us, "
                  f"p99 {statistics.median(p99s):.1f} us (CPU; medians of {REPEATS} runs); "
                  f"exact inverse {t_peer:.2f} us, ratio {mw / t_peer:.1f}; continuation ticks {plan}/{len(ticks)}")
        for amp in ((0.1, 0.2), (0.3, 0.3)):
            worst, med = steer_lag(sol, *amp)
            print(f"[{name}] 1 Hz sinusoid (0.5, {amp[0]} sin, {amp[1]} sin): steer angle behind the exact headings "
                  f"max {worst:.1f} deg, median {med:.1f} deg")

    # SE(2) closed form vs pinocchio exp6 on the embedded SE(3) motion
    vs = [tuple(float(v) for v in r) for r in rng.uniform(-1, 1, (5000, 3))]
    t_mine = median_us(lambda v: exp_se2(*v), vs, repeat=20)
    motions = [pin.Motion(np.array([v[0], v[1], 0.0]), np.array([0.0, 0.0, v[2]])) for v in vs]
    t_pin = median_us(pin.exp6, motions, repeat=20)
    t_disc = median_us(lambda v: discretize(v, 0.001), vs, repeat=5)
    print(f"exp_se2: {t_mine:.3f} us median; pinocchio exp6 (SE3) {t_pin:.3f} us; ratio {t_pin / t_mine:.2f}; "
          f"discretize (with input checks) {t_disc:.2f} us")


if __name__ == "__main__":
    main()
