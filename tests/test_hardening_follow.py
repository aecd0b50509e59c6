"""The follow study's own closed loop under corrupted sensor streams (issue 10, part 4).

The camera and laser captures of :class:`tfs_kin.studies.follow_sensors.SensorStreams` are corrupted frame by
frame before the estimator sees them: NaN frames, 0.3-0.5 m spikes, dropout runs and sensor-clock jumps (a
capture stamped 0.05-0.5 s in the past). The whole study runs (sensors -> estimator -> controller -> steering ->
servos -> plant -> supervisor), and on EVERY tick of the recorded series we assert: every value finite, every
voltage inside its amplifier's saturation, every wheel's drive speed inside its limit, the steering within its
rate limit, the axes inside their hard travel, source and detector aligned within 0.5 mm; and the study reports
no constraint violation. Corruption masks are drawn from a seeded generator; hypothesis picks the rates
(bounded examples, derandomized in CI).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tfs_kin.dynamics import channel_parameters
from tfs_kin.params import GEOMETRY, LIMITS
from tfs_kin.studies import follow_sensors
from tfs_kin.studies.follow import FollowConfig, run_follow

DURATION_S = 2.0
ALIGN_TOL_M = 0.5e-3


def _corrupt(monkeypatch, seed, nan_p=0.0, spike_p=0.0, drop_p=0.0, jump_p=0.0) -> dict:
    """Wrap the captures of both sensors with per-frame corruption drawn from ``seed``; returns the counts of
    captures and of corrupted captures per sensor (filled while the study runs)."""
    rng = np.random.default_rng(seed)
    masks = {}
    counts = {"camera": [0, 0], "laser": [0, 0]}

    def draw(kind, n):
        if kind not in masks:
            nan = rng.random(n) < nan_p
            spike = rng.random(n) < spike_p
            sign = rng.choice([-1.0, 1.0], (n, 3)) * rng.uniform(0.3, 0.5, (n, 1))
            drop = np.zeros(n, dtype=bool)
            for s in np.flatnonzero(rng.random(n) < drop_p):
                drop[s : s + rng.integers(2, 12)] = True
            jump = np.where(rng.random(n) < jump_p, rng.uniform(0.05, 0.5, n), 0.0)
            masks[kind] = (nan | drop, spike, sign, jump)
        return masks[kind]

    def wrap(method, kind, times):
        def captured(self, k, *args):
            t, z = method(self, k, *args)
            bad, spike, sign, jump = draw(kind, getattr(self, times).size)
            counts[kind][0] += 1
            counts[kind][1] += int(bad[k] or spike[k] or jump[k] > 0)
            z = np.array(z, dtype=float)
            if bad[k]:
                z[:] = np.nan
            elif spike[k]:
                z = z + sign[k, : z.size] * (np.array([1.0, 1.0, 0.0]) if kind == "laser" else 1.0)
            return t - jump[k], z

        return captured

    monkeypatch.setattr(follow_sensors.SensorStreams, "camera",
                        wrap(follow_sensors.SensorStreams.camera, "camera", "cam_t"))  # fmt: skip
    monkeypatch.setattr(follow_sensors.SensorStreams, "laser",
                        wrap(follow_sensors.SensorStreams.laser, "laser", "las_t"))  # fmt: skip
    return counts


def _check_every_tick(run):
    s = run.series
    for name in ("pose", "axes", "nu", "u_drive", "u_axes", "steer", "speed_cmd"):
        assert np.all(np.isfinite(s[name])), name
    ch = channel_parameters("walk-calibrated")
    lo, hi = ch["platform"].saturation_v
    assert np.all(s["u_drive"] >= lo - 1e-9) and np.all(s["u_drive"] <= hi + 1e-9)
    for i, name in enumerate(("rx", "lx", "rz", "lz")):
        lo, hi = ch[name].saturation_v
        assert np.all(s["u_axes"][:, i] >= lo - 1e-9) and np.all(s["u_axes"][:, i] <= hi + 1e-9), name
    assert np.all(np.abs(s["speed_cmd"]) <= LIMITS.drive_speed_mps * (1 + 1e-9))
    dt = float(s["t"][1] - s["t"][0])
    dsteer = np.diff(s["steer"], axis=0)
    dsteer = (dsteer + math.pi) % (2.0 * math.pi) - math.pi
    dsteer = np.minimum(np.abs(dsteer), math.pi - np.abs(dsteer))  # a wheel flip is not a steering motion
    assert np.all(dsteer <= LIMITS.steer_rate_rps * dt * (1 + 1e-6) + 1e-12)
    ax = s["axes"]
    half = 0.5 * GEOMETRY.horizontal_travel_m
    assert np.all(np.abs(ax[:, :2]) <= half + 1e-9)
    assert np.all((ax[:, 2:] >= GEOMETRY.vertical_min_m - 1e-9) & (ax[:, 2:] <= GEOMETRY.vertical_max_m + 1e-9))
    assert np.all(np.abs(ax[:, 0] - ax[:, 1]) <= ALIGN_TOL_M)
    assert np.all(np.abs(ax[:, 2] - ax[:, 3]) <= ALIGN_TOL_M)
    assert run.result.metrics["constraint_violations"] == 0


def _run(controller):
    return run_follow(FollowConfig(activity="gait", controller=controller, duration_s=DURATION_S, bound=False))


CASES = {
    "nan-frames": dict(nan_p=0.2),
    "spikes": dict(spike_p=0.1),
    "dropouts": dict(drop_p=0.05),
    "clock-jumps-back": dict(jump_p=0.1),
    "everything": dict(nan_p=0.1, spike_p=0.05, drop_p=0.03, jump_p=0.05),
}


@pytest.mark.parametrize("controller", ["station", "wholebody", "preview"])
@pytest.mark.parametrize("case", list(CASES))
def test_corrupted_streams_never_reach_a_command(monkeypatch, controller, case):
    counts = _corrupt(monkeypatch, seed=1, **CASES[case])
    _check_every_tick(_run(controller))
    for kind in ("camera", "laser"):  # the corruption really reached the loop
        assert counts[kind][0] > 50 and counts[kind][1] > 0, counts


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    nan_p=st.floats(0.0, 0.3),
    spike_p=st.floats(0.0, 0.2),
    drop_p=st.floats(0.0, 0.1),
    jump_p=st.floats(0.0, 0.2),
)
def test_random_corruption_of_the_follow_loop(seed, nan_p, spike_p, drop_p, jump_p):
    with pytest.MonkeyPatch.context() as mp:  # fresh wrappers for every example
        _corrupt(mp, seed, nan_p, spike_p, drop_p, jump_p)
        _check_every_tick(_run("station"))


@pytest.mark.parametrize("fault", ["estop", "remote-estop", "bumper", "sonar", "watchdog", "misalign", "beam-leak"])
def test_every_injected_fault_stops_the_follow_loop_within_the_tick(fault):
    """Issue 10: each fault, injected into the follow study itself, disables the drives and the x-ray on the tick
    it is injected at, keeps them off, and is in the JSON (events and inputs)."""
    run = run_follow(FollowConfig(activity="gait", duration_s=1.0, controller="station", bound=False),
                     inject=[f"{fault}@0.5"])  # fmt: skip
    d = run.result.to_dict()
    (ev,) = [e for e in d["events"] if e["fault"] == fault]
    assert ev["drives_disabled_at"] == pytest.approx(0.5) and ev["xray_off_at"] == pytest.approx(0.5)
    assert d["inputs"]["inject"] == [f"{fault}@0.5"]
    t = run.series["t"]
    after = t >= 0.5 - 1e-9
    assert run.series["drives_enabled"][~after].all() and run.series["xray_on"][~after].all()
    assert not run.series["drives_enabled"][after].any() and not run.series["xray_on"][after].any()
    assert np.all(run.series["u_drive"][after] == 0.0) and np.all(run.series["u_axes"][after] == 0.0)
