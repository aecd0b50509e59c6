"""The straight-line linear model from the URDF's multibody dynamics (Pinocchio): one physics, two views.

For motion along the platform's x axis (yaw fixed, every other joint locked), the joint-space dynamics of
the TFS restricted to the channel coordinates ``q_r`` are ``M_rr q_r'' + h_r(q, q') = tau_r`` with ``M_rr`` the
sub-matrix of the composite-rigid-body mass matrix (``pinocchio.crba``). Pure translations produce no
Coriolis/centrifugal terms (``pinocchio.rnea`` at zero acceleration gives only gravity on the vertical axes,
which the gravity compensation cancels, eq 29). Adding the same motor forces ``tau = C_i u`` and viscous
damping ``-b_i q'`` as :mod:`tfs_kin.dynamics.coupling` gives a :class:`MechanicalModel` that must equal the one
derived from eqs 41/43 for the same masses.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from .channels import CHANNELS, HORIZONTAL_AXES, carried_mass_kg, channel_parameters, with_values
from .coupling import MechanicalModel, check_channels, resolve_params


def channel_velocity_indices(robot, channels) -> list[int]:
    """Velocity indices of ``channels`` in the robot model: platform -> the planar root's vx (base frame)."""
    out = []
    for ch in check_channels(channels):
        if ch == "platform":
            out.append(robot.v_index("root_joint"))
        else:
            out.append(robot.v_index(ch))
    return out


def restricted_mass_matrix(robot, channels=CHANNELS, q=None) -> np.ndarray:
    """``M_rr`` (kg): the CRBA mass matrix at ``q`` (default: neutral, yaw 0) restricted to ``channels``."""
    import pinocchio as pin

    q = robot.neutral() if q is None else np.asarray(q, dtype=float)
    m = pin.crba(robot.model, robot.data, q)
    m = np.triu(m) + np.triu(m, 1).T
    idx = channel_velocity_indices(robot, channels)
    return m[np.ix_(idx, idx)].copy()


def bias_forces(robot, channels=CHANNELS, q=None, velocity=None) -> np.ndarray:
    """``h_r = rnea(q, q', 0)`` restricted to ``channels`` (N) for channel velocities ``velocity`` (m/s)."""
    import pinocchio as pin

    q = robot.neutral() if q is None else np.asarray(q, dtype=float)
    idx = channel_velocity_indices(robot, channels)
    v = np.zeros(robot.model.nv)
    if velocity is not None:
        v[idx] = np.asarray(velocity, dtype=float)
    tau = pin.rnea(robot.model, robot.data, q, v, np.zeros(robot.model.nv))
    return tau[idx].copy()


def straight_line_model(robot, channels=CHANNELS, params="identified", q=None) -> MechanicalModel:
    """:class:`MechanicalModel` of ``channels`` from the URDF (CRBA) with the damping and motor constants of
    ``params``: ``M = M_rr``, ``D = diag(b_i)``, ``T = diag(C_i)``."""
    chans = check_channels(channels)
    p = resolve_params(params)
    m = restricted_mass_matrix(robot, chans, q)
    if not np.all(np.linalg.eigvalsh(m) > 0):
        raise ModelError("restricted mass matrix is not positive definite")
    d = np.diag([p[c].damping_n_s_per_m for c in chans])
    t = np.diag([p[c].force_per_volt_n for c in chans])
    return MechanicalModel(chans, m, d, t, p)


def physical_params(params="identified") -> dict:
    """``params`` with each horizontal axis' mass set to the mass it physically carries along x (Table 1:
    rx 50 kg, lx 47 kg), keeping its motor constant C_i and damping b_i -- the masses the URDF has."""
    p = dict(channel_parameters(params) if isinstance(params, str) else params)
    for a in HORIZONTAL_AXES:
        p[a] = with_values(p[a], mass_kg=carried_mass_kg(a))
    return p
