"""Figures and the comparison table of docs/dynamics.md: the seed's linear-motion experiments in simulation.

    .venv/bin/python examples/linear_figures.py [--out docs/img]

Writes PNGs like the seed's error-and-effort figures (5.3 Figure 37, 7.3 Figure 55, 8.4 Figures 75-82,
8.3 Figure 73) and prints the "seed figure / ours" table as Markdown. Every number comes from a simulation.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tfs_kin.dynamics.calibration import fit_walk_calibrated
from tfs_kin.studies import linear
from tfs_kin.viz.plots import plot_timeseries_grid

SCHEMES = ("coupled", "simplified", "inverted", "ideal")
DPI = 72  # small PNGs for the docs


def overlay(path, runs: dict, channels, title):
    """One error panel and one effort panel per channel, one curve per run."""
    first = next(iter(runs.values()))
    series, ylabels = {}, {}
    for c in channels:
        i = first.channels.index(c)
        series[f"{c} error (mm)"] = {k: r.error[:, i] * 1e3 for k, r in runs.items()}
        series[f"{c} effort (V)"] = {k: r.u[:, i] for k, r in runs.items()}
        ylabels[f"{c} error (mm)"], ylabels[f"{c} effort (V)"] = "mm", "V"
    return plot_timeseries_grid(path, first.t, series, ncols=2, title=title, ylabels=ylabels, dpi=DPI)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []

    fit = fit_walk_calibrated()
    print(f"walk-calibrated fit: C = {fit.c_mm:.2f} mm/(s^2 V), b = {fit.b:.4f} 1/s, cost {fit.cost:.3g}")
    print("  features (ours / described):", {k: (round(v, 3), fit.targets[k]) for k, v in fit.features.items()})

    runs = {p: linear.simulate("platform-walk", params=p)[0] for p in ("identified", "walk-calibrated")}
    overlay(out / "linear_platform_walk.png", runs, ["platform"], "Platform walk (5.3): identified vs walk-calibrated")
    for p, r in runs.items():
        m = linear.experiment_metrics("platform", r)
        rows.append(("platform walk max error (5.3)", "200 mm", f"{m['subject_error_max_mm']:.0f} mm ({p})"))

    m = linear.run("gait", experiment="horizontal").metrics
    rows.append(("uncoupled horizontal walk (6.3)", "< 20 mm", f"{m['joint_error_x_max_mm']:.0f} mm"))
    for act, seed_txt in (("gait", "< 3 mm, < 15 % effort"), ("step-up", "< 10 mm, < 40 % effort"),
                          ("step-down", "< 10 mm, < 40 % effort")):  # fmt: skip
        m = linear.run(act, experiment="vertical").metrics
        rows.append((f"uncoupled vertical {act} (7.3)", seed_txt,
                     f"{m['joint_error_z_max_mm']:.1f} mm, {m['effort_max_pct']['lz']:.0f} %"))  # fmt: skip
    runs = {a: linear.simulate(a, experiment="vertical")[0] for a in ("step-up", "step-down")}
    plot_timeseries_grid(out / "linear_vertical_steps.png", runs["step-up"].t,
                         {f"{a} error (mm)": r.error[:, 0] * 1e3 for a, r in runs.items()}
                         | {f"{a} effort (V)": r.u[:, 0] for a, r in runs.items()},
                         ncols=2, title="Left vertical axis, step up / down (7.3, Figure 55)", dpi=DPI)  # fmt: skip

    for exp, speed in (("tito", None), ("tito", 0.8), ("mimo", 0.8)):
        runs = {s: linear.simulate("gait", s, "walk-calibrated", experiment=exp, speed_mps=speed)[0] for s in SCHEMES}
        tag = f"{exp}" + ("" if speed is None else f"_{speed:g}mps")
        chans = ["platform", "lx"] if exp == "tito" else ["platform", "rx", "lx"]
        overlay(out / f"linear_{tag}.png", runs, chans, f"{exp.upper()} walk, decoupling schemes ({tag})")
        ms = {s: linear.experiment_metrics(exp, r) for s, r in runs.items()}
        plat = ", ".join(f"{s} {ms[s]['subject_error_max_mm']:.0f}" for s in SCHEMES)
        axis = ", ".join(f"{s} {ms[s]['joint_error_x_max_mm']:.0f}/{ms[s]['channel_error_mean_mm']['lx']:.1f}"
                         for s in SCHEMES)  # fmt: skip
        seed_p = "179 / 93 / 83 mm (coupled / simplified / inverted)" if exp == "tito" else "inverted -40 mm"
        rows.append((f"{tag} platform max error (8.4)", seed_p, plat + " mm"))
        rows.append((f"{tag} axis max / mean error (8.4)", "~20 mm all; inverted 1.7 mm better on average"
                     if exp == "tito" else "25 mm decoupled, 20 mm coupled", axis + " mm"))  # fmt: skip
        if exp == "mimo":
            rows.append(("mimo axis deviation (8.4)", "< 2.5 mm",
                         ", ".join(f"{s} {ms[s]['alignment_dev_max_mm']:.1f}" for s in SCHEMES) + " mm"))
            rows.append(("mimo horizontal travel used (8.4)", "~250 mm",
                         ", ".join(f"{s} {ms[s]['travel_used_mm']:.0f}" for s in SCHEMES) + " mm"))
    runs = {k: linear.simulate("virtual-step", alignment_kind=k)[0] for k in ("sensor", "master-slave")}
    plot_timeseries_grid(out / "linear_alignment.png", runs["sensor"].t,
                         {f"{k} |x_rx - x_lx| (mm)": abs(r.y[:, 0] - r.y[:, 1]) * 1e3 for k, r in runs.items()}
                         | {f"{k} effort (V)": {"rx": r.u[:, 0], "lx": r.u[:, 1]} for k, r in runs.items()},
                         ncols=2, title="100 mm virtual step, alignment schemes (8.3, Figure 73)", dpi=DPI)  # fmt: skip
    for k, r in runs.items():
        m = linear.experiment_metrics("alignment", r)
        rows.append((f"virtual step alignment, {k} (8.3)", "< 3 mm", f"{m['alignment_dev_max_mm']:.2f} mm"))

    print("\n| seed figure | seed | ours |\n|---|---|---|")
    for name, seed, ours in rows:
        print(f"| {name} | {seed} | {ours} |")


if __name__ == "__main__":
    main()
