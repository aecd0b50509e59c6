"""Study results: the JSON schema ``tfs-kin/1`` and the terminal table.

Every study (follow, linear, pitch, sweep cases) returns a :class:`StudyResult` and writes it with
:func:`write_json`. The schema is documented in ``docs/results.md``::

    {"schema": "tfs-kin/1", "study": str, "inputs": {...}, "metrics": {...},
     "timing": {"wall_s": float, "realtime_factor": float}, "events": [...]  # only with injected faults
    }

Metric keys are those of SPEC section 9 (``joint_error_max_mm`` ...); values are plain floats/ints/objects so the
file is readable by any JSON tool. Non-finite floats are written as ``null`` (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import atomic_write

SCHEMA = "tfs-kin/1"


def _plain(value):
    """Convert numpy scalars/arrays and non-finite floats into JSON-safe Python values."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if math.isfinite(x) else None
    if isinstance(value, Path):
        return str(value)
    return value


@dataclass
class StudyResult:
    """One study's outcome: what went in, the section-9 metrics, timing and (with faults) the safety events."""

    study: str
    inputs: dict
    metrics: dict
    wall_s: float
    simulated_s: float | None = None
    events: list | None = None
    extra: dict = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float | None:
        """Simulated time / wall time (None when the study has no simulated time)."""
        if self.simulated_s is None or self.wall_s <= 0.0:
            return None
        return self.simulated_s / self.wall_s

    def to_dict(self) -> dict:
        out = {
            "schema": SCHEMA,
            "study": self.study,
            "inputs": _plain(self.inputs),
            "metrics": _plain(self.metrics),
            "timing": _plain({"wall_s": self.wall_s, "realtime_factor": self.realtime_factor}),
        }
        if self.events is not None:
            out["events"] = _plain(self.events)
        if self.extra:
            out.update(_plain(self.extra))
        return out


def write_json(result: StudyResult | dict, path) -> Path:
    """Write ``result`` as JSON to ``path`` atomically (:func:`tfs_kin.atomic.atomic_write`)."""
    data = result.to_dict() if isinstance(result, StudyResult) else _plain(result)

    def write(tmp: Path) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, sort_keys=False, allow_nan=False)
            fh.write("\n")

    return atomic_write(path, write)


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e5 else f"{value:.3e}"
    return str(value)


def format_table(metrics: dict, title: str | None = None) -> str:
    """Metrics as an aligned two-column text table; nested objects (e.g. per-channel effort) are flattened."""
    rows: list[tuple[str, str]] = []

    def walk(prefix: str, value):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        else:
            rows.append((prefix, _fmt(_plain(value))))

    walk("", metrics)
    width = max([len(k) for k, _ in rows] + [6])
    vwidth = max([len(v) for _, v in rows] + [5])
    lines = []
    if title:
        lines.append(title)
    lines.append(f"{'metric':<{width}}  {'value':>{vwidth}}")
    lines.append("-" * (width + 2 + vwidth))
    lines.extend(f"{k:<{width}}  {v:>{vwidth}}" for k, v in rows)
    return "\n".join(lines)
