"""``tfs-kin sweep``: the follow study over activities x subjects x controllers x variants (issue 9, item 5).

A CONFIG (JSON) names the grid and fixed settings::

    {"activities": ["gait", "curvilinear-walk"], "subjects": [60, 66, 76],      # synthetic heights (inches)
     "data": ["path/to/recording.bvh"],                                          # optional recordings
     "controllers": ["preview", "wholebody", "pd"], "variants": ["2miwd", "4miwd"],
     "params": ["walk-calibrated"], "joints": ["knee"], "sides": ["left"],
     "fixed": {"duration_s": 6.0, "bound": true}}

Each case is one :func:`~tfs_kin.studies.follow.run_follow`; its result is written atomically
(:func:`tfs_kin.report.write_json`) to ``OUT/cases/<case id>.json``, so a rerun skips every finished case.
Cases run through joblib: ``backend="loky"`` (local processes), ``"dask"`` (a ``dask.distributed`` client at
``address``, or a local cluster) or ``"ray"`` (``ray.init(address)``; joblib's ray backend), all through
``joblib.parallel_config``: the same code, only the backend changes. Progress is shown with tqdm. The summary
``OUT/summary.json`` lists every case's key metrics.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import fields
from pathlib import Path

from ..errors import InputError
from ..motion.synthetic import HEIGHT_RANGE_IN
from ..report import write_json
from ..validation import choice
from .follow import ACTIVITIES, CONTROLLERS, PARAM_SETS, VARIANTS, FollowConfig

BACKENDS = ("loky", "dask", "ray", "sequential")
GRID_KEYS = ("activities", "subjects", "data", "controllers", "variants", "params", "joints", "sides")
SUMMARY_KEYS = ("joint_error_max_mm", "subject_error_max_mm", "heading_error_max_deg", "alignment_dev_max_mm",
                "constraint_violations", "bound_joint_error_max_mm", "bound_subject_error_max_mm")


def load_config(path) -> dict:
    """Read and check a sweep CONFIG file (JSON). InputError with the reason when malformed."""
    path = Path(path)
    try:
        cfg = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"sweep config {path} not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"sweep config {path}: not valid JSON ({exc})") from None
    return check_config(cfg, base=path.parent)


def check_config(cfg, base=Path(".")) -> dict:
    """Validate the grid lists and the fixed settings; resolve data paths relative to ``base``."""
    if not isinstance(cfg, dict):
        raise InputError("sweep config: the top level must be an object")
    unknown = set(cfg) - set(GRID_KEYS) - {"fixed"}
    if unknown:
        raise InputError(f"sweep config: unknown keys {sorted(unknown)}; allowed: {', '.join(GRID_KEYS)}, fixed")
    out = {}
    for key in GRID_KEYS:
        v = cfg.get(key)
        if v is None:
            continue
        if not isinstance(v, list) or not v:
            raise InputError(f"sweep config: {key!r} must be a non-empty list")
        out[key] = v
    for a in out.get("activities", []):
        choice(a, "activities", ACTIVITIES)
    for c in out.get("controllers", []):
        choice(c, "controllers", CONTROLLERS)
    for v in out.get("variants", []):
        choice(v, "variants", VARIANTS)
    for p in out.get("params", []):
        choice(p, "params", PARAM_SETS)
    lo, hi = HEIGHT_RANGE_IN
    for h in out.get("subjects", []):
        if not isinstance(h, (int, float)) or isinstance(h, bool):
            raise InputError(f"sweep config: subject heights must be numbers (inches), got {h!r}")
        if not (math.isfinite(h) and lo <= h <= hi):  # NaN fails too (json.loads accepts NaN)
            raise InputError(f"sweep config: subject height {h!r} in is outside {lo:g}..{hi:g} inches")
    if "data" in out:
        for d in out["data"]:
            if not isinstance(d, str) or not d:
                raise InputError(f"sweep config: 'data' entries must be file paths, got {d!r}")
        out["data"] = [str((base / d).resolve()) if not Path(d).is_absolute() else d for d in out["data"]]
        missing = [d for d in out["data"] if not Path(d).exists()]
        if missing:  # found now, not when a (possibly remote) worker reaches the case
            raise InputError(f"sweep config: recording(s) not found: {', '.join(missing)}")
    fixed = cfg.get("fixed", {})
    if not isinstance(fixed, dict):
        raise InputError("sweep config: 'fixed' must be an object")
    names = {f.name for f in fields(FollowConfig)} - {"activity", "data", "controller", "variant", "params",
                                                       "joint", "side", "height_in", "sensors"}
    bad = set(fixed) - names
    if bad:
        raise InputError(f"sweep config: unknown fixed settings {sorted(bad)}; allowed: {', '.join(sorted(names))}")
    out["fixed"] = fixed
    if not out.get("activities") and not out.get("data"):
        raise InputError("sweep config: give 'activities' (synthetic) and/or 'data' (recordings)")
    return out


def cases(cfg: dict) -> list[FollowConfig]:
    """Every case of the grid as a :class:`FollowConfig` (synthetic activities x subjects, plus recordings)."""
    fixed = cfg.get("fixed", {})
    common = itertools.product(cfg.get("controllers", ["preview"]), cfg.get("variants", ["2miwd"]),
                               cfg.get("params", ["walk-calibrated"]), cfg.get("joints", ["knee"]),
                               cfg.get("sides", ["left"]))
    out = []
    for ctrl, var, par, joint, side in common:
        kw = dict(controller=ctrl, variant=var, params=par, joint=joint, side=side, **fixed)
        for act in cfg.get("activities", []):
            for h in cfg.get("subjects", [66]):
                out.append(FollowConfig(activity=act, height_in=float(h), **kw).checked())
        for d in cfg.get("data", []):
            out.append(FollowConfig(data=d, **kw).checked())
    return out


def case_id(case: FollowConfig) -> str:
    """Stable, readable id of a case (file name of its result)."""
    src = Path(case.data).stem if case.data else f"{case.activity}-{case.height_in:g}in"
    digest = hashlib.sha1(json.dumps(case.inputs(), sort_keys=True, default=str).encode()).hexdigest()[:8]
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in src)
    return f"{safe}-{case.controller}-{case.variant}-{case.params}-{case.joint}_{case.side}-{digest}"


def run_case(case: FollowConfig, path: str) -> dict:
    """Run one case and write its result atomically to ``path``; returns a small summary (picklable)."""
    from .follow import run_follow

    try:
        res = run_follow(case).result
    except Exception as exc:  # one broken case must not stop a long sweep; it is recorded as failed
        out = {"schema": "tfs-kin/1", "study": "follow", "inputs": case.inputs(),
               "error": f"{type(exc).__name__}: {exc}"}
        write_json(out, path)
        return {"case": Path(path).stem, "error": out["error"]}
    write_json(res, path)
    return {"case": Path(path).stem, **{k: res.metrics.get(k) for k in SUMMARY_KEYS},
            "realtime_factor": res.realtime_factor}


def _summary_of(path: Path) -> dict:
    d = json.loads(path.read_text(encoding="utf-8"))
    if "error" in d:
        return {"case": path.stem, "error": d["error"]}
    m = d.get("metrics", {})
    return {"case": path.stem, **{k: m.get(k) for k in SUMMARY_KEYS},
            "realtime_factor": d.get("timing", {}).get("realtime_factor")}


def run_sweep(cfg: dict, out_dir, backend: str = "loky", address: str | None = None, n_jobs: int = -1,
              progress: bool = True, *, grid=None, runner=None, reader=None) -> dict:
    """Run every unfinished case of ``cfg`` (see module doc) into ``out_dir``; returns the summary dict.

    ``backend``: "loky" | "dask" | "ray" | "sequential"; ``address``: scheduler address (dask) or cluster
    address (ray); None starts a local one, bound to 127.0.0.1.
    Hook for other grids on the same machinery (e.g. :mod:`tfs_kin.studies.envelope`): ``grid`` is a list of
    ``(case, case id)`` run instead of ``cases(cfg)`` (``cfg`` is then ignored), ``runner(case, path)`` (a
    picklable module-level function, default :func:`run_case`) runs one case, writes its JSON atomically and
    returns its summary, and ``reader(path)`` gives the summary of a finished case (default: the follow keys).
    """
    from joblib import Parallel, delayed, parallel_config

    if not isinstance(n_jobs, int) or n_jobs == 0:
        raise InputError(f"n_jobs: expected a non-zero integer (joblib: -1 = all cores), got {n_jobs!r}")

    choice(backend, "backend", BACKENDS)
    out_dir = Path(out_dir)
    case_dir = out_dir / "cases"
    case_dir.mkdir(parents=True, exist_ok=True)
    todo, done = [], []
    for c, cid in grid if grid is not None else ((c, case_id(c)) for c in cases(cfg)):
        p = case_dir / f"{cid}.json"
        (done if p.is_file() else todo).append((c, p))
    results = [(reader or _summary_of)(p) for _, p in done]
    if todo:
        jobs = (delayed(runner or run_case)(c, str(p)) for c, p in todo)
        bar = _progress(len(todo), progress)
        with _backend(backend, address) as (name, extra):
            with parallel_config(backend=name, n_jobs=n_jobs if name != "sequential" else 1, **extra):
                mode = "list" if name == "ray" else "generator_unordered"  # ray's backend returns lists only
                for r in Parallel(return_as=mode)(jobs):
                    results.append(r)
                    bar.update(1)
        bar.close()
    summary = {"schema": "tfs-kin/1", "study": "sweep", "backend": backend, "n_cases": len(results),
               "skipped": len(done), "ran": len(todo), "cases": sorted(results, key=lambda r: r["case"])}
    write_json(summary, out_dir / "summary.json")
    return summary


def _progress(total, enabled):
    from tqdm import tqdm

    return tqdm(total=total, desc="sweep", unit="case", disable=not enabled)


class _backend:
    """Context manager yielding the joblib backend name (and options) and cleaning up local clusters."""

    def __init__(self, backend, address):
        self.backend, self.address = backend, address
        self._client = self._cluster = None
        self._ray_started = False

    def __enter__(self):
        if self.backend in ("loky", "sequential"):
            return self.backend, {}
        if self.backend == "dask":
            from dask.distributed import Client, LocalCluster

            if self.address:
                self._client = Client(self.address)
            else:
                # in-process local cluster (inproc transport: no socket is opened at all)
                self._cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                             dashboard_address=None)
                self._client = Client(self._cluster)
            return "dask", {}
        import ray
        from ray.util.joblib import register_ray

        register_ray()
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address)
            else:
                ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1",
                         log_to_driver=False)
            self._ray_started = True
        return "ray", {}

    def __exit__(self, *exc):
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        if self._ray_started:
            import ray

            ray.shutdown()
        return False
