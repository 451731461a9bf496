"""Tests of drake_consensus.representations (the paper's Section 2.2, kinematics (3)-(4)).

Every entry of REPRESENTATIONS is checked against an independent implementation (scipy), its
Jacobian against finite differences on the manifold, and the paper's radii r, r'.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_consensus import lie
from drake_consensus.representations import REPRESENTATIONS, Representation, get_representation

PI = np.pi
NAMES = sorted(REPRESENTATIONS)

# (r, r') of the paper's list, with g = 2 sin(theta) for "sin" (docs/conventions.md), so r' = 2.
PAPER_RADII = {
    "axis_angle": (PI, PI),
    "rodrigues": (PI, np.inf),
    "modified_rodrigues": (PI, 1.0),
    "sin": (PI / 2, 2.0),
    "quaternion_vector": (PI, 1.0),
}


def _scipy_quat_wxyz(R):
    return Rotation.from_matrix(R).as_quat(canonical=True)[..., [3, 0, 1, 2]]


# Independent implementations of f(R) = g(theta) u.
INDEPENDENT = {
    "axis_angle": lambda R: Rotation.from_matrix(R).as_rotvec(),
    "modified_rodrigues": lambda R: Rotation.from_matrix(R).as_mrp(),  # canonical |p| <= 1
    "quaternion_vector": lambda R: _scipy_quat_wxyz(R)[..., 1:],
    "rodrigues": lambda R: _scipy_quat_wxyz(R)[..., 1:] / _scipy_quat_wxyz(R)[..., :1],
    "sin": lambda R: np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    ),
}


@pytest.fixture(params=NAMES)
def rep(request) -> Representation:
    return REPRESENTATIONS[request.param]


def _in_ball(rep, n, rng, fraction=0.9):
    """Rotations with theta < fraction * r (away from the chart's boundary)."""
    return lie.random_rotations(n, rng, max_angle=fraction * rep.injectivity_radius)


def test_registry_is_the_papers_list():
    assert set(REPRESENTATIONS) == set(PAPER_RADII) == set(INDEPENDENT)
    for name, rep in REPRESENTATIONS.items():
        assert rep.name == name
        assert repr(rep) == f"REPRESENTATIONS[{name!r}]"
        assert rep.description


def test_radii_as_in_the_paper(rep):
    r, r_prime = PAPER_RADII[rep.name]
    assert rep.injectivity_radius == r
    assert rep.image_radius == r_prime
    # r' = sup_{s < r} g(s)
    if np.isfinite(r_prime):
        np.testing.assert_allclose(rep.g(r * (1 - 1e-12)), r_prime, rtol=1e-11)
    else:
        assert rep.g(r * (1 - 1e-12)) > 1e11


def test_from_rotation_against_independent_implementation(rep, rng):
    R = lie.random_rotations(300, rng)  # all of SO(3): the laws use f outside the ball too
    y = rep.from_rotation(R)
    expected = INDEPENDENT[rep.name](R)
    if rep.name == "sin":
        np.testing.assert_array_equal(y, expected)  # exactly (R - R^T)^vee
    else:
        scale = np.maximum(1.0, np.linalg.norm(expected, axis=1, keepdims=True))
        np.testing.assert_allclose(y / scale, expected / scale, rtol=0, atol=2e-15)
    # and it is g(theta) u
    x = lie.so3_log(R)
    theta = np.linalg.norm(x, axis=1)
    np.testing.assert_allclose(y, (rep.g(theta) / theta)[:, None] * x, rtol=1e-12, atol=1e-14)


def test_generic_formula_agrees_with_direct_form(rep, rng):
    """Without the closed form (direct=None) from_rotation uses (g/theta) Log(R)^vee."""
    generic = dataclasses.replace(rep, direct=None)
    R = _in_ball(rep, 100, rng, fraction=0.95)
    np.testing.assert_allclose(
        generic.from_rotation(R), rep.from_rotation(R), rtol=1e-13, atol=1e-15
    )


def test_sin_is_defined_on_all_of_SO3(rng):
    """(R - R^T)^vee = 2 sin(theta) u for every rotation, beyond pi/2 and at pi."""
    sin = REPRESENTATIONS["sin"]
    u = lie.random_unit_vectors(20, rng)
    for theta in (PI / 2, 2.0, 3.0, PI - 1e-9, PI):
        y = sin.from_rotation(lie.so3_exp(theta * u))
        np.testing.assert_allclose(y, 2 * np.sin(theta) * u, atol=1e-15)
        assert np.all(np.linalg.norm(y, axis=1) <= 2.0 * (1 + 1e-15))


@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-9, 1e-5, 0.3])
def test_from_rotation_near_identity(rep, theta, rng):
    u = lie.random_unit_vectors(10, rng)
    y = rep.from_rotation(lie.so3_exp(theta * u))
    np.testing.assert_allclose(y, rep.g(theta) * u, rtol=1e-13, atol=0)


def test_g_properties(rep):
    r = rep.injectivity_radius
    t = np.linspace(-r, r, 2001)[1:-1]
    g = rep.g(t)
    assert rep.g(0.0) == 0.0
    np.testing.assert_allclose(rep.g(-t), -g, rtol=0, atol=0)  # odd
    assert np.all(np.diff(g) > 0)  # strictly increasing on (-r, r)
    # g', g/theta and (g/2) cot(theta/2) against their definitions (FD away from the boundary)
    h, inner = 1e-6, t[np.abs(t) < 0.99 * r]
    fd = (rep.g(inner + h) - rep.g(inner - h)) / (2 * h)
    np.testing.assert_allclose(rep.g_prime(inner), fd, rtol=1e-8, atol=1e-9)
    pos = t[t > 0]
    np.testing.assert_allclose(rep.g_over_theta(pos), rep.g(pos) / pos, rtol=1e-14)
    np.testing.assert_allclose(
        rep.half_g_cot_half(pos), rep.g(pos) / (2 * np.tan(pos / 2)), rtol=1e-12, atol=1e-15
    )
    # limits at theta = 0 (and their series branch just below/above the thresholds)
    g0 = rep.g_prime(0.0)
    for tiny in (0.0, 1e-12, 1e-8, 9.99e-5, 1.001e-4):
        np.testing.assert_allclose(
            rep.g_over_theta(tiny), rep.g(tiny) / tiny if tiny else g0, rtol=1e-15
        )
        if tiny:
            np.testing.assert_allclose(
                rep.half_g_cot_half(tiny), rep.g(tiny) / (2 * np.tan(tiny / 2)), rtol=1e-14
            )
    np.testing.assert_allclose(rep.half_g_cot_half(0.0), g0, rtol=1e-15)


def test_g_inverse(rep):
    r = rep.injectivity_radius
    t = np.linspace(0, r, 1001)[:-1]
    if rep.name == "sin":  # arcsin is ill-conditioned at r' = 2
        t = t[t < 0.999 * r]
    np.testing.assert_allclose(rep.g_inverse(rep.g(t)), t, rtol=0, atol=1e-12)


def test_to_rotation_round_trip(rep, rng):
    R = _in_ball(rep, 200, rng, fraction=0.999)
    y = rep.from_rotation(R)
    # f^-1 has the condition number g'(0)/g'(theta) (large near r for "sin", "quaternion_vector")
    condition = rep.g_prime(0.0) / rep.g_prime(lie.so3_angle(R))
    for y_k in (y, INDEPENDENT[rep.name](R)):  # ours and scipy's: the inverse is accurate
        err = np.abs(rep.to_rotation(y_k) - R).max(axis=(1, 2))
        assert np.all(err <= 2e-15 * np.maximum(1.0, condition)), (
            err / np.maximum(1, condition)
        ).max()
    # and from the other side: y in the image ball
    radius = min(rep.image_radius, 10.0) * 0.999
    y = lie.random_unit_vectors(200, rng) * radius * rng.uniform(0, 1, (200, 1)) ** (1 / 3)
    R = rep.to_rotation(y)
    lie.check_rotations(R, tolerance=1e-14)
    assert np.all(lie.so3_angle(R) <= rep.injectivity_radius)
    np.testing.assert_allclose(rep.from_rotation(R), y, rtol=1e-12, atol=1e-14)
    # the boundary |y| = r' is accepted (closed ball)
    if np.isfinite(rep.image_radius):
        u = lie.random_unit_vectors(5, rng)
        R = rep.to_rotation(rep.image_radius * u)
        np.testing.assert_allclose(lie.so3_angle(R), rep.injectivity_radius, atol=1e-7)


def _manifold_central_difference(rep, R, w, h):
    return (
        rep.from_rotation(R @ lie.so3_exp(h * w)) - rep.from_rotation(R @ lie.so3_exp(-h * w))
    ) / (2 * h)


@pytest.mark.parametrize(
    "fraction", [1e-5, 0.3, 0.9], ids=["near_identity", "mid", "near_boundary"]
)
def test_jacobian_finite_differences_on_the_manifold(rep, fraction, rng):
    """dy/dt = L_y omega for dR/dt = R hat(omega): (y(R e^{h w}) - y(R e^{-h w}))/2h."""
    R = _in_ball(rep, 20, rng, fraction=fraction)
    w = rng.standard_normal((20, 3))
    y = rep.from_rotation(R)
    L = rep.jacobian(y)
    Lw = (L @ w[..., None])[..., 0]
    scale = np.linalg.norm(L, axis=(1, 2)) * np.linalg.norm(w, axis=1)
    central = _manifold_central_difference(rep, R, w, 1e-6)
    err = np.linalg.norm(central - Lw, axis=1) / scale
    assert err.max() < 1e-7, err.max()
    # second opinion: the forward difference, first order in h
    h = 1e-7
    forward = (rep.from_rotation(R @ lie.so3_exp(h * w)) - y) / h
    err = np.linalg.norm(forward - Lw, axis=1) / scale
    assert err.max() < 1e-5, err.max()


def test_jacobian_inverse(rep, rng):
    R = _in_ball(rep, 50, rng, fraction=0.99)
    y = rep.from_rotation(R)
    L = rep.jacobian(y)
    L_inv = rep.jacobian_inverse(y)
    identity = np.broadcast_to(np.eye(3), L.shape)
    np.testing.assert_allclose(L_inv @ L, identity, atol=1e-12)
    np.testing.assert_allclose(L @ L_inv, identity, atol=1e-12)
    np.testing.assert_allclose(L_inv, np.linalg.inv(L), rtol=1e-10, atol=1e-12)
    # at the identity
    np.testing.assert_allclose(
        rep.jacobian_inverse(np.zeros(3)), np.eye(3) / rep.g_prime(0.0), rtol=1e-15
    )


def test_jacobian_maps_y_to_g_prime_y(rep, rng):
    """L_y u = g'(theta) u (the axis direction), so L_x x = x for axis-angle."""
    R = _in_ball(rep, 30, rng)
    y = rep.from_rotation(R)
    theta = lie.so3_angle(R)
    Ly_y = (rep.jacobian(y) @ y[..., None])[..., 0]
    np.testing.assert_allclose(Ly_y, rep.g_prime(theta)[:, None] * y, rtol=1e-12, atol=1e-15)


def test_axis_angle_jacobian_is_the_papers_formula(rng):
    """The paper's (4): L_x = I + (theta/2) u^ + (1 - sinc(theta) / sinc^2(theta/2)) u^2."""
    aa = REPRESENTATIONS["axis_angle"]

    def sinc(b):
        return np.sinc(b / PI)  # numpy's sinc is sin(pi x)/(pi x)

    theta = np.concatenate([rng.uniform(1e-3, PI - 1e-3, 30), [1e-3, 1.0, 3.0]])
    u = lie.random_unit_vectors(len(theta), rng)
    x = theta[:, None] * u
    U = lie.hat(u)
    paper = (
        np.eye(3)
        + (theta / 2)[:, None, None] * U
        + (1 - sinc(theta) / sinc(theta / 2) ** 2)[:, None, None] * (U @ U)
    )
    np.testing.assert_allclose(aa.jacobian(x), paper, rtol=0, atol=1e-14)
    Lx_x = (aa.jacobian(x) @ x[..., None])[..., 0]
    np.testing.assert_allclose(Lx_x, x, rtol=0, atol=1e-15 * PI)


def test_relative_rotation_jacobian_identity(rep, rng):
    """L_y R^T = L_{-y} for y = f(R): dy_ij/dt = L_{-y_ij} omega_ij (the paper's Section 7)."""
    R = _in_ball(rep, 30, rng, fraction=0.95)
    y = rep.from_rotation(R)
    np.testing.assert_allclose(
        rep.from_rotation(np.swapaxes(R, 1, 2)), -y, atol=1e-13
    )  # y_ji = -y_ij
    np.testing.assert_allclose(rep.jacobian(y) @ np.swapaxes(R, 1, 2), rep.jacobian(-y), atol=1e-12)


def test_relative_rotation_kinematics(rep, rng):
    """d/dt f(R_i^T R_j) = L_{-y_ij} (R_ij omega_j - omega_i) along dR_k/dt = R_k hat(omega_k)."""
    n = 10
    R_i = lie.random_rotations(n, rng)
    R_ij0 = _in_ball(rep, n, rng, fraction=0.9)
    R_j = R_i @ R_ij0
    w_i, w_j = rng.standard_normal((2, n, 3))

    def y_ij(t):
        Ri_t = R_i @ lie.so3_exp(t * w_i)
        Rj_t = R_j @ lie.so3_exp(t * w_j)
        return rep.from_rotation(np.swapaxes(Ri_t, 1, 2) @ Rj_t)

    h = 1e-6
    dy = (y_ij(h) - y_ij(-h)) / (2 * h)
    y = y_ij(0.0)
    omega_ij = (R_ij0 @ w_j[..., None])[..., 0] - w_i
    expected = (rep.jacobian(-y) @ omega_ij[..., None])[..., 0]
    np.testing.assert_allclose(dy, expected, rtol=0, atol=1e-7 * np.abs(expected).max())


def test_near_identity_jacobian(rep):
    theta = 1e-9
    u = np.array([0.6, 0.0, 0.8])
    y = rep.g(theta) * u
    L = rep.jacobian(y)
    assert np.all(np.isfinite(L))
    np.testing.assert_allclose(L, rep.g_prime(0.0) * np.eye(3), rtol=0, atol=1e-8)
    np.testing.assert_array_equal(rep.jacobian(np.zeros(3)), rep.g_prime(0.0) * np.eye(3))
    assert np.all(np.isfinite(rep.jacobian_inverse(y)))


def test_batched_shapes_and_loop(rep, rng):
    R = _in_ball(rep, 12, rng).reshape(2, 6, 3, 3)
    y = rep.from_rotation(R)
    assert y.shape == (2, 6, 3)
    L = rep.jacobian(y)
    assert L.shape == (2, 6, 3, 3)
    assert rep.to_rotation(y).shape == (2, 6, 3, 3)
    assert rep.contains(R).shape == (2, 6)
    loop = np.array([rep.jacobian(y_k) for y_k in y.reshape(-1, 3)]).reshape(L.shape)
    np.testing.assert_allclose(L, loop, rtol=0, atol=1e-15)


def test_contains(rep, rng):
    R = lie.random_rotations(500, rng)
    theta = lie.so3_angle(R)
    np.testing.assert_array_equal(rep.contains(R), theta < rep.injectivity_radius)
    np.testing.assert_array_equal(rep.contains(R, radius=1.0), theta < 1.0)
    assert rep.contains(np.eye(3))
    for bad in (0.0, -1.0, 4.0, np.nan, "x"):
        with pytest.raises(ValueError, match=r"radius must be in \(0, pi\]"):
            rep.contains(R, radius=bad)


BOUNDED_IMAGE = [name for name, r in REPRESENTATIONS.items() if np.isfinite(r.image_radius)]


def test_rodrigues_image_is_unbounded(rng):
    rod = REPRESENTATIONS["rodrigues"]
    assert rod.image_radius == np.inf
    y = 1e6 * lie.random_unit_vectors(3, rng)  # theta just below pi
    assert np.all(np.isfinite(rod.jacobian(y)))
    assert np.all(lie.so3_angle(rod.to_rotation(y)) < PI)


@pytest.mark.parametrize("name", BOUNDED_IMAGE)
def test_outside_the_ball_raises(name, rng):
    rep = REPRESENTATIONS[name]
    u = lie.random_unit_vectors(3, rng)
    r_prime = rep.image_radius
    with pytest.raises(
        ValueError, match=rf"{rep.name}: \|y\| = .* outside the closed image ball of radius r' = "
    ):
        rep.to_rotation(r_prime * (1 + 1e-6) * u)
    with pytest.raises(ValueError, match=r"outside the open image ball .* not invertible there"):
        rep.jacobian(r_prime * u)
    with pytest.raises(ValueError, match=r"outside the open image ball"):
        rep.jacobian_inverse(np.stack([0.5 * r_prime * u[0], 1.5 * r_prime * u[1]]))
    rep.jacobian(r_prime * (1 - 1e-9) * u)  # just inside is fine


def test_sin_boundaries():
    sin = REPRESENTATIONS["sin"]
    u = np.array([0.0, 0.0, 1.0])
    with pytest.raises(
        ValueError, match=r"\|y\| = 2.00001 is outside the closed image ball of radius r' = 2"
    ):
        sin.to_rotation(2.00001 * u)
    with pytest.raises(ValueError, match="open image ball of radius r' = 2"):
        sin.jacobian(2.0 * u)
    np.testing.assert_allclose(sin.to_rotation(2.0 * u), lie.so3_exp(PI / 2 * u), atol=1e-15)


def test_rodrigues_at_pi_raises(rng):
    rod = REPRESENTATIONS["rodrigues"]
    u = lie.random_unit_vectors(1, rng)[0]
    with pytest.raises(
        ValueError, match="Rodrigues parameters tan\\(theta/2\\) u are infinite at theta = pi"
    ):
        rod.from_rotation(lie.so3_exp(PI * u))
    with pytest.raises(ValueError, match="infinite at theta = pi"):
        rod.from_rotation(np.stack([np.eye(3), lie.so3_exp((PI - 1e-14) * u)]))
    y = rod.from_rotation(lie.so3_exp((PI - 1e-6) * u))
    np.testing.assert_allclose(y, np.tan((PI - 1e-6) / 2) * u, rtol=1e-9)


def test_bad_rotations_raise(rep):
    with pytest.raises(ValueError, match="R is a reflection"):
        rep.from_rotation(np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match=r"R\[1\] is not a rotation matrix"):
        rep.from_rotation(np.stack([np.eye(3), 2 * np.eye(3)]))
    with pytest.raises(ValueError, match=r"R must be finite, but entry \(0, 1\) is nan"):
        rep.from_rotation(np.array([[1.0, np.nan, 0], [0, 1, 0], [0, 0, 1]]))
    with pytest.raises(ValueError, match=r"R must have shape \(\.\.\., 3, 3\)"):
        rep.from_rotation(np.eye(2))
    with pytest.raises(ValueError, match="y must be finite"):
        rep.to_rotation([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"y must have shape \(\.\.\., 3\)"):
        rep.jacobian(np.zeros(4))
    with pytest.raises(ValueError, match="R is a reflection"):
        rep.contains(-np.eye(3))


def test_unchecked_from_rotation_on_noisy_matrix(rep, rng):
    R = _in_ball(rep, 10, rng)
    noisy = R + 1e-9 * rng.standard_normal(R.shape)
    y = rep.from_rotation(noisy, check=False)
    np.testing.assert_allclose(y, rep.from_rotation(R), atol=1e-7)


def test_get_representation():
    for name, rep in REPRESENTATIONS.items():
        assert get_representation(name) is rep
        assert get_representation(rep) is rep
    with pytest.raises(
        ValueError, match=r"unknown representation 'cos'; expected one of \['axis_angle', "
    ):
        get_representation("cos")
    with pytest.raises(ValueError, match="unknown representation"):
        get_representation(["sin"])
    with pytest.raises(ValueError, match="unknown representation None"):
        get_representation(None)


@pytest.mark.parametrize("name", sorted(REPRESENTATIONS))
def test_jacobian_at_rotation_vector_beyond_the_image_ball(name, rng):
    """The Jacobian at the true angle is the derivative of f also where g is not invertible."""
    rep = REPRESENTATIONS[name]
    top = 0.9 * PI if name != "rodrigues" else 0.8 * PI
    R = lie.random_rotations(20, rng, max_angle=top)
    x = lie.so3_log(R)
    y, L = rep.jacobian_at_rotation_vector(x)
    np.testing.assert_allclose(y, rep.from_rotation(R), atol=1e-12)
    w = rng.standard_normal((20, 3))
    h = 1e-6
    fd = (
        rep.from_rotation(R @ lie.so3_exp(h * w)) - rep.from_rotation(R @ lie.so3_exp(-h * w))
    ) / (2 * h)
    np.testing.assert_allclose(
        np.einsum("nij,nj->ni", L, w), fd, atol=1e-7 * (1 + np.abs(fd).max())
    )
