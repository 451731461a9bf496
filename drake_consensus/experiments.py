"""The paper's experiments, one function each, and :func:`reproduce`.

Every experiment reads its scenarios from ``diagrams/*.yaml`` (:func:`diagram_path`), writes
figures (PNG), raw data (``.npz`` results, Monte Carlo stores as JSON Lines plus the per-run
disagreement traces) into its own folder of ``output_dir`` and returns an
:class:`ExperimentReport` whose rows put our numbers next to the paper's. :func:`reproduce` runs
a selection of them, prints the table and writes ``results.md`` and ``results.json``.

Experiments (``EXPERIMENTS``, in this order):

- ``fig1``: Fig. 1, laws (9) and (10) in formation, four panels each: ``||G~_i - G~_1||_F``,
  ``G~_i[0, 0]``, ``||G_i - G_1||_F``, ``G_i[0, 0]``.
- ``montecarlo_haar``, ``montecarlo_ball``: Sec. 5.1, 1000 runs for each of (9), (10), five
  agents, a random quasi-strongly connected graph per run; Haar initial rotations of ``G~`` with
  unit-cube translations (paper: 909 and 910 successes) and ``B_{pi/2}(I)`` rotations (paper:
  1000 and 1000).
- ``sampled_noisy_switching``: Sec. 5.1, 100 runs each of (9), (10) sampled at 10 Hz with
  additive noise 0.1 and graphs switching at 10 Hz (paper: all converge); one run plotted with
  straight lines between the samples, as in the paper.
- ``fig2``: Fig. 2, laws (11) and (12) with ``y = (R - R^T)^vee`` ("sin").
- ``counterexample``: Sec. 6.2, law (13) diverges, law (14) converges, on the same data.
- ``exponential_rate``: Proposition "exponential": law (12) on complete graphs; the measured
  asymptotic rate (the disagreement projected on the slowest eigenvectors of Drake's
  linearization, :mod:`drake_consensus.analysis`) against that linearization (to 1e-3, whose
  rate is ``g'(0) min Re lambda_2(L)``) and against the proof's bound ``alpha k``.
- ``dynamic``: Sec. 7 (Fig. 5): torque laws (18)+(20) and (19)+(20), ``k_i = 3``, "sin".
- ``linearization`` (not in the paper): law (9) linearized with Drake at consensus points of
  common rotation angle theta (:mod:`drake_consensus.analysis`); unstable beyond pi/2.

Success criterion of the campaigns (the paper does not state one): consensus of the ``G~_i``
at the horizon, max geodesic disagreement ``max_ij d(R~_i, R~_j) < 1e-3`` rad and translation
disagreement ``max_ij |T~_i - T~_j| < 1e-3`` m (:class:`montecarlo.SuccessCriterion`), at the
horizon :data:`MONTE_CARLO_HORIZON` = 100 s; the count is also read from the stored traces at
:data:`MONTE_CARLO_EARLY_HORIZON` = 50 s and at :data:`SENSITIVITY_HORIZONS` (in
``results.json``) to show how it depends on the horizon. Why 100 s: runs that start near a
non-consensus equilibrium of the ``(R - R^T)^vee`` terms converge slowly or stall. For the
first 1000 Haar runs of law (9) an independent integrator (scipy DOP853, rtol 1e-9, on
``laws.evaluate_law``) counted 737, 873, 901, 911, 918, 922, 923, 925 successes at 5, 10, 15,
20, 30, 50, 100, 200 s (Drake gives the same counts): the stalled runs stay stalled and the
count creeps up by < 0.3 % after 50 s. From B_{pi/2}(I), law (9) has a few runs (5 in 1000)
that start with pairs ~2.6 rad apart and converge slowly (disagreement ~5e-3 at 50 s, ~4e-4 at
100 s, 1e-6 at 200 s): 100 s counts them. Law (10) gives 1000/1000 from 15 s on for both
initial distributions. With noisy measurements the disagreement settles at a noise floor
(about 1.5-2 times the noise magnitude): there the tolerances are
:data:`NOISY_TOLERANCE_FACTOR` times the noise magnitude.

This module holds the Monte Carlo experiments, :data:`EXPERIMENTS` and :func:`reproduce`; the
single-simulation experiments live in the private ``_single_experiments`` and the scenario
files, reports, tables and campaign plumbing in ``_experiment_support`` (both re-exported
here). Figures come from :mod:`drake_consensus.plotting`; the command line is in
:mod:`drake_consensus.cli`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from . import analysis
from ._checks import check_count
from ._experiment_support import (
    LAW_LABEL,
    ExperimentReport,
    add_campaign_row,
    counts_at,
    diagram_path,
    fmt,
    load_experiment_scenario,
    run_stored_campaign,
    simulate_quietly,
    table_markdown,
    timings_markdown,
)
from ._single_experiments import (
    measure_decay_rate,
    run_counterexample,
    run_dynamic,
    run_exponential_rate,
    run_fig1,
    run_fig2,
    run_linearization,
)
from .montecarlo import SuccessCriterion, trace_from_result
from .plotting import plot_campaign_evolution, plot_sampled, save_figure
from .provenance import json_default, versions
from .scenario import ScenarioWarning

__all__ = [
    "EXPERIMENTS",
    "MONTE_CARLO_EARLY_HORIZON",
    "MONTE_CARLO_HORIZON",
    "NOISY_TOLERANCE_FACTOR",
    "PAPER",
    "ExperimentReport",
    "TraceRecordingRun",
    "counts_at",
    "diagram_path",
    "measure_decay_rate",
    "reproduce",
    "run_counterexample",
    "run_dynamic",
    "run_exponential_rate",
    "run_fig1",
    "run_fig2",
    "run_linearization",
    "run_montecarlo_ball",
    "run_montecarlo_haar",
    "run_sampled_noisy_switching",
]

MONTE_CARLO_HORIZON = 100.0
"""Horizon [s] of the Monte Carlo campaigns of Sec. 5.1 (see the module docstring)."""

MONTE_CARLO_EARLY_HORIZON = 50.0
"""Second horizon [s] at which the campaigns' counts are read from the traces (sensitivity)."""

SENSITIVITY_HORIZONS = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 75.0, 100.0)
"""Horizons [s] at which the campaigns' counts are re-read from the traces (``results.json``)."""

NOISY_TOLERANCE_FACTOR = 5.0
"""With measurement noise, the consensus tolerances are this factor times the noise magnitude."""

QUICK_RUNS = 50
"""Runs per Monte Carlo campaign in quick mode (10 for the sampled/noisy/switching ones)."""

PAPER: dict[str, dict[str, Any]] = {
    "montecarlo_haar_first_absolute": {"successes": 909, "runs": 1000},
    "montecarlo_haar_first_relative": {"successes": 910, "runs": 1000},
    "montecarlo_ball_first_absolute": {"successes": 1000, "runs": 1000},
    "montecarlo_ball_first_relative": {"successes": 1000, "runs": 1000},
    "sampled_noisy_switching_first_absolute": {"successes": 100, "runs": 100},
    "sampled_noisy_switching_first_relative": {"successes": 100, "runs": 100},
}
"""The paper's reported counts (Sec. 5.1)."""


# --------------------------------------------------------------------------------------------
# Helpers


# --------------------------------------------------------------------------------------------
# Monte Carlo plumbing


@dataclasses.dataclass(frozen=True)
class TraceRecordingRun:
    """A picklable Monte Carlo run function that also saves each run's disagreement trace.

    Calls :func:`drake_consensus.simulation.simulate` and writes
    ``<directory>/seed_<seed>.npz`` with ``times`` [s], ``rotation`` (max geodesic disagreement,
    rad) and ``translation`` (m), so the campaign can be judged at other horizons afterwards
    (the counts at :data:`SENSITIVITY_HORIZONS`). Its ``repr`` leaves the directory out, so a
    store written from one output folder resumes from a moved one.
    """

    directory: str

    # What lets the campaign's ensemble path stand in for __call__ (montecarlo.run_campaign):
    # the warnings simulate_quietly drops, and record_trace for the trace of each run.
    ignored_warnings: ClassVar[tuple] = (ScenarioWarning,)

    def __call__(self, scenario):
        result = simulate_quietly(scenario)
        trace = trace_from_result(result)
        self.record_trace(scenario, trace)
        return trace

    def record_trace(self, scenario, trace) -> None:
        """Write ``trace`` (a ``DisagreementTrace``) as ``<directory>/seed_<seed>.npz``."""
        path = Path(self.directory) / f"seed_{int(scenario.seed)}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_suffix(".tmp.npz")
        np.savez_compressed(
            temporary, times=trace.times, rotation=trace.rotation, translation=trace.translation
        )
        os.replace(temporary, path)

    def __repr__(self) -> str:
        return "drake_consensus.experiments.TraceRecordingRun()"


def _campaign(
    name: str,
    folder: Path,
    *,
    runs: int,
    workers: int,
    criterion=None,
    overrides=None,
    diagrams_dir=None,
    progress: bool = False,
):
    """Run (or resume) the campaign of ``diagrams/<name>.yaml``; returns summary, traces."""
    scenario = load_experiment_scenario(name, overrides, diagrams_dir)
    trace_dir = folder / f"{name}_traces"
    summary, traces = run_stored_campaign(
        scenario,
        name,
        folder,
        runs=runs,
        workers=workers,
        criterion=SuccessCriterion() if criterion is None else criterion,
        run_function=TraceRecordingRun(str(trace_dir)),
        trace_dir=trace_dir,
        progress=progress,
    )
    return scenario, summary, traces


# --------------------------------------------------------------------------------------------
# Monte Carlo (Sec. 5.1)

STALLED_CLASSES = ("stalled_antipodal", "stalled", "slow", "other")
"""Failure classes of runs that end near an equilibrium, classified by linearization."""


def _classify_stalled(scenario, summary, path: Path) -> dict:
    """Linearize at the end state of every stalled run (``analysis.classify_end_states``).

    Writes the per-run results to ``path`` (JSON) and returns the counts: ``stalled_runs``,
    ``stable_equilibria`` (no unstable direction; ``marginal_equilibria`` of them have zero
    eigenvalues, neutral along a set of equilibria) and ``saddles`` (an unstable direction).
    """
    seeds = [
        r.seed for r in summary.records if not r.success and r.failure_class in STALLED_CLASSES
    ]
    results = analysis.classify_end_states(scenario, seeds)
    path.write_text(json.dumps(results, indent=2, default=json_default) + "\n")
    return dict(
        stalled_runs=len(results),
        stable_equilibria=sum(r["equilibrium"] == "stable" for r in results),
        marginal_equilibria=sum(r["verdict"] == "marginal" for r in results),
        saddles=sum(r["equilibrium"] == "saddle" for r in results),
    )


def _run_montecarlo(kind: str, output_dir, quick, workers, diagrams_dir, runs, progress):
    folder = Path(output_dir) / f"montecarlo_{kind}"
    what = "Haar on SO(3)" if kind == "haar" else "uniform on B_{pi/2}(I)"
    report = ExperimentReport(
        f"montecarlo_{kind}",
        f"Sec. 5.1 Monte Carlo, laws (9), (10), initial rotations {what}",
    )
    runs = runs if runs is not None else (QUICK_RUNS if quick else 1000)
    criterion = SuccessCriterion()
    curves = {}
    report.details["criterion"] = criterion.to_dict()
    report.details["horizons"] = [MONTE_CARLO_EARLY_HORIZON, MONTE_CARLO_HORIZON]
    for law in ("first_absolute", "first_relative"):
        key = f"montecarlo_{kind}_{law}"
        scenario, summary, (times, rotation, translation, indices) = _campaign(
            key,
            folder,
            runs=runs,
            workers=workers,
            criterion=criterion,
            overrides={"horizon": MONTE_CARLO_HORIZON},
            diagrams_dir=diagrams_dir,
            progress=progress,
        )
        early = counts_at(times, rotation, translation, criterion, MONTE_CARLO_EARLY_HORIZON)
        by_horizon = {
            f"{h:g}": counts_at(times, rotation, translation, criterion, h)
            for h in SENSITIVITY_HORIZONS
            if times.size and h <= times[-1] + 1e-9
        }
        equilibria = _classify_stalled(scenario, summary, folder / f"{key}_equilibria.json")
        note = (
            f"at t = {MONTE_CARLO_EARLY_HORIZON:g} s: {early}/{len(indices)}; "
            f"criterion: disagreements < {criterion.rotation_tolerance:g} rad and "
            f"{criterion.translation_tolerance:g} m at t = {scenario.horizon:g} s"
        )
        if equilibria["stalled_runs"]:
            note += (
                f"; linearized at the end states of the {equilibria['stalled_runs']} stalled "
                f"runs: {equilibria['stable_equilibria']} stable non-consensus equilibria "
                f"({equilibria['marginal_equilibria']} marginal: zero eigenvalues along a set "
                f"of equilibria), {equilibria['saddles']} saddles"
            )
        add_campaign_row(
            report, f"{LAW_LABEL[law]}: runs reaching consensus", summary, PAPER[key], note
        )
        report.rows[-1]["values"]["successes_early_horizon"] = early
        report.rows[-1]["values"]["early_horizon"] = MONTE_CARLO_EARLY_HORIZON
        report.rows[-1]["values"]["successes_by_horizon"] = by_horizon
        report.rows[-1]["values"]["traced_runs"] = len(indices)
        report.rows[-1]["values"]["stalled_equilibria"] = equilibria
        report.files += [folder / f"{key}.jsonl", folder / f"{key}_summary.json"]
        report.files.append(folder / f"{key}_equilibria.json")
        if len(indices):
            report.files.append(folder / f"{key}_traces.npz")
        report.files.append(summary.plot(folder / f"{key}_histograms.png"))
        curves[LAW_LABEL[law]] = (times, rotation, translation)
        report.details[key] = summary.to_dict()
    figure = plot_campaign_evolution(
        curves,
        criterion.rotation_tolerance,
        title=(
            "Monte Carlo, initial rotations "
            + ("Haar on SO(3)" if kind == "haar" else r"uniform on $B_{\pi/2}(I)$")
            + ": evolution of the disagreement"
        ),
    )
    report.files.append(save_figure(figure, folder / f"montecarlo_{kind}_evolution.png"))
    return report


def run_montecarlo_haar(
    output_dir, *, quick=False, workers=2, diagrams_dir=None, runs=None, progress=False
):
    """Sec. 5.1: 1000 runs each of laws (9), (10) from Haar initial rotations (paper: 909, 910).

    ``runs`` overrides the number of runs (default 1000, quick :data:`QUICK_RUNS`). Writes the
    stores, summaries, traces, histograms and ``montecarlo_haar_evolution.png`` (fraction of
    runs at consensus and disagreement quantiles over time) under ``montecarlo_haar/``.
    """
    return _run_montecarlo("haar", output_dir, quick, workers, diagrams_dir, runs, progress)


def run_montecarlo_ball(
    output_dir, *, quick=False, workers=2, diagrams_dir=None, runs=None, progress=False
):
    """Sec. 5.1: 1000 runs each of laws (9), (10), rotations in B_{pi/2}(I) (paper: 1000 each)."""
    return _run_montecarlo("ball", output_dir, quick, workers, diagrams_dir, runs, progress)


# --------------------------------------------------------------------------------------------
# Sampled, noisy, switching (Sec. 5.1, Fig. 3)


def run_sampled_noisy_switching(
    output_dir, *, quick=False, workers=2, diagrams_dir=None, runs=None, progress=False
):
    """Sec. 5.1: laws (9), (10) sampled at 10 Hz with additive noise 0.1 and switching graphs.

    100 runs each (quick: 10); a run succeeds when both disagreements end below
    :data:`NOISY_TOLERANCE_FACTOR` times the noise magnitude (the noise floor is about 2 times
    it). One run of each law is plotted at the sample times joined by straight lines.
    """
    folder = Path(output_dir) / "sampled_noisy_switching"
    report = ExperimentReport(
        "sampled_noisy_switching",
        "Sec. 5.1: sampling 10 Hz, additive noise 0.1, graphs switching at 10 Hz",
    )
    runs = runs if runs is not None else (10 if quick else 100)
    for law in ("first_absolute", "first_relative"):
        key = f"sampled_noisy_switching_{law}"
        base = load_experiment_scenario(key, diagrams_dir=diagrams_dir)
        tolerance = NOISY_TOLERANCE_FACTOR * max(
            base.measurement.magnitude, base.measurement.translation_magnitude
        )
        criterion = SuccessCriterion(rotation_tolerance=tolerance, translation_tolerance=tolerance)
        report.details[f"{key}_criterion"] = criterion.to_dict()
        scenario, summary, _ = _campaign(
            key,
            folder,
            runs=runs,
            workers=workers,
            criterion=criterion,
            overrides={"form": "swarm"},
            diagrams_dir=diagrams_dir,
            progress=progress,
        )
        stats = summary.to_dict()["statistics"]["final_rotation_disagreement"]
        add_campaign_row(
            report,
            f"{LAW_LABEL[law]}: runs reaching consensus (to the noise floor)",
            summary,
            PAPER[key],
            f"tolerance {tolerance:g} rad and m at t = {scenario.horizon:g} s; final rotation "
            f"disagreement median {fmt(stats['median'])}, max {fmt(stats['max'])} rad",
        )
        report.files += [folder / f"{key}.jsonl", folder / f"{key}_summary.json"]
        result = simulate_quietly(base)  # the plotted run: the scenario file's own seed
        report.files.append(result.save(folder / f"{key}_example.npz"))
        figure = plot_sampled(
            result, title=f"{LAW_LABEL[law]}: sampled 10 Hz, additive noise 0.1, switching 10 Hz"
        )
        report.files.insert(0, save_figure(figure, folder / f"{key}.png"))
    return report


# --------------------------------------------------------------------------------------------
# reproduce

EXPERIMENTS: dict[str, Callable[..., ExperimentReport]] = {
    "fig1": run_fig1,
    "montecarlo_haar": run_montecarlo_haar,
    "montecarlo_ball": run_montecarlo_ball,
    "sampled_noisy_switching": run_sampled_noisy_switching,
    "fig2": run_fig2,
    "counterexample": run_counterexample,
    "exponential_rate": run_exponential_rate,
    "dynamic": run_dynamic,
    "linearization": run_linearization,
}
"""The experiments by name, in the order :func:`reproduce` runs them."""

_CAMPAIGN_EXPERIMENTS = ("montecarlo_haar", "montecarlo_ball", "sampled_noisy_switching")
"""The experiments that run Monte Carlo campaigns (they take ``progress=``)."""


def _check_only(only) -> list[str]:
    if only is None:
        return list(EXPERIMENTS)
    if isinstance(only, str):
        only = [only]
    names = list(only)
    unknown = [name for name in names if name not in EXPERIMENTS]
    if unknown:
        raise ValueError(
            f"only: unknown experiment(s) {unknown}; expected names in {list(EXPERIMENTS)}"
        )
    return [name for name in EXPERIMENTS if name in names]


def reproduce(
    output_dir="results",
    quick: bool = False,
    workers: int = 2,
    only=None,
    *,
    diagrams_dir=None,
    echo: bool = True,
) -> dict[str, Any]:
    """Run the paper's experiments and write figures, data and the results table.

    Args:
        output_dir: folder for everything (one sub-folder per experiment).
        quick: reduced sizes (:data:`QUICK_RUNS` Monte Carlo runs, shorter dynamic runs).
        workers: worker processes for the Monte Carlo campaigns (>= 1).
        only: names of :data:`EXPERIMENTS` to run (default all).
        diagrams_dir: folder of the scenario files (see :func:`diagram_path`).
        echo: print progress and the table.

    Writes ``results.md`` (the table, ours next to the paper's, and the timings) and
    ``results.json`` (rows with raw numbers, files, timings, details). Campaign stores resume:
    re-running after an interruption only does the missing runs.

    Returns:
        The content of ``results.json`` as a dict.
    """
    workers = check_count(workers, "workers")
    names = _check_only(only)
    output = Path(output_dir)
    output.mkdir(parents=True, exist_ok=True)
    reports = []
    start = time.perf_counter()
    for name in names:
        if echo:
            print(f"reproduce: running {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        # The campaigns show a progress bar per campaign (runs, successes, time left).
        extra = {"progress": True} if echo and name in _CAMPAIGN_EXPERIMENTS else {}
        report = EXPERIMENTS[name](
            output, quick=quick, workers=int(workers), diagrams_dir=diagrams_dir, **extra
        )
        report.seconds = time.perf_counter() - t0
        reports.append(report)
        if echo:
            print(f"reproduce: {name} done in {report.seconds:.1f} s", file=sys.stderr, flush=True)
    total = time.perf_counter() - start
    table = table_markdown(reports)
    mode = "quick" if quick else "full"
    markdown = "\n".join(
        [
            "# Reproduction of Thunberg, Goncalves & Hu, consensus and formation on SE(3)",
            "",
            f"Mode: {mode}; workers: {workers}; experiments: {', '.join(names)}.",
            "",
            "Monte Carlo success criterion: max geodesic disagreement of the R~_i < 1e-3 rad and "
            "translation disagreement < 1e-3 m at the horizon "
            f"({MONTE_CARLO_HORIZON:g} s; counts at {MONTE_CARLO_EARLY_HORIZON:g} s in the "
            f"notes); with noise, tolerances {NOISY_TOLERANCE_FACTOR:g} x the noise magnitude.",
            "",
            table,
            "",
            "## Timings",
            "",
            timings_markdown(reports, total),
            "",
        ]
    )
    (output / "results.md").write_text(markdown)
    payload = {
        "mode": mode,
        "workers": int(workers),
        "experiments": [report.to_dict() for report in reports],
        "timings_s": {report.name: report.seconds for report in reports},
        "total_s": total,
        "versions": versions(),
    }
    (output / "results.json").write_text(json.dumps(payload, indent=2, default=json_default) + "\n")
    if echo:
        print(table)
        print(f"\nwrote {output / 'results.md'} and {output / 'results.json'} ({total:.1f} s)")
    return payload
