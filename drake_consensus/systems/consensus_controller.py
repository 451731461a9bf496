"""The kinematic consensus / formation controller of one agent: laws (9)-(14) over row i of A.

Both kinematic controllers (this one and ``swarm.SwarmConsensusController``) are
``pydrake.systems.scalar_conversion.TemplateSystem`` s: ``ConsensusController_[T]`` for ``T`` in
float and AutoDiffXd, with ``ConsensusController = ConsensusController_[None]`` the
float system, so ``ToAutoDiffXd()`` and Drake's ``Linearize`` work on their diagrams. The law is
differentiated with respect to the poses; the graph (the ``adjacency`` input) enters through its
values only (a fixed graph is a parameter of the linearization, see
:mod:`drake_consensus.analysis`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from .. import laws
from .._checks import check_count, check_instance, check_weights
from ..edges import EdgeList
from ..guards import check_finite_output, system_label
from ..layout import POSE_SIZE, TWIST_SIZE, unpack_adjacency
from ..scalars import value_array
from .scalar_types import SCALAR_TYPES

__all__ = [
    "ConsensusController",
    "ConsensusController_",
    "KinematicLawController",
    "KinematicLawController_",
]


@TemplateSystem.define("KinematicLawController_", T_list=SCALAR_TYPES)
def KinematicLawController_(T):
    """``KinematicLawController_[T]``: the controllers' shared input side for scalar type ``T``."""

    class Impl(LeafSystem_[T]):
        """The input side both kinematic controllers share (:class:`ConsensusController`, one
        agent, and ``swarm.SwarmConsensusController``, all agents).

        Declares the input ports ``poses`` (12 n, the measured pose bus) and ``adjacency``
        (n * n, ``A(t).ravel()``, rows are receivers), keeps a validated copy of the law and the
        read-only formation, and holds the :class:`~drake_consensus.edges.EdgeList` the law is
        evaluated over in a cache entry whose only prerequisite is the ``adjacency`` input: it
        is re-derived (checked: finite, ``a_ij >= 0``) only when the graph changes, counted in
        :attr:`num_edge_list_derivations`. Subclasses choose the edges (:meth:`_derive_edges`)
        and declare the output port. For ``T`` AutoDiffXd the edges are derived from the values
        of ``adjacency`` (the graph is not differentiated).

        Args:
            num_agents: n >= 1.
            law: a :class:`~drake_consensus.laws.LawSpec` (validated here; a copy is kept).
            formation: ``(n, 4, 4)`` desired poses ``G_i*`` in SE(3), or None for consensus.
            description: the cache entry's description.
        """

        def _construct(self, *, num_agents: int, law, formation, description: str, converter=None):
            LeafSystem_[T].__init__(self, converter)
            n = check_count(num_agents, "num_agents")
            self._n = n
            self._law = dataclasses.replace(check_instance(law, laws.LawSpec, "law")).validate()
            self._G_star = laws.check_formation(formation, n)
            self._description = description
            # The constructor's keywords (validated): a converted copy is constructed with them.
            self._arguments = dict(num_agents=n, law=self._law, formation=self._G_star)
            self.num_edge_list_derivations = 0
            self._poses_port = self.DeclareVectorInputPort(name="poses", size=POSE_SIZE * n)
            self._adjacency_port = self.DeclareVectorInputPort(name="adjacency", size=n * n)
            self._edge_list = self.DeclareCacheEntry(
                description=description,
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(self._derive_edges(np.eye(n))),
                    calc=self._CalcEdgeList,
                ),
                prerequisites_of_calc={self._adjacency_port.ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, **other._arguments, description=other._description, converter=converter
            )

        @property
        def num_agents(self) -> int:
            """n."""
            return self._n

        @property
        def law(self) -> laws.LawSpec:
            """A copy of the (validated) law."""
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

        def EvalEdgeList(self, context) -> EdgeList:
            """The cached :class:`~drake_consensus.edges.EdgeList` of the current ``adjacency``."""
            return self._edge_list.Eval(context)

        def _derive_edges(self, A: np.ndarray) -> EdgeList:
            """The edges the law is evaluated over, of a checked adjacency ``A (n, n)``."""
            return EdgeList.from_adjacency(A, check=False)

        def _CalcEdgeList(self, context, value) -> None:
            A = check_weights(
                unpack_adjacency(value_array(self._adjacency_port.Eval(context)), self._n),
                "adjacency input",
            )
            self.num_edge_list_derivations += 1
            value.set_value(self._derive_edges(A))

        def _EvalTwists(self, context) -> np.ndarray:
            """``laws.evaluate_law_packed`` of the law over the cached edges, ``(n, 6)``."""
            return laws.evaluate_law_packed(
                self._law,
                self._poses_port.Eval(context),
                self._edge_list.Eval(context),
                self._G_star,
            )

        def _CheckFinite(self, context, twists, agents=None) -> None:
            """Raise ``guards.NonFiniteError`` naming the block, the agent, the time and the
            non-finite input pose when the float ``twists`` have a non-finite entry."""
            if T is not float:  # AutoDiffXd (Linearize): the values are the float system's
                return
            check_finite_output(
                twists,
                block=system_label(self),
                time_s=context.get_time(),
                inputs=lambda: value_array(self._poses_port.Eval(context)).reshape(
                    self._n, POSE_SIZE
                ),
                agents=agents,
            )

    return Impl


KinematicLawController = KinematicLawController_[None]
"""The float input side of the kinematic controllers; see :func:`KinematicLawController_`."""
KinematicLawController.__doc__ = KinematicLawController_[float].__doc__


@TemplateSystem.define("ConsensusController_", T_list=SCALAR_TYPES)
def ConsensusController_(T):
    """``ConsensusController_[T]``: one agent's kinematic law for the scalar type ``T``."""

    class Impl(KinematicLawController_[T]):
        """The body twist of agent i from a kinematic law over its neighbours ``N_i(t)``.

        .. pydrake_system::

            name: ConsensusController
            input_ports:
            - poses
            - adjacency
            output_ports:
            - twist

        - ``poses`` (12 n): the measured pose bus (:func:`drake_consensus.layout.pack_poses`);
          the rotation blocks may be noisy matrices that are not rotations (see
          :mod:`~drake_consensus.laws` for how each law treats them).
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
        ``adjacency`` input, so it is re-derived only when the graph changes (at switching
        events of a :class:`SwitchingTopology`); each evaluation of ``twist`` then reads only
        the poses of agent i and its neighbours from the bus, O(deg_i). Feed ``adjacency`` from
        a :class:`SwitchingTopology` (also for a fixed graph: ``SwitchingTopology.Fixed(A)``):
        Drake's ``ConstantVectorSource`` declares its output with the default prerequisites
        (time, state, ...), so its value counts as changed at every step and the edge list would
        be re-derived at every evaluation (correct, but slower; the linearization's closed loop
        uses it, since it must have no abstract state).

        Scalar types: a ``TemplateSystem`` (``ConsensusController_[T]``); the float system is
        ``ConsensusController``.

        Args:
            agent_index: i, in ``0..num_agents-1``.
            num_agents: n >= 1.
            law: a :class:`~drake_consensus.laws.LawSpec` (validated here; a copy is kept).
            formation: ``(n, 4, 4)`` desired poses in SE(3), or None for consensus.
        """

        def _construct(
            self,
            *,
            agent_index: int,
            num_agents: int,
            law: laws.LawSpec,
            formation=None,
            converter=None,
        ):
            n = check_count(num_agents, "num_agents")
            i = check_count(agent_index, "agent_index", minimum=0, upper=n)
            KinematicLawController_[T].__init__(
                self,
                num_agents=n,
                law=law,
                formation=formation,
                description=f"edges into agent {i} (row {i} of the adjacency)",
                converter=converter,
            )
            self._i = i
            self._arguments["agent_index"] = i
            self._twist_port = self.DeclareVectorOutputPort(
                name="twist",
                size=TWIST_SIZE,
                calc=self._CalcTwist,
                prerequisites_of_calc={self._poses_port.ticket(), self._edge_list.ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, **other._arguments, converter=converter)

        @property
        def agent_index(self) -> int:
            """i."""
            return self._i

        def get_twist_output_port(self):
            """The ``twist`` output port (6)."""
            return self._twist_port

        def _derive_edges(self, A: np.ndarray) -> EdgeList:
            return EdgeList.from_adjacency(A, check=False).neighbourhood(self._i)

        def _CalcTwist(self, context, output) -> None:
            if self._edge_list.Eval(context).num_edges == 0:
                output.SetFromVector(np.zeros(TWIST_SIZE))
                return
            # The bus is read in place; the law touches only agent i and its senders, O(deg_i).
            twist = self._EvalTwists(context)[self._i]
            self._CheckFinite(context, twist, agents=[self._i])
            output.SetFromVector(twist)

    return Impl


ConsensusController = ConsensusController_[None]
"""The float per-agent kinematic controller; see :func:`ConsensusController_`."""
ConsensusController.__doc__ = ConsensusController_[float].__doc__
