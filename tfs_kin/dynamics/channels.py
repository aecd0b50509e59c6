"""Physical channel parameters of the TFS linear-motion model (SI), per parameter set.

Each channel obeys ``m x'' + b x' = C u + f(x', u)`` (seed eqs 7, 20, 29) with ``u`` the amplifier voltage
(V, saturated), ``C`` the motor constant (N/V), ``b`` the viscous damping (N s/m) and ``f`` an optional
non-linear friction force (N): the bidirectional term of eq 22 or the Stribeck/Coulomb term of eqs 23-25.
The seed identified the models per unit mass in mm; :mod:`tfs_kin.params` keeps those printed figures and
this module turns them into physical ones (``C_i = C m``, ``b_i = b m``, converted to SI) once.

Two parameter sets exist (SPEC section 3, "Known inconsistency"):

* ``"identified"``: the platform model G_pCL (closed-loop P fit, 85.94 / (s^2 + 1.515 s)) and the axes of
  Tables 5-6 / eq 37;
* ``"walk-calibrated"``: the same axes, and a platform model fitted by grey-box identification to the seed's
  described walk trial (:mod:`tfs_kin.dynamics.calibration`; the fitted figures are cached in
  :data:`tfs_kin.params.PLATFORM_WALK_CALIBRATED` and a test re-runs the fit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from ..errors import InputError
from ..params import (
    GRAVITY,
    GRAVITY_COMPENSATION,
    HORIZONTAL_ADVANCED,
    HORIZONTAL_BIDIRECTIONAL,
    HORIZONTAL_SIMPLE,
    MASSES,
    PLATFORM_IDENTIFIED,
    SATURATION_V,
    STRIBECK,
    VERTICAL,
    ChannelModel,
    StribeckFriction,
)
from ..validation import choice

CHANNELS = ("platform", "rx", "lx", "rz", "lz")
PARAM_SETS = ("identified", "walk-calibrated")
HORIZONTAL_MODELS = ("simple", "bidirectional", "stribeck")
FRICTION_KINDS = ("viscous", "bidirectional", "stribeck")

#: which channels move along x (and so couple through the platform) and which along z
HORIZONTAL_AXES = ("rx", "lx")
VERTICAL_AXES = ("rz", "lz")


@dataclass(frozen=True)
class ChannelParams:
    """One channel in SI: ``mass_kg x'' + damping_n_s_per_m x' = force_per_volt_n u + friction``.

    ``mass_kg`` is the mass the channel's figures were identified with (the platform's is the total 792 kg,
    the horizontal axes' 47 kg, eq 8 / Table 5); ``body_mass_kg`` is the mass of the body the channel's joint
    carries in the coupled model (platform: the platform alone, Table 1). ``saturation_v`` is the usable
    range of the controller output (a vertical's range is shifted by its gravity compensation, eq 32).
    ``friction`` selects the non-linear term: ``"viscous"`` (none), ``"bidirectional"``
    (``-sign(u) b_diff x'``, eq 22) or ``"stribeck"`` (eq 22 plus ``-f_effects(x')`` of eq 25).
    """

    name: str
    mass_kg: float
    force_per_volt_n: float
    damping_n_s_per_m: float
    saturation_v: tuple[float, float]
    gravity_comp_v: float = 0.0
    body_mass_kg: float | None = None
    friction: str = "viscous"
    damping_diff_n_s_per_m: float = 0.0
    stribeck: StribeckFriction | None = None
    params: str = "identified"
    source: str = ""

    @property
    def c_per_mass(self) -> float:
        """``C = C_i / m`` in m/(s^2 V)."""
        return self.force_per_volt_n / self.mass_kg

    @property
    def b_per_mass(self) -> float:
        """``b = b_i / m`` in 1/s."""
        return self.damping_n_s_per_m / self.mass_kg

    @property
    def top_speed_mps(self) -> float:
        """Steady-state speed at the upper saturation voltage, ``C u_max / b`` (m/s)."""
        return self.force_per_volt_n * self.saturation_v[1] / self.damping_n_s_per_m

    @property
    def gravity_comp_force_n(self) -> float:
        """Weight the gravity compensation balances, ``m g`` (N; eq 30). 0 for horizontal channels.

        The seed's model of a compensated vertical (eq 29) assumes the balance is exact. Note that Table 6's
        ``C_av = m g / u_g`` (368 / 387 N/V) disagrees with eq 37's ``C m`` (~82-91 N/V); a multibody plant
        should cancel gravity with this force rather than with ``force_per_volt_n * gravity_comp_v``.
        """
        return self.mass_kg * GRAVITY if self.gravity_comp_v else 0.0

    def friction_force_n(self, v_mps, u_v):
        """Non-linear friction force (N) beyond the viscous term, at velocity ``v_mps`` and input ``u_v``.

        Bidirectional (eq 22): ``-sign(u) b_diff v``; Stribeck (eqs 23-25): that term minus
        ``a1 (tanh(k1 v) - tanh(k2 v)) + a2 tanh(k3 v)``. Works on floats and numpy arrays.
        """
        import numpy as np

        if self.friction == "viscous":
            return 0.0 * v_mps
        f = -np.sign(u_v) * self.damping_diff_n_s_per_m * v_mps
        if self.friction == "stribeck":
            s = self.stribeck or STRIBECK
            f = f - (
                s.a1_n * (np.tanh(s.k1_s_per_m * v_mps) - np.tanh(s.k2_s_per_m * v_mps))
                + s.a2_n * np.tanh(s.k3_s_per_m * v_mps)
            )
        return f


def _from_model(
    name: str,
    model: ChannelModel,
    mass_kg: float,
    saturation: tuple[float, float],
    params: str,
    *,
    gravity_v: float = 0.0,
    body_mass_kg: float | None = None,
    friction: str = "viscous",
) -> ChannelParams:
    """Physical figures from a per-unit-mass identified model (C in mm/(s^2 V), b in 1/s)."""
    b_diff = 0.0
    b_ave = model.b
    if friction != "viscous":
        if model.b_pos is None or model.b_neg is None:
            raise InputError(f"{model.name}: no bidirectional damping figures for friction={friction!r}")
        b_ave = 0.5 * (model.b_pos + model.b_neg)
        b_diff = 0.5 * (model.b_pos - model.b_neg)
    return ChannelParams(
        name=name,
        mass_kg=mass_kg,
        force_per_volt_n=model.c_si * mass_kg,
        damping_n_s_per_m=b_ave * mass_kg,
        saturation_v=saturation,
        gravity_comp_v=gravity_v,
        body_mass_kg=mass_kg if body_mass_kg is None else body_mass_kg,
        friction=friction,
        damping_diff_n_s_per_m=b_diff * mass_kg,
        stribeck=STRIBECK if friction == "stribeck" else None,
        params=params,
        source=model.source,
    )


def platform_model(params: str = "identified") -> ChannelModel:
    """The per-unit-mass platform model of a parameter set (``"identified"`` or ``"walk-calibrated"``)."""
    choice(params, "params", PARAM_SETS)
    if params == "identified":
        return PLATFORM_IDENTIFIED
    from ..params import PLATFORM_WALK_CALIBRATED

    return PLATFORM_WALK_CALIBRATED


def channel_parameters(params: str = "identified", horizontal: str = "simple") -> dict[str, ChannelParams]:
    """Channel name (``platform``, ``rx``, ``lx``, ``rz``, ``lz``) -> :class:`ChannelParams` in SI.

    ``params`` picks the platform model (``"identified"``: G_pCL; ``"walk-calibrated"``: the grey-box walk
    fit). ``horizontal`` picks the horizontal-axis model of Table 5: ``"simple"`` (C = 2335, b = 4.14, the
    linear model the coupled analysis uses), ``"bidirectional"`` (eq 22) or ``"stribeck"`` (eqs 23-25).
    Both horizontal axes use the left axis' identified figures and its 47 kg fit mass (the seed models the
    axes as identical, 6.1); both verticals use eq 37 per unit mass with their own Table 1 masses, gravity
    compensation ``u_g`` of Table 6 and the shifted saturation of eq 32. The platform channel's fit mass is
    the total 792 kg (eq 8) and its ``body_mass_kg`` the 695 kg platform alone (Table 1).
    """
    choice(params, "params", PARAM_SETS)
    choice(horizontal, "horizontal", HORIZONTAL_MODELS)
    sat = (-SATURATION_V, SATURATION_V)
    p = platform_model(params)
    h_model = {"simple": HORIZONTAL_SIMPLE, "bidirectional": HORIZONTAL_BIDIRECTIONAL}.get(
        horizontal, HORIZONTAL_ADVANCED
    )
    h_friction = {"simple": "viscous"}.get(horizontal, horizontal)
    gc = GRAVITY_COMPENSATION
    out = {
        "platform": _from_model(
            "platform", p, p.mass_kg, sat, params, body_mass_kg=MASSES.platform_kg
        ),
    }
    for name in HORIZONTAL_AXES:
        out[name] = _from_model(name, h_model, h_model.mass_kg, sat, params, friction=h_friction)
    out["rz"] = _from_model(
        "rz", VERTICAL, MASSES.right_vertical_kg, gc.saturation_v("right"), params, gravity_v=gc.u_g_right_v
    )
    out["lz"] = _from_model(
        "lz", VERTICAL, MASSES.left_vertical_kg, gc.saturation_v("left"), params, gravity_v=gc.u_g_left_v
    )
    return out


def carried_mass_kg(axis: str) -> float:
    """Physical mass (kg, Table 1) that moves along x with horizontal axis ``axis`` (its carriage and the
    vertical axis riding on it): rx 20 + 30, lx 20 + 27. Used when the axis is locked to the platform."""
    choice(axis, "axis", HORIZONTAL_AXES)
    if axis == "rx":
        return MASSES.right_horizontal_kg + MASSES.right_vertical_kg
    return MASSES.left_horizontal_kg + MASSES.left_vertical_kg


def with_values(ch: ChannelParams, **changes) -> ChannelParams:
    """A copy of ``ch`` with some fields changed (validated: masses, C and b must stay positive, finite).

    An unknown field name raises InputError listing the valid ones."""
    if not isinstance(ch, ChannelParams):
        raise InputError(f"with_values: expected a ChannelParams, got {type(ch).__name__}")
    valid = [f.name for f in fields(ch)]
    unknown = sorted(set(changes) - set(valid))
    if unknown:
        raise InputError(f"{ch.name}: unknown field(s) {', '.join(unknown)}; valid: {', '.join(valid)}")
    out = replace(ch, **changes)
    for key in ("mass_kg", "force_per_volt_n", "damping_n_s_per_m"):
        val = getattr(out, key)
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0.0):
            raise InputError(f"{ch.name}.{key}: must be a positive finite number, got {val!r}")
    try:
        lo, hi = (float(v) for v in out.saturation_v)
    except (TypeError, ValueError):
        raise InputError(f"{ch.name}.saturation_v: expected (lo, hi) in V, got {out.saturation_v!r}") from None
    if not lo < hi:
        raise InputError(f"{ch.name}.saturation_v: need lo < hi, got {out.saturation_v}")
    return out
