"""Benchmark 3: the paper's Monte Carlo campaigns, each path as a ratio to a plain numpy loop.

The campaigns of ``diagrams/montecarlo_haar_first_absolute.yaml`` (law (9)) and
``..._first_relative.yaml`` (law (10)): 5 agents, random quasi-strongly connected graphs, Haar
initial rotations, unit-cube translations, horizon 100 s, ``runge_kutta3`` at accuracy 1e-6,
``max_step`` 0.5 s, log every 0.5 s. Timed in one run, on the same runs (run ``k`` has seed
``derive_seed(0, k)``), as a **cost per run relative to the plain loop**:

- ``plain numpy + scipy``: one ``scipy.integrate.solve_ivp(RK45, rtol = atol = 1e-6,
  max_step = 0.5)`` per run of the same ODE (quaternion state with the norm-stabilisation
  term, the law over a dense adjacency, written below), sampled on the log grid and judged with
  the same criterion; one process (the issue's reference "script of the same equations");
- ``single path``: ``run_campaign(path="single")``, one Drake ``Simulator`` per run, 1 worker;
- ``ensemble``: ``run_campaign`` (the default path, blocks of 50 runs in one ``Simulator``)
  without and with the early stop (law (10) only has a stop rule), 1 and 2 local worker
  processes (``spawn``: the 2-worker time includes starting them);
- ``Dask``: a ``distributed.LocalCluster`` of 1 and of 2 worker processes (1 thread each,
  started before the clock), the same campaign through ``run_campaign(scheduler=client)``;
- ``CLI``: ``drake-consensus montecarlo SCENARIO --runs N --workers 2`` as a subprocess
  (interpreter start-up, imports, the store, the table and the histogram figure included).

The machine has 2 cores; runs of other users at the same time slow every row, so only ratios
measured in one run mean something. BLAS threads are set to 1 per process (before numpy loads,
inherited by spawned workers).

Usage: ``python benchmarks/bench_montecarlo.py [--runs 1000] [--plain-runs 200]
[--single-runs 100] [--dask-runs 400] [--laws 9 10]``
"""

from __future__ import annotations

import os
import sys

_BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
for _name in _BLAS_THREAD_VARIABLES:  # before numpy is imported (here and in spawned workers)
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _common import machine_info, plain_rhs, rotations_of_quaternions, table  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from drake_consensus.lie import rotation_to_quaternion  # noqa: E402
from drake_consensus.montecarlo import (  # noqa: E402
    DisagreementTrace,
    SuccessCriterion,
    classify_run,
    derive_seed,
    run_campaign,
)
from drake_consensus.scenario import load_scenario, realize  # noqa: E402
from drake_consensus.stopping import ensemble_disagreements  # noqa: E402

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
ROWS = ("single", "ensemble", "early", "workers2", "dask", "cli")
SCENARIOS = {
    "9": DIAGRAMS / "montecarlo_haar_first_absolute.yaml",
    "10": DIAGRAMS / "montecarlo_haar_first_relative.yaml",
}


# -- the plain numpy + scipy reference (plain_rhs: benchmarks/_common.py) ------------------


def plain_campaign(scenario, runs: int, criterion) -> tuple[float, int]:
    """Wall seconds and successes of ``runs`` runs with ``solve_ivp`` (one process)."""
    relative = scenario.law.kind == "first_relative"
    t_eval = np.arange(0.0, scenario.horizon + 1e-9, scenario.log_period)
    acc = scenario.integrator.accuracy
    successes = 0
    start = time.perf_counter()
    for k in range(runs):
        r = realize(dataclasses.replace(scenario, seed=derive_seed(0, k)), warn=False)
        A = r.initial_adjacency
        i, j = np.nonzero(A * (1.0 - np.eye(A.shape[0])))
        edges = (i, j, A[i, j])
        G0 = r.initial_poses
        y0 = np.concatenate([rotation_to_quaternion(G0[:, :3, :3]), G0[:, :3, 3]], 1).ravel()
        sol = solve_ivp(
            plain_rhs,
            (0.0, scenario.horizon),
            y0,
            method="RK45",
            t_eval=t_eval,
            rtol=acc,
            atol=acc,
            max_step=scenario.integrator.max_step,
            args=(A, A.sum(axis=1), relative, edges),
        )
        x = sol.y.T.reshape(t_eval.size, -1, 7)
        rows = np.empty((t_eval.size * x.shape[1], 12))
        for m in range(t_eval.size):
            R, _ = rotations_of_quaternions(x[m, :, :4])
            sl = slice(m * x.shape[1], (m + 1) * x.shape[1])
            rows[sl, :9] = R.reshape(-1, 9)
            rows[sl, 9:] = x[m, :, 4:]
        rotation, translation = ensemble_disagreements(rows, t_eval.size)
        trace = DisagreementTrace(t_eval, rotation, translation)
        successes += classify_run(trace, criterion)[0]
    return time.perf_counter() - start, successes


# -- the rows ----------------------------------------------------------------------------------


def _timed_campaign(scenario_path, runs, **kwargs):
    start = time.perf_counter()
    summary = run_campaign(str(scenario_path), runs=runs, progress=False, **kwargs)
    return time.perf_counter() - start, summary.num_successes


def _cli(scenario_path, runs, workers) -> float:
    exe = Path(sys.executable).parent / "drake-consensus"
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        subprocess.run(
            [
                str(exe),
                "montecarlo",
                str(scenario_path),
                "--runs",
                str(runs),
                "--workers",
                str(workers),
                "--no-progress",
                "--output",
                folder,
            ],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000, help="runs of the ensemble rows")
    parser.add_argument("--plain-runs", type=int, default=200)
    parser.add_argument("--single-runs", type=int, default=100)
    parser.add_argument("--dask-runs", type=int, default=400)
    parser.add_argument("--laws", nargs="+", default=["9", "10"], choices=sorted(SCENARIOS))
    parser.add_argument("--no-cli", action="store_true")
    parser.add_argument(
        "--rows",
        nargs="+",
        default=list(ROWS),
        choices=ROWS,
        help="which rows besides the plain loop (default all)",
    )
    args = parser.parse_args(argv)
    print(machine_info())
    print(", ".join(f"{name}={os.environ.get(name)}" for name in _BLAS_THREAD_VARIABLES))
    criterion = SuccessCriterion()
    rows = []

    def add(law, what, runs, wall, successes, plain_per_run):
        per_run = wall / runs
        rows.append(
            [
                f"({law})",
                what,
                str(runs),
                f"{wall:.1f}",
                f"{1e3 * per_run:.1f}",
                f"{per_run / plain_per_run:.3f}",
                "-" if successes is None else f"{successes}/{runs}",
            ]
        )
        print(" | ".join(rows[-1]), flush=True)

    for law in args.laws:
        path = SCENARIOS[law]
        scenario = load_scenario(path)
        wall, ok = plain_campaign(scenario, args.plain_runs, criterion)
        plain = wall / args.plain_runs
        add(law, "plain numpy + scipy RK45, 1 process", args.plain_runs, wall, ok, plain)
        if "single" in args.rows:
            wall, ok = _timed_campaign(path, args.single_runs, workers=1, path="single")
            add(law, "single path, 1 worker", args.single_runs, wall, ok, plain)
        if "ensemble" in args.rows:
            wall, ok = _timed_campaign(path, args.runs, workers=1, early_stop=False)
            add(law, "ensemble, 1 worker, no early stop", args.runs, wall, ok, plain)
        if "early" in args.rows:
            wall, ok = _timed_campaign(path, args.runs, workers=1)
            add(law, "ensemble + early stop, 1 worker", args.runs, wall, ok, plain)
        if "workers2" in args.rows:
            wall, ok = _timed_campaign(path, args.runs, workers=2)
            add(law, "ensemble + early stop, 2 workers", args.runs, wall, ok, plain)
        for n_workers in (1, 2) if "dask" in args.rows else ():
            with (
                LocalCluster(
                    n_workers=n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                ) as cluster,
                Client(cluster) as client,
            ):
                run_campaign(str(path), runs=1, progress=False, scheduler=client)  # warm up
                wall, ok = _timed_campaign(path, args.dask_runs, scheduler=client)
            add(law, f"Dask LocalCluster, {n_workers} worker(s)", args.dask_runs, wall, ok, plain)
        if "cli" in args.rows and not args.no_cli:
            wall = _cli(path, args.runs, 2)
            add(law, "CLI montecarlo --workers 2 (whole command)", args.runs, wall, None, plain)
    print()
    print(
        table(
            ["law", "path", "runs", "wall [s]", "ms / run", "/ plain", "successes"],
            rows,
        )
    )


if __name__ == "__main__":
    main()
