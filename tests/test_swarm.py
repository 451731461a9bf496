"""The swarm (vectorized) form against the per-agent form and the maths core."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer
from scalar_conversion import AutoDiffXd, check_scalar_conversion

from drake_consensus import graphs, laws, lie
from drake_consensus.build import build_diagram
from drake_consensus.builders import AddKinematicSwarm, AddSwarmConsensusController
from drake_consensus.edges import EdgeList
from drake_consensus.layout import pack_adjacency, pack_poses, unpack_poses
from drake_consensus.scenario import Scenario, load_scenario, realize
from drake_consensus.systems.consensus_controller import ConsensusController
from drake_consensus.systems.kinematic_agent import KinematicAgent, SampledKinematicAgent
from drake_consensus.systems.swarm import (
    KinematicSwarm,
    KinematicSwarm_,
    SampledKinematicSwarm,
    SwarmConsensusController,
    SwarmConsensusController_,
    kinematic_state_derivative,
)
from drake_consensus.systems.switching_topology import SwitchingTopology

LAWS = {
    "(9)": laws.LawSpec(kind="first_absolute"),
    "(10)": laws.LawSpec(kind="first_relative"),
    "(11)+(14) modified_rodrigues": laws.LawSpec(
        kind="second", rotation="absolute", translation="relative",
        representation="modified_rodrigues", rotation_gain=0.7,
    ),
    "(12)+(13) axis_angle": laws.LawSpec(
        kind="second", rotation="relative", translation="absolute", translation_gain=2.0
    ),
    "feedback_linearized+(14)": laws.LawSpec(
        kind="second", rotation="feedback_linearized", translation="relative",
        representation="axis_angle",
    ),
}  # fmt: skip


def _poses(n, rng, max_angle=2.0):
    return lie.make_pose(lie.random_rotations(n, rng, max_angle=max_angle), rng.random((n, 3)))


def test_plant_derivative_equals_stacked_per_agent_derivatives():
    rng = np.random.default_rng(1)
    n = 6
    G = _poses(n, rng, max_angle=np.pi)
    xi = rng.standard_normal((n, 6))
    dut = KinematicSwarm(initial_poses=G, norm_stabilization=0.8)
    context = dut.CreateDefaultContext()
    # Off the unit sphere, so that the norm-stabilisation term is exercised too.
    x = context.get_continuous_state_vector().CopyToVector().reshape(n, 7)
    x[:, :4] *= rng.uniform(0.9, 1.1, size=(n, 1))
    context.SetContinuousState(x.ravel())
    dut.get_input_port(0).FixValue(context, xi.ravel())
    expected_dx, expected_pose = [], []
    for i in range(n):
        agent = KinematicAgent(initial_pose=G[i], norm_stabilization=0.8)
        agent_context = agent.CreateDefaultContext()
        agent_context.SetContinuousState(x[i])
        agent.get_input_port(0).FixValue(agent_context, xi[i])
        expected_dx.append(agent.EvalTimeDerivatives(agent_context).CopyToVector())
        expected_pose.append(agent.get_output_port(0).Eval(agent_context))
    # One shared kinematics function whose rows do not depend on the batch: bit for bit.
    dx = dut.EvalTimeDerivatives(context).CopyToVector()
    np.testing.assert_array_equal(dx, np.concatenate(expected_dx))
    poses = dut.get_output_port(0).Eval(context)
    np.testing.assert_array_equal(poses, np.concatenate(expected_pose))
    assert not dut.HasDirectFeedthrough(0, 0)


def test_plant_derivative_is_dG_dt_equals_G_xi_hat():
    """Finite difference of the pose along x + h dx/dt equals G xi^ (an independent identity)."""
    rng = np.random.default_rng(2)
    n = 4
    G = _poses(n, rng, max_angle=np.pi)
    xi = rng.standard_normal((n, 6))
    dut = KinematicSwarm(initial_poses=G)
    x = dut.CreateDefaultContext().get_continuous_state_vector().CopyToVector().reshape(n, 7)
    dx = kinematic_state_derivative(x, xi)
    h = 1e-6
    pose = unpack_poses
    context = dut.CreateDefaultContext()
    samples = []
    for sign in (1.0, -1.0):
        context.SetContinuousState((x + sign * h * dx).ravel())
        samples.append(pose(dut.get_output_port(0).Eval(context), n))
    dG = (samples[0] - samples[1]) / (2 * h)
    np.testing.assert_allclose(dG, G @ lie.twist_hat(xi), atol=1e-8)


@pytest.mark.parametrize("name", list(LAWS))
@pytest.mark.parametrize("with_formation", [False, True])
def test_controller_equals_evaluate_law_and_stacked_per_agent_controllers(name, with_formation):
    rng = np.random.default_rng(3)
    n = 7
    law = LAWS[name]
    G = _poses(n, rng, max_angle=1.0)
    G_star = _poses(n, rng, max_angle=0.5) if with_formation else None
    A = graphs.random_quasi_strongly_connected(n, rng, density=0.3)
    A[2, :] = 0.0  # agent 2 receives nothing: its twist is zero
    dut = SwarmConsensusController(num_agents=n, law=law, formation=G_star)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("poses").FixValue(context, pack_poses(G))
    dut.GetInputPort("adjacency").FixValue(context, pack_adjacency(A))
    twists = dut.GetOutputPort("twists").Eval(context).reshape(n, 6)
    expected = laws.evaluate_law(law, G, EdgeList.from_adjacency(A), G_star)
    np.testing.assert_allclose(twists, expected, rtol=0, atol=1e-14)
    assert np.all(twists[2] == 0)
    per_agent = []
    for i in range(n):
        controller = ConsensusController(agent_index=i, num_agents=n, law=law, formation=G_star)
        c = controller.CreateDefaultContext()
        controller.GetInputPort("poses").FixValue(c, pack_poses(G))
        controller.GetInputPort("adjacency").FixValue(c, pack_adjacency(A))
        per_agent.append(controller.GetOutputPort("twist").Eval(c))
    # The same kernel on the same per-edge data, in the same order: bit for bit.
    np.testing.assert_array_equal(twists, np.reshape(per_agent, (n, 6)))


def _build(form, G0, schedule, law, formation=None, log_period=0.05):
    n = G0.shape[0]
    builder = DiagramBuilder()
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    if form == "swarm":
        plant = AddKinematicSwarm(builder=builder, initial_poses=G0)
        controller = AddSwarmConsensusController(
            builder=builder, law=law, num_agents=n, formation=formation
        )
        builder.Connect(plant.GetOutputPort("poses"), controller.GetInputPort("poses"))
        builder.Connect(topology.GetOutputPort("adjacency"), controller.GetInputPort("adjacency"))
        builder.Connect(controller.GetOutputPort("twists"), plant.GetInputPort("twists"))
        bus = plant.GetOutputPort("poses")
    else:
        agents = [builder.AddSystem(KinematicAgent(initial_pose=G0[i])) for i in range(n)]
        mux = builder.AddSystem(Multiplexer([12] * n))
        for i, agent in enumerate(agents):
            builder.Connect(agent.GetOutputPort("pose"), mux.get_input_port(i))
            controller = builder.AddSystem(
                ConsensusController(agent_index=i, num_agents=n, law=law, formation=formation)
            )
            builder.Connect(mux.get_output_port(0), controller.GetInputPort("poses"))
            builder.Connect(
                topology.GetOutputPort("adjacency"), controller.GetInputPort("adjacency")
            )
            builder.Connect(controller.GetOutputPort("twist"), agent.GetInputPort("twist"))
        bus = mux.get_output_port(0)
    logger = LogVectorOutput(bus, builder, publish_period=log_period)
    return builder.Build(), logger, (controller if form == "swarm" else None)


def _simulate(diagram, logger, horizon, accuracy):
    simulator = Simulator(diagram)
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta3", accuracy=accuracy, max_step_size=0.1),
        simulator,
    )
    simulator.AdvanceTo(horizon)
    log = logger.FindLog(simulator.get_context())
    return log.sample_times().copy(), log.data().copy(), simulator


@pytest.mark.slow
@pytest.mark.parametrize("name", ["(9)", "(10)", "(11)+(14) modified_rodrigues"])
def test_per_agent_and_swarm_diagrams_agree_under_switching(name):
    rng = np.random.default_rng(4)
    n, horizon = 4, 1.5
    G0 = _poses(n, rng, max_angle=np.pi / 2)
    G_star = _poses(n, rng, max_angle=0.5) if name == "(10)" else None
    schedule = graphs.random_switching_schedule(n, rng, period=0.25, horizon=horizon)
    runs = {}
    for form in ("per_agent", "swarm"):
        diagram, logger, _ = _build(form, G0, schedule, LAWS[name], G_star)
        runs[form] = _simulate(diagram, logger, horizon, accuracy=1e-8)
    (t_a, X_a, _), (t_s, X_s, _) = runs["per_agent"], runs["swarm"]
    # The same ODE on the same state vector: the integrator takes the same steps.
    assert runs["per_agent"][2].get_num_steps_taken() == runs["swarm"][2].get_num_steps_taken()
    np.testing.assert_array_equal(t_a, t_s)
    np.testing.assert_array_equal(X_a, X_s)  # the same ODE, bit for bit
    assert np.abs(X_s[:, -1] - X_s[:, 0]).max() > 1e-2  # the agents did move


def test_edge_list_is_derived_only_at_switching_events():
    rng = np.random.default_rng(5)
    n, horizon, period = 5, 1.0, 0.1
    schedule = graphs.random_switching_schedule(n, rng, period=period, horizon=horizon)
    diagram, logger, controller = _build(
        "swarm", _poses(n, rng), schedule, LAWS["(9)"], log_period=0.01
    )
    *_, simulator = _simulate(diagram, logger, horizon, accuracy=1e-6)
    evaluations = simulator.get_num_steps_taken()
    # One derivation for the initial graph plus one per switch (t = 0.1, ..., 0.9); the
    # integrator evaluated the controller in far more contexts than that.
    assert controller.num_edge_list_derivations == schedule.num_switches + 1
    assert evaluations > 5 * controller.num_edge_list_derivations
    context = controller.GetMyContextFromRoot(simulator.get_context())
    A_now = schedule.adjacency_at(simulator.get_context().get_time() - 1e-9)
    np.testing.assert_array_equal(controller.EvalEdgeList(context).to_adjacency(), A_now)


def test_sampled_swarm_equals_stacked_sampled_agents():
    rng = np.random.default_rng(6)
    n, h = 3, 0.1
    G0 = _poses(n, rng, max_angle=np.pi)
    xi = rng.standard_normal((n, 6))
    dut = SampledKinematicSwarm(period=h, initial_poses=G0)
    simulator = Simulator(dut)
    dut.get_input_port(0).FixValue(simulator.get_mutable_context(), xi.ravel())
    simulator.AdvanceTo(0.35)
    G = dut.GetPoses(simulator.get_context())
    for i in range(n):
        agent = SampledKinematicAgent(period=h, initial_pose=G0[i])
        agent_simulator = Simulator(agent)
        agent.get_input_port(0).FixValue(agent_simulator.get_mutable_context(), xi[i])
        agent_simulator.AdvanceTo(0.35)
        np.testing.assert_array_equal(G[i], agent.GetPose(agent_simulator.get_context()))
    # Samples at t = 0, 0.1, 0.2, 0.3, then the exact flow of the held twist to 0.35.
    np.testing.assert_allclose(G, G0 @ lie.se3_exp(0.35 * xi), atol=1e-12)


def test_set_and_get_poses_round_trip():
    rng = np.random.default_rng(7)
    G0, G1 = _poses(3, rng), _poses(3, rng)
    dut = KinematicSwarm(initial_poses=G0)
    context = dut.CreateDefaultContext()
    np.testing.assert_allclose(dut.GetPoses(context), G0, atol=1e-15)
    dut.SetPoses(context, G1)
    np.testing.assert_allclose(
        unpack_poses(dut.GetOutputPort("poses").Eval(context)), G1, atol=1e-15
    )


def test_bad_input_raises():
    rng = np.random.default_rng(8)
    G = _poses(3, rng)
    with pytest.raises(
        ValueError, match=r"initial_poses must be a stack of poses of shape \(n, 4, 4\)"
    ):
        KinematicSwarm(initial_poses=G[0])
    bad = G.copy()
    bad[1, :3, :3] *= 1.1
    with pytest.raises(ValueError, match="not a rotation matrix"):
        KinematicSwarm(initial_poses=bad)
    with pytest.raises(ValueError, match="norm_stabilization"):
        KinematicSwarm(initial_poses=G, norm_stabilization=-1.0)
    with pytest.raises(ValueError, match=r"poses must have shape \(3, 4, 4\)"):
        KinematicSwarm(initial_poses=G).SetPoses(
            KinematicSwarm(initial_poses=G).CreateDefaultContext(), G[:2]
        )
    with pytest.raises(ValueError, match="period"):
        SampledKinematicSwarm(period=0.0, initial_poses=G)
    with pytest.raises(ValueError, match="num_agents must be an integer >= 1, got 0"):
        SwarmConsensusController(num_agents=0, law=LAWS["(9)"])
    with pytest.raises(ValueError, match=r"num_agents must be an integer >= 1, got 2\.5"):
        SwarmConsensusController(num_agents=2.5, law=LAWS["(9)"])
    with pytest.raises(ValueError, match=r"law must be a laws\.LawSpec"):
        SwarmConsensusController(num_agents=3, law="first_absolute")
    with pytest.raises(ValueError, match=r"LawSpec\.kind"):
        SwarmConsensusController(num_agents=3, law=laws.LawSpec(kind="third"))
    with pytest.raises(ValueError, match=r"formation must have shape .* \(3, 4, 4\)"):
        SwarmConsensusController(num_agents=3, law=LAWS["(9)"], formation=G[:2])
    dut = SwarmConsensusController(num_agents=3, law=LAWS["(9)"])
    context = dut.CreateDefaultContext()
    dut.GetInputPort("poses").FixValue(context, pack_poses(G))
    A = np.eye(3)
    A[0, 2] = -1.0
    dut.GetInputPort("adjacency").FixValue(context, A.ravel())
    with pytest.raises(
        ValueError, match=r"non-negative weights a_ij >= 0, but adjacency input\[0, 2\] = -1.0"
    ):
        dut.GetOutputPort("twists").Eval(context)
    A[0, 2] = np.nan
    dut.GetInputPort("adjacency").FixValue(context, A.ravel())
    with pytest.raises(ValueError, match="adjacency input must be finite"):
        dut.GetOutputPort("twists").Eval(context)


MEASUREMENTS = {
    "continuous": {},
    "sampled": dict(sampling_period=0.1),
    "sampled_additive_noise": dict(sampling_period=0.1, noise="additive"),
    "exact_sampled": dict(sampling_period=0.1, exact_sampled_agents=True),
    "exact_sampled_noise": dict(
        sampling_period=0.1, noise="on_manifold", exact_sampled_agents=True
    ),
}


def _scenario_logs(scenario, form):
    """Every logged signal of ``scenario`` built by ``build_diagram`` in ``form``."""
    scenario = dataclasses.replace(scenario, form=form)
    built = build_diagram(scenario, realization=realize(scenario, warn=False))
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.integrator.to_simulator_config(), simulator)
    simulator.AdvanceTo(scenario.horizon + 1e-9)
    context = simulator.get_context()
    return {key: sink.FindLog(context).data().copy() for key, sink in built.loggers.items()}


def _assert_forms_agree(scenario):
    """Every logged signal of the per-agent and swarm forms of ``scenario``, bit for bit."""
    per_agent = _scenario_logs(scenario, "per_agent")
    swarm = _scenario_logs(scenario, "swarm")
    assert per_agent.keys() == swarm.keys()
    for key in per_agent:
        assert per_agent[key].shape == swarm[key].shape, key
        np.testing.assert_array_equal(per_agent[key], swarm[key], err_msg=key)


@pytest.mark.parametrize("measurement", list(MEASUREMENTS))
def test_scenario_forms_agree(measurement):
    """Same scenario, same numbers: every logged signal of the two forms agrees bit for bit."""
    scenario = Scenario(horizon=2.0, seed=11)
    scenario.graph.kind = "switching_random"
    scenario.formation.kind = "random"
    scenario.law = LAWS["(10)"] if "noise" in measurement else LAWS["(9)"]
    for key, value in MEASUREMENTS[measurement].items():
        setattr(scenario.measurement, key, value)
    _assert_forms_agree(scenario)


def _is_kinematic(path: Path) -> bool:
    import yaml

    return (yaml.safe_load(path.read_text()) or {}).get("level", "kinematic") == "kinematic"


# The swarm form is kinematic only: the dynamic-level files are not parametrized here.
DIAGRAMS = [
    p
    for p in sorted((Path(__file__).resolve().parents[1] / "diagrams").glob("*.yaml"))
    if _is_kinematic(p)
]


@pytest.mark.slow
@pytest.mark.parametrize("path", DIAGRAMS, ids=[p.stem for p in DIAGRAMS])
def test_every_experiment_in_diagrams_agrees_across_forms(path):
    """Same scenario, same numbers (first 3 s of each experiment; the full runs: bench/README)."""
    scenario = load_scenario(str(path))
    assert scenario.level == "kinematic"
    scenario.horizon = min(scenario.horizon, 3.0)
    _assert_forms_agree(scenario)


def test_scalar_conversion_of_the_swarm_plant_and_controller():
    """KinematicSwarm_ and SwarmConsensusController_ convert to AutoDiffXd: the float values,
    and derivatives equal to central differences (plant: state and twists; controller: poses)."""
    rng = np.random.default_rng(5)
    n = 4
    G = lie.make_pose(lie.random_rotations(n, rng, max_angle=1.0), rng.uniform(-1, 1, (n, 3)))
    plant = KinematicSwarm(initial_poses=G, norm_stabilization=0.7)
    ad_plant = check_scalar_conversion(plant, [rng.standard_normal(6 * n)])
    assert isinstance(ad_plant, KinematicSwarm_[AutoDiffXd]) and ad_plant.num_agents == n
    A = graphs.random_quasi_strongly_connected(n, rng)
    G_star = lie.make_pose(lie.random_rotations(n, rng, max_angle=0.5), rng.standard_normal((n, 3)))
    controller = SwarmConsensusController(
        num_agents=n, law=laws.LawSpec(kind="first_relative"), formation=G_star
    )
    ad = check_scalar_conversion(controller, [pack_poses(G), pack_adjacency(A)], ports=[0])
    assert isinstance(ad, SwarmConsensusController_[AutoDiffXd])
    assert ad.get_output_port(0).size() == 6 * n
