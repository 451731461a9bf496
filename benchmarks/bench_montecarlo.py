"""Benchmark 3: the paper's Monte Carlo (Haar initial rotations, laws (9) and (10)), 1 vs 2 workers.

The paper's Section 5.1 campaign: 5 agents, random quasi-strongly connected graphs, initial
rotations Haar-uniform on SO(3), translations uniform on the unit cube; 1000 runs per law
(``--runs``). Each campaign runs through ``drake_consensus.montecarlo.run_campaign`` (spawned
worker processes, no store) with 1 and with 2 workers; reported are runs per second, the
speed-up of 2 workers over 1 and the success counts (which must not depend on the number of
workers).

Usage: ``python benchmarks/bench_montecarlo.py [--runs 1000] [--horizon 20] [--form swarm]``
"""

from __future__ import annotations

import argparse
import time

from _common import machine_info, run_built, table

from drake_consensus.montecarlo import run_campaign
from drake_consensus.scenario import Scenario


def scenario_montecarlo(kind: str, horizon: float, form: str) -> Scenario:
    s = Scenario(name=f"bench_mc_{kind}", num_agents=5, seed=2024, horizon=horizon, form=form)
    s.law.kind = kind
    s.graph.kind = "random"
    s.initial.rotations = "haar"
    s.initial.translations = "unit_cube"
    return s.validate()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--horizon", type=float, default=20.0)
    parser.add_argument("--form", default="swarm", choices=["swarm", "per_agent"])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args(argv)
    print(machine_info())
    rows = []
    for kind, label in (("first_absolute", "(9)"), ("first_relative", "(10)")):
        scenario = scenario_montecarlo(kind, args.horizon, args.form)
        base = None
        for workers in args.workers:
            start = time.perf_counter()
            summary = run_campaign(
                scenario,
                runs=args.runs,
                workers=workers,
                store=None,
                run_function=run_built,
                progress=False,
            )
            wall = time.perf_counter() - start
            rate = args.runs / wall
            base = rate if base is None else base
            rows.append(
                [
                    label,
                    workers,
                    f"{wall:.1f}",
                    f"{rate:.2f}",
                    f"{rate / base:.2f}",
                    f"{summary.num_successes}/{summary.num_runs}",
                ]
            )
    print(
        f"\nBenchmark 3: paper's Monte Carlo, {args.runs} runs per law, horizon "
        f"{args.horizon:g} s, form {args.form}, Haar initial rotations\n"
    )
    print(table(["law", "workers", "wall [s]", "runs/s", "speed-up", "successes"], rows))


if __name__ == "__main__":
    main()
