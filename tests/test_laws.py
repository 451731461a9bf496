"""Tests of drake_consensus.laws: laws (9)-(14), the feedback-linearized law, formation maps.

References are plain per-agent double loops written from the paper's formulas, with
np.linalg.inv for G^-1 and scipy's Rotation for the logarithm (independent of lie.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from law_reference import public_law_twists
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from drake_consensus import laws, lie
from drake_consensus.edges import EdgeList
from drake_consensus.laws import LawSpec, evaluate_law
from drake_consensus.layout import pack_poses
from drake_consensus.representations import REPRESENTATIONS, get_representation

REP_NAMES = sorted(REPRESENTATIONS)

# g(theta) of each representation, written from the paper's Section 2.2 (sin: 2 sin theta,
# docs/conventions.md), independently of representations.py.
G_OF_THETA = {
    "axis_angle": lambda t: t,
    "rodrigues": lambda t: np.tan(t / 2),
    "modified_rodrigues": lambda t: np.tan(t / 4),
    "sin": lambda t: 2 * np.sin(t),
    "quaternion_vector": lambda t: np.sin(t / 2),
}

MAX_ANGLE = 0.45 * np.pi  # inside every injectivity ball (sin: pi/2)

# (n, seed, density): n in {1, 2, 5, 12}, two seeds with different densities
CASES = [(n, seed, density) for n in (1, 2, 5, 12) for seed, density in ((0, 0.3), (1, 0.8))]
CASE_IDS = [f"n{n}-seed{seed}-p{density}" for n, seed, density in CASES]


# ----------------------------------------------------------------------------------------------
# helpers and references
# ----------------------------------------------------------------------------------------------


def random_adjacency(n, rng, density):
    """Weighted digraph with weights in [0.5, 2] and self-loops."""
    A = np.where(rng.random((n, n)) < density, rng.uniform(0.5, 2.0, (n, n)), 0.0)
    np.fill_diagonal(A, rng.uniform(0.5, 2.0, n))
    return A


def random_poses(n, rng, max_angle=MAX_ANGLE):
    R = lie.random_rotations(n, rng, max_angle)
    T = rng.uniform(-2.0, 2.0, (n, 3))
    return lie.make_pose(R, T)


def make_case(case):
    n, seed, density = case
    rng = np.random.default_rng(seed)
    return random_poses(n, rng), random_adjacency(n, rng, density), rng


def ref_y(R, name):
    """y = g(theta) u from scipy's rotation vector."""
    rotvec = Rotation.from_matrix(R).as_rotvec()
    theta = np.linalg.norm(rotvec)
    if theta == 0:
        return np.zeros(3)
    return G_OF_THETA[name](theta) * rotvec / theta


def assert_se3_matrix(M):
    """Bottom row zero and skew rotation block: M is in se(3)."""
    np.testing.assert_allclose(M[3], 0.0, atol=1e-12)
    np.testing.assert_allclose(M[:3, :3] + M[:3, :3].T, 0.0, atol=1e-12)


def se3_vee(M):
    return np.array([M[2, 1], M[0, 2], M[1, 0], M[0, 3], M[1, 3], M[2, 3]])


def ref_edge_sum(A, term, size):
    """``out_i = sum_j a_ij term(i, j)`` by a double loop over the dense matrix."""
    n = len(A)
    out = np.zeros((n, size))
    for i in range(n):
        for j in range(n):
            if A[i, j] > 0:
                out[i] += A[i, j] * term(i, j)
    return out


def ref_matrix_law(G, A, term):
    """Twists of a 4x4 law ``sum_j a_ij term(i, j)``, checked to lie in se(3)."""
    sums = ref_edge_sum(A, lambda i, j: term(i, j).ravel(), 16).reshape(-1, 4, 4)
    for M in sums:
        assert_se3_matrix(M)
    return np.array([se3_vee(M) for M in sums])


def ref_first_absolute(G, A, inverse=np.linalg.inv):
    return ref_matrix_law(G, A, lambda i, j: (G[j] - G[i]) + (inverse(G[i]) - inverse(G[j])))


def ref_first_relative(G, A, inverse=np.linalg.inv):
    # G_ij - G_ij^-1 with G_ij^-1 = G_j^-1 G_i
    return ref_matrix_law(G, A, lambda i, j: inverse(G[i]) @ G[j] - inverse(G[j]) @ G[i])


def _angular(term):
    return lambda i, j: np.concatenate([term(i, j), np.zeros(3)])


def _linear(term):
    return lambda i, j: np.concatenate([np.zeros(3), term(i, j)])


def ref_rotation_absolute(R, A, name):
    y = [ref_y(R[k], name) for k in range(len(R))]
    return ref_edge_sum(A, _angular(lambda i, j: y[j] - y[i]), 6)


def ref_rotation_relative(R, A, name):
    return ref_edge_sum(A, _angular(lambda i, j: ref_y(R[i].T @ R[j], name)), 6)


def ref_translation_absolute(G, A):
    return ref_edge_sum(A, _linear(lambda i, j: G[j, :3, 3] - G[i, :3, 3]), 6)


def ref_translation_relative(G, A):
    return ref_edge_sum(A, _linear(lambda i, j: G[i, :3, :3].T @ (G[j, :3, 3] - G[i, :3, 3])), 6)


def noisy_inverse(G):
    """The measured-pose inverse [[R^T, -R^T T], [0, 1]] (not the matrix inverse)."""
    out = np.eye(4)
    out[:3, :3] = G[:3, :3].T
    out[:3, 3] = -G[:3, :3].T @ G[:3, 3]
    return out


def add_skew_noise(G, rng, magnitude=0.1):
    """The paper's additive noise: R + hat(eta) with |eta| = magnitude."""
    eta = magnitude * lie.random_unit_vectors(len(G), rng)
    noisy = G.copy()
    noisy[:, :3, :3] += lie.hat(eta)
    return noisy


# ----------------------------------------------------------------------------------------------
# each law against the paper's formula
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_first_law_absolute_matches_matrix_formula(case):
    G, A, _ = make_case(case)
    np.testing.assert_allclose(laws.first_law_absolute(G, A), ref_first_absolute(G, A), atol=1e-11)


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_first_law_relative_matches_matrix_formula(case):
    G, A, _ = make_case(case)
    np.testing.assert_allclose(laws.first_law_relative(G, A), ref_first_relative(G, A), atol=1e-11)


@pytest.mark.parametrize(
    ("law", "reference"),
    [
        (laws.rotation_law_absolute, ref_rotation_absolute),
        (laws.rotation_law_relative, ref_rotation_relative),
    ],
    ids=["(11)", "(12)"],
)
@pytest.mark.parametrize("name", REP_NAMES)
@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_rotation_laws_match_loop(case, name, law, reference):
    G, A, _ = make_case(case)
    R = G[:, :3, :3]
    np.testing.assert_allclose(law(R, A, name), reference(R, A, name), atol=1e-11)


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_translation_laws_match_loop(case):
    G, A, _ = make_case(case)
    np.testing.assert_allclose(
        laws.translation_law_absolute(G, A), ref_translation_absolute(G, A), atol=1e-12
    )
    np.testing.assert_allclose(
        laws.translation_law_relative(G, A), ref_translation_relative(G, A), atol=1e-12
    )


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_rotational_part_of_first_laws_is_the_sin_law(case):
    """Section 5 proofs: omega of (9)/(10) is law (11)/(12) with y = (R - R^T)^vee."""
    G, A, _ = make_case(case)
    R = G[:, :3, :3]
    np.testing.assert_allclose(
        laws.first_law_absolute(G, A)[:, :3],
        laws.rotation_law_absolute(R, A, "sin")[:, :3],
        rtol=0,
        atol=1e-12,
    )
    np.testing.assert_allclose(
        laws.first_law_relative(G, A)[:, :3],
        laws.rotation_law_relative(R, A, "sin")[:, :3],
        rtol=0,
        atol=1e-12,
    )


@pytest.mark.parametrize("n", [1, 2, 5, 12])
def test_laws_vanish_at_consensus(n):
    rng = np.random.default_rng(n)
    G = np.repeat(random_poses(1, rng, max_angle=2.5), n, axis=0)
    A = random_adjacency(n, rng, 0.6)
    R = G[:, :3, :3]
    assert not np.any(laws.first_law_absolute(G, A))
    assert not np.any(laws.translation_law_absolute(G, A))
    assert not np.any(laws.translation_law_relative(G, A))
    np.testing.assert_allclose(laws.first_law_relative(G, A), 0.0, atol=1e-14)
    for name in REP_NAMES:
        assert not np.any(laws.rotation_law_absolute(R, A, name)), name
        assert not np.any(laws.feedback_linearized_rotation_law(R, A, name)), name
        # R_i^T R_i equals I only to rounding
        np.testing.assert_allclose(laws.rotation_law_relative(R, A, name), 0.0, atol=1e-14)


@pytest.mark.parametrize("name", REP_NAMES)
@pytest.mark.parametrize("case", CASES[2:], ids=CASE_IDS[2:])
def test_relative_laws_are_invariant_to_a_common_left_multiplication(case, name):
    G, A, rng = make_case(case)
    Q = random_poses(1, rng, max_angle=np.pi)[0]
    QG = Q @ G
    R, QR = G[:, :3, :3], QG[:, :3, :3]
    np.testing.assert_allclose(
        laws.first_law_relative(QG, A), laws.first_law_relative(G, A), atol=1e-10
    )
    np.testing.assert_allclose(
        laws.rotation_law_relative(QR, A, name), laws.rotation_law_relative(R, A, name), atol=1e-10
    )
    np.testing.assert_allclose(
        laws.translation_law_relative(QG, A), laws.translation_law_relative(G, A), atol=1e-10
    )
    # the absolute law (9) does use the world frame: it changes (the check can fail)
    assert not np.allclose(laws.first_law_absolute(QG, A), laws.first_law_absolute(G, A))


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_translation_law_relative_closed_loop_is_the_laplacian(case):
    """R_i v_i = dT_i/dt = -((L kron I) T)_i with L = D - A (Section 6.2)."""
    G, A, _ = make_case(case)
    v = laws.translation_law_relative(G, A)[:, 3:]
    L = np.diag(A.sum(axis=1)) - A
    T = G[:, :3, 3]
    expected = -(np.kron(L, np.eye(3)) @ T.ravel()).reshape(-1, 3)
    np.testing.assert_allclose(np.einsum("kab,kb->ka", G[:, :3, :3], v), expected, atol=1e-12)


# ----------------------------------------------------------------------------------------------
# feedback-linearized law
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", REP_NAMES)
@pytest.mark.parametrize("case", CASES[2:], ids=CASE_IDS[2:])
def test_feedback_linearized_law_linearizes(case, name):
    G, A, _ = make_case(case)
    R = G[:, :3, :3]
    rep = get_representation(name)
    xi = laws.feedback_linearized_rotation_law(R, A, name)
    assert not np.any(xi[:, 3:])
    target = ref_rotation_absolute(R, A, name)[:, :3]  # sum_j a_ij (y_j - y_i)
    y = rep.from_rotation(R)
    np.testing.assert_allclose(
        np.einsum("kab,kb->ka", rep.jacobian(y), xi[:, :3]), target, atol=1e-10
    )
    # second opinion without rep.jacobian: d/dt f(R_i exp(t hat(omega_i))) at t = 0
    h = 1e-5
    for i in range(len(R)):
        plus = ref_y(R[i] @ expm(h * lie.hat(xi[i, :3])), name)
        minus = ref_y(R[i] @ expm(-h * lie.hat(xi[i, :3])), name)
        np.testing.assert_allclose((plus - minus) / (2 * h), target[i], rtol=1e-6, atol=1e-7)


BOUNDARY_ROTATIONS = {
    # rotations with |f(R)| = r' exactly
    "sin": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),  # theta = pi/2
    "axis_angle": np.diag([1.0, -1.0, -1.0]),  # theta = pi
    # (modified Rodrigues: tan(pi/4) rounds to 1 - 1e-16 < r', so its boundary is not reachable)
    "quaternion_vector": np.diag([-1.0, -1.0, 1.0]),
}


# lie.so3_log evaluates 2 / w in an untaken np.where branch at theta = pi (w = 0): a harmless
# RuntimeWarning of lie.py, reported to its owner.
@pytest.mark.filterwarnings("ignore:divide by zero encountered:RuntimeWarning")
@pytest.mark.parametrize("name", sorted(BOUNDARY_ROTATIONS))
def test_feedback_linearized_law_raises_outside_the_image_ball(name):
    rng = np.random.default_rng(3)
    R = lie.random_rotations(4, rng, MAX_ANGLE)
    R[2] = BOUNDARY_ROTATIONS[name]
    A = random_adjacency(4, rng, 1.0)
    with pytest.raises(ValueError, match=r"agent 2 .*outside the open image ball"):
        laws.feedback_linearized_rotation_law(R, A, name)
    G = lie.make_pose(R, np.zeros((4, 3)))
    spec = LawSpec(kind="second", rotation="feedback_linearized", representation=name)
    with pytest.raises(ValueError, match=r"agent 2 "):
        evaluate_law(spec, G, EdgeList.from_adjacency(A))
    # other agents' controllers do not need L_{y_2}
    xi = evaluate_law(spec, G, EdgeList.from_adjacency(A, receivers=[0]))
    assert np.all(np.isfinite(xi))


# ----------------------------------------------------------------------------------------------
# formation maps
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_formation_maps_round_trip_and_match_the_matrix_formulas(case):
    G, _, rng = make_case(case)
    n = len(G)
    G_star = random_poses(n, rng, max_angle=np.pi)
    G_tilde = laws.to_formation_coordinates(G, G_star)
    for i in range(n):
        np.testing.assert_allclose(G_tilde[i], G[i] @ np.linalg.inv(G_star[i]), atol=1e-12)
    np.testing.assert_allclose(laws.from_formation_coordinates(G_tilde, G_star), G, atol=1e-12)

    xi_tilde = rng.standard_normal((n, 6))
    xi = laws.twist_from_formation_twist(xi_tilde, G_star)
    for i in range(n):
        M = np.linalg.inv(G_star[i]) @ lie.twist_hat(xi_tilde[i]) @ G_star[i]
        np.testing.assert_allclose(M, lie.twist_hat(xi[i]), atol=1e-12)
    np.testing.assert_allclose(laws.formation_twist_from_twist(xi, G_star), xi_tilde, atol=1e-12)


@pytest.mark.parametrize("n", [2, 5])
def test_consensus_in_formation_coordinates_is_the_formation(n):
    rng = np.random.default_rng(10 + n)
    G_star = random_poses(n, rng, max_angle=np.pi)
    Q = np.repeat(random_poses(1, rng, max_angle=np.pi), n, axis=0)  # G~_i all equal
    G = laws.from_formation_coordinates(Q, G_star)
    for i in range(n):
        for j in range(n):
            np.testing.assert_allclose(
                np.linalg.inv(G[i]) @ G[j],
                np.linalg.inv(G_star[i]) @ G_star[j],
                atol=1e-12,
            )
    A = random_adjacency(n, rng, 0.7)
    edges = EdgeList.from_adjacency(A)
    for spec in (LawSpec("first_absolute"), LawSpec("first_relative"), LawSpec("second")):
        np.testing.assert_allclose(evaluate_law(spec, G, edges, G_star), 0.0, atol=1e-12)


def test_formation_kinematics_by_finite_differences():
    """d/dt G~ = G~ xi~ along G(t) = G exp(t xi^), G~ = G G*^-1, xi~ = G* xi G*^-1."""
    rng = np.random.default_rng(7)
    n = 4
    G = random_poses(n, rng, max_angle=np.pi)
    G_star = random_poses(n, rng, max_angle=np.pi)
    xi = rng.standard_normal((n, 6))
    xi_tilde = laws.formation_twist_from_twist(xi, G_star)
    h = 1e-6
    G_plus = G @ np.stack([expm(h * lie.twist_hat(x)) for x in xi])
    G_minus = G @ np.stack([expm(-h * lie.twist_hat(x)) for x in xi])
    derivative = (
        laws.to_formation_coordinates(G_plus, G_star)
        - laws.to_formation_coordinates(G_minus, G_star)
    ) / (2 * h)
    G_tilde = laws.to_formation_coordinates(G, G_star)
    np.testing.assert_allclose(derivative, G_tilde @ lie.twist_hat(xi_tilde), atol=1e-7)


# ----------------------------------------------------------------------------------------------
# evaluate_law against the public functions
# ----------------------------------------------------------------------------------------------


def _specs():
    specs = [LawSpec("first_absolute"), LawSpec("first_relative")]
    for rotation in laws.ROTATION_LAWS:
        for translation in laws.TRANSLATION_LAWS:
            names = REP_NAMES if rotation != "none" else ["axis_angle"]
            specs += [LawSpec("second", rotation, translation, name) for name in names]
    return specs


SPECS = _specs()


def _with_gains(spec):
    return LawSpec(
        spec.kind, spec.rotation, spec.translation, spec.representation, 0.7, 1.9
    ).validate()


@pytest.mark.parametrize("spec", SPECS, ids=[s.describe() for s in SPECS])
@pytest.mark.parametrize("n", [1, 5, 12])
def test_evaluate_law_matches_public_functions(spec, n):
    rng = np.random.default_rng(100 + n)
    spec = _with_gains(spec)
    G = random_poses(n, rng)
    A = random_adjacency(n, rng, 0.4)
    G_star = random_poses(n, rng, max_angle=0.2)
    full = EdgeList.from_adjacency(A)

    np.testing.assert_allclose(
        evaluate_law(spec, G, full), public_law_twists(spec, G, A), atol=1e-12
    )
    # formation: the law on G~ = G G*^-1, gains on xi~, mapped back
    G_tilde = laws.to_formation_coordinates(G, G_star)
    expected = laws.twist_from_formation_twist(public_law_twists(spec, G_tilde, A), G_star)
    with_formation = evaluate_law(spec, G, full, G_star)
    np.testing.assert_allclose(with_formation, expected, atol=1e-12)
    # per-agent controllers: one row each, stacked, equal the swarm evaluation
    for G_s, reference in ((None, evaluate_law(spec, G, full)), (G_star, with_formation)):
        stacked = np.zeros((n, 6))
        for i in range(n):
            row = evaluate_law(spec, G, EdgeList.from_adjacency(A, receivers=[i]), G_s)
            assert not np.any(np.delete(row, i, axis=0)), "rows of other agents must be zero"
            stacked[i] = row[i]
        np.testing.assert_allclose(stacked, reference, rtol=1e-14, atol=1e-14)


def test_evaluate_law_reads_only_the_agents_in_the_edge_list():
    rng = np.random.default_rng(5)
    n = 6
    G = random_poses(n, rng)
    A = random_adjacency(n, rng, 0.0)
    A[1, 4] = 1.0
    edges = EdgeList.from_adjacency(A, receivers=[1])
    reference = evaluate_law(LawSpec("second"), G, edges)
    G_bad = G.copy()
    G_bad[[0, 2, 3, 5]] = np.nan  # agents outside the edge list
    for spec in SPECS[::3]:
        expected = evaluate_law(spec, G, edges)
        np.testing.assert_array_equal(evaluate_law(spec, G_bad, edges), expected)
    assert np.any(reference[1])


def test_evaluate_law_with_no_edges_and_dense_adjacency():
    rng = np.random.default_rng(6)
    G = random_poses(3, rng)
    empty = EdgeList.from_adjacency(np.zeros((3, 3)), receivers=[])
    assert empty.num_edges == 0
    np.testing.assert_array_equal(evaluate_law(LawSpec(), G, empty), np.zeros((3, 6)))
    A = random_adjacency(3, rng, 1.0)
    np.testing.assert_array_equal(
        evaluate_law(LawSpec(), G, A), evaluate_law(LawSpec(), G, EdgeList.from_adjacency(A))
    )
    # public functions accept an EdgeList as well
    np.testing.assert_array_equal(
        laws.first_law_relative(G, EdgeList.from_adjacency(A)), laws.first_law_relative(G, A)
    )


# ----------------------------------------------------------------------------------------------
# noisy measured poses
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 5, 12])
def test_noisy_poses_are_accepted_by_evaluate_law(n):
    rng = np.random.default_rng(20 + n)
    G = add_skew_noise(random_poses(n, rng), rng)
    A = random_adjacency(n, rng, 0.5)
    G_star = random_poses(n, rng, max_angle=0.3)
    edges = EdgeList.from_adjacency(A)
    for spec in SPECS:
        for G_s in (None, G_star):
            xi = evaluate_law(spec, G, edges, G_s)
            assert xi.shape == (n, 6)
            assert np.all(np.isfinite(xi)), spec.describe()
    # matrix laws use the measured matrices with G^-1 := [[R^T, -R^T T], [0, 1]]
    np.testing.assert_allclose(
        evaluate_law(LawSpec("first_absolute"), G, edges),
        ref_first_absolute(G, A, inverse=noisy_inverse),
        atol=1e-11,
    )
    np.testing.assert_allclose(
        evaluate_law(LawSpec("first_relative"), G, edges),
        ref_first_relative(G, A, inverse=noisy_inverse),
        atol=1e-11,
    )
    # the second laws project to SO(3) first
    projected = G.copy()
    projected[:, :3, :3] = lie.project_to_rotation(G[:, :3, :3])
    for spec in SPECS[2:]:
        np.testing.assert_allclose(
            evaluate_law(spec, G, edges), evaluate_law(spec, projected, edges), atol=1e-12
        )
    # and the public (checked) functions refuse them
    for law in (laws.first_law_absolute, laws.first_law_relative, laws.translation_law_relative):
        with pytest.raises(ValueError, match="not a rotation matrix"):
            law(G, A)
    with pytest.raises(ValueError, match="not a rotation matrix"):
        laws.rotation_law_relative(G[:, :3, :3], A)


def test_exact_rotations_are_not_projected():
    rng = np.random.default_rng(8)
    G = random_poses(5, rng)
    A = random_adjacency(5, rng, 0.5)
    edges = EdgeList.from_adjacency(A)
    spec = LawSpec("second", "absolute", "relative")
    expected = laws.rotation_law_absolute(G[:, :3, :3], A) + laws.translation_law_relative(G, A)
    np.testing.assert_array_equal(evaluate_law(spec, G, edges), expected)


# ----------------------------------------------------------------------------------------------
# LawSpec
# ----------------------------------------------------------------------------------------------


def test_lawspec_describe():
    assert LawSpec().describe() == "law (9)"
    assert LawSpec("first_relative").describe() == "law (10)"
    assert LawSpec("second").describe() == "laws (12)+(14), axis_angle"
    assert LawSpec("second", "absolute", "absolute", "sin").describe() == "laws (11)+(13), sin"
    assert LawSpec("second", "none", "relative").describe() == "law (14)"
    assert LawSpec("second", "relative", "none", "rodrigues").describe() == "law (12), rodrigues"
    assert "feedback-linearized" in LawSpec("second", "feedback_linearized").describe()
    assert LawSpec(rotation_gain=2.0).describe() == "law (9), rotation gain 2"


def test_lawspec_loads_from_yaml():
    yaml = pytest.importorskip("pydrake.common.yaml")
    spec = yaml.yaml_load_typed(
        schema=LawSpec,
        data="kind: second\nrotation: feedback_linearized\ntranslation: absolute\n"
        "representation: modified_rodrigues\nrotation_gain: 0.5\n",
    )
    assert spec == LawSpec("second", "feedback_linearized", "absolute", "modified_rodrigues", 0.5)
    assert spec.validate() is spec
    assert yaml.yaml_load_typed(schema=LawSpec, data="{}") == LawSpec()
    bad = yaml.yaml_load_typed(schema=LawSpec, data="kind: thrid")
    with pytest.raises(ValueError, match=r"LawSpec.kind must be one of .*'thrid'"):
        bad.validate()


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"kind": "third"}, r"LawSpec.kind must be one of \['custom', 'first_absolute'"),
        ({"rotation": "both"}, "LawSpec.rotation must be one of"),
        ({"translation": "world"}, "LawSpec.translation must be one of"),
        ({"representation": "euler"}, "LawSpec.representation: unknown representation 'euler'"),
        ({"rotation_gain": 0.0}, "LawSpec.rotation_gain must be a finite positive number"),
        ({"translation_gain": -1.0}, "LawSpec.translation_gain must be a finite positive"),
        ({"translation_gain": float("nan")}, "LawSpec.translation_gain"),
    ],
)
def test_lawspec_validate_rejects(fields, match):
    with pytest.raises(ValueError, match=f"^{match}"):
        LawSpec(**fields).validate()
    # with a key path, the message names it instead of the class
    with pytest.raises(ValueError, match="^law" + match.removeprefix("LawSpec")):
        LawSpec(**fields).validate(path="law")


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"kind": "third"}, "LawSpec.kind must be one of"),
        ({"kind": "second", "rotation": "both"}, "LawSpec.rotation must be one of"),
        ({"kind": "second", "translation": "world"}, "LawSpec.translation must be one of"),
        ({"kind": "second", "representation": "euler"}, "unknown representation 'euler'"),
    ],
)
def test_evaluate_law_rejects_unknown_names(fields, match):
    rng = np.random.default_rng(0)
    G = random_poses(3, rng)
    edges = EdgeList.from_adjacency(random_adjacency(3, rng, 1.0))
    with pytest.raises(ValueError, match=match):
        evaluate_law(LawSpec(**fields), G, edges)


# ----------------------------------------------------------------------------------------------
# bad input to the public functions
# ----------------------------------------------------------------------------------------------


POSE_LAWS = [
    laws.first_law_absolute,
    laws.first_law_relative,
    laws.translation_law_absolute,
    laws.translation_law_relative,
]
ROTATION_LAWS = [
    laws.rotation_law_absolute,
    laws.rotation_law_relative,
    laws.feedback_linearized_rotation_law,
]


def _call(law, G, A, **kwargs):
    if law in ROTATION_LAWS:
        return law(np.asarray(G)[..., :3, :3], A, **kwargs)
    return law(G, A, **kwargs)


@pytest.mark.parametrize("law", POSE_LAWS + ROTATION_LAWS, ids=lambda f: f.__name__)
def test_public_laws_reject_bad_poses_and_graphs(law):
    rng = np.random.default_rng(1)
    G = random_poses(3, rng)
    A = random_adjacency(3, rng, 0.5)

    scaled = G.copy()
    scaled[1, :3, :3] *= 1.1
    with pytest.raises(ValueError, match=r"\[(np\.int64\()?1\)?\] is not a rotation matrix"):
        _call(law, scaled, A)
    reflected = G.copy()
    reflected[2, :3, :3] = np.diag([1.0, 1.0, -1.0])
    with pytest.raises(ValueError, match="reflection"):
        _call(law, reflected, A)
    with_nan = G.copy()
    with_nan[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        _call(law, with_nan, A)
    with pytest.raises(ValueError, match=r"shape \(n, [34], [34]\)"):
        _call(law, G[0], A)
    with pytest.raises(ValueError, match=r"must have shape \(\.\.\., [34], [34]\)"):
        law(G[:, :2, :2], A)

    negative = A.copy()
    negative[0, 1] = -0.5
    with pytest.raises(ValueError, match="non-negative"):
        _call(law, G, negative)
    no_loops = A.copy()
    no_loops[2, 2] = 0.0
    with pytest.raises(ValueError, match="self-loops"):
        _call(law, G, no_loops)
    with pytest.raises(ValueError, match="square"):
        _call(law, G, A[:2])
    with pytest.raises(ValueError, match="holds 3 agents"):
        _call(law, G, random_adjacency(4, rng, 0.5))
    with pytest.raises(ValueError, match="EdgeList of 4 agents"):
        _call(law, G, EdgeList.from_adjacency(random_adjacency(4, rng, 0.5)))
    A_nan = A.copy()
    A_nan[1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        _call(law, G, A_nan)


@pytest.mark.parametrize("law", ROTATION_LAWS, ids=lambda f: f.__name__)
def test_rotation_laws_reject_unknown_representations(law):
    R = np.repeat(np.eye(3)[None], 2, axis=0)
    with pytest.raises(ValueError, match=r"unknown representation 'euler'; expected one of"):
        law(R, np.eye(2), "euler")


def test_bad_pose_in_second_bottom_row():
    G = np.repeat(np.eye(4)[None], 2, axis=0)
    G[1, 3, 0] = 0.5
    with pytest.raises(ValueError, match=r"bottom row \[0, 0, 0, 1\]"):
        laws.first_law_absolute(G, np.eye(2))


def test_formation_maps_reject_bad_input():
    rng = np.random.default_rng(2)
    G = random_poses(3, rng)
    with pytest.raises(ValueError, match="same shape"):
        laws.to_formation_coordinates(G, G[:2])
    with pytest.raises(ValueError, match="same shape"):
        laws.from_formation_coordinates(G, G[:2])
    bad = G.copy()
    bad[0, :3, :3] *= 2.0
    with pytest.raises(ValueError, match=r"G_star.* is not a rotation matrix"):
        laws.to_formation_coordinates(G, bad)
    with pytest.raises(ValueError, match=r"xi_tilde must have shape \(\.\.\., 6\)"):
        laws.twist_from_formation_twist(np.zeros((3, 5)), G)
    with pytest.raises(ValueError, match="same leading"):
        laws.formation_twist_from_twist(np.zeros((2, 6)), G)
    with pytest.raises(ValueError, match="finite"):
        laws.formation_twist_from_twist(np.full((3, 6), np.inf), G)


@pytest.mark.parametrize("spec", SPECS, ids=[s.describe() for s in SPECS])
def test_evaluate_law_packed_is_evaluate_law_on_the_pose_bus(spec):
    """The leaf systems' fast path reads the packed bus in place: the same twists."""
    rng = np.random.default_rng(7)
    n = 6
    spec = _with_gains(spec)
    G = random_poses(n, rng)
    G_star = random_poses(n, rng, max_angle=0.2)
    A = random_adjacency(n, rng, 0.4)
    bus = pack_poses(G)
    for edges in (EdgeList.from_adjacency(A), EdgeList.from_adjacency(A, receivers=[1, 4])):
        for G_s in (None, G_star):
            expected = evaluate_law(spec, G, edges, G_s)
            np.testing.assert_allclose(
                laws.evaluate_law_packed(spec, bus, edges, G_s), expected, rtol=0, atol=1e-15
            )
            np.testing.assert_allclose(
                laws.evaluate_law_packed(spec, bus.reshape(n, 12), edges, G_s),
                expected,
                rtol=0,
                atol=1e-15,
            )


def test_skew_part_is_twice_vee_bit_for_bit():
    rng = np.random.default_rng(8)
    M = rng.standard_normal((20, 3, 3))
    np.testing.assert_array_equal(laws._vee_skew2(M), 2.0 * lie.vee(M))
    # also on the strided (n, 3, 3) views of a pose bus
    rows = rng.standard_normal((20, 12))
    R = rows[:, :9].reshape(20, 3, 3)
    np.testing.assert_array_equal(laws._vee_skew2(R), 2.0 * lie.vee(R))
