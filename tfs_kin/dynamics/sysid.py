"""Grey-box system identification of a channel (seed 5.1, 6.1, 7.1): fit C and b by least squares on simulation.

The seed's five steps: (1) lock the other channels, (2) record an open-loop step at a known rate, (3) record
a closed-loop step with known gains, (4) fit the model parameters of the equation of motion by least squares
on the *simulated* output (MATLAB ``idnlgrey``/``pem``), (5) validate on another input. Here:

* models (per unit mass, SI): ``"simple"`` ``x'' = C u - b x'``; ``"bidirectional"`` (eq 22)
  ``b(u) = b_ave + sign(u) b_diff``; ``"stribeck"`` (eqs 23-25) adds ``-f_effects(x')/m`` with the switching
  constants of eq 25 held fixed and the amplitudes a1, a2 fitted;
* :func:`fit_open_loop` fits to a recorded (t, u, x); :func:`fit_closed_loop` to a (t, r, x) recorded under a
  known saturated P/PD law, the way the seed found G_pCL;
* every fit reports the simulation fit % of MATLAB ``compare``, ``100 (1 - |y - yhat| / |y - mean(y)|)``,
  the loss (mean squared simulation error, mm^2) and the maximum deviation (mm).

The simulator is exact for the linear part on a zero-order-held input (2x2 matrix exponential per distinct
damping value); the Stribeck force is evaluated at the start of each sample and held. Hand-written (not
``scipy.signal.lsim``) because the damping switches with sign(u) and the loop is closed through a saturation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, optimize

from ..errors import InfeasibleError, InputError
from ..params import SATURATION_V, STRIBECK
from ..validation import choice, finite_array, increasing_time

#: sanity bounds of identification data: positions (m) and inputs (V, or m for closed-loop references)
_MAX_POSITION_M = 100.0
_MAX_INPUT = 1000.0
MODELS = ("simple", "bidirectional", "stribeck")


def fit_percent(y, yhat) -> float:
    """Simulation fit (%) as MATLAB ``compare``: ``100 (1 - ||y - yhat|| / ||y - mean(y)||)``."""
    y = np.asarray(y, dtype=float)
    yhat = np.asarray(yhat, dtype=float)
    den = np.linalg.norm(y - np.mean(y))
    if den == 0.0:
        raise InputError("fit_percent: the measured output is constant (no variance to explain)")
    return float(100.0 * (1.0 - np.linalg.norm(y - yhat) / den))


def fit_report(y, yhat) -> dict:
    """``fit_percent``, ``loss_mm2`` (mean squared error, mm^2) and ``max_deviation_mm`` of a simulation."""
    e = (np.asarray(y, dtype=float) - np.asarray(yhat, dtype=float)) * 1e3
    return {
        "fit_percent": fit_percent(y, yhat),
        "loss_mm2": float(np.mean(e**2)),
        "max_deviation_mm": float(np.max(np.abs(e))),
    }


def _step_matrices(b: float, dt: float):
    """Exact ZOH step of ``[x, v]' = [[0, 1], [0, -b]] [x, v] + [0, 1] w`` over dt (w = accel input)."""
    m = np.zeros((3, 3))
    m[0, 1] = 1.0
    m[1, 1] = -b
    m[1, 2] = 1.0
    e = linalg.expm(m * dt)
    return e[:2, :2], e[:2, 2]


def _params_from_theta(model: str, theta) -> dict:
    th = [float(v) for v in theta]
    if model == "simple":
        return {"c": th[0], "b": th[1]}
    out = {"c": th[0], "b_pos": th[1], "b_neg": th[2]}
    if model == "stribeck":
        out["a1_per_kg"], out["a2_per_kg"] = th[3], th[4]
    return out


def simulate_channel(t, u, params: dict, x0: float = 0.0, v0: float = 0.0, *, closed_loop=None) -> np.ndarray:
    """Position (m) of the per-unit-mass channel model on a zero-order-held input.

    ``params``: ``c`` (m/(s^2 V)) and ``b`` (1/s), or ``b_pos``/``b_neg`` (bidirectional, eq 22), plus optional
    ``a1_per_kg``/``a2_per_kg`` (Stribeck amplitudes / mass, N/kg, eq 25 switching constants). ``u`` is the
    input voltage per sample -- or, with ``closed_loop=(kp, kd, lo, hi)``, the reference (m) of the saturated
    law ``u = sat(kp (r - x) - kd x')`` evaluated each sample.
    """
    t = increasing_time(t, "t")
    u = finite_array(u, "u", (t.size,))
    dt = np.diff(t)
    if t.size > 1 and np.ptp(dt) > 1e-9 * max(1.0, float(np.mean(dt))):
        raise InputError("t: identification needs uniformly sampled data")
    h = float(dt[0]) if t.size > 1 else 1e-3
    c = float(params["c"])
    if "b" in params:
        b_pos = b_neg = float(params["b"])
    else:
        b_pos, b_neg = float(params["b_pos"]), float(params["b_neg"])
    a1 = float(params.get("a1_per_kg", 0.0))
    a2 = float(params.get("a2_per_kg", 0.0))
    s = STRIBECK
    mats = {}
    for key, bval in ((1, b_pos), (-1, b_neg), (0, 0.5 * (b_pos + b_neg))):
        ad, bd = _step_matrices(bval, h)
        mats[key] = (float(ad[0, 0]), float(ad[0, 1]), float(ad[1, 0]), float(ad[1, 1]), float(bd[0]), float(bd[1]))
    k1, k2, k3 = s.k1_s_per_m, s.k2_s_per_m, s.k3_s_per_m
    tanh = math.tanh
    fric = bool(a1 or a2)
    x = np.empty(t.size)
    xs, vs = float(x0), float(v0)
    if closed_loop is not None:
        kp, kd, lo, hi = (float(v) for v in closed_loop)
    uu = u.tolist()
    out = [0.0] * t.size
    for k in range(t.size):
        out[k] = xs
        uk = uu[k] if closed_loop is None else min(max(kp * (uu[k] - xs) - kd * vs, lo), hi)
        a00, a01, a10, a11, b0, b1 = mats[1 if uk > 0.0 else (-1 if uk < 0.0 else 0)]
        w = c * uk
        if fric:
            w -= a1 * (tanh(k1 * vs) - tanh(k2 * vs)) + a2 * tanh(k3 * vs)
        xs, vs = a00 * xs + a01 * vs + b0 * w, a10 * xs + a11 * vs + b1 * w
    x[:] = out
    return x


@dataclass(frozen=True)
class Identification:
    """Fitted parameters (per unit mass, SI) and the simulation-fit report on the estimation data."""

    model: str
    params: dict
    report: dict
    success: bool
    validation: dict = field(default_factory=dict)

    def params_seed_units(self) -> dict:
        """The parameters as the seed prints them: C in mm/(s^2 V), b in 1/s, friction amplitudes in N/kg."""
        return {k: (v * 1e3 if k == "c" else v) for k, v in self.params.items()}


def _fit(model, t, inp, x, x0, closed_loop, start):
    choice(model, "model", MODELS)
    t = increasing_time(t, "t")
    inp = finite_array(inp, "input", (t.size,))
    x = finite_array(x, "x", (t.size,))
    if t.size < 10:
        raise InputError("identification needs at least 10 samples")
    # units sanity: a TFS channel moves metres and is driven by +-10 V (closed loop: references in m)
    for name, arr, bound in (("x", x, _MAX_POSITION_M), ("input", inp, _MAX_INPUT)):
        if np.max(np.abs(arr)) > bound:
            raise InputError(f"identification data: |{name}| reaches {np.max(np.abs(arr)):.3g}, beyond {bound:g} "
                             "(wrong units? positions in m, voltages in V)")  # fmt: skip
    n_par = {"simple": 2, "bidirectional": 3, "stribeck": 5}[model]
    if start is None and model == "stribeck":
        # staged like the seed (simple -> bidirectional -> advanced): start from the bidirectional fit
        bi = _fit("bidirectional", t, inp, x, x0, closed_loop, None)
        start = [bi.params["c"], bi.params["b_pos"], bi.params["b_neg"], 0.1, 0.1]
    if start is None:
        start = [1.0, 1.0, 1.0][:n_par]
    theta0 = np.asarray(start, dtype=float)
    if theta0.shape != (n_par,):
        raise InputError(f"start: model {model!r} has {n_par} parameters, got {theta0.shape}")
    x_init = float(x[0]) if x0 is None else float(x0)
    scale = max(float(np.std(x)), 1e-9)

    def resid(theta):
        sim = simulate_channel(t, inp, _params_from_theta(model, theta), x_init, closed_loop=closed_loop)
        return (sim - x) / scale

    lower = np.full(n_par, 1e-6)
    sol = optimize.least_squares(resid, theta0, bounds=(lower, np.inf), x_scale="jac", xtol=1e-12, ftol=1e-12)
    params = _params_from_theta(model, sol.x)
    yhat = simulate_channel(t, inp, params, x_init, closed_loop=closed_loop)
    report = fit_report(x, yhat)
    if not (np.all(np.isfinite(sol.x)) and np.all(np.isfinite(yhat))
            and all(np.isfinite(v) for v in report.values() if isinstance(v, float))):  # fmt: skip
        raise InfeasibleError(f"identification of the {model!r} model failed: the fitted response is not finite")
    return Identification(model, params, report, bool(sol.success))


def fit_open_loop(t, u, x, model: str = "simple", *, x0=None, start=None) -> Identification:
    """Step 4 on open-loop data: least-squares fit of the model's parameters to the simulated response of the
    recorded input ``u`` (V) to the recorded position ``x`` (m), uniformly sampled ``t`` (s)."""
    return _fit(model, t, u, x, x0, None, start)


def fit_closed_loop(
    t, r, x, kp_v_per_m: float, kd_v_s_per_m: float = 0.0, model: str = "simple", *,
    saturation_v=(-SATURATION_V, SATURATION_V), x0=None, start=None,
) -> Identification:  # fmt: skip
    """Step 4 on closed-loop data recorded under the known saturated law ``u = sat(kp (r - x) - kd x')``
    (the seed's G_pCL fit used kp = 1 V/mm and +-10 V)."""
    lo, hi = (float(v) for v in saturation_v)
    return _fit(model, t, r, x, x0, (float(kp_v_per_m), float(kd_v_s_per_m), lo, hi), start)


def validate(ident: Identification, t, u, x, *, closed_loop=None, x0=None) -> dict:
    """Step 5: the fit report of ``ident``'s model on another record (open loop, or ``closed_loop=(kp, kd,
    lo, hi)`` with ``u`` the reference)."""
    t = increasing_time(t, "t")
    x = finite_array(x, "x", (t.size,))
    x_init = float(x[0]) if x0 is None else float(x0)
    return fit_report(x, simulate_channel(t, u, ident.params, x_init, closed_loop=closed_loop))


def pulse_input(t, amplitude_v: float, on_s: float, start_s: float = 0.1, gap_s: float = 2.25) -> np.ndarray:
    """The seed's horizontal open-loop test input (6.1): +amplitude for ``on_s``, rest ``gap_s``, -amplitude
    for ``on_s``, then zero (V)."""
    t = np.asarray(t, dtype=float)
    u = np.zeros_like(t)
    u[(t >= start_s) & (t < start_s + on_s)] = amplitude_v
    t2 = start_s + on_s + gap_s
    u[(t >= t2) & (t < t2 + on_s)] = -amplitude_v
    return u


def read_tux_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a CSV of ``t, u, x`` columns (s, V or m for a closed-loop reference, m); an optional header line
    naming them is skipped. Raises :class:`InputError` naming the file and line on malformed content."""
    import csv
    from pathlib import Path

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read ({exc})") from None
    rows = []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 3:
            raise InputError(f"{p}:{lineno}: expected 3 columns t,u,x, got {len(row)}")
        try:
            rows.append([float(c) for c in row])
        except ValueError:
            if not rows and lineno == 1:
                continue  # header
            raise InputError(f"{p}:{lineno}: not a number in {row!r}") from None
    if len(rows) < 10:
        raise InputError(f"{p}: need at least 10 samples, got {len(rows)}")
    data = finite_array(rows, str(p), (None, 3))
    t = increasing_time(data[:, 0], f"{p}: t")
    return t, data[:, 1], data[:, 2]


def identify_csv(path, model: str = "simple", closed_loop_kp_v_per_m: float | None = None,
                 closed_loop_kd_v_s_per_m: float = 0.0) -> Identification:  # fmt: skip
    """Identify a channel from a CSV of ``t, u, x`` (open loop) or ``t, r, x`` recorded under the saturated
    P/PD law with the given gains (closed loop). See :func:`read_tux_csv`."""
    t, u, x = read_tux_csv(path)
    if closed_loop_kp_v_per_m is None:
        return fit_open_loop(t, u, x, model)
    return fit_closed_loop(t, u, x, closed_loop_kp_v_per_m, closed_loop_kd_v_s_per_m, model)
