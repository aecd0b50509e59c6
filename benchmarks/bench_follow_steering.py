"""Steering in the follow loop: ``steering="icr"`` (the ICR inverse on every tick, shaped for the servos),
``"icr-period"`` (once per controller period) and ``"limiter"`` (tfs_kin.wheels.SteeringLimiter at the 1 kHz
tick), preview controller, on the six motions of docs/follow.md.

Run: ``.venv/bin/python benchmarks/bench_follow_steering.py [--only NAME] [--steering icr,icr-period,limiter]
[--accel limits|inf|RAD_S2] [--heading course|limits] [--lead S] [--impulse]``. Prints, per motion and
steering, the joint / subject max (mm), heading max (deg), alignment max (mm), violations, the plant's largest
steer rate (deg/s) and acceleration (deg/s^2) and the loop realtime factor (median of ``--reps`` runs; the
ratio of each mode to the first of the same run's medians). The motions are read from ``../shared/data/motion``.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from tfs_kin.studies.follow import FollowConfig, run_follow

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "motion"
MOTIONS = {
    "synthetic gait": dict(activity="gait"),
    "CMU 16_15 straight": dict(data=str(SHARED / "cmu-mocap-retargeted-snu-gengine" / "16_15_walk.bvh")),
    "CMU 16_17 90° turn": dict(
        data=str(SHARED / "cmu-mocap-retargeted-snu-gengine" / "16_17_walk, 90-degree left turn.bvh")),
    "Camargo U-turn": dict(data=str(SHARED / "camargo2021-via-addbiomechanics" / "levelground_ccw_fast_01_01.trc")),
    "synthetic step-up": dict(activity="step-up"),
    "synthetic curvilinear walk": dict(activity="curvilinear-walk"),
}
KEYS = ("joint_error_max_mm", "subject_error_max_mm", "heading_error_max_deg", "alignment_dev_max_mm",
        "constraint_violations", "steer_rate_max_dps", "steer_accel_max_dps2")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default=None)
    ap.add_argument("--reps", type=int, default=1)
    ap.add_argument("--lead", type=float, default=None, help="steer_lead_s (default: FollowConfig's)")
    ap.add_argument("--steering", default="icr,icr-period,limiter")
    ap.add_argument("--impulse", action="store_true", help="limiter: keep the kernel's steering-impulse slowing")
    ap.add_argument("--heading", default="limits", help="the preview plan's heading: limits (default) or course")
    ap.add_argument("--accel", default="limits",
                    help="plant steering servo acceleration limit: 'limits' (LIMITS, 20 rad/s^2), 'inf' or rad/s^2")
    a = ap.parse_args()
    accel = None if a.accel == "limits" else float(a.accel)
    print("| motion | steering | joint | subject | heading | alignment | violations | steer rate | steer accel | rtf |")
    for name, kw in MOTIONS.items():
        if a.only and a.only not in name:
            continue
        rtf = {}
        for steering in a.steering.split(","):
            lead = {} if a.lead is None else {"steer_lead_s": a.lead}
            runs = [run_follow(FollowConfig(steering=steering, bound=False, **lead,
                                            steer_impulse_limit=a.impulse,
                                            plant_steer_accel_rps2=accel, preview_heading=a.heading, **kw))
                    for _ in range(a.reps)]
            m = runs[0].result.metrics
            rtf[steering] = statistics.median(r.result.metrics["loop_realtime_factor"] for r in runs)
            vals = [m.get(k) for k in KEYS]
            cells = " | ".join("-" if v is None else (f"{v:.3g}" if isinstance(v, float) else str(v)) for v in vals)
            print(f"| {name} | {steering} | {cells} | {rtf[steering]:.1f} |", flush=True)
        first = next(iter(rtf))
        for other in list(rtf)[1:]:
            print(f"|   rtf ratio {other}/{first}: {rtf[other] / rtf[first]:.2f}", flush=True)


if __name__ == "__main__":
    main()
