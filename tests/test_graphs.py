"""Tests of drake_consensus.graphs: adjacency checks, Laplacian, connectivity, random graphs,
families and switching schedules (the paper's Section 2.5 and Sec. 5.1).

Independent references: networkx (reachability, strong components, condensation, Laplacian)
and brute-force sampling in time for the switching schedules.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import scipy.sparse

from drake_consensus import graphs
from drake_consensus.graphs import AgentSwitchingSignal, SwitchingSchedule


def _matrix(n, edges):
    """Adjacency with self-loops and a_ij = 1 for each (i, j) in edges (i listens to j)."""
    A = np.eye(n)
    for i, j in edges:
        A[i, j] = 1.0
    return A


# name: (A, strongly connected, centres)
HAND_MADE = {
    "single_node": (_matrix(1, []), True, [0]),
    "cycle3": (_matrix(3, [(0, 1), (1, 2), (2, 0)]), True, [0, 1, 2]),
    "two_cycle": (_matrix(2, [(0, 1), (1, 0)]), True, [0, 1]),
    "star_centre_0": (_matrix(4, [(1, 0), (2, 0), (3, 0)]), False, [0]),
    "path_to_3": (_matrix(4, [(0, 1), (1, 2), (2, 3)]), False, [3]),
    "tree_root_0": (_matrix(5, [(1, 0), (2, 0), (3, 1), (4, 1)]), False, [0]),
    "tree_rooted_in_a_cycle": (_matrix(4, [(0, 1), (1, 0), (2, 1), (3, 2)]), False, [0, 1]),
    "two_components": (_matrix(4, [(0, 1), (1, 0), (2, 3), (3, 2)]), False, []),
    "two_sinks": (_matrix(3, [(0, 1), (0, 2)]), False, []),
    "isolated_node": (_matrix(3, [(0, 1), (1, 0)]), False, []),
    # 0 listens to 1 only: information flows 1 -> 0, so the centre is 1, not 0.
    "one_edge": (_matrix(2, [(0, 1)]), False, [1]),
}


def _nx_graph(A):
    """DiGraph with an edge i -> j of weight a_ij iff a_ij > 0 (i listens to j)."""
    return nx.from_numpy_array(np.asarray(A), create_using=nx.DiGraph)


def _nx_centres(A):
    G = _nx_graph(A)
    n = len(A)
    return sorted(c for c in range(n) if len(nx.ancestors(G, c)) == n - 1)


def _nx_num_sinks(A):
    C = nx.condensation(_nx_graph(A))
    return sum(1 for node in C if C.out_degree(node) == 0)


def _random_sparse_graph(rng, n, p):
    """Bernoulli(p) graph with self-loops and weights in (0.5, 2): connectivity varies."""
    A = (rng.random((n, n)) < p) * rng.uniform(0.5, 2.0, (n, n))
    return graphs.with_self_loops(A)


# ----------------------------------------------------------------------------------------------
# check_adjacency and with_self_loops
# ----------------------------------------------------------------------------------------------


def test_check_adjacency_returns_float_copy_of_valid_input():
    A = graphs.check_adjacency([[1, 2], [0, 3]], num_agents=2)
    assert A.dtype == np.float64
    np.testing.assert_array_equal(A, [[1.0, 2.0], [0.0, 3.0]])


@pytest.mark.parametrize(
    ("A", "kwargs", "match"),
    [
        ([[1.0, -1.0], [0.0, 1.0]], {}, r"non-negative.*A\[0, 1\] = -1\.0"),
        ([[1.0, np.nan], [0.0, 1.0]], {}, r"finite.*\(0, 1\)"),
        ([[1.0, np.inf], [0.0, 1.0]], {}, r"finite.*\(0, 1\)"),
        (np.ones((2, 3)), {}, r"square.*\(2, 3\)"),
        (np.ones(3), {}, r"square.*\(3,\)"),
        (np.zeros((0, 0)), {}, r"square"),
        ([[1.0, 1.0], [1.0, 0.0]], {}, r"self-loops.*A\[1, 1\] = 0\.0.*with_self_loops"),
        (np.eye(3), {"num_agents": 4}, r"\(4, 4\) for 4 agents.*\(3, 3\)"),
        (np.eye(3), {"num_agents": 0}, r"num_agents must be an integer >= 1, got 0"),
        (np.eye(3), {"num_agents": 3.0}, r"num_agents must be an integer >= 1, got 3.0"),
        ([["a", "b"], ["c", "d"]], {}, r"numeric"),
    ],
)
def test_check_adjacency_rejects_bad_input(A, kwargs, match):
    with pytest.raises(ValueError, match=match):
        graphs.check_adjacency(A, **kwargs)


def test_check_adjacency_uses_given_name():
    with pytest.raises(ValueError, match=r"weights\[0, 0\]"):
        graphs.check_adjacency(np.zeros((2, 2)), name="weights")


def test_with_self_loops_sets_only_zero_diagonal_entries():
    A = np.array([[0.0, 1.0, 0.0], [0.0, 3.0, 1.0], [2.0, 0.0, 0.0]])
    B = graphs.with_self_loops(A, weight=0.5)
    np.testing.assert_array_equal(np.diagonal(B), [0.5, 3.0, 0.5])
    np.testing.assert_array_equal(B - np.diag(np.diagonal(B)), A - np.diag(np.diagonal(A)))
    assert A[0, 0] == 0.0  # input untouched
    graphs.check_adjacency(B)
    with pytest.raises(ValueError, match="weight must be a finite positive number"):
        graphs.with_self_loops(A, weight=0.0)


# ----------------------------------------------------------------------------------------------
# Connectivity
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(HAND_MADE))
def test_hand_made_graphs(name):
    A, strong, expected_centres = HAND_MADE[name]
    assert graphs.is_strongly_connected(A) is strong
    assert graphs.is_quasi_strongly_connected(A) is bool(expected_centres)
    c = graphs.centres(A)
    assert c.dtype.kind == "i"
    np.testing.assert_array_equal(c, expected_centres)
    assert _nx_centres(A) == expected_centres  # the table itself agrees with networkx
    assert nx.is_strongly_connected(_nx_graph(A)) is strong


@pytest.mark.parametrize("name", sorted(HAND_MADE))
def test_self_loops_and_weights_do_not_change_connectivity(name):
    A, strong, expected_centres = HAND_MADE[name]
    B = 3.5 * (A - np.diag(np.diagonal(A)))  # no self-loops, other weights
    assert graphs.is_strongly_connected(B) is strong
    np.testing.assert_array_equal(graphs.centres(B), expected_centres)
    np.testing.assert_array_equal(graphs.centres(scipy.sparse.csr_matrix(A)), expected_centres)


@pytest.mark.parametrize("seed", range(40))
def test_connectivity_agrees_with_networkx(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    A = _random_sparse_graph(rng, n, p=rng.uniform(0.05, 0.5))
    assert graphs.is_strongly_connected(A) == nx.is_strongly_connected(_nx_graph(A))
    np.testing.assert_array_equal(graphs.centres(A), _nx_centres(A))
    assert graphs.is_quasi_strongly_connected(A) == bool(_nx_centres(A))


def test_connectivity_test_set_covers_all_cases():
    """The random graphs of the networkx comparison hit every outcome (the test can fail)."""
    outcomes = set()
    for seed in range(40):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(1, 9))
        A = _random_sparse_graph(rng, n, p=rng.uniform(0.05, 0.5))
        outcomes.add((graphs.is_strongly_connected(A), graphs.is_quasi_strongly_connected(A)))
    assert outcomes == {(True, True), (False, True), (False, False)}


@pytest.mark.parametrize(
    ("A", "match"),
    [
        (-np.eye(2), r"non-negative"),
        (np.ones((2, 3)), r"square"),
        (np.array([[1.0, np.nan], [0.0, 1.0]]), r"finite"),
    ],
)
@pytest.mark.parametrize(
    "predicate",
    [graphs.centres, graphs.is_strongly_connected, graphs.is_quasi_strongly_connected],
)
def test_connectivity_rejects_bad_input(predicate, A, match):
    with pytest.raises(ValueError, match=match):
        predicate(A)


# ----------------------------------------------------------------------------------------------
# Laplacian
# ----------------------------------------------------------------------------------------------


def _laplacian_test_graphs():
    cases = [(name, A) for name, (A, _, _) in sorted(HAND_MADE.items())]
    for seed in range(15):
        rng = np.random.default_rng(100 + seed)
        cases.append((f"random{seed}", _random_sparse_graph(rng, int(rng.integers(2, 8)), 0.3)))
    return cases


@pytest.mark.parametrize(("name", "A"), _laplacian_test_graphs())
def test_laplacian_identities(name, A):
    L = graphs.laplacian(A)
    n = len(A)
    np.testing.assert_allclose(L.sum(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(L @ np.ones(n), 0.0, atol=1e-12)
    off_diagonal = L - np.diag(np.diagonal(L))
    assert np.all(off_diagonal <= 0)
    # networkx's DiGraph Laplacian (out-degree) of the graph with edges i -> j, weight a_ij.
    L_nx = nx.laplacian_matrix(_nx_graph(A), nodelist=range(n)).toarray()
    np.testing.assert_allclose(L, L_nx, atol=1e-12)
    eigenvalues = np.linalg.eigvals(L)
    assert np.all(eigenvalues.real >= -1e-9)
    # Multiplicity of 0 = number of sink components; simple iff quasi-strongly connected.
    zero_multiplicity = n - np.linalg.matrix_rank(L, tol=1e-9)
    assert zero_multiplicity == _nx_num_sinks(A)
    assert (zero_multiplicity == 1) == graphs.is_quasi_strongly_connected(A)
    assert (np.sum(np.abs(eigenvalues) < 1e-7) == 1) == graphs.is_quasi_strongly_connected(A)


def test_laplacian_of_weighted_example():
    A = np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.5], [1.0, 0.0, 4.0]])
    expected = np.array([[2.0, -2.0, 0.0], [0.0, 0.5, -0.5], [-1.0, 0.0, 1.0]])
    np.testing.assert_array_equal(graphs.laplacian(A), expected)
    x = np.array([1.0, -2.0, 5.0])
    # (L x)_i = sum_j a_ij (x_i - x_j)
    np.testing.assert_allclose(graphs.laplacian(A) @ x, (A * (x[:, None] - x[None, :])).sum(1))


# ----------------------------------------------------------------------------------------------
# Random quasi-strongly connected graphs
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 5, 10, 40])
@pytest.mark.parametrize("density", [0.0, 0.1, 0.5, 1.0])
def test_random_graph_is_quasi_strongly_connected(n, density):
    for seed in range(10):
        A = graphs.random_quasi_strongly_connected(n, np.random.default_rng(seed), density)
        graphs.check_adjacency(A, n)
        assert graphs.is_quasi_strongly_connected(A)
        off = A[~np.eye(n, dtype=bool)]
        assert set(np.unique(off)) <= {0.0, 1.0, 2.0}
        assert set(np.unique(np.diagonal(A))) <= {1.0, 2.0}


@pytest.mark.parametrize("n", [2, 5, 30])
@pytest.mark.parametrize("seed", range(5))
def test_random_graph_with_density_zero_is_a_spanning_tree(n, seed):
    A = graphs.random_quasi_strongly_connected(n, np.random.default_rng(seed), density=0.0)
    off = A - np.diag(np.diagonal(A))
    np.testing.assert_array_equal(np.diagonal(A), 1.0)
    assert set(np.unique(off)) == {0.0, 1.0}
    out_degrees = (off > 0).sum(axis=1)
    assert (off > 0).sum() == n - 1
    assert np.sort(out_degrees).tolist() == [0] + [1] * (n - 1)  # each child one parent
    root = int(np.flatnonzero(out_degrees == 0)[0])
    np.testing.assert_array_equal(graphs.centres(A), [root])
    tree = nx.from_numpy_array(off, create_using=nx.DiGraph)
    assert nx.is_arborescence(tree.reverse())  # edges parent -> child from the root


def test_random_graph_root_is_uniform():
    roots = [
        int(
            graphs.centres(
                graphs.random_quasi_strongly_connected(4, np.random.default_rng(s), 0.0)
            )[0]
        )
        for s in range(400)
    ]
    counts = np.bincount(roots, minlength=4)
    assert np.all(np.abs(counts - 100) < 40), counts


def test_random_graph_density_and_mean_degree():
    rng = np.random.default_rng(7)
    n = 300
    A = graphs.random_quasi_strongly_connected(n, rng)  # default: the paper's uniform {0, 1}
    tree_edges = n - 1
    fraction = ((A[~np.eye(n, dtype=bool)] > 0).sum() - tree_edges) / (n * (n - 1))
    assert abs(fraction - 0.5) < 0.01
    B = graphs.random_quasi_strongly_connected(n, rng, density=None, mean_degree=4)
    mean_off_diagonal_degree = ((B > 0).sum() - n) / n
    assert abs(mean_off_diagonal_degree - (4 * (n - 1) / n + (n - 1) / n)) < 0.3
    assert graphs.is_quasi_strongly_connected(B)
    C = graphs.random_quasi_strongly_connected(n, np.random.default_rng(7), mean_degree=4)
    assert graphs.is_quasi_strongly_connected(C)


def test_random_graph_is_reproducible_and_large_sizes_work():
    A1 = graphs.random_quasi_strongly_connected(50, np.random.default_rng(3), 0.2)
    A2 = graphs.random_quasi_strongly_connected(50, np.random.default_rng(3), 0.2)
    np.testing.assert_array_equal(A1, A2)
    np.testing.assert_array_equal(A1, graphs.random_quasi_strongly_connected(50, 3, 0.2))
    A = graphs.random_quasi_strongly_connected(1000, np.random.default_rng(0), mean_degree=4)
    assert A.shape == (1000, 1000)
    assert graphs.is_quasi_strongly_connected(A)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"density": 0.5, "mean_degree": 4}, "exactly one of density and mean_degree"),
        ({"density": 1.5}, r"density must be a probability in \[0, 1\], got 1.5"),
        ({"density": -0.1}, r"density must be a probability"),
        ({"mean_degree": 20}, r"mean_degree must be in \[0, n\] = \[0, 10\]"),
        ({"density": "x"}, r"density must be a number"),
    ],
)
def test_random_graph_rejects_bad_density(kwargs, match):
    with pytest.raises(ValueError, match=match):
        graphs.random_quasi_strongly_connected(10, np.random.default_rng(0), **kwargs)


@pytest.mark.parametrize(
    ("n", "rng", "match"),
    [
        (0, 0, "n must be an integer >= 1, got 0"),
        (2.5, 0, "n must be an integer >= 1, got 2.5"),
        (True, 0, "n must be an integer >= 1, got True"),
        (3, "seed", "rng must be a numpy.random.Generator or an int seed >= 0, got 'seed'"),
        (3, -1, "rng must be a numpy.random.Generator or an int seed >= 0, got -1"),
        (3, 1.0, "rng must be a numpy.random.Generator or an int seed >= 0, got 1.0"),
    ],
)
def test_random_graph_rejects_bad_arguments(n, rng, match):
    with pytest.raises(ValueError, match=match):
        graphs.random_quasi_strongly_connected(n, rng)


# ----------------------------------------------------------------------------------------------
# Families
# ----------------------------------------------------------------------------------------------

# name: (strong, centres(n)) for the directed version
FAMILY_EXPECTATIONS = {
    "complete": (lambda n: True, lambda n: list(range(n))),
    "cycle": (lambda n: True, lambda n: list(range(n))),
    "path": (lambda n: n == 1, lambda n: [n - 1]),
    "star": (lambda n: n == 1, lambda n: [0]),
}


@pytest.mark.parametrize("n", [1, 2, 3, 6])
@pytest.mark.parametrize("family", sorted(graphs.GRAPH_FAMILIES))
def test_graph_families(family, n):
    assert set(graphs.GRAPH_FAMILIES) == set(FAMILY_EXPECTATIONS)
    make = graphs.GRAPH_FAMILIES[family]
    strong, expected_centres = FAMILY_EXPECTATIONS[family]
    A = make(n)
    graphs.check_adjacency(A, n)
    np.testing.assert_array_equal(np.diagonal(A), 1.0)
    assert set(np.unique(A)) <= {0.0, 1.0}
    assert graphs.is_strongly_connected(A) is strong(n)
    np.testing.assert_array_equal(graphs.centres(A), expected_centres(n))
    np.testing.assert_array_equal(make(n, weight=2.5), 2.5 * A)
    U = make(n, undirected=True)
    np.testing.assert_array_equal(U, U.T)
    assert graphs.is_strongly_connected(U)
    assert np.all(U >= A)  # the undirected version adds edges


def test_family_edges_follow_the_listening_convention():
    assert graphs.cycle_graph(4)[1, 2] == 1.0 and graphs.cycle_graph(4)[2, 1] == 0.0
    assert graphs.cycle_graph(4)[3, 0] == 1.0
    assert graphs.path_graph(4)[0, 1] == 1.0 and graphs.path_graph(4)[3, 2] == 0.0
    S = graphs.star_graph(5, centre=3)
    np.testing.assert_array_equal(S[:, 3], 1.0)
    np.testing.assert_array_equal(graphs.centres(S), [3])
    assert (S > 0).sum() == 5 + 4


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: graphs.star_graph(4, centre=4), r"centre must be an integer in \[0, 4\), got 4"),
        (lambda: graphs.star_graph(4, centre=1.0), r"centre must be an integer in \[0, 4\)"),
        (lambda: graphs.cycle_graph(0), "n must be an integer >= 1, got 0"),
        (lambda: graphs.path_graph(3, weight=-1.0), "weight must be a finite positive"),
        (lambda: graphs.complete_graph(3.0), "n must be an integer >= 1, got 3.0"),
    ],
)
def test_families_reject_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ----------------------------------------------------------------------------------------------
# Union graph
# ----------------------------------------------------------------------------------------------


def test_union_graph_is_edge_union_with_max_weight():
    forward = graphs.path_graph(4)
    backward = 2.0 * graphs.path_graph(4).T
    U = graphs.union_graph([forward, backward])
    np.testing.assert_array_equal(U, np.maximum(forward, backward))
    np.testing.assert_array_equal(U > 0, (forward > 0) | (backward > 0))
    assert not graphs.is_strongly_connected(forward)
    assert graphs.is_strongly_connected(U)
    np.testing.assert_array_equal(graphs.union_graph([forward]), forward)
    np.testing.assert_array_equal(graphs.union_graph(np.stack([forward, backward])), U)


@pytest.mark.parametrize(
    ("adjacencies", "match"),
    [
        ([np.eye(2), np.eye(3)], "adjacencies must be"),  # mismatched sizes
        ([], "non-empty"),
        ([np.eye(2), -np.eye(2)], r"adjacencies\[1\] must have non-negative"),
        ([np.ones((2, 3))], r"adjacencies\[0\] must be a square"),
    ],
)
def test_union_graph_rejects_bad_input(adjacencies, match):
    with pytest.raises(ValueError, match=match):
        graphs.union_graph(adjacencies)


# ----------------------------------------------------------------------------------------------
# AgentSwitchingSignal
# ----------------------------------------------------------------------------------------------


def _signal():
    return AgentSwitchingSignal(
        agent=1,
        initial_row=[0.0, 1.0, 1.0],
        times=[0.5, 1.5, 2.0],
        rows=[[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]],
    )


def test_agent_signal_is_right_continuous():
    s = _signal()
    table = np.vstack([s.initial_row, s.rows])
    for k, t in enumerate(s.times):
        np.testing.assert_array_equal(s.row_at(t), table[k + 1])  # new row at the switch
        np.testing.assert_array_equal(s.row_at(np.nextafter(t, -np.inf)), table[k])
    np.testing.assert_array_equal(s.row_at(-np.inf), s.initial_row)
    np.testing.assert_array_equal(s.row_at(1e9), s.rows[-1])
    t = np.linspace(-1.0, 3.0, 41).reshape(41, 1)
    batch = s.row_at(t)
    assert batch.shape == (41, 1, 3)
    for k in range(41):
        np.testing.assert_array_equal(batch[k, 0], s.row_at(float(t[k, 0])))
    assert s.num_agents == 3


def test_agent_signal_is_immutable():
    s = _signal()
    with pytest.raises(ValueError, match="read-only"):
        s.rows[0, 0] = 5.0
    with pytest.raises(AttributeError):
        s.agent = 0


def test_agent_signal_dwell_time():
    s = _signal()
    assert s.dwell_time() == pytest.approx(0.5)
    assert s.check_dwell_time(0.5) == pytest.approx(0.5)
    with pytest.raises(ValueError, match=r"agent 1 .* times\[1\] = 1\.5 and times\[2\] = 2\.0"):
        s.check_dwell_time(0.6)
    no_switch = AgentSwitchingSignal(0, [1.0, 0.0], [], [])
    assert no_switch.dwell_time() == np.inf
    assert no_switch.check_dwell_time(1e6) == np.inf
    # Rounding of k * 0.1 does not count as a violation of tau_D = 0.1.
    times = 0.1 * np.arange(1, 30)
    periodic = AgentSwitchingSignal(0, [1.0, 1.0], times, np.ones((29, 2)))
    assert np.min(np.diff(times)) < 0.1
    periodic.check_dwell_time(0.1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"times": [0.5, 0.5, 2.0]}, r"strictly increasing.*times\[1\] = 0\.5"),
        ({"times": [2.0, 1.0, 3.0]}, r"strictly increasing"),
        ({"times": [0.5, np.nan, 2.0]}, r"times must be finite"),
        ({"rows": np.ones((3, 2))}, r"rows must have shape .*\(3, 3\), got shape \(3, 2\)"),
        ({"rows": np.ones((2, 3))}, r"rows must have shape"),
        ({"rows": [[1, 0, 1], [1, 1, 1], [1, 1, 1]]}, r"rows\[0\] must have a self-loop.*entry 1"),
        ({"initial_row": [1.0, 0.0, 1.0]}, r"initial_row must have a self-loop"),
        ({"rows": [[1, 1, -1], [1, 1, 1], [1, 1, 1]]}, r"rows\[0\] must have non-negative"),
        ({"agent": 3}, r"agent must be an integer in \[0, 3\), got 3"),
        ({"agent": True}, r"agent must be an integer in \[0, 3\), got True"),
        ({"initial_row": [[1.0, 1.0, 1.0]]}, r"initial_row must be a 1-D row"),
    ],
)
def test_agent_signal_rejects_bad_input(kwargs, match):
    arguments = {
        "agent": 1,
        "initial_row": [0.0, 1.0, 1.0],
        "times": [0.5, 1.5, 2.0],
        "rows": np.ones((3, 3)),
    }
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=match):
        AgentSwitchingSignal(**arguments)


# ----------------------------------------------------------------------------------------------
# SwitchingSchedule
# ----------------------------------------------------------------------------------------------


def _random_signals(rng, n, max_switches=4, horizon=5.0):
    """One signal per agent with switching times on a 0.25 grid (so simultaneous switches
    happen) and rows that really change at every switch."""
    signals = []
    grid = 0.25 * np.arange(1, int(horizon / 0.25))
    for i in range(n):
        m = int(rng.integers(0, max_switches + 1))
        times = np.sort(rng.choice(grid, size=m, replace=False))
        rows = [_random_sparse_graph(rng, n, 0.4)[i]]
        while len(rows) < m + 1:
            row = _random_sparse_graph(rng, n, 0.4)[i]
            if not np.array_equal(row, rows[-1]):
                rows.append(row)
        signals.append(AgentSwitchingSignal(i, rows[0], times, np.array(rows[1:]).reshape(m, n)))
    return signals


def _random_schedule(rng, n, m, p=0.3):
    times = np.sort(rng.uniform(0.0, 10.0, m))
    A = np.stack([_random_sparse_graph(rng, n, p) for _ in range(m + 1)])
    return SwitchingSchedule(A[0], times, A[1:])


def test_fixed_schedule():
    A = graphs.cycle_graph(4)
    s = SwitchingSchedule.fixed(A)
    assert s.num_agents == 4 and s.num_switches == 0 and s.period is None
    np.testing.assert_array_equal(s.adjacency_at(123.0), A)
    assert s.adjacency_at(np.zeros((2, 3))).shape == (2, 3, 4, 4)
    assert s.dwell_time() == np.inf
    np.testing.assert_array_equal(s.union_over(0.0, np.inf), A)
    assert s.is_uniformly_connected(0.1, kind="strong")
    with pytest.raises(ValueError, match="self-loops"):
        SwitchingSchedule.fixed(np.zeros((2, 2)))


@pytest.mark.parametrize("seed", range(5))
def test_schedule_is_right_continuous_and_vectorised(seed):
    rng = np.random.default_rng(seed)
    s = _random_schedule(rng, n=4, m=6)
    table = np.concatenate([s.initial_adjacency[None], s.adjacencies])
    for k, t in enumerate(s.switching_times):
        assert s.graph_index_at(t) == k + 1
        np.testing.assert_array_equal(s.adjacency_at(t), table[k + 1])
        np.testing.assert_array_equal(s.adjacency_at(np.nextafter(t, -np.inf)), table[k])
    t = np.concatenate([rng.uniform(-1.0, 11.0, 50), s.switching_times])
    batch = s.adjacency_at(t)
    indices = s.graph_index_at(t)
    for k in range(t.size):
        np.testing.assert_array_equal(batch[k], s.adjacency_at(float(t[k])))
        np.testing.assert_array_equal(batch[k], table[indices[k]])
        assert indices[k] == np.sum(s.switching_times <= t[k])  # brute force
    with pytest.raises(ValueError, match="NaN"):
        s.adjacency_at(np.nan)


def test_periodic_schedule_times_are_multiplied_not_accumulated():
    K = 200
    As = [graphs.cycle_graph(3) if k % 2 else graphs.path_graph(3) for k in range(K)]
    s = SwitchingSchedule.periodic(As, 0.1)
    assert s.period == 0.1
    k = np.arange(K - 1)
    assert np.array_equal(s.switching_times, 0.1 + k * 0.1)
    assert not np.array_equal(s.switching_times, np.cumsum(np.full(K - 1, 0.1)))
    for j in [1, 2, 57, 199]:  # A_j holds on [j period, (j + 1) period) with start = period
        np.testing.assert_array_equal(s.adjacency_at(j * 0.1), As[j])
        np.testing.assert_array_equal(s.adjacency_at((j + 0.5) * 0.1), As[j])
    np.testing.assert_array_equal(s.adjacency_at(0.05), As[0])
    shifted = SwitchingSchedule.periodic(As[:3], 0.5, start=2.0)
    np.testing.assert_array_equal(shifted.switching_times, [2.0, 2.5])
    single = SwitchingSchedule.periodic(As[:1], 0.5)
    assert single.num_switches == 0


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda: SwitchingSchedule(np.eye(2), [1.0, 2.0], np.stack([np.eye(2)] * 3)),
            r"adjacencies must have shape .*\(2, 2, 2\).*\(3, 2, 2\)",
        ),
        (
            lambda: SwitchingSchedule(np.eye(2), [1.0], np.eye(3)[None]),
            r"adjacencies must have shape",
        ),
        (
            lambda: SwitchingSchedule(np.eye(2), [2.0, 1.0], np.stack([np.eye(2)] * 2)),
            r"switching_times must be strictly increasing",
        ),
        (
            lambda: SwitchingSchedule(np.eye(2), [1.0], np.zeros((1, 2, 2))),
            r"adjacencies\[0\] must have self-loops",
        ),
        (
            lambda: SwitchingSchedule(np.ones((2, 3)), [], []),
            r"initial_adjacency must be a square",
        ),
        (
            lambda: SwitchingSchedule(np.eye(2), [0.0, 1.0, 3.0], np.stack([np.eye(2)] * 3), 1.0),
            r"period = 1.0 but switching_times are not uniformly spaced",
        ),
        (lambda: SwitchingSchedule.periodic([np.eye(2)], period=0.0), "period must be"),
        (lambda: SwitchingSchedule.periodic([np.eye(2), np.eye(3)], 1.0), "adjacencies must be"),
    ],
)
def test_schedule_rejects_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_from_agent_signals_merges_simultaneous_switches():
    n = 3
    rows_before = np.eye(n)
    s0 = AgentSwitchingSignal(0, rows_before[0], [1.0, 2.0], [[1, 1, 0], [1, 0, 1]])
    s1 = AgentSwitchingSignal(1, rows_before[1], [1.0], [[1, 1, 1]])
    s2 = AgentSwitchingSignal(2, rows_before[2], [0.25, 1.0], [[1, 0, 1], [0, 1, 1]])
    schedule = SwitchingSchedule.from_agent_signals([s2, s0, s1])  # any order
    np.testing.assert_array_equal(schedule.switching_times, [0.25, 1.0, 2.0])
    assert schedule.dwell_time() == pytest.approx(0.75)
    assert s0.dwell_time() == 1.0 and s2.dwell_time() == 0.75
    np.testing.assert_array_equal(schedule.adjacency_at(1.0), [[1, 1, 0], [1, 1, 1], [0, 1, 1]])
    np.testing.assert_array_equal(schedule.adjacency_at(0.9), [[1, 0, 0], [0, 1, 0], [1, 0, 1]])


@pytest.mark.parametrize("seed", range(8))
def test_agent_signal_round_trip(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    signals = _random_signals(rng, n)
    schedule = SwitchingSchedule.from_agent_signals(signals)
    expected_times = np.unique(np.concatenate([s.times for s in signals]))
    np.testing.assert_array_equal(schedule.switching_times, expected_times)
    # Row i of A(t) is agent i's row, at the switching times and between them.
    t = np.concatenate([rng.uniform(-1.0, 6.0, 40), expected_times])
    A = schedule.adjacency_at(t)
    for s in signals:
        np.testing.assert_array_equal(A[:, s.agent, :], s.row_at(t))
    # Decomposing gives back the signals.
    for original, recovered in zip(signals, schedule.agent_signals(), strict=True):
        assert recovered.agent == original.agent
        np.testing.assert_array_equal(recovered.initial_row, original.initial_row)
        np.testing.assert_array_equal(recovered.times, original.times)
        np.testing.assert_array_equal(recovered.rows, original.rows)


@pytest.mark.parametrize("seed", range(5))
def test_schedule_round_trip_through_agent_signals(seed):
    rng = np.random.default_rng(seed)
    schedule = _random_schedule(rng, n=4, m=8, p=0.5)
    rebuilt = SwitchingSchedule.from_agent_signals(schedule.agent_signals())
    t = np.concatenate([rng.uniform(-1.0, 11.0, 100), schedule.switching_times])
    np.testing.assert_array_equal(rebuilt.adjacency_at(t), schedule.adjacency_at(t))


@pytest.mark.parametrize(
    ("signals", "match"),
    [
        ([], "non-empty sequence of AgentSwitchingSignal"),
        ([np.eye(2)], "non-empty sequence of AgentSwitchingSignal"),
        (
            [
                AgentSwitchingSignal(0, [1, 0, 0], [], []),
                AgentSwitchingSignal(1, [0, 1, 0], [], []),
            ],
            r"each of the 2 signals must have rows of length 2, got lengths \[3, 3\]",
        ),
        (
            [AgentSwitchingSignal(0, [1, 0], [], []), AgentSwitchingSignal(0, [1, 1], [], [])],
            r"exactly one signal per agent 0..1, got agents \[0, 0\]",
        ),
    ],
)
def test_from_agent_signals_rejects_bad_input(signals, match):
    with pytest.raises(ValueError, match=match):
        SwitchingSchedule.from_agent_signals(signals)


@pytest.mark.parametrize("seed", range(6))
def test_union_over_agrees_with_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    schedule = _random_schedule(rng, n=4, m=10, p=0.2)
    gap = np.min(np.diff(schedule.switching_times))
    for _ in range(5):
        t1, t2 = np.sort(rng.uniform(-1.0, 11.0, 2))
        samples = np.arange(t1, t2, gap / 3)  # at least one sample in every interval
        expected = schedule.adjacency_at(samples).max(axis=0)
        np.testing.assert_array_equal(schedule.union_over(t1, t2), expected)
    np.testing.assert_array_equal(
        schedule.union_over(-np.inf, np.inf) > 0,
        np.concatenate([schedule.initial_adjacency[None], schedule.adjacencies]).max(0) > 0,
    )
    t = schedule.switching_times[3]
    np.testing.assert_array_equal(schedule.union_over(t, t + gap / 2), schedule.adjacency_at(t))
    with pytest.raises(ValueError, match="t1 < t2"):
        schedule.union_over(2.0, 2.0)


def _alternating(first, second, period=1.0, count=10):
    return SwitchingSchedule.periodic(
        [first if k % 2 == 0 else second for k in range(count)], period
    )


def test_uniform_quasi_strong_connectivity_of_alternating_graphs():
    # Neither graph alone has a centre; their union is the path 2 -> 1 -> 0 (centre 0).
    G_a = _matrix(3, [(1, 0)])
    G_b = _matrix(3, [(2, 1)])
    assert not graphs.is_quasi_strongly_connected(G_a)
    assert not graphs.is_quasi_strongly_connected(G_b)
    assert graphs.is_quasi_strongly_connected(graphs.union_graph([G_a, G_b]))
    s = _alternating(G_a, G_b, count=10)  # switches at 1, ..., 9; G_b holds for t >= 9
    assert s.is_uniformly_connected(2.0, until=8.0)
    assert s.is_uniformly_connected(1.0 + 1e-9, until=8.0)
    assert not s.is_uniformly_connected(1.0, until=8.0)  # [k, k + 1) sees one graph
    assert s.first_disconnected_window(1.0, until=8.0) == 0.0
    assert not s.is_uniformly_connected(5.0, kind="strong", until=8.0)
    # By default until = the last switch, after which only G_b is left.
    assert not s.is_uniformly_connected(2.0)
    assert s.first_disconnected_window(2.0) == 9.0
    assert s.is_uniformly_connected(2.0, until=8.999)  # [8.999, 10.999) still sees G_a
    assert not s.is_uniformly_connected(2.0, until=9.0)
    assert not s.is_uniformly_connected(0.5, until=0.6, start=0.4)


def test_uniform_strong_connectivity_of_alternating_paths():
    forward, backward = graphs.path_graph(4), graphs.path_graph(4).T.copy()
    s = _alternating(forward, backward, period=0.1, count=30)
    until = 2.9 - 0.2
    assert s.is_uniformly_connected(0.2, kind="strong", until=until)
    assert not s.is_uniformly_connected(0.1, kind="strong", until=until)
    assert s.is_uniformly_connected(0.1, kind="quasi_strong")  # each path has a centre


def test_uniform_connectivity_checks_after_the_last_switch():
    good = graphs.cycle_graph(3)
    bad = np.eye(3)
    s = SwitchingSchedule(good, [1.0, 2.0, 3.0], np.stack([good, good, bad]))
    assert not s.is_uniformly_connected(10.0, start=3.5)  # default until = last switch
    assert s.first_disconnected_window(0.5) == 3.0
    assert s.is_uniformly_connected(0.5, until=2.0)
    assert s.is_uniformly_connected(1.5, until=2.0)


def _sweep_case(seed):
    rng = np.random.default_rng(1000 + seed)
    schedule = _random_schedule(rng, n=4, m=8, p=0.3)
    window = rng.uniform(0.5, 4.0)
    kind = ["quasi_strong", "strong"][seed % 2]
    return schedule, window, kind


@pytest.mark.parametrize("seed", range(30))
def test_uniform_connectivity_agrees_with_dense_sweep(seed):
    """The finitely many windows checked give the same answer as a dense sweep over t.

    Within [s_k, s_{k+1}) the union only grows with t, so the first failing t of the sweep
    (which contains every switching time) is exactly first_disconnected_window.
    """
    schedule, window, kind = _sweep_case(seed)
    until = float(schedule.switching_times[-1])
    sweep = np.concatenate([np.arange(0.0, until, 0.01), schedule.switching_times, [until]])
    sweep = np.unique(sweep[(sweep >= 0.0) & (sweep <= until)])
    check = graphs.is_strongly_connected if kind == "strong" else graphs.is_quasi_strongly_connected
    failing = (t for t in sweep if not check(schedule.union_over(t, t + window)))
    expected_first = next(failing, None)
    expected_first = None if expected_first is None else float(expected_first)
    assert schedule.first_disconnected_window(window, kind=kind) == expected_first
    assert schedule.is_uniformly_connected(window, kind=kind) == (expected_first is None)


def test_dense_sweep_comparison_sees_all_outcomes():
    outcomes = set()
    for seed in range(30):
        schedule, window, kind = _sweep_case(seed)
        first = schedule.first_disconnected_window(window, kind=kind)
        outcomes.add("none" if first is None else "start" if first == 0.0 else "later")
    assert outcomes == {"none", "start", "later"}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"window": 0.0}, "window must be a finite positive"),
        ({"window": 1.0, "kind": "weak"}, r"kind must be one of \['quasi_strong', 'strong'\]"),
        ({"window": 1.0, "until": -1.0}, r"until must be a time >= start = 0.0"),
    ],
)
def test_uniform_connectivity_rejects_bad_input(kwargs, match):
    s = _alternating(np.eye(2), graphs.complete_graph(2))
    with pytest.raises(ValueError, match=match):
        s.is_uniformly_connected(**kwargs)


def test_random_switching_schedule_as_in_the_paper():
    s = graphs.random_switching_schedule(5, np.random.default_rng(0), period=0.1, horizon=2.0)
    assert s.period == 0.1
    np.testing.assert_array_equal(s.switching_times, 0.1 + 0.1 * np.arange(19))
    for A in [s.initial_adjacency, *s.adjacencies]:
        assert graphs.is_quasi_strongly_connected(A)
        assert set(np.unique(A[~np.eye(5, dtype=bool)])) <= {0.0, 1.0, 2.0}
    assert len({A.tobytes() for A in s.adjacencies}) > 15  # new graphs
    assert s.is_uniformly_connected(0.1)
    s.agent_signals()[0].check_dwell_time(0.1)
    again = graphs.random_switching_schedule(5, np.random.default_rng(0), 0.1, 2.0)
    np.testing.assert_array_equal(again.adjacencies, s.adjacencies)
    sparse = graphs.random_switching_schedule(20, 1, 0.5, 3.0, mean_degree=2)
    assert sparse.num_switches == 5
    assert graphs.random_switching_schedule(3, 1, 0.5, 0.4).num_switches == 0
    with pytest.raises(ValueError, match="horizon must be"):
        graphs.random_switching_schedule(3, 1, 0.1, -1.0)
