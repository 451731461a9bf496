"""The kinematic consensus / formation controller of one agent: laws (9)-(14) over row i of A."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from .. import laws
from .._checks import check_count, check_instance, check_weights
from ..edges import EdgeList
from ..layout import POSE_SIZE, TWIST_SIZE, unpack_adjacency

__all__ = ["ConsensusController"]


class ConsensusController(LeafSystem):
    """The body twist of agent i from a kinematic law over its neighbours ``N_i(t)``.

    .. pydrake_system::

        name: ConsensusController
        input_ports:
        - poses
        - adjacency
        output_ports:
        - twist

    - ``poses`` (12 n): the measured pose bus (:func:`drake_consensus.layout.pack_poses`); the
      rotation blocks may be noisy matrices that are not rotations (see :mod:`~drake_consensus.laws`
      for how each law treats them).
    - ``adjacency`` (n * n): the current graph ``A(t).ravel()`` (rows are receivers,
      ``a_ij > 0`` iff i uses information from j), e.g. from :class:`SwitchingTopology`.
    - ``twist`` (6): ``xi_i = [omega_i; v_i]`` in the body frame F_i, i.e. row i of
      ``laws.evaluate_law(law, G, edges.neighbourhood(i), G_star)``, the law over the edges
      ``(i, j)`` of row i of ``A`` (:meth:`~drake_consensus.edges.EdgeList.neighbourhood`):
      the law (9), (10), (11)-(14) or a custom law selected by ``law`` (see
      :class:`drake_consensus.laws.LawSpec`). It depends directly on both inputs.

    With ``formation = G_star (n, 4, 4)`` (the desired poses G_i*) the law is applied to the
    formation coordinates ``G~_j = G_j G_j*^-1`` and its twist mapped back, so the agents
    converge to the formation ``G_i^-1 G_j -> G_i*^-1 G_j*`` (paper, Section 3.2).

    Cost: the edge list of row i is derived in a cache entry whose only prerequisite is the
    ``adjacency`` input, so it is re-derived only when the graph changes (at switching events
    of a :class:`SwitchingTopology`); each evaluation of ``twist`` then reads only the poses
    of agent i and its neighbours from the bus, O(deg_i). Feed ``adjacency`` from a
    :class:`SwitchingTopology` (also for a fixed graph: ``SwitchingTopology.Fixed(A)``): Drake's
    ``ConstantVectorSource`` declares its output with the default prerequisites (time, state,
    ...), so its value counts as changed at every step and the edge list would be re-derived
    at every evaluation (correct, but slower).

    Args:
        agent_index: i, in ``0..num_agents-1``.
        num_agents: n >= 1.
        law: a :class:`~drake_consensus.laws.LawSpec` (validated here; a copy is kept).
        formation: ``(n, 4, 4)`` desired poses in SE(3), or None for consensus.
    """

    def __init__(
        self,
        *,
        agent_index: int,
        num_agents: int,
        law: laws.LawSpec,
        formation=None,
    ):
        super().__init__()
        n = check_count(num_agents, "num_agents")
        i = check_count(agent_index, "agent_index", minimum=0, upper=n)
        self._law = dataclasses.replace(check_instance(law, laws.LawSpec, "law")).validate()
        self._G_star = laws.check_formation(formation, n)
        self._n = n
        self._i = i

        self._poses_port = self.DeclareVectorInputPort(name="poses", size=POSE_SIZE * n)
        self._adjacency_port = self.DeclareVectorInputPort(name="adjacency", size=n * n)
        self._neighbourhood = self.DeclareCacheEntry(
            description=f"edges into agent {i} (row {i} of the adjacency)",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(self._derive_neighbourhood(np.eye(n))),
                calc=self._CalcNeighbourhood,
            ),
            prerequisites_of_calc={self._adjacency_port.ticket()},
        )
        self._twist_port = self.DeclareVectorOutputPort(
            name="twist",
            size=TWIST_SIZE,
            calc=self._CalcTwist,
            prerequisites_of_calc={self._poses_port.ticket(), self._neighbourhood.ticket()},
        )

    @property
    def agent_index(self) -> int:
        """i."""
        return self._i

    @property
    def num_agents(self) -> int:
        """n."""
        return self._n

    @property
    def law(self) -> laws.LawSpec:
        """A copy of the law."""
        return dataclasses.replace(self._law)

    @property
    def formation(self) -> np.ndarray | None:
        """The desired poses ``G_star (n, 4, 4)`` (read-only), or None."""
        return self._G_star

    def get_poses_input_port(self):
        """The ``poses`` input port (12 n)."""
        return self._poses_port

    def get_adjacency_input_port(self):
        """The ``adjacency`` input port (n * n)."""
        return self._adjacency_port

    def get_twist_output_port(self):
        """The ``twist`` output port (6)."""
        return self._twist_port

    def _derive_neighbourhood(self, A: np.ndarray) -> EdgeList:
        return EdgeList.from_adjacency(A, check=False).neighbourhood(self._i)

    def _CalcNeighbourhood(self, context, value) -> None:
        A = check_weights(
            unpack_adjacency(self._adjacency_port.Eval(context), self._n), "adjacency input"
        )
        value.set_value(self._derive_neighbourhood(A))

    def _CalcTwist(self, context, output) -> None:
        edges = self._neighbourhood.Eval(context)
        if edges.num_edges == 0:
            output.SetFromVector(np.zeros(TWIST_SIZE))
            return
        # The bus is read in place; the law touches only agent i and its senders, O(deg_i).
        xi = laws.evaluate_law_packed(
            self._law, self._poses_port.Eval(context), edges, self._G_star
        )
        output.SetFromVector(xi[self._i])
