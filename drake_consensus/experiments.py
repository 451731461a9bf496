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
  asymptotic rate of the disagreement against the linearisation ``-g'(0) (L kron I)`` (rate
  ``g'(0) min Re lambda_2(L)``) and against the proof's bound ``alpha k``.
- ``dynamic``: Sec. 7 (Fig. 5): torque laws (18)+(20) and (19)+(20), ``k_i = 3``, "sin".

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
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "EXPERIMENTS",
    "MONTE_CARLO_EARLY_HORIZON",
    "MONTE_CARLO_HORIZON",
    "NOISY_TOLERANCE_FACTOR",
    "PAPER",
    "ExperimentReport",
    "TraceRecordingRun",
    "add_reproduce_arguments",
    "diagram_path",
    "measure_decay_rate",
    "reproduce",
    "reproduce_command",
    "run_counterexample",
    "run_dynamic",
    "run_exponential_rate",
    "run_fig1",
    "run_fig2",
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

_LAW_LABEL = {"first_absolute": "law (9)", "first_relative": "law (10)"}


# --------------------------------------------------------------------------------------------
# Reports


@dataclasses.dataclass
class ExperimentReport:
    """What one experiment produced.

    Attributes:
        name: the experiment's key in :data:`EXPERIMENTS`.
        title: one line.
        rows: table rows, dicts with ``quantity``, ``ours``, ``paper``, ``interval`` (95 %
            binomial interval as text, or ""), ``note``; ``values`` holds the raw numbers.
        files: figures and data written, relative to nothing (absolute or as given).
        seconds: wall time.
        details: JSON-serialisable extras (criteria, horizons, rates, ...).
    """

    name: str
    title: str
    rows: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    files: list[Path] = dataclasses.field(default_factory=list)
    seconds: float = 0.0
    details: dict[str, Any] = dataclasses.field(default_factory=dict)

    def add_row(self, quantity, ours, paper="", interval="", note="", **values) -> None:
        self.rows.append(
            {
                "quantity": str(quantity),
                "ours": str(ours),
                "paper": str(paper),
                "interval": str(interval),
                "note": str(note),
                "values": values,
            }
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "rows": self.rows,
            "files": [str(f) for f in self.files],
            "seconds": self.seconds,
            "details": self.details,
        }


# --------------------------------------------------------------------------------------------
# Helpers


def diagram_path(name: str, diagrams_dir=None) -> Path:
    """Path of the scenario ``diagrams/<name>.yaml``.

    The folder is ``diagrams_dir``, else ``$DRAKE_CONSENSUS_DIAGRAMS``, else the repository's
    ``diagrams/`` next to the package. Raises ``ValueError`` naming the path when missing.
    """
    if diagrams_dir is None:
        diagrams_dir = os.environ.get("DRAKE_CONSENSUS_DIAGRAMS") or (
            Path(__file__).resolve().parents[1] / "diagrams"
        )
    path = Path(diagrams_dir) / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(
            f"scenario file {str(path)!r} not found (expected diagrams/{name}.yaml; set "
            "DRAKE_CONSENSUS_DIAGRAMS to the folder holding the scenario files)"
        )
    return path


def _load(name: str, overrides=None, diagrams_dir=None):
    from .scenario import load_scenario

    return load_scenario(diagram_path(name, diagrams_dir), overrides)


def _simulate(scenario):
    from .scenario import ScenarioWarning
    from .simulation import simulate

    with warnings.catch_warnings():
        # the paper's experiments start outside the propositions' regions on purpose
        warnings.simplefilter("ignore", ScenarioWarning)
        return simulate(scenario)


def _figure(rows: int, cols: int, width: float, height: float):
    """A matplotlib Figure on the Agg canvas (no pyplot: safe headless and in workers)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, cols, squeeze=False)
    return figure, axes


def _save(figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    return path


def _agent_lines(ax, times, values, first: int = 1, **kwargs) -> None:
    """One line per agent ``i >= first`` of ``values (m, n)``, labelled with the paper's index."""
    for i in range(first, values.shape[1]):
        ax.plot(times, values[:, i], label=f"i = {i + 1}", **kwargs)


def _fmt(x: float, digits: int = 3) -> str:
    if x is None or not np.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def measure_decay_rate(times, values, upper: float = 1e-2, lower: float = 1e-7) -> float:
    """Exponential rate ``-d log(values)/dt``, least squares where ``lower < values < upper``.

    Used for the asymptotic rate of a disagreement that decays like ``c exp(-rate t)``; a
    negative result is a growth rate. Raises ``ValueError`` when fewer than 3 samples fall in
    the window (widen it or lengthen the horizon).
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.shape != values.shape or times.ndim != 1:
        raise ValueError(
            f"times and values must be 1-D of equal shape, got {times.shape} and {values.shape}"
        )
    if not 0 < lower < upper:
        raise ValueError(f"need 0 < lower < upper, got lower={lower!r}, upper={upper!r}")
    mask = np.isfinite(values) & (values > lower) & (values < upper)
    if mask.sum() < 3:
        raise ValueError(
            f"only {int(mask.sum())} samples in the window ({lower:g}, {upper:g}); values span "
            f"[{np.nanmin(values):.3g}, {np.nanmax(values):.3g}]"
        )
    slope = np.polyfit(times[mask], np.log(values[mask]), 1)[0]
    return float(-slope)


# --------------------------------------------------------------------------------------------
# Monte Carlo plumbing


@dataclasses.dataclass(frozen=True)
class TraceRecordingRun:
    """A picklable Monte Carlo run function that also saves each run's disagreement trace.

    Calls :func:`drake_consensus.simulation.simulate` and writes
    ``<directory>/seed_<seed>.npz`` with ``times`` [s], ``rotation`` (max geodesic disagreement,
    rad) and ``translation`` (m), so the campaign can be judged at other horizons afterwards
    (:func:`_counts_at`). Its ``repr`` leaves the directory out, so a store written from one
    output folder resumes from a moved one.
    """

    directory: str

    def __call__(self, scenario):
        result = _simulate(scenario)
        rotation = result.max_geodesic_disagreement()
        translation = result.translation_disagreement()
        path = Path(self.directory) / f"seed_{int(scenario.seed)}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_suffix(".tmp.npz")
        np.savez_compressed(
            temporary, times=result.times, rotation=rotation, translation=translation
        )
        os.replace(temporary, path)
        from .montecarlo import DisagreementTrace

        return DisagreementTrace(result.times, rotation, translation)

    def __repr__(self) -> str:
        return "drake_consensus.experiments.TraceRecordingRun()"


def _load_traces(directory: Path, records) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """Stack the stored traces of ``records``: times (m,), rotation and translation (N, m)."""
    times, rotation, translation, indices = None, [], [], []
    for record in records:
        path = directory / f"seed_{record.seed}.npz"
        if not path.is_file():
            continue
        with np.load(path) as data:
            if times is None:
                times = data["times"]
            if data["times"].shape != times.shape:
                continue
            rotation.append(data["rotation"])
            translation.append(data["translation"])
            indices.append(record.run_index)
    if times is None:
        return np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0)), []
    return times, np.array(rotation), np.array(translation), indices


def _counts_at(times, rotation, translation, criterion, horizon) -> int:
    """Successes when every stored run is judged at ``horizon`` (the traces cut there)."""
    from .montecarlo import DisagreementTrace, classify_run

    keep = times <= horizon * (1 + 1e-9)
    return sum(
        classify_run(DisagreementTrace(times[keep], r[keep], d[keep]), criterion)[0]
        for r, d in zip(rotation, translation, strict=True)
    )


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
    from .montecarlo import SuccessCriterion, run_campaign

    scenario = _load(name, overrides, diagrams_dir)
    criterion = SuccessCriterion() if criterion is None else criterion
    trace_dir = folder / f"{name}_traces"
    summary = run_campaign(
        scenario,
        runs=runs,
        workers=workers,
        store=folder / f"{name}.jsonl",
        run_function=TraceRecordingRun(str(trace_dir)),
        criterion=criterion,
        on_error="record",
        progress=progress,
    )
    times, rotation, translation, indices = _load_traces(trace_dir, summary.records)
    if len(indices):
        np.savez_compressed(
            folder / f"{name}_traces.npz",
            times=times,
            rotation=rotation,
            translation=translation,
            run_index=np.asarray(indices),
        )
    (folder / f"{name}_summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
    return scenario, summary, (times, rotation, translation, indices)


def _interval_text(summary) -> str:
    low, high = summary.success_interval("clopper-pearson")
    return f"[{100 * low:.1f} %, {100 * high:.1f} %]"


def _paper_text(key: str) -> str:
    paper = PAPER[key]
    return f"{paper['successes']}/{paper['runs']}"


def _campaign_row(report, key, label, summary, extra_note="") -> None:
    paper = PAPER[key]
    rate = paper["successes"] / paper["runs"]
    low, high = summary.success_interval("clopper-pearson")
    wilson = summary.success_interval("wilson")
    inside = low <= rate <= high
    failures = ", ".join(f"{k} {v}" for k, v in summary.failure_counts.items()) or "none"
    note = f"paper's rate {'inside' if inside else 'OUTSIDE'} our 95 % CI; failures: {failures}"
    if extra_note:
        note += f"; {extra_note}"
    report.add_row(
        label,
        f"{summary.num_successes}/{summary.num_runs}",
        _paper_text(key),
        _interval_text(summary),
        note,
        successes=summary.num_successes,
        runs=summary.num_runs,
        paper_successes=paper["successes"],
        paper_runs=paper["runs"],
        clopper_pearson=[low, high],
        wilson=list(wilson),
        paper_rate_inside_interval=bool(inside),
        failure_counts=summary.failure_counts,
    )


# --------------------------------------------------------------------------------------------
# Fig. 1


def run_fig1(output_dir, *, quick: bool = False, workers: int = 1, diagrams_dir=None):
    """Fig. 1: laws (9) and (10) from the same initial conditions, formation vs consensus.

    Writes ``fig1/fig1_first_absolute.png`` (the paper's four upper panels) and
    ``fig1/fig1_first_relative.png`` (the four lower ones), drawn by
    :func:`plotting.plot_formation_vs_consensus`, and the two results as ``.npz``.
    """
    del quick, workers  # two short simulations either way
    from .plotting import plot_formation_vs_consensus, save_figure

    folder = Path(output_dir) / "fig1"
    report = ExperimentReport("fig1", "Fig. 1: formation under the first laws (9), (10)")
    for law in ("first_absolute", "first_relative"):
        scenario = _load(f"fig1_{law}", diagrams_dir=diagrams_dir)
        result = _simulate(scenario)
        figure = plot_formation_vs_consensus(
            result, title=f"Fig. 1, {_LAW_LABEL[law]}: consensus of G~ is the formation of G"
        )
        report.files.append(save_figure(figure, folder / f"fig1_{law}.png"))
        report.files.append(result.save(folder / f"fig1_{law}.npz"))
        final_consensus = float(result.consensus_error()[-1].max())
        final_formation = float(result.formation_error()[-1])
        final_pose_gap = float(result.pose_error()[-1].max())
        report.add_row(
            f"{_LAW_LABEL[law]}: max ||G~_i - G~_1||_F at t = {result.times[-1]:g} s",
            _fmt(final_consensus),
            "-> 0 (converges)",
            note=(
                f"formation error max ||G_i^-1 G_j - G_i*^-1 G_j*||_F = {_fmt(final_formation)}; "
                f"||G_i - G_1||_F stays O(1) (max {_fmt(final_pose_gap)})"
            ),
            consensus_error=final_consensus,
            formation_error=final_formation,
        )
    return report


# --------------------------------------------------------------------------------------------
# Monte Carlo (Sec. 5.1)


def _evolution_figure(title, curves, path: Path, tolerance: float) -> Path:
    """Fraction of runs below ``tolerance`` vs time, and percentiles of the disagreement."""
    figure, axes = _figure(1, 2, 12, 4.2)
    left, right = axes[0]
    for k, (label, (times, rotation, translation)) in enumerate(curves.items()):
        if rotation.size == 0:
            continue
        color = f"C{k}"
        converged = (rotation < tolerance) & (translation < tolerance)
        left.plot(times, converged.mean(axis=0), color=color, label=label)
        for q, style in ((50, "-"), (90, "--"), (99, ":")):
            right.semilogy(
                times,
                np.maximum(np.percentile(rotation, q, axis=0), 1e-16),
                style,
                color=color,
                label=f"{label}, {q} % quantile",
            )
    left.set_xlabel("t (s)")
    left.set_ylabel(f"fraction of runs with both disagreements < {tolerance:g}")
    left.legend(fontsize=8)
    right.set_xlabel("t (s)")
    right.set_ylabel(r"max geodesic disagreement of $\tilde R_i$ (rad)")
    right.legend(fontsize=7)
    figure.suptitle(title)
    return _save(figure, path)


def _run_montecarlo(kind: str, output_dir, quick, workers, diagrams_dir, runs, progress):
    from .montecarlo import SuccessCriterion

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
        early = _counts_at(times, rotation, translation, criterion, MONTE_CARLO_EARLY_HORIZON)
        by_horizon = {
            f"{h:g}": _counts_at(times, rotation, translation, criterion, h)
            for h in SENSITIVITY_HORIZONS
            if times.size and h <= times[-1] + 1e-9
        }
        note = (
            f"at t = {MONTE_CARLO_EARLY_HORIZON:g} s: {early}/{len(indices)}; "
            f"criterion: disagreements < {criterion.rotation_tolerance:g} rad and "
            f"{criterion.translation_tolerance:g} m at t = {scenario.horizon:g} s"
        )
        _campaign_row(report, key, f"{_LAW_LABEL[law]}: runs reaching consensus", summary, note)
        report.rows[-1]["values"]["successes_early_horizon"] = early
        report.rows[-1]["values"]["early_horizon"] = MONTE_CARLO_EARLY_HORIZON
        report.rows[-1]["values"]["successes_by_horizon"] = by_horizon
        report.rows[-1]["values"]["traced_runs"] = len(indices)
        report.files += [folder / f"{key}.jsonl", folder / f"{key}_summary.json"]
        if len(indices):
            report.files.append(folder / f"{key}_traces.npz")
        report.files.append(summary.plot(folder / f"{key}_histograms.png"))
        curves[_LAW_LABEL[law]] = (times, rotation, translation)
        report.details[key] = summary.to_dict()
    report.files.append(
        _evolution_figure(
            f"Monte Carlo, initial rotations {what}: evolution of the disagreement",
            curves,
            folder / f"montecarlo_{kind}_evolution.png",
            criterion.rotation_tolerance,
        )
    )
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
    from .montecarlo import SuccessCriterion

    folder = Path(output_dir) / "sampled_noisy_switching"
    report = ExperimentReport(
        "sampled_noisy_switching",
        "Sec. 5.1: sampling 10 Hz, additive noise 0.1, graphs switching at 10 Hz",
    )
    runs = runs if runs is not None else (10 if quick else 100)
    from .plotting import plot_sampled, save_figure

    for law in ("first_absolute", "first_relative"):
        key = f"sampled_noisy_switching_{law}"
        base = _load(key, diagrams_dir=diagrams_dir)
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
        _campaign_row(
            report,
            key,
            f"{_LAW_LABEL[law]}: runs reaching consensus (to the noise floor)",
            summary,
            f"tolerance {tolerance:g} rad and m at t = {scenario.horizon:g} s; final rotation "
            f"disagreement median {_fmt(stats['median'])}, max {_fmt(stats['max'])} rad",
        )
        report.files += [folder / f"{key}.jsonl", folder / f"{key}_summary.json"]
        result = _simulate(base)  # the plotted run: the scenario file's own seed
        report.files.append(result.save(folder / f"{key}_example.npz"))
        figure = plot_sampled(
            result, title=f"{_LAW_LABEL[law]}: sampled 10 Hz, additive noise 0.1, switching 10 Hz"
        )
        report.files.insert(0, save_figure(figure, folder / f"{key}.png"))
    return report


# --------------------------------------------------------------------------------------------
# Fig. 2


def run_fig2(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Fig. 2: laws (11) (left) and (12) (right) with "sin", ``||R_i - R_1||_F`` over time.

    Same initial rotations and graph for both; drawn by :func:`plotting.plot_rotation_errors`.
    """
    del quick, workers
    from .plotting import plot_rotation_errors, save_figure

    folder = Path(output_dir) / "fig2"
    report = ExperimentReport("fig2", "Fig. 2: laws (11), (12) with y = (R - R^T)^vee")
    results, titles = [], []
    for name, label in (
        ("fig2_second_absolute_sin", "law (11)"),
        ("fig2_second_relative_sin", "law (12)"),
    ):
        result = _simulate(_load(name, diagrams_dir=diagrams_dir))
        report.files.append(result.save(folder / f"{name}.npz"))
        results.append(result)
        titles.append(f"{label}, y = (R - R^T)^vee")
        final = float(result.max_geodesic_disagreement()[-1])
        initial_radius = float(result.max_angle()[0])
        report.add_row(
            f"{label}: max geodesic disagreement at t = {result.times[-1]:g} s (rad)",
            _fmt(final),
            "-> 0 (converges)",
            note=f"initial rotations within {initial_radius:.3g} rad of I",
            final_disagreement=final,
        )
    figure = plot_rotation_errors(
        results, titles, suptitle="Fig. 2: convergence to consensus, same initial rotations"
    )
    report.files.insert(0, save_figure(figure, folder / "fig2.png"))
    return report


# --------------------------------------------------------------------------------------------
# Counterexample (Sec. 6.2)


def _laplacian_real_parts(A) -> np.ndarray:
    from .graphs import laplacian

    return np.sort(np.linalg.eigvals(laplacian(A)).real)


def run_counterexample(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Sec. 6.2: on the counterexample's data law (13) diverges and law (14) converges.

    With ``R_i = diag(-1, -1, 1)`` constant and planar translations the closed loops are linear:
    ``dT/dt = +(L kron I) T`` under (13) and ``-(L kron I) T`` under (14). Each simulation is
    compared with that closed form ``T(t) = expm(+-L t) T(0)`` (largest error relative to
    ``max |T(t)|``), and the growth/decay rate fitted over the second half of the horizon is
    reported next to ``max Re eig(L)`` / the smallest non-zero ``Re eig(L)`` (the asymptotic
    rates; a finite window mixes in the other modes).
    """
    del quick, workers
    from scipy.linalg import expm

    from .graphs import laplacian

    folder = Path(output_dir) / "counterexample"
    report = ExperimentReport("counterexample", "Sec. 6.2: translation law (13) vs (14)")
    figure, axes = _figure(1, 1, 7, 4.2)
    ax = axes[0][0]
    for name, label, sign in (
        ("counterexample_translation_absolute", "law (13)", +1.0),
        ("counterexample_translation_relative", "law (14)", -1.0),
    ):
        result = _simulate(_load(name, diagrams_dir=diagrams_dir))
        report.files.append(result.save(folder / f"{name}.npz"))
        d = result.translation_disagreement()
        t = result.times
        ax.semilogy(t, d, label=label)
        L = laplacian(result.adjacency)
        T = result.poses[:, :, :3, 3]
        exact = np.stack([expm(sign * L * tk) @ T[0] for tk in t])
        scale = np.linalg.norm(exact, axis=-1).max(axis=1)
        closed_form_error = float((np.linalg.norm(T - exact, axis=-1).max(axis=1) / scale).max())
        real = _laplacian_real_parts(result.adjacency)
        tail = t >= 0.5 * t[-1]
        rate = sign * float(np.polyfit(t[tail], np.log(d[tail]), 1)[0])
        if sign > 0:
            predicted = float(real[-1])
            text = "diverges; growth rate over the 2nd half {} (asymptotically max Re eig(L) = {})"
            paper = "unstable: dT/dt = +(L kron I) T"
        else:
            predicted = float(real[real > 1e-9][0])
            text = "converges; decay rate over the 2nd half {} (asymptotically lambda_2 = {})"
            paper = "converges: dT/dt = -(L kron I) T"
        report.add_row(
            f"{label}: translation disagreement at t = {t[-1]:g} s (m)",
            _fmt(float(d[-1])),
            paper,
            note=text.format(_fmt(rate, 4), _fmt(predicted, 4))
            + f"; matches expm({'+' if sign > 0 else '-'}L t) T(0) to {closed_form_error:.1e}",
            initial=float(d[0]),
            final=float(d[-1]),
            rate=rate,
            predicted_rate=predicted,
            closed_form_error=closed_form_error,
        )
    ax.set_xlabel("t (s)")
    ax.set_ylabel(r"$\max_{ij} \|T_i - T_j\|$ (m)")
    ax.set_title(r"$R_i = \mathrm{diag}(-1, -1, 1)$, planar translations, directed cycle")
    ax.legend()
    report.files.insert(0, _save(figure, folder / "counterexample.png"))
    return report


# --------------------------------------------------------------------------------------------
# Exponential rate (Proposition "exponential")

_RATE_SCENARIO = """
name: exponential_rate
description: "law (12) on a complete graph: measured rate vs -g'(0) (L kron I) and alpha k"
num_agents: 5
seed: 0
form: swarm
horizon: 4.0
log_period: 0.01
initial: {rotations: ball, max_angle: 0.7, translations: zero}
law: {kind: second, rotation: relative, translation: none, representation: sin}
graph: {kind: fixed}
integrator: {scheme: runge_kutta5, accuracy: 1.0e-12, max_step: 0.01}
"""


def _linear_prediction_error(result, A, g0: float, start: float, stop: float) -> float:
    """Largest relative error of the linearisation ``x' = -g'(0) (L kron I) x`` at consensus.

    From the first sample where the max geodesic disagreement is below ``start``, the
    tangent vectors ``x_i = Log(R_1^T R_i)`` are propagated with ``expm(-g'(0) L t)`` and their
    max pairwise distance compared with the simulated max geodesic disagreement at every later
    sample down to ``stop``.
    """
    from scipy.linalg import expm

    from .graphs import laplacian
    from .lie import so3_log

    d = result.max_geodesic_disagreement()
    t = result.times
    first = int(np.flatnonzero(d < start)[0])
    R = result.formation_coordinates()[first, :, :3, :3]
    x = so3_log(np.swapaxes(R[:1], -1, -2) @ R, check=False)  # (n, 3)
    L = laplacian(A)
    i, j = np.triu_indices(A.shape[0], k=1)
    errors = []
    for k in range(first, t.size):
        if d[k] < stop:
            break
        xk = expm(-g0 * L * (t[k] - t[first])) @ x
        predicted = np.linalg.norm(xk[i] - xk[j], axis=-1).max()
        errors.append(abs(predicted - d[k]) / d[k])
    return float(max(errors))


def run_exponential_rate(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Proposition "exponential": law (12) on complete graphs (every pair linked).

    For random complete graphs (weights uniform in [1, 2], self-loops 1) and initial rotations
    in ``B_{0.7}(I)`` (``q < r/2 = pi/4`` for "sin" and axis-angle), measures the asymptotic
    exponential rate of the max geodesic disagreement (fit where it is in (1e-8, 1e-3)) and
    compares it with the linearisation at consensus, ``d x/dt = -g'(0) (L kron I) x``, whose
    disagreement decays at ``g'(0) min Re lambda(L) \\ {0}``, and with the proof's bound:
    ``D+ V <= -alpha k V`` for ``V = max |x_kl|^2``, i.e. the disagreement decays at least at
    ``alpha k / 2`` with ``alpha = min a_kl`` and ``k = min g(theta)/theta`` over the angles met.
    """
    del workers, diagrams_dir
    from .representations import get_representation
    from .scenario import load_scenario

    folder = Path(output_dir) / "exponential_rate"
    report = ExperimentReport(
        "exponential_rate", "Proposition (exponential rate): law (12) on complete graphs"
    )
    rng = np.random.default_rng(12)
    cases = []
    graphs_per_rep = 2 if quick else 4
    figure, axes = _figure(1, 2, 12, 4.2)
    records = []
    for column, representation in enumerate(("sin", "axis_angle")):
        rep = get_representation(representation)
        ax = axes[0][column]
        for k in range(graphs_per_rep):
            n = 5
            A = rng.uniform(1.0, 2.0, size=(n, n))
            np.fill_diagonal(A, 1.0)
            if k == 0:
                A = np.ones((n, n))  # the unweighted complete graph: L = n I - 1 1^T
            scenario = load_scenario(
                _RATE_SCENARIO,
                {
                    "seed": 100 + k,
                    "graph.adjacency": A,
                    "law.representation": representation,
                    "name": f"exponential_rate_{representation}_{k}",
                },
            )
            result = _simulate(scenario)
            d = result.max_geodesic_disagreement()
            t = result.times
            measured = measure_decay_rate(t, d, upper=1e-3, lower=1e-8)
            real = _laplacian_real_parts(A)
            lam2 = float(real[real > 1e-9][0])
            g0 = float(rep.g_prime(np.array(0.0)))
            linear = g0 * lam2
            prediction_error = _linear_prediction_error(result, A, g0, start=1e-3, stop=1e-8)
            alpha = float(A[~np.eye(n, dtype=bool)].min())
            theta0 = float(d[0])
            k_bound = float(rep.g_over_theta(np.array(theta0)))
            bound = alpha * k_bound / 2
            # average rate from t = 0 to the first time below 1e-6: must respect the bound
            below = np.flatnonzero(d < 1e-6)
            average = float(np.log(d[0] / d[below[0]]) / t[below[0]]) if below.size else math.nan
            records.append(
                dict(
                    representation=representation,
                    graph=k,
                    measured_rate=measured,
                    linearisation_rate=linear,
                    relative_difference=abs(measured - linear) / linear,
                    average_rate=average,
                    bound_rate=bound,
                    alpha=alpha,
                    k=k_bound,
                    g_prime_0=g0,
                    lambda_2=lam2,
                    lambda_max=float(real[-1]),
                    linear_prediction_error=prediction_error,
                    initial_disagreement=theta0,
                )
            )
            report.files.append(result.save(folder / f"{scenario.name}.npz"))
            ax.semilogy(t, np.maximum(d, 1e-16), label=f"graph {k}: rate {measured:.3g}")
            ax.semilogy(
                t, d[0] * np.exp(-linear * t), ":", color=ax.lines[-1].get_color(), linewidth=1
            )
            cases.append(scenario.name)
        ax.set_ylim(1e-12, 4)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("max geodesic disagreement (rad)")
        ax.set_title(f"law (12), {representation}: dotted exp(-g'(0) lambda_2 t)")
        ax.legend(fontsize=7)
    report.files.insert(0, _save(figure, folder / "exponential_rate.png"))
    report.details["cases"] = records
    (folder / "rates.json").write_text(json.dumps(records, indent=2) + "\n")
    report.files.append(folder / "rates.json")
    for rec in records:
        report.add_row(
            f"law (12), {rec['representation']}, complete graph {rec['graph']}: "
            "asymptotic rate (1/s)",
            _fmt(rec["measured_rate"], 4),
            f">= alpha k / 2 = {_fmt(rec['bound_rate'], 3)}",
            note=(
                f"linearisation g'(0) lambda_2 = {_fmt(rec['linearisation_rate'], 4)} "
                f"(rel. diff. {rec['relative_difference']:.1e}; nonzero Re eig(L) in "
                f"[{_fmt(rec['lambda_2'], 4)}, {_fmt(rec['lambda_max'], 4)}]); "
                "exp(-g'(0) (L kron I) t) from the state at 1e-3 predicts the disagreement to "
                f"{rec['linear_prediction_error']:.1e} (rel.); average rate from t = 0 "
                f"{_fmt(rec['average_rate'], 3)}"
            ),
            **rec,
        )
    return report


# --------------------------------------------------------------------------------------------
# Dynamic level (Sec. 7, Fig. 5)


def run_dynamic(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Sec. 7 (Fig. 5): five rigid bodies, a random QSC graph, (18)+(20) and (19)+(20).

    Scenarios ``diagrams/dynamic_torque_absolute_force.yaml`` and
    ``dynamic_torque_relative_force.yaml`` (same graph and initial conditions): ``k_i = 3`` in
    (19) and (20), ``y_ij = (R_ij - R_ij^T)^vee``. Left panels ``|x_i - x_1|``
    (``x_i = Log(R_i)^vee``, rad), right ``|T_i - T_1|`` (m). Quick mode: 8 s instead of 20 s.
    """
    del workers
    from .lie import so3_log

    folder = Path(output_dir) / "dynamic"
    report = ExperimentReport("dynamic", "Sec. 7: torque laws (18), (19) with force law (20)")
    figure, axes = _figure(2, 2, 12, 7)
    overrides = {"horizon": 8.0} if quick else None
    for row, (rotation, label) in enumerate((("absolute", "(18)+(20)"), ("relative", "(19)+(20)"))):
        scenario = _load(f"dynamic_torque_{rotation}_force", overrides, diagrams_dir)
        result = _simulate(scenario)
        report.files.append(result.save(folder / f"{scenario.name}.npz"))
        R = result.formation_coordinates()[..., :3, :3]
        x = so3_log(R, check=False)
        T = result.formation_coordinates()[..., :3, 3]
        dx = np.linalg.norm(x - x[:, :1], axis=-1)
        dT = np.linalg.norm(T - T[:, :1], axis=-1)
        for column, (values, ylabel) in enumerate(
            ((dx, r"$\|x_i - x_1\|$ (rad)"), (dT, r"$\|T_i - T_1\|$ (m)"))
        ):
            ax = axes[row][column]
            _agent_lines(ax, result.times, values)
            ax.set_xlabel("t (s)")
            ax.set_ylabel(ylabel)
            ax.set_title(f"laws {label}")
            ax.legend(fontsize=7)
        report.add_row(
            f"laws {label}: max |x_i - x_1|, max |T_i - T_1| at t = {result.times[-1]:g} s",
            f"{_fmt(float(dx[-1].max()))} rad, {_fmt(float(dT[-1].max()))} m",
            "-> 0 (converges)",
            note=f"simulated in {result.metadata.get('wall_time_s', math.nan):.1f} s",
            rotation=float(dx[-1].max()),
            translation=float(dT[-1].max()),
        )
    figure.suptitle("Dynamic level: rotations (left) and translations (right)")
    report.files.insert(0, _save(figure, folder / "dynamic.png"))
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
}
"""The experiments by name, in the order :func:`reproduce` runs them."""


def _table_markdown(reports: Sequence[ExperimentReport]) -> str:
    lines = [
        "| experiment | quantity | ours | paper | 95 % CI (Clopper-Pearson) | note |",
        "|---|---|---|---|---|---|",
    ]
    for report in reports:
        for row in report.rows:
            cells = [report.name, row["quantity"], row["ours"], row["paper"], row["interval"]]
            cells.append(row["note"])
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def _timings_markdown(reports, total) -> str:
    lines = ["| experiment | wall time (s) |", "|---|---|"]
    lines += [f"| {r.name} | {r.seconds:.1f} |" for r in reports]
    lines.append(f"| total | {total:.1f} |")
    return "\n".join(lines)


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
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    names = _check_only(only)
    output = Path(output_dir)
    output.mkdir(parents=True, exist_ok=True)
    reports = []
    start = time.perf_counter()
    for name in names:
        if echo:
            print(f"reproduce: running {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        report = EXPERIMENTS[name](
            output, quick=quick, workers=int(workers), diagrams_dir=diagrams_dir
        )
        report.seconds = time.perf_counter() - t0
        reports.append(report)
        if echo:
            print(f"reproduce: {name} done in {report.seconds:.1f} s", file=sys.stderr, flush=True)
    total = time.perf_counter() - start
    table = _table_markdown(reports)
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
            _timings_markdown(reports, total),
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
        "versions": _versions(),
    }
    (output / "results.json").write_text(
        json.dumps(payload, indent=2, default=_json_default) + "\n"
    )
    if echo:
        print(table)
        print(f"\nwrote {output / 'results.md'} and {output / 'results.json'} ({total:.1f} s)")
    return payload


def _json_default(value):
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _versions() -> dict[str, str]:
    import platform
    from importlib import metadata

    versions = {"python": platform.python_version()}
    for name in ("drake", "numpy", "scipy", "matplotlib", "drake_consensus"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


# --------------------------------------------------------------------------------------------
# Command line


def add_reproduce_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``drake-consensus reproduce`` arguments to ``parser``."""
    parser.add_argument(
        "--output", default="results", metavar="DIR", help="output folder (default results/)"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"reduced sizes ({QUICK_RUNS} Monte Carlo runs instead of 1000, 10 instead of 100)",
    )
    parser.add_argument(
        "--workers", type=int, default=2, metavar="K", help="worker processes (default 2)"
    )
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        choices=list(EXPERIMENTS),
        default=None,
        help=f"run only these experiments (of {', '.join(EXPERIMENTS)})",
    )
    return parser


def reproduce_command(args: argparse.Namespace) -> int:
    """``drake-consensus reproduce``: 0 on success, 2 on bad input, 130 when interrupted."""
    try:
        reproduce(args.output, quick=args.quick, workers=args.workers, only=args.only)
    except KeyboardInterrupt:
        print(
            "reproduce: interrupted; finished Monte Carlo runs are kept in the stores, run the "
            "same command again to resume",
            file=sys.stderr,
        )
        return 130
    except ValueError as error:
        print(f"reproduce: error: {error}", file=sys.stderr)
        return 2
    return 0
