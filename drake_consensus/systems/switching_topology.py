"""The switching graph signal sigma(t) as a Drake source: A(t) switched at the instants t_k."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from ..graphs import SwitchingSchedule
from ..instants import opening_period, opening_time, switch_index

__all__ = ["SwitchingTopology"]

_NEVER_AGAIN = 1e9
"""Period (s) of the one-shot switching events: huge but finite (``inf`` aborts on drake 1.58)."""

_PERIODIC_TIME_TOLERANCE = 1e-12
"""Relative mismatch allowed between the schedule's times and Drake's ``offset + k period``."""


class SwitchingTopology(LeafSystem):
    """Outputs the adjacency ``A(t)`` of a :class:`~drake_consensus.graphs.SwitchingSchedule`.

    .. pydrake_system::

        name: SwitchingTopology
        output_ports:
        - adjacency

    - ``adjacency`` (n * n): ``A(t).ravel()`` (row-major; rows are receivers). It depends on
      the discrete state only (no inputs, no time dependence), so consumers' caches (the
      controllers' edge lists) are invalidated only when the graph index changes.

    State (discrete, one entry): the index of the current graph among the schedule's graphs
    (0: the initial graph, k + 1: the graph from ``t_k`` on), so a switch writes one number
    instead of copying an ``(n, n)`` matrix. ``A(t)`` is piecewise constant and
    right-continuous (docs/conventions.md, "Switching"): ``A(t) = adjacencies[k]`` on
    ``[t_k, t_{k+1})`` with ``t_k = switching_times[k]``.

    Switching at the instant: the index is set by a discrete update at the **opening** of
    each switching instant, ``t_k (1 - 1e-12)`` (:mod:`drake_consensus.instants`), strictly
    before every floating-point representation of ``t_k`` that other blocks' events may have
    (Drake computes periodic event times as ``offset + k period``, which rounds nominally equal
    instants differently). So every reader at ``t_k`` (a log sample, a sampled agent's
    update, a sampler, the integration from ``t_k`` on) sees ``A(t_k)``, whatever the order
    Drake happens to process it in, and an integration step ends at the opening (Drake's
    ``Simulator`` documentation: a step never passes the next timed event). The handler
    recovers the index from its event time with
    :func:`~drake_consensus.instants.switch_index` (switching times within the instant
    tolerance of it count as reached, so nominally equal switching times of several agents
    switch together) and reports ``EventStatus.DidNothing()`` when the index is unchanged.
    The events are

    - when ``schedule.period`` is set (:meth:`SwitchingSchedule.periodic`) and the times equal
      ``offset + k period`` to rounding: one periodic event at the openings
      (:func:`~drake_consensus.instants.opening_period`); after the last switch it keeps
      firing but does nothing;
    - otherwise one periodic event per switching time, with offset ``opening_time(t_k)`` and
      a huge finite period (1e9 s).

    Initial graph: the model (default) value is ``A(0)``, the graph active at ``t = 0``, so
    switching times ``<= 0`` are folded into it and the graph is right at ``Initialize()``
    already. An initialization event sets ``A(t_0)`` for the context's start time ``t_0``, so
    simulations that start at ``t_0 != 0`` are right too.

    The schedule's matrices are copied and kept read-only.

    Args:
        schedule: a :class:`~drake_consensus.graphs.SwitchingSchedule` (validated on its
            construction).
    """

    def __init__(self, *, schedule: SwitchingSchedule):
        super().__init__()
        if not isinstance(schedule, SwitchingSchedule):
            raise ValueError(
                "schedule must be a graphs.SwitchingSchedule, got "
                f"{type(schedule).__name__}: {schedule!r}"
            )
        n = schedule.num_agents
        self._n = n
        self._times = np.array(schedule.switching_times, dtype=float)
        # _graphs[0] is the initial graph, _graphs[k + 1] the graph from t_k on.
        self._graphs = np.concatenate(
            [np.asarray(schedule.initial_adjacency, float)[None], schedule.adjacencies]
        )
        self._times.setflags(write=False)
        self._graphs.setflags(write=False)
        self._period = schedule.period

        self._state_index = self.DeclareDiscreteState(
            BasicVector([float(self._graph_index_at(0.0))])
        )
        self._adjacency_port = self.DeclareVectorOutputPort(
            name="adjacency",
            size=n * n,
            calc=self._CalcAdjacency,
            prerequisites_of_calc={self.discrete_state_ticket(self._state_index)},
        )
        self.DeclareInitializationDiscreteUpdateEvent(update=self._Initialize)

        # Events only for t_k > 0 (Drake's periodic events need offset >= 0; t_k <= 0 are
        # folded into the initial graph).
        first = int(np.searchsorted(self._times, 0.0, side="right"))
        future = self._times[first:]
        self._uses_periodic_event = False
        if future.size and self._period is not None:
            drake_times = future[0] + np.arange(future.size) * self._period
            scale = max(1.0, float(np.abs(future).max()))
            if np.all(np.abs(drake_times - future) <= _PERIODIC_TIME_TOLERANCE * scale):
                self._uses_periodic_event = True
                period, offset = opening_period(float(self._period), float(future[0]))
                self.DeclarePeriodicDiscreteUpdateEvent(
                    period_sec=period, offset_sec=offset, update=self._Switch
                )
        if not self._uses_periodic_event:
            for t_k in future:
                self.DeclarePeriodicDiscreteUpdateEvent(
                    period_sec=_NEVER_AGAIN,
                    offset_sec=opening_time(float(t_k)),
                    update=self._Switch,
                )

    @classmethod
    def Fixed(cls, A) -> SwitchingTopology:
        """A topology that never switches: ``SwitchingSchedule.fixed(A)``."""
        return cls(schedule=SwitchingSchedule.fixed(A))

    @property
    def num_agents(self) -> int:
        """n."""
        return self._n

    @property
    def switching_times(self) -> np.ndarray:
        """The schedule's switching times ``(m,)`` (read-only; those ``<= 0`` act at t = 0)."""
        return self._times

    @property
    def uses_periodic_event(self) -> bool:
        """True if the switches are driven by one periodic event (uniform schedules)."""
        return self._uses_periodic_event

    def get_adjacency_output_port(self):
        """The ``adjacency`` output port (n * n)."""
        return self._adjacency_port

    def GetAdjacency(self, context) -> np.ndarray:
        """A copy of the current ``(n, n)`` adjacency in this system's ``context``."""
        return self._graphs[self._current_index(context)].copy()

    def GetGraphIndex(self, context) -> int:
        """The index of the current graph (0: initial, k + 1: from ``switching_times[k]``)."""
        return self._current_index(context)

    def _graph_index_at(self, t: float) -> int:
        """0 before the first switch, k + 1 on ``[t_k, t_{k+1})`` (right-continuous, tolerant)."""
        return switch_index(self._times, t)

    def _current_index(self, context) -> int:
        return int(context.get_discrete_state(self._state_index).GetAtIndex(0))

    def _set(self, discrete_state, index: int) -> None:
        discrete_state.get_mutable_vector(self._state_index).SetAtIndex(0, float(index))

    def _CalcAdjacency(self, context, output) -> None:
        output.SetFromVector(self._graphs[self._current_index(context)].ravel())

    def _Initialize(self, context, discrete_state) -> None:
        self._set(discrete_state, self._graph_index_at(context.get_time()))

    def _Switch(self, context, discrete_state):
        index = self._graph_index_at(context.get_time())
        if index == self._current_index(context):
            return EventStatus.DidNothing()  # past the last switch, or switched already
        self._set(discrete_state, index)
        return EventStatus.Succeeded()
