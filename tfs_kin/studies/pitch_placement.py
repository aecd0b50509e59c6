"""Base placement optimisation for the pitch study (``tfs-kin pitch --optimize-base``).

Decision variables: the planar position (x, y), height z and yaw of the robot's model frame in the lab.
Objective, lexicographic: maximise the tracked fraction, then minimise the speed slow-down factor. It is
searched on a decimated copy of the pitch(es) (every ``decimate``-th sample) in two seeded, deterministic
stages:

1. a scrambled Sobol design (:class:`scipy.stats.qmc.Sobol`, ``seed``) of ``n_global`` placements in a box
   around the shoulder's path (x, y within ``radius_m`` of the mean shoulder position, z in
   ``z_range_m``, any yaw; the first ``n_global`` points of a base-2 design);
2. Nelder-Mead (:func:`scipy.optimize.minimize`) from the ``n_local`` best, on the scalar
   cost = (1 - fraction) + 0.1 mean(min(1, e / tol)) + 1e-3 log(slow-down), where the middle term (normalised
   error of the untracked samples) gives the simplex a slope where the fraction is flat.

The winner is re-evaluated on the full pitch(es); the final choice compares (fraction, -slow-down) of the
default placement and the best candidates, so the optimised result is never worse than the default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from ..params import PITCH_BRACKET
from .pitch_eval import StudyArm, evaluate_pitch

__all__ = ["PlacementResult", "optimize_base"]


@dataclass
class PlacementResult:
    base: tuple  # (x, y, z, yaw)
    fraction_tracked: float
    slowdown_factor: float
    evaluations: int
    history: list = field(default_factory=list)  # (base, fraction, slowdown) of the evaluated candidates


def _score(arm: StudyArm, pitches, base, n_starts: int):
    """(fraction, slowdown, soft error) of ``base`` over ``pitches`` (geometric path tracking, no reasons)."""
    tol_m, tol_r = PITCH_BRACKET.tol_position_m, PITCH_BRACKET.tol_orientation_rad
    tracked = total = 0
    slow = 1.0
    soft = 0.0
    for pt in pitches:
        ev = evaluate_pitch(arm, pt, base, explain=False, n_starts=n_starts, full_scaling=False)
        r = ev.track
        tracked += int(r.tracked.sum())
        total += r.tracked.size
        slow = max(slow, ev.slowdown_factor)
        e = np.maximum(r.position_error_m / tol_m, r.rotation_error_rad / tol_r)
        soft += float(np.sum(np.minimum(1.0, e[~r.tracked] / 20.0)))
    return tracked / total, slow, soft / total


def optimize_base(
    arm: StudyArm,
    pitches,
    *,
    seed: int = 0,
    decimate: int = 6,
    n_global: int = 16,
    n_local: int = 2,
    local_evals: int = 30,
    radius_m: float = 1.3,
    z_range_m: tuple = (-0.2, 1.2),
    n_starts: int = 6,
    progress=None,
) -> PlacementResult:
    """Best (x, y, z, yaw) for ``arm`` on ``pitches`` (list of :class:`PitchTargets`); see the module docstring."""
    small = [p.decimated(decimate) for p in pitches]
    centre = np.mean(np.vstack([p.shoulder for p in pitches]), axis=0)
    lo = np.array([centre[0] - radius_m, centre[1] - radius_m, z_range_m[0], -math.pi])
    hi = np.array([centre[0] + radius_m, centre[1] + radius_m, z_range_m[1], math.pi])
    history = []
    cache: dict = {}

    def score(base):
        key = tuple(np.round(base, 6))
        if key not in cache:
            cache[key] = _score(arm, small, base, n_starts)
            f, s, soft = cache[key]
            history.append((tuple(float(v) for v in base), f, s))
            if progress is not None:
                progress(len(history), n_global + n_local * local_evals)
        return cache[key]

    def cost(x):
        x = np.clip(x, lo, hi)
        f, s, soft = score(x)
        return (1.0 - f) + 0.1 * soft + 1e-3 * math.log(max(s, 1.0))

    sob = qmc.Sobol(d=4, scramble=True, seed=seed)
    m = max(1, int(math.ceil(math.log2(max(2, n_global)))))
    design = qmc.scale(sob.random_base2(m), lo, hi)[:n_global]
    default = np.array(pitches[0].default_base, dtype=float)
    candidates = [default, *design]
    costs = [cost(x) for x in candidates]
    order = np.argsort(costs, kind="stable")
    finals = [default]
    for i in order[:n_local]:
        x0 = candidates[int(i)]
        step = np.array([0.25, 0.25, 0.2, 0.5])
        simplex = np.vstack([x0] + [x0 + np.diag(step)[k] for k in range(4)])
        res = minimize(
            cost,
            x0,
            method="Nelder-Mead",
            options={"maxfev": local_evals, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-6},
        )
        finals.append(np.clip(res.x, lo, hi))
        finals.append(x0)
    # full-resolution comparison of the default and the best candidates
    best, best_key, best_fs = None, None, None
    seen = set()
    for x in finals:
        key = tuple(np.round(x, 9))
        if key in seen:
            continue
        seen.add(key)
        f, s, _ = _score(arm, pitches, x, n_starts)
        k = (-round(f, 9), s)
        if best_key is None or k < best_key:
            best, best_key, best_fs = x, k, (f, s)
    return PlacementResult(tuple(float(v) for v in best), best_fs[0], best_fs[1], len(history), history)
