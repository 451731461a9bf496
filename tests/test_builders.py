"""Builders: the expected named systems and ports, measurement variants, sampled-agent identity."""

import warnings

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough, ZeroOrderHold

from drake_consensus import builders
from drake_consensus.graphs import SwitchingSchedule, complete_graph
from drake_consensus.laws import LawSpec
from drake_consensus.lie import make_pose, random_rotations
from drake_consensus.scenario import ScenarioWarning, load_scenario
from drake_consensus.simulation import simulate
from drake_consensus.systems import (
    ConsensusController,
    KinematicAgent,
    NoisyPoseSampler,
    SampledKinematicAgent,
    SwitchingTopology,
)


@pytest.fixture(autouse=True)
def _no_region_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        yield


def _names(diagram):
    return {s.get_name() for s in diagram.GetSystems()}


def test_per_agent_diagram_has_named_systems_and_ports():
    n = 4
    built = builders.build_diagram(load_scenario(f"num_agents: {n}\nformation: {{kind: random}}"))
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
    built = builders.build_diagram(load_scenario("num_agents: 3"))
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
            ZeroOrderHold,
            KinematicAgent,
            {"poses", "twists", "measured_poses"},
        ),
        ("{sampling_period: 0.1, noise: additive}", NoisyPoseSampler, KinematicAgent, None),
        (
            "{sampling_period: 0.1, exact_sampled_agents: true}",
            PassThrough,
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
    built = builders.build_diagram(load_scenario(f"measurement: {measurement}"))
    assert isinstance(built.handles["measurement"], kind)
    assert built.handles["measurement"].get_name() == "measurement"
    assert all(isinstance(a, agent) for a in built.handles["agents"])
    if loggers is not None:
        assert set(built.loggers) == loggers
    if kind is NoisyPoseSampler:
        assert built.handles["measurement"].seed == built.realization.noise_seed


def test_zoh_and_exact_sampled_agents_agree_at_samples():
    """Continuous agents behind a ZOH integrate the held twist: the poses of exact propagation."""
    text = (
        "horizon: 2.0\nlog_period: 0.1\nmeasurement: {sampling_period: 0.1}\n"
        "integrator: {accuracy: 1.0e-9}"
    )
    zoh = simulate(load_scenario(text))
    exact = simulate(load_scenario(text, {"measurement.exact_sampled_agents": True}))
    np.testing.assert_allclose(exact.times, zoh.times)
    np.testing.assert_allclose(exact.poses, zoh.poses, atol=1e-7)
    assert zoh.max_geodesic_disagreement()[-1] < 0.1 * zoh.max_geodesic_disagreement()[0]


def test_add_functions_by_hand():
    """The Add* functions compose into a closed loop without build_diagram."""
    n = 3
    rng = np.random.default_rng(0)
    G0 = make_pose(random_rotations(n, rng, max_angle=1.0), rng.uniform(size=(n, 3)))
    b = DiagramBuilder()
    agents = builders.AddKinematicAgents(builder=b, initial_poses=G0)
    bus = builders.AddPoseBus(builder=b, agents=agents)
    topology = builders.AddSwitchingTopology(
        builder=b, schedule=SwitchingSchedule.fixed(complete_graph(n))
    )
    meas = builders.AddMeasurement(
        builder=b, num_agents=n, sampling_period=0.0, poses_port=bus.get_output_port(0)
    )
    controllers = builders.AddConsensusControllers(
        builder=b,
        law=LawSpec(kind="first_relative"),
        num_agents=n,
        poses_port=meas.get_output_port(0),
        adjacency_port=topology.GetOutputPort("adjacency"),
        agents=agents,
    )
    twists = builders.AddTwistBus(builder=b, controllers=controllers)
    loggers = builders.AddLoggers(
        builder=b, log_period=0.5, poses=bus.get_output_port(0), twists=twists.get_output_port(0)
    )
    built = builders.BuiltDiagram(b.Build(), None, loggers, {})
    result = simulate(built, horizon=5.0)
    assert result.times[-1] == pytest.approx(5.0)
    assert result.max_geodesic_disagreement()[-1] < 1e-3
    assert result.velocities.shape == (11, n, 6)


def test_add_function_errors():
    with pytest.raises(ValueError, match="builder must be a pydrake DiagramBuilder"):
        builders.AddKinematicAgents(builder=None, initial_poses=np.eye(4)[None])
    b = DiagramBuilder()
    with pytest.raises(ValueError, match=r"initial_poses must have shape \(n, 4, 4\)"):
        builders.AddKinematicAgents(builder=b, initial_poses=np.eye(4))
    with pytest.raises(ValueError, match="sampled_period must be a finite positive"):
        builders.AddKinematicAgents(builder=b, initial_poses=np.eye(4)[None], sampled_period=0.0)
    with pytest.raises(ValueError, match="needs a sampling_period > 0"):
        builders.AddMeasurement(builder=b, num_agents=2, sampling_period=0.0, noise="additive")
    with pytest.raises(ValueError, match="agents must be a non-empty list"):
        builders.AddPoseBus(builder=b, agents=[])
    with pytest.raises(ValueError, match="agents must hold num_agents = 2"):
        builders.AddConsensusControllers(builder=b, law=LawSpec(), num_agents=2, agents=[])
    with pytest.raises(ValueError, match="log_period must be a finite positive"):
        builders.AddLoggers(builder=b, log_period=-1.0)
    with pytest.raises(ValueError, match=r"scenario must be a scenario\.Scenario"):
        builders.build_diagram("num_agents: 3")


def test_swarm_and_dynamic_dispatch():
    swarm = builders.build_diagram(load_scenario("form: swarm"))
    assert {"topology", "measurement", "poses_logger"} <= _names(swarm.diagram)
    assert set(swarm.loggers) >= {"poses", "twists"}
    dynamic = builders.build_diagram(load_scenario("level: dynamic"))
    assert set(dynamic.loggers) == {"poses", "velocities"}
    assert dynamic.set_initial_state is not None


def test_swarm_and_per_agent_simulate_alike():
    text = "horizon: 1.0\nformation: {kind: random}\ngraph: {kind: switching_random}"
    a = simulate(load_scenario(text))
    b = simulate(load_scenario(text, {"form": "swarm"}))
    np.testing.assert_allclose(a.poses, b.poses, atol=1e-9)
