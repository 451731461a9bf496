"""Tests of drake_consensus.lie (SO(3), SE(3), quaternions, random rotations) and _checks.

Identities, independent implementations (scipy, Drake) and statistics; no golden numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.stats
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RotationMatrix
from scipy.spatial.transform import Rotation

from drake_consensus import _checks, lie

PI = np.pi
# Angles where closed forms switch branches or lose digits: 0, tiny, series thresholds, pi.
SPECIAL_ANGLES = [0.0, 1e-12, 1e-9, 1e-7, 1e-6, 1.0001e-4, 1e-3, 1.001e-3, 0.5, PI / 2, 2.5]
SPECIAL_ANGLES += [PI - 1e-4, PI - 1e-7, PI - 1e-12, PI]


def _axes(rng, count=40):
    """Coordinate axes (both signs), ties of Shepperd's branch choice, and random directions."""
    fixed = np.concatenate([np.eye(3), -np.eye(3)])
    ties = np.array([[1, 1, 1], [1, -1, 0], [0, 1, 1], [1, 1, -1], [1, 0, 1]], dtype=float)
    ties /= np.linalg.norm(ties, axis=1, keepdims=True)
    return np.concatenate([fixed, ties, lie.random_unit_vectors(count, rng)])


def _wxyz_from_scipy(rotation):
    return rotation.as_quat(canonical=True)[..., [3, 0, 1, 2]]


# -- hat / vee --------------------------------------------------------------------------------


def test_hat_is_cross_product_and_vee_inverts_it(rng):
    p, q = rng.standard_normal((2, 10, 3))
    P = lie.hat(p)
    np.testing.assert_allclose((P @ q[..., None])[..., 0], np.cross(p, q), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(P, -np.swapaxes(P, -1, -2))
    np.testing.assert_array_equal(lie.vee(P), p)
    # the paper's (1), written out
    p0 = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(lie.hat(p0), [[0, -3, 2], [3, 0, -1], [-2, 1, 0]])


def test_vee_of_R_minus_RT_is_the_paper_vector_exactly(rng):
    R = lie.random_rotations(20, rng)
    expected = np.stack(
        [R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=-1
    )
    np.testing.assert_array_equal(lie.vee(R - np.swapaxes(R, 1, 2)), expected)
    # and it is 2 sin(theta) u
    x = lie.so3_log(R)
    theta = np.linalg.norm(x, axis=1)
    np.testing.assert_allclose(expected, (2 * np.sin(theta) / theta)[:, None] * x, atol=1e-14)


def test_hat_vee_batch_shapes_and_errors():
    assert lie.hat(np.zeros((2, 5, 3))).shape == (2, 5, 3, 3)
    assert lie.vee(np.zeros((4, 3, 3))).shape == (4, 3)
    with pytest.raises(ValueError, match=r"p must have shape \(\.\.\., 3\)"):
        lie.hat(np.zeros(4))
    with pytest.raises(ValueError, match=r"M must have shape \(\.\.\., 3, 3\)"):
        lie.vee(np.zeros((3, 4)))


def test_cross_is_numpys_cross_and_broadcasts(rng):
    a, b = rng.standard_normal((2, 4, 5, 3))
    np.testing.assert_allclose(lie.cross(a, b), np.cross(a, b), rtol=0, atol=1e-15)
    # hat(a) b, and anti-commutative exactly
    np.testing.assert_allclose(lie.cross(a, b), lie.matvec(lie.hat(a), b), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(lie.cross(a, b), -lie.cross(b, a))
    # one vector against a batch, and row i of a batch is the single product, bit for bit
    np.testing.assert_array_equal(lie.cross(a[0, 0], b)[2], lie.cross(a[0, 0], b[2]))
    for i in range(5):
        np.testing.assert_array_equal(lie.cross(a[1], b[1])[i], lie.cross(a[1, i], b[1, i]))
    assert lie.cross([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]).tolist() == [0.0, 0.0, 1.0]


def test_matvec_is_a_batched_product(rng):
    M = rng.standard_normal((6, 3, 3))
    x = rng.standard_normal((6, 3))
    expected = np.stack([M[i] @ x[i] for i in range(6)])
    np.testing.assert_array_equal(lie.matvec(M, x), expected)
    # broadcasting: one matrix for a batch of vectors, a batch of matrices for one vector
    np.testing.assert_array_equal(lie.matvec(M[0], x)[3], M[0] @ x[3])
    np.testing.assert_array_equal(lie.matvec(M, x[0])[4], M[4] @ x[0])
    # rectangular matrices and batch-size independence (row i alone == row i of the batch)
    A = rng.standard_normal((7, 2, 5))
    y = rng.standard_normal((7, 5))
    assert lie.matvec(A, y).shape == (7, 2)
    for i in range(7):
        np.testing.assert_array_equal(
            lie.matvec(A, y)[i], lie.matvec(A[i : i + 1], y[i : i + 1])[0]
        )


def test_cross_and_matvec_errors():
    with pytest.raises(ValueError, match=r"a must have shape \(\.\.\., 3\), got shape \(4,\)"):
        lie.cross(np.zeros(4), np.zeros(3))
    with pytest.raises(ValueError, match=r"b must have shape \(\.\.\., 3\), got shape \(2, 2\)"):
        lie.cross(np.zeros(3), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"M of shape \(3, 3\) and x of shape \(4,\)"):
        lie.matvec(np.eye(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"M of shape \(3,\)"):
        lie.matvec(np.zeros(3), np.zeros(3))


# -- exp / log on SO(3) -----------------------------------------------------------------------


@pytest.mark.parametrize("theta", SPECIAL_ANGLES)
def test_so3_log_accurate_at_special_angles(theta, rng):
    u = _axes(rng)
    x = theta * u
    R = lie.so3_exp(x)
    # exp gives rotations
    np.testing.assert_allclose(
        np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-15
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-15)
    log = lie.so3_log(R)
    angle = np.linalg.norm(log, axis=1)
    # angle error < 1e-12 relative (exactly 0 at the identity)
    assert np.all(np.abs(angle - theta) <= 1e-12 * theta), np.abs(angle - theta).max()
    np.testing.assert_array_less(np.abs(lie.so3_angle(R) - theta), 1e-12 * theta + 1e-300)
    # exp(log R) == R
    np.testing.assert_allclose(lie.so3_exp(log), R, rtol=0, atol=1e-14)
    if theta < PI:
        # log(exp x) == x (the axis too)
        err = np.linalg.norm(log - x, axis=1)
        assert np.all(err <= 1e-12 * theta), err.max()
    else:
        # at pi the sign of u is arbitrary: either logarithm
        err = np.minimum(np.linalg.norm(log - x, axis=1), np.linalg.norm(log + x, axis=1))
        assert np.all(err <= 1e-12 * PI), err.max()


def test_so3_log_sweep_through_pi(rng):
    """exp(t u) for t across pi: the angle is pi - |t - pi|, the axis flips to -u past pi."""
    u = lie.random_unit_vectors(1, rng)[0]
    t = PI + np.linspace(-1e-3, 1e-3, 401)
    log = lie.so3_log(lie.so3_exp(t[:, None] * u))
    angle = np.linalg.norm(log, axis=1)
    np.testing.assert_allclose(angle, PI - np.abs(t - PI), rtol=0, atol=1e-15)
    before, after = t < PI - 1e-12, t > PI + 1e-12
    np.testing.assert_allclose(
        log[before] / angle[before, None], np.tile(u, (before.sum(), 1)), atol=1e-12
    )
    np.testing.assert_allclose(
        log[after] / angle[after, None], np.tile(-u, (after.sum(), 1)), atol=1e-12
    )


def test_so3_group_identities(rng):
    R = lie.random_rotations(200, rng)
    x = lie.so3_log(R)
    assert np.all(np.linalg.norm(x, axis=1) <= PI)
    np.testing.assert_allclose(lie.so3_exp(x), R, atol=1e-14)
    np.testing.assert_allclose(lie.so3_exp(-x), np.swapaxes(R, 1, 2), atol=1e-14)
    # log(exp x) = x for |x| < pi
    y = lie.random_unit_vectors(200, rng) * rng.uniform(0, PI * (1 - 1e-9), (200, 1))
    np.testing.assert_allclose(lie.so3_log(lie.so3_exp(y)), y, atol=1e-13)
    # one-parameter subgroup: exp(s x) exp(t x) = exp((s + t) x)
    np.testing.assert_allclose(
        lie.so3_exp(0.3 * y) @ lie.so3_exp(0.4 * y), lie.so3_exp(0.7 * y), atol=1e-14
    )


def test_so3_exp_derivative_is_R_hat_omega(rng):
    """d/dh exp(x + ...) aside: d/dh R exp(h w)|_0 = R hat(w), by central differences."""
    R = lie.random_rotations(5, rng)
    w = rng.standard_normal((5, 3))
    h = 1e-6
    fd = (R @ lie.so3_exp(h * w) - R @ lie.so3_exp(-h * w)) / (2 * h)
    np.testing.assert_allclose(fd, R @ lie.hat(w), atol=1e-9)


def test_so3_against_scipy(rng):
    R = lie.random_rotations(300, rng)
    scipy_rotation = Rotation.from_matrix(R)
    np.testing.assert_allclose(lie.so3_log(R), scipy_rotation.as_rotvec(), atol=1e-14)
    x = lie.random_unit_vectors(300, rng) * rng.uniform(0, 3.1, (300, 1))
    np.testing.assert_allclose(lie.so3_exp(x), Rotation.from_rotvec(x).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(
        lie.rotation_to_quaternion(R), _wxyz_from_scipy(scipy_rotation), atol=1e-15
    )


def test_so3_against_drake(rng):
    R = lie.random_rotations(30, rng)
    for R_k, x_k, q_k in zip(R, lie.so3_log(R), lie.rotation_to_quaternion(R), strict=True):
        drake_R = RotationMatrix(R_k)
        aa = drake_R.ToAngleAxis()
        np.testing.assert_allclose(x_k, aa.angle() * aa.axis(), atol=1e-14)
        np.testing.assert_allclose(q_k, drake_R.ToQuaternion().wxyz(), atol=1e-15)
        theta = np.linalg.norm(x_k)
        np.testing.assert_allclose(
            lie.so3_exp(x_k), RotationMatrix(AngleAxis(theta, x_k / theta)).matrix(), atol=1e-15
        )
        np.testing.assert_allclose(
            lie.quaternion_to_rotation(q_k), Quaternion(q_k).rotation(), atol=1e-15
        )


def test_so3_batched_equals_loop(rng):
    R = lie.random_rotations(24, rng).reshape(2, 3, 4, 3, 3)
    x = lie.so3_log(R)
    assert x.shape == (2, 3, 4, 3)
    loop = np.array([lie.so3_log(R_k) for R_k in R.reshape(-1, 3, 3)]).reshape(x.shape)
    np.testing.assert_allclose(x, loop, rtol=0, atol=1e-15)
    assert lie.so3_exp(x).shape == R.shape
    assert lie.so3_angle(R).shape == (2, 3, 4)
    assert lie.so3_log(np.zeros((0, 3, 3))).shape == (0, 3)
    assert lie.rotation_to_quaternion(np.eye(3)).shape == (4,)


def test_so3_log_rejects_non_rotations():
    with pytest.raises(ValueError, match="is a reflection"):
        lie.so3_log(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="not a rotation matrix"):
        lie.so3_log(1.01 * np.eye(3))
    with pytest.raises(ValueError, match="R must be finite"):
        lie.so3_log(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match=r"x must have shape \(\.\.\., 3\)"):
        lie.so3_exp(np.zeros((2, 2)))


def test_so3_angle_matches_arccos_formula(rng):
    R = lie.random_rotations(100, rng, max_angle=3.0)
    theta = np.arccos((np.trace(R, axis1=1, axis2=2) - 1) / 2)
    ok = (theta > 0.1) & (theta < 3.0)  # where arccos is well conditioned
    np.testing.assert_allclose(lie.so3_angle(R)[ok], theta[ok], atol=1e-13)


# -- quaternions ------------------------------------------------------------------------------


@pytest.mark.parametrize("theta", SPECIAL_ANGLES)
def test_rotation_to_quaternion_canonical_and_accurate(theta, rng):
    u = _axes(rng)
    q_expected = np.concatenate(
        [np.full((len(u), 1), np.cos(theta / 2)), np.sin(theta / 2) * u], axis=1
    )
    q = lie.rotation_to_quaternion(lie.so3_exp(theta * u))
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    err = np.abs(q - q_expected).max(axis=1)
    if theta == PI:
        err = np.minimum(err, np.abs(q + q_expected).max(axis=1))
    assert err.max() <= 1e-15, err.max()
    # the vector part keeps its relative accuracy near the identity
    if 0 < theta < 1e-3:
        np.testing.assert_allclose(q[:, 1:], q_expected[:, 1:], rtol=1e-14, atol=0)


def test_quaternion_round_trip_and_scipy(rng):
    q = rng.standard_normal((100, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    R = lie.quaternion_to_rotation(q)
    np.testing.assert_allclose(R, Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix(), atol=1e-15)
    canonical = np.where(q[:, :1] < 0, -q, q)
    np.testing.assert_allclose(lie.rotation_to_quaternion(R), canonical, atol=1e-15)
    # quaternion_to_rotation normalizes first
    np.testing.assert_allclose(lie.quaternion_to_rotation(3.0 * q), R, atol=1e-15)


def test_quaternion_multiply_is_a_homomorphism(rng):
    p, q = rng.standard_normal((2, 50, 4))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    pq = lie.quaternion_multiply(p, q)
    np.testing.assert_allclose(np.linalg.norm(pq, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(
        lie.quaternion_to_rotation(pq),
        lie.quaternion_to_rotation(p) @ lie.quaternion_to_rotation(q),
        atol=1e-15,
    )
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(lie.quaternion_multiply(identity, q), q)
    conjugate = p * [1, -1, -1, -1]
    np.testing.assert_allclose(
        lie.quaternion_multiply(p, conjugate), np.tile(identity, (50, 1)), atol=1e-15
    )
    # Drake's Hamilton product as a second opinion
    drake = Quaternion(p[0]).multiply(Quaternion(q[0])).wxyz()
    np.testing.assert_allclose(pq[0], drake, atol=1e-15)


def test_quaternion_errors():
    with pytest.raises(ValueError, match="zero quaternion"):
        lie.quaternion_to_rotation(np.zeros(4))
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        lie.quaternion_to_rotation(np.ones(3))
    with pytest.raises(ValueError, match=r"p must have shape \(\.\.\., 4\)"):
        lie.quaternion_multiply(np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        lie.quaternion_multiply(np.ones(4), np.ones(5))


def test_rotation_to_quaternion_unchecked_noisy_matrix(rng):
    """check=False on a measured, slightly non-orthogonal matrix: close to the projection's."""
    R = lie.random_rotations(50, rng)
    M = R + 1e-8 * rng.standard_normal(R.shape)
    q = lie.rotation_to_quaternion(M, check=False)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    q_ref = lie.rotation_to_quaternion(lie.project_to_rotation(M))
    assert np.abs(q - q_ref).max() < 1e-7


# -- SE(3) ------------------------------------------------------------------------------------


def _twists(rng, angles):
    omega = np.array(angles)[:, None] * lie.random_unit_vectors(len(angles), rng)
    return np.concatenate([omega, rng.standard_normal((len(angles), 3))], axis=1)


def test_twist_hat_vee(rng):
    xi = rng.standard_normal((7, 6))
    M = lie.twist_hat(xi)
    np.testing.assert_array_equal(M[:, :3, :3], lie.hat(xi[:, :3]))
    np.testing.assert_array_equal(M[:, :3, 3], xi[:, 3:])
    np.testing.assert_array_equal(M[:, 3], 0.0)
    np.testing.assert_array_equal(lie.twist_vee(M), xi)


def test_se3_exp_against_expm(rng):
    angles = SPECIAL_ANGLES + list(rng.uniform(0, PI, 20))
    xi = _twists(rng, angles)
    G = lie.se3_exp(xi)
    for G_k, xi_k in zip(G, xi, strict=True):
        np.testing.assert_allclose(G_k, scipy.linalg.expm(lie.twist_hat(xi_k)), rtol=0, atol=1e-14)
    lie.check_poses(G)  # elements of SE(3)


def test_se3_exp_solves_body_kinematics(rng):
    """G(t) = G0 exp(xi t) solves dG/dt = G xi^ (conventions: body twist, [omega; v])."""
    G0 = lie.make_pose(lie.random_rotations(4, rng), rng.standard_normal((4, 3)))
    xi = rng.standard_normal((4, 6))
    t, h = 0.7, 1e-6
    G = G0 @ lie.se3_exp(t * xi)
    dG = (G0 @ lie.se3_exp((t + h) * xi) - G0 @ lie.se3_exp((t - h) * xi)) / (2 * h)
    np.testing.assert_allclose(dG, G @ lie.twist_hat(xi), atol=1e-8)
    # dR/dt = R hat(omega) and dT/dt = R v
    np.testing.assert_allclose(dG[:, :3, 3], (G[:, :3, :3] @ xi[:, 3:, None])[..., 0], atol=1e-8)


@pytest.mark.parametrize("theta", SPECIAL_ANGLES)
def test_se3_log_round_trip(theta, rng):
    xi = _twists(rng, [theta] * 30)
    G = lie.se3_exp(xi)
    log = lie.se3_log(G)
    np.testing.assert_allclose(lie.se3_exp(log), G, rtol=0, atol=1e-14)
    if theta < PI:
        np.testing.assert_allclose(log, xi, rtol=0, atol=1e-14 * max(1.0, theta))


def test_se3_inverse_and_make_pose(rng):
    R = lie.random_rotations(10, rng)
    T = rng.standard_normal((10, 3))
    G = lie.make_pose(R, T)
    np.testing.assert_array_equal(G[:, :3, :3], R)
    np.testing.assert_array_equal(G[:, :3, 3], T)
    np.testing.assert_array_equal(G[:, 3], np.tile([0, 0, 0, 1.0], (10, 1)))
    G_inv = lie.se3_inverse(G)
    np.testing.assert_allclose(G_inv @ G, np.broadcast_to(np.eye(4), G.shape), atol=1e-15)
    np.testing.assert_allclose(G @ G_inv, np.broadcast_to(np.eye(4), G.shape), atol=1e-14)
    np.testing.assert_allclose(G_inv, np.linalg.inv(G), atol=1e-14)
    # the relative pose of the conventions: G_ij = G_i^-1 G_j = [[R_i^T R_j, R_i^T (T_j - T_i)]]
    G_01 = lie.se3_inverse(G[0]) @ G[1]
    np.testing.assert_allclose(G_01[:3, :3], R[0].T @ R[1], atol=1e-15)
    np.testing.assert_allclose(G_01[:3, 3], R[0].T @ (T[1] - T[0]), atol=1e-15)
    # broadcasting one rotation over many translations
    assert lie.make_pose(np.eye(3), T).shape == (10, 4, 4)


def test_se3_errors():
    with pytest.raises(ValueError, match=r"bottom row \[0, 0, 0, 1\]"):
        lie.se3_log(np.ones((4, 4)))
    with pytest.raises(ValueError, match="rotation block of G is not a rotation matrix"):
        lie.se3_inverse(np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match=r"T must have shape \(\.\.\., 3\)"):
        lie.make_pose(np.eye(3), np.zeros(4))
    with pytest.raises(ValueError, match="R is a reflection"):
        lie.make_pose(-np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"xi must have shape \(\.\.\., 6\)"):
        lie.se3_exp(np.zeros(3))


# -- projection to SO(3) ----------------------------------------------------------------------


def test_project_to_rotation(rng):
    M = rng.standard_normal((40, 3, 3))
    M[::2] *= -1  # half of them with det < 0
    R = lie.project_to_rotation(M)
    lie.check_rotations(R, tolerance=1e-14)
    np.testing.assert_allclose(lie.project_to_rotation(R), R, atol=1e-15)  # idempotent
    for M_k, R_k in zip(M, R, strict=True):
        # scipy's Wahba solution: argmin sum |a_i - Q b_i|^2 = argmax tr(Q^T sum a_i b_i^T);
        # with a_i the columns of M and b_i = e_i that is the nearest rotation to M.
        scipy_R = Rotation.align_vectors(M_k.T, np.eye(3))[0].as_matrix()
        np.testing.assert_allclose(R_k, scipy_R, atol=1e-12)
        if np.linalg.det(M_k) > 0:  # Drake refuses left-handed input
            drake_R = RotationMatrix.ProjectToRotationMatrix(M_k).matrix()
            np.testing.assert_allclose(R_k, drake_R, atol=1e-12)
    # brute check of "nearest": no random rotation nor small perturbation is closer
    Q = lie.random_rotations(200, rng)
    d_R = np.linalg.norm(M[0] - R[0])
    assert np.all(np.linalg.norm(M[0] - Q, axis=(1, 2)) >= d_R)
    near = R[0] @ lie.so3_exp(1e-3 * lie.random_unit_vectors(50, rng))
    assert np.all(np.linalg.norm(M[0] - near, axis=(1, 2)) >= d_R)


def test_project_to_rotation_errors():
    with pytest.raises(ValueError, match="M must be finite"):
        lie.project_to_rotation(np.full((3, 3), np.inf))
    with pytest.raises(ValueError, match=r"M must have shape"):
        lie.project_to_rotation(np.zeros((2, 3)))


# -- random rotations -------------------------------------------------------------------------


def _haar_angle_cdf(t):
    return (t - np.sin(t)) / PI


def test_random_rotations_are_haar(rng):
    R = lie.random_rotations(4000, rng)
    lie.check_rotations(R, tolerance=1e-14)
    x = lie.so3_log(R)
    theta = np.linalg.norm(x, axis=1)
    # the angle has density (1 - cos t)/pi on [0, pi]
    assert scipy.stats.kstest(theta, _haar_angle_cdf).pvalue > 1e-3
    # the axis is uniform on S^2: mean ~ 0 and (Archimedes) each coordinate uniform on [-1, 1]
    u = x / theta[:, None]
    assert np.all(np.abs(u.mean(axis=0)) < 0.05)
    for k in range(3):
        assert scipy.stats.kstest(u[:, k], scipy.stats.uniform(-1, 2).cdf).pvalue > 1e-3
    # Haar is invariant: the angles of R0 @ R have the same law
    R0 = lie.random_rotations(1, rng)[0]
    assert scipy.stats.kstest(lie.so3_angle(R0 @ R), _haar_angle_cdf).pvalue > 1e-3


@pytest.mark.parametrize(
    "max_angle",
    [PI, PI / 2, 0.1, 1e-3],
    ids=["pi", "rejection_pi/2", "inverse_cdf_0.1", "inverse_cdf_1e-3"],
)
def test_random_rotations_restricted_to_ball(max_angle, rng):
    R = lie.random_rotations(3000, rng, max_angle=max_angle)
    assert R.shape == (3000, 3, 3)
    lie.check_rotations(R, tolerance=1e-14)
    x = lie.so3_log(R)
    theta = np.linalg.norm(x, axis=1)
    assert np.all(theta < max_angle)
    r = max_angle
    cdf = lambda t: (t - np.sin(t)) / (r - np.sin(r))  # noqa: E731
    assert scipy.stats.kstest(theta, cdf).pvalue > 1e-3
    u = x / theta[:, None]
    assert np.all(np.abs(u.mean(axis=0)) < 0.06)


def test_random_rotations_reproducible(rng):
    for max_angle in (None, PI / 2, 0.1):
        a = lie.random_rotations(7, np.random.default_rng(3), max_angle=max_angle)
        b = lie.random_rotations(7, np.random.default_rng(3), max_angle=max_angle)
        c = lie.random_rotations(7, np.random.default_rng(4), max_angle=max_angle)
        np.testing.assert_array_equal(a, b)
        assert not np.allclose(a, c)
    assert lie.random_rotations(0, rng).shape == (0, 3, 3)
    assert lie.random_rotations(0, rng, max_angle=0.1).shape == (0, 3, 3)
    assert lie.random_rotations(np.int64(2), rng).shape == (2, 3, 3)


@pytest.mark.parametrize("n", [-1, 2.5, 2.0, "3", None, np.inf, np.nan, True])
def test_random_rotations_bad_n(n, rng):
    with pytest.raises(ValueError, match=rf"n must be an integer >= 0, got {n!r}"):
        lie.random_rotations(n, rng)
    with pytest.raises(ValueError, match=rf"n must be an integer >= 0, got {n!r}"):
        lie.random_unit_vectors(n, rng)


@pytest.mark.parametrize("max_angle", [0.0, -1.0, 3.2, np.nan, np.inf, "x"])
def test_random_rotations_bad_max_angle(max_angle, rng):
    with pytest.raises(ValueError, match=r"max_angle must be a number in \(0, pi\]"):
        lie.random_rotations(3, rng, max_angle=max_angle)


def test_random_rotations_bad_rng():
    with pytest.raises(ValueError, match=r"rng must be a numpy\.random\.Generator"):
        lie.random_rotations(3, 0)


def test_random_unit_vectors(rng):
    v = lie.random_unit_vectors(500, rng)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-15)
    assert np.all(np.abs(v.mean(axis=0)) < 0.1)


def test_angle_cdf_inverse_is_exact():
    """The inverse-CDF sampler solves t - sin t = p (r - sin r) to rounding, also for tiny t."""
    p = np.random.default_rng(0).uniform(size=1000)
    for r in (1e-6, 0.1, 0.5):
        t = lie._angle_cdf_inverse(p, r)
        target = p * lie._x_minus_sin(r)
        np.testing.assert_allclose(lie._x_minus_sin(t), target, rtol=1e-14)
        # against the direct difference where it has no cancellation
        big = t > 1e-2
        np.testing.assert_allclose(t[big] - np.sin(t[big]), target[big], rtol=1e-9)


# -- _checks ----------------------------------------------------------------------------------


def test_as_float_array_messages():
    with pytest.raises(ValueError, match="gain must be a numeric array, got 'abc'"):
        _checks.as_float_array("abc", "gain")
    with pytest.raises(ValueError, match="gain must be a numeric array, got None"):
        _checks.as_float_array(None, "gain")
    with pytest.raises(ValueError, match=r"gain must be a numeric array, got \[\[1, 2\], \[3\]\]"):
        _checks.as_float_array([[1, 2], [3]], "gain")
    with pytest.raises(ValueError, match=r"gain must be finite, but entry \(1, 0\) is nan"):
        _checks.as_float_array([[1, 2], [np.nan, 3]], "gain")
    with pytest.raises(ValueError, match="gain must be finite, got inf"):
        _checks.as_float_array(np.inf, "gain")
    assert _checks.as_float_array([1, 2], "gain").dtype == np.float64


def test_shape_checks_messages():
    with pytest.raises(ValueError, match=r"T must have shape \(\.\.\., 3\), got shape \(2, 4\)"):
        _checks.check_trailing_shape(np.zeros((2, 4)), (3,), "T")
    with pytest.raises(ValueError, match=r"T must have shape \(\.\.\., 3, 3\), got shape \(3,\)"):
        _checks.check_trailing_shape(np.zeros(3), (3, 3), "T")
    with pytest.raises(ValueError, match=r"K must have shape \(3, 3\), got shape \(3,\)"):
        _checks.check_shape(np.zeros(3), (3, 3), "K")
    with pytest.raises(
        ValueError, match=r"omega must have one entry per agent .*\(4 agents\), got shape \(3, 3\)"
    ):
        _checks.check_agents(np.zeros((3, 3)), 4, "omega")


@pytest.mark.parametrize("count", [5, 100], ids=["matmul_path", "elementwise_path"])
def test_check_rotations_messages(count, rng):
    R = lie.random_rotations(count, rng)
    assert _checks.check_rotations(R) is not None
    bad = R.copy()
    bad[3] = np.diag([1.0, -1.0, 1.0]) @ bad[3]
    with pytest.raises(
        ValueError, match=r"R_i\[3\] is a reflection \(det = -1\), expected a rotation"
    ):
        _checks.check_rotations(bad, "R_i")
    bad = R.copy()
    bad[4, 0, 0] += 1e-3
    with pytest.raises(
        ValueError, match=r"R_i\[4\] is not a rotation matrix: max \|R\^T R - I\| = "
    ):
        _checks.check_rotations(bad, "R_i")
    with pytest.raises(ValueError, match=r"R_i\[0, 4\] is not a rotation matrix"):
        _checks.check_rotations(bad.reshape(count // 5, 5, 3, 3), "R_i")
    # orthogonality and determinant agree between the two computation paths
    error, det = _checks._orthogonality_error_and_det(R)
    np.testing.assert_allclose(det, np.linalg.det(R), atol=1e-15)
    np.testing.assert_allclose(
        error, np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2)), atol=1e-15
    )
    # the tolerance
    near = R + 1e-9
    _checks.check_rotations(near)
    with pytest.raises(ValueError, match="not a rotation matrix"):
        _checks.check_rotations(near, tolerance=1e-12)


def test_check_rotations_single_and_empty():
    with pytest.raises(ValueError, match=r"^R is a reflection"):
        _checks.check_rotations(-np.eye(3))
    with pytest.raises(ValueError, match=r"R must have shape \(\.\.\., 3, 3\)"):
        _checks.check_rotations(np.eye(4))
    with pytest.raises(ValueError, match=r"R must be finite, but entry \(0, 0\) is nan"):
        _checks.check_rotations(np.diag([np.nan, 1, 1]))
    assert _checks.check_rotations(np.zeros((0, 3, 3))).shape == (0, 3, 3)


def test_check_poses_messages():
    G = np.tile(np.eye(4), (2, 3, 1, 1))
    _checks.check_poses(G)
    G[1, 2, 3, 0] = 0.5
    with pytest.raises(
        ValueError,
        match=r"G_star\[1, 2\] must have bottom row \[0, 0, 0, 1\] .*got \[0.5, 0.0, 0.0, 1.0\]",
    ):
        _checks.check_poses(G, "G_star")
    G = np.tile(np.eye(4), (3, 1, 1))
    G[2, :3, :3] = np.diag([1.0, 1.0, -1.0])
    with pytest.raises(ValueError, match=r"rotation block of G\[2\] is a reflection"):
        _checks.check_poses(G)


@pytest.mark.parametrize("bad", [0, -1.0, np.nan, np.inf, "a", None])
def test_check_positive(bad):
    with pytest.raises(ValueError, match=r"rotation_gain must be a (finite )?positive number"):
        _checks.check_positive(bad, "rotation_gain")
    assert _checks.check_positive("2.5", "rotation_gain") == 2.5


@pytest.mark.parametrize("bad", [-1e-9, np.nan, np.inf, "a", None])
def test_check_nonnegative(bad):
    with pytest.raises(ValueError, match=r"noise must be a (finite )?non-negative number"):
        _checks.check_nonnegative(bad, "noise")
    assert _checks.check_nonnegative(0, "noise") == 0.0


def test_check_choice():
    assert _checks.check_choice("sin", {"sin", "axis_angle"}, "representation") == "sin"
    with pytest.raises(
        ValueError, match=r"representation must be one of \['axis_angle', 'sin'\], got 'cos'"
    ):
        _checks.check_choice("cos", {"sin", "axis_angle"}, "representation")
    with pytest.raises(ValueError, match=r"got \['sin'\]"):
        _checks.check_choice(["sin"], {"sin", "axis_angle"}, "representation")
