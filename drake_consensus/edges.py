"""Edge lists of adjacency matrices: the O(|E|) form in which every law is evaluated.

An edge ``e`` is the pair ``(receivers[e], senders[e]) = (i, j)`` with weight ``a_ij > 0``:
agent i uses information from agent j (docs/conventions.md). Edges are sorted by receiver
(CSR order), so per-receiver sums are ``np.add.reduceat`` over contiguous slices;
:meth:`EdgeList.neighbourhood` restricts a list to the edges into one agent (what a per-agent
controller evaluates).

An EdgeList is immutable (it holds read-only copies of its arrays): everything derived from it
that the laws need on every evaluation (the agent set, the receivers' and senders' positions in
it, the reduction slices, the first edge of each receiver) is computed once, on first use, and
kept on the instance. Controllers cache their EdgeList in a Drake cache entry that is
re-derived only when the adjacency input changes, so this work happens once per graph switch,
not once per derivative evaluation.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ._checks import as_float_array, check_count

__all__ = ["EdgeList"]


def _check_indices(indices, n: int) -> np.ndarray:
    """``indices`` (an int or a sequence of ints) as a flat int array of agents in ``[0, n)``."""
    array = np.asarray(indices).ravel()
    if array.size == 0:
        return np.zeros(0, dtype=int)
    if array.dtype.kind == "f" and np.all(np.isfinite(array) & (array == np.round(array))):
        array = array.astype(int)
    if array.dtype.kind not in "iu":
        raise ValueError(f"receivers must be integer agent indices, got {indices!r}")
    if array.min() < 0 or array.max() >= n:
        raise ValueError(f"receivers must be agent indices in [0, {n}), got {indices!r}")
    return array


_INT = np.dtype(int)
_FLOAT = np.dtype(float)


def _is_frozen(array, dtype: np.dtype) -> bool:
    """A read-only ndarray of ``dtype`` that owns its data (nobody can change it in place)."""
    if not isinstance(array, np.ndarray) or array.dtype != dtype:
        return False
    flags = array.flags
    return flags.owndata and not flags.writeable


@dataclasses.dataclass(frozen=True, eq=False)
class EdgeList:
    """The edges of an adjacency matrix, sorted by receiver.

    Attributes:
        num_agents: n.
        receivers: ``(m,)`` int, the i of each edge (non-decreasing).
        senders: ``(m,)`` int, the j of each edge.
        weights: ``(m,)`` float, ``a_ij > 0``.
        row_starts: ``(n + 1,)`` int, edges of receiver i are ``row_starts[i]:row_starts[i+1]``.
        covers_all_agents: True if every agent ``0..n-1`` appears in some edge
            (``agents() == arange(n)``); derived on construction.

    The arrays are stored as read-only copies; the derived data (:meth:`agents`,
    :attr:`positions`, :attr:`first_edges`, the reduction slices) are computed once.
    """

    num_agents: int
    receivers: np.ndarray
    senders: np.ndarray
    weights: np.ndarray
    row_starts: np.ndarray

    def __post_init__(self):
        for name, dtype in (
            ("receivers", _INT),
            ("senders", _INT),
            ("weights", _FLOAT),
            ("row_starts", _INT),
        ):
            array = getattr(self, name)
            if not _is_frozen(array, dtype):
                array = np.array(array, dtype=dtype)  # a copy: the caller's array stays free
                array.flags.writeable = False
                object.__setattr__(self, name, array)
        # Derived data every law evaluation needs, computed once here (O(n + m), no sort).
        present = np.zeros(self.num_agents, dtype=bool)
        present[self.receivers] = True
        present[self.senders] = True
        agents = np.flatnonzero(present)
        agents.flags.writeable = False
        object.__setattr__(self, "_agents", agents)
        object.__setattr__(self, "covers_all_agents", bool(agents.size == self.num_agents))
        row_starts = self.row_starts
        nonempty = row_starts[1:] > row_starts[:-1]
        every_row = bool(self.receivers.size > 0 and nonempty.all())
        rows = np.flatnonzero(nonempty)  # the receivers, sorted
        starts = row_starts[:-1] if every_row else row_starts[rows]
        object.__setattr__(self, "_reduction", (rows, starts, every_row))

    @classmethod
    def from_adjacency(cls, A, receivers=None, *, check: bool = True) -> EdgeList:
        """Edges of ``A (n, n)``; with ``receivers`` (indices), only the rows of those agents.

        ``check`` validates ``A`` as an adjacency matrix (square, finite, non-negative); set it
        to False only for matrices already checked.
        """
        if check:
            A = as_float_array(A, "A")
            if A.ndim != 2 or A.shape[0] != A.shape[1]:
                raise ValueError(f"A must be a square (n, n) adjacency matrix, got shape {A.shape}")
            if np.any(A < 0):
                i, j = np.argwhere(A < 0)[0]
                raise ValueError(
                    f"A must have non-negative weights, but A[{i}, {j}] = {float(A[i, j])!r}"
                )
        else:
            A = np.asarray(A, dtype=float)
        n = A.shape[0]
        if receivers is None:
            rows, cols = np.nonzero(A > 0)
        else:
            selected = np.zeros(n, dtype=bool)
            selected[_check_indices(receivers, n)] = True
            rows, cols = np.nonzero((A > 0) & selected[:, None])
        rows, cols = rows.copy(), cols.copy()  # own their data (nonzero returns views)
        weights = A[rows, cols]
        row_starts = np.searchsorted(rows, np.arange(n + 1))
        for array in (rows, cols, weights, row_starts):
            array.flags.writeable = False  # fresh and frozen: __post_init__ keeps them
        return cls(n, rows, cols, weights, row_starts)

    @property
    def num_edges(self) -> int:
        return int(self.receivers.size)

    def sum_by_receiver(self, values: np.ndarray) -> np.ndarray:
        """``out[i] = sum of values[e] over the edges e with receivers[e] == i``.

        ``values (m, ...)`` -> ``(n, ...)``; rows of agents without edges are zero. Each row is
        summed in edge order (``np.add.reduceat`` over the receiver's slice), so a receiver's
        row does not depend on the other receivers' edges, bit for bit. The fast path of the
        laws: only the leading axis is checked (O(1)), not the values.
        """
        values = self._check_values(values)
        rows, starts, every_row = self._reduction
        if every_row:  # every agent receives an edge (always, with the self-loops)
            return np.add.reduceat(values, starts, axis=0)
        out = np.zeros((self.num_agents, *values.shape[1:]), dtype=values.dtype)
        if self.num_edges:
            out[rows] = np.add.reduceat(values, starts, axis=0)
        return out

    def weighted_sum(self, values: np.ndarray) -> np.ndarray:
        """``out[i] = sum_j a_ij values[e]`` for per-edge ``values (m, ...)``."""
        values = self._check_values(values)
        w = self.weights.reshape((-1,) + (1,) * (values.ndim - 1))
        return self.sum_by_receiver(w * values)

    def _check_values(self, values) -> np.ndarray:
        """``values`` as an array with one entry per edge on its leading axis (O(1) check)."""
        values = np.asarray(values)
        if values.ndim == 0 or values.shape[0] != self.num_edges:
            raise ValueError(
                f"values must have one entry per edge on the leading axis ({self.num_edges} "
                f"edges), got shape {values.shape}"
            )
        return values

    def neighbourhood(self, i) -> EdgeList:
        """The edges into agent ``i`` only: ``(i, j)`` for ``j in N_i``, in the same numbering.

        An EdgeList of the same ``num_agents`` n whose only receiver is ``i`` (row i of the
        adjacency), in the same edge order, so a law evaluated over it gives row ``i`` of the
        law over all edges, bit for bit, and touches only ``i`` and its senders (O(deg_i)).
        ``i`` is an agent index in ``[0, n)``.
        """
        n = self.num_agents
        i = check_count(i, "i", minimum=0, upper=n)
        start, stop = int(self.row_starts[i]), int(self.row_starts[i + 1])
        row_starts = np.zeros(n + 1, dtype=int)
        row_starts[i + 1 :] = stop - start
        return EdgeList(
            n,
            self.receivers[start:stop],
            self.senders[start:stop],
            self.weights[start:stop],
            row_starts,
        )

    def compacted(self) -> EdgeList:
        """These edges renumbered into :meth:`agents`: agent ``k`` of the result is
        ``agents()[k]``.

        An EdgeList of ``len(agents())`` agents, every one of which appears in an edge, with the
        edges in the same order: data of the agents in the list only, ``X[agents()]``, can be
        passed to a computation that needs every row (the per-agent controllers of the dynamic
        level use it so that their cost is O(deg_i)).
        """
        r, s = self.positions
        k = int(self._agents.size)
        return EdgeList(k, r, s, self.weights, np.searchsorted(r, np.arange(k + 1)))

    def degrees(self) -> np.ndarray:
        """Row sums ``d_i = sum_j a_ij`` ``(n,)`` (the D of the Laplacian D - A)."""
        return self.sum_by_receiver(self.weights)

    def agents(self) -> np.ndarray:
        """Sorted indices of the agents that appear in some edge (as receiver or sender).

        Derived on construction (a read-only array).
        """
        return self._agents

    @functools.cached_property
    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """``(r, s)``: positions of ``receivers`` and ``senders`` in :meth:`agents` (memoized).

        ``agents()[r] == receivers`` and ``agents()[s] == senders``: the edges renumbered into
        the compacted agent set, so that data of the agents in the list only, ``X[agents()]``,
        can be indexed per edge.
        """
        agents = self._agents
        r = np.searchsorted(agents, self.receivers)
        s = np.searchsorted(agents, self.senders)
        r.flags.writeable = False
        s.flags.writeable = False
        return r, s

    @functools.cached_property
    def first_edges(self) -> tuple[np.ndarray, np.ndarray]:
        """``(receivers, first)``: the agents with at least one edge (sorted) and the index of
        the first edge of each (memoized)."""
        rec = self.receivers
        first = np.flatnonzero(np.concatenate([[True], rec[1:] != rec[:-1]])) if rec.size else rec
        return rec[first], first

    def to_adjacency(self) -> np.ndarray:
        """The dense ``(n, n)`` adjacency matrix of these edges."""
        A = np.zeros((self.num_agents, self.num_agents))
        A[self.receivers, self.senders] = self.weights
        return A
