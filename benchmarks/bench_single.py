"""Benchmark 1: one simulation, 5 agents, law (9), 50 s: per-agent vs swarm vs plain numpy+scipy.

The plain implementation below integrates the same ODE (state ``[q_wxyz, T]`` per agent, the
quaternion derivative with its norm-stabilisation term, law (9) over a dense Laplacian) with
``scipy.integrate.solve_ivp`` at the same tolerance (``rtol = atol = accuracy``,
``max_step``) and the Bogacki-Shampine 3(2) pair (scipy's ``RK23``), the closest scipy has to
Drake's ``runge_kutta3``; it samples the solution on the same log grid (``t_eval``).
Ratios are of the ``simulate`` wall time (Initialize + AdvanceTo), minimum of ``--repeats``
interleaved rounds; building the diagram is reported separately.

Usage: ``python benchmarks/bench_single.py [--repeats 3] [--horizon 50]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import machine_info, table, time_simulation, with_form
from scipy.integrate import solve_ivp

from drake_consensus.scenario import Scenario, realize


def scenario_single(horizon: float = 50.0) -> Scenario:
    s = Scenario(name="bench_single", num_agents=5, seed=1, horizon=horizon)
    s.law.kind = "first_absolute"
    s.graph.kind = "random"
    s.initial.rotations = "ball"
    return s.validate()


def plain_rhs(t, y, A, degrees, lam):
    """Law (9) closed loop, batched over agents (numpy only)."""
    n = A.shape[0]
    x = y.reshape(n, 7)
    q = x[:, :4]
    T = x[:, 4:]
    norm2 = np.einsum("ij,ij->i", q, q)
    w, a, b, c = (q / np.sqrt(norm2)[:, None]).T
    R = np.empty((n, 3, 3))
    R[:, 0, 0] = 1 - 2 * (b * b + c * c)
    R[:, 0, 1] = 2 * (a * b - w * c)
    R[:, 0, 2] = 2 * (a * c + w * b)
    R[:, 1, 0] = 2 * (a * b + w * c)
    R[:, 1, 1] = 1 - 2 * (a * a + c * c)
    R[:, 1, 2] = 2 * (b * c - w * a)
    R[:, 2, 0] = 2 * (a * c - w * b)
    R[:, 2, 1] = 2 * (b * c + w * a)
    R[:, 2, 2] = 1 - 2 * (a * a + b * b)
    # (9): xi_i = sum_j a_ij (phi_j - phi_i), phi = [(R - R^T)^vee, T + R^T T]
    phi = np.empty((n, 6))
    phi[:, 0] = R[:, 2, 1] - R[:, 1, 2]
    phi[:, 1] = R[:, 0, 2] - R[:, 2, 0]
    phi[:, 2] = R[:, 1, 0] - R[:, 0, 1]
    phi[:, 3:] = T + np.einsum("nji,nj->ni", R, T)
    xi = A @ phi - degrees[:, None] * phi
    ox, oy, oz = xi[:, 0], xi[:, 1], xi[:, 2]
    w, a, b, c = q.T
    s = lam * (1.0 - norm2)
    dx = np.empty((n, 7))
    dx[:, 0] = 0.5 * (-a * ox - b * oy - c * oz) + s * w
    dx[:, 1] = 0.5 * (w * ox + b * oz - c * oy) + s * a
    dx[:, 2] = 0.5 * (w * oy - a * oz + c * ox) + s * b
    dx[:, 3] = 0.5 * (w * oz + a * oy - b * ox) + s * c
    dx[:, 4:] = np.einsum("nij,nj->ni", R, xi[:, 3:])
    return dx.ravel()


def time_plain(scenario):
    from drake_consensus.lie import rotation_to_quaternion

    r = realize(scenario, warn=False)
    A = r.initial_adjacency
    G0 = r.initial_poses
    y0 = np.concatenate([rotation_to_quaternion(G0[:, :3, :3]), G0[:, :3, 3]], axis=1).ravel()
    t_eval = np.arange(0.0, scenario.horizon + 1e-12, scenario.log_period)
    acc = scenario.integrator.accuracy
    start = time.perf_counter()
    sol = solve_ivp(
        plain_rhs,
        (0.0, scenario.horizon),
        y0,
        method="RK23",
        rtol=acc,
        atol=acc,
        max_step=scenario.integrator.max_step,
        t_eval=t_eval,
        args=(A, A.sum(axis=1), 1.0),
    )
    wall = time.perf_counter() - start
    x = sol.y[:, -1].reshape(-1, 7)
    return wall, sol.t.size - 1, sol.nfev, x


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--horizon", type=float, default=50.0)
    args = parser.parse_args(argv)
    print(machine_info())
    base = scenario_single(args.horizon)
    nolog = with_form(base, "swarm")
    nolog.log_period = base.horizon / 2  # logging does not cap the steps
    cases = {
        "per_agent": with_form(base, "per_agent"),
        "swarm": with_form(base, "swarm"),
        "swarm, log every 25 s": nolog,
    }
    best = {k: None for k in [*cases, "plain numpy+scipy"]}
    for _ in range(args.repeats):
        for key, scenario in cases.items():
            t = time_simulation(scenario)
            if best[key] is None or t.simulate < best[key].simulate:
                best[key] = t
        wall, steps, nfev, x = time_plain(base)
        if best["plain numpy+scipy"] is None or wall < best["plain numpy+scipy"][0]:
            best["plain numpy+scipy"] = (wall, steps, nfev, x)
    plain_wall, plain_steps, plain_nfev, plain_x = best["plain numpy+scipy"]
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
                f"{t.simulate / best['swarm'].simulate:.2f}",
            ]
        )
    rows.append(
        [
            "plain numpy+scipy (RK23)",
            "-",
            f"{plain_wall:.3f}",
            plain_steps,
            plain_nfev,
            f"{1e6 * plain_wall / plain_nfev:.0f}",
            "1.00",
            f"{plain_wall / best['swarm'].simulate:.2f}",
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
                "/ swarm",
            ],
            rows,
        )
    )
    agreement = np.abs(best["per_agent"].final_poses - best["swarm"].final_poses).max()
    print(f"\nmax |G_per_agent(T) - G_swarm(T)| = {agreement:.2e}")
    print(
        f"max |T_swarm(T) - T_plain(T)| = {np.abs(swarm_T - plain_x[:, 4:]).max():.2e} "
        "(different integrators at the same tolerance)"
    )


if __name__ == "__main__":
    main()
