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
from typed_errors import INF, NAN, assert_typed_error

import tfs_kin as tk
import tfs_kin.motion.sensors
import tfs_kin.plant
import tfs_kin.studies.linear
from tfs_kin.errors import TfsKinError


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


SAFETY_CASES = {
    "step-inputs-not-safetyinputs": lambda: tk.safety.Supervisor().step(0.0, {"estop": True}),
    "step-time-nan": lambda: tk.safety.Supervisor().step(NAN, tk.safety.SafetyInputs()),
    "config-tolerance-negative": lambda: tk.safety.SupervisorConfig(misalign_tol_m=-0.005),
    "config-tolerance-nan": lambda: tk.safety.SupervisorConfig(misalign_tol_m=NAN),
    "config-watchdog-zero": lambda: tk.safety.SupervisorConfig(watchdog_missed_ticks=0),
    "config-vertical-reversed": lambda: tk.safety.SupervisorConfig(vertical_soft_limits_m=(1.3, 0.1)),
    "beam-distance-negative": lambda: tk.safety.BeamParams(source_detector_distance_m=-0.9),
    "beam-radius-nan": lambda: tk.safety.BeamParams(field_radius_m=NAN),
    "injector-not-injection": lambda: tk.safety.FaultInjector([42]),
    "injector-bad-string": lambda: tk.safety.FaultInjector(["fire@1"]),
}


@pytest.mark.parametrize("case", sorted(SAFETY_CASES))
def test_safety_rejects_bad_input(case):
    assert_typed_error(SAFETY_CASES[case])


@pytest.mark.parametrize("bad", [(NAN, 0.0), (0.0, INF)])
def test_beam_model_nan_is_not_contained(bad):
    """A non-finite offset: typed error, or the safe answer 'not contained' (the supervisor trips)."""
    try:
        assert tk.safety.field_contained(*bad) is False
    except TfsKinError:
        pass
    assert_typed_error(lambda: tk.safety.perimeter_hits(*bad))


# ------------------------------------------------------------------------------------------- everything else public
@functools.cache
def _gait():
    return tk.motion.synthetic("gait")


def _misc_cases():
    import tfs_kin.dynamics as D
    import tfs_kin.motion.sensors as S
    import tfs_kin.studies.linear as L
    import tfs_kin.wheels as W

    sol = W.IcrSolver.from_robot(tfs())
    g = _gait()
    return {
        "laser-rate-zero": lambda: S.LaserScanner(rate_hz=0),
        "laser-range-reversed": lambda: S.LaserScanner(range_m=(4.0, 0.06)),
        "laser-method": lambda: S.LaserScanner(method="x"),
        "camera-latency-negative": lambda: S.Camera(latency_s=-1),
        "camera-occlusion-reversed": lambda: S.Camera(occlusion_s=(0.8, 0.2)),
        "camera-view-zero": lambda: S.Camera(view_half_m=0),
        "offset-predictor-negative": lambda: S.OffsetPredictor(accel_sigma=-1),
        "torso-pose-no-torso-joints": lambda: S.torso_pose(g.replace(joints={"knee_left": g.joints["knee_left"]})),
        "activity-frame-unknown-origin": lambda: tk.motion.to_activity_frame(g, origin_joint="tail"),
        "activity-frame-rotation-nan": lambda: tk.motion.to_activity_frame(g, rotate_deg=NAN),
        "relative-unknown-reference": lambda: tk.motion.relative_to_reference(g, "tail"),
        "load-all-missing": lambda: tk.motion.load_all("no/such/file.bvh"),
        "detect-format-garbage": lambda: tk.motion.detect_format("x.xyz", text="hello"),
        "urdf-text-unknown": lambda: tk.robots.urdf_text("nope"),
        "urdf-path-unknown": lambda: tk.robots.urdf_path("nope"),
        "limits-for-margin-negative": lambda: tk.trajectories.limits_for(tfs(), ["rx"], soft_margin=-1.0),
        "limits-for-margin-nan": lambda: tk.trajectories.limits_for(tfs(), ["rx"], soft_margin=NAN),
        "limits-for-no-joints": lambda: tk.trajectories.limits_for(tfs(), []),
        "time-scaling-degree": lambda: tk.trajectories.time_scaling(
            np.linspace(0, 1, 8), np.zeros((8, 1)), [1.0], degree=0
        ),
        "time-scaling-two-samples": lambda: tk.trajectories.time_scaling([0, 1], np.zeros((2, 1)), [1.0]),
        "icr-radius-negative": lambda: W.IcrSolver(tfs().miwd_positions(), wheel_radius_m=-0.1),
        "icr-radius-nan": lambda: W.IcrSolver(tfs().miwd_positions(), wheel_radius_m=NAN),
        "icr-hold-negative": lambda: W.IcrSolver(tfs().miwd_positions(), hold_speed=-1),
        "icr-release-below-hold": lambda: W.IcrSolver(tfs().miwd_positions(), hold_speed=1e-3, release_speed=1e-4),
        "optimize-hysteresis-negative": lambda: W.optimize_state(0.1, 1.0, 0.0, hysteresis=-1),
        "optimize-hysteresis-nan": lambda: W.optimize_state(0.1, 1.0, 0.0, hysteresis=NAN),
        "desaturate-empty": lambda: W.desaturate([], 1.0),
        "limiter-iterations-zero": lambda: W.SteeringLimiter(sol, search_iterations=0),
        "limiter-hysteresis-negative": lambda: W.SteeringLimiter(sol, flip_hysteresis=-1),
        "limiter-about-nan": lambda: W.SteeringLimiter(sol).step((0.1, 0, 0), about=(NAN, 0)),
        "odometry-not-a-solver": lambda: W.Odometry("solver"),
        "with-values-nan": lambda: D.with_values(D.channel_parameters()["rx"], mass_kg=NAN),
        "with-values-negative-mass": lambda: D.with_values(D.channel_parameters()["rx"], mass_kg=-5),
        "carried-mass-unknown": lambda: D.carried_mass_kg("ry"),
        "mechanical-model-unknown": lambda: D.mechanical_model(["ry"]),
        "platform-model-unknown": lambda: D.platform_model("nope"),
        "channel-parameters-horizontal": lambda: D.channel_parameters("identified", horizontal="magic"),
        "solve-inverted-nan": lambda: tk.control.solve_inverted(
            np.array([NAN, 0.0]), np.zeros((2, 2)), -np.ones(2), np.ones(2)
        ),
        "legacy-pi-unknown": lambda: tk.control.legacy_pi("ry"),
        "loop-alignment-unknown": lambda: tk.control.ClosedLoop(
            ["rx", "lx"], alignment=[tk.control.Alignment("rx", "ry")]
        ),
        "loop-simulate-shape": lambda: tk.control.ClosedLoop(["rx"]).simulate(
            np.linspace(0, 1, 5), np.full((5, 1), NAN)
        ),
        "linear-unknown-experiment": lambda: L.simulate("gait", experiment="nope"),
        "linear-dt-zero": lambda: L.simulate("gait", dt=0.0),
        "linear-speed-nan": lambda: L.simulate("gait", speed_mps=NAN),
        "linear-unknown-activity": lambda: L.motion_inputs("moonwalk"),
        "injector-time-negative": lambda: tk.safety.FaultInjector([tk.safety.Injection(t_s=-1.0, fault="estop")]),
        "injector-unknown-fault": lambda: tk.safety.FaultInjector([tk.safety.Injection(t_s=1.0, fault="fire")]),
    }


MISC_NAMES = sorted(
    """laser-rate-zero laser-range-reversed laser-method camera-latency-negative camera-occlusion-reversed
    camera-view-zero offset-predictor-negative torso-pose-no-torso-joints activity-frame-unknown-origin
    activity-frame-rotation-nan relative-unknown-reference load-all-missing detect-format-garbage urdf-text-unknown
    urdf-path-unknown limits-for-margin-negative limits-for-margin-nan limits-for-no-joints time-scaling-degree
    time-scaling-two-samples icr-radius-negative icr-radius-nan icr-hold-negative icr-release-below-hold
    optimize-hysteresis-negative optimize-hysteresis-nan desaturate-empty limiter-iterations-zero
    limiter-hysteresis-negative limiter-about-nan odometry-not-a-solver with-values-nan with-values-negative-mass
    carried-mass-unknown mechanical-model-unknown platform-model-unknown channel-parameters-horizontal
    solve-inverted-nan legacy-pi-unknown loop-alignment-unknown loop-simulate-shape linear-unknown-experiment
    linear-dt-zero linear-speed-nan linear-unknown-activity injector-time-negative injector-unknown-fault""".split()
)


def test_misc_case_list_is_complete():
    assert sorted(_misc_cases()) == MISC_NAMES


@pytest.mark.parametrize("case", MISC_NAMES)
def test_misc_public_functions_reject_bad_input(case):
    assert_typed_error(_misc_cases()[case])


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
