"""``tfs-kin pitch``: PA-10 shoulder tracking of a baseball pitch (issue 8; :mod:`tfs_kin.studies.pitch`)."""

from __future__ import annotations

import sys


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "pitch",
        help="PA-10 tracking of the shoulder in a baseball pitch (man model or Driveline data)",
        description="Track a source/detector bracket around the throwing shoulder with a PA-10 (0-2 rails): "
        "tracked fraction (5 mm / 2 deg), reasons for untracked samples, phases, slow-down factor.",
    )
    p.add_argument("--data", metavar="FILE", help="Driveline joint-centre CSV (default: the seed's man model)")
    p.add_argument("--trial", default="0", help="pitch index or name in FILE, or 'all' (default 0)")
    p.add_argument("--rails", type=int, choices=(0, 1, 2), default=0, help="prismatic rails under the arm")
    p.add_argument("--optimize-base", action="store_true", help="optimise base position, height and yaw")
    p.add_argument("--no-compare", action="store_true", help="with rails, do not also run without rails")
    p.add_argument("--no-realtime", action="store_true", help="skip the real-speed pass (speed reasons)")
    p.add_argument("--seed", type=int, default=0, help="seed of the placement search and initial pose")
    p.add_argument("--html", metavar="PATH", help="write a MeshCat static HTML animation")
    p.add_argument("--plot", metavar="PATH", help="write a matplotlib PNG of errors and joints")
    p.add_argument("--json", metavar="PATH", help="write the tfs-kin/1 JSON result")
    p.add_argument("--inject", action="append", default=[], metavar="FAULT@SECONDS",
                   help="inject a safety fault (estop, remote-estop, bumper, sonar, watchdog, misalign, beam-leak)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..report import format_table
    from ..studies.pitch import run_pitch

    def log(msg: str) -> None:
        print(f"[pitch] {msg}", file=sys.stderr, flush=True)

    from ..safety.faults import parse_inject

    inject = [parse_inject(s) for s in args.inject]  # malformed strings fail before the study runs
    res = run_pitch(
        args.data,
        rails=args.rails,
        optimize_base=args.optimize_base,
        trial=args.trial,
        html=args.html,
        json_path=args.json,
        plot=args.plot,
        seed=args.seed,
        compare=not args.no_compare,
        realtime=not args.no_realtime,
        progress=log,
        inject=inject,
    )
    m = dict(res.metrics)
    m.pop("phases", None)
    print(format_table(m, title=f"tfs-kin pitch ({', '.join(res.inputs['pitches'])}, rails={args.rails})"))
    print()
    compact = {
        name: {k: v for k, v in ph.items() if k != "untracked_reasons"}
        | {"untracked": ", ".join(f"{r} {n}" for r, n in ph["untracked_reasons"].items() if n) or "-"}
        for name, ph in res.metrics["phases"].items()
    }
    print(format_table(compact, title="by phase"))
    return 0
