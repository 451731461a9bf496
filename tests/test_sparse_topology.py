"""Sparse topology (sparse_graphs, systems/sparse_topology.py): edge lists instead of n^2."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_consensus import builders, laws, lie
from drake_consensus.edges import EdgeList
from drake_consensus.graphs import SwitchingSchedule, is_quasi_strongly_connected
from drake_consensus.sparse_graphs import (
    SparseSchedule,
    edge_list_from_pairs,
    random_sparse_quasi_strongly_connected,
    random_sparse_switching_schedule,
)


def test_random_sparse_graph_is_quasi_strongly_connected_with_self_loops():
    for seed in range(5):
        edges = random_sparse_quasi_strongly_connected(60, seed, mean_degree=3.0)
        A = edges.to_adjacency()
        assert is_quasi_strongly_connected(A)
        assert np.all(np.diagonal(A) > 0)
        assert set(np.unique(A[A > 0])) <= {1.0, 2.0, 3.0}
        np.testing.assert_array_equal(
            EdgeList.from_adjacency(A).receivers, edges.receivers
        )  # receiver-sorted, as from_adjacency
        np.testing.assert_array_equal(EdgeList.from_adjacency(A).senders, edges.senders)
    big = random_sparse_quasi_strongly_connected(10_000, 0, mean_degree=4.0)
    assert big.num_agents == 10_000
    assert 5.0 < big.num_edges / 10_000 < 7.0  # tree + ~4 random + self-loop per agent


def test_edge_list_from_pairs_adds_repeated_pairs_and_checks():
    e = edge_list_from_pairs(3, [2, 0, 2, 1], [0, 1, 0, 1], [1.0, 2.0, 0.5, 1.0])
    np.testing.assert_array_equal(e.to_adjacency(), [[0, 2, 0], [0, 1, 0], [1.5, 0, 0]])
    with pytest.raises(ValueError, match=r"agent indices in \[0, 3\)"):
        edge_list_from_pairs(3, [3], [0], [1.0])
    with pytest.raises(ValueError, match="finite and positive"):
        edge_list_from_pairs(3, [0], [0], [0.0])
    with pytest.raises(ValueError, match="one entry per edge"):
        edge_list_from_pairs(3, [0, 1], [0], [1.0])
    with pytest.raises(ValueError, match="mean_degree must be at most n"):
        random_sparse_quasi_strongly_connected(3, 0, mean_degree=4.0)


def test_sparse_schedule_checks():
    loops = EdgeList.from_adjacency(np.eye(3))
    no_loops = EdgeList.from_adjacency(np.ones((3, 3)) - np.eye(3))
    with pytest.raises(ValueError, match="lacks the self-loop of agent 0"):
        SparseSchedule((no_loops,), ())
    with pytest.raises(ValueError, match="must hold len"):
        SparseSchedule((loops, loops), ())
    with pytest.raises(ValueError, match="strictly increasing"):
        SparseSchedule((loops, loops, loops), (1.0, 1.0))
    with pytest.raises(ValueError, match="has 4 agents"):
        SparseSchedule((loops, EdgeList.from_adjacency(np.eye(4))), (1.0,))
    schedule = SparseSchedule((loops, no_loops.__class__.from_adjacency(np.ones((3, 3)))), [2.0])
    assert schedule.edges_at(1.9) is schedule.edge_lists[0]
    assert schedule.edges_at(2.0) is schedule.edge_lists[1]


def _simulate(n, schedule, law, horizon, sparse: bool):
    rng = np.random.default_rng(7)
    G0 = lie.make_pose(lie.random_rotations(n, rng, max_angle=1.2), rng.uniform(size=(n, 3)))
    builder = DiagramBuilder()
    plant = builders.AddKinematicSwarm(builder=builder, initial_poses=G0)
    poses = plant.get_poses_output_port()
    if sparse:
        topology = builders.AddSparseSwitchingTopology(builder=builder, schedule=schedule)
        builders.AddSparseSwarmConsensusController(
            builder=builder,
            law=law,
            num_agents=n,
            poses_port=poses,
            edges_port=topology.get_edges_output_port(),
            plant=plant,
        )
    else:
        dense = SwitchingSchedule(
            schedule.edge_lists[0].to_adjacency(),
            schedule.switching_times,
            np.array([e.to_adjacency() for e in schedule.edge_lists[1:]]),
        )
        topology = builders.AddSwitchingTopology(builder=builder, schedule=dense)
        builders.AddSwarmConsensusController(
            builder=builder,
            law=law,
            num_agents=n,
            poses_port=poses,
            adjacency_port=topology.GetOutputPort("adjacency"),
            plant=plant,
        )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(horizon)
    return plant.GetPoses(plant.GetMyContextFromRoot(simulator.get_context()))


@pytest.mark.parametrize("kind", ["first_absolute", "first_relative"])
def test_sparse_pair_integrates_the_dense_pairs_ode_bit_for_bit(kind):
    schedule = random_sparse_switching_schedule(
        40, 3, mean_degree=3.0, switching_period=0.25, num_switches=4
    )
    law = laws.LawSpec(kind=kind)
    sparse = _simulate(40, schedule, law, 1.5, sparse=True)
    dense = _simulate(40, schedule, law, 1.5, sparse=False)
    np.testing.assert_array_equal(sparse, dense)


@pytest.mark.slow
def test_sparse_swarm_of_ten_thousand_agents_switches():
    n = 10_000
    schedule = random_sparse_switching_schedule(
        n, 5, mean_degree=4.0, switching_period=0.02, num_switches=2
    )
    G = _simulate(n, schedule, laws.LawSpec(kind="first_relative"), 0.05, sparse=True)
    assert G.shape == (n, 4, 4) and np.all(np.isfinite(G))


def test_sparse_controller_rejects_bad_input():
    with pytest.raises(ValueError, match=r"law must be a laws\.LawSpec"):
        builders.AddSparseSwarmConsensusController(
            builder=DiagramBuilder(), law="first", num_agents=3
        )
    with pytest.raises(ValueError, match=r"formation must have shape \(3, 4, 4\)"):
        builders.AddSparseSwarmConsensusController(
            builder=DiagramBuilder(),
            law=laws.LawSpec(kind="first_absolute"),
            num_agents=3,
            formation=np.broadcast_to(np.eye(4), (2, 4, 4)),
        )
    with pytest.raises(ValueError, match=r"schedule must be a sparse_graphs\.SparseSchedule"):
        builders.AddSparseSwitchingTopology(builder=DiagramBuilder(), schedule=np.eye(3))
