"""Sparse topology for large swarms: the graph travels as an edge list, not an n^2 vector.

The dense pair (``SwitchingTopology`` -> ``adjacency`` port of ``n * n`` entries ->
``SwarmConsensusController``) costs ``O(n^2)`` memory and work per switch: 800 MB per graph at
n = 10^4. Here the graph signal is a :class:`~drake_consensus.sparse_graphs.SparseSchedule`
and the port carries the :class:`~drake_consensus.edges.EdgeList` itself (an abstract-valued
port), so memory and the cost of a switch grow with the edges.

* :class:`SparseSwitchingTopology`: abstract output ``edges``; discrete state the index of the
  current graph, switched by one-shot timed events at exactly the switching times (so an
  integration step never crosses a switch, as with ``SwitchingTopology``).
* :class:`SparseSwarmConsensusController`: inputs ``poses`` (12 n) and ``edges``; output
  ``twists`` (6 n) = ``laws.evaluate_law_packed`` over the current edge list, the same kernel
  and numbers as ``SwarmConsensusController`` on the same graph.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from .. import laws
from .._checks import check_count, check_poses
from ..edges import EdgeList
from ..instants import opening_time, switch_index
from ..layout import POSE_SIZE, TWIST_SIZE
from ..sparse_graphs import SparseSchedule

__all__ = ["SparseSwarmConsensusController", "SparseSwitchingTopology"]

_NEVER_AGAIN = 1e9
"""Period (s) of the one-shot switching events (``inf`` aborts on drake 1.58)."""


class SparseSwitchingTopology(LeafSystem):
    """Outputs the :class:`EdgeList` of a :class:`SparseSchedule` at the current time.

    .. pydrake_system::

        name: SparseSwitchingTopology
        output_ports:
        - edges

    ``edges`` (abstract, an ``EdgeList``) depends on the discrete state only, so consumers'
    caches are invalidated at switches only. State: the index k of the current graph (0
    before ``t_0``, k + 1 on ``[t_k, t_{k+1})``), set by an initialization event and by one
    timed event at the opening of each switching time (``instants.opening_time``, as
    ``SwitchingTopology``: every reader at ``t_k``, a log sample included, sees the new graph).

    Args:
        schedule: a :class:`SparseSchedule`.
    """

    def __init__(self, *, schedule: SparseSchedule):
        super().__init__()
        if not isinstance(schedule, SparseSchedule):
            raise ValueError(
                "schedule must be a sparse_graphs.SparseSchedule, got "
                f"{type(schedule).__name__}: {schedule!r:.200}"
            )
        self._schedule = schedule
        self._times = schedule.switching_times
        self._state_index = self.DeclareDiscreteState(BasicVector([0.0]))
        self._edges_port = self.DeclareAbstractOutputPort(
            "edges",
            alloc=lambda: AbstractValue.Make(schedule.edge_lists[0]),
            calc=self._CalcEdges,
            prerequisites_of_calc={self.discrete_state_ticket(self._state_index)},
        )
        self.DeclareInitializationDiscreteUpdateEvent(update=self._Initialize)
        # At the opening of each switching instant, as SwitchingTopology (instants.py).
        for t_k in self._times[self._times > 0]:
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=_NEVER_AGAIN,
                offset_sec=opening_time(float(t_k)),
                update=lambda context, state: self._set(
                    state, switch_index(self._times, context.get_time())
                ),
            )

    @property
    def num_agents(self) -> int:
        """n."""
        return self._schedule.num_agents

    def get_edges_output_port(self):
        """The ``edges`` output port (abstract ``EdgeList``)."""
        return self._edges_port

    def _index(self, context) -> int:
        return int(context.get_discrete_state(self._state_index).GetAtIndex(0))

    def _set(self, discrete_state, index: int) -> None:
        discrete_state.get_mutable_vector(self._state_index).SetAtIndex(0, float(index))

    def _Initialize(self, context, discrete_state) -> None:
        self._set(discrete_state, switch_index(self._times, context.get_time()))

    def _CalcEdges(self, context, value) -> None:
        value.set_value(self._schedule.edge_lists[self._index(context)])


class SparseSwarmConsensusController(LeafSystem):
    """All agents' kinematic consensus (or formation) laws over an ``edges`` input.

    .. pydrake_system::

        name: SparseSwarmConsensusController
        input_ports:
        - poses
        - edges
        output_ports:
        - twists

    Inputs ``poses`` (12 n, ``[R_i.ravel(), T_i]``) and ``edges`` (abstract ``EdgeList`` of n
    agents, e.g. from :class:`SparseSwitchingTopology`). Output ``twists`` (6 n): the body
    twists ``[omega_i; v_i]`` (body frame) of ``laws.evaluate_law_packed(law, poses, edges,
    formation)``. O(n + |E|) per evaluation; no n^2 data anywhere.

    Args:
        num_agents: n >= 1.
        law: a ``laws.LawSpec``.
        formation: optional ``(n, 4, 4)`` desired poses ``G_i*``.
    """

    def __init__(self, *, num_agents, law, formation=None):
        super().__init__()
        self.num_agents = n = check_count(num_agents, "num_agents")
        if not isinstance(law, laws.LawSpec):
            raise ValueError(f"law must be a laws.LawSpec, got {type(law).__name__}: {law!r}")
        self._law = dataclasses.replace(law).validate()
        self._G_star = None
        if formation is not None:
            G_star = check_poses(formation, "formation")
            if G_star.shape != (n, 4, 4):
                raise ValueError(
                    f"formation must have shape ({n}, 4, 4) (one desired pose per agent), got "
                    f"{G_star.shape}"
                )
            self._G_star = G_star.copy()
        self._poses = self.DeclareVectorInputPort(name="poses", size=POSE_SIZE * n)
        self._edges = self.DeclareAbstractInputPort(
            "edges", AbstractValue.Make(EdgeList.from_adjacency(np.eye(1)))
        )
        self._twists = self.DeclareVectorOutputPort(
            name="twists",
            size=TWIST_SIZE * n,
            calc=self._CalcTwists,
            prerequisites_of_calc={self._poses.ticket(), self._edges.ticket()},
        )

    def get_poses_input_port(self):
        """The ``poses`` input port (12 n)."""
        return self._poses

    def get_edges_input_port(self):
        """The ``edges`` input port (abstract ``EdgeList``)."""
        return self._edges

    def get_twists_output_port(self):
        """The ``twists`` output port (6 n)."""
        return self._twists

    def _CalcTwists(self, context, output) -> None:
        edges = self._edges.Eval(context)
        if not isinstance(edges, EdgeList) or edges.num_agents != self.num_agents:
            raise ValueError(
                f"the edges input must be an EdgeList of {self.num_agents} agents, got "
                f"{edges!r:.200}"
            )
        xi = laws.evaluate_law_packed(self._law, self._poses.Eval(context), edges, self._G_star)
        output.SetFromVector(xi.ravel())
