"""Per-agent torque/force controller of the dynamic level: laws (18)-(20) on a fixed graph."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import LeafSystem

from .._checks import check_poses, check_shape
from ..dynamic_laws import DynamicLawSpec, check_inertia, check_masses, dynamic_wrench
from ..edges import EdgeList
from ..graphs import check_adjacency
from ..layout import unpack_poses

__all__ = ["TorqueForceController"]


class TorqueForceController(LeafSystem):
    """The body wrench ``[tau_i; f_i]`` of agent i from the pose and velocity buses.

    .. pydrake_system::

        name: TorqueForceController
        input_ports:
        - poses
        - velocities
        output_ports:
        - wrench

    ``poses`` is the pose bus (12 n, ``layout.pack_poses``), ``velocities`` the body-velocity
    bus (6 n, ``[omega_j; v_j]`` per agent in its body frame), ``wrench`` is ``[tau_i; f_i]``
    (6, body frame of agent i, N m and N). The law is ``dynamic_laws.dynamic_wrench(law, ...)``
    evaluated on agent i's own row of the fixed adjacency matrix (the paper's Section 7 uses
    time-invariant graphs), so it reads only the neighbours j in N_i. With ``formation`` (the
    desired poses ``G_j*``, ``(n, 4, 4)``) it is the formation version of the laws. The output
    has direct feedthrough from both inputs (a static law); the loop through a
    RigidBodyAgent is not algebraic because the agent's outputs depend on its state only.

    Args:
        agent_index: i, in ``[0, num_agents)``.
        num_agents: n.
        law: a :class:`~drake_consensus.dynamic_laws.DynamicLawSpec`.
        inertia: ``J_i (3, 3)``, or all agents' ``(n, 3, 3)`` (row i is used).
        mass: ``m_i``, or all agents' ``(n,)`` (entry i is used).
        adjacency: the fixed ``(n, n)`` adjacency matrix; ``a_ii > 0`` is required.
        formation: desired poses ``(n, 4, 4)``, or None for consensus.
    """

    def __init__(
        self,
        *,
        agent_index: int,
        num_agents: int,
        law: DynamicLawSpec,
        inertia,
        mass,
        adjacency,
        formation=None,
    ):
        super().__init__()
        if int(num_agents) != num_agents or num_agents < 1:
            raise ValueError(f"num_agents must be a positive integer, got {num_agents!r}")
        n = int(num_agents)
        if int(agent_index) != agent_index or not 0 <= agent_index < n:
            raise ValueError(f"agent_index must be an integer in [0, {n}), got {agent_index!r}")
        i = int(agent_index)
        if not isinstance(law, DynamicLawSpec):
            raise ValueError(f"law must be a DynamicLawSpec, got {law!r}")
        self._law = dataclasses.replace(law).validate()
        J = check_inertia(inertia, n)[i]
        m = check_masses(mass, n)[i]
        A = check_adjacency(adjacency, n, name="adjacency")
        edges = EdgeList.from_adjacency(A, receivers=[i])
        self._i = i
        self._n = n
        self._agents = edges.agents()
        # Re-index the edges to the agents of row i so the law touches only them.
        local = {int(a): k for k, a in enumerate(self._agents)}
        self._edges = EdgeList.from_adjacency(
            A[np.ix_(self._agents, self._agents)], receivers=[local[i]], check=False
        )
        self._local_i = local[i]
        k = self._agents.size
        self._J = np.broadcast_to(J, (k, 3, 3)).copy()
        self._m = np.full(k, float(m))
        self._G_star = None
        if formation is not None:
            G_star = check_poses(formation, "formation")
            check_shape(G_star, (n, 4, 4), "formation")
            self._G_star = G_star[self._agents].copy()
        self._poses = self.DeclareVectorInputPort("poses", 12 * n)
        self._velocities = self.DeclareVectorInputPort("velocities", 6 * n)
        self._wrench = self.DeclareVectorOutputPort("wrench", 6, self._CalcWrench)

    @property
    def neighbours(self) -> np.ndarray:
        """Indices of the agents this controller reads (N_i, including i)."""
        return self._agents.copy()

    def _CalcWrench(self, context, output):
        G = unpack_poses(self._poses.Eval(context), self._n)[self._agents]
        xi = np.asarray(self._velocities.Eval(context)).reshape(self._n, 6)[self._agents]
        wrench = dynamic_wrench(
            self._law,
            G,
            xi[:, :3],
            xi[:, 3:],
            self._edges,
            self._J,
            self._m,
            self._G_star,
            check=False,
        )
        output.SetFromVector(wrench[self._local_i])
