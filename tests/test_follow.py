"""The follow study end to end: schema, determinism, bound <= achieved, safety plumbing, plan CSV, CLI errors."""

import csv
import json

import numpy as np
import pytest

import tfs_kin as tk
from tfs_kin.cli.main import main
from tfs_kin.errors import InputError
from tfs_kin.studies.follow import FollowConfig, run_follow

SPEC_KEYS = ("joint_error_max_mm", "joint_error_rms_mm", "joint_error_p95_mm", "joint_error_x_max_mm",
             "joint_error_z_max_mm", "subject_error_max_mm", "heading_error_max_deg", "alignment_dev_max_mm",
             "effort_max_pct", "travel_used_mm", "steer_rate_max_dps", "constraint_violations")


@pytest.fixture(scope="module")
def gait_run():
    return run_follow(FollowConfig(activity="gait", params="identified", duration_s=1.5, controller="station"))


def test_result_has_the_schema_and_every_metric(gait_run, tmp_path):
    res = gait_run.result
    d = res.to_dict()
    assert d["schema"] == "tfs-kin/1" and d["study"] == "follow"
    for k in SPEC_KEYS:
        assert k in d["metrics"], k
    assert set(d["metrics"]["effort_max_pct"]) == {"platform", "rx", "lx", "rz", "lz"}
    assert d["timing"]["realtime_factor"] > 0.0
    path = tk.report.write_json(res, tmp_path / "r.json")
    assert json.loads(path.read_text())["metrics"]["joint_error_max_mm"] == pytest.approx(
        res.metrics["joint_error_max_mm"])


def test_bound_is_below_what_the_loop_achieves(gait_run):
    m = gait_run.result.metrics
    for k in ("joint_error_x_max_mm", "joint_error_z_max_mm", "subject_error_max_mm", "heading_error_max_deg"):
        assert 0.0 <= m[f"bound_{k}"] <= m[k] + 1e-6, k


def test_invariants_of_the_time_series(gait_run):
    s = gait_run.series
    assert np.all(np.abs(s["u_drive"]) <= 10.0 + 1e-9)  # amplifier saturation
    plant_lo = np.array([-0.4, -0.4, 0.05, 0.05])
    assert np.all(s["axes"] >= plant_lo - 1e-9) and np.all(s["axes"] <= [0.4, 0.4, 1.35, 1.35])
    rate = np.diff(np.unwrap(s["steer"], axis=0), axis=0) / 1e-3
    assert np.abs(rate).max() <= tk.params.LIMITS.steer_rate_rps * (1 + 1e-9)
    # the steering servos' acceleration limit too (the physical servo is the default plant)
    assert np.abs(np.diff(rate, axis=0) / 1e-3).max() <= tk.params.LIMITS.steer_accel_rps2 * (1 + 1e-6)
    assert np.all(np.isfinite(s["pose"])) and np.all(np.isfinite(s["nu"]))


def test_runs_are_deterministic():
    cfg = FollowConfig(activity="gait", params="identified", duration_s=0.6, controller="station", bound=False)
    a, b = run_follow(cfg), run_follow(cfg)
    for k in ("pose", "axes", "u_drive", "u_axes"):
        assert np.array_equal(a.series[k], b.series[k])


def test_injected_estop_cuts_drives_and_xray_within_the_tick():
    run = run_follow(FollowConfig(activity="gait", params="identified", duration_s=1.0, controller="station",
                                  bound=False), inject=["estop@0.5"])
    ev = run.result.events
    assert ev and ev[0]["fault"] == "estop" and ev[0]["drives_disabled_at"] == pytest.approx(0.5)
    t = run.series["t"]
    after = t >= 0.5
    assert not run.series["drives_enabled"][after].any() and run.series["drives_enabled"][~after].all()
    assert not run.series["xray_on"][after].any()
    assert np.all(run.series["u_drive"][after] == 0.0) and np.all(run.series["u_axes"][after] == 0.0)
    speed = np.hypot(run.series["nu"][:, 0], run.series["nu"][:, 1])
    assert speed[-1] < 0.5 * max(speed[after][0], 1e-3) + 1e-3  # the brakes hold the platform


def test_plan_csv_has_units_and_one_row_per_tick(gait_run, tmp_path):
    from tfs_kin.studies.follow_output import write_plan_csv

    p = write_plan_csv(gait_run, tmp_path / "plan.csv")
    rows = list(csv.reader(p.open()))
    head = rows[0]
    assert head[0] == "t_s" and "miwd_0_steer_rad" in head and "miwd_1_drive_mps" in head and "xray_on" in head
    assert len(rows) - 1 == gait_run.series["t"].size


def test_real_cmu_turn_runs(shared_motion):
    f = shared_motion / "cmu-mocap-retargeted-snu-gengine" / "16_17_walk, 90-degree left turn.bvh"
    run = run_follow(FollowConfig(data=str(f), params="identified", duration_s=1.0, controller="station",
                                  bound=False))
    assert run.result.inputs["joint_name"] == "knee_left"
    assert np.isfinite(run.result.metrics["joint_error_max_mm"])


def test_bad_inputs_are_typed(tmp_path, capsys):
    with pytest.raises(InputError):
        FollowConfig(activity="moonwalk").checked()
    with pytest.raises(InputError):
        run_follow(FollowConfig(data=str(tmp_path / "missing.bvh")))
    bad = tmp_path / "bad.trc"
    bad.write_text("this is not a motion file\n")
    code = main(["follow", "--data", str(bad), "--no-bound"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(("variant", "joint", "side", "controller"),
                         [("4miwd", "hip", "right", "wholebody"), ("2miwd", "ankle", "left", "pd")])
def test_variants_joints_and_controllers_run(variant, joint, side, controller):
    run = run_follow(FollowConfig(activity="gait", variant=variant, joint=joint, side=side, controller=controller,
                                  duration_s=0.5, bound=False))
    assert run.result.inputs["joint_name"] == f"{joint}_{side}"
    assert run.series["steer"].shape[1] == (4 if variant == "4miwd" else 2)
    assert np.all(np.isfinite(run.series["pose"]))
    rate = np.diff(np.unwrap(run.series["steer"], axis=0), axis=0) / 1e-3
    assert np.abs(rate).max() <= tk.params.LIMITS.steer_rate_rps * (1 + 1e-9)
    assert np.abs(np.diff(rate, axis=0) / 1e-3).max() <= tk.params.LIMITS.steer_accel_rps2 * (1 + 1e-6)


def test_synthetic_knee_has_no_one_frame_jump():
    """Issue 9 diagnosis: the synthetic knee jumped ~80 mm in one 120 Hz frame (7.9 m/s) when the leg left full
    extension; with the smooth knee-flexion floor and the pre-swing push-off it stays a human swing speed."""
    rec = tk.motion.synthetic("gait", height_in=66, seed=0)
    t = np.asarray(rec.time)
    for name in ("knee_left", "knee_right"):
        speed = np.linalg.norm(np.diff(np.asarray(rec.joints[name]), axis=0), axis=1) / np.diff(t)
        assert speed.max() < 6.0, name


def test_tracked_joint_error_is_reported_and_bounded_by_the_total(gait_run):
    m = gait_run.result.metrics
    assert m["joint_error_tracked_max_mm"] is None or m["joint_error_tracked_max_mm"] <= m["joint_error_max_mm"]
    assert 0.0 <= m["camera_coasting_s"] <= gait_run.motion.duration_s + 1e-9


def test_joint_error_metric_is_the_offset_in_the_beam_center_frame(gait_run):
    """The vectorised image error equals the joint's (x, z) in the model's ``beam_center`` frame (Pinocchio)."""
    import math

    import pinocchio as pin

    from tfs_kin.studies.follow_control import StationGeometry
    from tfs_kin.studies.follow_metrics import image_errors

    s, rob, mot = gait_run.series, gait_run.robot, gait_run.motion
    e = image_errors(s, mot, StationGeometry(rob))
    data, fid = rob.model.createData(), rob.frame_id("beam_center")
    for k in range(0, mot.t.size, 97):
        q = rob.neutral()
        x, y, yaw = s["pose"][k]
        q[:4] = x, y, math.cos(yaw), math.sin(yaw)
        for i, a in enumerate(("rx", "lx", "rz", "lz")):
            q[rob.q_index(a)] = s["axes"][k, i]
        pin.framesForwardKinematics(rob.model, data, q)
        frame = data.oMf[fid]
        rel = frame.rotation.T @ (mot.joint[min(k + 1, mot.t.size - 1)] - frame.translation)
        assert np.allclose(e[k], rel[[0, 2]], atol=1e-9), k
