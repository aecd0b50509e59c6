"""Hardening of the wheels' SE(2) helpers and twist bounds, and of the whole-body tracker's inputs (issue 10).

Each test names the module, function, input and the expected typed error or safe result.
"""

from __future__ import annotations

import numpy as np
import pytest
from typed_errors import INF, NAN, assert_typed_error

import tfs_kin as tk
import tfs_kin.wholebody
from tfs_kin.errors import TfsKinError


# ---- wheels: tfs_kin/wheels/icr.py IcrSolver.inverse --------------------------------------------------------
def test_inverse_overflow_gives_inf_speed():
    """IcrSolver.inverse((0, 1.33e308, 1.33e308)) returns speeds [inf, 8.7e307] (overflow in the wheel-velocity
    sum). Should: InputError for a twist whose wheel speeds are not finite (check np.isfinite on the result, or
    reject |twist| beyond a sanity bound such as 1e3 m/s)."""
    solver = tk.wheels.IcrSolver.from_robot(tk.load_tfs())
    try:
        st = solver.inverse((0.0, 1.3316245443424562e308, 1.3316245443424562e308))
    except TfsKinError:
        return
    assert np.all(np.isfinite(st.speeds)), st.speeds


# ---- wholebody: tfs_kin/wholebody/tracker.py WholeBodyTracker.__init__ --------------------------------------
def test_tracker_not_a_robot():
    """WholeBodyTracker("tfs") raises builtins.AttributeError ('str' object has no attribute 'model').
    Should: InputError / ModelError ('tfs: expected a TFS Robot from tfs_kin.load_tfs')."""
    assert_typed_error(lambda: tk.wholebody.WholeBodyTracker("tfs"))


# ---- wholebody: tfs_kin/wholebody/predictor.py TargetPredictor.predict --------------------------------------
def test_predictor_predict_nan_time():
    """TargetPredictor.predict(nan) after 6 good samples returns position [nan, nan, nan] (velocity finite): a NaN
    that can reach the 1 kHz command. Should: InputError (finite_scalar(t, 't')) like update() does."""
    pred = tk.wholebody.TargetPredictor(dim=3)
    for k in range(6):
        pred.update(k / 60.0, [0.01 * k, 0.0, 0.5])
    try:
        p, v = pred.predict(NAN)
    except TfsKinError:
        return
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(v)), p


# ---- wheels: tfs_kin/wheels/se2.py exp_se2 / log_se2 / compose, icr.py wrap_angle ---------------------------
@pytest.mark.parametrize(
    "case",
    ["exp-nan", "log-inf", "compose-nan", "compose-short", "wrap-nan"],
)
def test_se2_helpers(case):
    """exp_se2(nan, 0, 0) -> (nan, nan, 0); log_se2(0, inf, 0) -> (nan, inf, 0.0); compose((0, 0, nan), ...) ->
    (nan, nan, nan); wrap_angle(nan) -> nan; compose((0, 0), (0, 0, 0)) raises builtins.ValueError (unpack).
    These are exported in tfs_kin.wheels.__all__ (odometry builds on them). Should: InputError (finite_scalar /
    finite_array(..., (3,)))."""
    W = tk.wheels
    cases = {
        "exp-nan": lambda: W.exp_se2(NAN, 0.0, 0.0),
        "log-inf": lambda: W.log_se2(0.0, INF, 0.0),
        "compose-nan": lambda: W.compose((0.0, 0.0, NAN), (0.0, 0.0, 0.0)),
        "compose-short": lambda: W.compose((0.0, 0.0), (0.0, 0.0, 0.0)),
        "wrap-nan": lambda: W.wrap_angle(NAN),
    }
    assert_typed_error(cases[case])
