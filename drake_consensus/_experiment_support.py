"""Scenario files, reports, result tables and Monte Carlo plumbing of the paper's experiments.

Private: :mod:`drake_consensus.experiments` re-exports :func:`diagram_path` and
:class:`ExperimentReport`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .montecarlo import (
    CampaignSummary,
    DisagreementTrace,
    SuccessCriterion,
    classify_run,
    run_campaign,
)
from .scenario import ScenarioWarning, load_scenario
from .simulation import simulate

LAW_LABEL = {"first_absolute": "law (9)", "first_relative": "law (10)"}
"""The paper's equation numbers of the first laws."""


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


def load_experiment_scenario(name: str, overrides=None, diagrams_dir=None):
    """The scenario ``diagrams/<name>.yaml`` (see :func:`diagram_path`) with ``overrides``."""
    return load_scenario(diagram_path(name, diagrams_dir), overrides)


def simulate_quietly(scenario):
    """``simulate(scenario)`` without the :class:`ScenarioWarning` of the propositions' regions."""
    with warnings.catch_warnings():
        # the paper's experiments start outside the propositions' regions on purpose
        warnings.simplefilter("ignore", ScenarioWarning)
        return simulate(scenario)


@dataclasses.dataclass
class ExperimentReport:
    """What one experiment produced.

    Attributes:
        name: the experiment's key in :data:`drake_consensus.experiments.EXPERIMENTS`.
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


def fmt(x: float, digits: int = 3) -> str:
    """``x`` with ``digits`` significant digits (``str(x)`` for None, NaN and infinities)."""
    if x is None or not np.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def load_traces(directory: Path, records) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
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


def counts_at(times, rotation, translation, criterion: SuccessCriterion, horizon: float) -> int:
    """Successes when every stored run is judged at ``horizon`` [s] (the traces cut there)."""
    keep = times <= horizon * (1 + 1e-9)
    return sum(
        classify_run(DisagreementTrace(times[keep], r[keep], d[keep]), criterion)[0]
        for r, d in zip(rotation, translation, strict=True)
    )


def run_stored_campaign(
    scenario,
    name: str,
    folder: Path,
    *,
    runs: int,
    workers: int,
    criterion: SuccessCriterion,
    run_function: Callable,
    trace_dir: Path,
    progress: bool = False,
):
    """Run (or resume) the campaign ``name`` in ``folder``; returns the summary and the traces.

    Writes ``<name>.jsonl`` (the store), ``<name>_summary.json`` and, when traces were recorded
    into ``trace_dir`` by ``run_function``, ``<name>_traces.npz`` (``times``, ``rotation``,
    ``translation``, ``run_index``). Runs that raise are recorded as class ``"error"``.
    """
    summary = run_campaign(
        scenario,
        runs=runs,
        workers=workers,
        store=folder / f"{name}.jsonl",
        run_function=run_function,
        criterion=criterion,
        on_error="record",
        progress=progress,
        progress_label=name,
    )
    times, rotation, translation, indices = load_traces(trace_dir, summary.records)
    if len(indices):
        np.savez_compressed(
            folder / f"{name}_traces.npz",
            times=times,
            rotation=rotation,
            translation=translation,
            run_index=np.asarray(indices),
        )
    (folder / f"{name}_summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
    return summary, (times, rotation, translation, indices)


def add_campaign_row(
    report: ExperimentReport,
    label: str,
    summary: CampaignSummary,
    paper: dict[str, int],
    extra_note: str = "",
) -> None:
    """A row with our count next to the paper's ``{"successes": k, "runs": n}`` and the CIs."""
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
        f"{paper['successes']}/{paper['runs']}",
        f"[{100 * low:.1f} %, {100 * high:.1f} %]",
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


def table_markdown(reports: Sequence[ExperimentReport]) -> str:
    """The results table (one line per row of every report) as Markdown."""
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


def timings_markdown(reports: Sequence[ExperimentReport], total: float) -> str:
    """Wall time [s] of each report and the total as a Markdown table."""
    lines = ["| experiment | wall time (s) |", "|---|---|"]
    lines += [f"| {r.name} | {r.seconds:.1f} |" for r in reports]
    lines.append(f"| total | {total:.1f} |")
    return "\n".join(lines)
