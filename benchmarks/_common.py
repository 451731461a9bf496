"""Shared helpers of the benchmark scripts: machine info, building and timing scenarios.

Not part of the package and not tests: each ``bench_*.py`` script prints a table of ratios
measured side by side in one run (see benchmarks/README.md).
"""

from __future__ import annotations

import dataclasses
import datetime
import os
import platform
import time
from importlib.metadata import PackageNotFoundError, version

import numpy as np
import scipy

from drake_consensus.build import build_diagram
from drake_consensus.layout import unpack_poses
from drake_consensus.simulation import make_simulator, simulate


def machine_info() -> str:
    """Date, nproc, CPU model, Python, numpy, scipy and Drake versions (one line each)."""
    model = "?"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        drake_version = version("drake")
    except PackageNotFoundError:  # pragma: no cover
        drake_version = "?"
    load = os.getloadavg()
    return "\n".join(
        [
            f"date: {datetime.datetime.now().isoformat(timespec='seconds')}",
            f"machine: nproc={os.cpu_count()}, CPU: {model}, load average "
            f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
            f"python {platform.python_version()}, numpy {np.__version__}, "
            f"scipy {scipy.__version__}, drake {drake_version}",
        ]
    )


def build(scenario):
    """``build.build_diagram(scenario)`` (both kinematic forms, validated first)."""
    return build_diagram(scenario)


def with_form(scenario, form: str):
    """A copy of ``scenario`` with ``form`` replaced."""
    return dataclasses.replace(scenario, form=form)


@dataclasses.dataclass
class Timing:
    build: float
    """Wall seconds to build the diagram."""
    simulate: float
    """Wall seconds of ``Simulator.Initialize`` + ``AdvanceTo(horizon)``."""
    steps: int
    derivative_evaluations: int
    final_poses: np.ndarray


def time_simulation(scenario, horizon: float | None = None) -> Timing:
    """Build the scenario's diagram, then simulate it to ``horizon``; wall times of each."""
    horizon = scenario.horizon if horizon is None else horizon
    start = time.perf_counter()
    built = build(scenario)
    built_time = time.perf_counter() - start
    simulator = make_simulator(built, scenario)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(horizon)
    simulate_time = time.perf_counter() - start
    integrator = simulator.get_integrator()
    context = simulator.get_context()
    bus = built.handles["pose_bus"].get_output_port(0)
    poses = unpack_poses(bus.Eval(bus.get_system().GetMyContextFromRoot(context)))
    return Timing(
        built_time,
        simulate_time,
        integrator.get_num_steps_taken(),
        integrator.get_num_derivative_evaluations(),
        poses,
    )


def table(headers, rows) -> str:
    """A GitHub-markdown table."""
    text = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[k]) for r in text) for k in range(len(headers))]
    lines = [
        "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |" for r in text
    ]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def run_built(scenario):
    """Monte Carlo run function: ``simulation.simulate`` of :func:`build` (picklable)."""
    return simulate(build(scenario))
