"""SwitchingTopology: switching at the instants t_k (their openings), fixed and periodic modes."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_consensus import graphs, instants, layout, lie
from drake_consensus.laws import LawSpec
from drake_consensus.systems import ConsensusController, KinematicAgent, SwitchingTopology

N = 3
TIMES = np.array([0.37, 1.234567, 2.5, 3.14159])


def distinct_graphs(count, n=N, seed=0):
    """``count`` different adjacency matrices with self-loops (weights tell them apart)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        A = graphs.random_quasi_strongly_connected(n, rng)
        out.append(A * (k + 1.0))
    return np.stack(out)


class AdjacencyRecorder(LeafSystem):
    """A continuous plant x' = -x + sum(A) that records (t, A) at every derivative evaluation."""

    def __init__(self, n):
        super().__init__()
        self.n = n
        self.calls = []
        self.DeclareContinuousState(1)
        self.adjacency = self.DeclareVectorInputPort("adjacency", n * n)

    def DoCalcTimeDerivatives(self, context, derivatives):
        A = self.adjacency.Eval(context)
        self.calls.append((context.get_time(), A.copy()))
        x = context.get_continuous_state_vector().GetAtIndex(0)
        derivatives.get_mutable_vector().SetAtIndex(0, -x + A.sum())


def run(schedule, horizon, *, scheme="runge_kutta3", fixed_step=None):
    builder = DiagramBuilder()
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    recorder = builder.AddSystem(AdjacencyRecorder(schedule.num_agents))
    builder.Connect(topology.get_adjacency_output_port(), recorder.adjacency)
    log = LogVectorOutput(topology.get_adjacency_output_port(), builder)  # per step
    diagram = builder.Build()
    simulator = Simulator(diagram)
    config = SimulatorConfig(integration_scheme=scheme, accuracy=1e-6, max_step_size=0.1)
    if fixed_step is not None:
        config = SimulatorConfig(
            integration_scheme=scheme, max_step_size=fixed_step, use_error_control=False
        )
    ApplySimulatorConfig(config, simulator)
    simulator.AdvanceTo(horizon)
    data = log.FindLog(simulator.get_context())
    return topology, recorder, data.sample_times().copy(), data.data().T.copy(), simulator


def expected_graph(schedule, t, side):
    """The graph just before (side='left') or from (side='right') time t."""
    index = np.searchsorted(schedule.switching_times, t, side=side)
    return schedule.initial_adjacency if index == 0 else schedule.adjacencies[index - 1]


def check_exact_switching(schedule, recorder, t_log, A_log):
    """The graph switches at the opening of each switching instant t_k, before every reader."""
    times = schedule.switching_times[schedule.switching_times > 0]
    for t, A in recorder.calls:
        near = np.abs(t - times) <= 1e-9 * np.maximum(t, times)
        if near.any():
            # The tiny step from the opening to t_k: integrated with the new graph; a step
            # that ends at the opening integrated with the old one up to there.
            t_k = times[near][0]
            assert np.array_equal(A, expected_graph(schedule, t_k, "left").ravel()) or (
                np.array_equal(A, expected_graph(schedule, t_k, "right").ravel())
            ), f"wrong graph at t = {t!r}"
        else:
            assert np.array_equal(A, expected_graph(schedule, t, "right").ravel()), t
    for t_k in times:
        # A step ends at the opening t_k (1 - 1e-12) (a per-step log sample there; Drake's
        # own rounding of it for the periodic event), showing the OLD graph: the left limit,
        # before the instant ...
        at = np.flatnonzero((t_log > t_k * (1 - 1e-11)) & (t_log < t_k * (1 - 1e-13)))
        assert at.size >= 1, f"no step ends at the opening of the switching time {t_k!r}"
        opening = t_log[at[0]]
        assert instants.same_instant(opening, t_k)
        np.testing.assert_array_equal(A_log[at[0]], expected_graph(schedule, t_k, "left").ravel())
        # ... and every later sample shows the new one, t_k itself included.
        later = np.flatnonzero(t_log > opening)[0]
        if t_log[later] < np.min(times[times > t_k], initial=np.inf) * (1 - 1e-9):
            np.testing.assert_array_equal(
                A_log[later], expected_graph(schedule, t_k, "right").ravel()
            )
        # The first derivative evaluation after the opening sees the new graph.
        first_after = next(A for t, A in recorder.calls if t > opening)
        if not np.any((times > t_k) & (times < t_k + 0.2)):
            np.testing.assert_array_equal(
                first_after, expected_graph(schedule, t_k, "right").ravel()
            )


def test_ports_and_state():
    schedule = graphs.SwitchingSchedule(distinct_graphs(1)[0], TIMES, distinct_graphs(4, seed=1))
    dut = SwitchingTopology(schedule=schedule)
    assert dut.num_input_ports() == 0
    assert dut.get_output_port(0).get_name() == "adjacency"
    assert dut.get_output_port(0).size() == N * N
    context = dut.CreateDefaultContext()
    np.testing.assert_array_equal(
        dut.get_output_port(0).Eval(context), layout.pack_adjacency(schedule.initial_adjacency)
    )
    np.testing.assert_array_equal(dut.switching_times, TIMES)
    assert not dut.uses_periodic_event


@pytest.mark.parametrize(
    "scheme, fixed_step",
    [("runge_kutta3", None), ("runge_kutta2", 0.05), ("runge_kutta5", None)],
)
def test_switches_exactly_at_arbitrary_times(scheme, fixed_step):
    schedule = graphs.SwitchingSchedule(distinct_graphs(1)[0], TIMES, distinct_graphs(4, seed=1))
    topology, recorder, t_log, A_log, simulator = run(
        schedule, 4.0, scheme=scheme, fixed_step=fixed_step
    )
    check_exact_switching(schedule, recorder, t_log, A_log)
    context = topology.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_array_equal(topology.GetAdjacency(context), schedule.adjacencies[-1])


def test_periodic_schedule_uses_one_event_and_switches_exactly():
    stack = distinct_graphs(12, seed=2)
    schedule = graphs.SwitchingSchedule.periodic(stack, 0.1)  # switches at 0.1, ..., 1.1
    dut = SwitchingTopology(schedule=schedule)
    assert dut.uses_periodic_event
    _, recorder, t_log, A_log, _ = run(schedule, 1.5)
    check_exact_switching(schedule, recorder, t_log, A_log)
    assert np.array_equal(A_log[-1], stack[-1].ravel())  # stays at the last graph


def test_periodic_schedule_with_times_before_and_at_zero():
    stack = distinct_graphs(8, seed=3)
    schedule = graphs.SwitchingSchedule.periodic(stack, 0.25, start=-0.5)  # -0.5, ..., 1.0
    dut = SwitchingTopology(schedule=schedule)
    assert dut.uses_periodic_event
    context = dut.CreateDefaultContext()
    # Times <= 0 are folded into the model value: A(0) = adjacencies[k] with t_k = 0.
    np.testing.assert_array_equal(
        dut.get_output_port(0).Eval(context), schedule.adjacency_at(0.0).ravel()
    )
    _, recorder, t_log, A_log, _ = run(schedule, 1.3)
    check_exact_switching(schedule, recorder, t_log, A_log)
    np.testing.assert_array_equal(A_log[0], schedule.adjacency_at(0.0).ravel())


def test_switching_time_at_zero_and_before_zero():
    graphs_ = distinct_graphs(4, seed=4)
    schedule = graphs.SwitchingSchedule(graphs_[0], [-1.0, 0.0, 0.5], graphs_[1:])
    _, recorder, t_log, A_log, _ = run(schedule, 1.0)
    np.testing.assert_array_equal(A_log[0], graphs_[2].ravel())  # the t = 0 graph from the start
    opening = instants.opening_time(0.5)
    assert all(np.array_equal(A, graphs_[2].ravel()) for t, A in recorder.calls if t < opening)
    check_exact_switching(schedule, recorder, t_log, A_log)


def test_simulation_starting_later_uses_the_graph_of_its_start_time():
    graphs_ = distinct_graphs(4, seed=5)
    schedule = graphs.SwitchingSchedule(graphs_[0], [0.2, 0.5, 0.8], graphs_[1:])
    builder = DiagramBuilder()
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    recorder = builder.AddSystem(AdjacencyRecorder(N))
    builder.Connect(topology.get_adjacency_output_port(), recorder.adjacency)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_context().SetTime(0.6)
    simulator.AdvanceTo(1.0)
    assert recorder.calls[0][0] == 0.6
    np.testing.assert_array_equal(recorder.calls[0][1], graphs_[2].ravel())
    assert np.array_equal(recorder.calls[-1][1], graphs_[3].ravel())


def test_fixed_topology():
    A = distinct_graphs(1, seed=6)[0]
    for dut in (
        SwitchingTopology.Fixed(A),
        SwitchingTopology(schedule=graphs.SwitchingSchedule.fixed(A)),
    ):
        assert dut.switching_times.size == 0
        context = dut.CreateDefaultContext()
        np.testing.assert_array_equal(dut.get_output_port(0).Eval(context), A.ravel())
    _, _recorder, _t_log, A_log, _ = run(graphs.SwitchingSchedule.fixed(A), 1.0)
    assert np.all(A_log == A.ravel())


def test_state_is_the_graph_index_and_graphs_are_copies():
    stack = distinct_graphs(3, seed=7)
    schedule = graphs.SwitchingSchedule(stack[0], [0.1, 0.2], stack[1:])
    dut = SwitchingTopology(schedule=schedule)
    context = dut.CreateDefaultContext()
    assert context.num_abstract_states() == 0
    assert context.num_discrete_state_groups() == 1
    assert context.get_discrete_state(0).size() == 1  # the index of the current graph
    A = dut.GetAdjacency(context)
    A[:] = 0.0  # a careless write into the returned array must not reach the system
    np.testing.assert_array_equal(dut.GetAdjacency(context), stack[0])
    np.testing.assert_array_equal(schedule.initial_adjacency, stack[0])
    context.SetDiscreteState(0, [2.0])
    np.testing.assert_array_equal(dut.get_adjacency_output_port().Eval(context), stack[2].ravel())


def test_controllers_see_the_new_graph_after_the_event():
    rng = np.random.default_rng(8)
    G0 = lie.make_pose(lie.random_rotations(N, rng), rng.standard_normal((N, 3)))
    A1 = np.eye(N)  # nobody listens: zero twists
    A2 = np.ones((N, N))
    schedule = graphs.SwitchingSchedule(A1, [0.5], A2[None])
    builder = DiagramBuilder()
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    mux = builder.AddSystem(Multiplexer([12] * N))
    controllers, agents = [], []
    for i in range(N):
        agent = builder.AddSystem(KinematicAgent(initial_pose=G0[i]))
        controller = builder.AddSystem(
            ConsensusController(agent_index=i, num_agents=N, law=LawSpec(kind="first_absolute"))
        )
        builder.Connect(topology.get_adjacency_output_port(), controller.get_adjacency_input_port())
        builder.Connect(mux.get_output_port(), controller.get_poses_input_port())
        builder.Connect(controller.get_twist_output_port(), agent.get_twist_input_port())
        builder.Connect(agent.get_pose_output_port(), mux.get_input_port(i))
        controllers.append(controller)
        agents.append(agent)
    twist_log = LogVectorOutput(controllers[0].get_twist_output_port(), builder)
    pose_log = LogVectorOutput(mux.get_output_port(), builder)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    root = simulator.get_context()
    log = twist_log.FindLog(root)
    t, xi = log.sample_times(), log.data().T
    opening = instants.opening_time(0.5)
    assert np.all(xi[t <= opening] == 0.0)  # up to the opening of the instant: the old graph
    assert np.all(np.linalg.norm(xi[t > opening], axis=1) > 1e-3)
    # The agents did not move before the switch, and did after it.
    poses = pose_log.FindLog(root)
    t, bus = poses.sample_times(), poses.data().T
    assert np.all(bus[t <= opening] == bus[0])
    np.testing.assert_allclose(bus[0], layout.pack_poses(G0), atol=1e-15)
    assert np.abs(bus[-1] - layout.pack_poses(G0)).max() > 1e-2


def test_bad_schedule():
    with pytest.raises(ValueError, match=r"schedule must be a graphs\.SwitchingSchedule"):
        SwitchingTopology(schedule=np.eye(3))
    with pytest.raises(ValueError, match="self-loop"):
        SwitchingTopology.Fixed(np.zeros((3, 3)))


@pytest.mark.parametrize(
    "switch, log_period", [(3 * 0.1, 0.3), (0.3, 0.1), (0.1 + 2 * 0.1, 0.15), (0.3, 0.15)]
)
def test_a_log_at_the_switching_instant_sees_the_new_graph_whatever_the_rounding(
    switch, log_period
):
    """Nominally equal times rounded either way: 0.30000000000000004 and 0.29999999999999998."""
    stack = distinct_graphs(2, seed=9)
    schedule = graphs.SwitchingSchedule(stack[0], [switch], stack[1:])
    builder = DiagramBuilder()
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    log = LogVectorOutput(topology.get_adjacency_output_port(), builder, publish_period=log_period)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.6)
    data = log.FindLog(simulator.get_context())
    t, A = data.sample_times(), data.data().T
    at = np.flatnonzero([instants.same_instant(x, 0.3) for x in t])
    assert at.size == 1
    np.testing.assert_array_equal(A[at[0]], stack[1].ravel())
    np.testing.assert_array_equal(A[t < 0.29], np.broadcast_to(stack[0].ravel(), A[t < 0.29].shape))


def test_nominally_equal_switching_times_switch_together():
    """Two agents' switches at 0.3 and 3 * 0.1 (one ulp apart) are one instant."""
    stack = distinct_graphs(3, seed=10)
    schedule = graphs.SwitchingSchedule(stack[0], [0.3, 3 * 0.1], stack[1:])
    builder = DiagramBuilder()
    topology = builder.AddSystem(SwitchingTopology(schedule=schedule))
    log = LogVectorOutput(topology.get_adjacency_output_port(), builder)  # per step
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.5)
    data = log.FindLog(simulator.get_context())
    t, A = data.sample_times(), data.data().T
    # Never the intermediate graph: from the opening of 0.3 on, the graph after both switches.
    assert not any(np.array_equal(a, stack[1].ravel()) for a in A)
    np.testing.assert_array_equal(A[-1], stack[2].ravel())
    np.testing.assert_array_equal(A[t > instants.opening_time(0.3)][0], stack[2].ravel())
