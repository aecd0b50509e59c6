"""Loading the TFS and PA-10 models: masses, joints, limits, frames, PA-10 DH kinematics, errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tfs_kin as tk
from tfs_kin.errors import InputError, ModelError
from tfs_kin.params import GEOMETRY, LIMITS, MASSES, PA10_PARAMS, WHEEL
from tfs_kin.robots import loader, urdf_text


@pytest.fixture(scope="module", params=["2miwd", "4miwd"])
def tfs(request):
    return tk.load_tfs(request.param)


@pytest.fixture(scope="module", params=[0, 1, 2])
def pa10(request):
    return tk.load_pa10(request.param)


def _body_mass(robot, joint):
    return robot.model.inertias[robot.model.getJointId(joint)].mass


# ------------------------------------------------------------------------------------------------ TFS
def test_tfs_masses_follow_table_1(tfs):
    assert abs(tfs.total_mass_kg - 792.0) <= 0.5
    assert _body_mass(tfs, "rx") == pytest.approx(MASSES.right_horizontal_kg, abs=1e-9)
    assert _body_mass(tfs, "lx") == pytest.approx(MASSES.left_horizontal_kg, abs=1e-9)
    assert _body_mass(tfs, "rz") == pytest.approx(MASSES.right_vertical_kg, abs=1e-9)
    assert _body_mass(tfs, "lz") == pytest.approx(MASSES.left_vertical_kg, abs=1e-9)
    n = tfs.n_miwd
    wheels = sum(_body_mass(tfs, f"miwd_{k}_{j}") for k in range(n) for j in ("steer", "drive"))
    assert wheels == pytest.approx(n * (WHEEL.fork_mass_kg + WHEEL.mass_kg), abs=1e-9)
    # platform (Table 1) = base_link + forks + wheels
    assert _body_mass(tfs, "root_joint") + wheels == pytest.approx(MASSES.platform_kg, abs=1e-8)


def test_tfs_joint_types_axes_and_dimensions(tfs):
    m = tfs.model
    n = tfs.n_miwd
    assert n == (2 if tfs.name == "tfs" else 4)
    assert m.joints[m.getJointId("root_joint")].shortname() == "JointModelPlanar"
    assert m.joints[1].shortname() == "JointModelPlanar"  # the root joint is the first joint
    assert m.nq == 4 + 4 + 2 * 2 * n and m.nv == 3 + 4 + 2 * n
    for joint, kind in (
        ("rx", "JointModelPX"),
        ("lx", "JointModelPX"),
        ("rz", "JointModelPZ"),
        ("lz", "JointModelPZ"),
    ):
        assert m.joints[m.getJointId(joint)].shortname() == kind
    for k in range(n):
        assert m.joints[m.getJointId(f"miwd_{k}_steer")].shortname() == "JointModelRUBZ"
        assert m.joints[m.getJointId(f"miwd_{k}_drive")].shortname() == "JointModelRUBY"
        assert m.joints[m.getJointId(f"miwd_{k}_steer")].nq == 2
    assert set(tfs.joint_names) == {"root_joint", "rx", "lx", "rz", "lz"} | {
        f"miwd_{k}_{j}" for k in range(n) for j in ("steer", "drive")
    }


def test_tfs_joint_limits(tfs):
    half = 0.5 * GEOMETRY.horizontal_travel_m
    assert half == pytest.approx(0.4)
    for joint in ("rx", "lx"):
        assert tfs.joint_limits(joint) == pytest.approx((-half, half, LIMITS.horizontal_speed_mps))
        assert tfs.model.effortLimit[tfs.v_index(joint)] == pytest.approx(LIMITS.horizontal_effort_n)
    for joint in ("rz", "lz"):
        lo, hi, vel = tfs.joint_limits(joint)
        assert (lo, hi, vel) == pytest.approx(
            (GEOMETRY.vertical_min_m, GEOMETRY.vertical_max_m, LIMITS.vertical_speed_mps)
        )
        # ankle height (< 0.1 m) to hip height (~1.0 m) plus a 420 mm stair rise
        assert lo <= 0.1 and hi >= 0.9 + 0.42
    assert tfs.model.velocityLimit[tfs.v_index("miwd_0_steer")] == pytest.approx(LIMITS.steer_rate_rps)
    assert tfs.model.velocityLimit[tfs.v_index("miwd_0_drive")] == pytest.approx(
        LIMITS.drive_speed_mps / WHEEL.radius_m
    )


def test_tfs_neutral_is_valid_home(tfs):
    q = tfs.neutral()
    assert q.shape == (tfs.model.nq,)
    assert q[tfs.q_index("rz")] == q[tfs.q_index("lz")] == GEOMETRY.vertical_home_m
    assert q[tfs.q_index("rx")] == q[tfs.q_index("lx")] == 0.0
    for joint in ("rx", "lx", "rz", "lz"):
        lo, hi, _ = tfs.joint_limits(joint)
        assert lo <= q[tfs.q_index(joint)] <= hi
    assert np.allclose(q[:4], [0.0, 0.0, 1.0, 0.0])
    assert tfs.q_index("root_joint") == 0 and tfs.v_index("root_joint") == 0


def test_miwd_positions_match_params(tfs):
    expected = GEOMETRY.miwd_2_xy_m if tfs.n_miwd == 2 else GEOMETRY.miwd_4_xy_m
    np.testing.assert_allclose(tfs.miwd_positions(), np.array(expected), atol=1e-12)


def _random_tfs_q(tfs, rng, aligned=True):
    q = tfs.neutral()
    x, y, yaw = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)
    q[:4] = [x, y, np.cos(yaw), np.sin(yaw)]
    h, v = rng.uniform(-0.4, 0.4), rng.uniform(0.05, 1.35)
    q[tfs.q_index("rx")], q[tfs.q_index("rz")] = h, v
    if aligned:
        q[tfs.q_index("lx")], q[tfs.q_index("lz")] = h, v
    else:
        q[tfs.q_index("lx")], q[tfs.q_index("lz")] = rng.uniform(-0.4, 0.4), rng.uniform(0.05, 1.35)
    for k in range(tfs.n_miwd):
        for j in ("steer", "drive"):
            a = rng.uniform(-np.pi, np.pi)
            i = tfs.q_index(f"miwd_{k}_{j}")
            q[i : i + 2] = [np.cos(a), np.sin(a)]
    return q, (x, y, yaw, h, v)


def test_frames_sit_where_documented(tfs):
    rng = np.random.default_rng(7)
    for _ in range(50):
        q, (x, y, yaw, h, v) = _random_tfs_q(tfs, rng)
        base = tfs.frame_placement(q, "base_link")
        R = base.rotation
        np.testing.assert_allclose(base.translation, [x, y, 0.0], atol=1e-12)
        np.testing.assert_allclose(R, pin.utils.rotate("z", yaw), atol=1e-12)

        def local(frame, q=q, base=base):
            return (base.inverse() * tfs.frame_placement(q, frame)).translation

        src, det, mid = local("xray_source"), local("xray_detector"), local("beam_center")
        # aligned axes: beam along +y of base_link from source to detector, centre on y = 0 midway
        d = det - src
        np.testing.assert_allclose(d / np.linalg.norm(d), [0.0, 1.0, 0.0], atol=1e-12)
        assert np.linalg.norm(d) == pytest.approx(GEOMETRY.detector_face_y_m - GEOMETRY.source_face_y_m)
        np.testing.assert_allclose(mid, 0.5 * (src + det), atol=1e-12)
        np.testing.assert_allclose(mid, [GEOMETRY.horizontal_mid_x_m + h, 0.0, v], atol=1e-12)
        np.testing.assert_allclose(local("camera"), det, atol=1e-12)
        np.testing.assert_allclose(local("laser"), GEOMETRY.laser_xyz_m, atol=1e-12)
        # orientations: every frame has the base orientation except the laser, whose x looks along -x of base
        for frame in ("xray_source", "xray_detector", "beam_center", "camera", "miwd_0_steer_axis"):
            np.testing.assert_allclose(tfs.frame_placement(q, frame).rotation, R, atol=1e-12)
        laser_x = tfs.frame_placement(q, "laser").rotation[:, 0]
        np.testing.assert_allclose(laser_x, -R[:, 0], atol=1e-12)
        # contact points on the floor under the steer axes whatever the steer angle (zero caster trail)
        for k, (wx, wy) in enumerate(tfs.miwd_positions()):
            np.testing.assert_allclose(local(f"miwd_{k}_contact"), [wx, wy, 0.0], atol=1e-12)
            np.testing.assert_allclose(local(f"miwd_{k}_steer_axis"), [wx, wy, 0.0], atol=1e-12)


def test_source_and_detector_misaligned_when_axes_differ(tfs):
    rng = np.random.default_rng(3)
    q, _ = _random_tfs_q(tfs, rng, aligned=False)
    base = tfs.frame_placement(q, "base_link")
    src = (base.inverse() * tfs.frame_placement(q, "xray_source")).translation
    det = (base.inverse() * tfs.frame_placement(q, "xray_detector")).translation
    np.testing.assert_allclose(det[0] - src[0], q[tfs.q_index("lx")] - q[tfs.q_index("rx")], atol=1e-12)
    np.testing.assert_allclose(det[2] - src[2], q[tfs.q_index("lz")] - q[tfs.q_index("rz")], atol=1e-12)


def test_planar_root_joint_integrates_in_the_base_frame():
    tfs = tk.load_tfs()
    q = tfs.neutral()
    q[:4] = [1.0, 2.0, 0.0, 1.0]  # yaw = 90 deg
    v = np.zeros(tfs.model.nv)
    v[:3] = [1.0, 0.0, 0.0]  # forward in the base frame
    q1 = pin.integrate(tfs.model, q, v * 0.5)
    np.testing.assert_allclose(q1[:2], [1.0, 2.5], atol=1e-12)
    np.testing.assert_allclose(pin.difference(tfs.model, q, q1), v * 0.5, atol=1e-12)


# ------------------------------------------------------------------------------------------------ PA-10
def _dh(theta, d, a, alpha):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _dh_fk(q):
    """Standard DH forward kinematics of SPEC section 8, written independently of the URDF generator."""
    alpha = np.deg2rad([-90.0, 90.0, -90.0, 90.0, -90.0, 90.0, 0.0])
    d = [0.317, 0.0, 0.450, 0.0, 0.480, 0.0, 0.070]
    T = np.eye(4)
    for i in range(7):
        T = T @ _dh(q[i], d[i], 0.0, alpha[i])
    return T


def test_pa10_flange_equals_standard_dh(pa10):
    rng = np.random.default_rng(11)
    lim = np.array(PA10_PARAMS.joint_limits_rad)
    arm = [pa10.q_index(f"j{i}") for i in range(1, 8)]
    assert arm == list(range(pa10.model.nq - 7, pa10.model.nq))
    for _ in range(200):
        q = rng.uniform(pa10.model.lowerPositionLimit, pa10.model.upperPositionLimit)
        qa = rng.uniform(-lim, lim)
        q[arm] = qa
        rel = pa10.frame_placement(q, "pa10_base").inverse() * pa10.frame_placement(q, "pa10_flange")
        T = _dh_fk(qa)
        np.testing.assert_allclose(rel.translation, T[:3, 3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(rel.rotation, T[:3, :3], atol=1e-9, rtol=0)


def test_pa10_joints_limits_and_masses(pa10):
    rails = {"pa10": 0, "pa10_rail1": 1, "pa10_rail2": 2}[pa10.name]
    expected = ["rail_x", "rail_y"][:rails] + [f"j{i}" for i in range(1, 8)]
    assert pa10.joint_names == expected
    assert pa10.model.nq == pa10.model.nv == 7 + rails
    for i in range(7):
        joint = f"j{i + 1}"
        assert pa10.model.joints[pa10.model.getJointId(joint)].shortname() == "JointModelRZ"
        lo, hi, vel = pa10.joint_limits(joint)
        assert (lo, hi) == pytest.approx((-PA10_PARAMS.joint_limits_rad[i], PA10_PARAMS.joint_limits_rad[i]))
        assert vel == pytest.approx(PA10_PARAMS.max_speed_rps[i])
        assert _body_mass(pa10, joint) == pytest.approx(PA10_PARAMS.link_masses_kg[i], abs=1e-9)
    for joint, kind in zip(("rail_x", "rail_y")[:rails], ("JointModelPX", "JointModelPY"), strict=False):
        assert pa10.model.joints[pa10.model.getJointId(joint)].shortname() == kind
        lo, hi, vel = pa10.joint_limits(joint)
        assert (lo, hi, vel) == pytest.approx((-1.0, 1.0, PA10_PARAMS.rail_speed_mps))
    arm = sum(PA10_PARAMS.link_masses_kg) + PA10_PARAMS.base_mass_kg
    # rails: the fixed rail base plus one carriage per rail
    assert pa10.total_mass_kg == pytest.approx(arm + (rails + 1) * PA10_PARAMS.rail_mass_kg if rails else arm)
    np.testing.assert_array_equal(pa10.neutral(), np.zeros(pa10.model.nq))
    with pytest.raises(ModelError):
        pa10.miwd_positions()


# ------------------------------------------------------------------------------------------------ errors
@pytest.mark.parametrize("variant", ["3miwd", "", "2MIWD", None, 2])
def test_unknown_tfs_variant(variant):
    with pytest.raises(ModelError):
        tk.load_tfs(variant)


@pytest.mark.parametrize("rails", [3, -1, "1", None, True, 1.5])
def test_unknown_rails(rails):
    with pytest.raises(ModelError):
        tk.load_pa10(rails)


def test_unknown_names_and_bad_configurations():
    tfs = tk.load_tfs()
    with pytest.raises(ModelError):
        tfs.frame_id("xray_tube")
    with pytest.raises(ModelError):
        tfs.q_index("ry")
    with pytest.raises(ModelError):
        tfs.v_index("j1")
    with pytest.raises(InputError):
        tfs.frame_placement(np.zeros(3), "beam_center")
    q = tfs.neutral()
    q[5] = np.nan
    with pytest.raises(InputError):
        tfs.frame_placement(q, "beam_center")


def test_loader_generates_into_cache_without_repo(tmp_path, monkeypatch):
    monkeypatch.setattr(loader, "_REPO_URDF_DIR", tmp_path / "no-repo" / "urdf")
    monkeypatch.setenv("TFS_KIN_CACHE", str(tmp_path / "cache"))
    tfs = tk.load_tfs("4miwd")
    assert tfs.urdf_path.is_relative_to(tmp_path / "cache")
    assert tfs.urdf_path.read_text(encoding="utf-8") == urdf_text("tfs_4miwd")
    assert tk.load_pa10(2).urdf_path.parent == tfs.urdf_path.parent
    assert abs(tfs.total_mass_kg - 792.0) <= 0.5


def test_robot_pickles_by_reloading(tfs):
    import pickle

    clone = pickle.loads(pickle.dumps(tfs))
    assert clone.name == tfs.name and clone.model.nq == tfs.model.nq and clone.urdf_path == tfs.urdf_path
    q = tfs.neutral()
    np.testing.assert_allclose(
        clone.frame_placement(q, "beam_center").homogeneous, tfs.frame_placement(q, "beam_center").homogeneous
    )
    assert {"xray_source", "xray_detector", "beam_center", "laser", "camera"} <= set(clone.frame_names)


def test_repo_urdf_is_used_in_a_checkout(repo_root):
    assert tk.load_tfs().urdf_path == repo_root / "urdf" / "tfs.urdf"
    assert tk.load_pa10(1).urdf_path == repo_root / "urdf" / "pa10_rail1.urdf"
