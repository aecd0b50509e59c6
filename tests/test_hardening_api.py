"""Hostile-input hardening of the public entry points (issue 10 part 3, SPEC sections 10 and 11).

Every case hands an entry point one kind of bad input -- NaN, inf, a wrong shape or type, an empty array,
non-monotonic time, absurd units (millimetres where metres are expected, 1000 m/s), an unknown name -- and
asserts the contract of SPEC section 10: a typed error (a subclass of :class:`tfs_kin.TfsKinError`) or, where the
entry point documents one, a safe fallback whose result is finite and within limits. A raw numpy / scipy /
pinocchio / ruckig exception or a NaN result fails the case.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typed_errors import INF, NAN, assert_typed_error

import tfs_kin as tk
import tfs_kin.estimation
from tfs_kin.errors import InputError, ModelError, TfsKinError


# --------------------------------------------------------------------------------------------------- helpers
def _numbers(obj):
    """Every float found in a (nested) result: arrays, tuples, lists, dicts, objects with .angles/.speeds."""
    if obj is None or isinstance(obj, (str, bytes, bool)):
        return []
    if isinstance(obj, (int, float, np.floating, np.integer)):
        return [float(obj)]
    if isinstance(obj, np.ndarray):
        return np.asarray(obj, dtype=float).ravel().tolist() if obj.dtype.kind in "fiub" else []
    if isinstance(obj, dict):
        return [x for v in obj.values() for x in _numbers(v)]
    if isinstance(obj, (list, tuple)):
        return [x for v in obj for x in _numbers(v)]
    out = []
    for attr in ("angles", "speeds", "A", "B", "C", "D"):
        if hasattr(obj, attr):
            out += _numbers(getattr(obj, attr))
    return out


def assert_typed_error_or_finite(fn, check=None):
    """``fn()`` raises a tfs-kin error, or returns a finite result (the documented safe fallback)."""
    try:
        result = fn()
    except TfsKinError:
        return None
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"raw {type(exc).__module__}.{type(exc).__name__} instead of a TfsKinError: {exc}")
    values = np.asarray(_numbers(result), dtype=float)
    assert np.all(np.isfinite(values)), f"non-finite result {result!r:.200}"
    if check is not None:
        check(result)
    return result


@functools.cache
def tfs():
    return tk.load_tfs("2miwd")


@functools.cache
def solver():
    from tfs_kin.wheels import IcrSolver

    return IcrSolver.from_robot(tfs())


def fresh_limiter(**kw):
    from tfs_kin.wheels import SteeringLimiter

    return SteeringLimiter(solver(), **kw)


# --------------------------------------------------------------------------------------------------- robots
ROBOT_CASES = {
    "tfs-unknown-variant": lambda: tk.load_tfs("3miwd"),
    "tfs-empty-variant": lambda: tk.load_tfs(""),
    "tfs-variant-none": lambda: tk.load_tfs(None),
    "tfs-variant-int": lambda: tk.load_tfs(2),
    "pa10-rails-3": lambda: tk.load_pa10(3),
    "pa10-rails-negative": lambda: tk.load_pa10(-1),
    "pa10-rails-str": lambda: tk.load_pa10("two"),
    "pa10-rails-float": lambda: tk.load_pa10(1.5),
    "pa10-rails-none": lambda: tk.load_pa10(None),
    "frame-unknown": lambda: tfs().frame_id("no_such_frame"),
    "q-index-unknown": lambda: tfs().q_index("j9"),
    "v-index-unknown": lambda: tfs().v_index("miwd_7_steer"),
    "check-q-nan": lambda: tfs().check_q(np.full(tfs().model.nq, NAN)),
    "check-q-short": lambda: tfs().check_q(np.zeros(3)),
    "frame-placement-nan": lambda: tfs().frame_placement(np.full(tfs().model.nq, NAN), "beam_center"),
    "frame-placement-unknown": lambda: tfs().frame_placement(tfs().neutral(), "nose"),
    "pa10-miwd-positions": lambda: tk.load_pa10(0).miwd_positions(),
}


@pytest.mark.parametrize("case", sorted(ROBOT_CASES))
def test_robots_reject_bad_input(case):
    assert_typed_error(ROBOT_CASES[case])


def test_unknown_names_are_model_errors():
    assert isinstance(assert_typed_error(lambda: tk.load_tfs("3miwd")), ModelError)
    assert isinstance(assert_typed_error(lambda: tfs().frame_id("nose")), ModelError)


# --------------------------------------------------------------------------------------------------- wheels
def _wheels_cases():
    from tfs_kin.wheels import (
        IcrSolver,
        Odometry,
        SteeringLimiter,
        desaturate,
        discretize,
        optimize_state,
    )

    pos = solver().positions if hasattr(solver(), "positions") else tfs().miwd_positions()
    n = len(pos)
    return {
        "icr-ctor-nan": lambda: IcrSolver([[0.3, NAN], [-0.3, 0.0]]),
        "icr-ctor-inf": lambda: IcrSolver([[INF, 0.0], [-0.3, 0.0]]),
        "icr-ctor-1d": lambda: IcrSolver([0.3, 0.0]),
        "icr-ctor-3col": lambda: IcrSolver([[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]]),
        "icr-ctor-empty": lambda: IcrSolver(np.zeros((0, 2))),
        "icr-ctor-str": lambda: IcrSolver("wheels"),
        "icr-ctor-coincident": lambda: IcrSolver([[0.3, 0.0], [0.3, 0.0]]),
        "inverse-nan": lambda: solver().inverse((NAN, 0.0, 0.0)),
        "inverse-inf": lambda: solver().inverse((0.0, INF, 0.0)),
        "inverse-short": lambda: solver().inverse((0.1, 0.0)),
        "inverse-long": lambda: solver().inverse((0.1, 0.0, 0.0, 0.0)),
        "inverse-str": lambda: solver().inverse("fast"),
        "inverse-none": lambda: solver().inverse(None),
        "inverse-batch-nan-row": lambda: solver().inverse(np.array([[0.1, 0, 0], [NAN, 0, 0]])),
        "inverse-batch-bad-cols": lambda: solver().inverse(np.zeros((4, 2))),
        "inverse-about-nan": lambda: solver().inverse((0.1, 0.0, 0.1), about=(NAN, 0.0)),
        "inverse-about-shape": lambda: solver().inverse((0.1, 0.0, 0.1), about=(0.0, 0.0, 0.0)),
        "inverse-previous-nan": lambda: solver().inverse((0.1, 0.0, 0.0), previous=np.full(n, NAN)),
        "inverse-previous-shape": lambda: solver().inverse((0.1, 0.0, 0.0), previous=np.zeros(n + 3)),
        "forward-nan-angle": lambda: solver().forward(np.full(n, NAN), np.zeros(n)),
        "forward-inf-speed": lambda: solver().forward(np.zeros(n), np.full(n, INF)),
        "forward-shape-mismatch": lambda: solver().forward(np.zeros(n), np.zeros(n + 1)),
        "forward-empty": lambda: solver().forward(np.zeros(0), np.zeros(0)),
        "icr-nan": lambda: solver().icr((0.1, NAN, 0.2)),
        "icr-short": lambda: solver().icr((0.1,)),
        "optimize-nan-angle": lambda: optimize_state(NAN, 1.0, 0.0),
        "optimize-inf-speed": lambda: optimize_state(0.0, INF, 0.0),
        "optimize-nan-current": lambda: optimize_state(0.0, 1.0, NAN),
        "optimize-str": lambda: optimize_state("north", 1.0, 0.0),
        "desaturate-nan": lambda: desaturate([0.1, NAN], 1.0),
        "desaturate-inf": lambda: desaturate([0.1, INF], 1.0),
        "desaturate-max-zero": lambda: desaturate([0.1, 0.2], 0.0),
        "desaturate-max-negative": lambda: desaturate([0.1, 0.2], -1.0),
        "desaturate-max-nan": lambda: desaturate([0.1, 0.2], NAN),
        "desaturate-2d": lambda: desaturate(np.zeros((2, 2, 2)), 1.0),
        "discretize-nan": lambda: discretize((NAN, 0.0, 0.0), 0.001),
        "discretize-dt-zero": lambda: discretize((0.1, 0.0, 0.1), 0.0),
        "discretize-dt-negative": lambda: discretize((0.1, 0.0, 0.1), -0.001),
        "discretize-dt-nan": lambda: discretize((0.1, 0.0, 0.1), NAN),
        "discretize-short": lambda: discretize((0.1, 0.0), 0.001),
        "odometry-pose-nan": lambda: Odometry(solver(), pose=(NAN, 0.0, 0.0)),
        "odometry-pose-short": lambda: Odometry(solver(), pose=(0.0, 0.0)),
        "odometry-update-nan": lambda: Odometry(solver()).update(np.full(n, NAN), np.zeros(n)),
        "odometry-update-angles-inf": lambda: Odometry(solver()).update(np.zeros(n), np.full(n, INF)),
        "odometry-update-shape": lambda: Odometry(solver()).update(np.zeros(n + 1), np.zeros(n)),
        "odometry-update-heading-nan": lambda: Odometry(solver()).update(np.zeros(n), np.zeros(n), heading=NAN),
        "limiter-dt-zero": lambda: SteeringLimiter(solver(), dt=0.0),
        "limiter-dt-negative": lambda: SteeringLimiter(solver(), dt=-0.001),
        "limiter-dt-nan": lambda: SteeringLimiter(solver(), dt=NAN),
        "limiter-rate-negative": lambda: SteeringLimiter(solver(), max_steer_rate=-1.0),
        "limiter-speed-nan": lambda: SteeringLimiter(solver(), max_drive_speed=NAN),
        "limiter-accel-zero": lambda: SteeringLimiter(solver(), max_drive_accel=0.0),
        "limiter-angles-shape": lambda: SteeringLimiter(solver(), angles=np.zeros(n + 2)),
        "limiter-step-nan": lambda: fresh_limiter().step((NAN, 0.0, 0.0)),
        "limiter-step-inf": lambda: fresh_limiter().step((0.0, 0.0, INF)),
        "limiter-step-short": lambda: fresh_limiter().step((0.1, 0.0)),
        "limiter-step-str": lambda: fresh_limiter().step("go"),
    }


WHEEL_CASE_NAMES = sorted(
    [
        "icr-ctor-nan", "icr-ctor-inf", "icr-ctor-1d", "icr-ctor-3col", "icr-ctor-empty", "icr-ctor-str",
        "icr-ctor-coincident", "inverse-nan", "inverse-inf", "inverse-short", "inverse-long", "inverse-str",
        "inverse-none", "inverse-batch-nan-row", "inverse-batch-bad-cols", "inverse-about-nan",
        "inverse-about-shape", "inverse-previous-nan", "inverse-previous-shape", "forward-nan-angle",
        "forward-inf-speed", "forward-shape-mismatch", "forward-empty", "icr-nan", "icr-short",
        "optimize-nan-angle", "optimize-inf-speed", "optimize-nan-current", "optimize-str", "desaturate-nan",
        "desaturate-inf", "desaturate-max-zero", "desaturate-max-negative", "desaturate-max-nan",
        "desaturate-2d", "discretize-nan", "discretize-dt-zero", "discretize-dt-negative", "discretize-dt-nan",
        "discretize-short", "odometry-pose-nan", "odometry-pose-short", "odometry-update-nan",
        "odometry-update-angles-inf", "odometry-update-shape", "odometry-update-heading-nan",
        "limiter-dt-zero", "limiter-dt-negative", "limiter-dt-nan", "limiter-rate-negative",
        "limiter-speed-nan", "limiter-accel-zero", "limiter-angles-shape", "limiter-step-nan",
        "limiter-step-inf", "limiter-step-short", "limiter-step-str",
    ]
)  # fmt: skip


@pytest.mark.parametrize("case", WHEEL_CASE_NAMES)
def test_wheels_reject_bad_input(case):
    assert_typed_error(_wheels_cases()[case])


def test_limiter_absurd_speed_is_limited():
    """1000 m/s (mm/s passed as m/s): the limiter's documented fallback is commands within its limits."""
    lim = fresh_limiter(max_drive_speed=1.5, max_steer_rate=2 * math.pi)

    def check(result):
        states, achieved = result
        assert np.all(np.abs(states.speeds) <= 1.5 + 1e-9)
        assert np.all(np.isfinite(achieved))

    for _ in range(5):
        assert_typed_error_or_finite(lambda: lim.step((1000.0, 0.0, 0.0)), check)


def test_inverse_absurd_speed_is_finite():
    assert_typed_error_or_finite(lambda: solver().inverse((1000.0, -1000.0, 500.0)))


_FLOATS = st.one_of(
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False), st.sampled_from([NAN, INF, -INF, 0.0, 1e-300])
)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_FLOATS, min_size=3, max_size=3))
def test_inverse_never_returns_nan(twist):
    """Any float triple up to 1e6 m/s, NaN and inf included: typed error, or finite angles/speeds."""
    assert_typed_error_or_finite(lambda: solver().inverse(tuple(twist)))


def test_inverse_batch_property_10k():
    """10^4 random twists in one vectorised call (seeded): finite states and forward(inverse(t)) == t (for
    moving wheels); the same
    batch with one NaN row anywhere is a typed error, never a partly-NaN result."""
    rng = np.random.default_rng(10)
    twists = rng.normal(0.0, [1.0, 1.0, 1.5], size=(10_000, 3)) * rng.choice([1e-6, 1.0, 1e3], size=(10_000, 1))
    st_all = solver().inverse(twists)
    angles, speeds = np.asarray(st_all.angles), np.asarray(st_all.speeds)
    assert angles.shape == speeds.shape == (10_000, len(tfs().miwd_positions()))
    assert np.all(np.isfinite(angles)) and np.all(np.isfinite(speeds))
    assert np.all(angles > -np.pi - 1e-12) and np.all(angles <= np.pi + 1e-12)
    moving = np.flatnonzero(np.all(np.abs(speeds) > 1e-3, axis=1))  # ~0 speed: documented angle hold
    for k in rng.choice(moving, size=20, replace=False):
        twist, _ = solver().forward(angles[k], speeds[k])
        np.testing.assert_allclose(twist, twists[k], rtol=1e-6, atol=1e-9)
    for k in (0, 4_321, 9_999):
        bad = twists.copy()
        bad[k, k % 3] = NAN if k % 2 else INF
        assert_typed_error(lambda b=bad: solver().inverse(b))


_INJECT_TEXT = st.text(alphabet="estopbumrnaigwhkl-@0123456789.+eE \tnaninf", max_size=16)


@settings(max_examples=300, deadline=None)
@given(_INJECT_TEXT)
def test_parse_inject_fuzz(text):
    """Any string: a valid Injection with a finite time >= 0 and a known fault, or a typed error."""
    try:
        inj = tk.safety.parse_inject(text)
    except TfsKinError:
        return
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"raw {type(exc).__name__} for {text!r}: {exc}")
    fields = {k: getattr(inj, k) for k in dir(inj) if not k.startswith("_") and not callable(getattr(inj, k))}
    times = [v for v in fields.values() if isinstance(v, float)]
    assert times and all(math.isfinite(t) and t >= 0.0 for t in times), (text, fields)
    assert any(v in tk.safety.FAULTS for v in fields.values() if isinstance(v, str)), (text, fields)


# --------------------------------------------------------------------------------------------------- ik
IK_CASES = {
    "pinv-nan": lambda: tk.ik.svd_pinv(np.full((6, 7), NAN)),
    "pinv-inf": lambda: tk.ik.svd_pinv(np.diag([INF, 1.0, 1.0, 1.0, 1.0, 1.0])),
    "pinv-1d": lambda: tk.ik.svd_pinv(np.ones(6)),
    "pinv-3d": lambda: tk.ik.svd_pinv(np.ones((2, 3, 4))),
    "pinv-empty": lambda: tk.ik.svd_pinv(np.zeros((0, 0))),
    "pinv-str": lambda: tk.ik.svd_pinv("J"),
    "pinv-cond-zero": lambda: tk.ik.svd_pinv(np.eye(3), cond_max=0.0),
    "pinv-cond-negative": lambda: tk.ik.svd_pinv(np.eye(3), cond_max=-5.0),
    "pinv-cond-nan": lambda: tk.ik.svd_pinv(np.eye(3), cond_max=NAN),
    "damped-negative": lambda: tk.ik.damped_pinv(np.eye(3), damping=-1.0),
    "damped-nan-j": lambda: tk.ik.damped_pinv(np.full((3, 3), NAN), damping=0.1),
}


@pytest.mark.parametrize("case", sorted(IK_CASES))
def test_ik_rejects_bad_input(case):
    assert_typed_error(IK_CASES[case])


def test_pinv_of_zero_matrix_is_finite():
    """A rank-0 Jacobian (fully singular): the truncation rule's fallback is the zero matrix, finite."""
    out = assert_typed_error_or_finite(lambda: tk.ik.svd_pinv(np.zeros((6, 7))))
    if out is not None:
        assert np.asarray(out).shape == (7, 6)


# --------------------------------------------------------------------------------------------------- motion
def _rec(t=None, joints=None):
    from tfs_kin.motion import Recording

    t = np.linspace(0.0, 1.0, 11) if t is None else t
    joints = {"knee_left": np.zeros((len(t), 3)) + [0.0, 0.1, 0.5]} if joints is None else joints
    return Recording(np.asarray(t, dtype=float), joints)


@functools.cache
def _gait():
    return tk.motion.synthetic("gait", height_in=66, seed=0)


RECORDING_CASES = {
    "time-decreasing": lambda: _rec(t=np.array([0.0, 0.2, 0.1, 0.3])),
    "time-repeated": lambda: _rec(t=np.array([0.0, 0.1, 0.1, 0.3])),
    "time-nan": lambda: _rec(t=np.array([0.0, NAN, 0.2, 0.3])),
    "time-2d": lambda: _rec(t=np.zeros((3, 2)), joints={}),
    "joint-shape": lambda: _rec(joints={"knee_left": np.zeros((11, 2))}),
    "joint-length": lambda: _rec(joints={"knee_left": np.zeros((7, 3))}),
    "joint-inf": lambda: _rec(joints={"knee_left": np.full((11, 3), INF)}),
}


@pytest.mark.parametrize("case", sorted(RECORDING_CASES))
def test_recording_rejects_bad_input(case):
    assert_typed_error(RECORDING_CASES[case])


SYNTHETIC_CASES = {
    "unknown-activity": lambda: tk.motion.synthetic("moonwalk"),
    "activity-none": lambda: tk.motion.synthetic(None),
    "height-zero": lambda: tk.motion.synthetic("gait", height_in=0),
    "height-negative": lambda: tk.motion.synthetic("gait", height_in=-66),
    "height-nan": lambda: tk.motion.synthetic("gait", height_in=NAN),
    "height-inf": lambda: tk.motion.synthetic("gait", height_in=INF),
    "height-mm": lambda: tk.motion.synthetic("gait", height_in=1676),  # 66 in given in mm
    "height-str": lambda: tk.motion.synthetic("gait", height_in="tall"),
}


@pytest.mark.parametrize("case", sorted(SYNTHETIC_CASES))
def test_synthetic_rejects_bad_input(case):
    assert_typed_error(SYNTHETIC_CASES[case])


def _gapped():
    """The synthetic gait with a 0.1 s marker gap (NaN) in the left knee."""
    g = _gait()
    knee = np.array(g.joints["knee_left"], dtype=float)
    knee[100:106] = NAN
    return g.replace(joints={**g.joints, "knee_left": knee})


def test_nan_joint_samples_are_flagged_gaps_and_filled():
    """NaN joint samples are the documented marker gaps: flagged, and preprocess bridges them (finite)."""
    rec = _gapped()
    assert rec.has_gaps and "knee_left" in rec.gaps
    out = tk.motion.preprocess(rec)
    for xyz in out.joints.values():
        assert np.all(np.isfinite(xyz))


PREPROCESS_CASES = {
    "rate-zero": lambda: tk.motion.preprocess(_gait(), rate_hz=0.0),
    "rate-negative": lambda: tk.motion.preprocess(_gait(), rate_hz=-60.0),
    "rate-nan": lambda: tk.motion.preprocess(_gait(), rate_hz=NAN),
    "rate-inf": lambda: tk.motion.preprocess(_gait(), rate_hz=INF),
    "cutoff-above-nyquist": lambda: tk.motion.preprocess(_gait(), rate_hz=60.0, cutoff_hz=45.0),
    "cutoff-negative": lambda: tk.motion.preprocess(_gait(), cutoff_hz=-3.0),
    "cutoff-nan": lambda: tk.motion.preprocess(_gait(), cutoff_hz=NAN),
    "frame-unknown": lambda: tk.motion.preprocess(_gait(), frame="sideways"),
    "reference-unknown": lambda: tk.motion.preprocess(_gait(), stationary=True, reference="tail"),
    "order-zero": lambda: tk.motion.preprocess(_gait(), order=0),
    "max-gap-negative": lambda: tk.motion.preprocess(_gapped(), max_gap_s=-1.0),
    "gap-too-long": lambda: tk.motion.preprocess(_gapped(), max_gap_s=0.01),
    "origin-unknown": lambda: tk.motion.preprocess(_gait(), origin_z="ceiling"),
    "resample-rate-zero": lambda: tk.motion.resample(_gait(), rate_hz=0.0),
    "lowpass-cutoff-zero": lambda: tk.motion.lowpass(_gait(), cutoff_hz=0.0),
}


@pytest.mark.parametrize("case", sorted(PREPROCESS_CASES))
def test_preprocess_rejects_bad_input(case):
    assert_typed_error(PREPROCESS_CASES[case])


def test_preprocess_of_a_two_sample_recording():
    """Too short to filter: typed error or a finite (documented) result."""
    rec = _rec(t=np.array([0.0, 0.01]), joints={"chest": np.zeros((2, 3)) + [0, 0, 1.3]})
    assert_typed_error_or_finite(lambda: tk.motion.preprocess(rec).time)


# ---------------------------------------------------------------------------------- motion readers (files)
GARBAGE = {
    "empty.txt": b"",
    "blank.csv": b"\n\n   \n",
    "binary.bvh": bytes(range(256)) * 4,
    "words.trc": b"this is not a motion capture file\nat all\n",
    "numbers.txt": b"1 2 3\n4 5\n6\n",
    "header-only.bvh": b"HIERARCHY\nROOT Hips\n{\n",
    "nan.csv": b"time,x,y,z\nnan,nan,nan,nan\nnan,nan,nan,nan\n",
    "utf16.trc": "PathFileType\t4\t(X/Y/Z)\n".encode("utf-16"),
}


@pytest.mark.parametrize("name", sorted(GARBAGE))
def test_load_garbage_file(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(GARBAGE[name])
    assert isinstance(assert_typed_error(lambda: tk.motion.load(path)), TfsKinError)


def test_load_missing_file_and_directory(tmp_path):
    assert_typed_error(lambda: tk.motion.load(tmp_path / "absent.trc"))
    assert_typed_error(lambda: tk.motion.load(tmp_path))


def test_load_unknown_format_name(tmp_path):
    path = tmp_path / "x.trc"
    path.write_text("garbage\n")
    assert_typed_error(lambda: tk.motion.load(path, format="mpeg"))


def _real_files(root):
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix.lower() in (".bvh", ".trc", ".csv", ".txt"))
    # one file per folder is enough here; tests/test_motion_fuzz.py fuzzes the readers in depth
    seen, out = set(), []
    for p in files:
        if p.parent not in seen and p.name != "SOURCE.md":
            seen.add(p.parent)
            out.append(p)
    return out


def test_load_truncated_real_files(shared_motion, tmp_path):
    """Each real recording cut mid-line (at 5 %, 37 % of its size): typed error or a finite recording."""
    files = _real_files(shared_motion)
    assert files
    for src in files:
        data = src.read_bytes()[:2_000_000]
        for frac in (0.05, 0.37):
            dst = tmp_path / src.parent.name / src.name
            dst.parent.mkdir(exist_ok=True)
            dst.write_bytes(data[: max(1, int(len(data) * frac))])
            rec = assert_typed_error_or_finite(lambda d=dst: tk.motion.load(d).time)
            if rec is not None:
                assert np.all(np.diff(rec) > 0)


def test_load_real_file_with_nan_and_reversed_time(shared_motion, tmp_path):
    """A TRC with NaN coordinates and with two frames swapped: typed error or a finite, increasing recording."""
    trc = next(shared_motion.rglob("*.trc"))
    lines = trc.read_text(errors="replace").splitlines()[:400]
    body = [i for i, ln in enumerate(lines) if ln[:1].isdigit()]
    assert len(body) > 20
    nan_lines = list(lines)
    cells = nan_lines[body[10]].split("\t")
    nan_lines[body[10]] = "\t".join(cells[:2] + ["nan"] * (len(cells) - 2))
    swapped = list(lines)
    swapped[body[5]], swapped[body[6]] = swapped[body[6]], swapped[body[5]]
    for name, text in (("nan.trc", nan_lines), ("swapped.trc", swapped)):
        path = tmp_path / name
        path.write_text("\n".join(text) + "\n")

        def check(rec):
            assert np.all(np.diff(rec.time) > 0)
            # NaN joint samples are documented marker gaps; the pipeline bridges them or raises typed
            out = assert_typed_error_or_finite(lambda: tk.motion.preprocess(rec).joints)
            if out is not None:
                assert all(np.all(np.isfinite(xyz)) for xyz in out.values())

        assert_typed_error_or_finite(lambda p=path: tk.motion.load(p), check)


# --------------------------------------------------------------------------------------------------- trajectories
PLAN_OK = dict(max_velocity=[1.0, 1.0], max_acceleration=[2.0, 2.0], max_jerk=[20.0, 20.0])


def _plan(current=(0.0, 0.0), target=(0.3, -0.2), **kw):
    args = dict(PLAN_OK)
    args.update(kw)
    return tk.trajectories.plan(current, target, **args)


PLAN_CASES = {
    "current-nan": lambda: _plan(current=(NAN, 0.0)),
    "target-inf": lambda: _plan(target=(INF, 0.0)),
    "shape-mismatch": lambda: _plan(target=(0.1, 0.2, 0.3)),
    "empty": lambda: _plan(current=(), target=(), max_velocity=[], max_acceleration=[], max_jerk=[]),
    "vmax-zero": lambda: _plan(max_velocity=[0.0, 1.0]),
    "vmax-negative": lambda: _plan(max_velocity=[-1.0, 1.0]),
    "amax-nan": lambda: _plan(max_acceleration=[NAN, 1.0]),
    "jerk-inf": lambda: _plan(max_jerk=[INF, 1.0]),
    "limits-shape": lambda: _plan(max_velocity=[1.0, 1.0, 1.0]),
    "min-above-max": lambda: _plan(min_position=[1.0, 1.0], max_position=[-1.0, -1.0]),
    "target-outside-limits": lambda: _plan(target=(5.0, 0.0), min_position=[-1, -1], max_position=[1, 1]),
    "current-outside-limits": lambda: _plan(current=(5.0, 0.0), min_position=[-1, -1], max_position=[1, 1]),
    "velocity-nan": lambda: _plan(current_velocity=[NAN, 0.0]),
    "velocity-shape": lambda: _plan(current_velocity=[0.0, 0.0, 0.0]),
    "braking-crosses-limit": lambda: _plan(
        current=(0.9, 0.0),
        target=(0.0, 0.0),
        current_velocity=[1.0, 0.0],
        min_position=[-1, -1],
        max_position=[1, 1],
        max_acceleration=[0.1, 0.1],
    ),
    "str": lambda: _plan(current="home"),
    "min-duration-negative": lambda: _plan(minimum_duration=-1.0),
    "sync-unknown": lambda: _plan(synchronization="sometimes"),
}


@pytest.mark.parametrize("case", sorted(PLAN_CASES))
def test_plan_rejects_bad_input(case):
    assert_typed_error(PLAN_CASES[case])


def test_plan_at_time_outside_is_clamped_or_typed():
    traj = _plan()
    for t in (-1.0, traj.duration + 5.0):
        assert_typed_error_or_finite(lambda t=t: traj.at_time(t))
    assert_typed_error(lambda: traj.at_time(NAN))


def _smoother(**kw):
    args = dict(dofs=2, dt=0.001, max_velocity=[1.0, 1.0], max_acceleration=[2.0, 2.0], max_jerk=[20.0, 20.0])
    args.update(kw)
    return tk.trajectories.OnlineSmoother(**args)


SMOOTHER_CASES = {
    "dofs-zero": lambda: _smoother(dofs=0, max_velocity=[], max_acceleration=[], max_jerk=[]),
    "dofs-negative": lambda: _smoother(dofs=-2),
    "dofs-str": lambda: _smoother(dofs="two"),
    "dt-zero": lambda: _smoother(dt=0.0),
    "dt-nan": lambda: _smoother(dt=NAN),
    "vmax-nan": lambda: _smoother(max_velocity=[NAN, 1.0]),
    "vmax-shape": lambda: _smoother(max_velocity=[1.0, 1.0, 1.0]),
    "jerk-zero": lambda: _smoother(max_jerk=[0.0, 1.0]),
    "initial-nan": lambda: _smoother(initial_position=[NAN, 0.0]),
    "initial-outside": lambda: _smoother(initial_position=[5.0, 0.0], min_position=[-1, -1], max_position=[1, 1]),
    "update-nan": lambda: _smoother().update([NAN, 0.0]),
    "update-inf": lambda: _smoother().update([0.0, -INF]),
    "update-shape": lambda: _smoother().update([0.1]),
    "update-str": lambda: _smoother().update("there"),
}


@pytest.mark.parametrize("case", sorted(SMOOTHER_CASES))
def test_smoother_rejects_bad_input(case):
    assert_typed_error(SMOOTHER_CASES[case])


def test_smoother_nan_target_does_not_poison_state():
    """After a rejected NaN target the smoother keeps working and stays finite and within limits."""
    sm = _smoother(min_position=[-1.0, -1.0], max_position=[1.0, 1.0])
    sm.update([0.2, 0.1])
    assert_typed_error(lambda: sm.update([NAN, 0.1]))
    for _ in range(50):
        p, v, a = sm.update([0.2, 0.1])
    assert np.all(np.isfinite(p + v + a))
    for _ in range(3000):  # an absurd (mm-as-m) target far outside the position limits
        p, v, a = assert_typed_error_or_finite(lambda: sm.update([200.0, -100.0])) or (p, v, a)
    assert np.all(np.abs(p) <= 1.0 + 1e-9) and np.all(np.abs(v) <= 1.0 + 1e-6)


TIME_SCALING_CASES = {
    "t-decreasing": lambda: tk.trajectories.time_scaling([0, 0.2, 0.1, 0.3], np.zeros((4, 1)), [1.0]),
    "t-nan": lambda: tk.trajectories.time_scaling([0, NAN, 0.2, 0.3], np.zeros((4, 1)), [1.0]),
    "positions-nan": lambda: tk.trajectories.time_scaling(np.linspace(0, 1, 8), np.full((8, 1), NAN), [1.0]),
    "length-mismatch": lambda: tk.trajectories.time_scaling(np.linspace(0, 1, 8), np.zeros((5, 1)), [1.0]),
    "vmax-zero": lambda: tk.trajectories.time_scaling(np.linspace(0, 1, 8), np.zeros((8, 1)), [0.0]),
    "vmax-shape": lambda: tk.trajectories.time_scaling(np.linspace(0, 1, 8), np.zeros((8, 2)), [1.0, 1.0, 1.0]),
    "empty": lambda: tk.trajectories.time_scaling([], np.zeros((0, 1)), [1.0]),
}


@pytest.mark.parametrize("case", sorted(TIME_SCALING_CASES))
def test_time_scaling_rejects_bad_input(case):
    assert_typed_error(TIME_SCALING_CASES[case])


def test_limits_for_unknown_joint():
    assert_typed_error(lambda: tk.trajectories.limits_for(tfs(), ["rx", "elbow"]))


# --------------------------------------------------------------------------------------------------- dynamics
DYNAMICS_CASES = {
    "unknown-channel": lambda: tk.dynamics.coupled_state_space(["platform", "ry"]),
    "empty-channels": lambda: tk.dynamics.coupled_state_space([]),
    "duplicate-channels": lambda: tk.dynamics.coupled_state_space(["rx", "rx"]),
    "channels-str-not-list": lambda: tk.dynamics.coupled_state_space("platform,rx"),
    "unknown-params": lambda: tk.dynamics.coupled_state_space(["platform"], params="guessed"),
    "params-none": lambda: tk.dynamics.coupled_state_space(["platform"], params=None),
    "channel-parameters-unknown": lambda: tk.dynamics.channel_parameters("guessed"),
    "channel-parameters-horizontal": lambda: tk.dynamics.channel_parameters(horizontal="viscous-ish"),
    "transfer-unknown": lambda: tk.dynamics.transfer_matrix(["lz", "hz"]),
}


@pytest.mark.parametrize("case", sorted(DYNAMICS_CASES))
def test_dynamics_rejects_bad_input(case):
    assert_typed_error(DYNAMICS_CASES[case])


# --------------------------------------------------------------------------------------------------- whole body
@functools.cache
def _tracker():
    return tk.wholebody.WholeBodyTracker(tfs(), dt=0.001)


def _station():
    """A neutral configuration, its on-station torso and a joint target on the beam centre."""
    trk = _tracker()
    q = tfs().neutral()
    torso = trk.nominal_torso(q)
    beam = tfs().frame_placement(q, "beam_center").translation
    return trk, q, torso, tuple(beam)


def _step(q=None, target=None, torso=None, **kw):
    trk, q0, torso0, beam = _station()
    return trk.step(
        q0 if q is None else q, beam if target is None else target, torso0 if torso is None else torso, **kw
    )


TRACKER_CASES = {
    "ctor-dt-zero": lambda: tk.wholebody.WholeBodyTracker(tfs(), dt=0.0),
    "ctor-dt-negative": lambda: tk.wholebody.WholeBodyTracker(tfs(), dt=-0.001),
    "ctor-dt-nan": lambda: tk.wholebody.WholeBodyTracker(tfs(), dt=NAN),
    "ctor-unknown-solver": lambda: tk.wholebody.WholeBodyTracker(tfs(), solver="simplex-by-hand"),
    "ctor-pa10": lambda: tk.wholebody.WholeBodyTracker(tk.load_pa10(0)),
    "step-q-nan": lambda: _step(q=np.full(tfs().model.nq, NAN)),
    "step-q-short": lambda: _step(q=np.zeros(4)),
    "step-q-unnormalised-yaw": lambda: _step(q=np.r_[0.0, 0.0, 5.0, 5.0, tfs().neutral()[4:]]),
    "step-target-nan": lambda: _step(target=(NAN, 0.0, 0.5)),
    "step-target-short": lambda: _step(target=(0.0, 0.5)),
    "step-torso-inf": lambda: _step(torso=(0.0, INF, 0.0)),
    "step-torso-short": lambda: _step(torso=(0.0, 0.0)),
    "step-joint-velocity-nan": lambda: _step(joint_velocity=(NAN, 0.0, 0.0)),
    "step-torso-velocity-shape": lambda: _step(torso_velocity=(0.0, 0.0, 0.0, 0.0)),
    "nominal-torso-nan": lambda: _tracker().nominal_torso(np.full(tfs().model.nq, NAN)),
}


@pytest.mark.parametrize("case", sorted(TRACKER_CASES))
def test_wholebody_rejects_bad_input(case):
    assert_typed_error(TRACKER_CASES[case])


def _within_tracker_limits(v):
    lim = _tracker().limits
    v = np.asarray(v, dtype=float)
    assert v.shape == (tfs().model.nv,)
    assert np.hypot(v[0], v[1]) <= lim.platform_speed_mps + 1e-6
    assert abs(v[2]) <= lim.platform_yaw_rate_rps + 1e-6
    for joint, vmax in (
        ("rx", lim.horizontal_speed_mps),
        ("lx", lim.horizontal_speed_mps),
        ("rz", lim.vertical_speed_mps),
        ("lz", lim.vertical_speed_mps),
    ):
        assert abs(v[tfs().v_index(joint)]) <= vmax + 1e-6


@pytest.mark.parametrize(
    "kw",
    [
        {"joint_velocity": (1000.0, 0.0, 0.0)},  # mm/s passed as m/s
        {"target": (0.0, 0.0, 66.0)},  # a 66 m tall subject
        {"target": (1000.0, -1000.0, 0.5)},
        {"torso": (500.0, 0.0, 0.0), "torso_velocity": (0.0, 1000.0, 0.0)},
    ],
    ids=["ff-1000mps", "target-66m", "target-1km", "torso-far"],
)
def test_wholebody_absurd_units_stay_within_limits(kw):
    """Absurd but finite targets: a typed error, or a command that respects every velocity limit."""
    _, q, _, _ = _station()
    assert_typed_error_or_finite(lambda: _step(q=q, **kw), _within_tracker_limits)


# --------------------------------------------------------------------------------------------------- safety
@pytest.mark.parametrize(
    "text",
    [
        "",
        "estop",
        "estop@",
        "@1.0",
        "fire@1.0",
        "estop@soon",
        "estop@-1",
        "estop@nan",
        "estop@inf",
        "estop@1@2",
        "ESTOP @ 1",
    ],
)
def test_parse_inject_rejects_malformed(text):
    assert_typed_error(lambda: tk.safety.parse_inject(text))


def test_parse_inject_accepts_every_fault():
    for fault in ("estop", "remote-estop", "bumper", "sonar", "watchdog", "misalign", "beam-leak"):
        inj = tk.safety.parse_inject(f"{fault}@1.5")
        assert inj is not None


# --------------------------------------------------------------------------------------------------- metrics / report
METRIC_CASES = {
    "effort-nan": lambda: tk.metrics.effort_pct([1.0, NAN]),
    "effort-limit-zero": lambda: tk.metrics.effort_pct([1.0, 2.0], limit_v=0.0),
    "error-stats-nan": lambda: tk.metrics.error_stats_mm(np.array([0.001, NAN]), "joint_error"),
    "travel-inf": lambda: tk.metrics.travel_used_mm([0.0, INF]),
    "saturated-dt-zero": lambda: tk.metrics.time_saturated_s([1.0, 2.0], dt_s=0.0),
}


@pytest.mark.parametrize("case", sorted(METRIC_CASES))
def test_metrics_reject_bad_input(case):
    assert_typed_error(METRIC_CASES[case])


def test_metrics_of_an_empty_series_are_null():
    """The documented fallback for an empty error series: None (JSON null), never NaN."""
    out = tk.metrics.error_stats_mm(np.zeros(0), "joint_error")
    assert set(out.values()) == {None}


def test_report_never_writes_nan(tmp_path):
    """JSON has no NaN: a non-finite metric is a typed error or is written as null."""
    import json

    res = tk.report.StudyResult("follow", {"activity": "gait"}, {"joint_error_max_mm": NAN}, wall_s=1.0)
    path = tmp_path / "r.json"
    try:
        tk.report.write_json(res, path)
    except TfsKinError:
        return
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text)


# --------------------------------------------------------------------------------------------------- viz
VIZ_CASES = {
    "scene-q-nan": lambda p: tk.viz.write_scene_html(p / "a.html", tfs(), q=np.full(tfs().model.nq, NAN)),
    "scene-q-short": lambda p: tk.viz.write_scene_html(p / "b.html", tfs(), q=np.zeros(3)),
    "anim-time-decreasing": lambda p: tk.viz.write_animation_html(
        p / "c.html", tfs(), [0.0, 0.2, 0.1], np.tile(tfs().neutral(), (3, 1))
    ),
    "anim-length-mismatch": lambda p: tk.viz.write_animation_html(
        p / "d.html", tfs(), [0.0, 0.1], np.tile(tfs().neutral(), (3, 1))
    ),
    "anim-q-nan": lambda p: tk.viz.write_animation_html(
        p / "e.html", tfs(), [0.0, 0.1], np.full((2, tfs().model.nq), NAN)
    ),
    "anim-fps-zero": lambda p: tk.viz.write_animation_html(
        p / "f.html", tfs(), [0.0, 0.1], np.tile(tfs().neutral(), (2, 1)), fps=0.0
    ),
}


@pytest.mark.parametrize("case", sorted(VIZ_CASES))
def test_viz_rejects_bad_input(tmp_path, case):
    assert_typed_error(lambda: VIZ_CASES[case](tmp_path))


# --------------------------------------------------------------------------------------------------- estimation
def test_kinematic_filter_rejects_or_holds_nan():
    """A NaN / inf frame never reaches the estimate: it is rejected (False or typed error) and the state holds."""
    kf = tfs_kin.estimation.KinematicFilter(3)
    for k in range(10):
        kf.update(0.01 * k, [0.1 * k, 0.0, 0.5])
    before = np.asarray(kf.predict(0.1)[0] if isinstance(kf.predict(0.1), tuple) else kf.predict(0.1))
    for bad in ([NAN, 0.0, 0.5], [0.0, INF, 0.5]):
        try:
            accepted = kf.update(0.1, bad)
        except TfsKinError:
            accepted = False
        assert not accepted
    after = kf.predict(0.1)
    after = np.asarray(after[0] if isinstance(after, tuple) else after)
    assert np.all(np.isfinite(after))
    np.testing.assert_allclose(after, before)


ESTIMATION_CASES = {
    "dim-zero": lambda: tfs_kin.estimation.KinematicFilter(0),
    "noise-negative": lambda: tfs_kin.estimation.KinematicFilter(3, process_noise=-1.0),
    "update-shape": lambda: tfs_kin.estimation.KinematicFilter(3).update(0.0, [0.0, 0.0]),
}


def test_estimation_rejects_bad_clock():
    """A NaN capture time or a clock running backwards: the sample is rejected (False) or a typed error."""
    kf = tfs_kin.estimation.KinematicFilter(3)
    kf.update(0.0, [0.0, 0.0, 0.5])
    kf.update(0.1, [0.01, 0.0, 0.5])
    for t in (NAN, INF):
        try:
            accepted = kf.update(t, [0.0, 0.0, 0.5])
        except TfsKinError:
            accepted = False
        assert accepted is False
    out = assert_typed_error_or_finite(
        lambda: tfs_kin.estimation.filter_series([0.0, 0.2, 0.1], np.zeros((3, 3)), [0.0, 0.1])
    )
    assert out is None or np.all(np.isfinite(np.asarray(out[0], dtype=float)))


@pytest.mark.parametrize("case", sorted(ESTIMATION_CASES))
def test_estimation_rejects_bad_input(case):
    assert_typed_error(ESTIMATION_CASES[case])


def test_error_classes_are_builtin_compatible():
    assert issubclass(InputError, ValueError) and issubclass(InputError, TfsKinError)
