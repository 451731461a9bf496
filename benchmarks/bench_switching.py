"""Benchmark 4: overhead of 10^4 switching events in one run against a fixed graph.

5 agents, law (9), horizon 100 s; the switching run changes the graph every 0.01 s
(``switching_random``, 9999 events), the fixed run keeps its first graph. Every switching
event ends an integration step, so the switching run takes at least 10^4 steps; two fixed
references separate the cost of the *events* (event dispatch, the topology update and the
re-derivation of the controller's edge list) from the cost of the *extra steps* they force:

- "fixed, same steps": the fixed graph with ``max_step = 0.01`` (the same step grid);
- "fixed, free steps": the fixed graph with the scenario's integrator (max_step 0.1).

Usage: ``python benchmarks/bench_switching.py [--repeats 3] [--forms swarm per_agent]``
"""

from __future__ import annotations

import argparse
import dataclasses

from _common import machine_info, table, time_simulation

from drake_consensus.scenario import Scenario

HORIZON = 100.0
PERIOD = 0.01


def scenarios(form: str) -> dict:
    s = Scenario(name="bench_switching", num_agents=5, seed=5, horizon=HORIZON, form=form)
    s.law.kind = "first_absolute"
    s.log_period = 0.05
    switching = dataclasses.replace(
        s, graph=dataclasses.replace(s.graph, kind="switching_random", switching_period=PERIOD)
    )
    fixed = dataclasses.replace(s, graph=dataclasses.replace(s.graph, kind="random"))
    same_steps = dataclasses.replace(
        fixed, integrator=dataclasses.replace(s.integrator, max_step=PERIOD)
    )
    return {
        "switching every 0.01 s": switching.validate(),
        "fixed, same steps": same_steps.validate(),
        "fixed, free steps": fixed.validate(),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--forms", nargs="+", default=["swarm"])
    args = parser.parse_args(argv)
    print(machine_info())
    rows = []
    for form in args.forms:
        cases = scenarios(form)
        best = {}
        for _ in range(args.repeats):
            for key, scenario in cases.items():
                t = time_simulation(scenario)
                if key not in best or t.simulate < best[key].simulate:
                    best[key] = t
        switching = best["switching every 0.01 s"]
        for key, t in best.items():
            rows.append(
                [
                    form,
                    key,
                    f"{t.simulate:.2f}",
                    f"{t.steps}/{t.derivative_evaluations}",
                    f"{1e6 * t.simulate / t.steps:.0f}",
                    f"{100 * (switching.simulate / t.simulate - 1):+.1f} %",
                ]
            )
    print(
        f"\nBenchmark 4: 5 agents, law (9), {HORIZON:g} s, {int(HORIZON / PERIOD) - 1} switching "
        f"events (min of {args.repeats} rounds)\n"
    )
    print(
        table(
            ["form", "run", "simulate [s]", "steps/f-evals", "us/step", "switching overhead"],
            rows,
        )
    )


if __name__ == "__main__":
    main()
