"""Graphs of large swarms as edge lists only: memory and cost O(n + |E|), never O(n^2).

``graphs.py`` works with dense ``(n, n)`` adjacency matrices (800 MB at n = 10^4). Here a
graph is an :class:`~drake_consensus.edges.EdgeList` from the start (same edge convention:
the edge ``(i, j)`` with weight ``a_ij > 0`` means agent i uses information from agent j;
docs/conventions.md), and a switching graph signal is a :class:`SparseSchedule`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._checks import check_count, check_positive
from .edges import EdgeList

__all__ = [
    "SparseSchedule",
    "edge_list_from_pairs",
    "random_sparse_quasi_strongly_connected",
    "random_sparse_switching_schedule",
]


def edge_list_from_pairs(n: int, receivers, senders, weights) -> EdgeList:
    """The :class:`EdgeList` of ``n`` agents with the given edges; repeated pairs add up.

    Args:
        n: number of agents (>= 1).
        receivers, senders: ``(m,)`` agent indices in ``[0, n)``.
        weights: ``(m,)`` positive weights.
    """
    n = check_count(n, "n")
    i = np.asarray(receivers, dtype=np.int64).ravel()
    j = np.asarray(senders, dtype=np.int64).ravel()
    w = np.asarray(weights, dtype=float).ravel()
    if not i.shape == j.shape == w.shape:
        raise ValueError(
            f"receivers, senders and weights must have one entry per edge, got shapes "
            f"{i.shape}, {j.shape} and {w.shape}"
        )
    if i.size and (min(i.min(), j.min()) < 0 or max(i.max(), j.max()) >= n):
        raise ValueError(f"edge endpoints must be agent indices in [0, {n}), got out-of-range ones")
    if np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("edge weights must be finite and positive")
    keys, inverse = np.unique(i * n + j, return_inverse=True)  # sorted: receiver-major
    summed = np.bincount(inverse.ravel(), weights=w, minlength=keys.size)
    rows, cols = keys // n, keys % n
    return EdgeList(n, rows, cols, summed, np.searchsorted(rows, np.arange(n + 1)))


def random_sparse_quasi_strongly_connected(n: int, rng, mean_degree: float = 4.0) -> EdgeList:
    """The construction of ``graphs.random_quasi_strongly_connected`` without the n^2 matrix.

    A random directed spanning tree (a random order of the agents, each later agent listens to
    a uniformly chosen earlier one: the first is a centre, so the graph is quasi-strongly
    connected), plus ``Binomial(n^2, p)`` distinct uniformly drawn entries of weight 1 with
    ``p = mean_degree / n`` (a Bernoulli(p) {0, 1} matrix, as ``mean_degree=`` there), plus a
    self-loop of weight 1 where the diagonal is still 0. Expected in-degree about
    ``mean_degree + 1`` plus the self-loop. Memory and time O(n + |E|).

    Args:
        n: number of agents (>= 1).
        rng: a ``numpy.random.Generator`` or an int seed.
        mean_degree: expected number of random entries per row, in ``(0, n]``.
    """
    n = check_count(n, "n")
    mean_degree = check_positive(mean_degree, "mean_degree")
    if mean_degree > n:
        raise ValueError(f"mean_degree must be at most n = {n}, got {mean_degree!r}")
    rng = np.random.default_rng(rng)
    order = rng.permutation(n)
    tree_i = order[1:]
    tree_j = order[rng.integers(0, np.arange(1, n))] if n > 1 else order[:0]
    count = int(rng.binomial(n * n, mean_degree / n))
    cells = rng.choice(n * n, size=count, replace=False)
    random_i, random_j = cells // n, cells % n
    has_loop = np.zeros(n, dtype=bool)
    has_loop[random_i[random_i == random_j]] = True
    loops = np.flatnonzero(~has_loop)
    i = np.concatenate([tree_i, random_i, loops])
    j = np.concatenate([tree_j, random_j, loops])
    return edge_list_from_pairs(n, i, j, np.ones(i.size))


@dataclasses.dataclass(frozen=True)
class SparseSchedule:
    """A switching graph signal as edge lists: ``edge_lists[0]`` before ``switching_times[0]``,
    ``edge_lists[k + 1]`` on ``[t_k, t_{k+1})`` (right-continuous, docs/conventions.md).

    Attributes:
        edge_lists: ``m + 1`` :class:`EdgeList` of the same n agents, each with every self-loop.
        switching_times: ``(m,)`` strictly increasing, finite, >= 0 [s].
    """

    edge_lists: tuple
    switching_times: np.ndarray

    def __post_init__(self):
        lists = tuple(self.edge_lists)
        if not lists or not all(isinstance(e, EdgeList) for e in lists):
            raise ValueError("edge_lists must be a non-empty sequence of EdgeList")
        n = lists[0].num_agents
        for k, e in enumerate(lists):
            if e.num_agents != n:
                raise ValueError(
                    f"edge_lists[{k}] has {e.num_agents} agents, edge_lists[0] has {n}"
                )
            loops = np.zeros(n, dtype=bool)
            loops[e.receivers[e.receivers == e.senders]] = True
            if not loops.all():
                raise ValueError(
                    f"edge_lists[{k}] lacks the self-loop of agent {int(np.argmin(loops))} "
                    "(every agent is its own neighbour, docs/conventions.md)"
                )
        times = np.array(self.switching_times, dtype=float).reshape(-1)
        if times.size != len(lists) - 1:
            raise ValueError(
                f"switching_times must hold len(edge_lists) - 1 = {len(lists) - 1} times, got "
                f"{times.size}"
            )
        if not np.all(np.isfinite(times)) or np.any(times < 0) or np.any(np.diff(times) <= 0):
            raise ValueError(
                f"switching_times must be finite, >= 0 and strictly increasing, got {times!r}"
            )
        times.setflags(write=False)
        object.__setattr__(self, "edge_lists", lists)
        object.__setattr__(self, "switching_times", times)

    @property
    def num_agents(self) -> int:
        """n."""
        return self.edge_lists[0].num_agents

    def edges_at(self, t: float) -> EdgeList:
        """The edge list active at time ``t`` [s]."""
        return self.edge_lists[int(np.searchsorted(self.switching_times, t, side="right"))]


def random_sparse_switching_schedule(
    n: int, rng, *, mean_degree: float = 4.0, switching_period: float, num_switches: int
) -> SparseSchedule:
    """``num_switches + 1`` independent :func:`random_sparse_quasi_strongly_connected` graphs,
    switching every ``switching_period`` [s] (at ``k switching_period``, k = 1..num_switches)."""
    switching_period = check_positive(switching_period, "switching_period")
    num_switches = check_count(num_switches, "num_switches", minimum=0)
    rng = np.random.default_rng(rng)
    graphs = tuple(
        random_sparse_quasi_strongly_connected(n, rng, mean_degree) for _ in range(num_switches + 1)
    )
    return SparseSchedule(graphs, switching_period * np.arange(1, num_switches + 1))
