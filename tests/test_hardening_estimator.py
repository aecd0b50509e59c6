"""Estimator hardening: frames stamped in the future (clock jumps) and NaN query times (issue 10)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

import tfs_kin.estimation as E

NAN = float("nan")


def test_forward_clock_jump_does_not_freeze_the_filter():
    """KinematicFilter.update: ONE sample stamped 2 s in the future (a sensor clock glitch) is accepted (the
    process noise over h = 2 s opens the gate), self.t jumps to t+2, and from then on EVERY genuine sample is
    rejected as out-of-order (h < 0; rejected_in_row is not incremented there, so reinit never happens).
    predict(0.2) then returns position 1.03 m (truth 0.2 m) and velocity -0.50 m/s (truth +1 m/s), forever.
    Should: reject a capture time implausibly ahead of the stream (e.g. beyond the last sample + a max gap, or
    ahead of the query time of predict), or count out-of-order rejections towards reinit_after."""
    kf = E.KinematicFilter(3)
    for k in range(10):
        kf.update(0.01 * k, [0.01 * k, 0.0, 0.5])
    kf.update(2.09, [0.09, 0.0, 0.5])  # clock glitch
    accepted = [kf.update(0.1 + 0.01 * k, [0.1 + 0.01 * k, 0.0, 0.5]) for k in range(10)]
    assert any(accepted), "the filter never recovers from one forward clock jump"
    p, v = kf.predict(0.2)
    assert abs(p[0] - 0.2) < 0.02 and v[0] > 0.0, (p, v)


def test_predict_nan_time():
    """KinematicFilter.predict(nan) returns position [nan, nan, nan]. Should: InputError (finite_scalar)."""
    from tfs_kin.errors import TfsKinError

    kf = E.KinematicFilter(3)
    kf.update(0.0, [0.0, 0.0, 0.5])
    try:
        p, _ = kf.predict(NAN)
    except TfsKinError:
        return
    assert np.all(np.isfinite(p)), p


def test_loop_with_a_forward_clock_jump():
    """The closed loop of tests/test_hardening_loop.py with one camera and one laser frame stamped 2 s ahead:
    commands stay within limits (the QP holds them), but the RMS joint-to-beam distance goes from ~50 mm (clean)
    to ~150 mm because both filters freeze (see above). Should: within clean + 30 mm like the other corruptions."""
    path = Path(__file__).with_name("test_hardening_loop.py")
    spec = importlib.util.spec_from_file_location("hl", path)
    L = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(L)
    orig = L._stream

    def forward_jump(rate_hz, latency_s, which, rng, *a):
        t_av, stamp, z = orig(rate_hz, latency_s, which, rng, *a)
        stamp = stamp.copy()
        stamp[len(stamp) // 3] += 2.0
        return t_av, stamp, z

    clean = L.run_loop(seed=1)
    L._stream = forward_jump
    err = L.run_loop(seed=1)
    assert err < clean + 0.03, (err, clean)
