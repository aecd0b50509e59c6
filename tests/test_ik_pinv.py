"""svd_pinv follows the seed's truncation rule (eqs 131-134); damped_pinv; the compiled step uses the same rule."""

from __future__ import annotations

import numpy as np
import pytest

from tfs_kin.errors import InputError
from tfs_kin.ik import damped_pinv, svd_pinv
from tfs_kin.ik.kernels import limited_step, log3, pose_error6
from tfs_kin.ik.pinv import truncation_gains


def _orthogonal(rng, n):
    q, r = np.linalg.qr(rng.normal(size=(n, n)))
    return q * np.sign(np.diag(r))


def _build(s, rng, m=6, n=7):
    """J = U diag(s) V^T with known singular values s (descending)."""
    U = _orthogonal(rng, m)
    V = _orthogonal(rng, n)
    S = np.zeros((m, n))
    S[: len(s), : len(s)] = np.diag(s)
    return U @ S @ V.T, U, V


def _expected(U, V, s, keep):
    g = np.where(keep, 1.0 / np.where(np.asarray(s) > 0, s, 1.0), 0.0)
    m, n = U.shape[0], V.shape[0]
    G = np.zeros((n, m))
    G[: len(s), : len(s)] = np.diag(g)
    return V @ G @ U.T


@pytest.mark.parametrize(
    ("s", "keep"),
    [
        ([1.0, 0.5, 0.2, 0.1, 0.05, 0.01], [1, 1, 1, 1, 1, 1]),  # sigma1/sigma6 = 100: plain pseudoinverse
        ([1.0, 0.5, 0.2, 0.1, 0.05, 1 / 310], [1, 1, 1, 1, 1, 0]),  # sigma1/sigma6 > 300: drop 1/sigma6 (eq 133)
        ([1.0, 0.5, 0.2, 0.1, 1 / 290, 1 / 310], [1, 1, 1, 1, 1, 0]),  # sigma5 just inside
        ([1.0, 0.5, 0.2, 0.1, 1 / 320, 1 / 500], [1, 1, 1, 1, 0, 0]),  # both > 300: drop 5 and 6 (eq 134)
        ([2.0, 1.0, 0.5, 0.2, 0.1, 0.0], [1, 1, 1, 1, 1, 0]),  # exact zero: never inverted
    ],
)
def test_svd_pinv_seed_rule(s, keep):
    rng = np.random.default_rng(1)
    J, U, V = _build(s, rng)
    want = _expected(U, V, s, np.array(keep, dtype=bool))
    assert np.allclose(svd_pinv(J), want, atol=1e-9 * max(1.0, np.abs(want).max()))


def test_threshold_is_strict_and_scales_with_cond_max():
    s = np.array([3.0, 1.0, 0.01])  # ratios 3, 300
    g, dropped = truncation_gains(s, 300.0)
    assert dropped == 0 and g[2] == pytest.approx(100.0)  # exactly 300 is kept ("> 300" drops)
    g, dropped = truncation_gains(s, 299.0)
    assert dropped == 1 and g[2] == 0.0
    g, dropped = truncation_gains(s, 2.0)
    assert dropped == 2 and list(g[1:]) == [0.0, 0.0]


def test_max_drop_reproduces_the_seeds_two_checks():
    rng = np.random.default_rng(2)
    s = [1.0, 0.5, 0.2, 1 / 400, 1 / 500, 1 / 600]
    J, U, V = _build(s, rng)
    # SPEC rule: every sigma with sigma1/sigma_i > 300 is dropped; the seed only looked at sigma5 and sigma6
    assert np.allclose(svd_pinv(J), _expected(U, V, s, np.array([1, 1, 1, 0, 0, 0], bool)), atol=1e-8)
    assert np.allclose(svd_pinv(J, max_drop=2), _expected(U, V, s, np.array([1, 1, 1, 1, 0, 0], bool)), atol=1e-6)


def test_many_random_spectra_vectorised():
    """2000 seeded random Jacobians with log-uniform spectra: svd_pinv == V diag(g) U^T with the rule."""
    rng = np.random.default_rng(3)
    for _ in range(2000):
        m, n = 6, int(rng.integers(6, 10))
        s = np.sort(10.0 ** rng.uniform(-4, 1, size=m))[::-1]
        J, U, V = _build(s, rng, m, n)
        keep = s[0] / s <= 300.0
        got = svd_pinv(J)
        want = _expected(U, V, s, keep)
        # values within 1e-6 of the threshold may go either way under rounding: skip those
        if np.any(np.abs(s[0] / s - 300.0) < 1e-6 * 300.0):
            continue
        assert np.allclose(got, want, rtol=1e-7, atol=1e-9 / s[keep].min())
        assert np.all(np.isfinite(got))


def test_zero_and_bad_inputs():
    assert np.array_equal(svd_pinv(np.zeros((6, 7))), np.zeros((7, 6)))
    for bad in (np.full((6, 7), np.nan), np.ones(6), [[]], "abc"):
        with pytest.raises(InputError):
            svd_pinv(bad)
    for c in (0.5, np.nan, "x"):
        with pytest.raises(InputError):
            svd_pinv(np.eye(3), c)
    with pytest.raises(InputError):
        svd_pinv(np.eye(3), max_drop=-1)
    with pytest.raises(InputError):
        damped_pinv(np.eye(3), -1.0)
    assert np.allclose(svd_pinv(np.eye(3), np.inf), np.eye(3))


def test_damped_pinv_is_damped_least_squares():
    rng = np.random.default_rng(4)
    J = rng.normal(size=(6, 7))
    lam = 0.1
    want = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(6))
    assert np.allclose(damped_pinv(J, lam), want, atol=1e-12)
    assert np.allclose(damped_pinv(J, 0.0), np.linalg.pinv(J), atol=1e-10)
    # bounded joint step near a singularity: |J# x| <= |x| / (2 lambda)
    Js, _, _ = _build([1.0, 0.5, 0.2, 0.1, 0.05, 1e-6], rng)
    x = rng.normal(size=6)
    assert np.linalg.norm(damped_pinv(Js, lam) @ x) <= np.linalg.norm(x) / (2 * lam) + 1e-12


def test_compiled_step_uses_the_same_rule():
    """The tracker's compiled step (Jacobi SVD) == svd_pinv (LAPACK) on 400 seeded spectra, 5 and 6 rows."""
    rng = np.random.default_rng(5)
    for k in range(400):
        m, n = (6, 7) if k % 2 else (5, 9)
        big = np.full(n, 1e9)
        s = np.sort(10.0 ** rng.uniform(-4, 0.5, size=m))[::-1]
        if np.any(np.abs(s[0] / s - 300.0) < 1e-3):
            continue
        J, _, _ = _build(s, rng, m, n)
        e = rng.normal(size=6)
        J6 = np.zeros((6, n))
        J6[:m] = J
        axis = -1 if m == 6 else 2  # with the free axis z and R = I the task keeps rows x, y of the rotation
        if m == 5:
            J6[3:5] = J[3:5]
            J6[5] = rng.normal(size=n)
        dq, dq_ns, dropped, ratio = limited_step(
            J6, e, np.eye(3), axis, 1.0, np.zeros(n), False, -big, big, 300.0, 0.0, 0.03
        )
        task_e = e if m == 6 else e[:5]
        want = svd_pinv(J) @ task_e
        assert np.allclose(dq, want, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(want).max()))
        assert dropped == int(np.sum(s[0] / s > 300.0))
        assert ratio == pytest.approx(s[0] / s[-1], rel=1e-6)


def test_null_space_term_does_not_move_the_task():
    rng = np.random.default_rng(6)
    J = rng.normal(size=(6, 7))
    b = rng.normal(size=7)
    big = np.full(7, 1e9)
    dq, dq_ns, _, _ = limited_step(J, np.zeros(6), np.eye(3), -1, 1.0, b, True, -big, big, 300.0, 0.0, 0.03)
    assert np.allclose(J @ dq_ns, 0.0, atol=1e-10)  # (I - J^+ J) b is in the null space (eq 115)
    assert np.linalg.norm(dq_ns) > 0.1


def test_box_is_respected_by_the_step():
    rng = np.random.default_rng(7)
    for _ in range(200):
        J = rng.normal(size=(6, 7))
        e = rng.normal(size=6)
        lo = -rng.uniform(0.0, 0.2, 7)
        hi = rng.uniform(0.0, 0.2, 7)
        b = rng.normal(size=7)
        dq, dq_ns, _, _ = limited_step(J, e, np.eye(3), -1, 1.0, b, True, lo, hi, 300.0, 0.0, 0.03)
        for step in (dq, dq + dq_ns):
            assert np.all(step >= lo - 1e-12) and np.all(step <= hi + 1e-12)


def test_log3_and_axis_error():
    import pinocchio as pin

    rng = np.random.default_rng(8)
    for _ in range(500):
        w = rng.normal(size=3)
        w *= rng.uniform(0.0, np.pi) / np.linalg.norm(w)
        R = np.ascontiguousarray(pin.exp3(w))  # the layout the tracker passes (R_c^T R_t)
        assert np.allclose(log3(R), pin.log3(R), atol=1e-7)
    for th in (0.0, 1e-9, np.pi - 1e-6, np.pi):
        R = np.ascontiguousarray(pin.exp3(np.array([0.0, th, 0.0])))
        assert np.allclose(pin.exp3(log3(R)), R, atol=1e-6)
    # free axis: only the direction of column 0 matters
    Rt = pin.exp3(np.array([0.0, 0.0, 0.3]))
    Rc = Rt @ pin.exp3(np.array([1.0, 0.0, 0.0]))  # rotated about the free x axis only
    e, pos, ang, _ = pose_error6(Rc, np.zeros(3), Rt, np.zeros(3), 0, 0.1)
    assert ang < 1e-12 and pos == 0.0
    e, _, ang, _ = pose_error6(np.eye(3), np.zeros(3), pin.exp3(np.array([0.0, 0.0, 0.5])), np.zeros(3), 0, 0.1)
    assert ang == pytest.approx(0.5) and np.allclose(e[3:], [0.0, 0.0, 0.5])
