"""Keyword-only builders for the dynamic level (the paper's Section 7) and its closed loop.

The closed-loop diagram of :func:`build_dynamic_diagram`::

    agents (RigidBodyAgent x n, or MultibodyPlant + adapters)
        --pose_i / velocity_i--> Multiplexer --> "poses" (12 n) / "velocities" (6 n) buses
        --> TorqueForceController x n --wrench_i--> agents

with VectorLogSink loggers on the true pose and velocity buses.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from ._checks import as_float_array, check_choice, check_poses, check_positive, check_shape
from .dynamic_laws import DynamicLawSpec, check_inertia, check_masses
from .graphs import check_adjacency
from .layout import POSE_SIZE, unpack_poses
from .systems.multibody_agents import AddMultibodyAgents, MultibodyAgents
from .systems.rigid_body_agent import RigidBodyAgent
from .systems.torque_force_controller import TorqueForceController

__all__ = [
    "PLANTS",
    "AddRigidBodyAgents",
    "AddTorqueForceControllers",
    "DynamicDiagramHandles",
    "build_dynamic_diagram",
]

PLANTS = ("rigid_body", "multibody")


def _check_agents_data(inertias, masses, initial_poses, initial_velocities, n):
    J = check_inertia(inertias, n, "inertias")
    m = check_masses(masses, n, "masses")
    G0 = np.tile(np.eye(4), (n, 1, 1)) if initial_poses is None else initial_poses
    G0 = check_poses(G0, "initial_poses")
    check_shape(G0, (n, 4, 4), "initial_poses")
    xi0 = np.zeros((n, 6)) if initial_velocities is None else initial_velocities
    xi0 = as_float_array(xi0, "initial_velocities")
    check_shape(xi0, (n, 6), "initial_velocities")
    return J, m, G0, xi0


def AddRigidBodyAgents(
    *, builder, inertias, masses, initial_poses, initial_velocities=None, num_agents=None
):
    """Add n :class:`RigidBodyAgent` and the multiplexers of their pose and velocity buses.

    Args:
        builder: a DiagramBuilder.
        inertias: ``(n, 3, 3)`` or one ``(3, 3)``; masses ``(n,)`` or a scalar.
        initial_poses: ``(n, 4, 4)``; initial_velocities: ``(n, 6)`` body twists (default 0).
        num_agents: n (default: the length of ``initial_poses``).

    Returns ``(agents, pose_mux, velocity_mux)``: the list of agents and the two Multiplexers
    whose outputs are the pose bus (12 n) and the velocity bus (6 n).
    """
    n = int(num_agents) if num_agents is not None else int(np.shape(initial_poses)[0])
    J, m, G0, xi0 = _check_agents_data(inertias, masses, initial_poses, initial_velocities, n)
    pose_mux = builder.AddSystem(Multiplexer([POSE_SIZE] * n))
    pose_mux.set_name("pose_bus")
    velocity_mux = builder.AddSystem(Multiplexer([6] * n))
    velocity_mux.set_name("velocity_bus")
    agents = []
    for i in range(n):
        agent = builder.AddSystem(
            RigidBodyAgent(inertia=J[i], mass=m[i], initial_pose=G0[i], initial_velocity=xi0[i])
        )
        agent.set_name(f"agent_{i}")
        builder.Connect(agent.get_pose_output_port(), pose_mux.get_input_port(i))
        builder.Connect(agent.get_velocity_output_port(), velocity_mux.get_input_port(i))
        agents.append(agent)
    return agents, pose_mux, velocity_mux


def AddTorqueForceControllers(
    *,
    builder,
    adjacency,
    law,
    inertias,
    masses,
    formation=None,
    poses_port=None,
    velocities_port=None,
):
    """Add one :class:`TorqueForceController` per agent and connect their bus inputs.

    Args:
        builder: a DiagramBuilder.
        adjacency: the fixed ``(n, n)`` adjacency with self-loops.
        law: a DynamicLawSpec.
        inertias, masses: as for :func:`AddRigidBodyAgents` (the controllers' model of the
            agents).
        formation: desired poses ``(n, 4, 4)`` or None.
        poses_port, velocities_port: output ports of the pose and velocity buses to connect
            to every controller (left unconnected if None).

    Returns the list of controllers; controller i's ``wrench`` output is agent i's input.
    """
    A = check_adjacency(adjacency, name="adjacency")
    n = A.shape[0]
    J = check_inertia(inertias, n, "inertias")
    m = check_masses(masses, n, "masses")
    controllers = []
    for i in range(n):
        controller = builder.AddSystem(
            TorqueForceController(
                agent_index=i,
                num_agents=n,
                law=law,
                inertia=J[i],
                mass=m[i],
                adjacency=A,
                formation=formation,
            )
        )
        controller.set_name(f"controller_{i}")
        if poses_port is not None:
            builder.Connect(poses_port, controller.get_input_port(0))
        if velocities_port is not None:
            builder.Connect(velocities_port, controller.get_input_port(1))
        controllers.append(controller)
    return controllers


@dataclasses.dataclass
class DynamicDiagramHandles:
    """What :func:`build_dynamic_diagram` returns next to the diagram.

    Attributes:
        num_agents, adjacency, law, formation: the closed loop's data.
        plant: ``"rigid_body"`` or ``"multibody"``.
        agents: the RigidBodyAgents (``"rigid_body"``) or the MultibodyAgents handle.
        controllers: the TorqueForceControllers.
        pose_logger, velocity_logger: VectorLogSinks on the true pose (12 n) and velocity
            (6 n) buses.
        initial_poses, initial_velocities: ``(n, 4, 4)``, ``(n, 6)``.
    """

    num_agents: int
    adjacency: np.ndarray
    law: DynamicLawSpec
    formation: np.ndarray | None
    plant: str
    agents: object
    controllers: list
    pose_logger: object
    velocity_logger: object
    initial_poses: np.ndarray
    initial_velocities: np.ndarray

    def SetInitialState(self, root_context) -> None:
        """Write the initial poses and velocities into ``root_context``.

        Required for ``plant="multibody"`` with non-zero initial velocities (a MultibodyPlant
        has no default velocities); harmless for ``"rigid_body"``.
        """
        if isinstance(self.agents, MultibodyAgents):
            self.agents.SetInitialState(root_context)
            return
        for agent, G, xi in zip(
            self.agents, self.initial_poses, self.initial_velocities, strict=True
        ):
            agent.SetPoseAndVelocity(agent.GetMyMutableContextFromRoot(root_context), G, xi)

    def CreateInitializedContext(self, diagram):
        """``diagram.CreateDefaultContext()`` with :meth:`SetInitialState` applied."""
        context = diagram.CreateDefaultContext()
        self.SetInitialState(context)
        return context

    def logs(self, root_context):
        """``(t (k,), G (k, n, 4, 4), xi (k, n, 6))`` from the loggers (copies)."""
        pose_log = self.pose_logger.FindLog(root_context)
        velocity_log = self.velocity_logger.FindLog(root_context)
        t = pose_log.sample_times().copy()
        n = self.num_agents
        poses = pose_log.data().T.copy()
        G = unpack_poses(poses.ravel(), n * poses.shape[0]).reshape(-1, n, 4, 4)
        xi = velocity_log.data().T.copy().reshape(-1, n, 6)
        return t, G, xi


def build_dynamic_diagram(
    *,
    adjacency,
    law: DynamicLawSpec,
    inertias,
    masses,
    initial_poses,
    initial_velocities=None,
    formation=None,
    plant: str = "rigid_body",
    log_period: float = 0.05,
):
    """The closed loop of Section 7: n rigid bodies (16) under the laws (18)-(20).

    Args:
        adjacency: the fixed ``(n, n)`` adjacency matrix with self-loops.
        law: a :class:`~drake_consensus.dynamic_laws.DynamicLawSpec`.
        inertias: ``(n, 3, 3)`` or ``(3, 3)``; masses: ``(n,)`` or scalar.
        initial_poses: ``(n, 4, 4)``; initial_velocities: ``(n, 6)`` body twists (default 0).
        formation: desired poses ``G_i*`` ``(n, 4, 4)``, or None for consensus.
        plant: ``"rigid_body"`` (RigidBodyAgent leaf systems) or ``"multibody"`` (free bodies of
            a MultibodyPlant); the closed loops are the same.
        log_period: period (s) of the pose and velocity loggers.

    Returns ``(diagram, handles)`` (:class:`DynamicDiagramHandles`). For ``"multibody"`` with
    non-zero initial velocities, simulate from ``handles.CreateInitializedContext(diagram)``
    (or call ``handles.SetInitialState(context)``).
    """
    A = check_adjacency(adjacency, name="adjacency")
    n = A.shape[0]
    if not isinstance(law, DynamicLawSpec):
        raise ValueError(f"law must be a DynamicLawSpec, got {law!r}")
    law = dataclasses.replace(law).validate()
    check_choice(plant, PLANTS, "plant")
    log_period = check_positive(log_period, "log_period")
    J, m, G0, xi0 = _check_agents_data(inertias, masses, initial_poses, initial_velocities, n)
    if formation is not None:
        formation = check_poses(formation, "formation")
        check_shape(formation, (n, 4, 4), "formation")

    builder = DiagramBuilder()
    if plant == "rigid_body":
        agents, pose_mux, velocity_mux = AddRigidBodyAgents(
            builder=builder, inertias=J, masses=m, initial_poses=G0, initial_velocities=xi0
        )
        poses_port, velocities_port = pose_mux.get_output_port(0), velocity_mux.get_output_port(0)
    else:
        agents = AddMultibodyAgents(
            builder=builder, inertias=J, masses=m, initial_poses=G0, initial_velocities=xi0
        )
        poses_port = agents.get_poses_output_port()
        velocities_port = agents.get_velocities_output_port()
    controllers = AddTorqueForceControllers(
        builder=builder,
        adjacency=A,
        law=law,
        inertias=J,
        masses=m,
        formation=formation,
        poses_port=poses_port,
        velocities_port=velocities_port,
    )
    if plant == "rigid_body":
        for agent, controller in zip(agents, controllers, strict=True):
            builder.Connect(controller.get_output_port(0), agent.get_wrench_input_port())
    else:
        wrench_mux = builder.AddSystem(Multiplexer([6] * n))
        wrench_mux.set_name("wrench_bus")
        for i, controller in enumerate(controllers):
            builder.Connect(controller.get_output_port(0), wrench_mux.get_input_port(i))
        builder.Connect(wrench_mux.get_output_port(0), agents.get_wrenches_input_port())
    pose_logger = LogVectorOutput(poses_port, builder, publish_period=log_period)
    pose_logger.set_name("pose_logger")
    velocity_logger = LogVectorOutput(velocities_port, builder, publish_period=log_period)
    velocity_logger.set_name("velocity_logger")
    diagram = builder.Build()
    diagram.set_name("dynamic_closed_loop")
    handles = DynamicDiagramHandles(
        num_agents=n,
        adjacency=A,
        law=law,
        formation=formation,
        plant=plant,
        agents=agents,
        controllers=controllers,
        pose_logger=pose_logger,
        velocity_logger=velocity_logger,
        initial_poses=G0,
        initial_velocities=xi0,
    )
    return diagram, handles
