"""Simulate many independent runs of one scenario with ONE Drake ``Simulator`` (ensemble form).

:func:`ensemble_supported` says whether a scenario's runs can be integrated together: kinematic
level, continuous (unsampled, noise-free) measurement and a fixed graph per run (each run's
schedule has no switching). :func:`simulate_ensemble` then realizes every run's scenario
(``scenario.realize``: its graph, initial poses and formation, with the run's own seed), builds
a :class:`~drake_consensus.systems.ensemble.KinematicEnsemble` over the block-diagonal graph,
logs the runs' disagreements at the scenario's ``log_period`` (in the block's discrete state)
and advances to the common horizon, or until every run is decided when a
:class:`~drake_consensus.stopping.StopRule` is given (``Simulator.set_monitor`` returning
``EventStatus.ReachedTermination``). Each run's result is an :class:`EnsembleRun`: its
disagreement trace on the log samples (cut at its decision time when it was decided early),
the same samples a single run's ``SimulationResult`` gives.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from ..edges import EdgeList
from ..guards import RunGuard
from ..scenario import realize
from ..stopping import STOPPING_LAWS, StopRule, max_off_diagonal_degree
from ..systems.ensemble import KinematicEnsemble
from ._criteria import run_warnings

__all__ = [
    "EnsembleRun",
    "choose_path",
    "ensemble_supported",
    "plan_chunks",
    "simulate_ensemble",
    "stop_rule_for",
]

HORIZON_SLACK = 1e-9
"""Relative slack past the horizon, as ``simulation.simulate`` (the sample at H counts)."""


def ensemble_supported(scenario) -> tuple[bool, str]:
    """``(True, "")`` if the runs of ``scenario`` can share one ensemble, else ``(False, why)``."""
    if getattr(scenario, "level", None) != "kinematic":
        return False, f"level {getattr(scenario, 'level', None)!r} (the ensemble is kinematic)"
    m = scenario.measurement
    if m.sampling_period != 0 or m.noise != "none":
        return False, "sampled or noisy measurement (the ensemble measures continuously)"
    if scenario.graph.kind in ("switching_random", "schedule"):
        return False, f"switching graph (kind {scenario.graph.kind!r})"
    return True, ""


def stop_rule_for(scenario, criterion) -> StopRule | None:
    """The :class:`StopRule` of ``scenario``'s law and ``criterion``, or None (law not covered).

    ``criterion`` has ``rotation_tolerance`` [rad] and ``translation_tolerance`` [m]
    (``montecarlo.SuccessCriterion``).
    """
    if scenario.law.kind not in STOPPING_LAWS:
        return None
    return StopRule(
        rotation_tolerance=criterion.rotation_tolerance,
        translation_tolerance=criterion.translation_tolerance,
        horizon=scenario.horizon,
        translation_gain=scenario.law.translation_gain,
    )


@dataclasses.dataclass(frozen=True)
class EnsembleRun:
    """One run of an ensemble.

    Attributes:
        seed: the run's scenario seed.
        times: ``(m,)`` log sample times [s] (up to the decision time when decided).
        rotation: ``(m,)`` max geodesic disagreement of the ``R~_i`` [rad].
        translation: ``(m,)`` translation disagreement of the ``T~_i`` [m].
        decision_time: the time [s] the run was decided and frozen, or None.
        warnings: distinct ``UserWarning`` messages of realizing the run (as a single run).
    """

    seed: int
    times: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    decision_time: float | None
    warnings: tuple[str, ...] = ()


def _realize(scenario, quiet_warnings):
    with warnings.catch_warnings(record=True) as caught:
        # "always": the same messages as a single run's, whichever run of a chunk warns first.
        warnings.simplefilter("always", UserWarning)
        for category in quiet_warnings:
            warnings.simplefilter("ignore", category)
        realization = realize(scenario)
    return realization, run_warnings(caught)


def make_ensemble(
    law, realizations, *, horizon: float, log_period: float, stop_rule: StopRule | None = None
) -> KinematicEnsemble:
    """One :class:`~drake_consensus.systems.KinematicEnsemble` named ``ensemble`` of the runs
    ``realizations`` (fixed graphs: each run's initial graph; formations if they have one)."""
    formation = None
    if realizations[0].formation is not None:
        formation = np.stack([r.formation for r in realizations])
    ensemble = KinematicEnsemble(
        law=law,
        initial_poses=np.stack([r.initial_poses for r in realizations]),
        edge_lists=[EdgeList.from_adjacency(r.initial_adjacency) for r in realizations],
        formation=formation,
        horizon=horizon,
        log_period=log_period,
        stop_rule=stop_rule,
        degrees=[max_off_diagonal_degree(r.initial_adjacency) for r in realizations],
    )
    ensemble.set_name("ensemble")
    return ensemble


def simulate_ensemble(
    scenarios: Sequence, *, stop_rule: StopRule | None = None, quiet_warnings: tuple = ()
) -> list[EnsembleRun]:
    """Integrate the runs ``scenarios`` (one scenario per run, differing in ``seed`` only).

    Args:
        scenarios: R >= 1 validated scenarios with :func:`ensemble_supported`; all fields but
            ``seed`` must be equal (law, n, horizon, log period, integrator).
        stop_rule: optional early stop (:func:`stop_rule_for`).
        quiet_warnings: warning categories not recorded (as a run function that ignores them).

    Returns:
        One :class:`EnsembleRun` per scenario, in order.
    """
    scenarios = list(scenarios)
    if not scenarios:
        raise ValueError("scenarios must hold at least one run, got none")
    first = scenarios[0]
    for s in scenarios[1:]:
        if dataclasses.replace(s, seed=first.seed) != first:
            raise ValueError(
                "the scenarios of an ensemble must differ in their seed only, but scenario "
                f"{s.name!r} (seed {s.seed}) differs from {first.name!r} (seed {first.seed})"
            )
    ok, why = ensemble_supported(first)
    if not ok:
        raise ValueError(f"scenario {first.name!r} cannot run as an ensemble: {why}")
    realizations, messages = zip(*(_realize(s, quiet_warnings) for s in scenarios), strict=True)
    for s, realization in zip(scenarios, realizations, strict=True):
        if len(realization.schedule.switching_times):
            raise ValueError(
                f"run with seed {s.seed} has a switching graph; the ensemble needs fixed graphs"
            )
    ensemble = make_ensemble(
        first.law,
        realizations,
        horizon=first.horizon,
        log_period=first.log_period,
        stop_rule=stop_rule,
    )
    # The leaf system alone, no Diagram: see KinematicEnsemble (the integrator's cost).
    simulator = Simulator(ensemble)
    ApplySimulatorConfig(first.integrator.to_simulator_config(), simulator)
    context = simulator.get_mutable_context()
    monitor = None
    if stop_rule is not None:

        def monitor(root_context):
            if ensemble.all_decided(root_context):
                return EventStatus.ReachedTermination(ensemble, "every run is decided")
            return EventStatus.Succeeded()

    # The wall-clock/step budget of the block (R runs: R times a run's wall time); a run that
    # diverges is classified from its trace, so no finite check stops the whole block.
    n_total = len(scenarios) * first.num_agents
    guard = RunGuard(
        ensemble, num_agents=n_total, runs=len(scenarios), check_finite=False, inner=monitor
    )
    guard.install(simulator)
    simulator.Initialize()
    end_time = first.horizon * (1.0 + HORIZON_SLACK) + HORIZON_SLACK
    guard.advance(simulator, end_time)

    times, rotation, translation = ensemble.log(context)
    keep = times <= end_time
    times, rotation, translation = times[keep], rotation[:, keep], translation[:, keep]
    decisions = ensemble.decision_times(context)
    runs = []
    for k, s in enumerate(scenarios):
        t_k = decisions[k]
        cut = times.size if np.isnan(t_k) else int(np.searchsorted(times, t_k, side="right"))
        runs.append(
            EnsembleRun(
                seed=int(s.seed),
                times=times[:cut].copy(),
                rotation=rotation[k, :cut].copy(),
                translation=translation[k, :cut].copy(),
                decision_time=None if np.isnan(t_k) else float(t_k),
                warnings=messages[k],
            )
        )
    return runs


PATHS = ("auto", "ensemble", "single")
"""How a campaign integrates its runs: ``"auto"`` (the ensemble when supported), or forced."""

CHUNK_SIZE = 50
"""Runs per ensemble block. Block ``b`` is always the run indices ``[b S, (b + 1) S)`` with
``S = chunk_size``, integrated together whatever the number of workers, the order of the work
or what a store already holds (runs the campaign does not need are integrated and dropped), so
run ``k``'s record depends only on the scenario, the campaign seed and ``S``. The cost per run
is flat from ~50 to ~250 runs per block and grows beyond (the step size follows the hardest run
of a block; benchmarks/README.md)."""


def choose_path(scenario, run_function, path: str, default_run_function) -> tuple[str, str]:
    """``("ensemble" | "single", reason)`` for a campaign of ``scenario``.

    The ensemble needs :func:`ensemble_supported` and a run function it can stand in for:
    ``default_run_function`` (``simulate``) or an object with a ``record_trace(scenario,
    trace)`` method (a run function that simulates the scenario and keeps its trace). ``path``
    is ``"auto"`` (the ensemble when possible), ``"ensemble"`` (ValueError when not possible)
    or ``"single"``.
    """
    if path not in PATHS:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    if path == "single":
        return "single", "asked for"
    ok, why = ensemble_supported(scenario)
    if ok and run_function is not default_run_function:
        if not callable(getattr(run_function, "record_trace", None)):
            ok, why = False, "a custom run function without record_trace(scenario, trace)"
    if not ok and path == "ensemble":
        raise ValueError(f"path='ensemble' is not possible for this campaign: {why}")
    return ("ensemble", "") if ok else ("single", why)


def plan_chunks(pending: Sequence[int], chunk_size: int) -> list[tuple[list[int], list[int]]]:
    """The ensemble blocks that hold the run indices ``pending``: ``[(block, wanted), ...]``.

    ``block`` is ``range(b S, (b + 1) S)`` (:data:`CHUNK_SIZE`), ``wanted`` the sorted indices
    of ``pending`` in it; blocks in increasing order.
    """
    blocks: dict[int, list[int]] = {}
    for k in sorted(int(k) for k in pending):
        blocks.setdefault(k // chunk_size, []).append(k)
    return [
        (list(range(b * chunk_size, (b + 1) * chunk_size)), wanted)
        for b, wanted in sorted(blocks.items())
    ]
