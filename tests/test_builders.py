"""Builders and build: every Add* block, the four forms of build_diagram, one return shape.

* the named systems and ports of the per-agent form, the measurement variants, the sampled
  agents;
* every ``Add*`` function by hand: the kinematic blocks (per agent and swarm) close the loop
  and the two forms give the same numbers; the dynamic blocks (rigid-body agents and the
  MultibodyPlant agents) composed by hand give build_diagram's trajectories bit for bit;
* ``build_diagram``: one ``BuiltDiagram`` shape and one logger rule (keys, ``<key>_logger``
  names, sizes) for all four forms; bad input names the argument;
* layering: ``systems/`` imports neither the assembly layer nor the scenarios.
"""

import ast
import dataclasses
import pathlib
import warnings

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Multiplexer, PassThrough, VectorLogSink

from drake_consensus import builders
from drake_consensus.build import BuiltDiagram, build_diagram
from drake_consensus.dynamic_laws import DynamicLawSpec
from drake_consensus.edges import EdgeList
from drake_consensus.graphs import SwitchingSchedule, complete_graph
from drake_consensus.laws import LawSpec
from drake_consensus.layout import pack_poses
from drake_consensus.lie import make_pose, random_rotations, se3_exp
from drake_consensus.scenario import ScenarioWarning, load_scenario, realize
from drake_consensus.simulation import simulate
from drake_consensus.systems import (
    ConsensusController,
    KinematicAgent,
    KinematicSwarm,
    NoisyPoseSampler,
    RigidBodyAgent,
    SampledKinematicAgent,
    SampledKinematicSwarm,
    SwarmConsensusController,
    SwitchingTopology,
    TorqueForceController,
)
from drake_consensus.systems.ensemble import KinematicEnsemble

SYSTEMS = pathlib.Path(__file__).resolve().parents[1] / "drake_consensus" / "systems"


@pytest.fixture(autouse=True)
def _no_region_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        yield


def _names(diagram):
    return {s.get_name() for s in diagram.GetSystems()}


def _random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return make_pose(random_rotations(n, rng, max_angle=1.0), rng.uniform(size=(n, 3)))


# -- the per-agent form ------------------------------------------------------------------------


def test_per_agent_diagram_has_named_systems_and_ports():
    n = 4
    built = build_diagram(load_scenario(f"num_agents: {n}\nformation: {{kind: random}}"))
    names = _names(built.diagram)
    expected = {f"agent_{i}" for i in range(n)} | {f"controller_{i}" for i in range(n)}
    expected |= {
        "topology",
        "measurement",
        "pose_bus",
        "twist_bus",
        "poses_logger",
        "twists_logger",
    }
    assert expected <= names
    h = built.handles
    assert all(isinstance(a, KinematicAgent) for a in h["agents"])
    assert all(isinstance(c, ConsensusController) for c in h["controllers"])
    assert isinstance(h["topology"], SwitchingTopology) and isinstance(
        h["measurement"], PassThrough
    )
    assert h["pose_bus"].get_output_port(0).size() == 12 * n
    assert h["twist_bus"].get_output_port(0).size() == 6 * n
    assert h["controllers"][2].GetInputPort("adjacency").size() == n * n
    assert set(built.loggers) == {"poses", "twists"}
    np.testing.assert_array_equal(h["controllers"][0].formation, built.realization.formation)


def test_initial_poses_reach_the_pose_bus():
    built = build_diagram(load_scenario("num_agents: 3"))
    context = built.diagram.CreateDefaultContext()
    bus = (
        built.handles["pose_bus"]
        .get_output_port(0)
        .Eval(built.handles["pose_bus"].GetMyContextFromRoot(context))
    )
    G = bus.reshape(3, 12)
    np.testing.assert_allclose(
        G[:, :9].reshape(3, 3, 3), built.realization.initial_poses[:, :3, :3], atol=1e-12
    )
    np.testing.assert_allclose(G[:, 9:], built.realization.initial_poses[:, :3, 3], atol=1e-12)


@pytest.mark.parametrize(
    "measurement, kind, agent, loggers",
    [
        ("{sampling_period: 0.0}", PassThrough, KinematicAgent, {"poses", "twists"}),
        (
            "{sampling_period: 0.1}",
            NoisyPoseSampler,  # noise "none": the project's sample-and-hold, not a ZOH
            KinematicAgent,
            {"poses", "twists", "measured_poses"},
        ),
        ("{sampling_period: 0.1, noise: additive}", NoisyPoseSampler, KinematicAgent, None),
        (
            "{sampling_period: 0.1, exact_sampled_agents: true}",
            NoisyPoseSampler,
            SampledKinematicAgent,
            None,
        ),
        (
            "{sampling_period: 0.1, noise: on_manifold, exact_sampled_agents: true}",
            NoisyPoseSampler,
            SampledKinematicAgent,
            None,
        ),
    ],
)
def test_measurement_variants(measurement, kind, agent, loggers):
    built = build_diagram(load_scenario(f"measurement: {measurement}"))
    assert isinstance(built.handles["measurement"], kind)
    assert built.handles["measurement"].get_name() == "measurement"
    assert all(isinstance(a, agent) for a in built.handles["agents"])
    if loggers is not None:
        assert set(built.loggers) == loggers
    if kind is NoisyPoseSampler:
        assert built.handles["measurement"].seed == built.realization.noise_seed


def test_zoh_and_exact_sampled_agents_agree_at_samples():
    """Continuous agents behind a sample-and-hold integrate the held twist: the poses of the
    exact sampled agents, at every log sample."""
    text = (
        "horizon: 2.0\nlog_period: 0.1\nmeasurement: {sampling_period: 0.1}\n"
        "integrator: {accuracy: 1.0e-9}"
    )
    zoh = simulate(load_scenario(text))
    exact = simulate(load_scenario(text, {"measurement.exact_sampled_agents": True}))
    np.testing.assert_allclose(exact.times, zoh.times)
    np.testing.assert_allclose(exact.poses, zoh.poses, atol=1e-7)
    assert zoh.max_geodesic_disagreement()[-1] < 0.1 * zoh.max_geodesic_disagreement()[0]


# -- the Add* blocks by hand -------------------------------------------------------------------


def _kinematic_by_hand(form, G0, sampled_period=None):
    """The kinematic closed loop of law (10) on a complete graph from the Add* blocks alone."""
    n = G0.shape[0]
    law = LawSpec(kind="first_relative")
    b = DiagramBuilder()
    topology = builders.AddSwitchingTopology(
        builder=b, schedule=SwitchingSchedule.fixed(complete_graph(n))
    )
    if form == "per_agent":
        agents = builders.AddKinematicAgents(
            builder=b, initial_poses=G0, sampled_period=sampled_period
        )
        poses = builders.AddPoseBus(builder=b, agents=agents).get_output_port(0)
    elif sampled_period is None:
        plant = builders.AddKinematicSwarm(builder=b, initial_poses=G0)
        poses = plant.GetOutputPort("poses")
    else:
        plant = builders.AddSampledKinematicSwarm(
            builder=b, period=sampled_period, initial_poses=G0
        )
        poses = plant.GetOutputPort("poses")
    meas = builders.AddMeasurement(builder=b, num_agents=n, sampling_period=0.0, poses_port=poses)
    inputs = dict(
        builder=b,
        law=law,
        num_agents=n,
        poses_port=meas.get_output_port(0),
        adjacency_port=topology.GetOutputPort("adjacency"),
    )
    if form == "per_agent":
        controllers = builders.AddConsensusControllers(agents=agents, **inputs)
        twists = builders.AddTwistBus(builder=b, controllers=controllers).get_output_port(0)
        systems = agents + controllers
    else:
        controller = builders.AddSwarmConsensusController(plant=plant, **inputs)
        twists = controller.GetOutputPort("twists")
        systems = [plant, controller]
    loggers = builders.AddLoggers(builder=b, log_period=0.5, poses=poses, twists=twists)
    return BuiltDiagram(b.Build(), None, loggers, {}), systems


@pytest.mark.parametrize("sampled_period", [None, 0.1], ids=["continuous", "sampled"])
def test_kinematic_add_functions_by_hand_close_the_loop_in_both_forms(sampled_period):
    """The Add* blocks compose without build_diagram; per-agent and swarm blocks agree."""
    n = 3
    G0 = _random_poses(n)
    per_agent, agents = _kinematic_by_hand("per_agent", G0, sampled_period)
    swarm, (plant, controller) = _kinematic_by_hand("swarm", G0, sampled_period)
    expected = SampledKinematicAgent if sampled_period else KinematicAgent
    assert [type(a) for a in agents[:n]] == [expected] * n
    assert [a.get_name() for a in agents] == [f"agent_{i}" for i in range(n)] + [
        f"controller_{i}" for i in range(n)
    ]
    assert isinstance(plant, SampledKinematicSwarm if sampled_period else KinematicSwarm)
    assert plant.get_name() == ("sampled_kinematic_swarm" if sampled_period else "kinematic_swarm")
    assert isinstance(controller, SwarmConsensusController)
    assert controller.get_name() == "swarm_controller"
    a = simulate(per_agent, horizon=5.0)
    b = simulate(swarm, horizon=5.0)
    assert a.times[-1] == pytest.approx(5.0)
    assert a.velocities.shape == (11, n, 6)
    assert a.max_geodesic_disagreement()[-1] < 1e-2 * a.max_geodesic_disagreement()[0]
    np.testing.assert_array_equal(b.poses, a.poses)  # the same ODE, bit for bit
    np.testing.assert_array_equal(b.velocities, a.velocities)


def test_sampled_swarm_propagates_exactly_over_one_period():
    """G_i[k] = G_i[k-1] exp(h xi_i^) at every sample t_k = k h (the first one at t = 0), and
    the exact flow of the held twist in between."""
    n, h = 2, 0.25
    G0 = _random_poses(n, seed=1)
    xi = np.array([[0.3, -0.2, 0.1, 1.0, 0.0, -0.5], [0.0, 0.4, 0.2, 0.0, 0.7, 0.1]])
    b = DiagramBuilder()
    plant = builders.AddSampledKinematicSwarm(builder=b, period=h, initial_poses=G0)
    diagram = b.Build()
    context = diagram.CreateDefaultContext()
    plant.GetInputPort("twists").FixValue(plant.GetMyContextFromRoot(context), xi.ravel())
    simulator = Simulator(diagram, context)
    step = se3_exp(xi * h)
    half = se3_exp(xi * h / 2)
    for k in (1, 2):
        simulator.AdvanceTo(h * k)  # the sample at k h
        G = plant.GetPoses(plant.GetMyContextFromRoot(simulator.get_context()))
        np.testing.assert_allclose(G, G0 @ np.linalg.matrix_power(step, k), atol=1e-12)
        simulator.AdvanceTo(h * (k + 0.5))  # half-way to the next one
        G = plant.GetPoses(plant.GetMyContextFromRoot(simulator.get_context()))
        np.testing.assert_allclose(G, G0 @ np.linalg.matrix_power(step, k) @ half, atol=1e-12)


def _dynamic_by_hand(scenario, realization):
    """The dynamic closed loop of ``scenario`` composed from the Add* blocks alone."""
    r = realization
    b = DiagramBuilder()
    data = dict(
        inertias=r.inertias,
        masses=r.masses,
        initial_poses=r.initial_poses,
        initial_velocities=r.initial_velocities,
    )
    set_initial_state = None
    if scenario.dynamic.plant == "rigid_body":
        agents = builders.AddRigidBodyAgents(builder=b, **data)
        poses = builders.AddPoseBus(builder=b, agents=agents).get_output_port(0)
        velocities = builders.AddVelocityBus(builder=b, agents=agents).get_output_port(0)
    else:
        agents = builders.AddMultibodyAgents(builder=b, **data)
        poses, velocities = agents.get_poses_output_port(), agents.get_velocities_output_port()
        set_initial_state = agents.SetInitialState
    model = dict(inertias=r.inertias, masses=r.masses, formation=r.formation)
    controllers = builders.AddTorqueForceControllers(
        builder=b,
        adjacency=r.initial_adjacency,
        law=scenario.dynamic.law,
        poses_port=poses,
        velocities_port=velocities,
        agents=agents if scenario.dynamic.plant == "rigid_body" else None,
        **model,
    )
    if scenario.dynamic.plant == "multibody":
        wrenches = builders.AddWrenchBus(builder=b, controllers=controllers)
        b.Connect(wrenches.get_output_port(0), agents.get_wrenches_input_port())
    loggers = builders.AddLoggers(
        builder=b, log_period=scenario.log_period, poses=poses, velocities=velocities
    )
    built = BuiltDiagram(b.Build(), r, loggers, {}, scenario, set_initial_state)
    return built, agents, controllers


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["rigid_body", "multibody"])
def test_dynamic_add_functions_by_hand_are_build_diagrams_form(plant):
    """AddRigidBodyAgents / AddMultibodyAgents + AddTorqueForceControllers + buses + loggers
    give the trajectory of build_diagram's dynamic form, bit for bit (formation, velocities)."""
    scenario = load_scenario(
        "num_agents: 3\nlevel: dynamic\nhorizon: 1.0\nlog_period: 0.1\n"
        "formation: {kind: random}\n"
        "initial: {angular_velocities: gaussian, linear_velocities: gaussian}\n"
        f"dynamic: {{plant: {plant}, law: {{rotation: relative}}}}"
    )
    realization = realize(scenario)
    by_hand, agents, controllers = _dynamic_by_hand(scenario, realization)
    if plant == "rigid_body":
        assert [type(a) for a in agents] == [RigidBodyAgent] * 3
        assert [a.get_name() for a in agents] == ["agent_0", "agent_1", "agent_2"]
    else:
        assert isinstance(agents, builders.MultibodyAgents) and agents.num_agents == 3
        assert [body.name() for body in agents.bodies] == ["agent_0", "agent_1", "agent_2"]
    assert [type(c) for c in controllers] == [TorqueForceController] * 3
    assert [c.get_name() for c in controllers] == ["controller_0", "controller_1", "controller_2"]
    a = simulate(by_hand)
    b = simulate(build_diagram(scenario, realization=realization))
    np.testing.assert_allclose(a.velocities[0], realization.initial_velocities, atol=1e-12)
    assert np.abs(a.poses[-1] - a.poses[0]).max() > 0.01  # it moved
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.velocities, b.velocities)


def test_bus_functions_gather_their_ports_in_agent_order():
    n = 3
    G0 = _random_poses(n, seed=2)
    b = DiagramBuilder()
    agents = builders.AddRigidBodyAgents(
        builder=b, inertias=np.eye(3), masses=np.ones(n), initial_poses=G0
    )
    pose_bus = builders.AddPoseBus(builder=b, agents=agents)
    velocity_bus = builders.AddVelocityBus(builder=b, agents=agents)
    controllers = builders.AddTorqueForceControllers(
        builder=b,
        adjacency=complete_graph(n),
        law=DynamicLawSpec(),
        inertias=np.eye(3),
        masses=np.ones(n),
        poses_port=pose_bus.get_output_port(0),
        velocities_port=velocity_bus.get_output_port(0),
    )
    wrench_bus = builders.AddWrenchBus(builder=b, controllers=controllers)
    for mux, name, size in [
        (pose_bus, "pose_bus", 12 * n),
        (velocity_bus, "velocity_bus", 6 * n),
        (wrench_bus, "wrench_bus", 6 * n),
    ]:
        assert isinstance(mux, Multiplexer) and mux.get_name() == name
        assert mux.get_output_port(0).size() == size
    xi = np.arange(6 * n, dtype=float).reshape(n, 6) / 10
    context = b.Build().CreateDefaultContext()
    for i, agent in enumerate(agents):
        agent.SetPoseAndVelocity(agent.GetMyMutableContextFromRoot(context), G0[i], xi[i])
    velocities = velocity_bus.get_output_port(0).Eval(velocity_bus.GetMyContextFromRoot(context))
    np.testing.assert_array_equal(velocities, xi.ravel())
    wrenches = wrench_bus.get_output_port(0).Eval(wrench_bus.GetMyContextFromRoot(context))
    for i, controller in enumerate(controllers):
        own = controller.GetOutputPort("wrench").Eval(controller.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(wrenches[6 * i : 6 * i + 6], own)
    assert np.abs(wrenches).max() > 0  # non-trivial wrenches


def test_add_kinematic_ensemble_holds_every_run():
    """R runs of n agents in one named system; its pose output is the runs' pose buses."""
    R, n = 2, 3
    G0 = np.stack([_random_poses(n, seed=k) for k in range(R)])
    runs = dict(
        law=LawSpec(kind="first_relative"),
        initial_poses=G0,
        edge_lists=[EdgeList.from_adjacency(complete_graph(n))] * R,
        horizon=1.0,
    )
    b = DiagramBuilder()
    ensemble = builders.AddKinematicEnsemble(builder=b, **runs)
    assert isinstance(ensemble, KinematicEnsemble) and ensemble.get_name() == "ensemble"
    context = b.Build().CreateDefaultContext()
    poses = ensemble.GetOutputPort("poses").Eval(ensemble.GetMyContextFromRoot(context))
    np.testing.assert_allclose(poses, pack_poses(G0.reshape(R * n, 4, 4)), atol=1e-12)
    with pytest.raises(ValueError, match="builder must be a pydrake DiagramBuilder"):
        builders.AddKinematicEnsemble(builder=None, **runs)


def test_add_function_errors():
    with pytest.raises(ValueError, match="builder must be a pydrake DiagramBuilder"):
        builders.AddKinematicAgents(builder=None, initial_poses=np.eye(4)[None])
    b = DiagramBuilder()
    with pytest.raises(ValueError, match=r"initial_poses must be a stack of poses"):
        builders.AddKinematicAgents(builder=b, initial_poses=np.eye(4))
    with pytest.raises(ValueError, match="initial_poses must hold at least one pose"):
        builders.AddKinematicAgents(builder=b, initial_poses=np.zeros((0, 4, 4)))
    with pytest.raises(ValueError, match="sampled_period must be a finite positive"):
        builders.AddKinematicAgents(builder=b, initial_poses=np.eye(4)[None], sampled_period=0.0)
    with pytest.raises(ValueError, match="builder must be a pydrake DiagramBuilder"):
        builders.AddKinematicSwarm(builder="b", initial_poses=np.eye(4)[None])
    with pytest.raises(ValueError, match="period must be a finite positive"):
        builders.AddSampledKinematicSwarm(builder=b, period=-1.0, initial_poses=np.eye(4)[None])
    with pytest.raises(ValueError, match="needs a sampling_period > 0"):
        builders.AddMeasurement(builder=b, num_agents=2, sampling_period=0.0, noise="additive")
    with pytest.raises(ValueError, match="num_agents must be an integer >= 1, got True"):
        builders.AddMeasurement(builder=b, num_agents=True, sampling_period=0.1)
    with pytest.raises(ValueError, match="offset must be a finite non-negative number"):
        builders.AddMeasurement(builder=b, num_agents=2, sampling_period=0.1, offset=-0.1)
    with pytest.raises(ValueError, match="agents must be a non-empty list"):
        builders.AddPoseBus(builder=b, agents=[])
    with pytest.raises(ValueError, match="agents must be a non-empty list"):
        builders.AddVelocityBus(builder=b, agents=[])
    with pytest.raises(ValueError, match="controllers must be a non-empty list"):
        builders.AddWrenchBus(builder=b, controllers=[])
    with pytest.raises(ValueError, match="agents must hold num_agents = 2"):
        builders.AddConsensusControllers(builder=b, law=LawSpec(), num_agents=2, agents=[])
    with pytest.raises(ValueError, match=r"num_agents must be an integer >= 1, got 2\.0"):
        builders.AddConsensusControllers(builder=b, law=LawSpec(), num_agents=2.0)
    with pytest.raises(ValueError, match=r"law must be a laws\.LawSpec"):
        builders.AddSwarmConsensusController(builder=b, law="first_absolute", num_agents=2)
    with pytest.raises(ValueError, match=r"inertias\[1\] must be positive definite"):
        builders.AddRigidBodyAgents(
            builder=b, inertias=np.stack([np.eye(3), -np.eye(3)]), masses=1.0
        )
    with pytest.raises(ValueError, match=r"initial_velocities must have shape \(2, 6\)"):
        builders.AddRigidBodyAgents(
            builder=b, inertias=np.eye(3), masses=np.ones(2), initial_velocities=np.zeros(6)
        )
    with pytest.raises(ValueError, match="cannot infer the number of agents"):
        builders.AddRigidBodyAgents(builder=b, inertias=np.eye(3), masses=1.0)
    with pytest.raises(ValueError, match="triangle inequality"):
        builders.AddMultibodyAgents(builder=b, inertias=np.diag([1.0, 1.0, 3.0]), masses=[1.0])
    with pytest.raises(ValueError, match="agents must hold num_agents = 2"):
        builders.AddTorqueForceControllers(
            builder=b,
            adjacency=complete_graph(2),
            law=DynamicLawSpec(),
            inertias=np.eye(3),
            masses=1.0,
            agents=[],
        )
    with pytest.raises(ValueError, match=r"masses\[1\] must be positive"):
        builders.AddTorqueForceControllers(
            builder=b, adjacency=complete_graph(2), law=DynamicLawSpec(), inertias=np.eye(3),
            masses=[1.0, 0.0],
        )  # fmt: skip
    with pytest.raises(ValueError, match="log_period must be a finite positive"):
        builders.AddLoggers(builder=b, log_period=-1.0)


# -- build_diagram: one shape, one logger rule -------------------------------------------------

KINEMATIC_LOGS = ["poses", "twists", "measured_poses"]
FORMS = {
    "per_agent": ("measurement: {sampling_period: 0.1}", KINEMATIC_LOGS),
    "swarm": ("form: swarm\nmeasurement: {sampling_period: 0.1}", KINEMATIC_LOGS),
    "rigid_body": ("level: dynamic", ["poses", "velocities"]),
    "multibody": ("level: dynamic\ndynamic: {plant: multibody}", ["poses", "velocities"]),
}
SIZES = {"poses": 12, "measured_poses": 12, "twists": 6, "velocities": 6}
HANDLES = {
    "per_agent": {"agents", "controllers", "topology", "measurement", "pose_bus", "twist_bus"},
    "swarm": {"agents", "controllers", "topology", "measurement", "pose_bus", "twist_bus"}
    | {"plant", "controller"},
    "rigid_body": {"agents", "controllers", "pose_bus", "velocity_bus"},
    "multibody": {"agents", "controllers", "plant", "wrench_bus"},
}


@pytest.mark.parametrize("form", list(FORMS))
def test_every_form_has_one_return_shape_and_one_logger_rule(form):
    text, keys = FORMS[form]
    n = 4
    scenario = load_scenario(f"num_agents: {n}\nname: the_{form}\n{text}")
    built = build_diagram(scenario)
    assert isinstance(built, BuiltDiagram)
    assert built.scenario is scenario and built.realization.num_agents == n
    assert built.diagram.get_name() == f"the_{form}"
    assert list(built.loggers) == keys
    names = _names(built.diagram)
    for key, sink in built.loggers.items():
        assert isinstance(sink, VectorLogSink)
        assert sink.get_name() == f"{key}_logger" and f"{key}_logger" in names
        assert sink.get_input_port().size() == SIZES[key] * n
    assert not {"pose_logger", "velocity_logger"} & names  # one naming rule
    assert set(built.handles) == HANDLES[form]
    assert len(built.handles["controllers"]) == (1 if form == "swarm" else n)
    assert (built.set_initial_state is not None) == (form == "multibody")
    result = simulate(built, horizon=0.2)
    np.testing.assert_allclose(result.poses[0], built.realization.initial_poses, atol=1e-12)
    assert result.velocities.shape == (result.num_samples, n, 6)


def test_multibody_initial_state_writes_the_initial_velocities():
    scenario = load_scenario(
        "num_agents: 3\nlevel: dynamic\ndynamic: {plant: multibody}\n"
        "initial: {angular_velocities: gaussian, linear_velocities: gaussian}"
    )
    built = build_diagram(scenario)
    xi0 = built.realization.initial_velocities
    assert np.abs(xi0).max() > 0.01
    context = built.diagram.CreateDefaultContext()
    agents = built.handles["agents"]
    adapter_context = agents.state_adapter.GetMyContextFromRoot(context)
    port = agents.get_velocities_output_port()
    np.testing.assert_array_equal(port.Eval(adapter_context), np.zeros(18))  # no defaults
    built.set_initial_state(context)
    np.testing.assert_allclose(port.Eval(adapter_context), xi0.ravel(), atol=1e-12)


def test_build_diagram_errors():
    with pytest.raises(ValueError, match=r"scenario must be a scenario\.Scenario"):
        build_diagram("num_agents: 3")
    scenario = load_scenario("num_agents: 3")
    with pytest.raises(ValueError, match=r"realization must be a scenario\.Realization"):
        build_diagram(scenario, realization={"initial_poses": np.eye(4)})
    with pytest.raises(ValueError, match="realization has 4 agents, but the scenario's num_"):
        build_diagram(scenario, realization=realize(load_scenario("num_agents: 4")))
    dynamic = load_scenario("num_agents: 3\nlevel: dynamic")
    with pytest.raises(ValueError, match="realization has no inertias and masses"):
        build_diagram(dynamic, realization=realize(scenario))
    edited = dataclasses.replace(scenario, num_agents=0)
    with pytest.raises(ValueError, match="num_agents"):
        build_diagram(edited)


def test_swarm_and_per_agent_simulate_alike():
    text = "horizon: 1.0\nformation: {kind: random}\ngraph: {kind: switching_random}"
    a = simulate(load_scenario(text))
    b = simulate(load_scenario(text, {"form": "swarm"}))
    np.testing.assert_array_equal(a.poses, b.poses)


# -- layering --------------------------------------------------------------------------------


def _imported_modules(path: pathlib.Path) -> set[str]:
    modules = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            modules.add("." * node.level + (node.module or ""))
            modules.update("." * node.level + alias.name for alias in node.names)
        elif isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
    return modules


@pytest.mark.parametrize("path", sorted(SYSTEMS.glob("*.py")), ids=lambda p: p.stem)
def test_systems_never_import_the_assembly_layer(path):
    """Leaf systems import the maths core and systems/ only (no cycle through the builders)."""
    upper = {"builders", "build", "scenario", "simulation", "dynamic_builders"}
    for module in _imported_modules(path):
        parts = module.lstrip(".").split(".")
        assert not (module.startswith("..") and parts[0] in upper), (path.name, module)
        assert not (parts[0] == "drake_consensus" and parts[1:2] and parts[1] in upper), module
