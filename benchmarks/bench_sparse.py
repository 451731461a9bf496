"""Benchmark 5: swarms of 10^3 and 10^4 agents on sparse switching graphs (edge-list ports).

For each n: a ``sparse_graphs.random_sparse_switching_schedule`` (random quasi-strongly
connected graphs, mean degree 4 random entries per row plus the tree edge and the self-loop;
a new graph every ``--switching-period`` s), a ``KinematicSwarm`` and a
``SparseSwarmConsensusController`` fed by a ``SparseSwitchingTopology`` (no ``n * n`` port
anywhere), law (9), runge_kutta3 at accuracy 1e-6, max_step 0.1, no logging. Each size runs in
its own interpreter so that its peak resident memory (``ru_maxrss``) is its own. For
comparison the dense pair (``SwitchingTopology`` + ``SwarmConsensusController``, an ``n * n``
adjacency port) at the smaller sizes.

Reported: build and simulate wall [s], steps and derivative evaluations, us per evaluation,
peak RSS [MB], and t(10^4)/t(10^3) (wall and per evaluation).

Usage: ``python benchmarks/bench_sparse.py [--sizes 1000 10000] [--horizon 1]``
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np
from _common import machine_info, table
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder

from drake_consensus import builders, laws, lie
from drake_consensus.graphs import SwitchingSchedule
from drake_consensus.sparse_graphs import random_sparse_switching_schedule


def one(n: int, horizon: float, period: float, dense: bool) -> dict:
    """Build and simulate one swarm; returns the measurements (run in a fresh interpreter)."""
    start = time.perf_counter()
    rng = np.random.default_rng(n)
    schedule = random_sparse_switching_schedule(
        n, rng, mean_degree=4.0, switching_period=period, num_switches=int(horizon / period)
    )
    G0 = lie.make_pose(lie.random_rotations(n, rng, max_angle=1.5), rng.uniform(size=(n, 3)))
    builder = DiagramBuilder()
    plant = builders.AddKinematicSwarm(builder=builder, initial_poses=G0)
    law = laws.LawSpec(kind="first_absolute")
    if dense:
        matrices = np.array([e.to_adjacency() for e in schedule.edge_lists])
        topology = builders.AddSwitchingTopology(
            builder=builder,
            schedule=SwitchingSchedule(matrices[0], schedule.switching_times, matrices[1:]),
        )
        builders.AddSwarmConsensusController(
            builder=builder,
            law=law,
            num_agents=n,
            poses_port=plant.get_poses_output_port(),
            adjacency_port=topology.GetOutputPort("adjacency"),
            plant=plant,
        )
    else:
        topology = builders.AddSparseSwitchingTopology(builder=builder, schedule=schedule)
        builders.AddSparseSwarmConsensusController(
            builder=builder,
            law=law,
            num_agents=n,
            poses_port=plant.get_poses_output_port(),
            edges_port=topology.get_edges_output_port(),
            plant=plant,
        )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-6, max_step_size=0.1),
        simulator,
    )
    build = time.perf_counter() - start
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(horizon)
    wall = time.perf_counter() - start
    integrator = simulator.get_integrator()
    return {
        "n": n,
        "dense": dense,
        "edges": int(sum(e.num_edges for e in schedule.edge_lists) / len(schedule.edge_lists)),
        "switches": len(schedule.switching_times),
        "build": build,
        "simulate": wall,
        "steps": integrator.get_num_steps_taken(),
        "evals": integrator.get_num_derivative_evaluations(),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--dense-sizes", type=int, nargs="*", default=[1000])
    parser.add_argument("--horizon", type=float, default=1.0)
    parser.add_argument("--switching-period", type=float, default=0.25)
    parser.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--dense", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one is not None:
        print(json.dumps(one(args.one, args.horizon, args.switching_period, args.dense)))
        return
    print(machine_info())
    results = []
    runs = [(n, False) for n in args.sizes] + [(n, True) for n in args.dense_sizes]
    for n, dense in runs:
        command = [
            sys.executable,
            __file__,
            "--one",
            str(n),
            "--horizon",
            str(args.horizon),
            "--switching-period",
            str(args.switching_period),
        ] + (["--dense"] if dense else [])
        output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
        results.append(json.loads(output.strip().splitlines()[-1]))
        print(results[-1], flush=True)
    rows = [
        [
            r["n"],
            "dense n*n port" if r["dense"] else "sparse edges port",
            r["edges"],
            r["switches"],
            f"{r['build']:.2f}",
            f"{r['simulate']:.2f}",
            f"{r['steps']}/{r['evals']}",
            f"{1e6 * r['simulate'] / r['evals']:.0f}",
            f"{r['peak_rss_mb']:.0f}",
        ]
        for r in results
    ]
    print(
        f"\nBenchmark 5: law (9), horizon {args.horizon:g} s, a new graph every "
        f"{args.switching_period:g} s, runge_kutta3 accuracy 1e-6, max_step 0.1\n"
    )
    print(
        table(
            [
                "n",
                "graph ports",
                "edges per graph",
                "switches",
                "build [s]",
                "simulate [s]",
                "steps/f-evals",
                "us/f-eval",
                "peak RSS [MB]",
            ],
            rows,
        )
    )
    sparse = {r["n"]: r for r in results if not r["dense"]}
    if 1000 in sparse and 10000 in sparse:
        a, b = sparse[1000], sparse[10000]
        print(
            f"sparse t(10^4)/t(10^3) = {b['simulate'] / a['simulate']:.2f} (per f-eval "
            f"{(b['simulate'] / b['evals']) / (a['simulate'] / a['evals']):.2f}); peak RSS "
            f"{a['peak_rss_mb']:.0f} MB -> {b['peak_rss_mb']:.0f} MB"
        )


if __name__ == "__main__":
    main()
