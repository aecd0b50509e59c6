"""Fast fixed-step closed-loop simulator of the TFS linear-motion channels.

Every linear part of the loop -- the coupled plant (exact zero-order-hold discretisation), the sensors'
sample-and-hold at their own rates, the filtered derivatives, PD/PI laws, the alignment wiring (eqs 87-89 or
master-slave) and the decoupler's dynamics -- is composed once into one augmented discrete system per
sampling pattern (which sensors deliver a sample on a tick):

    psi_k   = H_p z_k + J_p [r_k; n_k]                 (controller commands, decoupler outputs, ...)
    nu_k    = static non-linearity(psi_k)                (saturation, inverted-decoupler loop, friction,
                                                          encoder quantisation, error-scheduled gain)
    z_{k+1} = Phi_p z_k + Gamma_p nu_k + Psi_p [r_k; n_k]

so each tick costs a handful of small matrix-vector products. One kernel implements that tick,
:func:`_kernel_loops`, written with explicit loops so that numba compiles it (cached on disk;
``TFS_KIN_NO_JIT=1`` runs the same function interpreted). The independent check is python-control: the tests
and ``benchmarks/bench_linear.py`` run the same saturated loop as a python-control interconnection
(:mod:`tfs_kin.control.peer`) and compare the trajectories.
Friction is evaluated at the start of each tick and held (the only non-exact part).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from ..dynamics.channels import HORIZONTAL_AXES, VERTICAL_AXES, channel_parameters
from ..dynamics.coupling import check_channels, mechanical_model, resolve_params, transfer_matrix
from ..errors import InputError, ModelError
from ..validation import choice, finite_array, finite_scalar
from . import decoupling as dec
from .gains import PD, LegacyPI, legacy_pi, seed_pd
from .sensors import sample_ticks

SCHEME_CODES = {"coupled": 0, "simplified": 1, "ideal": 1, "inverted": 2}
FRICTION_CODES = {"viscous": 0, "bidirectional": 1, "stribeck": 2}


def _kernel_loops(
    z0, pat, hm, jm, phi, jz, zu, zms, zf, zq, zs, he, je, eq, ms_, mq, cy, cv, hc, dk, doff, lo, hi,
    scheme, qstep, use_q, use_leg, lthr, lgain, fkind, bdiff, s_a1, s_k1, s_k2, s_a2, s_k3, use_f, use_ms,
):  # fmt: skip
    """One simulation (see the module docstring), with explicit loops and preallocated buffers: what numba
    compiles (no temporaries, no BLAS calls for these tiny matrices)."""
    n_t = pat.shape[0]
    n = lo.shape[0]
    nz = z0.shape[0]
    zs_out = np.empty((n_t, nz))
    us_out = np.empty((n_t, n))
    ms_out = np.empty((n_t, n))
    z = z0.copy()
    zn = np.empty(nz)
    dq = np.zeros(n)
    sched = np.zeros(n)
    f = np.zeros(n)
    m = np.empty(n)
    msat = np.empty(n)
    u = np.empty(n)
    a = np.empty(n)
    new = np.empty(n)
    y = np.empty(n)
    e = np.empty(n)
    inv_eye_minus = np.linalg.inv(np.eye(n) - doff)
    for k in range(n_t):
        p = pat[k]
        for i in range(nz):
            zs_out[k, i] = z[i]
        if use_q:
            for i in range(n):
                acc = 0.0
                for j in range(nz):
                    acc += cy[i, j] * z[j]
                y[i] = acc
                dq[i] = np.floor(acc / qstep + 0.5) * qstep - acc
        if use_leg:
            for i in range(n):
                acc = je[k, i]
                for j in range(nz):
                    acc += he[p, i, j] * z[j]
                for j in range(n):
                    acc += eq[p, i, j] * dq[j]
                e[i] = acc
                sched[i] = lgain[i] * acc if abs(acc) < lthr[i] else 0.0
        for i in range(n):
            acc = jm[k, i]
            for j in range(nz):
                acc += hm[p, i, j] * z[j]
            if use_q:
                for j in range(n):
                    acc += mq[p, i, j] * dq[j]
            if use_leg:
                for j in range(n):
                    acc += ms_[p, i, j] * sched[j]
            m[i] = acc
        if scheme == 0:
            for i in range(n):
                msat[i] = m[i]
                u[i] = min(max(m[i], lo[i]), hi[i])
        elif scheme == 1:
            for i in range(n):
                msat[i] = min(max(m[i], lo[i]), hi[i])
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += dk[i, j] * msat[j]
                for j in range(nz):
                    acc += hc[i, j] * z[j]
                u[i] = min(max(acc, lo[i]), hi[i])
        else:
            for i in range(n):
                msat[i] = m[i]
                acc = m[i]
                for j in range(nz):
                    acc += hc[i, j] * z[j]
                a[i] = acc
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += inv_eye_minus[i, j] * a[j]
                u[i] = acc
            for _ in range(200):
                diff = 0.0
                for i in range(n):
                    acc = a[i]
                    for j in range(n):
                        acc += doff[i, j] * u[j]
                    new[i] = min(max(acc, lo[i]), hi[i])
                    diff = max(diff, abs(new[i] - u[i]))
                for i in range(n):
                    u[i] = new[i]
                if diff <= 1e-13:
                    break
        if use_f:
            for i in range(n):
                if fkind[i] > 0:
                    vi = 0.0
                    for j in range(nz):
                        vi += cv[i, j] * z[j]
                    sg = 1.0 if u[i] > 0.0 else (-1.0 if u[i] < 0.0 else 0.0)
                    fi = -sg * bdiff[i] * vi
                    if fkind[i] == 2:
                        stri = s_a1[i] * (np.tanh(s_k1[i] * vi) - np.tanh(s_k2[i] * vi))
                        fi -= stri + s_a2[i] * np.tanh(s_k3[i] * vi)
                    f[i] = fi
        for i in range(n):
            us_out[k, i] = u[i]
            ms_out[k, i] = m[i]
        for i in range(nz):
            acc = jz[k, i]
            for j in range(nz):
                acc += phi[p, i, j] * z[j]
            for j in range(n):
                acc += zu[p, i, j] * u[j]
            if use_ms:
                for j in range(n):
                    acc += zms[i, j] * msat[j]
            if use_f:
                for j in range(n):
                    acc += zf[i, j] * f[j]
            if use_q:
                for j in range(n):
                    acc += zq[p, i, j] * dq[j]
            if use_leg:
                for j in range(n):
                    acc += zs[p, i, j] * sched[j]
            zn[i] = acc
        for i in range(nz):
            z[i] = zn[i]
    return zs_out, us_out, ms_out


_JIT = None


def _compiled():
    """The kernel, numba-compiled (cached on disk), or interpreted when ``TFS_KIN_NO_JIT=1``."""
    global _JIT
    if _JIT is None:
        if os.environ.get("TFS_KIN_NO_JIT", "") in ("1", "true", "yes"):
            _JIT = _kernel_loops
        else:
            import numba

            _JIT = numba.njit(cache=True)(_kernel_loops)
    return _JIT


@dataclass
class Alignment:
    """Alignment of a slave axis to a master axis (8.3).

    ``kind="sensor"``: sensor-driven independent control, the slave's error is the master's camera error plus
    the encoder difference, ``e_slave = e_master + x_master - x_slave`` (eqs 87-89), same PD gains.
    ``kind="master-slave"``: the slave gets the master's command plus a P loop on the encoder difference,
    ``u_slave = u_master + k_ms (x_master - x_slave)`` (Figure 71; feeding the master's command forward is
    our assumption -- a pure P slave would lag by ``v b / (C k_ms)``).
    """

    slave: str
    master: str
    kind: str = "sensor"
    k_ms_v_per_m: float = 100.0


@dataclass
class SimResult:
    """Closed-loop trajectories on the control ticks (SI)."""

    channels: tuple[str, ...]
    t: np.ndarray
    y: np.ndarray  # (N, n) channel positions (axes relative to the platform), m
    v: np.ndarray  # (N, n) channel velocities, m/s
    u: np.ndarray  # (N, n) applied voltages, V
    m: np.ndarray  # (N, n) controller commands before decoupling/saturation, V
    error: np.ndarray  # (N, n) true tracking errors r - S y, m
    reference: np.ndarray  # (N, n)
    saturation_v: np.ndarray  # (n, 2)
    info: dict = field(default_factory=dict)

    def channel(self, name: str) -> int:
        return self.channels.index(name)


class ClosedLoop:
    """Closed loop of the seed's linear-motion channels at ``dt`` (1 kHz default).

    Parameters
    ----------
    channels : subset of ``platform, rx, lx, rz, lz`` (any order).
    params : ``"identified"`` / ``"walk-calibrated"`` or a dict of ChannelParams (the plant).
    scheme : ``"coupled"`` (no decoupler), ``"simplified"``, ``"inverted"`` or ``"ideal"`` (8.2).
    horizontal : plant's horizontal friction model, ``"simple"``, ``"bidirectional"`` or ``"stribeck"``
        (the decoupler is always designed on the linear model of ``design_params``, as in the seed).
    controller : ``"pd"`` (seed gains, filtered derivative) or ``"legacy-pi"``; ``gains`` overrides per channel
        with :class:`PD` / :class:`LegacyPI` objects.
    sensor_rate_hz : per-channel rate of the error measurement (``None`` = every tick), e.g. laser 50 Hz for the
        platform, camera 60 Hz for the axes; the held sample is used until the next (ZOH).
    noise_std_m, quantization_m : Gaussian noise on each error sample (per channel, m) and encoder
        resolution (m, 0 = exact) used where encoders enter the control law.
    ground_reference : ``True``: references are ground-frame positions of what each channel must follow and
        the axes' measured error includes the platform's motion (camera, eq 88); ``False``: each channel's
        error is ``r_i - y_i`` (encoder-referenced, as in the seed's uncoupled tests).
    alignment : list of :class:`Alignment`.
    label : name recorded as the parameter set when ``params`` is a dict.
    """

    def __init__(
        self,
        channels,
        params="identified",
        scheme: str = "coupled",
        *,
        dt: float = 1e-3,
        horizontal: str = "simple",
        design_params=None,
        controller: str = "pd",
        gains: dict | None = None,
        sensor_rate_hz: dict | None = None,
        noise_std_m: dict | None = None,
        quantization_m: float = 0.0,
        ground_reference: bool = True,
        alignment: list[Alignment] | None = None,
        seed: int = 0,
        label: str | None = None,
    ):
        self.channels = check_channels(channels)
        self.scheme = choice(scheme, "scheme", dec.SCHEMES)
        self.dt = finite_scalar(dt, "dt", positive=True)
        self.controller = choice(controller, "controller", ("pd", "legacy-pi"))
        self.quantization_m = finite_scalar(quantization_m, "quantization_m", nonnegative=True)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed: expected a non-negative integer, got {seed!r}")
        self.seed = int(seed)
        if isinstance(params, str):
            self.params_name = params
            plant_params = channel_parameters(params, horizontal)
            design = channel_parameters(params) if design_params is None else resolve_params(design_params)
        else:
            self.params_name = "custom" if label is None else str(label)
            plant_params = resolve_params(params)
            design = plant_params if design_params is None else resolve_params(design_params)
        self.plant_params = plant_params
        self.design_params = design
        self.ground_reference = bool(ground_reference)
        self.alignment = list(alignment or [])
        self.sensor_rate_hz = dict(sensor_rate_hz or {})
        self.noise_std_m = dict(noise_std_m or {})
        for d, what in ((self.sensor_rate_hz, "sensor_rate_hz"), (self.noise_std_m, "noise_std_m")):
            for key, val in d.items():
                if key not in self.channels:
                    raise InputError(f"{what}: {key!r} is not one of the loop's channels {self.channels}")
                if val is None and what == "sensor_rate_hz":
                    continue
                d[key] = finite_scalar(val, f"{what}[{key!r}]", positive=what == "sensor_rate_hz",
                                       nonnegative=what == "noise_std_m")  # fmt: skip
        self.gains = {}
        for ch in self.channels:
            g = (gains or {}).get(ch)
            if g is None:
                g = seed_pd(ch) if self.controller == "pd" else legacy_pi(ch)
            if not isinstance(g, (PD, LegacyPI)):
                raise InputError(f"gains[{ch!r}]: expected a PD or LegacyPI, got {type(g).__name__}")
            self.gains[ch] = g
        self._build()

    # ---------------------------------------------------------------------------------------------------
    def _build(self):
        chans, n, dt = self.channels, len(self.channels), self.dt
        mm = mechanical_model(chans, self.plant_params)
        plant = mm.state_space()
        ad, bd, _, _, _ = signal.cont2discrete((plant.A, plant.B, plant.C, plant.D), dt, method="zoh")
        # friction force (N) enters like T^-1 applied force: B_f = B T^-1
        bf_c = plant.B @ np.linalg.inv(mm.input_matrix)
        _, bfd, _, _, _ = signal.cont2discrete((plant.A, bf_c, plant.C, plant.D[:, :n] * 0), dt, method="zoh")
        nx = 2 * n
        # decoupler
        self._rho = 0.0
        if self.scheme in ("simplified", "inverted"):
            g = transfer_matrix(chans, self.design_params)
            real = dec.simplified(g) if self.scheme == "simplified" else dec.inverted_offdiagonal(g)
        elif self.scheme == "ideal":
            real = dec.ideal(mechanical_model(chans, self.design_params))
        else:
            real = dec.Realisation(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), np.eye(n))
        real_d = real.discretize(dt)
        nxi = real_d.a.shape[0]
        if self.scheme == "inverted":
            self._rho = dec.check_well_posed(real_d.d)
        # sampling, alignment, gains
        rates = [self.sensor_rate_hz.get(ch) for ch in chans]
        tf = np.array([getattr(self.gains[c], "tf_s", 0.0) for c in chans])
        period = np.array([dt if r is None or r * dt >= 1.0 else 1.0 / r for r in rates])
        a_f, c_f = tf / (tf + period), 1.0 / (tf + period)
        a_y, c_y = tf / (tf + dt), 1.0 / (tf + dt)
        kp = np.array([self.gains[c].kp_v_per_m for c in chans])
        kd = np.array([getattr(self.gains[c], "kd_v_s_per_m", 0.0) for c in chans])
        ki = np.array([getattr(self.gains[c], "ki_v_per_m_s", 0.0) for c in chans])
        s_mat = np.eye(n)
        if self.ground_reference and "platform" in chans:
            ip = chans.index("platform")
            for i, c in enumerate(chans):
                if c in HORIZONTAL_AXES:
                    s_mat[i, ip] = 1.0
        ps, py = np.eye(n), np.zeros((n, n))
        lmat, kms = np.eye(n), np.zeros((n, n))
        for al in self.alignment:
            if al.slave not in chans or al.master not in chans or al.slave == al.master:
                raise InputError(f"alignment {al.slave}<-{al.master}: both must be distinct loop channels")
            pair = {al.slave, al.master}
            if not (pair <= set(HORIZONTAL_AXES) or pair <= set(VERTICAL_AXES)):
                raise InputError(f"alignment {al.slave}<-{al.master}: pair two horizontal or two vertical axes")
            choice(al.kind, "alignment kind", ("sensor", "master-slave"))
            finite_scalar(al.k_ms_v_per_m, "alignment k_ms_v_per_m", nonnegative=True)
            i, j = chans.index(al.slave), chans.index(al.master)
            if al.kind == "sensor":
                ps[i, :] = 0.0
                ps[i, j] = 1.0
                py[i, j], py[i, i] = 1.0, -1.0
            else:
                lmat[i, :] = 0.0
                lmat[i, j] = 1.0
                kms[i, j], kms[i, i] = al.k_ms_v_per_m, -al.k_ms_v_per_m
        # column layout of w = [z | r | noise | dq | sched]
        o_x, o_h, o_d, o_yp, o_dy, o_i, o_xi = 0, nx, nx + n, nx + 2 * n, nx + 3 * n, nx + 4 * n, nx + 5 * n
        nz = nx + 5 * n + nxi
        o_r, o_n, o_q, o_s = nz, nz + n, nz + 2 * n, nz + 3 * n
        nw = nz + 4 * n

        def cols(off, size=n):
            e = np.zeros((size, nw))
            e[:, off : off + size] = np.eye(size)
            return e

        cy = np.zeros((n, nw))
        cy[:, o_x : o_x + nx : 2] = np.eye(n)
        cv = np.zeros((n, nw))
        cv[:, o_x + 1 : o_x + nx : 2] = np.eye(n)
        e_h, e_d, e_yp, e_dy, e_i = cols(o_h), cols(o_d), cols(o_yp), cols(o_dy), cols(o_i)
        e_r, e_n, e_q, e_s = cols(o_r), cols(o_n), cols(o_q), cols(o_s)
        e_xi = cols(o_xi, nxi)
        e_x = cols(o_x, nx)
        self._layout = dict(nx=nx, nz=nz, nw=nw, o_r=o_r, o_n=o_n, o_q=o_q, o_s=o_s, nxi=nxi)
        # state blocks that influence nothing are dropped from the kernel (encoder memory without
        # encoder terms in the law, integrators without integral gain)
        live = np.ones(nz, dtype=bool)
        if not (np.any(py) or np.any(kms)):
            live[o_yp : o_yp + 2 * n] = False
        if not np.any(ki):
            live[o_i : o_i + n] = False
        self._live = np.nonzero(live)[0]
        self._pieces = dict(
            cy=cy, cv=cv, e_h=e_h, e_d=e_d, e_yp=e_yp, e_dy=e_dy, e_i=e_i, e_r=e_r, e_n=e_n, e_q=e_q, e_s=e_s,
            e_xi=e_xi, e_x=e_x, s_mat=s_mat, a_f=a_f, c_f=c_f, a_y=a_y, c_y=c_y, kp=kp, kd=kd, ki=ki, ps=ps,
            py=py, lmat=lmat, kms=kms, ad=ad, bd=bd, bfd=bfd, real=real_d,
        )  # fmt: skip
        self._rates = rates
        lo = np.array([self.plant_params[c].saturation_v[0] for c in chans])
        hi = np.array([self.plant_params[c].saturation_v[1] for c in chans])
        self._lo, self._hi = lo, hi
        fk = np.array([FRICTION_CODES[self.plant_params[c].friction] for c in chans], dtype=np.int64)
        self._fkind = fk
        self._bdiff = np.array([self.plant_params[c].damping_diff_n_s_per_m for c in chans])
        st = [self.plant_params[c].stribeck for c in chans]
        self._stri = [
            np.array([getattr(s, key, 0.0) if s is not None else 0.0 for s in st])
            for key in ("a1_n", "k1_s_per_m", "k2_s_per_m", "a2_n", "k3_s_per_m")
        ]
        leg = [isinstance(self.gains[c], LegacyPI) for c in chans]
        self._use_leg = any(leg)
        self._lthr = np.array([getattr(self.gains[c], "threshold_m", 0.0) for c in chans])
        self._lgain = np.array(
            [self.gains[c].kp_v_per_m * (self.gains[c].low_error_scale - 1.0) if leg[i] else 0.0
             for i, c in enumerate(chans)]
        )  # fmt: skip
        self._pattern_cache: dict[bytes, tuple] = {}

    def _pattern_matrices(self, sigma: np.ndarray):
        """(H_m, J_m, Phi+, H_e, J_e) rows over w for one sampling pattern ``sigma`` (bool per channel)."""
        key = sigma.tobytes()
        if key in self._pattern_cache:
            return self._pattern_cache[key]
        P = self._pieces
        L = self._layout
        n = len(self.channels)
        sg = np.diag(sigma.astype(float))
        eye = np.eye(n)
        y = P["cy"]
        yq = y + P["e_q"]
        raw = P["e_r"] - P["s_mat"] @ y + P["e_n"]
        es = (eye - sg) @ P["e_h"] + sg @ raw
        ds = (eye - sg) @ P["e_d"] + sg @ (np.diag(P["a_f"]) @ P["e_d"] + np.diag(P["c_f"]) @ (raw - P["e_h"]))
        dyn = np.diag(P["a_y"]) @ P["e_dy"] + np.diag(P["c_y"]) @ (yq - P["e_yp"])
        e = P["ps"] @ es + P["py"] @ yq
        dd = P["ps"] @ ds + P["py"] @ dyn
        mraw = np.diag(P["kp"]) @ e + np.diag(P["kd"]) @ dd + np.diag(P["ki"]) @ P["e_i"] + P["e_s"]
        m = P["lmat"] @ mraw + P["kms"] @ yq
        real = P["real"]
        nxt = np.vstack(
            [
                P["ad"] @ P["e_x"],
                es,
                ds,
                yq,
                dyn,
                P["e_i"] + self.dt * e,
                real.a @ P["e_xi"] if L["nxi"] else np.zeros((0, L["nw"])),
            ]
        )
        out = (m, nxt, e)
        self._pattern_cache[key] = out
        return out

    # ---------------------------------------------------------------------------------------------------
    def simulate(self, reference, x0=None) -> SimResult:
        """Run the loop on ``reference`` ((N, n) m on the control ticks, channel order; ground-frame targets
        when ``ground_reference``). ``x0``: initial channel positions (n,) (default: the first reference
        sample mapped to channel coordinates, i.e. starting on target at rest)."""
        r = finite_array(reference, "reference", (None, len(self.channels)))
        n_t, n = r.shape
        if n_t < 2:
            raise InputError("reference: need at least 2 samples")
        P, L = self._pieces, self._layout
        nz, nx = L["nz"], L["nx"]
        masks = np.stack([sample_ticks(n_t, self.dt, rate) for rate in self._rates], axis=1)
        codes = masks.astype(np.int64) @ (np.int64(1) << np.arange(n, dtype=np.int64))
        if np.all(codes == codes[0]):
            ucodes, pat = codes[:1], np.zeros(n_t, dtype=np.int64)
        else:
            ucodes, pat = np.unique(codes, return_inverse=True)
        pat = pat.reshape(-1).astype(np.int64)
        keys = ((ucodes[:, None] >> np.arange(n)) & 1).astype(bool)
        rng = np.random.default_rng(self.seed)
        std = np.array([self.noise_std_m.get(c, 0.0) for c in self.channels])
        noise = rng.standard_normal((n_t, n)) * std if np.any(std > 0) else np.zeros((n_t, n))
        rn = np.hstack([r, noise])
        o_r, o_q, o_s = L["o_r"], L["o_q"], L["o_s"]
        hm, phi, he, je, mq, ms_, zq, zs = [], [], [], [], [], [], [], []
        lv = self._live
        jm, jz = np.empty((n_t, n)), np.empty((n_t, lv.size))
        je_arr = np.zeros((n_t, n))
        zu_l = []
        bd_full = np.zeros((nz, n))
        bd_full[:nx] = P["bd"]
        real = P["real"]
        zms = np.zeros((nz, n))
        if self.scheme in ("simplified", "ideal") and L["nxi"]:
            zms[nz - L["nxi"] :] = real.b
        for p_idx, sigma in enumerate(keys):
            m_rows, nxt, e_rows = self._pattern_matrices(np.asarray(sigma))
            sel = slice(None) if len(keys) == 1 else pat == p_idx
            rs = rn if len(keys) == 1 else rn[sel]
            hm.append(m_rows[:, :nz])
            phi.append(nxt[:, :nz])
            # (contiguous copies of the small matrices: numpy's matmul is ~50x slower on strided operands)
            jm[sel] = rs @ np.ascontiguousarray(m_rows[:, o_r:o_q].T)
            jz[sel] = rs @ np.ascontiguousarray(nxt[lv, o_r:o_q].T)
            if self._use_leg:
                je_arr[sel] = rs @ np.ascontiguousarray(e_rows[:, o_r:o_q].T)
            he.append(e_rows[:, :nz])
            eq_rows = e_rows[:, o_q:o_s]
            je.append(eq_rows)
            mq.append(m_rows[:, o_q:o_s])
            ms_.append(m_rows[:, o_s:])
            zq.append(nxt[:, o_q:o_s])
            zs.append(nxt[:, o_s:])
            zu = bd_full.copy()
            if self.scheme == "inverted" and L["nxi"]:
                zu[nz - L["nxi"] :] = real.b
            zu_l.append(zu)
        zf = np.zeros((nz, n))
        zf[:nx] = P["bfd"]
        hc = np.zeros((n, nz))
        if L["nxi"]:
            hc[:, nz - L["nxi"] :] = real.c
        dk = real.d if self.scheme in ("simplified", "ideal") else np.eye(n)
        doff = real.d if self.scheme == "inverted" else np.zeros((n, n))
        # initial state: at rest on the first reference
        z0 = np.zeros(nz)
        q0 = self._initial_positions(r[0]) if x0 is None else finite_array(x0, "x0", (n,))
        z0[0:nx:2] = q0
        z0[L["nx"] : L["nx"] + n] = r[0] - P["s_mat"] @ q0  # held error sample
        z0[L["nx"] + 2 * n : L["nx"] + 3 * n] = q0  # previous encoder reading
        use_q = self.quantization_m > 0.0
        use_f = bool(np.any(self._fkind > 0))
        kern = _compiled()
        c3 = lambda lst, rows=False, cols=False: np.ascontiguousarray(  # noqa: E731
            np.stack(lst)[:, lv if rows else slice(None)][:, :, lv if cols else slice(None)]
        )
        c2 = lambda a, rows=False, cols=False: np.ascontiguousarray(  # noqa: E731
            a[lv if rows else slice(None)][:, lv if cols else slice(None)]
        )
        use_ms = bool(np.any(zms))
        zs_out, u, m = kern(
            z0[lv], pat, c3(hm, cols=True), np.ascontiguousarray(jm), c3(phi, rows=True, cols=True),
            jz, c3(zu_l, rows=True), c2(zms, rows=True), c2(zf, rows=True),
            c3(zq, rows=True), c3(zs, rows=True), c3(he, cols=True), np.ascontiguousarray(je_arr), c3(je),
            c3(ms_), c3(mq), c2(P["cy"][:, :nz], cols=True), c2(P["cv"][:, :nz], cols=True),
            c2(hc, cols=True), np.ascontiguousarray(dk), np.ascontiguousarray(doff), self._lo, self._hi,
            SCHEME_CODES[self.scheme], max(self.quantization_m, 1e-300), use_q, self._use_leg, self._lthr,
            self._lgain, self._fkind, self._bdiff, *self._stri, use_f, use_ms,
        )  # fmt: skip
        y = zs_out[:, 0:nx:2]
        v = zs_out[:, 1:nx:2]
        err = r - y @ np.ascontiguousarray(P["s_mat"].T)
        t = np.arange(n_t) * self.dt
        sat = np.stack([self._lo, self._hi], axis=1)
        info = {
            "scheme": self.scheme,
            "params": self.params_name,
            "controller": self.controller,
            "patterns": len(keys),
            "inverted_loop_gain": self._rho,
            "jit": kern is not _kernel_loops,
            "output_map": P["s_mat"],  # S: error = reference - y S^T (used to re-evaluate braked runs)
        }
        return SimResult(self.channels, t, y, v, u, m, err, r, sat, info)

    def _initial_positions(self, r0: np.ndarray) -> np.ndarray:
        """Channel coordinates that put every channel on its first reference (inverse of ``S``)."""
        return np.linalg.solve(self._pieces["s_mat"], r0)


def closed_loop_matrices(loop: ClosedLoop):
    """Unsaturated closed-loop discrete matrices (Phi, B_r) with every sensor sampling each tick (tests)."""
    if loop.scheme != "coupled":
        raise ModelError("closed_loop_matrices: only the coupled scheme is linear without saturation")
    n = len(loop.channels)
    m_rows, nxt, _ = loop._pattern_matrices(np.ones(n, dtype=bool))
    L, P = loop._layout, loop._pieces
    nz, nx = L["nz"], L["nx"]
    bd_full = np.zeros((nz, n))
    bd_full[:nx] = P["bd"]
    phi = nxt[:, :nz] + bd_full @ m_rows[:, :nz]
    br = nxt[:, L["o_r"] : L["o_r"] + n] + bd_full @ m_rows[:, L["o_r"] : L["o_r"] + n]
    return phi, br
