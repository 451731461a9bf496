"""ConsensusController alone: output = row i of the law, edge-list cache, O(deg_i) reads."""

import zlib

import numpy as np
import pytest
from law_reference import public_law_twists
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Multiplexer
from scalar_conversion import AutoDiffXd, check_scalar_conversion

from drake_consensus import graphs, laws, layout, lie
from drake_consensus.edges import EdgeList
from drake_consensus.representations import REPRESENTATIONS
from drake_consensus.systems import (
    ConsensusController,
    KinematicAgent,
    NoisyPoseSampler,
    SampledKinematicAgent,
    SwitchingTopology,
)
from drake_consensus.systems.consensus_controller import ConsensusController_

N = 5

SECOND_LAWS = [
    laws.LawSpec(kind="second", rotation=rotation, translation=translation, representation=rep)
    for rotation in ("absolute", "relative", "feedback_linearized", "none")
    for translation in ("absolute", "relative", "none")
    for rep in (["axis_angle", "sin"] if rotation != "none" else ["axis_angle"])
]
ALL_LAWS = [laws.LawSpec(kind="first_absolute"), laws.LawSpec(kind="first_relative")]
ALL_LAWS += SECOND_LAWS
ALL_LAWS += [
    laws.LawSpec(kind="second", representation=name, rotation="relative")
    for name in REPRESENTATIONS
]
ALL_LAWS += [laws.LawSpec(kind="first_relative", rotation_gain=2.5, translation_gain=0.5)]


def law_id(spec):
    return (
        f"{spec.kind}-{spec.rotation}-{spec.translation}-{spec.representation}-{spec.rotation_gain}"
    )


def problem(seed, n=N, max_angle=1.0):
    rng = np.random.default_rng(seed)
    G = lie.make_pose(
        lie.random_rotations(n, rng, max_angle=max_angle), rng.standard_normal((n, 3))
    )
    G_star = lie.make_pose(lie.random_rotations(n, rng, max_angle=0.3), rng.standard_normal((n, 3)))
    A = graphs.random_quasi_strongly_connected(n, rng) * rng.uniform(0.5, 2.0, (n, n))
    return G, G_star, A


def evaluate(dut, G_bus, A):
    context = dut.CreateDefaultContext()
    dut.get_poses_input_port().FixValue(context, G_bus)
    dut.get_adjacency_input_port().FixValue(context, layout.pack_adjacency(A))
    return dut.get_twist_output_port().Eval(context)


def test_ports_and_feedthrough():
    dut = ConsensusController(agent_index=1, num_agents=N, law=laws.LawSpec())
    assert [dut.get_input_port(k).get_name() for k in range(2)] == ["poses", "adjacency"]
    assert dut.get_input_port(0).size() == 12 * N
    assert dut.get_input_port(1).size() == N * N
    assert dut.get_output_port(0).get_name() == "twist"
    assert dut.get_output_port(0).size() == 6
    # The twist genuinely depends on both inputs (and on nothing else: no state).
    assert dut.HasDirectFeedthrough(0, 0) and dut.HasDirectFeedthrough(1, 0)
    assert dut.num_continuous_states() == 0 and dut.num_discrete_state_groups() == 0
    assert dut.agent_index == 1 and dut.num_agents == N and dut.formation is None


@pytest.mark.parametrize("spec", ALL_LAWS, ids=law_id)
@pytest.mark.parametrize("use_formation", [False, True])
def test_output_is_row_i_of_the_law(spec, use_formation):
    G, G_star, A = problem(seed=zlib.crc32(law_id(spec).encode()))
    formation = G_star if use_formation else None
    reference = laws.evaluate_law(spec, G, EdgeList.from_adjacency(A), formation)
    # The same twist through the public functions (independent of the edge-list fast path).
    if use_formation:
        G_tilde = laws.to_formation_coordinates(G, G_star)
        public = laws.twist_from_formation_twist(public_law_twists(spec, G_tilde, A), G_star)
    else:
        public = public_law_twists(spec, G, A)
    np.testing.assert_allclose(reference, public, atol=1e-12)
    for i in range(N):
        dut = ConsensusController(agent_index=i, num_agents=N, law=spec, formation=formation)
        np.testing.assert_allclose(
            evaluate(dut, layout.pack_poses(G), A), reference[i], atol=1e-13, err_msg=f"i = {i}"
        )


@pytest.mark.parametrize("kind", ["first_absolute", "first_relative"])
def test_noisy_measurements_are_used_as_they_are(kind):
    G, _, A = problem(seed=11)
    rng = np.random.default_rng(12)
    noisy = G.copy()
    noisy[:, :3, :3] += lie.hat(0.1 * lie.random_unit_vectors(N, rng))  # additive noise
    spec = laws.LawSpec(kind=kind)
    reference = laws.evaluate_law(spec, noisy, EdgeList.from_adjacency(A))
    for i in range(N):
        dut = ConsensusController(agent_index=i, num_agents=N, law=spec)
        np.testing.assert_allclose(
            evaluate(dut, layout.pack_poses(noisy), A), reference[i], atol=1e-13
        )


def test_reads_only_the_neighbours_poses():
    G, G_star, A = problem(seed=13)
    A = np.eye(N)
    A[2, [0, 4]] = [0.7, 1.3]  # agent 2 listens to 0 and 4 only
    bus = layout.pack_poses(G).reshape(N, 12)
    bus[[1, 3]] = np.nan  # non-neighbours: never read
    spec = laws.LawSpec(kind="second", rotation="relative", translation="relative")
    for formation in (None, G_star):
        dut = ConsensusController(agent_index=2, num_agents=N, law=spec, formation=formation)
        xi = evaluate(dut, bus.ravel(), A)
        expected = laws.evaluate_law(spec, G, EdgeList.from_adjacency(A), formation)[2]
        np.testing.assert_allclose(xi, expected, atol=1e-13)


@pytest.mark.parametrize("row", ["self_loop_only", "empty"])
def test_no_neighbours_gives_zero_twist(row):
    G, _, A = problem(seed=14)
    A[3] = 0.0
    if row == "self_loop_only":
        A[3, 3] = 1.0
    dut = ConsensusController(agent_index=3, num_agents=N, law=laws.LawSpec(kind="first_relative"))
    np.testing.assert_array_equal(evaluate(dut, layout.pack_poses(G), A), np.zeros(6))


def test_edge_list_is_derived_only_when_the_adjacency_changes():
    G, _, A = problem(seed=15)
    dut = ConsensusController(agent_index=0, num_agents=N, law=laws.LawSpec())
    context = dut.CreateDefaultContext()
    dut.get_poses_input_port().FixValue(context, layout.pack_poses(G))
    dut.get_adjacency_input_port().FixValue(context, A.ravel())
    first = dut.get_twist_output_port().Eval(context).copy()
    assert dut.num_edge_list_derivations == 1
    G2 = G @ lie.se3_exp(0.1 * np.ones(6))
    dut.get_poses_input_port().FixValue(context, layout.pack_poses(G2))
    second = dut.get_twist_output_port().Eval(context).copy()
    assert dut.num_edge_list_derivations == 1, "a pose change re-derived the edge list"
    assert np.abs(first - second).max() > 1e-6, "the twist did not follow the poses"
    A2 = A.copy()
    A2[0, :] = 1.0
    dut.get_adjacency_input_port().FixValue(context, A2.ravel())
    third = dut.get_twist_output_port().Eval(context)
    assert dut.num_edge_list_derivations == 2
    expected = laws.evaluate_law(laws.LawSpec(), G2, EdgeList.from_adjacency(A2))[0]
    np.testing.assert_allclose(third, expected, atol=1e-13)


def test_edge_list_is_derived_only_at_switching_events_in_a_diagram():
    stack = np.stack([problem(seed=s)[2] for s in range(6)])
    schedule = graphs.SwitchingSchedule.periodic(stack, 0.2)  # 5 switches
    G0 = problem(seed=16)[0]
    builder = DiagramBuilder()
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    mux = builder.AddSystem(Multiplexer([12] * N))
    controllers = []
    for i in range(N):
        agent = builder.AddSystem(KinematicAgent(initial_pose=G0[i]))
        controller = builder.AddSystem(
            ConsensusController(agent_index=i, num_agents=N, law=laws.LawSpec())
        )
        builder.Connect(topology.get_adjacency_output_port(), controller.get_adjacency_input_port())
        builder.Connect(mux.get_output_port(), controller.get_poses_input_port())
        builder.Connect(controller.get_twist_output_port(), agent.get_twist_input_port())
        builder.Connect(agent.get_pose_output_port(), mux.get_input_port(i))
        controllers.append(controller)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(1.5)
    steps = simulator.get_num_steps_taken()
    assert steps > 20
    for controller in controllers:
        # At most: the first evaluation, the initialization event, 5 switches.
        assert controller.num_edge_list_derivations <= 2 + schedule.num_switches, (
            controller.num_edge_list_derivations
        )


def test_law_and_formation_are_copied():
    spec = laws.LawSpec(kind="first_relative")
    G_star = problem(seed=17)[1]
    dut = ConsensusController(agent_index=0, num_agents=N, law=spec, formation=G_star)
    spec.kind = "first_absolute"
    G_star[0] = np.eye(4)
    assert dut.law.kind == "first_relative"
    assert not np.array_equal(dut.formation[0], np.eye(4))


def test_bad_arguments():
    spec = laws.LawSpec()
    for bad in (5, -1, 1.5, True, "0"):
        with pytest.raises(
            ValueError, match=rf"agent_index must be an integer in \[0, 5\), got {bad!r}"
        ):
            ConsensusController(agent_index=bad, num_agents=5, law=spec)
    for bad in (0, 2.0, None):
        with pytest.raises(ValueError, match=rf"num_agents must be an integer >= 1, got {bad!r}"):
            ConsensusController(agent_index=0, num_agents=bad, law=spec)
    # numpy integers are counts too
    assert (
        ConsensusController(agent_index=np.int64(4), num_agents=np.int32(5), law=spec).agent_index
        == 4
    )
    with pytest.raises(ValueError, match=r"law must be a laws\.LawSpec"):
        ConsensusController(agent_index=0, num_agents=5, law="first_absolute")
    with pytest.raises(ValueError, match=r"LawSpec\.kind"):
        ConsensusController(agent_index=0, num_agents=5, law=laws.LawSpec(kind="third"))
    with pytest.raises(ValueError, match=r"LawSpec\.rotation_gain"):
        ConsensusController(agent_index=0, num_agents=5, law=laws.LawSpec(rotation_gain=-1.0))
    with pytest.raises(ValueError, match=r"LawSpec\.representation"):
        ConsensusController(
            agent_index=0, num_agents=5, law=laws.LawSpec(kind="second", representation="euler")
        )
    with pytest.raises(
        ValueError,
        match=r"formation must have shape \(num_agents, 4, 4\) = \(5, 4, 4\) .* got "
        r"shape \(4, 4, 4\)",
    ):
        ConsensusController(
            agent_index=0, num_agents=5, law=spec, formation=np.stack([np.eye(4)] * 4)
        )
    with pytest.raises(ValueError, match=r"formation must have shape \(num_agents, 4, 4\)"):
        ConsensusController(agent_index=0, num_agents=5, law=spec, formation=np.eye(4))
    bad = np.stack([np.eye(4)] * 5)
    bad[2, :3, :3] *= 2.0
    with pytest.raises(ValueError, match=r"rotation block of formation\[2\] is not a rotation"):
        ConsensusController(agent_index=0, num_agents=5, law=spec, formation=bad)


def test_bad_adjacency_input():
    G, _, A = problem(seed=18)
    A[0, 1] = -1.0
    dut = ConsensusController(agent_index=0, num_agents=N, law=laws.LawSpec())
    with pytest.raises(ValueError, match="non-negative"):
        evaluate(dut, layout.pack_poses(G), A)


def documented_ports(cls):
    """The ``input_ports`` / ``output_ports`` lists of a class's ``.. pydrake_system::`` block."""
    lines = cls.__doc__.split(".. pydrake_system::")[1].splitlines()
    ports, current = {"input_ports": [], "output_ports": []}, None
    for line in lines[1:]:
        stripped = line.strip()
        if stripped.rstrip(":") in ports:
            current = stripped.rstrip(":")
        elif stripped.startswith("- ") and current:
            ports[current].append(stripped[2:].replace("(optional)", "").strip())
        elif stripped and not stripped.startswith("name:") and current:
            break
        elif not stripped and current and any(ports.values()):
            break
    return ports


@pytest.mark.parametrize(
    "make",
    [
        lambda: KinematicAgent(),
        lambda: SampledKinematicAgent(period=0.1),
        lambda: ConsensusController(agent_index=0, num_agents=2, law=laws.LawSpec()),
        lambda: SwitchingTopology.Fixed(np.eye(2)),
        lambda: NoisyPoseSampler(num_agents=2, period=0.1),
    ],
    ids=[
        "KinematicAgent",
        "SampledKinematicAgent",
        "ConsensusController",
        "SwitchingTopology",
        "NoisyPoseSampler",
    ],
)
def test_documented_ports_match_declared_ports(make):
    dut = make()
    documented = documented_ports(type(dut))
    declared_inputs = [dut.get_input_port(k).get_name() for k in range(dut.num_input_ports())]
    declared_outputs = [dut.get_output_port(k).get_name() for k in range(dut.num_output_ports())]
    assert documented["input_ports"] == declared_inputs
    assert documented["output_ports"] == declared_outputs


@pytest.mark.parametrize(
    "bad, message", [(-1.0, r"adjacency input\[0, 2\] = -1.0"), (np.nan, "finite")]
)
def test_bad_adjacency_input_is_a_clear_error(bad, message):
    rng = np.random.default_rng(3)
    G = lie.make_pose(lie.random_rotations(3, rng), rng.standard_normal((3, 3)))
    dut = ConsensusController(agent_index=0, num_agents=3, law=laws.LawSpec(kind="first_absolute"))
    context = dut.CreateDefaultContext()
    dut.GetInputPort("poses").FixValue(context, layout.pack_poses(G))
    A = np.eye(3)
    A[0, 2] = bad
    dut.GetInputPort("adjacency").FixValue(context, A.ravel())
    with pytest.raises(ValueError, match=message):
        dut.GetOutputPort("twist").Eval(context)


# Laws (9), (10) use the measured matrices as they are, so central differences of the pose bus
# entries are their derivatives; the second laws project perturbed (non-orthogonal) rotations to
# SO(3) first, so theirs are checked along the agents' states (tests/test_analysis.py).
@pytest.mark.parametrize(
    "law",
    [laws.LawSpec(kind="first_absolute"), laws.LawSpec(kind="first_relative", rotation_gain=2.0)],
    ids=lambda spec: spec.describe(),
)
def test_scalar_conversion_to_autodiff_matches_the_float_controller(law):
    """ConsensusController_[AutoDiffXd]: the float twist bit for bit, d twist / d poses equal to
    central differences (the graph is read by value: it is a parameter, not differentiated)."""
    rng = np.random.default_rng(11)
    n = 4
    A = graphs.random_quasi_strongly_connected(n, rng)
    G = lie.make_pose(lie.random_rotations(n, rng, max_angle=1.0), rng.uniform(-1, 1, (n, 3)))
    G_star = lie.make_pose(lie.random_rotations(n, rng, max_angle=0.5), rng.standard_normal((n, 3)))
    dut = ConsensusController(agent_index=2, num_agents=n, law=law, formation=G_star)
    inputs = [layout.pack_poses(G), layout.pack_adjacency(A)]
    ad = check_scalar_conversion(dut, inputs, ports=[0])
    assert isinstance(ad, ConsensusController_[AutoDiffXd])
    assert ad.agent_index == 2 and ad.law == dut.law
