"""``tfs-kin linear``: the seed's straight-line experiments (platform, axes, coupling, decoupling, alignment).

    tfs-kin linear --activity gait --scheme inverted [--params walk-calibrated] [--experiment tito]
                   [--horizontal bidirectional] [--json out.json] [--plot out.png]

    tfs-kin linear --identify record.csv --model bidirectional      # t,u,x -> C, b_pos, b_neg, fit %

Prints the section-9 metrics as a table beside the seed's figure for the experiment; ``--json`` writes the
``tfs-kin/1`` schema (inputs name the parameter set, scheme, motion source and loop rates).
"""

from __future__ import annotations

import math

from ..dynamics.channels import HORIZONTAL_MODELS, PARAM_SETS
from ..errors import InputError


def register(subparsers) -> None:
    from ..studies.linear import ACTIVITIES, EXPERIMENTS, SCHEMES

    p = subparsers.add_parser("linear", help="linear-motion dynamics: the seed's coupling/decoupling experiments")
    p.add_argument("--activity", choices=ACTIVITIES, default="gait", help="input motion (default: gait)")
    p.add_argument("--scheme", choices=SCHEMES, default="coupled", help="decoupling scheme (default: coupled)")
    p.add_argument("--params", choices=PARAM_SETS, default="identified", help="platform parameter set")
    p.add_argument("--experiment", choices=EXPERIMENTS, default=None,
                   help="which channels run (default: mimo for gait, vertical for stairs/chair/squat, "
                        "platform for platform-walk, alignment for virtual-step)")  # fmt: skip
    p.add_argument("--horizontal", choices=HORIZONTAL_MODELS, default="simple", help="horizontal plant friction")
    p.add_argument("--alignment", choices=("sensor", "master-slave"), default="sensor", help="axis alignment")
    p.add_argument("--controller", choices=("pd", "legacy-pi"), default="pd",
                   help="seed PD (eqs 19/27/38) or the legacy error-scheduled PI")  # fmt: skip
    p.add_argument("--height-in", type=float, default=66.0, help="subject stature, inches (default 66)")
    p.add_argument("--seed", type=int, default=0, help="seed of the synthetic motion and sensor noise")
    p.add_argument("--noise-mm", type=float, default=0.0, help="std of the sensor noise per sample, mm")
    p.add_argument("--quantization-um", type=float, default=0.0, help="encoder resolution, micrometres")
    p.add_argument("--inject", action="append", default=[], metavar="FAULT@SECONDS",
                   help="inject a safety fault (estop, remote-estop, bumper, sonar, watchdog, misalign, beam-leak)")
    p.add_argument("--json", metavar="PATH", help="write the result (schema tfs-kin/1)")
    p.add_argument("--plot", metavar="PATH.png", help="write error and effort plots (matplotlib PNG)")
    p.add_argument("--identify", metavar="CSV", help="instead of a study: identify a channel from a CSV of "
                   "t,u,x (s, V, m) -- or t,r,x with --closed-loop-kp")  # fmt: skip
    p.add_argument("--model", choices=("simple", "bidirectional", "stribeck"), default="simple",
                   help="model to identify (with --identify)")  # fmt: skip
    p.add_argument("--closed-loop-kp", type=float, default=None, metavar="V_PER_M",
                   help="the CSV is a closed-loop record under u = sat(kp (r - x)) (with --identify)")  # fmt: skip
    p.set_defaults(func=run)


def _identify(args) -> int:
    from ..dynamics.sysid import identify_csv
    from ..report import format_table, write_json

    ident = identify_csv(args.identify, args.model, args.closed_loop_kp)
    table = {f"param.{k}": v for k, v in ident.params_seed_units().items()} | ident.report
    print(format_table(table, f"tfs-kin linear --identify {args.identify} (model {args.model}; C in mm/(s^2 V))"))
    if args.json:
        write_json({"schema": "tfs-kin/1", "study": "identify", "inputs": {"csv": args.identify,
                    "model": args.model, "closed_loop_kp_v_per_m": args.closed_loop_kp},
                    "metrics": table}, args.json)  # fmt: skip
    return 0


def run(args) -> int:
    from ..report import format_table, write_json
    from ..studies import linear

    if args.closed_loop_kp is not None and not (math.isfinite(args.closed_loop_kp) and args.closed_loop_kp > 0):
        raise InputError(f"--closed-loop-kp must be a finite gain > 0 V/m, got {args.closed_loop_kp}")
    if args.identify:
        return _identify(args)
    if not (0 <= args.noise_mm <= 100 and 0 <= args.quantization_um <= 1e5):
        raise InputError("--noise-mm must be within 0..100 mm and --quantization-um within 0..1e5 um")
    opts = dict(
        experiment=args.experiment, horizontal=args.horizontal, height_in=args.height_in, seed=args.seed,
        alignment_kind=args.alignment, controller=args.controller, noise_std_m=args.noise_mm * 1e-3,
        quantization_m=args.quantization_um * 1e-6,
    )  # fmt: skip
    from ..safety.faults import parse_inject

    inject = [parse_inject(s) for s in args.inject]  # malformed strings fail here, before the simulation
    result = linear.run(args.activity, args.scheme, args.params, inject=inject, **opts)
    inp = result.inputs
    title = (f"tfs-kin linear: {inp['experiment']} / {inp['activity']} / scheme={inp['scheme']} / "
             f"params={inp['params']} ({inp['motion']})")  # fmt: skip
    print(format_table(result.metrics, title))
    unsup = result.extra.get("unsupervised_metrics")
    if unsup:
        print(f"the safety supervisor stopped the drives at {result.metrics['safety_trip_s']:g} s (events below); "
              "the metrics above are of the supervised run")
        keys = ("joint_error_max_mm", "subject_error_max_mm", "alignment_dev_max_mm", "travel_used_mm")
        print(format_table({k: unsup[k] for k in keys if k in unsup},
                           "the same control law unsupervised (linear model, no end stops)"))
    seed = result.extra.get("seed_figures")
    if seed:
        print(format_table(seed, "seed figures for comparison"))
    if args.json:
        write_json(result, args.json)
    if result.events:
        print(format_table({e["fault"]: {"t": e["t"], "drives_disabled_at": e["drives_disabled_at"],
                                         "xray_off_at": e["xray_off_at"]} for e in result.events},
                           "safety events (s)"))  # fmt: skip
    if args.plot:
        res, _, experiment = linear.simulate(args.activity, args.scheme, args.params, **opts)
        res, _ = linear.supervised(res, inject)
        path = linear.plot_result(res, args.plot, title=title)
        print(f"plot: {path}")
    return 0
