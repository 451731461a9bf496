"""Binomial confidence intervals of the success rate and the campaign summary."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.stats import binomtest

from .._checks import check_choice, check_count
from ..plotting import plot_campaign_histograms, save_figure
from ..scenario import load_scenario
from ._criteria import FAILURE_CLASSES, RunRecord
from ._seeds import default_run_function, qualified_name, replay_run

INTERVAL_METHODS = ("clopper-pearson", "wilson")
"""Interval methods of :meth:`CampaignSummary.success_interval`."""

_SCIPY_METHODS = {"clopper-pearson": "exact", "wilson": "wilson"}
"""Our names of the intervals -> ``scipy.stats.BinomTestResult.proportion_ci`` methods."""


def binomial_interval(
    successes: int, n: int, confidence: float = 0.95, method: str = "clopper-pearson"
) -> tuple[float, float]:
    """Confidence interval of a success probability from ``successes`` out of ``n`` runs.

    ``method`` is ``"clopper-pearson"`` (exact: coverage never below ``confidence``) or
    ``"wilson"`` (score interval), both from ``scipy.stats.binomtest(...).proportion_ci``.
    """
    method = check_choice(method, INTERVAL_METHODS, "method")
    n = check_count(n, "n", minimum=1)
    successes = check_count(successes, "successes", minimum=0)
    if successes > n:
        raise ValueError(f"successes must be at most n = {n}, got {successes}")
    confidence = float(confidence)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    ci = binomtest(successes, n).proportion_ci(
        confidence_level=confidence, method=_SCIPY_METHODS[method]
    )
    return float(ci.low), float(ci.high)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion: the p with ``|k/n - p| <= z sd(p)``."""
    return binomial_interval(successes, n, confidence, "wilson")


def clopper_pearson_interval(
    successes: int, n: int, confidence: float = 0.95
) -> tuple[float, float]:
    """Clopper-Pearson "exact" interval from beta quantiles; coverage never below ``confidence``."""
    return binomial_interval(successes, n, confidence, "clopper-pearson")


@dataclasses.dataclass(frozen=True)
class CampaignSummary:
    """Counts, success rate with a binomial confidence interval, failure classes, histograms.

    The default interval is **Clopper-Pearson** (exact): its coverage is never below the
    nominal level, which is what a published "success rate of at least ..." needs; the Wilson
    score interval (shorter, coverage close to nominal on average) is reported alongside.
    Runs that raised (failure class ``"error"``, only with ``on_error="record"``) count as
    failures.

    Attributes:
        header: the store's header (campaign parameters and versions).
        records: the runs, sorted by ``run_index``.
        confidence: level of the intervals.
        interval_method: ``"clopper-pearson"`` (default) or ``"wilson"``.
    """

    header: dict[str, Any]
    records: tuple[RunRecord, ...]
    confidence: float = 0.95
    interval_method: str = "clopper-pearson"

    def __post_init__(self):
        check_choice(self.interval_method, INTERVAL_METHODS, "interval_method")
        object.__setattr__(
            self, "records", tuple(sorted(self.records, key=lambda record: record.run_index))
        )

    @property
    def num_runs(self) -> int:
        return len(self.records)

    @property
    def num_successes(self) -> int:
        return sum(record.success for record in self.records)

    @property
    def success_rate(self) -> float:
        return self.num_successes / self.num_runs if self.records else math.nan

    def success_interval(self, method: str | None = None) -> tuple[float, float]:
        """Confidence interval of the success probability (NaNs when there are no runs)."""
        method = check_choice(method or self.interval_method, INTERVAL_METHODS, "method")
        if not self.records:
            return math.nan, math.nan
        return binomial_interval(self.num_successes, self.num_runs, self.confidence, method)

    @property
    def failure_counts(self) -> dict[str, int]:
        """Number of failed runs per failure class (classes with no run omitted)."""
        counts = {name: 0 for name in FAILURE_CLASSES}
        for record in self.records:
            if not record.success:
                counts[record.failure_class or "other"] += 1
        return {name: count for name, count in counts.items() if count}

    @property
    def missing_runs(self) -> tuple[int, ...]:
        """Run indices below the largest stored one that have no record (gaps)."""
        present = {record.run_index for record in self.records}
        return tuple(k for k in range(max(present, default=-1) + 1) if k not in present)

    def replay(self, run_index: int, *, run_function: Callable | None = None):
        """Run ``run_index`` of this campaign again from the stored scenario text.

        The stored text is the effective scenario (horizon override applied); it is loaded with
        :func:`drake_consensus.scenario.load_scenario`. ``run_function`` defaults to the
        campaign's own when that was :func:`default_run_function`, and is required otherwise.
        """
        stored = self.header.get("run_function")
        if run_function is None:
            if stored != qualified_name(default_run_function):
                raise ValueError(
                    f"run_function: this campaign used {stored!r}; pass it to replay a run"
                )
            run_function = default_run_function
        scenario = load_scenario(self.header["scenario"])
        return replay_run(
            scenario, self.header["campaign_seed"], run_index, run_function=run_function
        )

    def _values(self, name, success_only=False) -> np.ndarray:
        values = [
            getattr(record, name)
            for record in self.records
            if (record.success or not success_only) and getattr(record, name) is not None
        ]
        return np.asarray(values, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable summary (no per-run records: those are in the store)."""
        stats = {}
        for name in ("final_rotation_disagreement", "final_translation_disagreement"):
            stats[name] = _describe(self._values(name))
        stats["convergence_time"] = _describe(self._values("convergence_time", True))
        stats["wall_time"] = _describe(self._values("wall_time"))
        return {
            "scenario_sha256": self.header.get("scenario_sha256"),
            "campaign_seed": self.header.get("campaign_seed"),
            "horizon": self.header.get("horizon"),
            "criterion": self.header.get("criterion"),
            "num_runs": self.num_runs,
            "num_successes": self.num_successes,
            "success_rate": None if not self.records else self.success_rate,
            "confidence": self.confidence,
            "interval_method": self.interval_method,
            "intervals": {
                method: None if not self.records else list(self.success_interval(method))
                for method in INTERVAL_METHODS
            },
            "failure_counts": self.failure_counts,
            "runs_with_warnings": sum(bool(record.warnings) for record in self.records),
            "missing_runs": list(self.missing_runs),
            "statistics": stats,
            "versions": self.header.get("versions"),
        }

    def to_table(self) -> str:
        """A plain-text table of the summary."""
        lines = [
            f"Monte Carlo campaign: scenario sha256 {str(self.header.get('scenario_sha256'))[:12]}"
            f", campaign seed {self.header.get('campaign_seed')}, "
            f"horizon {self.header.get('horizon')}",
        ]
        if not self.records:
            return "\n".join([*lines, "no runs"])
        level = f"{100 * self.confidence:g} %"
        lines.append(
            f"  {'successes':<42}{self.num_successes} / {self.num_runs} "
            f"({100 * self.success_rate:.2f} %)"
        )
        for method in (
            self.interval_method,
            *(m for m in INTERVAL_METHODS if m != self.interval_method),
        ):
            low, high = self.success_interval(method)
            mark = " (default)" if method == self.interval_method else ""
            label = f"{level} interval, {method}{mark}"
            lines.append(f"  {label:<42}[{100 * low:.2f} %, {100 * high:.2f} %]")
        failures = ", ".join(f"{k} {v}" for k, v in self.failure_counts.items()) or "none"
        lines.append(f"  {'failures':<42}{failures}")
        warned = sum(bool(record.warnings) for record in self.records)
        if warned:
            lines.append(f"  {'runs with warnings':<42}{warned}")
        if self.missing_runs:
            lines.append(f"  {'missing run indices':<42}{list(self.missing_runs)[:10]}")
        for label, name, success_only in (
            ("final rotation disagreement (rad)", "final_rotation_disagreement", False),
            ("final translation disagr. (m)", "final_translation_disagreement", False),
            ("convergence time (s)", "convergence_time", True),
            ("wall time per run (s)", "wall_time", False),
        ):
            s = _describe(self._values(name, success_only))
            text = (
                "-"
                if s["count"] == 0
                else f"median {s['median']:.3g}, 90 % {s['p90']:.3g}, max {s['max']:.3g}"
            )
            lines.append(f"  {label:<42}{text}")
        return "\n".join(lines)

    def plot(self, path=None):
        """Histograms of the final rotation disagreement and the convergence time.

        Drawn by :func:`drake_consensus.plotting.plot_campaign_histograms`. Without ``path``
        the ``matplotlib`` Figure is returned (a notebook shows it); with a path (PNG/SVG/PDF)
        it is written by :func:`drake_consensus.plotting.save_figure` and the path returned.
        """
        groups = {"consensus": [], **{name: [] for name in FAILURE_CLASSES}}
        for record in self.records:
            if record.final_rotation_disagreement is not None:
                key = "consensus" if record.success else (record.failure_class or "other")
                groups[key].append(record.final_rotation_disagreement)
        low, high = self.success_interval() if self.records else (math.nan, math.nan)
        figure = plot_campaign_histograms(
            {name: values for name, values in groups.items() if values},
            self._values("convergence_time", success_only=True),
            tolerance=(self.header.get("criterion") or {}).get("rotation_tolerance"),
            title=(
                f"{self.num_successes}/{self.num_runs} runs reached consensus; "
                f"{100 * self.confidence:g} % {self.interval_method} interval "
                f"[{100 * low:.1f} %, {100 * high:.1f} %]"
            ),
        )
        return figure if path is None else save_figure(figure, path)


def _describe(values: np.ndarray) -> dict[str, float | int | None]:
    if values.size == 0:
        return {"count": 0, "min": None, "median": None, "p90": None, "max": None, "mean": None}
    return {
        "count": int(values.size),
        "min": float(values.min()),
        "median": float(np.median(values)),
        "p90": float(np.quantile(values, 0.9)),
        "max": float(values.max()),
        "mean": float(values.mean()),
    }


# --------------------------------------------------------------------------------------------
