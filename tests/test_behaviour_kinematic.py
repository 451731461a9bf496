"""Behaviour of the kinematic closed loops: the paper's propositions, run as Drake diagrams.

Each test builds a scenario whose assumptions match a proposition and checks its claims on the
simulated trajectory: consensus (max geodesic / translation disagreement -> 0), strong forward
invariance of the ball (the max angle max_i d(I, R_i) never increases), divergence of the
counterexample (13), the formation G_i^-1 G_j -> G_i*^-1 G_j*, and the exponential rate of
Proposition 20. Tolerances allow the integrator's accuracy (1e-8 here).
"""

import pathlib
import warnings

import numpy as np
import pytest
import scipy.linalg

from drake_consensus import graphs
from drake_consensus.laws import LawSpec
from drake_consensus.representations import get_representation
from drake_consensus.scenario import (
    Graph,
    Initial,
    Integrator,
    Scenario,
    ScenarioWarning,
    load_scenario,
    realize,
)
from drake_consensus.simulation import simulate

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
N = 5
INVARIANCE_SLACK = 1e-6
"""Allowed increase of the max angle [rad]: integration error, not a violation."""


def _scenario(*, law, graph, max_angle, horizon, seed=0, rotations="ball", log_period=0.1):
    return Scenario(
        name="behaviour",
        num_agents=N,
        seed=seed,
        horizon=horizon,
        log_period=log_period,
        initial=Initial(rotations=rotations, max_angle=max_angle),
        law=law,
        graph=graph,
        integrator=Integrator(accuracy=1e-8),
    ).validate()


def _run(scenario):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScenarioWarning)  # the propositions' regions must hold
        return simulate(scenario)


def _alternating(first, second, period, horizon):
    count = int(np.ceil(horizon / period)) + 1
    return Graph(
        kind="schedule",
        adjacencies=[first if k % 2 == 0 else second for k in range(count)],
        switching_period=period,
    )


def _assert_ball_invariant(result):
    q = result.max_angle()
    increase = np.max(np.diff(q))
    assert increase <= INVARIANCE_SLACK, (
        f"max_i d(I, R_i) increased by {increase:.3g} rad at t = "
        f"{result.times[1 + np.argmax(np.diff(q))]:.3g} s: the ball is not forward invariant"
    )


# -- the first laws (9), (10): fixed graphs ----------------------------------------------------


@pytest.mark.slow
def test_first_law_9_strongly_connected_ball_pi_2():
    """Proposition 8: (9), fixed strongly connected graph, R_i in B_{pi/2}(I)."""
    A = graphs.cycle_graph(N, undirected=True)
    assert graphs.is_strongly_connected(A)
    s = _scenario(
        law=LawSpec(kind="first_absolute"),
        graph=Graph(kind="fixed", adjacency=A),
        max_angle=np.pi / 2,
        horizon=15.0,
    )
    r = _run(s)
    assert r.max_angle()[0] > 1.0  # a non-trivial start
    _assert_ball_invariant(r)
    assert r.max_angle().max() < np.pi / 2
    assert r.max_geodesic_disagreement()[-1] < 1e-6
    assert r.translation_disagreement()[-1] < 1e-6 * r.translation_disagreement()[0]


@pytest.mark.slow
def test_first_law_10_quasi_strongly_connected_q_below_pi_4():
    """Proposition 9: (10), fixed QSC (not strongly connected), q < pi/4."""
    A = graphs.path_graph(N)
    assert graphs.is_quasi_strongly_connected(A) and not graphs.is_strongly_connected(A)
    s = _scenario(
        law=LawSpec(kind="first_relative"),
        graph=Graph(kind="fixed", adjacency=A),
        max_angle=0.75,
        horizon=25.0,
    )
    r = _run(s)
    _assert_ball_invariant(r)
    assert r.max_geodesic_disagreement()[-1] < 1e-4 * r.max_geodesic_disagreement()[0]
    assert r.translation_disagreement()[-1] < 1e-4 * r.translation_disagreement()[0]
    # the centre (last agent of the path) never moves: everybody converges to it
    np.testing.assert_allclose(
        r.poses[-1, :, :3, :3], r.poses[0, -1, :3, :3][None].repeat(N, 0), atol=1e-4
    )


# -- the second laws (11), (12), (14): switching graphs ----------------------------------------


def _strong_union_pair():
    """Two graphs, neither strongly connected, whose union (undirected path) is."""
    forward = graphs.path_graph(N, weight=3.0)  # i listens to i + 1
    backward = forward.T.copy()  # i + 1 listens to i
    return forward, backward


def _quasi_strong_union_pair():
    """Two graphs, neither QSC, whose union is (everybody connected to agent 0)."""
    first, second = np.eye(N), np.eye(N)
    first[1, 0] = first[2, 0] = 3.0  # 1, 2 listen to 0
    second[3, 1] = second[4, 2] = 3.0  # 3 listens to 1, 4 to 2
    return first, second


@pytest.mark.slow
@pytest.mark.parametrize(
    "representation, q",
    [
        ("axis_angle", 2.5),
        ("rodrigues", 2.5),
        ("modified_rodrigues", 2.5),
        ("quaternion_vector", 2.5),
        ("sin", 1.4),
    ],
)
def test_law_11_uniformly_strongly_connected_switching(representation, q):
    """Proposition 11: (11) with q < r and a uniformly strongly connected switching graph."""
    assert q < get_representation(representation).injectivity_radius
    first, second = _strong_union_pair()
    horizon, period = 30.0, 0.5
    graph = _alternating(first, second, period, horizon)
    s = _scenario(
        law=LawSpec(
            kind="second", rotation="absolute", translation="none", representation=representation
        ),
        graph=graph,
        max_angle=q,
        horizon=horizon,
        seed=3,
    )
    schedule = realize(s, warn=False).schedule
    assert not graphs.is_strongly_connected(first) and not graphs.is_strongly_connected(second)
    assert schedule.is_uniformly_connected(2 * period, "strong", until=horizon - 2 * period)
    r = _run(s)
    _assert_ball_invariant(r)
    d = r.max_geodesic_disagreement()
    half = len(d) // 2
    assert d[0] > 1.0 and d[-1] < 1e-2 * d[0], f"final disagreement {d[-1]:.3g} rad"
    assert d[-1] < 0.2 * d[half], "still converging: the second half must shrink it 5-fold"


@pytest.mark.slow
@pytest.mark.parametrize(
    "representation, q", [("axis_angle", 1.4), ("rodrigues", 1.4), ("sin", 0.7)]
)
def test_law_12_uniformly_quasi_strongly_connected_switching(representation, q):
    """Proposition 14: (12), q < r/2, a uniformly quasi-strongly connected switching graph."""
    assert q < get_representation(representation).injectivity_radius / 2
    first, second = _quasi_strong_union_pair()
    horizon, period = 25.0, 0.5
    s = _scenario(
        law=LawSpec(
            kind="second",
            rotation="relative",
            translation="relative",
            representation=representation,
        ),
        graph=_alternating(first, second, period, horizon),
        max_angle=q,
        horizon=horizon,
        seed=4,
    )
    schedule = realize(s, warn=False).schedule
    assert not graphs.is_quasi_strongly_connected(first)
    assert not graphs.is_quasi_strongly_connected(second)
    assert schedule.is_uniformly_connected(2 * period, "quasi_strong", until=horizon - 2 * period)
    r = _run(s)
    _assert_ball_invariant(r)
    d = r.max_geodesic_disagreement()
    assert d[-1] < 1e-3 * d[0], f"final disagreement {d[-1]:.3g} rad from {d[0]:.3g}"
    t = r.translation_disagreement()
    assert t[-1] < 1e-3 * t[0]


@pytest.mark.slow
def test_law_14_translations_any_rotations_uniformly_qsc():
    """Proposition (translations): (14) reaches consensus under uniformly QSC switching, for any
    (here Haar-random, uncontrolled) rotations, since dT/dt = -(L kron I) T."""
    first, second = _quasi_strong_union_pair()
    horizon = 25.0
    s = _scenario(
        law=LawSpec(kind="second", rotation="none", translation="relative"),
        graph=_alternating(first, second, 0.5, horizon),
        max_angle=np.pi,
        rotations="haar",
        horizon=horizon,
        seed=5,
    )
    r = _run(s)
    np.testing.assert_allclose(
        r.poses[:, :, :3, :3], r.poses[:1, :, :3, :3].repeat(len(r.times), 0), atol=1e-12
    )
    t = r.translation_disagreement()
    assert t[-1] < 1e-4 * t[0]
    # agent 0 listens to nobody else: it stays put and the others gather at it
    np.testing.assert_allclose(
        r.poses[-1, :, :3, 3], r.poses[0, 0, :3, 3][None].repeat(N, 0), atol=1e-4
    )


# -- the counterexample (13) and the formation --------------------------------------------------


@pytest.mark.slow
def test_counterexample_law_13_diverges_and_law_14_converges():
    """Section 'Translations': R_i = diag(-1, -1, 1), planar T_i: (13) is dT/dt = +(L kron I) T."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)  # (13) warns by design
        absolute = simulate(load_scenario(DIAGRAMS / "counterexample_translation_absolute.yaml"))
        relative = simulate(load_scenario(DIAGRAMS / "counterexample_translation_relative.yaml"))
    R = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(
        absolute.poses[:, :, :3, :3], np.broadcast_to(R, absolute.poses[:, :, :3, :3].shape)
    )
    assert np.all(absolute.poses[:, :, 2, 3] == 0.0)  # stays in the xy-plane
    d = absolute.translation_disagreement()
    assert d[-1] > 100 * d[0], "law (13) should diverge on the counterexample"
    # independent solution: T(t) = expm(+L t) T(0) for (13), expm(-L t) T(0) for (14)
    L = graphs.laplacian(absolute.adjacency)
    for result, sign in ((absolute, 1.0), (relative, -1.0)):
        T0 = result.poses[0, :, :3, 3]
        for k in np.linspace(0, len(result.times) - 1, 5).astype(int):
            exact = scipy.linalg.expm(sign * L * result.times[k]) @ T0
            scale = max(1.0, np.abs(exact).max())
            np.testing.assert_allclose(result.poses[k, :, :3, 3], exact, atol=1e-5 * scale)
    e = relative.translation_disagreement()
    assert e[-1] < 1e-4 * e[0], "law (14) should converge from the same data"


@pytest.mark.slow
@pytest.mark.parametrize("law", ["fig1_first_absolute", "fig1_first_relative"])
def test_fig1_formation_is_reached(law):
    """Consensus of G~_i = G_i G_i*^-1 is the formation G_i^-1 G_j -> G_i*^-1 G_j*."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)  # the paper's draw leaves the balls
        r = simulate(load_scenario(DIAGRAMS / f"{law}.yaml"))
    assert r.consensus_error()[-1].max() < 1e-8
    assert r.formation_error()[-1] < 1e-8
    assert r.pose_error()[-1, 1:].min() > 0.1  # the poses themselves keep the formation's offsets
    assert np.abs(r.velocities[-1]).max() < 1e-8  # the agents come to rest


# -- Proposition 20 ----------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("representation, q", [("axis_angle", 1.4), ("sin", 0.7)])
def test_exponential_rate_complete_graph_law_12(representation, q):
    """Proposition 20: every pair has an edge, (12), g(theta) >= k theta on [0, 2q].

    V(x) = max_{k,l} |x_kl|^2 obeys D+V <= -alpha k V, so V(t) <= V(0) exp(-alpha k t). Near
    consensus (12) linearizes to dx/dt = -g'(0) L x, so V decays at 2 g'(0) lambda_2 with
    lambda_2 = n a the algebraic connectivity of the complete graph: much faster than the bound.
    """
    weight = 1.0
    A = graphs.complete_graph(N, weight=weight)
    rep = get_representation(representation)
    alpha = weight
    k = float(rep.g(2 * q) / (2 * q))  # g(theta)/theta is decreasing on [0, r): its minimum
    s = _scenario(
        law=LawSpec(
            kind="second", rotation="relative", translation="none", representation=representation
        ),
        graph=Graph(kind="fixed", adjacency=A),
        max_angle=q,
        horizon=4.0,
        log_period=0.02,
        seed=6,
    )
    r = _run(s)
    V = r.max_geodesic_disagreement() ** 2  # |x_kl| = d(R_k, R_l)
    bound = V[0] * np.exp(-alpha * k * r.times)
    assert np.all(V <= bound * (1 + 1e-6) + 1e-14), "V exceeds the proof's exponential bound"
    measured = -np.log(V[-1] / V[0]) / r.times[-1]
    assert measured >= alpha * k
    lambda_2 = np.sort(np.linalg.eigvals(graphs.laplacian(A)).real)[1]
    assert lambda_2 == pytest.approx(N * weight)
    window = (V < 1e-4) & (V > 1e-12)
    assert window.sum() > 10
    late_rate = -np.polyfit(r.times[window], np.log(V[window]), 1)[0]
    g_prime_0 = float(rep.g_prime(0.0))
    assert late_rate == pytest.approx(2 * g_prime_0 * lambda_2, rel=0.05)
