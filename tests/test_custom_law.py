"""Custom kinematic laws: LawSpec(kind="custom", function=...) through the laws' entry point.

The laws live in tests/custom_laws_for_tests.py (a module reference), in a file written by the
tests (a file reference) and in laws.register_law (a registered name). The geodesic law's maths
is that of (12) with axis-angle plus (14), so the built-in law is an independent oracle; the
per-agent and swarm forms must agree bit for bit because the law is a sum over the edges.
"""

from __future__ import annotations

import inspect

import custom_laws_for_tests
import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_consensus import builders, custom_laws, graphs, laws, layout, lie
from drake_consensus.edges import EdgeList
from drake_consensus.systems import (
    ConsensusController,
    KinematicSwarm,
    SwarmConsensusController,
    SwitchingTopology,
)

GEODESIC = "custom_laws_for_tests:geodesic_law"
SATURATED = "custom_laws_for_tests:saturated_law"
N = 6

FILE_LAW = "import numpy as np\n\nfrom drake_consensus import lie\n\n\n" + inspect.getsource(
    custom_laws_for_tests.geodesic_law
).replace("def geodesic_law", "def law")
"""A file that defines the geodesic law as ``law`` (for the file references)."""


def custom(function, **gains):
    return laws.LawSpec(kind="custom", function=function, **gains)


def problem(seed, n=N, max_angle=1.0):
    rng = np.random.default_rng(seed)
    G = lie.make_pose(lie.random_rotations(n, rng, max_angle=max_angle), rng.normal(size=(n, 3)))
    G_star = lie.make_pose(lie.random_rotations(n, rng, max_angle=0.4), rng.normal(size=(n, 3)))
    A = graphs.random_quasi_strongly_connected(n, rng) * rng.uniform(0.5, 2.0, (n, n))
    return G, G_star, A


def twists_of(controller, G, A):
    """The output of a kinematic controller (per-agent or swarm) at fixed inputs."""
    context = controller.CreateDefaultContext()
    controller.get_poses_input_port().FixValue(context, layout.pack_poses(G))
    controller.get_adjacency_input_port().FixValue(context, layout.pack_adjacency(A))
    return controller.get_output_port(0).Eval(context).copy()


# -- the entry point --------------------------------------------------------------------------


@pytest.mark.parametrize("formation", [False, True])
@pytest.mark.parametrize("gains", [{}, {"rotation_gain": 2.5, "translation_gain": 0.4}])
def test_custom_law_is_evaluated_like_the_built_in_laws(formation, gains):
    """The geodesic law against (12) axis-angle + (14): same twists, gains, formation map."""
    G, G_star, A = problem(seed=1)
    G_star = G_star if formation else None
    edges = EdgeList.from_adjacency(A)
    built_in = laws.LawSpec(kind="second", rotation="relative", translation="relative", **gains)
    expected = laws.evaluate_law(built_in, G, edges, G_star)
    spec = custom(GEODESIC, **gains).validate()
    np.testing.assert_allclose(laws.evaluate_law(spec, G, edges, G_star), expected, atol=1e-12)
    # the packed entry point (what the leaf systems call) gives the same numbers to the bit
    np.testing.assert_array_equal(
        laws.evaluate_law_packed(spec, layout.pack_poses(G), edges, G_star),
        laws.evaluate_law(spec, G, edges, G_star),
    )


def test_the_law_sees_formation_coordinates():
    G, G_star, A = problem(seed=2)
    seen = []

    def spy(poses, edges):
        seen.append(poses.copy())
        return np.zeros((len(poses), 6))

    laws.register_law("spy_for_tests", spy)
    laws.evaluate_law(custom("spy_for_tests"), G, EdgeList.from_adjacency(A), G_star)
    np.testing.assert_allclose(seen[0], laws.to_formation_coordinates(G, G_star), atol=1e-15)


def test_rows_of_agents_without_edges_are_zero():
    G, _, A = problem(seed=3)
    for i in range(N):
        hood = EdgeList.from_adjacency(A).neighbourhood(i)
        xi = laws.evaluate_law(custom(GEODESIC), G, hood)
        assert not np.any(np.delete(xi, i, axis=0)), f"i = {i}"
        assert np.any(xi[i])


def test_module_file_and_registered_references_give_the_same_law(tmp_path, monkeypatch):
    G, G_star, A = problem(seed=4)
    edges = EdgeList.from_adjacency(A)
    (tmp_path / "my_law.py").write_text(FILE_LAW)
    laws.register_law("geodesic_for_tests", custom_laws.resolve_law_function(GEODESIC))
    expected = laws.evaluate_law(custom(GEODESIC), G, edges, G_star)
    monkeypatch.chdir(tmp_path)
    for reference in (f"{tmp_path}/my_law.py:law", "my_law.py:law", "geodesic_for_tests"):
        spec = custom(reference).validate()
        np.testing.assert_array_equal(laws.evaluate_law(spec, G, edges, G_star), expected)
    # resolved once: the same function object every time
    assert custom_laws.resolve_law_function("my_law.py:law") is custom_laws.resolve_law_function(
        f"{tmp_path}/my_law.py:law"
    )


def test_describe_and_yaml():
    assert custom(GEODESIC).describe() == f"custom law {GEODESIC}"
    assert custom(GEODESIC, rotation_gain=2.0).describe() == (
        f"custom law {GEODESIC}, rotation gain 2"
    )
    spec = yaml_load_typed(schema=laws.LawSpec, data=f"kind: custom\nfunction: {GEODESIC}\n")
    assert spec == custom(GEODESIC)
    assert spec.validate() is spec
    assert "custom" in laws.LAW_KINDS


# -- both forms -------------------------------------------------------------------------------


@pytest.mark.parametrize("formation", [False, True])
def test_per_agent_and_swarm_controllers_agree_bit_for_bit(formation):
    G, G_star, A = problem(seed=5)
    G_star = G_star if formation else None
    spec = custom(GEODESIC, rotation_gain=1.5)
    swarm = twists_of(SwarmConsensusController(num_agents=N, law=spec, formation=G_star), G, A)
    for i in range(N):
        dut = ConsensusController(agent_index=i, num_agents=N, law=spec, formation=G_star)
        np.testing.assert_array_equal(twists_of(dut, G, A), swarm.reshape(N, 6)[i])


def _per_agent_poses(spec, G0, schedule, G_star, horizon):
    builder = DiagramBuilder()
    agents = builders.AddKinematicAgents(builder=builder, initial_poses=G0)
    bus = builders.AddPoseBus(builder=builder, agents=agents)
    topology = builders.AddSwitchingTopology(builder=builder, schedule=schedule)
    builders.AddConsensusControllers(
        builder=builder,
        law=spec,
        num_agents=len(G0),
        formation=G_star,
        poses_port=bus.get_output_port(),
        adjacency_port=topology.GetOutputPort("adjacency"),
        agents=agents,
    )
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(horizon)
    root = simulator.get_context()
    return np.array([a.GetPose(a.GetMyContextFromRoot(root)) for a in agents])


def _swarm_poses(spec, G0, schedule, G_star, horizon):
    builder = DiagramBuilder()
    plant = builder.AddSystem(KinematicSwarm(initial_poses=G0))
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    controller = builder.AddSystem(
        SwarmConsensusController(num_agents=len(G0), law=spec, formation=G_star)
    )
    builder.Connect(plant.get_poses_output_port(), controller.get_poses_input_port())
    builder.Connect(topology.get_adjacency_output_port(), controller.get_adjacency_input_port())
    builder.Connect(controller.get_twists_output_port(), plant.get_twists_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(horizon)
    return plant.GetPoses(plant.GetMyContextFromRoot(simulator.get_context()))


@pytest.mark.parametrize("formation", [False, True])
def test_diagrams_of_both_forms_agree_bit_for_bit(formation):
    """Hand-wired diagrams, switching graph: the same trajectory to the last bit."""
    G0, G_star, _ = problem(seed=6, n=4)
    rng = np.random.default_rng(7)
    schedule = graphs.random_switching_schedule(4, rng, period=0.1, horizon=0.5)
    G_star = G_star if formation else None
    spec = custom(GEODESIC, translation_gain=0.7)
    per_agent = _per_agent_poses(spec, G0, schedule, G_star, horizon=0.5)
    swarm = _swarm_poses(spec, G0, schedule, G_star, horizon=0.5)
    assert np.abs(per_agent - G0).max() > 1e-2, "the agents did not move"
    np.testing.assert_array_equal(per_agent, swarm)


def test_saturated_law_converges_on_a_connected_graph():
    """A law not in the paper drives the agents to consensus (swarm form, fixed graph)."""
    rng = np.random.default_rng(8)
    n = 8
    G0 = lie.make_pose(lie.random_rotations(n, rng, max_angle=1.0), 5.0 * rng.normal(size=(n, 3)))
    A = graphs.random_quasi_strongly_connected(n, rng, density=0.2)
    schedule = graphs.SwitchingSchedule.fixed(A)

    def disagreement(G):
        R, T = G[:, :3, :3], G[:, :3, 3]
        angles = lie.so3_angle(np.swapaxes(R[:, None], -1, -2) @ R[None])
        return angles.max(), np.linalg.norm(T[:, None] - T[None], axis=-1).max()

    start = disagreement(G0)
    middle = disagreement(_swarm_poses(custom(SATURATED), G0, schedule, None, horizon=3.0))
    end = disagreement(_swarm_poses(custom(SATURATED), G0, schedule, None, horizon=40.0))
    assert start[0] > 0.5 and start[1] > 5.0
    assert middle[0] < start[0] and middle[1] < start[1]
    assert end[0] < 1e-6 and end[1] < 1e-6, f"disagreement after 40 s: {end}"


# -- errors -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("function", "match"),
    [
        ("", r"^law\.function must name the custom law, .* got ''"),
        ("no_colon_and_not_registered", r"law\.function: 'no_colon_and_not_registered' is neither"),
        ("no_such_module_xyz:law", r"law\.function: cannot import the module 'no_such_module_xyz'"),
        ("custom_laws_for_tests:missing", r"has no attribute 'missing'"),
        ("custom_laws_for_tests:NOT_CALLABLE", r"names a float, expected a callable"),
        ("does/not/exist.py:law", r"cannot load the file 'does/not/exist.py'.*no such file"),
    ],
)
def test_unresolvable_references_are_clear_errors(function, match):
    with pytest.raises(ValueError, match=match):
        custom(function).validate(path="law")


def test_import_errors_are_chained(tmp_path):
    (tmp_path / "broken.py").write_text("raise ImportError('a missing dependency')\n")
    with pytest.raises(ValueError, match="a missing dependency") as info:
        custom(f"{tmp_path}/broken.py:law").validate()
    assert isinstance(info.value.__cause__, ImportError)


def test_function_only_with_the_custom_kind():
    with pytest.raises(
        ValueError, match=r"LawSpec\.function is 'custom_laws_for_tests:geodesic_law', but "
    ):
        laws.LawSpec(kind="first_absolute", function=GEODESIC).validate()
    with pytest.raises(ValueError, match=r"law\.kind must be one of \[.*'custom'"):
        laws.LawSpec(kind="custum").validate(path="law")
    # the controllers validate the law they are given
    with pytest.raises(ValueError, match=r"LawSpec\.function: cannot import"):
        ConsensusController(agent_index=0, num_agents=3, law=custom("nope_nope:law"))


def test_register_law_rejects_bad_arguments():
    with pytest.raises(ValueError, match="non-empty string without ':'"):
        laws.register_law("module:name", lambda G, edges: None)
    with pytest.raises(ValueError, match="non-empty string without ':'"):
        laws.register_law("", lambda G, edges: None)
    with pytest.raises(ValueError, match=r"must be a callable f\(G, edges\)"):
        laws.register_law("not_callable", 3)


@pytest.mark.parametrize(
    ("function", "match"),
    [
        (
            "custom_laws_for_tests:wrong_shape",
            r"custom law 'custom_laws_for_tests:wrong_shape' returned shape \(6, 3\) for agents "
            r"\[0, 1, 2, 3, 4, 5\], expected body twists \[omega; v\] of shape \(n, 6\) = \(6, 6\)",
        ),
        ("custom_laws_for_tests:not_an_array", r"returned str for agents .*expected body twists"),
        (
            "custom_laws_for_tests:nan_for_agent_2",
            r"'custom_laws_for_tests:nan_for_agent_2' returned non-finite twists for agent 2: "
            r"row 2 is \[.*nan.*\], expected finite body twists",
        ),
    ],
)
def test_bad_outputs_are_clear_errors(function, match):
    G, _, A = problem(seed=9)
    with pytest.raises(ValueError, match=match):
        laws.evaluate_law(custom(function), G, EdgeList.from_adjacency(A))


def test_an_exception_in_the_law_names_the_reference_and_the_agent():
    G, _, A = problem(seed=10)
    spec = custom("custom_laws_for_tests:raises")
    with pytest.raises(
        ValueError, match=r"'custom_laws_for_tests:raises' raised RuntimeError"
    ) as info:
        laws.evaluate_law(spec, G, EdgeList.from_adjacency(A))
    assert isinstance(info.value.__cause__, RuntimeError)
    # the per-agent controller names its own agent
    dut = ConsensusController(agent_index=4, num_agents=N, law=spec)
    with pytest.raises(
        ValueError, match=r"raised RuntimeError when evaluated for agent 4: the law's own failure"
    ) as info:
        twists_of(dut, G, A)
    assert isinstance(info.value.__cause__, RuntimeError)


def test_non_finite_rows_name_the_controllers_agent():
    """Per-agent form: the controller of agent 2 fails and names it; the others do not use row
    2 and are unaffected."""
    G, _, A = problem(seed=11)
    spec = custom("custom_laws_for_tests:nan_for_agent_2")
    for i in range(N):
        dut = ConsensusController(agent_index=i, num_agents=N, law=spec)
        if i == 2:
            with pytest.raises(ValueError, match=r"non-finite twists for agent 2: row 2"):
                twists_of(dut, G, A)
        else:
            xi = twists_of(dut, G, A)
            expected = laws.evaluate_law(custom(GEODESIC), G, EdgeList.from_adjacency(A))[i]
            np.testing.assert_array_equal(xi, expected)
