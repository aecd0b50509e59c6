"""``tfs-kin sweep CONFIG [--backend loky|dask|ray] [--address ADDR] [--out DIR]`` (see tfs_kin.studies.sweep)."""

from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="the follow study over activities x subjects x controllers x variants")
    p.add_argument("config", metavar="CONFIG", help="sweep description (JSON), e.g. examples/sweep.json")
    p.add_argument("--backend", choices=("loky", "dask", "ray"), default="loky")
    p.add_argument("--address", metavar="ADDR", help="dask scheduler / ray cluster address (default: local)")
    p.add_argument("--out", default="results/sweep", metavar="DIR")
    p.add_argument("--jobs", type=int, default=-1, help="parallel jobs (joblib n_jobs, default all cores)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..studies.sweep import load_config, run_sweep

    cfg = load_config(args.config)
    s = run_sweep(cfg, args.out, backend=args.backend, address=args.address, n_jobs=args.jobs)
    print(f"sweep: {s['n_cases']} cases ({s['ran']} run, {s['skipped']} already done) -> {args.out}/summary.json")
    for c in s["cases"]:
        if "error" in c:
            print(f"  {c['case']}: FAILED {c['error']}")
        else:
            j, sub = c.get("joint_error_max_mm"), c.get("subject_error_max_mm")
            print(f"  {c['case']}: joint {j:.1f} mm, subject {sub:.1f} mm" if j is not None else f"  {c['case']}")
    return 1 if any("error" in c for c in s["cases"]) else 0
