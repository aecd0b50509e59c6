"""Hostile-input hardening of the components under the studies (issue 10 part 3): simulated sensors, the plant,
the controllers, the safety supervisor, the target predictor, the PA-10 tracker and the sweep configuration.

Same contract as ``tests/test_hardening_api.py``: a typed error (subclass of :class:`tfs_kin.TfsKinError`) or a
documented safe fallback, never a raw library exception, never a NaN that reaches a command.
"""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

import tfs_kin as tk
import tfs_kin.plant
from tfs_kin.errors import TfsKinError

NAN = float("nan")
INF = float("inf")


def assert_typed_error(fn):
    try:
        result = fn()
    except TfsKinError as exc:
        assert str(exc)
        return exc
    except Exception as exc:  # noqa: BLE001 - the point of the test
        pytest.fail(f"raw {type(exc).__module__}.{type(exc).__name__} instead of a TfsKinError: {exc}")
    pytest.fail(f"accepted bad input, returned {result!r:.200}")


@functools.cache
def tfs():
    return tk.load_tfs("2miwd")


# ------------------------------------------------------------------------------------------- simulated sensors
def _laser(time=None, chest=None, yaw=None, pose=None, **kw):
    from tfs_kin.motion.sensors import laser_scan

    n = 50
    time = np.linspace(0.0, 1.0, n) if time is None else time
    chest = np.tile([0.6, 0.0], (n, 1)) if chest is None else chest
    yaw = np.zeros(n) if yaw is None else yaw
    pose = np.zeros((n, 3)) if pose is None else pose
    return laser_scan(time, chest, yaw, pose, **kw)


def _camera(time=None, joint=None, pose=None, beam=None, **kw):
    from tfs_kin.motion.sensors import camera_stream

    n = 60
    time = np.linspace(0.0, 1.0, n) if time is None else time
    joint = np.tile([0.3, 0.0, 0.5], (n, 1)) if joint is None else joint
    pose = np.zeros((n, 3)) if pose is None else pose
    beam = np.tile([0.3, 0.5], (n, 1)) if beam is None else beam
    return camera_stream(time, joint, pose, beam, **kw)


SENSOR_CASES = {
    "laser-time-decreasing": lambda: _laser(time=np.r_[0.0, 0.5, 0.2, np.linspace(0.6, 1.0, 47)]),
    "laser-time-nan": lambda: _laser(time=np.r_[NAN, np.linspace(0.02, 1.0, 49)]),
    "laser-chest-shape": lambda: _laser(chest=np.zeros((50, 3))),
    "laser-chest-length": lambda: _laser(chest=np.zeros((10, 2))),
    "laser-pose-inf": lambda: _laser(pose=np.full((50, 3), INF)),
    "laser-rate-zero": lambda: _laser(rate_hz=0.0),
    "laser-noise-negative": lambda: _laser(noise_m=-0.01),
    "laser-method-unknown": lambda: _laser(method="sonar"),
    "camera-joint-nan-all": lambda: _camera(joint=np.full((60, 3), INF)),
    "camera-joint-shape": lambda: _camera(joint=np.zeros((60, 2))),
    "camera-rate-negative": lambda: _camera(rate_hz=-60.0),
    "camera-drop-prob-2": lambda: _camera(drop_prob=2.0),
    "camera-latency-nan": lambda: _camera(latency_s=NAN),
}


@pytest.mark.parametrize("case", sorted(SENSOR_CASES))
def test_sensors_reject_bad_input(case):
    assert_typed_error(SENSOR_CASES[case])


# ------------------------------------------------------------------------------------------- target predictor
def test_target_predictor_rejects_nan_and_clock_jumps():
    """The predictor never turns a NaN frame or a backwards clock into a NaN prediction."""
    pred = tk.wholebody.TargetPredictor(dim=3)
    for k in range(6):
        pred.update(k / 60.0, [0.01 * k, 0.0, 0.5])
    ref = pred.predict(6 / 60.0)
    for t, value in ((7 / 60.0, [NAN, 0.0, 0.5]), (7 / 60.0, [0.0, INF, 0.5]), (NAN, [0.0, 0.0, 0.5]),
                     (1 / 60.0, [0.0, 0.0, 0.5]), (7 / 60.0, [0.0, 0.0])):  # fmt: skip
        try:
            pred.update(t, value)
        except TfsKinError:
            pass
        except Exception as exc:  # noqa: BLE001
            pytest.fail(f"raw {type(exc).__name__} for update({t}, {value}): {exc}")
    p, v = pred.predict(6 / 60.0)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))
    np.testing.assert_allclose(p, ref[0], atol=1e-9)
    assert_typed_error(lambda: tk.wholebody.TargetPredictor(dim=3).predict(0.0))  # before any sample
    assert_typed_error(lambda: tk.wholebody.TargetPredictor(dim=0))
    assert_typed_error(lambda: tk.wholebody.TargetPredictor(dim=3, window=0))


# ------------------------------------------------------------------------------------------- plant
@functools.cache
def _plant_ok():
    return tk.plant.PlanarPlant(tfs(), dt=0.001)


PLANT_CASES = {
    "dt-zero": lambda: tk.plant.PlanarPlant(tfs(), dt=0.0),
    "dt-nan": lambda: tk.plant.PlanarPlant(tfs(), dt=NAN),
    "params-unknown": lambda: tk.plant.PlanarPlant(tfs(), params="guessed"),
    "q0-nan": lambda: tk.plant.PlanarPlant(tfs(), q0=np.full(tfs().model.nq, NAN)),
    "q0-short": lambda: tk.plant.PlanarPlant(tfs(), q0=np.zeros(3)),
    "pa10": lambda: tk.plant.PlanarPlant(tk.load_pa10(0)),
}


@pytest.mark.parametrize("case", sorted(PLANT_CASES))
def test_plant_rejects_bad_input(case):
    assert_typed_error(PLANT_CASES[case])


def test_plant_step_rejects_nan_commands_and_state_holds():
    plant = tk.plant.PlanarPlant(tfs(), dt=0.001)
    n = tfs().n_miwd
    before = np.array(plant.full_q() if callable(plant.full_q) else plant.full_q, dtype=float)
    bad = [
        (NAN, np.zeros(4), np.zeros(n)),
        (np.zeros(n), np.full(4, INF), np.zeros(n)),
        (np.zeros(n), np.zeros(4), np.full(n, NAN)),
        (np.zeros(n + 3), np.zeros(4), np.zeros(n)),
        (np.zeros(n), np.zeros(2), np.zeros(n)),
    ]
    for u_drive, u_axes, steer in bad:
        assert_typed_error(lambda u=u_drive, a=u_axes, s=steer: plant.step(u, a, s))
    after = np.array(plant.full_q() if callable(plant.full_q) else plant.full_q, dtype=float)
    assert np.all(np.isfinite(after))
    np.testing.assert_allclose(after, before)


# ------------------------------------------------------------------------------------------- control
CONTROL_CASES = {
    "loop-unknown-channel": lambda: tk.control.ClosedLoop(["platform", "ry"]),
    "loop-unknown-scheme": lambda: tk.control.ClosedLoop(["rx"], scheme="psychic"),
    "loop-dt-zero": lambda: tk.control.ClosedLoop(["rx"], dt=0.0),
    "loop-unknown-controller": lambda: tk.control.ClosedLoop(["rx"], controller="fuzzy"),
    "seed-pd-unknown": lambda: tk.control.seed_pd("ry"),
    "loop-noise-negative": lambda: tk.control.ClosedLoop(["rx"], noise_std_m={"rx": -1.0}),
    "pd-gain-nan": lambda: tk.control.PD(NAN, 1.0),
    "pd-tf-negative": lambda: tk.control.PD(100.0, 1.0, tf_s=-0.005),
    "zoh-time-decreasing": lambda: tk.control.zoh(np.zeros(3), [0.0, 0.5, 0.2], 10.0, 0.001),
    "quantize-step-negative": lambda: tk.control.quantize(np.zeros(3), -1e-6),
    "sample-ticks-dt-zero": lambda: tk.control.sample_ticks(10, 0.0, 100.0),
    "zoh-rate-negative": lambda: tk.control.zoh(np.zeros(5), np.linspace(0, 1, 5), -10.0, 0.001),
}


@pytest.mark.parametrize("case", sorted(CONTROL_CASES))
def test_control_rejects_bad_input(case):
    assert_typed_error(CONTROL_CASES[case])


# ------------------------------------------------------------------------------------------- safety
def test_supervisor_nan_axis_reading_faults_safe():
    """A NaN encoder reading must never leave the drives enabled or the x-ray on."""
    for field in ("rx_m", "lx_m", "rz_m", "lz_m"):
        sup = tk.safety.Supervisor()
        ok = tk.safety.SafetyInputs()
        for k in range(5):
            sup.step(0.001 * k, ok)
        try:
            out = sup.step(0.005, tk.safety.SafetyInputs(**{field: NAN}))
        except TfsKinError:
            continue
        assert out.drives_enabled is False and out.xray_on is False, field
        out = sup.step(0.006, ok)  # stays stopped until an operator reset
        assert out.drives_enabled is False and out.xray_on is False, field


@pytest.mark.parametrize("bad", [(NAN, 0.0), (0.0, INF)])
def test_beam_model_nan_is_not_contained(bad):
    """A non-finite offset: typed error, or the safe answer 'not contained' (the supervisor trips)."""
    try:
        assert tk.safety.field_contained(*bad) is False
    except TfsKinError:
        pass
    assert_typed_error(lambda: tk.safety.perimeter_hits(*bad))


# ------------------------------------------------------------------------------------------- PA-10 tracker
@functools.cache
def _pa10():
    return tk.load_pa10(0)


IK_CASES = {
    "frame-unknown": lambda: tk.ik.PoseTracker(_pa10().model, "no_such_frame"),
    "free-axis-unknown": lambda: tk.ik.PoseTracker(_pa10().model, free_axis="w"),
    "velocity-limits-shape": lambda: tk.ik.PoseTracker(_pa10().model, velocity_limits=np.ones(3)),
    "velocity-limits-nan": lambda: tk.ik.PoseTracker(_pa10().model, velocity_limits=np.full(7, NAN)),
}


@pytest.mark.parametrize("case", sorted(IK_CASES))
def test_pose_tracker_rejects_bad_input(case):
    assert_typed_error(IK_CASES[case])


def test_pose_tracker_solve_rejects_nan():
    import pinocchio as pin

    trk = tk.ik.PoseTracker(_pa10().model)
    q0 = pin.neutral(_pa10().model)
    bad_target = pin.SE3(np.eye(3), np.array([NAN, 0.0, 0.5]))
    for q, target in ((np.full_like(q0, NAN), pin.SE3.Identity()), (q0, bad_target), (np.zeros(3), pin.SE3.Identity())):
        try:
            res = trk.solve(q, target)
        except TfsKinError:
            continue
        except Exception as exc:  # noqa: BLE001
            pytest.fail(f"raw {type(exc).__name__}: {exc}")
        qs = np.asarray(getattr(res, "q", res), dtype=float)
        assert np.all(np.isfinite(qs)), "NaN joint command from a bad target"


# ------------------------------------------------------------------------------------------- sweep config
SWEEP_CONFIGS = {
    "not-json.json": "{this is not json",
    "empty.json": "",
    "list.json": "[1, 2, 3]",
    "unknown-key.json": json.dumps({"activities": ["gait"], "bogus": 1}),
    "unknown-activity.json": json.dumps({"activities": ["moonwalk"]}),
    "unknown-controller.json": json.dumps({"activities": ["gait"], "controllers": ["magic"]}),
    "unknown-variant.json": json.dumps({"activities": ["gait"], "variants": ["3miwd"]}),
    "not-a-list.json": json.dumps({"activities": "gait", "subjects": 66}),
    "fixed-duration-negative.json": json.dumps({"activities": ["gait"], "fixed": {"duration_s": -1}}),
}


@pytest.mark.parametrize("name", sorted(SWEEP_CONFIGS))
def test_sweep_config_rejects_garbage(tmp_path, name):
    from tfs_kin.studies import sweep

    path = tmp_path / name
    path.write_text(SWEEP_CONFIGS[name])

    def load():
        return sweep.cases(sweep.load_config(path))

    assert_typed_error(load)


def test_sweep_config_missing_file(tmp_path):
    from tfs_kin.studies import sweep

    assert_typed_error(lambda: sweep.load_config(tmp_path / "absent.json"))
