"""Directed graphs, connectivity and switching topologies (the paper's Section 2.5).

Convention (docs/conventions.md, "Graphs"): an adjacency matrix ``A (n, n)`` has ``a_ij >= 0``
and ``a_ij > 0`` **iff** ``j in N_i``, i.e. the edge ``(i, j)`` exists and agent i uses
information from agent j (rows are receivers). Self-loops ``a_ii > 0`` are always present in
the graphs this module builds, and :func:`check_adjacency` requires them.

Agent i is *connected to* j if there is a directed path of edges
``(i, k1), (k1, k2), ..., (km, j)``. A graph is *strongly connected* if every node is connected to
every other node and *quasi-strongly connected* if it has a *centre* c (the root of a rooted
spanning tree) to which every node is connected: information flows from c to everybody.
The predicates work on the strong components of the graph and their condensation (a DAG): the
graph is quasi-strongly connected iff the condensation has exactly one sink component, and the
centres are the nodes of that component. Everything costs ``O(n + |E|)`` after the
``O(n^2)`` scan of a dense matrix.

Switching (Section 2.5): each agent i has a piecewise-constant, right-continuous neighbourhood
signal sigma^i(t) (:class:`AgentSwitchingSignal`); the graph signal sigma(t) switches at the
union of the agents' switching times (:class:`SwitchingSchedule`). The union graph over
``[t1, t2)`` has the union of the edge sets of the graphs active during the interval, and the
signal is *uniformly (quasi-) strongly connected* if, for some window T, every union graph over
``[t, t + T)`` is (quasi-) strongly connected (Definition "uniformly (quasi-) strongly connected").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components

from ._checks import as_float_array, check_choice, check_count, check_positive

__all__ = [
    "GRAPH_FAMILIES",
    "AgentSwitchingSignal",
    "SwitchingSchedule",
    "centres",
    "check_adjacency",
    "complete_graph",
    "cycle_graph",
    "is_quasi_strongly_connected",
    "is_strongly_connected",
    "laplacian",
    "path_graph",
    "random_quasi_strongly_connected",
    "random_switching_schedule",
    "star_graph",
    "union_graph",
    "with_self_loops",
]

DWELL_TIME_RTOL = 1e-9
"""Relative slack of :meth:`AgentSwitchingSignal.check_dwell_time` (rounding of times k * h)."""

_CONNECTIVITY_KINDS = ("quasi_strong", "strong")


# ----------------------------------------------------------------------------------------------
# Validation
# ----------------------------------------------------------------------------------------------


def _check_weights(A, name: str = "A", num_agents: int | None = None) -> np.ndarray:
    """``A`` as a float, square, finite, non-negative matrix (self-loops not required)."""
    A = as_float_array(A, name)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"{name} must be a square (n, n) adjacency matrix, got shape {A.shape}")
    if num_agents is not None and A.shape[0] != num_agents:
        raise ValueError(
            f"{name} must have shape ({num_agents}, {num_agents}) for {num_agents} agents, "
            f"got shape {A.shape}"
        )
    if np.any(A < 0):
        i, j = np.argwhere(A < 0)[0]
        raise ValueError(
            f"{name} must have non-negative weights a_ij >= 0, but "
            f"{name}[{i}, {j}] = {float(A[i, j])!r}"
        )
    return A


def check_adjacency(A, num_agents: int | None = None, *, name: str = "A") -> np.ndarray:
    """Validate an adjacency matrix and return it as a float64 ``(n, n)`` array.

    Requires a square, finite matrix with ``a_ij >= 0`` and self-loops ``a_ii > 0`` (the paper
    assumes ``i in N_i``; add them with :func:`with_self_loops`). With ``num_agents`` the shape
    must be ``(num_agents, num_agents)``. Raises ValueError naming the shape, entry or value.
    """
    if num_agents is not None:
        num_agents = check_count(num_agents, "num_agents")
    A = _check_weights(A, name, num_agents)
    diagonal = np.diagonal(A)
    if np.any(diagonal <= 0):
        i = int(np.flatnonzero(diagonal <= 0)[0])
        raise ValueError(
            f"{name} must have self-loops a_ii > 0 (the paper assumes i in N_i), but "
            f"{name}[{i}, {i}] = {float(A[i, i])!r}; add them with graphs.with_self_loops({name})"
        )
    return A


def with_self_loops(A, weight: float = 1.0) -> np.ndarray:
    """A copy of ``A`` whose zero diagonal entries are set to ``weight`` (> 0).

    Existing positive self-loop weights are kept. Self-loops change neither connectivity nor
    the Laplacian; they enter the torque law (18) through ``-sum_j a_ij omega-bar_i``.
    """
    A = _check_weights(A).copy()
    weight = check_positive(weight, "weight")
    diagonal = np.diagonal(A).copy()
    diagonal[diagonal == 0] = weight
    np.fill_diagonal(A, diagonal)
    return A


# ----------------------------------------------------------------------------------------------
# Laplacian and connectivity
# ----------------------------------------------------------------------------------------------


def laplacian(A) -> np.ndarray:
    """The graph Laplacian ``L = D - A`` with ``D = diag(sum_j a_ij)`` (row sums).

    With the convention "i listens to j iff a_ij > 0", ``(L x)_i = sum_j a_ij (x_i - x_j)``, so
    ``L 1 = 0`` and the consensus dynamics is ``dx/dt = -L x``. Self-loops cancel. (networkx's
    ``laplacian_matrix`` of a DiGraph with edges ``i -> j`` of weight ``a_ij`` is the same
    matrix: it uses out-degrees of that graph.)
    """
    A = _check_weights(A)
    return np.diag(A.sum(axis=1)) - A


def _edge_graph(A) -> scipy.sparse.csr_matrix:
    """The sparse 0/1 graph with an edge ``i -> j`` iff ``a_ij > 0`` (validated)."""
    if scipy.sparse.issparse(A):
        A = scipy.sparse.csr_matrix(A, dtype=float)
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
            raise ValueError(f"A must be a square (n, n) adjacency matrix, got shape {A.shape}")
        if not np.all(np.isfinite(A.data)) or np.any(A.data < 0):
            raise ValueError("A must have finite, non-negative weights a_ij >= 0")
        graph = (A > 0).astype(np.int8)
    else:
        graph = scipy.sparse.csr_matrix((_check_weights(A) > 0).astype(np.int8))
    return graph


def _sink_components(A) -> tuple[np.ndarray, np.ndarray]:
    """``(labels, sinks)``: strong-component label of each node, labels of the sink components.

    A sink component has no edge leaving it in the condensation; every node is connected to
    some sink component, so a node c is a centre iff its component is the only sink.
    """
    graph = _edge_graph(A)
    num_components, labels = connected_components(graph, directed=True, connection="strong")
    rows, cols = graph.nonzero()
    leaving = labels[rows] != labels[cols]
    has_out_edge = np.zeros(num_components, dtype=bool)
    has_out_edge[labels[rows[leaving]]] = True
    return labels, np.flatnonzero(~has_out_edge)


def centres(A) -> np.ndarray:
    """Sorted indices (int array) of the centres: nodes c such that every node is connected to c.

    Empty iff the graph is not quasi-strongly connected; all nodes iff it is strongly connected.
    ``A`` may be dense or a scipy.sparse matrix; self-loops are not needed.
    """
    labels, sinks = _sink_components(A)
    if sinks.size != 1:
        return np.zeros(0, dtype=np.intp)
    return np.flatnonzero(labels == sinks[0]).astype(np.intp)


def is_quasi_strongly_connected(A) -> bool:
    """True iff the graph has a centre (a rooted spanning tree): exactly one sink component."""
    return bool(_sink_components(A)[1].size == 1)


def is_strongly_connected(A) -> bool:
    """True iff every node is connected to every other node: one strong component."""
    graph = _edge_graph(A)
    num_components, _ = connected_components(graph, directed=True, connection="strong")
    return bool(num_components == 1)


def _is_connected(A, kind: str) -> bool:
    return is_strongly_connected(A) if kind == "strong" else is_quasi_strongly_connected(A)


def union_graph(adjacencies) -> np.ndarray:
    """Union of a sequence of adjacency matrices: edge-set union, weight = entrywise maximum.

    ``adjacencies`` is a non-empty sequence of ``(n, n)`` matrices (or an ``(m, n, n)`` array).
    """
    stack = as_float_array(adjacencies, "adjacencies")
    if stack.ndim != 3 or stack.shape[0] == 0:
        raise ValueError(
            "adjacencies must be a non-empty sequence of (n, n) matrices of one size, got an "
            f"array of shape {stack.shape}"
        )
    for k in range(stack.shape[0]):
        _check_weights(stack[k], f"adjacencies[{k}]")
    return stack.max(axis=0)


# ----------------------------------------------------------------------------------------------
# Random graphs and families
# ----------------------------------------------------------------------------------------------


def _as_generator(rng) -> np.random.Generator:
    """``rng`` itself, or a generator seeded with the integer seed ``rng >= 0``."""
    if isinstance(rng, np.random.Generator):
        return rng
    try:
        seed = check_count(rng, "rng", minimum=0)
    except ValueError:
        raise ValueError(
            f"rng must be a numpy.random.Generator or an int seed >= 0, got {rng!r}"
        ) from None
    return np.random.default_rng(seed)


def _resolve_density(n: int, density, mean_degree) -> float:
    if density is not None and mean_degree is not None:
        raise ValueError(
            f"pass exactly one of density and mean_degree, got density={density!r} and "
            f"mean_degree={mean_degree!r}"
        )
    if mean_degree is not None:
        try:
            mean = float(mean_degree)
        except (TypeError, ValueError) as error:
            raise ValueError(f"mean_degree must be a number, got {mean_degree!r}") from error
        if not 0 <= mean <= n:
            raise ValueError(
                f"mean_degree must be in [0, n] = [0, {n}] (density = mean_degree / n), "
                f"got {mean_degree!r}"
            )
        return mean / n
    if density is None:
        return 0.5
    try:
        p = float(density)
    except (TypeError, ValueError) as error:
        raise ValueError(f"density must be a number in [0, 1], got {density!r}") from error
    if not 0 <= p <= 1:
        raise ValueError(f"density must be a probability in [0, 1], got {density!r}")
    return p


def random_quasi_strongly_connected(
    n: int, rng, density: float | None = None, mean_degree: float | None = None
) -> np.ndarray:
    """A random quasi-strongly connected adjacency matrix, built as in the paper (Sec. 5.1).

    "First an adjacency matrix for a tree graph was created and then a binary matrix was
    created where each element in the matrix was drawn from the uniform distribution over
    {0, 1}. The final adjacency was then chosen as the sum of [the two]."

    1. Random directed spanning tree: a random permutation of the nodes; the first is the
       root, each later node picks a parent uniformly among the nodes before it, and the child
       listens to its parent: ``a[child, parent] = 1``. Every node is connected to the root,
       which is therefore a centre.
    2. Plus a Bernoulli(``density``) {0, 1} matrix over all n^2 entries (the paper's uniform
       {0, 1} is ``density = 0.5``, the default). ``mean_degree`` instead sets
       ``density = mean_degree / n`` (expected ones per row); pass at most one of the two.
    3. Diagonal zeros are set to 1 (self-loops).

    Off-diagonal weights are in {0, 1, 2}, diagonal weights in {1, 2}. Memory ``O(n^2)``.

    Args:
        n: number of agents (>= 1).
        rng: a ``numpy.random.Generator`` (or an int seed).
        density: probability of a 1 in the binary matrix, in [0, 1].
        mean_degree: alternative to ``density``, in [0, n].
    """
    n = check_count(n, "n")
    rng = _as_generator(rng)
    p = _resolve_density(n, density, mean_degree)
    order = rng.permutation(n)
    A = (rng.random((n, n)) < p).astype(float)
    if n > 1:
        parent_positions = rng.integers(0, np.arange(1, n))  # parent of order[k] is order[<k]
        A[order[1:], order[parent_positions]] += 1.0
    diagonal = np.diagonal(A).copy()
    diagonal[diagonal == 0] = 1.0
    np.fill_diagonal(A, diagonal)
    return A


def _family_start(n, weight) -> tuple[int, float, np.ndarray]:
    n = check_count(n, "n")
    weight = check_positive(weight, "weight")
    return n, weight, weight * np.eye(n)


def complete_graph(n: int, weight: float = 1.0, undirected: bool = True) -> np.ndarray:
    """Everyone listens to everyone: ``a_ij = weight`` for all i, j (strongly connected).

    ``undirected`` is accepted for a uniform family signature; the graph is symmetric anyway.
    """
    n, weight, _ = _family_start(n, weight)
    return np.full((n, n), weight)


def cycle_graph(n: int, weight: float = 1.0, undirected: bool = False) -> np.ndarray:
    """Directed cycle: i listens to ``i + 1 mod n`` (strongly connected), plus self-loops.

    ``undirected=True`` also lets ``i + 1`` listen to i (symmetric).
    """
    n, weight, A = _family_start(n, weight)
    i = np.arange(n)
    A[i, (i + 1) % n] = weight
    if undirected:
        A[(i + 1) % n, i] = weight
    return A


def path_graph(n: int, weight: float = 1.0, undirected: bool = False) -> np.ndarray:
    """Directed path: i listens to ``i + 1`` for ``i < n - 1``, plus self-loops.

    Quasi-strongly connected with the single centre ``n - 1``; not strongly connected for
    ``n > 1``. ``undirected=True`` makes it symmetric (strongly connected).
    """
    n, weight, A = _family_start(n, weight)
    i = np.arange(n - 1)
    A[i, i + 1] = weight
    if undirected:
        A[i + 1, i] = weight
    return A


def star_graph(
    n: int, centre: int = 0, weight: float = 1.0, undirected: bool = False
) -> np.ndarray:
    """Star: every agent listens to ``centre``, plus self-loops.

    Quasi-strongly connected with the single centre ``centre``; not strongly connected for
    ``n > 1`` (the centre listens to nobody else). ``undirected=True`` also lets the centre
    listen to everybody (symmetric, strongly connected).
    """
    n, weight, A = _family_start(n, weight)
    centre = check_count(centre, "centre", minimum=0, upper=n)
    A[:, centre] = weight
    if undirected:
        A[centre, :] = weight
    return A


GRAPH_FAMILIES: dict[str, Callable[..., np.ndarray]] = {
    "complete": complete_graph,
    "cycle": cycle_graph,
    "path": path_graph,
    "star": star_graph,
}
"""Deterministic families by name: ``GRAPH_FAMILIES[name](n, weight=..., undirected=...)``."""


# ----------------------------------------------------------------------------------------------
# Switching signals
# ----------------------------------------------------------------------------------------------


def _check_times(times, name: str) -> np.ndarray:
    """Finite, strictly increasing 1-D times (possibly empty), as a float array."""
    t = as_float_array(times, name)
    if t.size == 0:
        return np.zeros(0)
    if t.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array of times, got shape {t.shape}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ValueError(
            f"{name} must be strictly increasing, but {name}[{k}] = {float(t[k])!r} <= "
            f"{name}[{k - 1}] = {float(t[k - 1])!r}"
        )
    return t


def _check_query_times(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if np.any(np.isnan(t)):
        raise ValueError(f"t must be a time (or array of times) without NaN, got {t.tolist()!r}")
    return t


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


def _min_gap(times: np.ndarray) -> float:
    return float(np.min(np.diff(times))) if times.size >= 2 else float("inf")


@dataclasses.dataclass(frozen=True, eq=False)
class AgentSwitchingSignal:
    """The neighbourhood signal sigma^i(t) of one agent: a piecewise-constant, right-continuous row.

    The row ``a_i(t) = [a_i1(t), ..., a_in(t)]`` (weights of the agents that ``agent`` listens
    to) is ``initial_row`` for ``t < times[0]`` and ``rows[k]`` on ``[times[k], times[k+1])``
    (the last one for all ``t >= times[-1]``). Every row has a self-loop ``a_ii > 0``.

    Attributes:
        agent: the index i of the agent (0-based).
        initial_row: ``(n,)`` weights before the first switch.
        times: ``(m,)`` switching times tau^i_k, finite, strictly increasing (may be empty).
        rows: ``(m, n)`` weights after each switch.
    """

    agent: int
    initial_row: np.ndarray
    times: np.ndarray
    rows: np.ndarray

    def __post_init__(self):
        initial_row = as_float_array(self.initial_row, "initial_row")
        if initial_row.ndim != 1 or initial_row.size == 0:
            raise ValueError(
                f"initial_row must be a 1-D row of n weights, got shape {initial_row.shape}"
            )
        n = initial_row.size
        agent = check_count(self.agent, "agent", minimum=0, upper=n)
        times = _check_times(self.times, "times")
        rows = as_float_array(self.rows, "rows")
        if rows.size == 0 and times.size == 0:
            rows = np.zeros((0, n))
        if rows.shape != (times.size, n):
            raise ValueError(
                f"rows must have shape (len(times), n) = ({times.size}, {n}), got shape "
                f"{rows.shape}"
            )
        table = np.vstack([initial_row, rows])
        if np.any(table < 0):
            k, j = np.argwhere(table < 0)[0]
            where = "initial_row" if k == 0 else f"rows[{k - 1}]"
            raise ValueError(
                f"{where} must have non-negative weights, but entry {j} is {float(table[k, j])!r}"
            )
        if np.any(table[:, agent] <= 0):
            k = int(np.flatnonzero(table[:, agent] <= 0)[0])
            where = "initial_row" if k == 0 else f"rows[{k - 1}]"
            raise ValueError(
                f"{where} must have a self-loop a_ii > 0 at entry {agent} (agent {agent}), "
                f"got {float(table[k, agent])!r}"
            )
        object.__setattr__(self, "agent", agent)
        object.__setattr__(self, "initial_row", _readonly(initial_row))
        object.__setattr__(self, "times", _readonly(times))
        object.__setattr__(self, "rows", _readonly(rows))

    @property
    def num_agents(self) -> int:
        return int(self.initial_row.size)

    def dwell_time(self) -> float:
        """The smallest gap between consecutive switching times (inf with fewer than 2)."""
        return _min_gap(self.times)

    def check_dwell_time(self, tau_D: float) -> float:
        """Raise unless consecutive switches are at least ``tau_D`` apart; return the dwell time.

        Gaps shorter than ``tau_D`` by a relative ``DWELL_TIME_RTOL`` or less (rounding of
        times such as ``k * 0.1``) are accepted.
        """
        tau_D = check_positive(tau_D, "tau_D")
        gaps = np.diff(self.times)
        short = gaps < tau_D * (1.0 - DWELL_TIME_RTOL)
        if np.any(short):
            k = int(np.flatnonzero(short)[0])
            raise ValueError(
                f"agent {self.agent} violates the dwell time tau_D = {tau_D!r}: switches at "
                f"times[{k}] = {float(self.times[k])!r} and "
                f"times[{k + 1}] = {float(self.times[k + 1])!r} "
                f"are only {float(gaps[k])!r} apart"
            )
        return self.dwell_time()

    def row_at(self, t) -> np.ndarray:
        """The row active at ``t`` (right-continuous): ``(n,)``, or ``(*t.shape, n)`` for arrays."""
        t = _check_query_times(t)
        index = np.searchsorted(self.times, t, side="right")
        table = np.vstack([self.initial_row, self.rows])
        return table[index]


@dataclasses.dataclass(frozen=True, eq=False)
class SwitchingSchedule:
    """The graph signal sigma(t): a piecewise-constant, right-continuous adjacency matrix.

    ``A(t) = initial_adjacency`` for ``t < switching_times[0]`` and ``adjacencies[k]`` on
    ``[switching_times[k], switching_times[k+1])`` (the last one for all later t). Every matrix
    passes :func:`check_adjacency` (self-loops required).

    Attributes:
        initial_adjacency: ``(n, n)``.
        switching_times: ``(m,)`` finite, strictly increasing (may be empty: a fixed graph).
        adjacencies: ``(m, n, n)``.
        period: the spacing of the switching times when they are uniform (set by
            :meth:`periodic`), else None; validated against the times.
    """

    initial_adjacency: np.ndarray
    switching_times: np.ndarray
    adjacencies: np.ndarray
    period: float | None = None

    def __post_init__(self):
        A0 = check_adjacency(self.initial_adjacency, name="initial_adjacency")
        n = A0.shape[0]
        times = _check_times(self.switching_times, "switching_times")
        adjacencies = as_float_array(self.adjacencies, "adjacencies")
        if adjacencies.size == 0 and times.size == 0:
            adjacencies = np.zeros((0, n, n))
        if adjacencies.shape != (times.size, n, n):
            raise ValueError(
                "adjacencies must have shape (len(switching_times), n, n) = "
                f"({times.size}, {n}, {n}) to match initial_adjacency, got shape "
                f"{adjacencies.shape}"
            )
        for k in range(times.size):
            check_adjacency(adjacencies[k], n, name=f"adjacencies[{k}]")
        period = self.period
        if period is not None:
            period = check_positive(period, "period")
            steps = np.diff(times)
            if steps.size and not np.allclose(steps, period, rtol=1e-9, atol=0.0):
                k = int(np.argmax(np.abs(steps - period)))
                raise ValueError(
                    f"period = {period!r} but switching_times are not uniformly spaced by it: "
                    f"switching_times[{k + 1}] - switching_times[{k}] = {float(steps[k])!r}"
                )
        object.__setattr__(self, "initial_adjacency", _readonly(A0))
        object.__setattr__(self, "switching_times", _readonly(times))
        object.__setattr__(self, "adjacencies", _readonly(adjacencies))
        object.__setattr__(self, "period", period)

    # --- constructors ---------------------------------------------------------------------

    @classmethod
    def fixed(cls, A) -> SwitchingSchedule:
        """A schedule that never switches."""
        A = check_adjacency(A)
        n = A.shape[0]
        return cls(A, np.zeros(0), np.zeros((0, n, n)))

    @classmethod
    def periodic(cls, adjacencies, period: float, start: float | None = None) -> SwitchingSchedule:
        """Switch through ``adjacencies = [A_0, A_1, ..., A_K]`` at uniformly spaced times.

        ``A_0`` is the initial graph; ``A_k`` (k >= 1) holds from ``start + (k - 1) period``,
        i.e. ``switching_times[k'] = start + k' period`` for ``k' = 0..K-1``, computed by
        multiplication (no accumulated rounding). With the default ``start = period``, ``A_k``
        holds on ``[k period, (k + 1) period)``.
        """
        stack = as_float_array(adjacencies, "adjacencies")
        if stack.ndim != 3 or stack.shape[0] == 0:
            raise ValueError(
                "adjacencies must be a non-empty sequence of (n, n) matrices of one size, got "
                f"an array of shape {stack.shape}"
            )
        period = check_positive(period, "period")
        start = period if start is None else float(start)
        if not np.isfinite(start):
            raise ValueError(f"start must be a finite time, got {start!r}")
        times = start + np.arange(stack.shape[0] - 1) * period
        return cls(stack[0], times, stack[1:], period=period)

    @classmethod
    def from_agent_signals(cls, signals: Sequence[AgentSwitchingSignal]) -> SwitchingSchedule:
        """Combine the agents' signals sigma^i into the graph signal sigma (Section 2.5).

        ``signals`` holds one :class:`AgentSwitchingSignal` per agent 0..n-1 (any order). The
        switching times are the union of the agents' times; simultaneous switches (equal
        times) merge into one event. Row i of ``A(t)`` is ``signals[i].row_at(t)``.
        """
        signals = list(signals)
        if not signals or not all(isinstance(s, AgentSwitchingSignal) for s in signals):
            raise ValueError(
                "signals must be a non-empty sequence of AgentSwitchingSignal, got "
                f"{[type(s).__name__ for s in signals]}"
            )
        n = len(signals)
        sizes = [s.num_agents for s in signals]
        if any(size != n for size in sizes):
            raise ValueError(
                f"each of the {n} signals must have rows of length {n}, got lengths {sizes}"
            )
        agents = sorted(s.agent for s in signals)
        if agents != list(range(n)):
            raise ValueError(
                f"signals must hold exactly one signal per agent 0..{n - 1}, got agents {agents}"
            )
        signals.sort(key=lambda s: s.agent)
        times = np.unique(np.concatenate([s.times for s in signals]))
        A0 = np.stack([s.initial_row for s in signals])
        adjacencies = np.stack([s.row_at(times) for s in signals], axis=1)  # (m, n, n)
        return cls(A0, times, adjacencies)

    # --- queries --------------------------------------------------------------------------

    @property
    def num_agents(self) -> int:
        return int(self.initial_adjacency.shape[0])

    @property
    def num_switches(self) -> int:
        return int(self.switching_times.size)

    def graph_index_at(self, t):
        """Index of the graph active at ``t``: 0 = initial, k = ``adjacencies[k - 1]``.

        Right-continuous: at ``t = switching_times[k]`` the index is ``k + 1``. Int for a
        scalar ``t``, int array for an array.
        """
        t = _check_query_times(t)
        index = np.searchsorted(self.switching_times, t, side="right")
        return int(index) if index.ndim == 0 else index

    def adjacency_at(self, t) -> np.ndarray:
        """``A(t)`` (right-continuous): ``(n, n)``, or ``(*t.shape, n, n)`` for an array ``t``."""
        index = np.asarray(self.graph_index_at(t))
        n = self.num_agents
        if index.ndim == 0:
            return np.array(self.initial_adjacency if index == 0 else self.adjacencies[index - 1])
        out = np.empty((*index.shape, n, n))
        after = index > 0
        out[~after] = self.initial_adjacency
        out[after] = self.adjacencies[index[after] - 1]
        return out

    def _graphs(self, first: int, last: int) -> np.ndarray:
        """Graphs with indices ``first..last`` (inclusive) as an array ``(last-first+1, n, n)``."""
        parts = []
        if first == 0:
            parts.append(self.initial_adjacency[None])
            first = 1
        if last >= first:
            parts.append(self.adjacencies[first - 1 : last])
        return np.concatenate(parts)

    def union_over(self, t1: float, t2: float) -> np.ndarray:
        """The union graph ``G([t1, t2))``: entrywise max of the graphs active on ``[t1, t2)``.

        ``t1 < t2``; ``t2`` may be ``inf``.
        """
        t1, t2 = float(t1), float(t2)
        if np.isnan(t1) or np.isnan(t2) or not t1 < t2:
            raise ValueError(f"union_over needs t1 < t2, got t1 = {t1!r}, t2 = {t2!r}")
        first = self.graph_index_at(t1)
        last = int(np.searchsorted(self.switching_times, t2, side="left"))  # switches < t2
        return self._graphs(first, last).max(axis=0)

    def first_disconnected_window(
        self,
        window: float,
        kind: str = "quasi_strong",
        until: float | None = None,
        *,
        start: float = 0.0,
    ) -> float | None:
        """The first ``t in [start, until]`` whose union over ``[t, t + window)`` is not
        (quasi-) strongly connected, or None. See :meth:`is_uniformly_connected`."""
        window = check_positive(window, "window")
        check_choice(kind, _CONNECTIVITY_KINDS, "kind")
        start = float(start)
        if not np.isfinite(start):
            raise ValueError(f"start must be a finite time, got {start!r}")
        times = self.switching_times
        if until is None:
            until = max(start, float(times[-1])) if times.size else start
        until = float(until)
        if np.isnan(until) or until < start:
            raise ValueError(f"until must be a time >= start = {start!r}, got {until!r}")
        inside = times[(times > start) & (times <= until)]
        window_starts = np.concatenate([[start], inside])
        firsts = np.searchsorted(times, window_starts, side="right")
        lasts = np.searchsorted(times, window_starts + window, side="left")
        for t, first, last in zip(window_starts, firsts, lasts, strict=True):
            if not _is_connected(self._graphs(int(first), int(last)).max(axis=0), kind):
                return float(t)
        return None

    def is_uniformly_connected(
        self,
        window: float,
        kind: str = "quasi_strong",
        until: float | None = None,
        *,
        start: float = 0.0,
    ) -> bool:
        """True iff the union graph over ``[t, t + window)`` is connected for all t in
        ``[start, until]``.

        ``kind`` is ``"quasi_strong"`` or ``"strong"``; this is the paper's uniform
        (quasi-) strong connectivity with ``T^sigma = window``. ``until`` defaults to the last
        switching time (or ``start``), which covers all ``t >= start``: after the last switch
        every window's union is the last graph, the same as the window starting at that switch.
        The last graph holds forever, so a finite schedule whose last graph is not connected
        fails by default; pass ``until = horizon - window`` to check only windows that end
        before a simulation horizon.

        Why finitely many windows suffice: let ``s_0 = start < s_1 < ... `` be ``start`` and the
        switching times in ``(start, until]``. For ``t in [s_k, s_{k+1})`` the graph active at
        ``s_k`` is still active at ``t``, and every graph active somewhere in
        ``[s_k, s_k + window)`` is active in ``[t, t + window)`` too (the window starting later
        ends later, and no switch lies in ``(s_k, t]``). So
        ``G([s_k, s_k + window)) ⊆ G([t, t + window))``; adding edges preserves (quasi-) strong
        connectivity, so the minimal unions are those of windows starting at ``s_k``, and
        checking them is necessary and sufficient.
        """
        return self.first_disconnected_window(window, kind, until, start=start) is None

    def dwell_time(self) -> float:
        """The smallest gap between consecutive switching times of sigma (inf with < 2 switches).

        May be much smaller than the agents' dwell times (the paper notes sigma has no positive
        lower bound in general).
        """
        return _min_gap(self.switching_times)

    def agent_signals(self) -> list[AgentSwitchingSignal]:
        """Decompose into per-agent signals sigma^i (the inverse of :meth:`from_agent_signals`).

        Agent i switches exactly at the switching times where row i of the adjacency changes
        (the discontinuities of sigma^i); events that leave row i unchanged are dropped.
        """
        table = self._graphs(0, self.num_switches)  # (m + 1, n, n)
        signals = []
        for i in range(self.num_agents):
            rows = table[:, i, :]
            changed = np.any(rows[1:] != rows[:-1], axis=1)
            signals.append(
                AgentSwitchingSignal(i, rows[0], self.switching_times[changed], rows[1:][changed])
            )
        return signals


def random_switching_schedule(
    n: int,
    rng,
    period: float,
    horizon: float,
    density: float | None = None,
    mean_degree: float | None = None,
) -> SwitchingSchedule:
    """Switching among random quasi-strongly connected graphs, as in the paper's experiments.

    A new :func:`random_quasi_strongly_connected` graph (same ``density`` / ``mean_degree``)
    takes over at every ``k * period`` with ``0 < k * period < horizon`` (the paper switches at
    10 Hz: ``period = 0.1``); the first one holds on ``[.., period)``. Memory
    ``O(horizon / period * n^2)``.
    """
    n = check_count(n, "n")
    rng = _as_generator(rng)
    period = check_positive(period, "period")
    horizon = check_positive(horizon, "horizon")
    num_switches = int(np.ceil(horizon / period)) - 1
    # Drop a last switch that rounding put at (or within 1e-9 period of) the horizon.
    while num_switches > 0 and num_switches * period >= horizon - 1e-9 * period:
        num_switches -= 1
    graphs = np.stack(
        [
            random_quasi_strongly_connected(n, rng, density, mean_degree)
            for _ in range(num_switches + 1)
        ]
    )
    return SwitchingSchedule.periodic(graphs, period)
