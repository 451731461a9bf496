"""The switching graph signal sigma(t) as a Drake source: A(t) switched exactly at t_k."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from ..graphs import SwitchingSchedule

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
      the discrete state only (no inputs, no time dependence), so consumers' caches are
      invalidated only at switching events.

    State (discrete, one entry): the index k of the current graph among the schedule's graphs
    (0: the initial graph, k + 1: the graph from ``t_k`` on), so a switch writes one number
    instead of copying an ``(n, n)`` matrix. ``A(t)`` is piecewise constant and
    right-continuous (docs/conventions.md, "Switching"): ``A(t) = adjacencies[k]`` on
    ``[t_k, t_{k+1})`` with ``t_k = switching_times[k]``.

    Exact switching: the graph changes in a discrete-update event at exactly ``t_k``, so
    the simulator ends an integration step at ``t_k`` and integrates from ``t_k`` on with the
    new graph (Drake's ``Simulator`` documentation: a step never passes the next timed event,
    and timed events are handled before the step that starts at their time). The events are

    - when ``schedule.period`` is set (:meth:`SwitchingSchedule.periodic`) and the times equal
      Drake's sample times ``offset + k period`` to rounding: one periodic event with that
      period and offset, the graph index recovered from the time as
      ``round((t - offset) / period)`` (after the last switch the event keeps firing but
      reports ``EventStatus.DidNothing()``, so the state and the consumers' caches are left
      alone);
    - otherwise one periodic event per switching time, with offset ``t_k`` and a huge finite
      period (1e9 s).

    Drake's semantics at ``t_k``: the handler sees the pre-switch context, so a log sample
    taken exactly at ``t_k`` shows the **old** graph; everything evaluated after the event
    (the integration from ``t_k`` on, the next log sample) sees the new one.

    Initial graph: the model (default) value is ``A(0)``, the graph active at ``t = 0``, so
    switching times ``<= 0`` are folded into it and the graph is right at ``Initialize()``
    already (a switching time at exactly 0 still has its event, which fires at the first
    ``AdvanceTo`` and sets the same graph). An initialization event sets ``A(t_0)`` for the
    context's start time ``t_0``, so simulations that start at ``t_0 != 0`` are right too.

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

        # Events only for t_k >= 0 (Drake's periodic events need offset >= 0).
        first = int(np.searchsorted(self._times, 0.0, side="left"))
        future = self._times[first:]
        self._uses_periodic_event = False
        if future.size and self._period is not None:
            drake_times = future[0] + np.arange(future.size) * self._period
            scale = max(1.0, float(np.abs(future).max()))
            if np.all(np.abs(drake_times - future) <= _PERIODIC_TIME_TOLERANCE * scale):
                self._uses_periodic_event = True
                self._first_event = first
                self.DeclarePeriodicDiscreteUpdateEvent(
                    period_sec=float(self._period),
                    offset_sec=float(future[0]),
                    update=self._SwitchPeriodic,
                )
        if not self._uses_periodic_event:
            for k in range(first, self._times.size):
                self.DeclarePeriodicDiscreteUpdateEvent(
                    period_sec=_NEVER_AGAIN,
                    offset_sec=float(self._times[k]),
                    update=lambda context, state, k=k: self._set(state, k + 1),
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

    def _graph_index_at(self, t: float) -> int:
        """0 before the first switch, k + 1 on ``[t_k, t_{k+1})`` (right-continuous)."""
        return int(np.searchsorted(self._times, t, side="right"))

    def _current_index(self, context) -> int:
        return int(context.get_discrete_state(self._state_index).GetAtIndex(0))

    def _set(self, discrete_state, index: int) -> None:
        discrete_state.get_mutable_vector(self._state_index).SetAtIndex(0, float(index))

    def _CalcAdjacency(self, context, output) -> None:
        output.SetFromVector(self._graphs[self._current_index(context)].ravel())

    def _Initialize(self, context, discrete_state) -> None:
        self._set(discrete_state, self._graph_index_at(context.get_time()))

    def _SwitchPeriodic(self, context, state) -> None:
        offset = self._times[self._first_event]
        k = self._first_event + round(float(context.get_time() - offset) / self._period)
        if not 0 <= k < self._times.size:
            return EventStatus.DidNothing()  # past the last switch: the graph stays
        self._set(state, k + 1)
        return EventStatus.Succeeded()
