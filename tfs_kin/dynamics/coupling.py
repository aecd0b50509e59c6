"""Coupled linear-motion model of the TFS from its equations of motion (seed eqs 39-45, 8.1).

Generalised coordinates, one per channel: the platform's position ``x_p`` (ground frame), each horizontal
axis' position relative to the platform ``x_a/p`` and each vertical axis' height. Newton on each axis body,
``m_a (x_p'' + x_a/p'') + b_a x_a/p' = C_a u_a`` (eq 43), and on the platform body,
``m_p x_p'' + b_p x_p' = C_p u_p - C_a u_a + b_a x_a/p'`` (eq 41), sum to the Lagrangian form

    M q'' + D q' = T u,   M = [[m_p + sum m_a, m_a ...], [m_a, m_a], ...],  D = diag(b_i),  T = diag(C_i)

(the axis motor and damper are internal forces between platform and axis, so they act on ``x_a/p`` only).
Vertical axes move along z and have no mass-matrix entry with the x coordinates, so they do not couple
(Table 7). A horizontal axis *not* in the channel set is locked to the platform: its carried mass is added
to the platform body. The state space is ``x = [q_1, q_1', q_2, q_2', ...]`` (the seed's ordering, eq 45),
``y = q`` (m) and ``u`` the amplifier voltages (V).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..errors import InputError, ModelError
from .channels import (
    CHANNELS,
    HORIZONTAL_AXES,
    VERTICAL_AXES,
    ChannelParams,
    carried_mass_kg,
    channel_parameters,
)


@dataclass(frozen=True)
class MechanicalModel:
    """``M q'' + D q' = T u`` over the channel coordinates (SI: kg, N s/m, N/V)."""

    channels: tuple[str, ...]
    mass_matrix: np.ndarray
    damping: np.ndarray
    input_matrix: np.ndarray
    params: dict

    @property
    def n(self) -> int:
        return len(self.channels)

    def state_space(self) -> signal.StateSpace:
        """Continuous state space with interleaved state ``[q_1, q_1', ...]``, ``y = q``, ``u`` in V."""
        n = self.n
        minv = np.linalg.inv(self.mass_matrix)
        a = np.zeros((2 * n, 2 * n))
        b = np.zeros((2 * n, n))
        c = np.zeros((n, 2 * n))
        a[0::2, 1::2] = np.eye(n)
        a[1::2, 1::2] = -minv @ self.damping
        b[1::2, :] = minv @ self.input_matrix
        c[:, 0::2] = np.eye(n)
        return signal.StateSpace(a, b, c, np.zeros((n, n)))


def resolve_params(params) -> dict[str, ChannelParams]:
    """``params`` as a channel -> :class:`ChannelParams` dict (a parameter-set name or such a dict)."""
    if isinstance(params, str):
        return channel_parameters(params)
    if isinstance(params, dict):
        return params
    raise InputError(f"params: expected a parameter-set name or a dict of ChannelParams, got {type(params)}")


def check_channels(channels) -> tuple[str, ...]:
    """Validated, ordered tuple of channel names (non-empty subset of platform, rx, lx, rz, lz)."""
    if isinstance(channels, str):
        channels = [channels]
    out = tuple(channels)
    if not out:
        raise InputError("channels: need at least one channel")
    for ch in out:
        if ch not in CHANNELS:
            raise ModelError(f"channels: unknown channel {ch!r} (choose from {', '.join(CHANNELS)})")
    if len(set(out)) != len(out):
        raise InputError(f"channels: repeated names in {out}")
    return out


def mechanical_model(channels, params="identified") -> MechanicalModel:
    """Mass, damping and input matrices of the coupled model over ``channels`` (order kept).

    The platform body mass is ``params['platform'].body_mass_kg`` (695 kg, Table 1) plus the carried mass of
    every horizontal axis outside ``channels`` (locked to the platform); each horizontal axis in ``channels``
    contributes its ``mass_kg`` to the platform row (x_p'' accelerates it too) and the coupling entries.
    """
    chans = check_channels(channels)
    p = resolve_params(params)
    n = len(chans)
    m = np.zeros((n, n))
    d = np.zeros((n, n))
    t = np.zeros((n, n))
    for i, name in enumerate(chans):
        ch = p[name]
        d[i, i] = ch.damping_n_s_per_m
        t[i, i] = ch.force_per_volt_n
        m[i, i] = ch.mass_kg
    if "platform" in chans:
        ip = chans.index("platform")
        plat = p["platform"]
        body = plat.body_mass_kg if plat.body_mass_kg is not None else plat.mass_kg
        body += sum(carried_mass_kg(a) for a in HORIZONTAL_AXES if a not in chans)
        m[ip, ip] = body
        for i, name in enumerate(chans):
            if name in HORIZONTAL_AXES:
                m[ip, ip] += p[name].mass_kg
                m[ip, i] = m[i, ip] = p[name].mass_kg
    for name in VERTICAL_AXES:
        if name in chans:
            i = chans.index(name)
            if np.any(m[i, np.arange(n) != i]):  # pragma: no cover - structural invariant
                raise ModelError("vertical axes must not couple with x coordinates")
    return MechanicalModel(chans, m, d, t, p)


def coupled_state_space(channels, params="identified") -> signal.StateSpace:
    """Coupled continuous-time state space of ``channels`` (SPEC section 11).

    ``params``: ``"identified"`` / ``"walk-calibrated"`` or a dict of :class:`ChannelParams`. Returns a
    :class:`scipy.signal.StateSpace` with ``A, B, C, D``: state ``[q_1, q_1', q_2, q_2', ...]``, outputs the
    channel positions in m (axes relative to the platform), inputs the amplifier voltages in V, in the order
    given. Derived from eqs 41/43 as ``x' = [[0, I], [0, -M^-1 D]] x + [[0], [M^-1 T]] u``.
    """
    return mechanical_model(channels, params).state_space()


# ---------------------------------------------------------------------------------------------------------
# Transfer-function views
# ---------------------------------------------------------------------------------------------------------
def _trim(p: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Drop leading coefficients that are negligible relative to the largest (numerical zeros)."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    scale = np.max(np.abs(p)) if p.size else 0.0
    if scale == 0.0:
        return np.zeros(1)
    nz = np.nonzero(np.abs(p) > tol * scale)[0]
    return p[nz[0] :]


def cancel_s_powers(num, den, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Cancel the common powers of ``s`` of ``num/den`` (numerically zero trailing coefficients, relative
    ``tol``) and normalise ``den`` monic. Keeps every other common factor (the seed's printed form)."""
    num = _trim(num)
    den = _trim(den)
    if not np.any(num):
        return np.zeros(1), np.ones(1)

    def lowest(p):
        scale = np.max(np.abs(p))
        k = 0
        while k < p.size - 1 and abs(p[p.size - 1 - k]) <= tol * scale:
            k += 1
        return k

    k = min(lowest(num), lowest(den))
    if k:
        num, den = num[:-k], den[:-k]
    return num / den[0], den / den[0]


def cancel_common_roots(num, den, rtol: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """Minimal SISO form of ``num/den``: cancel common roots and normalise ``den`` monic.

    Powers of ``s`` are cancelled exactly first (:func:`cancel_s_powers`); other roots are matched greedily
    with tolerance ``rtol * max(1, |r|)`` (repeated physical roots, e.g. identical axes, are found by
    ``np.roots`` only to ~sqrt(eps)). Hand-written because scipy has no ``minreal``; degrees here are <= 10.
    A zero numerator gives ``(0, 1)``.
    """
    num, den = cancel_s_powers(num, den)
    if not np.any(num):
        return num, den
    zn = list(np.roots(num))
    zd = list(np.roots(den))
    keep_n = []
    for z in zn:
        j = next((k for k, p in enumerate(zd) if abs(z - p) <= rtol * max(1.0, abs(p))), None)
        if j is None:
            keep_n.append(z)
        else:
            zd.pop(j)
    gain = num[0] / den[0]
    new_num = gain * np.real(np.poly(keep_n)) if keep_n else np.array([gain])
    new_den = np.real(np.poly(zd)) if zd else np.ones(1)
    return np.atleast_1d(new_num), np.atleast_1d(new_den)


@dataclass(frozen=True)
class TransferMatrix:
    """``G(s)`` with entries ``num[i][j] / den[i][j]`` (polynomials, highest power first).

    Entries are in the seed's form: each coupled block (the x-coupled platform/horizontal channels, and each
    vertical alone) over its common characteristic polynomial, with only common powers of ``s`` cancelled;
    :meth:`minimal` gives lowest terms. Units follow the state space (m/V) unless :meth:`scaled`.
    """

    channels: tuple[str, ...]
    num: tuple
    den: tuple

    def entry(self, out: str, inp: str, minimal: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) of the transfer function from input channel ``inp`` to output channel ``out``."""
        i, j = self.channels.index(out), self.channels.index(inp)
        if minimal:
            return cancel_common_roots(self.num[i][j], self.den[i][j])
        return self.num[i][j], self.den[i][j]

    def tf(self, out: str, inp: str, minimal: bool = False) -> signal.TransferFunction:
        """The entry as a :class:`scipy.signal.TransferFunction`."""
        return signal.TransferFunction(*self.entry(out, inp, minimal))

    def scaled(self, factor: float) -> TransferMatrix:
        """All numerators multiplied by ``factor`` (e.g. 1000 for mm/V, the seed's units)."""
        num = tuple(tuple(factor * n for n in row) for row in self.num)
        return TransferMatrix(self.channels, num, self.den)

    def evaluate(self, s: complex) -> np.ndarray:
        """``G(s)`` as a complex matrix."""
        n = len(self.channels)
        out = np.zeros((n, n), dtype=complex)
        for i in range(n):
            for j in range(n):
                out[i, j] = np.polyval(self.num[i][j], s) / np.polyval(self.den[i][j], s)
        return out


def coupled_blocks(mm: MechanicalModel) -> list[list[int]]:
    """Index groups of channels that couple through the mass/damping matrices (connected components)."""
    n = mm.n
    link = (np.abs(mm.mass_matrix) + np.abs(mm.damping)) > 0
    seen: set[int] = set()
    blocks = []
    for i in range(n):
        if i in seen:
            continue
        stack, comp = [i], []
        while stack:
            k = stack.pop()
            if k in seen:
                continue
            seen.add(k)
            comp.append(k)
            stack.extend(j for j in range(n) if link[k, j] and j not in seen)
        blocks.append(sorted(comp))
    return blocks


def transfer_matrix(channels, params="identified") -> TransferMatrix:
    """Transfer-function view ``y = G(s) u`` of :func:`coupled_state_space`.

    Per coupled block, ``scipy.signal.ss2tf`` on that block's state space gives every entry over the block's
    characteristic polynomial; common powers of ``s`` are cancelled; entries between blocks are exactly 0.
    """
    mm = mechanical_model(channels, params)
    n = mm.n
    num = [[np.zeros(1)] * n for _ in range(n)]
    den = [[np.ones(1)] * n for _ in range(n)]
    for blk in coupled_blocks(mm):
        sub = MechanicalModel(
            tuple(mm.channels[k] for k in blk),
            mm.mass_matrix[np.ix_(blk, blk)],
            mm.damping[np.ix_(blk, blk)],
            mm.input_matrix[np.ix_(blk, blk)],
            mm.params,
        ).state_space()
        for jj, j in enumerate(blk):
            nj, dj = signal.ss2tf(sub.A, sub.B, sub.C, sub.D, input=jj)
            for ii, i in enumerate(blk):
                num[i][j], den[i][j] = cancel_s_powers(nj[ii], dj)
    return TransferMatrix(mm.channels, tuple(tuple(r) for r in num), tuple(tuple(r) for r in den))


def common_denominator_tito(params="identified", axis: str = "lx") -> dict:
    """Closed-form TITO (platform + one horizontal axis) coefficients of SPEC section 3 (per unit, mm/V).

    ``y_p/u_p = (C_p/m_p)(s + b_a/m_a) / (s D)``, ``y_a/u_a = (C_a/m_a)((1+zeta) s + b_p/m_p) / (s D)``,
    ``D = s^2 + ((1+zeta) b_a/m_a + b_p/m_p) s + b_a b_p / (m_a m_p)``, ``zeta = m_a/m_p``. Used by tests to check
    the state-space derivation against the first-principles algebra.
    """
    mm = mechanical_model(["platform", axis], params)
    m_a = mm.mass_matrix[1, 1]
    m_p = mm.mass_matrix[0, 0] - m_a
    cp, ca = mm.input_matrix[0, 0], mm.input_matrix[1, 1]
    bp, ba = mm.damping[0, 0], mm.damping[1, 1]
    zeta = m_a / m_p
    return {
        "m_p": m_p,
        "m_a": m_a,
        "zeta": zeta,
        "den": np.array([1.0, (1 + zeta) * ba / m_a + bp / m_p, ba * bp / (m_a * m_p)]),
        "g11_num_mm": 1e3 * (cp / m_p) * np.array([1.0, ba / m_a]),
        "g22_num_mm": 1e3 * (ca / m_a) * np.array([1.0 + zeta, bp / m_p]),
    }
