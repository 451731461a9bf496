"""Benchmark 1: one simulation, 5 agents, law (9), 50 s: per-agent vs swarm vs plain numpy+scipy.

The plain implementation below integrates the same ODE (state ``[q_wxyz, T]`` per agent, the
quaternion derivative with its norm-stabilisation term, law (9) over a dense Laplacian) with
``scipy.integrate.solve_ivp`` at the same tolerance (``rtol = atol = accuracy``,
``max_step``) and the Bogacki-Shampine 3(2) pair (scipy's ``RK23``), the closest scipy has to
Drake's ``runge_kutta3``; it samples the solution on the same log grid (``t_eval``).
Ratios are of the ``simulate`` wall time (Initialize + AdvanceTo), minimum of ``--repeats``
interleaved rounds; building the diagram is reported separately.

Like with like: Drake's periodic logging (``log_period`` 0.05 s) ends an integration step at
every sample, while ``solve_ivp`` interpolates ``t_eval`` from its dense output without
shortening its steps. So the plain run is timed twice: with free steps (compare with the swarm
run that logs every 25 s) and with ``max_step = log_period`` (a step at least every sample,
compare with the swarm run at the scenario's log period). Even then the two integrators choose
different steps at the same nominal accuracy (Drake's error norm is a weighted max norm,
scipy's an RMS norm: Drake takes ~2x more steps here). The strictly like-with-like comparison
is therefore the fixed-step pair: Drake's ``runge_kutta3`` with ``fixed_step`` and
``solve_ivp(RK23)`` forced to the same constant step ``h = --fixed-step`` (``first_step =
max_step = h`` with tolerances so loose that no step is rejected): the same number of steps
and of derivative evaluations (3 per step), so the wall-time ratio is the cost per evaluation.

Usage: ``python benchmarks/bench_single.py [--repeats 3] [--horizon 50]``
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from _common import machine_info, plain_rhs, table, time_simulation, with_form
from scipy.integrate import solve_ivp

from drake_consensus.lie import rotation_to_quaternion
from drake_consensus.scenario import Scenario, realize


def scenario_single(horizon: float = 50.0) -> Scenario:
    s = Scenario(name="bench_single", num_agents=5, seed=1, horizon=horizon)
    s.law.kind = "first_absolute"
    s.graph.kind = "random"
    s.initial.rotations = "ball"
    return s.validate()


def time_plain(scenario, max_step=None, fixed_step=None):
    r = realize(scenario, warn=False)
    A = r.initial_adjacency
    G0 = r.initial_poses
    y0 = np.concatenate([rotation_to_quaternion(G0[:, :3, :3]), G0[:, :3, 3]], axis=1).ravel()
    t_eval = np.arange(0.0, scenario.horizon + 1e-12, scenario.log_period)
    acc = scenario.integrator.accuracy
    options = dict(rtol=acc, atol=acc)
    options["max_step"] = scenario.integrator.max_step if max_step is None else max_step
    if fixed_step is not None:  # constant steps h: nothing is ever rejected
        options = dict(rtol=1e3, atol=1e3, max_step=fixed_step, first_step=fixed_step)
    start = time.perf_counter()
    sol = solve_ivp(
        plain_rhs,
        (0.0, scenario.horizon),
        y0,
        method="RK23",
        t_eval=t_eval,
        args=(A, A.sum(axis=1), False, None, 1.0),  # law (9)
        **options,
    )
    wall = time.perf_counter() - start
    x = sol.y[:, -1].reshape(-1, 7)
    return wall, sol.t.size - 1, sol.nfev, x


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--horizon", type=float, default=50.0)
    parser.add_argument("--fixed-step", type=float, default=0.01)
    args = parser.parse_args(argv)
    print(machine_info())
    base = scenario_single(args.horizon)
    nolog = with_form(base, "swarm")
    nolog.log_period = base.horizon / 2  # logging does not cap the steps
    fixed = with_form(base, "swarm")
    fixed.integrator = dataclasses.replace(
        base.integrator, fixed_step=True, max_step=args.fixed_step
    )
    cases = {
        "per_agent": with_form(base, "per_agent"),
        "swarm": with_form(base, "swarm"),
        "swarm, log every 25 s": nolog,
        f"swarm, fixed step {args.fixed_step:g}": fixed,
    }
    plain_cases = {
        "plain numpy+scipy (RK23)": None,
        f"plain, max_step = log period {base.log_period:g}": base.log_period,
        f"plain, fixed step {args.fixed_step:g}": ("fixed", args.fixed_step),
    }
    best = {k: None for k in [*cases, *plain_cases]}
    for _ in range(args.repeats):
        for key, scenario in cases.items():
            t = time_simulation(scenario)
            if best[key] is None or t.simulate < best[key].simulate:
                best[key] = t
        for key, max_step in plain_cases.items():
            if isinstance(max_step, tuple):
                result = time_plain(base, fixed_step=max_step[1])
            else:
                result = time_plain(base, max_step)
            if best[key] is None or result[0] < best[key][0]:
                best[key] = result
    plain_wall, _, _, plain_x = best["plain numpy+scipy (RK23)"]
    capped_wall = best[f"plain, max_step = log period {base.log_period:g}"][0]
    swarm_T = best["swarm"].final_poses[:, :3, 3]
    rows = []
    for key in cases:
        t = best[key]
        rows.append(
            [
                key,
                f"{t.build:.3f}",
                f"{t.simulate:.3f}",
                t.steps,
                t.derivative_evaluations,
                f"{1e6 * t.simulate / t.derivative_evaluations:.0f}",
                f"{t.simulate / plain_wall:.2f}",
                f"{t.simulate / capped_wall:.2f}",
                f"{t.simulate / best['swarm'].simulate:.2f}",
            ]
        )
    for key in plain_cases:
        wall, _, nfev, _ = best[key]
        rows.append(
            [
                key,
                "-",
                f"{wall:.3f}",
                "-",
                nfev,
                f"{1e6 * wall / nfev:.0f}",
                f"{wall / plain_wall:.2f}",
                f"{wall / capped_wall:.2f}",
                f"{wall / best['swarm'].simulate:.2f}",
            ]
        )
    print(
        f"\nBenchmark 1: {base.num_agents} agents, law (9), {base.horizon:g} s, "
        f"{base.integrator.scheme} accuracy {base.integrator.accuracy:g}, "
        f"max_step {base.integrator.max_step:g}, log period {base.log_period:g} s "
        f"(min of {args.repeats} rounds)\n"
    )
    print(
        table(
            [
                "form",
                "build [s]",
                "simulate [s]",
                "steps",
                "f-evals",
                "us / f-eval",
                "/ plain",
                "/ plain capped",
                "/ swarm",
            ],
            rows,
        )
    )
    fixed_ratio = (
        best[f"swarm, fixed step {args.fixed_step:g}"].simulate
        / best[f"plain, fixed step {args.fixed_step:g}"][0]
    )
    print(
        f"\nlike with like (fixed step {args.fixed_step:g}, same steps and f-evals): "
        f"swarm / plain = {fixed_ratio:.2f}"
    )
    agreement = np.abs(best["per_agent"].final_poses - best["swarm"].final_poses).max()
    print(f"\nmax |G_per_agent(T) - G_swarm(T)| = {agreement:.2e}")
    print(
        f"max |T_swarm(T) - T_plain(T)| = {np.abs(swarm_T - plain_x[:, 4:]).max():.2e} "
        "(different integrators at the same tolerance)"
    )


if __name__ == "__main__":
    main()
