"""Scenario -> Drake diagram: :func:`build_diagram` and its one return shape, :class:`BuiltDiagram`.

``build_diagram(scenario)`` validates the scenario, draws its realization (unless given) and
assembles the closed loop from the ``Add*`` blocks of :mod:`drake_consensus.builders`, in one
of four forms:

- kinematic, ``form: per_agent``: one ``KinematicAgent`` (or ``SampledKinematicAgent``) and one
  ``ConsensusController`` per agent, the pose and twist buses, topology and measurement;
- kinematic, ``form: swarm``: one ``KinematicSwarm`` (or ``SampledKinematicSwarm``) and one
  ``SwarmConsensusController`` for all agents, the same topology and measurement blocks; both
  kinematic forms integrate the same ODE and agree bit for bit (docs/architecture.md, "Forms");
- dynamic, ``dynamic.plant: rigid_body``: one ``RigidBodyAgent`` and one
  ``TorqueForceController`` per agent (fixed graph, no topology block), pose and velocity buses;
- dynamic, ``dynamic.plant: multibody``: the free bodies of one MultibodyPlant
  (:class:`~drake_consensus.builders.MultibodyAgents`) in place of the rigid-body agents.

One logger rule for every form: a periodic ``VectorLogSink`` per logged signal, added by
:func:`~drake_consensus.builders.AddLoggers`, keyed by the signal and named ``<key>_logger``:
``"poses"`` (the true pose bus, 12 n) always; ``"twists"`` (6 n, the controllers' body
twists) and, with sampled measurements, ``"measured_poses"`` (12 n) on the kinematic level;
``"velocities"`` (6 n, body twists ``[omega; v]``) on the dynamic level.

The scenario's validation makes the rule checks (the swarm form is kinematic only; the dynamic
level uses fixed graphs); this module trusts a validated scenario.
"""

from __future__ import annotations

import dataclasses
import typing

from pydrake.systems.framework import DiagramBuilder

from .builders import (
    AddConsensusControllers,
    AddKinematicAgents,
    AddKinematicSwarm,
    AddLoggers,
    AddMeasurement,
    AddMultibodyAgents,
    AddPoseBus,
    AddRigidBodyAgents,
    AddSampledKinematicSwarm,
    AddSwarmConsensusController,
    AddSwitchingTopology,
    AddTorqueForceControllers,
    AddTwistBus,
    AddVelocityBus,
    AddWrenchBus,
)
from .scenario import Realization, Scenario, realize

__all__ = ["BuiltDiagram", "add_multibody_loop", "add_rigid_body_loop", "build_diagram"]


@dataclasses.dataclass
class BuiltDiagram:
    """A built scenario diagram with what is needed to simulate it and read the logs.

    Attributes:
        diagram: the Drake ``Diagram`` (named after the scenario).
        realization: the drawn initial conditions, formation, graph signal and noise seed.
        loggers: ``VectorLogSink`` by signal key (``"poses"``, ``"twists"``,
            ``"measured_poses"``, ``"velocities"``; the sink of key k is named ``k_logger``).
        handles: the added systems by role. Every form: ``"agents"`` and ``"controllers"``
            (lists; the swarm form's are one-element lists, the multibody form's ``"agents"``
            is the :class:`~drake_consensus.builders.MultibodyAgents` handle). Kinematic forms:
            ``"topology"``, ``"measurement"``, ``"pose_bus"``, ``"twist_bus"`` (output port 0 of
            the last two is the bus); swarm also ``"plant"``, ``"controller"``. Dynamic:
            ``"pose_bus"``, ``"velocity_bus"`` (rigid_body) or ``"plant"``, ``"wrench_bus"``
            (multibody).
        scenario: the (validated) scenario, or None when built by hand.
        set_initial_state: optional ``f(root_context)`` writing initial conditions that are not
            model values (MultibodyPlant velocities); :func:`simulation.simulate` calls it.
    """

    diagram: typing.Any
    realization: Realization | None
    loggers: dict
    handles: dict
    scenario: Scenario | None = None
    set_initial_state: typing.Callable | None = None


def build_diagram(scenario: Scenario, *, realization: Realization | None = None) -> BuiltDiagram:
    """Build the closed-loop diagram of ``scenario`` (validated first) in its level's form.

    ``realization`` defaults to :func:`drake_consensus.scenario.realize` of the scenario (pass
    one to reuse its draws; it must be drawn for the scenario's number of agents and level).
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a scenario.Scenario, got {type(scenario).__name__}")
    scenario.validate()
    if realization is None:
        realization = realize(scenario)
    elif not isinstance(realization, Realization):
        raise ValueError(
            f"realization must be a scenario.Realization, got {type(realization).__name__}"
        )
    if realization.num_agents != scenario.num_agents:
        raise ValueError(
            f"realization has {realization.num_agents} agents, but the scenario's num_agents "
            f"is {scenario.num_agents}"
        )
    if scenario.level == "kinematic":
        if scenario.form == "swarm":
            return _build_kinematic_swarm(scenario, realization)
        return _build_kinematic_per_agent(scenario, realization)
    if realization.inertias is None or realization.masses is None:
        raise ValueError(
            "realization has no inertias and masses (drawn for a kinematic scenario?); the "
            "dynamic level needs realize(scenario) of a level: dynamic scenario"
        )
    if scenario.dynamic.plant == "multibody":
        return _build_dynamic_multibody(scenario, realization)
    return _build_dynamic_rigid_body(scenario, realization)


# -- shared pieces ----------------------------------------------------------------------------


def _finish(builder, scenario, realization, handles, set_initial_state=None, **logged):
    """Add the loggers of the ``logged`` ports (the one logger rule), build, name the diagram."""
    loggers = AddLoggers(builder=builder, log_period=scenario.log_period, **logged)
    diagram = builder.Build()
    diagram.set_name(scenario.name)
    return BuiltDiagram(diagram, realization, loggers, handles, scenario, set_initial_state)


def _measurement_settings(scenario: Scenario, realization: Realization) -> dict:
    """Keyword arguments of ``AddMeasurement`` for the scenario's ``measurement:`` block.

    One rule for both kinds of sampled agents (docs/conventions.md, "Simultaneous events"):
    the sampler samples at the instants ``t_k = k h`` (at their openings), the controllers see
    ``G(t_k)`` (plus the noise of sample k) on ``[t_k, t_{k+1})``, and exact sampled agents
    latch the twist of ``t_k`` at ``t_k``: no delay, no mid-period offset.
    """
    m = scenario.measurement
    return dict(
        num_agents=scenario.num_agents,
        sampling_period=float(m.sampling_period),
        noise=m.noise,
        magnitude=m.magnitude,
        translation_magnitude=m.translation_magnitude,
        seed=realization.noise_seed,
    )


def _add_kinematic_loop(builder, scenario, realization, poses_port):
    """The kinematic forms' topology and measurement of the true pose bus ``poses_port``.

    Returns ``(handles, controller_inputs)``: the two systems by role and the keyword arguments
    shared by ``AddConsensusControllers`` and ``AddSwarmConsensusController`` (law, n,
    formation, the measured pose bus and the adjacency).
    """
    topology = AddSwitchingTopology(builder=builder, schedule=realization.schedule)
    measurement = AddMeasurement(
        builder=builder, poses_port=poses_port, **_measurement_settings(scenario, realization)
    )
    controller_inputs = dict(
        law=scenario.law,
        num_agents=scenario.num_agents,
        formation=realization.formation,
        poses_port=measurement.get_output_port(0),
        adjacency_port=topology.GetOutputPort("adjacency"),
    )
    return dict(topology=topology, measurement=measurement), controller_inputs


def _finish_kinematic(builder, scenario, realization, handles, poses_port, twists_port):
    """:func:`_finish` with the kinematic logs: poses, twists and the sampled measurement."""
    sampled = scenario.measurement.sampling_period > 0
    measured = handles["measurement"].get_output_port(0) if sampled else None
    return _finish(
        builder,
        scenario,
        realization,
        handles,
        poses=poses_port,
        twists=twists_port,
        measured_poses=measured,
    )


# -- the four forms ---------------------------------------------------------------------------


def _build_kinematic_per_agent(scenario: Scenario, realization: Realization) -> BuiltDiagram:
    m = scenario.measurement
    builder = DiagramBuilder()
    agents = AddKinematicAgents(
        builder=builder,
        initial_poses=realization.initial_poses,
        sampled_period=m.sampling_period if m.exact_sampled_agents else None,
    )
    pose_bus = AddPoseBus(builder=builder, agents=agents)
    poses = pose_bus.get_output_port(0)
    handles, inputs = _add_kinematic_loop(builder, scenario, realization, poses)
    controllers = AddConsensusControllers(builder=builder, agents=agents, **inputs)
    twist_bus = AddTwistBus(builder=builder, controllers=controllers)
    handles.update(agents=agents, controllers=controllers, pose_bus=pose_bus, twist_bus=twist_bus)
    return _finish_kinematic(
        builder, scenario, realization, handles, poses, twist_bus.get_output_port(0)
    )


def _build_kinematic_swarm(scenario: Scenario, realization: Realization) -> BuiltDiagram:
    m = scenario.measurement
    builder = DiagramBuilder()
    G0 = realization.initial_poses
    if m.exact_sampled_agents:
        plant = AddSampledKinematicSwarm(
            builder=builder, period=m.sampling_period, initial_poses=G0, name="swarm"
        )
    else:
        plant = AddKinematicSwarm(builder=builder, initial_poses=G0, name="swarm")
    poses = plant.GetOutputPort("poses")
    handles, inputs = _add_kinematic_loop(builder, scenario, realization, poses)
    controller = AddSwarmConsensusController(
        builder=builder, plant=plant, name="controller", **inputs
    )
    # Output port 0 of the plant and of the controller is the pose and the twist bus.
    handles.update(agents=[plant], controllers=[controller], pose_bus=plant, twist_bus=controller)
    handles.update(plant=plant, controller=controller)
    return _finish_kinematic(
        builder, scenario, realization, handles, poses, controller.GetOutputPort("twists")
    )


def _rigid_bodies(realization: Realization) -> dict:
    """The dynamic agents' keyword arguments: inertias, masses, initial poses and twists."""
    return dict(
        inertias=realization.inertias,
        masses=realization.masses,
        initial_poses=realization.initial_poses,
        initial_velocities=realization.initial_velocities,
    )


def _add_torque_force_controllers(
    builder, scenario, realization, poses_port, velocities_port, agents=None
):
    """The dynamic forms' controllers on the fixed graph ``A(0)`` with the realization's model."""
    return AddTorqueForceControllers(
        builder=builder,
        adjacency=realization.initial_adjacency,
        law=scenario.dynamic.law,
        inertias=realization.inertias,
        masses=realization.masses,
        formation=realization.formation,
        poses_port=poses_port,
        velocities_port=velocities_port,
        agents=agents,
    )


def add_rigid_body_loop(builder, scenario: Scenario, realization: Realization) -> dict:
    """Add the closed loop of the ``dynamic.plant: rigid_body`` form to ``builder``, no loggers.

    One ``RigidBodyAgent`` per agent (the realization's inertias, masses, initial poses and
    body twists ``[omega; v]``), the pose bus (12 n) and velocity bus (6 n), and one
    ``TorqueForceController`` per agent on the fixed graph ``A(0)`` with the scenario's
    ``dynamic.law`` and the realization's formation. Returns the handles ``"agents"``,
    ``"controllers"`` (lists), ``"pose_bus"``, ``"velocity_bus"`` (their output port 0 is the
    bus). :func:`build_diagram` and ``analysis.build_closed_loop`` build this form with it.
    """
    agents = AddRigidBodyAgents(builder=builder, **_rigid_bodies(realization))
    pose_bus = AddPoseBus(builder=builder, agents=agents)
    velocity_bus = AddVelocityBus(builder=builder, agents=agents)
    controllers = _add_torque_force_controllers(
        builder,
        scenario,
        realization,
        pose_bus.get_output_port(0),
        velocity_bus.get_output_port(0),
        agents=agents,
    )
    return dict(
        agents=agents, controllers=controllers, pose_bus=pose_bus, velocity_bus=velocity_bus
    )


def add_multibody_loop(
    builder, scenario: Scenario, realization: Realization, *, scene_graph=None
) -> dict:
    """Add the closed loop of the ``dynamic.plant: multibody`` form to ``builder``, no loggers.

    The free bodies of one MultibodyPlant (``builders.AddMultibodyAgents``, with visual
    geometry registered in ``scene_graph`` when given), one ``TorqueForceController`` per agent
    on the fixed graph ``A(0)``, and the wrench bus connected back to the plant. Returns the
    handles ``"agents"`` (the ``MultibodyAgents``), ``"controllers"``, ``"plant"``,
    ``"wrench_bus"``; ``agents.SetInitialState(root_context)`` writes the initial velocities.
    """
    agents = AddMultibodyAgents(
        builder=builder, scene_graph=scene_graph, **_rigid_bodies(realization)
    )
    poses, velocities = agents.get_poses_output_port(), agents.get_velocities_output_port()
    controllers = _add_torque_force_controllers(builder, scenario, realization, poses, velocities)
    wrench_bus = AddWrenchBus(builder=builder, controllers=controllers)
    builder.Connect(wrench_bus.get_output_port(0), agents.get_wrenches_input_port())
    return dict(agents=agents, controllers=controllers, plant=agents.plant, wrench_bus=wrench_bus)


def _build_dynamic_rigid_body(scenario: Scenario, realization: Realization) -> BuiltDiagram:
    builder = DiagramBuilder()
    handles = add_rigid_body_loop(builder, scenario, realization)
    poses = handles["pose_bus"].get_output_port(0)
    velocities = handles["velocity_bus"].get_output_port(0)
    return _finish(builder, scenario, realization, handles, poses=poses, velocities=velocities)


def _build_dynamic_multibody(scenario: Scenario, realization: Realization) -> BuiltDiagram:
    builder = DiagramBuilder()
    handles = add_multibody_loop(builder, scenario, realization)
    agents = handles["agents"]
    return _finish(
        builder,
        scenario,
        realization,
        handles,
        set_initial_state=agents.SetInitialState,
        poses=agents.get_poses_output_port(),
        velocities=agents.get_velocities_output_port(),
    )
