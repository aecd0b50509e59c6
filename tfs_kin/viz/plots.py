"""Matplotlib helpers for the studies' figures (PNG files, headless ``Agg`` backend).

Only a thin layer: a grid of time-series panels sharing the time axis, which is what every study plots
(errors, efforts, axis positions over time).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..atomic import atomic_write
from ..errors import InputError
from ..validation import finite_array, increasing_time


def plot_timeseries_grid(
    path,
    t,
    series: Mapping[str, object],
    ncols: int = 2,
    title: str | None = None,
    ylabels: Mapping[str, str] | None = None,
    limits: Mapping[str, Sequence[float]] | None = None,
    dpi: int = 110,
) -> Path:
    """Write a PNG with one panel per entry of ``series`` against time ``t`` (N,) s.

    ``series[name]`` is an (N,) array, or a mapping label -> (N,) array for several curves in one panel.
    ``ylabels[name]`` labels a panel's y axis (units!); ``limits[name]`` draws horizontal dashed lines (e.g.
    +-travel or saturation). Returns the path written. InputError for non-increasing time or wrong lengths.
    Non-finite samples (e.g. a signal missing during a dropout) are allowed and leave gaps.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    tt = increasing_time(t, "t")
    if not series:
        raise InputError("series: nothing to plot")
    if ncols < 1:
        raise InputError(f"ncols must be >= 1, got {ncols}")
    names = list(series)
    ncols = min(ncols, len(names))
    nrows = int(np.ceil(len(names) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.0 * ncols, 2.4 * nrows), sharex=True, squeeze=False)
    try:
        for ax, name in zip(axes.flat, names, strict=False):
            curves = series[name]
            if not isinstance(curves, Mapping):
                curves = {name: curves}
            for label, y in curves.items():
                arr = np.asarray(y, dtype=float)
                if arr.shape != tt.shape:
                    raise InputError(f"series {name!r}/{label!r}: expected shape {tt.shape}, got {arr.shape}")
                ax.plot(tt, arr, label=str(label), linewidth=1.2)
            for lim in (limits or {}).get(name, ()):
                ax.axhline(float(finite_array(lim, f"limit of {name}")), color="0.4", linestyle="--", linewidth=0.8)
            ax.set_title(name, fontsize=9)
            ax.set_ylabel((ylabels or {}).get(name, ""), fontsize=8)
            ax.grid(True, alpha=0.3)
            if len(curves) > 1:
                ax.legend(fontsize=7, loc="best")
        for ax in axes.flat[len(names) :]:
            ax.set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel("time (s)", fontsize=8)
        if title:
            fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        out = atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi), suffix=".tmp.png")
    finally:
        plt.close(fig)
    return out
