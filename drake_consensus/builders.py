"""Keyword-only ``Add*(*, builder, ...)`` functions: the blocks of every closed loop.

Each ``Add*`` function adds named systems to a ``DiagramBuilder``, connects what it is given and
returns what it added (Drake's ``AddToBuilder`` idiom): a list for per-agent systems (agent 0
first), the system itself for a single system, and the :class:`MultibodyAgents` handle for the
MultibodyPlant agents (a plant and two adapters that form one unit). They know nothing about
scenarios; :func:`drake_consensus.build.build_diagram` assembles them from one. The kinematic
closed loop of the paper, per-agent form::

    agent_i (pose, 12) --> pose_bus (12 n) --> measurement --> controller_i (poses) --+
       ^                      |                                topology (adjacency) --+
       +------- twist (6) ----+------------------------------- controller_i (twist) <-+
                              +--> poses_logger (VectorLogSink)

and the dynamic one (Section 7, fixed graph)::

    agent_i (pose 12, velocity 6) --> pose_bus (12 n), velocity_bus (6 n)
        --> controller_i (TorqueForceController) --wrench (6)--> agent_i

Blocks by role:

- agents: :func:`AddKinematicAgents` (per agent), :func:`AddKinematicSwarm` and
  :func:`AddSampledKinematicSwarm` (all agents in one system), :func:`AddRigidBodyAgents` (per
  agent), :func:`AddMultibodyAgents` (free bodies of one MultibodyPlant); for campaigns,
  :func:`AddKinematicEnsemble` (R independent runs, plant and law, in one system);
- controllers: :func:`AddConsensusControllers` (per agent), :func:`AddSwarmConsensusController`
  (one), :func:`AddTorqueForceControllers` (per agent);
- graph and measurement: :func:`AddSwitchingTopology`, :func:`AddMeasurement`;
- buses (``Multiplexer``): :func:`AddPoseBus`, :func:`AddVelocityBus`, :func:`AddTwistBus`,
  :func:`AddWrenchBus`; loggers: :func:`AddLoggers`.

System names (``agent_0``, ``controller_0``, ``topology``, ``measurement``, ``pose_bus``,
``twist_bus``, ``velocity_bus``, ``wrench_bus``, ``<key>_logger``, ...) make the Graphviz
drawing (``drake-consensus draw``) readable and are stable: tests and tools may look systems up
by name. Ports are connected by name (``GetInputPort("poses")``), never by index.

Port layouts: docs/architecture.md. Measurement semantics (:func:`AddMeasurement`):

- continuous (``sampling_period == 0``): ``measurement`` is a ``PassThrough`` of the pose bus;
- sampled, with or without noise: :class:`~drake_consensus.systems.NoisyPoseSampler` (its own
  seed; ``noise="none"`` is a plain sample-and-hold): the poses at ``t_k = k h`` (plus the
  noise of sample k) held on ``[t_k, t_{k+1})``, sampled at the opening of each instant so
  every reader at ``t_k`` sees sample k (docs/conventions.md, "Simultaneous events").
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import Cylinder, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.framework import DiagramBuilder, TriggerType
from pydrake.systems.primitives import Multiplexer, PassThrough, VectorLogSink

from ._checks import (
    as_float_array,
    check_count,
    check_nonnegative,
    check_pose_stack,
    check_positive,
    check_shape,
)
from .dynamic_laws import check_inertia, check_masses
from .graphs import check_adjacency
from .layout import POSE_SIZE, TWIST_SIZE, WRENCH_SIZE
from .lie import quaternion_to_rotation, rotation_to_quaternion
from .systems.consensus_controller import ConsensusController
from .systems.ensemble import KinematicEnsemble
from .systems.kinematic_agent import KinematicAgent, SampledKinematicAgent
from .systems.measurement import NoisyPoseSampler
from .systems.multibody_agents import (
    BodyWrenchToSpatialForces,
    MultibodyStateToBuses,
    check_physical_inertia,
)
from .systems.rigid_body_agent import RigidBodyAgent
from .systems.sparse_topology import SparseSwarmConsensusController, SparseSwitchingTopology
from .systems.swarm import KinematicSwarm, SampledKinematicSwarm, SwarmConsensusController
from .systems.switching_topology import SwitchingTopology
from .systems.torque_force_controller import TorqueForceController
from .visualization import AGENT_COLOURS

__all__ = [
    "AddConsensusControllers",
    "AddKinematicAgents",
    "AddKinematicEnsemble",
    "AddKinematicSwarm",
    "AddLoggers",
    "AddMeasurement",
    "AddMultibodyAgents",
    "AddPoseBus",
    "AddRigidBodyAgents",
    "AddSampledKinematicSwarm",
    "AddSparseSwarmConsensusController",
    "AddSparseSwitchingTopology",
    "AddSwarmConsensusController",
    "AddSwitchingTopology",
    "AddTorqueForceControllers",
    "AddTwistBus",
    "AddVelocityBus",
    "AddWrenchBus",
    "MultibodyAgents",
]


# -- helpers ----------------------------------------------------------------------------------


def _check_builder(builder) -> None:
    if not isinstance(builder, DiagramBuilder):
        raise ValueError(
            f"builder must be a pydrake DiagramBuilder, got {type(builder).__name__}: {builder!r}"
        )


def _add(builder, system, name: str):
    """``system`` named ``name``, added to ``builder`` (checked first); returns it."""
    _check_builder(builder)
    system.set_name(name)
    return builder.AddSystem(system)


def _initial_poses(initial_poses) -> np.ndarray:
    """``(n, 4, 4)`` poses in SE(3) with n >= 1, as float64."""
    G = check_pose_stack(initial_poses, "initial_poses")
    if G.shape[0] < 1:
        raise ValueError(f"initial_poses must hold at least one pose, got shape {G.shape}")
    return G


def _rigid_body_data(inertias, masses, initial_poses, initial_velocities, check_inertias):
    """Checked ``(J (n, 3, 3), m (n,), G0 (n, 4, 4), xi0 (n, 6))`` of n rigid-body agents.

    n is the length of ``initial_poses`` when given (default: identities), else that of
    ``inertias`` ``(n, 3, 3)`` or ``masses`` ``(n,)``; ``initial_velocities`` default to zero.
    ``check_inertias(inertias, n, name)`` checks the inertias.
    """
    if initial_poses is not None:
        G0 = _initial_poses(initial_poses)
        n = G0.shape[0]
    else:
        J_in, m_in = as_float_array(inertias, "inertias"), as_float_array(masses, "masses")
        if J_in.ndim == 3:
            n = J_in.shape[0]
        elif m_in.ndim == 1:
            n = m_in.shape[0]
        else:
            raise ValueError(
                "cannot infer the number of agents: pass inertias (n, 3, 3), masses (n,) or "
                f"initial_poses (n, 4, 4); got inertias {J_in.shape} and masses {m_in.shape}"
            )
        G0 = np.tile(np.eye(4), (n, 1, 1))
    J = check_inertias(inertias, n, "inertias")
    m = check_masses(masses, n, "masses")
    xi0 = np.zeros((n, TWIST_SIZE)) if initial_velocities is None else initial_velocities
    xi0 = as_float_array(xi0, "initial_velocities")
    check_shape(xi0, (n, TWIST_SIZE), "initial_velocities")
    return J, m, G0, xi0


def _connect_to_all(builder, port, systems, input_name: str) -> None:
    """Connect output ``port`` (nothing when None) to input ``input_name`` of each system."""
    if port is not None:
        for system in systems:
            builder.Connect(port, system.GetInputPort(input_name))


def _connect_pairwise(builder, sources, output_name: str, sinks, input_name: str) -> None:
    """Connect output ``output_name`` of ``sources[i]`` to input ``input_name`` of ``sinks[i]``."""
    for source, sink in zip(sources, sinks, strict=True):
        builder.Connect(source.GetOutputPort(output_name), sink.GetInputPort(input_name))


def _check_agents(agents, n: int) -> None:
    if agents is not None and len(agents) != n:
        raise ValueError(f"agents must hold num_agents = {n} systems, got {len(agents)}")


def _add_controllers(builder, controllers, inputs: dict, output: str, agents) -> list:
    """Add per-agent ``controllers`` named ``controller_<i>``; connect each port of ``inputs``
    (by input name, None skipped) to every controller and output ``output`` of controller i to
    the input of the same name of ``agents[i]`` (when ``agents`` is given)."""
    controllers = [_add(builder, c, f"controller_{i}") for i, c in enumerate(controllers)]
    for input_name, port in inputs.items():
        _connect_to_all(builder, port, controllers, input_name)
    if agents is not None:
        _connect_pairwise(builder, controllers, output, agents, output)
    return controllers


# -- agents -----------------------------------------------------------------------------------


def AddKinematicAgents(*, builder, initial_poses, sampled_period: float | None = None) -> list:
    """Add one kinematic agent per pose, named ``agent_<i>``.

    Args:
        builder: the ``DiagramBuilder``.
        initial_poses: ``(n, 4, 4)`` poses ``G_i(0) = X_WBi`` in SE(3).
        sampled_period: None for :class:`KinematicAgent` (continuous time); a period h > 0 (s)
            for :class:`SampledKinematicAgent` (exact ``G <- G exp(xi h)`` at ``t_k = k h``).

    Returns:
        The n agents, agent 0 first (input ``twist`` (6), output ``pose`` (12)).
    """
    _check_builder(builder)
    G0 = _initial_poses(initial_poses)
    if sampled_period is not None:
        sampled_period = check_positive(sampled_period, "sampled_period")
    agents = []
    for i, G in enumerate(G0):
        if sampled_period is None:
            agent = KinematicAgent(initial_pose=G)
        else:
            agent = SampledKinematicAgent(period=sampled_period, initial_pose=G)
        agents.append(_add(builder, agent, f"agent_{i}"))
    return agents


def AddKinematicSwarm(
    *, builder, initial_poses, norm_stabilization: float = 1.0, name: str = "kinematic_swarm"
) -> KinematicSwarm:
    """Add a :class:`KinematicSwarm`: all agents' ``dG_i/dt = G_i xi_i^`` in one system.

    ``initial_poses`` ``(n, 4, 4)``; ``norm_stabilization`` (1/s) as in ``KinematicAgent``.
    Returns it (input ``twists`` (6 n), output ``poses`` (12 n)).
    """
    system = KinematicSwarm(initial_poses=initial_poses, norm_stabilization=norm_stabilization)
    return _add(builder, system, name)


def AddSampledKinematicSwarm(
    *, builder, period, initial_poses, offset: float = 0.0, name: str = "sampled_kinematic_swarm"
) -> SampledKinematicSwarm:
    """Add a :class:`SampledKinematicSwarm`: ``G_i <- G_i exp(h xi_i^)`` every ``period`` h (s).

    The first sample is at ``offset`` (s). Returns it (``twists`` (6 n) -> ``poses`` (12 n)).
    """
    system = SampledKinematicSwarm(period=period, initial_poses=initial_poses, offset=offset)
    return _add(builder, system, name)


def AddRigidBodyAgents(
    *, builder, inertias, masses, initial_poses=None, initial_velocities=None
) -> list:
    """Add one :class:`RigidBodyAgent` (the dynamics (16)) per agent, named ``agent_<i>``.

    Args:
        builder: the ``DiagramBuilder``.
        inertias: ``(n, 3, 3)`` (or one ``(3, 3)`` for all) inertias about the centre of mass,
            body frame (kg m^2); masses: ``(n,)`` or a scalar (kg).
        initial_poses: ``(n, 4, 4)``; default identities.
        initial_velocities: ``(n, 6)`` body twists ``[omega; v]`` (rad/s, m/s); default zero.

    Returns:
        The n agents (input ``wrench`` (6), outputs ``pose`` (12) and ``velocity`` (6)); gather
        them with :func:`AddPoseBus` and :func:`AddVelocityBus`.
    """
    _check_builder(builder)
    J, m, G0, xi0 = _rigid_body_data(
        inertias, masses, initial_poses, initial_velocities, check_inertia
    )
    agents = []
    for i in range(G0.shape[0]):
        agent = RigidBodyAgent(inertia=J[i], mass=m[i], initial_pose=G0[i], initial_velocity=xi0[i])
        agents.append(_add(builder, agent, f"agent_{i}"))
    return agents


@dataclasses.dataclass
class MultibodyAgents:
    """What :func:`AddMultibodyAgents` adds: one MultibodyPlant and its two bus adapters.

    Attributes:
        plant: the continuous ``MultibodyPlant`` (``multibody_agents``) with n free bodies.
        bodies: the free bodies, in agent order.
        wrench_converter: :class:`~drake_consensus.systems.BodyWrenchToSpatialForces`.
        state_adapter: :class:`~drake_consensus.systems.MultibodyStateToBuses`.
        initial_poses: ``(n, 4, 4)``; initial_velocities: ``(n, 6)`` body twists.
    """

    plant: MultibodyPlant
    bodies: list
    wrench_converter: BodyWrenchToSpatialForces
    state_adapter: MultibodyStateToBuses
    initial_poses: np.ndarray
    initial_velocities: np.ndarray

    @property
    def num_agents(self) -> int:
        """n."""
        return len(self.bodies)

    def get_wrenches_input_port(self):
        """The body-frame wrench bus (6 n) input."""
        return self.wrench_converter.get_wrenches_input_port()

    def get_poses_output_port(self):
        """The pose bus (12 n) output."""
        return self.state_adapter.get_poses_output_port()

    def get_velocities_output_port(self):
        """The body-frame velocity bus (6 n) output."""
        return self.state_adapter.get_velocities_output_port()

    def SetInitialState(self, root_context, poses=None, velocities=None) -> None:
        """Write poses ``(n, 4, 4)`` and body twists ``(n, 6)`` (default: the initial ones).

        ``root_context`` is the context of the diagram that contains the plant. A
        MultibodyPlant has default poses but no default velocities: call this before
        simulating from non-zero initial velocities.
        """
        n = self.num_agents
        G = self.initial_poses if poses is None else check_pose_stack(poses, "poses")
        check_shape(G, (n, 4, 4), "poses")
        xi = (
            self.initial_velocities
            if velocities is None
            else as_float_array(velocities, "velocities")
        )
        check_shape(xi, (n, TWIST_SIZE), "velocities")
        context = self.plant.GetMyMutableContextFromRoot(root_context)
        for i, body in enumerate(self.bodies):
            R = G[i, :3, :3]
            X = RigidTransform(RotationMatrix(R), G[i, :3, 3])
            self.plant.SetFreeBodyPose(context, body, X)
            V = SpatialVelocity(w=R @ xi[i, :3], v=R @ xi[i, 3:])
            self.plant.SetFreeBodySpatialVelocity(context, body, V)


_TRIAD = (
    # axis, rotation taking a cylinder's z axis onto it, colour
    ("x", RotationMatrix.MakeYRotation(np.pi / 2), (1.0, 0.0, 0.0, 1.0)),
    ("y", RotationMatrix.MakeXRotation(-np.pi / 2), (0.0, 1.0, 0.0, 1.0)),
    ("z", RotationMatrix(), (0.0, 0.0, 1.0, 1.0)),
)


def _register_triad(plant, body, index: int, length: float = 0.2) -> None:
    """Visual geometry of one body: an RGB triad of its frame and a sphere in agent colour."""
    for axis, R, rgba in _TRIAD:
        X = RigidTransform(R, R.multiply([0.0, 0.0, length / 2.0]))
        shape = Cylinder(length / 20.0, length)
        plant.RegisterVisualGeometry(body, X, shape, f"{body.name()}_{axis}", rgba)
    r, g, b = AGENT_COLOURS[index % len(AGENT_COLOURS)]
    plant.RegisterVisualGeometry(
        body, RigidTransform(), Sphere(length / 8.0), f"{body.name()}_sphere", [r, g, b, 1.0]
    )


def _rotational_inertia(J):
    return RotationalInertia(J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2])


def AddMultibodyAgents(
    *,
    builder,
    inertias,
    masses,
    initial_poses=None,
    initial_velocities=None,
    name="agent",
    scene_graph=None,
) -> MultibodyAgents:
    """Add a continuous MultibodyPlant with n free bodies and its bus adapters to ``builder``.

    No gravity, no geometry; body i has the spatial inertia of ``(J_i, m_i)`` about its centre
    of mass, which is the body origin. The adapters give the plant the interface of the
    rigid-body agents (body-frame wrench bus in, pose and body-velocity buses out).

    Args:
        builder: the ``DiagramBuilder``.
        inertias: ``(n, 3, 3)`` (or one ``(3, 3)`` for all, then ``masses`` must be ``(n,)``)
            inertia matrices about the centre of mass in the body frame (kg m^2); each must be
            physical (triangle inequality of the principal moments).
        masses: ``(n,)`` (or a scalar with ``(n, 3, 3)`` inertias), kg.
        initial_poses: ``(n, 4, 4)``; default identities. They become the plant's default
            free-body poses.
        initial_velocities: ``(n, 6)`` body twists ``[omega; v]``; default zero. A
            MultibodyPlant has no default velocities: call
            ``handle.SetInitialState(root_context)`` before simulating.
        name: body names are ``f"{name}_{i}"``.
        scene_graph: optional ``SceneGraph`` of the same builder: each body then gets visual
            geometry only (an RGB triad of its frame, x red, y green, z blue, 0.2 m, and a
            sphere in the agent's colour), so Drake's ``MeshcatVisualizer`` can draw the plant;
            the dynamics are unchanged (no collision geometry, no contact).

    Returns:
        The :class:`MultibodyAgents` handle. Connect ``handle.get_wrenches_input_port()`` to
        the wrench bus; the plant's poses feed the converter internally.
    """
    _check_builder(builder)
    J, m, G0, xi0 = _rigid_body_data(
        inertias, masses, initial_poses, initial_velocities, check_physical_inertia
    )
    plant = _add(builder, MultibodyPlant(time_step=0.0), "multibody_agents")
    bodies = []
    for i in range(G0.shape[0]):
        inertia = SpatialInertia.MakeFromCentralInertia(
            float(m[i]), np.zeros(3), _rotational_inertia(J[i])
        )
        bodies.append(plant.AddRigidBody(f"{name}_{i}", inertia))
    if scene_graph is not None:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
        for i, body in enumerate(bodies):
            _register_triad(plant, body, i)
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    if scene_graph is not None:
        builder.Connect(
            plant.get_geometry_pose_output_port(),
            scene_graph.get_source_pose_port(plant.get_source_id()),
        )
    set_default = (
        getattr(plant, "SetDefaultFloatingBaseBodyPose", None) or plant.SetDefaultFreeBodyPose
    )
    for i, body in enumerate(bodies):
        # Through the quaternion, so the default pose is an exact rotation.
        R = quaternion_to_rotation(rotation_to_quaternion(G0[i, :3, :3]))
        set_default(body, RigidTransform(RotationMatrix(R), G0[i, :3, 3]))

    adapter = _add(
        builder, MultibodyStateToBuses(plant=plant, bodies=bodies), "multibody_state_to_buses"
    )
    converter = _add(
        builder,
        BodyWrenchToSpatialForces(body_indices=[b.index() for b in bodies]),
        "body_wrench_to_spatial_forces",
    )
    builder.Connect(plant.get_state_output_port(), adapter.get_state_input_port())
    builder.Connect(adapter.get_poses_output_port(), converter.get_poses_input_port())
    builder.Connect(
        converter.get_spatial_forces_output_port(),
        plant.get_applied_spatial_force_input_port(),
    )
    return MultibodyAgents(plant, bodies, converter, adapter, G0.copy(), xi0.copy())


# -- buses ------------------------------------------------------------------------------------


def _add_bus(builder, systems, what: str, port: str, size: int, name: str):
    """A ``Multiplexer`` named ``name`` gathering output ``port`` (``size`` each) of ``systems``."""
    _check_builder(builder)
    systems = list(systems)
    if not systems:
        raise ValueError(f"{what} must be a non-empty list of {what[:-1]} systems")
    mux = _add(builder, Multiplexer([size] * len(systems)), name)
    for i, system in enumerate(systems):
        builder.Connect(system.GetOutputPort(port), mux.get_input_port(i))
    return mux


def AddPoseBus(*, builder, agents, name: str = "pose_bus"):
    """Add a ``Multiplexer`` gathering the agents' 12-entry ``pose`` outputs into the pose bus.

    ``agents``: kinematic or rigid-body agents. Returns the multiplexer; its output 0 is the
    ``12 n`` pose bus (agent 0 first).
    """
    return _add_bus(builder, agents, "agents", "pose", POSE_SIZE, name)


def AddVelocityBus(*, builder, agents, name: str = "velocity_bus"):
    """Add a ``Multiplexer`` gathering rigid-body agents' ``velocity`` outputs (6 n, body twists).

    Returns the multiplexer; its output 0 is the velocity bus ``[omega_i; v_i]``, agent 0 first.
    """
    return _add_bus(builder, agents, "agents", "velocity", TWIST_SIZE, name)


def AddTwistBus(*, builder, controllers, name: str = "twist_bus"):
    """Add a ``Multiplexer`` gathering the consensus controllers' ``twist`` outputs (6 n)."""
    return _add_bus(builder, controllers, "controllers", "twist", TWIST_SIZE, name)


def AddWrenchBus(*, builder, controllers, name: str = "wrench_bus"):
    """Add a ``Multiplexer`` gathering torque/force controllers' ``wrench`` outputs (6 n).

    The wrench bus ``[tau_i; f_i]`` (body frames) feeds :class:`MultibodyAgents`.
    """
    return _add_bus(builder, controllers, "controllers", "wrench", WRENCH_SIZE, name)


# -- graph and measurement --------------------------------------------------------------------


def AddSwitchingTopology(*, builder, schedule, name: str = "topology"):
    """Add a :class:`SwitchingTopology` for ``schedule`` (a ``graphs.SwitchingSchedule``).

    Returns it; its output ``adjacency`` (n * n) switches at the schedule's times (at the
    opening of each instant, so every reader at ``t_k`` sees ``A(t_k)``; docs/conventions.md,
    "Simultaneous events").
    """
    return _add(builder, SwitchingTopology(schedule=schedule), name)


def AddMeasurement(
    *,
    builder,
    num_agents: int,
    sampling_period: float,
    noise: str = "none",
    magnitude: float = 0.1,
    translation_magnitude: float = 0.0,
    seed: int = 0,
    offset: float = 0.0,
    poses_port=None,
    name: str = "measurement",
):
    """Add the measurement of the pose bus (what the controllers see), named ``measurement``.

    - ``sampling_period == 0`` (continuous): a ``PassThrough(12 n)``; noise must be ``"none"``;
    - sampling (``sampling_period > 0``): :class:`NoisyPoseSampler` with ``noise`` (``"none"``:
      a plain sample-and-hold, which logs the real ``G(0)`` at ``t = 0``), ``magnitude``
      (|eta_i|, rad), ``translation_magnitude`` (m), ``seed`` and ``offset`` (s): sample k is
      ``G(offset + k h)`` with the noise of index k, held until the next one.

    Input port 0 takes the true pose bus (connected to ``poses_port`` when given); output port 0
    is the measured pose bus (12 n). Returns the system.
    """
    _check_builder(builder)
    n = check_count(num_agents, "num_agents")
    period = check_nonnegative(sampling_period, "sampling_period")
    offset = check_nonnegative(offset, "offset")
    noisy = noise != "none" or check_nonnegative(translation_magnitude, "translation_magnitude") > 0
    if period == 0:
        if noisy:
            raise ValueError(
                f"noise {noise!r} (translation_magnitude {translation_magnitude!r}) needs a "
                "sampling_period > 0 (noise is added at sample times)"
            )
        system = PassThrough(POSE_SIZE * n)
    else:
        system = NoisyPoseSampler(
            num_agents=n,
            period=period,
            noise=noise,
            magnitude=magnitude,
            translation_magnitude=translation_magnitude,
            seed=seed,
            offset=offset,
        )
    system = _add(builder, system, name)
    if poses_port is not None:
        builder.Connect(poses_port, system.get_input_port(0))
    return system


# -- controllers ------------------------------------------------------------------------------


def AddConsensusControllers(
    *,
    builder,
    law,
    num_agents: int,
    formation=None,
    poses_port=None,
    adjacency_port=None,
    agents=None,
) -> list:
    """Add one :class:`ConsensusController` per agent, named ``controller_<i>``.

    Args:
        builder: the ``DiagramBuilder``.
        law: a ``laws.LawSpec``.
        num_agents: n.
        formation: optional ``(n, 4, 4)`` desired poses ``G_i*``.
        poses_port: optional output port of the (measured) pose bus to connect to every
            controller's ``poses`` input.
        adjacency_port: optional output port (n * n) to connect to every ``adjacency`` input.
        agents: optional list of n agents whose ``twist`` inputs get the controllers' outputs.

    Returns:
        The n controllers (inputs ``poses`` (12 n), ``adjacency`` (n * n); output ``twist``).
    """
    _check_builder(builder)
    n = check_count(num_agents, "num_agents")
    _check_agents(agents, n)
    controllers = [
        ConsensusController(agent_index=i, num_agents=n, law=law, formation=formation)
        for i in range(n)
    ]
    inputs = dict(poses=poses_port, adjacency=adjacency_port)
    return _add_controllers(builder, controllers, inputs, "twist", agents)


def AddSwarmConsensusController(
    *,
    builder,
    law,
    num_agents,
    formation=None,
    poses_port=None,
    adjacency_port=None,
    plant=None,
    name: str = "swarm_controller",
) -> SwarmConsensusController:
    """Add a :class:`SwarmConsensusController`: every agent's law in one system.

    Args:
        builder: the ``DiagramBuilder``.
        law: a ``laws.LawSpec``; num_agents: n; formation: optional ``(n, 4, 4)`` ``G_i*``.
        poses_port, adjacency_port: optional output ports (12 n, n * n) to connect to the
            ``poses`` and ``adjacency`` inputs.
        plant: optional swarm plant whose ``twists`` input gets the controller's ``twists``.
        name: the system's name.

    Returns:
        The controller (inputs ``poses``, ``adjacency``; output ``twists`` (6 n)).
    """
    controller = _add(
        builder,
        SwarmConsensusController(num_agents=num_agents, law=law, formation=formation),
        name,
    )
    _connect_to_all(builder, poses_port, [controller], "poses")
    _connect_to_all(builder, adjacency_port, [controller], "adjacency")
    if plant is not None:
        _connect_pairwise(builder, [controller], "twists", [plant], "twists")
    return controller


def AddSparseSwitchingTopology(*, builder, schedule, name: str = "sparse_topology"):
    """Add a :class:`SparseSwitchingTopology` of a ``sparse_graphs.SparseSchedule``.

    Returns it (abstract output ``edges``, the current ``EdgeList``): the graph signal of a
    large swarm in O(|E|) memory, for :func:`AddSparseSwarmConsensusController`.
    """
    return _add(builder, SparseSwitchingTopology(schedule=schedule), name)


def AddSparseSwarmConsensusController(
    *,
    builder,
    law,
    num_agents,
    formation=None,
    poses_port=None,
    edges_port=None,
    plant=None,
    name: str = "sparse_swarm_controller",
) -> SparseSwarmConsensusController:
    """Add a :class:`SparseSwarmConsensusController`: every agent's law over an edge list.

    Args:
        builder: the ``DiagramBuilder``.
        law: a ``laws.LawSpec``; num_agents: n; formation: optional ``(n, 4, 4)`` ``G_i*``.
        poses_port, edges_port: optional output ports (12 n; an abstract ``EdgeList``, e.g.
            of :func:`AddSparseSwitchingTopology`) to connect to the ``poses`` and ``edges``
            inputs.
        plant: optional swarm plant whose ``twists`` input gets the controller's ``twists``.
        name: the system's name.

    Returns:
        The controller (inputs ``poses``, ``edges``; output ``twists`` (6 n)).
    """
    controller = _add(
        builder,
        SparseSwarmConsensusController(num_agents=num_agents, law=law, formation=formation),
        name,
    )
    if poses_port is not None:
        builder.Connect(poses_port, controller.get_poses_input_port())
    if edges_port is not None:
        builder.Connect(edges_port, controller.get_edges_input_port())
    if plant is not None:
        builder.Connect(controller.get_twists_output_port(), plant.GetInputPort("twists"))
    return controller


def AddKinematicEnsemble(
    *,
    builder,
    law,
    initial_poses,
    edge_lists,
    horizon: float,
    log_period: float = 0.5,
    formation=None,
    stop_rule=None,
    degrees=None,
    name: str = "ensemble",
) -> KinematicEnsemble:
    """Add a :class:`KinematicEnsemble`: R independent closed-loop runs in one system.

    Args:
        builder: the ``DiagramBuilder``.
        law: a ``laws.LawSpec``; initial_poses: ``(R, n, 4, 4)``; edge_lists: R ``EdgeList``.
        horizon, log_period: [s], the log's span and period; formation: optional
            ``(R, n, 4, 4)`` ``G_i*``; stop_rule, degrees: optional early stop
            (``stopping.StopRule`` and each run's ``Delta``).
        name: the system's name.

    Returns:
        The ensemble (outputs ``poses`` (12 R n) and ``disagreements`` (2 R)). Campaigns
        simulate it alone (``montecarlo.simulate_ensemble``), which is cheaper than in a diagram.
    """
    return _add(
        builder,
        KinematicEnsemble(
            law=law,
            initial_poses=initial_poses,
            edge_lists=edge_lists,
            formation=formation,
            horizon=horizon,
            log_period=log_period,
            stop_rule=stop_rule,
            degrees=degrees,
        ),
        name,
    )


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
    agents=None,
) -> list:
    """Add one :class:`TorqueForceController` (laws (18)-(20)) per agent, ``controller_<i>``.

    Args:
        builder: the ``DiagramBuilder``.
        adjacency: the fixed ``(n, n)`` adjacency with self-loops (rows are receivers).
        law: a ``dynamic_laws.DynamicLawSpec``.
        inertias, masses: as for :func:`AddRigidBodyAgents` (the controllers' model of the
            agents).
        formation: desired poses ``(n, 4, 4)`` or None.
        poses_port, velocities_port: output ports of the pose (12 n) and body-velocity (6 n)
            buses to connect to every controller's ``poses`` and ``velocities`` inputs.
        agents: optional list of n rigid-body agents whose ``wrench`` inputs get the
            controllers' outputs (for :class:`MultibodyAgents` use :func:`AddWrenchBus`).

    Returns:
        The n controllers; controller i's ``wrench`` output ``[tau_i; f_i]`` is agent i's input.
    """
    _check_builder(builder)
    A = check_adjacency(adjacency, name="adjacency")
    n = A.shape[0]
    _check_agents(agents, n)
    J = check_inertia(inertias, n, "inertias")
    m = check_masses(masses, n, "masses")
    controllers = [
        TorqueForceController(
            agent_index=i,
            num_agents=n,
            law=law,
            inertia=J[i],
            mass=m[i],
            adjacency=A,
            formation=formation,
        )
        for i in range(n)
    ]
    inputs = dict(poses=poses_port, velocities=velocities_port)
    return _add_controllers(builder, controllers, inputs, "wrench", agents)


# -- loggers ----------------------------------------------------------------------------------


def AddLoggers(*, builder, log_period: float, **ports) -> dict:
    """Add a periodic ``VectorLogSink`` per given output port, named ``<key>_logger``.

    ``AddLoggers(builder=b, log_period=0.05, poses=bus.get_output_port(0), twists=...)`` returns
    ``{"poses": sink, "twists": sink}``; ports given as None are skipped. Samples are taken at
    ``k * log_period`` (s) only (trigger ``kPeriodic``: Drake's periodic events fire at
    ``offset + k * period``, see the ``VectorLogSink`` and ``LeafSystem`` periodic-event
    documentation), so simulate to slightly past the horizon to get the last one. A sample at an
    instant of a switch or a measurement sample shows the values in force from that instant on
    (the right limit: those blocks update at the instant's opening, docs/conventions.md,
    "Simultaneous events").
    """
    _check_builder(builder)
    period = check_positive(log_period, "log_period")
    loggers = {}
    for key, port in ports.items():
        if port is None:
            continue
        sink = VectorLogSink(port.size(), {TriggerType.kPeriodic}, period)
        sink = _add(builder, sink, f"{key}_logger")
        builder.Connect(port, sink.get_input_port())
        loggers[key] = sink
    return loggers
