"""``tfs-kin follow``: run the closed-loop follow study (issue 9) and report it.

Prints the metric table (with the feasibility bound beside the achieved errors), and optionally writes the
JSON result (schema tfs-kin/1), plots, a MeshCat HTML animation and the executable plan as CSV.
"""

from __future__ import annotations

from pathlib import Path

from ..studies.follow import ACTIVITIES, CONTROLLERS, STEERING_MODES, VARIANTS, FollowConfig


def register(subparsers) -> None:
    p = subparsers.add_parser("follow", help="closed-loop follow study: motion -> sensors -> QP -> wheels -> plant")
    p.add_argument("--activity", choices=ACTIVITIES, default="curvilinear-walk")
    p.add_argument("--data", metavar="FILE", help="motion recording (Kinect v1, UI-PRMD, TRC, BVH, Driveline)")
    p.add_argument("--joint", choices=("knee", "hip", "ankle"), default="knee")
    p.add_argument("--side", choices=("left", "right"), default="left")
    p.add_argument("--variant", choices=VARIANTS, default="2miwd")
    p.add_argument("--controller", choices=CONTROLLERS, default="preview")
    p.add_argument("--params", choices=("identified", "walk-calibrated"), default="walk-calibrated")
    p.add_argument("--steering", choices=STEERING_MODES, default="icr",
                   help="icr: exact ICR inverse on every tick, shaped for the servos (default); icr-period: once per "
                        "controller period; limiter: tfs_kin.wheels.SteeringLimiter")
    p.add_argument("--height", type=float, default=66.0, metavar="IN", help="synthetic subject height (inches)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=None, metavar="S", help="follow only the first S seconds")
    p.add_argument("--no-bound", action="store_true", help="skip the feasibility bound (LP)")
    p.add_argument("--inject", action="append", default=[], metavar="FAULT@SECONDS")
    p.add_argument("--json", metavar="PATH")
    p.add_argument("--html", metavar="PATH", help="MeshCat static HTML animation")
    p.add_argument("--plots", metavar="DIR", help="matplotlib PNGs (errors, efforts, axes, paths)")
    p.add_argument("--plan", metavar="PATH", help="the plan as CSV (units in the header)")
    p.set_defaults(func=run)


def config_from_args(args) -> FollowConfig:
    return FollowConfig(
        activity=args.activity, data=args.data, joint=args.joint, side=args.side, variant=args.variant,
        controller=args.controller, params=args.params, height_in=args.height, seed=args.seed,
        duration_s=args.duration, bound=not args.no_bound, steering=args.steering,
    )


def summary_table(result) -> str:
    """The terminal table: achieved metrics, with the bound beside the errors it bounds."""
    from ..report import format_table

    m = dict(result.metrics)
    bound = {k[len("bound_"):]: m.pop(k) for k in list(m) if k.startswith("bound_")}
    lines = [format_table(m, title=f"follow: {result.inputs.get('recording')} "
                                   f"({result.inputs.get('controller_used')}, {result.inputs.get('variant')}, "
                                   f"{result.inputs.get('params')})")]
    if bound:
        lines.append("")
        lines.append("feasibility bound (best any controller could do on this plant with perfect preview):")
        for k in ("joint_error_max_mm", "joint_error_x_max_mm", "joint_error_z_max_mm", "subject_error_max_mm"):
            if k in bound and k in m:
                lines.append(f"  {k:<24} achieved {m[k]:9.1f}   bound {bound[k]:9.1f}")
        jg, sg = bound.get("joint_goal_mm"), bound.get("subject_goal_mm")
        if jg is not None and sg is not None:
            s_at_j, j_at_s = bound.get("subject_error_at_joint_goal_max_mm"), bound.get(
                "joint_error_x_at_subject_goal_max_mm")
            fmt = lambda v: "unreachable" if v is None else f"{v:.1f}"  # noqa: E731
            lines.append(f"  both at once: least subject error with joint x <= {jg:g} mm: {fmt(s_at_j)}; least "
                         f"joint x error with subject <= {sg:g} mm: {fmt(j_at_s)}; both goals "
                         + ("within the bound (all the force, perfect preview, no feedback margin)"
                            if bound.get("goals_jointly_feasible") else "NOT reachable together by any controller"))
        if bound.get("lateral_excess_mm", 0.0) > 0.0:
            out = bound["lateral_excess_mm"]
            lines.append(f"  the subject cannot stay between the wings: {out:.0f} mm out at best")
    rtf = result.realtime_factor
    lines.append(f"wall {result.wall_s:.2f} s, simulated {result.simulated_s:.2f} s, realtime factor "
                 f"{rtf:.1f}" if rtf else f"wall {result.wall_s:.2f} s")
    return "\n".join(lines)


def run(args) -> int:
    from ..report import write_json
    from ..studies.follow import run_follow
    from ..studies.follow_output import write_animation, write_plan_csv, write_plots

    res = run_follow(config_from_args(args), inject=args.inject)
    print(summary_table(res.result))
    for ev in res.result.events or []:
        print(f"event: {ev}")
    if args.json:
        print(f"json: {write_json(res.result, args.json)}")
    if args.plan:
        print(f"plan: {write_plan_csv(res, args.plan)}")
    if args.plots:
        for p in write_plots(res, args.plots):
            print(f"plot: {p}")
    if args.html:
        print(f"html: {write_animation(res, Path(args.html))}")
    return 0
