"""Monte Carlo campaigns: per-run seeds, parallel workers, a resumable store and summaries.

A *campaign* runs one scenario many times, run ``k`` with the scenario's ``seed`` replaced by
:func:`derive_seed` ``(campaign_seed, k)``, and judges every run with a :class:`SuccessCriterion`
(consensus of the formation coordinates ``G~_i`` at the horizon, as in the paper's Sec. 5.1:
"converged to consensus 909 respective 910 times" out of 1000 from Haar initial rotations).

Guarantees:

- **Replayable.** Run ``k`` depends only on the scenario and its seed, never on the number of
  workers or on the order runs finish in: :func:`replay_run` reproduces it alone, and a campaign
  run with 1 or with K workers stores the same records (sorted by ``run_index`` in summaries).
- **Resumable.** The store is an append-only JSON Lines file: a header line (format, scenario
  text and its sha256, campaign seed, horizon, criterion, run function, versions), then one
  ``"run"`` line per finished run, written with flush + fsync. Re-running with the same store
  skips the run indices already present, refuses a store written for different campaign
  parameters (ValueError naming the differences), drops a truncated last line left by a kill
  (with a warning), and never writes a run twice. A lock (``flock``) keeps two campaigns from
  appending to one store at the same time.
- **Safe to interrupt.** Ctrl-C (KeyboardInterrupt) terminates the worker pool, keeps every
  finished run and raises :class:`CampaignInterrupted` carrying the partial summary.

Parallelism uses ``multiprocessing`` with the ``spawn`` context (pydrake objects are not
picklable and Drake's ``MonteCarloSimulation`` is serial from Python): each worker builds its
own diagrams from the pickled scenario dataclass; runs are dispatched with
``imap_unordered(chunksize=1)``.

A run function maps a scenario to a result with ``.times (m,)``,
``.max_geodesic_disagreement() (m,)`` (largest geodesic distance ``d(R~_i, R~_j)`` over agent
pairs, radians) and ``.translation_disagreement() (m,)`` (metres); the default is
:func:`drake_consensus.simulation.simulate`. It must be a module-level (picklable) function
when ``workers > 1``.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import pickle
import platform
import signal
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._checks import check_choice, check_positive

__all__ = [
    "FAILURE_CLASSES",
    "STORE_FORMAT",
    "CampaignInterrupted",
    "CampaignSummary",
    "DisagreementTrace",
    "RunRecord",
    "SuccessCriterion",
    "add_montecarlo_arguments",
    "campaign_run_scenario",
    "classify_run",
    "clopper_pearson_interval",
    "convergence_time",
    "default_run_function",
    "derive_seed",
    "load_campaign",
    "montecarlo_command",
    "replay_run",
    "run_campaign",
    "trace_from_result",
    "wilson_interval",
]

STORE_FORMAT = "drake_consensus.montecarlo/1"
"""Format tag in the store's header line; bumped when the record layout changes."""

FAILURE_CLASSES = ("stalled_antipodal", "stalled", "slow", "diverged", "other", "error")
"""Where non-converging runs end up; see :func:`classify_run` (``"error"``: the run raised)."""

INTERVAL_METHODS = ("clopper-pearson", "wilson")

_UINT32 = 1 << 32


# --------------------------------------------------------------------------------------------
# Seeds


def _check_index(value, name: str, upper: int = _UINT32) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= value < upper:
        raise ValueError(f"{name} must be an integer in [0, {upper}), got {value!r}")
    return int(value)


def _fmix32(x: int) -> int:
    """MurmurHash3's 32-bit finalizer: a bijection of [0, 2^32) with full avalanche."""
    x ^= x >> 16
    x = (x * 0x85EBCA6B) & 0xFFFFFFFF
    x ^= x >> 13
    x = (x * 0xC2B2AE35) & 0xFFFFFFFF
    x ^= x >> 16
    return x


def derive_seed(campaign_seed: int, run_index: int) -> int:
    """The scenario seed of run ``run_index`` of the campaign ``campaign_seed``, in [0, 2^32).

    ``seed = fmix32((run_index + key) mod 2^32)`` with
    ``key = numpy.random.SeedSequence(campaign_seed).generate_state(1, uint32)[0]`` and
    ``fmix32`` MurmurHash3's 32-bit finalizer. Because ``fmix32`` is a bijection, the runs of one
    campaign get pairwise **distinct** seeds (a hash such as
    ``SeedSequence([campaign_seed, k])`` would collide with probability ~1e-4 in 1000 runs);
    the key makes different campaign seeds give unrelated seed sets. Independence of the runs'
    random streams comes from their consumers, which hash the seed again (numpy's
    ``default_rng(seed)`` goes through ``SeedSequence``). 32 bits fit Drake's ``RandomGenerator``.
    Deterministic across platforms, processes and numpy versions (``SeedSequence`` is stable).
    """
    campaign_seed = _check_index(campaign_seed, "campaign_seed", upper=1 << 128)
    run_index = _check_index(run_index, "run_index")
    key = int(np.random.SeedSequence(campaign_seed).generate_state(1, dtype=np.uint32)[0])
    return _fmix32((run_index + key) % _UINT32)


def _with_fields(scenario, **changes):
    if not dataclasses.is_dataclass(scenario) or isinstance(scenario, type):
        raise ValueError(
            f"scenario must be a dataclass instance (e.g. drake_consensus.scenario.Scenario), "
            f"got {type(scenario).__name__}"
        )
    names = {field.name for field in dataclasses.fields(scenario)}
    for name in changes:
        if name not in names:
            raise ValueError(
                f"scenario {type(scenario).__name__} has no field {name!r}, which a Monte Carlo "
                f"campaign needs (fields: {sorted(names)})"
            )
    return dataclasses.replace(scenario, **changes)


def campaign_run_scenario(scenario, campaign_seed: int, run_index: int):
    """The scenario of run ``run_index``: ``scenario`` with ``seed=derive_seed(...)``."""
    return _with_fields(scenario, seed=derive_seed(campaign_seed, run_index))


# --------------------------------------------------------------------------------------------
# Traces, criterion, classifier


@dataclasses.dataclass(frozen=True)
class DisagreementTrace:
    """Disagreement time series of one run; has the metric interface of ``SimulationResult``.

    Attributes:
        times: ``(m,)`` sample times in seconds, non-decreasing.
        rotation: ``(m,)`` max geodesic disagreement ``max_ij d(R~_i, R~_j)`` in radians.
        translation: ``(m,)`` translation disagreement in metres.
    """

    times: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray

    def __post_init__(self):
        times = np.asarray(self.times, dtype=float).reshape(-1)
        rotation = np.asarray(self.rotation, dtype=float).reshape(-1)
        translation = np.asarray(self.translation, dtype=float).reshape(-1)
        if times.size == 0:
            raise ValueError("a disagreement trace needs at least one sample, got times of size 0")
        if rotation.shape != times.shape or translation.shape != times.shape:
            raise ValueError(
                f"trace arrays must all have shape {times.shape} (one value per time), got "
                f"rotation {rotation.shape} and translation {translation.shape}"
            )
        if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
            raise ValueError("trace times must be finite and non-decreasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "translation", translation)

    def max_geodesic_disagreement(self) -> np.ndarray:
        return self.rotation

    def translation_disagreement(self) -> np.ndarray:
        return self.translation


def trace_from_result(result) -> DisagreementTrace:
    """The :class:`DisagreementTrace` of a run function's result (a ``SimulationResult``)."""
    if isinstance(result, DisagreementTrace):
        return result
    missing = [
        name
        for name in ("times", "max_geodesic_disagreement", "translation_disagreement")
        if not hasattr(result, name)
    ]
    if missing:
        raise ValueError(
            f"a run function must return a result with .times, .max_geodesic_disagreement() and "
            f".translation_disagreement(); {type(result).__name__} lacks {missing}"
        )
    return DisagreementTrace(
        result.times, result.max_geodesic_disagreement(), result.translation_disagreement()
    )


def convergence_time(times, values, tolerance: float) -> float | None:
    """First time after which ``values`` stays below ``tolerance``; None if the last is not.

    The crossing between the last sample at or above the tolerance and the next one is
    interpolated linearly; ``times[0]`` if every sample is below.
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    above = ~(values < tolerance)  # NaN counts as above
    if above[-1]:
        return None
    if not above.any():
        return float(times[0])
    k = int(np.flatnonzero(above)[-1])
    if not np.isfinite(values[k]):
        return float(times[k + 1])
    fraction = (values[k] - tolerance) / (values[k] - values[k + 1])
    return float(times[k] + fraction * (times[k + 1] - times[k]))


@dataclasses.dataclass(frozen=True)
class SuccessCriterion:
    """When a run counts as consensus, and how failures are classified (:func:`classify_run`).

    A run succeeds if, at the horizon, the max geodesic disagreement of the rotations of the
    ``G~_i`` is below ``rotation_tolerance`` **and** the translation disagreement below
    ``translation_tolerance``. Its convergence time is the first time after which both stay
    below their tolerances (:func:`convergence_time`, the later of the two).

    Default tolerances 1e-3 rad and 1e-3 m: three orders of magnitude below the initial
    disagreement (O(1) rad and m for rotations in B_{pi/2} and translations in the unit cube)
    and far from every non-consensus equilibrium (O(1) rad apart), yet well above the error of
    the integrator (accuracy 1e-6), so the count does not hinge on the tolerance when the
    horizon is long enough for the exponential convergence. With **noisy** measurements the
    disagreement settles at a noise floor instead of zero: raise the tolerances above it. For
    the paper's noisy experiment (additive noise of magnitude 0.1, sampling and switching at
    10 Hz, 5 agents) we measured a floor of about 0.2 rad and 0.3 m, so e.g. 0.5 rad and 0.5 m.

    Attributes:
        rotation_tolerance: radians, > 0.
        translation_tolerance: metres, > 0.
        tail_fraction: the last part of the time span used to judge trends, in (0, 1].
        progress_ratio: in (0, 1). Over the tail, a disagreement that ends below
            ``progress_ratio`` times its value at the start of the tail is still decreasing;
            one that ends above that value divided by ``progress_ratio`` is growing.
        antipodal_margin: radians in (0, pi); a final max geodesic disagreement above
            ``pi - antipodal_margin`` means some pair of agents is nearly antipodal.
    """

    rotation_tolerance: float = 1e-3
    translation_tolerance: float = 1e-3
    tail_fraction: float = 0.2
    progress_ratio: float = 0.9
    antipodal_margin: float = 0.1

    def __post_init__(self):
        check_positive(self.rotation_tolerance, "rotation_tolerance")
        check_positive(self.translation_tolerance, "translation_tolerance")
        for name, low, high in (
            ("tail_fraction", 0.0, 1.0),
            ("progress_ratio", 0.0, 1.0 - 1e-12),
            ("antipodal_margin", 0.0, math.pi - 1e-12),
        ):
            value = check_positive(getattr(self, name), name)
            if not low < value <= high:
                raise ValueError(f"{name} must be in ({low:g}, {high:g}], got {value!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "rotation_tolerance", float(self.rotation_tolerance))
        object.__setattr__(self, "translation_tolerance", float(self.translation_tolerance))

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def _trend(times, values, tail_fraction, ratio) -> str:
    """``"decreasing"``, ``"growing"`` or ``"flat"`` over the tail window of the time span."""
    if len(values) < 2:
        return "flat"
    start_time = times[-1] - tail_fraction * (times[-1] - times[0])
    start = min(int(np.searchsorted(times, start_time, side="left")), len(times) - 2)
    first, last = values[start], values[-1]
    if first <= 0:
        return "flat" if last <= first else "growing"
    if last < ratio * first:
        return "decreasing"
    if last > first / ratio:
        return "growing"
    return "flat"


def classify_run(trace, criterion: SuccessCriterion | None = None) -> tuple[bool, str | None]:
    """``(success, failure_class)`` of one run from its disagreement trace.

    Rules, in order (``r``: max geodesic disagreement of the rotations, ``d``: translation
    disagreement, trends over the last ``tail_fraction`` of the time span, see
    :class:`SuccessCriterion`):

    1. a non-finite ``r`` or ``d`` anywhere: ``"diverged"``;
    2. ``r < rotation_tolerance`` and ``d < translation_tolerance`` at the end: success;
    3. rotations not at consensus (the root cause, translations follow them):
       ``r`` still decreasing: ``"slow"``; else ``r > pi - antipodal_margin``:
       ``"stalled_antipodal"`` (some pair nearly antipodal: the ``(R - R^T)^vee`` terms of laws
       (9)/(10) vanish there, so such configurations are equilibria); else ``r`` flat:
       ``"stalled"`` (another non-consensus equilibrium, e.g. of law (9) agents whose skew
       parts ``R_i - R_i^T`` agree, angles theta and pi - theta about one axis); else ``"other"``
       (growing or oscillating);
    4. rotations at consensus, translations not: ``d`` growing: ``"diverged"``; ``d``
       decreasing: ``"slow"``; else ``"other"``.
    """
    criterion = SuccessCriterion() if criterion is None else criterion
    trace = trace_from_result(trace)
    times, r, d = trace.times, trace.rotation, trace.translation
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(d))):
        return False, "diverged"
    rotation_done = r[-1] < criterion.rotation_tolerance
    translation_done = d[-1] < criterion.translation_tolerance
    if rotation_done and translation_done:
        return True, None
    fraction, ratio = criterion.tail_fraction, criterion.progress_ratio
    if not rotation_done:
        trend = _trend(times, r, fraction, ratio)
        if trend == "decreasing":
            return False, "slow"
        if r[-1] > math.pi - criterion.antipodal_margin:
            return False, "stalled_antipodal"
        return False, "stalled" if trend == "flat" else "other"
    trend = _trend(times, d, fraction, ratio)
    return False, {"growing": "diverged", "decreasing": "slow"}.get(trend, "other")


# --------------------------------------------------------------------------------------------
# Records


def _finite_or_none(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


@dataclasses.dataclass(frozen=True)
class RunRecord:
    """The stored outcome of one run (one ``"run"`` line of the store).

    Disagreements in radians (rotation) and metres (translation), times in seconds; None where
    a value is not finite or does not exist (convergence time of a failed run). ``wall_time`` is
    the run's elapsed time in its worker (the only field that differs between replays).
    ``warnings`` holds the distinct ``UserWarning`` messages the run emitted (e.g. the
    scenario's warning that the initial rotations leave the region of the law's proposition),
    at most 5, each cut to 300 characters.
    """

    run_index: int
    seed: int
    success: bool
    failure_class: str | None
    convergence_time: float | None
    final_time: float | None
    initial_rotation_disagreement: float | None
    final_rotation_disagreement: float | None
    initial_translation_disagreement: float | None
    final_translation_disagreement: float | None
    wall_time: float
    error: str | None = None
    warnings: tuple[str, ...] = ()

    @classmethod
    def from_trace(cls, run_index, seed, trace, criterion, wall_time, warnings=()) -> RunRecord:
        """Judge ``trace`` with ``criterion`` and record the result."""
        success, failure_class = classify_run(trace, criterion)
        t_rot = convergence_time(trace.times, trace.rotation, criterion.rotation_tolerance)
        t_tra = convergence_time(trace.times, trace.translation, criterion.translation_tolerance)
        return cls(
            run_index=int(run_index),
            seed=int(seed),
            success=bool(success),
            failure_class=failure_class,
            convergence_time=max(t_rot, t_tra) if success else None,
            final_time=_finite_or_none(trace.times[-1]),
            initial_rotation_disagreement=_finite_or_none(trace.rotation[0]),
            final_rotation_disagreement=_finite_or_none(trace.rotation[-1]),
            initial_translation_disagreement=_finite_or_none(trace.translation[0]),
            final_translation_disagreement=_finite_or_none(trace.translation[-1]),
            wall_time=float(wall_time),
            warnings=tuple(warnings),
        )

    def to_json(self) -> dict[str, Any]:
        return {"type": "run", **dataclasses.asdict(self)}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunRecord:
        names = {field.name for field in dataclasses.fields(cls)}
        missing = names - set(data) - {"error", "warnings"}
        if missing:
            raise ValueError(f"run record lacks the fields {sorted(missing)}: {data!r}")
        values = {name: data.get(name) for name in names}
        values["warnings"] = tuple(data.get("warnings") or ())
        return cls(**values)


# --------------------------------------------------------------------------------------------
# Confidence intervals


def _check_counts(successes, n, confidence) -> tuple[int, int, float]:
    n = _check_index(n, "n", upper=1 << 62)
    successes = _check_index(successes, "successes", upper=1 << 62)
    if n == 0:
        raise ValueError("n must be at least 1 run for a confidence interval, got 0")
    if successes > n:
        raise ValueError(f"successes must be at most n = {n}, got {successes}")
    confidence = float(confidence)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    return successes, n, confidence


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion: the p with ``|k/n - p| <= z sd(p)``."""
    from scipy.stats import norm

    k, n, confidence = _check_counts(successes, n, confidence)
    z = float(norm.ppf(0.5 + confidence / 2.0))
    p = k / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def clopper_pearson_interval(
    successes: int, n: int, confidence: float = 0.95
) -> tuple[float, float]:
    """Clopper-Pearson "exact" interval from beta quantiles; coverage never below ``confidence``."""
    from scipy.stats import beta

    k, n, confidence = _check_counts(successes, n, confidence)
    alpha = 1.0 - confidence
    low = 0.0 if k == 0 else float(beta.ppf(alpha / 2.0, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1.0 - alpha / 2.0, k + 1, n - k))
    return low, high


_INTERVALS = {"clopper-pearson": clopper_pearson_interval, "wilson": wilson_interval}


# --------------------------------------------------------------------------------------------
# Summary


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
        return _INTERVALS[method](self.num_successes, self.num_runs, self.confidence)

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
            if stored != _qualified_name(default_run_function):
                raise ValueError(
                    f"run_function: this campaign used {stored!r}; pass it to replay a run"
                )
            run_function = default_run_function
        from .scenario import load_scenario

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

    def plot(self, path) -> Path:
        """Histograms of the final rotation disagreement and the convergence time (PNG/SVG/PDF)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        path = Path(path)
        figure = Figure(figsize=(10, 4), layout="constrained")
        FigureCanvasAgg(figure)
        left, right = figure.subplots(1, 2)
        tolerance = (self.header.get("criterion") or {}).get("rotation_tolerance")
        groups = {"consensus": [], **{name: [] for name in FAILURE_CLASSES}}
        for record in self.records:
            if record.final_rotation_disagreement is not None:
                key = "consensus" if record.success else (record.failure_class or "other")
                groups[key].append(math.log10(max(record.final_rotation_disagreement, 1e-16)))
        groups = {name: values for name, values in groups.items() if values}
        if groups:  # one stacked histogram on common bins, a colour per outcome
            everything = np.concatenate([np.asarray(v) for v in groups.values()])
            bins = np.linspace(min(everything.min(), -16.0), max(everything.max(), 1.0), 41)
            colors = {"consensus": "tab:green", "stalled_antipodal": "tab:red",
                      "stalled": "tab:orange", "slow": "tab:olive", "diverged": "tab:purple",
                      "other": "tab:gray", "error": "k"}  # fmt: skip
            left.hist(
                list(groups.values()),
                bins=bins,
                stacked=True,
                color=[colors[name] for name in groups],
                label=[f"{name} ({len(values)})" for name, values in groups.items()],
            )
        if tolerance:
            left.axvline(math.log10(tolerance), color="k", linestyle="--", label="tolerance")
        left.set_xlabel(r"$\log_{10}$ final max geodesic disagreement of $\tilde R_i$ (rad)")
        left.set_ylabel("runs")
        left.legend(loc="upper center", fontsize="small")
        times = self._values("convergence_time", success_only=True)
        if times.size:
            right.hist(times, bins=30, color="tab:green")
        right.set_xlabel("convergence time of the runs that reached consensus (s)")
        right.set_ylabel("runs")
        low, high = self.success_interval() if self.records else (math.nan, math.nan)
        figure.suptitle(
            f"{self.num_successes}/{self.num_runs} runs reached consensus; "
            f"{100 * self.confidence:g} % {self.interval_method} interval "
            f"[{100 * low:.1f} %, {100 * high:.1f} %]"
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, dpi=120)
        return path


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
# Store


class _Store:
    """An append-only JSON Lines store held under an exclusive lock while a campaign runs."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(path, "a+b")  # closed in close()
        try:
            import fcntl

            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # not POSIX: no lock
            pass
        except OSError as error:
            self._file.close()
            raise ValueError(
                f"store {str(path)!r} is in use by another running campaign (it is locked); "
                "wait for it to finish or choose another store"
            ) from error

    def read(self) -> tuple[dict | None, dict[int, RunRecord]]:
        self._file.seek(0)
        data = self._file.read()
        header, records, good_length = _parse_store(data, self.path, repair=True)
        if good_length < len(data):
            self._file.truncate(good_length)
            self._file.flush()
            os.fsync(self._file.fileno())
        return header, records

    def append(self, entry: dict[str, Any]) -> None:
        self._file.write((json.dumps(entry, allow_nan=False) + "\n").encode())
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def _parse_store(data: bytes, path, repair: bool) -> tuple[dict | None, dict[int, RunRecord], int]:
    """Header, records by run index, and the length of the well-formed prefix of ``data``."""
    lines = data.split(b"\n")
    offsets = np.cumsum([0] + [len(line) + 1 for line in lines]).tolist()
    good_length = len(data)
    entries = []
    for number, line in enumerate(lines):
        last = number == len(lines) - 1 or (number == len(lines) - 2 and lines[-1] == b"")
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
            if not isinstance(entry, dict):
                raise ValueError("not an object")
            complete = number < len(lines) - 1  # ends with a newline
        except ValueError:
            entry, complete = None, False
        if entry is None or not complete:
            if not last:
                raise ValueError(
                    f"store {str(path)!r} is corrupt: line {number + 1} is not a JSON object "
                    f"({line[:80]!r}); only a truncated last line is repaired"
                )
            action = "removed" if repair else "ignored"
            warnings.warn(
                f"store {str(path)!r}: {action} a truncated last line ({len(line)} bytes, left "
                "by an interrupted write); that run will be done again",
                stacklevel=3,
            )
            good_length = offsets[number]
            break
        entries.append((number + 1, entry))
    if not entries:
        return None, {}, good_length
    number, header = entries[0]
    if header.get("type") != "header" or header.get("format") != STORE_FORMAT:
        raise ValueError(
            f"{str(path)!r} is not a Monte Carlo store: its first line is not a "
            f"{STORE_FORMAT!r} header"
        )
    records: dict[int, RunRecord] = {}
    for number, entry in entries[1:]:
        if entry.get("type") != "run":
            continue
        record = RunRecord.from_json(entry)
        if record.run_index in records:
            raise ValueError(
                f"store {str(path)!r} is corrupt: run {record.run_index} appears twice "
                f"(second time on line {number})"
            )
        records[record.run_index] = record
    return header, records, good_length


def load_campaign(
    store, *, confidence: float = 0.95, interval_method: str = "clopper-pearson"
) -> CampaignSummary:
    """The summary of every run in ``store`` (read-only; a truncated last line is ignored)."""
    path = Path(store)
    if not path.is_file():
        raise ValueError(f"store {str(path)!r} does not exist (expected a campaign's .jsonl file)")
    header, records, _ = _parse_store(path.read_bytes(), path, repair=False)
    if header is None:
        raise ValueError(f"store {str(path)!r} is empty: it has no header line")
    return CampaignSummary(header, tuple(records.values()), confidence, interval_method)


_MATCHED_KEYS = (
    "format",
    "scenario_sha256",
    "campaign_seed",
    "horizon",
    "criterion",
    "run_function",
)


def _check_header(stored: dict, expected: dict, path) -> None:
    differences = [
        f"{key}: store has {stored.get(key)!r}, this campaign {expected[key]!r}"
        for key in _MATCHED_KEYS
        if stored.get(key) != expected[key]
    ]
    if differences:
        raise ValueError(
            f"store {str(path)!r} was written for a different campaign, refusing to mix runs ("
            + "; ".join(differences)
            + "); use a new store or the original parameters"
        )


def _versions() -> dict[str, str]:
    from importlib import metadata

    from . import __version__

    versions = {"python": platform.python_version(), "drake_consensus": __version__}
    for name in ("numpy", "scipy", "drake"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


# --------------------------------------------------------------------------------------------
# Running


def default_run_function(scenario):
    """:func:`drake_consensus.simulation.simulate` (imported in the worker)."""
    from .simulation import simulate

    return simulate(scenario)


def _qualified_name(function) -> str:
    module = getattr(function, "__module__", "?")
    return f"{module}:{getattr(function, '__qualname__', repr(function))}"


def _json_default(value):
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as JSON")


def _scenario_text(scenario) -> str:
    """Canonical text of ``scenario``: pydrake's ``yaml_dump_typed`` YAML (loadable again).

    Falls back to sorted-key JSON of ``dataclasses.asdict`` for dataclasses that
    ``yaml_dump_typed`` cannot write (e.g. string annotations from ``from __future__ import
    annotations``).
    """
    from pydrake.common.yaml import yaml_dump_typed

    try:
        return yaml_dump_typed(scenario)
    except Exception:
        pass
    try:
        return json.dumps(dataclasses.asdict(scenario), sort_keys=True, default=_json_default)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"scenario {type(scenario).__name__} can be written neither as YAML "
            f"(yaml_dump_typed) nor as JSON: {error}"
        ) from error


def _resolve_scenario(scenario_or_path):
    if isinstance(scenario_or_path, str | os.PathLike):
        from .scenario import load_scenario

        return load_scenario(scenario_or_path)
    return scenario_or_path


@dataclasses.dataclass(frozen=True)
class _RunContext:
    scenario: Any
    campaign_seed: int
    run_function: Callable
    criterion: SuccessCriterion
    on_error: str


def _execute(context: _RunContext, run_index: int) -> RunRecord:
    seed = derive_seed(context.campaign_seed, run_index)
    scenario = dataclasses.replace(context.scenario, seed=seed)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            # "always": the same messages in every run whichever process it runs in.
            warnings.simplefilter("always", UserWarning)
            trace = trace_from_result(context.run_function(scenario))
    except Exception as error:
        if context.on_error == "raise":
            error.add_note(
                f"raised in Monte Carlo run {run_index} (seed {seed}); finished runs are kept in "
                "the store; replay it with replay_run, or pass on_error='record'"
            )
            raise
        return RunRecord(
            run_index=run_index,
            seed=seed,
            success=False,
            failure_class="error",
            convergence_time=None,
            final_time=None,
            initial_rotation_disagreement=None,
            final_rotation_disagreement=None,
            initial_translation_disagreement=None,
            final_translation_disagreement=None,
            wall_time=time.perf_counter() - start,
            error="".join(traceback.format_exception_only(error)).strip(),
        )
    wall_time = time.perf_counter() - start
    messages = []
    for caught_warning in caught:
        if not issubclass(caught_warning.category, UserWarning):  # not ours: pass it on
            warnings.warn_explicit(
                caught_warning.message,
                caught_warning.category,
                caught_warning.filename,
                caught_warning.lineno,
            )
            continue
        message = f"{caught_warning.category.__name__}: {caught_warning.message}"[:300]
        if message not in messages and len(messages) < 5:
            messages.append(message)
    return RunRecord.from_trace(
        run_index, seed, trace, context.criterion, wall_time, warnings=messages
    )


_WORKER_CONTEXT: _RunContext | None = None


def _init_worker(context: _RunContext) -> None:
    global _WORKER_CONTEXT
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    _WORKER_CONTEXT = context


def _worker_run(run_index: int) -> RunRecord:
    assert _WORKER_CONTEXT is not None
    return _execute(_WORKER_CONTEXT, run_index)


class CampaignInterrupted(KeyboardInterrupt):
    """Raised by :func:`run_campaign` on Ctrl-C; ``.summary`` holds the finished runs."""

    def __init__(self, summary: CampaignSummary, store):
        super().__init__(
            f"campaign interrupted after {summary.num_runs} runs"
            + (f"; run it again with store={str(store)!r} to resume" if store else "")
        )
        self.summary = summary


class _Progress:
    """tqdm when importable, else a line on stderr about every 5 % (or 2 s)."""

    def __init__(self, total: int, initial: int, enabled: bool):
        self.total, self.done, self.successes = total, initial, 0
        self.enabled = enabled and initial < total
        self._bar = None
        self._start = self._last = time.monotonic()
        if not self.enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:
            print(f"montecarlo: {initial}/{total} runs done, running the rest", file=sys.stderr)
        else:
            self._bar = tqdm(total=total, initial=initial, unit="run", desc="montecarlo")

    def update(self, record: RunRecord) -> None:
        self.done += 1
        self.successes += record.success
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix(consensus=self.successes, refresh=False)
            self._bar.update(1)
            return
        now = time.monotonic()
        step = max(1, self.total // 20)
        if self.done == self.total or self.done % step == 0 or now - self._last > 2.0:
            self._last = now
            print(
                f"montecarlo: {self.done}/{self.total} runs done ({self.successes} reached "
                f"consensus in this session), {now - self._start:.1f} s",
                file=sys.stderr,
            )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_campaign(
    scenario_or_path,
    *,
    runs: int,
    workers: int = 1,
    store=None,
    campaign_seed: int | None = None,
    run_function: Callable | None = None,
    horizon: float | None = None,
    progress: bool = True,
    criterion: SuccessCriterion | None = None,
    on_error: str = "raise",
    confidence: float = 0.95,
    interval_method: str = "clopper-pearson",
    mp_context: str = "spawn",
) -> CampaignSummary:
    """Run runs ``0 .. runs-1`` of a campaign (those not already in ``store``) and summarize them.

    Args:
        scenario_or_path: a scenario dataclass (with ``seed`` and ``horizon`` fields), or a
            YAML file path for :func:`drake_consensus.scenario.load_scenario`.
        runs: number of runs (indices ``0 .. runs-1``), >= 1.
        workers: worker processes (1: run in this process).
        store: JSON Lines file to append to and resume from (None: keep nothing on disk).
        campaign_seed: the campaign's seed; default ``scenario.seed``.
        run_function: scenario -> result (see the module docstring); default
            :func:`default_run_function` (``simulate``).
        horizon: overrides ``scenario.horizon`` (seconds).
        progress: show a progress bar (tqdm if importable, else lines on stderr).
        criterion: the :class:`SuccessCriterion` (default tolerances 1e-3 rad, 1e-3 m).
        on_error: ``"raise"`` (default: a run that raises stops the campaign, finished runs are
            kept, that run is retried on resume) or ``"record"`` (store it as class "error").
        confidence, interval_method: of the summary's confidence interval.
        mp_context: multiprocessing start method, ``"spawn"`` (default) or ``"forkserver"``.

    Returns:
        The :class:`CampaignSummary` of run indices ``0 .. runs-1`` (stored and new ones).

    Raises:
        CampaignInterrupted: on KeyboardInterrupt, after terminating the workers.
    """
    runs = _check_index(runs, "runs")
    if runs < 1:
        raise ValueError(f"runs must be at least 1, got {runs}")
    workers = _check_index(workers, "workers")
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    check_choice(on_error, ("raise", "record"), "on_error")
    check_choice(mp_context, ("spawn", "forkserver"), "mp_context")
    check_choice(interval_method, INTERVAL_METHODS, "interval_method")
    criterion = SuccessCriterion() if criterion is None else criterion
    if not isinstance(criterion, SuccessCriterion):
        raise ValueError(f"criterion must be a SuccessCriterion, got {criterion!r}")
    run_function = default_run_function if run_function is None else run_function
    if not callable(run_function):
        raise ValueError(f"run_function must be callable, got {run_function!r}")

    scenario = _resolve_scenario(scenario_or_path)
    if horizon is not None:
        scenario = _with_fields(scenario, horizon=check_positive(horizon, "horizon"))
    if callable(getattr(scenario, "validate", None)):
        scenario.validate()  # fail before the first run, not in a worker
    _with_fields(scenario, seed=0)  # checks that the scenario has a seed field
    if campaign_seed is None:
        campaign_seed = scenario.seed
    campaign_seed = _check_index(campaign_seed, "campaign_seed", upper=1 << 128)
    text = _scenario_text(_with_fields(scenario, seed=0))
    effective_horizon = getattr(scenario, "horizon", None)
    header = {
        "type": "header",
        "format": STORE_FORMAT,
        "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "campaign_seed": campaign_seed,
        "horizon": None if effective_horizon is None else float(effective_horizon),
        "criterion": criterion.to_dict(),
        "run_function": _qualified_name(run_function),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "versions": _versions(),
        "scenario": text,
    }
    context = _RunContext(scenario, campaign_seed, run_function, criterion, on_error)
    if workers > 1:
        try:
            pickle.dumps(context)
        except Exception as error:
            raise ValueError(
                "with workers > 1 the scenario and run_function must be picklable (a module-level "
                f"function, not a lambda or closure): {error}"
            ) from error

    backend = None if store is None else _Store(Path(store))
    try:
        done: dict[int, RunRecord] = {}
        if backend is not None:
            stored_header, done = backend.read()
            if stored_header is None:
                backend.append(header)
            else:
                _check_header(stored_header, header, backend.path)
                header = stored_header
        pending = [k for k in range(runs) if k not in done]
        if backend is not None and pending:
            backend.append(
                {
                    "type": "session",
                    "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    "versions": _versions(),
                    "workers": workers,
                }
            )

        def finish(record: RunRecord) -> None:
            if backend is not None:
                backend.append(record.to_json())
            done[record.run_index] = record
            bar.update(record)

        def summary() -> CampaignSummary:
            kept = tuple(record for k, record in done.items() if k < runs)
            return CampaignSummary(header, kept, confidence, interval_method)

        bar = _Progress(runs, runs - len(pending), progress)
        try:
            _dispatch(context, pending, workers, mp_context, finish)
        except KeyboardInterrupt as interrupt:
            if backend is not None:
                # The store is the record of what finished: a Ctrl-C that lands between
                # writing a run and noting it in memory must not drop it from the summary.
                done.update(backend.read()[1])
            raise CampaignInterrupted(summary(), store) from interrupt
        finally:
            bar.close()
        return summary()
    finally:
        if backend is not None:
            backend.close()


def _dispatch(context, pending: Sequence[int], workers, mp_context, finish) -> None:
    if not pending:
        return
    workers = min(workers, len(pending))
    if workers == 1:
        for k in pending:
            finish(_execute(context, k))
        return
    pool = multiprocessing.get_context(mp_context).Pool(
        workers, initializer=_init_worker, initargs=(context,)
    )
    try:
        for record in pool.imap_unordered(_worker_run, pending, chunksize=1):
            finish(record)
    except BaseException:
        pool.terminate()
        raise
    else:
        pool.close()
    finally:
        pool.join()


def replay_run(
    scenario_or_path,
    campaign_seed: int,
    run_index: int,
    *,
    run_function: Callable | None = None,
    horizon: float | None = None,
):
    """Run ``run_index`` of the campaign alone and return the run function's result.

    Same scenario, campaign seed and horizon as the campaign give the same run (and, judged by
    the same criterion, the same :class:`RunRecord` up to ``wall_time``).
    """
    scenario = _resolve_scenario(scenario_or_path)
    if horizon is not None:
        scenario = _with_fields(scenario, horizon=check_positive(horizon, "horizon"))
    run_function = default_run_function if run_function is None else run_function
    return run_function(campaign_run_scenario(scenario, campaign_seed, run_index))


# --------------------------------------------------------------------------------------------
# Command line


def add_montecarlo_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``drake-consensus montecarlo`` arguments to ``parser``."""
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario YAML file")
    parser.add_argument(
        "--runs", type=int, default=100, metavar="N", help="number of runs (default 100)"
    )
    parser.add_argument(
        "--workers", type=int, default=1, metavar="K", help="worker processes (default 1)"
    )
    parser.add_argument(
        "--output",
        default="montecarlo",
        metavar="DIR",
        help="output directory for summary.json and histograms.png (default ./montecarlo)",
    )
    parser.add_argument(
        "--store",
        default=None,
        metavar="PATH",
        help="JSON Lines store to append to / resume from (default DIR/campaign.jsonl)",
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="campaign seed (default: the scenario's seed)"
    )
    parser.add_argument(
        "--horizon",
        type=float,
        default=None,
        metavar="SECONDS",
        help="override the scenario's horizon",
    )
    defaults = SuccessCriterion()
    parser.add_argument(
        "--rotation-tolerance",
        type=float,
        default=defaults.rotation_tolerance,
        metavar="RAD",
        help="consensus tolerance on the max geodesic disagreement "
        f"(default {defaults.rotation_tolerance:g} rad)",
    )
    parser.add_argument(
        "--translation-tolerance",
        type=float,
        default=defaults.translation_tolerance,
        metavar="M",
        help="consensus tolerance on the translation disagreement "
        f"(default {defaults.translation_tolerance:g} m)",
    )
    parser.add_argument(
        "--confidence",
        type=float,
        default=0.95,
        help="confidence level of the success-rate interval (default 0.95)",
    )
    parser.add_argument(
        "--interval",
        choices=INTERVAL_METHODS,
        default="clopper-pearson",
        help="default interval method (default clopper-pearson)",
    )
    parser.add_argument(
        "--on-error",
        choices=("raise", "record"),
        default="raise",
        help="a run that raises stops the campaign (raise) or is stored as class 'error' (record)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def montecarlo_command(args: argparse.Namespace) -> int:
    """Run the campaign of ``args``, print its table, write summary.json and histograms.png.

    Returns 0 on completion, 130 when interrupted (finished runs kept), 2 on bad input.
    """
    output = Path(args.output)
    store = Path(args.store) if args.store else output / "campaign.jsonl"
    try:
        criterion = SuccessCriterion(
            rotation_tolerance=args.rotation_tolerance,
            translation_tolerance=args.translation_tolerance,
        )
        summary = run_campaign(
            args.scenario,
            runs=args.runs,
            workers=args.workers,
            store=store,
            campaign_seed=args.seed,
            horizon=args.horizon,
            progress=not args.no_progress,
            criterion=criterion,
            on_error=args.on_error,
            confidence=args.confidence,
            interval_method=args.interval,
        )
        status = 0
    except CampaignInterrupted as interrupted:
        print(f"montecarlo: {interrupted}", file=sys.stderr)
        summary, status = interrupted.summary, 130
    except ValueError as error:
        print(f"montecarlo: error: {error}", file=sys.stderr)
        return 2
    print(summary.to_table())
    _write_outputs(summary, output)
    print(
        f"store: {store}\nsummary: {output / 'summary.json'}\n"
        f"histograms: {output / 'histograms.png'}"
    )
    return status


def _write_outputs(summary: CampaignSummary, output: Path) -> None:
    output.mkdir(parents=True, exist_ok=True)
    (output / "summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
    summary.plot(output / "histograms.png")
