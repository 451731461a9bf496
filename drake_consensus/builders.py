"""Keyword-only ``Add*(*, builder, ...)`` functions and :func:`build_diagram` (scenario -> diagram).

Each ``Add*`` function adds named systems to a ``DiagramBuilder``, connects what it can and
returns the systems it added (Drake's ``AddToBuilder`` idiom). The kinematic closed loop of the
paper, per-agent form::

    agent_i (pose, 12) --> pose_bus (12 n) --> measurement --> controller_i (poses) --+
       ^                      |                                topology (adjacency) --+
       +------- twist (6) ----+------------------------------- controller_i (twist) <-+
                              +--> poses_logger (VectorLogSink)

System names (``agent_0``, ``controller_0``, ``topology``, ``measurement``, ``pose_bus``,
``twist_bus``, ``poses_logger``, ``twists_logger``, ...) make the Graphviz drawing
(``drake-consensus draw``) readable and are stable: tests and tools may look systems up by name.

Port layouts: docs/architecture.md. Measurement semantics:

- continuous (``sampling_period == 0``): ``measurement`` is a ``PassThrough`` of the pose bus;
- sampled, noise-free: Drake's ``ZeroOrderHold(period, 12 n)`` (poses at ``t_k = k h`` held on
  ``[t_k, t_{k+1})``); the agents integrate the held twist in continuous time;
- sampled, noisy: :class:`~drake_consensus.systems.NoisyPoseSampler` (seeded from the
  realization's independent noise stream);
- ``exact_sampled_agents``: :class:`~drake_consensus.systems.SampledKinematicAgent` agents
  propagate ``G <- G exp(xi h)`` exactly; the measurement is then a ``PassThrough`` (noise-free)
  or a NoisyPoseSampler sampling at mid-period ``t_k + h/2`` (the agents' output already holds
  ``G[k + 1]`` there), so the controllers see ``G[k]`` (plus noise) at ``t_k`` without the
  extra sample of delay that a sampler updated at the same instants would add.
"""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Multiplexer, PassThrough, VectorLogSink, ZeroOrderHold

from ._checks import check_nonnegative, check_poses, check_positive
from .layout import POSE_SIZE
from .scenario import Realization, Scenario, realize

__all__ = [
    "AddConsensusControllers",
    "AddKinematicAgents",
    "AddLoggers",
    "AddMeasurement",
    "AddPoseBus",
    "AddSwitchingTopology",
    "AddTwistBus",
    "BuiltDiagram",
    "build_diagram",
]

TWIST_SIZE = 6


@dataclasses.dataclass
class BuiltDiagram:
    """A built scenario diagram with what is needed to simulate it and read the logs.

    Attributes:
        diagram: the Drake ``Diagram``.
        realization: the drawn initial conditions, formation, graph signal and noise seed.
        loggers: ``VectorLogSink`` by signal: ``"poses"`` (true pose bus, 12 n), ``"twists"``
            (6 n, body twists) and, with sampled measurements, ``"measured_poses"`` (12 n).
        handles: the added systems by role (``"agents"``, ``"controllers"`` lists;
            ``"topology"``, ``"measurement"``, ``"pose_bus"``, ``"twist_bus"``).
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


def _check_builder(builder):
    if not isinstance(builder, DiagramBuilder):
        raise ValueError(
            f"builder must be a pydrake DiagramBuilder, got {type(builder).__name__}: {builder!r}"
        )


def _stack_poses(initial_poses) -> np.ndarray:
    G = check_poses(initial_poses, "initial_poses")
    if G.ndim != 3 or G.shape[0] < 1:
        raise ValueError(f"initial_poses must have shape (n, 4, 4) with n >= 1, got {G.shape}")
    return G


def AddKinematicAgents(*, builder, initial_poses, sampled_period: float | None = None) -> list:
    """Add one kinematic agent per pose, named ``agent_<i>``.

    Args:
        builder: the ``DiagramBuilder``.
        initial_poses: ``(n, 4, 4)`` poses ``G_i(0)`` in SE(3).
        sampled_period: None for :class:`KinematicAgent` (continuous time); a period h > 0 for
            :class:`SampledKinematicAgent` (exact ``G <- G exp(xi h)`` at ``t_k = k h``).

    Returns:
        The n agents, agent 0 first (input ``twist`` (6), output ``pose`` (12)).
    """
    from .systems import KinematicAgent, SampledKinematicAgent

    _check_builder(builder)
    G0 = _stack_poses(initial_poses)
    if sampled_period is not None:
        sampled_period = check_positive(sampled_period, "sampled_period")
    agents = []
    for i, G in enumerate(G0):
        if sampled_period is None:
            agent = KinematicAgent(initial_pose=G)
        else:
            agent = SampledKinematicAgent(period=sampled_period, initial_pose=G)
        agent.set_name(f"agent_{i}")
        agents.append(builder.AddSystem(agent))
    return agents


def _add_bus(builder, systems, what: str, port: str, size: int, name: str):
    """A ``Multiplexer`` named ``name`` gathering output ``port`` (``size`` each) of ``systems``."""
    _check_builder(builder)
    systems = list(systems)
    if not systems:
        raise ValueError(f"{what} must be a non-empty list of {what[:-1]} systems")
    mux = builder.AddSystem(Multiplexer([size] * len(systems)))
    mux.set_name(name)
    for i, system in enumerate(systems):
        builder.Connect(system.GetOutputPort(port), mux.get_input_port(i))
    return mux


def AddPoseBus(*, builder, agents, name: str = "pose_bus"):
    """Add a ``Multiplexer`` gathering the agents' 12-entry ``pose`` outputs into the pose bus.

    Returns the multiplexer; its output 0 is the ``12 n`` pose bus (agent 0 first).
    """
    return _add_bus(builder, agents, "agents", "pose", POSE_SIZE, name)


def AddTwistBus(*, builder, controllers, name: str = "twist_bus"):
    """Add a ``Multiplexer`` gathering the controllers' ``twist`` outputs (6 n, for logging)."""
    return _add_bus(builder, controllers, "controllers", "twist", TWIST_SIZE, name)


def AddSwitchingTopology(*, builder, schedule, name: str = "topology"):
    """Add a :class:`SwitchingTopology` for ``schedule`` (a ``graphs.SwitchingSchedule``).

    Returns it; its output ``adjacency`` (n * n) switches exactly at the schedule's times.
    """
    from .systems import SwitchingTopology

    _check_builder(builder)
    topology = SwitchingTopology(schedule=schedule)
    topology.set_name(name)
    return builder.AddSystem(topology)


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
    - noise-free sampling: ``ZeroOrderHold(sampling_period, 12 n, offset)``;
    - noisy sampling (``noise`` additive | on_manifold, or ``translation_magnitude > 0``):
      :class:`NoisyPoseSampler` with ``magnitude`` (|eta_i|, rad), ``translation_magnitude`` (m),
      ``seed`` and ``offset``.

    Input port 0 takes the true pose bus (connected to ``poses_port`` when given); output port 0
    is the measured pose bus (12 n). Returns the system.
    """
    from .systems import NoisyPoseSampler

    _check_builder(builder)
    size = POSE_SIZE * int(num_agents)
    period = check_nonnegative(sampling_period, "sampling_period")
    noisy = noise != "none" or check_nonnegative(translation_magnitude, "translation_magnitude") > 0
    if period == 0:
        if noisy:
            raise ValueError(
                f"noise {noise!r} (translation_magnitude {translation_magnitude!r}) needs a "
                "sampling_period > 0 (noise is added at sample times)"
            )
        system = PassThrough(size)
    elif not noisy:
        system = ZeroOrderHold(period, size, offset_sec=float(offset))
    else:
        system = NoisyPoseSampler(
            num_agents=int(num_agents),
            period=period,
            noise=noise,
            magnitude=magnitude,
            translation_magnitude=translation_magnitude,
            seed=int(seed),
            offset=float(offset),
        )
    system.set_name(name)
    system = builder.AddSystem(system)
    if poses_port is not None:
        builder.Connect(poses_port, system.get_input_port(0))
    return system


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
    from .systems import ConsensusController

    _check_builder(builder)
    n = int(num_agents)
    if agents is not None and len(agents) != n:
        raise ValueError(f"agents must hold num_agents = {n} systems, got {len(agents)}")
    controllers = []
    for i in range(n):
        controller = ConsensusController(agent_index=i, num_agents=n, law=law, formation=formation)
        controller.set_name(f"controller_{i}")
        controller = builder.AddSystem(controller)
        if poses_port is not None:
            builder.Connect(poses_port, controller.GetInputPort("poses"))
        if adjacency_port is not None:
            builder.Connect(adjacency_port, controller.GetInputPort("adjacency"))
        if agents is not None:
            builder.Connect(controller.GetOutputPort("twist"), agents[i].GetInputPort("twist"))
        controllers.append(controller)
    return controllers


def AddLoggers(*, builder, log_period: float, **ports) -> dict:
    """Add a periodic ``VectorLogSink`` per given output port, named ``<key>_logger``.

    ``AddLoggers(builder=b, log_period=0.05, poses=bus.get_output_port(0), twists=...)`` returns
    ``{"poses": sink, "twists": sink}``. Samples are taken at ``k * log_period`` (simulate to
    slightly past the horizon to get the last one, drake_cookbook §4).
    """
    from pydrake.systems.framework import TriggerType

    _check_builder(builder)
    period = check_positive(log_period, "log_period")
    loggers = {}
    for key, port in ports.items():
        if port is None:
            continue
        sink = VectorLogSink(port.size(), {TriggerType.kPeriodic}, period)
        sink.set_name(f"{key}_logger")
        sink = builder.AddSystem(sink)
        builder.Connect(port, sink.get_input_port())
        loggers[key] = sink
    return loggers


# -- scenario -> diagram --------------------------------------------------------------------


def build_diagram(scenario: Scenario, *, realization: Realization | None = None) -> BuiltDiagram:
    """Build the closed-loop diagram of ``scenario`` (validated first), dispatching on level/form.

    ``realization`` defaults to ``scenario.realize(scenario)`` (pass one to reuse its draws).
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a scenario.Scenario, got {type(scenario).__name__}")
    scenario.validate()
    if realization is None:
        realization = realize(scenario)
    if scenario.level == "kinematic":
        if scenario.form == "per_agent":
            return _build_kinematic_per_agent(scenario, realization)
        return _build_kinematic_swarm(scenario, realization)
    if scenario.form == "swarm":
        raise ValueError("form: 'swarm' is only available on the kinematic level")
    return _build_dynamic(scenario, realization)


def _measurement_settings(scenario: Scenario, realization: Realization) -> dict:
    m = scenario.measurement
    h = float(m.sampling_period)
    settings = dict(
        num_agents=scenario.num_agents,
        sampling_period=h,
        noise=m.noise,
        magnitude=m.magnitude,
        translation_magnitude=m.translation_magnitude,
        seed=realization.noise_seed,
    )
    if m.exact_sampled_agents:
        noisy = m.noise != "none" or m.translation_magnitude > 0
        if noisy:
            settings["offset"] = h / 2  # the agents hold G[k+1] on (t_k, t_{k+1}]: no delay
        else:
            settings["sampling_period"] = 0.0  # the agents' outputs are already sampled
    return settings


def _build_kinematic_per_agent(scenario: Scenario, realization: Realization) -> BuiltDiagram:
    n = scenario.num_agents
    m = scenario.measurement
    builder = DiagramBuilder()
    agents = AddKinematicAgents(
        builder=builder,
        initial_poses=realization.initial_poses,
        sampled_period=m.sampling_period if m.exact_sampled_agents else None,
    )
    pose_bus = AddPoseBus(builder=builder, agents=agents)
    topology = AddSwitchingTopology(builder=builder, schedule=realization.schedule)
    measurement = AddMeasurement(
        builder=builder,
        poses_port=pose_bus.get_output_port(0),
        **_measurement_settings(scenario, realization),
    )
    controllers = AddConsensusControllers(
        builder=builder,
        law=scenario.law,
        num_agents=n,
        formation=realization.formation,
        poses_port=measurement.get_output_port(0),
        adjacency_port=topology.GetOutputPort("adjacency"),
        agents=agents,
    )
    twist_bus = AddTwistBus(builder=builder, controllers=controllers)
    sampled = m.sampling_period > 0
    loggers = AddLoggers(
        builder=builder,
        log_period=scenario.log_period,
        poses=pose_bus.get_output_port(0),
        twists=twist_bus.get_output_port(0),
        measured_poses=measurement.get_output_port(0) if sampled else None,
    )
    diagram = builder.Build()
    diagram.set_name(scenario.name)
    handles = dict(
        agents=agents,
        controllers=controllers,
        topology=topology,
        measurement=measurement,
        pose_bus=pose_bus,
        twist_bus=twist_bus,
    )
    return BuiltDiagram(diagram, realization, loggers, handles, scenario)


def _build_kinematic_swarm(scenario: Scenario, realization: Realization) -> BuiltDiagram:
    """``form: swarm``: the vectorized systems (``systems.swarm.build_swarm_diagram``).

    Same topology, measurement and logger blocks (and logger keys) as the per-agent form, with
    one ``KinematicSwarm`` and one ``SwarmConsensusController`` in place of the per-agent blocks.
    """
    from .systems.swarm import build_swarm_diagram

    return build_swarm_diagram(scenario, realization)


def _build_dynamic(scenario: Scenario, realization: Realization) -> BuiltDiagram:
    """The dynamic level through ``dynamic_builders.build_dynamic_diagram`` (fixed graphs)."""
    from .dynamic_builders import build_dynamic_diagram
    from .scenario import _inertias, _masses

    if realization.schedule.num_switches:
        raise ValueError(
            "graph: the dynamic level supports fixed graphs only (got a switching graph of kind "
            f"{scenario.graph.kind!r})"
        )
    diagram, dynamic = build_dynamic_diagram(
        adjacency=realization.initial_adjacency,
        law=scenario.dynamic.law,
        inertias=_inertias(scenario),
        masses=_masses(scenario),
        initial_poses=realization.initial_poses,
        initial_velocities=realization.initial_velocities,
        formation=realization.formation,
        plant=scenario.dynamic.plant,
        log_period=scenario.log_period,
    )
    diagram.set_name(scenario.name)
    loggers = {"poses": dynamic.pose_logger, "velocities": dynamic.velocity_logger}
    handles = dict(agents=dynamic.agents, controllers=dynamic.controllers, dynamic=dynamic)
    return BuiltDiagram(
        diagram, realization, loggers, handles, scenario, set_initial_state=dynamic.SetInitialState
    )
