"""Benchmark 2: scaling in n on random quasi-strongly connected graphs of mean degree ~4.

For n = 5, 20, 100, 500, 1000: a fixed random quasi-strongly connected graph
(``graphs.random_quasi_strongly_connected(n, rng, mean_degree=3)``: a random spanning tree plus
Bernoulli(3/n) edges, i.e. about 4 neighbours per agent besides the self-loop), law (9),
continuous measurement, the scenario's default integrator (runge_kutta3, accuracy 1e-6,
max_step 0.1, log every 0.05 s). Reported: wall seconds per simulated second for each form,
steps and derivative evaluations (the step count is the integrator's choice and may change
with n), microseconds per derivative evaluation, and the growth ratio t(1000)/t(100).

The per-agent form is run only while its predicted wall time (from the previous n, assuming
the measured growth continues) stays under ``--per-agent-budget`` seconds.

Usage: ``python benchmarks/bench_scaling.py [--sizes 5 20 100 500 1000] [--horizon 2]``
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import machine_info, table, time_simulation

from drake_consensus import graphs
from drake_consensus.scenario import Scenario


def scenario_scaling(n: int, horizon: float, form: str) -> Scenario:
    s = Scenario(name=f"bench_scaling_{n}", num_agents=n, seed=3, horizon=horizon, form=form)
    s.law.kind = "first_absolute"
    s.graph.kind = "fixed"
    s.graph.adjacency = graphs.random_quasi_strongly_connected(
        n, np.random.default_rng(n), mean_degree=min(3.0, n - 1.0)
    )
    return s.validate()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 100, 500, 1000])
    parser.add_argument("--horizon", type=float, default=2.0)
    parser.add_argument("--per-agent-budget", type=float, default=120.0)
    args = parser.parse_args(argv)
    print(machine_info())
    results = {"swarm": {}, "per_agent": {}}
    rows = []
    skipped = []
    last = None  # (n, wall) of the last per-agent run
    for n in args.sizes:
        row = [n]
        for form in ("swarm", "per_agent"):
            if form == "per_agent" and last is not None:
                n0, wall0 = last
                predicted = wall0 * (n / n0) ** 2  # per-agent cost grows ~ n^2 (see README)
                if predicted > args.per_agent_budget:
                    skipped.append((n, predicted))
                    row += ["-"] * 5
                    continue
            scenario = scenario_scaling(n, args.horizon, form)
            mean_degree = float((scenario.graph.adjacency > 0).sum(axis=1).mean())
            t = time_simulation(scenario)
            results[form][n] = t
            if form == "per_agent":
                last = (n, t.build + t.simulate)
            row += [
                f"{t.build:.2f}",
                f"{t.simulate / args.horizon:.3f}",
                f"{t.steps}/{t.derivative_evaluations}",
                f"{1e6 * t.simulate / t.derivative_evaluations:.0f}",
                f"{t.simulate / results['swarm'][n].simulate:.2f}" if form == "per_agent" else "",
            ]
            if form == "swarm":
                row[-1] = f"{mean_degree:.1f}"
        rows.append(row)
    print(
        f"\nBenchmark 2: law (9), horizon {args.horizon:g} s, runge_kutta3 accuracy 1e-6, "
        "log every 0.05 s; wall = simulate (Initialize + AdvanceTo)\n"
    )
    print(
        table(
            [
                "n",
                "swarm build [s]",
                "swarm wall/sim s",
                "swarm steps/f-evals",
                "swarm us/f-eval",
                "in-degree (incl. self)",
                "per-agent build [s]",
                "per-agent wall/sim s",
                "per-agent steps/f-evals",
                "per-agent us/f-eval",
                "per-agent / swarm",
            ],
            rows,
        )
    )
    for form in ("swarm", "per_agent"):
        r = results[form]
        if 100 in r and 1000 in r:
            growth = r[1000].simulate / r[100].simulate
            per_eval = (r[1000].simulate / r[1000].derivative_evaluations) / (
                r[100].simulate / r[100].derivative_evaluations
            )
            print(
                f"{form}: t(1000)/t(100) = {growth:.2f} (per derivative evaluation: {per_eval:.2f})"
            )
    for n, predicted in skipped:
        print(f"per_agent skipped at n = {n}: predicted {predicted:.0f} s > budget")


if __name__ == "__main__":
    main()
