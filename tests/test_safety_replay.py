"""Batch studies (linear, pitch) under the safety supervisor: replay, braking, events."""

from __future__ import annotations

import numpy as np
import pytest

from tfs_kin.safety.replay import BRAKE_DECEL_MPS2, brake_trajectory, supervise

DT = 1e-3


def test_supervise_trips_on_first_tick_at_or_after_the_fault():
    t = np.arange(0, 1.0, DT)
    run = supervise(t, ["bumper@0.4004"])
    k = run.trip_index
    assert t[k] >= 0.4004 and t[k] - 0.4004 <= DT
    assert run.drives_enabled[:k].all() and not run.drives_enabled[k:].any()
    assert run.xray_on[:k].all() and not run.xray_on[k:].any()
    assert run.events[0]["fault"] == "bumper" and run.events[0]["drives_disabled_at"] == pytest.approx(t[k])


def test_supervise_reads_encoders():
    t = np.arange(0, 0.5, DT)
    lx = np.where(t > 0.25, 0.02, 0.0)  # the detector side slips 20 mm
    run = supervise(t, (), rx=np.zeros_like(t), lx=lx)
    assert run.trip_index == int(np.argmax(t > 0.25))
    assert run.events[0]["fault"] == "misalign"
    assert supervise(t, ()).trip_index is None


def test_brake_trajectory_decelerates_to_rest():
    t = np.arange(0, 2.0, DT)
    v = np.column_stack([np.full_like(t, 1.0), np.full_like(t, -0.5)])
    y = np.cumsum(v, axis=0) * DT
    k = 500
    yb, vb = brake_trajectory(t, y, v, k, [0.7, 5.0])
    assert np.array_equal(yb[:k], y[:k]) and np.array_equal(vb[:k], v[:k])
    assert np.all(np.abs(vb[k:]) <= np.abs(v[k]) + 1e-12)
    assert np.all(np.diff(np.abs(vb[k:, 0])) <= 1e-12)
    # stopping distance v^2 / (2 a)
    assert yb[-1, 0] - y[k, 0] == pytest.approx(1.0**2 / (2 * 0.7), rel=1e-3)
    assert yb[-1, 1] - y[k, 1] == pytest.approx(-(0.5**2) / (2 * 5.0), rel=1e-3)
    assert vb[-1, 1] == 0.0


def test_linear_study_with_injected_estop():
    from tfs_kin.studies import linear

    res = linear.run("gait", "coupled", "walk-calibrated", experiment="horizontal", inject=["estop@1.5"])
    (ev,) = [e for e in res.to_dict()["events"] if e["fault"] == "estop"]
    assert ev["t"] == 1.5 and 0.0 <= ev["drives_disabled_at"] - 1.5 <= DT
    sim, _, _ = linear.simulate("gait", "coupled", "walk-calibrated", experiment="horizontal")
    braked, _ = linear.supervised(sim, ["estop@1.5"])
    k = int(np.argmax(sim.t >= 1.5))
    assert np.all(braked.u[k:] == 0.0)
    assert np.array_equal(braked.y[:k], sim.y[:k])
    assert np.all(np.abs(braked.v[k:]) <= np.abs(sim.v[k]) + 1e-12)
    decel = BRAKE_DECEL_MPS2["axis"]
    stop = int(k + np.ceil(np.max(np.abs(sim.v[k])) / decel / DT)) + 1
    assert np.all(braked.v[stop:] == 0.0)
