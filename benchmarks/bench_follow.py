"""Benchmark of the follow loop (issue 9): wall time per simulated second, and its parts.

Run: ``.venv/bin/python benchmarks/bench_follow.py [--repeat N]``. Prints medians over N runs of

* the closed loop of the default controller (``preview``) on the whole synthetic gait (8 s at 1 kHz), as
  ``loop_realtime_factor`` (simulated s / wall s of the loop; the issue's goal is >= 20) and the wall time per
  tick, with the ratio to the peer below (python-control's per-sample cost on the linear platform model);
* the whole closed loop (``run_follow`` without the bound) on 4 s of the synthetic curvilinear walk, per
  controller, as the loop realtime factor and the whole run's realtime factor (incl. the preview LP);
* the plant alone (``PlanarPlant.step_unchecked``, 1 kHz) and the peer it is measured against: the same
  straight-line channels as a linear state-space model stepped with ``python-control``'s
  ``input_output_response`` (the SPEC section 12 reference for linear simulations) -- ratio = plant / peer;
* the plan's two LPs and the feasibility bound's eight (joint x, joint z, subject, heading, the speed-limited
  joint x and subject, the two Pareto points at the goals) on the whole synthetic gait, with HiGHS (dual
  simplex) and PIQP (interior point, the default), and the ratio between them;
* the whole run of ``tfs-kin follow --activity gait`` with and without the bound (``timing.realtime_factor``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np


def _median(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()

    import control

    import tfs_kin as tk
    from tfs_kin.plant import PlanarPlant
    from tfs_kin.studies.follow import FollowConfig, run_follow
    from tfs_kin.studies.follow_bound import feasibility_bound
    from tfs_kin.studies.follow_control import StationGeometry
    from tfs_kin.studies.follow_motion import subject_motion
    from tfs_kin.studies.follow_preview import preview_plan

    gait = tk.motion.synthetic("gait")
    run_follow(FollowConfig(duration_s=0.5, bound=False), recording=gait)  # compile / load the numba cache
    loops = []
    for _ in range(args.repeat):
        r = run_follow(FollowConfig(activity="gait", bound=False), recording=gait)
        loops.append((r.result.inputs["loop_wall_s"], r.result.metrics["loop_realtime_factor"]))
    gait_wall, gait_rtf = statistics.median(w for w, _ in loops), statistics.median(f for _, f in loops)
    gait_ticks = r.series["t"].size
    print(f"default controller (preview) on the synthetic gait, {gait_ticks} ticks, median of {args.repeat}: loop wall "
          f"{gait_wall:6.3f} s, {gait_wall * 1e6 / gait_ticks:6.1f} us/tick, loop_realtime_factor {gait_rtf:6.1f} "
          f"(goal >= 20)")

    rec = tk.motion.synthetic("curvilinear-walk")
    print(f"follow loop, {args.seconds:g} s of synthetic curvilinear walk at 1 kHz, median of {args.repeat}:")
    for ctrl, steering in (("preview", "icr"), ("wholebody", "limiter"), ("wholebody", "icr"), ("station", "limiter"),
                           ("station", "icr"), ("pd", "icr")):
        cfg = FollowConfig(controller=ctrl, steering=steering, duration_s=args.seconds, bound=False)
        walls, rtfs = [], []
        for _ in range(args.repeat):
            r = run_follow(cfg, recording=rec)
            walls.append(r.result.wall_s)
            rtfs.append(r.result.metrics["loop_realtime_factor"])
        w = statistics.median(walls)
        rtf = statistics.median(rtfs)
        print(f"  {ctrl:<9} {steering:<7}  loop_realtime_factor {rtf:6.1f}   whole run wall {w:6.2f} s"
              f"  (realtime factor {args.seconds / w:6.2f})")

    robot = tk.load_tfs("2miwd")
    plant = PlanarPlant(robot, params="walk-calibrated")
    n = 2000
    ud, ua, cmd = np.full(plant.n, 2.0), np.array([0.5, 0.5, 0.0, 0.0]), np.zeros(plant.n)

    def run_plant():
        plant.reset()
        for _ in range(n):
            plant.step_unchecked(ud, ua, cmd)

    A, B = plant.straight_line_model()
    sys = control.ss(A, B, np.eye(6), np.zeros((6, 3)))
    tt = np.arange(n) * 1e-3
    U = np.tile(np.array([2.0, 0.5, 0.5])[:, None], (1, n))

    def run_peer():
        control.input_output_response(sys, tt, U)

    tp = _median(run_plant, args.repeat)
    tpeer = _median(run_peer, args.repeat)
    print(f"plant, {n} ticks: {tp * 1e6 / n:7.1f} us/tick; python-control input_output_response (linear, "
          f"same channels): {tpeer * 1e6 / n:7.1f} us/sample; ratio plant/peer {tp / tpeer:5.2f}")
    print(f"whole follow loop per tick / python-control per sample: {gait_wall / gait_ticks / (tpeer / n):5.2f}")

    geo = StationGeometry(robot)
    # the LPs of the plan and of the bound on the whole synthetic gait (8 s), per solver, and the whole run
    gmot = subject_motion(gait)
    print(f"LPs on the whole synthetic gait ({gmot.duration_s:g} s), median of {args.repeat}:")
    times = {}
    for solver in ("highs", "piqp"):
        tp = _median(lambda s=solver: preview_plan(gmot, plant, geo, margin_m=0.011, solver=s), args.repeat)
        tb = _median(lambda s=solver: feasibility_bound(gmot, plant, geo, solver=s), args.repeat)
        times[solver] = (tp, tb)
        print(f"  {solver:<6} preview plan (2 LPs) {tp:6.3f} s   feasibility bound (<= 8 LPs) {tb:6.3f} s")
    (hp, hb), (pp, pb) = times["highs"], times["piqp"]
    print(f"  speed-up piqp vs highs (same run): plan {hp / pp:5.1f}x, bound {hb / pb:5.1f}x")
    for bound in (False, True):
        walls, rtfs, lrtfs = [], [], []
        for _ in range(args.repeat):
            r = run_follow(FollowConfig(activity="gait", bound=bound))
            walls.append(r.result.wall_s)
            rtfs.append(r.result.realtime_factor)
            lrtfs.append(r.result.metrics["loop_realtime_factor"])
        print(f"  tfs-kin follow --activity gait{'' if bound else ' --no-bound'}: whole run wall "
              f"{statistics.median(walls):6.3f} s, timing.realtime_factor {statistics.median(rtfs):5.1f} "
              f"(loop {statistics.median(lrtfs):5.1f}; goal >= 20)")


if __name__ == "__main__":
    main()
