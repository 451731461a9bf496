"""Tests of drake_consensus.dynamic_laws: torque laws (18)-(19), force law (20), formation.

Independent references: per-agent loops written from the paper's formulas with scipy's
Rotation for the logarithm and the paper's closed form (4) for L_x; finite differences on the
manifold for L_{-y_ij} omega_ij and for the closed-loop error identities (the derivative of an
error variable along the vector field of (16) under the law, evaluated at random states).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from scipy.spatial.transform import Rotation

from drake_consensus import dynamic_laws as dl
from drake_consensus.edges import EdgeList
from drake_consensus.graphs import cycle_graph, random_quasi_strongly_connected
from drake_consensus.lie import hat, make_pose, random_rotations, so3_exp, so3_log, vee
from drake_consensus.representations import REPRESENTATIONS

REPS = sorted(REPRESENTATIONS)


def _state(n, seed, max_angle=1.2):
    rng = np.random.default_rng(seed)
    A = random_quasi_strongly_connected(n, rng)
    A[A > 0] *= rng.uniform(0.5, 1.5, size=int((A > 0).sum()))
    G = make_pose(random_rotations(n, rng, max_angle=max_angle), rng.uniform(-1, 1, (n, 3)))
    omega = rng.standard_normal((n, 3))
    v = rng.standard_normal((n, 3))
    M = rng.standard_normal((n, 3, 3))
    J = M @ np.swapaxes(M, 1, 2) + 0.5 * np.eye(3)
    m = rng.uniform(0.5, 3.0, n)
    return A, G, omega, v, J, m, rng


def _L_paper(x):
    """The paper's (4): I + theta/2 u^ + (1 - sinc(theta)/sinc^2(theta/2)) u^2."""
    theta = np.linalg.norm(x)
    if theta < 1e-12:
        return np.eye(3)
    U = hat(x / theta)
    sinc = np.sinc(theta / np.pi)
    sinc_half = np.sinc(theta / 2 / np.pi)
    return np.eye(3) + theta / 2 * U + (1 - sinc / sinc_half**2) * U @ U


def _log(R):
    return Rotation.from_matrix(R).as_rotvec()


def _reference_18(R, omega, A, J):
    n = len(R)
    x = np.array([_log(Ri) for Ri in R])
    tau = np.zeros((n, 3))
    for i in range(n):
        w_bar = omega[i] - sum(A[i, j] * (x[j] - x[i]) for j in range(n))
        s = sum(
            A[i, j] * (_L_paper(x[j]) @ omega[j] - _L_paper(x[i]) @ omega[i] - w_bar)
            for j in range(n)
        )
        tau[i] = J[i] @ (-x[i] + s) + np.cross(omega[i], J[i] @ omega[i])
    return tau


def _flow_derivative(y_of_R_rel, R_rel, omega_rel, h=1e-5):
    """d/dt y(R_ij) when the body angular velocity of R_ij is R_ij^T omega_ij (central FD)."""
    body = R_rel.T @ omega_rel
    return (y_of_R_rel(R_rel @ so3_exp(h * body)) - y_of_R_rel(R_rel @ so3_exp(-h * body))) / (
        2 * h
    )


def _reference_19(R, omega, A, J, k, rep):
    """(19) per agent, with L_{-y_ij} omega_ij replaced by the FD derivative of y_ij."""
    n = len(R)
    tau = np.zeros((n, 3))
    for i in range(n):
        w_bar = omega[i].copy()
        s = np.zeros(3)
        for j in range(n):
            if A[i, j] == 0:
                continue
            R_ij = R[i].T @ R[j]
            w_ij = R_ij @ omega[j] - omega[i]
            w_bar -= A[i, j] * rep.from_rotation(R_ij)
            s += A[i, j] * _flow_derivative(rep.from_rotation, R_ij, w_ij)
        tau[i] = J[i] @ (-k * w_bar + s) + np.cross(omega[i], J[i] @ omega[i])
    return tau


def _reference_20(G, omega, v, A, m, k):
    n = len(G)
    R, T = G[:, :3, :3], G[:, :3, 3]
    f = np.zeros((n, 3))
    for i in range(n):
        v_bar = v[i] - sum(A[i, j] * R[i].T @ (T[j] - T[i]) for j in range(n))
        s1 = sum(A[i, j] * R[i].T @ (R[j] @ v[j] - R[i] @ v[i]) for j in range(n))
        s2 = sum(A[i, j] * hat(omega[i]) @ R[i].T @ (T[j] - T[i]) for j in range(n))
        f[i] = m[i] * (-k * v_bar + s1 - s2 + np.cross(omega[i], v[i]))
    return f


# -- the laws against per-agent references ----------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_torque_law_absolute_matches_the_paper_formula(seed):
    A, G, omega, _, J, _, _ = _state(5, seed)
    tau = dl.torque_law_absolute(G[:, :3, :3], omega, A, J)
    np.testing.assert_allclose(tau, _reference_18(G[:, :3, :3], omega, A, J), atol=1e-10)


@pytest.mark.parametrize("rep", REPS)
def test_torque_law_relative_matches_finite_differences_of_y_ij(rep):
    A, G, omega, _, J, _, _ = _state(4, 3, max_angle=0.7)  # relative angles < 1.4 < pi/2 ... pi
    R = G[:, :3, :3]
    tau = dl.torque_law_relative(R, omega, A, J, 2.5, rep)
    expected = _reference_19(R, omega, A, J, 2.5, REPRESENTATIONS[rep])
    np.testing.assert_allclose(tau, expected, atol=1e-7, rtol=1e-7)


def test_sin_representation_jacobian_is_right_beyond_its_image_ball():
    """(19) with "sin" stays the derivative of y_ij = (R_ij - R_ij^T)^vee beyond theta = pi/2."""
    rng = np.random.default_rng(5)
    R = np.stack([np.eye(3), so3_exp(2.4 * np.array([0.0, 0.6, 0.8]))])
    omega = rng.standard_normal((2, 3))
    A = np.ones((2, 2))
    J = np.tile(np.eye(3), (2, 1, 1))
    tau = dl.torque_law_relative(R, omega, A, J, 1.0, "sin")
    expected = _reference_19(R, omega, A, J, 1.0, REPRESENTATIONS["sin"])
    np.testing.assert_allclose(tau, expected, atol=1e-7)


@pytest.mark.parametrize("seed", [0, 4])
def test_force_law_matches_the_paper_formula(seed):
    A, G, omega, v, _, m, _ = _state(5, seed)
    np.testing.assert_allclose(
        dl.force_law(G, omega, v, A, m, 1.7), _reference_20(G, omega, v, A, m, 1.7), atol=1e-10
    )


def test_error_variables_and_relative_velocity_against_loops():
    A, G, omega, v, _, _, _ = _state(4, 7)
    R, T = G[:, :3, :3], G[:, :3, 3]
    x = np.array([_log(Ri) for Ri in R])
    n = len(R)
    w_bar = np.array([omega[i] - sum(A[i, j] * (x[j] - x[i]) for j in range(n)) for i in range(n)])
    np.testing.assert_allclose(dl.omega_bar(R, omega, A), w_bar, atol=1e-12)
    y = [[vee(R[i].T @ R[j] - R[j].T @ R[i]) for j in range(n)] for i in range(n)]
    w_bar_rel = np.array([omega[i] - sum(A[i, j] * y[i][j] for j in range(n)) for i in range(n)])
    np.testing.assert_allclose(dl.omega_bar_relative(R, omega, A, "sin"), w_bar_rel, atol=1e-12)
    v_bar = np.array(
        [v[i] - sum(A[i, j] * R[i].T @ (T[j] - T[i]) for j in range(n)) for i in range(n)]
    )
    np.testing.assert_allclose(dl.v_bar(G, v, A), v_bar, atol=1e-12)
    edges = EdgeList.from_adjacency(A)
    w_rel = dl.relative_angular_velocity(R, omega, edges)
    for e, (i, j) in enumerate(zip(edges.receivers, edges.senders, strict=True)):
        np.testing.assert_allclose(w_rel[e], R[i].T @ R[j] @ omega[j] - omega[i], atol=1e-12)


# -- closed-loop error identities at random states --------------------------------------------


def _advance(G, omega, v, omega_dot, v_dot, eps):
    """The state moved by eps along the vector field of (16) (a curve with that tangent)."""
    G2 = G.copy()
    G2[:, :3, :3] = G[:, :3, :3] @ so3_exp(eps * omega)
    G2[:, :3, 3] = G[:, :3, 3] + eps * np.einsum("nij,nj->ni", G[:, :3, :3], v)
    return G2, omega + eps * omega_dot, v + eps * v_dot


def _time_derivative(fun, G, omega, v, omega_dot, v_dot, eps=1e-6):
    plus = fun(*_advance(G, omega, v, omega_dot, v_dot, eps))
    minus = fun(*_advance(G, omega, v, omega_dot, v_dot, -eps))
    return (plus - minus) / (2 * eps)


def _closed_loop_accelerations(spec, G, omega, v, A, J, m, G_star=None):
    wrench = dl.dynamic_wrench(spec, G, omega, v, A, J, m, G_star)
    return dl.forward_dynamics(omega, v, wrench, J, m)


@pytest.mark.parametrize("seed", [0, 1])
def test_closed_loop_identity_of_law_18(seed):
    """d omega-bar_i/dt = -x_i - sum_j a_ij omega-bar_i under (16) with (18)."""
    A, G, omega, v, J, m, _ = _state(5, seed)
    spec = dl.DynamicLawSpec(rotation="absolute", translation="none")
    acc = _closed_loop_accelerations(spec, G, omega, v, A, J, m)
    d_w_bar = _time_derivative(lambda G, w, v: dl.omega_bar(G, w, A), G, omega, v, *acc)
    x = so3_log(G[:, :3, :3])
    expected = -x - A.sum(axis=1)[:, None] * dl.omega_bar(G, omega, A)
    np.testing.assert_allclose(d_w_bar, expected, atol=1e-6)


@pytest.mark.parametrize("rep", REPS)
def test_closed_loop_identity_of_law_19(rep):
    """d omega-bar'_i/dt = -k_i omega-bar'_i under (16) with (19), any representation."""
    A, G, omega, v, J, m, _ = _state(4, 2, max_angle=0.7)
    spec = dl.DynamicLawSpec(rotation="relative", translation="none", representation=rep)
    spec.rotation_gain = 2.0
    acc = _closed_loop_accelerations(spec, G, omega, v, A, J, m)
    d_w_bar = _time_derivative(
        lambda G, w, v: dl.omega_bar_relative(G, w, A, rep), G, omega, v, *acc
    )
    np.testing.assert_allclose(d_w_bar, -2.0 * dl.omega_bar_relative(G, omega, A, rep), atol=1e-6)


@pytest.mark.parametrize("rotation", ["absolute", "relative", "none"])
def test_closed_loop_identity_of_law_20(rotation):
    """d v-bar_i/dt = -k_i v-bar_i under (16) with (20), whatever the torque law."""
    A, G, omega, v, J, m, _ = _state(5, 3)
    spec = dl.DynamicLawSpec(rotation=rotation, translation="force", translation_gain=1.3)
    acc = _closed_loop_accelerations(spec, G, omega, v, A, J, m)
    d_v_bar = _time_derivative(lambda G, w, v: dl.v_bar(G, v, A), G, omega, v, *acc)
    np.testing.assert_allclose(d_v_bar, -1.3 * dl.v_bar(G, v, A), atol=1e-6)


# -- formation --------------------------------------------------------------------------------


def _formation(n, rng):
    return make_pose(random_rotations(n, rng), rng.uniform(-2, 2, (n, 3)))


def test_formation_coordinates_are_the_conjugated_twist():
    _, G, omega, v, _, _, rng = _state(4, 8)
    G_star = _formation(4, rng)
    G_t, omega_t, v_t = dl.formation_coordinates(G, omega, v, G_star)
    np.testing.assert_allclose(G_t, G @ np.linalg.inv(G_star), atol=1e-12)
    xi_hat = np.zeros((4, 4, 4))
    xi_hat[:, :3, :3] = hat(omega)
    xi_hat[:, :3, 3] = v
    xi_t = G_star @ xi_hat @ np.linalg.inv(G_star)
    np.testing.assert_allclose(xi_t[:, :3, :3], hat(omega_t), atol=1e-12)
    np.testing.assert_allclose(xi_t[:, :3, 3], v_t, atol=1e-12)


def test_formation_accelerations_are_the_derivative_of_the_inverse_map():
    """omega_dot, v_dot from accelerations_from_formation = d/dt of xi = G*^-1 xi~ G*."""
    rng = np.random.default_rng(9)
    G_star = _formation(3, rng)
    omega_t, v_t, a_t, b_t = (rng.standard_normal((3, 3)) for _ in range(4))
    Rs, Ts = G_star[:, :3, :3], G_star[:, :3, 3]

    def inverse(w_t, vv_t):
        w = np.einsum("nji,nj->ni", Rs, w_t)
        return w, np.einsum("nji,nj->ni", Rs, np.cross(w_t, Ts) + vv_t)

    h = 1e-6
    plus, minus = (
        inverse(omega_t + h * a_t, v_t + h * b_t),
        inverse(omega_t - h * a_t, v_t - h * b_t),
    )
    omega_dot, v_dot = dl.accelerations_from_formation(a_t, b_t, G_star)
    np.testing.assert_allclose(omega_dot, (plus[0] - minus[0]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(v_dot, (plus[1] - minus[1]) / (2 * h), atol=1e-8)


def test_formation_law_is_the_papers_substitution():
    """(18) and (20) with the substitutions of Sections 7.1 and 7.2, written out by hand."""
    A, G, omega, v, J, m, rng = _state(4, 10)
    G_star = _formation(4, rng)
    spec = dl.DynamicLawSpec(rotation="absolute", translation="force", translation_gain=2.0)
    wrench = dl.dynamic_wrench(spec, G, omega, v, A, J, m, G_star)
    G_t, w_t, v_t = dl.formation_coordinates(G, omega, v, G_star)
    Rs, Ts = G_star[:, :3, :3], G_star[:, :3, 3]
    n = 4
    x = np.array([_log(G_t[i, :3, :3]) for i in range(n)])
    R_t, T_t = G_t[:, :3, :3], G_t[:, :3, 3]
    for i in range(n):
        w_bar = w_t[i] - sum(A[i, j] * (x[j] - x[i]) for j in range(n))
        inner = -x[i] + sum(
            A[i, j] * (_L_paper(x[j]) @ w_t[j] - _L_paper(x[i]) @ w_t[i] - w_bar) for j in range(n)
        )
        tau = J[i] @ Rs[i].T @ inner + (Rs[i].T @ hat(w_t[i]) @ Rs[i]) @ J[i] @ Rs[i].T @ w_t[i]
        np.testing.assert_allclose(wrench[i, :3], tau, atol=1e-10)
        w_t_dot = inner  # the commanded (and, under (16), the actual) d omega~/dt
        v_bar = v_t[i] - sum(A[i, j] * R_t[i].T @ (T_t[j] - T_t[i]) for j in range(n))
        s1 = sum(A[i, j] * R_t[i].T @ (R_t[j] @ v_t[j] - R_t[i] @ v_t[i]) for j in range(n))
        s2 = sum(A[i, j] * hat(w_t[i]) @ R_t[i].T @ (T_t[j] - T_t[i]) for j in range(n))
        f = (
            m[i]
            * Rs[i].T
            @ (
                -2.0 * v_bar
                + s1
                - s2
                + hat(w_t[i]) @ (hat(w_t[i]) @ Ts[i] + v_t[i])
                + hat(w_t_dot) @ Ts[i]
            )
        )
        np.testing.assert_allclose(wrench[i, 3:], f, atol=1e-10)


@pytest.mark.parametrize("rotation", ["absolute", "relative", "none"])
def test_tilde_closed_loop_has_the_consensus_identities(rotation):
    """Under (16) with the formation law the tilde variables obey the consensus identities."""
    A, G, omega, v, J, m, rng = _state(4, 11, max_angle=0.6)
    G_star = make_pose(random_rotations(4, rng, max_angle=0.4), rng.uniform(-1, 1, (4, 3)))
    G = make_pose(G[:, :3, :3] @ G_star[:, :3, :3], G[:, :3, 3])  # keep R~ near I
    spec = dl.DynamicLawSpec(rotation=rotation, translation="force", translation_gain=1.5)
    acc = _closed_loop_accelerations(spec, G, omega, v, A, J, m, G_star)

    def tilde(fun):
        return lambda G, w, v: fun(*dl.formation_coordinates(G, w, v, G_star))

    G_t, w_t, v_t = dl.formation_coordinates(G, omega, v, G_star)
    d = _time_derivative(tilde(lambda G, w, v: dl.v_bar(G, v, A)), G, omega, v, *acc)
    np.testing.assert_allclose(d, -1.5 * dl.v_bar(G_t, v_t, A), atol=1e-6)
    if rotation == "absolute":
        d = _time_derivative(tilde(lambda G, w, v: dl.omega_bar(G, w, A)), G, omega, v, *acc)
        expected = -so3_log(G_t[:, :3, :3]) - A.sum(1)[:, None] * dl.omega_bar(G_t, w_t, A)
        np.testing.assert_allclose(d, expected, atol=1e-6)
    if rotation == "relative":
        d = _time_derivative(
            tilde(lambda G, w, v: dl.omega_bar_relative(G, w, A)), G, omega, v, *acc
        )
        np.testing.assert_allclose(d, -3.0 * dl.omega_bar_relative(G_t, w_t, A), atol=1e-6)


def test_formation_with_identity_targets_is_consensus():
    A, G, omega, v, J, m, _ = _state(5, 12)
    spec = dl.DynamicLawSpec(rotation="relative")
    np.testing.assert_allclose(
        dl.dynamic_wrench(spec, G, omega, v, A, J, m, np.tile(np.eye(4), (5, 1, 1))),
        dl.dynamic_wrench(spec, G, omega, v, A, J, m),
        atol=1e-12,
    )


# -- structure --------------------------------------------------------------------------------


@pytest.mark.parametrize("rotation", ["absolute", "relative"])
def test_dynamic_wrench_is_the_per_law_functions(rotation):
    A, G, omega, v, J, m, _ = _state(5, 13)
    spec = dl.DynamicLawSpec(rotation=rotation, rotation_gain=2.0, translation_gain=4.0)
    wrench = dl.dynamic_wrench(spec, G, omega, v, A, J, m)
    R = G[:, :3, :3]
    tau = (
        dl.torque_law_absolute(R, omega, A, J)
        if rotation == "absolute"
        else dl.torque_law_relative(R, omega, A, J, 2.0, "sin")
    )
    np.testing.assert_allclose(wrench[:, :3], tau, atol=1e-12)
    np.testing.assert_allclose(wrench[:, 3:], dl.force_law(G, omega, v, A, m, 4.0), atol=1e-12)


@pytest.mark.parametrize("formation", [False, True])
def test_own_row_edge_list_gives_the_own_row(formation):
    """A controller's EdgeList (receivers=[i]) reproduces row i; other rows are zero."""
    A, G, omega, v, J, m, rng = _state(6, 14)
    G_star = _formation(6, rng) if formation else None
    for rotation in ["absolute", "relative"]:
        spec = dl.DynamicLawSpec(rotation=rotation)
        full = dl.dynamic_wrench(spec, G, omega, v, A, J, m, G_star)
        for i in range(6):
            row = dl.dynamic_wrench(
                spec, G, omega, v, EdgeList.from_adjacency(A, receivers=[i]), J, m, G_star
            )
            np.testing.assert_allclose(row[i], full[i], atol=1e-12)
            assert np.all(np.delete(row, i, axis=0) == 0)


def test_inverse_and_forward_dynamics_are_inverse():
    _, _, omega, v, J, m, rng = _state(5, 15)
    omega_dot, v_dot = rng.standard_normal((2, 5, 3))
    wrench = dl.inverse_dynamics(omega, v, omega_dot, v_dot, J, m)
    back = dl.forward_dynamics(omega, v, wrench, J, m)
    np.testing.assert_allclose(back[0], omega_dot, atol=1e-10)
    np.testing.assert_allclose(back[1], v_dot, atol=1e-12)


def test_none_laws_apply_no_torque_or_force():
    A, G, omega, v, J, m, _ = _state(4, 16)
    w = dl.dynamic_wrench(dl.DynamicLawSpec(rotation="none"), G, omega, v, A, J, m)
    assert np.all(w[:, :3] == 0) and np.any(w[:, 3:] != 0)
    w = dl.dynamic_wrench(dl.DynamicLawSpec(translation="none"), G, omega, v, A, J, m)
    assert np.all(w[:, 3:] == 0) and np.any(w[:, :3] != 0)


@pytest.mark.parametrize("rotation", ["absolute", "relative"])
def test_consensus_at_rest_is_an_equilibrium(rotation):
    """Same pose for all (at I for (18)), zero velocities: zero wrench."""
    n = 4
    A = cycle_graph(n)
    R0 = np.eye(3) if rotation == "absolute" else so3_exp([0.3, -0.2, 0.5])
    G = np.tile(make_pose(R0, [1.0, 2.0, 3.0]), (n, 1, 1))
    zeros = np.zeros((n, 3))
    w = dl.dynamic_wrench(dl.DynamicLawSpec(rotation=rotation), G, zeros, zeros, A, np.eye(3), 1.0)
    np.testing.assert_allclose(w, 0.0, atol=1e-15)


def test_spec_loads_from_yaml_and_validates():
    spec = yaml_load_typed(
        schema=dl.DynamicLawSpec,
        data="rotation: relative\nrepresentation: quaternion_vector\nrotation_gain: 5.0\n",
    )
    assert spec == dl.DynamicLawSpec("relative", "force", "quaternion_vector", 5.0, 3.0)
    assert yaml_load_typed(schema=dl.DynamicLawSpec, data=yaml_dump_typed(spec)) == spec
    spec.validate()
    for field, value, match in [
        ("rotation", "second", r"rotation must be one of \['absolute', 'none', 'relative'\]"),
        ("translation", "absolute", "translation must be one of"),
        ("representation", "euler", r"representation: unknown representation 'euler'; expected"),
        ("rotation_gain", 0.0, "rotation_gain must be a finite positive"),
        ("translation_gain", -1.0, "translation_gain must be a finite positive"),
    ]:
        bad = dataclasses.replace(spec, **{field: value})
        with pytest.raises(ValueError, match=rf"^DynamicLawSpec\.{match}"):
            bad.validate()
        # the message starts with the key path the caller gives (a scenario's "dynamic.law")
        with pytest.raises(ValueError, match=rf"^dynamic\.law\.{match}"):
            bad.validate(path="dynamic.law")


def test_spec_describe():
    assert dl.DynamicLawSpec("absolute", "force").describe() == "laws (18)+(20), k = 3 in (20)"
    assert dl.DynamicLawSpec("relative", "force").describe() == "laws (19)+(20), sin, k = 3"
    assert (
        dl.DynamicLawSpec("relative", "none", "axis_angle", 2.0).describe()
        == "law (19), axis_angle, k = 2"
    )
    spec = dl.DynamicLawSpec("relative", "force", "sin", 2.0, 5.0)
    assert spec.describe() == "laws (19)+(20), sin, k = 2 in (19), k = 5 in (20)"
    assert dl.DynamicLawSpec("absolute", "none").describe() == "law (18)"
    assert dl.DynamicLawSpec("none", "force", translation_gain=0.5).describe() == (
        "law (20), k = 0.5"
    )
    assert dl.DynamicLawSpec("none", "none").describe() == "no torque or force"


# -- bad input --------------------------------------------------------------------------------


def test_bad_inertia_mass_and_shapes_raise():
    A, G, omega, v, J, m, _ = _state(3, 17)
    spec = dl.DynamicLawSpec()
    bad_J = J.copy()
    bad_J[1] = np.diag([1.0, -2.0, 3.0])
    with pytest.raises(ValueError, match=r"inertia\[1\] must be positive definite.*eigenvalues"):
        dl.dynamic_wrench(spec, G, omega, v, A, bad_J, m)
    bad_J[1] = [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    with pytest.raises(ValueError, match=r"inertia\[1\] must be a symmetric matrix"):
        dl.torque_law_absolute(G, omega, A, bad_J)
    with pytest.raises(ValueError, match=r"inertia must have shape \(3, 3\) or \(3, 3, 3\)"):
        dl.dynamic_wrench(spec, G, omega, v, A, J[:2], m)
    with pytest.raises(ValueError, match=r"mass\[2\] must be positive, got 0.0"):
        dl.force_law(G, omega, v, A, [1.0, 1.0, 0.0], 1.0)
    with pytest.raises(ValueError, match=r"mass must be a scalar or have shape \(3,\)"):
        dl.dynamic_wrench(spec, G, omega, v, A, J, [1.0, 2.0])
    with pytest.raises(ValueError, match=r"gain\[0\] must be positive"):
        dl.torque_law_relative(G, omega, A, J, [-1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"omega must have shape \(3, 3\)"):
        dl.dynamic_wrench(spec, G, omega[:2], v, A, J, m)
    with pytest.raises(ValueError, match=r"must have shape \(3, 3\) for 3 agents"):
        dl.dynamic_wrench(spec, G, omega, v, np.eye(4), J, m)
    no_loops = A.copy()
    np.fill_diagonal(no_loops, 0.0)
    with pytest.raises(ValueError, match="self-loops"):
        dl.omega_bar(G, omega, no_loops)
    with pytest.raises(
        ValueError, match=r"G_star must have shape \(num_agents, 4, 4\) = \(3, 4, 4\)"
    ):
        dl.dynamic_wrench(spec, G, omega, v, A, J, m, np.tile(np.eye(4), (2, 1, 1)))
    with pytest.raises(ValueError, match="not a rotation matrix"):
        dl.torque_law_absolute(1.1 * G[:, :3, :3], omega, A, J)
    with pytest.raises(ValueError, match="edge list is for 4 agents"):
        dl.omega_bar(G, omega, EdgeList.from_adjacency(np.eye(4)))
    with pytest.raises(ValueError, match=r"spec\.rotation must be one of"):
        dl.dynamic_wrench(dl.DynamicLawSpec(rotation="second"), G, omega, v, A, J, m)
