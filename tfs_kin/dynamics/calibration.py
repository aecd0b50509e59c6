"""Walk-calibrated platform model: grey-box fit of ``C / (s^2 + b s)`` to the seed's described walk (5.3).

SPEC section 3 ("Known inconsistency"): G_pCL (85.94 / (s^2 + 1.515 s)) was fitted on a slow 200 mm step; its
top speed at 10 V is ``C u / b`` ~ 0.57 m/s, yet the platform followed a 1 m/s walk. The seed describes that
trial (76-inch subject, input fed at 40 Hz, PD of eq 19, +-10 V): torso at rest 1 s, ~1 m/s^2 for ~1 s,
~1 m/s for ~1.5 s, ~-0.7 m/s^2 to rest just after 5 s; the tracking error peaked at **200 mm at 2 s**, the
platform **passed the torso at 3.7 s** and **overshot by 100 mm**. We have no recording of that trial, so the
grey-box fit matches those four described features: simulate the closed loop for a candidate (C, b), extract
the features and minimise their normalised misfit by least squares (``scipy.optimize.least_squares``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..errors import InputError
from ..params import MASSES, MM, PLATFORM_IDENTIFIED, SATURATION_V, ChannelModel
from .channels import ChannelParams

#: The described trial (5.3): phases of the torso motion and the reported response features
WALK_REST_S = 1.0
WALK_ACCEL_MPS2 = 1.0
WALK_ACCEL_S = 1.0
WALK_CRUISE_S = 1.5
WALK_DECEL_MPS2 = -0.7
WALK_DURATION_S = 5.23
WALK_INPUT_HZ = 40.0
#: (value, scale) of each described feature: peak error (m), time of the peak (s), crossing time (s),
#: overshoot (negative error, m). The scales are how well a reader can take each figure from the text and
#: Figure 37: 20 mm for the errors, 0.2 s for the times (assumption).
WALK_FEATURES = {
    "error_max_m": (0.200, 0.020),
    "t_error_max_s": (2.0, 0.2),
    "t_cross_s": (3.7, 0.2),
    "error_min_m": (-0.100, 0.020),
}
#: coarse grid that seeds the local least-squares search (C in mm/(s^2 V), b in 1/s): the features are only
#: piecewise smooth in (C, b), so the best grid point is refined rather than a single guess
WALK_GRID_C_MM = (60.0, 80.0, 100.0, 120.0, 150.0, 200.0)
WALK_GRID_B = (0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2)


def described_walk(t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Torso position (m), velocity (m/s) and acceleration (m/s^2) of the seed's described walk at times t.

    Piecewise-constant acceleration: 0 until 1 s, +1 m/s^2 for 1 s, 0 for 1.5 s, -0.7 m/s^2 until at rest
    (t ~ 4.93 s), then rest.
    """
    t = np.asarray(t, dtype=float)
    v_top = WALK_ACCEL_MPS2 * WALK_ACCEL_S
    t1 = WALK_REST_S
    t2 = t1 + WALK_ACCEL_S
    t3 = t2 + WALK_CRUISE_S
    t4 = t3 + v_top / -WALK_DECEL_MPS2
    a = np.select([t < t1, t < t2, t < t3, t < t4], [0.0, WALK_ACCEL_MPS2, 0.0, WALK_DECEL_MPS2], 0.0)
    v = np.select(
        [t < t1, t < t2, t < t3, t < t4],
        [0.0, WALK_ACCEL_MPS2 * (t - t1), v_top, v_top + WALK_DECEL_MPS2 * (t - t3)],
        0.0,
    )
    x2 = 0.5 * WALK_ACCEL_MPS2 * WALK_ACCEL_S**2
    x3 = x2 + v_top * WALK_CRUISE_S
    x4 = x3 + v_top * (t4 - t3) + 0.5 * WALK_DECEL_MPS2 * (t4 - t3) ** 2
    x = np.select(
        [t < t1, t < t2, t < t3, t < t4],
        [
            0.0,
            0.5 * WALK_ACCEL_MPS2 * (t - t1) ** 2,
            x2 + v_top * (t - t2),
            x3 + v_top * (t - t3) + 0.5 * WALK_DECEL_MPS2 * (t - t3) ** 2,
        ],
        x4,
    )
    return x, v, a


def platform_channel(c_mm: float, b: float, params_name: str = "custom") -> ChannelParams:
    """Platform :class:`ChannelParams` from per-unit-mass figures (C in mm/(s^2 V), b in 1/s, m = 792 kg)."""
    m = MASSES.total_kg
    return ChannelParams(
        "platform", m, c_mm * MM * m, b * m, (-SATURATION_V, SATURATION_V), body_mass_kg=MASSES.platform_kg,
        params=params_name, source="walk-calibrated grey-box fit (tfs_kin.dynamics.calibration)",
    )  # fmt: skip


def simulate_described_walk(c_mm: float, b: float, dt: float = 1e-3):
    """Closed-loop platform response to the described walk with the eq-19 PD: (t, torso, platform, u).

    The torso position is fed at 40 Hz (5.3): the controller gets a new error sample every 25 ms (ZOH) and
    differentiates it at that rate (filtered); the loop runs at ``1/dt``.
    """
    from ..control.loop import ClosedLoop

    t = np.arange(int(round(WALK_DURATION_S / dt)) + 1) * dt
    torso, _, _ = described_walk(t)
    loop = ClosedLoop(
        ["platform"], {"platform": platform_channel(c_mm, b)}, "coupled", dt=dt, ground_reference=False,
        sensor_rate_hz={"platform": WALK_INPUT_HZ},
    )  # fmt: skip
    res = loop.simulate(torso[:, None])
    return t, torso, res.y[:, 0], res.u[:, 0]


def walk_features(t, torso, platform) -> dict[str, float]:
    """The described features of a platform walk response: peak error and its time, the first time after
    the peak the error crosses zero (linear interpolation) and the minimum (overshoot) error."""
    e = np.asarray(torso) - np.asarray(platform)
    k = int(np.argmax(e))
    # sub-sample peak time by parabolic interpolation
    tk = t[k]
    if 0 < k < len(e) - 1:
        den = e[k - 1] - 2 * e[k] + e[k + 1]
        if den < 0:
            tk = t[k] + 0.5 * (e[k - 1] - e[k + 1]) / den * (t[1] - t[0])
    after = np.nonzero(e[k:] < 0.0)[0]
    if after.size:
        j = k + int(after[0])
        t_cross = t[j - 1] + (t[j] - t[j - 1]) * e[j - 1] / (e[j - 1] - e[j])
    else:
        t_cross = t[-1] + (t[-1] - t[0])  # never crossed: far beyond the record
    return {
        "error_max_m": float(e[k]),
        "t_error_max_s": float(tk),
        "t_cross_s": float(t_cross),
        "error_min_m": float(np.min(e[k:])),
    }


@dataclass(frozen=True)
class WalkFit:
    """Result of :func:`fit_walk_calibrated`: the fitted per-unit-mass figures and the fit report."""

    c_mm: float
    b: float
    features: dict
    targets: dict
    cost: float
    success: bool
    identified_features: dict

    def model(self) -> ChannelModel:
        return ChannelModel(
            "platform-walk-calibrated", self.c_mm, self.b, MASSES.total_kg,
            "grey-box fit to the described walk of Section 5.3 (tfs_kin.dynamics.calibration)",
        )  # fmt: skip


def _residuals(theta, dt):
    c_mm, b = float(theta[0]), float(theta[1])
    f = walk_features(*simulate_described_walk(c_mm, b, dt)[:3])
    return np.array([(f[k] - v) / s for k, (v, s) in WALK_FEATURES.items()])


def fit_walk_calibrated(start=None, dt: float = 1e-3) -> WalkFit:
    """Grey-box least-squares fit of the platform's (C, b) to the described walk (see module docstring).

    ``start`` (C in mm/(s^2 V), b in 1/s) seeds the search (default: the best point of a coarse grid,
    :data:`WALK_GRID_C_MM` x :data:`WALK_GRID_B`); bounds C in [20, 400], b in [0.01, 5]. Returns
    the fitted figures, the features they reproduce, the targets, the final cost and, for comparison, the
    features the identified G_pCL model gives on the same trial.
    """
    if start is None:
        grid = [(c, b) for c in WALK_GRID_C_MM for b in WALK_GRID_B]
        start = min(grid, key=lambda cb: float(np.sum(_residuals(cb, dt) ** 2)))
    x0 = np.asarray(start, dtype=float)
    if x0.shape != (2,) or not np.all(np.isfinite(x0)) or np.any(x0 <= 0):
        raise InputError(f"start: need two positive numbers (C_mm, b), got {start!r}")
    sol = optimize.least_squares(
        _residuals, x0, bounds=([20.0, 0.01], [400.0, 5.0]), args=(dt,), x_scale=[10.0, 0.1],
        diff_step=1e-3, xtol=1e-8, ftol=1e-10,
    )  # fmt: skip
    c_mm, b = float(sol.x[0]), float(sol.x[1])
    feats = walk_features(*simulate_described_walk(c_mm, b, dt)[:3])
    ident = walk_features(*simulate_described_walk(PLATFORM_IDENTIFIED.c_mm, PLATFORM_IDENTIFIED.b, dt)[:3])
    return WalkFit(
        c_mm, b, feats, {k: v for k, (v, _) in WALK_FEATURES.items()}, float(sol.cost), bool(sol.success), ident
    )
