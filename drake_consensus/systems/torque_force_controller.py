"""Per-agent torque/force controller of the dynamic level: laws (18)-(20) on a fixed graph."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .._checks import check_count, check_instance
from ..dynamic_laws import DynamicLawSpec, check_inertia, check_masses, dynamic_wrench
from ..edges import EdgeList
from ..graphs import check_adjacency
from ..guards import check_finite_output, system_label
from ..laws import check_formation
from ..layout import POSE_SIZE, TWIST_SIZE, WRENCH_SIZE, unpack_poses
from ..scalars import is_object_array, zeros_like_scalars
from .scalar_types import SCALAR_TYPES

__all__ = ["TorqueForceController", "TorqueForceController_"]


@TemplateSystem.define("TorqueForceController_", T_list=SCALAR_TYPES)
def TorqueForceController_(T):
    """``TorqueForceController_[T]``: agent i's laws (18)-(20) for the scalar type ``T``."""

    class Impl(LeafSystem_[T]):
        """The body wrench ``[tau_i; f_i]`` of agent i from the pose and velocity buses.

        .. pydrake_system::

            name: TorqueForceController
            input_ports:
            - poses
            - velocities
            output_ports:
            - wrench

        - ``poses`` (12 n): the pose bus (:func:`drake_consensus.layout.pack_poses`), ``G_j`` of
          every agent.
        - ``velocities`` (6 n): the body-velocity bus, ``[omega_j; v_j]`` per agent in its body
          frame F_j (rad/s, m/s).
        - ``wrench`` (6): ``[tau_i; f_i]`` in the body frame F_i (N m, N).

        The law is ``dynamic_laws.dynamic_wrench(law, ...)`` evaluated on the edges into agent i
        of the fixed adjacency matrix (:meth:`~drake_consensus.edges.EdgeList.neighbourhood`; the
        paper's Section 7 uses time-invariant graphs), renumbered into the agents it reads
        (:meth:`~drake_consensus.edges.EdgeList.compacted`), so each evaluation reads only i and
        its neighbours j in N_i, O(deg_i). With ``formation`` (the desired poses ``G_j*``,
        ``(n, 4, 4)``) it is the formation version of the laws. The output has direct
        feedthrough from both inputs (a static law); the loop through a RigidBodyAgent is not
        algebraic because the agent's outputs depend on its state only.

        Scalar types: a ``TemplateSystem`` (``TorqueForceController_[T]``); the float system is
        ``TorqueForceController``.

        Args:
            agent_index: i, in ``[0, num_agents)``.
            num_agents: n >= 1.
            law: a :class:`~drake_consensus.dynamic_laws.DynamicLawSpec` (validated here; a copy
                is kept).
            inertia: ``J_i (3, 3)`` (kg m^2, body frame), or all agents' ``(n, 3, 3)`` (row i is
                used).
            mass: ``m_i`` (kg), or all agents' ``(n,)`` (entry i is used).
            adjacency: the fixed ``(n, n)`` adjacency matrix; ``a_ii > 0`` is required.
            formation: desired poses ``(n, 4, 4)``, or None for consensus.
        """

        def _construct(
            self,
            *,
            agent_index: int,
            num_agents: int,
            law: DynamicLawSpec,
            inertia,
            mass,
            adjacency,
            formation=None,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            n = check_count(num_agents, "num_agents")
            i = check_count(agent_index, "agent_index", minimum=0, upper=n)
            self._law = dataclasses.replace(check_instance(law, DynamicLawSpec, "law")).validate()
            J = check_inertia(inertia, n)[i]
            m = check_masses(mass, n)[i]
            A = check_adjacency(adjacency, n, name="adjacency")
            G_star = check_formation(formation, n)
            # Kept for _construct_copy (scalar conversion).
            self._init = dict(inertia=J, mass=m, adjacency=A, formation=G_star)
            hood = EdgeList.from_adjacency(A, check=False).neighbourhood(i)
            self._i = i
            self._n = n
            self._agents = hood.agents()
            # The edges renumbered into the agents of row i, so the law touches only them.
            self._edges = hood.compacted()
            self._local_i = int(np.searchsorted(self._agents, i))
            k = self._agents.size
            self._J = np.broadcast_to(J, (k, 3, 3)).copy()
            self._m = np.full(k, float(m))
            self._G_star = None if G_star is None else G_star[self._agents]
            self._poses = self.DeclareVectorInputPort(name="poses", size=POSE_SIZE * n)
            self._velocities = self.DeclareVectorInputPort(name="velocities", size=TWIST_SIZE * n)
            self._wrench = self.DeclareVectorOutputPort(
                name="wrench", size=WRENCH_SIZE, calc=self._CalcWrench
            )

        def _construct_copy(self, other, converter=None):
            # inertia and mass are agent i's; as (1, ...) arrays they are "row 0 of one agent",
            # so they are passed for all n agents.
            n = other._n
            Impl._construct(
                self,
                agent_index=other._i,
                num_agents=n,
                law=other._law,
                inertia=np.broadcast_to(other._init["inertia"], (n, 3, 3)),
                mass=np.full(n, float(other._init["mass"])),
                adjacency=other._init["adjacency"],
                formation=other._init["formation"],
                converter=converter,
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
        def law(self) -> DynamicLawSpec:
            """A copy of the (validated) law."""
            return dataclasses.replace(self._law)

        @property
        def neighbours(self) -> np.ndarray:
            """Indices of the agents this controller reads (N_i, including i)."""
            return self._agents.copy()

        def get_poses_input_port(self):
            """The ``poses`` input port (12 n)."""
            return self._poses

        def get_velocities_input_port(self):
            """The ``velocities`` input port (6 n)."""
            return self._velocities

        def get_wrench_output_port(self):
            """The ``wrench`` output port (6)."""
            return self._wrench

        def _CalcWrench(self, context, output):
            # Only the rows of the agents the law reads are unpacked, O(deg_i).
            rows = self._poses.Eval(context).reshape(self._n, POSE_SIZE)[self._agents]
            G = _unpack_rows(rows)
            xi = self._velocities.Eval(context).reshape(self._n, TWIST_SIZE)[self._agents]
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
            check_finite_output(  # a non-finite wrench names the block, agent, time and input
                wrench[self._local_i],
                block=system_label(self),
                time_s=context.get_time(),
                inputs=lambda: self._poses.Eval(context).reshape(self._n, POSE_SIZE),
                agents=[self._i],
            )
            output.SetFromVector(wrench[self._local_i])

    return Impl


def _unpack_rows(rows: np.ndarray) -> np.ndarray:
    """Poses ``(k, 4, 4)`` of packed rows ``(k, 12)``: ``layout.unpack_poses`` for floats, the
    same layout for object (AutoDiffXd) rows."""
    if not is_object_array(rows):
        return unpack_poses(rows, rows.shape[0])
    G = zeros_like_scalars((rows.shape[0], 4, 4), rows)
    G[:, :3, :3] = rows[:, :9].reshape(-1, 3, 3)
    G[:, :3, 3] = rows[:, 9:]
    G[:, 3, 3] = 1.0
    return G


TorqueForceController = TorqueForceController_[None]
"""The float torque/force controller; see :func:`TorqueForceController_`."""
TorqueForceController.__doc__ = TorqueForceController_[float].__doc__
