"""Vectorized ("swarm") form of the kinematic diagram: one leaf system for all agents.

The per-agent form (``KinematicAgent`` + ``ConsensusController`` per agent, gathered by a
``Multiplexer``) mirrors the paper's block diagram; the swarm form integrates the **same ODE**
with one plant for all agents' kinematics ``dG_i/dt = G_i xi_i^`` and one controller for all
agents' laws, both batched over the leading agent axis (docs/conventions.md). Selected in a
scenario with ``form: swarm``; the switching-topology and measurement blocks are shared.

* :class:`KinematicSwarm`: continuous state ``7 n`` = per agent ``[q_wxyz, T]`` in agent order,
  exactly the stacked states of ``n`` ``KinematicAgent`` blocks, with the same derivative
  function (``kinematic_agent.kinematic_state_derivative``, re-exported here, including the
  quaternion norm-stabilisation term; bit for bit the per-agent rows), so an integrator sees
  the identical state vector and derivative.
* :class:`SampledKinematicSwarm`: exact sampled-data plant, each agent holding the twist of
  each sample instant, ``G_i(t) = G_i[k] exp((t - t_k) xi_i[k]^)`` (the per-agent block's
  implementation, ``kinematic_agent.SampledKinematics``, for all agents).
* :class:`SwarmConsensusController`: ``laws.evaluate_law`` over the :class:`~edges.EdgeList`
  of the current graph (O(|E|)); the edge list lives in a Drake cache entry whose only
  prerequisite is the ``adjacency`` input port, so it is re-derived only when the graph
  switches.

``KinematicSwarm`` and ``SwarmConsensusController`` are ``TemplateSystem`` s
(``KinematicSwarm_[T]``, ``SwarmConsensusController_[T]``; the public names are the float
systems), so the swarm diagram of a fixed graph converts to AutoDiffXd for Drake's ``Linearize``
(:mod:`drake_consensus.analysis`).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .._checks import check_nonnegative, check_pose_stack, check_poses
from ..layout import POSE_SIZE, TWIST_SIZE, unpack_poses
from ..lie import rotation_to_quaternion
from ..scalars import value_array
from .consensus_controller import KinematicLawController_
from .kinematic_agent import (
    STATE_SIZE,
    SampledKinematics,
    kinematic_state_derivative,
    poses_from_kinematic_state,
)
from .scalar_types import SCALAR_TYPES

__all__ = [
    "KinematicSwarm",
    "KinematicSwarm_",
    "SampledKinematicSwarm",
    "SwarmConsensusController",
    "SwarmConsensusController_",
    "kinematic_state_derivative",
    "poses_from_kinematic_state",
]


def _check_initial_poses(initial_poses) -> np.ndarray:
    G = check_pose_stack(initial_poses, "initial_poses")
    if G.shape[0] == 0:
        raise ValueError(f"initial_poses must hold n >= 1 poses, got shape {G.shape}")
    return G


# -- leaf systems -----------------------------------------------------------------------------


@TemplateSystem.define("KinematicSwarm_", T_list=SCALAR_TYPES)
def KinematicSwarm_(T):
    """``KinematicSwarm_[T]``: all agents' kinematics for the scalar type ``T``."""

    class Impl(LeafSystem_[T]):
        """Kinematics ``dG_i/dt = G_i xi_i^`` of all ``n`` agents in one block.

        .. pydrake_system::

            name: KinematicSwarm
            input_ports:
            - twists
            output_ports:
            - poses

        Continuous state ``7 n``: per agent ``[q_wxyz, T]`` (``q`` the rotation ``R_WBi`` as a
        quaternion, ``T = p_WoBio_W``), agent 0 first: the stacked states of ``n``
        ``KinematicAgent`` blocks, with the same derivative (:func:`kinematic_state_derivative`,
        including the norm-stabilisation term ``lambda (1 - |q|^2) q``).
        Input ``twists`` (6 n): body twists ``[omega_i; v_i]`` (body frame, rad/s and m/s).
        Output ``poses`` (12 n): ``[R_i.ravel(), T_i]`` with ``R_i = R(q_i/|q_i|)``; depends on
        the state only (no direct feedthrough).

        Scalar types: a ``TemplateSystem`` (``KinematicSwarm_[T]``); the float system is
        ``KinematicSwarm``.

        Args:
            initial_poses: ``(n, 4, 4)`` poses ``G_i(0)`` in SE(3) (the default state).
            norm_stabilization: ``lambda`` (1/s) >= 0, as in ``KinematicAgent``.
        """

        def _construct(self, *, initial_poses, norm_stabilization: float = 1.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            G0 = _check_initial_poses(initial_poses)
            self.num_agents = n = G0.shape[0]
            self._lambda = check_nonnegative(norm_stabilization, "norm_stabilization")
            self._arguments = dict(initial_poses=G0, norm_stabilization=self._lambda)
            x0 = Impl._poses_to_state(G0)
            self.DeclareContinuousState(BasicVector(x0) if T is float else BasicVector_[T](x0))
            self._twists = self.DeclareVectorInputPort(name="twists", size=TWIST_SIZE * n)
            self._poses = self.DeclareVectorOutputPort(
                name="poses",
                size=POSE_SIZE * n,
                calc=self._CalcPoses,
                prerequisites_of_calc={self.xc_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, **other._arguments, converter=converter)

        def get_twists_input_port(self):
            """The ``twists`` input port (6 n)."""
            return self._twists

        def get_poses_output_port(self):
            """The ``poses`` output port (12 n)."""
            return self._poses

        @staticmethod
        def _poses_to_state(G: np.ndarray) -> np.ndarray:
            q = rotation_to_quaternion(G[:, :3, :3], check=False)
            return np.concatenate([q, G[:, :3, 3]], axis=1).ravel()

        def SetPoses(self, context, poses) -> None:
            """Set the state of ``context`` to the poses ``(n, 4, 4)`` (checked: SE(3))."""
            G = check_poses(poses, "poses")
            if G.shape != (self.num_agents, 4, 4):
                raise ValueError(
                    f"poses must have shape ({self.num_agents}, 4, 4) for this swarm, got {G.shape}"
                )
            context.SetContinuousState(Impl._poses_to_state(G))

        def GetPoses(self, context) -> np.ndarray:
            """The poses ``(n, 4, 4)`` in this system's ``context`` (rotations from ``q / |q|``;
            their float values for AutoDiffXd)."""
            x = value_array(context.get_continuous_state_vector().CopyToVector())
            return unpack_poses(poses_from_kinematic_state(x.reshape(-1, STATE_SIZE)).ravel())

        def _CalcPoses(self, context, output) -> None:
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(poses_from_kinematic_state(x.reshape(-1, STATE_SIZE)).ravel())

        def DoCalcTimeDerivatives(self, context, derivatives) -> None:
            x = context.get_continuous_state_vector().CopyToVector().reshape(-1, STATE_SIZE)
            xi = self._twists.Eval(context).reshape(-1, TWIST_SIZE)
            # The pose output is cached in this context (the controller has just read it).
            poses = self._poses.Eval(context).reshape(-1, POSE_SIZE)
            x_dot = kinematic_state_derivative(x, xi, self._lambda, poses)
            derivatives.get_mutable_vector().SetFromVector(x_dot.ravel())

    return Impl


KinematicSwarm = KinematicSwarm_[None]
"""The float swarm plant; see :func:`KinematicSwarm_`."""
KinematicSwarm.__doc__ = KinematicSwarm_[float].__doc__


class SampledKinematicSwarm(SampledKinematics):
    """Exact sampled-data kinematics of all agents: each holds the twist of each sample instant.

    .. pydrake_system::

        name: SampledKinematicSwarm
        input_ports:
        - twists
        output_ports:
        - poses
        - held_twists

    The ``n`` ``SampledKinematicAgent`` blocks in one: both are
    ``kinematic_agent.SampledKinematics`` (one implementation, bit for bit the per-agent
    rows), with the port names ``twists``, ``poses``, ``held_twists``. Output ``poses``
    (12 n): the exact solution with the held twists::

        G_i(t) = G_i[k] se3_exp(xi_i[k] (t - t_k))  on [t_k, t_{k+1}),  t_k = offset + k h,
        G_i[k + 1] = G_i[k] se3_exp(xi_i[k] h)

    (the paper's sampled experiments), exactly ``G_i[k]`` at the instant ``t_k`` (up to the
    instant tolerance of :mod:`drake_consensus.instants`) whether or not this block's own
    update at ``t_k`` has been handled; it depends on state and time, not on the input.
    Output ``held_twists`` (6 n): the twists held since the last sample. State (discrete):
    the poses ``G_i[k]`` (12 n), the held twists (6 n), the sample index ``k`` (-1: none yet,
    the poses are ``initial_poses``). The periodic update at ``t_k`` stores ``G_i[k]`` and
    latches the ``twists`` input at ``t_k``, with the rotation blocks projected onto SO(3).

    Args:
        period: the sampling period ``h > 0`` (s).
        initial_poses: ``(n, 4, 4)`` poses ``G_i[0]``.
        offset: the first sample time (s), >= 0.
    """

    def __init__(self, *, period: float, initial_poses, offset: float = 0.0):
        super().__init__(
            period=period,
            initial_poses=_check_initial_poses(initial_poses),
            offset=offset,
            names=("twists", "poses", "held_twists"),
        )

    def get_twists_input_port(self):
        """The ``twists`` input port (6 n)."""
        return self._twist_port

    def get_poses_output_port(self):
        """The ``poses`` output port (12 n)."""
        return self._pose_port

    def get_held_twists_output_port(self):
        """The ``held_twists`` output port (6 n)."""
        return self._held_twist_port


@TemplateSystem.define("SwarmConsensusController_", T_list=SCALAR_TYPES)
def SwarmConsensusController_(T):
    """``SwarmConsensusController_[T]``: all agents' kinematic laws for the scalar type ``T``."""

    class Impl(KinematicLawController_[T]):
        """All agents' kinematic consensus (or formation) laws in one block, O(|E|) per
        evaluation.

        .. pydrake_system::

            name: SwarmConsensusController
            input_ports:
            - poses
            - adjacency
            output_ports:
            - twists

        Inputs ``poses`` (12 n, possibly measured/noisy) and ``adjacency`` (n * n,
        ``A.ravel()``; rows are receivers, docs/conventions.md). Output ``twists`` (6 n):
        ``laws.evaluate_law(law, G, edges, G_star=formation)``, the twist ``[omega_i; v_i]`` of
        every agent in its body frame. The :class:`~edges.EdgeList` of the current graph is a
        cache entry (``edge_list``) whose only prerequisite is the ``adjacency`` input port: it
        is re-derived only when the graph switches (counted in
        :attr:`num_edge_list_derivations`); the input side is that of the per-agent controller
        (``consensus_controller.KinematicLawController``).
        Feed it from a :class:`SwitchingTopology` (``.Fixed(A)`` for a fixed graph): Drake's
        ``ConstantVectorSource`` declares its output with the default prerequisites, so the edge
        list would be re-derived at every evaluation (correct, but slower).

        Scalar types: a ``TemplateSystem`` (``SwarmConsensusController_[T]``); the float system
        is ``SwarmConsensusController``.

        Args:
            num_agents: n >= 1.
            law: a ``laws.LawSpec`` (the scenario's ``law:`` block).
            formation: optional ``(n, 4, 4)`` desired poses ``G_i*``; the law then drives the
                formation coordinates ``G~_i = G_i G_i*^-1`` to consensus.
        """

        def _construct(self, *, num_agents, law, formation=None, converter=None):
            KinematicLawController_[T].__init__(
                self,
                num_agents=num_agents,
                law=law,
                formation=formation,
                description="edge list of the adjacency",
                converter=converter,
            )
            self._twists = self.DeclareVectorOutputPort(
                name="twists",
                size=TWIST_SIZE * self.num_agents,
                calc=self._CalcTwists,
                prerequisites_of_calc={self._poses_port.ticket(), self._edge_list.ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, **other._arguments, converter=converter)

        def get_twists_output_port(self):
            """The ``twists`` output port (6 n)."""
            return self._twists

        def _CalcTwists(self, context, output) -> None:
            # The pose bus is read in place (laws.evaluate_law_packed), no (n, 4, 4) unpacking.
            twists = self._EvalTwists(context)
            self._CheckFinite(context, twists)
            output.SetFromVector(twists.ravel())

    return Impl


SwarmConsensusController = SwarmConsensusController_[None]
"""The float swarm controller; see :func:`SwarmConsensusController_`."""
SwarmConsensusController.__doc__ = SwarmConsensusController_[float].__doc__
