"""The compiled closed-loop simulator's independent reference: the same loop built in python-control.

:func:`python_control_loop` rebuilds a :class:`~tfs_kin.control.ClosedLoop` of the seed's PD law (every sensor
sampled each tick, no decoupler, no friction, no alignment wiring) as a python-control discrete-time
interconnection of three blocks: the coupled plant of :func:`~tfs_kin.dynamics.coupled_state_space` discretised
with a zero-order hold (``scipy.signal.cont2discrete``), the filtered-derivative PD per channel, and the
saturation. :func:`python_control_response` simulates it with ``control.input_output_response``. The tests
compare the two simulators on a saturated five-channel walk and the benchmark times them; python-control is an
optional dependency (the ``bench`` extra), imported only here.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from ..dynamics import coupled_state_space
from ..errors import InputError


def python_control_loop(loop):
    """The saturated PD loop of ``loop`` (a coupled-scheme :class:`ClosedLoop`) as a python-control system.

    Inputs ``r0..r{n-1}`` (references, m), outputs ``y0..y{n-1}`` (channel positions, m). Per channel ``i``
    with error ``e = r - y_m`` the PD with filtered derivative is ``d_k = a d_{k-1} + c (e_k - e_{k-1})``,
    ``m_k = k_p e_k + k_d d_k``, and the plant gets ``u = clip(m, u_lo, u_hi)`` (V).
    """
    import control as ct

    if loop.scheme != "coupled":
        raise InputError(f"python_control_loop: only the coupled scheme is built, got {loop.scheme!r}")
    dt = loop.dt
    chans = list(loop.channels)
    n = len(chans)
    ss = coupled_state_space(chans, loop.plant_params)
    ad, bd, cd, _, _ = signal.cont2discrete((ss.A, ss.B, ss.C, ss.D), dt, method="zoh")
    p = loop._pieces
    s_mat = p["s_mat"]

    def names(prefix):
        return [f"{prefix}{i}" for i in range(n)]

    plant = ct.ss(ad, bd, np.vstack([cd, s_mat @ cd]), np.zeros((2 * n, n)), dt=dt, inputs=names("u"),
                  outputs=names("y") + names("ym"), name="plant")  # fmt: skip
    a, c, kp, kd = p["a_f"], p["c_f"], p["kp"], p["kd"]
    # controller states [h (last error), d (filtered derivative)]
    A = np.block([[np.zeros((n, n)), np.zeros((n, n))], [-np.diag(c), np.diag(a)]])
    Be = np.vstack([np.eye(n), np.diag(c)])
    C = np.hstack([-np.diag(kd * c), np.diag(kd * a)])
    De = np.diag(kp + kd * c)
    ctrl = ct.ss(A, np.hstack([Be, -Be]), C, np.hstack([De, -De]), dt=dt, inputs=names("r") + names("ym"),
                 outputs=names("m"), name="ctrl")  # fmt: skip
    lo, hi = loop._lo, loop._hi
    sat = ct.nlsys(None, lambda t, x, u, params: np.clip(u, lo, hi), inputs=names("m"), outputs=names("u"),
                   dt=dt, name="sat")  # fmt: skip
    conns = [[f"ctrl.ym{i}", f"plant.ym{i}"] for i in range(n)]
    conns += [[f"sat.m{i}", f"ctrl.m{i}"] for i in range(n)]
    conns += [[f"plant.u{i}", f"sat.u{i}"] for i in range(n)]
    return ct.interconnect([plant, ctrl, sat], connections=conns, inplist=[f"ctrl.r{i}" for i in range(n)],
                           outlist=[f"plant.y{i}" for i in range(n)])  # fmt: skip


def python_control_response(sys, r, dt: float) -> np.ndarray:
    """Channel positions (N, n) of ``sys`` (from :func:`python_control_loop`, at rest) for references ``r``
    ((N, n), m, one row per tick of ``dt`` s), by ``control.input_output_response``."""
    import control as ct

    t = np.arange(r.shape[0]) * dt
    return np.asarray(ct.input_output_response(sys, t, np.asarray(r).T).outputs).T
