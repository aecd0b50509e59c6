"""``tfs-kin envelope``: the follow envelope over walking speed x turn radius (and S-curves), 2 and 4 MIWDs.

See :mod:`tfs_kin.studies.envelope` and docs/envelope.md.
"""

from __future__ import annotations

import argparse
import math

from ..errors import InputError


def _number(text: str) -> float:
    """A float, or ``inf`` / ``straight`` for the straight walk (argparse type)."""
    if text.strip().lower() in ("inf", "straight"):
        return math.inf
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _s_curve(text: str) -> tuple[float, float]:
    """``PERIOD:RADIUS`` in metres (argparse type)."""
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"S-curve {text!r}: expected PERIOD:RADIUS in m, e.g. 6:2")
    try:
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"S-curve {text!r}: expected PERIOD:RADIUS in m, e.g. 6:2") from None


def register(subparsers) -> None:
    from ..studies import envelope as E

    p = subparsers.add_parser(
        "envelope", help="which walking speeds and turn radii the TFS can follow (synthetic walks, 2/4 MIWDs)",
        description="Grid of synthetic curvilinear walks (speed x arc radius, plus S-curves), one follow run "
                    "each through the sweep machinery; writes OUT/cases/*.json, OUT/summary.json and "
                    "OUT/envelope_<variant>.png, prints a table.")
    p.add_argument("--speeds", nargs="+", type=_number, default=list(E.DEFAULT_SPEEDS_MPS), metavar="M_S",
                   help=f"walking speeds, m/s (default {' '.join(map(str, E.DEFAULT_SPEEDS_MPS))})")
    p.add_argument("--radii", nargs="*", type=_number, default=list(E.DEFAULT_RADII_M), metavar="M",
                   help="arc radii, m; 'inf' or 'straight' = straight walk (default inf 4 2 1)")
    p.add_argument("--s-curves", nargs="*", type=_s_curve, default=list(E.DEFAULT_S_CURVES),
                   metavar="P:R", help="S-curves PERIOD:RADIUS, m (smallest radius R; default 6:2 4:1.5); "
                                       "give the option with no value for none")
    p.add_argument("--variants", nargs="+", default=["2miwd", "4miwd"], metavar="VARIANT",
                   help="2miwd and/or 4miwd (default both)")
    p.add_argument("--duration", type=float, default=E.DEFAULT_DURATION_S, metavar="S",
                   help=f"length of each walk, s (default {E.DEFAULT_DURATION_S:g})")
    p.add_argument("--direction", default="left", help="turn direction: left (default) or right")
    p.add_argument("--params", default="walk-calibrated", help="identified | walk-calibrated (default)")
    p.add_argument("--controller", default="preview", help="follow controller (default preview)")
    p.add_argument("--joint", default="knee", help="joint of interest (default knee)")
    p.add_argument("--side", default="left", help="left (default) | right")
    p.add_argument("--joint-max-mm", type=float, default=E.JOINT_MAX_MM, metavar="MM",
                   help=f"pass threshold of the joint error max (default {E.JOINT_MAX_MM:g})")
    p.add_argument("--subject-max-mm", type=float, default=E.SUBJECT_MAX_MM, metavar="MM",
                   help=f"pass threshold of the subject error max (default {E.SUBJECT_MAX_MM:g})")
    p.add_argument("--backend", choices=("loky", "dask", "ray"), default="loky")
    p.add_argument("--address", metavar="ADDR", help="dask scheduler / ray cluster address (default: local)")
    p.add_argument("--out", default="results/envelope", metavar="DIR")
    p.add_argument("--jobs", type=int, default=-1, help="parallel jobs (joblib n_jobs, default all cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..studies import envelope as E

    if args.jobs == 0:
        raise InputError("--jobs: expected a non-zero integer (-1 = all cores)")
    cases = E.grid(args.speeds, args.radii, args.s_curves, variants=args.variants, duration_s=args.duration,
                   params=args.params, controller=args.controller, joint=args.joint, side=args.side,
                   direction=args.direction)
    s = E.run_envelope(cases, args.out, joint_max_mm=args.joint_max_mm, subject_max_mm=args.subject_max_mm,
                       backend=args.backend, address=args.address, n_jobs=args.jobs,
                       progress=not args.no_progress)
    sw = s["sweep"]
    print(f"envelope: {sw['n_cases']} cases ({sw['ran']} run, {sw['skipped']} already done) -> "
          f"{args.out}/summary.json")
    print(E.format_envelope(s))
    for p in s.get("plots", []):
        print(f"plot: {args.out}/{p}")
    return 1 if any(r.get("verdict") == "error" for r in s["cases"]) else 0
