"""Tests of drake_consensus.edges.EdgeList against dense adjacency computations."""

from __future__ import annotations

import numpy as np
import pytest

from drake_consensus.edges import EdgeList


def _random_adjacency(rng, n, density=0.4, empty_rows=()):
    A = rng.uniform(0.1, 2.0, (n, n)) * (rng.uniform(size=(n, n)) < density)
    A[np.arange(n), np.arange(n)] = 1.0  # self-loops, as the conventions require
    A[list(empty_rows)] = 0.0  # rows without edges still have to work
    return A


@pytest.mark.parametrize("n", [1, 2, 5, 30])
def test_from_adjacency_structure(n, rng):
    A = _random_adjacency(rng, n, empty_rows=[0] if n > 1 else [])
    edges = EdgeList.from_adjacency(A)
    assert edges.num_agents == n
    assert edges.num_edges == np.count_nonzero(A)
    assert np.all(np.diff(edges.receivers) >= 0)  # sorted by receiver (CSR)
    np.testing.assert_array_equal(A[edges.receivers, edges.senders], edges.weights)
    assert np.all(edges.weights > 0)
    np.testing.assert_array_equal(edges.to_adjacency(), A)  # round trip
    # row_starts delimits each receiver's edges
    assert edges.row_starts.shape == (n + 1,)
    for i in range(n):
        sl = slice(edges.row_starts[i], edges.row_starts[i + 1])
        assert np.all(edges.receivers[sl] == i)
        np.testing.assert_array_equal(edges.senders[sl], np.flatnonzero(A[i]))
    np.testing.assert_array_equal(
        edges.agents(), np.flatnonzero((A > 0).any(axis=0) | (A > 0).any(axis=1))
    )


@pytest.mark.parametrize("trailing", [(), (3,), (3, 3), (2, 4, 1)])
def test_weighted_sum_is_A_times_X(trailing, rng):
    n = 12
    A = _random_adjacency(rng, n, empty_rows=[3, 7])
    edges = EdgeList.from_adjacency(A)
    X = rng.standard_normal((n, *trailing))
    # sum_j a_ij X_j = (A @ X)_i
    expected = np.tensordot(A, X, axes=(1, 0))
    np.testing.assert_allclose(edges.weighted_sum(X[edges.senders]), expected, atol=1e-14)
    # sum_j a_ij (X_j - X_i) = -(L X)_i with L = D - A
    L = np.diag(A.sum(axis=1)) - A
    diff = X[edges.senders] - X[edges.receivers]
    np.testing.assert_allclose(
        edges.weighted_sum(diff), -np.tensordot(L, X, axes=(1, 0)), atol=1e-14
    )
    # unweighted per-receiver sums against a loop
    values = rng.standard_normal((edges.num_edges, *trailing))
    loop = np.zeros((n, *trailing))
    for e in range(edges.num_edges):
        loop[edges.receivers[e]] += values[e]
    np.testing.assert_allclose(edges.sum_by_receiver(values), loop, atol=1e-14)


def test_degrees_are_row_sums(rng):
    A = _random_adjacency(rng, 9, empty_rows=[2])
    edges = EdgeList.from_adjacency(A)
    np.testing.assert_allclose(edges.degrees(), A.sum(axis=1), atol=1e-15)
    assert edges.degrees()[2] == 0.0


def test_receivers_subset(rng):
    n = 8
    A = _random_adjacency(rng, n)
    for receivers in ([3], [0, 5, 7], np.array([6, 1]), 4, []):
        edges = EdgeList.from_adjacency(A, receivers)
        selected = np.zeros(n, dtype=bool)
        selected[np.atleast_1d(receivers).astype(int)] = True
        expected = np.where(selected[:, None], A, 0.0)
        np.testing.assert_array_equal(edges.to_adjacency(), expected)
        assert set(edges.receivers.tolist()) <= set(np.atleast_1d(receivers).tolist())
        # rows of the other agents are zero, those of the receivers as for the full list
        X = rng.standard_normal((n, 3))
        np.testing.assert_allclose(edges.weighted_sum(X[edges.senders]), expected @ X, atol=1e-14)
        np.testing.assert_allclose(edges.degrees(), expected.sum(axis=1), atol=1e-15)
    # float indices that are integers are accepted
    np.testing.assert_array_equal(
        EdgeList.from_adjacency(A, [2.0]).to_adjacency(),
        EdgeList.from_adjacency(A, [2]).to_adjacency(),
    )


def test_zero_edges(rng):
    for A in (np.zeros((4, 4)), np.zeros((0, 0))):
        edges = EdgeList.from_adjacency(A)
        n = A.shape[0]
        assert edges.num_edges == 0
        np.testing.assert_array_equal(edges.row_starts, np.zeros(n + 1))
        np.testing.assert_array_equal(edges.weighted_sum(np.zeros((0, 3, 3))), np.zeros((n, 3, 3)))
        np.testing.assert_array_equal(edges.sum_by_receiver(np.zeros(0)), np.zeros(n))
        np.testing.assert_array_equal(edges.degrees(), np.zeros(n))
        np.testing.assert_array_equal(edges.to_adjacency(), A)
        assert edges.agents().size == 0


def test_unchecked_matches_checked(rng):
    A = _random_adjacency(rng, 6)
    checked = EdgeList.from_adjacency(A)
    unchecked = EdgeList.from_adjacency(A, check=False)
    for field in ("receivers", "senders", "weights", "row_starts"):
        np.testing.assert_array_equal(getattr(checked, field), getattr(unchecked, field))


def test_errors(rng):
    with pytest.raises(
        ValueError, match=r"A must be a square \(n, n\) adjacency matrix, got shape \(2, 3\)"
    ):
        EdgeList.from_adjacency(np.ones((2, 3)))
    with pytest.raises(ValueError, match=r"A must be a square .* got shape \(4,\)"):
        EdgeList.from_adjacency(np.ones(4))
    A = np.eye(3)
    A[1, 2] = -0.5
    with pytest.raises(ValueError, match=r"A must have non-negative weights, but A\[1, 2\] = -0.5"):
        EdgeList.from_adjacency(A)
    with pytest.raises(ValueError, match=r"A must be finite, but entry \(0, 1\) is nan"):
        EdgeList.from_adjacency([[1, np.nan], [0, 1]])
    for bad in ([-1], [3], [0.5], ["a"]):
        with pytest.raises(ValueError, match="receivers must be"):
            EdgeList.from_adjacency(np.eye(3), bad)
    edges = EdgeList.from_adjacency(_random_adjacency(rng, 5))
    with pytest.raises(
        ValueError, match=rf"values must have one entry per edge .*\({edges.num_edges} edges\)"
    ):
        edges.sum_by_receiver(np.zeros(edges.num_edges + 1))
    with pytest.raises(ValueError, match="values must have one entry per edge"):
        edges.weighted_sum(np.float64(1.0))


@pytest.mark.parametrize("receivers", [None, [3], [0, 5, 6], []])
def test_memoized_structure(receivers, rng):
    """The derived data the laws use on every evaluation, computed once per EdgeList."""
    n = 8
    A = _random_adjacency(rng, n, empty_rows=[2])
    edges = EdgeList.from_adjacency(A, receivers)
    agents = edges.agents()
    assert agents is edges.agents()  # memoized
    np.testing.assert_array_equal(agents, np.union1d(edges.receivers, edges.senders))
    assert edges.covers_all_agents == (agents.size == n)
    r, s = edges.positions
    np.testing.assert_array_equal(agents[r], edges.receivers)
    np.testing.assert_array_equal(agents[s], edges.senders)
    first_receivers, first = edges.first_edges
    np.testing.assert_array_equal(first_receivers, np.unique(edges.receivers))
    np.testing.assert_array_equal(edges.receivers[first], first_receivers)
    assert np.all(first == np.searchsorted(edges.receivers, first_receivers))
    # sum_by_receiver (which uses the memoized slices) against a loop, rows without edges zero
    values = rng.standard_normal((edges.num_edges, 2))
    loop = np.zeros((n, 2))
    np.add.at(loop, edges.receivers, values)
    np.testing.assert_allclose(edges.sum_by_receiver(values), loop, rtol=0, atol=1e-14)


def test_full_graph_with_self_loops_covers_all_agents(rng):
    edges = EdgeList.from_adjacency(_random_adjacency(rng, 6))
    assert edges.covers_all_agents
    np.testing.assert_array_equal(edges.agents(), np.arange(6))
    assert not EdgeList.from_adjacency(np.zeros((3, 3))).covers_all_agents


def test_arrays_are_read_only(rng):
    """The memoized data stay valid: the edge arrays cannot be changed in place."""
    A = _random_adjacency(rng, 5)
    edges = EdgeList.from_adjacency(A)
    for name in ("receivers", "senders", "weights", "row_starts"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(edges, name)[0] = 0
    with pytest.raises(ValueError, match="read-only"):
        edges.agents()[0] = 1
    # A hand-built EdgeList does not freeze the caller's arrays.
    weights = np.array([1.0, 2.0])
    hand = EdgeList(2, np.array([0, 1]), np.array([1, 0]), weights, np.array([0, 1, 2]))
    weights[0] = 3.0  # the caller's array stays writeable, the EdgeList holds its own copy
    assert hand.weights[0] == 1.0 and not hand.weights.flags.writeable


@pytest.mark.parametrize("n", [1, 4, 9])
def test_neighbourhood_is_row_i(n, rng):
    A = _random_adjacency(rng, n, empty_rows=[n - 1] if n > 1 else [])
    edges = EdgeList.from_adjacency(A)
    values = rng.standard_normal((edges.num_edges, 3))
    full = edges.sum_by_receiver(values)
    for i in range(n):
        hood = edges.neighbourhood(i)
        assert hood.num_agents == n
        expected = np.zeros_like(A)
        expected[i] = A[i]
        np.testing.assert_array_equal(hood.to_adjacency(), expected)
        # the same as restricting the dense matrix, array for array
        direct = EdgeList.from_adjacency(A, receivers=[i])
        for field in ("receivers", "senders", "weights", "row_starts"):
            np.testing.assert_array_equal(getattr(hood, field), getattr(direct, field))
        # the receiver's sum over its own edges is row i of the full sum, bit for bit
        sl = slice(edges.row_starts[i], edges.row_starts[i + 1])
        row = hood.sum_by_receiver(values[sl])
        np.testing.assert_array_equal(row[i], full[i])
        assert not np.any(np.delete(row, i, axis=0))
        np.testing.assert_array_equal(
            hood.agents(), np.union1d([i] if A[i].any() else [], np.flatnonzero(A[i]))
        )


def test_neighbourhood_rejects_bad_agents(rng):
    edges = EdgeList.from_adjacency(_random_adjacency(rng, 4))
    for bad in (4, -1, 1.0, True, "0", None):
        with pytest.raises(ValueError, match=rf"i must be an integer in \[0, 4\), got {bad!r}"):
            edges.neighbourhood(bad)
    assert (
        edges.neighbourhood(np.int64(3)).receivers.tolist()
        == [3] * edges.neighbourhood(3).num_edges
    )


@pytest.mark.parametrize("receivers", [None, [2], [0, 6], []])
def test_compacted_renumbers_into_the_agent_set(receivers, rng):
    n = 8
    A = _random_adjacency(rng, n, density=0.3)
    edges = EdgeList.from_adjacency(A, receivers)
    agents = edges.agents()
    local = edges.compacted()
    assert local.num_agents == agents.size and local.covers_all_agents
    np.testing.assert_array_equal(agents[local.receivers], edges.receivers)
    np.testing.assert_array_equal(agents[local.senders], edges.senders)
    np.testing.assert_array_equal(local.weights, edges.weights)
    # the compacted sub-matrix, and sums of the agents' data agree with the full numbering
    np.testing.assert_array_equal(
        local.to_adjacency(), edges.to_adjacency()[np.ix_(agents, agents)]
    )
    X = rng.standard_normal((n, 3))
    np.testing.assert_array_equal(
        local.weighted_sum(X[agents][local.senders]), edges.weighted_sum(X[edges.senders])[agents]
    )
