"""The kinematic consensus / formation controller of one agent: laws (9)-(14) over row i of A."""

from __future__ import annotations

import dataclasses
import operator

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from .. import laws
from .._checks import check_agents, check_poses, check_weights
from ..edges import EdgeList
from ..layout import POSE_SIZE, unpack_adjacency

__all__ = ["ConsensusController"]


def _check_index(value, name: str) -> int:
    """An integer that is not a bool."""
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    try:
        return int(operator.index(value))
    except TypeError as error:
        raise ValueError(f"{name} must be an integer, got {value!r}") from error


@dataclasses.dataclass(frozen=True, eq=False)
class _Neighbourhood:
    """Row i of the adjacency in local numbering: the data the law needs, O(deg_i).

    ``agents`` are the global indices the law reads (agent i first, then its other senders in
    increasing order), ``edges`` the edges of row i renumbered into ``0..len(agents)-1``,
    ``receiver`` the local index of agent i and ``G_star`` the desired poses of ``agents``
    (or None).
    """

    agents: np.ndarray
    edges: EdgeList
    receiver: int
    G_star: np.ndarray | None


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
      ``laws.evaluate_law(law, G, edges_i, G_star)`` where ``edges_i`` are the edges
      ``(i, j)`` of row i of ``A``: the law (9), (10) or (11)-(14) selected by ``law``
      (see :class:`drake_consensus.laws.LawSpec`). It depends directly on both inputs.

    With ``formation = G_star (n, 4, 4)`` (the desired poses G_i*) the law is applied to the
    formation coordinates ``G~_j = G_j G_j*^-1`` and its twist mapped back, so the agents
    converge to the formation ``G_i^-1 G_j -> G_i*^-1 G_j*`` (paper, Section 3.2).

    Cost: the edge list of row i is derived in a cache entry whose only prerequisite is the
    ``adjacency`` input, so it is re-derived only when the graph changes (at switching events
    of a :class:`SwitchingTopology`); each evaluation of ``twist`` then unpacks only the poses
    of agent i and its neighbours, O(deg_i). Feed ``adjacency`` from a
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
        n = _check_index(num_agents, "num_agents")
        if n < 1:
            raise ValueError(f"num_agents must be an integer >= 1, got {num_agents!r}")
        i = _check_index(agent_index, "agent_index")
        if not 0 <= i < n:
            raise ValueError(
                f"agent_index must be in 0..{n - 1} (num_agents = {n}), got {agent_index!r}"
            )
        if not isinstance(law, laws.LawSpec):
            raise ValueError(f"law must be a laws.LawSpec, got {type(law).__name__}: {law!r}")
        self._law = dataclasses.replace(law).validate()
        if formation is None:
            self._G_star = None
        else:
            G_star = check_poses(formation, "formation")
            if G_star.ndim != 3:
                raise ValueError(
                    f"formation must have shape (num_agents, 4, 4) = ({n}, 4, 4), "
                    f"got shape {G_star.shape}"
                )
            check_agents(G_star, n, "formation")
            self._G_star = G_star.copy()
            self._G_star.setflags(write=False)
        self._n = n
        self._i = i

        self._poses_port = self.DeclareVectorInputPort(name="poses", size=POSE_SIZE * n)
        self._adjacency_port = self.DeclareVectorInputPort(name="adjacency", size=n * n)
        self._neighbourhood = self.DeclareCacheEntry(
            description=f"edges of row {i} of the adjacency",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(self._derive_neighbourhood(np.eye(n))),
                calc=self._CalcNeighbourhood,
            ),
            prerequisites_of_calc={self._adjacency_port.ticket()},
        )
        self._twist_port = self.DeclareVectorOutputPort(
            name="twist",
            size=6,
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

    def _derive_neighbourhood(self, A: np.ndarray) -> _Neighbourhood:
        i = self._i
        row = EdgeList.from_adjacency(A, receivers=[i])
        senders = row.senders
        # Local numbering: agent i, then the senders other than i (sorted).
        others = senders[senders != i]
        agents = np.concatenate([[i], others]).astype(int)
        local = np.empty(self._n, dtype=int)
        local[agents] = np.arange(agents.size)
        m = row.num_edges
        edges = EdgeList(
            num_agents=int(agents.size),
            receivers=np.zeros(m, dtype=int),
            senders=local[senders],
            weights=row.weights.copy(),
            row_starts=np.array([0] + [m] * agents.size, dtype=int),
        )
        G_star = None if self._G_star is None else self._G_star[agents]
        return _Neighbourhood(agents=agents, edges=edges, receiver=0, G_star=G_star)

    def _CalcNeighbourhood(self, context, value) -> None:
        A = check_weights(
            unpack_adjacency(self._adjacency_port.Eval(context), self._n), "adjacency input"
        )
        value.set_value(self._derive_neighbourhood(A))

    def _CalcTwist(self, context, output) -> None:
        hood = self._neighbourhood.Eval(context)
        if hood.edges.num_edges == 0:
            output.SetFromVector(np.zeros(6))
            return
        bus = self._poses_port.Eval(context).reshape(self._n, POSE_SIZE)
        rows = bus.take(hood.agents, axis=0)  # O(deg_i): only the agents the law reads
        xi = laws.evaluate_law_packed(self._law, rows, hood.edges, hood.G_star)
        output.SetFromVector(xi[hood.receiver])
