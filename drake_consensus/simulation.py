"""Run a scenario: build its diagram, integrate it with Drake's Simulator, copy the logs out.

``simulate(scenario)`` validates the scenario first (so no bad input reaches a pydrake call that
would end the process), applies the scenario's :class:`~drake_consensus.scenario.Integrator`
through ``ApplySimulatorConfig`` and advances to slightly past the horizon (``HORIZON_SLACK``),
so that the periodic log sample at the horizon itself is recorded: Drake's periodic events (the
``VectorLogSink`` loggers publish periodically) fire at ``k * log_period``, which may exceed the
horizon by a rounding error. Samples past the horizon instant are dropped. Logged values are
right limits (docs/conventions.md, "Simultaneous events").
"""

from __future__ import annotations

import importlib.metadata
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from ._checks import check_positive
from .build import BuiltDiagram, build_diagram
from .guards import RunGuard, check_work
from .instants import INSTANT_TOLERANCE
from .layout import POSE_SIZE, TWIST_SIZE, unpack_poses
from .results import SimulationResult
from .scenario import Scenario, dump_scenario, load_scenario

__all__ = ["make_simulator", "simulate"]

HORIZON_SLACK = INSTANT_TOLERANCE
"""Relative slack past the horizon: :data:`drake_consensus.instants.INSTANT_TOLERANCE`.

The simulation advances to ``horizon (1 + HORIZON_SLACK)`` and keeps the log samples up to
there: exactly those of the instants up to the horizon itself (a log time within the slack
*is* the horizon instant, rounded up by Drake's ``k * log_period``). Every event of the horizon
instant is handled at its opening, before that last sample, so the last sample is the value in
force at the horizon by the same rule as every other sample (docs/conventions.md,
"Simultaneous events"); no later instant falls inside the slack."""


def make_simulator(built: BuiltDiagram, scenario: Scenario | None = None):
    """A ``Simulator`` of ``built.diagram`` configured with the scenario's integrator."""
    scenario = scenario if scenario is not None else built.scenario
    simulator = Simulator(built.diagram)
    if scenario is not None:
        ApplySimulatorConfig(scenario.integrator.to_simulator_config(), simulator)
    return simulator


def _poses_from_log(data: np.ndarray, n: int) -> np.ndarray:
    """``(12 n, m)`` logged pose bus -> ``(m, n, 4, 4)``."""
    m = data.shape[1]
    return unpack_poses(data.T.reshape(-1), n * m).reshape(m, n, 4, 4)


def simulate(scenario_or_built, *, horizon: float | None = None) -> SimulationResult:
    """Simulate a :class:`Scenario` (or a path / YAML text, or a :class:`BuiltDiagram`).

    Args:
        scenario_or_built: what to run. A BuiltDiagram is simulated as built (its context is
            fresh each call).
        horizon: simulated time [s]; defaults to ``scenario.horizon``.

    Returns:
        A :class:`SimulationResult` with the logs on ``[0, horizon]``.
    """
    if isinstance(scenario_or_built, BuiltDiagram):
        built = scenario_or_built
        scenario = built.scenario
    else:
        scenario = (
            scenario_or_built
            if isinstance(scenario_or_built, Scenario)
            else load_scenario(scenario_or_built)
        )
        scenario.validate()
        built = None
    if horizon is None:
        if scenario is None:
            raise ValueError("horizon: required for a BuiltDiagram without a scenario")
        horizon = scenario.horizon
    horizon = check_positive(horizon, "horizon")
    if scenario is not None and horizon != scenario.horizon:
        check_work(scenario, horizon=horizon)
    if built is None:
        built = build_diagram(scenario)
    if "poses" not in built.loggers:
        raise ValueError("the diagram has no 'poses' logger (see builders.AddLoggers)")

    start = time.perf_counter()
    simulator = make_simulator(built, scenario)
    context = simulator.get_mutable_context()
    if built.set_initial_state is not None:
        built.set_initial_state(context)
    # The wall-clock/step budget and the finite-state check of every run (guards.RunGuard).
    n_agents = built.realization.num_agents if built.realization is not None else 0
    guard = RunGuard(built.diagram, num_agents=n_agents).install(simulator)
    simulator.Initialize()
    end_time = horizon * (1.0 + HORIZON_SLACK)
    guard.advance(simulator, end_time)
    wall_time = time.perf_counter() - start

    realization = built.realization
    pose_log = built.loggers["poses"].FindLog(context)
    times = np.array(pose_log.sample_times(), copy=True)
    keep = times <= end_time
    data = np.array(pose_log.data(), copy=True)[:, keep]
    times = times[keep]
    n = data.shape[0] // POSE_SIZE
    poses = _poses_from_log(data, n)

    velocities = None
    for key in ("twists", "velocities"):
        if key in built.loggers:
            log = built.loggers[key].FindLog(context)
            velocities = np.array(log.data(), copy=True)[:, keep].T.reshape(-1, n, TWIST_SIZE)
            break
    measured = None
    if "measured_poses" in built.loggers:
        log = built.loggers["measured_poses"].FindLog(context)
        measured = _poses_from_log(np.array(log.data(), copy=True)[:, keep], n)

    switching_times = np.zeros(0)
    adjacencies = None
    adjacency = None
    formation = None
    if realization is not None:
        schedule = realization.schedule
        mask = np.asarray(schedule.switching_times) <= horizon
        switching_times = np.asarray(schedule.switching_times)[mask]
        adjacencies = np.asarray(schedule.adjacencies)[mask]
        adjacency = realization.initial_adjacency
        formation = realization.formation
    sample_times = np.zeros(0)
    metadata = {"wall_time_s": wall_time, "horizon": horizon}
    try:
        metadata["drake_version"] = importlib.metadata.version("drake")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        metadata["drake_version"] = "unknown"
    if scenario is not None:
        h = float(scenario.measurement.sampling_period)
        if h > 0:
            sample_times = h * np.arange(int(np.floor(horizon / h * (1 + 1e-12))) + 1)
        law = scenario.law if scenario.level == "kinematic" else scenario.dynamic.law
        metadata.update(
            level=scenario.level,
            form=scenario.form,
            seed=scenario.seed,
            num_agents=scenario.num_agents,
            law=law.describe(),
            noise_seed=None if realization is None else realization.noise_seed,
        )
    return SimulationResult(
        times=times,
        poses=poses,
        velocities=velocities,
        measured_poses=measured,
        formation=formation,
        adjacency=adjacency,
        switching_times=switching_times,
        adjacencies=adjacencies,
        sample_times=sample_times,
        scenario_name="" if scenario is None else scenario.name,
        scenario_yaml="" if scenario is None else dump_scenario(scenario),
        metadata=metadata,
    )
