"""Benchmark 3: the paper's Monte Carlo (Haar initial rotations, laws (9) and (10)), 1 vs 2 workers.

The paper's Section 5.1 campaign: 5 agents, random quasi-strongly connected graphs, initial
rotations Haar-uniform on SO(3), translations uniform on the unit cube; 1000 runs per law
(``--runs``). Each campaign runs through ``drake_consensus.montecarlo.run_campaign`` (spawned
worker processes, no store) with 1 and with 2 workers; reported are runs per second, the
speed-up of 2 workers over 1 and the success counts (which must not depend on the number of
workers).

Also reported: the mean wall time of a run *inside* its worker (``RunRecord.wall_time``: build,
simulate, judge) against the campaign's wall time per run, i.e. how much of the campaign is
simulation and how much is process start-up, pickling and dispatch; and the time to start a
fresh interpreter and import the package and pydrake (what each spawned worker pays once).

BLAS threads: the script sets ``OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS = 1``
(unless already set) before numpy is imported; the spawned workers inherit the environment,
so two workers on two cores do not also compete with BLAS thread pools (``--blas-threads``
changes it).

Usage: ``python benchmarks/bench_montecarlo.py [--runs 1000] [--horizon 20] [--form swarm]``
"""

from __future__ import annotations

import os
import sys

_BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
if "--blas-threads" in sys.argv:  # before numpy is imported (here and in spawned workers)
    _threads = sys.argv[sys.argv.index("--blas-threads") + 1]
    for _name in _BLAS_THREAD_VARIABLES:
        os.environ[_name] = _threads
else:
    for _name in _BLAS_THREAD_VARIABLES:
        os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402

from _common import machine_info, run_built, table  # noqa: E402

from drake_consensus.montecarlo import run_campaign  # noqa: E402
from drake_consensus.scenario import Scenario  # noqa: E402


def import_time() -> float:
    """Wall seconds for a fresh interpreter to import what a worker imports (min of 3)."""
    code = (
        "import drake_consensus.montecarlo, drake_consensus.builders, "
        "drake_consensus.simulation, pydrake.systems.analysis"
    )
    times = []
    for _ in range(3):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        times.append(time.perf_counter() - start)
    return min(times)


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
    parser.add_argument(
        "--blas-threads", default=None, help="BLAS/OpenMP threads per process (default 1)"
    )
    args = parser.parse_args(argv)
    print(machine_info())
    print(
        "BLAS threads: "
        + ", ".join(f"{name}={os.environ.get(name)}" for name in _BLAS_THREAD_VARIABLES)
    )
    print(f"fresh interpreter + imports (paid once per spawned worker): {import_time():.2f} s")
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
            in_worker = sum(record.wall_time for record in summary.records) / summary.num_runs
            rows.append(
                [
                    label,
                    workers,
                    f"{wall:.1f}",
                    f"{rate:.2f}",
                    f"{rate / base:.2f}",
                    f"{1e3 * in_worker:.0f}",
                    f"{1e3 * wall * workers / args.runs:.0f}",
                    f"{summary.num_successes}/{summary.num_runs}",
                ]
            )
    print(
        f"\nBenchmark 3: paper's Monte Carlo, {args.runs} runs per law, horizon "
        f"{args.horizon:g} s, form {args.form}, Haar initial rotations\n"
    )
    print(
        table(
            [
                "law",
                "workers",
                "wall [s]",
                "runs/s",
                "speed-up",
                "ms per run in worker",
                "wall x workers / runs [ms]",
                "successes",
            ],
            rows,
        )
    )


if __name__ == "__main__":
    main()
